//! # cobuild_xr — VR play mode
//!
//! The OpenXR session, controller actions and poses, and the fall-back to the
//! desktop when no headset is there. [`XrSettings::mode`] says how hard to try.
//!
//! What is here now: the settings and the plugin. The OpenXR session arrives with
//! the XR issue; until then the app treats every `--xr` request as "no runtime"
//! and falls back to the desktop (or fails, for `require`).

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
}

impl Default for XrSettings {
    fn default() -> Self {
        XrSettings {
            mode: XrRequest::Off,
            snap_turn_degrees: 45.0,
        }
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum XrSet {
    /// Controller poses and actions are read.
    Input,
}

#[derive(Default)]
pub struct XrPlugin {
    pub settings: XrSettings,
}

impl Plugin for XrPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone());
    }
}

pub mod prelude {
    pub use crate::{XrPlugin, XrRequest, XrSet, XrSettings};
}
