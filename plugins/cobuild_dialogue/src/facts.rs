//! What the session knows beyond the site model and its task state, for the
//! answers to a crew's questions ([`crate::question`]): what the BIM model says
//! of each element, what each robot is doing and for how long, what the
//! journal holds, what the other workers' robots are doing. The app fills
//! [`SiteFacts`] (`cobuild_plugins`' facts system is its one writer); the
//! dialogue only reads it. Without it (a conversation on its own, `cobuild
//! eval`), the answers come from the task state alone, and say what they
//! cannot know.

use bevy::prelude::*;
use cobuild_task::Task;

/// The session's facts, as of this frame.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct SiteFacts {
    /// What the model says of each element, by its ID.
    pub elements: std::collections::BTreeMap<String, ElementFacts>,
    /// This app's robots and what each is doing; empty: not known.
    pub robots: Vec<RobotActivity>,
    /// The journal's task events, oldest first (the other workers' too,
    /// under a site authority).
    pub history: Vec<HistoryEntry>,
    /// Whether `history` is the journal's (read, and readable); `false`:
    /// there is none to read, and answers say what is installed, no times.
    pub journal_read: bool,
    /// The other workers' robots and what they do (the site authority's
    /// words), where a site authority is joined and heard; `None`: none is.
    pub others: Option<Vec<String>>,
    /// A site authority is joined but not heard from.
    pub authority_unreachable: bool,
    /// Milliseconds since the Unix epoch, now (the history's times are told
    /// from it).
    pub now_ms: i64,
}

/// What a BIM model says of an element.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ElementFacts {
    /// The IFC class ("IfcPlate"), with its predefined type where it has one.
    pub class: String,
    pub name: Option<String>,
    /// Property-set values, "Pset.Property" → the value as the model writes it.
    pub properties: Vec<(String, String)>,
}

/// One robot and what it is doing.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotActivity {
    pub robot: String,
    pub doing: Doing,
}

/// What a robot is doing.
#[derive(Clone, Debug, PartialEq)]
pub enum Doing {
    Idle,
    /// Planning the task's motion.
    Planning(Task),
    /// Planned, waiting for its turn or to be started; the plan's duration.
    Waiting { task: Task, planned_s: Option<f64> },
    /// Moving: the motion's phase ("carry"), seconds done of how many.
    Moving { task: Task, phase: Option<String>, elapsed_s: f64, total_s: f64 },
}

/// How a journaled task ended (or began).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HistoryKind {
    Approved,
    Started,
    Completed,
    Failed,
    Interrupted,
}

/// One of the journal's task events.
#[derive(Clone, Debug, PartialEq)]
pub struct HistoryEntry {
    pub at_ms: i64,
    pub kind: HistoryKind,
    pub task: Task,
    /// The worker who asked for it, where known (a site authority's).
    pub worker: Option<String>,
    /// The robot that did it, where known.
    pub robot: Option<String>,
    /// The journal's words for it ("installed by robot2").
    pub detail: String,
}
