//! A robot's reach envelope (`cobuild_robot::reach`): the base's path is its
//! track's travel, the radius what the maker's arm reaches from it, and
//! postures sampled apart from the envelope's own all fall inside it.

use cobuild_robot::kinematics::{Kinematics, Rng};
use cobuild_robot::placement::Placement;
use cobuild_robot::RobotDescription;
use cobuild_task::Site;

fn arm(rel: &str, args: &[&str], placement: Placement) -> RobotDescription {
    let robots = cobuild_testkit::fixture("robots");
    RobotDescription {
        file: Some(robots.join(rel)),
        xacro_args: args.iter().map(|s| s.to_string()).collect(),
        package_paths: vec![robots],
        placement,
        ..Default::default()
    }
}

/// The envelope of `d` on the lab, and how far past it any of `n` postures
/// sampled with another seed gets (negative: all inside).
fn envelope(d: &RobotDescription, n: usize) -> (cobuild_task::Reach, f64) {
    let model = d.load().unwrap_or_else(|e| panic!("{e}"));
    let kin = Kinematics::new(&model, d.placement.base(&Site::drywall_lab()));
    let reach = cobuild_robot::reach::reach(&model, &kin);
    let mut rng = Rng::new(42);
    let mut worst = f64::NEG_INFINITY;
    for _ in 0..n {
        let q = kin.random_state(&mut rng);
        let p = kin.tool_pose(&q).translation.vector;
        worst = worst.max(reach.distance(p.into()) - reach.radius);
    }
    (reach, worst)
}

#[test]
fn an_arm_on_a_track_reaches_along_its_travel_as_far_as_its_maker_rates_it() {
    let track = Placement::Track { start: [-0.5, -1.35], end: [2.0, -1.35], height: 0.27 };
    let (r, worst) = envelope(&arm("abb_experimental/abb_irb4600_support/urdf/irb4600_60_205.xacro", &[], track), 2000);
    // The base's path runs the track's 2.5 m along x, 1.35 m out from the wall.
    assert!((r.from[0] + 0.5).abs() < 1e-6 && (r.to[0] - 2.0).abs() < 1e-6, "{r:?}");
    assert!((r.from[1] + 1.35).abs() < 1e-6 && (r.to[1] + 1.35).abs() < 1e-6, "{r:?}");
    // ABB rates the IRB 4600-60/2.05 for 2.05 m from its wrist centre to axis 1;
    // from the base on its carriage, with the tool flange, a little more.
    assert!((2.05..2.9).contains(&r.radius), "{r:?}");
    assert!(worst < 0.02 * r.radius, "a posture sampled apart lies {worst:.3} m outside {r:?}");
    // Beyond the track's end by more than that, nothing.
    let [x, y, z] = r.to;
    assert!(!r.reaches([x + r.radius + 0.01, y, z]));
    assert!(r.reaches([x + r.radius - 0.01, y, z]));
}

#[test]
fn an_arm_bolted_down_reaches_around_one_point() {
    let fixed = Placement::Fixed { position: [1.0, -1.35, 0.0], yaw_degrees: 0.0 };
    let (r, worst) = envelope(&arm("ur_description/urdf/ur.urdf.xacro", &["ur_type:=ur10e", "name:=ur"], fixed), 2000);
    assert_eq!(r.from, r.to, "{r:?}");
    // Universal Robots rates the UR10e for 1.3 m.
    assert!((1.2..1.6).contains(&r.radius), "{r:?}");
    assert!(worst < 0.02 * r.radius, "a posture sampled apart lies {worst:.3} m outside {r:?}");
    // The same robot gives the same envelope (seeded).
    let (again, _) = envelope(&arm("ur_description/urdf/ur.urdf.xacro", &["ur_type:=ur10e", "name:=ur"], Placement::Fixed { position: [1.0, -1.35, 0.0], yaw_degrees: 0.0 }), 0);
    assert_eq!(again, r);
}

#[test]
fn a_track_longer_than_a_turn_is_its_whole_travel() {
    // The built-in arm's own track: the travel its joint's limits give.
    let model = cobuild_robot::model::RobotModel::built_in().unwrap();
    let base = cobuild_robot::site::robot_base_for(&Site::drywall_lab());
    let kin = Kinematics::new(&model, base);
    let r = cobuild_robot::reach::reach(&model, &kin);
    let travel = kin.upper[0] - kin.lower[0];
    assert!(travel > 2.0 * std::f64::consts::PI, "the built-in track is {travel} m");
    let along: f64 = (0..3).map(|i| (r.to[i] - r.from[i]).powi(2)).sum::<f64>().sqrt();
    assert!((along - travel).abs() < 1e-6, "the path runs {along} m of the track's {travel} m");
}
