use std::time::{Duration, Instant};

use cobuild_dialogue::conversation::{Conversation, Verdict};
use cobuild_dialogue::llm::LlmSettings;
use cobuild_dialogue::prelude::*;
use bevy::prelude::Entity;
use cobuild_session::{
    InterruptCause, MotionStop, TargetAfter, SessionJournal, SessionPlugin, SiteTasks, TaskEnd,
};
use cobuild_task::{EventKind, Journal, Site, Task, TaskState};
use cobuild_testkit::{Headless, HeadlessApp};
use serde_json::json;

use crate::mock::{MockServer, Step, delta, finish, tool_delta};

/// The dialogue in a session on the drywall lab (its state and journal the
/// session's).
fn app(settings: DialogueSettings) -> HeadlessApp {
    app_on(TaskState::new(Site::drywall_lab()), settings)
}

/// The dialogue in a session on `state`.
fn app_on(state: TaskState, settings: DialogueSettings) -> HeadlessApp {
    let site = state.site().clone();
    let conv = Conversation::new(&site);
    let journal = Journal::in_memory(&site).unwrap();
    Headless::new().build_with(move |app| {
        app.add_plugins(SessionPlugin::new(state, journal))
            .add_plugins(DialoguePlugin { settings })
            .insert_resource(Dialogue::new(conv));
    })
}

/// A robot's report about `task`.
fn ended(task: &Task, end: TaskEnd) -> TaskEnded {
    TaskEnded { task: task.clone(), robot: None, end }
}

fn started(task: &Task) -> TaskStarted {
    TaskStarted { task: task.clone(), robot: Entity::PLACEHOLDER }
}

fn send(h: &mut HeadlessApp, text: &str, ids: &[&str]) {
    let selections = Selection::of_ids(h.resource::<SiteTasks>().site(), ids);
    h.send(SendMessage {
        text: text.into(),
        selections,
    });
}

/// What the robot reports, written as the site's jobs write it: in
/// `Update` after the dialogue has answered (so the dialogue hears it the
/// frame after), while the session installs a completed task in
/// `PostUpdate` of the same frame.
#[derive(bevy::prelude::Resource, Default)]
struct RobotReports(Vec<TaskEnded>);

fn report_as_the_jobs_do(mut reports: bevy::prelude::ResMut<RobotReports>, mut out: bevy::prelude::MessageWriter<TaskEnded>) {
    out.write_batch(reports.0.drain(..));
}

fn with_robot_reports(mut h: HeadlessApp) -> HeadlessApp {
    use bevy::prelude::IntoScheduleConfigs as _;
    h.app
        .init_resource::<RobotReports>()
        .add_systems(bevy::prelude::Update, report_as_the_jobs_do.after(DialogueSystems::Respond));
    h
}

/// Panel 501 on stud 602 proposed, confirmed, approved and started: the
/// robot is at work. `reply` steps until the robot has answered a message.
fn robot_at_work(h: &mut HeadlessApp, reply: fn(&mut HeadlessApp) -> Vec<RobotReplied>) -> Task {
    let task = Task { target: "501".into(), destination: "602".into() };
    send(h, "install this here", &["501", "602"]);
    let r = reply(h);
    assert!(matches!(&r[0].0.verdict, Some(Verdict::Confirm { .. })), "{:?}", r[0].0);
    send(h, "yes", &[]);
    assert_eq!(reply(h)[0].0.text, "OKAY!!!");
    h.send(ApproveRequested);
    h.step();
    assert_eq!(h.drain::<TaskApproved>(), [TaskApproved { task: task.clone(), robot: None }]);
    h.send(started(&task));
    h.step();
    assert!(matches!(h.resource::<Dialogue>().approval, ApprovalState::Executing { .. }));
    task
}

/// The robot reports the task done (frame N, after the dialogue's turn; the
/// session installs it at the end of N) and the worker's next message comes
/// in frame N+1: the conversation hears the end first, answers the message
/// on the state with the panel installed, and is not left "still
/// installing" (which, before, answered every turn after it until a restart).
fn the_next_message_after_a_report_is_answered(h: &mut HeadlessApp, reply: fn(&mut HeadlessApp) -> Vec<RobotReplied>) {
    let task = robot_at_work(h, reply);
    h.world_mut().resource_mut::<RobotReports>().0.push(ended(&task, TaskEnd::Completed));
    h.step();
    assert_eq!(
        h.resource::<SiteTasks>().state().installed_at("501").map(|d| d.to_string()),
        Some("602".into()),
        "the session installed it in frame N"
    );
    send(h, "panel 502 on stud 604", &[]);
    let first = reply(h);
    // A few frames on, asked again: the conversation is not stuck "still
    // installing" …
    h.steps(3);
    send(h, "panel 502 on stud 604", &[]);
    let again = reply(h);
    let confirm = Some(Verdict::Confirm { target: "502".into(), destination: "604".into() });
    assert_eq!(again[0].0.verdict, confirm, "a later message is told to wait: {}", again[0].0.text);
    // … nor was the message in the frame after the end told to wait.
    assert_eq!(first[0].0.verdict, confirm, "the message after the end is told to wait: {}", first[0].0.text);
    let d = h.resource::<Dialogue>();
    assert!(d.messages.iter().any(|m| m.text.contains("Done: panel 501")), "the end was heard");
    assert!(matches!(d.approval, ApprovalState::Proposed { .. }), "{:?}", d.approval);
    // The turns are checked on the site as the session has it: 501 is up.
    send(h, "panel 501 on stud 608", &[]);
    let r = reply(h);
    assert_eq!(r[0].0.verdict, Some(Verdict::Reject(cobuild_task::RejectionKind::AlreadyInstalled)), "{}", r[0].0.text);
    // And the task after it goes through to approval.
    send(h, "panel 502 on stud 604", &[]);
    assert_eq!(reply(h)[0].0.verdict, confirm);
    send(h, "yes", &[]);
    assert_eq!(reply(h)[0].0.text, "OKAY!!!");
    h.send(ApproveRequested);
    h.step();
    assert_eq!(h.drain::<TaskApproved>(), [TaskApproved { task: Task { target: "502".into(), destination: "604".into() }, robot: None }]);
    assert_eq!(h.resource::<SiteTasks>().state().installed_count(), 1);
}

fn replied_at_once(h: &mut HeadlessApp) -> Vec<RobotReplied> {
    h.step();
    h.drain::<RobotReplied>()
}

#[test]
fn a_message_in_the_frame_after_a_task_ends_is_answered_offline() {
    let mut h = with_robot_reports(app(DialogueSettings::default()));
    the_next_message_after_a_report_is_answered(&mut h, replied_at_once);
}

#[test]
fn a_message_in_the_frame_after_a_task_ends_is_answered_by_the_model() {
    use crate::mock::{completion, json_reply, task_call};
    let server = MockServer::start(vec![
        json_reply(completion("Panel 501 on stud 602. Is that correct?", Some(task_call("instruct", Some("501"), Some("602"))))),
        json_reply(completion("OKAY!!!", Some(task_call("confirm", None, None)))),
        // The answer to the message after the end takes a while: frames
        // pass with the reply in flight.
        Step::Slow(
            Duration::from_millis(600),
            Box::new(json_reply(completion(
                "Panel 502 on stud 604. Is that correct?",
                Some(task_call("instruct", Some("502"), Some("604"))),
            ))),
        ),
        json_reply(completion(
            "Panel 502 on stud 604. Is that correct?",
            Some(task_call("instruct", Some("502"), Some("604"))),
        )),
        json_reply(completion("Panel 501 on stud 608. Is that correct?", Some(task_call("instruct", Some("501"), Some("608"))))),
        json_reply(completion(
            "Panel 502 on stud 604. Is that correct?",
            Some(task_call("instruct", Some("502"), Some("604"))),
        )),
        json_reply(completion("OKAY!!!", Some(task_call("confirm", None, None)))),
    ]);
    let mut h = with_robot_reports(llm_app(&server));
    the_next_message_after_a_report_is_answered(&mut h, until_replied);
    assert_eq!(server.count(), 7, "every turn went to the model");
}

/// A message in the frame a sequence's step ends does not come between two
/// steps: the next step goes to the robot first, and the message is told to
/// wait for it (it does not cancel the rest of the sequence).
#[test]
fn a_message_in_the_frame_a_step_ends_leaves_the_sequence_running() {
    let mut h = with_robot_reports(app(DialogueSettings::default()));
    send(&mut h, "501 on 602, then 502 on 604", &[]);
    let r = replied_at_once(&mut h);
    assert!(matches!(r[0].0.verdict, Some(Verdict::ConfirmSequence { .. })), "{}", r[0].0.text);
    send(&mut h, "yes", &[]);
    assert_eq!(replied_at_once(&mut h)[0].0.text, "OKAY!!!");
    h.send(ApproveRequested);
    h.step();
    let first = Task { target: "501".into(), destination: "602".into() };
    assert_eq!(h.drain::<TaskApproved>(), [TaskApproved { task: first.clone(), robot: None }]);
    h.send(started(&first));
    h.step();
    h.world_mut().resource_mut::<RobotReports>().0.push(ended(&first, TaskEnd::Completed));
    h.step();
    send(&mut h, "panel 503 on stud 608", &[]);
    let r = replied_at_once(&mut h);
    let second = Task { target: "502".into(), destination: "604".into() };
    assert_eq!(h.drain::<TaskApproved>(), [TaskApproved { task: second, robot: None }], "the next step went");
    assert!(r[0].0.text.starts_with("I'm still installing panel 502 on stud 604"), "{}", r[0].0.text);
    let seq = h.resource::<Dialogue>().sequence.clone().expect("the sequence goes on");
    assert_eq!((seq.at, seq.approved, seq.paused), (1, true, false));
}

/// An approval names the robot the guard gave the task to — the one the
/// worker named, else the nearest that reaches — for the robots' jobs.
#[test]
fn an_approval_names_the_robot_it_is_for() {
    for (said, robot) in [("panel 502 on stud 604", "robot1"), ("robot two, panel 502 on stud 604", "robot2")] {
        let mut h = app_on(crate::robots::two_robots(), DialogueSettings::default());
        send(&mut h, said, &[]);
        h.step();
        send(&mut h, "yes", &[]);
        h.step();
        h.send(ApproveRequested);
        h.step();
        let approved = h.drain::<TaskApproved>();
        assert_eq!(
            approved,
            [TaskApproved {
                task: Task { target: "502".into(), destination: "604".into() },
                robot: Some(cobuild_session::RobotName(robot.into())),
            }],
            "{said}"
        );
    }
}

/// A headless app whose dialogue asks the scripted server.
fn llm_app(server: &MockServer) -> HeadlessApp {
    app(DialogueSettings {
        backend: Backend::OpenAi(LlmSettings {
            base_url: server.base_url.clone(),
            model: "mock".into(),
            ..Default::default()
        }),
        prompt: None,
        ..Default::default()
    })
}

/// Steps (with short real pauses, for the worker thread) until the robot
/// replies; its replies.
fn until_replied(h: &mut HeadlessApp) -> Vec<RobotReplied> {
    let start = Instant::now();
    let mut replies = Vec::new();
    while replies.is_empty() && start.elapsed() < Duration::from_secs(10) {
        h.step();
        replies.extend(h.drain::<RobotReplied>());
        std::thread::sleep(Duration::from_millis(5));
    }
    replies
}

#[test]
fn the_offline_flow_runs_frame_by_frame_to_an_approved_task() {
    let mut h = app(DialogueSettings::default());
    send(&mut h, "install this here", &["501", "602"]);
    h.step();
    let replies = h.drain::<RobotReplied>();
    assert_eq!(replies.len(), 1);
    assert_eq!(
        replies[0].0.verdict,
        Some(Verdict::Confirm {
            target: "501".into(),
            destination: "602".into()
        })
    );
    assert!(!h.resource::<Dialogue>().can_approve());

    // Approve before OKAY!!! does nothing.
    h.send(ApproveRequested);
    h.step();
    assert!(h.drain::<TaskApproved>().is_empty());

    send(&mut h, "yes", &[]);
    h.step();
    assert_eq!(h.drain::<RobotReplied>()[0].0.text, "OKAY!!!");
    assert!(h.resource::<Dialogue>().can_approve());
    h.send(ApproveRequested);
    h.step();
    let task = Task {
        target: "501".into(),
        destination: "602".into(),
    };
    assert_eq!(h.drain::<TaskApproved>(), [TaskApproved { task: task.clone(), robot: None }]);
    assert!(!h.resource::<Dialogue>().can_approve(), "approved once");

    h.send(started(&task));
    h.step();
    assert!(matches!(
        h.resource::<Dialogue>().approval,
        ApprovalState::Executing { .. }
    ));
    h.send(ended(&task, TaskEnd::Completed));
    h.step();
    let d = h.resource::<Dialogue>();
    assert!(matches!(d.approval, ApprovalState::Done { .. }));
    assert_eq!(
        h.resource::<SiteTasks>().state().installed_at("501").unwrap().as_str(),
        "602",
        "the session installed it"
    );
    assert!(d.messages.last().unwrap().text.contains("installed"));
    // The session journaled the lifecycle and every line of the conversation.
    let j = h.resource::<SessionJournal>();
    let kinds: Vec<EventKind> = j.events().unwrap().iter().map(|e| e.kind).collect();
    assert_eq!(kinds, [EventKind::Approved, EventKind::Started, EventKind::Completed]);
    let lines: Vec<String> = j.messages().unwrap().into_iter().map(|m| m.text).collect();
    let said: Vec<String> = d.messages.iter().map(|m| m.text.clone()).collect();
    assert_eq!(lines, said, "the journal has the conversation as it was said");
}

#[test]
fn the_llm_flow_streams_on_a_worker_thread_without_blocking_frames() {
    let server = MockServer::start(vec![Step::Stream(vec![
        delta("Panel 503 "),
        delta("on stud 608. Is that correct?"),
        tool_delta(
            0,
            Some("propose_task"),
            &json!({"intent": "instruct", "target": "503", "destination": "608"}).to_string(),
        ),
        finish("tool_calls"),
        "[DONE]".into(),
    ])]);
    let mut h = llm_app(&server);
    send(&mut h, "panel 503 to the rightmost area", &[]);
    h.step();
    assert!(
        h.resource::<Dialogue>().thinking(),
        "the reply is being made off the main thread"
    );
    assert_eq!(
        h.resource::<Dialogue>().messages.len(),
        1,
        "the worker's message shows at once"
    );
    let start = Instant::now();
    let mut deltas = Vec::new();
    let mut replies = Vec::new();
    while replies.is_empty() && start.elapsed() < Duration::from_secs(10) {
        h.step();
        deltas.extend(h.drain::<ReplyDelta>().into_iter().map(|d| d.0));
        replies.extend(h.drain::<RobotReplied>());
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(deltas.concat(), "Panel 503 on stud 608. Is that correct?");
    assert_eq!(replies.len(), 1);
    assert_eq!(
        replies[0].0.verdict,
        Some(Verdict::Confirm {
            target: "503".into(),
            destination: "608".into()
        })
    );
    let d = h.resource::<Dialogue>();
    assert!(!d.thinking() && d.streaming.is_none());
    assert_eq!(d.messages.len(), 2);
}

/// The robot's reports are heard the frame they come, also while the model
/// takes seconds over a reply (Bevy drops a message after two frames): the
/// task state knows at once, the conversation as soon as it is back, and the
/// guard then refuses the panel as installed.
#[test]
fn every_report_of_the_robot_is_heard_even_while_a_reply_is_in_flight() {
    use crate::mock::{completion, json_reply, slow_clarify, task_call};
    let server = MockServer::start(vec![
        slow_clarify(Duration::from_millis(1500)),
        json_reply(completion(
            "Panel 501 on stud 608. Is that correct?",
            Some(task_call("instruct", Some("501"), Some("608"))),
        )),
    ]);
    let mut h = llm_app(&server);
    send(&mut h, "what do we do next?", &[]);
    h.step();
    assert!(h.resource::<Dialogue>().thinking());
    let done = Task { target: "501".into(), destination: "602".into() };
    h.send(started(&done));
    h.send(ended(&done, TaskEnd::Completed));
    // Many frames pass while the model thinks.
    for _ in 0..20 {
        h.step();
    }
    let d = h.resource::<Dialogue>();
    assert!(d.thinking(), "still waiting for the slow server");
    assert_eq!(
        h.resource::<SiteTasks>().state().installed_at("501").map(|e| e.to_string()),
        Some("602".into()),
        "the session's task state knows at once"
    );
    let replies = until_replied(&mut h);
    assert_eq!(replies.len(), 1);
    assert_eq!(replies[0].0.text, "Which panel do you mean?", "the reply is the model's, not the note after it");
    let d = h.resource::<Dialogue>();
    assert!(d.conversation().is_some(), "back from the worker thread");
    assert!(d.messages.iter().any(|m| m.text.contains("Done: panel 501")), "the conversation heard it");
    // The model proposes the installed panel again: the guard says so.
    send(&mut h, "now put panel 501 on stud 608", &[]);
    let replies = until_replied(&mut h);
    assert_eq!(
        replies[0].0.verdict,
        Some(Verdict::Reject(cobuild_task::RejectionKind::AlreadyInstalled)),
        "{}",
        replies[0].0.text
    );
}

/// A task that fails, or that the worker stops, while the model takes seconds
/// over a reply: the conversation hears it once it is back, nothing is
/// installed, the journal says how it ended, and the panel may be asked for
/// again.
#[test]
fn a_task_that_fails_or_is_stopped_during_a_reply_is_heard_and_installs_nothing() {
    use crate::mock::{completion, json_reply, slow_clarify, task_call};
    let task = Task { target: "503".into(), destination: "608".into() };
    let ends = [
        (
            TaskEnd::Failed { cause: cobuild_session::FailCause::NoPlan("stud 608 is out of reach".into()), motion: None },
            EventKind::Failed,
            "stud 608 is out of reach",
        ),
        (
            TaskEnd::Interrupted {
                cause: InterruptCause::Worker,
                motion: MotionStop { during: Some("carry".into()), target: TargetAfter::Untouched },
            },
            EventKind::Interrupted,
            "interrupted: stopped by the worker during carry",
        ),
    ];
    for (end, kind, words) in ends {
        let server = MockServer::start(vec![
            slow_clarify(Duration::from_millis(1200)),
            json_reply(completion(
                "Panel 503 on stud 608. Is that correct?",
                Some(task_call("instruct", Some("503"), Some("608"))),
            )),
        ]);
        let mut h = llm_app(&server);
        send(&mut h, "what now?", &[]);
        h.step();
        assert!(h.resource::<Dialogue>().thinking());
        h.send(started(&task));
        h.send(ended(&task, end.clone()));
        for _ in 0..20 {
            h.step();
        }
        assert!(h.resource::<Dialogue>().thinking(), "still waiting for the slow server");
        assert_eq!(until_replied(&mut h).len(), 1);
        let d = h.resource::<Dialogue>();
        assert!(
            matches!(&d.approval, ApprovalState::Failed { task: t, reason } if *t == task && reason.contains(words)),
            "{:?}",
            d.approval
        );
        assert!(d.messages.iter().any(|m| m.text.contains(words)), "the conversation says why");
        assert_eq!(h.resource::<SiteTasks>().state().installed_count(), 0, "{end:?} installs nothing");
        let kinds: Vec<EventKind> = h.resource::<SessionJournal>().events().unwrap().iter().map(|e| e.kind).collect();
        assert_eq!(kinds, [EventKind::Started, kind]);
        // The panel is still free: asked for again, it is restated.
        send(&mut h, "panel 503 on stud 608", &[]);
        let replies = until_replied(&mut h);
        assert_eq!(
            replies[0].0.verdict,
            Some(Verdict::Confirm { target: "503".into(), destination: "608".into() }),
            "{}",
            replies[0].0.text
        );
    }
}

/// "Stop" acts the frame it comes, before it is answered: offline, and while
/// the model takes seconds over the turn before it (the stop is answered in
/// its turn, by the conversation, and never sent to the model).
#[test]
fn a_stop_is_sent_the_frame_it_comes_even_while_the_model_is_answering() {
    let mut h = app(DialogueSettings::default());
    send(&mut h, "install panel 501 on stud 602", &[]);
    h.step();
    assert!(h.drain::<StopRequested>().is_empty(), "an instruction stops nothing");
    send(&mut h, "stop!", &[]);
    h.step();
    assert_eq!(h.drain::<StopRequested>().len(), 1);
    assert_eq!(h.drain::<RobotReplied>().last().unwrap().0.text, "Stopping.");

    use crate::mock::slow_clarify;
    let server = MockServer::start(vec![slow_clarify(Duration::from_millis(1500))]);
    let mut h = llm_app(&server);
    send(&mut h, "what do we do next?", &[]);
    h.step();
    assert!(h.resource::<Dialogue>().thinking());
    send(&mut h, "Wait, wait!", &[]);
    h.step();
    assert!(h.resource::<Dialogue>().thinking(), "the model's reply is still to come");
    assert_eq!(h.drain::<StopRequested>().len(), 1, "the stop did not wait for the model");
    let mut replies = until_replied(&mut h);
    while replies.len() < 2 {
        let more = until_replied(&mut h);
        assert!(!more.is_empty(), "both turns are answered: {replies:?}");
        replies.extend(more);
    }
    let texts: Vec<&str> = replies.iter().map(|r| r.0.text.as_str()).collect();
    assert_eq!(texts, ["Which panel do you mean?", "Stopping."]);
    assert_eq!(server.count(), 1, "the stop was not sent to the model");
}

/// The session's facts reach the model's tools on the worker thread, and
/// what its answer was about is shown; offline, a question is answered the
/// frame it comes, from the same facts.
#[test]
fn the_sessions_facts_answer_questions_offline_and_through_the_models_tools() {
    use cobuild_dialogue::facts::{Doing, RobotActivity, SiteFacts};
    use cobuild_dialogue::ShowElements;
    let facts = SiteFacts {
        robots: vec![RobotActivity { robot: "robot1".into(), doing: Doing::Planning(Task { target: "503".into(), destination: "608".into() }) }],
        ..Default::default()
    };
    let mut h = app(DialogueSettings::default());
    h.app.insert_resource(facts.clone());
    send(&mut h, "what are you doing?", &[]);
    h.step();
    let replies = h.drain::<RobotReplied>();
    assert!(replies[0].0.text.contains("robot1 is planning panel 503 on stud 608"), "{:?}", replies[0].0.text);
    send(&mut h, "where is panel 504?", &[]);
    h.step();
    assert_eq!(h.drain::<ShowElements>(), [ShowElements(vec!["504".into()])]);

    let asked = serde_json::json!({"role": "assistant", "content": "", "tool_calls": [
        {"id": "call_1", "type": "function", "function": {"name": "robot_status", "arguments": "{}"}},
        {"id": "call_2", "type": "function", "function": {"name": "element", "arguments": "{\"id\": \"503\"}"}}
    ]});
    let server = MockServer::start(vec![
        crate::mock::json_reply(serde_json::json!({"choices": [{"index": 0, "message": asked, "finish_reason": "tool_calls"}]}).to_string()),
        crate::mock::json_reply(crate::mock::completion("robot1 is planning panel 503 on stud 608.", None)),
    ]);
    let mut h = llm_app(&server);
    h.app.insert_resource(facts);
    send(&mut h, "what is the robot doing?", &[]);
    let replies = until_replied(&mut h);
    assert_eq!(replies[0].0.verdict, Some(Verdict::Answer { shown: vec!["503".into()] }), "{:?}", replies[0].0.text);
    h.step();
    assert_eq!(h.drain::<ShowElements>(), [ShowElements(vec!["503".into()])]);
    let reqs = server.requests.lock().unwrap().clone();
    let status = reqs[1].body["messages"].as_array().unwrap().iter().find(|m| m["tool_call_id"] == "call_1").unwrap();
    let status: serde_json::Value = serde_json::from_str(status["content"].as_str().unwrap()).unwrap();
    assert_eq!(status["robots"][0]["doing"], "planning");
    assert_eq!(status["robots"][0]["task"], serde_json::json!(["503", "608"]));
}
