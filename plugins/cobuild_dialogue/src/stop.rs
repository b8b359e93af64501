//! "Stop", the way a crew says it: the words that stop every robot at once,
//! typed or spoken, in the worker's language (`prompts/stop.toml`).
//!
//! A message is a stop when, fillers aside ("hey robot, stop", "no, stop"), it
//! begins with one of the language's stop words and nothing but more stop words
//! and fillers follows it before the message, or its clause, ends: "stop", "Stop!",
//! "stop the robot", "wait, not that one", "¡para, para!". A word that is
//! neither ends it: "wait for the board", and Spanish "para el montante 606"
//! ("for stud 606"), are read as usual. The dialogue spots it as each message
//! arrives, before any answer ([`crate::Dialogue::hears_stop`]); the chat sends
//! a heard one on at once instead of leaving it in the input.

use std::collections::HashMap;
use std::sync::OnceLock;

use serde::Deserialize;

use crate::language::{Language, plain_words};

const STOP_TOML: &str = include_str!("../../../prompts/stop.toml");

/// One language's stop words and the words that may stand around them.
#[derive(Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopWords {
    /// Words and phrases that stop the robots.
    pub words: Vec<String>,
    /// What may stand before and after one: "hey", "robot", "now", "please".
    #[serde(default)]
    pub fillers: Vec<String>,
}

/// `prompts/stop.toml`, by language code.
fn shipped() -> &'static HashMap<String, StopWords> {
    static SHIPPED: OnceLock<HashMap<String, StopWords>> = OnceLock::new();
    SHIPPED.get_or_init(|| toml::from_str(STOP_TOML).expect("prompts/stop.toml is valid (tested)"))
}

/// The shipped file parsed, or what is wrong with it (for its test).
pub fn check_shipped() -> Result<(), String> {
    let parsed: HashMap<String, StopWords> = toml::from_str(STOP_TOML).map_err(|e| format!("prompts/stop.toml: {e}"))?;
    for language in Language::ALL {
        match parsed.get(language.code()) {
            Some(w) if !w.words.is_empty() => {}
            _ => return Err(format!("prompts/stop.toml: no stop words for [{}]", language.code())),
        }
    }
    Ok(())
}

impl StopWords {
    /// The shipped stop words of `language`.
    pub fn of(language: Language) -> StopWords {
        shipped().get(language.code()).cloned().unwrap_or_default()
    }

    /// Whether `said` is a stop (see the module's doc).
    pub fn heard_in(&self, said: &str) -> bool {
        let words: Vec<Vec<String>> = self.words.iter().map(|w| plain_words(w)).collect();
        let fillers: Vec<Vec<String>> = self.fillers.iter().map(|w| plain_words(w)).collect();
        // The longest phrase of `list` that `at` begins with, in words.
        let longest = |list: &[Vec<String>], at: &[String]| {
            list.iter().filter(|p| !p.is_empty() && at.starts_with(p)).map(Vec::len).max()
        };
        // Clause by clause ("no, stop!"): the first that has more than
        // fillers decides, and a break after the stop word ends it.
        for clause in said.split(|c: char| ".,;:!?¡¿…\n".contains(c)).map(plain_words) {
            let mut i = 0;
            let mut stopped = false;
            while i < clause.len() {
                let rest = &clause[i..];
                match (longest(&words, rest), longest(&fillers, rest)) {
                    // A stop word (before a filler of the same length).
                    (Some(n), f) if f.is_none_or(|f| n >= f) => {
                        stopped = true;
                        i += n;
                    }
                    (_, Some(n)) => i += n,
                    // A word that is neither: not a stop, whatever came before.
                    _ => return false,
                }
            }
            if stopped {
                return true;
            }
        }
        false
    }
}
