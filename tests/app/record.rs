//! `--record FILE` and `cobuild replay FILE`: a session on the built-in IFC
//! site recorded as it goes (two panels installed, a wrong instruction, the
//! app closed), played back by the `cobuild replay` command, which ends in the
//! same state; a record whose end state was tampered with is caught.

use bevy::prelude::*;
use cobuild::config::Config;
use cobuild::record::{self, Line, RecordPlugin, Recorder};
use cobuild_plugins::robot as app_robot;
use cobuild_dialogue::prelude::*;
use cobuild_task::{Journal, TaskState};

use crate::robot::{plan_ready_for, say, session_with_robots, step_until, until_done};

/// A session on the built-in IFC site with `robots`, its journal in `dir`,
/// recorded to `record` as it goes.
fn recorded_session(
    dir: &std::path::Path,
    record: &std::path::Path,
    robots: Vec<app_robot::SiteRobotSpec>,
) -> cobuild_testkit::HeadlessApp {
    let loaded = cobuild::load_site(&Config::default()).unwrap();
    let site = loaded.site.clone();
    let bim = loaded.bim.unwrap();
    let fixed = app_robot::static_obstacles(&site, Some(&bim));
    let recorder = Recorder::create(record, &site, &robots).unwrap();
    let journal = Journal::open(dir.join("j.sqlite"), &site).unwrap();
    let mut h = session_with_robots(None, journal, TaskState::new(site), Some(bim), fixed, Some(robots), &[], move |app| {
        app.insert_resource(recorder).add_plugins(RecordPlugin);
    });
    h.steps(2);
    h
}

#[test]
fn a_recorded_session_replays_to_the_same_end_state() {
    let dir = tempfile::tempdir().unwrap();
    let rec_path = dir.path().join("session.jsonl");
    // The built-in arm, as a session without [[robots]] has it.
    let mut h = recorded_session(dir.path(), &rec_path, vec![app_robot::SiteRobotSpec::new("robot", Default::default())]);
    for (t, d) in [("504", "606"), ("501", "602")] {
        say(&mut h, &format!("panel {t} to stud {d}"));
        say(&mut h, "yes");
        step_until(&mut h, "the plan", |w| plan_ready_for(w, t));
        h.send(ApproveRequested);
        until_done(&mut h);
    }
    say(&mut h, "panel 501 to stud 608");
    h.steps(5);
    // Closing the app writes the last state.
    h.send(AppExit::Success);
    h.step();
    drop(h);

    let lines = record::read(&rec_path).unwrap();
    assert!(matches!(lines[0], Line::Header { .. }));
    let sends = lines
        .iter()
        .filter(|l| matches!(l, Line::Send { .. }))
        .count();
    assert_eq!(sends, 5);
    assert_eq!(
        lines
            .iter()
            .filter(|l| matches!(l, Line::Approve { .. }))
            .count(),
        2
    );
    let Some(Line::State(last)) = lines.iter().rev().find(|l| matches!(l, Line::State(_))) else {
        panic!()
    };
    assert_eq!(
        last.installed,
        [
            ("501".to_string(), "602".to_string()),
            ("504".to_string(), "606".to_string())
        ]
    );
    assert_eq!(last.conversation.len(), 14, "{:?}", last.conversation);

    // `cobuild replay` ends where the record did.
    let out = crate::cobuild()
        .arg("replay")
        .arg(&rec_path)
        .output()
        .unwrap();
    let stdout = crate::stdout_of(&out);
    assert!(
        stdout.contains("the same end state (2 installed, 14 turns"),
        "{stdout}"
    );

    // A record whose end differs (a panel moved by 5 cm) is caught, and says how.
    let text = std::fs::read_to_string(&rec_path).unwrap();
    let mut tampered: Vec<Line> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    if let Some(Line::State(s)) = tampered
        .iter_mut()
        .rev()
        .find(|l| matches!(l, Line::State(_)))
    {
        let p = s.panels.iter_mut().find(|p| p.0 == "504").unwrap();
        p.1[0] += 0.05;
    }
    let bad = dir.path().join("tampered.jsonl");
    let body: Vec<String> = tampered
        .iter()
        .map(|l| serde_json::to_string(l).unwrap())
        .collect();
    std::fs::write(&bad, body.join("\n")).unwrap();
    let out = crate::cobuild().arg("replay").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("element 504: 50.0 mm"), "{stdout}");
    // A version 1 record (no robots in its header) replays on the built-in
    // arm, saying so; a newer version than this cobuild's is refused.
    for (version, robots) in [(1, false), (record::RECORD_VERSION + 1, true)] {
        let mut lines = record::read(&rec_path).unwrap();
        if let Line::Header { version: v, robots: r, .. } = &mut lines[0] {
            *v = version;
            if !robots {
                r.clear();
            }
        }
        let path = dir.path().join(format!("v{version}.jsonl"));
        let body: Vec<String> = lines.iter().map(|l| serde_json::to_string(l).unwrap()).collect();
        std::fs::write(&path, body.join("\n")).unwrap();
        let out = crate::cobuild().arg("replay").arg(&path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        if version == 1 {
            assert!(stderr.contains("names no robots (an older record): replayed on the built-in arm"), "{stderr}");
            assert!(crate::stdout_of(&out).contains("the same end state (2 installed"), "{stderr}");
        } else {
            assert_eq!(out.status.code(), Some(2), "{stderr}");
            assert!(stderr.contains(&format!("is a version {version} record")), "{stderr}");
        }
    }
    // Not a record: named, with the line.
    let junk = dir.path().join("junk.jsonl");
    std::fs::write(&junk, "{\"kind\": \"header\"}\n").unwrap();
    let out = crate::cobuild().arg("replay").arg(&junk).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("junk.jsonl:1"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A record keeps the robots it was made with, and `cobuild replay` replays
/// on them: here two IRB 4600s from their maker's xacro package, the task
/// given to robot2 by name (on the built-in arm alone the robot would answer
/// in other words, and the replay would say the conversations differ).
#[test]
fn a_record_replays_on_the_robots_it_was_made_with() {
    let dir = tempfile::tempdir().unwrap();
    let rec_path = dir.path().join("two-robots.jsonl");
    let robots = vec![
        app_robot::SiteRobotSpec::new("robot1", crate::robots::irb4600(-0.5, 2.0)),
        app_robot::SiteRobotSpec::new("robot2", crate::robots::irb4600(2.9, 5.4)),
    ];
    let mut h = recorded_session(dir.path(), &rec_path, robots);
    say(&mut h, "robot two, panel 503 to stud 608");
    say(&mut h, "yes");
    step_until(&mut h, "the plan", |w| plan_ready_for(w, "503"));
    h.send(ApproveRequested);
    until_done(&mut h);
    h.send(AppExit::Success);
    h.step();
    drop(h);

    let lines = record::read(&rec_path).unwrap();
    let Line::Header { robots, .. } = &lines[0] else { panic!("{:?}", lines[0]) };
    let names: Vec<&str> = robots.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["robot1", "robot2"]);
    assert!(robots.iter().all(|r| r.description.file.as_ref().is_some_and(|f| f.ends_with("irb4600_60_205.xacro"))), "{robots:?}");
    let Some(Line::State(last)) = lines.iter().rev().find(|l| matches!(l, Line::State(_))) else { panic!() };
    assert_eq!(last.installed, [("503".to_string(), "608".to_string())]);
    assert!(last.conversation.iter().any(|(_, t)| t.starts_with("robot2 here:")), "{:?}", last.conversation);

    let out = crate::cobuild().arg("replay").arg(&rec_path).output().unwrap();
    let stdout = crate::stdout_of(&out);
    assert!(stdout.contains("the same end state (1 installed"), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
}
