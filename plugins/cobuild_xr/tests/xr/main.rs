//! The XR pieces that need no headset: the binding table against the spec's
//! profile paths, the runtime search and the fall-back decision, and the
//! controller glue in a headless app with synthetic poses — a pose pointing
//! at panel 501 selects panel 501; the approve button approves only when the
//! dialogue allows it; the talk button is push-to-talk; the stick turns and
//! teleports; the left grip carries the chat panel.

use std::time::Duration;

use bevy::prelude::*;
use cobuild_dialogue::conversation::Conversation;
use cobuild_dialogue::{ApproveRequested, Dialogue, DialoguePlugin, SendMessage};
use cobuild_pointer::{PickBox, Pointable, PointerPlugin, PointerSource, Selected, Role};
use cobuild_task::{Site, TaskState};
use cobuild_testkit::{Headless, HeadlessApp};
use cobuild_xr::bindings::{self, Action, TalkButton};
use cobuild_xr::input::{self, HapticPulse, XrCommand, XrInput, XrOrigin};
use cobuild_xr::runtime::{self, Decision, Unavailable};
use cobuild_xr::{XrPlugin, XrRequest};

#[test]
fn every_suggested_binding_is_a_valid_path_of_its_profile() {
    for talk in [TalkButton::Lower, TalkButton::Upper] {
        for profile in bindings::PROFILES {
            let table = bindings::suggested(profile, talk);
            assert!(!table.is_empty(), "{profile}");
            for b in &table {
                bindings::check(profile, b).unwrap_or_else(|e| panic!("{e}"));
            }
            // Every profile can point and select.
            for need in [Action::Aim, Action::Select] {
                assert!(
                    table.iter().any(|b| b.action == need),
                    "{profile} lacks {need:?}"
                );
            }
            // No path is bound twice.
            for (i, b) in table.iter().enumerate() {
                assert!(
                    table[i + 1..].iter().all(|o| o.path != b.path),
                    "{profile}: {} twice",
                    b.path
                );
            }
        }
    }
    // Controllers (not bare hands) have talk, approve and haptics.
    for profile in [
        bindings::OCULUS_TOUCH,
        bindings::VALVE_INDEX,
        bindings::HTC_VIVE,
        bindings::KHR_SIMPLE,
    ] {
        let table = bindings::suggested(profile, TalkButton::Lower);
        for need in [Action::Talk, Action::Approve, Action::Haptic] {
            assert!(
                table.iter().any(|b| b.action == need),
                "{profile} lacks {need:?}"
            );
        }
    }
    assert_eq!(
        bindings::required_extension(bindings::HAND_INTERACTION),
        Some("XR_EXT_hand_interaction")
    );
    // The swap: B talks, A approves.
    let upper = bindings::suggested(bindings::OCULUS_TOUCH, TalkButton::Upper);
    let talk = upper.iter().find(|b| b.action == Action::Talk).unwrap();
    assert_eq!(talk.path, "/user/hand/right/input/b/click");
    // Action names are valid OpenXR names.
    for a in Action::ALL {
        assert!(
            a.name()
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "-_.".contains(c))
        );
    }
}

#[test]
fn the_checker_refuses_paths_the_spec_does_not_have() {
    use bindings::{Binding, check};
    let bad = [
        // X is on the left Touch controller only.
        (
            bindings::OCULUS_TOUCH,
            Action::Talk,
            "/user/hand/right/input/x/click",
        ),
        // The simple controller has no thumbstick.
        (
            bindings::KHR_SIMPLE,
            Action::Locomotion,
            "/user/hand/right/input/thumbstick",
        ),
        // A pose action on a button.
        (
            bindings::VALVE_INDEX,
            Action::Aim,
            "/user/hand/right/input/a/click",
        ),
        // Hands have no haptics.
        (
            bindings::HAND_INTERACTION,
            Action::Haptic,
            "/user/hand/right/output/haptic",
        ),
        // Not a hand.
        (
            bindings::HTC_VIVE,
            Action::Select,
            "/user/head/input/trigger/click",
        ),
        (
            bindings::HTC_VIVE,
            Action::Select,
            "/user/hand/middle/input/trigger/click",
        ),
    ];
    for (profile, action, path) in bad {
        assert!(
            check(profile, &Binding { action, path }).is_err(),
            "{path} on {profile}"
        );
    }
    // A boolean action on a float component is fine (the runtime thresholds it).
    let ok = Binding {
        action: Action::Select,
        path: "/user/hand/right/input/trigger/value",
    };
    check(bindings::OCULUS_TOUCH, &ok).unwrap();
}

#[test]
fn the_runtime_is_found_where_the_openxr_loader_looks() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let etc = dir.path().join("etc");
    std::fs::create_dir_all(&home).unwrap();
    let env = |pairs: Vec<(&'static str, String)>| {
        move |k: &str| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.clone())
    };
    // Nothing installed: the line names every place looked in.
    let none = runtime::find_runtime(env(vec![
        ("HOME", home.display().to_string()),
        ("XDG_CONFIG_DIRS", etc.display().to_string()),
    ]));
    let Err(why @ Unavailable::NoRuntime { .. }) = none else {
        panic!("{none:?}")
    };
    let line = why.to_string();
    assert!(
        line.contains(&format!("{}/.config/openxr/1", home.display())),
        "{line}"
    );
    assert!(
        line.contains(&format!("{}/openxr/1", etc.display())),
        "{line}"
    );
    assert!(line.contains("XR_RUNTIME_JSON is not set"), "{line}");
    // Monado's manifest in the system config dir, its library beside it.
    let sys = etc.join("openxr/1");
    std::fs::create_dir_all(&sys).unwrap();
    std::fs::write(sys.join("libopenxr_monado.so"), b"").unwrap();
    std::fs::write(
        sys.join("active_runtime.json"),
        r#"{"file_format_version": "1.0.0", "runtime": {"name": "Monado", "library_path": "./libopenxr_monado.so"}}"#,
    )
    .unwrap();
    let found = runtime::find_runtime(env(vec![
        ("HOME", home.display().to_string()),
        ("XDG_CONFIG_DIRS", etc.display().to_string()),
    ]));
    assert_eq!(found, Ok(sys.join("active_runtime.json")));
    // XR_RUNTIME_JSON wins, and a manifest whose library is gone is named.
    let broken = dir.path().join("steamvr.json");
    std::fs::write(
        &broken,
        r#"{"runtime": {"library_path": "/nonexistent/vrclient.so"}}"#,
    )
    .unwrap();
    let e = runtime::find_runtime(env(vec![("XR_RUNTIME_JSON", broken.display().to_string())]))
        .unwrap_err();
    let line = e.to_string();
    assert!(
        line.contains("steamvr.json") && line.contains("/nonexistent/vrclient.so is not there"),
        "{line}"
    );
    std::fs::write(&broken, "not json").unwrap();
    let e = runtime::find_runtime(env(vec![("XR_RUNTIME_JSON", broken.display().to_string())]))
        .unwrap_err();
    assert!(e.to_string().contains("not JSON"), "{e}");
}

#[test]
fn without_a_runtime_xr_falls_back_and_require_is_an_error() {
    let none = || {
        Err(Unavailable::NoRuntime {
            looked_in: vec!["/etc/openxr/1".into()],
        })
    };
    assert_eq!(
        runtime::decide(XrRequest::Off, none()),
        Ok(Decision::Desktop)
    );
    let Ok(Decision::FallBack(line)) = runtime::decide(XrRequest::Auto, none()) else {
        panic!()
    };
    assert!(
        line.starts_with("VR play mode unavailable: no OpenXR runtime is installed"),
        "{line}"
    );
    assert!(line.ends_with("continuing in desktop mode"), "{line}");
    let err = runtime::decide(XrRequest::Require, none()).unwrap_err();
    assert!(matches!(err.0, Unavailable::NoRuntime { .. }), "{err:?}");
    assert!(
        err.to_string().starts_with("--xr=require: VR play mode unavailable"),
        "{err}"
    );
    let m = std::path::PathBuf::from("/etc/openxr/1/active_runtime.json");
    assert_eq!(
        runtime::decide(XrRequest::Auto, Ok(m.clone())),
        Ok(Decision::Xr { manifest: m })
    );
}

#[test]
fn the_teleport_arc_lands_on_the_floor_ahead_and_the_panel_faces_the_worker() {
    // Aimed 30° down from 1.2 m: lands ahead on the floor, within range.
    let pose = Transform::from_xyz(0.0, 1.2, 0.0)
        .with_rotation(Quat::from_rotation_x(-30f32.to_radians()));
    let hit = input::teleport_target(&pose, 0.0, 12.0).unwrap();
    assert!(hit.y == 0.0 && hit.z < -1.0 && hit.x.abs() < 1e-4, "{hit}");
    // Aimed up, far: beyond 12 m, no target.
    let up =
        Transform::from_xyz(0.0, 1.2, 0.0).with_rotation(Quat::from_rotation_x(40f32.to_radians()));
    assert_eq!(input::teleport_target(&up, 0.0, 2.0), None);
    // The panel: 0.6 m in front, below the eyes, its +Z towards the head.
    let head = Transform::from_xyz(1.0, 1.7, 2.0).with_rotation(Quat::from_rotation_y(0.5));
    let panel = input::panel_within_reach(&head);
    let to_head = head.translation - panel.translation;
    let to_head = Vec3::new(to_head.x, 0.0, to_head.z).normalize();
    assert!(
        (panel.rotation * Vec3::Z).dot(to_head) > 0.999,
        "its face (+Z) towards the worker"
    );
    let flat = Vec2::new(
        panel.translation.x - head.translation.x,
        panel.translation.z - head.translation.z,
    );
    assert!(
        (flat.length() - 0.6).abs() < 1e-4
            && (head.translation.y - panel.translation.y - 0.3).abs() < 1e-4
    );
    assert!((panel.rotation * Vec3::Y).dot(Vec3::Y) > 0.999, "upright");
    // To the left of the line of sight, out of the way of pointing ahead.
    let look = head.rotation * Vec3::NEG_Z;
    let angle = Vec2::new(look.x, look.z).angle_to(flat).to_degrees();
    assert!((angle.abs() - 35.0).abs() < 0.1, "{angle}");
    assert!(head.rotation.inverse().mul_vec3(panel.translation - head.translation).x < 0.0, "on the left");
}

/// Two pointable boxes (panel 501 at x = 0, stud 602 at x = 2), 3 m ahead,
/// the dialogue on the TOML drywall lab, and the XR glue.
fn app() -> HeadlessApp {
    let conv = Conversation::new(&Site::drywall_lab());
    Headless::new()
        .with_assets()
        .frame(Duration::from_millis(20))
        .build_with(move |app| {
            app.add_plugins((
                PointerPlugin::default(),
                DialoguePlugin::default(),
                XrPlugin::default(),
                cobuild_voice::VoicePlugin::default(),
            ))
            .insert_resource(Dialogue::new(conv))
            .insert_resource(cobuild_session::SiteTasks::new(TaskState::new(Site::drywall_lab())));
            let w = app.world_mut();
            for (id, role, x) in [
                ("501", Role::Target, 0.0),
                ("602", Role::Destination, 2.0),
            ] {
                w.spawn((
                    Transform::from_xyz(x, 1.0, -3.0),
                    Pointable {
                        id: id.into(),
                        role,
                    },
                    PickBox {
                        half_extents: Vec3::new(0.5, 1.0, 0.05),
                    },
                ));
            }
            w.spawn((Transform::default(), XrOrigin));
        })
}

/// A right aim pose from 1.5 m up at the origin towards `at`.
fn aim_at(at: Vec3) -> Transform {
    Transform::from_xyz(0.0, 1.5, 0.0).looking_at(at, Vec3::Y)
}

/// The robot restates a task and the worker says yes: `OKAY!!!`, approval allowed.
fn confirm_a_task(h: &mut HeadlessApp) {
    for text in ["panel 504 to stud 606", "yes"] {
        h.send(SendMessage {
            text: text.into(),
            selections: vec![],
        });
        h.steps(3);
    }
    assert!(h.resource::<Dialogue>().can_approve());
}

fn set(h: &mut HeadlessApp, f: impl FnOnce(&mut XrInput)) {
    let mut i = *h.resource::<XrInput>();
    f(&mut i);
    h.app.insert_resource(i);
    h.step();
}

#[test]
fn a_controller_pointing_at_panel_501_selects_it_on_the_trigger() {
    let mut h = app();
    h.steps(3); // the pick index
    set(&mut h, |i| {
        i.right.aim = Some(aim_at(Vec3::new(0.0, 1.0, -3.0)))
    });
    h.step();
    assert!(
        h.drain::<Selected>().is_empty(),
        "pointing alone selects nothing"
    );
    let pulses = h.drain::<HapticPulse>();
    assert!(
        pulses
            .iter()
            .any(|p| p.hand == PointerSource::RightHand && p.amplitude < 0.5),
        "hover pulse: {pulses:?}"
    );
    set(&mut h, |i| i.right.select = true);
    let sel = h.drain::<Selected>();
    assert_eq!(sel.len(), 1, "{sel:?}");
    assert_eq!(
        (sel[0].element_id.as_str(), sel[0].pointer, sel[0].selected),
        ("501", PointerSource::RightHand, true)
    );
    assert!(
        h.drain::<HapticPulse>().iter().any(|p| p.amplitude > 0.5),
        "select pulse"
    );
    // Held: no repeat. Released and aimed at the stud, pressed again: 602.
    h.step();
    assert!(h.drain::<Selected>().is_empty());
    h.step();
    assert!(h.drain::<Selected>().is_empty());
    set(&mut h, |i| {
        i.right.select = false;
        i.right.aim = Some(aim_at(Vec3::new(2.0, 1.0, -3.0)));
    });
    set(&mut h, |i| i.right.select = true);
    let sel = h.drain::<Selected>();
    assert_eq!(
        sel.iter()
            .map(|s| s.element_id.as_str())
            .collect::<Vec<_>>(),
        ["602"]
    );
}

#[test]
fn the_talk_and_approve_buttons_are_commands_on_their_edges() {
    let mut h = app();
    h.step();
    // Approve: one command per press, none while held or on release.
    set(&mut h, |i| i.approve = true);
    assert_eq!(h.drain::<XrCommand>(), [XrCommand::Approve]);
    h.step();
    set(&mut h, |i| i.approve = false);
    assert!(h.drain::<XrCommand>().is_empty());
    // Talk: pressed and released, one command each.
    set(&mut h, |i| i.talk = true);
    let mut talk = h.drain::<XrCommand>();
    for _ in 0..3 {
        h.step();
        talk.extend(h.drain::<XrCommand>());
    }
    set(&mut h, |i| i.talk = false);
    talk.extend(h.drain::<XrCommand>());
    assert_eq!(talk, [XrCommand::Talk { pressed: true }, XrCommand::Talk { pressed: false }]);
}

/// Both grips squeezed together: one stop, as the second closes; one grip
/// alone is none, and the release is none.
#[test]
fn both_grips_together_are_one_stop_and_one_grip_is_none() {
    let mut h = app();
    h.step();
    set(&mut h, |i| i.left.grip = true);
    h.step();
    assert!(h.drain::<XrCommand>().is_empty(), "the left grip alone");
    set(&mut h, |i| i.right.grip = true);
    let mut stop = h.drain::<XrCommand>();
    for _ in 0..3 {
        h.step();
        stop.extend(h.drain::<XrCommand>());
    }
    set(&mut h, |i| i.left.grip = false);
    set(&mut h, |i| i.right.grip = false);
    stop.extend(h.drain::<XrCommand>());
    assert_eq!(stop, [XrCommand::Stop]);
    // The right grip first, then the left: the same.
    set(&mut h, |i| i.right.grip = true);
    set(&mut h, |i| i.left.grip = true);
    assert_eq!(h.drain::<XrCommand>(), [XrCommand::Stop]);
}

#[test]
fn the_stick_snap_turns_once_per_flick_and_teleports_on_release() {
    let mut h = app();
    let head = Transform::from_xyz(0.0, 1.7, 0.0);
    set(&mut h, |i| i.head = Some(head));
    let yaw = |h: &mut HeadlessApp| {
        let w = h.app.world_mut();
        let mut q = w.query_filtered::<&Transform, With<XrOrigin>>();
        let t = q.single(w).unwrap();
        (
            t.rotation.to_euler(EulerRot::YXZ).0.to_degrees(),
            t.translation,
        )
    };
    set(&mut h, |i| i.stick = Vec2::new(1.0, 0.0));
    h.steps(5);
    assert!(
        (yaw(&mut h).0 + 45.0).abs() < 0.01,
        "one 45° turn right: {:?}",
        yaw(&mut h)
    );
    set(&mut h, |i| i.stick = Vec2::ZERO);
    set(&mut h, |i| i.stick = Vec2::new(-1.0, 0.0));
    set(&mut h, |i| i.stick = Vec2::ZERO);
    assert!(yaw(&mut h).0.abs() < 0.01, "and back: {:?}", yaw(&mut h));
    // Forward: the arc aims 30° down; released: the head lands on the target.
    let pose = Transform::from_xyz(0.0, 1.2, 0.0)
        .with_rotation(Quat::from_rotation_x(-30f32.to_radians()));
    set(&mut h, |i| {
        i.right.aim = Some(pose);
        i.stick = Vec2::new(0.0, 1.0);
    });
    let target = h.resource::<input::TeleportAim>().0.expect("a target");
    set(&mut h, |i| i.stick = Vec2::ZERO);
    let (_, at) = yaw(&mut h);
    assert!(
        (at.x - (target.x - head.translation.x)).abs() < 1e-4
            && (at.z - (target.z - head.translation.z)).abs() < 1e-4,
        "{at} vs {target}"
    );
    assert_eq!(h.resource::<input::TeleportAim>().0, None);
}

#[test]
fn the_chat_panel_comes_within_reach_when_the_worker_is_first_seen() {
    use cobuild_xr::XrPresence;
    // The chat keeps its panels: XR asks it to place them.
    let (mut h, panel, _context) = panel_app();
    let far = Transform::from_xyz(-0.9, 1.4, 4.2);
    *h.app.world_mut().get_mut::<Transform>(panel).unwrap() = far;
    let at = |h: &HeadlessApp| *h.app.world().get::<Transform>(panel).unwrap();
    let head = Transform::from_xyz(2.0, 1.7, 1.0).with_rotation(Quat::from_rotation_y(1.0));
    // Tracked but not yet visible (the session is starting): it stays.
    set(&mut h, |i| i.head = Some(head));
    assert_eq!(at(&h), far);
    h.app.insert_resource(XrPresence::Focused);
    h.step();
    let placed = at(&h);
    assert!(
        placed
            .translation
            .distance(input::panel_within_reach(&head).translation)
            < 1e-5,
        "{placed:?}"
    );
    // The worker walks away: the panel stays where it was put (grab it to move it).
    set(&mut h, |i| i.head = Some(Transform::from_xyz(-3.0, 1.7, 0.0)));
    h.steps(3);
    assert_eq!(at(&h), placed);
}

/// The left grip takes the chat panel: it keeps its place relative to the
/// hand while held, and stays where it was let go.
#[test]
fn the_left_grip_moves_the_chat_panel_with_the_hand() {
    let (mut h, panel, _context) = panel_app();
    let at = |h: &HeadlessApp| *h.app.world().get::<Transform>(panel).unwrap();
    let start = Transform::from_xyz(0.0, 1.4, -1.0);
    *h.app.world_mut().get_mut::<Transform>(panel).unwrap() = start;
    let hand = Transform::from_xyz(0.0, 1.2, -0.5);
    set(&mut h, |i| i.left.aim = Some(hand));
    set(&mut h, |i| i.left.grip = true);
    assert!(at(&h).translation.distance(start.translation) < 1e-5, "taken where it is");
    let moved = Transform::from_xyz(0.5, 1.0, -0.5);
    set(&mut h, |i| i.left.aim = Some(moved));
    let held = at(&h);
    assert!(held.translation.distance(start.translation + Vec3::new(0.5, -0.2, 0.0)) < 1e-4, "{held:?}");
    set(&mut h, |i| i.left.grip = false);
    set(&mut h, |i| i.left.aim = Some(hand));
    assert_eq!(at(&h), held, "let go, it stays");
    // Both grips are the stop, not a grab: the panel stays where it is.
    set(&mut h, |i| {
        i.left.grip = true;
        i.right.grip = true;
    });
    set(&mut h, |i| i.left.aim = Some(moved));
    assert_eq!(at(&h), held, "both grips do not move it");
}

#[cfg(feature = "openxr")]
#[test]
fn the_probe_on_a_machine_without_a_headset_says_why() {
    // This machine and CI have no runtime (or no loader): the real loader,
    // asked, says so in words, naming what is missing.
    let Err(why) = cobuild_xr::session::probe() else {
        eprintln!("a headset is connected here; nothing to check");
        return;
    };
    let line = why.to_string();
    match &why {
        Unavailable::NoLoader(_) => assert!(line.contains("libopenxr_loader.so"), "{line}"),
        Unavailable::SessionFailed(_) => {
            assert!(line.contains("runtime") || line.contains("headset"), "{line}")
        }
        other => panic!("unexpected: {other:?}"),
    }
    // And every OpenXR failure a probe can meet has words.
    use openxr::sys::Result as R;
    for r in [
        R::ERROR_FORM_FACTOR_UNAVAILABLE,
        R::ERROR_RUNTIME_UNAVAILABLE,
        R::ERROR_RUNTIME_FAILURE,
        R::ERROR_API_VERSION_UNSUPPORTED,
    ] {
        assert_ne!(cobuild_xr::session::explain(r), "see the runtime's log", "{r:?}");
    }
}

/// The XR glue with the world chat panel's egui running (no renderer: the
/// panel's camera gets its size from its image as Bevy's camera system gives
/// it), the panel 1 m ahead of a worker at the origin.
fn panel_app() -> (HeadlessApp, Entity, Entity) {
    use bevy::ecs::system::RunSystemOnce as _;
    let mut h = {
        let conv = Conversation::new(&Site::drywall_lab());
        Headless::new()
            .with_assets()
            .frame(Duration::from_millis(20))
            .build_with(move |app| {
                app.init_asset::<Image>()
                    .init_asset::<bevy::shader::Shader>()
                    .init_resource::<bevy::render::texture::ManualTextureViews>()
                    .add_plugins(bevy::window::WindowPlugin {
                        primary_window: None,
                        exit_condition: bevy::window::ExitCondition::DontExit,
                        ..default()
                    })
                    .add_plugins(bevy::input::InputPlugin)
                    .add_systems(PostStartup, bevy::render::camera::camera_system)
                    .add_systems(PostUpdate, bevy::render::camera::camera_system)
                    .add_plugins((
                        bevy_egui::EguiPlugin::default(),
                        PointerPlugin::default(),
                        DialoguePlugin::default(),
                        cobuild_chat::ChatPlugin::default(),
                        XrPlugin::default(),
                    ))
                    .insert_resource(Dialogue::new(conv))
            .insert_resource(cobuild_session::SiteTasks::new(TaskState::new(Site::drywall_lab())));
            })
    };
    let w = h.app.world_mut();
    let panel = w
        .run_system_once(
            |mut commands: Commands,
             mut images: ResMut<Assets<Image>>,
             mut meshes: ResMut<Assets<Mesh>>,
             mut materials: ResMut<Assets<StandardMaterial>>| {
                cobuild_chat::world::spawn_world_panel(
                    &mut commands,
                    &mut images,
                    &mut meshes,
                    &mut materials,
                    Transform::from_xyz(0.0, 1.4, -1.0),
                    Vec2::new(0.8, 0.6),
                    UVec2::new(1200, 900),
                )
            },
        )
        .unwrap();
    let context = h
        .app
        .world()
        .get::<cobuild_chat::world::WorldChatPanel>(panel)
        .unwrap()
        .context;
    (h, panel, context)
}

/// The world point of an egui position on the panel (the inverse of the ray's
/// hit → UV → egui mapping).
fn on_panel(h: &HeadlessApp, panel: Entity, at: bevy_egui::egui::Pos2) -> Vec3 {
    let p = h.app.world().get::<cobuild_chat::world::WorldChatPanel>(panel).unwrap();
    let t = h.app.world().get::<Transform>(panel).unwrap();
    let uv = Vec2::new(at.x, at.y) / p.points();
    t.transform_point(Vec3::new((uv.x - 0.5) * p.size.x, (0.5 - uv.y) * p.size.y, 0.0))
}

#[test]
fn the_trigger_on_the_panels_approve_button_approves_only_when_allowed() {
    use cobuild_chat::world::WorldPanelLayout;
    let (mut h, panel, context) = panel_app();
    h.steps(4);
    let button = |h: &HeadlessApp| {
        h.app
            .world()
            .get::<WorldPanelLayout>(context)
            .and_then(|b| b.approve)
            .expect("the panel drew its Approve button")
    };
    let press = |h: &mut HeadlessApp| {
        let target = on_panel(h, panel, button(h).center());
        set(h, |i| {
            i.right.aim = Some(Transform::from_xyz(0.1, 1.5, 0.0).looking_at(target, Vec3::Y));
            i.right.select = false;
        });
        h.step();
        set(h, |i| i.right.select = true);
        let mut approved = 0;
        for _ in 0..4 {
            approved += h.drain::<ApproveRequested>().len();
            h.step();
        }
        set(h, |i| i.right.select = false);
        approved + h.drain::<ApproveRequested>().len()
    };
    // Nothing confirmed: the trigger on Approve does nothing (the button is off).
    assert_eq!(press(&mut h), 0, "approve before OKAY!!!");
    // The robot restates a task and the worker says yes: OKAY!!!, and now it does.
    confirm_a_task(&mut h);
    h.steps(2);
    assert_eq!(press(&mut h), 1, "one approve from one trigger pull");
    // The ray stopped at the panel: nothing behind it was selected.
    assert!(h.drain::<cobuild_pointer::Selected>().is_empty());
}

#[test]
fn the_time_bar_and_the_robots_reply_are_readable_on_the_panel_placed_within_reach() {
    use cobuild_chat::world::{WorldChatPanel, WorldPanelLayout};
    use cobuild_xr::XrPresence;
    let (mut h, panel, context) = panel_app();
    // The worker is seen: the panel comes within reach of the eyes.
    let head = Transform::from_xyz(0.3, 1.65, 0.2).with_rotation(Quat::from_rotation_y(0.4));
    set(&mut h, |i| i.head = Some(head));
    h.app.insert_resource(XrPresence::Focused);
    h.app.world_mut().resource_mut::<cobuild_chat::ChatState>().robot_status =
        Some("robot: placing panel 504 on stud 606".into());
    // A restatement from the robot, in the message area.
    confirm_a_task(&mut h);
    h.steps(3);
    let p = h.app.world().get::<WorldChatPanel>(panel).unwrap().clone();
    let at = *h.app.world().get::<Transform>(panel).unwrap();
    let distance = head.translation.distance(at.translation);
    assert!((0.4..0.9).contains(&distance), "within reach: {distance} m");
    let text = h
        .app
        .world()
        .get::<WorldPanelLayout>(context)
        .expect("the panel drew")
        .text;
    for (what, points) in [
        ("time bar", text.time_bar),
        ("robot status", text.robot_status),
        ("robot's reply", text.reply),
    ] {
        let points = points.unwrap_or_else(|| panic!("the panel drew no {what}"));
        let l = p.legibility(points, distance);
        eprintln!(
            "{what}: {points} pt, capitals {:.0} arcmin and {:.1} texels at {distance:.2} m",
            l.cap_arcmin, l.cap_texels
        );
        assert!(l.cap_arcmin >= 20.0, "{what}: {l:?}");
        assert!(l.cap_texels >= 9.0, "{what}: {l:?}");
    }
    // The zoom took: egui lays the panel out in points, the texture in texels.
    let mut ctx = h
        .app
        .world_mut()
        .get_mut::<bevy_egui::EguiContext>(context)
        .unwrap();
    assert_eq!(ctx.get_mut().pixels_per_point(), WorldChatPanel::TEXELS_PER_POINT);
}

#[cfg(feature = "openxr")]
#[test]
fn the_runtime_is_told_every_binding_and_session_states_mean_what_they_should() {
    use cobuild_xr::XrPresence;
    use cobuild_xr::session::{presence_of, suggestions, worn};
    use openxr::SessionState as S;
    // Each action a distinct handle, to see which one each suggestion names.
    let raw = |a: Action| {
        <openxr::sys::Action as openxr::sys::Handle>::from_raw(1 + Action::ALL.iter().position(|b| *b == a).unwrap() as u64)
    };
    let without = suggestions(raw, TalkButton::Lower, false);
    let with = suggestions(raw, TalkButton::Lower, true);
    let profiles = |v: &[bevy_mod_openxr::action_binding::OxrSuggestActionBinding]| {
        let mut p: Vec<String> = v.iter().map(|s| s.interaction_profile.to_string()).collect();
        p.dedup();
        p
    };
    assert!(!profiles(&without).contains(&bindings::HAND_INTERACTION.to_string()));
    assert_eq!(profiles(&with).len(), bindings::PROFILES.len());
    for s in &with {
        assert_eq!(s.bindings.len(), 1);
        let table = bindings::suggested(&s.interaction_profile, TalkButton::Lower);
        let b = table
            .iter()
            .find(|b| b.path == s.bindings[0])
            .unwrap_or_else(|| panic!("{} not in the table", s.bindings[0]));
        assert_eq!(s.action, raw(b.action), "{}", b.path);
    }
    let total: usize = bindings::PROFILES
        .iter()
        .map(|p| bindings::suggested(p, TalkButton::Lower).len())
        .sum();
    assert_eq!(with.len(), total);
    // The right A button talks by default; with `Upper` it approves.
    let a = "/user/hand/right/input/a/click";
    let find = |v: &[bevy_mod_openxr::action_binding::OxrSuggestActionBinding]| {
        v.iter()
            .find(|s| s.interaction_profile == bindings::OCULUS_TOUCH && s.bindings[0] == a)
            .unwrap()
            .action
    };
    assert_eq!(find(&with), raw(Action::Talk));
    assert_eq!(find(&suggestions(raw, TalkButton::Upper, true)), raw(Action::Approve));
    // Session states.
    assert_eq!(presence_of(S::FOCUSED), Some(XrPresence::Focused));
    assert_eq!(presence_of(S::VISIBLE), Some(XrPresence::Visible));
    for idle in [S::IDLE, S::READY, S::SYNCHRONIZED] {
        assert_eq!(presence_of(idle), Some(XrPresence::Idle));
        assert!(presence_of(idle).unwrap().pause_reason().is_some());
    }
    assert_eq!(presence_of(S::STOPPING), Some(XrPresence::Stopping));
    assert_eq!(presence_of(S::EXITING), Some(XrPresence::Ended));
    assert_eq!(presence_of(S::LOSS_PENDING), Some(XrPresence::Ended));
    assert!(XrPresence::Ended.pause_reason().is_none());
    // The proximity sensor (XR_EXT_user_presence): a session the worker
    // would see is idle while the headset is off their head; one they don't
    // see stays what it is, and on their head nothing changes.
    assert_eq!(worn(XrPresence::Focused, true), XrPresence::Idle);
    assert_eq!(worn(XrPresence::Visible, true), XrPresence::Idle);
    assert_eq!(worn(XrPresence::Stopping, true), XrPresence::Stopping);
    assert_eq!(worn(XrPresence::Ended, true), XrPresence::Ended);
    assert_eq!(worn(XrPresence::Focused, false), XrPresence::Focused);
}
