//! The message composer: joins what the worker said with what was pointed at,
//! the way the paper does — `install this here (the ID of the target panel is
//! 501) (the destination is the center of stud 602)`. The sentence templates come
//! from `prompts/composer.toml`; the worker may still edit the result before Send.

use cobuild_task::{ElementId, Role};
use serde::Deserialize;

/// Something pointed at, with the role its element plays.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    pub element_id: ElementId,
    pub role: Role,
}

impl Selection {
    pub fn new(id: impl Into<ElementId>, role: Role) -> Self {
        Selection {
            element_id: id.into(),
            role,
        }
    }

    /// The selections an ID list stands for, with roles from `site` (what
    /// the pointer plugin sends carries the role already).
    pub fn of_ids(site: &cobuild_task::Site, ids: &[&str]) -> Vec<Selection> {
        ids.iter()
            .map(|id| Selection::new(*id, site.role_of(id).unwrap_or(Role::Target)))
            .collect()
    }
}

/// The composer's sentence templates; `{id}` is replaced by the element's ID.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Composer {
    pub target: String,
    pub destination: String,
    /// A robot pointed at, on a site with several: `{id}` is its name.
    #[serde(default = "robot_template")]
    pub robot: String,
}

fn robot_template() -> String {
    "(the robot is {id})".into()
}

/// The templates shipped in `prompts/composer.toml`.
pub const DEFAULT_COMPOSER_TOML: &str = include_str!("../../../prompts/composer.toml");

impl Default for Composer {
    fn default() -> Self {
        toml::from_str(DEFAULT_COMPOSER_TOML).expect("prompts/composer.toml is valid (tested)")
    }
}

impl Composer {
    pub fn from_toml(text: &str) -> Result<Composer, toml::de::Error> {
        toml::from_str(text)
    }

    /// The message that goes to the dialogue: the words, then one sentence per
    /// selection, in the order they were pointed at.
    pub fn compose(&self, said: &str, selections: &[Selection]) -> String {
        let mut out = said.trim().to_owned();
        for s in selections {
            let template = match s.role {
                Role::Target => &self.target,
                Role::Destination => &self.destination,
                Role::Robot => &self.robot,
            };
            if !out.is_empty() {
                out.push(' ');
            }
            out.push_str(&template.replace("{id}", s.element_id.as_str()));
        }
        out
    }

    /// Reads back the selections a composed message carries (for messages the
    /// worker edited, or that came from a transcript file): every template
    /// occurrence with its ID. Returns the words without them, and the selections.
    pub fn decompose(&self, message: &str) -> (String, Vec<Selection>) {
        let mut rest = message.to_owned();
        let mut found: Vec<(usize, Selection)> = Vec::new();
        for (template, role) in [
            (&self.target, Role::Target),
            (&self.destination, Role::Destination),
            (&self.robot, Role::Robot),
        ] {
            let Some((pre, post)) = template.split_once("{id}") else {
                continue;
            };
            let mut from = 0;
            while let Some(p) = rest[from..].find(pre) {
                let start = from + p;
                let id_start = start + pre.len();
                let Some(q) = rest[id_start..].find(post) else {
                    break;
                };
                let id = rest[id_start..id_start + q].trim();
                if id.is_empty() || id.contains(char::is_whitespace) {
                    from = id_start;
                    continue;
                }
                found.push((start, Selection::new(id, role)));
                let end = id_start + q + post.len();
                rest.replace_range(start..end, &" ".repeat(end - start));
                from = end;
            }
        }
        found.sort_by_key(|(at, _)| *at);
        let words = rest.split_whitespace().collect::<Vec<_>>().join(" ");
        (words, found.into_iter().map(|(_, s)| s).collect())
    }
}
