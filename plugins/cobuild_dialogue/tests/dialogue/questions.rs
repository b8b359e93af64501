//! A crew's questions, answered from the site's data (the task state, the
//! site model, the session's facts), and its corrections. An answer never
//! opens approval and never changes the task under discussion.

use cobuild_dialogue::ApprovalState;
use cobuild_dialogue::composer::Selection;
use cobuild_dialogue::conversation::{Conversation, Verdict};
use cobuild_dialogue::facts::{Doing, ElementFacts, HistoryEntry, HistoryKind, RobotActivity, SiteFacts};
use cobuild_dialogue::language::Language;
use cobuild_task::{RejectionKind, Task, TaskState};

use crate::conv;

fn task(t: &str, d: &str) -> Task {
    Task { target: t.into(), destination: d.into() }
}

/// A reply's words and what the scene shows with it (panics on another verdict).
fn answered(c: &mut Conversation, s: &TaskState, said: &str, pointed: &[&str]) -> (String, Vec<String>) {
    let selections = Selection::of_ids(s.site(), pointed);
    let r = c.say(s, said, &selections).clone();
    match r.verdict {
        Some(Verdict::Answer { shown }) => (r.text, shown.iter().map(|e| e.to_string()).collect()),
        other => panic!("{said:?}: not an answer: {other:?} {:?}", r.text),
    }
}

#[test]
fn each_kind_of_question_is_answered_from_the_site() {
    let (mut s, mut c) = conv();
    crate::done(&mut s, &mut c, &task("502", "604"));
    // (question, pointed at, facts the answer holds, elements shown)
    let cases: &[(&str, &[&str], &[&str], &[&str])] = &[
        ("what's left to install?", &[], &["3 panels left", "panel 501 (4x8)", "panel 503 (4x8)", "panel 504 (4x4)", "1 installed"], &[]),
        ("how many panels are left?", &[], &["3 panels left"], &[]),
        ("what is done?", &[], &["1 installed", "panel 502 on stud 604"], &[]),
        ("which panels fit on stud 606?", &[], &["Stud 606 takes 4x4 panels", "panel 504 (4x4)"], &[]),
        ("what fits here?", &["608"], &["Stud 608 takes 4x8", "panel 501 (4x8)", "panel 503 (4x8)"], &[]),
        ("where can panel 503 go?", &[], &["Panel 503 (4x8) fits on stud 602 and stud 608"], &[]),
        ("does 503 fit on 604?", &[], &["No:", "panel 502 is installed there"], &[]),
        ("does panel 504 fit on stud 606?", &[], &["Yes: panel 504 fits on stud 606"], &[]),
        ("where is panel 503?", &[], &["Panel 503 isn't installed yet", "m from stud"], &["503"]),
        ("where is panel 502?", &[], &["installed on stud 604"], &["502"]),
        ("where's this one?", &["504"], &["Panel 504 isn't installed"], &["504"]),
        ("where is stud 606?", &[], &["number 6 from the left of 9", "second rightmost area"], &["606"]),
        ("is 502 installed?", &[], &["installed on stud 604"], &["502"]),
        ("how heavy is panel 501?", &[], &["Panel 501 weighs about 24.5 kg", "worked out from its size"], &[]),
        ("how big is panel 504?", &[], &["4x4", "1.22 m × 1.22 m", "13 mm thick"], &[]),
        ("what is panel 501?", &[], &["Panel 501: 4x8", "24.5 kg"], &["501"]),
        ("tell me about stud 602", &[], &["Stud 602: takes 4x8 panels", "leftmost area"], &["602"]),
        ("who did what today?", &[], &["Installed so far: panel 502 on stud 604"], &[]),
        ("is stud 606 free?", &[], &["Stud 606 is number 6", "Nothing is installed on it yet."], &["606"]),
        ("what are the other robots doing?", &[], &["isn't joined to a site authority"], &[]),
        ("what are you doing?", &[], &["no task is approved"], &[]),
        ("how long will it take?", &[], &["no task is approved"], &[]),
    ];
    for (said, pointed, facts, shown) in cases {
        let (text, got) = answered(&mut c, &s, said, pointed);
        for f in *facts {
            assert!(text.contains(f), "{said:?}: no {f:?} in {text:?}");
        }
        assert_eq!(got, *shown, "{said:?}: {text:?}");
        assert!(!c.approval().can_approve(), "{said:?}");
    }
    // A question about nothing named, with nothing under discussion, asks which.
    let r = c.say(&s, "where is it?", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Clarify), "{}", r.text);
    assert!(r.text.contains("Which panel or stud do you mean?"), "{}", r.text);
    // An element the site lacks is said so.
    let r = c.say(&s, "how heavy is panel 599?", &[]).clone();
    assert!(r.text.contains("There is no panel 599"), "{}", r.text);
}

#[test]
fn an_answer_never_opens_approval_nor_changes_the_task_under_discussion() {
    let (s, mut c) = conv();
    c.say(&s, "panel 501 on stud 602", &[]);
    let proposed = c.approval().clone();
    assert!(matches!(proposed, ApprovalState::Proposed { .. }));
    // "It" is the panel under discussion.
    let (text, shown) = answered(&mut c, &s, "how heavy is it?", &[]);
    assert!(text.contains("Panel 501 weighs"), "{text}");
    assert!(shown.is_empty());
    let (text, shown) = answered(&mut c, &s, "where is it?", &[]);
    assert!(text.contains("Panel 501"), "{text}");
    assert_eq!(shown, ["501"]);
    assert_eq!(*c.approval(), proposed, "a question leaves the proposal as it was");
    assert_eq!(c.say(&s, "yes", &[]).text, "OKAY!!!");
    answered(&mut c, &s, "what's left?", &[]);
    answered(&mut c, &s, "which panels fit on stud 608?", &[]);
    assert!(c.approval().can_approve(), "nor takes the OKAY back");
    assert_eq!(c.approve(&s).unwrap(), task("501", "602"));
}

#[test]
fn questions_are_answered_while_the_robot_works_and_instructions_wait() {
    let (s, mut c) = conv();
    c.say(&s, "panel 501 on stud 602", &[]);
    c.say(&s, "yes", &[]);
    c.approve(&s).unwrap();
    c.started();
    let (text, _) = answered(&mut c, &s, "what are you doing?", &[]);
    assert!(text.contains("I'm on panel 501 on stud 602"), "{text}");
    let r = c.say(&s, "put 503 on 608", &[]).clone();
    assert!(r.text.contains("Let me finish that first"), "{}", r.text);
    assert!(matches!(c.approval(), ApprovalState::Executing { .. }));
}

#[test]
fn the_sessions_facts_answer_for_the_robots_the_journal_the_others_and_the_model() {
    let (mut s, mut c) = conv();
    crate::done(&mut s, &mut c, &task("502", "604"));
    let now = 1_800_000_000_000_i64;
    let facts = SiteFacts {
        robots: vec![
            RobotActivity {
                robot: "robot1".into(),
                doing: Doing::Moving { task: task("501", "602"), phase: Some("carry".into()), elapsed_s: 4.2, total_s: 12.6 },
            },
            RobotActivity { robot: "robot2".into(), doing: Doing::Planning(task("504", "606")) },
            RobotActivity { robot: "robot3".into(), doing: Doing::Idle },
        ],
        history: vec![
            HistoryEntry {
                at_ms: now - 30 * 3600 * 1000,
                kind: HistoryKind::Completed,
                task: task("503", "608"),
                worker: None,
                robot: None,
                detail: String::new(),
            },
            HistoryEntry {
                at_ms: now - 12 * 60 * 1000,
                kind: HistoryKind::Completed,
                task: task("502", "604"),
                worker: Some("ana".into()),
                robot: Some("robot2".into()),
                detail: String::new(),
            },
            HistoryEntry {
                at_ms: now - 3 * 60 * 1000,
                kind: HistoryKind::Interrupted,
                task: task("501", "602"),
                worker: None,
                robot: Some("robot1".into()),
                detail: String::new(),
            },
        ],
        others: Some(vec!["robot1 of bo: installing panel 503 on stud 608".into()]),
        elements: [(
            "501".to_string(),
            ElementFacts {
                class: "IfcPlate.SHEET".into(),
                name: Some("Gypsum board 501".into()),
                properties: vec![("Pset_PlateCommon.FireRating".into(), "EI 30".into())],
            },
        )]
        .into(),
        now_ms: now,
        journal_read: true,
        authority_unreachable: false,
    };
    let ask = |c: &mut Conversation, said: &str| {
        let r = c.say_knowing(&s, &facts, said, &[]).clone();
        assert!(matches!(r.verdict, Some(Verdict::Answer { .. })), "{said:?}: {:?}", r.verdict);
        r.text
    };
    let doing = ask(&mut c, "what are you doing?");
    for f in [
        "robot1 is on panel 501 on stud 602 (carry): 4 s of 13 s done, about 8 s left",
        "robot2 is planning panel 504 on stud 606",
        "robot3 is idle",
    ] {
        assert!(doing.contains(f), "{f:?} in {doing:?}");
    }
    assert_eq!(ask(&mut c, "how long will it take?"), doing);
    let today = ask(&mut c, "who did what today?");
    assert!(today.contains("panel 502 on stud 604 installed 12 min ago by robot2 for ana"), "{today}");
    assert!(today.contains("panel 501 on stud 602 stopped 3 min ago by robot1"), "{today}");
    assert!(!today.contains("503"), "yesterday's is not today's: {today}");
    let who = ask(&mut c, "who installed panel 502?");
    assert!(who.contains("502") && !who.contains("501"), "about 502 only: {who}");
    let others = ask(&mut c, "what are the others doing?");
    assert!(others.contains("robot1 of bo: installing panel 503 on stud 608"), "{others}");
    let about = ask(&mut c, "what is panel 501?");
    for f in ["IfcPlate.SHEET \"Gypsum board 501\" in the model", "Pset_PlateCommon.FireRating = EI 30"] {
        assert!(about.contains(f), "{f:?} in {about:?}");
    }
    // An approved sequence's steps to come are counted, and estimated at
    // the pace of the step under way (robot1's 12.6 s motion).
    c.say(&s, "503 on 608, then 504 on 606", &[]);
    c.say(&s, "yes", &[]);
    c.approve(&s).unwrap();
    let doing = ask(&mut c, "what are you doing?");
    assert!(doing.contains("After it, the sequence has 1 more to do."), "robot1's motion is not the step's: {doing}");
    let mut moving = facts.clone();
    moving.robots[0].doing = Doing::Moving { task: task("503", "608"), phase: None, elapsed_s: 1.0, total_s: 12.6 };
    let doing = c.say_knowing(&s, &moving, "what are you doing?", &[]).text.clone();
    assert!(doing.contains("After it, the sequence has 1 more to do, about 13 s more at this one's pace."), "{doing}");
    // A site authority joined but silent is told as such.
    let silent = SiteFacts { authority_unreachable: true, ..Default::default() };
    assert!(c.say_knowing(&s, &silent, "what are the others doing?", &[]).text.contains("isn't answering"));
}

#[test]
fn corrections_drop_the_task_refuse_an_undo_and_reuse_the_last_task() {
    let (mut s, mut c) = conv();
    // "Cancel that" drops the task under discussion: nothing to approve.
    c.say(&s, "panel 501 on stud 602", &[]);
    c.say(&s, "yes", &[]);
    let r = c.say(&s, "cancel that", &[]).clone();
    assert!(r.text.starts_with("Okay, dropped: panel 501 on stud 602."), "{}", r.text);
    assert_eq!(*c.approval(), ApprovalState::Idle);
    assert!(c.approve(&s).is_err());
    let r = c.say(&s, "where is it?", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Clarify), "the task is gone, and its panel with it: {}", r.text);
    assert!(c.say(&s, "never mind", &[]).text.contains("There is no task to drop"));
    // Nothing done yet: nothing to undo, nothing to do again.
    assert!(c.say(&s, "undo", &[]).text.contains("nothing to undo"));
    assert!(c.say(&s, "again", &[]).text.contains("no earlier task"));
    // "Undo" of an installed panel is refused with the reason, as a refusal
    // the worker can flag as an issue.
    c.say(&s, "panel 502 on stud 604", &[]);
    c.say(&s, "yes", &[]);
    let t = c.approve(&s).unwrap();
    c.started();
    crate::done(&mut s, &mut c, &t);
    let r = c.say(&s, "undo the last one", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::CantUndo)));
    assert!(r.text.contains("Panel 502 is installed on stud 604, and I don't take panels down"), "{}", r.text);
    assert!(r.text.contains("Press Flag (F10)"), "{}", r.text);
    assert!(c.say(&s, "take panel 503 down", &[]).text.contains("Panel 503 isn't installed"));
    assert!(c.say(&s, "undo panel 599", &[]).text.contains("There is no panel 599"));
    // Taking a panel off the pallet to put it somewhere is an instruction.
    let r = c.say(&s, "take 503 off the pallet and put it on 608", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Confirm { target: "503".into(), destination: "608".into() }), "{}", r.text);
    c.say(&s, "never mind", &[]);
    // "Same for 503": the new panel where the last went — taken, so the
    // guard refuses and offers what is free.
    let r = c.say(&s, "same for 503", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::AlreadyInstalled)), "{}", r.text);
    assert!(r.text.contains("panel 503 on stud 602"), "{}", r.text);
    // "Same for stud 608": the last panel there — installed, so refused too;
    // after a failure, "again" is the same task once more.
    let failed = task("503", "608");
    c.say(&s, "503 on 608", &[]);
    c.say(&s, "yes", &[]);
    c.approve(&s).unwrap();
    c.started();
    c.failed(&failed, "the gripper lost it");
    let r = c.say(&s, "again", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Confirm { target: "503".into(), destination: "608".into() }), "{}", r.text);
    // "Same for 504": panel 504 where 503 was to go — a 4x4 on a 4x8 stud.
    let r = c.say(&s, "no, same for 504", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::MismatchedPairing)), "{}", r.text);
    // A panel named, nothing proposed: "never mind" drops it too.
    c.say(&s, "panel 501", &[]);
    let r = c.say(&s, "never mind", &[]).clone();
    assert!(r.text.starts_with("Okay, dropped: panel 501."), "{}", r.text);
    assert!(c.say(&s, "where is it?", &[]).text.contains("Which panel or stud"));
}

#[test]
fn instructions_that_start_like_questions_stay_instructions() {
    let (s, mut c) = conv();
    for (said, t, d) in [
        ("when you're done, put 503 on 608", "503", "608"),
        ("how about panel 504 on stud 606", "504", "606"),
        ("can you put panel 501 on stud 602?", "501", "602"),
        ("is it ok to put panel 503 on stud 608", "503", "608"),
    ] {
        let r = c.say(&s, said, &[]).clone();
        assert_eq!(r.verdict, Some(Verdict::Confirm { target: t.into(), destination: d.into() }), "{said:?}: {}", r.text);
    }
    // "What about stud 608?" corrects the stud of the task under discussion.
    c.say(&s, "panel 503 on stud 602", &[]);
    let r = c.say(&s, "what about stud 608?", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Confirm { target: "503".into(), destination: "608".into() }), "{}", r.text);
    let mut es = Conversation::new(s.site()).with_language(Language::Spanish);
    for (said, t, d) in [
        ("cuando puedas, pon el 503 en el 608", "503", "608"),
        ("quiero que pongas el panel 501 en el montante 602", "501", "602"),
    ] {
        let r = es.say(&s, said, &[]).clone();
        assert_eq!(r.verdict, Some(Verdict::Confirm { target: t.into(), destination: d.into() }), "{said:?}: {}", r.text);
        es.say(&s, "olvídalo", &[]);
    }
    // "Que queda" (that is left) is no "left" of a place: the stud on the
    // right still is.
    let r = es.say(&s, "pon el panel que queda en el montante de la derecha", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Clarify), "{}", r.text);
    assert!(r.text.contains("¿Qué panel recojo? Paneles libres que caben ahí: panel 501"), "the stud is known: {}", r.text);
    es.say(&s, "olvídalo", &[]);
    // The answer to "¿dónde lo instalo?" is an instruction, not a question.
    es.say(&s, "instala el panel 501", &[]);
    let r = es.say(&s, "es el de la izquierda", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Confirm { target: "501".into(), destination: "602".into() }), "{}", r.text);
    // Spanish yes-or-no questions are questions.
    for said in ["¿Cabe el 504 en el 606?", "¿Está instalado el 502?", "¿Está libre el 604?"] {
        let r = es.say(&s, said, &[]).clone();
        assert!(matches!(r.verdict, Some(Verdict::Answer { .. })), "{said:?}: {:?} {}", r.verdict, r.text);
    }
}

#[test]
fn spanish_questions_and_corrections_are_answered_in_spanish() {
    let (mut s, _) = conv();
    let mut c = Conversation::new(s.site()).with_language(Language::Spanish);
    crate::done(&mut s, &mut c, &task("502", "604"));
    let cases: &[(&str, &[&str], &[&str])] = &[
        ("¿Qué queda por instalar?", &[], &["Quedan 3 paneles por instalar", "panel 503 (4x8)"]),
        ("¿Cuántos paneles quedan?", &[], &["Quedan 3 paneles"]),
        ("¿Qué hay instalado?", &[], &["el panel 502 en el montante 604"]),
        ("¿Qué paneles caben en el montante 606?", &[], &["admite paneles de 4x4", "panel 504 (4x4)"]),
        ("¿Dónde puede ir el panel 503?", &[], &["El panel 503 (4x8) cabe en montante 602 y montante 608"]),
        ("¿Dónde está el panel quinientos tres?", &[], &["El panel 503 todavía no está instalado", "Ahora parpadea"]),
        ("¿Dónde está esto?", &["502"], &["está instalado en el montante 604"]),
        ("¿Cuánto pesa el panel 501?", &[], &["pesa unos 24.5 kg"]),
        ("¿Cuánto mide el panel 504?", &[], &["1.22 m × 1.22 m"]),
        ("¿Qué estás haciendo?", &[], &["No estoy haciendo nada"]),
        ("¿Cuánto te falta?", &[], &["No estoy haciendo nada"]),
        ("¿Quién ha hecho qué hoy?", &[], &["Instalado hasta ahora: el panel 502 en el montante 604"]),
        ("¿Está libre el montante 606?", &[], &["Todavía no tiene nada instalado"]),
        ("¿Qué hacen los robots de los demás?", &[], &["No veo los robots de los demás"]),
    ];
    for (said, pointed, facts) in cases {
        let r = c.say(&s, said, &Selection::of_ids(s.site(), pointed)).clone();
        assert!(matches!(r.verdict, Some(Verdict::Answer { .. })), "{said:?}: {:?} {:?}", r.verdict, r.text);
        for f in *facts {
            assert!(r.text.contains(f), "{said:?}: no {f:?} in {:?}", r.text);
        }
    }
    // The robot's motion in Spanish words, its phase too.
    let moving = SiteFacts {
        robots: vec![RobotActivity {
            robot: "robot1".into(),
            doing: Doing::Moving { task: task("503", "608"), phase: Some("carry".into()), elapsed_s: 2.0, total_s: 10.0 },
        }],
        ..Default::default()
    };
    let r = c.say_knowing(&s, &moving, "¿qué estás haciendo?", &[]).clone();
    assert!(r.text.contains("robot1 está con el panel 503 en el montante 608 (el traslado): lleva 2 s de 10 s"), "{}", r.text);
    let r = c.say(&s, "deshaz el último", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::CantUndo)), "{}", r.text);
    assert!(r.text.contains("yo no desmonto paneles"), "{}", r.text);
    let r = c.say(&s, "quítalo", &Selection::of_ids(s.site(), &["502"])).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::CantUndo)), "{}", r.text);
    c.say(&s, "pon el panel 501 en el montante 602", &[]);
    let r = c.say(&s, "olvídalo", &[]).clone();
    assert!(r.text.starts_with("Vale, descartado: el panel 501 en el montante 602"), "{}", r.text);
    let r = c.say(&s, "lo mismo con el 503", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::AlreadyInstalled)), "{}", r.text);
}
