//! The chat panel's state logic, without rendering: chips from selections, what
//! Send sends, when Approve is enabled, the streamed reply's bubble, the time bar.

use std::time::Duration;

use bevy::prelude::*;
use cobuild_chat::prelude::*;
use cobuild_dialogue::conversation::{Conversation, Speaker};
use cobuild_dialogue::prelude::*;
use cobuild_pointer::{PointerSource, Selected, SelectionRole};
use cobuild_task::{Role, Site, TaskState};
use cobuild_testkit::{Headless, HeadlessApp};

fn app() -> HeadlessApp {
    let conv = Conversation::new(TaskState::new(Site::drywall_lab()));
    Headless::new().build_with(move |app| {
        app.add_plugins((DialoguePlugin::default(), ChatPlugin::default()))
            .insert_resource(Dialogue::new(conv))
            .init_resource::<ButtonInput<KeyCode>>();
    })
}

fn select(h: &mut HeadlessApp, id: &str, role: SelectionRole, selected: bool) {
    h.send(Selected {
        entity: Entity::PLACEHOLDER,
        element_id: id.into(),
        role,
        pointer: PointerSource::Mouse,
        selected,
    });
}

fn press(h: &mut HeadlessApp, key: KeyCode) {
    let mut keys = h.world_mut().resource_mut::<ButtonInput<KeyCode>>();
    keys.release(key);
    keys.clear();
    keys.press(key);
}

#[test]
fn selections_become_chips_and_go_out_with_send() {
    let mut h = app();
    select(&mut h, "501", SelectionRole::Target, true);
    select(&mut h, "602", SelectionRole::Destination, true);
    select(&mut h, "604", SelectionRole::Destination, true);
    select(&mut h, "604", SelectionRole::Destination, false); // toggled off again
    h.step();
    let chat = h.resource::<ChatState>();
    let labels: Vec<String> = chat.chips.iter().map(ChatState::chip_label).collect();
    assert_eq!(labels, ["panel 501", "stud 602"]);

    let mut chat = h.world_mut().resource_mut::<ChatState>();
    chat.set_transcript("  install this here ");
    let msg = chat.take_message();
    assert_eq!(msg.text, "install this here");
    assert_eq!(msg.selections.len(), 2);
    assert_eq!(msg.selections[1].role, Role::Destination);
    assert!(
        chat.input.is_empty() && chat.chips.is_empty(),
        "Send clears the input and the chips"
    );

    h.send(msg);
    h.step();
    let d = h.resource::<Dialogue>();
    assert_eq!(
        d.messages[0].text,
        "install this here (the ID of the target panel is 501) (the destination is the center of stud 602)"
    );
    assert!(d.messages[1].text.contains("Is that correct?"));
}

#[test]
fn a_chip_can_be_removed_before_send() {
    let mut chat = ChatState::default();
    chat.select(
        cobuild_dialogue::composer::Selection::new("501", Role::Target),
        true,
    );
    chat.select(
        cobuild_dialogue::composer::Selection::new("503", Role::Target),
        true,
    );
    chat.remove_chip(0);
    chat.remove_chip(7);
    assert_eq!(chat.chips.len(), 1);
    assert_eq!(chat.chips[0].element_id.as_str(), "503");
}

#[test]
fn the_approve_key_works_only_when_the_dialogue_allows_it() {
    let mut h = app();
    press(&mut h, KeyCode::F2);
    h.step();
    assert!(
        h.drain::<ApproveRequested>().is_empty(),
        "nothing confirmed: F2 does nothing"
    );
    assert!(h.drain::<TaskApproved>().is_empty());

    h.send(SendMessage {
        text: "panel 504 to stud 606".into(),
        selections: vec![],
    });
    h.step();
    h.send(SendMessage {
        text: "yes".into(),
        selections: vec![],
    });
    h.step();
    assert!(h.resource::<Dialogue>().can_approve());
    press(&mut h, KeyCode::F2);
    h.step();
    assert_eq!(h.drain::<TaskApproved>().len(), 1);
    assert!(!h.resource::<Dialogue>().can_approve());
}

#[test]
fn bubbles_show_the_conversation_and_the_reply_being_made() {
    let mut conv = Conversation::new(TaskState::new(Site::drywall_lab()));
    conv.say("panel 501 to stud 602", &[]);
    let d = Dialogue::new(conv);
    let b = bubbles(&d);
    assert_eq!(b.len(), 2);
    assert_eq!(
        (b[0].speaker, b[1].speaker),
        (Speaker::Worker, Speaker::Robot)
    );
    assert!(!b[1].live);
}

#[test]
fn the_time_bar_counts_the_session_and_the_task() {
    assert_eq!(
        time_bar(Duration::from_secs(192), Some(Duration::from_secs(41))),
        "Session 03:12 · Task 00:41"
    );
    assert_eq!(
        time_bar(Duration::from_secs(3725), None),
        "Session 1:02:05 · Task —"
    );
}

#[test]
fn the_hover_label_names_the_element() {
    use cobuild_chat::hover_label_text;
    use cobuild_pointer::{Pointable, SelectionRole};
    let panel = Pointable {
        id: "501".into(),
        role: SelectionRole::Target,
    };
    assert_eq!(
        hover_label_text(&panel, Some("Drywall panel 501")),
        "panel 501 · Drywall panel 501"
    );
    let stud = Pointable {
        id: "602".into(),
        role: SelectionRole::Destination,
    };
    assert_eq!(hover_label_text(&stud, None), "stud 602");
    assert_eq!(hover_label_text(&stud, Some("602")), "stud 602");
}
