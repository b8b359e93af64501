//! Sequences in the conversation, offline: "A, then B" and "all the 4x8
//! panels" restated as one numbered list, confirmed once and approved once,
//! then run step by step; a wrong step refuses the whole sequence naming it;
//! a failed step stops the rest; a stopped one waits for resume, skip or
//! cancel.

use cobuild_dialogue::ApprovalState;
use cobuild_dialogue::conversation::{Conversation, Verdict};
use cobuild_task::{Bulk, RejectionKind, Site, SizeRef, Task, TaskRequest, TaskState};

use crate::conv;

fn task(t: &str, d: &str) -> Task {
    Task { target: t.into(), destination: d.into() }
}

fn steps(v: &Verdict) -> Vec<(String, String)> {
    match v {
        Verdict::ConfirmSequence { steps } => steps.iter().map(|t| (t.target.to_string(), t.destination.to_string())).collect(),
        other => panic!("not a sequence: {other:?}"),
    }
}

fn pairs(v: &[(&str, &str)]) -> Vec<(String, String)> {
    v.iter().map(|(t, d)| (t.to_string(), d.to_string())).collect()
}

/// Runs the approved steps as the robot would, until the sequence stops.
fn run_all(s: &mut TaskState, c: &mut Conversation) -> Vec<Task> {
    let mut done = Vec::new();
    let mut t = c.approve(s).expect("approve");
    loop {
        c.started();
        crate::done(s, c, &t);
        done.push(t.clone());
        match c.next_step(s) {
            Some(next) => t = next,
            None => return done,
        }
    }
}

#[test]
fn two_tasks_said_with_then_are_restated_numbered_and_run_after_one_approve() {
    let (mut s, mut c) = conv();
    let r = c.say(&s, "do 502 on 604, then 503 on 608", &[]).clone();
    assert_eq!(steps(r.verdict.as_ref().unwrap()), pairs(&[("502", "604"), ("503", "608")]));
    assert!(r.text.contains("1. panel 502 on stud 604") && r.text.contains("2. panel 503 on stud 608"), "{}", r.text);
    assert!(r.text.ends_with("Is that correct?"), "{}", r.text);
    assert!(!c.approval().can_approve(), "not before OKAY!!!");
    assert_eq!(c.say(&s, "yes", &[]).text, "OKAY!!!");
    assert!(c.approval().can_approve());
    let done = run_all(&mut s, &mut c);
    assert_eq!(done, [task("502", "604"), task("503", "608")]);
    assert_eq!(s.installed_count(), 2);
    let notes: Vec<&str> = c.messages().iter().map(|m| m.text.as_str()).collect();
    assert!(notes.iter().any(|n| n.contains("Starting step 1 of 2: panel 502 to stud 604")), "{notes:?}");
    assert!(notes.iter().any(|n| n.contains("Step 2 of 2: panel 503 to stud 608")), "{notes:?}");
    assert!(notes.last().unwrap().contains("All 2 steps are done"), "{notes:?}");
    assert!(c.sequence().is_none());
}

#[test]
fn all_the_4x8_panels_go_left_to_right_each_to_a_stud_that_takes_it() {
    let (mut s, mut c) = conv();
    let r = c.say(&s, "install all the 4x8 panels", &[]).clone();
    // Three 4x8 areas (602, 604, 608) and three 4x8 panels: in the order the
    // robot works, left to right.
    assert_eq!(steps(r.verdict.as_ref().unwrap()), pairs(&[("501", "602"), ("502", "604"), ("503", "608")]));
    c.say(&s, "yes", &[]);
    run_all(&mut s, &mut c);
    // "The rest" is then the 4x4 one.
    let r = c.say(&s, "fill the rest of the wall", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Confirm { target: "504".into(), destination: "606".into() }), "one left: one task");
    c.say(&s, "yes", &[]);
    run_all(&mut s, &mut c);
    let r = c.say(&s, "install all the panels", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Clarify));
    assert!(r.text.contains("nothing left"), "{}", r.text);
}

#[test]
fn the_bulk_plan_is_the_guards_own_left_to_right_assignment() {
    let mut state = TaskState::new(Site::drywall_lab());
    state.install(&task("502", "602")).unwrap();
    let all = state.bulk(&Bulk::default());
    assert_eq!(all, [task("501", "604"), task("504", "606"), task("503", "608")]);
    let small = state.bulk(&Bulk { size: Some(SizeRef::Smallest) });
    assert_eq!(small, [task("504", "606")]);
    let reqs: Vec<TaskRequest> = all.iter().map(|t| TaskRequest::new(t.target.clone(), t.destination.clone())).collect();
    assert_eq!(state.propose_sequence(&reqs).unwrap().len(), 3);
}

#[test]
fn a_wrong_step_refuses_the_whole_sequence_saying_which_and_why() {
    // Each wrong kind inside a sequence.
    for (said, step, kind) in [
        ("501 on 602, then 504 on 604", 2, RejectionKind::MismatchedPairing),
        ("501 on 602, then 507 on 604", 2, RejectionKind::NotPresent),
        ("501 on 602, then 501 on 604", 2, RejectionKind::AlreadyInstalled),
        ("501 on 602, then 502 on 602", 2, RejectionKind::AlreadyInstalled),
        ("504 on 606 then 501 on 602 then 502 on the fifth area from the left", 3, RejectionKind::NotPresent),
    ] {
        let (s, mut c) = conv();
        let r = c.say(&s, said, &[]).clone();
        assert_eq!(r.verdict, Some(Verdict::RejectStep { step: step - 1, kind }), "{said}: {}", r.text);
        assert!(r.text.contains(&format!("step {step}")), "{said}: {}", r.text);
        assert!(c.sequence().is_none() && !c.approval().can_approve(), "{said}");
        // Nothing to confirm: "yes" approves nothing.
        assert_eq!(c.say(&s, "yes", &[]).verdict, Some(Verdict::Clarify), "{said}");
    }
    // Partial information in a step asks.
    let (s, mut c) = conv();
    let r = c.say(&s, "501 on 602, then 502 or 503 on 604", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Clarify), "{}", r.text);
    assert!(r.text.contains("step 2"), "{}", r.text);
}

#[test]
fn a_step_that_fails_stops_the_rest_with_its_reason() {
    let (mut s, mut c) = conv();
    c.say(&s, "501 on 602 then 502 on 604 then 503 on 608", &[]);
    c.say(&s, "yes", &[]);
    let first = c.approve(&s).unwrap();
    c.started();
    crate::done(&mut s, &mut c, &first);
    let second = c.next_step(&s).unwrap();
    assert_eq!(second, task("502", "604"));
    c.started();
    c.failed(&second, "the vacuum lost the panel");
    c.step_ended(&second, "the vacuum lost the panel", false);
    assert!(c.sequence().is_none(), "the rest is not started");
    assert_eq!(c.next_step(&s), None);
    let last = &c.messages().last().unwrap().text;
    assert!(last.contains("Step 2 of 3 failed: the vacuum lost the panel") && last.contains("not started"), "{last}");
    assert_eq!(s.installed_count(), 1);
}

#[test]
fn a_stopped_step_waits_for_resume_skip_or_cancel() {
    let (mut s, mut c) = conv();
    c.say(&s, "501 on 602, then 502 on 604, then 503 on 608", &[]);
    c.say(&s, "yes", &[]);
    let first = c.approve(&s).unwrap();
    c.started();
    c.failed(&first, "interrupted: stopped by the worker");
    c.step_ended(&first, "interrupted: stopped by the worker", true);
    assert!(c.sequence().unwrap().paused);
    assert!(c.messages().last().unwrap().text.contains("Stopped at step 1 of 3"));
    assert_eq!(c.next_step(&s), None, "nothing starts by itself");
    // Resume: the same step, after Approve.
    let r = c.say(&s, "resume", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Okay));
    assert!(r.text.contains("Resuming step 1 of 3: panel 501 to stud 602"), "{}", r.text);
    assert_eq!(c.approve(&s).unwrap(), first);
    c.started();
    // Stopped again; skip it: step 2 is offered.
    c.failed(&first, "interrupted: stopped by the worker");
    c.step_ended(&first, "interrupted: stopped by the worker", true);
    let r = c.say(&s, "skip this one", &[]).clone();
    assert!(r.text.contains("Skipped step 1") && r.text.contains("step 2 of 3: panel 502 to stud 604"), "{}", r.text);
    let second = c.approve(&s).unwrap();
    assert_eq!(second, task("502", "604"));
    c.started();
    crate::done(&mut s, &mut c, &second);
    let third = c.next_step(&s).unwrap();
    assert_eq!(third, task("503", "608"));
    c.started();
    c.failed(&third, "interrupted: stopped by the worker");
    c.step_ended(&third, "interrupted: stopped by the worker", true);
    // Cancel: none of the rest.
    let r = c.say(&s, "cancel the rest", &[]).clone();
    assert!(r.text.contains("Cancelled the rest of the sequence (1 steps not done)"), "{}", r.text);
    assert!(c.sequence().is_none() && matches!(c.approval(), ApprovalState::Idle));
    assert_eq!(s.installed_count(), 1);
}

#[test]
fn a_step_the_site_no_longer_allows_ends_the_sequence_saying_why() {
    let (mut s, mut c) = conv();
    c.say(&s, "501 on 602, then 502 on 604", &[]);
    c.say(&s, "yes", &[]);
    let first = c.approve(&s).unwrap();
    c.started();
    crate::done(&mut s, &mut c, &first);
    // Meanwhile 502 went up elsewhere (another worker, by hand).
    s.install(&task("502", "608")).unwrap();
    assert_eq!(c.next_step(&s), None);
    let last = &c.messages().last().unwrap().text;
    assert!(last.contains("Step 2 can't be done any more") && last.contains("502"), "{last}");
}

#[test]
fn a_spanish_sequence_is_read_restated_and_resumed_in_spanish() {
    let s = TaskState::new(Site::drywall_lab());
    let mut c = Conversation::new(s.site())
        .with_language(cobuild_dialogue::language::Language::Spanish);
    let r = c.say(&s, "pon el panel 502 en el montante 604, luego el panel 503 en el montante 608", &[]).clone();
    assert_eq!(steps(r.verdict.as_ref().unwrap()), pairs(&[("502", "604"), ("503", "608")]));
    assert!(r.text.contains("1. panel 502 en el montante 604"), "{}", r.text);
    assert_eq!(c.say(&s, "sí", &[]).text, "OKAY!!!");
    let first = c.approve(&s).unwrap();
    c.started();
    c.failed(&first, "parado");
    c.step_ended(&first, "parado", true);
    let r = c.say(&s, "sigue", &[]).clone();
    assert!(r.text.contains("Sigo con el paso 1 de 2"), "{}", r.text);
    let r = c.say(&s, "instala todos los paneles de 4x8", &[]).clone();
    assert!(matches!(r.verdict, Some(Verdict::ConfirmSequence { .. })), "{}", r.text);
}
