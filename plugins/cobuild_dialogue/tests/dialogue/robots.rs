//! A site with several robots: the worker names one ("robot two, …", in
//! words or digits, in English or Spanish) and the robot that will do the
//! task restates it; its number is never read as an element; the naming
//! carries over to a follow-up; one the site lacks, or one that doesn't
//! reach, is refused naming those that would.

use cobuild_dialogue::ApprovalState;
use cobuild_dialogue::conversation::{Conversation, Verdict};
use cobuild_dialogue::language::Language;
use cobuild_task::{Reach, RejectionKind, Site, SiteRobot, TaskState};

/// The lab with robot1 along the left half of the wall and robot2 along the
/// right, 1.35 m out, each reaching 1.9 m from its track.
pub(crate) fn two_robots() -> TaskState {
    let robot = |name: &str, from: f64, to: f64| SiteRobot {
        name: name.into(),
        reach: Some(Reach { from: [from, -1.35, 0.5], to: [to, -1.35, 0.5], radius: 1.9 }),
        carrier: None,
    };
    TaskState::new(Site::drywall_lab()).with_robots(vec![robot("robot1", -0.5, 2.2), robot("robot2", 2.6, 5.3)])
}

#[test]
fn the_robot_that_will_do_a_task_restates_it_named_or_chosen() {
    let s = two_robots();
    let mut c = Conversation::new(s.site());
    // None named: the nearer, robot1, for the wall's left end.
    let r = c.say(&s, "panel 502 on stud 604", &[]).clone();
    assert!(r.text.starts_with("robot1 here: You want me to pick up panel 502"), "{}", r.text);
    assert_eq!(c.named_robot(), None);
    // Named in words: its number is not an element ("There is no panel 2").
    let r = c.say(&s, "robot two, panel 502 on stud 604", &[]).clone();
    assert!(r.text.starts_with("robot2 here: You want me to pick up panel 502"), "{}", r.text);
    assert_eq!(r.verdict, Some(Verdict::Confirm { target: "502".into(), destination: "604".into() }));
    assert_eq!(c.named_robot(), Some("robot2"));
    // Confirmed and approved for the robot named.
    assert_eq!(c.say(&s, "yes", &[]).text, "OKAY!!!");
    let task = c.approve(&s).unwrap();
    assert_eq!(c.robot_of(&s, &task).as_deref(), Some("robot2"));
    assert!(matches!(c.approval(), ApprovalState::Approved { .. }));
}

#[test]
fn naming_a_robot_alone_gives_it_the_task_under_discussion_and_a_follow_up_keeps_it() {
    let s = two_robots();
    let mut c = Conversation::new(s.site());
    c.say(&s, "panel 502 on stud 604", &[]);
    let r = c.say(&s, "robot 2", &[]).clone();
    assert!(r.text.starts_with("robot2 here: You want me to pick up panel 502"), "{}", r.text);
    // "no, robot one": back to robot1, the same task.
    let r = c.say(&s, "no, robot one", &[]).clone();
    assert!(r.text.starts_with("robot1 here: You want me to pick up panel 502 and install it at the center of stud 604"), "{}", r.text);
    // "no, stud 608" keeps robot1, which doesn't reach it.
    let r = c.say(&s, "no, stud 608", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::OutOfReach)), "{}", r.text);
    assert!(r.text.contains("Robot1 can't reach both panel 502 and stud 608. Robot2 can."), "{}", r.text);
}

#[test]
fn a_robot_the_site_lacks_or_one_that_does_not_reach_is_refused_naming_the_ones_that_would() {
    let s = two_robots();
    let mut c = Conversation::new(s.site());
    let r = c.say(&s, "robot three, panel 502 on stud 604", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::NoSuchRobot)), "{}", r.text);
    assert!(r.text.contains("There is no robot called robot3 on this site; its robots: robot1, robot2."), "{}", r.text);
    let r = c.say(&s, "robot two, panel 501 on stud 602", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::OutOfReach)), "{}", r.text);
    assert!(r.text.contains("Robot2 can't reach both panel 501 and stud 602. Robot1 can."), "{}", r.text);
    assert!(!c.approval().can_approve());
}

#[test]
fn a_sequence_says_which_robot_does_each_step() {
    let s = two_robots();
    let mut c = Conversation::new(s.site());
    let r = c.say(&s, "panel 501 on stud 602, then panel 503 on stud 608", &[]).clone();
    assert!(r.text.contains("1. panel 501 on stud 602") && r.text.contains(" — robot1"), "{}", r.text);
    let second = r.text.lines().find(|l| l.starts_with("2.")).unwrap_or_default();
    assert!(second.contains("503") && second.ends_with(" — robot2"), "{}", r.text);
}

#[test]
fn with_one_robot_the_restatement_is_as_it_was() {
    let s = TaskState::new(Site::drywall_lab()).with_robots(vec![SiteRobot::named("robot")]);
    let mut c = Conversation::new(s.site());
    let r = c.say(&s, "panel 502 on stud 604", &[]).clone();
    assert!(r.text.starts_with("You want me to pick up panel 502"), "{}", r.text);
}

#[test]
fn in_spanish_robot_dos_is_robot2() {
    let s = two_robots();
    let mut c = Conversation::new(s.site()).with_language(Language::Spanish);
    let r = c.say(&s, "robot dos, el panel 502 en el montante 604", &[]).clone();
    assert!(r.text.starts_with("Aquí robot2: Quieres que recoja el panel 502"), "{}", r.text);
    let r = c.say(&s, "robot dos, el panel 501 en el montante 602", &[]).clone();
    assert_eq!(r.verdict, Some(Verdict::Reject(RejectionKind::OutOfReach)), "{}", r.text);
    assert!(r.text.contains("Robot1 sí."), "{}", r.text);
}

#[test]
fn a_robot_pointed_at_does_the_task_and_the_message_says_so() {
    use cobuild_dialogue::composer::{Composer, Selection};
    use cobuild_task::Role;
    let s = two_robots();
    let mut c = Conversation::new(s.site());
    let pointed = [Selection::new("robot2", Role::Robot)];
    let r = c.say(&s, "panel 502 on stud 604", &pointed).clone();
    assert!(r.text.starts_with("robot2 here: You want me to pick up panel 502"), "{}", r.text);
    let worker = &c.messages()[0].text;
    assert_eq!(worker, "panel 502 on stud 604 (the robot is robot2)");
    // Read back from the words (a transcript), the robot is there again.
    let (words, selections) = Composer::default().decompose(worker);
    assert_eq!((words.as_str(), selections.as_slice()), ("panel 502 on stud 604", pointed.as_slice()));
    // Named in words too: the words win.
    let r = c.say(&s, "robot one, panel 502 on stud 604", &pointed).clone();
    assert!(r.text.starts_with("robot1 here:"), "{}", r.text);
}

/// A sequence given to a robot by name: each step goes to it, not only the
/// first (the nearest for stud 604 would be robot1).
#[test]
fn a_sequence_named_for_a_robot_keeps_it_for_every_step() {
    let mut s = two_robots();
    let mut c = Conversation::new(s.site());
    let r = c.say(&s, "robot two, 502 on 604, then 503 on 608", &[]).clone();
    assert!(matches!(r.verdict, Some(Verdict::ConfirmSequence { .. })), "{}", r.text);
    assert!(r.text.contains("— robot2"), "{}", r.text);
    assert_eq!(c.say(&s, "yes", &[]).text, "OKAY!!!");
    let first = c.approve(&s).unwrap();
    assert_eq!(c.robot_of(&s, &first).as_deref(), Some("robot2"));
    c.started();
    crate::done(&mut s, &mut c, &first);
    let second = c.next_step(&s).expect("the next step");
    assert_eq!(second.target.as_str(), "503");
    assert_eq!(c.robot_of(&s, &second).as_deref(), Some("robot2"), "the named robot does step 2 too");
    // Once the sequence is done, the next task is the nearest robot's again.
    c.started();
    crate::done(&mut s, &mut c, &second);
    assert_eq!(c.next_step(&s), None);
    assert_eq!(c.named_robot(), None);
    let r = c.say(&s, "panel 501 on stud 602", &[]).clone();
    assert!(r.text.starts_with("robot1 here:"), "{}", r.text);
}
