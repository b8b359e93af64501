use std::sync::Mutex;

use cobuild::desktop::{AppJournal, NO_ROBOT, ScriptedMessages, SessionPlugin};
use cobuild_dialogue::conversation::Conversation;
use cobuild_dialogue::prelude::*;
use cobuild_task::{EventKind, Journal, Site, TaskState};
use cobuild_testkit::Headless;

#[test]
fn the_session_saves_the_conversation_and_says_when_no_robot_can_act() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    let journal = Journal::open(&path, &site).unwrap();
    let conv = Conversation::new(TaskState::new(site.clone()));
    let mut h = Headless::new().build_with(move |app| {
        app.add_plugins((DialoguePlugin::default(), SessionPlugin))
            .insert_resource(Dialogue::new(conv))
            .insert_resource(AppJournal(Mutex::new(journal)))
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
        matches!(d.approval, ApprovalState::Failed { .. }),
        "{:?}",
        d.approval
    );
    assert!(d.messages.last().unwrap().text.contains(NO_ROBOT));
    assert_eq!(
        d.conversation().unwrap().state().installed_count(),
        0,
        "nothing pretends to be installed"
    );
    drop(h);

    let mut journal = Journal::open(&path, &site).unwrap();
    let kinds: Vec<EventKind> = journal.events().unwrap().iter().map(|e| e.kind).collect();
    assert_eq!(kinds, [EventKind::Approved, EventKind::Failed]);
    let saved = journal.messages().unwrap();
    assert_eq!(
        saved.len(),
        6,
        "worker, robot, worker, OKAY!!!, approved, failed: {saved:?}"
    );
    assert_eq!(saved[3].text, "OKAY!!!");
    assert!(journal.recover(&site).unwrap().interrupted.is_empty());
}
