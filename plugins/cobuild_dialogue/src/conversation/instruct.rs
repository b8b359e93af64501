//! A worker's instruction read into a task: restated with its IDs, corrected,
//! or asked about; the robot that would do it.

use super::*;

impl Conversation {
    pub(super) fn void_proposal(&mut self) {
        if let ApprovalState::Proposed { .. } | ApprovalState::Confirmed { .. } = self.approval {
            self.approval = ApprovalState::Idle;
        }
    }

    pub(super) fn respond(&mut self, state: &TaskState, interpretation: Interpretation) -> (String, Verdict) {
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

    pub(super) fn instruct(&mut self, state: &TaskState, m: Mentions, correcting: bool) -> (String, Verdict) {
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
}
