//! What the panel says, as plain text: the bubbles, the time bar, the
//! sequence's line, the talk control's line, the hover label.

use super::*;

/// One bubble of the message area.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bubble {
    pub speaker: Speaker,
    pub text: String,
    /// Still coming in (or "thinking…").
    pub live: bool,
}

/// The message area's bubbles: the conversation, then the reply being made.
pub fn bubbles(d: &Dialogue) -> Vec<Bubble> {
    let mut out: Vec<Bubble> = d
        .messages
        .iter()
        .map(|m| Bubble {
            speaker: m.speaker,
            text: m.text.clone(),
            live: false,
        })
        .collect();
    if d.thinking() {
        let text = match d.streaming.as_deref() {
            Some(s) if !s.is_empty() => s.to_owned(),
            _ => "thinking…".to_owned(),
        };
        out.push(Bubble {
            speaker: Speaker::Robot,
            text,
            live: true,
        });
    }
    out
}

fn clock(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
    } else {
        format!("{:02}:{:02}", s / 60, s % 60)
    }
}

/// The step of an approved sequence: "Step 2 of 3: panel 503 → stud 608",
/// and "stopped" while it waits for resume, skip or cancel; `None` for a
/// sequence not approved yet (its list is in the chat) or none.
pub fn sequence_line(sequence: Option<&cobuild_dialogue::sequence::Sequence>, trade: &cobuild_task::Trade) -> Option<String> {
    let s = sequence.filter(|s| s.approved)?;
    let t = s.current()?;
    let line = format!(
        "Step {} of {}: {} {} → {} {}",
        s.at + 1,
        s.steps.len(),
        trade.target.noun,
        t.target,
        trade.destination.noun,
        t.destination
    );
    Some(if s.paused { format!("{line} — stopped: say resume, skip or cancel") } else { line })
}

/// The time bar: "Session 03:12 · Task 00:41" (no task: "Task —").
pub fn time_bar(session: Duration, task: Option<Duration>) -> String {
    format!(
        "Session {} · Task {}",
        clock(session),
        task.map(clock).unwrap_or_else(|| "—".into())
    )
}

/// The label beside the mouse over a pointable element: its ID, role and name
/// ("panel 501 · Drywall panel 501"), in the trade's nouns.
pub fn hover_label_text(p: &cobuild_pointer::Pointable, name: Option<&str>, trade: &cobuild_task::Trade) -> String {
    let head = format!("{} {}", trade.noun(p.role), p.id);
    match name {
        Some(n) if !n.is_empty() && n != p.id => format!("{head} · {n}"),
        _ => head,
    }
}

/// The talk control's line: what the voice input is doing, and the level meter
/// (0..1) while listening.
pub fn voice_line(status: Option<&VoiceStatus>, talk_key: KeyCode) -> (String, Option<f32>, bool) {
    let key = format!("{talk_key:?}");
    match status {
        None => ("voice off".into(), None, false),
        Some(VoiceStatus::Unavailable(why)) => (format!("voice unavailable: {why}"), None, false),
        // What is said while the model loads is kept and transcribed after.
        Some(VoiceStatus::Loading) => ("loading the speech model…".into(), None, true),
        Some(VoiceStatus::Idle) => (format!("hold Talk or {key} to speak"), None, true),
        Some(VoiceStatus::Listening { level }) => {
            ("listening…".into(), Some(level.clamp(0.0, 1.0)), true)
        }
        Some(VoiceStatus::Transcribing) => ("transcribing…".into(), None, true),
        Some(VoiceStatus::Paused(why)) => (format!("voice paused: {why}"), None, false),
    }
}
