//! `cobuild ros bench`: how long a joint state takes from `cobuild robot-sim`
//! (a child process, publishing at 100 Hz, then at 1 kHz) to the robot's
//! joint entities in a Bevy app framed at 60 Hz, and what the bridge costs:
//! the app's CPU with the bridge, next to the same app without it, in the
//! same run.

use std::process::{Child, ExitCode, Stdio};
use std::time::{Duration, Instant};

use bevy::prelude::*;
use cobuild_robot::prelude::*;
use cobuild_ros::{RosLink, RosPlugin, RosSettings};

use crate::StartError;

/// CPU seconds this process has used (user + system).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which may contain spaces, in parentheses).
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // utime, stime are fields 14 and 15 (1-based) = 11 and 12 after the ')'.
    (ticks(11) + ticks(12)) / 100.0
}

fn app(ros: Option<RosSettings>) -> App {
    let mut app = crate::headless::app(None);
    app.add_plugins(RobotPlugin {
        settings: RobotSettings {
            spawn_on_startup: true,
            ..default()
        },
    });
    if let Some(settings) = ros {
        app.add_plugins(RosPlugin {
            settings,
            drive_robot: true,
        });
    }
    crate::headless::ready(app)
}

/// The link of the bench's one robot (none before the bridge made it).
fn link(app: &mut App) -> Option<RosLink> {
    let mut q = app.world_mut().query::<&RosLink>();
    q.single(app.world()).ok().cloned()
}

struct Sim(Child);

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Frames at 60 Hz for `secs`; the CPU used and, with the bridge, the
/// latencies of every state applied (stamp → bridge, stamp → entities).
fn run_frames(app: &mut App, secs: f64) -> (f64, Vec<f64>, Vec<f64>, u64) {
    let frame = Duration::from_secs_f64(1.0 / 60.0);
    let (cpu0, t0) = (cpu_seconds(), Instant::now());
    let mut transport = Vec::new();
    let mut applied = Vec::new();
    let mut last_received = 0;
    let mut next = Instant::now();
    while t0.elapsed().as_secs_f64() < secs {
        app.update();
        if let Some(link) = link(app)
            && link.received != last_received
        {
            last_received = link.received;
            transport.extend(link.transport_latency);
            applied.extend(link.latency);
        }
        next += frame;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let cpu = (cpu_seconds() - cpu0) / t0.elapsed().as_secs_f64();
    let received = link(app).map_or(0, |l| l.received);
    (cpu, transport, applied, received)
}

/// `cobuild ros bench`.
pub fn run(seconds: f64, domain: u16) -> Result<ExitCode, StartError> {
    let exe = std::env::current_exe()
        .map_err(|source| StartError::SpawnSim { exe: "cobuild".into(), source })?;
    println!(
        "joint states from `cobuild robot-sim` to the robot's entities, app framed at 60 Hz, {seconds} s each"
    );
    println!(
        "{:>7}  {:>9}  {:>11}  {:>11}  {:>11}  {:>11}  {:>9}  {:>9}",
        "rate", "received", "DDS p50", "DDS p99", "entity p50", "entity p99", "CPU app", "+bridge"
    );
    for (i, rate) in [100u32, 1000].into_iter().enumerate() {
        let d = domain + i as u16;
        let sim = Sim(std::process::Command::new(&exe)
            .args([
                "robot-sim",
                "--domain-id",
                &d.to_string(),
                "--rate",
                &rate.to_string(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|source| StartError::SpawnSim { exe: exe.clone(), source })?);
        // Baseline: the same app, no bridge.
        let mut plain = app(None);
        let (cpu_plain, ..) = run_frames(&mut plain, seconds);
        drop(plain);
        let settings = RosSettings {
            domain_id: Some(d),
            ..Default::default()
        };
        let mut with = app(Some(settings));
        let t = Instant::now();
        while !link(&mut with).is_some_and(|l| l.is_connected()) {
            if t.elapsed() > Duration::from_secs(20) {
                return Err(StartError::Ros(format!(
                    "no joint states from robot-sim on domain {d} in 20 s"
                )));
            }
            with.update();
            std::thread::sleep(Duration::from_millis(5));
        }
        let r0 = link(&mut with).map_or(0, |l| l.received);
        let (cpu_with, mut transport, mut applied, received) = run_frames(&mut with, seconds);
        let ms = |v: f64| format!("{:.2} ms", v * 1e3);
        println!(
            "{:>5} Hz  {:>9}  {:>11}  {:>11}  {:>11}  {:>11}  {:>8.1}%  {:>8.1}%",
            rate,
            received - r0,
            ms(percentile(&mut transport, 0.5)),
            ms(percentile(&mut transport, 0.99)),
            ms(percentile(&mut applied, 0.5)),
            ms(percentile(&mut applied, 0.99)),
            cpu_plain * 100.0,
            (cpu_with - cpu_plain) * 100.0
        );
        drop(with);
        drop(sim);
    }
    println!(
        "(DDS: publish stamp → the bridge thread; entity: publish stamp → the joint entities, incl. the wait for the next frame; CPU in % of one core, the bridge's = with − without)"
    );
    Ok(ExitCode::SUCCESS)
}
