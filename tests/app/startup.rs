use cobuild::cli::XrMode;
use cobuild::config::Config;
use cobuild::{StartError, choose_mode, load_site, open_state};
use cobuild_task::{EventKind, Journal, Site, Task};

#[test]
fn the_built_in_site_is_the_default() {
    let loaded = load_site(&Config::default()).unwrap();
    assert_eq!(loaded.site.name(), "drywall-lab");
    // It is the IFC model, and the same site as the hand-written description.
    let bim = loaded.bim.expect("the built-in site is a BIM model");
    assert_eq!(bim.schema, "IFC4");
    assert_eq!(loaded.site.fingerprint(), Site::drywall_lab().fingerprint());
}

#[test]
fn a_site_file_is_loaded_or_its_error_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("wall.toml");
    std::fs::write(
        &good,
        "name = \"my-wall\"\n[[destination]]\nid = \"1\"\naccepts = [\"4x8\"]\n",
    )
    .unwrap();
    let site = load_site(&Config {
        site: Some(good),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(site.site.name(), "my-wall");
    assert!(site.bim.is_none());
    let bad = dir.path().join("broken.toml");
    std::fs::write(&bad, "name = [").unwrap();
    let err = load_site(&Config {
        site: Some(bad),
        ..Default::default()
    })
    .unwrap_err();
    assert!(matches!(err, StartError::Site(_)));
    assert!(err.to_string().contains("broken.toml"), "{err}");
}

#[test]
fn start_up_restores_the_installed_state_and_reports_interrupted_tasks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let site = Site::drywall_lab();
    {
        let mut j = Journal::open(&path, &site).unwrap();
        let done = Task {
            target: "501".into(),
            destination: "602".into(),
        };
        j.append(EventKind::Approved, &done, "").unwrap();
        j.append(EventKind::Completed, &done, "").unwrap();
        j.append(
            EventKind::Started,
            &Task {
                target: "502".into(),
                destination: "604".into(),
            },
            "",
        )
        .unwrap();
    }
    let config = Config {
        journal: Some(path.clone()),
        ..Default::default()
    };
    let (model, session, _journal) = open_state(&config, &site).unwrap();
    assert_eq!(model.installed_count(), 1);
    assert_eq!(model.installed_at("501").unwrap().as_str(), "602");
    assert_eq!(session.journal, path);
    let notice = session.notice.unwrap();
    assert!(
        notice.contains("panel 502 on stud 604") && notice.contains("interrupted"),
        "{notice}"
    );
    // Opened again, nothing is open any more.
    let (_, session, _) = open_state(&config, &site).unwrap();
    assert_eq!(session.notice, None);
}

#[test]
fn a_journal_of_another_site_stops_start_up_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.sqlite");
    let other = Site::from_toml_str(
        "name = \"other\"\n[[destination]]\nid = \"1\"\n",
        "other.toml",
    )
    .unwrap();
    drop(Journal::open(&path, &other).unwrap());
    let config = Config {
        journal: Some(path),
        ..Default::default()
    };
    let err = open_state(&config, &Site::drywall_lab()).unwrap_err();
    assert!(matches!(err, StartError::Journal(_)));
    assert!(
        err.to_string().contains("other") && err.to_string().contains("drywall-lab"),
        "{err}"
    );
}

#[test]
fn vr_requests_fall_back_to_the_desktop_with_one_line_saying_why() {
    use cobuild::DisplayMode;
    use cobuild_xr::runtime::Unavailable;
    let notice = |m: DisplayMode| match m {
        DisplayMode::Desktop { notice: Some(n) } => n,
        other => panic!("not a fall-back: {other:?}"),
    };
    assert_eq!(choose_mode(XrMode::Off).unwrap(), DisplayMode::Desktop { notice: None });
    // This machine (and CI) has no runtime: the real search and probe say so.
    let line = notice(choose_mode(XrMode::Auto).unwrap());
    assert!(line.contains("desktop mode"), "{line}");
    let err = choose_mode(XrMode::Require).unwrap_err();
    assert!(err.to_string().contains("--xr=require"), "{err}");
    // No runtime where the OpenXR loader looks: that is the reason given.
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().display().to_string();
    let none = |k: &str| match k {
        "HOME" => Some(home.clone()),
        "XDG_CONFIG_DIRS" => Some(format!("{home}/etc-xdg")),
        _ => None,
    };
    let never = || -> Result<String, Unavailable> { panic!("probed without a runtime") };
    let line = notice(cobuild::choose_mode_with(XrMode::Auto, none, never).unwrap());
    assert!(line.contains("no OpenXR runtime is installed"), "{line}");
    assert!(line.contains(&format!("{home}/.config/openxr/1")), "{line}");
    // A runtime (Monado's manifest), but the probe finds no headset: that is
    // the line, and `require` makes it an error.
    let m = dir.path().join("monado.json");
    std::fs::write(&m, r#"{"runtime": {"library_path": "libopenxr_monado.so"}}"#).unwrap();
    let path = m.display().to_string();
    let with = |k: &str| (k == "XR_RUNTIME_JSON").then(|| path.clone());
    let no_headset = || -> Result<String, Unavailable> {
        Err(Unavailable::SessionFailed("Monado 21.0.0: no headset is connected".into()))
    };
    let line = notice(cobuild::choose_mode_with(XrMode::Auto, with, no_headset).unwrap());
    assert!(
        line.contains("no headset is connected") && line.contains("continuing in desktop mode"),
        "{line}"
    );
    assert!(cobuild::choose_mode_with(XrMode::Require, with, no_headset).is_err());
    // Runtime and headset: VR.
    let headset = || -> Result<String, Unavailable> { Ok("Monado 21.0.0 with Simulated HMD".into()) };
    assert_eq!(
        cobuild::choose_mode_with(XrMode::Require, with, headset).unwrap(),
        DisplayMode::Xr { found: "Monado 21.0.0 with Simulated HMD".into(), require: true }
    );
}

#[test]
fn a_bad_start_exits_with_a_message_not_a_panic() {
    let out = crate::cobuild()
        .args(["--site", "/nonexistent/site.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent/site.toml") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn a_command_on_a_despawned_entity_is_logged_not_a_crash_in_any_world() {
    // What bevy_mod_openxr's session end does to the render world: a view's
    // command queued, its camera despawned before the command applies.
    use bevy::app::{AppLabel, SubApp};
    use bevy::ecs::schedule::ScheduleLabel;
    use bevy::prelude::*;
    #[derive(AppLabel, Clone, Copy, Debug, Hash, PartialEq, Eq)]
    struct Render;
    #[derive(Component)]
    struct View;
    #[derive(Resource, Default)]
    struct Frames(u32);
    fn racy(mut commands: Commands, views: Query<Entity, With<View>>, mut frames: ResMut<Frames>) {
        frames.0 += 1;
        for view in &views {
            commands.entity(view).insert(Name::new("previous view"));
            commands.entity(view).despawn();
            commands.entity(view).insert(Name::new("too late"));
        }
        commands.spawn(View);
    }
    let mut app = cobuild::desktop::new_app();
    app.init_resource::<Frames>().add_systems(Update, racy);
    // A sub-app made after the policy was set gets it too (Bevy's render
    // world is added by DefaultPlugins, after `new_app`).
    let mut render = SubApp::new();
    render.init_resource::<Frames>();
    render.add_systems(Main, racy);
    render.update_schedule = Some(Main.intern());
    app.insert_sub_app(Render, render);
    for _ in 0..3 {
        app.update();
    }
    assert_eq!(app.world().resource::<Frames>().0, 3);
    let render = app.sub_app(Render);
    assert_eq!(render.world().resource::<Frames>().0, 3);
    // Without the policy the same frame is Bevy's panic.
    let crashed = std::panic::catch_unwind(|| {
        let mut bare = App::new();
        bare.init_resource::<Frames>().add_systems(Update, racy);
        for _ in 0..2 {
            bare.update();
        }
    });
    assert!(crashed.is_err());
}
