//! Which of the site's robots the worker named ("robot two, install 503 on
//! 608"): by its name as written ("robot2", "east-arm"), or, for a name that
//! ends in a number, with the number said apart ("robot 2", "robot two",
//! "robot dos" once the lexicon has made it English). The naming is taken
//! out of the words before the engine reads the task in them, so its number
//! is never read as an element's ID.

use cobuild_task::SiteRobot;

use crate::words::{Token, join, tokens};

/// The robot of `robots` that `text` (English, as the lexicon gives it)
/// names, and the text without the naming; `None` where it names none. A
/// robot said by number that the site lacks ("robot three") comes back as
/// said ("robot3"), for the guard to refuse: its number is no element.
pub fn named_robot(text: &str, robots: &[SiteRobot]) -> Option<(String, String)> {
    if robots.is_empty() {
        return None;
    }
    let toks = tokens(text);
    let rest = |at: usize, n: usize| {
        let rest: Vec<Token> = toks[..at].iter().chain(&toks[at + n..]).cloned().collect();
        join(&rest)
    };
    // "robot 2", "robot two", "robot2".
    for (at, t) in toks.iter().enumerate() {
        let (said, n) = match (t.text.strip_prefix("robot"), toks.get(at + 1)) {
            (Some(""), Some(Token { number: Some(d), .. })) => (format!("robot{d}"), 2),
            // A lone "one" stays a word in the tokens ("this one").
            (Some(""), Some(Token { text, .. })) if text == "one" => ("robot1".to_owned(), 2),
            (Some(d), _) if !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()) => (t.text.clone(), 1),
            _ => continue,
        };
        let name = robots
            .iter()
            .find(|r| spoken_forms(&r.name).iter().any(|f| f.concat() == said))
            .map_or(said, |r| r.name.clone());
        return Some((name, rest(at, n)));
    }
    for robot in robots {
        for pattern in spoken_forms(&robot.name) {
            let n = pattern.len();
            if let Some(at) = toks.windows(n).position(|w| w.iter().zip(&pattern).all(|(t, p)| t.text == *p)) {
                return Some((robot.name.clone(), rest(at, n)));
            }
        }
    }
    None
}

/// How a robot's name comes out of [`tokens`]: as its own words, and, where
/// it ends in a number, with the number as a word of its own.
fn spoken_forms(name: &str) -> Vec<Vec<String>> {
    let whole: Vec<String> = tokens(name).into_iter().map(|t| t.text).collect();
    let mut out = vec![whole];
    let lower = name.to_lowercase();
    let stem = lower.trim_end_matches(|c: char| c.is_ascii_digit());
    let digits = &lower[stem.len()..];
    if !digits.is_empty() && !stem.trim_end_matches(['-', '_', ' ']).is_empty() {
        let mut split: Vec<String> = tokens(stem).into_iter().map(|t| t.text).collect();
        split.push(digits.to_owned());
        if !out.contains(&split) {
            out.push(split);
        }
    }
    out.retain(|p| !p.is_empty());
    out
}
