//! The durable journal: every approval, start, completion, failure and interruption
//! is appended to an embedded SQLite database and synced to disk before `append`
//! returns, so a restart — or a crash mid-task — comes back with the same installed
//! state and never installs a panel twice.
//!
//! Only a `completed` event installs a panel. A task approved or started but never
//! finished is closed as `interrupted` on recovery: the robot may have moved, so a
//! person has to look before it is tried again.
//!
//! A journal belongs to one site (by name and [`Site::fingerprint`]). Opening the
//! journal of another site, or a file that is not a journal, is an error and leaves
//! the file byte-for-byte untouched: it is first checked through a read-only
//! connection, and only a good journal is then opened for writing.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use rusqlite::{Connection, OpenFlags, OptionalExtension, params};
use serde::{Deserialize, Serialize};

use crate::site::{ElementId, Site};
use crate::state::{Rejection, Task, TaskState};

const APPLICATION: &str = "cobuild-journal";
const SCHEMA_VERSION: i64 = 1;

/// What happened to a task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Approved,
    Started,
    Completed,
    Failed,
    Interrupted,
}

impl EventKind {
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Approved => "approved",
            EventKind::Started => "started",
            EventKind::Completed => "completed",
            EventKind::Failed => "failed",
            EventKind::Interrupted => "interrupted",
        }
    }

    pub fn parse(s: &str) -> Option<EventKind> {
        [
            EventKind::Approved,
            EventKind::Started,
            EventKind::Completed,
            EventKind::Failed,
            EventKind::Interrupted,
        ]
        .into_iter()
        .find(|k| k.as_str() == s)
    }

    /// Ends a task (it is no longer open).
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            EventKind::Completed | EventKind::Failed | EventKind::Interrupted
        )
    }
}

/// One journal row.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Event {
    pub seq: i64,
    /// Milliseconds since the Unix epoch.
    pub at_ms: i64,
    pub kind: EventKind,
    pub task: Task,
    pub detail: String,
    /// On a site authority's journal, the worker whose app asked and the
    /// robot that does it (empty in an app's own journal, which serves one
    /// worker, and in journals written before these were kept).
    #[serde(default)]
    pub worker: String,
    #[serde(default)]
    pub robot: String,
}

/// A sequence of tasks the worker approved, and the step it is at (0-based):
/// what a restart offers to resume.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SequenceRecord {
    pub steps: Vec<Task>,
    pub at: usize,
}

/// A task a site authority gave a worker (and the robot that does it), not
/// yet ended: what a restarted authority still owes that worker.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HoldRecord {
    pub task: Task,
    pub worker: String,
    pub robot: String,
    /// The robot has started it.
    pub started: bool,
    /// The space its motion sweeps, reserved against the other robots'.
    #[serde(default)]
    pub swept: Vec<crate::SpaceBox>,
}

/// Where one robot of a worker's app stands, as the app last told a site
/// authority: kept in its journal, since a robot stays where it is when its
/// app (or the authority) goes away.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StandingRecord {
    pub worker: String,
    pub robot: String,
    /// One box per moving part.
    pub space: Vec<crate::SpaceBox>,
}

/// One line of the conversation, as saved with the journal.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct JournalMessage {
    pub seq: i64,
    pub at_ms: i64,
    /// `worker` or `robot`.
    pub speaker: String,
    pub text: String,
    /// JSON with what else goes with it (selections, verdict).
    pub meta: String,
}

/// A change of a robot's people monitor (speed and separation monitoring),
/// as saved with the journal: once per change, not per frame.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SafetyRecord {
    pub seq: i64,
    pub at_ms: i64,
    /// The robot's name.
    pub robot: String,
    /// The state entered: `RUNNING`, `SLOWED 40 % (ana)`, `STOPPED: person ana`.
    pub state: String,
    /// The figures: the person and their source, d, S_p and its terms, the
    /// speed; who resumed.
    pub detail: String,
}

#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error(
        "journal {path}: it belongs to site {found_site:?} (fingerprint {found_fingerprint}), not to site {expected_site:?} (fingerprint {expected_fingerprint}); the file was left untouched — choose another journal path for this site"
    )]
    SiteMismatch {
        path: PathBuf,
        expected_site: String,
        expected_fingerprint: String,
        found_site: String,
        found_fingerprint: String,
    },
    #[error(
        "journal {path}: not a Cobuild journal, or corrupt ({detail}); the file was left untouched"
    )]
    Corrupt { path: PathBuf, detail: String },
    #[error("journal {path}: can't create its folder: {source}")]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("journal {path}: {source}")]
    Sqlite {
        path: PathBuf,
        source: rusqlite::Error,
    },
}

/// What recovery found.
#[derive(Debug)]
pub struct Recovery {
    /// The installed state rebuilt from completed events.
    pub state: TaskState,
    /// Tasks that were open (approved or started, never ended): closed as
    /// interrupted by [`Journal::recover`], left open by [`Journal::replay`].
    pub interrupted: Vec<Task>,
    /// Completed events the guard refused to replay (e.g. a second completion of
    /// the same panel written by an older build), with the reason.
    pub refused: Vec<(i64, Rejection)>,
}

/// An open journal.
pub struct Journal {
    conn: Connection,
    path: PathBuf,
}

impl std::fmt::Debug for Journal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Journal").field("path", &self.path).finish()
    }
}

/// Now, milliseconds since the Unix epoch (the journal's clock).
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

impl Journal {
    /// Opens (or creates) the journal at `path` for `site`.
    pub fn open(path: impl AsRef<Path>, site: &Site) -> Result<Journal, JournalError> {
        let path = path.as_ref().to_path_buf();
        let exists = std::fs::metadata(&path)
            .map(|m| m.len() > 0)
            .unwrap_or(false);
        if exists {
            Self::check_existing(&path, site)?;
        } else if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| JournalError::Folder {
                path: path.clone(),
                source,
            })?;
        }
        let sql = |source| JournalError::Sqlite {
            path: path.clone(),
            source,
        };
        let conn = Connection::open(&path).map_err(sql)?;
        Self::init(conn, path.clone(), site, !exists)
    }

    /// A journal that lives only in memory (tests, `eval`).
    pub fn in_memory(site: &Site) -> Result<Journal, JournalError> {
        let path = PathBuf::from(":memory:");
        let conn = Connection::open_in_memory().map_err(|source| JournalError::Sqlite {
            path: path.clone(),
            source,
        })?;
        Self::init(conn, path, site, true)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn check_existing(path: &Path, site: &Site) -> Result<(), JournalError> {
        let corrupt = |detail: String| JournalError::Corrupt {
            path: path.to_path_buf(),
            detail,
        };
        let conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|e| corrupt(e.to_string()))?;
        let check: String = conn
            .query_row("PRAGMA quick_check", [], |r| r.get(0))
            .map_err(|e| corrupt(e.to_string()))?;
        if check != "ok" {
            return Err(corrupt(format!("integrity check: {check}")));
        }
        let meta = |key: &str| -> Result<Option<String>, JournalError> {
            conn.query_row("SELECT value FROM meta WHERE key = ?1", [key], |r| r.get(0))
                .optional()
                .map_err(|e| corrupt(e.to_string()))
        };
        if meta("application")?.as_deref() != Some(APPLICATION) {
            return Err(corrupt("no Cobuild journal header".into()));
        }
        let version: i64 = meta("schema_version")?
            .and_then(|v| v.parse().ok())
            .unwrap_or(-1);
        if version != SCHEMA_VERSION {
            return Err(corrupt(format!(
                "schema version {version}, this build reads {SCHEMA_VERSION}"
            )));
        }
        let found_site = meta("site_name")?.unwrap_or_default();
        let found_fingerprint = meta("site_fingerprint")?.unwrap_or_default();
        let expected_fingerprint = format!("{:016x}", site.fingerprint());
        if found_site != site.name() || found_fingerprint != expected_fingerprint {
            return Err(JournalError::SiteMismatch {
                path: path.to_path_buf(),
                expected_site: site.name().to_owned(),
                expected_fingerprint,
                found_site,
                found_fingerprint,
            });
        }
        Ok(())
    }

    fn init(
        conn: Connection,
        path: PathBuf,
        site: &Site,
        fresh: bool,
    ) -> Result<Journal, JournalError> {
        let sql = |source| JournalError::Sqlite {
            path: path.clone(),
            source,
        };
        // WAL + synchronous=FULL: each committed append is fsynced to the log.
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(sql)?;
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(sql)?;
        conn.busy_timeout(std::time::Duration::from_secs(5))
            .map_err(sql)?;
        // The conversation, and the people monitors' changes, saved beside
        // the events.
        conn.execute_batch(
            "CREATE TABLE IF NOT EXISTS messages (
                 seq INTEGER PRIMARY KEY AUTOINCREMENT,
                 at_ms INTEGER NOT NULL,
                 speaker TEXT NOT NULL,
                 text TEXT NOT NULL,
                 meta TEXT NOT NULL DEFAULT '{}'
             );
             CREATE TABLE IF NOT EXISTS safety (
                 seq INTEGER PRIMARY KEY AUTOINCREMENT,
                 at_ms INTEGER NOT NULL,
                 robot TEXT NOT NULL,
                 state TEXT NOT NULL,
                 detail TEXT NOT NULL DEFAULT ''
             );",
        )
        .map_err(sql)?;
        if fresh {
            conn.execute_batch(
                "BEGIN;
                 CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
                 CREATE TABLE IF NOT EXISTS events (
                     seq INTEGER PRIMARY KEY AUTOINCREMENT,
                     at_ms INTEGER NOT NULL,
                     kind TEXT NOT NULL,
                     target TEXT NOT NULL,
                     destination TEXT NOT NULL,
                     detail TEXT NOT NULL DEFAULT '',
                     worker TEXT NOT NULL DEFAULT '',
                     robot TEXT NOT NULL DEFAULT ''
                 );
                 COMMIT;",
            )
            .map_err(sql)?;
            let fingerprint = format!("{:016x}", site.fingerprint());
            for (k, v) in [
                ("application", APPLICATION),
                ("schema_version", &SCHEMA_VERSION.to_string()),
                ("site_name", site.name()),
                ("site_fingerprint", &fingerprint),
            ] {
                conn.execute(
                    "INSERT OR REPLACE INTO meta (key, value) VALUES (?1, ?2)",
                    params![k, v],
                )
                .map_err(sql)?;
            }
        }
        // Journals written before events kept who asked get the columns
        // (empty for their old events): the same schema version, readable
        // by the builds before.
        for column in ["worker", "robot"] {
            let has: bool = conn
                .query_row("SELECT COUNT(*) FROM pragma_table_info('events') WHERE name = ?1", [column], |r| {
                    r.get::<_, i64>(0)
                })
                .map_err(sql)?
                > 0;
            if !has {
                conn.execute_batch(&format!("ALTER TABLE events ADD COLUMN {column} TEXT NOT NULL DEFAULT ''"))
                    .map_err(sql)?;
            }
        }
        Ok(Journal { conn, path })
    }

    /// Appends one event; it is on disk when this returns. Returns its sequence
    /// number.
    pub fn append(
        &mut self,
        kind: EventKind,
        task: &Task,
        detail: &str,
    ) -> Result<i64, JournalError> {
        self.append_by(kind, task, detail, ("", ""))
    }

    /// [`Journal::append`], with who asked for the task and which robot did
    /// it, where known (empty where not).
    pub fn append_by(
        &mut self,
        kind: EventKind,
        task: &Task,
        detail: &str,
        (worker, robot): (&str, &str),
    ) -> Result<i64, JournalError> {
        self.conn
            .execute(
                "INSERT INTO events (at_ms, kind, target, destination, detail, worker, robot) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![now_ms(), kind.as_str(), task.target.as_str(), task.destination.as_str(), detail, worker, robot],
            )
            .map_err(|source| JournalError::Sqlite { path: self.path.clone(), source })?;
        Ok(self.conn.last_insert_rowid())
    }

    /// Saves one line of the conversation; on disk when this returns.
    pub fn append_message(
        &mut self,
        at_ms: i64,
        speaker: &str,
        text: &str,
        meta: &str,
    ) -> Result<i64, JournalError> {
        self.conn
            .execute(
                "INSERT INTO messages (at_ms, speaker, text, meta) VALUES (?1, ?2, ?3, ?4)",
                params![at_ms, speaker, text, meta],
            )
            .map_err(|source| JournalError::Sqlite {
                path: self.path.clone(),
                source,
            })?;
        Ok(self.conn.last_insert_rowid())
    }

    /// Saves one change of a robot's people monitor; on disk when this returns.
    pub fn append_safety(&mut self, at_ms: i64, robot: &str, state: &str, detail: &str) -> Result<i64, JournalError> {
        self.conn
            .execute(
                "INSERT INTO safety (at_ms, robot, state, detail) VALUES (?1, ?2, ?3, ?4)",
                params![at_ms, robot, state, detail],
            )
            .map_err(|source| JournalError::Sqlite { path: self.path.clone(), source })?;
        Ok(self.conn.last_insert_rowid())
    }

    /// The people monitors' changes, oldest first.
    pub fn safety(&self) -> Result<Vec<SafetyRecord>, JournalError> {
        self.safety_where("ORDER BY seq")
    }

    /// Each robot's last change of its people monitor (what it was in when
    /// the app stopped), in the order they came.
    pub fn last_safety(&self) -> Result<Vec<SafetyRecord>, JournalError> {
        self.safety_where("WHERE seq IN (SELECT MAX(seq) FROM safety GROUP BY robot) ORDER BY seq")
    }

    fn safety_where(&self, clause: &str) -> Result<Vec<SafetyRecord>, JournalError> {
        let sql = |source| JournalError::Sqlite { path: self.path.clone(), source };
        let mut stmt =
            self.conn.prepare(&format!("SELECT seq, at_ms, robot, state, detail FROM safety {clause}")).map_err(sql)?;
        let rows = stmt
            .query_map([], |r| {
                Ok(SafetyRecord { seq: r.get(0)?, at_ms: r.get(1)?, robot: r.get(2)?, state: r.get(3)?, detail: r.get(4)? })
            })
            .map_err(sql)?;
        rows.collect::<Result<Vec<_>, _>>().map_err(sql)
    }

    /// The saved conversation, oldest first.
    pub fn messages(&self) -> Result<Vec<JournalMessage>, JournalError> {
        let sql = |source| JournalError::Sqlite {
            path: self.path.clone(),
            source,
        };
        let mut stmt = self
            .conn
            .prepare("SELECT seq, at_ms, speaker, text, meta FROM messages ORDER BY seq")
            .map_err(sql)?;
        let rows = stmt
            .query_map([], |r| {
                Ok(JournalMessage {
                    seq: r.get(0)?,
                    at_ms: r.get(1)?,
                    speaker: r.get(2)?,
                    text: r.get(3)?,
                    meta: r.get(4)?,
                })
            })
            .map_err(sql)?;
        rows.collect::<Result<Vec<_>, _>>().map_err(sql)
    }

    /// All events, oldest first.
    pub fn events(&self) -> Result<Vec<Event>, JournalError> {
        let sql = |source| JournalError::Sqlite {
            path: self.path.clone(),
            source,
        };
        let mut stmt = self
            .conn
            .prepare(
                "SELECT seq, at_ms, kind, target, destination, detail, worker, robot FROM events ORDER BY seq",
            )
            .map_err(sql)?;
        let rows = stmt
            .query_map([], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, i64>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, String>(3)?,
                    r.get::<_, String>(4)?,
                    r.get::<_, String>(5)?,
                    r.get::<_, String>(6)?,
                    r.get::<_, String>(7)?,
                ))
            })
            .map_err(sql)?;
        let mut out = Vec::new();
        for row in rows {
            let (seq, at_ms, kind, target, destination, detail, worker, robot) = row.map_err(sql)?;
            let kind = EventKind::parse(&kind).ok_or_else(|| JournalError::Corrupt {
                path: self.path.clone(),
                detail: format!("event {seq} has unknown kind {kind:?}"),
            })?;
            out.push(Event {
                seq,
                at_ms,
                kind,
                task: Task {
                    target: ElementId(target),
                    destination: ElementId(destination),
                },
                detail,
                worker,
                robot,
            });
        }
        Ok(out)
    }

    /// Rebuilds the installed state from the events, and closes every task that
    /// was left open as interrupted (appending those events).
    pub fn recover(&mut self, site: &Site) -> Result<Recovery, JournalError> {
        let recovery = self.replay(site)?;
        for task in &recovery.interrupted {
            self.append(
                EventKind::Interrupted,
                task,
                "open when the journal was reopened",
            )?;
        }
        Ok(recovery)
    }

    /// The installed state and the tasks left open, as the events leave them;
    /// writes nothing (the open tasks are in [`Recovery::interrupted`], not
    /// yet closed).
    pub fn replay(&self, site: &Site) -> Result<Recovery, JournalError> {
        let mut state = TaskState::new(site.clone());
        let mut open: Vec<Task> = Vec::new();
        let mut refused = Vec::new();
        for e in self.events()? {
            match e.kind {
                EventKind::Approved | EventKind::Started => {
                    if !open.contains(&e.task) {
                        open.push(e.task);
                    }
                }
                kind => {
                    open.retain(|t| t != &e.task);
                    if kind == EventKind::Completed
                        && let Err(r) = state.install(&e.task)
                    {
                        refused.push((e.seq, r));
                    }
                }
            }
        }
        Ok(Recovery {
            state,
            interrupted: open,
            refused,
        })
    }

    /// Records the approved sequence under way and its step (`None`: none is
    /// under way any more); on disk when this returns.
    pub fn set_sequence(&mut self, sequence: Option<&SequenceRecord>) -> Result<(), JournalError> {
        let json = sequence.map(|s| serde_json::to_string(s).expect("a sequence serialises"));
        let path = self.path.clone();
        set_meta(&self.conn, "sequence", json.as_deref()).map_err(|source| JournalError::Sqlite { path, source })
    }

    /// The approved sequence that was under way, if one was.
    pub fn sequence(&self) -> Result<Option<SequenceRecord>, JournalError> {
        self.meta_json("sequence", "its sequence record")
    }

    /// Appends one event, with the worker who asked and the robot that does
    /// it, and replaces the open holds, in one transaction: a site
    /// authority's claim, start or end and who holds what after it are on
    /// disk together, or neither is.
    pub fn append_with_holds(
        &mut self,
        kind: EventKind,
        task: &Task,
        detail: &str,
        (worker, robot): (&str, &str),
        holds: &[HoldRecord],
    ) -> Result<i64, JournalError> {
        let path = self.path.clone();
        let sql = |source| JournalError::Sqlite { path: path.clone(), source };
        let json = serde_json::to_string(holds).expect("holds serialise");
        let tx = self.conn.transaction().map_err(sql)?;
        tx.execute(
            "INSERT INTO events (at_ms, kind, target, destination, detail, worker, robot) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![now_ms(), kind.as_str(), task.target.as_str(), task.destination.as_str(), detail, worker, robot],
        )
        .map_err(sql)?;
        let seq = tx.last_insert_rowid();
        set_meta(&tx, "holds", Some(&json)).map_err(sql)?;
        tx.commit().map_err(sql)?;
        Ok(seq)
    }

    /// The holds a site authority left open (none for an app's own journal).
    pub fn holds(&self) -> Result<Vec<HoldRecord>, JournalError> {
        Ok(self.meta_json("holds", "its holds")?.unwrap_or_default())
    }

    /// Replaces where the site's robots stand (a site authority's); on disk
    /// when this returns.
    pub fn set_standing(&mut self, standing: &[StandingRecord]) -> Result<(), JournalError> {
        let json = serde_json::to_string(standing).expect("standing serialises");
        let path = self.path.clone();
        set_meta(&self.conn, "standing", Some(&json)).map_err(|source| JournalError::Sqlite { path, source })
    }

    /// Where the site's robots stood, as a site authority last wrote it.
    pub fn standing(&self) -> Result<Vec<StandingRecord>, JournalError> {
        Ok(self.meta_json("standing", "its robots' standing")?.unwrap_or_default())
    }

    fn meta_json<T: serde::de::DeserializeOwned>(&self, key: &str, what: &str) -> Result<Option<T>, JournalError> {
        let value: Option<String> = self
            .conn
            .query_row("SELECT value FROM meta WHERE key = ?1", [key], |r| r.get(0))
            .optional()
            .map_err(|source| JournalError::Sqlite { path: self.path.clone(), source })?;
        value
            .map(|v| {
                serde_json::from_str(&v).map_err(|e| JournalError::Corrupt {
                    path: self.path.clone(),
                    detail: format!("{what} {v:?}: {e}"),
                })
            })
            .transpose()
    }
}

/// Sets (or, with `None`, deletes) one meta key.
fn set_meta(conn: &Connection, key: &str, value: Option<&str>) -> Result<(), rusqlite::Error> {
    match value {
        Some(v) => conn.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?1, ?2)", params![key, v]),
        None => conn.execute("DELETE FROM meta WHERE key = ?1", params![key]),
    }
    .map(drop)
}
