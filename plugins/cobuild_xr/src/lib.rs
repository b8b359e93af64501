//! # cobuild_xr — VR play mode
//!
//! The controllers and the fall-back to the desktop, in pieces that work
//! without a headset:
//!
//! - [`bindings`]: Cobuild's actions (aim, select, talk, approve, grab the
//!   panel, turn and teleport, haptics) and their suggested bindings for the
//!   Oculus Touch, Valve Index, HTC Vive, KHR simple and hand-interaction
//!   profiles, as data checked against the OpenXR spec's component paths.
//! - [`input`]: [`input::XrInput`] (the controllers this frame, from the OpenXR
//!   action sync or a test) turned into a `cobuild_pointer` ray, push-to-talk,
//!   approve (only when the dialogue allows it), grabbing the chat panel, snap
//!   turns, a teleport arc and haptic pulses — all in [`XrSet::Input`], before
//!   the pointer selects.
//! - [`runtime`]: the OpenXR loader's rules for finding the active runtime,
//!   and the decision: VR, desktop, or desktop with one line saying why
//!   (`--xr=require` makes that an error).
//!
//! The OpenXR session itself (`bevy_mod_openxr`) is not in this build yet:
//! `--xr` finds the runtime, says what it found and continues in desktop mode.

pub mod bindings;
pub mod input;
pub mod runtime;

use bevy::prelude::*;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum XrRequest {
    #[default]
    Off,
    /// VR if a runtime and headset are there, else desktop.
    Auto,
    /// VR or an error.
    Require,
}

#[derive(Clone, Debug, Resource)]
pub struct XrSettings {
    pub mode: XrRequest,
    /// Snap-turn angle in degrees.
    pub snap_turn_degrees: f32,
    /// Which face button is push-to-talk (the other approves).
    pub talk_button: bindings::TalkButton,
}

impl Default for XrSettings {
    fn default() -> Self {
        XrSettings {
            mode: XrRequest::Off,
            snap_turn_degrees: 45.0,
            talk_button: bindings::TalkButton::Lower,
        }
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum XrSet {
    /// Controller poses and actions become pointer rays, talk, approve,
    /// turning and teleporting.
    Input,
}

/// The controllers' glue (see [`input`]). Write [`input::XrInput`] each frame.
#[derive(Default)]
pub struct XrPlugin {
    pub settings: XrSettings,
}

impl Plugin for XrPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone())
            .init_resource::<input::XrInput>()
            .init_resource::<input::TeleportAim>()
            .add_message::<input::HapticPulse>()
            .add_message::<input::ApproveRefused>()
            .add_message::<cobuild_pointer::PointAt>()
            .add_message::<cobuild_voice::PushToTalk>()
            .add_message::<cobuild_dialogue::ApproveRequested>()
            .configure_sets(
                Update,
                XrSet::Input
                    .before(cobuild_pointer::PointerSet::Select)
                    .before(cobuild_dialogue::DialogueSet::Respond),
            )
            .add_systems(
                Update,
                (
                    input::aim_to_pointer,
                    input::buttons,
                    input::haptics,
                    input::snap_turn,
                    input::teleport,
                    input::grab_panel,
                    input::draw_teleport
                        .after(input::teleport)
                        .run_if(resource_exists::<GizmoConfigStore>),
                )
                    .in_set(XrSet::Input),
            );
    }
}

pub mod prelude {
    pub use crate::input::{HandInput, HapticPulse, XrInput, XrOrigin};
    pub use crate::{XrPlugin, XrRequest, XrSet, XrSettings};
}
