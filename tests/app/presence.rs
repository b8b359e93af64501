//! A headset session: the worker's presence, which `cobuild_xr` publishes,
//! pauses voice and the motion preview through the session's glue.

use std::time::Duration;

use bevy::prelude::*;
use cobuild_plugins::{CobuildPlugins, UiSettings};
use cobuild_task::{Journal, Site, TaskState};
use cobuild_testkit::{Headless, HeadlessApp};

#[test]
fn taking_the_headset_off_pauses_voice_and_the_preview_and_putting_it_on_resumes() {
    use cobuild_robot::PreviewPause;
    use cobuild_voice::{PauseVoice, VoicePause};
    use cobuild_xr::XrPresence;
    let dir = tempfile::tempdir().unwrap();
    let site = Site::drywall_lab();
    let journal = Journal::open(&dir.path().join("j.sqlite"), &site).unwrap();
    // A headset session as the desktop builds it: the session's plugins with
    // a person at them, and XR publishing presence.
    let mut h = Headless::new().with_assets().frame(Duration::from_millis(20)).build_with(move |app| {
        app.add_plugins(CobuildPlugins {
            ui: Some(UiSettings::default()),
            ..CobuildPlugins::new(TaskState::new(site), None, journal)
        })
        .add_plugins(cobuild_xr::XrPlugin::default());
    });
    let paused = |h: &HeadlessApp| h.resource::<PreviewPause>().is_paused();
    let voice = |h: &HeadlessApp| h.resource::<VoicePause>().reason().map(str::to_owned);
    h.app.insert_resource(XrPresence::Focused);
    h.step();
    assert_eq!(voice(&h), None);
    assert!(!paused(&h));
    for (presence, words) in [
        (XrPresence::Idle, "not being worn"),
        (XrPresence::Focused, ""),
        (XrPresence::Visible, "system menu"),
        (XrPresence::Stopping, "stopping"),
    ] {
        h.app.insert_resource(presence.clone());
        h.step();
        let why = voice(&h);
        if words.is_empty() {
            assert_eq!(why, None, "{presence:?} resumes voice");
            assert!(!paused(&h), "{presence:?} resumes the preview");
        } else {
            assert!(why.as_deref().is_some_and(|w| w.contains(words)), "{presence:?}: {why:?}");
            assert!(paused(&h), "{presence:?} holds the preview");
        }
    }
    // The session ends: the desktop goes on, voice and preview with it.
    h.app.insert_resource(XrPresence::Ended);
    h.step();
    assert_eq!(voice(&h), None);
    assert!(!paused(&h));
    // A pause someone else set is theirs: XR does not lift it.
    h.send(PauseVoice { source: "site manager", why: Some("muted by the site manager".into()) });
    h.app.insert_resource(XrPresence::Idle);
    h.step();
    h.app.insert_resource(XrPresence::Focused);
    h.step();
    assert_eq!(voice(&h).as_deref(), Some("muted by the site manager"));
    assert!(!h.resource::<VoicePause>().held_by(cobuild_plugins::presence::PAUSE_SOURCE), "the headset lifted its own");
}
