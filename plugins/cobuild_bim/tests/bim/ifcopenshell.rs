//! The generated IFC opens in another tool: IfcOpenShell (PyPI `ifcopenshell`,
//! set up by scripts/setup --test-peers) finds the same elements, GlobalIds and
//! Tags, and the schema validates. Skipped with a message where IfcOpenShell is
//! absent; in CI (CI=true) its absence is a failure.

use std::process::Command;

use crate::{import_path, repo};

pub(crate) fn python() -> Option<String> {
    let py = std::env::var("COBUILD_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py)
        .args(["-c", "import ifcopenshell, ifcopenshell.validate"])
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then_some(py)
}

/// IfcOpenShell's Python, or `None` after saying the test is skipped — in CI
/// (`CI=true`) its absence fails the test instead.
pub(crate) fn python_or_skip() -> Option<String> {
    let py = python();
    if py.is_none() {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("IfcOpenShell is not installed (scripts/setup --test-peers makes it)");
        }
        eprintln!("skipped: IfcOpenShell not found (set COBUILD_PYTHON, or run scripts/test)");
    }
    py
}

/// The start of a check script: IfcOpenShell validates the file named by
/// the first argument, its findings collected in `issues`, and opens it as `f`.
macro_rules! validated {
    ($rest:literal) => {
        concat!(
            r#"
import json, sys, logging
import ifcopenshell, ifcopenshell.validate
issues = []
class Collect(logging.Handler):
    def emit(self, record):
        issues.append(record.getMessage())
log = logging.getLogger("cobuild-check")
log.setLevel(logging.INFO)
log.addHandler(Collect())
# Given the path, the validator also checks what the parser reads (attribute
# counts, types, enumerations), then the EXPRESS where-rules.
ifcopenshell.validate.validate(sys.argv[1], log, express_rules=True)
f = ifcopenshell.open(sys.argv[1])
"#,
            $rest
        )
    };
}
pub(crate) use validated;

const SCRIPT: &str = validated!(r#"elements = [
    {"id": e.GlobalId, "class": e.is_a(), "tag": getattr(e, "Tag", None)}
    for e in f.by_type("IfcElement")
]
print(json.dumps({"schema": f.schema, "elements": elements, "issues": issues}))
"#);

#[test]
fn ifcopenshell_reads_the_lab_the_same_way() {
    let Some(py) = crate::ifcopenshell::python_or_skip() else { return };
    let path = repo("assets/sites/drywall-lab.ifc");
    let out = Command::new(&py).arg("-c").arg(SCRIPT).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["schema"], "IFC4");
    let issues = report["issues"].as_array().unwrap();
    assert!(issues.is_empty(), "IfcOpenShell's validator: {issues:#?}");

    // The validator does catch mistakes: a panel with a predefined type IFC4
    // does not have is reported.
    let bad = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(
        bad.path(),
        std::fs::read_to_string(&path).unwrap().replace(".SHEET.", ".DRYWALL."),
    )
    .unwrap();
    let out = Command::new(&py).arg("-c").arg(SCRIPT).arg(bad.path()).output().unwrap();
    let bad_report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    assert!(
        bad_report["issues"].as_array().is_some_and(|i| !i.is_empty()) || !out.status.success(),
        "a wrong enumeration value went unnoticed"
    );

    let ours = import_path(&path);
    let mut theirs: Vec<(String, String, Option<String>)> = report["elements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["id"].as_str().unwrap().to_string(),
                e["class"].as_str().unwrap().to_string(),
                e["tag"].as_str().map(String::from),
            )
        })
        .collect();
    let mut mine: Vec<(String, String, Option<String>)> = ours
        .elements
        .iter()
        .map(|e| (e.bim.global_id.clone(), e.bim.class.clone(), e.bim.tag.clone()))
        .collect();
    theirs.sort();
    mine.sort();
    assert_eq!(mine.len(), 17);
    assert_eq!(mine, theirs);
}
