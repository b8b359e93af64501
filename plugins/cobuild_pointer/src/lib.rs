//! # cobuild_pointer — pointing at building elements
//!
//! The vocabulary of pointing that the rest of Cobuild speaks: what may be pointed
//! at ([`Pointable`]), which role it plays ([`SelectionRole`]), and the
//! [`Selected`] message that goes out when a worker selects an element with the
//! mouse or an XR controller ray.
//!
//! What is here now: those types, the settings and the plugin that registers
//! them. The ray hit-testing on `bevy_picking`, hover, the red flash and the ray
//! visual arrive with the pointer issue.

use std::time::Duration;

use bevy::prelude::*;

/// Marks an entity that reacts to pointing, with the role it plays.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Reflect)]
#[reflect(Component)]
pub struct Pointable {
    pub role: SelectionRole,
}

/// What a selected element is to the task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Reflect)]
pub enum SelectionRole {
    /// Something to pick up (a panel).
    Target,
    /// Somewhere to put it (a stud).
    Destination,
}

/// Which pointer selected: the mouse, or an XR hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Reflect)]
pub enum PointerSource {
    Mouse,
    LeftHand,
    RightHand,
}

/// Sent once when an element is selected (or deselected, `selected: false`).
#[derive(Message, Clone, Debug, PartialEq)]
pub struct Selected {
    pub entity: Entity,
    pub element_id: String,
    pub role: SelectionRole,
    pub pointer: PointerSource,
    pub selected: bool,
}

/// Settings of the pointer plugin.
#[derive(Clone, Debug, Resource)]
pub struct PointerSettings {
    /// How long a selected element flashes.
    pub flash: Duration,
    /// The flash colour (red, as in the paper).
    pub flash_color: Color,
}

impl Default for PointerSettings {
    fn default() -> Self {
        PointerSettings {
            flash: Duration::from_millis(500),
            flash_color: Color::srgb(1.0, 0.0, 0.0),
        }
    }
}

/// Ordering points other plugins can use.
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum PointerSet {
    /// Where selections are turned into [`Selected`] messages.
    Select,
}

#[derive(Default)]
pub struct PointerPlugin {
    pub settings: PointerSettings,
}

impl Plugin for PointerPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<Pointable>()
            .insert_resource(self.settings.clone())
            .add_message::<Selected>();
    }
}

pub mod prelude {
    pub use crate::{
        Pointable, PointerPlugin, PointerSet, PointerSettings, PointerSource, Selected,
        SelectionRole,
    };
}
