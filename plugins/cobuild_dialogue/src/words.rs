//! Turning what a worker said (or what a speech recogniser heard) into tokens the
//! engine can read: lower case, punctuation off, numbers said as words made digits
//! ("five oh one" → `501`, "six hundred and two" → `602`), contractions opened.

/// One word of the normalised text, with its numeric value where it is a number.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Token {
    pub text: String,
    /// The digits of a number ("501"), kept as text: IDs may have leading zeros.
    pub number: Option<String>,
}

fn digit_word(w: &str) -> Option<char> {
    Some(match w {
        "zero" | "oh" | "o" => '0',
        "one" => '1',
        "two" => '2',
        "three" => '3',
        "four" => '4',
        "five" => '5',
        "six" => '6',
        "seven" => '7',
        "eight" => '8',
        "nine" => '9',
        _ => return None,
    })
}

fn teen_or_ten(w: &str) -> Option<u32> {
    Some(match w {
        "ten" => 10,
        "eleven" => 11,
        "twelve" => 12,
        "thirteen" => 13,
        "fourteen" => 14,
        "fifteen" => 15,
        "sixteen" => 16,
        "seventeen" => 17,
        "eighteen" => 18,
        "nineteen" => 19,
        "twenty" => 20,
        "thirty" => 30,
        "forty" => 40,
        "fifty" => 50,
        "sixty" => 60,
        "seventy" => 70,
        "eighty" => 80,
        "ninety" => 90,
        _ => return None,
    })
}

/// Splits and cleans a message into raw lower-case words.
fn raw_words(text: &str) -> Vec<String> {
    let lower = text.to_lowercase().replace(['’', '‘'], "'");
    let mut out = Vec::new();
    for w in lower.split(|c: char| c.is_whitespace() || ",.;:!?()[]{}\"/".contains(c)) {
        let w = w.trim_matches(|c: char| c == '\'' || c == '-');
        if w.is_empty() {
            continue;
        }
        // Open the contractions that matter: "it's" → "it is", "don't" → "do not".
        let expanded: &[&str] = match w {
            "it's" | "its" => &["it", "is"],
            "that's" | "thats" => &["that", "is"],
            "what's" => &["what", "is"],
            "where's" | "wheres" => &["where", "is"],
            "who's" => &["who", "is"],
            "how's" => &["how", "is"],
            "don't" | "dont" => &["do", "not"],
            "isn't" | "isnt" => &["is", "not"],
            "doesn't" => &["does", "not"],
            "can't" | "cant" => &["can", "not"],
            "i'm" => &["i", "am"],
            "let's" => &["let", "us"],
            "you're" => &["you", "are"],
            "wasn't" => &["was", "not"],
            _ => &[],
        };
        if !expanded.is_empty() {
            out.extend(expanded.iter().map(|s| s.to_string()));
            continue;
        }
        // "five-oh-one", "4x8" stays one word; hyphenated number words split.
        if w.contains('-')
            && w.split('-')
                .all(|p| digit_word(p).is_some() || teen_or_ten(p).is_some())
        {
            out.extend(w.split('-').map(str::to_owned));
            continue;
        }
        // "#501", "no.501"
        let w = w.trim_start_matches('#');
        out.push(w.to_owned());
    }
    out
}

/// Normalises a message into tokens, joining numbers said as words.
pub fn tokens(text: &str) -> Vec<Token> {
    let words = raw_words(text);
    let mut out: Vec<Token> = Vec::with_capacity(words.len());
    let mut i = 0;
    while i < words.len() {
        if let Some((digits, used)) = spoken_number(&words[i..]) {
            out.push(Token {
                text: digits.clone(),
                number: Some(digits),
            });
            i += used;
            continue;
        }
        let w = &words[i];
        // Digits as written, with ordinal suffixes left alone ("2nd" is not 2).
        let number = if w.chars().all(|c| c.is_ascii_digit()) {
            Some(w.clone())
        } else {
            None
        };
        out.push(Token {
            text: w.clone(),
            number,
        });
        i += 1;
    }
    out
}

/// A number said as words at the start of `words`: digit by digit ("five oh
/// one", "six zero two"), or with "hundred" ("five hundred and four", "six
/// hundred twelve"). A lone digit word counts too ("panel five"), but "o" and
/// "oh" only inside a number. Returns the digits and how many words it used.
fn spoken_number(words: &[String]) -> Option<(String, usize)> {
    let first = words.first()?;
    if first == "o" || first == "oh" {
        return None;
    }
    // A digit written as such may start a spoken run: "5 oh 1".
    let lead = if first.len() == 1 {
        first.chars().next().filter(char::is_ascii_digit)
    } else {
        None
    };
    let lead = lead.or_else(|| digit_word(first));
    if let Some(d0) = lead {
        // "five hundred (and) ..."
        if words.get(1).is_some_and(|w| w == "hundred") {
            let mut used = 2;
            let mut rest = 0u32;
            if words.get(used).is_some_and(|w| w == "and") {
                used += 1;
            }
            if let Some(v) = words.get(used).and_then(|w| teen_or_ten(w)) {
                rest = v;
                used += 1;
                if v >= 20
                    && v % 10 == 0
                    && let Some(d) = words
                        .get(used)
                        .and_then(|w| digit_word(w))
                        .filter(|d| *d != '0')
                {
                    rest += d.to_digit(10).unwrap();
                    used += 1;
                }
            } else if let Some(d) = words
                .get(used)
                .and_then(|w| digit_word(w))
                .filter(|_| !words.get(used).is_some_and(|w| w == "o" || w == "oh"))
            {
                rest = d.to_digit(10).unwrap();
                used += 1;
            } else if let Some(v) = words
                .get(used)
                .filter(|w| (1..=2).contains(&w.len()) && w.chars().all(|c| c.is_ascii_digit()))
                .and_then(|w| w.parse::<u32>().ok())
            {
                // A recogniser's half-written form: "5 hundred and 3".
                rest = v;
                used += 1;
            } else if used == 3 {
                // "five hundred and" + something else: don't eat the "and".
                used = 2;
            }
            let n = d0.to_digit(10).unwrap() * 100 + rest;
            return Some((n.to_string(), used));
        }
        let mut digits = String::from(d0);
        let mut used = 1;
        while let Some(w) = words.get(used) {
            if let Some(d) = digit_word(w) {
                digits.push(d);
                used += 1;
            } else if let Some(v) = teen_or_ten(w) {
                // "six twelve" → 612
                digits.push_str(&v.to_string());
                used += 1;
                break;
            } else if w.len() == 1 && w.chars().all(|c| c.is_ascii_digit()) && used < 3 {
                digits.push_str(w);
                used += 1;
            } else {
                break;
            }
        }
        // A written single digit alone stays what it was (handled by the caller),
        // and a lone "one" is a pronoun ("this one", "the small one").
        if used == 1 && (digit_word(first).is_none() || first == "one") {
            return None;
        }
        return Some((digits, used));
    }
    None
}

/// True if the words contain this phrase (whole words, in order, adjacent).
pub fn has_phrase(tokens: &[Token], phrase: &str) -> bool {
    let p: Vec<&str> = phrase.split_whitespace().collect();
    !p.is_empty()
        && tokens
            .windows(p.len())
            .any(|w| w.iter().zip(&p).all(|(t, p)| t.text == *p))
}

/// The words back as one string (for the `cobuild_task` phrase parsers).
pub fn join(tokens: &[Token]) -> String {
    tokens
        .iter()
        .map(|t| t.text.as_str())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Whether any of `words` is one of the tokens.
pub(crate) fn says(toks: &[Token], words: &[&str]) -> bool {
    toks.iter().any(|t| words.contains(&t.text.as_str()))
}

/// Whether any of `phrases` is in the tokens, word for word.
pub(crate) fn says_any(toks: &[Token], phrases: &[&str]) -> bool {
    phrases.iter().any(|p| has_phrase(toks, p))
}
