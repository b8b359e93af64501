//! The robot's own sentences, from `prompts/replies.toml`: what it says to confirm,
//! to refuse, to ask. The guard's answers use these whatever backend is in use.

use serde::Deserialize;

#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Replies {
    pub confirm: String,
    pub okay: String,
    pub empty: String,
    pub nothing_to_confirm: String,
    pub ask_change: String,
    pub reject: String,
    pub clarify: String,
    pub suggest_pair: String,
    pub suggest_destinations: String,
    pub suggest_targets: String,
    pub not_understood: String,
    /// Said when the language model's answer can't be read (no proposal, and
    /// not a plain question): the model's own text is never passed on then.
    #[serde(default = "default_unreadable")]
    pub unreadable: String,
    pub approved: String,
    pub busy: String,
}

fn default_unreadable() -> String {
    "I couldn't make sense of the language model's answer, so nothing was changed. Could you say it again?".into()
}

/// The sentences shipped in `prompts/replies.toml`.
pub const DEFAULT_REPLIES_TOML: &str = include_str!("../../../prompts/replies.toml");

impl Default for Replies {
    fn default() -> Self {
        toml::from_str(DEFAULT_REPLIES_TOML).expect("prompts/replies.toml is valid (tested)")
    }
}

impl Replies {
    pub fn from_toml(text: &str) -> Result<Replies, toml::de::Error> {
        toml::from_str(text)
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

/// "stud 602, stud 604 or stud 608".
pub fn list(noun: &str, ids: &[cobuild_task::ElementId]) -> String {
    let items: Vec<String> = ids.iter().map(|i| format!("{noun} {i}")).collect();
    match items.len() {
        0 => String::new(),
        1 => items[0].clone(),
        n => format!("{} or {}", items[..n - 1].join(", "), items[n - 1]),
    }
}
