//! What a robot tells the worker: [`RobotLine`], a component on the robot's
//! entity, kept by whoever drives that robot; its name on the site,
//! [`RobotName`]; and what the other robots on the site are doing,
//! [`SiteActivity`]. The chat shows them.

use bevy::prelude::*;

/// A robot's line for the worker: "Planning how to move panel 501…",
/// "Installing panel 501 on 602…", "Stopped: …".
#[derive(Component, Clone, Debug, Default, PartialEq, Eq)]
pub struct RobotLine(pub Option<String>);

impl RobotLine {
    /// Says `line`, touching the component only when it changes (readers
    /// follow `Changed<RobotLine>`).
    pub fn say(mut this: Mut<RobotLine>, line: impl Into<String>) {
        let line = line.into();
        if this.0.as_deref() != Some(line.as_str()) {
            this.0 = Some(line);
        }
    }
}

/// A robot's name on the site ("robot2"), on its entity: what the worker
/// calls it, what the chat and the site authority show. Set where the robot
/// is spawned, never changed.
#[derive(Component, Clone, Debug, PartialEq, Eq, Hash)]
pub struct RobotName(pub String);

/// What the other workers' robots on the site are doing, a line each
/// ("robot1 of ana: installing panel 503 on stud 608"): kept by the site
/// authority's glue where there is one (absent otherwise); the chat shows it.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct SiteActivity(pub Vec<String>);
