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
    /// The plan it was found on (a new plan is checked before it can start).
    plan: usize,
}

impl PathConflict {
    /// Whether it was found on this plan.
    pub fn is_of(&self, plan: &std::sync::Arc<cobuild_robot::plan::Plan>) -> bool {
        self.plan == std::sync::Arc::as_ptr(plan) as usize
    }
}

/// How often a planned path is checked again (s of the app's clock); a new
/// plan at once, and one whose task is approved each frame until it starts.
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
    mut checked: Local<std::collections::HashMap<Entity, (usize, f64)>>,
) {
    let now = time.elapsed_secs_f64();
    let s = &settings.separation;
    let seen: Vec<Seen> = people.iter().map(|p| p.seen(now)).collect();
    for (robot, job, root, collision, monitor, had) in &robots {
        let planned = job.ready().and_then(|(_, plan)| plan.as_ref().ok()).filter(|_| job.executing().is_none());
        // A new plan at once, and each frame while its task is approved and
        // about to start (this runs between the planning and the start: it
        // starts on what the people are now); else every EVERY.
        let id = planned.map_or(0, |p| std::sync::Arc::as_ptr(p) as usize);
        let starting = planned.is_some() && job.approved().is_some_and(|t| job.ready().is_some_and(|(r, _)| r == t));
        if !starting && checked.get(&robot).is_some_and(|&(was, at)| was == id && now - at < EVERY) {
            continue;
        }
        checked.insert(robot, (id, now));
        let found = match planned {
            Some(plan) if *monitor.state() != SafetyState::Untracked && !seen.is_empty() => {
                let load = job.ready_pick_place().map(|pp| pp.attached());
                let (now_readings, _) = look(&collision.0, &root.kinematics, None, &root.positions(&states), &seen, s);
                seen.iter()
                    .zip(&now_readings)
                    // Clear of the robot where it stands (within S_p it is the
                    // monitor's: a protective stop).
                    .filter(|(p, r)| r.distance > s.separation(r.distance, 0.0, !p.hands.is_empty(), p.age).distance())
                    .filter_map(|(p, _)| {
                        let n = nearest_along(&collision.0, &root.kinematics, &plan.trajectory, load.as_ref(), p, STEP);
                        let needed = s.separation(n.distance, 0.0, !p.hands.is_empty(), p.age).distance();
                        // Once found, kept until they are the margin beyond it
                        // (no flicker at the boundary).
                        let kept = had.is_some_and(|h| h.person == p.id && h.plan == id);
                        let limit = if kept { needed + s.resume_margin } else { needed };
                        (n.distance <= limit).then(|| PathConflict { person: p.id.clone(), distance: n.distance, needed, tool: n.tool, plan: id })
                    })
                    .min_by(|a, b| (a.distance - a.needed).total_cmp(&(b.distance - b.needed)))
            }
            _ => None,
        };
        match (found, had) {
            (Some(c), Some(h)) if c == *h => {}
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
