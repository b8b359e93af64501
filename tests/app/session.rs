use cobuild::desktop::{AutomationPlugin, ScriptedMessages};
use cobuild_dialogue::conversation::Conversation;
use cobuild_dialogue::prelude::*;
use cobuild_session::{SessionPlugin, SiteTasks};
use cobuild_task::{EventKind, Journal, Site, TaskState};
use cobuild_testkit::Headless;

#[test]
fn the_session_journals_an_approval_so_a_stop_before_completion_is_known() {
    // No robot plugin here: the approval is journaled and the task waits on the
    // robot. Closing the app then (a crash) leaves the task interrupted in the
    // journal, never installed. The robot's side is in robot.rs.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    let journal = Journal::open(&path, &site).unwrap();
    let conv = Conversation::new(&site);
    let lab = site.clone();
    let mut h = Headless::new().build_with(move |app| {
        app.add_plugins(SessionPlugin::new(TaskState::new(lab), journal))
            .add_plugins((DialoguePlugin::default(), AutomationPlugin))
            .insert_resource(Dialogue::new(conv))
            .insert_resource(ScriptedMessages(vec![
                "panel 504 to stud 606".into(),
                "yes".into(),
            ]));
    });
    h.steps(2);
    assert!(
        h.resource::<Dialogue>().can_approve(),
        "the scripted messages were answered"
    );
    h.send(ApproveRequested);
    h.steps(3);
    let d = h.resource::<Dialogue>();
    assert!(
        matches!(d.approval, ApprovalState::Approved { .. }),
        "{:?}",
        d.approval
    );
    assert_eq!(
        h.resource::<SiteTasks>().state().installed_count(),
        0,
        "nothing pretends to be installed"
    );
    drop(h);

    let mut journal = Journal::open(&path, &site).unwrap();
    let kinds: Vec<EventKind> = journal.events().unwrap().iter().map(|e| e.kind).collect();
    assert_eq!(kinds, [EventKind::Approved]);
    let saved = journal.messages().unwrap();
    assert_eq!(
        saved.len(),
        5,
        "worker, robot, worker, OKAY!!!, approved: {saved:?}"
    );
    assert_eq!(saved[3].text, "OKAY!!!");
    let recovered = journal.recover(&site).unwrap();
    assert_eq!(recovered.interrupted.len(), 1, "the approved task is known as unfinished");
    assert_eq!(recovered.state.installed_count(), 0);
}

/// The session core's promise: a task that ends while the language model
/// takes seconds over a reply is known at once to the session (the status
/// line counts from it, the planner plans on it), and to the conversation as
/// soon as the reply is in — stopped, failed or completed. Here the tasks are
/// approved outside the conversation (as a second worker's approval would
/// be), so the model is asked while the robot works.
#[test]
fn tasks_that_end_while_the_model_answers_are_known_to_the_session_the_planner_and_the_conversation() {
    use std::time::Duration;

    use cobuild_plugins::CobuildPlugins;
    use cobuild_plugins::robot as app_robot;
    use cobuild_dialogue::conversation::Verdict;
    use cobuild_dialogue::llm::LlmSettings;
    use cobuild_robot::prelude::Phase;
    use cobuild_session::SessionJournal;
    use cobuild_task::{RejectionKind, Task};
    use cobuild_testkit::mock_llm::{MockServer, completion, json_reply, slow_clarify, task_call};

    use crate::robot::{step_until, until_phase};

    let slow = || slow_clarify(Duration::from_secs(6));
    let server = MockServer::start(vec![
        slow(),
        slow(),
        slow(),
        json_reply(completion("Panel 504 on stud 608. Is that correct?", Some(task_call("instruct", Some("504"), Some("608"))))),
    ]);
    let site = Site::drywall_lab();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let journal = Journal::open(&path, &site).unwrap();
    let fixed = app_robot::static_obstacles(&site, None);
    let dialogue = cobuild_dialogue::DialogueSettings {
        backend: Backend::OpenAi(LlmSettings { base_url: server.base_url.clone(), model: "mock".into(), ..Default::default() }),
        prompt: None,
        ..Default::default()
    };
    let mut h = Headless::new().with_assets().frame(Duration::from_millis(50)).build_with(move |app| {
        app.add_plugins(CobuildPlugins {
            dialogue,
            obstacles: Some(fixed),
            ..CobuildPlugins::new(TaskState::new(site), None, journal)
        });
    });
    let ask = |h: &mut cobuild_testkit::HeadlessApp| {
        h.send(SendMessage { text: "what is next?".into(), selections: vec![] });
        h.steps(2);
        assert!(h.resource::<Dialogue>().thinking(), "the model is answering");
    };
    let reply_in = |h: &mut cobuild_testkit::HeadlessApp| {
        step_until(h, "the model's reply", |w| !w.resource::<Dialogue>().thinking());
    };
    let approval = |h: &cobuild_testkit::HeadlessApp| h.resource::<Dialogue>().approval.clone();
    let installed = |h: &cobuild_testkit::HeadlessApp| h.resource::<SiteTasks>().state().installed_count();
    let task = |t: &str, d: &str| Task { target: t.into(), destination: d.into() };

    // 1. Stopped during a reply: the gripper holds panel 504.
    h.send(TaskApproved { task: task("504", "606"), robot: None });
    until_phase(&mut h, Phase::Carry);
    ask(&mut h);
    h.send(StopRequested);
    step_until(&mut h, "the stop", |w| !app_robot::any_job(w, |j| j.executing().is_some()));
    assert!(h.resource::<Dialogue>().thinking(), "the stop came during the reply");
    assert_eq!(installed(&h), 0);
    reply_in(&mut h);
    let why = |a: ApprovalState| match a {
        ApprovalState::Failed { reason, .. } => reason,
        other => panic!("not failed: {other:?}"),
    };
    let reason = why(approval(&h));
    assert!(reason.starts_with("interrupted: stopped by the worker during carry"), "{reason}");
    assert!(reason.contains("still holds panel 504"), "{reason}");

    // 2. Failed during a reply: the planner, on the session's state and the
    //    robot's hold, refuses another panel.
    ask(&mut h);
    h.send(TaskApproved { task: task("501", "602"), robot: None });
    step_until(&mut h, "the refusal", |w| {
        w.resource::<SessionJournal>().events().unwrap().last().is_some_and(|e| e.kind == EventKind::Failed)
    });
    assert!(h.resource::<Dialogue>().thinking(), "the failure came during the reply");
    reply_in(&mut h);
    let reason = why(approval(&h));
    assert!(reason.contains("the gripper still holds panel 504"), "{reason}");

    // 3. Completed during a reply: the robot carries on from where it stopped.
    h.send(TaskApproved { task: task("504", "606"), robot: None });
    step_until(&mut h, "the start", |w| app_robot::any_job(w, |j| j.executing().is_some()));
    ask(&mut h);
    step_until(&mut h, "the panel installed", |w| w.resource::<SiteTasks>().state().installed_count() == 1);
    assert!(h.resource::<Dialogue>().thinking(), "it ended during the reply");
    assert_eq!(h.resource::<SiteTasks>().state().installed_at("504").map(|d| d.as_str()), Some("606"));
    reply_in(&mut h);
    assert!(matches!(approval(&h), ApprovalState::Done { .. }), "{:?}", approval(&h));
    assert!(h.resource::<Dialogue>().messages.iter().any(|m| m.text.contains("Done: panel 504")));
    // Asked for again, the guard refuses it as installed; nothing is planned.
    h.send(SendMessage { text: "now panel 504 on stud 608".into(), selections: vec![] });
    h.steps(2);
    reply_in(&mut h);
    let last = h.resource::<Dialogue>().messages.last().cloned().unwrap();
    assert_eq!(last.verdict, Some(Verdict::Reject(RejectionKind::AlreadyInstalled)), "{}", last.text);
    h.steps(3);
    assert!(!app_robot::any_job(h.app.world_mut(), |j| j.is_planning() || j.ready().is_some_and(|(t, _)| t.target.as_str() == "504")));
    let kinds: Vec<EventKind> = h.resource::<SessionJournal>().events().unwrap().iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [
            EventKind::Approved,
            EventKind::Started,
            EventKind::Interrupted,
            EventKind::Approved,
            EventKind::Failed,
            EventKind::Approved,
            EventKind::Started,
            EventKind::Completed
        ]
    );
}

/// In VR play mode (`SayAfterPointing`) the `--say` messages wait for the
/// first selection (a hand's, the mouse's, `--select`'s; a deselection is
/// none), or for the VR session to be over (the desktop goes on without a
/// headset: ended, or failed to start).
#[test]
fn in_vr_the_scripted_messages_wait_for_the_first_selection_with_a_hand() {
    use cobuild::desktop::automation::SayAfterPointing;
    use cobuild_pointer::{PointerSource, Selected};
    use cobuild_task::Role;
    use cobuild_xr::XrPresence;

    let run = |presence: XrPresence| {
        let site = Site::drywall_lab();
        let journal = Journal::in_memory(&site).unwrap();
        let conv = Conversation::new(&site);
        Headless::new().build_with(move |app| {
            app.add_plugins(SessionPlugin::new(TaskState::new(site), journal))
                .add_plugins((DialoguePlugin::default(), AutomationPlugin))
                .add_message::<Selected>()
                .insert_resource(Dialogue::new(conv))
                .insert_resource(SayAfterPointing::default())
                .insert_resource(presence)
                .insert_resource(ScriptedMessages(vec!["panel 504 to stud 606".into(), "yes".into()]));
        })
    };
    let selected = |pointer, selected| Selected {
        entity: bevy::prelude::Entity::PLACEHOLDER,
        element_id: "504".into(),
        role: Role::Target,
        pointer,
        selected,
    };
    for pointer in [PointerSource::RightHand, PointerSource::Mouse] {
        let mut h = run(XrPresence::Focused);
        h.steps(5);
        assert_eq!(h.resource::<Dialogue>().robot_turns(), 0, "a message went before anything was pointed at");
        h.send(selected(pointer, false)).steps(5);
        assert_eq!(h.resource::<Dialogue>().robot_turns(), 0, "a deselection let a message go");
        h.send(selected(pointer, true)).steps(5);
        assert_eq!(h.resource::<Dialogue>().robot_turns(), 2, "the messages did not go after {pointer:?}'s selection");
        assert!(h.resource::<Dialogue>().can_approve());
    }

    // The session over, or never started, nothing to point with: they go.
    for presence in [XrPresence::Ended, XrPresence::Unavailable("no runtime".into())] {
        let mut h = run(presence);
        h.steps(5);
        assert_eq!(h.resource::<Dialogue>().robot_turns(), 2);
    }
}
