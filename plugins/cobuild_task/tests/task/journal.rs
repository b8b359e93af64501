use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use cobuild_task::{EventKind, Journal, JournalError, RejectionKind, Site, Task};

use crate::tiled_site;

fn task(t: &str, d: &str) -> Task {
    Task {
        target: t.into(),
        destination: d.into(),
    }
}

#[test]
fn a_restart_comes_back_with_the_same_installed_state() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nested/folder/journal.sqlite");
    let site = Site::drywall_lab();
    {
        let mut j = Journal::open(&path, &site).unwrap();
        for (t, d) in [("501", "602"), ("504", "606")] {
            j.append(EventKind::Approved, &task(t, d), "").unwrap();
            j.append(EventKind::Started, &task(t, d), "").unwrap();
            j.append(EventKind::Completed, &task(t, d), "").unwrap();
        }
        j.append(EventKind::Approved, &task("502", "604"), "")
            .unwrap();
        j.append(EventKind::Failed, &task("502", "604"), "unreachable")
            .unwrap();
    }
    let mut j = Journal::open(&path, &site).unwrap();
    let rec = j.recover(&site).unwrap();
    assert_eq!(rec.state.installed_count(), 2);
    assert_eq!(rec.state.installed_at("501").unwrap().as_str(), "602");
    assert_eq!(rec.state.installed_at("504").unwrap().as_str(), "606");
    assert_eq!(
        rec.state.installed_at("502"),
        None,
        "a failed task installs nothing"
    );
    assert!(rec.interrupted.is_empty());
    assert!(rec.refused.is_empty());
    // The recovered state is what the guard uses: 501 can't be installed again.
    let again = rec
        .state
        .propose(&cobuild_task::TaskRequest::new("501", "604"))
        .unwrap_err();
    assert_eq!(again.kind(), RejectionKind::AlreadyInstalled);
    let events = j.events().unwrap();
    assert_eq!(events.len(), 8);
    assert_eq!(events[7].detail, "unreachable");
    assert!(
        events
            .windows(2)
            .all(|w| w[0].seq < w[1].seq && w[0].at_ms <= w[1].at_ms)
    );
}

#[test]
fn open_tasks_are_closed_as_interrupted_and_never_installed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    {
        let mut j = Journal::open(&path, &site).unwrap();
        j.append(EventKind::Approved, &task("503", "608"), "")
            .unwrap();
        j.append(EventKind::Started, &task("503", "608"), "")
            .unwrap();
        // ... and the process dies here.
    }
    let mut j = Journal::open(&path, &site).unwrap();
    let rec = j.recover(&site).unwrap();
    assert_eq!(rec.interrupted, [task("503", "608")]);
    assert_eq!(rec.state.installed_count(), 0);
    assert_eq!(
        j.events().unwrap().last().unwrap().kind,
        EventKind::Interrupted
    );
    // A second recovery finds nothing open any more.
    let rec = j.recover(&site).unwrap();
    assert!(rec.interrupted.is_empty());
}

/// A site authority's journal keeps who asked for each event (worker and
/// robot); a journal written before it kept them opens with its old events
/// (who asked: empty) and keeps who asked for the new ones.
#[test]
fn an_authoritys_events_keep_who_asked_also_in_a_journal_written_before() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("authority.sqlite");
    let site = Site::drywall_lab();
    {
        let mut j = Journal::open(&path, &site).unwrap();
        j.append_with_holds(EventKind::Approved, &task("503", "604"), "given", ("ana", "arm-1"), &[]).unwrap();
        j.append(EventKind::Approved, &task("501", "602"), "").unwrap();
    }
    let events = Journal::open(&path, &site).unwrap().events().unwrap();
    let who: Vec<(&str, &str)> = events.iter().map(|e| (&e.worker[..], &e.robot[..])).collect();
    assert_eq!(who, [("ana", "arm-1"), ("", "")]);
    // The layout before: no worker or robot columns.
    {
        let c = rusqlite::Connection::open(&path).unwrap();
        c.execute_batch(
            "CREATE TABLE old (
                 seq INTEGER PRIMARY KEY AUTOINCREMENT,
                 at_ms INTEGER NOT NULL,
                 kind TEXT NOT NULL,
                 target TEXT NOT NULL,
                 destination TEXT NOT NULL,
                 detail TEXT NOT NULL DEFAULT ''
             );
             INSERT INTO old SELECT seq, at_ms, kind, target, destination, detail FROM events;
             DROP TABLE events;
             ALTER TABLE old RENAME TO events;",
        )
        .unwrap();
        let columns: i64 =
            c.query_row("SELECT COUNT(*) FROM pragma_table_info('events')", [], |r| r.get(0)).unwrap();
        assert_eq!(columns, 6);
    }
    let mut j = Journal::open(&path, &site).unwrap();
    j.append_with_holds(EventKind::Started, &task("503", "604"), "", ("ana", "arm-1"), &[]).unwrap();
    let events = j.events().unwrap();
    let who: Vec<(&str, &str, &str)> =
        events.iter().map(|e| (e.task.target.as_str(), &e.worker[..], &e.robot[..])).collect();
    assert_eq!(who, [("503", "", ""), ("501", "", ""), ("503", "ana", "arm-1")]);
    assert_eq!(events[0].detail, "given");
}

#[test]
fn a_duplicate_completion_is_refused_not_installed_twice() {
    let site = Site::drywall_lab();
    let mut j = Journal::in_memory(&site).unwrap();
    j.append(EventKind::Completed, &task("501", "602"), "")
        .unwrap();
    j.append(EventKind::Completed, &task("501", "604"), "")
        .unwrap();
    j.append(EventKind::Completed, &task("502", "602"), "")
        .unwrap();
    let rec = j.recover(&site).unwrap();
    assert_eq!(rec.state.installed_count(), 1);
    assert_eq!(rec.refused.len(), 2);
    assert!(
        rec.refused
            .iter()
            .all(|(_, r)| r.kind() == RejectionKind::AlreadyInstalled)
    );
}

#[test]
fn another_sites_journal_is_an_error_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let lab = Site::drywall_lab();
    {
        let mut j = Journal::open(&path, &lab).unwrap();
        j.append(EventKind::Completed, &task("501", "602"), "")
            .unwrap();
    }
    // Fold the WAL into the main file so that "untouched" compares one file.
    checkpoint(&path);
    let before = std::fs::read(&path).unwrap();
    let other = Site::from_spec(tiled_site(10)).unwrap();
    let err = Journal::open(&path, &other).unwrap_err();
    assert!(matches!(err, JournalError::SiteMismatch { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("drywall-lab") && msg.contains("tiled-10") && msg.contains("j.sqlite"),
        "{msg}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), before);
    // The right site still opens it, with its data.
    let mut j = Journal::open(&path, &lab).unwrap();
    assert_eq!(j.recover(&lab).unwrap().state.installed_count(), 1);
}

fn checkpoint(path: &std::path::Path) {
    // Opening and closing the journal once checkpoints its WAL (SQLite does so
    // when the last connection closes).
    let site = Site::drywall_lab();
    drop(Journal::open(path, &site).unwrap());
}

#[test]
fn a_corrupt_or_foreign_file_is_an_error_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let site = Site::drywall_lab();
    let garbage = dir.path().join("garbage.sqlite");
    let bytes: Vec<u8> = (0..4096u32).map(|i| (i * 31 % 251) as u8).collect();
    std::fs::write(&garbage, &bytes).unwrap();
    let err = Journal::open(&garbage, &site).unwrap_err();
    assert!(matches!(err, JournalError::Corrupt { .. }), "{err}");
    assert!(err.to_string().contains("garbage.sqlite") && err.to_string().contains("untouched"));
    assert_eq!(std::fs::read(&garbage).unwrap(), bytes);

    // A valid SQLite database that is not a journal.
    let foreign = dir.path().join("foreign.sqlite");
    {
        let mut j = Journal::open(&foreign, &site).unwrap();
        j.append(EventKind::Approved, &task("501", "602"), "")
            .unwrap();
    }
    // Truncate it in the middle of its pages: a torn copy.
    let full = std::fs::read(&foreign).unwrap();
    std::fs::remove_file(foreign.with_extension("sqlite-wal")).ok();
    let torn = &full[..full.len().min(100)];
    std::fs::write(&foreign, torn).unwrap();
    let err = Journal::open(&foreign, &site).unwrap_err();
    assert!(matches!(err, JournalError::Corrupt { .. }), "{err}");
    assert_eq!(std::fs::read(&foreign).unwrap(), torn);
}

/// The site the child writer and the parent share: many panels, so that the child
/// can complete tasks for as long as it runs.
fn crash_site() -> Site {
    Site::from_spec(tiled_site(4000)).unwrap()
}

const CHILD_ENV: &str = "COBUILD_JOURNAL_CHILD";

/// Not a test of its own: the child process of
/// `a_killed_writer_loses_nothing_it_acknowledged`, started through this binary.
#[test]
#[ignore = "child process of a_killed_writer_loses_nothing_it_acknowledged"]
fn journal_child_writer() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    let site = crash_site();
    let mut j = Journal::open(&path, &site).unwrap();
    let mut state = j.recover(&site).unwrap().state;
    for t in site.targets() {
        let d = state.free_destinations_for(&t.size).next().unwrap().clone();
        let task = Task {
            target: t.id.clone(),
            destination: d,
        };
        for kind in [
            EventKind::Approved,
            EventKind::Started,
            EventKind::Completed,
        ] {
            let seq = j.append(kind, &task, "child").unwrap();
            // Acknowledged: append returned, so the event is on disk.
            println!(
                "acked {seq} {} {} {}",
                kind.as_str(),
                task.target,
                task.destination
            );
        }
        state.install(&task).unwrap();
    }
}

#[test]
fn a_killed_writer_loses_nothing_it_acknowledged() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crash.sqlite");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "journal::journal_child_writer",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    let mut acked: Vec<(i64, String, String, String)> = Vec::new();
    for line in stdout.lines() {
        let line = line.unwrap();
        let Some(rest) = line.strip_prefix("acked ") else {
            continue;
        };
        let f: Vec<&str> = rest.split(' ').collect();
        acked.push((f[0].parse().unwrap(), f[1].into(), f[2].into(), f[3].into()));
        // Kill it mid-task (after an "approved" or "started"), while it writes.
        if acked.len() >= 200 && acked.len() % 3 != 0 {
            child.kill().unwrap();
            break;
        }
    }
    let status = child.wait().unwrap();
    assert!(!status.success(), "the child was killed, not finished");
    assert!(
        acked.len() >= 200,
        "the child acknowledged {} events",
        acked.len()
    );

    let site = crash_site();
    let mut j = Journal::open(&path, &site).unwrap();
    let events = j.events().unwrap();
    // Every acknowledged event is there, in order, with what was written.
    for (seq, kind, t, d) in &acked {
        let e = events
            .iter()
            .find(|e| e.seq == *seq)
            .unwrap_or_else(|| panic!("event {seq} lost"));
        assert_eq!(
            (
                e.kind.as_str(),
                e.task.target.as_str(),
                e.task.destination.as_str()
            ),
            (kind.as_str(), t.as_str(), d.as_str())
        );
    }
    let completed_acked = acked.iter().filter(|a| a.1 == "completed").count();
    let rec = j.recover(&site).unwrap();
    assert!(rec.refused.is_empty(), "no panel completed twice");
    let completed_in_log = events
        .iter()
        .filter(|e| e.kind == EventKind::Completed)
        .count();
    assert_eq!(rec.state.installed_count(), completed_in_log);
    assert!(completed_in_log >= completed_acked);
    // The task open when the process died (the child may have finished the one it
    // acknowledged last before the signal landed) is interrupted, not installed.
    assert!(rec.interrupted.len() <= 1, "{:?}", rec.interrupted);
    let last = events.last().unwrap();
    assert_eq!(
        rec.interrupted.is_empty(),
        last.kind == EventKind::Completed
    );
    for open in &rec.interrupted {
        assert_eq!(rec.state.installed_at(open.target.as_str()), None);
        assert_eq!(&last.task, open);
    }
    // And the journal keeps working after the crash.
    j.append(EventKind::Approved, &last.task, "retry").unwrap();
}

/// The people monitors' changes are kept in order across a restart, and
/// each robot's last one is there by itself (what a restart holds it in).
#[test]
fn each_robots_last_safety_change_is_kept_across_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    {
        let mut j = Journal::open(&path, &site).unwrap();
        j.append_safety(1, "robot1", "RUNNING", "speed 100 %").unwrap();
        j.append_safety(2, "robot2", "STOPPED: person ana", "speed 0 %").unwrap();
        j.append_safety(3, "robot1", "STOPPED: no data from /cobuild/site/people", "speed 0 %").unwrap();
        j.append_safety(4, "robot2", "SLOWED 0 % (ramping up)", "speed 0 %; resumed by the worker").unwrap();
    }
    let j = Journal::open(&path, &site).unwrap();
    let all: Vec<(i64, String)> = j.safety().unwrap().into_iter().map(|r| (r.at_ms, r.robot)).collect();
    assert_eq!(all, [(1, "robot1".into()), (2, "robot2".into()), (3, "robot1".into()), (4, "robot2".into())]);
    let last: Vec<(String, String)> = j.last_safety().unwrap().into_iter().map(|r| (r.robot, r.state)).collect();
    assert_eq!(
        last,
        [
            ("robot1".to_string(), "STOPPED: no data from /cobuild/site/people".to_string()),
            ("robot2".to_string(), "SLOWED 0 % (ramping up)".to_string())
        ]
    );
}
