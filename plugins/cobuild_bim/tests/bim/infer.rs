//! Sites from models without Cobuild's property sets: a framed wall built by
//! IfcOpenShell the way authoring tools write one (testkit/framed_wall.py —
//! a layered IfcWall, an IfcElementAssembly of typed IfcMembers, a window in
//! an opening, the boards as IfcCovering and IfcBuildingElementPart placed at
//! their corners) becomes the lab's site by class and geometry; models where
//! nothing fits say why.

use cobuild_bim::infer::{infer_site, standard_size};
use cobuild_bim::site::{inputs_of, site_from_elements, site_from_inferred, SiteMapping};
use cobuild_testkit::ifc::framed_wall;

use bevy::math::{DQuat, DVec3};

/// How far apart two poses are: metres, radians.
fn apart(a: &cobuild_task::Pose, b: &cobuild_task::Pose) -> (f64, f64) {
    let d = DVec3::from_array(a.translation).distance(DVec3::from_array(b.translation));
    (d, DQuat::from_array(a.rotation).angle_between(DQuat::from_array(b.rotation)))
}

use crate::{import_path, import_text, lab_text};

#[test]
fn standard_sheets_are_named_by_their_feet() {
    let ft = 0.3048;
    assert_eq!(standard_size(4.0 * ft, 8.0 * ft).as_deref(), Some("4x8"));
    assert_eq!(standard_size(8.0 * ft + 0.01, 4.0 * ft).as_deref(), Some("4x8"));
    assert_eq!(standard_size(4.0 * ft, 4.0 * ft).as_deref(), Some("4x4"));
    assert_eq!(standard_size(2.0 * ft, 2.0 * ft).as_deref(), Some("2x2"));
    assert_eq!(standard_size(4.0 * ft, 8.0 * ft + 0.03), None);
    assert_eq!(standard_size(1.1, 2.0), None);
}

#[test]
fn a_framed_wall_as_authoring_tools_write_it_becomes_the_labs_site() {
    let dir = tempfile::tempdir().unwrap();
    let Some(path) = framed_wall(dir.path(), "framed.ifc", &[]) else { return };
    let model = import_path(&path);
    let mapping = SiteMapping::default();
    assert!(
        !model.elements.iter().any(|e| mapping.targets.matches(&e.bim)),
        "the model carries no Cobuild property sets"
    );
    let inferred = infer_site("framed.ifc", inputs_of(&model)).unwrap();
    let report = inferred.report.join("\n");
    let site = site_from_inferred("framed-wall", inferred, mapping.left_to_right).unwrap();

    let sizes: Vec<(&str, &str)> = site.targets().iter().map(|t| (t.id.as_str(), t.size.as_str())).collect();
    assert_eq!(sizes, [("501", "4x8"), ("502", "4x8"), ("503", "4x8"), ("504", "4x4")], "{report}");
    let areas: Vec<(&str, Vec<&str>)> =
        site.areas().map(|d| (d.id.as_str(), d.accepts.iter().map(String::as_str).collect())).collect();
    assert_eq!(
        areas,
        [
            ("602", vec!["4x8", "4x4"]),
            ("604", vec!["4x8", "4x4"]),
            // Under the window's sill: 1.30 m clear.
            ("606", vec!["4x4"]),
            ("608", vec!["4x8", "4x4"]),
        ],
        "{report}"
    );
    assert!(report.contains("1.300 m clear under IfcMember Sill W1-1"), "{report}");
    assert!(report.contains("9 studs at 0.610 m on centre"), "{report}");
    assert_eq!(site.destinations().len(), 9, "every stud is a destination");

    // The poses are where the lab's generator puts the same boards and studs
    // (it places them in Cobuild's convention; the authoring tool put its
    // placements at the corners): the geometry decides.
    let lab = import_text(&lab_text());
    let lab = site_from_elements("lab", inputs_of(&lab), &mapping).unwrap();
    for t in site.targets() {
        let l = lab.targets().iter().find(|l| l.id == t.id).unwrap();
        let (d, a) = apart(&t.pose, &l.pose);
        assert!(d < 1e-3 && a < 1e-3, "board {}: {:?} against the lab's {:?}", t.id, t.pose, l.pose);
    }
    for s in site.destinations() {
        let l = lab.destination(s.id.as_str()).unwrap();
        let (d, a) = apart(&s.pose, &l.pose);
        assert!(d < 1e-3 && a < 1e-3, "stud {}: {:?} against the lab's {:?}", s.id, s.pose, l.pose);
    }
}

#[test]
fn where_nothing_fits_the_model_says_why() {
    let dir = tempfile::tempdir().unwrap();
    // Studs 16 in on centre: a 4 ft board's edges fall between studs.
    let Some(sixteen) = framed_wall(dir.path(), "sixteen.ifc", &["--spacing-in", "16"]) else { return };
    let e = infer_site("sixteen.ifc", inputs_of(&import_path(&sixteen))).unwrap_err();
    assert!(e.to_string().contains("no stud has studs half a board's width to either side (1.219 m)"), "{e}");
    // Boards of no standard size.
    let odd = framed_wall(dir.path(), "odd.ifc", &["--odd-boards"]).unwrap();
    let e = infer_site("odd.ifc", inputs_of(&import_path(&odd))).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("odd.ifc") && s.contains("no board is a standard sheet") && s.contains("501 (IfcCovering, 2.134 × 1.067"), "{s}");
    // A real model Cobuild did not write, with dozens of plates none of which
    // is a sheet: the message names a few and counts the rest.
    let house = crate::fixture("ifc/tested_sample_project.ifc");
    let e = infer_site("house.ifc", inputs_of(&import_path(&house))).unwrap_err().to_string();
    assert!(e.contains("no board is a standard sheet") && e.contains(" more)") && e.len() < 600, "{e}");
}
