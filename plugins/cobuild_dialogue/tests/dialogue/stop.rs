//! "Stop", the way a crew says it (`prompts/stop.toml`): which messages are
//! stops in each language, and what the conversation says and forgets to one.

use cobuild_dialogue::ApprovalState;
use cobuild_dialogue::conversation::{Conversation, Verdict};
use cobuild_dialogue::language::Language;
use cobuild_dialogue::stop::{StopWords, check_shipped};
use cobuild_task::{Site, TaskState};

#[test]
fn the_shipped_stop_words_are_read_for_every_language() {
    check_shipped().unwrap();
    for language in Language::ALL {
        assert!(!StopWords::of(language).words.is_empty(), "{language:?}");
    }
}

#[test]
fn a_message_that_begins_with_a_stop_word_is_a_stop_and_an_instruction_is_not() {
    let en = StopWords::of(Language::English);
    for said in [
        "stop",
        "Stop.",
        "STOP!",
        "stop stop stop",
        "stop the robot",
        "Stop it now, please",
        "hey robot, stop",
        "No, stop!",
        "wait",
        "Wait, not that one.",
        "wait wait",
        "hold on",
        "Hold on a second.",
        "halt",
        "freeze!",
        "whoa whoa",
        "okay, stop",
        "robot two, stop!",
        "robot 2 stop",
    ] {
        assert!(en.heard_in(said), "{said:?} is a stop");
    }
    for said in [
        "",
        "no",
        "yes",
        "install panel 501 on stud 602",
        "wait for the board to settle",
        "the stop on stud 602",
        "put the panel by the stop sign",
        "hold the panel at stud 606",
        "what should I wait for?",
        "stop at stud 602",
    ] {
        assert!(!en.heard_in(said), "{said:?} is not a stop");
    }
    let es = StopWords::of(Language::Spanish);
    for said in [
        "para",
        "¡Para, para!",
        "¡Alto!",
        "alto ahí",
        "Detente.",
        "deténgase",
        "espera, ese no",
        "oye robot, para ya",
        "No, ¡para!",
        "quieto",
        "stop",
        "vale, para",
        "robot dos, ¡para!",
    ] {
        assert!(es.heard_in(said), "{said:?} es una parada");
    }
    for said in [
        "no",
        "sí",
        "para el montante 606, el panel 502",
        "instala el panel 501 en el montante 602",
        "espera a que termine el otro",
    ] {
        assert!(!es.heard_in(said), "{said:?} no es una parada");
    }
    // Each language's own: Spanish "para" is not an English stop.
    assert!(!en.heard_in("para"));
}

/// A stop is answered by the conversation, never read as a task; a task
/// confirmed before it needs a new "yes" before Approve.
#[test]
fn a_stop_is_answered_and_takes_back_the_okay() {
    let state = TaskState::new(Site::drywall_lab());
    let mut c = Conversation::new(state.site());
    c.say(&state, "install panel 501 on stud 602", &[]);
    assert_eq!(c.say(&state, "yes", &[]).text, "OKAY!!!");
    assert!(c.approval().can_approve());
    let reply = c.say(&state, "Wait!", &[]).clone();
    assert_eq!(reply.text, "Stopping.");
    assert_eq!(reply.verdict, Some(Verdict::Clarify));
    assert!(!c.approval().can_approve(), "the okay is taken back: {:?}", c.approval());
    assert!(matches!(c.approval(), ApprovalState::Proposed { task } if task.target.as_str() == "501"));
    // The task is still the one under discussion: a new "yes" confirms it.
    assert_eq!(c.say(&state, "yes", &[]).text, "OKAY!!!");

    let mut es = Conversation::new(state.site()).with_language(Language::Spanish);
    assert_eq!(es.say(&state, "¡Para!", &[]).text, "Paro.");
    assert_ne!(es.say(&state, "para el montante 606, el panel 502", &[]).text, "Paro.");
}
