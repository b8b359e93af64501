//! cobuild_robot's tests: URDF loading and its errors, meshes, forward and
//! inverse kinematics, collision rules, trajectory timing, planning against a
//! small wall, a URDF written elsewhere (pybullet's KUKA iiwa), xacro against
//! the reference tool, and the Bevy side (spawned entities, playback, stop,
//! held objects).

mod bad_input;
mod bevy_side;
mod iiwa;
mod kinematics;
mod placement;
mod planning;
mod reach;
mod separation;
mod xacro;

use cobuild_robot::nalgebra as na;

/// The built-in robot at the world origin.
pub fn built_in() -> cobuild_robot::model::RobotModel {
    cobuild_robot::model::RobotModel::built_in().expect("the built-in URDF loads")
}

pub fn close(a: &na::Vector3<f64>, b: &na::Vector3<f64>, tol: f64) -> bool {
    (a - b).norm() < tol
}
