//! This app's robots: whether each stands still, and where each stands, told
//! to the authority as it changes.

use super::*;

/// Whether this app's robots stand still ([`SiteAuthority::robot_still`]):
/// their joints unchanged, and, for a robot over ROS 2, its joint states
/// coming.
pub(super) fn watch_robot(
    mut authority: ResMut<SiteAuthority>,
    robots: Query<(Entity, &RobotRoot, Option<&cobuild_ros::RosLink>, Has<crate::robot::RobotPark>)>,
    states: Query<&JointState>,
) {
    if robots.iter().any(|(_, _, link, _)| link.is_some_and(|l| !l.is_connected())) {
        if authority.still_since.is_some() {
            authority.still_since = None;
        }
        return;
    }
    let now: Vec<f64> = robots.iter().flat_map(|(_, root, _, _)| root.positions(&states)).collect();
    let moved = now.len() != authority.last_positions.len()
        || now.iter().zip(&authority.last_positions).any(|(a, b)| (a - b).abs() > STILL_EPSILON);
    if moved || authority.still_since.is_none() {
        authority.still_since = Some(Instant::now());
        authority.last_positions = now;
    }
    if authority.robot_still() {
        authority.settled = true;
        // A robot's park, where none is configured: where it first stood still.
        for (e, root, _, configured) in &robots {
            if !configured && !authority.park.contains_key(&e) {
                let q = root.positions(&states);
                info!("authority: robot {} parks at {q:.2?} after each task", root.model.name);
                authority.park.insert(e, q);
            }
        }
    }
}

/// How far a robot's part must move for where it stands to be told again, metres.
const STANDING_MOVED: f64 = 0.01;

/// Where each of this app's robots stands, to the authority (its client says
/// it with every heartbeat): once its joints are known, and again whenever
/// a part of it has moved by [`STANDING_MOVED`].
pub(super) fn tell_standing(
    mut authority: ResMut<SiteAuthority>,
    robots: Query<(&RobotRoot, &RobotCollision, Option<&cobuild_session::RobotName>, Option<&cobuild_ros::RosLink>)>,
    states: Query<&JointState>,
) {
    if authority.client.is_none() {
        return;
    }
    let several = robots.iter().count() > 1;
    for (root, collision, name, link) in &robots {
        // Over ROS 2, only once its joint states come: before, the app only
        // has the posture it spawned it at.
        if link.is_some_and(|l| !l.is_connected()) {
            continue;
        }
        let name = authority.site_name(name, several);
        let space = space_at(&collision.0, &root.kinematics, &root.positions(&states), None);
        let moved = authority.told_standing.get(&name).is_none_or(|then| {
            then.len() != space.len()
                || then.iter().zip(&space).any(|(a, b)| {
                    (0..3).any(|i| (a.min[i] - b.min[i]).abs() > STANDING_MOVED || (a.max[i] - b.max[i]).abs() > STANDING_MOVED)
                })
        });
        if moved {
            if let Some(c) = authority.client.as_ref() {
                c.stand(&name, &space);
            }
            authority.told_standing.insert(name, space);
        }
    }
}
