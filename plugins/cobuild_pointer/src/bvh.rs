//! A bounding-volume hierarchy over oriented boxes, for ray queries that stay
//! fast with hundreds of thousands of elements: O(log n) boxes visited per ray on
//! a site, instead of every element.
//!
//! Built once (O(n log n), median split on the longest axis), rebuilt when the
//! pointable elements change. Each leaf holds a few oriented boxes, which are
//! tested exactly, so the nearest hit is the nearest element, not the nearest
//! bounding box.

use bevy::math::{Mat3, Vec3};

/// An oriented box: centre, rotation (columns are the box axes), half extents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obb {
    pub center: Vec3,
    pub axes: Mat3,
    pub half: Vec3,
}

impl Obb {
    /// The axis-aligned box around it.
    pub fn aabb(&self) -> (Vec3, Vec3) {
        let abs = Mat3::from_cols(
            self.axes.x_axis.abs(),
            self.axes.y_axis.abs(),
            self.axes.z_axis.abs(),
        );
        let ext = abs * self.half;
        (self.center - ext, self.center + ext)
    }

    /// Distance along the ray to where it enters the box (0 if it starts inside).
    pub fn ray_hit(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        // Into the box's frame: the axes are orthonormal, so the inverse is the transpose.
        let inv = self.axes.transpose();
        let o = inv * (origin - self.center);
        let d = inv * dir;
        slab(o, d, -self.half, self.half, f32::INFINITY)
    }
}

/// Ray against an axis-aligned box; the entry distance if it hits within `max_t`.
fn slab(o: Vec3, d: Vec3, lo: Vec3, hi: Vec3, max_t: f32) -> Option<f32> {
    let mut t0 = 0.0f32;
    let mut t1 = max_t;
    for i in 0..3 {
        let (oi, di) = (o[i], d[i]);
        if di.abs() < 1e-12 {
            if oi < lo[i] || oi > hi[i] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / di;
        let (mut a, mut b) = ((lo[i] - oi) * inv, (hi[i] - oi) * inv);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        t0 = t0.max(a);
        t1 = t1.min(b);
        if t0 > t1 {
            return None;
        }
    }
    Some(t0)
}

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: first item and count; inner: left child index (right = left + 1), count 0.
    start: u32,
    count: u32,
}

const LEAF_SIZE: usize = 4;

/// The hierarchy; `T` is what a hit returns (an entity, an index).
#[derive(Clone, Debug)]
pub struct Bvh<T: Copy> {
    nodes: Vec<Node>,
    items: Vec<(Obb, T)>,
}

impl<T: Copy> Default for Bvh<T> {
    fn default() -> Self {
        Bvh {
            nodes: Vec::new(),
            items: Vec::new(),
        }
    }
}

impl<T: Copy> Bvh<T> {
    pub fn build(items: Vec<(Obb, T)>) -> Self {
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(items.len() * 2 / LEAF_SIZE + 1),
            items,
        };
        if bvh.items.is_empty() {
            return bvh;
        }
        bvh.nodes.push(Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            start: 0,
            count: 0,
        });
        let n = bvh.items.len();
        bvh.split(0, 0, n);
        bvh
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    fn split(&mut self, node: usize, start: usize, end: usize) {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for (obb, _) in &self.items[start..end] {
            let (a, b) = obb.aabb();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        self.nodes[node].lo = lo;
        self.nodes[node].hi = hi;
        if end - start <= LEAF_SIZE {
            self.nodes[node].start = start as u32;
            self.nodes[node].count = (end - start) as u32;
            return;
        }
        let ext = hi - lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (start + end) / 2;
        self.items[start..end].select_nth_unstable_by(mid - start, |a, b| {
            a.0.center[axis].total_cmp(&b.0.center[axis])
        });
        let left = self.nodes.len();
        self.nodes.push(Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            start: 0,
            count: 0,
        });
        self.nodes.push(Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            start: 0,
            count: 0,
        });
        self.nodes[node].start = left as u32;
        self.nodes[node].count = 0;
        self.split(left, start, mid);
        self.split(left + 1, mid, end);
    }

    /// The nearest item the ray hits within `max_t` for which `keep` is true, with
    /// the distance. `dir` must be normalised for the distance to be in metres.
    pub fn nearest(
        &self,
        origin: Vec3,
        dir: Vec3,
        max_t: f32,
        keep: impl Fn(&T) -> bool,
    ) -> Option<(T, f32)> {
        let mut best: Option<(T, f32)> = None;
        if self.nodes.is_empty() {
            return None;
        }
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = self.nodes[i as usize];
            let limit = best.map(|b| b.1).unwrap_or(max_t);
            if slab(origin, dir, node.lo, node.hi, limit).is_none() {
                continue;
            }
            if node.count > 0 {
                let s = node.start as usize;
                for (obb, t) in &self.items[s..s + node.count as usize] {
                    if let Some(d) = obb.ray_hit(origin, dir)
                        && d <= best.map(|b| b.1).unwrap_or(max_t)
                        && keep(t)
                    {
                        best = Some((*t, d));
                    }
                }
            } else {
                // Visit the nearer child first, so the far one is often pruned.
                let (l, r) = (node.start, node.start + 1);
                let hit = |i: u32| {
                    let n = &self.nodes[i as usize];
                    slab(origin, dir, n.lo, n.hi, limit)
                };
                let (dl, dr) = (hit(l), hit(r));
                match (dl, dr) {
                    (Some(a), Some(b)) if a <= b => {
                        stack.push(r);
                        stack.push(l);
                    }
                    (Some(_), Some(_)) => {
                        stack.push(l);
                        stack.push(r);
                    }
                    (Some(_), None) => stack.push(l),
                    (None, Some(_)) => stack.push(r),
                    (None, None) => {}
                }
            }
        }
        best
    }
}
