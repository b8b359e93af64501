use std::time::{Duration, Instant};

use cobuild_dialogue::conversation::{Conversation, Verdict};
use cobuild_dialogue::llm::LlmSettings;
use cobuild_dialogue::prelude::*;
use cobuild_task::{Site, Task, TaskState};
use cobuild_testkit::{Headless, HeadlessApp};
use serde_json::json;

use crate::mock::{MockServer, Step, delta, finish, tool_delta};

fn app(settings: DialogueSettings) -> HeadlessApp {
    let conv = Conversation::new(TaskState::new(Site::drywall_lab()));
    Headless::new().build_with(move |app| {
        app.add_plugins(DialoguePlugin { settings })
            .insert_resource(Dialogue::new(conv));
    })
}

fn send(h: &mut HeadlessApp, text: &str, ids: &[&str]) {
    let selections = h
        .resource::<Dialogue>()
        .conversation()
        .unwrap()
        .selections_for(ids);
    h.send(SendMessage {
        text: text.into(),
        selections,
    });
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
    assert_eq!(h.drain::<TaskApproved>(), [TaskApproved(task.clone())]);
    assert!(!h.resource::<Dialogue>().can_approve(), "approved once");

    h.send(TaskStarted(task.clone()));
    h.step();
    assert!(matches!(
        h.resource::<Dialogue>().approval,
        ApprovalState::Executing { .. }
    ));
    h.send(TaskCompleted(task));
    h.step();
    let d = h.resource::<Dialogue>();
    assert!(matches!(d.approval, ApprovalState::Done { .. }));
    assert_eq!(
        d.conversation()
            .unwrap()
            .state()
            .installed_at("501")
            .unwrap()
            .as_str(),
        "602"
    );
    assert!(d.messages.last().unwrap().text.contains("installed"));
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
    let settings = LlmSettings {
        base_url: server.base_url.clone(),
        model: "mock".into(),
        ..Default::default()
    };
    let mut h = app(DialogueSettings {
        backend: Backend::OpenAi(settings),
        prompt: None,
    });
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
