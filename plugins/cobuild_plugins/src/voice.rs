//! What whisper is told about a site: a prompt in the trade's words and the
//! IDs a worker may say, so "panel five oh one" comes out as `501`.

use cobuild_task::Site;
use cobuild_voice::VoicePrompt;
use cobuild_voice::recognizer;

/// The initial prompt's lead, in the trade's words (the site's IDs follow).
pub const PROMPT_LEAD: &str = "Install the drywall panel on the stud.";

/// The prompt ([`PROMPT_LEAD`], then "Panel 501, …, stud 602, …") and the IDs
/// a worker may say.
pub fn site_prompt(site: &Site) -> VoicePrompt {
    let targets = site.targets().iter().map(|t| ("panel", t.id.as_str()));
    let destinations = site.destinations().iter().map(|d| ("stud", d.id.as_str()));
    let ids = site
        .targets()
        .iter()
        .map(|t| t.id.as_str().to_owned())
        .chain(site.destinations().iter().map(|d| d.id.as_str().to_owned()))
        .collect();
    VoicePrompt {
        text: recognizer::site_prompt(PROMPT_LEAD, targets.chain(destinations)),
        ids,
    }
}
