//! The conversation: the messages, the task under discussion, and the approval
//! state machine `Idle → Proposed → Confirmed (OKAY!!!) → Approved → Executing →
//! Done / Failed`. Plain Rust; the Bevy plugin wraps it in a resource.
//!
//! Every request, whoever read it from the worker's words, goes through the
//! `cobuild_task` guard before the robot may restate it, again when the worker
//! confirms, and again on Approve: the site may have changed in between.

use std::time::{SystemTime, UNIX_EPOCH};

use cobuild_task::{
    Alternatives, ElementId, Proposal, Reason, Rejection, RejectionKind, Role, Task, TaskRequest,
    TaskState,
};

use crate::ApprovalState;
use crate::composer::{Composer, Selection};
use crate::llm::{ApiMessage, LlmClient, LlmReply};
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

/// The longest model text shown without a proposal behind it.
const MAX_UNSTRUCTURED_CHARS: usize = 400;

/// Whether a model's words repeat its instructions: a line of the system
/// prompt (of some length) inside them.
fn echoes_prompt(text: &str, system: &str) -> bool {
    system
        .lines()
        .map(str::trim)
        .filter(|l| l.chars().count() >= 24)
        .any(|l| text.contains(l))
}

/// Short, one paragraph, no headings or lists, nothing of the prompt: words a
/// person would say in a chat.
fn readable_note(text: &str, system: &str) -> bool {
    let t = text.trim();
    !t.is_empty()
        && t.chars().count() <= MAX_UNSTRUCTURED_CHARS
        && !t.contains("\n\n")
        && !t.lines().any(|l| {
            let l = l.trim_start();
            l.starts_with('#') || l.starts_with("- ") || l.starts_with("* ") || l.starts_with("```")
        })
        && !echoes_prompt(t, system)
}

/// A readable note that asks the worker something.
fn plain_question(text: &str, system: &str) -> bool {
    readable_note(text, system) && text.trim_end().ends_with('?')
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
        let text = self.lexicon.translate(said);
        let Some((robot, rest)) = crate::robots::named_robot(&text, state.robots()) else {
            return interpret(&text, selections, state.site(), state);
        };
        // "robot two" alone: the task under discussion, for that robot.
        let robot = Some(robot);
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
        self.push_worker(said, selections);
        let (text, verdict) = match self.stopped(said).or_else(|| self.busy()).or_else(|| self.paused_answer(state, said)) {
            Some(answer) => answer,
            None => {
                let interpretation = self.read(state, said, selections);
                self.respond(state, interpretation)
            }
        };
        self.push_robot(text, verdict)
    }

    /// A worker turn, answered by a language model. The model's proposal goes
    /// through the guard like any other: a rejected one is answered with the
    /// guard's reason, and approval stays off. A failure (server down, key
    /// refused, answer cut off) is told in plain words and changes nothing else.
    pub fn say_with_llm(
        &mut self,
        state: &TaskState,
        said: &str,
        selections: &[Selection],
        client: &LlmClient,
        prompt_template: &str,
        on_delta: &mut dyn FnMut(&str),
    ) -> &ChatMessage {
        self.push_worker(said, selections);
        // A stop is answered here, never by the model.
        if let Some((text, verdict)) = self.stopped(said).or_else(|| self.busy()).or_else(|| self.paused_answer(state, said)) {
            return self.push_robot(text, verdict);
        }
        if said.trim().is_empty() && selections.is_empty() {
            return self.push_robot(self.replies.empty.clone(), Verdict::Clarify);
        }
        let system = match crate::prompt::render_in(prompt_template, state, self.language) {
            Ok(p) => p,
            Err(e) => {
                return self.push_robot(
                    format!("My prompt template is broken: {e}. Nothing was changed."),
                    Verdict::Clarify,
                );
            }
        };
        let mut api = vec![ApiMessage {
            role: "system",
            content: system.clone(),
        }];
        for m in &self.messages {
            let role = match m.speaker {
                Speaker::Worker => "user",
                Speaker::Robot => "assistant",
            };
            api.push(ApiMessage {
                role,
                content: m.text.clone(),
            });
        }
        match client.complete(&api, on_delta) {
            Ok(reply) => {
                let (text, verdict) = self.apply_llm(state, reply, said, selections, &system);
                self.push_robot(text, verdict)
            }
            Err(e) => self.push_robot(
                format!("I couldn't get an answer from the language model: {e}. Nothing was changed — please say it again."),
                Verdict::Clarify,
            ),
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

    /// The model's answer, with the guard's last word.
    fn apply_llm(
        &mut self,
        state: &TaskState,
        reply: LlmReply,
        said: &str,
        selections: &[Selection],
        system: &str,
    ) -> (String, Verdict) {
        let text = reply.text.trim().to_owned();
        let Some(call) = reply.call else {
            // No structured answer: a bare OKAY!!! is a confirmation attempt (the
            // state machine decides); a short question to the worker is shown;
            // anything else (a ramble, the prompt echoed back) is said to be
            // unreadable, never passed on.
            if text == self.replies.okay {
                return self.confirm_unless_instructed(state, said, selections);
            }
            self.void_proposal();
            return (
                if plain_question(&text, system) {
                    text
                } else {
                    self.replies.unreadable.clone()
                },
                Verdict::Clarify,
            );
        };
        // What was pointed at stands whatever the model read: a disagreement is a
        // conflict for the guard to catch.
        let mut m = Mentions {
            robot: crate::robots::named_robot(&self.lexicon.translate(said), state.robots()).map(|(r, _)| r),
            ..Default::default()
        };
        m.targets.extend(call.target.clone().map(ElementId));
        m.destinations
            .extend(call.destination.clone().map(ElementId));
        for s in selections {
            let list = match s.role {
                Role::Target => &mut m.targets,
                Role::Destination => &mut m.destinations,
                Role::Robot => {
                    m.robot = m.robot.take().or_else(|| Some(s.element_id.0.clone()));
                    continue;
                }
            };
            if !list.contains(&s.element_id) {
                list.push(s.element_id.clone());
            }
        }
        if call.intent == "instruct" && call.steps.len() >= 2 {
            let steps: Vec<Mentions> = call
                .steps
                .iter()
                .map(|st| {
                    let mut m = Mentions::default();
                    m.targets.extend(st.target.clone().map(ElementId));
                    m.destinations.extend(st.destination.clone().map(ElementId));
                    m
                })
                .collect();
            let (ours, verdict) = self.instruct_steps(state, steps);
            // The model's words where they restate every step the guard accepted.
            if let Verdict::ConfirmSequence { steps } = &verdict
                && steps.iter().all(|t| text.contains(t.target.as_str()) && text.contains(t.destination.as_str()))
                && !text.contains(&self.replies.okay)
            {
                return (text, verdict);
            }
            return (ours, verdict);
        }
        match call.intent.as_str() {
            "confirm" => self.confirm_unless_instructed(state, said, selections),
            "deny" => self.respond(state, Interpretation::Deny { correction: m }),
            "instruct" if !m.is_empty() => {
                let (ours, verdict) = self.instruct(state, m, false);
                // The model's words where they restate the task the guard accepted.
                if let Verdict::Confirm {
                    target,
                    destination,
                } = &verdict
                    && text.contains(target.as_str())
                    && text.contains(destination.as_str())
                    && !text.contains(&self.replies.okay)
                {
                    let robot = self.robot_of(state, &Task::new(target.clone(), destination.clone()));
                    return (self.by_robot(state, robot.as_deref(), text), verdict);
                }
                (ours, verdict)
            }
            _ => {
                self.void_proposal();
                (self.model_words(text, system), Verdict::Clarify)
            }
        }
    }

    /// A structured proposal whose intent is no task: the model's words if they
    /// read as an answer to the worker.
    fn model_words(&self, text: String, system: &str) -> String {
        if text.is_empty() {
            self.replies.not_understood.clone()
        } else if plain_question(&text, system) || readable_note(&text, system) {
            text
        } else {
            self.replies.unreadable.clone()
        }
    }

    /// A model that reads the worker's turn as a "yes" is believed only when
    /// the worker's words and pointing name nothing but the task under
    /// discussion: a new instruction taken for a confirmation would approve
    /// what the worker never confirmed. Otherwise the words are an instruction,
    /// for the guard to check.
    fn confirm_unless_instructed(&mut self, state: &TaskState, said: &str, selections: &[Selection]) -> (String, Verdict) {
        let words = self.read(state, said, selections);
        let proposed = match &self.approval {
            ApprovalState::Proposed { task } | ApprovalState::Confirmed { task } => Some(task.clone()),
            _ => None,
        };
        if let Interpretation::Instruct(m) = words {
            let only_the_proposal = proposed.as_ref().is_some_and(|t| {
                m.unresolved.is_empty()
                    && m.targets.iter().all(|id| *id == t.target)
                    && m.destinations.iter().all(|id| *id == t.destination)
            });
            if !only_the_proposal {
                return self.instruct(state, m, false);
            }
        }
        self.respond(state, Interpretation::Confirm)
    }

    fn void_proposal(&mut self) {
        if let ApprovalState::Proposed { .. } | ApprovalState::Confirmed { .. } = self.approval {
            self.approval = ApprovalState::Idle;
        }
    }

    fn respond(&mut self, state: &TaskState, interpretation: Interpretation) -> (String, Verdict) {
        match interpretation {
            Interpretation::Empty => (self.replies.empty.clone(), Verdict::Clarify),
            Interpretation::Unknown => (self.replies.not_understood.clone(), Verdict::Clarify),
            Interpretation::Sequence(steps) => self.instruct_steps(state, steps),
            Interpretation::Bulk(bulk) => self.instruct_bulk(state, bulk),
            Interpretation::Confirm if self.sequence.as_ref().is_some_and(|s| !s.approved) => {
                self.confirm_sequence(state).expect("a sequence to confirm")
            }
            Interpretation::Confirm => match self.approval.clone() {
                ApprovalState::Proposed { task } | ApprovalState::Confirmed { task } => {
                    match state.propose(&self.request_for(&task)) {
                        Ok(_) => {
                            self.approval = ApprovalState::Confirmed { task };
                            (self.replies.okay.clone(), Verdict::Okay)
                        }
                        Err(r) => self.refuse(r),
                    }
                }
                _ => (self.replies.nothing_to_confirm.clone(), Verdict::Clarify),
            },
            Interpretation::Deny { correction } => {
                if self.sequence.as_ref().is_some_and(|s| !s.approved) {
                    self.sequence = None;
                }
                if correction.is_empty() {
                    if let ApprovalState::Proposed { .. } | ApprovalState::Confirmed { .. } =
                        self.approval
                    {
                        self.approval = ApprovalState::Idle;
                    }
                    (self.replies.ask_change.clone(), Verdict::Clarify)
                } else {
                    self.instruct(state, correction, true)
                }
            }
            Interpretation::Instruct(m) => self.instruct(state, m, false),
        }
    }

    fn instruct(&mut self, state: &TaskState, m: Mentions, correcting: bool) -> (String, Verdict) {
        let mut request = TaskRequest {
            targets: m.targets.clone(),
            destinations: m.destinations.clone(),
            // The robot named carries over to a follow-up, as the panel does.
            robot: m.robot.clone().or_else(|| self.context.robot.clone()),
        };
        // Keep what was right: a follow-up naming one side keeps the other side of
        // the task under discussion ("no, I meant stud 604"; "where?" — "on 602";
        // "put it on 606"). The panel carries over to any follow-up; the stud only
        // to a correction of a proposal.
        let proposed = matches!(
            self.approval,
            ApprovalState::Proposed { .. } | ApprovalState::Confirmed { .. }
        );
        if request.targets.is_empty()
            && let Some(t) = &self.context.target
            && !m.unresolved.iter().any(|(r, _)| *r == Role::Target)
        {
            request.targets.push(t.clone());
        }
        if request.destinations.is_empty()
            && (correcting || proposed)
            && let Some(d) = &self.context.destination
            && !m.unresolved.iter().any(|(r, _)| *r == Role::Destination)
        {
            request.destinations.push(d.clone());
        }
        self.approval = ApprovalState::Idle;
        self.sequence = None;
        self.context = Context {
            target: (request.targets.len() == 1).then(|| request.targets[0].clone()),
            destination: (request.destinations.len() == 1).then(|| request.destinations[0].clone()),
            robot: request.robot.clone(),
        };
        if let Some((role, words)) = m.unresolved.first() {
            let mut alternatives = Alternatives::default();
            match role {
                Role::Destination => {
                    if let Some(t) = &self.context.target
                        && let Some(size) =
                            state.site().target(t.as_str()).map(|t| t.size.clone())
                    {
                        alternatives.destinations = state
                            .free_destinations_for(&size)
                            .take(4)
                            .cloned()
                            .collect();
                    }
                }
                Role::Target => {
                    if let Some(d) = &self.context.destination
                        && let Some(dest) = state.site().destination(d.as_str())
                    {
                        for s in dest.accepts.clone() {
                            alternatives
                                .targets
                                .extend(state.free_targets_of(&s).take(4).cloned());
                        }
                    }
                }
                Role::Robot => {}
            }
            let what = self.replies.unresolved(words);
            let told = fill(&self.replies.no_such, &[("what", &what)]);
            return self.refuse_told(
                Rejection {
                    reason: Reason::NotPresent {
                        role: *role,
                        id: ElementId(what),
                        is_other_role: false,
                    },
                    alternatives,
                },
                told,
            );
        }
        match state.propose(&request) {
            Ok(p) => self.propose(state, p),
            Err(r) => self.refuse(r),
        }
    }

    pub(crate) fn propose(&mut self, state: &TaskState, p: Proposal) -> (String, Verdict) {
        let where_ = self.where_of(state, &p.destination);
        let text = fill(
            &self.replies.confirm,
            &[
                ("target", p.target.as_str()),
                ("destination", p.destination.as_str()),
                ("where", &where_),
            ],
        );
        let text = self.by_robot(state, p.robot.as_deref(), text);
        let task = Task::from(&p);
        self.approval = ApprovalState::Proposed { task };
        (
            text,
            Verdict::Confirm {
                target: p.target,
                destination: p.destination,
            },
        )
    }

    /// A restatement as the robot that will do the task says it, on a site
    /// with several ("robot2 here: You want me to …"); as it is on a site
    /// with one.
    pub(crate) fn by_robot(&self, state: &TaskState, robot: Option<&str>, text: String) -> String {
        match robot {
            Some(robot) if state.robots().len() > 1 => {
                fill(&self.replies.by_robot, &[("robot", robot), ("text", &text)])
            }
            _ => text,
        }
    }

    /// " (leftmost area)": where a destination is, in the worker's language
    /// (the site's own area name in English; in another, its place counted
    /// from the nearer end in that language's words). Empty where it has none.
    pub(crate) fn where_of(&self, state: &TaskState, destination: &ElementId) -> String {
        let site = state.site();
        let Some(d) = site.destination(destination.as_str()) else { return String::new() };
        let Some(area) = d.area.clone() else { return String::new() };
        if self.language == Language::English {
            return format!(" ({area})");
        }
        let areas: Vec<&cobuild_task::Destination> = site.areas().collect();
        let Some(i) = areas.iter().position(|a| a.id == d.id) else { return format!(" ({area})") };
        let from_right = areas.len() - 1 - i;
        let ordinal = if i <= from_right {
            cobuild_task::Ordinal { from: cobuild_task::Side::Left, n: i + 1 }
        } else {
            cobuild_task::Ordinal { from: cobuild_task::Side::Right, n: from_right + 1 }
        };
        format!(" ({})", self.replies.unresolved(&crate::offline::Unresolved::Place(ordinal)))
    }

    pub(crate) fn refuse(&mut self, r: Rejection) -> (String, Verdict) {
        let reason = self.replies.reasons.tell(&r.reason);
        self.refuse_told(r, reason)
    }

    /// A refusal, told in these words.
    fn refuse_told(&mut self, r: Rejection, reason: String) -> (String, Verdict) {
        self.approval = ApprovalState::Idle;
        let suggestion = self.suggest(&r);
        let kind = r.kind();
        if kind == RejectionKind::PartialInformation {
            (
                fill(
                    &self.replies.clarify,
                    &[("reason", &reason), ("alternatives", &suggestion)],
                ),
                Verdict::Clarify,
            )
        } else {
            (
                fill(
                    &self.replies.reject,
                    &[("reason", &reason), ("alternatives", &suggestion)],
                ),
                Verdict::Reject(kind),
            )
        }
    }

    /// The valid alternatives, as the worker would want them offered.
    pub(crate) fn suggest(&self, r: &Rejection) -> String {
        let a = &r.alternatives;
        let pair = |t: &ElementId| {
            a.destinations
                .first()
                .map(|d| {
                    fill(
                        &self.replies.suggest_pair,
                        &[("target", t.as_str()), ("destination", d.as_str())],
                    )
                })
                .unwrap_or_default()
        };
        let dests = || {
            if a.destinations.is_empty() {
                String::new()
            } else {
                fill(
                    &self.replies.suggest_destinations,
                    &[("list", &self.replies.list(Role::Destination, &a.destinations))],
                )
            }
        };
        let targets = || {
            if a.targets.is_empty() {
                String::new()
            } else {
                fill(
                    &self.replies.suggest_targets,
                    &[("list", &self.replies.list(Role::Target, &a.targets))],
                )
            }
        };
        match &r.reason {
            Reason::MismatchedPairing { target, .. } => format!("{}{}", pair(target), targets()),
            Reason::NotPresent {
                role: Role::Destination,
                ..
            } => match &self.context.target {
                Some(t) => pair(t),
                None => dests(),
            },
            Reason::NotPresent {
                role: Role::Target, ..
            } => targets(),
            Reason::AlreadyInstalled {
                what: cobuild_task::Installed::Target { .. },
            } => targets(),
            Reason::AlreadyInstalled {
                what: cobuild_task::Installed::Destination { .. },
            } => match &self.context.target {
                Some(t) => pair(t),
                None => dests(),
            },
            Reason::PartialInformation { .. } => format!("{}{}", dests(), targets()),
            Reason::BeyondPayload { .. } => targets(),
            // The reason names the robots that would do.
            Reason::NoSuchRobot { .. }
            | Reason::OutOfReach { .. }
            | Reason::NotPresent {
                role: Role::Robot, ..
            } => String::new(),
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
