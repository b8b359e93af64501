use cobuild_dialogue::words::tokens;

fn numbers(text: &str) -> Vec<String> {
    tokens(text).into_iter().filter_map(|t| t.number).collect()
}

#[test]
fn numbers_said_as_words_become_digits() {
    assert_eq!(
        numbers("panel five oh one to stud six oh two"),
        ["501", "602"]
    );
    assert_eq!(numbers("five zero four"), ["504"]);
    assert_eq!(
        numbers("five hundred and one, six hundred twelve"),
        ["501", "612"]
    );
    assert_eq!(numbers("six hundred"), ["600"]);
    // How whisper writes a British "five hundred and three".
    assert_eq!(numbers("panel 5 hundred and 3 on stud 6 hundred and 12"), ["503", "612"]);
    assert_eq!(numbers("five-oh-three"), ["503"]);
    assert_eq!(numbers("panel 5 oh 1"), ["501"]);
    assert_eq!(numbers("Panel #502."), ["502"]);
    assert_eq!(numbers("six twelve"), ["612"]);
}

#[test]
fn words_that_only_look_like_numbers_stay_words() {
    assert!(
        numbers("put this one there").is_empty(),
        "a lone 'one' is a pronoun"
    );
    assert!(numbers("oh, okay").is_empty());
    assert!(numbers("the 2nd area").is_empty());
    assert_eq!(numbers("panel five"), ["5"]);
}

#[test]
fn contractions_and_case_are_normalised() {
    let t: Vec<String> = tokens("It's CORRECT, don't worry")
        .into_iter()
        .map(|t| t.text)
        .collect();
    assert_eq!(t, ["it", "is", "correct", "do", "not", "worry"]);
    let t: Vec<String> = tokens("that’s right!")
        .into_iter()
        .map(|t| t.text)
        .collect();
    assert_eq!(t, ["that", "is", "right"]);
}
