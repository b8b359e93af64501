//! The worker's presence in VR pauses voice and the motion preview.
//!
//! `cobuild_xr` publishes [`XrPresence`] and nothing else about it; voice and
//! the robot's preview each keep their own pause, as a set of sources. While
//! the headset is off, asleep or in the runtime's menu, this plugin asks both
//! to pause under [`PAUSE_SOURCE`], and lifts only that pause when the worker
//! is back: another source's (a site manager's mute) stays.

use bevy::prelude::*;
use cobuild_robot::PausePreview;
use cobuild_voice::{PauseVoice, VoiceSystems};
use cobuild_xr::XrPresence;

/// The pause source the headset's presence holds voice and the previews by.
pub const PAUSE_SOURCE: &str = "headset";

/// Follows [`XrPresence`] where there is one (an app without VR has none).
pub struct PresencePlugin;

impl Plugin for PresencePlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<PauseVoice>().add_message::<PausePreview>().add_systems(
            Update,
            follow_presence
                .run_if(resource_exists::<XrPresence>)
                .before(VoiceSystems::Transcribe)
                .before(cobuild_robot::RobotSystems::Drive),
        );
    }
}

fn follow_presence(
    presence: Res<XrPresence>,
    mut voice: MessageWriter<PauseVoice>,
    mut preview: MessageWriter<PausePreview>,
) {
    if !presence.is_changed() {
        return;
    }
    let why = presence.pause_reason();
    voice.write(PauseVoice { source: PAUSE_SOURCE, why: why.map(str::to_owned) });
    preview.write(PausePreview { source: PAUSE_SOURCE, paused: why.is_some() });
}
