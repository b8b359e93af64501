//! The guard's reasons in words: [`ReasonWords`] holds one sentence template
//! per kind of refusal, so that a reason reads in the worker's language (the
//! dialogue loads them from `prompts/replies.<language>.toml`). English is the
//! default, and what `Display` of a [`Reason`] says.
//!
//! Placeholders are `{name}`; each template's own are listed on its field,
//! and every template may name the nouns: `{target_noun}` ("panel"),
//! `{Target_noun}` ("Panel"), `{target_plural}` ("panels"),
//! `{destination_noun}`, `{Destination_noun}`. The built-in sentences name
//! no trade: the dialogue sets the nouns from the site's trade.

use serde::{Deserialize, Serialize};

use crate::{ElementId, Installed, Reason, Role};

/// The sentences a [`Reason`] is told with.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReasonWords {
    /// What a worker calls a target (a panel).
    pub target_noun: String,
    /// What a worker calls a destination (a stud).
    pub destination_noun: String,
    /// Targets, plural ("panels").
    pub target_plural: String,
    /// Destinations, plural ("studs").
    pub destination_plural: String,
    /// Joins the last two items of a list ("502 or 503").
    pub or: String,
    /// Joins the parts of a question about several missing things (empty: a
    /// space).
    pub and: String,
    /// `{target}`, `{size}`, `{destination}`, `{accepts}` (sizes joined by `or`).
    pub mismatched_pairing: String,
    /// `{target}`, `{destination}`: the destination takes no panel at all.
    pub not_a_destination: String,
    /// `{id}`, `{actual}` (the noun of what it is), `{asked}` (what was asked for).
    pub other_role: String,
    /// `{noun}`, `{id}`.
    pub not_present: String,
    /// `{target}`, `{at}`.
    pub target_installed: String,
    /// `{destination}`, `{by}`.
    pub destination_taken: String,
    /// `{list}`: several IDs where one was wanted.
    pub which_one: String,
    pub which_target: String,
    pub which_destination: String,
    /// `{target}`, `{mass}`, `{robot}`, `{payload}` (kg, one decimal).
    pub beyond_payload: String,
    /// `{list}`: robots that would carry it, with their payloads.
    pub would_do: String,
    /// `{name}`, `{list}` (the site's robots, joined by commas).
    pub no_such_robot: String,
    /// `{robots}` (those asked, joined by `or`), `{target}`, `{destination}`.
    pub out_of_reach: String,
    /// `{list}`: the site's robots that reach it.
    pub would_reach: String,
    /// "Undo" of an installed target: `{target}`, `{at}`.
    pub cant_undo: String,
}

impl Default for ReasonWords {
    fn default() -> Self {
        ReasonWords {
            target_noun: "target".into(),
            destination_noun: "destination".into(),
            target_plural: "targets".into(),
            destination_plural: "destinations".into(),
            or: "or".into(),
            and: "And".into(),
            mismatched_pairing: "{Target_noun} {target} is a {size} {target_noun}, but {destination_noun} \
                                 {destination} takes only {accepts} {target_plural}."
                .into(),
            not_a_destination: "{Destination_noun} {destination} is not a destination: it takes no {target_noun}, \
                                so {target_noun} {target} can't go there."
                .into(),
            other_role: "{id} is a {actual}, not a {asked}.".into(),
            not_present: "There is no {noun} {id} on this site.".into(),
            target_installed: "{Target_noun} {target} is already installed, on {destination_noun} {at}.".into(),
            destination_taken: "{Destination_noun} {destination} already has a {target_noun}: {target_noun} {by} \
                                is installed there."
                .into(),
            which_one: "you mentioned {list} — which one did you mean?".into(),
            which_target: "which {target_noun} should I pick up?".into(),
            which_destination: "where should I install it?".into(),
            beyond_payload: "{Target_noun} {target} weighs about {mass} kg, more than {robot} can carry \
                             ({payload} kg)."
                .into(),
            would_do: "{list} would.".into(),
            no_such_robot: "There is no robot called {name} on this site; its robots: {list}.".into(),
            out_of_reach: "{robots} can't reach both {target_noun} {target} and {destination_noun} {destination}."
                .into(),
            would_reach: "{list} can.".into(),
            cant_undo: "{Target_noun} {target} is installed on {destination_noun} {at}, and I don't take \
                        {target_plural} down: that is for the crew."
                .into(),
        }
    }
}

/// Fills `{name}` placeholders.
pub fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out = template.to_owned();
    for (k, v) in values {
        out = out.replace(&format!("{{{k}}}"), v);
    }
    out
}

/// "a, b `last` c": items joined by commas, the last two by `last`.
pub fn joined(items: &[String], last: &str) -> String {
    match items.len() {
        0 => String::new(),
        1 => items[0].clone(),
        n => format!("{} {last} {}", items[..n - 1].join(", "), items[n - 1]),
    }
}

/// The first letter upper case ("which panel…" → "Which panel…").
pub fn capitalized(text: &str) -> String {
    let mut chars = text.chars();
    match chars.next() {
        Some(c) => c.to_uppercase().chain(chars).collect(),
        None => String::new(),
    }
}

impl ReasonWords {
    /// The built-in English sentences in a trade's nouns.
    pub fn on(trade: &crate::Trade) -> ReasonWords {
        ReasonWords {
            target_noun: trade.target.noun.clone(),
            destination_noun: trade.destination.noun.clone(),
            target_plural: trade.target.plural.clone(),
            destination_plural: trade.destination.plural.clone(),
            ..ReasonWords::default()
        }
    }

    /// The noun for an element of this role.
    pub fn noun(&self, role: Role) -> &str {
        match role {
            Role::Target => &self.target_noun,
            Role::Destination => &self.destination_noun,
            Role::Robot => "robot",
        }
    }

    /// "a, b or c".
    pub fn list(&self, items: &[String]) -> String {
        joined(items, &self.or)
    }

    /// "stud 602, stud 604 or stud 608".
    pub fn ids(&self, role: Role, ids: &[ElementId]) -> String {
        let noun = self.noun(role);
        self.list(&ids.iter().map(|i| format!("{noun} {i}")).collect::<Vec<_>>())
    }

    /// The reason as a sentence, its nouns filled in.
    pub fn tell(&self, reason: &Reason) -> String {
        self.with_nouns(&self.tell_raw(reason))
    }

    /// A sentence with the trade's nouns filled in: `{target_noun}`,
    /// `{Target_noun}` (capitalised), `{target_plural}`, and the same of
    /// `destination`.
    pub fn with_nouns(&self, text: &str) -> String {
        fill(
            text,
            &[
                ("target_noun", &self.target_noun),
                ("Target_noun", &capitalized(&self.target_noun)),
                ("target_plural", &self.target_plural),
                ("destination_noun", &self.destination_noun),
                ("Destination_noun", &capitalized(&self.destination_noun)),
                ("destination_plural", &self.destination_plural),
            ],
        )
    }

    fn tell_raw(&self, reason: &Reason) -> String {
        match reason {
            Reason::MismatchedPairing { target, size, destination, accepts } => {
                if accepts.is_empty() {
                    fill(
                        &self.not_a_destination,
                        &[("target", target.as_str()), ("destination", destination.as_str())],
                    )
                } else {
                    fill(
                        &self.mismatched_pairing,
                        &[
                            ("target", target.as_str()),
                            ("size", size),
                            ("destination", destination.as_str()),
                            ("accepts", &accepts.join(&format!(" {} ", self.or))),
                        ],
                    )
                }
            }
            Reason::NotPresent { role, id, is_other_role } => {
                if *is_other_role {
                    let other = match role {
                        Role::Target => Role::Destination,
                        Role::Destination => Role::Target,
                        Role::Robot => Role::Robot,
                    };
                    fill(
                        &self.other_role,
                        &[("id", id.as_str()), ("actual", self.noun(other)), ("asked", self.noun(*role))],
                    )
                } else {
                    fill(&self.not_present, &[("noun", self.noun(*role)), ("id", id.as_str())])
                }
            }
            Reason::AlreadyInstalled { what } => match what {
                Installed::Target { target, at } => {
                    fill(&self.target_installed, &[("target", target.as_str()), ("at", at.as_str())])
                }
                Installed::Destination { destination, by } => fill(
                    &self.destination_taken,
                    &[("destination", destination.as_str()), ("by", by.as_str())],
                ),
            },
            Reason::PartialInformation { missing, conflicting } => {
                let mut parts = Vec::new();
                for c in conflicting {
                    parts.push(fill(&self.which_one, &[("list", &self.ids(c.role, &c.ids))]));
                }
                for m in missing {
                    parts.push(match m {
                        Role::Target => self.which_target.clone(),
                        Role::Destination => self.which_destination.clone(),
                        Role::Robot => String::new(),
                    });
                }
                let sep = if self.and.is_empty() { " ".to_owned() } else { format!(" {} ", self.and) };
                capitalized(&parts.join(&sep))
            }
            Reason::BeyondPayload { target, mass_kg, robot, payload_kg, would_do } => {
                let mut text = fill(
                    &self.beyond_payload,
                    &[
                        ("target", target.as_str()),
                        ("mass", &format!("{mass_kg:.1}")),
                        ("robot", robot),
                        ("payload", &format!("{payload_kg:.1}")),
                    ],
                );
                let names: Vec<String> = would_do.iter().map(|(n, kg)| format!("{n} ({kg:.0} kg)")).collect();
                if !names.is_empty() {
                    text.push(' ');
                    text.push_str(&capitalized(&fill(&self.would_do, &[("list", &self.list(&names))])));
                }
                text
            }
            Reason::NoSuchRobot { name, known } => {
                fill(&self.no_such_robot, &[("name", name), ("list", &known.join(", "))])
            }
            Reason::OutOfReach { target, destination, robots, would_do } => {
                let mut text = capitalized(&fill(
                    &self.out_of_reach,
                    &[("robots", &self.list(robots)), ("target", target.as_str()), ("destination", destination.as_str())],
                ));
                if !would_do.is_empty() {
                    text.push(' ');
                    text.push_str(&capitalized(&fill(&self.would_reach, &[("list", &self.list(would_do))])));
                }
                text
            }
            Reason::CantUndo { target, at } => {
                fill(&self.cant_undo, &[("target", target.as_str()), ("at", at.as_str())])
            }
        }
    }
}
