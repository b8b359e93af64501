//! Benchmarks of `cobuild_task` (`cargo bench -p cobuild_task`): the guard on a
//! site of 10,000 targets × 10,000 destinations, and a journal append with its
//! fsync. Prints figures; asserts nothing about time (these machines are shared).

use std::hint::black_box;
use std::time::{Duration, Instant};

use cobuild_task::{
    DestinationSpec, ElementId, EventKind, Journal, Site, SiteSpec, TargetSpec, Task, TaskRequest,
    TaskState,
};

fn site(n: usize) -> Site {
    let size = |i: usize| if i % 2 == 0 { "4x8" } else { "4x4" }.to_owned();
    Site::from_spec(SiteSpec {
        name: format!("bench-{n}"),
        left_to_right: [1.0, 0.0, 0.0],
        targets: (0..n)
            .map(|i| TargetSpec {
                id: ElementId(format!("{}", 100_000 + i)),
                name: String::new(),
                size: size(i),
                dimensions: [1.2, 2.4, 0.0127],
                position: [i as f64, -2.0, 0.0],
                rotation: [0.0, 0.0, 0.0, 1.0],
                mass_kg: None,
            })
            .collect(),
        destinations: (0..n)
            .map(|i| DestinationSpec {
                id: ElementId(format!("{}", 200_000 + i)),
                name: String::new(),
                accepts: vec![size(i)],
                area: None,
                position: [i as f64 * 0.6, 0.0, 0.0],
                rotation: [0.0, 0.0, 0.0, 1.0],
            })
            .collect(),
    })
    .unwrap()
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    sorted[((sorted.len() as f64 - 1.0) * p).round() as usize]
}

fn report(name: &str, mut samples: Vec<Duration>) {
    samples.sort();
    let mean = samples.iter().sum::<Duration>() / samples.len() as u32;
    println!(
        "{name:<48} n={:<6} mean {:>10.2?}  p50 {:>10.2?}  p99 {:>10.2?}",
        samples.len(),
        mean,
        percentile(&samples, 0.5),
        percentile(&samples, 0.99)
    );
}

fn main() {
    let n = 10_000;
    let t0 = Instant::now();
    let site = site(n);
    println!(
        "built a site of {n} targets x {n} destinations in {:?}",
        t0.elapsed()
    );
    let mut state = TaskState::new(site.clone());
    // Half the wall done, so the guard sees both free and installed elements.
    for i in (0..n).step_by(2) {
        let t = &site.targets()[i];
        let d = state.free_destinations_for(&t.size).next().unwrap().clone();
        state
            .install(&Task {
                target: t.id.clone(),
                destination: d,
            })
            .unwrap();
    }
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng % n as u64) as usize
    };
    let requests: Vec<TaskRequest> = (0..20_000)
        .map(|_| {
            TaskRequest::new(
                site.targets()[next()].id.clone(),
                site.destinations()[next()].id.clone(),
            )
        })
        .collect();
    let mut samples = Vec::with_capacity(requests.len());
    let (mut ok, mut rejected) = (0, 0);
    for r in &requests {
        let t = Instant::now();
        match black_box(state.propose(black_box(r))) {
            Ok(_) => ok += 1,
            Err(_) => rejected += 1,
        }
        samples.push(t.elapsed());
    }
    report(
        &format!("propose, random pairs ({ok} ok, {rejected} rejected)"),
        samples,
    );

    let dir = std::env::temp_dir().join(format!("cobuild-bench-{}", std::process::id()));
    let path = dir.join("journal.sqlite");
    let mut journal = Journal::open(&path, &site).unwrap();
    let mut samples = Vec::new();
    for i in 0..300 {
        let task = Task {
            target: site.targets()[i].id.clone(),
            destination: site.destinations()[i].id.clone(),
        };
        let t = Instant::now();
        journal.append(EventKind::Approved, &task, "bench").unwrap();
        samples.push(t.elapsed());
    }
    report(
        &format!("journal append + fsync ({})", dir.display()),
        samples,
    );
    let t = Instant::now();
    let rec = journal.recover(&site).unwrap();
    println!(
        "journal recover of 300 events: {:?} ({} interrupted)",
        t.elapsed(),
        rec.interrupted.len()
    );
    drop(journal);
    std::fs::remove_dir_all(&dir).ok();
}
