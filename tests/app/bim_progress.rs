//! `cobuild bim export-progress` and `bim progress`: a journal's work goes
//! into the site's IFC model and comes back as the same installed state.
//! (The IFC side — the records, IfcOpenShell's validation — is tested in
//! cobuild_bim's own tests.)

use cobuild_task::{EventKind, Journal, Site, Task};

use crate::{cobuild, stdout_of};

fn task(target: &str, destination: &str) -> Task {
    Task { target: target.into(), destination: destination.into() }
}

#[test]
fn a_sessions_progress_goes_into_the_model_and_reads_back_to_the_same_state() {
    let dir = tempfile::tempdir().unwrap();
    let journal = dir.path().join("journal.sqlite");
    let site = Site::drywall_lab();
    {
        // What the app writes as tasks are approved, run and end.
        let mut j = Journal::open(&journal, &site).unwrap();
        for (kind, t, detail) in [
            (EventKind::Approved, task("501", "602"), ""),
            (EventKind::Started, task("501", "602"), ""),
            (EventKind::Completed, task("501", "602"), ""),
            (EventKind::Approved, task("502", "604"), ""),
            (EventKind::Started, task("502", "604"), ""),
            (EventKind::Failed, task("502", "604"), "the gripper lost the panel"),
            (EventKind::Approved, task("504", "606"), ""),
            (EventKind::Completed, task("504", "606"), ""),
            (EventKind::Approved, task("503", "608"), ""),
        ] {
            j.append(kind, &t, detail).unwrap();
        }
    }
    let out_ifc = dir.path().join("with-progress.ifc");
    let out = cobuild()
        .args(["--journal"])
        .arg(&journal)
        .args(["bim", "export-progress", "-o"])
        .arg(&out_ifc)
        .output()
        .unwrap();
    let said = stdout_of(&out);
    assert!(said.contains("3 task(s)") && said.contains("2 completed, 1 failed, 0 interrupted"), "{said}");
    assert!(said.contains("still open, not exported: panel 503 on stud 608"), "{said}");

    // Read back: the same installed state as the journal's own recovery.
    let out = cobuild().args(["bim", "progress", "--json"]).arg(&out_ifc).output().unwrap();
    let report: serde_json::Value = serde_json::from_str(&stdout_of(&out)).unwrap();
    let mut j = Journal::open(&journal, &site).unwrap();
    let recovered = j.recover(&site).unwrap();
    let expected: serde_json::Map<String, serde_json::Value> = recovered
        .state
        .installed()
        .map(|t| (t.target.to_string(), serde_json::Value::from(t.destination.to_string())))
        .collect();
    assert_eq!(report["installed"], serde_json::Value::Object(expected), "{report:#}");
    assert_eq!(report["tasks"].as_array().unwrap().len(), 3, "{report:#}");
    assert_eq!(report["tasks"][1]["status"], "FAILED");
    assert!(report["refused"].as_array().unwrap().is_empty(), "{report:#}");
    // The model with its progress is still a site the app opens.
    let text = cobuild().arg("--site").arg(&out_ifc).args(["bim", "progress"]).arg(&out_ifc).output().unwrap();
    assert!(stdout_of(&text).contains("installed: 501 on 602, 504 on 606"));

    // Clear refusals: no journal, and a second export into the exported model.
    let out = cobuild()
        .arg("--journal")
        .arg(dir.path().join("none.sqlite"))
        .args(["bim", "export-progress", "-o"])
        .arg(dir.path().join("x.ifc"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("no journal at") && err.contains("none.sqlite"), "{err}");
    assert!(!dir.path().join("none.sqlite").exists(), "a journal was made by looking for one");
    let out = cobuild()
        .arg("--site")
        .arg(&out_ifc)
        .arg("--journal")
        .arg(&journal)
        .args(["bim", "export-progress", "-o"])
        .arg(dir.path().join("twice.ifc"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("already holds Cobuild's progress"), "{err}");
}

/// Inside the app: F9 writes the model with the session journal's work
/// beside the journal, and the status line says so; an export that can't be
/// made (a site without a model) says why there instead.
#[test]
fn f9_in_the_app_exports_the_sessions_progress_beside_the_journal() {
    use bevy::prelude::*;
    use cobuild::desktop::SessionInfo;
    use cobuild::desktop::progress::{EXPORT_KEY, ProgressExportPlugin, SiteModelFile};
    use cobuild_plugins::CobuildPlugins;
    use cobuild_task::TaskState;
    use cobuild_testkit::Headless;

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lab.sqlite");
    let site = Site::drywall_lab();
    let mut journal = Journal::open(&path, &site).unwrap();
    for kind in [EventKind::Approved, EventKind::Started, EventKind::Completed] {
        journal.append(kind, &task("502", "604"), "").unwrap();
    }
    let model = cobuild_bim::import::import_ifc(cobuild::BUILT_IN_SITE, "built-in", &mut |_| {}).unwrap();
    let file = SiteModelFile { path: None, ids: Some(cobuild_bim::progress::ModelIds::of(&model)) };
    let info = SessionInfo { mode: "desktop mode".into(), journal: path.clone(), notice: None, interrupted: Vec::new() };
    let mut h = Headless::new().with_assets().build_with(move |app| {
        app.add_plugins(CobuildPlugins::new(TaskState::new(site), Some(model), journal))
            .add_plugins(ProgressExportPlugin)
            .insert_resource(file)
            .insert_resource(info)
            .init_resource::<ButtonInput<KeyCode>>();
    });
    h.steps(2);
    h.world_mut().resource_mut::<ButtonInput<KeyCode>>().press(EXPORT_KEY);
    h.step();
    let written = dir.path().join("lab-progress.ifc");
    let notice = h.resource::<SessionInfo>().notice.clone().unwrap_or_default();
    assert!(written.is_file(), "{notice}");
    assert!(notice.starts_with("progress exported: ") && notice.contains("1 completed"), "{notice}");
    let out = cobuild().args(["bim", "progress"]).arg(&written).output().unwrap();
    assert!(stdout_of(&out).contains("installed: 502 on 604"));

    // No model to write into: said, nothing written.
    h.world_mut().resource_mut::<SiteModelFile>().ids = None;
    h.send(cobuild::desktop::progress::ExportProgress { output: Some(dir.path().join("none.ifc")) });
    h.step();
    let notice = h.resource::<SessionInfo>().notice.clone().unwrap_or_default();
    assert!(notice.starts_with("progress not exported: this site is not from an IFC model"), "{notice}");
    assert!(!dir.path().join("none.ifc").exists());
}
