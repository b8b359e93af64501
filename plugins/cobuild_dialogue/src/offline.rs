//! The offline engine: reads a worker's instruction — IDs said as digits or words,
//! demonstratives with what was pointed at, ordinals ("second from the right"),
//! sizes ("the 4 by 4 panel"), confirmations and corrections, polite filler — and
//! says what it asks for, as an [`Interpretation`]. The nouns it knows ("panel",
//! "board", "stud", "bay", and what a recogniser hears for them) are the site's
//! trade ([`Site::trade`]), data. It decides nothing about
//! whether the task is allowed: the conversation hands every request to the
//! `cobuild_task` guard.
//!
//! Deterministic, no network, no model files, and fast (microseconds a turn).

use cobuild_task::{Bulk, ElementId, Ordinal, Role, Site, SizeRef, TaskState, Trade};

use crate::composer::Selection;
use crate::words::{Token, has_phrase, join, says, says_any, tokens};

/// What the worker's message asks for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Interpretation {
    /// Nothing said and nothing pointed at.
    Empty,
    /// "yes", "it's correct", "go ahead".
    Confirm,
    /// "no", "that's wrong" — with what should change, if it says.
    Deny { correction: Mentions },
    /// An instruction naming (some of) a task.
    Instruct(Mentions),
    /// Words, but no task and no answer in them.
    Unknown,
    /// Several whole tasks in order: "502 on 604, then 503 on 608" (each
    /// names a target and a destination).
    Sequence(Vec<Mentions>),
    /// "Install all the 4x8 panels", "fill the rest of the wall": the
    /// targets left (of a size, if one is said), to their places.
    Bulk(Bulk),
}

/// The elements a message names, by role, in the order named; and references
/// that resolved to nothing ("the fifth area from the left").
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Mentions {
    pub targets: Vec<ElementId>,
    pub destinations: Vec<ElementId>,
    /// A reference with nothing on the site behind it, and its role.
    pub unresolved: Vec<(Role, Unresolved)>,
    /// "it", "that one", "the same panel": refers back to the task under discussion.
    pub refers_back: bool,
    /// The site's robot named for the task ("robot two, …").
    pub robot: Option<String>,
}

impl Mentions {
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty() && self.destinations.is_empty() && self.unresolved.is_empty() && self.robot.is_none()
    }

    fn push(&mut self, role: Role, id: ElementId) {
        let list = match role {
            Role::Target => &mut self.targets,
            Role::Destination => &mut self.destinations,
            // A robot pointed at: the one to do it (the last pointed at).
            Role::Robot => {
                self.robot = Some(id.0);
                return;
            }
        };
        if !list.contains(&id) {
            list.push(id);
        }
    }
}

/// A reference to an element that names nothing on the site: told back to the
/// worker in their language (`Replies::unresolved`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Unresolved {
    /// "the fifth area from the left" on a wall of four.
    Place(Ordinal),
    /// "the 4x6 panel", "the small one" where there is none.
    Size(SizeRef),
    /// An ID and a size that disagree, where no single panel of that size
    /// settles it ("the 4x8 panel 504").
    SizeOf { size: String, target: ElementId },
}

/// Words that may stand between a noun and its number: "panel number 501".
const ID_FILLER: &[&str] = &["number", "no", "id", "nr", "num", "is"];

const CONFIRM_WORDS: &[&str] = &[
    "yes",
    "yeah",
    "yep",
    "yup",
    "yea",
    "correct",
    "affirmative",
    "sure",
    "confirmed",
    "confirm",
    "exactly",
    "absolutely",
    "right",
    "perfect",
    "ok",
    "okay",
    "alright",
    "indeed",
    "definitely",
    "certainly",
    "aye",
];
const CONFIRM_PHRASES: &[&str] = &[
    "go ahead",
    "do it",
    "sounds good",
    "please do",
    "that is it",
    "you got it",
    "all right",
];
const DENY_WORDS: &[&str] = &[
    "no",
    "nope",
    "nah",
    "wrong",
    "incorrect",
    "cancel",
    "negative",
];
const DENY_PHRASES: &[&str] = &[
    "not correct",
    "not right",
    "is not",
    "that is not",
    "do not",
    "not that",
    "i meant",
    "i mean",
];
const BACK_REFERENCES: &[&str] = &["it", "same", "that one", "this one"];


/// The noun that governs the number at `i`, looking back over filler and over a
/// list ("panel 501 or 502", "studs 602 and 604").
fn noun_before(trade: &Trade, toks: &[Token], i: usize) -> Option<Role> {
    let mut j = i;
    while j > 0 {
        j -= 1;
        let w = toks[j].text.as_str();
        if let Some(r) = trade.role_of(w) {
            return Some(r);
        }
        if ID_FILLER.contains(&w)
            || w == "or"
            || w == "and"
            || w == "the"
            || toks[j].number.is_some()
        {
            // "panel number 501", "501 or 502": keep looking back, but only over a
            // short list.
            if i - j > 5 {
                return None;
            }
            continue;
        }
        return None;
    }
    None
}

/// A noun right after the number: "501 panel", "the 602 stud".
fn noun_after(trade: &Trade, toks: &[Token], i: usize) -> Option<Role> {
    toks.get(i + 1).and_then(|t| trade.role_of(&t.text))
}

/// Is the "left"/"right" at `i` about position ("on the right", "far left",
/// "rightmost"), not "that's right" or "right there"?
fn positional(trade: &Trade, toks: &[Token], i: usize) -> bool {
    let w = toks[i].text.as_str();
    if w == "leftmost" || w == "rightmost" {
        return true;
    }
    let prev = i
        .checked_sub(1)
        .map(|j| toks[j].text.as_str())
        .unwrap_or("");
    let next = toks.get(i + 1).map(|t| t.text.as_str()).unwrap_or("");
    matches!(prev, "the" | "far" | "from" | "most" | "very")
        || matches!(next, "side" | "end" | "one" | "most")
        || trade.role_of(next) == Some(Role::Destination)
}

fn ordinal_phrase(trade: &Trade, toks: &[Token]) -> Option<Ordinal> {
    // The first "left"/"right" that is about position ("the panel that is
    // left, on the right stud": the second).
    let i = (0..toks.len()).find(|&i| {
        matches!(toks[i].text.as_str(), "left" | "right" | "leftmost" | "rightmost") && positional(trade, toks, i)
    })?;
    let lo = i.saturating_sub(5);
    let phrase = join(&toks[lo..=i.min(toks.len() - 1)]);
    let mut ordinal = Ordinal::parse(&phrase)?;
    // "the second one from the right": the count may sit further back.
    if ordinal.n == 1 {
        let wide = join(&toks[i.saturating_sub(8)..=i]);
        if let Some(o) = Ordinal::parse(&wide) {
            ordinal = o;
        }
    }
    // "the last ... on the left" would parse as 1 from the left: fine. "the middle"
    // is not an ordinal.
    Some(ordinal)
}

/// Is a size word here about a panel ("the small panel", "the 4 by 4 one", "the
/// big one"), rather than something else ("a big thank you")?
fn size_phrase(trade: &Trade, toks: &[Token], text: &str) -> Option<SizeRef> {
    let size = SizeRef::parse(text)?;
    let about_panel = toks.iter().any(|t| {
        trade.role_of(&t.text) == Some(Role::Target) || t.text == "one" || t.text == "1"
    });
    let class_named = matches!(size, SizeRef::Class(_));
    (about_panel || class_named).then_some(size)
}

/// A number as the site knows it: a speech recogniser writes "quinientos
/// tres" (five hundred three) as `5003`, the hundreds and the rest side by
/// side. Where the site has no such ID but has the number it stands for
/// (`503`), that is the one meant; any other number stays as it was.
fn repaired(num: &str, site: &Site) -> String {
    let b = num.as_bytes();
    if b.len() == 4 && site.role_of(num).is_none() && b[0] != b'0' && b[1] == b'0' && b[2] == b'0' {
        let meant = format!("{}0{}", b[0] as char, b[3] as char);
        if site.role_of(&meant).is_some() {
            return meant;
        }
    }
    num.to_owned()
}

/// Words that join the steps of a sequence ("…, then …", "after that").
const THEN: &[&str] = &["then", "after that", "afterwards", "next", "followed by"];
/// Words that make an instruction about every target left.
const BULK_WORDS: &[&str] = &["all", "every", "each", "rest", "remaining", "everything", "fill"];

/// Reads one message. `selections` are what was pointed at for it.
pub fn interpret(
    text: &str,
    selections: &[Selection],
    site: &Site,
    state: &TaskState,
) -> Interpretation {
    let toks = tokens(text);
    if let Some(steps) = sequence(&toks, selections, site, state) {
        return Interpretation::Sequence(steps);
    }
    if let Some(bulk) = bulk(&toks, selections, site) {
        return Interpretation::Bulk(bulk);
    }
    interpret_tokens(&toks, selections, site, state)
}

/// The steps of "A then B (then C…)", where each part is a whole task; the
/// pointing goes with the first.
fn sequence(toks: &[Token], selections: &[Selection], site: &Site, state: &TaskState) -> Option<Vec<Mentions>> {
    let mut parts: Vec<&[Token]> = Vec::new();
    let mut start = 0;
    let mut i = 0;
    while i < toks.len() {
        let joiner = THEN.iter().find_map(|p| {
            let words: Vec<&str> = p.split_whitespace().collect();
            let n = words.len();
            (toks.len() >= i + n && toks[i..i + n].iter().zip(&words).all(|(t, w)| t.text == *w)).then_some(n)
        });
        match joiner {
            Some(n) => {
                parts.push(&toks[start..i]);
                i += n;
                start = i;
            }
            None => i += 1,
        }
    }
    parts.push(&toks[start..]);
    parts.retain(|p| !p.is_empty());
    if parts.len() < 2 {
        return None;
    }
    let mut steps = Vec::with_capacity(parts.len());
    for (k, part) in parts.iter().enumerate() {
        let pointed = if k == 0 { selections } else { &[] };
        let Interpretation::Instruct(m) = interpret_tokens(part, pointed, site, state) else { return None };
        let names = |role: Role, ids: &[ElementId]| !ids.is_empty() || m.unresolved.iter().any(|(r, _)| *r == role);
        if !(names(Role::Target, &m.targets) && names(Role::Destination, &m.destinations)) {
            return None;
        }
        steps.push(m);
    }
    Some(steps)
}

/// "All the 4x8 panels", "the rest", "fill the wall": no ID said or pointed
/// at, a word for all of them, and not "all right".
fn bulk(toks: &[Token], selections: &[Selection], site: &Site) -> Option<Bulk> {
    let trade = site.trade();
    let says_all = toks.iter().any(|t| BULK_WORDS.contains(&t.text.as_str()));
    let about_targets = toks.iter().any(|t| {
        trade.role_of(&t.text) == Some(Role::Target)
            || matches!(t.text.as_str(), "rest" | "remaining" | "them" | "everything" | "fill")
    });
    let ids = toks.iter().any(|t| t.number.as_ref().is_some_and(|n| site.role_of(n).is_some() || n.len() >= 3));
    if !says_all || !about_targets || ids || !selections.is_empty() || has_phrase(toks, "all right") {
        return None;
    }
    Some(Bulk { size: size_phrase(trade, toks, &join(toks)) })
}

/// Reads one instruction's words.
fn interpret_tokens(
    toks: &[Token],
    selections: &[Selection],
    site: &Site,
    state: &TaskState,
) -> Interpretation {
    let mentions = mentions(toks, selections, site, state);
    if toks.is_empty() && selections.is_empty() {
        return Interpretation::Empty;
    }
    let first = toks.first().map(|t| t.text.as_str()).unwrap_or("");
    let denies = DENY_WORDS.contains(&first)
        || says_any(toks, DENY_PHRASES)
        || (says(toks, &["wrong", "incorrect", "nope"]) && !says(toks, &["not"]));
    let confirms = !denies && (says(toks, CONFIRM_WORDS) || says_any(toks, CONFIRM_PHRASES));
    if denies {
        return Interpretation::Deny {
            correction: mentions,
        };
    }
    if mentions.is_empty() {
        return if confirms {
            Interpretation::Confirm
        } else {
            Interpretation::Unknown
        };
    }
    if confirms && is_only_confirmation(toks) {
        return Interpretation::Confirm;
    }
    Interpretation::Instruct(mentions)
}

/// The elements a message's words and pointing name, by role: IDs said or
/// written, what was pointed at, places by position, panels by size; and
/// whether it refers back ("it", "the same one").
pub(crate) fn mentions(toks: &[Token], selections: &[Selection], site: &Site, state: &TaskState) -> Mentions {
    let trade = site.trade();
    let mut mentions = Mentions::default();

    // 1. IDs, said or written.
    let mut unknown_role: Vec<ElementId> = Vec::new();
    for (i, t) in toks.iter().enumerate() {
        let Some(num) = &t.number else { continue };
        // Part of a size ("4 by 8", "four x four"), not an ID.
        let near = |j: Option<usize>| {
            j.and_then(|j| toks.get(j))
                .is_some_and(|t| t.text == "by" || t.text == "x")
        };
        if near(i.checked_sub(1)) || near(Some(i + 1)) {
            continue;
        }
        let num = &repaired(num, site);
        let id = ElementId(num.clone());
        let noun = noun_before(trade, &toks, i).or_else(|| noun_after(trade, &toks, i));
        let known = site.role_of(num);
        match (noun, known) {
            (Some(role), _) => mentions.push(role, id),
            (None, Some(role)) => mentions.push(role, id),
            // A bare number that is no ID of the site: an ID only if it looks like
            // one (three digits or more), else it is a count ("one", "2 panels").
            (None, None) if num.len() >= 3 => unknown_role.push(id),
            (None, None) => {}
        }
    }
    for id in unknown_role {
        // Unknown and unlabelled: it fills whichever side is still empty.
        let role = if mentions.targets.is_empty() {
            Role::Target
        } else {
            Role::Destination
        };
        mentions.push(role, id);
    }

    // 2. What was pointed at joins the message, by the element's role.
    for s in selections {
        mentions.push(s.role, s.element_id.clone());
    }

    // 3. Places by position: "the leftmost area", "second from the right".
    if let Some(ordinal) = ordinal_phrase(trade, &toks) {
        match site.resolve_ordinal(ordinal) {
            Some(d) => mentions.push(Role::Destination, d.id.clone()),
            None => mentions.unresolved.push((Role::Destination, Unresolved::Place(ordinal))),
        }
    }

    // 4. Panels by size: "the 4 by 4 panel", "the small one".
    if let Some(size) = size_phrase(trade, &toks, &join(&toks)) {
        let all = site.resolve_size(&size);
        if all.is_empty() {
            mentions.unresolved.push((Role::Target, Unresolved::Size(size.clone())));
        } else if mentions.targets.is_empty() {
            let free: Vec<_> = all
                .iter()
                .filter(|t| state.installed_at(t.id.as_str()).is_none())
                .collect();
            // Free ones are what the worker means; if all are installed, name them
            // all so the guard can say so.
            let chosen: Vec<&&cobuild_task::Target> = if free.is_empty() {
                all.iter().collect()
            } else {
                free
            };
            for t in chosen {
                mentions.push(Role::Target, t.id.clone());
            }
        } else if let SizeRef::Class(c) = &size {
            // An ID and a size that disagree ("the 4x4 panel 501"): both stand, so
            // the guard sees a conflict and asks.
            for t in mentions.targets.clone() {
                if site.target(t.as_str()).is_some_and(|t| &t.size != c) {
                    let fitting: Vec<_> = all.iter().map(|t| t.id.clone()).collect();
                    if let [only] = fitting.as_slice() {
                        mentions.push(Role::Target, only.clone());
                    } else {
                        mentions.unresolved.push((
                            Role::Target,
                            Unresolved::SizeOf { size: c.clone(), target: t.clone() },
                        ));
                    }
                }
            }
        }
    }

    mentions.refers_back = BACK_REFERENCES.iter().any(|w| has_phrase(toks, w));
    mentions
}

/// "yes, that's right, panel 501 on 602" is still a confirmation only if the
/// instruction part repeats; the conversation compares it with the proposal. Here:
/// a message of nothing but confirmation words and filler.
fn is_only_confirmation(toks: &[Token]) -> bool {
    toks.iter().all(|t| {
        CONFIRM_WORDS.contains(&t.text.as_str())
            || matches!(
                t.text.as_str(),
                "that"
                    | "is"
                    | "it"
                    | "go"
                    | "ahead"
                    | "do"
                    | "please"
                    | "robot"
                    | "thanks"
                    | "thank"
                    | "you"
            )
    })
}
