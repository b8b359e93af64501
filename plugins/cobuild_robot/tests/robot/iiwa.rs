//! A URDF written elsewhere: the KUKA LBR iiwa that pybullet ships
//! (`pybullet_data/kuka_iiwa/model.urdf`, relative OBJ visuals and STL
//! collisions). `.ci/run` installs pybullet; where it is absent the test says so
//! and passes without checking.

use std::path::PathBuf;
use std::process::Command;

use cobuild_robot::collision::CollisionModel;
use cobuild_robot::kinematics::{Kinematics, Rng};
use cobuild_robot::model::{RobotModel, Shape};
use cobuild_robot::nalgebra as na;

fn iiwa_urdf() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("PYBULLET_DATA") {
        return Some(PathBuf::from(dir).join("kuka_iiwa/model.urdf"));
    }
    let python = std::env::var("COBUILD_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(&python)
        .args(["-c", "import pybullet_data; print(pybullet_data.getDataPath())"])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let dir = String::from_utf8(out.stdout).ok()?;
    Some(PathBuf::from(dir.trim()).join("kuka_iiwa/model.urdf"))
}

#[test]
fn pybullets_kuka_iiwa_loads_with_its_meshes_and_moves() {
    let Some(path) = iiwa_urdf().filter(|p| p.is_file()) else {
        eprintln!(
            "SKIPPED: pybullet is not installed (scripts/setup --test-peers installs it); \
             the KUKA iiwa URDF was not checked"
        );
        return;
    };
    let m = RobotModel::from_file(&path, &[], None).unwrap();
    assert_eq!(m.dof(), 7, "seven revolute joints");
    assert_eq!(m.links.len(), 8, "lbr_iiwa_link_0 … _7");
    assert_eq!(m.tool_link, "lbr_iiwa_link_7");
    // Every link but the base has a mesh visual (OBJ) and a mesh collision (STL).
    let mut objs = 0;
    let mut stls = 0;
    for l in &m.links {
        for p in l.visuals.iter().chain(&l.collisions) {
            if let Shape::Mesh { path, mesh, .. } = &p.shape {
                assert!(!mesh.triangles.is_empty(), "{}", path.display());
                match path.extension().and_then(|e| e.to_str()) {
                    Some("obj") => objs += 1,
                    Some("stl") => stls += 1,
                    _ => {}
                }
            }
        }
    }
    assert!(objs >= 7 && stls >= 7, "{objs} OBJ, {stls} STL");

    // Straight up at zero: the flange link sits on the sum of the offsets.
    let kin = Kinematics::new(&m, na::Isometry3::identity());
    let p = kin.tool_pose(&[0.0; 7]);
    let h = 0.1575 + 0.2025 + 0.2045 + 0.2155 + 0.1845 + 0.2155 + 0.081;
    assert!((p.translation.vector - na::Vector3::new(0.0, 0.0, h)).norm() < 1e-6, "{p}");

    // IK round trips on it too.
    let mut rng = Rng::new(3);
    let mut ok = 0;
    for _ in 0..50 {
        let q = kin.random_state(&mut rng);
        let target = kin.tool_pose(&q);
        let seed = kin.random_state(&mut rng);
        if kin.inverse(&target, &seed, &mut rng, |_| true).is_some() {
            ok += 1;
        }
    }
    assert!(ok >= 48, "{ok} of 50");

    // Its collision meshes become hulls; it is free of itself straight up.
    let col = CollisionModel::new(&m, &kin);
    assert!(col.check(&kin, &[0.0; 7], &[], None, None).is_none());
}
