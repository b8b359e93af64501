//! A worker turn answered by a language model: its reply read, its proposal
//! checked by the guard, its words shown only where they say something.

use super::*;

/// The longest model text shown without a proposal behind it.
const MAX_UNSTRUCTURED_CHARS: usize = 400;

/// How many rounds of read-only tool calls one turn may take before the
/// model must answer.
pub const MAX_TOOL_ROUNDS: usize = 3;

/// The text fallback's answer, as a JSON schema (strict, as OpenAI's
/// structured outputs want it): the IDs only the site's (or none), the intent
/// one of five — a small model's answer then always parses. The words are
/// `words`, the last key (JSON objects' keys go out sorted): an answer cut at
/// `max_tokens` is cut in its words, and what it proposes is still read.
fn answer_schema(state: &TaskState) -> serde_json::Value {
    let site = state.site();
    let ids = |v: Vec<&str>| {
        let mut e: Vec<serde_json::Value> = v.into_iter().map(serde_json::Value::from).collect();
        e.push(serde_json::Value::Null);
        e
    };
    let id = |v: Vec<&str>| serde_json::json!({"type": ["string", "null"], "enum": ids(v)});
    let targets = id(site.targets().iter().map(|t| t.id.as_str()).collect());
    let destinations = id(site.destinations().iter().map(|d| d.id.as_str()).collect());
    serde_json::json!({
        "type": "object",
        "properties": {
            "intent": {"type": "string", "enum": ["instruct", "confirm", "deny", "clarify", "other"]},
            "target": targets,
            "destination": destinations,
            "steps": {
                "type": "array",
                "maxItems": site.targets().len(),
                "items": {
                    "type": "object",
                    "properties": {"target": targets, "destination": destinations},
                    "required": ["target", "destination"],
                    "additionalProperties": false
                }
            },
            "words": {"type": "string", "description": "what you say to the worker, one or two sentences"}
        },
        "required": ["destination", "intent", "steps", "target", "words"],
        "additionalProperties": false
    })
}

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

impl Conversation {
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
        self.say_with_llm_knowing(state, &SiteFacts::default(), said, selections, client, prompt_template, on_delta)
    }

    /// [`Conversation::say_with_llm`], the model's read-only tools
    /// ([`crate::tools`]) answered from `state` and `facts`: it may ask them
    /// for [`MAX_TOOL_ROUNDS`] rounds, then it answers.
    #[allow(clippy::too_many_arguments)]
    pub fn say_with_llm_knowing(
        &mut self,
        state: &TaskState,
        facts: &SiteFacts,
        said: &str,
        selections: &[Selection],
        client: &LlmClient,
        prompt_template: &str,
        on_delta: &mut dyn FnMut(&str),
    ) -> &ChatMessage {
        self.push_worker(said, selections);
        self.llm_read = None;
        // A stop is answered here, never by the model; so is a question
        // while the robot works (the model would be told to wait), from the
        // session's facts.
        if let Some((text, verdict)) = self.stopped(said) {
            return self.push_robot(text, verdict);
        }
        if self.busy().is_some()
            && let (Some(q), _) = self.read_question(state, said, selections)
        {
            let (text, verdict) = self.answer(state, facts, q);
            return self.push_robot(text, verdict);
        }
        if let Some((text, verdict)) = self.busy().or_else(|| self.paused_answer(state, said)) {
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
        let mut api = vec![ApiMessage::new("system", system.clone())];
        for m in &self.messages {
            let role = match m.speaker {
                Speaker::Worker => "user",
                Speaker::Robot => "assistant",
            };
            api.push(ApiMessage::new(role, m.text.clone()));
        }
        // One deadline for the whole turn, its rounds of tools included.
        let until = std::time::Instant::now() + std::time::Duration::from_secs_f32(client.settings().timeout_s.max(0.1));
        let mut options =
            TurnOptions { tools: Some(crate::tools::query_tools()), schema: Some(answer_schema(state)), until: Some(until) };
        let mut shown: Vec<ElementId> = Vec::new();
        let mut rounds = 0;
        let answer = loop {
            let reply = match client.complete_turn(&api, &options, on_delta) {
                // (A proposal ends the turn, whatever else it asked.)
                Ok(r) if !r.queries.is_empty() && r.call.is_none() && rounds < MAX_TOOL_ROUNDS => r,
                other => break other,
            };
            rounds += 1;
            api.push(ApiMessage::asked(&reply.text, &reply.queries));
            for q in &reply.queries {
                let result = crate::tools::run(&q.name, &q.arguments, state, facts);
                tracing::info!("LLM: {}({}) asked, round {rounds}", q.name, q.arguments);
                shown.extend(crate::tools::shown_by(&q.name, &q.arguments, state).filter(|e| !shown.contains(e)));
                api.push(ApiMessage::tool_result(&q.id, &result));
            }
            // The last round: the answer, no more questions.
            if rounds == MAX_TOOL_ROUNDS {
                options.tools = None;
            }
        };
        match answer {
            Ok(reply) => {
                let answered = reply.call.is_none() && rounds > 0 && readable_note(&reply.text, &system);
                self.llm_read = Some(reply.call.is_some() || answered);
                let (text, verdict) = if answered {
                    // Answered from what it asked the site: an answer, which
                    // changes nothing.
                    (reply.text.trim().to_owned(), Verdict::Answer { shown })
                } else {
                    self.apply_llm(state, reply, said, selections, &system)
                };
                self.push_robot(text, verdict)
            }
            Err(e) => {
                // (A model's answer cut off or unreadable was not read; a
                // server that could not be reached said nothing to read.)
                self.llm_read = matches!(e, crate::llm::LlmError::TooLong { .. } | crate::llm::LlmError::Malformed { .. })
                    .then_some(false);
                self.push_robot(
                    format!("I couldn't get an answer from the language model: {e}. Nothing was changed — please say it again."),
                    Verdict::Clarify,
                )
            }
        }
    }

    /// The model's answer, with the guard's last word.
    pub(super) fn apply_llm(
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
    pub(super) fn model_words(&self, text: String, system: &str) -> String {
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
    pub(super) fn confirm_unless_instructed(&mut self, state: &TaskState, said: &str, selections: &[Selection]) -> (String, Verdict) {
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
}
