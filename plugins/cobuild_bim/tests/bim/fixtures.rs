//! Every shared IFC fixture imports; counts per class and mesh counts are checked
//! against web-ifc's (the fixture README's table).

use cobuild_bim::BimModel;

use crate::{fixture, import_path};

/// Products with a mesh, split the way web-ifc counts them: building elements
/// and the site's terrain, without spaces (web-ifc leaves `IfcSpace` out of its
/// mesh stream by default).
fn web_ifc_comparable(m: &BimModel) -> (usize, usize) {
    let elements = m.elements.iter().filter(|e| !e.parts.is_empty()).count();
    let sites = m
        .spatial
        .iter()
        .filter(|n| n.class == "IfcSite" && !n.parts.is_empty())
        .count();
    let spaces = m
        .spatial
        .iter()
        .filter(|n| n.class == "IfcSpace" && !n.parts.is_empty())
        .count();
    (elements + sites, spaces)
}

fn check(file: &str, schema: &str, unit: f64, web_ifc: Option<usize>, classes: &[(&str, usize)]) -> BimModel {
    let m = import_path(&fixture(&format!("ifc/{file}")));
    let (comparable, spaces) = web_ifc_comparable(&m);
    eprintln!(
        "{file}: {} elements, {comparable} meshed (+{spaces} spaces), {} meshes, skipped {:?}",
        m.elements.len(),
        m.mesh_count(),
        m.skipped
    );
    assert_eq!(m.schema, schema, "{file}");
    assert!((m.length_unit - unit).abs() < 1e-12, "{file}: unit {}", m.length_unit);
    if let Some(n) = web_ifc {
        assert_eq!(comparable, n, "{file}: meshed products vs web-ifc's {n}");
    }
    let counts = m.counts();
    for (class, n) in classes {
        assert_eq!(counts.get(class), Some(n), "{file}: {class} in {counts:?}");
    }
    assert!(m.skipped.is_empty(), "{file}: skipped {:?}", m.skipped);
    assert!(m.elements.iter().all(|e| e.bim.global_id.len() == 22), "{file}: GlobalIds");
    m
}

#[test]
fn duplex_revit_ifc2x3() {
    let m = check(
        "duplex.ifc",
        "IFC2X3",
        1.0,
        Some(215),
        &[("IfcWallStandardCase", 56), ("IfcWindow", 24), ("IfcDoor", 14), ("IfcSlab", 21)],
    );
    let storeys: Vec<_> = m.storeys().filter_map(|s| s.name.clone()).collect();
    for s in ["Level 1", "Level 2", "Roof", "T/FDN"] {
        assert!(storeys.iter().any(|x| x == s), "{storeys:?}");
    }
    // Semantics: a door keeps its property sets, typed.
    let door = m.elements.iter().find(|e| e.bim.class == "IfcDoor").unwrap();
    assert!(!door.bim.properties.is_empty(), "door properties");
    assert!(door.bim.storey.is_some());
}

#[test]
fn fzk_haus_archicad_ifc4() {
    // web-ifc makes 83; we mesh 82 building elements and the terrain of the site
    // (83), and leave the three IfcVirtualElements (space boundaries, no body) out.
    check(
        "AC20-FZK-Haus.ifc",
        "IFC4",
        1.0,
        Some(83),
        &[("IfcMember", 42), ("IfcWallStandardCase", 13), ("IfcWindow", 11), ("IfcDoor", 5)],
    );
}

#[test]
fn ifcopenhouse_in_millimetres() {
    let m = check(
        "IfcOpenHouse_IFC4.ifc",
        "IFC4",
        0.001,
        Some(35),
        &[("IfcWallStandardCase", 4), ("IfcWindow", 5), ("IfcDoor", 1)],
    );
    // Millimetres became metres: the house is a few metres across, not thousands.
    let (mut lo, mut hi) = (bevy::math::DVec3::splat(f64::MAX), bevy::math::DVec3::splat(f64::MIN));
    for e in &m.elements {
        if let Some((a, b)) = e.bounds(&m.geometries) {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    let size = hi - lo;
    assert!(size.x > 5.0 && size.x < 30.0 && size.z > 2.0 && size.z < 15.0, "{size:?}");
}

#[test]
fn revit_2021_sample_project() {
    check(
        "tested_sample_project.ifc",
        "IFC2X3",
        1.0,
        Some(93),
        &[("IfcFurnishingElement", 35), ("IfcMember", 31), ("IfcPlate", 12)],
    );
}

#[test]
fn assorted_entities() {
    // No web-ifc count in the table; two distribution points, both meshed.
    let m = check("Sample_entities.ifc", "IFC2X3", 0.001, None, &[("IfcElectricDistributionPoint", 2)]);
    assert_eq!(m.elements.iter().filter(|e| !e.parts.is_empty()).count(), 2);
}
