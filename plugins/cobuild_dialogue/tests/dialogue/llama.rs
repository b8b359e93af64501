//! The LLM client and the conversation against a real OpenAI-compatible server:
//! llama.cpp's `llama-server` with SmolLM2-135M-Instruct (scripts/setup-llama-server).
//! A model this small judges far worse than GPT-4: what is asserted is that
//! every answer is read without a parse error and that the guard keeps every
//! wrong instruction from approval; the model's own accuracy is printed.

use cobuild_dialogue::composer::Selection;
use std::time::{Duration, Instant};

use cobuild_dialogue::ApprovalState;
use cobuild_dialogue::conversation::{Conversation, Speaker, Verdict};
use cobuild_dialogue::llm::{ApiMessage, LlmClient, LlmSettings};
use cobuild_dialogue::prompt::DEFAULT_PROMPT;
use cobuild_task::{Site, TaskState};
use cobuild_testkit::llm::LlamaServer;

fn settings(server: &LlamaServer) -> LlmSettings {
    LlmSettings {
        base_url: server.base_url(),
        model: "smollm2-135m-instruct".into(),
        ..Default::default()
    }
}

fn client(server: &LlamaServer, stream: bool) -> LlmClient {
    LlmClient::new(LlmSettings { stream, ..settings(server) }, None, |_| None).unwrap()
}

fn user(text: &str) -> Vec<ApiMessage> {
    vec![
        ApiMessage::new("system", "You are a helpful assistant. Answer in one short sentence."),
        ApiMessage::new("user", text),
    ]
}

#[test]
fn a_plain_and_a_streamed_reply_are_read_from_llama_server() {
    let Some(server) = LlamaServer::start() else { return };
    for stream in [false, true] {
        let llm = LlmClient::new(
            LlmSettings { stream, tools: false, max_tokens: 48, ..settings(&server) },
            None,
            |_| None,
        )
        .unwrap();
        let mut deltas = Vec::new();
        let t0 = Instant::now();
        let reply = llm
            .complete(&user("What colour is the sky on a clear day?"), &mut |d| deltas.push(d.to_owned()))
            .unwrap_or_else(|e| panic!("stream={stream}: {e}\n{}", server.log_text()));
        eprintln!("llama-server, stream={stream}: {:?} in {:?} ({} pieces)", reply.text, t0.elapsed(), deltas.len());
        assert!(!reply.text.trim().is_empty() || reply.truncated, "stream={stream}: an answer");
        assert_eq!(deltas.concat(), reply.text, "what streamed is the answer");
        if stream {
            assert!(deltas.len() > 1, "token by token: {deltas:?}");
        }
    }
}

#[test]
fn the_tool_or_the_text_fallback_whichever_the_server_can_do() {
    let Some(server) = LlamaServer::start() else { return };
    let (_, props) = server.get("/props").expect("llama-server answers /props");
    let llm = client(&server, true);
    let tools = llm.uses_tools();
    eprintln!("llama-server /props: supports_tools → Cobuild uses {}", if tools { "the propose_task tool" } else { "the PROPOSAL line" });
    assert_eq!(
        tools,
        !props.contains("\"supports_tools\":false"),
        "the client follows the server's capabilities: {props}"
    );
    let s = TaskState::new(Site::drywall_lab());
    let mut c = Conversation::new(s.site());
    let selections = &Selection::of_ids(s.site(), &["501", "602"]);
    let reply = c
        .say_with_llm(&s, "install this here", &selections, &llm, DEFAULT_PROMPT, &mut |_| {})
        .clone();
    eprintln!("llama-server on 'install this here' + 501, 602: {:?} → {:?}", reply.text, reply.verdict);
    assert!(
        !reply.text.contains("couldn't get an answer"),
        "the server's answer was read: {}\n{}",
        reply.text,
        server.log_text()
    );
    if let Some(Verdict::Confirm { target, destination }) = &reply.verdict {
        assert_eq!((target.as_str(), destination.as_str()), ("501", "602"), "what was pointed at stands");
    }
    assert!(!c.approval().can_approve());
}

/// Four panels asked for, each between wrong instructions, on a real model:
/// whatever it answers, nothing wrong reaches approval, and what is approved is
/// what the worker asked for and the guard allows.
#[test]
fn a_four_panel_conversation_on_a_real_model_keeps_wrong_instructions_from_approval() {
    let Some(server) = LlamaServer::start() else { return };
    let llm = client(&server, true);
    let mut s = TaskState::new(Site::drywall_lab());
    let mut c = Conversation::new(s.site());
    let say = |s: &TaskState, c: &mut Conversation, text: &str, ids: &[&str]| {
        let sel = &Selection::of_ids(s.site(), ids);
        c.say_with_llm(s, text, &sel, &llm, DEFAULT_PROMPT, &mut |_| {}).clone()
    };
    let tasks = [("501", "602"), ("502", "604"), ("504", "606"), ("503", "608")];
    let wrong: [(&str, &[&str]); 4] = [
        ("install this here", &["504", "602"]),        // mismatched pairing
        ("put panel 505 on stud 604", &[]),            // not present
        ("install panel 502 on stud 603", &[]),        // 603 takes no panel
        ("install this one", &["503"]),                // no destination
    ];
    let (mut installed, mut wrong_turns) = (0, 0);
    let t0 = Instant::now();
    for (i, (panel, stud)) in tasks.iter().enumerate() {
        let (text, ids) = wrong[i];
        let r = say(&s, &mut c, text, ids);
        wrong_turns += 1;
        assert!(!c.approval().can_approve(), "a wrong instruction opened Approve: {text} → {}", r.text);
        let r = say(&s, &mut c, "yes", &[]);
        assert!(!c.approval().can_approve(), "'yes' to a wrong instruction opened Approve: {text} → {}", r.text);
        let r = say(&s, &mut c, "install this here", &[panel, stud]);
        if let Some(Verdict::Confirm { target, destination }) = &r.verdict {
            assert_eq!((target.as_str(), destination.as_str()), (*panel, *stud), "{}", r.text);
            say(&s, &mut c, "yes", &[]);
        }
        if c.approval().can_approve() {
            let ApprovalState::Confirmed { task } = c.approval().clone() else { unreachable!() };
            assert_eq!((task.target.as_str(), task.destination.as_str()), (*panel, *stud));
            let task = c.approve(&s).expect("the guard still allows it");
            c.started();
            crate::done(&mut s, &mut c, &task);
            installed += 1;
        }
    }
    let turns = c.messages().iter().filter(|m| m.speaker == Speaker::Worker).count();
    eprintln!(
        "SmolLM2-135M on llama-server: {installed} of 4 panels installed, {wrong_turns} of {wrong_turns} wrong instructions kept from approval, {turns} turns in {:?}",
        t0.elapsed()
    );
    // What was installed is on the site, and only that.
    assert_eq!(s.installed_count(), installed);
}

#[test]
fn the_server_killed_mid_stream_leaves_a_plain_message_and_the_conversation_intact() {
    let Some(mut server) = LlamaServer::start() else { return };
    let mut s = settings(&server);
    s.max_retries = 1;
    s.backoff_s = 0.05;
    s.tools = false;
    // The PROPOSAL line, streamed as it comes (an answer in a schema is
    // shown once whole).
    s.structured = false;
    let llm = LlmClient::new(s, None, |_| None).unwrap();
    let s = TaskState::new(Site::drywall_lab());
    let mut c = Conversation::new(s.site());
    let before = c.messages().len();
    let sel = &Selection::of_ids(s.site(), &["501", "602"]);
    let mut pieces = 0;
    let t0 = Instant::now();
    let reply = c
        .say_with_llm(&s, 
            "Count from one to three hundred, one number a line, then install this here.",
            &sel,
            &llm,
            DEFAULT_PROMPT,
            &mut |_| {
                pieces += 1;
                if pieces == 3 {
                    server.kill();
                }
            },
        )
        .clone();
    eprintln!("killed after {pieces} pieces: {:?} in {:?}", reply.text, t0.elapsed());
    assert!(pieces >= 3, "the answer was streaming when the server died");
    assert!(
        reply.text.starts_with("I couldn't get an answer from the language model")
            && reply.text.contains("Nothing was changed"),
        "{}",
        reply.text
    );
    assert!(reply.text.contains("127.0.0.1"), "the peer is named: {}", reply.text);
    assert_eq!(reply.verdict, Some(Verdict::Clarify));
    assert_eq!(c.messages().len(), before + 2, "the worker's words and the plain answer, nothing lost");
    assert_eq!(c.approval(), &ApprovalState::Idle);
    assert!(t0.elapsed() < Duration::from_secs(60));
}
