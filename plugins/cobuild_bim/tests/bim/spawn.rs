//! The plugin in a headless world: loading off the main thread with progress,
//! the spatial tree as parents and children, meshes, the index.

use bevy::prelude::*;
use cobuild_bim::prelude::*;
use cobuild_bim::Phase;
use cobuild_testkit::{Headless, HeadlessApp};

use crate::{fixture, repo};

fn app(per_frame: usize) -> HeadlessApp {
    Headless::new().with_assets().build_with(|app| {
        app.add_plugins(BimPlugin {
            settings: BimSettings {
                spawn_per_frame: per_frame,
                ..default()
            },
        });
    })
}

/// Steps until the load ends; returns the phases seen while it ran.
fn run_load(h: &mut HeadlessApp) -> (Vec<Phase>, Vec<BimLoaded>, Vec<BimLoadFailed>) {
    let mut phases = Vec::new();
    let (mut loaded, mut failed) = (Vec::new(), Vec::new());
    let start = std::time::Instant::now();
    while loaded.is_empty() && failed.is_empty() {
        assert!(start.elapsed().as_secs() < 120, "the load never finished");
        h.step();
        let w = h.world_mut();
        let mut q = w.query::<&BimLoading>();
        for l in q.iter(w) {
            if phases.last() != Some(&l.progress.phase) {
                phases.push(l.progress.phase);
            }
        }
        loaded.extend(h.drain::<BimLoaded>());
        failed.extend(h.drain::<BimLoadFailed>());
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    (phases, loaded, failed)
}

#[test]
fn the_lab_arrives_as_a_spatial_tree_with_meshes_and_an_index() {
    let mut h = app(5);
    h.send(LoadBim {
        path: repo("assets/sites/drywall-lab.ifc"),
    });
    let (phases, loaded, failed) = run_load(&mut h);
    assert!(failed.is_empty(), "{failed:?}");
    assert_eq!(loaded.len(), 1);
    assert_eq!(loaded[0].elements, 17);
    // 17 elements at 5 a frame: spawning took frames of its own, after the worker.
    assert_eq!(phases.last(), Some(&Phase::Spawning), "{phases:?}");
    h.step(); // the index is kept in PostUpdate

    let w = h.world_mut();
    let index = w.resource::<BimIndex>();
    let stud = index.by_tag("602").expect("stud 602 in the index");
    let gid = index.ids_of(stud).unwrap().0.to_string();
    assert_eq!(index.by_global_id(&gid), Some(stud));
    let e = w.entity(stud);
    assert_eq!(e.get::<BimElement>().unwrap().class, "IfcMember");
    assert!(e.get::<Mesh3d>().is_some() && e.get::<MeshMaterial3d<StandardMaterial>>().is_some());
    let placement = e.get::<BimPlacement>().unwrap().0;
    assert!((placement.w_axis.x - 0.6096).abs() < 1e-9);
    // stud → storey → building → site → project → model root.
    let mut chain = Vec::new();
    let mut at = e.get::<ChildOf>().map(|c| c.parent());
    while let Some(p) = at {
        let pe = w.entity(p);
        chain.push(pe.get::<BimSpatial>().map(|s| s.class.clone()).unwrap_or_else(|| "root".into()));
        at = pe.get::<ChildOf>().map(|c| c.parent());
    }
    assert_eq!(chain, ["IfcBuildingStorey", "IfcBuilding", "IfcSite", "IfcProject", "root"]);
    let root = w.entity(loaded[0].root);
    let info = root.get::<BimModelInfo>().expect("model info on the root");
    assert_eq!(info.schema, "IFC4");
    assert_eq!(info.counts.get("IfcPlate"), Some(&4));
    assert!(root.get::<BimLoading>().is_none());
    // Instanced studs share one mesh asset; panels share one material (one colour).
    let mut q = w.query::<(&BimElement, &Mesh3d, &MeshMaterial3d<StandardMaterial>)>();
    let studs: std::collections::HashSet<_> = q
        .iter(w)
        .filter(|(b, _, _)| b.predefined_type.as_deref() == Some("STUD"))
        .map(|(_, m, _)| m.0.id())
        .collect();
    assert_eq!(studs.len(), 1);
    let panel_mats: std::collections::HashSet<_> = q
        .iter(w)
        .filter(|(b, _, _)| b.class == "IfcPlate")
        .map(|(_, _, m)| m.0.id())
        .collect();
    assert_eq!(panel_mats.len(), 1);
}

#[test]
fn a_big_model_loads_while_frames_go_on() {
    let mut h = app(50);
    h.send(LoadBim {
        path: fixture("ifc/duplex.ifc"),
    });
    let before = h.frames();
    let (phases, loaded, _) = run_load(&mut h);
    assert_eq!(loaded.len(), 1);
    // Frames ran while the worker parsed and meshed: the app was never blocked.
    assert!(phases.contains(&Phase::Parsing) || phases.contains(&Phase::Geometry), "{phases:?}");
    assert!(h.frames() - before > 5, "only {} frames", h.frames() - before);
    assert!(h.resource::<BimIndex>().len() >= 200);
}

#[test]
fn a_file_that_is_not_ifc_fails_with_its_name_and_leaves_nothing() {
    let mut h = app(100);
    let path = cobuild_testkit::package_dir().join("tests/bim/corpus/not-ifc.txt");
    h.send(LoadBim { path });
    let (_, loaded, failed) = run_load(&mut h);
    assert!(loaded.is_empty());
    assert_eq!(failed.len(), 1);
    assert!(failed[0].error.contains("not-ifc.txt") && failed[0].error.contains("not an IFC file"), "{}", failed[0].error);
    h.step();
    assert_eq!(h.count::<BimLoading>(), 0);
    assert_eq!(h.count::<BimElement>(), 0);
}
