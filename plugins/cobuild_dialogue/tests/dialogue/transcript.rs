use cobuild_dialogue::conversation::Conversation;
use cobuild_dialogue::composer::Selection;
use cobuild_dialogue::transcript::{to_jsonl, to_markdown};
use cobuild_task::{Journal, Site, TaskState};

#[test]
fn the_conversation_is_saved_with_the_journal_and_survives_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    {
        let mut journal = Journal::open(&path, &site).unwrap();
        let s = TaskState::new(site.clone());
        let mut c = Conversation::new(s.site());
        let sel = &Selection::of_ids(s.site(), &["501", "602"]);
        c.say(&s, "install this here", &sel);
        assert_eq!(c.save_to(&mut journal).unwrap(), 2);
        c.say(&s, "yes", &[]);
        assert_eq!(c.save_to(&mut journal).unwrap(), 2, "only what is new");
        assert_eq!(c.save_to(&mut journal).unwrap(), 0);
    }
    let journal = Journal::open(&path, &site).unwrap();
    let saved = journal.messages().unwrap();
    assert_eq!(saved.len(), 4);
    assert_eq!(saved[0].speaker, "worker");
    assert!(
        saved[0]
            .text
            .ends_with("(the destination is the center of stud 602)")
    );
    assert_eq!(saved[3].text, "OKAY!!!");

    let jsonl = to_jsonl(&saved);
    let lines: Vec<serde_json::Value> = jsonl
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[0]["meta"]["selections"][0]["id"], "501");
    assert_eq!(lines[0]["meta"]["selections"][1]["role"], "destination");
    assert_eq!(lines[1]["meta"]["turn"]["verdict"], "confirm");
    assert_eq!(lines[3]["meta"]["turn"]["verdict"], "okay");

    let md = to_markdown("drywall-lab", &saved);
    assert!(md.starts_with("# Cobuild conversation — site drywall-lab"));
    assert!(
        md.contains("**Worker**") && md.contains("> OKAY!!!"),
        "{md}"
    );
}

#[test]
fn markdown_quotes_every_line_of_a_message() {
    let m = cobuild_task::JournalMessage {
        seq: 1,
        at_ms: 0,
        speaker: "worker".into(),
        text: "one\n# not a heading".into(),
        meta: "{}".into(),
    };
    let md = to_markdown("s", &[m]);
    assert!(md.contains("> one\n> # not a heading"), "{md}");
    assert!(!md.lines().any(|l| l == "# not a heading"));
}
