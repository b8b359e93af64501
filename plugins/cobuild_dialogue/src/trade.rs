//! The dialogue's part of a trade file (`cobuild_task::Trade`): its
//! sentences in each language and its prompt for the language model, checked
//! against the keys and templates only this crate knows, so that an app can
//! refuse a bad trade file when it loads it rather than mid-session.

use cobuild_task::{TaskState, Trade};

use crate::language::Language;

/// What is wrong with a trade's dialogue data: the part (`[replies]`,
/// `languages`, `prompt`) and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the trade's {part}: {message}")]
pub struct TradeProblem {
    pub part: &'static str,
    pub message: String,
}

/// Checks a trade on the site it names (`state`): its English sentences, each
/// other language's (a language the dialogue speaks, not English, which is
/// the trade's own), and that its prompt, if it has one, renders.
pub fn check(trade: &Trade, state: &TaskState) -> Result<(), TradeProblem> {
    let bad = |part, message| TradeProblem { part, message };
    Language::English
        .replies_for(trade)
        .map_err(|e| bad("[replies]", e.message().to_owned()))?;
    Language::English
        .composer_for(trade)
        .map_err(|e| bad("[composer]", e.message().to_owned()))?;
    for code in trade.languages.keys() {
        let language = Language::parse(code).filter(|l| *l != Language::English).ok_or_else(|| {
            bad(
                "languages",
                format!("[languages.{code}]: `{code}` is no other language the dialogue speaks (English is the trade's own)"),
            )
        })?;
        language
            .replies_for(trade)
            .map_err(|e| bad("languages", format!("[languages.{code}.replies]: {}", e.message())))?;
        language
            .composer_for(trade)
            .map_err(|e| bad("languages", format!("[languages.{code}.composer]: {}", e.message())))?;
    }
    if let Some(prompt) = &trade.prompt_text {
        crate::prompt::render_in(prompt, state, Language::English).map_err(|e| bad("prompt", e.to_string()))?;
    }
    Ok(())
}
