//! Sequences of tasks: "install all the 4x8 panels", "502 on 604, then 503
//! on 608". The guard checks every step on the site as the steps before it
//! will have left it (a panel an earlier step installs is taken; a
//! destination an earlier step fills is full), so a sequence that would go
//! wrong at step 3 is refused before the robot moves, naming the step.

use crate::refs::SizeRef;
use crate::state::{Proposal, Rejection, Task, TaskRequest, TaskState};

/// Why a sequence is refused: the step (0-based) that is wrong, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRejection {
    pub step: usize,
    pub rejection: Rejection,
}

/// Which targets "all the …" / "the rest" means.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Bulk {
    /// Of this size only ("all the 4x8 panels"); `None`: every free one.
    pub size: Option<SizeRef>,
}

impl TaskState {
    /// The guard over a sequence: each step proposed on the state the steps
    /// before it leave. All steps accepted, or the first that is not.
    pub fn propose_sequence(&self, steps: &[TaskRequest]) -> Result<Vec<Proposal>, StepRejection> {
        let mut after = self.clone();
        let mut out = Vec::with_capacity(steps.len());
        for (step, request) in steps.iter().enumerate() {
            let p = after.propose(request).map_err(|rejection| StepRejection { step, rejection })?;
            after
                .install(&Task::from(&p))
                .map_err(|rejection| StepRejection { step, rejection })?;
            out.push(p);
        }
        Ok(out)
    }

    /// The tasks that do "all the …": every free target (of the size, if one
    /// is given) that a free destination takes, each to the leftmost free
    /// destination that takes it, in the order the robot can work in: left to
    /// right along the destinations (so it never reaches past what it has
    /// just put up), the targets in site order. Empty where nothing is left.
    pub fn bulk(&self, bulk: &Bulk) -> Vec<Task> {
        let site = self.site();
        let class = match &bulk.size {
            None => None,
            Some(s) => match site.resolve_size(s).first() {
                Some(t) => Some(t.size.clone()),
                None => return Vec::new(),
            },
        };
        let mut state = self.clone();
        let mut tasks = Vec::new();
        for d in site.areas() {
            if state.occupant(d.id.as_str()).is_some() {
                continue;
            }
            let fits = d
                .accepts
                .iter()
                .filter(|s| class.as_ref().is_none_or(|c| c == *s))
                .find_map(|s| state.free_targets_of(s).next().cloned());
            if let Some(t) = fits {
                let task = Task { target: t, destination: d.id.clone() };
                if state.propose(&TaskRequest::from(&task)).is_ok()
                    && state.install(&task).is_ok()
                {
                    tasks.push(task);
                }
            }
        }
        tasks
    }
}
