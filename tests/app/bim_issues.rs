//! Issues as BCF: a refusal the worker marks, a failure and an interruption
//! from the journal go into a BCF 2.1 file that bcf-client (IfcOpenShell's
//! BCF library) reads with the right GlobalIds; under Xvfb the marked
//! refusal carries the camera and the window's snapshot.

use std::path::Path;
use std::process::Command;

use cobuild::desktop::issues::{issues_dir, IssuesPlugin, MarkAllRefusals};
use cobuild::desktop::SessionInfo;
use cobuild_plugins::robot as app_robot;
use cobuild_task::{EventKind, Journal, Site, Task, TaskState};
use cobuild_testkit::ifc::read_bcf;

use crate::render::{render_or_skip, xvfb_display};
use crate::robot::{session_plus, step_until};
use crate::{cobuild, stdout_of};

fn lab_guids() -> std::collections::HashMap<String, String> {
    let loaded = cobuild::load_site(&cobuild::config::Config::default()).unwrap();
    cobuild_bim::progress::ModelIds::of(loaded.bim.as_ref().unwrap()).global_ids
}

/// A headless session on the lab, its journal at `journal`, keeping issues
/// as the desktop does (with `--mark-refusals`'s marking where `mark_all`).
fn issues_session(journal: &Path, say: &[&str], mark_all: bool) -> cobuild_testkit::HeadlessApp {
    let site = Site::drywall_lab();
    let info = SessionInfo { mode: "desktop mode".into(), journal: journal.to_path_buf(), notice: None, interrupted: Vec::new() };
    let fixed = app_robot::static_obstacles(&site, None);
    session_plus(None, Journal::open(journal, &site).unwrap(), TaskState::new(site), None, fixed, say, move |app| {
        app.add_plugins(IssuesPlugin).insert_resource(info);
        if mark_all {
            app.insert_resource(MarkAllRefusals);
        }
    })
}

/// `cobuild --journal J bim export-bcf -o OUT`, which must succeed: what it said.
fn export_bcf(journal: &Path, out: &Path) -> String {
    stdout_of(&cobuild().arg("--journal").arg(journal).args(["bim", "export-bcf", "-o"]).arg(out).output().unwrap())
}

#[test]
fn marked_refusals_failures_and_interruptions_become_bcf_topics_with_their_guids() {
    let dir = tempfile::tempdir().unwrap();
    let journal = dir.path().join("lab.sqlite");
    let site = Site::drywall_lab();
    {
        let mut j = Journal::open(&journal, &site).unwrap();
        let t = |a: &str, b: &str| Task { target: a.into(), destination: b.into() };
        j.append(EventKind::Approved, &t("502", "604"), "").unwrap();
        j.append(EventKind::Failed, &t("502", "604"), "the vacuum gripper lost the panel").unwrap();
        j.append(EventKind::Approved, &t("503", "608"), "").unwrap();
        j.append(EventKind::Interrupted, &t("503", "608"), "").unwrap();
    }
    // A session where the worker's instruction is refused, and marked.
    let mut h = issues_session(&journal, &["install panel 507 on stud 602"], true);
    step_until(&mut h, "the refusal", |w| w.resource::<cobuild_dialogue::Dialogue>().robot_turns() >= 1);
    h.steps(3);
    drop(h);
    let records: Vec<_> = std::fs::read_dir(issues_dir(&journal)).unwrap().collect();
    assert_eq!(records.len(), 1, "one record (headless: no snapshot)");

    let out_bcf = dir.path().join("issues.bcf");
    let said = export_bcf(&journal, &out_bcf);
    assert!(said.contains("3 topic(s): 1 refused, 1 failed, 1 interrupted"), "{said}");
    let Some(report) = read_bcf(&out_bcf) else { return };
    let topics = report["topics"].as_array().unwrap();
    let by = |label: &str| topics.iter().find(|t| t["labels"].as_array().unwrap().iter().any(|l| l == label)).unwrap();
    let guids = lab_guids();
    let selected = |t: &serde_json::Value| {
        let mut v: Vec<String> =
            t["viewpoints"][0]["selected"].as_array().unwrap().iter().map(|g| g.as_str().unwrap().to_owned()).collect();
        v.sort();
        v
    };
    let refused = by("refused");
    assert_eq!(refused["title"], "Refused: install panel 507 on stud 602", "{refused:#}");
    assert!(refused["description"].as_str().unwrap().contains("507"), "{refused:#}");
    assert_eq!(selected(refused), [guids["602"].clone()], "{refused:#}");
    let failed = by("failed");
    assert_eq!(failed["title"], "Failed: panel 502 on stud 604");
    assert_eq!(failed["description"], "the vacuum gripper lost the panel");
    let mut want = vec![guids["502"].clone(), guids["604"].clone()];
    want.sort();
    assert_eq!(selected(failed), want);
    let interrupted = by("interrupted");
    assert_eq!(interrupted["title"], "Interrupted: panel 503 on stud 608");
    assert!(interrupted["description"].as_str().unwrap().contains("check the robot"));
    // Every topic has a camera, looking at something.
    for t in topics {
        assert!(t["viewpoints"][0]["camera"]["fov"].as_f64().is_some_and(|f| f > 0.0), "{t:#}");
    }
}

#[test]
fn a_marked_refusal_under_xvfb_carries_the_window_s_snapshot_and_camera() {
    let Some(icd) = render_or_skip("a_marked_refusal_under_xvfb_carries_the_window_s_snapshot_and_camera") else {
        return;
    };
    let _cpu = crate::cpu_shared();
    let dir = tempfile::tempdir().unwrap();
    let journal = dir.path().join("lab.sqlite");
    let out = Command::new("timeout")
        .arg("400")
        .arg("xvfb-run")
        .args(xvfb_display())
        .args(["-s", "-screen 0 1024x768x24"])
        .arg(env!("CARGO_BIN_EXE_cobuild"))
        .arg("--screenshots")
        .arg(dir.path().join("shots"))
        .arg("--mark-refusals")
        .arg("--journal")
        .arg(&journal)
        .args(["--say", "install panel 507 on stud 602"])
        .env("WGPU_BACKEND", "vulkan")
        .env("VK_ICD_FILENAMES", icd)
        .env("RUST_LOG", "warn,cobuild::desktop::issues=info")
        .env_remove("COBUILD_SITE")
        .env_remove("COBUILD_XR")
        .output()
        .expect("xvfb-run starts");
    let log = format!("{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "exit {}\n{log}", out.status);
    assert!(log.contains("issue snapshot"), "{log}");
    let dir_issues = issues_dir(&journal);
    let png = std::fs::read_dir(&dir_issues)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "png"))
        .unwrap_or_else(|| panic!("no snapshot in {}\n{log}", dir_issues.display()));
    let png_bytes = std::fs::read(&png).unwrap();
    assert!(png_bytes.starts_with(b"\x89PNG\r\n\x1a\n") && png_bytes.len() > 10_000, "{}", png.display());

    let out_bcf = dir.path().join("issues.bcf");
    assert!(export_bcf(&journal, &out_bcf).contains("1 with a snapshot"));
    let Some(report) = read_bcf(&out_bcf) else { return };
    let topic = &report["topics"][0];
    let view = &topic["viewpoints"][0];
    // The same bytes (sha256sum, coreutils).
    let sum = Command::new("sha256sum").arg(&png).output().unwrap();
    let sum = String::from_utf8_lossy(&sum.stdout).split_whitespace().next().unwrap().to_owned();
    assert_eq!(view["snapshot_sha256"], sum.as_str(), "{report:#}");
    assert_eq!(view["snapshot_bytes"], png_bytes.len());
    assert_eq!(view["selected"][0], lab_guids()["602"], "{report:#}");
    // The desktop camera, in the model's frame: above the floor, looking
    // down at the site a little, Z up.
    let cam = &view["camera"];
    assert!(cam["position"][2].as_f64().unwrap() > 1.0, "{cam}");
    assert!(cam["direction"][2].as_f64().unwrap() < 0.0, "{cam}");
    assert!(cam["up"][2].as_f64().unwrap() > 0.5, "{cam}");
}

/// A task that ends short (here: Stop while the arm carries the board) is
/// recorded by the app as it happens, and becomes one topic, not two, with
/// the journal's interruption of the same task.
#[test]
fn a_task_stopped_in_the_app_is_recorded_once_and_exported_once() {
    use cobuild_robot::prelude::Phase;
    use cobuild_session::TaskApproved;

    use crate::robot::until_phase;

    let dir = tempfile::tempdir().unwrap();
    let journal = dir.path().join("lab.sqlite");
    let mut h = issues_session(&journal, &[], false);
    let task = Task { target: "504".into(), destination: "606".into() };
    h.send(TaskApproved { task: task.clone(), robot: None });
    until_phase(&mut h, Phase::Carry);
    h.send(cobuild_dialogue::StopRequested);
    step_until(&mut h, "the task to end", |w| {
        matches!(w.resource::<cobuild_dialogue::Dialogue>().approval, cobuild_dialogue::ApprovalState::Failed { .. })
    });
    h.steps(3);
    drop(h);
    let records = cobuild::desktop::issues::read_records(&issues_dir(&journal));
    assert_eq!(records.len(), 1, "{records:?}");
    assert_eq!(records[0].kind, "failed");
    assert_eq!(records[0].task, Some(("504".to_owned(), "606".to_owned())));
    assert_eq!(records[0].components, ["504", "606"]);

    let said = export_bcf(&journal, &dir.path().join("issues.bcf"));
    assert!(said.contains("1 topic(s): 0 refused, 1 failed, 0 interrupted"), "{said}");
}

/// `--mark-refusals` in a `--headless` session: each refusal is recorded
/// with the robot's words and the elements (no window: no snapshot), and
/// `bim export-bcf` writes their topics.
#[test]
fn marked_refusals_of_a_headless_session_become_bcf_topics() {
    let dir = tempfile::tempdir().unwrap();
    let journal = dir.path().join("lab.sqlite");
    {
        // Panel 502 went up in an earlier session.
        let mut j = Journal::open(&journal, &Site::drywall_lab()).unwrap();
        let t = Task { target: "502".into(), destination: "604".into() };
        for kind in [EventKind::Approved, EventKind::Started, EventKind::Completed] {
            j.append(kind, &t, "").unwrap();
        }
    }
    let out = cobuild()
        .args(["--headless", "--mark-refusals", "--journal"])
        .arg(&journal)
        .args(["--say", "install panel 507 on stud 602", "--say", "install panel 504 on stud 602", "--say", "undo"])
        .output()
        .unwrap();
    let said = stdout_of(&out);
    assert!(said.contains("robot> I can't do that"), "{said}");
    assert!(said.contains("Panel 502 is installed on stud 604, and I don't take panels down"), "{said}");
    let records: Vec<_> = std::fs::read_dir(issues_dir(&journal)).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(records.len(), 3, "three records, no snapshot: {records:?}");
    let out_bcf = dir.path().join("issues.bcf");
    let exported = export_bcf(&journal, &out_bcf);
    assert!(exported.contains("3 topic(s): 3 refused"), "{exported}");
    let Some(report) = read_bcf(&out_bcf) else { return };
    let titles: Vec<&str> = report["topics"].as_array().unwrap().iter().map(|t| t["title"].as_str().unwrap()).collect();
    assert!(titles.contains(&"Refused: install panel 504 on stud 602"), "{titles:?}");
    let mismatched = report["topics"].as_array().unwrap().iter().find(|t| t["title"] == "Refused: install panel 504 on stud 602").unwrap();
    assert!(mismatched["description"].as_str().unwrap().contains("4x4"), "the robot's words: {mismatched:#}");
    let guids = lab_guids();
    let mut selected: Vec<&str> = mismatched["viewpoints"][0]["selected"].as_array().unwrap().iter().map(|g| g.as_str().unwrap()).collect();
    selected.sort();
    let mut want = vec![guids["504"].as_str(), guids["602"].as_str()];
    want.sort();
    assert_eq!(selected, want, "{mismatched:#}");
    // The undo names the panel and its stud, though "undo" named neither.
    let undo = report["topics"].as_array().unwrap().iter().find(|t| t["title"] == "Refused: undo").unwrap();
    let mut selected: Vec<&str> = undo["viewpoints"][0]["selected"].as_array().unwrap().iter().map(|g| g.as_str().unwrap()).collect();
    selected.sort();
    let mut want = vec![guids["502"].as_str(), guids["604"].as_str()];
    want.sort();
    assert_eq!(selected, want, "{undo:#}");
}
