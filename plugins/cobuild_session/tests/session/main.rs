//! The session core: the one task state, the lifecycle's journal, the causes' words.

use bevy::prelude::*;
use cobuild_session::prelude::*;
use cobuild_task::{EventKind, Journal, Site, Task, TaskState};
use cobuild_testkit::{Headless, HeadlessApp};

fn task(t: &str, d: &str) -> Task {
    Task { target: t.into(), destination: d.into() }
}

fn session(journal: Journal) -> HeadlessApp {
    let site = Site::drywall_lab();
    Headless::new().build_with(move |app| {
        app.add_plugins(SessionPlugin::new(TaskState::new(site), journal));
    })
}

fn ended(t: &Task, robot: Entity, end: TaskEnd) -> TaskEnded {
    TaskEnded { task: t.clone(), robot: Some(robot), end }
}

#[test]
fn a_completed_task_is_installed_once_in_the_sessions_state_the_frame_it_ends() {
    let site = Site::drywall_lab();
    let mut h = session(Journal::in_memory(&site).unwrap());
    let robot = h.app.world_mut().spawn_empty().id();
    let t = task("501", "602");
    h.send(ended(&t, robot, TaskEnd::Completed));
    h.step();
    assert_eq!(h.resource::<SiteTasks>().state().installed_at("501").map(|d| d.as_str()), Some("602"));
    // Reported again (a replayed message): the state refuses it, nothing changes.
    h.send(ended(&t, robot, TaskEnd::Completed));
    h.step();
    assert_eq!(h.resource::<SiteTasks>().state().installed_count(), 1);
    // A failed task installs nothing.
    let other = task("502", "604");
    h.send(ended(&other, robot, TaskEnd::Failed { cause: FailCause::NoPlan("no".into()), motion: None }));
    h.step();
    assert_eq!(h.resource::<SiteTasks>().state().installed_at("502"), None);
}

#[test]
fn the_journal_kind_of_each_end_follows_from_its_type_and_recovery_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    let mut h = session(Journal::open(&path, &site).unwrap());
    let robot = h.app.world_mut().spawn_empty().id();
    let stop = MotionStop { during: Some("carry".into()), target: TargetAfter::Held };
    let cases = [
        (task("501", "602"), TaskEnd::Completed, EventKind::Completed),
        (
            task("502", "604"),
            TaskEnd::Failed { cause: FailCause::Controller("joint 3 over its limit".into()), motion: Some(stop.clone()) },
            EventKind::Failed,
        ),
        (
            task("503", "606"),
            TaskEnd::Interrupted { cause: InterruptCause::RobotLost("no feedback for 2 s".into()), motion: stop },
            EventKind::Interrupted,
        ),
    ];
    for (t, end, _) in &cases {
        h.send(TaskApproved { task: t.clone(), robot: None });
        h.send(TaskStarted { task: t.clone(), robot });
        h.step();
        h.send(ended(t, robot, end.clone()));
        h.step();
    }
    h.send(TranscriptLine { at_ms: 1, speaker: "worker".into(), text: "panel 501 on 602".into(), meta: "{}".into() });
    h.step();
    let events = h.resource::<SessionJournal>().events().unwrap();
    let kinds: Vec<EventKind> = events.iter().map(|e| e.kind).collect();
    let mut want = Vec::new();
    for (_, _, k) in &cases {
        want.extend([EventKind::Approved, EventKind::Started, *k]);
    }
    assert_eq!(kinds, want);
    assert_eq!(events[5].detail, "the robot could not do it: joint 3 over its limit during carry; the gripper still holds panel 502");
    assert_eq!(events[8].detail, "interrupted: the robot was lost (no feedback for 2 s) during carry; the gripper still holds panel 503");
    assert_eq!(h.resource::<SessionJournal>().messages().unwrap()[0].text, "panel 501 on 602");
    drop(h);
    // A restart comes back with what the session had.
    let recovered = Journal::open(&path, &site).unwrap().recover(&site).unwrap();
    assert_eq!(recovered.state.installed_count(), 1);
    assert_eq!(recovered.state.installed_at("501").map(|d| d.as_str()), Some("602"));
}

#[test]
fn each_cause_is_said_in_words_naming_the_panel() {
    let t = task("504", "606");
    let drywall = cobuild_task::Trade::drywall();
    let said = |end: TaskEnd| end.reason(&t, &drywall).unwrap();
    assert_eq!(TaskEnd::Completed.reason(&t, &drywall), None);
    assert_eq!(
        said(TaskEnd::Failed { cause: FailCause::CantStart("the ROS bridge is not running".into()), motion: None }),
        "the robot can't start: the ROS bridge is not running"
    );
    assert_eq!(
        said(TaskEnd::Failed { cause: FailCause::NoRobot("no robot is in the scene".into()), motion: None }),
        "no robot is in the scene"
    );
    let worker = |panel| TaskEnd::Interrupted {
        cause: InterruptCause::Worker,
        motion: MotionStop { during: Some("retreat".into()), target: panel },
    };
    assert_eq!(said(worker(TargetAfter::Untouched)), "interrupted: stopped by the worker during retreat");
    assert_eq!(
        said(worker(TargetAfter::LetGo)),
        "interrupted: stopped by the worker during retreat; panel 504 was already let go at 606 — check it \
         by hand before going on"
    );
    assert!(worker(TargetAfter::Held).holding() && worker(TargetAfter::Held).stopped_by_worker());
    assert_eq!(
        said(TaskEnd::Interrupted { cause: InterruptCause::ControllerCanceled, motion: MotionStop::default() }),
        "interrupted: the controller canceled the motion during the motion"
    );
}

/// Where the panel is left is said in the site's trade's nouns.
#[test]
fn a_stopped_tasks_reason_names_the_trades_target() {
    let t = task("804", "703");
    let tiles = cobuild_task::Trade::from_toml_str(
        "name = \"ceiling\"\n[target]\nnoun = \"tile\"\nplural = \"tiles\"\n[destination]\nnoun = \"cell\"\nplural = \"cells\"\n",
        "t.toml",
    )
    .unwrap();
    let held = TaskEnd::Interrupted {
        cause: InterruptCause::Worker,
        motion: MotionStop { during: Some("carry".into()), target: TargetAfter::Held },
    };
    assert_eq!(held.reason(&t, &tiles).unwrap(), "interrupted: stopped by the worker during carry; the gripper still holds tile 804");
    let let_go = TaskEnd::Interrupted {
        cause: InterruptCause::Worker,
        motion: MotionStop { during: Some("retreat".into()), target: TargetAfter::LetGo },
    };
    assert!(let_go.reason(&t, &tiles).unwrap().contains("tile 804 was already let go at 703"));
}
