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
//!   action sync or a test) turned into a `cobuild_pointer` ray, the talk and
//!   approve buttons' [`input::XrCommand`]s, grabbing the chat panel, snap
//!   turns, a teleport arc and haptic pulses — all in [`XrSystems::Input`],
//!   before the pointer selects.
//! - [`runtime`]: the OpenXR loader's rules for finding the active runtime,
//!   and the decision: VR, desktop, or desktop with one line saying why
//!   (`--xr=require` makes that an error).
//! - [`session`] (feature `openxr`, on by default): the session itself through
//!   `bevy_mod_openxr` with Vulkan — [`session::probe`] before the app is
//!   built, [`session::xr_plugins`] in place of Bevy's renderer, and
//!   [`session::OpenXrPlugin`]: the action set, [`input::XrInput`] from the
//!   action sync, haptics, and [`XrPresence`] from the session states and,
//!   where the runtime has `XR_EXT_user_presence`, the headset's proximity
//!   sensor ([`session::worn`]).
//!
//! [`XrPlugin`] publishes [`XrPresence`] and leaves what follows from it to
//! the plugins that own it (in a Cobuild session, `cobuild_plugins::headset`
//! pauses voice and the motion preview while the headset is off). When the
//! worker is first seen, it asks the chat to put its panel within reach,
//! facing them.

pub mod bindings;
pub mod input;
pub mod runtime;
#[cfg(feature = "openxr")]
pub mod session;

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

#[derive(Clone, Debug, Default, Resource)]
pub struct XrSettings {
    pub mode: XrRequest,
    /// What the controllers do.
    pub controls: XrControls,
    /// Where the worker starts: the tracking space's origin in the scene
    /// (its floor on the scene's floor, its −Z the way they face).
    pub start: Transform,
}

/// What the controllers do: the worker's settings (with the `serde` feature,
/// the `[vr]` table of a configuration file).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default, deny_unknown_fields))]
pub struct XrControls {
    /// Which face button is push-to-talk (the other approves).
    pub talk_button: bindings::TalkButton,
    /// Snap-turn angle in degrees (5 to 180).
    pub snap_turn_degrees: f32,
    /// Where the VR stage stands on the real site, where the worker wears
    /// the headset on it (`None`, the default: VR is a walk-through of the
    /// model, and the headset is nobody on the site). Registered, the worker
    /// starts there, and the headset and controllers are a person near the
    /// robots (a teleport moves the view, not the worker).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub site_registration: Option<StageOnSite>,
}

/// The VR stage (the tracking space's floor origin) on the site: where it
/// stands in the site frame (metres, z up) and which way its forward faces
/// (`yaw_degrees` 0: the site's +y; turned counter-clockwise seen from
/// above). `{ position = [0, 0, 0] }`: the site's origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default, deny_unknown_fields))]
pub struct StageOnSite {
    pub position: [f32; 3],
    pub yaw_degrees: f32,
}

impl Default for XrControls {
    fn default() -> Self {
        XrControls { talk_button: bindings::TalkButton::Lower, snap_turn_degrees: 45.0, site_registration: None }
    }
}

impl XrControls {
    /// The snap turn, within its range.
    pub fn snap_turn(&self) -> f32 {
        self.snap_turn_degrees.clamp(5.0, 180.0)
    }
}

/// Where the VR session stands, from the runtime's session states and user
/// presence (set by [`session::OpenXrPlugin`], or a test).
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub enum XrPresence {
    /// Not in VR: desktop mode, or the session not started yet.
    #[default]
    Off,
    /// The worker sees the app and the controllers are Cobuild's.
    Focused,
    /// The worker sees the app, but the runtime's menu has the controllers.
    Visible,
    /// The headset is off, asleep or not on the worker's head.
    Idle,
    /// The runtime is ending the session.
    Stopping,
    /// The session is over; the desktop window goes on.
    Ended,
    /// OpenXR failed to start; why.
    Unavailable(String),
}

impl XrPresence {
    /// The VR session is over (ended, or failed to start): the desktop
    /// window goes on without a headset.
    pub fn is_over(&self) -> bool {
        matches!(self, XrPresence::Ended | XrPresence::Unavailable(_))
    }

    /// Why the worker can't be using the app now, if that is so.
    pub fn pause_reason(&self) -> Option<&'static str> {
        match self {
            XrPresence::Visible => Some("the headset's system menu is open"),
            XrPresence::Idle => Some("the headset is off or not being worn"),
            XrPresence::Stopping => Some("the VR session is stopping"),
            _ => None,
        }
    }

    /// For the log.
    pub fn describe(&self) -> String {
        match self {
            XrPresence::Off => "not in VR".into(),
            XrPresence::Focused => "the headset is on and the controllers are Cobuild's".into(),
            XrPresence::Ended => "the session ended".into(),
            XrPresence::Unavailable(why) => format!("unavailable: {why}"),
            p => p.pause_reason().unwrap_or("").to_owned(),
        }
    }

    /// The worker sees the app.
    pub fn is_visible(&self) -> bool {
        matches!(self, XrPresence::Focused | XrPresence::Visible)
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum XrSystems {
    /// A new tracking origin and the world chat panel placed where they
    /// start (before the frame's input moves them).
    Place,
    /// Controller poses and actions become pointer rays, talk and approve
    /// commands, turning and teleporting.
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
            .init_resource::<XrPresence>()
            .init_resource::<input::XrInput>()
            .init_resource::<input::TeleportAim>()
            .add_message::<input::HapticPulse>()
            .add_message::<input::ApproveRefused>()
            .add_message::<input::XrCommand>()
            .add_message::<cobuild_pointer::PointAt>()
            .add_message::<cobuild_chat::world::PlacePanel>()
            .configure_sets(
                Update,
                (XrSystems::Place, XrSystems::Input.before(cobuild_pointer::PointerSystems::Select)).chain(),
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
                    .in_set(XrSystems::Input),
            )
            .add_systems(
                Update,
                (place_panel, place_origin).in_set(XrSystems::Place),
            );
    }
}

/// A new tracking origin starts where the settings say the worker stands.
fn place_origin(settings: Res<XrSettings>, mut origins: Query<&mut Transform, Added<input::XrOrigin>>) {
    for mut t in &mut origins {
        *t = settings.start;
    }
}

/// The first time the worker is seen (headset tracked and visible), the chat
/// panel comes within reach, facing them; after that it stays where it is put.
fn place_panel(
    presence: Res<XrPresence>,
    input: Res<input::XrInput>,
    mut placed: Local<bool>,
    panels: Query<(), With<cobuild_chat::world::WorldChatPanel>>,
    mut place: MessageWriter<cobuild_chat::world::PlacePanel>,
) {
    if *placed || !presence.is_visible() || panels.is_empty() {
        return;
    }
    let Some(head) = input.head else { return };
    place.write(cobuild_chat::world::PlacePanel { at: input::panel_within_reach(&head) });
    *placed = true;
}

pub mod prelude {
    pub use crate::input::{ApproveRefused, HandInput, HapticPulse, XrCommand, XrInput, XrOrigin};
    #[cfg(feature = "openxr")]
    pub use crate::session::{OpenXrPlugin, probe, xr_plugins};
    pub use crate::{XrPlugin, XrPresence, XrRequest, XrSystems, XrSettings};
}
