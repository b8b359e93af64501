//! The people on the site and each robot's protective zone, drawn in the
//! scene (where the app draws gizmos: the desktop, and VR, whose views draw
//! the same scene):
//!
//! - each robot's zone, a ring on the floor round its base out to where its
//!   arm reaches now plus the separation it keeps from someone standing
//!   still there (S_p at rest, for a person seen by the head only: 1.24 m by
//!   default) — green while it runs at full speed, amber while slowed, red
//!   while stopped (and grey while nobody is tracked: it is not watching);
//! - where a robot's planned path passes too near someone
//!   ([`super::conflict::PathConflict`]): a red ball where the tool is then,
//!   and a red line to them;
//! - each person as the monitors take them: the floor-to-head capsule
//!   (0.25 m) and their tracked hands, in the colour of the strictest robot
//!   they hold back (white where they hold none back; grey where their data
//!   is too old to count).

use bevy::prelude::*;
use cobuild_robot::people::{PERSON_RADIUS, PeopleSettings, Person, SafetyMonitor};
use cobuild_robot::separation::SafetyState;
use cobuild_robot::{JointState, RobotRoot};

use crate::scene::site_frame;

/// A state's colour: green, amber, red; grey while nobody is tracked.
pub fn state_colour(state: &SafetyState) -> Color {
    match state {
        SafetyState::Untracked => Color::srgb(0.6, 0.6, 0.6),
        SafetyState::Running => Color::srgb(0.1, 0.8, 0.2),
        SafetyState::Slowed { .. } => Color::srgb(1.0, 0.65, 0.0),
        SafetyState::Stopped(_) => Color::srgb(1.0, 0.0, 0.0),
    }
}

/// How strict a state is (the strictest robot colours a person).
fn strictness(state: &SafetyState) -> u8 {
    match state {
        SafetyState::Untracked | SafetyState::Running => 0,
        SafetyState::Slowed { .. } => 1,
        SafetyState::Stopped(_) => 2,
    }
}

/// A robot's zone on the floor: its base (site frame) and the ring's radius
/// (m): how far its arm reaches from the base now, on the floor plan, plus
/// S_p at rest.
pub fn zone_of(base: [f64; 3], tool: [f64; 3], settings: &PeopleSettings) -> ([f64; 3], f64) {
    let reach = cobuild_robot::watch::floor_distance(tool, base);
    // Far off (v_h, not the nearer one), standing still, head only, fresh.
    let at_rest = settings.separation.separation(f64::INFINITY, 0.0, false, 0.0).distance();
    ([base[0], base[1], 0.0], reach + at_rest)
}

fn scene(p: [f64; 3]) -> Vec3 {
    site_frame() * Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

/// A ring on the floor (the scene's x-z plane) round `centre` (site frame).
fn floor_ring(gizmos: &mut Gizmos, centre: [f64; 3], radius: f32, colour: Color) {
    let at = Isometry3d::new(scene(centre), Quat::from_rotation_x(std::f32::consts::FRAC_PI_2));
    gizmos.circle(at, radius, colour).resolution(64);
}

pub(crate) fn draw_people_and_zones(
    mut gizmos: Gizmos,
    time: Res<Time>,
    settings: Res<PeopleSettings>,
    people: Query<&Person>,
    robots: Query<(&RobotRoot, &SafetyMonitor)>,
    conflicts: Query<&super::conflict::PathConflict>,
    states: Query<&JointState>,
) {
    // A planned path too near someone: the tool's place nearest them, and
    // a line to them.
    for c in &conflicts {
        let red = Color::srgb(1.0, 0.0, 0.0);
        gizmos.sphere(Isometry3d::from_translation(scene(c.tool)), 0.15, red);
        if let Some(p) = people.iter().find(|p| p.id == c.person) {
            gizmos.line(scene(c.tool), scene([p.head[0], p.head[1], c.tool[2]]), red);
        }
    }
    for (root, monitor) in &robots {
        let (base, tool) = root.base_and_tool(&states);
        let (centre, radius) = zone_of(base, tool, &settings);
        let colour = state_colour(monitor.state());
        floor_ring(&mut gizmos, centre, radius as f32, colour);
        // Twice, a hand's breadth apart, to be seen from afar.
        floor_ring(&mut gizmos, centre, radius as f32 - 0.05, colour);
    }
    let now = time.elapsed_secs_f64();
    for p in &people {
        let holding = robots
            .iter()
            .map(|(_, m)| m.state())
            .filter(|s| s.person() == Some(p.id.as_str()))
            .max_by_key(|s| strictness(s));
        let stale = p.is_stale(now, &settings.separation);
        let colour = match holding {
            _ if stale => Color::srgb(0.5, 0.5, 0.5),
            Some(s) => state_colour(s),
            None => Color::WHITE,
        };
        let r = PERSON_RADIUS as f32;
        let foot = [p.head[0], p.head[1], 0.0];
        floor_ring(&mut gizmos, foot, r, colour);
        floor_ring(&mut gizmos, p.head, r, colour);
        let (bottom, top) = (scene(foot), scene(p.head));
        for k in 0..8 {
            let a = k as f32 * std::f32::consts::TAU / 8.0;
            let side = Vec3::new(a.cos() * r, 0.0, a.sin() * r);
            gizmos.line(bottom + side, top + side, colour);
        }
        for h in &p.hands {
            gizmos.sphere(Isometry3d::from_translation(scene(*h)), cobuild_robot::people::HAND_RADIUS as f32, colour);
        }
    }
}
