//! Issues as BCF 2.1: what Cobuild writes, bcf-client (IfcOpenShell's BCF
//! library) reads back — topics, GlobalIds, cameras, snapshots.

use cobuild_bim::bcf::{uuid_of, write_bcf, Camera, Topic};
use cobuild_testkit::ifc::read_bcf;

/// Bytes standing for a snapshot (the reader hands them back as they are;
/// the app's render test checks a real one).
fn png() -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    out.extend((0..200u32).map(|i| (i * 7 % 251) as u8));
    out
}

#[test]
fn a_bcf_export_reads_back_in_bcf_client() {
    let snapshot = png();
    let topics = vec![
        Topic {
            guid: uuid_of("failed/1"),
            title: "Panel 502 on stud 604 failed".into(),
            description: "the gripper lost the panel <at 30 %> & stopped".into(),
            topic_type: "Error".into(),
            labels: vec!["Cobuild".into(), "failed".into()],
            created_ms: 1_797_582_605_000,
            components: vec!["2O2Fr$t4X7Zf8NOew3FLOH".into(), "1NveXMaiFA9IPbQduLcjRy".into()],
            camera: Camera { position: [1.0, -3.0, 1.7], direction: [0.0, 1.0, 0.0], up: [0.0, 0.0, 1.0], fov_deg: 55.0 },
            snapshot: Some(snapshot.clone()),
        },
        Topic {
            guid: uuid_of("refused/2"),
            title: "Refused: install panel 507 on stud 602".into(),
            description: "There is no panel 507 on this site.".into(),
            topic_type: "Issue".into(),
            labels: vec!["Cobuild".into(), "refused".into()],
            created_ms: 1_797_582_700_000,
            components: vec![],
            camera: Camera::looking_at(&[[0.6, 0.0, 1.2]]),
            snapshot: None,
        },
    ];
    let zip = write_bcf("drywall-lab", "drywall-lab.ifc", Some("0yg26E0z9lZjw40sma4qJn"), &topics);
    // The same issues, the same file.
    assert_eq!(zip, write_bcf("drywall-lab", "drywall-lab.ifc", Some("0yg26E0z9lZjw40sma4qJn"), &topics));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("issues.bcf");
    std::fs::write(&path, &zip).unwrap();
    let Some(report) = read_bcf(&path) else { return };
    assert_eq!(report["version"], "2.1", "{report:#}");
    assert_eq!(report["project"], "drywall-lab");
    let read = report["topics"].as_array().unwrap();
    assert_eq!(read.len(), 2, "{report:#}");
    let t = read.iter().find(|t| t["guid"] == topics[0].guid).unwrap();
    assert_eq!(t["title"], "Panel 502 on stud 604 failed");
    assert_eq!(t["description"], "the gripper lost the panel <at 30 %> & stopped");
    assert_eq!(t["type"], "Error");
    assert_eq!(t["labels"], serde_json::json!(["Cobuild", "failed"]));
    assert_eq!(t["comments"][0], "the gripper lost the panel <at 30 %> & stopped");
    assert_eq!(t["header_files"][0], "drywall-lab.ifc");
    let v = &t["viewpoints"][0];
    let mut selected: Vec<&str> = v["selected"].as_array().unwrap().iter().map(|g| g.as_str().unwrap()).collect();
    selected.sort();
    assert_eq!(selected, ["1NveXMaiFA9IPbQduLcjRy", "2O2Fr$t4X7Zf8NOew3FLOH"]);
    assert_eq!(v["camera"]["position"], serde_json::json!([1.0, -3.0, 1.7]));
    assert_eq!(v["camera"]["fov"], 55.0);
    assert_eq!(v["snapshot_bytes"], snapshot.len());
    let t = read.iter().find(|t| t["guid"] == topics[1].guid).unwrap();
    assert_eq!(t["viewpoints"][0]["snapshot_bytes"], 0);
    assert!(t["viewpoints"][0]["selected"].as_array().unwrap().is_empty());
    // The default camera looks at what it is given.
    let c = Camera::looking_at(&[[0.6, 0.0, 1.2]]);
    let to = [0.6 - c.position[0], 0.0 - c.position[1], 1.2 - c.position[2]];
    let len = (to[0] * to[0] + to[1] * to[1] + to[2] * to[2]).sqrt();
    let dot = (to[0] * c.direction[0] + to[1] * c.direction[1] + to[2] * c.direction[2]) / len;
    assert!((dot - 1.0).abs() < 1e-9 && c.up[2] > 0.0);
}
