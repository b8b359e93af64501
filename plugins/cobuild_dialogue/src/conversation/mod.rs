//! The conversation: the messages, the task under discussion, and the approval
//! state machine `Idle → Proposed → Confirmed (OKAY!!!) → Approved → Executing →
//! Done / Failed`. Plain Rust; the Bevy plugin wraps it in a resource.
//!
//! Every request, whoever read it from the worker's words, goes through the
//! `cobuild_task` guard before the robot may restate it, again when the worker
//! confirms, and again on Approve: the site may have changed in between.
//!
//! By part: `instruct` (an instruction read into a task), `refuse` (the
//! guard's refusals and what fits instead), `llm_turn` (a turn answered by a
//! language model). Here: the messages, the state of the task under
//! discussion, and approval.

mod answer;
mod instruct;
mod llm_turn;
mod refuse;

pub use llm_turn::MAX_TOOL_ROUNDS;

use std::time::{SystemTime, UNIX_EPOCH};

use cobuild_task::{
    Alternatives, ElementId, Proposal, Reason, Rejection, RejectionKind, Role, Task, TaskRequest,
    TaskState,
};

use crate::facts::SiteFacts;

use crate::ApprovalState;
use crate::composer::{Composer, Selection};
use crate::llm::{ApiMessage, LlmClient, LlmReply, TurnOptions};
use crate::offline::{Interpretation, Mentions, interpret};
use crate::language::{Language, Lexicon};
use crate::replies::{Replies, fill};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Speaker {
    Worker,
    Robot,
}

impl Speaker {
    /// `worker` or `robot`: as the journal and the transcripts write it.
    pub fn as_str(self) -> &'static str {
        match self {
            Speaker::Worker => "worker",
            Speaker::Robot => "robot",
        }
    }
}

/// What kind of answer a robot turn is (what `cobuild eval` checks).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Restated the task, naming both IDs, and asked for confirmation.
    Confirm {
        target: ElementId,
        destination: ElementId,
    },
    /// Said `OKAY!!!`: Approve is now possible.
    Okay,
    /// Refused, saying why.
    Reject(RejectionKind),
    /// Asked for what is missing or unclear.
    Clarify,
    /// Restated a sequence of tasks, numbered, and asked for confirmation.
    ConfirmSequence { steps: Vec<Task> },
    /// Refused a sequence for its step `step` (0-based), saying why.
    RejectStep { step: usize, kind: RejectionKind },
    /// Answered a question from the site's data; the scene shows `shown`.
    /// Approval and the task under discussion are as they were.
    Answer { shown: Vec<ElementId> },
}

#[derive(Clone, Debug, PartialEq)]
pub struct ChatMessage {
    pub speaker: Speaker,
    pub text: String,
    /// Milliseconds since the Unix epoch.
    pub at_ms: u64,
    /// What was pointed at (worker turns).
    pub selections: Vec<Selection>,
    /// What the turn was (robot turns).
    pub verdict: Option<Verdict>,
}

/// Why Approve did nothing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ApproveError {
    #[error("nothing to approve: the robot has not said OKAY!!! to a task")]
    NotConfirmed,
    #[error("the task can no longer be done: {0}")]
    Rejected(Rejection),
}

fn now_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as u64)
        .unwrap_or(0)
}

/// The task under discussion, for follow-ups ("no, stud 604", "put it on 606").
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Context {
    target: Option<ElementId>,
    destination: Option<ElementId>,
    /// The robot the worker named for it.
    pub(crate) robot: Option<String>,
}

/// The conversation holds no task state: each turn is checked on the
/// session's (`&TaskState`, the one copy, which only its owner writes), and
/// the robot's reports change only what the conversation says and expects.
pub struct Conversation {
    /// The site's trade: the words the conversation speaks in.
    trade: cobuild_task::Trade,
    pub(crate) approval: ApprovalState,
    messages: Vec<ChatMessage>,
    pub(crate) context: Context,
    composer: Composer,
    pub(crate) replies: Replies,
    /// The sequence under discussion or under way.
    pub(crate) sequence: Option<crate::sequence::Sequence>,
    language: Language,
    /// The worker's words as the offline engine's.
    lexicon: Lexicon,
    /// The words that stop the robots, in its language.
    stop_words: crate::stop::StopWords,
    /// How many messages are saved in the journal already.
    pub(crate) saved_messages: usize,
    /// The last task the robot did or tried ("again", "undo").
    pub(crate) last_task: Option<Task>,
    /// Whether the language model's last answer was read (a proposal, or an
    /// answer from what it asked the site); `None`: the last turn was no
    /// model's.
    pub(crate) llm_read: Option<bool>,
}

impl Conversation {
    /// A conversation about `site` (its trade's words), in English.
    pub fn new(site: &cobuild_task::Site) -> Self {
        let trade = site.trade().clone();
        let replies = Language::English.replies_on(&trade);
        let composer = Language::English.composer_on(&trade);
        Conversation {
            trade,
            approval: ApprovalState::Idle,
            messages: Vec::new(),
            context: Context::default(),
            composer,
            replies,
            language: Language::English,
            lexicon: Lexicon::default(),
            stop_words: crate::stop::StopWords::of(Language::English),
            saved_messages: 0,
            sequence: None,
            last_task: None,
            llm_read: None,
        }
    }

    /// Speaks with the worker in `language`: its sentences, how pointing
    /// joins a message, and how the offline engine reads the worker's words.
    pub fn with_language(mut self, language: Language) -> Self {
        self.language = language;
        self.composer = language.composer_on(&self.trade);
        self.replies = language.replies_on(&self.trade);
        self.lexicon = language.lexicon_for(&self.trade);
        self.stop_words = crate::stop::StopWords::of(language);
        self
    }

    /// The words that stop the robots, in its language.
    pub fn stop_words(&self) -> &crate::stop::StopWords {
        &self.stop_words
    }

    /// How a task's end is told, in its language.
    pub fn ends(&self) -> &cobuild_session::EndWords {
        &self.replies.ends
    }

    /// The trade it speaks of.
    pub fn trade(&self) -> &cobuild_task::Trade {
        &self.trade
    }

    /// What the robots say on their status lines and the journal's notes,
    /// in its language and the language's nouns for the trade's elements.
    pub fn robot_words(&self) -> cobuild_session::RobotWords {
        cobuild_session::RobotWords {
            ends: self.replies.ends.clone(),
            nouns: Some((self.replies.reasons.target_noun.clone(), self.replies.reasons.destination_noun.clone())),
            ..self.replies.robot.clone()
        }
    }

    /// The language it speaks.
    pub fn language(&self) -> Language {
        self.language
    }

    /// The offline engine's reading of a worker's turn, in the worker's language.
    fn read(&self, state: &TaskState, said: &str, selections: &[Selection]) -> Interpretation {
        let (robot, text) = self.heard(state, said);
        if robot.is_none() {
            return interpret(&text, selections, state.site(), state);
        }
        let rest = text;
        // "robot two" alone: the task under discussion, for that robot.
        match interpret(&rest, selections, state.site(), state) {
            Interpretation::Empty | Interpretation::Unknown => Interpretation::Instruct(Mentions { robot, ..Default::default() }),
            Interpretation::Instruct(m) => Interpretation::Instruct(Mentions { robot, ..m }),
            Interpretation::Deny { correction } => {
                Interpretation::Deny { correction: Mentions { robot, ..correction } }
            }
            Interpretation::Sequence(steps) => {
                Interpretation::Sequence(steps.into_iter().map(|m| Mentions { robot: robot.clone(), ..m }).collect())
            }
            other => other,
        }
    }

    /// Whether the language model's answer in the last turn could be read
    /// (a proposal, or an answer from the site's tools); `None` where the
    /// last turn was not the model's (the offline engine's, a stop…).
    pub fn model_answer_read(&self) -> Option<bool> {
        self.llm_read
    }

    /// The robot the worker named for the task under discussion, if any (the
    /// guard gives the task to it, else to the nearest that reaches it).
    pub fn named_robot(&self) -> Option<&str> {
        self.context.robot.as_deref()
    }

    /// The robot the guard gives `task` to, as the worker asked for it.
    pub fn robot_of(&self, state: &TaskState, task: &Task) -> Option<String> {
        state.robot_for(task, self.context.robot.clone())
    }

    /// The message that sends an approved `task` to the robot it is for.
    pub fn approval_of(&self, state: &TaskState, task: Task) -> cobuild_session::TaskApproved {
        let robot = self.robot_of(state, &task).map(cobuild_session::RobotName);
        cobuild_session::TaskApproved { task, robot }
    }

    /// The request for `task` as the worker made it (with the robot named).
    pub(crate) fn request_for(&self, task: &Task) -> TaskRequest {
        TaskRequest::from(task).by(self.context.robot.clone())
    }

    pub fn with_templates(mut self, composer: Composer, replies: Replies) -> Self {
        self.composer = composer;
        self.replies = replies;
        self
    }

    pub fn approval(&self) -> &ApprovalState {
        &self.approval
    }

    pub fn messages(&self) -> &[ChatMessage] {
        &self.messages
    }

    pub fn composer(&self) -> &Composer {
        &self.composer
    }

    /// A worker turn, answered by the offline engine (and the guard, on
    /// `state`: the site as it is now).
    pub fn say(&mut self, state: &TaskState, said: &str, selections: &[Selection]) -> &ChatMessage {
        self.say_knowing(state, &SiteFacts::default(), said, selections)
    }

    /// A worker turn, answered by the offline engine, with the session's
    /// facts for its questions ([`crate::question`]): a question is answered
    /// while the robot works too; a correction and an instruction wait.
    pub fn say_knowing(&mut self, state: &TaskState, facts: &SiteFacts, said: &str, selections: &[Selection]) -> &ChatMessage {
        self.push_worker(said, selections);
        let (question, correction) = self.read_question(state, said, selections);
        let (text, verdict) = match self.stopped(said) {
            Some(answer) => answer,
            None => match question {
                Some(q) => self.answer(state, facts, q),
                None => match self.busy().or_else(|| self.paused_answer(state, said)) {
                    Some(answer) => answer,
                    None => match correction {
                        Some(c) => self.correct(state, c),
                        None => {
                            let interpretation = self.read(state, said, selections);
                            self.respond(state, interpretation)
                        }
                    },
                },
            },
        };
        self.push_robot(text, verdict)
    }

    /// The worker's words in the engine's own, and the robot they name first
    /// ("robot two, …"), taken off them.
    fn heard(&self, state: &TaskState, said: &str) -> (Option<String>, String) {
        let text = self.lexicon.translate(said);
        match crate::robots::named_robot(&text, state.robots()) {
            Some((robot, rest)) => (Some(robot), rest),
            None => (None, text),
        }
    }

    /// A question or a correction in the worker's words, if they are one.
    fn read_question(
        &self,
        state: &TaskState,
        said: &str,
        selections: &[Selection],
    ) -> (Option<crate::question::Question>, Option<crate::question::Correction>) {
        let (robot, rest) = self.heard(state, said);
        let toks = crate::words::tokens(&rest);
        let mut m = crate::offline::mentions(&toks, selections, state.site(), state);
        m.robot = m.robot.or(robot);
        match crate::question::question(&toks, &m) {
            Some(q) => (Some(q), None),
            None => (None, crate::question::correction(&toks, &m)),
        }
    }

    fn push_worker(&mut self, said: &str, selections: &[Selection]) {
        let composed = self.composer.compose(said, selections);
        self.messages.push(ChatMessage {
            speaker: Speaker::Worker,
            text: composed,
            at_ms: now_ms(),
            selections: selections.to_vec(),
            verdict: None,
        });
    }

    fn push_robot(&mut self, text: String, verdict: Verdict) -> &ChatMessage {
        self.messages.push(ChatMessage {
            speaker: Speaker::Robot,
            text,
            at_ms: now_ms(),
            selections: vec![],
            verdict: Some(verdict),
        });
        self.messages.last().expect("just pushed")
    }

    /// "resume", "skip", "cancel" to a stopped sequence, in the worker's words.
    fn paused_answer(&mut self, state: &TaskState, said: &str) -> Option<(String, Verdict)> {
        let english = self.lexicon.translate(said).to_lowercase();
        self.answer_paused(state, &english)
    }

    /// A stop ([`crate::stop`]): the robots halt (the dialogue sent the stop
    /// as the message came); a confirmed task needs a new "yes" before
    /// Approve, so a press meant for before the stop does not start it again.
    fn stopped(&mut self, said: &str) -> Option<(String, Verdict)> {
        if !self.stop_words.heard_in(said) {
            return None;
        }
        if let ApprovalState::Confirmed { task } = &self.approval {
            self.approval = ApprovalState::Proposed { task: task.clone() };
        }
        Some((self.replies.stopping.clone(), Verdict::Clarify))
    }

    /// One task at a time: while the robot works, the next one waits.
    fn busy(&self) -> Option<(String, Verdict)> {
        match &self.approval {
            ApprovalState::Approved { task } | ApprovalState::Executing { task } => Some((
                fill(
                    &self.replies.busy,
                    &[
                        ("target", task.target.as_str()),
                        ("destination", task.destination.as_str()),
                    ],
                ),
                Verdict::Clarify,
            )),
            _ => None,
        }
    }

    /// Approve: only after `OKAY!!!`, and only if the guard still accepts the
    /// task on `state`, the site as it is now.
    pub fn approve(&mut self, state: &TaskState) -> Result<Task, ApproveError> {
        let ApprovalState::Confirmed { task } = self.approval.clone() else {
            return Err(ApproveError::NotConfirmed);
        };
        if let Err(r) = state.propose(&self.request_for(&task)) {
            self.approval = ApprovalState::Idle;
            return Err(ApproveError::Rejected(r));
        }
        self.approval = ApprovalState::Approved { task: task.clone() };
        let text = self.approve_step(&task).unwrap_or_else(|| {
            fill(
                &self.replies.approved,
                &[
                    ("target", task.target.as_str()),
                    ("destination", task.destination.as_str()),
                ],
            )
        });
        self.note(text);
        Ok(task)
    }

    /// The robot started moving.
    pub fn started(&mut self) {
        if let ApprovalState::Approved { task } = self.approval.clone() {
            self.approval = ApprovalState::Executing { task };
        }
    }

    /// The robot finished: the panel is installed (in the session's state,
    /// by the session: the conversation only says so and is ready for the
    /// next task, which is checked on the state as it is then).
    pub fn completed(&mut self, task: &Task) {
        self.approval = ApprovalState::Done { task: task.clone() };
        self.last_task = Some(task.clone());
        // The robot named for an approved sequence does its next steps too.
        let robot = self.context.robot.take().filter(|_| self.sequence.as_ref().is_some_and(|s| s.approved));
        self.context = Context { robot, ..Context::default() };
        let text = fill(
            &self.replies.done,
            &[("target", task.target.as_str()), ("destination", task.destination.as_str())],
        );
        self.note(text);
    }

    /// The robot could not finish; nothing is installed.
    pub fn failed(&mut self, task: &Task, reason: &str) {
        self.last_task = Some(task.clone());
        self.approval = ApprovalState::Failed {
            task: task.clone(),
            reason: reason.to_owned(),
        };
        let text = fill(
            &self.replies.failed,
            &[("target", task.target.as_str()), ("destination", task.destination.as_str()), ("reason", reason)],
        );
        self.note(text);
    }

    /// A robot line that is no answer to a worker turn (approval, progress).
    pub(crate) fn note(&mut self, text: String) {
        self.messages.push(ChatMessage {
            speaker: Speaker::Robot,
            text,
            at_ms: now_ms(),
            selections: vec![],
            verdict: None,
        });
    }
}
