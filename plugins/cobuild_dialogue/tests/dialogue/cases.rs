use std::path::PathBuf;

use cobuild_dialogue::eval::{parse_cases, run_cases};
use cobuild_task::Site;

/// `tests/fixtures/<rel>` in the repository.
fn fixture(rel: &str) -> PathBuf {
    cobuild_testkit::fixture(rel)
}

fn run_file(path: &std::path::Path) -> cobuild_dialogue::eval::Report {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let cases = parse_cases(&text, &path.display().to_string()).unwrap();
    assert!(!cases.is_empty());
    run_cases(&Site::drywall_lab(), &cases)
}

#[test]
fn the_shared_sample_cases_all_pass_offline() {
    let report = run_file(&fixture("dialogue/sample-cases.jsonl"));
    assert!(report.all_passed(), "{}", report.table());
    for kind in [
        "correct",
        "mismatched_pairing",
        "not_present",
        "already_installed",
        "partial_information",
    ] {
        assert!(
            report.by_kind.get(kind).is_some_and(|t| t.cases > 0),
            "the samples have {kind} cases"
        );
    }
}

#[test]
fn our_own_cases_all_pass_offline() {
    let path = cobuild_testkit::package_dir().join("cases/drywall.jsonl");
    let report = run_file(&path);
    assert!(report.all_passed(), "{}", report.table());
    assert!(report.results.len() >= 60);
    // Every kind of wrong instruction is there several times.
    for (kind, tally) in &report.by_kind {
        assert!(tally.cases >= 7, "{kind}: {} cases", tally.cases);
    }
}

#[test]
fn a_wrong_expectation_fails_and_says_what_came() {
    let text = r#"{"id": "wrong", "kind": "correct", "turns": [{"say": "panel 504 to stud 602", "select": [], "expect": {"verdict": "confirm", "target": "504", "destination": "602"}}]}"#;
    let cases = parse_cases(text, "inline").unwrap();
    let report = run_cases(&Site::drywall_lab(), &cases);
    assert!(!report.all_passed());
    let table = report.table();
    assert!(
        table.contains("FAILED wrong") && table.contains("reject (mismatched_pairing)"),
        "{table}"
    );
}

#[test]
fn an_approval_the_case_did_not_expect_is_counted() {
    // The case (wrongly) expects a question after "yes"; the engine says OKAY!!!
    // and Approve opens: the report counts that turn.
    let text = r#"{"id": "x", "kind": "mismatched_pairing", "turns": [{"say": "panel 501 to stud 602", "expect": {"verdict": "confirm"}}, {"say": "yes", "expect": {"verdict": "clarify"}}]}"#;
    let report = run_cases(&Site::drywall_lab(), &parse_cases(text, "inline").unwrap());
    assert_eq!(report.unexpected_approvals, 1);
    assert!(report.table().contains("approval possible where none was expected: 1 turns"));
    let samples = run_file(&fixture("dialogue/sample-cases.jsonl"));
    assert_eq!(samples.unexpected_approvals, 0, "{}", samples.table());
}

#[test]
fn malformed_case_files_name_the_line() {
    let err = parse_cases("\n{\"id\": \"x\"}\n", "cases.jsonl").unwrap_err();
    assert!(err.to_string().starts_with("cases.jsonl:2:"), "{err}");
    let bad_verdict =
        r#"{"id": "x", "kind": "correct", "turns": [{"say": "", "expect": {"verdict": "maybe"}}]}"#;
    assert!(
        parse_cases(bad_verdict, "c")
            .unwrap_err()
            .to_string()
            .contains("unknown verdict")
    );
    let bad_reason = r#"{"id": "x", "kind": "correct", "turns": [{"say": "", "expect": {"verdict": "reject", "reason": "late"}}]}"#;
    assert!(
        parse_cases(bad_reason, "c")
            .unwrap_err()
            .to_string()
            .contains("unknown reason")
    );
}

#[test]
fn the_question_cases_all_pass_offline() {
    let path = cobuild_testkit::package_dir().join("cases/questions.jsonl");
    let report = run_file(&path);
    assert!(report.all_passed(), "{}", report.table());
    let questions = &report.by_kind["question"];
    assert!(questions.cases >= 40, "{} question cases", questions.cases);
    let spanish = report.results.iter().filter(|r| r.id.starts_with("es-q-")).count();
    assert!(spanish >= 10, "{spanish} Spanish question cases");
    assert!(report.by_kind["correction"].cases >= 5);
    assert_eq!(report.unexpected_approvals, 0, "no answer opened approval");
    assert!(report.table().contains("questions answered"), "{}", report.table());
}
