//! Trades as data: the built-in drywall file, another trade's words, and the
//! errors a bad trade file gets.

use cobuild_task::{Role, Site, Trade, TradeError};

const CEILING: &str = r#"
name = "ceiling"
[target]
noun = "tile"
plural = "tiles"
synonyms = ["panel", "panels"]
misheard = ["style"]
[destination]
noun = "cell"
plural = "cells"
synonyms = ["opening"]
"#;

#[test]
fn the_built_in_trade_is_drywall_and_names_both_roles() {
    let t = Trade::drywall();
    assert_eq!(t.name, "drywall");
    assert_eq!((t.noun(Role::Target), t.noun(Role::Destination)), ("panel", "stud"));
    for (w, role) in [("boards", Role::Target), ("pannel", Role::Target), ("bay", Role::Destination), ("stood", Role::Destination)] {
        assert_eq!(t.role_of(w), Some(role), "{w}");
    }
    assert_eq!(t.role_of("robot"), None);
    assert_eq!(Site::drywall_lab().trade(), &t, "a site is drywall unless told otherwise");
}

#[test]
fn a_site_named_by_another_trade_keeps_its_identity() {
    let lab = Site::drywall_lab();
    let ceiling = Trade::from_toml_str(CEILING, "ceiling.toml").unwrap();
    let site = lab.with_trade(ceiling.clone());
    assert_eq!(site.trade(), &ceiling);
    assert_eq!(site.trade().role_of("style"), Some(Role::Target));
    assert_eq!(site.trade().role_of("stud"), None, "drywall's words are gone");
    assert_eq!(site.fingerprint(), lab.fingerprint(), "the same elements and rules: the same journal");
    assert_eq!(lab.trade().name, "drywall", "the original is unchanged");
}

#[test]
fn bad_trade_files_are_refused_with_the_file_and_the_reason() {
    let cases = [
        ("name = \"x\"\n[target]\nnoun = \"tile\"\n", "missing field `plural`"),
        (&CEILING.replace("\"opening\"", "\"ceiling grid\"")[..], "\"ceiling grid\" is not one lower-case word"),
        (&CEILING.replace("\"opening\"", "\"Opening\"")[..], "\"Opening\" is not one lower-case word"),
        (&CEILING.replace("\"opening\"", "\"tiles\"")[..], "\"tiles\" is a word for both the target and the destination"),
        (&CEILING.replace("name = \"ceiling\"", "name = \" \"")[..], "the trade has no name"),
        (&CEILING.replace("misheard", "heard")[..], "unknown field `heard`"),
    ];
    for (text, want) in cases {
        let e = Trade::from_toml_str(text, "my-trade.toml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("my-trade.toml: "), "{msg}");
        assert!(msg.contains(want), "{msg} (wanted {want})");
    }
    let missing = Trade::from_path(std::path::Path::new("/nonexistent/trade.toml")).unwrap_err();
    assert!(matches!(&missing, TradeError::Parse { source_name, .. } if source_name == "/nonexistent/trade.toml"), "{missing}");
}
