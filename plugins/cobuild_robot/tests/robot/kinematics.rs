use cobuild_robot::kinematics::{Kinematics, Rng};
use cobuild_robot::model::JointKind;
use cobuild_robot::nalgebra as na;

use crate::{built_in, close};

#[test]
fn the_built_in_robot_is_a_six_axis_arm_on_a_track_with_a_tool_frame() {
    let m = built_in();
    assert_eq!(m.dof(), 7);
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["track", "a1", "a2", "a3", "a4", "a5", "a6"]);
    assert_eq!(m.joints[0].kind, JointKind::Prismatic);
    assert!(m.joints[1..].iter().all(|j| j.kind == JointKind::Revolute));
    assert!(m.joints.iter().all(|j| j.velocity > 0.0 && j.lower < j.upper));
    assert_eq!(m.tool_link, "tool0");
    assert_eq!(m.root_link, "track_rail");
    // Visual and collision geometry on the moving links, inertials on all with mass.
    for l in ["carriage", "link_1", "link_2", "link_3", "link_4", "link_5", "vacuum_gripper"] {
        let link = m.link(l).unwrap();
        assert!(!link.visuals.is_empty() && !link.collisions.is_empty(), "{l}");
    }
    assert!(m.urdf.links.iter().filter(|l| l.name != "tool0").all(|l| l.inertial.mass.value > 0.0));
}

/// Hand-computed from the URDF's joint origins (see assets/robots/kr120_track.urdf).
#[test]
fn forward_kinematics_matches_hand_computed_poses() {
    let m = built_in();
    let base = na::Isometry3::translation(1.0, -1.35, 0.0);
    let kin = Kinematics::new(&m, base);
    // Zero: upper arm up, forearm forward along x. Offsets along x after a1:
    // 0.32 + 0.35 + 0.65 + 0.2 + 0.21 = 1.73; heights 0.12 + 0.15 + 0.6 + 1.0 + 0.04.
    let p = kin.tool_pose(&[0.0; 7]);
    assert!(close(&p.translation.vector, &na::Vector3::new(2.73, -1.35, 1.91), 1e-9), "{p}");
    // The tool's z axis points out along x.
    assert!(close(&(p.rotation * na::Vector3::z()), &na::Vector3::x(), 1e-9));

    // Track 2 m along, a1 a quarter turn: the arm points along +y.
    let h = std::f64::consts::FRAC_PI_2;
    let p = kin.tool_pose(&[2.0, h, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(close(&p.translation.vector, &na::Vector3::new(3.0, -1.35 + 1.73, 1.91), 1e-9), "{p}");
    assert!(close(&(p.rotation * na::Vector3::z()), &na::Vector3::y(), 1e-9));

    // a2 tilts the upper arm forward by θ (about +y: z → (sin θ, 0, cos θ)); the
    // forearm's offsets from a3 to the tool, (0.35, 0, 0.04) + (1.06, 0, 0), turn
    // with it: (x cos θ + z sin θ, 0, −x sin θ + z cos θ).
    let th: f64 = 1.2;
    let (s, c) = th.sin_cos();
    let p = kin.tool_pose(&[0.0, 0.0, th, 0.0, 0.0, 0.0, 0.0]);
    let (fx, fz) = (1.41, 0.04);
    let want = na::Vector3::new(1.0 + 0.32 + s + fx * c + fz * s, -1.35, 0.87 + c - fx * s + fz * c);
    assert!(close(&p.translation.vector, &want, 1e-9), "{p} vs {want}");
    let tool_z = na::Vector3::new(c, 0.0, -s);
    assert!(close(&(p.rotation * na::Vector3::z()), &tool_z, 1e-9));

    // The track alone moves every link by its travel.
    let a = kin.link_poses(&[0.0; 7]);
    let b = kin.link_poses(&[1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let rail = m.links.iter().position(|l| l.name == "track_rail").unwrap();
    for (i, (pa, pb)) in a.iter().zip(&b).enumerate() {
        let d = pb.translation.vector - pa.translation.vector;
        let want = if i == rail { 0.0 } else { 1.5 };
        assert!((d.x - want).abs() < 1e-9 && d.y.abs() < 1e-9, "{}: {d}", m.links[i].name);
    }
}

/// IK round trips: random states within the limits → their tool poses → IK from
/// a random seed reaches every pose within its tolerance.
#[test]
fn ik_reaches_poses_of_random_states_from_random_seeds() {
    let m = built_in();
    let kin = Kinematics::new(&m, na::Isometry3::identity());
    let mut rng = Rng::new(42);
    let n = 200;
    let mut solved = 0;
    for _ in 0..n {
        let q = kin.random_state(&mut rng);
        let target = kin.tool_pose(&q);
        let seed = kin.random_state(&mut rng);
        if let Some(sol) = kin.inverse(&target, &seed, &mut rng, |_| true) {
            let got = kin.tool_pose(&sol);
            assert!((got.translation.vector - target.translation.vector).norm() < 2e-4);
            assert!(got.rotation.angle_to(&target.rotation) < 2e-3);
            for (i, v) in sol.iter().enumerate() {
                assert!(*v >= kin.lower[i] - 1e-9 && *v <= kin.upper[i] + 1e-9, "joint {i}: {v}");
            }
            solved += 1;
        }
    }
    // The benchmark measures the rate on 1,000; here, no regression below 98 %.
    assert!(solved * 100 >= n * 98, "{solved} of {n}");
}

#[test]
fn ik_from_the_state_itself_stays_there_and_unreachable_poses_fail() {
    let m = built_in();
    let kin = Kinematics::new(&m, na::Isometry3::identity());
    let mut rng = Rng::new(1);
    let q = vec![1.0, 0.3, 0.2, 0.9, 0.1, 0.6, -0.2];
    let target = kin.tool_pose(&q);
    let sol = kin.inverse(&target, &q, &mut rng, |_| true).unwrap();
    let moved = sol.iter().zip(&q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-3, "seeded at the answer, IK keeps it: {sol:?}");
    // 10 m up: out of reach.
    let far = na::Isometry3::translation(2.0, 0.0, 10.0);
    assert!(kin.inverse(&far, &q, &mut rng, |_| true).is_none());
    // A NaN target is refused, not iterated on.
    let nan = na::Isometry3::translation(f64::NAN, 0.0, 1.0);
    assert!(kin.inverse(&nan, &q, &mut rng, |_| true).is_none());
}

/// The planner's forward kinematics (joint origins and axes, no locks) and k's
/// chain agree on every link, on the built-in robot at random states.
#[test]
fn fast_forward_kinematics_agrees_with_ks_chain() {
    let m = built_in();
    let base = na::Isometry3::new(na::Vector3::new(0.3, -1.2, 0.05), na::Vector3::z() * 0.4);
    let kin = Kinematics::new(&m, base);
    let mut rng = Rng::new(9);
    for _ in 0..100 {
        let q = kin.random_state(&mut rng);
        let fast = kin.link_poses(&q);
        let reference = kin.link_poses_k(&q);
        for (i, (a, b)) in fast.iter().zip(&reference).enumerate() {
            assert!((a.translation.vector - b.translation.vector).norm() < 1e-9, "{}", m.links[i].name);
            assert!(a.rotation.angle_to(&b.rotation) < 1e-9, "{}", m.links[i].name);
        }
    }
}

#[test]
fn ik_can_hold_the_track_exactly_where_the_seed_has_it() {
    let m = built_in();
    let kin = Kinematics::new(&m, na::Isometry3::identity());
    let mut rng = Rng::new(5);
    let mut ok = 0;
    for _ in 0..50 {
        let q = kin.random_state(&mut rng);
        let target = kin.tool_pose(&q);
        let mut seed: Vec<f64> = q.iter().map(|v| v + rng.range(-0.3, 0.3)).collect();
        seed[0] = q[0];
        if let Some(sol) = kin.inverse_holding(&target, &seed, &[0]) {
            assert_eq!(sol[0], q[0], "the track stays");
            let got = kin.tool_pose(&sol);
            assert!((got.translation.vector - target.translation.vector).norm() < 2e-4);
            ok += 1;
        }
    }
    assert!(ok >= 45, "{ok} of 50");
}
