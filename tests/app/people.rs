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
