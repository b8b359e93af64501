//! Saving the conversation with the journal, and exporting it as JSON lines or
//! Markdown (`cobuild transcript`).

use cobuild_task::{Journal, JournalError, JournalMessage};
use serde_json::json;

use crate::conversation::{ChatMessage, Conversation, Verdict};

fn verdict(v: &Verdict) -> serde_json::Value {
    match v {
        Verdict::Confirm {
            target,
            destination,
        } => json!({"verdict": "confirm", "target": target, "destination": destination}),
        Verdict::Okay => json!({"verdict": "okay"}),
        Verdict::Reject(k) => json!({"verdict": "reject", "reason": k.as_str()}),
        Verdict::RejectStep { step, kind } => json!({"verdict": "reject", "reason": kind.as_str(), "step": step + 1}),
        Verdict::Clarify => json!({"verdict": "clarify"}),
        Verdict::Answer { shown } => json!({"verdict": "answer", "shown": shown}),
        Verdict::ConfirmSequence { steps } => json!({
            "verdict": "confirm_sequence",
            "steps": steps.iter().map(|t| [t.target.as_str(), t.destination.as_str()]).collect::<Vec<_>>(),
        }),
    }
}

fn meta(m: &ChatMessage) -> String {
    let mut v = json!({});
    if !m.selections.is_empty() {
        v["selections"] = m
            .selections
            .iter()
            .map(|s| json!({"id": s.element_id, "role": s.role}))
            .collect::<Vec<_>>()
            .into();
    }
    if let Some(verd) = &m.verdict {
        v["turn"] = verdict(verd);
    }
    v.to_string()
}

impl Conversation {
    /// Appends to the journal every message not saved yet; returns how many.
    pub fn save_to(&mut self, journal: &mut Journal) -> Result<usize, JournalError> {
        let lines = self.take_unsaved();
        for l in &lines {
            journal.append_message(l.at_ms, &l.speaker, &l.text, &l.meta)?;
        }
        Ok(lines.len())
    }

    /// Messages not handed to a journal yet.
    pub fn has_unsaved(&self) -> bool {
        self.saved_messages < self.messages().len()
    }

    /// The messages not handed to a journal yet, as journal lines; they count
    /// as saved from now on.
    pub fn take_unsaved(&mut self) -> Vec<cobuild_session::TranscriptLine> {
        let lines = self.messages()[self.saved_messages..]
            .iter()
            .map(|m| cobuild_session::TranscriptLine {
                at_ms: m.at_ms as i64,
                speaker: m.speaker.as_str().to_string(),
                text: m.text.clone(),
                meta: meta(m),
            })
            .collect();
        self.saved_messages = self.messages().len();
        lines
    }
}

/// One JSON object a line: `{"at_ms", "speaker", "text", "meta"}`.
pub fn to_jsonl(messages: &[JournalMessage]) -> String {
    let mut out = String::new();
    for m in messages {
        let meta: serde_json::Value = serde_json::from_str(&m.meta).unwrap_or(json!({}));
        out.push_str(
            &json!({"at_ms": m.at_ms, "speaker": m.speaker, "text": m.text, "meta": meta})
                .to_string(),
        );
        out.push('\n');
    }
    out
}

/// A readable transcript.
pub fn to_markdown(site: &str, messages: &[JournalMessage]) -> String {
    let mut out = format!("# Cobuild conversation — site {site}\n\n");
    for m in messages {
        let secs = m.at_ms / 1000;
        let (h, mi, s) = ((secs / 3600) % 24, (secs / 60) % 60, secs % 60);
        let who = if m.speaker == "worker" {
            "**Worker**"
        } else {
            "**Robot**"
        };
        // Quote every line so a message can't break the document's structure.
        let text = m.text.lines().collect::<Vec<_>>().join("\n> ");
        out.push_str(&format!("{who} ({h:02}:{mi:02}:{s:02} UTC)\n> {text}\n\n"));
    }
    out
}
