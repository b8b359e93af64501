//! Sequences in the conversation: several tasks restated at once as a
//! numbered list, confirmed once (`OKAY!!!`) and approved once, then run
//! step by step — each step checked by the guard again as it starts. A step
//! that fails stops the rest with its reason; a step that is stopped pauses
//! the sequence until the worker says "resume" (the step again, after
//! Approve), "skip" (the next one) or "cancel" (none of the rest).

use cobuild_task::{Bulk, Rejection, RejectionKind, SequenceRecord, StepRejection, Task, TaskRequest, TaskState};

use crate::ApprovalState;
use crate::conversation::{Conversation, Verdict};
use crate::offline::Mentions;
use crate::replies::fill;

/// The sequence under discussion or under way.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Sequence {
    /// The steps, in the order they run.
    pub steps: Vec<Task>,
    /// The step under way, next, or stopped (0-based).
    pub at: usize,
    /// Approve was pressed for it: the steps after the first start by
    /// themselves.
    pub approved: bool,
    /// Its step was stopped: it waits for "resume", "skip" or "cancel".
    pub paused: bool,
}

impl Sequence {
    pub fn current(&self) -> Option<&Task> {
        self.steps.get(self.at)
    }
}

/// What the worker says to a paused sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Resume {
    Resume,
    Skip,
    Cancel,
}

impl Resume {
    /// Read in the offline engine's (English) words.
    pub(crate) fn read(english: &str) -> Option<Resume> {
        let words: Vec<&str> = english
            .split(|c: char| !c.is_alphanumeric())
            .filter(|w| !w.is_empty())
            .collect();
        let says = |w: &[&str]| words.iter().any(|x| w.contains(x));
        if says(&["cancel", "abort"]) || english.contains("stop the rest") {
            Some(Resume::Cancel)
        } else if says(&["skip"]) {
            Some(Resume::Skip)
        } else if says(&["resume", "continue"]) || english.contains("go on") || english.contains("carry on") {
            Some(Resume::Resume)
        } else {
            None
        }
    }
}

/// A sentence about step `at` of `count`: `{n}`, `{count}`, `{target}`,
/// `{destination}`.
fn step_words(template: &str, at: usize, count: usize, task: &Task) -> String {
    fill(
        template,
        &[
            ("n", &(at + 1).to_string()),
            ("count", &count.to_string()),
            ("target", task.target.as_str()),
            ("destination", task.destination.as_str()),
        ],
    )
}

impl Conversation {
    /// "A then B": each step's request as the worker named it.
    pub(crate) fn instruct_steps(&mut self, state: &TaskState, steps: Vec<Mentions>) -> (String, Verdict) {
        let requests: Vec<TaskRequest> = steps
            .iter()
            .map(|m| TaskRequest {
                targets: m.targets.clone(),
                destinations: m.destinations.clone(),
                robot: m.robot.clone(),
            })
            .collect();
        // A reference to nothing on the site refuses its step.
        if let Some((n, (_, words))) =
            steps.iter().enumerate().find_map(|(n, m)| m.unresolved.first().map(|u| (n, u.clone())))
        {
            let what = self.replies.unresolved(&words);
            let reason = fill(&self.replies.no_such, &[("what", &what)]);
            return self.refuse_step(n, reason, String::new(), RejectionKind::NotPresent);
        }
        self.propose_steps(state, requests)
    }

    /// "All the 4x8 panels", "the rest": what is left, in the order the robot
    /// works.
    pub(crate) fn instruct_bulk(&mut self, state: &TaskState, bulk: Bulk) -> (String, Verdict) {
        let requests: Vec<TaskRequest> = state.bulk(&bulk).iter().map(TaskRequest::from).collect();
        match requests.len() {
            0 => {
                self.sequence = None;
                self.approval = ApprovalState::Idle;
                (self.replies.sequence.nothing_left.clone(), Verdict::Clarify)
            }
            1 => match state.propose(&requests[0]) {
                Ok(p) => {
                    self.sequence = None;
                    self.propose(state, p)
                }
                Err(r) => self.refuse(r),
            },
            _ => self.propose_steps(state, requests),
        }
    }

    fn propose_steps(&mut self, state: &TaskState, requests: Vec<TaskRequest>) -> (String, Verdict) {
        self.approval = ApprovalState::Idle;
        self.sequence = None;
        match state.propose_sequence(&requests) {
            Ok(proposals) => {
                let steps: Vec<Task> = proposals.iter().map(Task::from).collect();
                // The robot named for the sequence does every step.
                self.context.robot = requests.first().and_then(|r| r.robot.clone());
                let list = proposals
                    .iter()
                    .enumerate()
                    .map(|(i, p)| self.step_line(state, i, &Task::from(p), p.robot.as_deref()))
                    .collect::<Vec<_>>()
                    .join("\n");
                let text = fill(
                    &self.replies.sequence.confirm,
                    &[("count", &steps.len().to_string()), ("list", &list)],
                );
                self.approval = ApprovalState::Proposed { task: steps[0].clone() };
                self.sequence = Some(Sequence { steps: steps.clone(), at: 0, approved: false, paused: false });
                (text, Verdict::ConfirmSequence { steps })
            }
            Err(e) => self.refuse_sequence(e),
        }
    }

    /// The guard's refusal of a step, with its reason and alternatives.
    fn refuse_sequence(&mut self, e: StepRejection) -> (String, Verdict) {
        let reason = self.replies.reasons.tell(&e.rejection.reason);
        let alternatives = self.suggest(&e.rejection);
        self.refuse_step(e.step, reason, alternatives, e.rejection.kind())
    }

    fn refuse_step(&mut self, step: usize, reason: String, alternatives: String, kind: RejectionKind) -> (String, Verdict) {
        self.approval = ApprovalState::Idle;
        self.sequence = None;
        let text = fill(
            &self.replies.sequence.reject,
            &[("n", &(step + 1).to_string()), ("reason", &reason), ("alternatives", &alternatives)],
        );
        let verdict =
            if kind == RejectionKind::PartialInformation { Verdict::Clarify } else { Verdict::RejectStep { step, kind } };
        (text, verdict)
    }

    /// "1. panel 502 on stud 604 (second leftmost area)", and on a site with
    /// several robots, the one that does it: " — robot2".
    fn step_line(&self, state: &TaskState, i: usize, t: &Task, robot: Option<&str>) -> String {
        let where_ = self.where_of(state, &t.destination);
        let by = match robot {
            Some(r) if state.robots().len() > 1 => format!(" — {r}"),
            _ => String::new(),
        };
        let line = fill(
            &self.replies.sequence.step,
            &[
                ("n", &(i + 1).to_string()),
                ("target", t.target.as_str()),
                ("destination", t.destination.as_str()),
                ("where", &where_),
            ],
        );
        line + &by
    }

    /// "yes" to a restated sequence: every step checked again.
    pub(crate) fn confirm_sequence(&mut self, state: &TaskState) -> Option<(String, Verdict)> {
        let seq = self.sequence.clone().filter(|s| !s.approved)?;
        let requests: Vec<TaskRequest> = seq.steps.iter().map(|t| self.request_for(t)).collect();
        Some(match state.propose_sequence(&requests) {
            Ok(_) => {
                self.approval = ApprovalState::Confirmed { task: seq.steps[0].clone() };
                (self.replies.okay.clone(), Verdict::Okay)
            }
            Err(e) => self.refuse_sequence(e),
        })
    }

    /// What the worker says while a sequence waits after a stop.
    pub(crate) fn answer_paused(&mut self, state: &TaskState, english: &str) -> Option<(String, Verdict)> {
        let seq = self.sequence.clone().filter(|s| s.paused)?;
        let count = seq.steps.len();
        Some(match Resume::read(english)? {
            Resume::Resume => self.offer_step(state, seq.at, &self.replies.sequence.resume.clone()),
            Resume::Skip => {
                let skipped = fill(&self.replies.sequence.skipped, &[("n", &(seq.at + 1).to_string())]);
                if seq.at + 1 >= count {
                    self.sequence = None;
                    self.approval = ApprovalState::Idle;
                    (format!("{skipped} {}", fill(&self.replies.sequence.all_done, &[("count", &count.to_string())])), Verdict::Clarify)
                } else {
                    let (next, verdict) = self.offer_step(state, seq.at + 1, &self.replies.sequence.resume.clone());
                    (format!("{skipped} {next}"), verdict)
                }
            }
            Resume::Cancel => {
                self.sequence = None;
                self.approval = ApprovalState::Idle;
                (fill(&self.replies.sequence.cancelled, &[("left", &(count - seq.at).to_string())]), Verdict::Clarify)
            }
        })
    }

    /// Step `at` of the paused sequence, ready for Approve (checked first).
    fn offer_step(&mut self, state: &TaskState, at: usize, template: &str) -> (String, Verdict) {
        let Some(seq) = self.sequence.as_mut() else { return (String::new(), Verdict::Clarify) };
        seq.at = at;
        seq.paused = false;
        let task = seq.steps[at].clone();
        let count = seq.steps.len();
        match state.propose(&self.request_for(&task)) {
            Ok(_) => {
                self.approval = ApprovalState::Confirmed { task: task.clone() };
                (step_words(template, at, count, &task), Verdict::Okay)
            }
            Err(r) => {
                self.approval = ApprovalState::Idle;
                let kind = r.kind();
                (self.blocked(at, &r), Verdict::Reject(kind))
            }
        }
    }

    /// Step `at` is no longer allowed: the sequence ends; what to say.
    fn blocked(&mut self, at: usize, r: &Rejection) -> String {
        self.sequence = None;
        self.context.robot = None;
        let reason = self.replies.reasons.tell(&r.reason);
        fill(&self.replies.sequence.blocked, &[("n", &(at + 1).to_string()), ("reason", &reason)])
    }

    /// An approved sequence's step is done and the next one may start:
    /// what [`Conversation::next_step`] waits for.
    pub fn awaits_next_step(&self) -> bool {
        self.sequence.as_ref().is_some_and(|s| s.approved && !s.paused)
            && matches!(self.approval, ApprovalState::Done { .. })
    }

    /// The approved sequence under way, as the journal keeps it.
    pub fn sequence_record(&self) -> Option<SequenceRecord> {
        self.sequence
            .as_ref()
            .filter(|s| s.approved)
            .map(|s| SequenceRecord { steps: s.steps.clone(), at: s.at })
    }

    /// Goes on from a journal's sequence after a restart: the steps from its
    /// step on that are not done yet wait, as after a Stop, for "resume",
    /// "skip" or "cancel". Nothing runs by itself. `state`: the site as the
    /// journal left it.
    pub fn with_pending_sequence(mut self, state: &TaskState, record: SequenceRecord) -> Self {
        let done = |t: &Task| state.installed_at(t.target.as_str()) == Some(&t.destination);
        let Some(at) = (record.at..record.steps.len()).find(|&i| !done(&record.steps[i])) else { return self };
        let task = record.steps[at].clone();
        let count = record.steps.len();
        self.sequence = Some(Sequence { steps: record.steps, at, approved: true, paused: true });
        let text = step_words(&self.replies.sequence.restarted, at, count, &task);
        self.note(text);
        self
    }

    /// The sequence this conversation is discussing or running.
    pub fn sequence(&self) -> Option<&Sequence> {
        self.sequence.as_ref()
    }

    /// The robot finished a step: the next one, approved with the sequence,
    /// starts once the guard accepts it on the site as it is now. `None`: no
    /// step to start (no sequence, the last step, or one the site no longer
    /// allows, which ends it saying why).
    pub fn next_step(&mut self, state: &TaskState) -> Option<Task> {
        if !self.awaits_next_step() {
            return None;
        }
        let seq = self.sequence.as_mut()?;
        seq.at += 1;
        let count = seq.steps.len();
        if seq.at >= count {
            self.sequence = None;
            self.context.robot = None;
            let text = fill(&self.replies.sequence.all_done, &[("count", &count.to_string())]);
            self.note(text);
            return None;
        }
        let at = seq.at;
        let task = seq.steps[at].clone();
        match state.propose(&self.request_for(&task)) {
            Ok(_) => {
                self.approval = ApprovalState::Approved { task: task.clone() };
                let text = step_words(&self.replies.sequence.next, at, count, &task);
                self.note(text);
                Some(task)
            }
            Err(r) => {
                let text = self.blocked(at, &r);
                self.note(text);
                None
            }
        }
    }

    /// Approve pressed for a confirmed sequence (or a resumed step).
    pub(crate) fn approve_step(&mut self, task: &Task) -> Option<String> {
        let seq = self.sequence.as_mut()?;
        if seq.current() != Some(task) {
            return None;
        }
        seq.approved = true;
        seq.paused = false;
        Some(step_words(&self.replies.sequence.approved, seq.at, seq.steps.len(), task))
    }

    /// A step ended without its panel up: stopped (`interrupted`), the
    /// sequence waits; failed, the rest is not started.
    pub fn step_ended(&mut self, task: &Task, reason: &str, interrupted: bool) {
        let Some(seq) = self.sequence.as_mut().filter(|s| s.approved && s.current() == Some(task)) else { return };
        let n = (seq.at + 1).to_string();
        let count = seq.steps.len().to_string();
        let vals = [("n", n.as_str()), ("count", count.as_str()), ("reason", reason)];
        if interrupted {
            seq.paused = true;
            let text = fill(&self.replies.sequence.paused, &vals);
            self.note(text);
        } else {
            self.sequence = None;
            let text = fill(&self.replies.sequence.failed, &vals);
            self.note(text);
        }
    }
}
