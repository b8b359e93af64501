//! Questions a crew asks about the site, and the corrections it makes, read by
//! the offline engine from the worker's words (in the engine's English, after
//! the [`Lexicon`](crate::language::Lexicon)): what is left or done, what fits
//! where, where an element is, its size and mass and what the model says of
//! it, what the robots are doing and for how long, who did what today, what
//! the other workers' robots are doing; "cancel that", "undo", "again",
//! "same for 503". The elements a question is about are read as an
//! instruction's are ([`crate::offline`]: IDs, pointing, "the leftmost
//! stud"); answering is the conversation's (`conversation::answer`), from
//! the site's data and the session's [`SiteFacts`](crate::facts::SiteFacts).

use cobuild_task::ElementId;

use crate::offline::Mentions;
use crate::words::{Token, has_phrase, says, says_any};

/// What a question asks about an element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aspect {
    /// "How heavy is it?", "what does 501 weigh?"
    Mass,
    /// "How big is it?", "what size is 501?"
    Size,
    /// "What is 501?", "tell me about this one": everything the model says.
    Everything,
}

/// A question about the site. The elements are what the message named (said
/// or pointed at); an empty one is about the task under discussion.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Question {
    /// "What's left to install?"
    Left,
    /// "What is done?", "what have you installed?"
    Done,
    /// "Which panels fit on stud 606?", "where can panel 503 go?"
    Fits(Mentions),
    /// "Where is panel 503?" (and the scene shows it).
    Where(Mentions),
    /// "How heavy is panel 501?", "what is this?"
    About(Mentions, Aspect),
    /// "What are you doing?", "how long will it take?"
    Robots,
    /// "Who did what today?", "who installed 502?"
    History(Mentions),
    /// "What are the other robots doing?"
    Others,
}

/// A correction a crew makes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Correction {
    /// "Cancel that", "never mind": drop the task under discussion.
    Drop,
    /// "Undo", "take 502 down": refused, with the reason, and offered as an issue.
    Undo(Option<ElementId>),
    /// "Again", "same for 503": the last task, or its other half with this.
    Again(Mentions),
}

/// Words a question starts with (after filler: "robot, …", "and …", "so …").
const ASKING: &[&str] = &["what", "which", "where", "how", "who", "whose", "whats", "tell", "show", "list", "status"];
/// Words before the question's own that change nothing.
const LEAD: &[&str] = &["robot", "hey", "ok", "okay", "so", "and", "now", "please", "um", "uh", "well", "then", "can", "could", "you", "me", "would"];
/// "How long will it take?", "when will you be done?": about the robots' time.
const TIME: &[&str] = &[
    "how long will", "how long does", "how long until", "how much longer", "how much time", "going to take",
    "when will", "when are you", "when is it", "time left",
];
/// "What's left?", "how many to go?"
const LEFT: &[&str] = &["left", "remaining", "remain", "remains", "rest", "missing"];

/// Whether the words ask, rather than tell: the first word past the filler
/// is a question word ("what", "where", "how", "tell me"), or a yes-or-no
/// question's ("does 503 fit on 604?", "is 502 installed?" — not "is that
/// correct?", "is the one on the left").
fn asks(toks: &[Token]) -> bool {
    let first = toks.iter().map(|t| t.text.as_str()).find(|w| !LEAD.contains(w));
    if says_any(toks, &["what about", "how about"]) {
        return false; // "what about stud 608?": a correction, an instruction
    }
    first.is_some_and(|w| ASKING.contains(&w))
        || says_any(toks, TIME)
        || (matches!(first, Some("does" | "is" | "are" | "fit" | "fits"))
            && says(toks, &["fit", "fits", "installed", "free", "heavy", "big", "up", "done"]))
}

/// Reads a question, if the words are one. `m` is what they name.
pub fn question(toks: &[Token], m: &Mentions) -> Option<Question> {
    if !asks(toks) {
        return None;
    }
    let named = !m.targets.is_empty() || !m.destinations.is_empty();
    let element = named || m.refers_back || says_any(toks, &["this", "that"]);
    let q = if says_any(toks, TIME) || (has_phrase(toks, "how long") && !named) {
        Question::Robots
    } else if !named && (says(toks, LEFT) || says_any(toks, &["to do", "to go", "to install"])) && !says(toks, &["doing", "working"]) {
        Question::Left
    } else if says(toks, &["fit", "fits", "go", "goes", "take", "takes", "accept", "accepts"])
        || says_any(toks, &["can i put", "could i put", "should i put", "can you put", "can it go", "put it"])
    {
        Question::Fits(m.clone())
    } else if says(toks, &["other", "others", "everyone", "everybody"]) || (says(toks, &["else"]) && says(toks, &["robot", "robots", "doing"])) {
        Question::Others
    } else if says(toks, &["who", "whom", "today", "history", "yesterday"])
        || says_any(toks, &["so far today", "did we do", "have we done", "did you do", "who did"])
    {
        Question::History(m.clone())
    } else if says(toks, &["heavy", "weigh", "weighs", "weight", "mass", "kg", "kilos", "pounds"]) {
        Question::About(m.clone(), Aspect::Mass)
    } else if says(toks, &["big", "size", "large", "dimensions", "wide", "width", "tall", "height", "thick", "thickness"])
        || (element && says(toks, &["long", "length"]))
    {
        Question::About(m.clone(), Aspect::Size)
    } else if says(toks, &["where"]) && element {
        Question::Where(m.clone())
    } else if says(toks, &["doing", "busy", "status", "working", "plan", "next"]) || says_any(toks, &["are you", "is the robot"]) {
        Question::Robots
    } else if says(toks, &["done", "installed", "finished", "complete", "completed", "up", "free"]) {
        // "Is 502 installed?", "is 604 free?": where it is says so.
        if named || element { Question::Where(m.clone()) } else { Question::Done }
    } else if element {
        Question::About(m.clone(), Aspect::Everything)
    } else {
        return None;
    };
    Some(q)
}

/// Reads a correction, if the words are one: "cancel that", "never mind",
/// "undo", "take it down", "again", "same for 503".
pub fn correction(toks: &[Token], m: &Mentions) -> Option<Correction> {
    // "Take 501 off the pallet and put it on 602" is an instruction.
    let elsewhere = !m.destinations.is_empty();
    if !elsewhere
        && (says(toks, &["undo", "uninstall", "unmount"])
            || says_any(toks, &["take it down", "take down", "take that down", "remove it"])
            || (says(toks, &["take"]) && says(toks, &["down"]))
            || (says(toks, &["remove"]) && !m.targets.is_empty()))
    {
        return Some(Correction::Undo(m.targets.first().cloned()));
    }
    if says_any(toks, &["never mind", "nevermind", "forget it", "forget that", "forget about it", "scratch that", "drop it", "drop that", "cancel that", "cancel it", "cancel this", "leave it"])
        && !elsewhere
        && m.targets.is_empty()
    {
        return Some(Correction::Drop);
    }
    if toks.len() == 1 && toks[0].text == "cancel" {
        return Some(Correction::Drop);
    }
    if says(toks, &["again", "retry"])
        || says_any(toks, &["same for", "same with", "same thing for", "same thing with", "one more time", "same again"])
    {
        return Some(Correction::Again(m.clone()));
    }
    None
}
