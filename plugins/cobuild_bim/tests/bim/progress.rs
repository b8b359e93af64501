//! Progress written back into the model: the lab with three attempts added
//! as IFC4 tasks keeps every original record byte for byte, reads back to the
//! same tasks in Cobuild, and validates in IfcOpenShell (schema and where
//! rules), which finds the same tasks through the same relationships.

use std::process::Command;

use cobuild_bim::progress::{
    date_time, iso_duration, read_progress, write_progress, ModelIds, ProgressError, TaskRecord, TaskStatus,
};

use crate::{fixture, import_path, import_text, lab_text};

const T0: i64 = 1_797_582_605_000; // 2026-12-18T08:30:05Z

fn records() -> Vec<TaskRecord> {
    vec![
        TaskRecord {
            name: "Install panel 501 on stud 602".into(),
            target: "501".into(),
            destination: "602".into(),
            status: TaskStatus::Completed,
            started_ms: Some(T0),
            finished_ms: T0 + 65_000,
            detail: String::new(),
        },
        TaskRecord {
            name: "Install panel 502 on stud 604".into(),
            target: "502".into(),
            destination: "604".into(),
            status: TaskStatus::Failed,
            started_ms: Some(T0 + 70_000),
            finished_ms: T0 + 90_000,
            // A quote, a backslash and an accent: STEP's escapes.
            detail: "the gripper lost the panel: it's \"wet\" \\ mojado, según el sensor".into(),
        },
        TaskRecord {
            name: "Install panel 503 on stud 608".into(),
            target: "503".into(),
            destination: "608".into(),
            status: TaskStatus::Interrupted,
            started_ms: None,
            finished_ms: T0 + 3_600_000,
            detail: "open when the app stopped; check the robot before retrying".into(),
        },
    ]
}

#[test]
fn dates_and_durations_are_iso_8601() {
    assert_eq!(date_time(0), "1970-01-01T00:00:00Z");
    assert_eq!(date_time(T0), "2026-12-18T08:30:05Z");
    assert_eq!(date_time(951_782_400_000), "2000-02-29T00:00:00Z");
    assert_eq!(iso_duration(0), "PT0S");
    assert_eq!(iso_duration(65), "PT1M5S");
    assert_eq!(iso_duration(3600), "PT1H");
}

#[test]
fn progress_goes_into_the_model_and_comes_back() {
    let original = lab_text();
    let model = import_text(&original);
    let ids_of = ModelIds::of;
    let model_ids = ids_of(&model);
    let written = write_progress(&model_ids, original.as_bytes(), &records(), T0 + 4_000_000).unwrap();

    // The original's records are all there, unchanged, and the new ones
    // come after the highest number.
    let old: Vec<&str> = original.lines().filter(|l| l.starts_with('#')).collect();
    let new: Vec<&str> = written.lines().filter(|l| l.starts_with('#')).collect();
    assert_eq!(&new[..old.len()], &old[..], "the original records changed");
    let number = |l: &str| l[1..l.find('=').unwrap()].parse::<u32>().unwrap();
    let highest = old.iter().map(|l| number(l)).max().unwrap();
    assert!(new[old.len()..].iter().all(|l| number(l) > highest));
    assert_eq!(new.len() - old.len(), 3 * 4 + 3, "4 records a task, then the schedule, its assignment, its declaration");
    assert!(written.trim_end().ends_with("END-ISO-10303-21;"));
    // The same export twice is the same file.
    assert_eq!(written, write_progress(&model_ids, original.as_bytes(), &records(), T0 + 4_000_000).unwrap());

    // Cobuild reads the same model back, with the tasks on it.
    let again = import_text(&written);
    let ids = |m: &cobuild_bim::import::BimModel| {
        let mut v: Vec<String> = m.elements.iter().map(|e| e.bim.global_id.clone()).collect();
        v.sort();
        v
    };
    assert_eq!(ids(&again), ids(&model));
    let read = read_progress(&ids_of(&again), written.as_bytes());
    let got: Vec<(&str, &str, Option<TaskStatus>)> =
        read.iter().map(|t| (t.target.as_str(), t.destination.as_str(), t.status)).collect();
    assert_eq!(
        got,
        [
            ("501", "602", Some(TaskStatus::Completed)),
            ("502", "604", Some(TaskStatus::Failed)),
            ("503", "608", Some(TaskStatus::Interrupted)),
        ]
    );
    assert_eq!(read[0].actual_start.as_deref(), Some("2026-12-18T08:30:05Z"));
    assert_eq!(read[0].actual_finish.as_deref(), Some("2026-12-18T08:31:10Z"));
    assert_eq!(read[2].actual_start, None);
    assert_eq!(read[0].name.as_deref(), Some("Install panel 501 on stud 602"));

    // Not twice into one model; not into IFC2X3; not for elements it lacks.
    assert!(matches!(
        write_progress(&ids_of(&again), written.as_bytes(), &records(), T0),
        Err(ProgressError::AlreadyExported { .. })
    ));
    let duplex = fixture("ifc/duplex.ifc");
    let two = import_path(&duplex);
    let e = write_progress(&ids_of(&two), &std::fs::read(&duplex).unwrap(), &records(), T0).unwrap_err();
    assert!(matches!(e, ProgressError::Schema { .. }), "{e}");
    assert!(e.to_string().contains("IFC2X3"), "{e}");
    let mut stray = records();
    stray[1].target = "599".into();
    stray[1].name = "Install panel 599 on stud 604".into();
    let e = write_progress(&model_ids, original.as_bytes(), &stray, T0).unwrap_err();
    assert!(e.to_string().contains("599") && e.to_string().contains("Install panel 599 on stud 604"), "{e}");

    // IfcOpenShell: valid, and the same tasks through the same links.
    let Some(py) = crate::ifcopenshell::python_or_skip() else { return };
    let file = tempfile::Builder::new().suffix(".ifc").tempfile().unwrap();
    std::fs::write(file.path(), &written).unwrap();
    let out = Command::new(&py).arg("-c").arg(TASKS).arg(file.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let issues = report["issues"].as_array().unwrap();
    assert!(issues.is_empty(), "IfcOpenShell's validator: {issues:#?}");
    let theirs: Vec<(String, String, String, String)> = report["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let s = |k: &str| t[k].as_str().unwrap_or("").to_string();
            (s("panel"), s("stud"), s("status"), s("finish"))
        })
        .collect();
    let mine: Vec<(String, String, String, String)> = read
        .iter()
        .map(|t| {
            (
                t.target.clone(),
                t.destination.clone(),
                t.status.unwrap().label().to_string(),
                t.actual_finish.clone().unwrap(),
            )
        })
        .collect();
    assert_eq!(theirs, mine);
    assert_eq!(report["schedule"], "ACTUAL");
    assert_eq!(report["declared_in"], "IfcProject");
    assert!(report["descriptions"][1].as_str().unwrap().contains("según"), "{report}");
}

/// Validates (schema, then the EXPRESS where-rules) and lists the tasks as
/// IfcOpenShell's inverse attributes link them: the panel through
/// OperatesOn (IfcRelAssignsToProcess), the stud through HasAssignments
/// (IfcRelAssignsToProduct), the schedule through the control assignment.
const TASKS: &str = crate::ifcopenshell::validated!(r#"tasks = []
for t in f.by_type("IfcTask"):
    panel = [o.Tag for r in t.OperatesOn for o in r.RelatedObjects]
    stud = [r.RelatingProduct.Tag for r in t.HasAssignments if r.is_a("IfcRelAssignsToProduct")]
    tasks.append({"panel": panel[0], "stud": stud[0], "status": t.Status,
                  "finish": t.TaskTime.ActualFinish, "type": t.PredefinedType})
schedule = f.by_type("IfcWorkSchedule")[0]
controlled = [o.id() for r in schedule.Controls for o in r.RelatedObjects]
assert controlled == [t.id() for t in f.by_type("IfcTask")], controlled
declared = [r.RelatingContext.is_a() for r in schedule.HasContext]
print(json.dumps({"issues": issues, "tasks": tasks, "schedule": schedule.PredefinedType,
                  "declared_in": declared[0],
                  "descriptions": [t.Description for t in f.by_type("IfcTask")]}))
"#);
