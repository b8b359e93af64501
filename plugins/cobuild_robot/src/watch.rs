//! What a robot's people monitor sees in a frame, without Bevy: for each
//! person, the least distance to the robot's moving parts and its load, now
//! and over the part of its trajectory it could still cover before stopping,
//! and how fast its nearest part comes toward them ([`look`]); the rules that
//! judge it are [`crate::separation`]'s.

use k::nalgebra as na;

use crate::collision::{Attached, CollisionModel, Obstacle};
use crate::kinematics::Kinematics;
use crate::separation::{PersonReading, SeparationSettings};
use crate::trajectory::Trajectory;

/// A person seen by the head only: a capsule of this radius from the floor
/// to the head.
pub const PERSON_RADIUS: f64 = 0.25;
/// A tracked hand: a ball of this radius.
pub const HAND_RADIUS: f64 = 0.1;

/// The trajectory step the horizon is sampled at, seconds.
pub const SAMPLE: f64 = 0.05;

/// A person as the monitor measures them (the robots' world frame, z up,
/// the floor at z = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Seen {
    pub id: String,
    pub head: [f64; 3],
    pub hands: Vec<[f64; 3]>,
    /// The age of the data, seconds.
    pub age: f64,
    pub remote: bool,
}

impl Seen {
    /// The person as obstacles: the floor-to-head capsule, then each hand.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        person_obstacles(&self.id, self.head, &self.hands)
    }
}

/// The distance between two points on the floor plan (x and y; z ignored).
pub fn floor_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A person as obstacles: the floor-to-head capsule, then each hand's ball.
pub fn person_obstacles(id: &str, head: [f64; 3], hands: &[[f64; 3]]) -> Vec<Obstacle> {
    let [x, y, z] = head;
    let foot = [x, y, PERSON_RADIUS.min(z)];
    let mut out = vec![Obstacle::capsule(id, foot, head, PERSON_RADIUS)];
    out.extend(hands.iter().map(|h| Obstacle::ball(id, *h, HAND_RADIUS)));
    out
}

/// The motion a robot is playing: its trajectory, how far into it, and
/// what the tool carries between its attach and release events.
#[derive(Clone, Copy)]
pub struct Playing<'a> {
    pub trajectory: &'a Trajectory,
    pub t: f64,
    pub load: Option<&'a Attached>,
}

/// The readings of `people` from one robot, and the speed (m/s) of its
/// fastest point at full speed. `still`: its joint positions where no motion
/// is playing.
pub fn look(
    collision: &CollisionModel,
    kinematics: &Kinematics,
    playing: Option<Playing<'_>>,
    still: &[f64],
    people: &[Seen],
    settings: &SeparationSettings,
) -> (Vec<PersonReading>, f64) {
    let q_at = |t: f64| -> Vec<f64> {
        playing.and_then(|p| p.trajectory.sample(t).map(|(q, _)| q)).unwrap_or_else(|| still.to_vec())
    };
    let held_at = |t: f64| playing.and_then(|p| p.load.filter(|_| p.trajectory.holding_at(t)));
    let t0 = playing.map_or(0.0, |p| p.t);
    let now = kinematics.link_poses(&q_at(t0));
    // Where it will be, SAMPLE by SAMPLE, as far as it could still get
    // before it stops (the reaction time and its stopping time, at full
    // speed along the trajectory); the first sample at least.
    let mut samples: Vec<(f64, Vec<na::Isometry3<f64>>, Option<&Attached>)> = Vec::new();
    let mut speed = 0.0;
    if playing.is_some() {
        let next = kinematics.link_poses(&q_at(t0 + SAMPLE));
        speed = fastest_point(collision, &now, &next, held_at(t0)) / SAMPLE;
        let ahead = settings.reaction_time + speed / settings.stopping_deceleration;
        samples.push((SAMPLE, next, held_at(t0 + SAMPLE)));
        let mut k = 2.0;
        while k * SAMPLE <= ahead + 1e-9 {
            let t = t0 + k * SAMPLE;
            samples.push((k * SAMPLE, kinematics.link_poses(&q_at(t)), held_at(t)));
            k += 1.0;
        }
    }
    let readings = people
        .iter()
        .map(|p| {
            let obstacles = p.obstacles();
            let clearance = |links: &[na::Isometry3<f64>], held: Option<&Attached>| {
                obstacles.iter().map(|o| collision.clearance_to(links, held, o)).fold(f64::INFINITY, f64::min)
            };
            let d_now = clearance(&now, held_at(t0));
            let mut distance = d_now;
            // How fast it comes toward them: the steepest closing over the
            // horizon (a path that turns toward them counts before it turns).
            let mut approach: f64 = if playing.is_some() { f64::NEG_INFINITY } else { 0.0 };
            for (after, links, held) in &samples {
                let d = clearance(links, *held);
                distance = distance.min(d);
                approach = approach.max((d_now - d) / after);
            }
            PersonReading {
                id: p.id.clone(),
                distance,
                approach,
                hands: !p.hands.is_empty(),
                age: p.age.max(0.0),
                remote: p.remote,
            }
        })
        .collect();
    (readings, speed)
}

/// How far the robot's fastest point (a corner of a moving shape's box, or
/// of its load's) moves between two states.
fn fastest_point(collision: &CollisionModel, a: &[na::Isometry3<f64>], b: &[na::Isometry3<f64>], held: Option<&Attached>) -> f64 {
    let (mut pa, mut pb) = (Vec::new(), Vec::new());
    collision.probe_points(a, held, &mut pa);
    collision.probe_points(b, held, &mut pb);
    pa.iter().zip(&pb).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max)
}

/// Where a planned motion comes nearest a person, over the whole of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Nearest {
    /// The least distance (m) from the robot's moving parts and its load.
    pub distance: f64,
    /// When, seconds into the motion.
    pub t: f64,
    /// Where the tool is then (the robots' world frame).
    pub tool: [f64; 3],
}

/// Where `trajectory` (carrying `load` between its attach and release
/// events) comes nearest `person`, sampled every `step` s from its start to
/// its end: what the monitor would meet along the way, before it starts.
pub fn nearest_along(
    collision: &CollisionModel,
    kinematics: &Kinematics,
    trajectory: &Trajectory,
    load: Option<&Attached>,
    person: &Seen,
    step: f64,
) -> Nearest {
    let obstacles = person.obstacles();
    let end = trajectory.duration();
    let mut best = Nearest { distance: f64::INFINITY, t: 0.0, tool: [0.0; 3] };
    let mut t: f64 = 0.0;
    loop {
        if let Some((q, _)) = trajectory.sample(t.min(end)) {
            let links = kinematics.link_poses(&q);
            let held = load.filter(|_| trajectory.holding_at(t.min(end)));
            let d = obstacles.iter().map(|o| collision.clearance_to(&links, held, o)).fold(f64::INFINITY, f64::min);
            if d < best.distance {
                let tool = kinematics.tool_pose(&q).translation.vector;
                best = Nearest { distance: d, t: t.min(end), tool: [tool.x, tool.y, tool.z] };
            }
        }
        if t >= end {
            break;
        }
        t += step.max(1e-3);
    }
    best
}
