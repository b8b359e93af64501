//! Before a task starts: a robot's planned path against the people on the
//! site. Where the plan passes within S_p (at rest) of someone who is clear
//! of the robot where it stands now, the robot gets a [`PathConflict`]
//! (this module's, written only here): the scene marks where (the tool's
//! place nearest them, a line to them), the status line says it, and an
//! approved task waits to start until they step away
//! (`people.wait_for_clear_path`; else it starts, and the monitor slows
//! and stops it as it comes near them). Someone within S_p of the robot
//! now is the monitor's: a protective stop, as any.

use bevy::prelude::*;
use cobuild_robot::people::{PeopleSettings, Person, SafetyMonitor};
use cobuild_robot::separation::SafetyState;
use cobuild_robot::watch::{Seen, look, nearest_along};
use cobuild_robot::{JointState, RobotRoot};

use super::{RobotCollision, RobotJob};

/// The nearest someone comes to a robot's planned path, too near.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct PathConflict {
    pub person: String,
    /// The least distance (m) from the robot and its load along the plan.
    pub distance: f64,
    /// S_p there, at rest (m).
    pub needed: f64,
    /// Where the tool is then (site frame).
    pub tool: [f64; 3],
}

/// How often the planned paths are checked again (s of the app's clock).
const EVERY: f64 = 0.2;
/// The path's sample step (s).
const STEP: f64 = 0.1;

pub(crate) fn find_path_conflicts(
    mut commands: Commands,
    time: Res<Time>,
    settings: Res<PeopleSettings>,
    people: Query<&Person>,
    robots: Query<(Entity, &RobotJob, &RobotRoot, &RobotCollision, &SafetyMonitor, Option<&PathConflict>)>,
    states: Query<&JointState>,
    mut last: Local<Option<f64>>,
) {
    let now = time.elapsed_secs_f64();
    if last.is_some_and(|t| now - t < EVERY) {
        return;
    }
    *last = Some(now);
    let s = &settings.separation;
    let seen: Vec<Seen> = people
        .iter()
        .map(|p| Seen { id: p.id.clone(), head: p.head, hands: p.hands.clone(), age: now - p.stamp, remote: p.source.is_remote() })
        .collect();
    for (robot, job, root, collision, monitor, had) in &robots {
        let planned = job.ready().and_then(|(_, plan)| plan.as_ref().ok()).filter(|_| job.executing().is_none());
        let found = match planned {
            Some(plan) if *monitor.state() != SafetyState::Untracked && !seen.is_empty() => {
                let load = job.ready_pick_place().map(|pp| pp.attached());
                let (now_readings, _) = look(&collision.0, &root.kinematics, None, &root.positions(&states), &seen, s);
                seen.iter()
                    .zip(&now_readings)
                    // Clear of the robot where it stands (else the monitor's).
                    .filter(|(p, r)| r.distance > s.separation(r.distance, 0.0, !p.hands.is_empty(), p.age).distance() + s.resume_margin)
                    .filter_map(|(p, _)| {
                        let n = nearest_along(&collision.0, &root.kinematics, &plan.trajectory, load.as_ref(), p, STEP);
                        let needed = s.separation(n.distance, 0.0, !p.hands.is_empty(), p.age).distance();
                        (n.distance <= needed).then(|| PathConflict { person: p.id.clone(), distance: n.distance, needed, tool: n.tool })
                    })
                    .min_by(|a, b| (a.distance - a.needed).total_cmp(&(b.distance - b.needed)))
            }
            _ => None,
        };
        match (found, had) {
            (Some(c), Some(h)) if c.person == h.person && (c.distance - h.distance).abs() < 0.01 => {}
            (Some(c), _) => {
                if had.is_none_or(|h| h.person != c.person) {
                    info!("robot {}: the planned path passes {:.2} m from {} (S_p {:.2} m)", root.model.name, c.distance, c.person, c.needed);
                }
                commands.entity(robot).insert(c);
            }
            (None, Some(_)) => {
                commands.entity(robot).remove::<PathConflict>();
            }
            (None, None) => {}
        }
    }
}
