//! # cobuild_chat — the chat panel
//!
//! The paper's chat panel — a time bar, the message area, the input field, Send
//! and Approve — drawn with egui, docked beside the 3D view on the desktop and on
//! a world-space quad in VR. It reads the conversation from `cobuild_dialogue`'s
//! messages and resources and knows nothing of how replies are made.
//!
//! What is here now: the settings, the ordering set and the plugin that adds
//! nothing but its settings; the panel itself arrives with the chat issue.

use bevy::prelude::*;

#[derive(Clone, Debug, Resource)]
pub struct ChatSettings {
    /// Width of the docked panel, in logical pixels.
    pub panel_width: f32,
    pub send_key: KeyCode,
    pub approve_key: KeyCode,
}

impl Default for ChatSettings {
    fn default() -> Self {
        ChatSettings { panel_width: 380.0, send_key: KeyCode::Enter, approve_key: KeyCode::F2 }
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum ChatSet {
    /// Where the panel is drawn and its buttons turned into messages.
    Ui,
}

#[derive(Default)]
pub struct ChatPlugin {
    pub settings: ChatSettings,
}

impl Plugin for ChatPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone());
    }
}

pub mod prelude {
    pub use crate::{ChatPlugin, ChatSet, ChatSettings};
}
