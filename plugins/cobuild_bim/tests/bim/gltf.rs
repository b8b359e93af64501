//! glTF with metadata: the fixture GLBs (IfcConvert, GlobalIds as node names)
//! and the extras other exporters write become the same BimElements.

use cobuild_bim::gltf::{element_from_node, is_global_id, BimSemantics};
use cobuild_bim::PropertyValue;

use crate::{fixture, import_path};

/// The node names of a .glb (its JSON chunk).
fn glb_nodes(path: &std::path::Path) -> Vec<(String, Option<String>)> {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..4], b"glTF");
    let len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    assert_eq!(&b[16..20], b"JSON");
    let json: serde_json::Value = serde_json::from_slice(&b[20..20 + len]).unwrap();
    json["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            (
                n["name"].as_str().unwrap_or_default().to_string(),
                n.get("extras").map(|e| e.to_string()),
            )
        })
        .collect()
}

#[test]
fn ifcconvert_nodes_match_the_ifc_elements_by_global_id() {
    for (glb, ifc) in [
        ("gltf/IfcOpenHouse_IFC4.glb", "ifc/IfcOpenHouse_IFC4.ifc"),
        ("gltf/duplex.glb", "ifc/duplex.ifc"),
    ] {
        let model = import_path(&fixture(ifc));
        let semantics = BimSemantics::from_model(&model);
        let nodes = glb_nodes(&fixture(glb));
        let elements: Vec<_> = nodes
            .iter()
            .filter_map(|(n, x)| element_from_node(n, x.as_deref(), &semantics))
            .collect();
        assert_eq!(elements.len(), nodes.len(), "{glb}: every node is an element");
        // IfcConvert also writes the spaces and openings; every node we imported
        // as an element gets its class, tag and property sets from the IFC.
        let known: Vec<_> = elements
            .iter()
            .filter(|e| semantics.0.contains_key(&e.global_id))
            .collect();
        assert!(
            known.len() * 10 >= elements.len() * 6,
            "{glb}: {} of {} nodes are elements of the IFC model",
            known.len(),
            elements.len()
        );
        for e in &known {
            assert_eq!(*e, &semantics.0[&e.global_id], "{glb}: {}", e.global_id);
        }
        assert!(known.iter().any(|e| e.class == "IfcWallStandardCase"), "{glb}");
    }
}

#[test]
fn extras_in_the_usual_spellings() {
    let none = BimSemantics::default();
    let e = element_from_node(
        "Panel A",
        Some(
            r#"{"GlobalId": "2hoO8_fkD7T9eJPdlaToJT", "IfcClass": "IfcPlate", "Tag": 501,
                "properties": {"Cobuild_Target": {"Size": "4x8", "Width": 1.2192}},
                "Pset_PlateCommon.IsExternal": false}"#,
        ),
        &none,
    )
    .unwrap();
    assert_eq!(e.global_id, "2hoO8_fkD7T9eJPdlaToJT");
    assert_eq!(e.class, "IfcPlate");
    assert_eq!(e.tag.as_deref(), Some("501"));
    assert_eq!(e.name.as_deref(), Some("Panel A"));
    assert_eq!(
        e.property("Cobuild_Target", "Size"),
        Some(&PropertyValue::Text("4x8".into()))
    );
    assert_eq!(
        e.property("Cobuild_Target", "Width"),
        Some(&PropertyValue::Real(1.2192))
    );
    assert_eq!(
        e.property("Pset_PlateCommon", "IsExternal"),
        Some(&PropertyValue::Bool(false))
    );
    // Lower-case keys (Rhino attribute user text exports).
    let e = element_from_node("x", Some(r#"{"guid": "abc-123", "type": "IfcMember", "tag": "602"}"#), &none)
        .unwrap();
    assert_eq!((e.global_id.as_str(), e.class.as_str()), ("abc-123", "IfcMember"));
    // A node that names nothing is not an element.
    assert!(element_from_node("Camera", None, &none).is_none());
    assert!(element_from_node("Mesh.001", Some("[1,2]"), &none).is_none());
    assert!(is_global_id("3g46_woBL6sugXeY5_WP6n"));
    assert!(!is_global_id("9g46_woBL6sugXeY5_WP6n"));
}

#[test]
fn the_plugin_tags_nodes_as_bevy_gltf_spawns_them() {
    use bevy::gltf::GltfExtras;
    use bevy::prelude::*;
    use cobuild_bim::prelude::*;
    let mut h = cobuild_testkit::Headless::new().build_with(|app| {
        app.add_plugins((BimPlugin::default(), GltfBimPlugin));
    });
    // What bevy_gltf puts on scene nodes: a Name, and GltfExtras where the file has them.
    let named = h.world_mut().spawn(Name::new("3g46_woBL6sugXeY5_WP6n")).id();
    let with_extras = h
        .world_mut()
        .spawn((
            Name::new("Panel"),
            GltfExtras {
                value: r#"{"GlobalId":"1omMjrueL1RBg$X8j2Z2J5","IfcClass":"IfcPlate","Tag":"501"}"#.into(),
            },
        ))
        .id();
    let primitive = h.world_mut().spawn(Name::new("Panel.Mesh.0")).id();
    h.steps(2);
    let w = h.world();
    assert_eq!(w.get::<BimElement>(named).unwrap().global_id, "3g46_woBL6sugXeY5_WP6n");
    assert_eq!(w.get::<BimElement>(with_extras).unwrap().class, "IfcPlate");
    assert!(w.get::<BimElement>(primitive).is_none());
    assert_eq!(h.resource::<BimIndex>().by_tag("501"), Some(with_extras));
}
