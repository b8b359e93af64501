//! [`SessionJournal`]: the session's durable record (`cobuild_task::Journal`)
//! — every approval, start and end of a task, every line of the
//! conversation, and every change of a robot's people monitor
//! ([`SafetyLine`]), as the messages that say them come. Written only here; the
//! dialogue hands its lines over as [`TranscriptLine`]s.

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

use bevy::prelude::*;
use cobuild_task::{Event, Journal, JournalError, JournalMessage, SafetyRecord};

/// One line of the conversation for the journal.
#[derive(Message, Clone, Debug, PartialEq, Eq)]
pub struct TranscriptLine {
    /// When it was said, milliseconds since the Unix epoch.
    pub at_ms: i64,
    /// `worker` or `robot`.
    pub speaker: String,
    pub text: String,
    /// What else belongs to the line (selections, verdict), as JSON.
    pub meta: String,
}

/// The approved sequence under way changed: its step, or `None` once it is
/// over (done, failed, cancelled). Recorded so that a restart can offer to
/// resume it.
#[derive(Message, Clone, Debug, PartialEq, Eq)]
pub struct SequenceChanged(pub Option<cobuild_task::SequenceRecord>);

/// A change of a robot's people monitor (speed and separation monitoring),
/// for the journal: the state entered and its figures, in words.
#[derive(Message, Clone, Debug, PartialEq, Eq)]
pub struct SafetyLine {
    /// When it changed, milliseconds since the Unix epoch.
    pub at_ms: i64,
    pub robot: Entity,
    /// The state entered, as the status line says it.
    pub state: String,
    /// The person and their source, d, S_p and its terms, the speed, who resumed.
    pub detail: String,
}

/// The session's journal. Readers get its rows; writing is the session's.
#[derive(Resource)]
pub struct SessionJournal(Mutex<Journal>);

impl SessionJournal {
    pub fn new(journal: Journal) -> Self {
        SessionJournal(Mutex::new(journal))
    }

    pub(crate) fn lock(&self) -> MutexGuard<'_, Journal> {
        // A panic elsewhere while it was held leaves the journal itself whole:
        // every append is one SQLite transaction.
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The journal's file.
    pub fn path(&self) -> PathBuf {
        self.lock().path().to_path_buf()
    }

    /// The task events so far, oldest first.
    pub fn events(&self) -> Result<Vec<Event>, JournalError> {
        self.lock().events()
    }

    /// The conversation so far, oldest first.
    pub fn messages(&self) -> Result<Vec<JournalMessage>, JournalError> {
        self.lock().messages()
    }

    /// The people monitors' changes so far, oldest first.
    pub fn safety(&self) -> Result<Vec<SafetyRecord>, JournalError> {
        self.lock().safety()
    }

    /// Each robot's last change of its people monitor.
    pub fn last_safety(&self) -> Result<Vec<SafetyRecord>, JournalError> {
        self.lock().last_safety()
    }
}
