//! One ray query against 1,000 / 10,000 / 100,000 element boxes (the drywall lab
//! tiled), through the BVH, next to a brute-force scan: the cost per query must
//! grow far slower than linearly, and stay a small part of an 11 ms VR frame.
//! `cargo bench -p cobuild_pointer`. Prints figures; asserts nothing about time.

use std::hint::black_box;
use std::time::Instant;

use bevy::math::{Mat3, Vec3};
use cobuild_pointer::bvh::{Bvh, Obb};

/// `n` elements: walls of nine studs and four panels, tiled in rows.
fn tiled(n: usize) -> Vec<(Obb, u32)> {
    let mut out = Vec::with_capacity(n);
    let mut i = 0u32;
    'outer: for row in 0.. {
        for lab in 0..40 {
            let base = Vec3::new(lab as f32 * 6.0, 0.0, row as f32 * -5.0);
            for s in 0..9 {
                if out.len() == n {
                    break 'outer;
                }
                let center = base + Vec3::new(s as f32 * 0.6096, 1.2, 0.0);
                out.push((
                    Obb {
                        center,
                        axes: Mat3::IDENTITY,
                        half: Vec3::new(0.019, 1.2, 0.044),
                    },
                    i,
                ));
                i += 1;
            }
            for p in 0..4 {
                if out.len() == n {
                    break 'outer;
                }
                let center = base + Vec3::new(0.7 + p as f32 * 1.4, 1.2, 2.6);
                out.push((
                    Obb {
                        center,
                        axes: Mat3::IDENTITY,
                        half: Vec3::new(0.61, 1.22, 0.006),
                    },
                    i,
                ));
                i += 1;
            }
        }
    }
    out
}

fn main() {
    println!(
        "{:>8} {:>12} {:>14} {:>14} {:>10}",
        "elements", "build", "bvh/query", "scan/query", "hits"
    );
    for n in [1_000, 10_000, 100_000] {
        let items = tiled(n);
        let t = Instant::now();
        let bvh = Bvh::build(items.clone());
        let build = t.elapsed();
        let rays: Vec<(Vec3, Vec3)> = (0..2000)
            .map(|k| {
                let x = (k % 40) as f32 * 6.0 + 2.0;
                let origin = Vec3::new(x, 1.6, 8.0);
                let dir = Vec3::new(((k * 7) % 11) as f32 * 0.02 - 0.1, -0.05, -1.0).normalize();
                (origin, dir)
            })
            .collect();
        let t = Instant::now();
        let mut hits = 0;
        for (o, d) in &rays {
            if black_box(bvh.nearest(*o, *d, 1000.0, |_| true)).is_some() {
                hits += 1;
            }
        }
        let per_bvh = t.elapsed() / rays.len() as u32;
        let scan_rays = &rays[..200];
        let t = Instant::now();
        for (o, d) in scan_rays {
            black_box(
                items
                    .iter()
                    .filter_map(|(b, i)| b.ray_hit(*o, *d).map(|t| (*i, t)))
                    .min_by(|a, b| a.1.total_cmp(&b.1)),
            );
        }
        let per_scan = t.elapsed() / scan_rays.len() as u32;
        println!(
            "{n:>8} {:>12.2?} {:>14.2?} {:>14.2?} {:>10}",
            build, per_bvh, per_scan, hits
        );
    }
}
