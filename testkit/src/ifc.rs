//! IFC models made by IfcOpenShell for the tests, the way authoring tools
//! write them (`testkit/framed_wall.py`), with the Python that
//! scripts/setup --test-peers makes (`COBUILD_PYTHON`). Without IfcOpenShell:
//! `None` with a note, or a failure in CI.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::speech::missing;

/// A Python that imports IfcOpenShell.
pub fn python() -> Option<String> {
    let py = std::env::var("COBUILD_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py)
        .args(["-c", "import ifcopenshell, ifcopenshell.api, ifcopenshell.validate"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok { Some(py) } else { missing("IfcOpenShell is not installed (set COBUILD_PYTHON)") }
}

/// `framed_wall.py` run with `args` ("--spacing-in", "16"; "--odd-boards"),
/// written into `dir`.
pub fn framed_wall(dir: &Path, name: &str, args: &[&str]) -> Option<PathBuf> {
    let py = python()?;
    let out = dir.join(name);
    let script = crate::repo_root().join("testkit/framed_wall.py");
    let run = Command::new(py).arg(&script).arg(&out).args(args).output().expect("python runs");
    assert!(
        run.status.success(),
        "{} failed: {}",
        script.display(),
        String::from_utf8_lossy(&run.stderr)
    );
    Some(out)
}

/// What bcf-client (IfcOpenShell's BCF library, a reader Cobuild did not
/// write) reads in the BCF file at `path`, as `testkit/read_bcf.py` prints it.
pub fn read_bcf(path: &Path) -> Option<serde_json::Value> {
    let py = std::env::var("COBUILD_PYTHON").unwrap_or_else(|_| "python3".into());
    let has = Command::new(&py).args(["-c", "import bcf.bcfxml"]).output().is_ok_and(|o| o.status.success());
    if !has {
        return missing("bcf-client is not installed (set COBUILD_PYTHON)");
    }
    let script = crate::repo_root().join("testkit/read_bcf.py");
    let run = Command::new(py).arg(&script).arg(path).output().expect("python runs");
    assert!(run.status.success(), "bcf-client could not read {}: {}", path.display(), String::from_utf8_lossy(&run.stderr));
    Some(serde_json::from_slice(&run.stdout).expect("read_bcf.py prints JSON"))
}
