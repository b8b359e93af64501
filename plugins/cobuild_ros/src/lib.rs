//! # cobuild_ros — the ROS 2 bridge
//!
//! How Cobuild talks to robots over ROS 2: `/joint_states` in, a
//! `FollowJointTrajectory` action out, and Cobuild's task topics. The settings
//! name the DDS domain (from `ROS_DOMAIN_ID` unless configured), the namespace,
//! the action and how soon joint states count as stale.
//!
//! What is here now: the settings (with the domain id rule, tested) and the
//! plugin; the DDS bridge and `cobuild robot-sim` arrive with the ROS issue.

use std::time::Duration;

use bevy::prelude::*;

#[derive(Clone, Debug, Resource, PartialEq)]
pub struct RosSettings {
    /// `None`: from `ROS_DOMAIN_ID`, else 0.
    pub domain_id: Option<u16>,
    /// Prefix for every topic and action, for several robots ("" for none).
    pub namespace: String,
    pub trajectory_action: String,
    /// Joint states older than this mark the robot disconnected.
    pub stale_after: Duration,
}

impl Default for RosSettings {
    fn default() -> Self {
        RosSettings {
            domain_id: None,
            namespace: String::new(),
            trajectory_action: "/arm_controller/follow_joint_trajectory".into(),
            stale_after: Duration::from_millis(500),
        }
    }
}

/// Why a domain id can't be used.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
#[error("ROS_DOMAIN_ID={value:?}: {message}")]
pub struct DomainIdError {
    pub value: String,
    pub message: &'static str,
}

impl RosSettings {
    /// The DDS domain: the configured one, else `ROS_DOMAIN_ID` (as ROS 2 reads
    /// it: 0–232 on Linux), else 0. `env` is the variable's value, if set.
    pub fn domain_id(&self, env: Option<&str>) -> Result<u16, DomainIdError> {
        if let Some(d) = self.domain_id {
            return Ok(d);
        }
        match env.map(str::trim) {
            None | Some("") => Ok(0),
            Some(v) => match v.parse::<u16>() {
                Ok(d) if d <= 232 => Ok(d),
                Ok(_) => Err(DomainIdError {
                    value: v.into(),
                    message: "domain ids go from 0 to 232",
                }),
                Err(_) => Err(DomainIdError {
                    value: v.into(),
                    message: "not a number",
                }),
            },
        }
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum RosSet {
    /// Incoming joint states are applied.
    Receive,
}

#[derive(Default)]
pub struct RosPlugin {
    pub settings: RosSettings,
}

impl Plugin for RosPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone());
    }
}

pub mod prelude {
    pub use crate::{RosPlugin, RosSet, RosSettings};
}
