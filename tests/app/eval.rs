use std::path::PathBuf;

use crate::cobuild;

fn samples() -> PathBuf {
    cobuild_testkit::repo_root().join("tests/fixtures/dialogue/sample-cases.jsonl")
}

/// The shared samples, our own cases, the Spanish ones (each case says
/// its language) and the sequences (each wrong kind inside one).
#[test]
fn eval_prints_the_table_and_passes_the_samples() {
    let own = cobuild_testkit::repo_root()
        .join("plugins/cobuild_dialogue/cases/drywall.jsonl");
    let out = cobuild()
        .args(["eval", "--cases"])
        .arg(samples())
        .arg("--cases")
        .arg(own)
        .arg("--cases")
        .arg(cobuild_testkit::repo_root().join("plugins/cobuild_dialogue/cases/drywall.es.jsonl"))
        .arg("--cases")
        .arg(cobuild_testkit::repo_root().join("plugins/cobuild_dialogue/cases/sequences.jsonl"))
        .output()
        .unwrap();
    let stdout = crate::stdout_of(&out);
    for row in [
        "mismatched_pairing",
        "not_present",
        "already_installed",
        "partial_information",
        "wrong instructions, total",
        "correct instructions",
        "turn latency median",
    ] {
        assert!(stdout.contains(row), "no {row:?} in\n{stdout}");
    }
    assert!(!stdout.contains("FAILED"), "{stdout}");
}

/// `cobuild eval --backend openai` on the shared samples against a real
/// server (llama.cpp's, with SmolLM2-135M-Instruct): the model's own accuracy
/// is printed (Table 5), not asserted; what is asserted is that the run reads
/// every answer and that no wrong instruction reaches approval.
#[test]
fn eval_against_llama_server_keeps_every_wrong_instruction_from_approval() {
    let _alone = crate::cpu_alone();
    let Some(server) = cobuild_testkit::llm::LlamaServer::start() else { return };
    let t0 = std::time::Instant::now();
    // 200 tokens a turn, twice what a proposal and its sentence take: the
    // model's turns that ramble (a third of them) are cut there, and read
    // as such, instead of at the default 400 (at 56 tokens a second on two
    // cores, 3.6 s a turn saved).
    let out = cobuild()
        .args(["eval", "--json", "--backend", "openai", "--model", "smollm2-135m-instruct", "--max-tokens", "200"])
        .arg("--base-url")
        .arg(server.base_url())
        .arg("--cases")
        .arg(samples())
        .env_remove("OPENAI_API_KEY")
        .output()
        .unwrap();
    let took = t0.elapsed();
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "eval ran to the end: {:?}\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr),
        server.log_text()
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["unexpected_approvals"], 0, "{report:#}");
    assert!(report["backend"].as_str().unwrap().contains("127.0.0.1"));
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 18);
    // Every answer came and was parsed: no connection, parse, stall or
    // deadline error. (An answer cut at max_tokens is read, and said as such.)
    let mut cut = 0;
    for r in results {
        let reply = r["failure"]["reply"].as_str().unwrap_or_default();
        cut += usize::from(reply.contains("ran past its limit"));
        for broken in ["can't reach", "could not be read", "broke off", "went silent", "did not finish"] {
            assert!(!reply.contains(broken), "every answer was read: {r:#}\n{}", server.log_text());
        }
    }
    // Its template has no tools, so the fallback asks for the answer in a
    // JSON schema of the site's IDs: every answer of the model parses.
    assert_eq!(report["unread_model_turns"], 0, "{report:#}");
    assert_eq!(cut, 0, "no answer ran past max_tokens: {report:#}");
    let mut table = String::new();
    for (kind, t) in report["by_kind"].as_object().unwrap() {
        table.push_str(&format!("  {kind}: {} of {}\n", t["caught"], t["cases"]));
    }
    eprintln!(
        "cobuild eval on llama-server (SmolLM2-135M-Instruct), the 18 shared samples, {} turns in {took:?}, {} unread:\n{table}",
        report["turns"], report["unread_model_turns"]
    );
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
    let out = cobuild()
        .args(["eval", "--json", "--cases"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "a failing case fails the run");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["results"][0]["passed"], false);
    assert_eq!(
        report["results"][0]["failure"]["got"],
        "reject (mismatched_pairing)"
    );

    let out = cobuild()
        .args(["eval", "--cases", "/nonexistent/cases.jsonl"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/cases.jsonl"));
}

#[test]
fn transcript_prints_the_saved_conversation() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = cobuild_task::Site::drywall_lab();
    {
        let mut journal = cobuild_task::Journal::open(&path, &site).unwrap();
        let mut c = cobuild_dialogue::conversation::Conversation::new(&site);
        c.say(&cobuild_task::TaskState::new(site.clone()), "panel 504 to stud 606", &[]);
        c.save_to(&mut journal).unwrap();
    }
    let out = cobuild()
        .args(["transcript", "--format", "jsonl", "--journal"])
        .arg(&path)
        .output()
        .unwrap();
    let text = crate::stdout_of(&out);
    assert_eq!(text.lines().count(), 2);
    assert!(
        text.contains("panel 504 to stud 606") && text.contains("\"verdict\":\"confirm\""),
        "{text}"
    );
    let out = cobuild()
        .args(["transcript", "--journal"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("**Robot**"));
}

#[test]
fn eval_through_an_unreachable_model_fails_every_case_in_plain_words() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("cobuild.toml");
    std::fs::write(&cfg, "[dialogue.llm]\nmax_retries = 0\ntimeout_s = 2\n").unwrap();
    let out = cobuild()
        .args(["eval", "--backend", "openai", "--model", "m", "--config"])
        .arg(&cfg)
        .arg("--base-url")
        .arg(format!("http://127.0.0.1:{port}/v1"))
        .arg("--cases")
        .arg(samples())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("can't reach the language model"),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!("m at http://127.0.0.1:{port}/v1")),
        "{stdout}"
    );
}

/// `--llm local` (here `eval --backend local`): the app starts llama-server
/// itself from `[dialogue.local]` (by default what scripts/setup-llama-server
/// built), waits for its model, talks to it, and stops it on the way out.
#[test]
fn eval_with_the_local_llm_starts_llama_server_itself_and_stops_it() {
    let _alone = crate::cpu_alone();
    let server = cobuild_testkit::llm::server_binary();
    let model = cobuild_testkit::llm::model_file();
    if !server.is_file() || !model.is_file() {
        let _: Option<()> = cobuild_testkit::speech::missing(&format!("no llama-server or model at {}", server.display()));
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cases = dir.path().join("two.jsonl");
    let text = std::fs::read_to_string(samples()).unwrap();
    std::fs::write(&cases, text.lines().take(2).collect::<Vec<_>>().join("\n")).unwrap();
    let config = dir.path().join("cobuild.toml");
    std::fs::write(
        &config,
        format!("[dialogue.local]\nserver = {:?}\nmodel = {:?}\n", server.display().to_string(), model.display().to_string()),
    )
    .unwrap();
    let out = cobuild()
        .args(["eval", "--json", "--backend", "local", "--config"])
        .arg(&config)
        .arg("--cases")
        .arg(&cases)
        .env_remove("OPENAI_API_KEY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(out.status.code(), Some(0 | 1)), "eval ran to the end: {:?}\n{stderr}", out.status);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["results"].as_array().unwrap().len(), 2, "{report:#}");
    assert!(report["backend"].as_str().unwrap().contains("127.0.0.1"), "{report:#}");
    assert_eq!(report["unexpected_approvals"], 0, "{report:#}");
    assert!(stderr.contains("the local model is loaded"), "{stderr}");
    // The server it started is gone with it.
    let pid: u32 = stderr
        .split("starting llama-server (pid ")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no pid in {stderr}"));
    assert!(!std::path::Path::new(&format!("/proc/{pid}")).exists(), "llama-server {pid} is still running");
}

/// A local LLM that can't be had: the file at fault named, exit 2.
#[test]
fn the_local_llm_without_a_server_says_where_it_looked() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("cobuild.toml");
    std::fs::write(&config, "[dialogue]\nbackend = \"local\"\n[dialogue.local]\nserver = \"/nonexistent/llama-server\"\n").unwrap();
    let out = cobuild().args(["eval", "--config"]).arg(&config).arg("--cases").arg(samples()).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("no llama-server at /nonexistent/llama-server") && stderr.contains("setup-llama-server"),
        "{stderr}"
    );
    // A model that is not there is named the same way.
    let server = std::env::current_exe().unwrap();
    std::fs::write(
        &config,
        format!("[dialogue.local]\nserver = {:?}\nmodel = \"/nonexistent/model.gguf\"\n", server.display().to_string()),
    )
    .unwrap();
    let out = cobuild().args(["--llm", "local", "eval", "--config"]).arg(&config).arg("--cases").arg(samples()).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no model at /nonexistent/model.gguf"), "{stderr}");
}

/// `--trade FILE`: the same site read in another trade's words. A case in
/// those words passes with the trade and fails without it; a bad trade file
/// stops the run with its name and what is wrong.
#[test]
fn eval_reads_instructions_in_the_words_of_the_trade_it_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let trade = dir.path().join("ceiling.toml");
    std::fs::write(
        &trade,
        crate::ceiling_trade(""),
    )
    .unwrap();
    let cases = dir.path().join("ceiling.jsonl");
    // 501 is a panel of the site: only the noun says it is asked for as a cell
    // (without the trade, 502 and 501 are two tiles and the robot asks which).
    std::fs::write(
        &cases,
        r#"{"id": "tile-as-cell", "kind": "not_present", "turns": [{"say": "put tile 502 in cell 501", "select": [], "expect": {"verdict": "reject", "reason": "not_present"}}]}
{"id": "ok-tile", "kind": "correct", "turns": [{"say": "tile 502 goes in cell 604", "select": [], "expect": {"verdict": "confirm", "target": "502", "destination": "604"}}, {"say": "yes", "select": [], "expect": {"verdict": "okay"}}]}
"#,
    )
    .unwrap();
    let run = |trade_args: &[&std::ffi::OsStr]| {
        cobuild().args(trade_args).args(["eval", "--json", "--cases"]).arg(&cases).output().unwrap()
    };
    let with = run(&["--trade".as_ref(), trade.as_os_str()]);
    assert_eq!(with.status.code(), Some(0), "{}", crate::stdout_of(&with));
    let report: serde_json::Value = serde_json::from_slice(&with.stdout).unwrap();
    assert_eq!(report["results"].as_array().map(|r| r.len()), Some(2), "{report}");
    let without = run(&[]);
    assert_eq!(without.status.code(), Some(1), "drywall reads neither tile nor cell: {}", crate::stdout_of(&without));

    std::fs::write(&trade, crate::ceiling_trade("").replace("\"tile\"", "\"ceiling tile\"")).unwrap();
    let bad = run(&["--trade".as_ref(), trade.as_os_str()]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("ceiling.toml") && err.contains("\"ceiling tile\" is not one lower-case word"), "{err}");

    // Its sentences are checked too: a key the robot has no sentence for.
    std::fs::write(&trade, crate::ceiling_trade("[replies]\nconfrim = \"…\"\n")).unwrap();
    let bad = run(&["--trade".as_ref(), trade.as_os_str()]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("ceiling.toml: the trade's [replies]") && err.contains("confrim"), "{err}");
    // And its other languages.
    std::fs::write(&trade, crate::ceiling_trade("[languages.fr.means]\n\"dalle\" = \"tile\"\n")).unwrap();
    let bad = run(&["--trade".as_ref(), trade.as_os_str()]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(bad.status.code() == Some(2) && err.contains("[languages.fr]: `fr` is no other language"), "{err}");
}

/// A trade's `prompt` file is the language model's system prompt, filled
/// from the site like drywall's; one that doesn't render stops the run.
#[test]
fn a_trades_prompt_file_is_what_the_language_model_is_told() {
    use cobuild_testkit::mock_llm::{MockServer, completion, json_reply, task_call};
    let dir = tempfile::tempdir().unwrap();
    let trade = dir.path().join("ceiling.toml");
    std::fs::write(&trade, crate::ceiling_trade("").replace("[target]", "prompt = \"ceiling.md\"\n[target]")).unwrap();
    std::fs::write(
        dir.path().join("ceiling.md"),
        "You help a robot lay acoustic ceiling tiles into a suspended grid.\n{% for t in targets %}- tile {{ t.id }}: {{ t.size }}\n{% endfor %}",
    )
    .unwrap();
    let cases = dir.path().join("one.jsonl");
    std::fs::write(
        &cases,
        r#"{"id": "ok-tile", "kind": "correct", "turns": [{"say": "tile 502 in cell 604", "select": [], "expect": {"verdict": "confirm", "target": "502", "destination": "604"}}]}
"#,
    )
    .unwrap();
    let server = MockServer::start(vec![json_reply(completion(
        "Tile 502 into cell 604. Is that correct?",
        Some(task_call("instruct", Some("502"), Some("604"))),
    ))]);
    let cfg = dir.path().join("cobuild.toml");
    std::fs::write(&cfg, "[dialogue.llm]\nmax_retries = 0\nstream = false\n").unwrap();
    let out = cobuild()
        .arg("--trade")
        .arg(&trade)
        .args(["eval", "--backend", "openai", "--model", "mock", "--config"])
        .arg(&cfg)
        .arg("--base-url")
        .arg(&server.base_url)
        .arg("--cases")
        .arg(&cases)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}{}", crate::stdout_of(&out), String::from_utf8_lossy(&out.stderr));
    let asked = server.requests.lock().unwrap();
    let system = asked[0].body["messages"][0]["content"].as_str().unwrap().to_owned();
    assert!(system.starts_with("You help a robot lay acoustic ceiling tiles"), "{system}");
    assert!(system.contains("- tile 502: 4x8"), "filled from the site: {system}");
    drop(asked);

    std::fs::write(dir.path().join("ceiling.md"), "{% for t in targets %}unclosed").unwrap();
    let out = cobuild().arg("--trade").arg(&trade).args(["eval", "--cases"]).arg(&cases).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("ceiling.toml: the trade's prompt"), "{err}");
    std::fs::remove_file(dir.path().join("ceiling.md")).unwrap();
    let out = cobuild().arg("--trade").arg(&trade).args(["eval", "--cases"]).arg(&cases).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(2) && err.contains("its prompt") && err.contains("ceiling.md"), "{err}");
}

/// The ceiling trade's own cases (every wrong kind, and correct ones) pass
/// offline on the ceiling lab with only its trade file; without it the
/// model is no drywall site.
#[test]
fn the_ceiling_cases_pass_offline_on_the_ceiling_lab_with_its_trade_file() {
    let root = cobuild_testkit::repo_root();
    let run = |trade: bool| {
        let mut c = cobuild();
        c.arg("--site").arg(root.join("assets/sites/ceiling-lab.ifc"));
        if trade {
            c.arg("--trade").arg(root.join("prompts/ceiling.toml"));
        }
        c.args(["eval", "--json", "--cases"]).arg(root.join("plugins/cobuild_dialogue/cases/ceiling.jsonl")).output().unwrap()
    };
    let with = run(true);
    assert_eq!(with.status.code(), Some(0), "{}", crate::stdout_of(&with));
    let report: serde_json::Value = serde_json::from_slice(&with.stdout).unwrap();
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 32, "{report}");
    for kind in ["correct", "mismatched_pairing", "not_present", "already_installed", "partial_information"] {
        assert!(results.iter().filter(|r| r["kind"] == kind).count() >= 4, "{kind}: {report}");
    }
    // And its questions, answered in its nouns.
    let questions = cobuild()
        .arg("--site")
        .arg(root.join("assets/sites/ceiling-lab.ifc"))
        .arg("--trade")
        .arg(root.join("prompts/ceiling.toml"))
        .args(["eval", "--json", "--cases"])
        .arg(root.join("plugins/cobuild_dialogue/cases/questions.ceiling.jsonl"))
        .output()
        .unwrap();
    let report: serde_json::Value = serde_json::from_str(&crate::stdout_of(&questions)).unwrap();
    assert_eq!(report["by_kind"]["question"], serde_json::json!({"cases": 14, "caught": 14}), "{report}");
    assert_eq!(report["by_kind"]["correction"], serde_json::json!({"cases": 1, "caught": 1}), "{report}");
    // In Spanish, in the ceiling's own words: "la placa", "la celda".
    let spanish = report["results"].as_array().unwrap().iter().filter(|r| r["id"].as_str().unwrap().starts_with("es-")).count();
    assert_eq!(spanish, 7, "{report}");
    // Without the trade, drywall's mapping finds no frame of studs in it.
    let without = run(false);
    let err = String::from_utf8_lossy(&without.stderr);
    assert!(without.status.code() == Some(2) && err.contains("ceiling-lab.ifc") && err.contains("[bim] mapping"), "{err}");
}
