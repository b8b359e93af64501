//! Sequences in a whole session with the robot: one restatement, one
//! OKAY!!!, one Approve, then each step planned and run in turn — through a
//! Stop and resume, a Stop and skip, and a step that fails, which stops the
//! rest. The journal keeps every step.

use bevy::prelude::*;
use cobuild_dialogue::conversation::Speaker;
use cobuild_dialogue::prelude::*;
use cobuild_plugins::robot::{self as app_robot};
use cobuild_plugins::scene::SiteTasks;
use cobuild_robot::trajectory::Phase;
use cobuild_task::{EventKind, Journal, Site, TaskState};

use crate::robot::{plan_ready, say, session_with, step_until, until_phase};

fn session_on(site: &Site, path: &std::path::Path, say: &[&str]) -> cobuild_testkit::HeadlessApp {
    let fixed = app_robot::static_obstacles(site, None);
    session_with(Journal::open(path, site).unwrap(), TaskState::new(site.clone()), None, fixed, say)
}

fn robot_notes(h: &cobuild_testkit::HeadlessApp) -> Vec<String> {
    h.resource::<Dialogue>().messages.iter().filter(|m| m.speaker == Speaker::Robot).map(|m| m.text.clone()).collect()
}

fn installed(h: &cobuild_testkit::HeadlessApp, t: &str) -> Option<String> {
    h.resource::<SiteTasks>().state().installed_at(t).map(|d| d.to_string())
}

fn until_installed(h: &mut cobuild_testkit::HeadlessApp, n: usize) {
    step_until(h, &format!("{n} installed"), |w| w.resource::<SiteTasks>().state().installed_count() >= n);
}

fn until_said(h: &mut cobuild_testkit::HeadlessApp, what: &str) {
    let what = what.to_string();
    step_until(h, &what.clone(), move |w| w.resource::<Dialogue>().messages.iter().any(|m| m.text.contains(&what)));
}

#[test]
fn a_sequence_runs_step_by_step_after_one_approve_through_stop_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    let mut h = session_on(&site, &path, &["do 502 on 604, then 503 on 608, then 504 on 606", "yes"]);
    step_until(&mut h, "the plan of step 1", plan_ready);
    let notes = robot_notes(&h);
    assert!(notes[0].contains("1. panel 502 on stud 604") && notes[0].contains("3. panel 504 on stud 606"), "{notes:?}");
    assert_eq!(notes[1], "OKAY!!!");
    h.send(ApproveRequested);
    until_installed(&mut h, 1);
    assert_eq!(installed(&h, "502").as_deref(), Some("604"));
    // Step 2 starts by itself; stopped while carrying, the sequence waits.
    until_said(&mut h, "Step 2 of 3: panel 503 to stud 608");
    until_phase(&mut h, Phase::Carry);
    h.send(StopRequested);
    until_said(&mut h, "Stopped at step 2 of 3");
    h.steps(20);
    assert_eq!(h.resource::<SiteTasks>().state().installed_count(), 1, "nothing starts by itself after a Stop");
    // Resume: step 2 again (carried on from where it stopped), after Approve;
    // then step 3 by itself.
    say(&mut h, "resume");
    until_said(&mut h, "Resuming step 2 of 3");
    step_until(&mut h, "the plan from the stop", plan_ready);
    h.send(ApproveRequested);
    until_installed(&mut h, 3);
    until_said(&mut h, "All 3 steps are done");
    assert_eq!(installed(&h, "503").as_deref(), Some("608"));
    assert_eq!(installed(&h, "504").as_deref(), Some("606"));
    drop(h);
    let journal = Journal::open(&path, &site).unwrap();
    let kinds: Vec<EventKind> = journal.events().unwrap().iter().map(|e| e.kind).collect();
    use EventKind::*;
    assert_eq!(
        kinds,
        [Approved, Started, Completed, Approved, Started, Interrupted, Approved, Started, Completed, Approved, Started, Completed]
    );
}

#[test]
fn a_skipped_step_is_left_out_and_a_failing_step_stops_the_rest() {
    // Skip: stopped before the panel is touched, step 2 is left out.
    let dir = tempfile::tempdir().unwrap();
    let site = Site::drywall_lab();
    let mut h = session_on(&site, &dir.path().join("j.sqlite"), &["501 on 602 then 502 on 604 then 504 on 606", "yes"]);
    step_until(&mut h, "the plan", plan_ready);
    h.send(ApproveRequested);
    until_installed(&mut h, 1);
    until_said(&mut h, "Step 2 of 3");
    until_phase(&mut h, Phase::Approach);
    h.send(StopRequested);
    until_said(&mut h, "Stopped at step 2 of 3");
    say(&mut h, "skip");
    until_said(&mut h, "Skipped step 2");
    step_until(&mut h, "the plan of step 3", plan_ready);
    h.send(ApproveRequested);
    until_installed(&mut h, 2);
    until_said(&mut h, "All 3 steps are done");
    assert_eq!(installed(&h, "502"), None, "skipped");
    assert_eq!(installed(&h, "504").as_deref(), Some("606"));
    drop(h);

    // Fail: the lab with a 4x8 area 9 m along the wall, beyond the track.
    let site = crate::robot::far_wall_site();
    let mut h = session_on(&site, &dir.path().join("k.sqlite"), &["501 on 602, then 502 on 699, then 503 on 608", "yes"]);
    step_until(&mut h, "the plan", plan_ready);
    h.send(ApproveRequested);
    until_installed(&mut h, 1);
    until_said(&mut h, "Step 2 of 3 failed");
    h.steps(40);
    let notes = robot_notes(&h);
    let failed = notes.iter().find(|n| n.contains("Step 2 of 3 failed")).unwrap();
    assert!(failed.contains("699") && failed.contains("not started"), "{failed}");
    assert_eq!(installed(&h, "503"), None, "step 3 never started");
    assert_eq!(h.resource::<SiteTasks>().state().installed_count(), 1);
    assert!(!h.resource::<Dialogue>().can_approve());
}

/// The app stops mid-sequence (killed while step 2 is carried): started
/// again from its journal, it offers to resume at step 2, and on "resume"
/// and Approve the rest runs; the journal then holds no sequence.
#[test]
fn a_restart_mid_sequence_offers_to_resume_from_the_step_where_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    let mut h = session_on(&site, &path, &["501 on 602, then 503 on 608, then 504 on 606", "yes"]);
    step_until(&mut h, "the plan", plan_ready);
    h.send(ApproveRequested);
    until_installed(&mut h, 1);
    until_said(&mut h, "Step 2 of 3");
    until_phase(&mut h, Phase::Carry);
    // Killed: no shutdown runs.
    std::mem::forget(h);
    let mut journal = Journal::open(&path, &site).unwrap();
    let record = journal.sequence().unwrap().expect("the sequence is in the journal");
    assert_eq!(record.steps.len(), 3);
    assert_eq!(record.at, 1, "at step 2");
    let recovery = journal.recover(&site).unwrap();
    assert_eq!(recovery.state.installed_count(), 1);
    drop(journal);

    let fixed = app_robot::static_obstacles(&site, None);
    let mut h = session_with(Journal::open(&path, &site).unwrap(), recovery.state, None, fixed, &["resume"]);
    until_said(&mut h, "A sequence was under way when the app stopped: step 2 of 3 (panel 503 on stud 608) is next");
    until_said(&mut h, "Resuming step 2 of 3");
    step_until(&mut h, "the plan of step 2", plan_ready);
    h.send(ApproveRequested);
    until_installed(&mut h, 3);
    until_said(&mut h, "All 3 steps are done");
    h.steps(3);
    drop(h);
    let journal = Journal::open(&path, &site).unwrap();
    assert_eq!(journal.sequence().unwrap(), None, "over: nothing to resume");
    let completed: Vec<String> = journal
        .events()
        .unwrap()
        .iter()
        .filter(|e| e.kind == EventKind::Completed)
        .map(|e| e.task.target.to_string())
        .collect();
    assert_eq!(completed, ["501", "503", "504"], "each step once");
}
