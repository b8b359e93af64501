//! The space a robot takes: where it is at one state, and what a motion
//! sweeps — boxes in the site frame ([`SpaceBox`]): for each [`WINDOW`] of
//! the motion, one per moving collision shape (and one for the load it
//! carries), each the union over that stretch sampled finely. A site
//! authority reserves a motion's swept space against the other robots' while
//! it runs; sliced in time, a box around a long motion does not take in
//! everything between its ends.

use cobuild_task::SpaceBox;

use crate::collision::{Attached, CollisionModel};
use crate::kinematics::Kinematics;
use crate::trajectory::Trajectory;

/// How often a motion is sampled for its swept space, seconds. At the
/// planner's speeds a tool moves a few centimetres between samples; a
/// reservation's clearance is meant to cover that.
pub const SAMPLE_STEP: f64 = 0.05;

/// How long a stretch of motion one set of boxes covers, seconds: a tool
/// moves well under a metre in it at the planner's speeds.
pub const WINDOW: f64 = 1.0;

/// Where the robot is at `q`: a box per moving shape, and one around `load`.
pub fn space_at(collision: &CollisionModel, kin: &Kinematics, q: &[f64], load: Option<&Attached>) -> Vec<SpaceBox> {
    collision.shape_boxes(&kin.link_poses(q), load)
}

/// What `trajectory` sweeps: for each [`WINDOW`] of it, per moving shape,
/// the box around it at every sample of that stretch (its ends included, so
/// the stretches meet), and the load's box while it is carried (from the
/// start if `held_at_start`).
pub fn swept_space(
    collision: &CollisionModel,
    kin: &Kinematics,
    trajectory: &Trajectory,
    load: Option<&Attached>,
    held_at_start: bool,
) -> Vec<SpaceBox> {
    let duration = trajectory.duration();
    let n = (duration / SAMPLE_STEP).ceil().max(1.0) as usize;
    let mut out = Vec::new();
    // The stretch under way: its shapes' boxes, and the load's.
    let mut shapes: Vec<SpaceBox> = Vec::new();
    let mut carried: Option<SpaceBox> = None;
    let mut window_end = WINDOW;
    for i in 0..=n {
        let t = (i as f64 * SAMPLE_STEP).min(duration);
        let Some((q, _)) = trajectory.sample(t) else { continue };
        let holding = held_at_start || trajectory.holding_at(t);
        let load = load.filter(|_| holding);
        let boxes = space_at(collision, kin, &q, load);
        // The shapes' boxes first, the load's (when held) last.
        let (arm, rest) = boxes.split_at(boxes.len() - usize::from(load.is_some()));
        if shapes.is_empty() {
            shapes = arm.to_vec();
        } else {
            for (s, b) in shapes.iter_mut().zip(arm) {
                *s = s.union(b);
            }
        }
        if let Some(b) = rest.first() {
            carried = Some(carried.map_or(*b, |c| c.union(b)));
        }
        // A stretch ends; this sample starts the next one too.
        if t + 1e-9 >= window_end && i < n {
            out.append(&mut shapes);
            out.extend(carried.take());
            shapes = arm.to_vec();
            carried = rest.first().copied();
            window_end += WINDOW;
        }
    }
    out.append(&mut shapes);
    out.extend(carried);
    out
}
