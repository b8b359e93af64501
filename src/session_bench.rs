//! `cobuild bench`: the latency the worker feels at each step of the
//! four-panel session, in the app's own plugins, headless (no rendering):
//! Send → the robot's reply (offline engine), Approve → the first motion of
//! the arm, release of push-to-talk → transcript (whisper on a 2 s command,
//! when the model is there), and the frame time of the app's systems
//! (p50 / p99) on the drywall lab and with 10,000 more elements in the scene.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use cobuild_dialogue::prelude::*;
use cobuild_pointer::{PickBox, Pointable, PointerPlugin, Role};
use cobuild_robot::prelude::*;
use cobuild_task::{Journal, TaskState};

use crate::StartError;
use crate::config::Config;

const SESSION: [(&str, &str); 4] = [
    ("501", "602"),
    ("502", "604"),
    ("504", "606"),
    ("503", "608"),
];

fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

struct Figures {
    reply: Vec<f64>,
    first_motion: Vec<f64>,
    frames: Vec<f64>,
}

fn app(config: &Config, extra: usize) -> Result<App, StartError> {
    let loaded = crate::load_site(config)?;
    let dir = std::env::temp_dir().join(format!("cobuild-bench-{}-{extra}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("journal.sqlite");
    let _ = std::fs::remove_file(&path);
    let journal = Journal::open(&path, &loaded.site)?;
    let state = TaskState::new(loaded.site.clone());
    let mut app = crate::headless::app(Some(Duration::from_secs_f64(1.0 / 60.0)));
    crate::headless::add_session(
        &mut app,
        state,
        loaded.bim,
        journal,
        crate::robot::robot_specs(config),
    );
    app.add_plugins(PointerPlugin::default());
    let mut app = crate::headless::ready(app);
    // More elements, pointable like the site's (the pointer index, the scene).
    let side = (extra as f64).sqrt().ceil() as usize;
    for i in 0..extra {
        let (x, z) = ((i % side) as f32 * 0.5, (i / side) as f32 * 0.5);
        app.world_mut().spawn((
            Transform::from_xyz(20.0 + x, 1.0, -20.0 - z),
            Pointable {
                id: format!("x{i}"),
                role: Role::Destination,
            },
            PickBox {
                half_extents: Vec3::splat(0.2),
            },
        ));
    }
    Ok(app)
}

/// The robot's turns so far, also while a reply is on the worker thread.
fn robot_turns(app: &App) -> usize {
    app.world().resource::<Dialogue>().robot_turns()
}

/// One frame, timed.
fn frame(app: &mut App, frames: &mut Vec<f64>) {
    let t = Instant::now();
    app.update();
    frames.push(t.elapsed().as_secs_f64());
}

fn run_session(config: &Config, extra: usize) -> Result<Figures, StartError> {
    let mut app = app(config, extra)?;
    let mut f = Figures {
        reply: Vec::new(),
        first_motion: Vec::new(),
        frames: Vec::new(),
    };
    for _ in 0..10 {
        app.update();
    }
    let timeout = |what: &str| StartError::Record(format!("bench: timed out waiting for {what}"));
    for (t, d) in SESSION {
        for text in [format!("install panel {t} on stud {d}"), "yes".to_string()] {
            let before = robot_turns(&app);
            let t0 = Instant::now();
            app.world_mut().write_message(SendMessage {
                text,
                selections: vec![],
            });
            while robot_turns(&app) == before {
                frame(&mut app, &mut f.frames);
                if t0.elapsed() > Duration::from_secs(10) {
                    return Err(timeout("a reply"));
                }
            }
            f.reply.push(t0.elapsed().as_secs_f64());
        }
        // The plan is made while the worker reads the reply.
        let t0 = Instant::now();
        while !cobuild_plugins::robot::any_job(app.world_mut(), |j| {
            j.ready().is_some_and(|(task, r)| task.target.as_str() == t && r.is_ok())
        }) {
            frame(&mut app, &mut f.frames);
            std::thread::sleep(Duration::from_millis(1));
            if t0.elapsed() > Duration::from_secs(60) {
                return Err(timeout("a plan"));
            }
        }
        let t0 = Instant::now();
        app.world_mut().write_message(ApproveRequested);
        loop {
            frame(&mut app, &mut f.frames);
            let mut q = app.world_mut().query::<&RobotMotion>();
            if q.iter(app.world()).any(|m| m.t > 0.0) {
                break;
            }
            if t0.elapsed() > Duration::from_secs(10) {
                return Err(timeout("the first motion"));
            }
        }
        f.first_motion.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        while !matches!(
            app.world().resource::<Dialogue>().approval,
            ApprovalState::Done { .. } | ApprovalState::Failed { .. }
        ) {
            frame(&mut app, &mut f.frames);
            if t0.elapsed() > Duration::from_secs(120) {
                return Err(timeout("the motion to end"));
            }
        }
    }
    Ok(f)
}

/// Release of push-to-talk → transcript for a 2 s command (jfk.wav's first
/// two seconds), through the worker thread; `None` without a model or the clip.
fn voice_latency(config: &Config) -> Option<(f64, String)> {
    use cobuild_voice::worker::{Job, Transcriber};
    let model = crate::voice::resolve_model(config).ok()?;
    let wav = crate::voice::sample_speech();
    let samples = crate::voice::read_wav(&wav).ok()?;
    let clip: Vec<f32> = samples.into_iter().take(32_000).collect();
    let t = Transcriber::spawn(model, crate::voice::recognizer_settings(config));
    t.wait_ready(Duration::from_secs(120)).ok()?;
    let mut times = Vec::new();
    for _ in 0..3 {
        t.submit(Job {
            samples: clip.clone(),
            ended: Instant::now(),
            prompt: String::new(),
            ids: Vec::new(),
        });
        let (_, latency) = t.wait_heard(Duration::from_secs(120)).ok()?;
        times.push(latency.as_secs_f64());
    }
    Some((pct(&mut times, 0.5), "a 2 s command, tiny.en".into()))
}

/// `cobuild bench`.
pub fn run(config: &Config, extra: usize) -> Result<ExitCode, StartError> {
    let ms = |v: f64| format!("{:.2} ms", v * 1e3);
    println!("the four-panel session, headless (no rendering), offline dialogue, local robot");
    for n in [0, extra] {
        let mut f = run_session(config, n)?;
        let scale = if n == 0 {
            "the drywall lab".to_string()
        } else {
            format!("the drywall lab + {n} elements")
        };
        println!("{scale}:");
        println!(
            "  Send → robot reply          p50 {:>9}  p99 {:>9}  ({} replies)",
            ms(pct(&mut f.reply, 0.5)),
            ms(pct(&mut f.reply, 0.99)),
            f.reply.len()
        );
        println!(
            "  Approve → first motion      p50 {:>9}  p99 {:>9}",
            ms(pct(&mut f.first_motion, 0.5)),
            ms(pct(&mut f.first_motion, 0.99))
        );
        println!(
            "  frame (the app's systems)   p50 {:>9}  p99 {:>9}  ({} frames)",
            ms(pct(&mut f.frames, 0.5)),
            ms(pct(&mut f.frames, 0.99)),
            f.frames.len()
        );
    }
    match voice_latency(config) {
        Some((t, what)) => println!(
            "release of push-to-talk → transcript: {} ({what}; see `cobuild voice bench`)",
            ms(t)
        ),
        None => println!(
            "release of push-to-talk → transcript: skipped (no whisper model or no fixture clip)"
        ),
    }
    Ok(ExitCode::SUCCESS)
}
