use std::sync::Mutex;

use cobuild::desktop::{AppJournal, ScriptedMessages, SessionPlugin};
use cobuild_dialogue::conversation::Conversation;
use cobuild_dialogue::prelude::*;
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
        matches!(d.approval, ApprovalState::Approved { .. }),
        "{:?}",
        d.approval
    );
    assert_eq!(
        d.conversation().unwrap().state().installed_count(),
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
