//! # cobuild_robot — robot arms from URDF
//!
//! The robot side of Cobuild: articulated entities from a URDF, each joint with
//! its [`JointState`], driven by planned trajectories locally or by a ROS 2
//! controller. Ordering against the robot's systems goes through [`RobotSet`].
//!
//! What is here now: the joint-state component, the settings and the plugin. URDF
//! loading, kinematics, IK and planning arrive with the robot issue.

use std::path::PathBuf;

use bevy::prelude::*;

/// The state of one joint, in its own units (rad or m).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct JointState {
    pub position: f64,
    pub velocity: f64,
}

#[derive(Clone, Debug, Default, Resource)]
pub struct RobotSettings {
    /// The URDF; `None`: the built-in arm on its track.
    pub urdf: Option<PathBuf>,
    /// Where `package://` mesh paths are looked for.
    pub package_paths: Vec<PathBuf>,
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum RobotSet {
    /// Joint states are written (trajectory playback, ROS).
    Drive,
    /// Link transforms follow the joint states.
    Kinematics,
}

#[derive(Default)]
pub struct RobotPlugin {
    pub settings: RobotSettings,
}

impl Plugin for RobotPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<JointState>()
            .insert_resource(self.settings.clone())
            .configure_sets(Update, (RobotSet::Drive, RobotSet::Kinematics).chain());
    }
}

pub mod prelude {
    pub use crate::{JointState, RobotPlugin, RobotSet, RobotSettings};
}
