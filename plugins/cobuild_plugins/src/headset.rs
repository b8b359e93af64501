//! The headset in a Cobuild session: what `cobuild_xr` publishes, acted on
//! by the plugins that own the state.
//!
//! - **Presence**: `cobuild_xr` publishes [`XrPresence`] and nothing else
//!   about it; voice and the robot's preview each keep their own pause, as a
//!   set of sources. While the headset is off, asleep or in the runtime's
//!   menu, this plugin asks both to pause under [`PAUSE_SOURCE`], and lifts
//!   only that pause when the worker is back: another source's (a site
//!   manager's mute) stays.
//! - **Buttons**: [`XrCommand::Talk`] is push-to-talk; [`XrCommand::Approve`]
//!   approves only when the dialogue allows it (after `OKAY!!!`), else it is
//!   an [`ApproveRefused`]; [`XrCommand::Stop`] (both grips) is the chat's
//!   Stop, at any time.

use bevy::prelude::*;
use cobuild_dialogue::{ApproveRequested, Dialogue, StopRequested};
use cobuild_robot::PausePreview;
use cobuild_voice::{PauseVoice, PushToTalk};
use cobuild_xr::input::{ApproveRefused, XrCommand};
use cobuild_xr::XrPresence;

/// The pause source the headset's presence holds voice and the previews by.
pub const PAUSE_SOURCE: &str = "headset";

/// Follows [`XrPresence`] where there is one (an app without VR has none)
/// and acts on the controllers' [`XrCommand`]s.
pub struct HeadsetPlugin;

/// Where the headset's systems run, in `Update`: after `XrSystems::Input`,
/// before voice and the dialogue hear what it asked
/// ([`crate::frame::CobuildSystems::Input`]).
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub struct HeadsetSystems;

impl Plugin for HeadsetPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<PauseVoice>()
            .add_message::<PausePreview>()
            .add_message::<XrCommand>()
            .add_message::<ApproveRefused>()
            .add_message::<ApproveRequested>()
            .add_message::<StopRequested>()
            .add_message::<PushToTalk>()
            .add_systems(
                Update,
                (follow_presence.run_if(resource_exists::<XrPresence>), act_on_buttons).in_set(HeadsetSystems),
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

fn act_on_buttons(
    mut commands: MessageReader<XrCommand>,
    dialogue: Option<Res<Dialogue>>,
    mut talk: MessageWriter<PushToTalk>,
    mut approve: MessageWriter<ApproveRequested>,
    mut refused: MessageWriter<ApproveRefused>,
    mut stop: MessageWriter<StopRequested>,
) {
    for c in commands.read() {
        match *c {
            XrCommand::Talk { pressed } => {
                talk.write(PushToTalk { pressed });
            }
            XrCommand::Approve if dialogue.as_ref().is_some_and(|d| d.can_approve()) => {
                debug!("VR: approve: approving");
                approve.write(ApproveRequested);
            }
            XrCommand::Approve => {
                debug!("VR: approve refused: nothing is confirmed yet");
                refused.write(ApproveRefused);
            }
            XrCommand::Stop => {
                stop.write(StopRequested);
            }
        }
    }
}
