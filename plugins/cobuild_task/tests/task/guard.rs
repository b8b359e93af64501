use cobuild_task::{
    Conflict, ElementId, Installed, Reason, RejectionKind, Role, Site, Task, TaskRequest, TaskState,
};

use crate::tiled_site;

fn lab() -> TaskState {
    TaskState::new(Site::drywall_lab())
}

fn id(s: &str) -> ElementId {
    ElementId::from(s)
}

fn ids(v: &[ElementId]) -> Vec<&str> {
    v.iter().map(|i| i.as_str()).collect()
}

fn task(t: &str, d: &str) -> Task {
    Task {
        target: id(t),
        destination: id(d),
    }
}

#[test]
fn every_valid_pairing_of_the_lab_is_accepted() {
    let state = lab();
    for (t, d) in [
        ("501", "602"),
        ("502", "604"),
        ("503", "608"),
        ("501", "608"),
        ("504", "606"),
    ] {
        let p = state
            .propose(&TaskRequest::new(t, d))
            .unwrap_or_else(|r| panic!("{t}->{d}: {r}"));
        assert_eq!((p.target.as_str(), p.destination.as_str()), (t, d));
        let site = state.site();
        assert_eq!(p.pick, site.target(t).unwrap().pose);
        assert_eq!(p.place, site.destination(d).unwrap().pose);
    }
}

#[test]
fn mismatched_pairings_name_the_rule_and_the_alternatives() {
    let state = lab();
    // The small panel on a 4x8 destination.
    let r = state.propose(&TaskRequest::new("504", "602")).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::MismatchedPairing);
    assert_eq!(
        r.reason,
        Reason::MismatchedPairing {
            target: id("504"),
            size: "4x4".into(),
            destination: id("602"),
            accepts: vec!["4x8".into()]
        }
    );
    assert_eq!(ids(&r.alternatives.destinations), ["606"]);
    assert_eq!(ids(&r.alternatives.targets), ["501", "502", "503"]);
    let text = told(&r);
    assert!(
        text.contains("504") && text.contains("602") && text.contains("606"),
        "{text}"
    );

    // A large panel on the 4x4 destination.
    let r = state.propose(&TaskRequest::new("502", "606")).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::MismatchedPairing);
    assert_eq!(ids(&r.alternatives.destinations), ["602", "604", "608"]);
    assert_eq!(ids(&r.alternatives.targets), ["504"]);

    // A stud that takes no panel at all.
    for stud in ["601", "603", "605", "607", "609"] {
        let r = state.propose(&TaskRequest::new("501", stud)).unwrap_err();
        assert_eq!(r.kind(), RejectionKind::MismatchedPairing, "{stud}");
        assert!(told(&r).contains("takes no panel"), "{r}");
        assert!(r.alternatives.targets.is_empty());
    }
}

#[test]
fn elements_not_on_the_site_are_not_present() {
    let state = lab();
    let r = state.propose(&TaskRequest::new("507", "602")).unwrap_err();
    assert_eq!(
        r.reason,
        Reason::NotPresent {
            role: Role::Target,
            id: id("507"),
            is_other_role: false
        }
    );
    assert_eq!(ids(&r.alternatives.targets), ["501", "502", "503"]);
    assert!(told(&r).contains("no panel 507"), "{r}");

    let r = state.propose(&TaskRequest::new("501", "612")).unwrap_err();
    assert_eq!(
        r.reason,
        Reason::NotPresent {
            role: Role::Destination,
            id: id("612"),
            is_other_role: false
        }
    );
    assert_eq!(ids(&r.alternatives.destinations), ["602", "604", "608"]);

    // A stud named as the panel: present, but not as a target.
    let r = state.propose(&TaskRequest::new("602", "604")).unwrap_err();
    assert_eq!(
        r.reason,
        Reason::NotPresent {
            role: Role::Target,
            id: id("602"),
            is_other_role: true
        }
    );
    assert!(told(&r).contains("602 is a stud, not a panel"), "{r}");
    // Not present wins over missing information: say what is wrong first.
    let r = state
        .propose(&TaskRequest {
            targets: vec![id("999")],
            destinations: vec![],
            robot: None,
        })
        .unwrap_err();
    assert_eq!(r.kind(), RejectionKind::NotPresent);
}

#[test]
fn already_installed_panels_and_destinations_are_caught() {
    let mut state = lab();
    state.install(&task("503", "608")).unwrap();
    state.install(&task("504", "606")).unwrap();
    assert_eq!(state.installed_count(), 2);
    assert_eq!(state.installed_at("503").map(|i| i.as_str()), Some("608"));
    assert_eq!(state.occupant("606").map(|i| i.as_str()), Some("504"));

    // The destination is taken.
    let r = state.propose(&TaskRequest::new("501", "608")).unwrap_err();
    assert_eq!(
        r.reason,
        Reason::AlreadyInstalled {
            what: Installed::Destination {
                destination: id("608"),
                by: id("503")
            }
        }
    );
    assert_eq!(ids(&r.alternatives.destinations), ["602", "604"]);
    assert!(
        told(&r).contains("panel 503 is installed there"),
        "{r}"
    );

    // The panel is on the wall already — even when pointed at a free, fitting stud.
    let r = state.propose(&TaskRequest::new("503", "602")).unwrap_err();
    assert_eq!(
        r.reason,
        Reason::AlreadyInstalled {
            what: Installed::Target {
                target: id("503"),
                at: id("608")
            }
        }
    );
    assert_eq!(ids(&r.alternatives.targets), ["501", "502"]);

    // An installed panel to a stud that would not fit it anyway: still "installed".
    let r = state.propose(&TaskRequest::new("504", "602")).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::AlreadyInstalled);

    // A panel that doesn't fit a taken destination: the rule is the first reason.
    let r = state.propose(&TaskRequest::new("502", "606")).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::MismatchedPairing);

    // Installing twice is refused, and nothing changes.
    assert_eq!(
        state.install(&task("503", "608")).unwrap_err().kind(),
        RejectionKind::AlreadyInstalled
    );
    assert_eq!(
        state.install(&task("503", "602")).unwrap_err().kind(),
        RejectionKind::AlreadyInstalled
    );
    assert_eq!(state.installed_count(), 2);
    let mut installed: Vec<_> = state.installed().collect();
    installed.sort_by(|a, b| a.target.cmp(&b.target));
    assert_eq!(installed, [task("503", "608"), task("504", "606")]);

    // When the whole wall is done, there are no alternatives left.
    state.install(&task("501", "602")).unwrap();
    state.install(&task("502", "604")).unwrap();
    let r = state.propose(&TaskRequest::new("501", "604")).unwrap_err();
    assert!(r.alternatives.is_empty());
    assert_eq!(state.any_free_task(), None);
}

#[test]
fn partial_and_conflicting_information_asks_instead_of_guessing() {
    let state = lab();
    let missing = |t: &[&str], d: &[&str]| {
        let req = TaskRequest {
            targets: t.iter().map(|s| id(s)).collect(),
            destinations: d.iter().map(|s| id(s)).collect(),
            robot: None,
        };
        state.propose(&req).unwrap_err()
    };
    let r = missing(&["501"], &[]);
    assert_eq!(
        r.reason,
        Reason::PartialInformation {
            missing: vec![Role::Destination],
            conflicting: vec![]
        }
    );
    assert_eq!(ids(&r.alternatives.destinations), ["602", "604", "608"]);
    assert!(told(&r).contains("Where should I install it?"), "{r}");

    let r = missing(&[], &["602"]);
    assert_eq!(
        r.reason,
        Reason::PartialInformation {
            missing: vec![Role::Target],
            conflicting: vec![]
        }
    );
    assert_eq!(ids(&r.alternatives.targets), ["501", "502", "503"]);

    let r = missing(&[], &[]);
    assert_eq!(
        r.reason,
        Reason::PartialInformation {
            missing: vec![Role::Target, Role::Destination],
            conflicting: vec![]
        }
    );

    // Said 501, pointed at 502.
    let r = missing(&["501", "502"], &["602"]);
    assert_eq!(
        r.reason,
        Reason::PartialInformation {
            missing: vec![],
            conflicting: vec![Conflict {
                role: Role::Target,
                ids: vec![id("501"), id("502")]
            }]
        }
    );
    assert!(told(&r).contains("panel 501 or panel 502"), "{r}");

    let r = missing(&["501"], &["602", "604"]);
    assert_eq!(r.kind(), RejectionKind::PartialInformation);
    // The same ID said and pointed at is one mention, not a conflict.
    let ok = state.propose(&TaskRequest {
        targets: vec![id("501"), id("501")],
        destinations: vec![id("602"), id("602")],
        robot: None,
    });
    assert!(ok.is_ok());
}

#[test]
fn rejection_kinds_have_the_case_format_names() {
    for k in RejectionKind::ALL {
        assert_eq!(RejectionKind::parse(k.as_str()), Some(k));
    }
    assert_eq!(RejectionKind::parse("clarify"), None);
    let r = lab().propose(&TaskRequest::new("504", "602")).unwrap_err();
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["reason"]["kind"], "mismatched_pairing");
}

#[test]
fn the_guard_on_a_large_site_stays_correct() {
    let site = Site::from_spec(tiled_site(10_000)).unwrap();
    let mut state = TaskState::new(site.clone());
    // Fill the first 500 fitting pairs, then check a few of every kind.
    let mut done = 0;
    for t in site.targets().iter().take(1000) {
        let d = state.free_destinations_for(&t.size).next().unwrap().clone();
        state
            .install(&Task {
                target: t.id.clone(),
                destination: d,
            })
            .unwrap();
        done += 1;
    }
    assert_eq!(state.installed_count(), done);
    let t = &site.targets()[2000];
    let first_free = state.free_destinations_for(&t.size).next().unwrap().clone();
    assert!(
        state
            .propose(&TaskRequest::new(t.id.clone(), first_free.clone()))
            .is_ok()
    );
    let r = state
        .propose(&TaskRequest::new("P0", first_free.as_str()))
        .unwrap_err();
    assert_eq!(r.kind(), RejectionKind::AlreadyInstalled);
    let other_size = site
        .destinations()
        .iter()
        .find(|d| !d.accepts_size(&t.size))
        .unwrap();
    let r = state
        .propose(&TaskRequest::new(t.id.clone(), other_size.id.clone()))
        .unwrap_err();
    assert_eq!(r.kind(), RejectionKind::MismatchedPairing);
    assert_eq!(
        r.alternatives.destinations.len(),
        cobuild_task::DEFAULT_ALTERNATIVES
    );
    assert_eq!(r.alternatives.destinations[0], first_free);
}

fn ur10e() -> cobuild_task::Carrier {
    cobuild_task::Carrier {
        robot: "the UR10e".into(),
        payload_kg: 12.5,
        others: vec![("a UR30".into(), 30.0), ("an ABB IRB 4600-60".into(), 60.0), ("a UR16e".into(), 16.0)],
    }
}

#[test]
fn a_panel_heavier_than_the_robots_payload_is_refused_in_words_with_one_that_would_do() {
    let site = Site::drywall_lab();
    // Gypsum board: a 4×8 ft ½ in board is about 25 kg, a 4×4 half that.
    let big = site.mass_of(site.target("501").unwrap());
    let small = site.mass_of(site.target("504").unwrap());
    assert!((24.0..26.0).contains(&big), "{big}");
    assert!((12.0..12.5).contains(&small), "{small}");
    let state = TaskState::new(site).with_carrier(Some(ur10e()));
    let r = state.propose(&TaskRequest::new("501", "602")).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::BeyondPayload);
    let Reason::BeyondPayload { target, mass_kg, would_do, .. } = &r.reason else { unreachable!() };
    assert_eq!((target.as_str(), *mass_kg), ("501", big));
    // Those that carry 24.5 kg, lightest first; the UR16e does not.
    assert_eq!(would_do.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(), ["a UR30", "an ABB IRB 4600-60"]);
    let text = told(&r);
    assert_eq!(
        text,
        "Panel 501 weighs about 24.5 kg, more than the UR10e can carry (12.5 kg). A UR30 (30 kg) or an \
         ABB IRB 4600-60 (60 kg) would."
    );
    // No free 4x8 panel is light enough for stud 602: none offered.
    assert!(r.alternatives.is_empty(), "{:?}", r.alternatives);
    // The small panel goes.
    state.propose(&TaskRequest::new("504", "606")).unwrap_or_else(|r| panic!("{r}"));
    // A robot rated lower than the small panel: the light ones are offered,
    // and with no robot that would do, none is named.
    let fr3 = cobuild_task::Carrier { robot: "the FR3".into(), payload_kg: 3.0, others: Vec::new() };
    let state = state.with_carrier(Some(fr3));
    let r = state.propose(&TaskRequest::new("504", "606")).unwrap_err();
    assert!(told(&r).ends_with("more than the FR3 can carry (3.0 kg)."), "{r}");
    // The other checks come first: a wrong pairing is a wrong pairing.
    assert_eq!(state.propose(&TaskRequest::new("504", "602")).unwrap_err().kind(), RejectionKind::MismatchedPairing);
}

#[test]
fn a_mass_from_the_site_wins_over_the_density_and_lighter_panels_are_offered() {
    let mut spec: cobuild_task::SiteSpec = toml::from_str(cobuild_task::DRYWALL_LAB_TOML).unwrap();
    spec.targets[1].mass_kg = Some(11.0); // 502: a lightweight board
    let site = Site::from_spec(spec.clone()).unwrap();
    assert_eq!(site.mass_of(site.target("502").unwrap()), 11.0);
    let mut state = TaskState::new(site).with_carrier(Some(ur10e()));
    let r = state.propose(&TaskRequest::new("501", "602")).unwrap_err();
    assert_eq!(ids(&r.alternatives.targets), ["502"]);
    assert!(told(&r).ends_with("Free panels that fit: panel 502."), "{r}");
    // What was installed stays installed whoever carried it: install does not
    // ask the payload.
    state.install(&task("501", "602")).unwrap_or_else(|r| panic!("{r}"));
    assert_eq!(state.installed_count(), 1);
    spec.targets[0].mass_kg = Some(-1.0);
    let e = Site::from_spec(spec).unwrap_err().to_string();
    assert!(e.contains("501") && e.contains("mass_kg"), "{e}");
}

/// A rejection in the drywall trade's words, as the dialogue tells it.
fn told(r: &cobuild_task::Rejection) -> String {
    r.told(&cobuild_task::ReasonWords::on(&cobuild_task::Trade::drywall()))
}
