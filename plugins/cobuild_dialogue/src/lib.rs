//! # cobuild_dialogue — the conversation and its approval flow
//!
//! The robot teammate's side of the conversation: it restates each task with its
//! IDs, asks for confirmation, answers `OKAY!!!` on "yes", and only then lets the
//! worker approve. The states are [`ApprovalState`]; the messages that leave the
//! dialogue for the robot are [`TaskApproved`], and those that come back are
//! [`TaskCompleted`] and [`TaskFailed`]. Every proposal is checked by
//! `cobuild_task`'s guard.
//!
//! - [`composer`]: joins speech and selections into one message, as the paper does.
//! - [`offline`]: the embedded engine that reads instructions without a network.
//! - [`conversation`]: the messages and the approval state machine, with the guard.
//! - [`eval`]: scripted conversations, scored as in the paper's Table 5.
//!
//! Not here yet: the OpenAI-compatible LLM backend and the prompt template.

pub mod composer;
pub mod conversation;
pub mod eval;
pub mod offline;
pub mod replies;
pub mod words;

use bevy::prelude::*;
use cobuild_task::Task;

/// Where the conversation is in the approval flow.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum ApprovalState {
    #[default]
    Idle,
    /// The robot restated `task` and asked for confirmation.
    Proposed { task: Task },
    /// The worker confirmed; the robot said `OKAY!!!`; Approve is enabled.
    Confirmed { task: Task },
    Approved { task: Task },
    Executing { task: Task },
    Done { task: Task },
    Failed { task: Task, reason: String },
}

impl ApprovalState {
    /// Approve is possible only here.
    pub fn can_approve(&self) -> bool {
        matches!(self, ApprovalState::Confirmed { .. })
    }
}

/// The worker approved this task; the robot may execute it.
#[derive(Message, Clone, Debug, PartialEq, Eq)]
pub struct TaskApproved(pub Task);

/// The robot finished the task; the panel is installed.
#[derive(Message, Clone, Debug, PartialEq, Eq)]
pub struct TaskCompleted(pub Task);

/// The robot could not do the task.
#[derive(Message, Clone, Debug, PartialEq, Eq)]
pub struct TaskFailed {
    pub task: Task,
    pub reason: String,
}

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// The embedded engine: no network, no model files.
    #[default]
    Offline,
    /// An OpenAI-compatible Chat Completions server.
    OpenAi { base_url: String, model: String, api_key_env: String },
}

#[derive(Clone, Debug, Default, Resource)]
pub struct DialogueSettings {
    pub backend: Backend,
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum DialogueSet {
    /// Where worker messages are answered and approvals sent.
    Respond,
}

#[derive(Default)]
pub struct DialoguePlugin {
    pub settings: DialogueSettings,
}

impl Plugin for DialoguePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone())
            .add_message::<TaskApproved>()
            .add_message::<TaskCompleted>()
            .add_message::<TaskFailed>();
    }
}

pub mod prelude {
    pub use crate::composer::{Composer, Selection};
    pub use crate::conversation::{ChatMessage, Conversation, Speaker, Verdict};
    pub use crate::{
        ApprovalState, Backend, DialoguePlugin, DialogueSet, DialogueSettings, TaskApproved, TaskCompleted, TaskFailed,
    };
}
