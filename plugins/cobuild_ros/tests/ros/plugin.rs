//! The Bevy side headless: joint states from the simulated robot move the
//! robot's joint entities, a job sent as a `RosCommand` comes back as
//! `RosJobEvent`s, and a robot that goes quiet is marked disconnected.

use std::time::{Duration, Instant};

use bevy::prelude::*;
use cobuild_robot::prelude::*;
use cobuild_robot::site::BUILT_IN_HOME;
use cobuild_ros::bridge::Command;
use cobuild_ros::prelude::*;
use cobuild_testkit::{Headless, HeadlessApp};

use crate::{SimThread, domain, settings, test_trajectory};

fn app(settings: RosSettings) -> HeadlessApp {
    Headless::new().with_assets().build_with(move |app| {
        app.add_plugins(RobotPlugin {
            settings: RobotSettings {
                spawn_on_startup: true,
                // Not where the simulated arm is: the joint states must move it.
                home: Some(vec![0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                ..default()
            },
        })
        .add_plugins(RosPlugin {
            settings,
            drive_robot: true,
        });
    })
}

/// The robot's link now.
fn link(h: &mut HeadlessApp) -> RosLink {
    let w = h.app.world_mut();
    let mut q = w.query::<&RosLink>();
    q.single(w).expect("the one robot has its link").clone()
}

/// The robot entity.
fn robot(h: &mut HeadlessApp) -> Entity {
    let w = h.app.world_mut();
    w.query_filtered::<Entity, With<RobotRoot>>().single(w).unwrap()
}

fn positions(h: &mut HeadlessApp) -> Vec<f64> {
    let w = h.app.world_mut();
    let mut roots = w.query::<&RobotRoot>();
    let joints = roots.single(w).unwrap().joints.clone();
    joints
        .iter()
        .map(|e| w.get::<JointState>(*e).unwrap().position)
        .collect()
}

fn step_until(
    h: &mut HeadlessApp,
    secs: f64,
    what: &str,
    mut done: impl FnMut(&mut HeadlessApp) -> bool,
) {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        h.step();
        if done(h) {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("timed out waiting for {what}: {:?}", link(h));
}

#[test]
fn joint_states_drive_the_robot_and_silence_marks_it_disconnected() {
    let d = domain();
    let sim = SimThread::start(settings(d), 4.0);
    let mut h = app(settings(d));
    step_until(&mut h, 10.0, "the robot to connect", |h| {
        link(h).is_connected()
    });
    // Joint states first, then the controller's action and vacuum service.
    step_until(&mut h, 15.0, "the controller", |h| {
        link(h).is_ready()
    });
    assert_eq!(link(&mut h).problem(), None);
    h.steps(3);
    let q = positions(&mut h);
    assert!(
        q.iter()
            .zip(BUILT_IN_HOME)
            .all(|(a, b)| (a - b).abs() < 1e-9),
        "{q:?}"
    );
    // A job through the plugin's messages.
    let tr = test_trajectory(1.0);
    let robot = robot(&mut h);
    h.send(RosCommand { robot, command: Command::Execute(cobuild_ros::convert::job(21, &tr)) });
    let mut events = Vec::new();
    step_until(&mut h, 30.0, "the job to end", |h| {
        events.extend(h.drain::<RosJobEvent>());
        events
            .iter()
            .any(|e| matches!(e.kind, RosJobEventKind::Finished(_)))
    });
    let last = events.last().unwrap();
    assert_eq!(last.id, 21);
    assert!(events.iter().all(|e| e.robot == robot), "each event names its robot");
    assert_eq!(last.kind, RosJobEventKind::Finished(JobEnd::Succeeded));
    assert!(
        events
            .iter()
            .any(|e| matches!(e.kind, RosJobEventKind::Progress(_)))
    );
    std::thread::sleep(Duration::from_millis(100));
    h.steps(2);
    let q = positions(&mut h);
    let end = tr.end().unwrap();
    assert!(
        q.iter().zip(end).all(|(a, b)| (a - b).abs() < 0.011),
        "{q:?} vs {end:?}"
    );
    let now = link(&mut h);
    assert!(now.received > 10 && now.dropped == 0, "{now:?}");
    assert!(now.latency.is_some_and(|l| (0.0..1.0).contains(&l)), "{now:?}");
    // The robot goes quiet: disconnected after stale_after (0.5 s).
    sim.kill();
    let t0 = Instant::now();
    step_until(&mut h, 5.0, "the robot to go stale", |h| {
        link(h).state == LinkState::Stale
    });
    assert!(
        t0.elapsed() >= Duration::from_millis(350),
        "{:?}",
        t0.elapsed()
    );
    let why = link(&mut h).problem().unwrap();
    assert!(
        why.starts_with("the robot is disconnected: no joint states on /joint_states for"),
        "{why}"
    );
    assert!(why.contains(&format!("ROS domain {d}")), "{why}");
}
