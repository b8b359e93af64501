//! References to elements that are not IDs: "the leftmost area", "second from the
//! right", "the 4 by 4 panel", "the small one". Parsed from plain words here and
//! resolved against a [`Site`](crate::Site) by `Site::resolve_ordinal` and
//! `Site::resolve_size`.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
}

/// The `n`-th area counted from a side, 1-based: leftmost is `{Left, 1}`, second
/// rightmost is `{Right, 2}`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Ordinal {
    pub from: Side,
    pub n: usize,
}

/// A panel named by its size.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SizeRef {
    /// A size class as the site names it, e.g. `"4x4"`.
    Class(String),
    /// "the small panel".
    Smallest,
    /// "the big panel".
    Largest,
}

const ORDINAL_WORDS: &[(&str, usize)] = &[
    ("first", 1),
    ("1st", 1),
    ("second", 2),
    ("2nd", 2),
    ("third", 3),
    ("3rd", 3),
    ("fourth", 4),
    ("4th", 4),
    ("fifth", 5),
    ("5th", 5),
    ("sixth", 6),
    ("6th", 6),
    ("seventh", 7),
    ("7th", 7),
    ("eighth", 8),
    ("8th", 8),
    ("ninth", 9),
    ("9th", 9),
    ("tenth", 10),
    ("10th", 10),
];

fn words(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '-'))
        .flat_map(|w| w.split('-'))
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect()
}

impl Ordinal {
    /// Finds an ordinal position in a phrase: "leftmost", "the far right",
    /// "second rightmost", "third from the left", "2nd from right", "last on
    /// the left"… `None` where the phrase names no side.
    pub fn parse(text: &str) -> Option<Ordinal> {
        let w = words(text);
        let mut found = None;
        for (i, word) in w.iter().enumerate() {
            let side = match word.as_str() {
                "leftmost" | "left" => Side::Left,
                "rightmost" | "right" => Side::Right,
                _ => continue,
            };
            // Look back up to four words for a count: "second rightmost", "third
            // area from the left", "the second one from the right".
            let lo = i.saturating_sub(5);
            let mut n = 1;
            for prev in w[lo..i].iter().rev() {
                if let Some(&(_, k)) = ORDINAL_WORDS.iter().find(|(s, _)| s == prev) {
                    n = k;
                    break;
                }
                if prev == "last" {
                    // "last on the left" is the leftmost.
                    break;
                }
            }
            found = Some(Ordinal { from: side, n });
            break;
        }
        found
    }
}

impl SizeRef {
    /// Finds a size in a phrase: "4x4", "4 by 4", "four by eight", "4 x 8",
    /// "4'x8'", "small", "smaller", "big", "large". `None` where there is none.
    pub fn parse(text: &str) -> Option<SizeRef> {
        let lower = text.to_lowercase().replace(['\'', '"', '′', '’'], "");
        let w = words(&lower.replace('×', " x "));
        let num = |s: &str| -> Option<u32> {
            match s {
                "one" => Some(1),
                "two" => Some(2),
                "three" => Some(3),
                "four" => Some(4),
                "five" => Some(5),
                "six" => Some(6),
                "seven" => Some(7),
                "eight" => Some(8),
                "nine" => Some(9),
                "ten" => Some(10),
                "twelve" => Some(12),
                _ => s.strip_suffix("ft").unwrap_or(s).parse().ok(),
            }
        };
        for (i, word) in w.iter().enumerate() {
            // "4x8" as one word.
            if let Some((a, b)) = word.split_once('x')
                && let (Some(a), Some(b)) = (num(a), num(b))
            {
                return Some(SizeRef::Class(format!("{a}x{b}")));
            }
            if (word == "by" || word == "x") && i > 0 && i + 1 < w.len() {
                let before = w[i - 1].as_str();
                let before = if before == "feet" || before == "foot" || before == "ft" {
                    w.get(i.wrapping_sub(2)).map(String::as_str).unwrap_or("")
                } else {
                    before
                };
                if let (Some(a), Some(b)) = (num(before), num(&w[i + 1])) {
                    return Some(SizeRef::Class(format!("{a}x{b}")));
                }
            }
        }
        for word in &w {
            match word.as_str() {
                "small" | "smaller" | "smallest" | "little" | "short" | "shorter" | "half" => {
                    return Some(SizeRef::Smallest);
                }
                "big" | "bigger" | "biggest" | "large" | "larger" | "largest" | "full" | "tall"
                | "taller" => {
                    return Some(SizeRef::Largest);
                }
                _ => {}
            }
        }
        None
    }
}
