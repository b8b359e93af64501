//! The system prompt, rendered from `prompts/drywall.md` (a minijinja template)
//! with the imported site and the task history — never typed by hand. Element
//! names are data: they go in JSON-quoted, and nothing in them is obeyed (the
//! guard has the last word whatever the model makes of them).

use cobuild_task::TaskState;

use crate::language::Language;
use minijinja::{Environment, context};
use serde::Serialize;

/// The template shipped in `prompts/drywall.md`.
pub const DEFAULT_PROMPT: &str = include_str!("../../../prompts/drywall.md");

const FOOT: f64 = 0.3048;

#[derive(Serialize)]
struct TargetView {
    id: String,
    size: String,
    name: String,
    width_ft: String,
    height_ft: String,
    installed_at: Option<String>,
}

#[derive(Serialize)]
struct DestinationView {
    id: String,
    area: Option<String>,
    accepts: Vec<String>,
    occupied_by: Option<String>,
}

#[derive(Serialize)]
struct HistoryView {
    target: String,
    destination: String,
}

fn feet(m: f64) -> String {
    let f = m / FOOT;
    if (f - f.round()).abs() < 0.01 {
        format!("{}", f.round() as i64)
    } else {
        format!("{f:.1}")
    }
}

/// Renders a prompt template for the current state, the worker speaking English.
pub fn render(template: &str, state: &TaskState) -> Result<String, minijinja::Error> {
    render_in(template, state, Language::English)
}

/// Renders a prompt template for the current state; `language` (its English
/// name, "Spanish") is the one the worker speaks.
pub fn render_in(template: &str, state: &TaskState, language: Language) -> Result<String, minijinja::Error> {
    let site = state.site();
    let targets: Vec<TargetView> = site
        .targets()
        .iter()
        .map(|t| TargetView {
            id: t.id.to_string(),
            size: t.size.clone(),
            name: t.name.clone(),
            width_ft: feet(t.dimensions[0]),
            height_ft: feet(t.dimensions[1]),
            installed_at: state.installed_at(t.id.as_str()).map(|d| d.to_string()),
        })
        .collect();
    let destinations: Vec<DestinationView> = site
        .destinations()
        .iter()
        .map(|d| DestinationView {
            id: d.id.to_string(),
            area: d.area.clone(),
            accepts: d.accepts.clone(),
            occupied_by: state.occupant(d.id.as_str()).map(|t| t.to_string()),
        })
        .collect();
    let history: Vec<HistoryView> = state
        .installed()
        .map(|t| HistoryView {
            target: t.target.to_string(),
            destination: t.destination.to_string(),
        })
        .collect();
    let mut env = Environment::new();
    env.add_template("prompt", template)?;
    env.get_template("prompt")?
        .render(context! { site => site.name(), targets, destinations, history, language => language.name() })
}
