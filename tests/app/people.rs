//! People on the site in a whole session (speed and separation monitoring):
//! a scripted person beside the arm holds its task, it carries on once they
//! have gone and the worker resumes; `--person` from the command line.

use bevy::prelude::*;
use cobuild::desktop::AutoApprove;
use cobuild_dialogue::prelude::*;
use cobuild_robot::people::SafetyMonitor;
use cobuild_robot::person_script::PersonScript;
use cobuild_robot::prelude::*;
use cobuild_robot::separation::{SafetyState, StopCause};
use cobuild_task::{Journal, Site};

use crate::robot::{session, step_until};

/// The robot's entity and where its tool is now (site frame).
fn robot_and_tool(w: &mut World) -> (Entity, [f64; 3]) {
    let mut roots = w.query::<(Entity, &RobotRoot)>();
    let (e, root) = roots.single(w).unwrap();
    let q: Vec<f64> = root.joints.iter().map(|j| w.get::<JointState>(*j).unwrap().position).collect();
    let tool = root.kinematics.tool_pose(&q).translation.vector;
    (e, [tool.x, tool.y, tool.z])
}

fn motion_t(w: &World, robot: Entity) -> Option<f64> {
    w.get::<RobotMotion>(robot).map(|m| m.t)
}

/// Ana stands 0.6 m from the arm's tool as the task is approved: it starts
/// held (the motion at t = 0, the arm still), stays held while she is
/// there; three seconds on she has gone, and a second later the worker's
/// Resume (`--approve` stands for it) lets it carry on, its speed coming
/// back at 10 % a second, to the panel installed.
#[test]
fn a_person_beside_the_arm_holds_its_task_until_they_leave_and_it_is_resumed() {
    let dir = tempfile::tempdir().unwrap();
    let site = Site::drywall_lab();
    let mut h = session(Journal::open(&dir.path().join("j.sqlite"), &site).unwrap(), &["panel 502 to stud 602", "yes"]);
    h.steps(3);
    let (robot, [x, y, _]) = robot_and_tool(h.app.world_mut());
    let now = h.resource::<Time>().elapsed_secs_f64();
    let gone = now + 3.0;
    let script = format!("{now} ana {},{y},1.7\n{gone} ana {},{},1.7\n", x + 0.6, x + 0.6, y + 12.0);
    h.app.world_mut().insert_resource(PersonScript::parse(&script).unwrap());
    h.app.world_mut().insert_resource(AutoApprove);
    step_until(&mut h, "the approved task under way", |w| {
        matches!(w.resource::<Dialogue>().approval, ApprovalState::Executing { .. })
    });
    let state = |w: &World| w.get::<SafetyMonitor>(robot).unwrap().state().clone();
    assert_eq!(state(h.world()), SafetyState::Stopped(StopCause::Person("ana".into())));
    // The robot's line says why it waits, and for what.
    let line = crate::only_job(h.app.world_mut()).and_then(|(_, l)| l.0.clone()).unwrap_or_default();
    assert!(
        line.starts_with("Stopped: ana is ") && line.contains(" m from me; I need ") && line.ends_with("Resume once it is clear."),
        "{line}"
    );
    // Held while she is there.
    while h.resource::<Time>().elapsed_secs_f64() < gone {
        h.step();
        assert_eq!(motion_t(h.world(), robot), Some(0.0), "no motion while ana is beside it");
        assert!(matches!(h.resource::<Dialogue>().approval, ApprovalState::Executing { .. }));
    }
    // Gone: held for the second clear, then resumed and ramping up.
    let mut last = 0.0;
    let mut moved_at = None;
    step_until(&mut h, "the task to end", |w| {
        let m = w.get::<SafetyMonitor>(robot).unwrap();
        assert!(m.scale() - last <= 0.1 * 0.05 + 1e-9, "ramping up at 10 %/s at most");
        last = m.scale();
        let now = w.resource::<Time>().elapsed_secs_f64();
        if moved_at.is_none() && motion_t(w, robot).is_some_and(|t| t > 0.0) {
            moved_at = Some(now);
        }
        matches!(w.resource::<Dialogue>().approval, ApprovalState::Done { .. } | ApprovalState::Failed { .. })
    });
    let moved_at = moved_at.expect("it moved");
    let line = crate::only_job(h.app.world_mut()).and_then(|(_, l)| l.0.clone()).unwrap_or_default();
    assert!(line.contains("is installed on"), "back to its task's line, then done: {line}");
    assert!(moved_at >= gone + 1.0 - 1e-6, "resumed {:.2} s after she left: not before a second clear", moved_at - gone);
    assert!(matches!(h.resource::<Dialogue>().approval, ApprovalState::Done { .. }), "{:?}", h.resource::<Dialogue>().approval);
    // Each change once in the journal, with its figures and who resumed.
    let records = Journal::open(&dir.path().join("j.sqlite"), &site).unwrap().safety().unwrap();
    let states: Vec<&str> = records.iter().map(|r| r.state.as_str()).collect();
    // (The speed the ramp starts from rounds to 0 or 1 %.)
    assert!(
        states.len() == 3
            && states[0] == "STOPPED: person ana"
            && states[1].starts_with("SLOWED ")
            && states[1].ends_with(" % (ramping up)")
            && states[2] == "RUNNING",
        "{states:?}"
    );
    let stop = &records[0];
    assert_eq!(stop.robot, "robot");
    for part in ["person ana (script)", "C 0.85 m", "Z_d 0.10 m", "speed 0 %"] {
        assert!(stop.detail.contains(part), "{part:?} in {:?}", stop.detail);
    }
    let resumed = &records[1];
    assert!(resumed.detail.contains("resumed by the worker"), "{:?}", resumed.detail);
}

/// `--person` from the command line: a bad script is refused at start with
/// its file, line and what is wrong; a good one is played, and each change
/// of the robot's monitor is printed.
#[test]
fn a_person_script_from_the_command_line_is_played_and_a_bad_one_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("people.txt");
    std::fs::write(&bad, "0 ana 3,2,1.7\n1.5 ana 3;2;1.7\n").unwrap();
    let out = crate::cobuild().args(["--headless", "--person"]).arg(&bad).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("people.txt: line 2: \"3;2;1.7\" is not X,Y,Z in metres"), "{err}");

    let good = dir.path().join("far.txt");
    std::fs::write(&good, "# ana, far from the robot\n0 ana 3,9,1.7\n").unwrap();
    let out = crate::cobuild()
        .arg("--journal")
        .arg(dir.path().join("j.sqlite"))
        .args(["--headless", "--person"])
        .arg(&good)
        .args(["--say-at", "0.5:hello"])
        .output()
        .unwrap();
    let stdout = crate::stdout_of(&out);
    assert!(stdout.contains("safety: robot RUNNING"), "{stdout}");
    assert!(stdout.contains("worker> hello"), "{stdout}");
}

/// A session over ROS 2 against `cobuild robot-sim` (another process), the
/// controller's speed scaling input configured or not.
fn ros_session(domain: u16, scaling: bool, journal: Journal) -> cobuild_testkit::HeadlessApp {
    use cobuild_plugins::robot as app_robot;
    let state = cobuild_task::TaskState::new(Site::drywall_lab());
    let fixed = app_robot::static_obstacles(state.site(), None);
    let settings = cobuild_ros::RosSettings {
        domain_id: Some(domain),
        speed_scaling_topic: scaling.then(|| cobuild_ros::DEFAULT_SPEED_SCALING_TOPIC.into()),
        ..Default::default()
    };
    crate::robot::session_on(Some(settings), journal, state, None, fixed, &["panel 504 to stud 606", "yes"])
}

/// Ana steps beside the arm while the controller moves it: over the
/// controller's speed scaling input (as ros2_controllers' joint trajectory
/// controller takes it; `robot-sim` implements it) the motion pauses — the
/// task stays under way, the controller's clock stands still — and once she
/// has gone and the worker resumed, it carries on to the panel installed.
/// Without the input, the same stop cancels the goal: the task ends
/// "interrupted: a protective stop for ana".
#[test]
fn over_ros_2_a_person_pauses_the_controllers_motion_or_without_speed_scaling_cancels_it() {
    // Paused then resumed; paused then the worker's Stop; no speed scaling.
    for (scaling, stop_while_paused) in [(true, false), (true, true), (false, false)] {
        let d = crate::ros::domain();
        let _sim = crate::ros::Sim::start(d);
        let dir = tempfile::tempdir().unwrap();
        let site = Site::drywall_lab();
        let mut h = ros_session(d, scaling, Journal::open(&dir.path().join("j.sqlite"), &site).unwrap());
        crate::ros::until_connected(&mut h);
        h.app.world_mut().insert_resource(PersonScript::parse("0 ana 3,12,1.7\n").unwrap());
        h.app.world_mut().insert_resource(AutoApprove);
        step_until(&mut h, "the motion under way", |w| {
            w.query::<&RobotMotion>().iter(w).next().is_some_and(|m| m.external && m.t > 0.2)
        });
        let (robot, [x, y, _]) = robot_and_tool(h.app.world_mut());
        let now = h.resource::<Time>().elapsed_secs_f64();
        let near = format!("{now} ana {},{y},1.7\n", x + 0.6);
        h.app.world_mut().insert_resource(PersonScript::parse(&near).unwrap());
        step_until(&mut h, "the protective stop", |w| w.get::<SafetyMonitor>(robot).unwrap().state().is_stopped());
        if !scaling {
            step_until(&mut h, "the task to end", |w| {
                matches!(w.resource::<Dialogue>().approval, ApprovalState::Failed { .. } | ApprovalState::Done { .. })
            });
            match &h.resource::<Dialogue>().approval {
                ApprovalState::Failed { reason, .. } => {
                    assert!(reason.starts_with("interrupted: a protective stop for ana"), "{reason}")
                }
                other => panic!("canceled, not {other:?}"),
            }
            continue;
        }
        // Paused: once the last feedback is in (its clock still for 0.3 s of
        // wall time), the controller's clock stands still for a second more,
        // and the task is still under way.
        let (mut held, mut still_since) = (motion_t(h.world(), robot), std::time::Instant::now());
        while still_since.elapsed() < std::time::Duration::from_millis(300) {
            h.step();
            std::thread::sleep(std::time::Duration::from_millis(10));
            let t = motion_t(h.world(), robot);
            if t != held {
                (held, still_since) = (t, std::time::Instant::now());
            }
        }
        let held = held.expect("still under way");
        for _ in 0..40 {
            h.step();
            std::thread::sleep(std::time::Duration::from_millis(25));
        }
        assert!(matches!(h.resource::<Dialogue>().approval, ApprovalState::Executing { .. }));
        let t = motion_t(h.world(), robot).expect("still under way");
        assert!(t - held < 0.05, "paused: the controller's clock went from {held:.2} to {t:.2}");
        if stop_while_paused {
            // The worker's Stop: the goal is canceled with the arm where it
            // was paused (it does not go on at full speed before the cancel),
            // and the task ends stopped by the worker.
            let joints = |w: &mut World| -> Vec<f64> { w.query::<&JointState>().iter(w).map(|s| s.position).collect() };
            let before = joints(h.app.world_mut());
            h.send(StopRequested);
            step_until(&mut h, "the task to end", |w| {
                matches!(w.resource::<Dialogue>().approval, ApprovalState::Failed { .. } | ApprovalState::Done { .. })
            });
            for _ in 0..40 {
                h.step();
                std::thread::sleep(std::time::Duration::from_millis(25));
            }
            let after = joints(h.app.world_mut());
            assert!(before.iter().zip(&after).all(|(a, b)| (a - b).abs() < 1e-3), "the arm stayed: {before:?} → {after:?}");
            match &h.resource::<Dialogue>().approval {
                ApprovalState::Failed { reason, .. } => {
                    assert!(reason.starts_with("interrupted: stopped by the worker"), "{reason}")
                }
                other => panic!("stopped, not {other:?}"),
            }
            continue;
        }
        // She goes; a second later the worker's Resume; the motion goes on.
        let now = h.resource::<Time>().elapsed_secs_f64();
        h.app.world_mut().insert_resource(PersonScript::parse(&format!("{now} ana 3,12,1.7\n")).unwrap());
        step_until(&mut h, "the task to end", |w| {
            matches!(w.resource::<Dialogue>().approval, ApprovalState::Failed { .. } | ApprovalState::Done { .. })
        });
        assert!(matches!(h.resource::<Dialogue>().approval, ApprovalState::Done { .. }), "{:?}", h.resource::<Dialogue>().approval);
        let state = h.resource::<cobuild_plugins::scene::SiteTasks>().state().clone();
        assert_eq!(state.installed_at("504").map(|s| s.as_str()), Some("606"));
    }
}
