//! A proposal the guard refuses: the reason in the trade's words, and what
//! would fit instead.

use super::*;

impl Conversation {
    pub(crate) fn refuse(&mut self, r: Rejection) -> (String, Verdict) {
        let reason = self.replies.reasons.tell(&r.reason);
        self.refuse_told(r, reason)
    }

    /// A refusal, told in these words.
    pub(super) fn refuse_told(&mut self, r: Rejection, reason: String) -> (String, Verdict) {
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
        // "Free places for it: …", "Free panels that fit there: …", or nothing.
        let offer = |template: &str, role: Role, ids: &[ElementId]| {
            if ids.is_empty() {
                String::new()
            } else {
                fill(template, &[("list", &self.replies.list(role, ids))])
            }
        };
        let dests = || offer(&self.replies.suggest_destinations, Role::Destination, &a.destinations);
        let targets = || offer(&self.replies.suggest_targets, Role::Target, &a.targets);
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
            | Reason::CantUndo { .. }
            | Reason::NotPresent {
                role: Role::Robot, ..
            } => String::new(),
        }
    }
}
