use std::path::Path;

use cobuild_robot::mesh::{self, MeshResolver};
use cobuild_robot::model::{RobotError, RobotModel};

/// A two-link URDF with `joint` between them and `extra` inside the robot.
fn urdf(joint: &str, extra: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="t">
  <link name="base"/>
  <link name="arm">
    <visual><geometry><box size="0.1 0.1 0.5"/></geometry></visual>
  </link>
  {joint}
  {extra}
</robot>"#
    )
}

const GOOD_JOINT: &str = r#"<joint name="j1" type="revolute">
    <parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/>
  </joint>"#;

fn load(text: &str) -> Result<RobotModel, RobotError> {
    RobotModel::from_str(text, "test.urdf", &MeshResolver::default(), None)
}

fn err(text: &str) -> String {
    load(text).expect_err("must be refused").to_string()
}

#[test]
fn a_good_two_link_urdf_loads() {
    let m = load(&urdf(GOOD_JOINT, "")).unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.tool_link, "arm", "the end of the chain, without a tool0");
}

#[test]
fn unknown_joint_types_name_the_joint() {
    let e = err(&urdf(&GOOD_JOINT.replace("revolute", "ball"), ""));
    assert!(e.contains("test.urdf") && e.contains("\"j1\"") && e.contains("\"ball\""), "{e}");
    let e = err(&urdf(&GOOD_JOINT.replace("revolute", "floating"), ""));
    assert!(e.contains("\"j1\"") && e.contains("not supported"), "{e}");
}

#[test]
fn nan_limits_and_zero_axes_name_the_joint() {
    let e = err(&urdf(&GOOD_JOINT.replace(r#"upper="1""#, r#"upper="nan""#), ""));
    assert!(e.contains("\"j1\"") && e.contains("not numbers"), "{e}");
    let e = err(&urdf(&GOOD_JOINT.replace(r#"xyz="0 0 1""#, r#"xyz="0 0 0""#), ""));
    assert!(e.contains("\"j1\"") && e.contains("axis"), "{e}");
    let e = err(&urdf(&GOOD_JOINT.replace(r#"lower="-1""#, r#"lower="2""#), ""));
    assert!(e.contains("\"j1\"") && e.contains("above its upper"), "{e}");
}

#[test]
fn joint_loops_and_dangling_links_are_refused() {
    // A second joint into the same child: a loop, which URDF can't describe.
    let loop_joint = r#"<joint name="j2" type="fixed"><parent link="base"/><child link="arm"/></joint>"#;
    let e = err(&urdf(GOOD_JOINT, loop_joint));
    assert!(e.contains("\"j2\"") && e.contains("loop"), "{e}");
    // A cycle: arm → base as well.
    let back = r#"<joint name="j2" type="fixed"><parent link="arm"/><child link="base"/></joint>"#;
    let e = err(&urdf(GOOD_JOINT, back));
    assert!(e.contains("loop"), "{e}");
    // A joint to a link that isn't there.
    let e = err(&urdf(&GOOD_JOINT.replace(r#"child link="arm""#, r#"child link="ghost""#), ""));
    assert!(e.contains("\"j1\"") && e.contains("\"ghost\""), "{e}");
    // Two unconnected parts.
    let e = err(&urdf(GOOD_JOINT, r#"<link name="loose"/>"#));
    assert!(e.contains("unconnected") && e.contains("loose"), "{e}");
}

#[test]
fn a_missing_mesh_names_the_link_and_where_it_was_looked_for() {
    let dir = tempfile::tempdir().unwrap();
    let hand = |geometry: &str| {
        urdf(
            GOOD_JOINT,
            &format!(
                r#"<link name="hand">{geometry}</link>
           <joint name="j3" type="fixed"><parent link="arm"/><child link="hand"/></joint>"#
            ),
        )
    };
    let mesh = r#"<geometry><mesh filename="package://gripper/meshes/hand.stl"/></geometry>"#;
    let path = dir.path().join("robot.urdf");
    // A missing collision mesh: the robot can't be checked for collisions.
    std::fs::write(&path, hand(&format!("<collision>{mesh}</collision>"))).unwrap();
    let e = RobotModel::from_file(&path, &[dir.path().to_path_buf()], None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("robot.urdf") && e.contains("\"hand\"") && e.contains("hand.stl"), "{e}");
    assert!(e.contains(&dir.path().join("gripper").display().to_string()), "{e}");
    // A missing visual mesh: named, and the link drawn with its collision shape.
    std::fs::write(
        &path,
        hand(&format!(
            r#"<visual>{mesh}</visual><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>"#
        )),
    )
    .unwrap();
    let m = RobotModel::from_file(&path, &[dir.path().to_path_buf()], None).unwrap();
    assert_eq!(m.fallbacks.len(), 1, "{:?}", m.fallbacks);
    assert!(m.fallbacks[0].contains("hand.stl") && m.fallbacks[0].contains("not found"), "{:?}", m.fallbacks);
    assert!(matches!(m.link("hand").unwrap().visuals[0].shape, cobuild_robot::model::Shape::Box { .. }));
    std::fs::write(&path, hand(&format!("<visual>{mesh}</visual>"))).unwrap();
    // Put it there: it loads.
    let meshes = dir.path().join("gripper/meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    std::fs::write(
        meshes.join("hand.stl"),
        "solid h\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid h\n",
    )
    .unwrap();
    let m = RobotModel::from_file(&path, &[dir.path().to_path_buf()], None).unwrap();
    assert_eq!(m.link("hand").unwrap().visuals.len(), 1);
}

#[test]
fn garbage_is_a_parse_error_naming_the_file() {
    let e = err("<robot name='x'><link name='a'><visual><geometry><box size='1 1'/>");
    assert!(e.starts_with("test.urdf"), "{e}");
    let missing = RobotModel::from_file(Path::new("/nonexistent/r.urdf"), &[], None).unwrap_err();
    assert!(matches!(missing, RobotError::Read { .. }), "{missing}");
    assert!(missing.to_string().contains("/nonexistent/r.urdf"));
}

#[test]
fn meshes_read_stl_both_ways_and_obj_and_refuse_broken_ones() {
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    // Binary STL: one triangle.
    let mut bin = vec![0u8; 80];
    bin.extend(1u32.to_le_bytes());
    bin.extend([0u8; 12]);
    for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]] {
        for c in v {
            bin.extend(c.to_le_bytes());
        }
    }
    bin.extend([0u8; 2]);
    let m = mesh::load(&file("one.stl", &bin)).unwrap();
    assert_eq!(m.triangles.len(), 1);
    assert_eq!(m.bounds().unwrap().1, [1.0, 2.0, 0.0]);
    assert!(m.colors.is_empty());
    // ASCII STL.
    let ascii = "solid h\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 3 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid h\n";
    assert_eq!(mesh::load(&file("a.stl", ascii.as_bytes())).unwrap().bounds().unwrap().1, [3.0, 1.0, 0.0]);
    // Truncated: neither binary nor ASCII; the error names the file.
    let e = mesh::load(&file("cut.stl", &bin[..100])).unwrap_err().to_string();
    assert!(e.contains("cut.stl"), "{e}");
    // OBJ with a quad (two triangles) and v/t/n forms.
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf 1/1/1 2/1/1 3/1/1\n";
    let m = mesh::load(&file("quad.obj", obj.as_bytes())).unwrap();
    assert_eq!(m.triangles.len(), 3);
    assert_eq!(m.bounds().unwrap(), ([0.0, 0.0, 0.0], [1.0, 1.0, 0.0]));
    let e = mesh::load(&file("bad.obj", b"v 0 0 0\nf 1 2 3\n")).unwrap_err().to_string();
    assert!(e.contains("bad.obj"), "{e}");
    // Not a mesh format at all.
    let e = mesh::load(&file("hand.ply", b"ply\n")).unwrap_err().to_string();
    assert!(e.contains("hand.ply") && e.contains("not supported"), "{e}");
}
