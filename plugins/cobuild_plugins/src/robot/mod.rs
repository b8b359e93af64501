//! The robot on the site: the arm placed on the site as the configuration
//! says (by default on its track along the wall), the site's fixed elements
//! as its obstacles, and each robot entity's [`jobs::RobotJob`]: a plan made
//! as soon as the dialogue restates a task (so the worker can preview it),
//! played on Approve, and the task ended as the motion ends — completed,
//! failed with the planner's reason, or interrupted by Stop.
//!
//! - [`jobs`]: the job on each robot and the systems that drive it.

pub mod jobs;

use std::sync::Arc;

use bevy::prelude::*;

use cobuild_robot::collision::Obstacle;
use cobuild_robot::prelude::*;
use cobuild_session::SiteTasks;
use cobuild_task::Site;

use crate::scene::site_frame;

pub use cobuild_robot::site::{
    BUILT_IN_HOME, TRACK_FROM_WALL, failure_reason, isometry, panel_obstacles, panel_pose,
    pick_place, robot_base_for,
};
pub use jobs::{RobotJob, StopCause, any_job, first_job};

/// The desktop's stop key (F1 is talk, F2 approve, Escape clears the selection). It works
/// while typing too.
pub const STOP_KEY: KeyCode = KeyCode::F3;

/// The site's fixed elements as obstacles: from the BIM model (each part's
/// convex hull), or for a site without one, its studs as boxes and a floor.
/// Panels are not here: they move, see [`panel_obstacles`].
pub fn static_obstacles(site: &Site, bim: Option<&cobuild_bim::BimModel>) -> Vec<Obstacle> {
    let mut out = Vec::new();
    match bim {
        Some(model) => {
            for e in &model.elements {
                let id = e.bim.element_id().to_string();
                if site.target(&id).is_some() {
                    continue;
                }
                let label = if site.destination(&id).is_some() {
                    format!("{} {id}", site.trade().destination.noun)
                } else {
                    e.bim.name.clone().unwrap_or_else(|| e.bim.class.clone()).to_lowercase()
                };
                for part in &e.parts {
                    let pts = part.world_points(&model.geometries);
                    if let Some(o) = Obstacle::convex_hull(label.clone(), &pts) {
                        out.push(o);
                    }
                }
            }
        }
        None => out = cobuild_robot::site::frame_obstacles(site),
    }
    out
}

/// `ROS_PACKAGE_PATH`'s folders, where `package://` meshes are looked for.
pub fn ros_package_path() -> Vec<std::path::PathBuf> {
    std::env::var_os("ROS_PACKAGE_PATH")
        .map(|v| std::env::split_paths(&v).collect())
        .unwrap_or_default()
}

/// The site's fixed obstacles (computed while the BIM model is at hand).
#[derive(Resource, Clone, Default)]
pub struct SiteObstacles(pub Arc<Vec<Obstacle>>);
/// Who moves the robots: Cobuild plays the motion itself, or a controller
/// over ROS 2 does (`robot_backend` in `cobuild.toml`).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RobotBackend {
    /// The motion is played here (the simulated robot).
    #[default]
    Local,
    /// The motion goes to a `FollowJointTrajectory` controller (then add
    /// [`crate::ros::SiteRosPlugin`] too).
    Ros,
}

/// Puts the robot in the app: spawns it where the configuration places it
/// and drives each robot entity's [`RobotJob`] from the dialogue's tasks.
/// Needs the session's `SiteTasks`, [`SiteObstacles`] and the dialogue.
pub struct SiteRobotPlugin {
    /// The robot, where it stands and what it may carry.
    pub robot: cobuild_robot::RobotDescription,
    /// Local playback, or a controller over ROS 2.
    pub backend: RobotBackend,
}

impl Plugin for SiteRobotPlugin {
    fn build(&self, app: &mut App) {
        let site = app.world().resource::<SiteTasks>().site().clone();
        let obstacles = app.world().get_resource::<SiteObstacles>().map(|o| o.0.clone()).unwrap_or_default();
        let home = spawn_home(&self.robot);
        app.add_plugins(RobotPlugin {
            settings: RobotSettings {
                description: self.robot.clone(),
                site: obstacles,
                spawn_on_startup: true,
                base: self.robot.placement.base(&site),
                home,
                frame: Transform::from_rotation(site_frame()),
                ..default()
            },
        })
        .init_resource::<SiteObstacles>()
        .insert_resource(self.backend)
        .add_plugins(jobs::JobsPlugin);
    }
}

/// The posture the app spawns `robot` at, where it names one: the built-in
/// arm's home; otherwise [`RobotPlugin`] takes the SRDF's, else zero.
pub fn spawn_home(robot: &cobuild_robot::RobotDescription) -> Option<Vec<f64>> {
    robot.file.is_none().then(|| BUILT_IN_HOME.to_vec())
}
