use std::path::PathBuf;
use std::process::Command;

fn cobuild() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cobuild"));
    c.env_remove("COBUILD_SITE").current_dir(std::env::temp_dir());
    c
}

fn samples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/dialogue/sample-cases.jsonl")
}

#[test]
fn eval_prints_the_table_and_passes_the_samples() {
    let own = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("plugins/cobuild_dialogue/cases/drywall.jsonl");
    let out = cobuild().args(["eval", "--cases"]).arg(samples()).arg("--cases").arg(own).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for row in ["mismatched_pairing", "not_present", "already_installed", "partial_information", "wrong instructions, total", "correct instructions", "turn latency median"] {
        assert!(stdout.contains(row), "no {row:?} in\n{stdout}");
    }
    assert!(!stdout.contains("FAILED"), "{stdout}");
}

#[test]
fn eval_json_and_a_failing_case() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.jsonl");
    std::fs::write(
        &bad,
        r#"{"id": "expects-wrongly", "kind": "correct", "turns": [{"say": "panel 501 to stud 603", "select": [], "expect": {"verdict": "okay"}}]}"#,
    )
    .unwrap();
    let out = cobuild().args(["eval", "--json", "--cases"]).arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "a failing case fails the run");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["results"][0]["passed"], false);
    assert_eq!(report["results"][0]["failure"]["got"], "reject (mismatched_pairing)");

    let out = cobuild().args(["eval", "--cases", "/nonexistent/cases.jsonl"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/cases.jsonl"));
}
