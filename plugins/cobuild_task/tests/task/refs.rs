use cobuild_task::{Ordinal, Side, SizeRef};

#[test]
fn ordinals_in_workers_words() {
    let cases = [
        ("leftmost", Side::Left, 1),
        ("the far left", Side::Left, 1),
        ("the rightmost portion of the framing", Side::Right, 1),
        ("second rightmost position", Side::Right, 2),
        ("second leftmost", Side::Left, 2),
        ("third from the left", Side::Left, 3),
        ("the third area from the left", Side::Left, 3),
        ("2nd from right", Side::Right, 2),
        ("second-from-the-right", Side::Right, 2),
        ("the last one on the right", Side::Right, 1),
    ];
    for (text, from, n) in cases {
        assert_eq!(Ordinal::parse(text), Some(Ordinal { from, n }), "{text}");
    }
    assert_eq!(Ordinal::parse("stud 602"), None);
    assert_eq!(Ordinal::parse(""), None);
}

#[test]
fn sizes_in_workers_words() {
    let class = |s: &str| Some(SizeRef::Class(s.to_owned()));
    assert_eq!(SizeRef::parse("the 4 by 4 panel"), class("4x4"));
    assert_eq!(SizeRef::parse("the 4x8"), class("4x8"));
    assert_eq!(SizeRef::parse("a four by eight sheet"), class("4x8"));
    assert_eq!(SizeRef::parse("4 x 4"), class("4x4"));
    assert_eq!(SizeRef::parse("the 4'x8' board"), class("4x8"));
    assert_eq!(SizeRef::parse("4 feet by 4"), class("4x4"));
    assert_eq!(SizeRef::parse("4×4"), class("4x4"));
    assert_eq!(SizeRef::parse("the small one"), Some(SizeRef::Smallest));
    assert_eq!(SizeRef::parse("a big panel"), Some(SizeRef::Largest));
    assert_eq!(SizeRef::parse("panel 501"), None);
    assert_eq!(SizeRef::parse("by the way"), None);
}
