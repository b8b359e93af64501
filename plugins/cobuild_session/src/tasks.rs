//! [`SiteTasks`]: the site's task state — what is installed where — as the one
//! resource of a session. Everyone reads it; only this crate writes it, from
//! the [`TaskEnded`](crate::TaskEnded) messages the robots send.

use bevy::prelude::*;
use cobuild_task::{Rejection, Site, Task, TaskState};

/// The site and its task state now. The dialogue takes a snapshot of it for
/// each turn, the planner plans on it, the status line counts from it; a
/// completed task is installed here, once, by the session.
#[derive(Resource, Clone, Debug)]
pub struct SiteTasks {
    state: TaskState,
}

impl SiteTasks {
    /// The session's state at start: an empty site, or what the journal recovered.
    pub fn new(state: TaskState) -> Self {
        SiteTasks { state }
    }

    pub fn site(&self) -> &Site {
        self.state.site()
    }

    pub fn state(&self) -> &TaskState {
        &self.state
    }

    /// A completed task's panel goes on its destination (the session's
    /// systems only: the robots say so with `TaskEnded`).
    pub(crate) fn install(&mut self, task: &Task) -> Result<(), Rejection> {
        self.state.install(task).map(drop)
    }
}
