use cobuild_dialogue::composer::{Composer, Selection};
use cobuild_task::Role;

#[test]
fn speech_and_selections_are_joined_as_in_the_paper() {
    let c = Composer::default();
    let msg = c.compose(
        "install this here",
        &[
            Selection::new("501", Role::Target),
            Selection::new("602", Role::Destination),
        ],
    );
    assert_eq!(
        msg,
        "install this here (the ID of the target panel is 501) (the destination is the center of stud 602)"
    );
    assert_eq!(c.compose("  yes ", &[]), "yes");
    assert_eq!(
        c.compose("", &[Selection::new("504", Role::Target)]),
        "(the ID of the target panel is 504)"
    );
}

#[test]
fn a_composed_message_reads_back_into_words_and_selections() {
    let c = Composer::default();
    let sel = [
        Selection::new("602", Role::Destination),
        Selection::new("501", Role::Target),
    ];
    let msg = c.compose("put this there", &sel);
    let (words, back) = c.decompose(&msg);
    assert_eq!(words, "put this there");
    assert_eq!(back, sel);
    let (words, back) = c.decompose("no selections here");
    assert_eq!((words.as_str(), back.len()), ("no selections here", 0));
}

#[test]
fn templates_come_from_prompts_and_can_be_replaced() {
    let custom =
        Composer::from_toml("target = \"[panel {id}]\"\ndestination = \"[stud {id}]\"\n").unwrap();
    assert_eq!(
        custom.compose("go", &[Selection::new("7", Role::Target)]),
        "go [panel 7]"
    );
    assert!(Composer::from_toml("target = 1").is_err());
}
