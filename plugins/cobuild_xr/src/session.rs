//! The OpenXR session (feature `openxr`): `bevy_mod_openxr`'s plugins with
//! Vulkan, Cobuild's action set from [`crate::bindings`], the action sync into
//! [`XrInput`], haptic pulses out, and the runtime's session states into
//! [`XrPresence`].
//!
//! ```ignore
//! match cobuild_xr::session::probe() {
//!     Ok(found) => { app.add_plugins(cobuild_xr::session::xr_plugins(DefaultPlugins))
//!                       .add_plugins((XrPlugin::default(), OpenXrPlugin)); }
//!     Err(why) => { /* desktop, saying why */ }
//! }
//! ```
//!
//! The tracking space is OpenXR's STAGE: its floor is the tracked floor, at the
//! scene's y = 0, so the site is at real scale under the worker's feet.

use std::borrow::Cow;

use bevy::app::PluginGroupBuilder;
use bevy::prelude::*;
use bevy_mod_openxr::action_binding::{OxrSendActionBindings, OxrSuggestActionBinding};
use bevy_mod_openxr::action_set_attaching::OxrAttachActionSet;
use bevy_mod_openxr::action_set_syncing::{OxrActionSetSyncSet, OxrSyncActionSet};
use bevy_mod_openxr::exts::{OxrEnabledExtensions, OxrExtensions};
use bevy_mod_openxr::init::OxrInitPlugin;
use bevy_mod_openxr::poll_events::{OxrEventHandlerExt, OxrEventIn};
use bevy_mod_openxr::resources::OxrInstance;
use bevy_mod_openxr::session::OxrSession;
use bevy_mod_openxr::types::AppInfo;
use bevy_mod_openxr::{add_xr_plugins, openxr_session_available, openxr_session_running};
use bevy_mod_xr::session::{
    XrPreDestroySession, XrSessionCreated, XrState, XrTracker, XrTrackingRoot,
};
use bevy_mod_xr::spaces::{XrSpaceLocationFlags, XrSpaceSyncSet};

use crate::bindings::{self, Action};
use crate::input::{HapticPulse, XrInput, XrOrigin};
use crate::runtime::Unavailable;
use crate::{XrPresence, XrSettings};
use cobuild_pointer::PointerSource;

/// What [`probe`] found: the runtime and the headset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Found {
    pub runtime: String,
    pub system: String,
}

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} with {}", self.runtime, self.system)
    }
}

/// Asks the OpenXR loader and runtime, before the app is built, whether a VR
/// session can start: the loader opens, the runtime answers and offers Vulkan,
/// and a head-mounted display is there. The instance it makes is dropped
/// again; the session's own comes from `bevy_mod_openxr`.
pub fn probe() -> Result<Found, Unavailable> {
    // What bevy_mod_openxr opens, so a yes here is a yes there.
    let entry =
        unsafe { openxr::Entry::load() }.map_err(|e| Unavailable::NoLoader(e.to_string()))?;
    let failed = |what: &str, e: openxr::sys::Result| {
        Unavailable::SessionFailed(format!("{what} ({e:?}): {}", explain(e)))
    };
    let exts = entry
        .enumerate_extensions()
        .map_err(|e| failed("the runtime did not answer", e))?;
    if !exts.khr_vulkan_enable2 && !exts.khr_vulkan_enable {
        return Err(Unavailable::SessionFailed(
            "the runtime offers no Vulkan (XR_KHR_vulkan_enable2), which Cobuild renders with"
                .into(),
        ));
    }
    let mut want = openxr::ExtensionSet::default();
    want.khr_vulkan_enable2 = exts.khr_vulkan_enable2;
    want.khr_vulkan_enable = !exts.khr_vulkan_enable2;
    let instance = entry
        .create_instance(
            &openxr::ApplicationInfo {
                application_name: "Cobuild",
                application_version: 1,
                engine_name: "Bevy",
                engine_version: 19,
                api_version: openxr::Version::new(1, 0, 0),
            },
            &want,
            &[],
        )
        .map_err(|e| failed("the runtime refused an instance", e))?;
    let props = instance
        .properties()
        .map_err(|e| failed("the runtime did not describe itself", e))?;
    let runtime = format!("{} {}", props.runtime_name, props.runtime_version);
    let system = instance
        .system(openxr::FormFactor::HEAD_MOUNTED_DISPLAY)
        .map_err(|e| Unavailable::SessionFailed(format!("{runtime} ({e:?}): {}", explain(e))))?;
    let name = instance
        .system_properties(system)
        .map(|p| p.system_name)
        .unwrap_or_default();
    Ok(Found {
        runtime,
        system: if name.is_empty() {
            "an unnamed headset".into()
        } else {
            name
        },
    })
}

/// An OpenXR result in words for the log line.
pub fn explain(e: openxr::sys::Result) -> &'static str {
    use openxr::sys::Result as R;
    match e {
        R::ERROR_FORM_FACTOR_UNAVAILABLE => {
            "no headset is connected, or it is switched off or asleep"
        }
        R::ERROR_FORM_FACTOR_UNSUPPORTED => "the runtime has no head-mounted displays",
        R::ERROR_RUNTIME_UNAVAILABLE => {
            "the loader could not load the runtime its manifest names (is it installed, and running: SteamVR, monado-service?)"
        }
        R::ERROR_RUNTIME_FAILURE => "the runtime failed (is it installed and running?)",
        R::ERROR_INSTANCE_LOST => "the runtime went away",
        R::ERROR_EXTENSION_NOT_PRESENT => "the runtime lacks an extension Cobuild needs",
        R::ERROR_API_VERSION_UNSUPPORTED => "the runtime's OpenXR version is too old",
        R::ERROR_GRAPHICS_DEVICE_INVALID => "the runtime can't use this GPU",
        _ => "see the runtime's log",
    }
}

/// `bevy_mod_openxr`'s plugins in place of Bevy's renderer (which it adds
/// back, on the runtime's Vulkan device or, when OpenXR fails to start, on
/// the usual one), for Cobuild: its name, hand tracking and the
/// hand-interaction profile where the runtime has them.
pub fn xr_plugins<G: PluginGroup>(plugins: G) -> PluginGroupBuilder {
    let mut exts = OxrExtensions::default();
    exts.enable_hand_tracking();
    exts.raw_mut().ext_hand_interaction = true;
    // A headset's proximity sensor (Quest, Pico, Vive Focus …): taken off is
    // said by this event there, while the session may stay FOCUSED.
    exts.raw_mut().ext_user_presence = true;
    add_xr_plugins(plugins).set(OxrInitPlugin {
        app_info: AppInfo {
            name: Cow::Borrowed("Cobuild"),
            ..AppInfo::default()
        },
        exts,
        ..default()
    })
}

/// Cobuild's OpenXR glue, added with [`xr_plugins`] and [`crate::XrPlugin`]:
/// the action set and bindings, [`XrInput`] from the action sync each frame
/// (in `PreUpdate`, after the spaces are located), haptic pulses, and
/// [`XrPresence`] from the runtime's session states and user presence.
pub struct OpenXrPlugin;

impl Plugin for OpenXrPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<XrPresence>()
            .add_oxr_event_handler(session_state)
            .add_systems(Startup, create_actions.run_if(openxr_session_available))
            .add_systems(Startup, report_unavailable)
            .add_systems(OxrSendActionBindings, suggest_bindings)
            .add_systems(XrSessionCreated, (attach_actions, spawn_spaces))
            .add_systems(XrPreDestroySession, despawn_spaces)
            .add_systems(
                PreUpdate,
                (
                    sync_actions.before(OxrActionSetSyncSet),
                    read_actions
                        .after(OxrActionSetSyncSet)
                        .after(XrSpaceSyncSet),
                )
                    .run_if(openxr_session_running)
                    .run_if(resource_exists::<Actions>),
            )
            .add_systems(
                Update,
                play_haptics
                    .in_set(crate::XrSystems::Input)
                    .after(crate::input::haptics)
                    .run_if(openxr_session_running)
                    .run_if(resource_exists::<Actions>),
            )
            .add_systems(Update, (mark_origin, session_gone).in_set(crate::XrSystems::Input));
    }
}

/// Cobuild's action set.
#[derive(Resource)]
pub struct Actions {
    pub set: openxr::ActionSet,
    pub aim: openxr::Action<openxr::Posef>,
    pub select: openxr::Action<bool>,
    pub talk: openxr::Action<bool>,
    pub approve: openxr::Action<bool>,
    pub grip: openxr::Action<bool>,
    pub locomotion: openxr::Action<openxr::Vector2f>,
    pub haptic: openxr::Action<openxr::Haptic>,
    pub left: openxr::Path,
    pub right: openxr::Path,
}

impl Actions {
    fn raw(&self, a: Action) -> openxr::sys::Action {
        match a {
            Action::Aim => self.aim.as_raw(),
            Action::Select => self.select.as_raw(),
            Action::Talk => self.talk.as_raw(),
            Action::Approve => self.approve.as_raw(),
            Action::Grip => self.grip.as_raw(),
            Action::Locomotion => self.locomotion.as_raw(),
            Action::Haptic => self.haptic.as_raw(),
        }
    }
}

fn create_actions(instance: Res<OxrInstance>, mut commands: Commands) {
    let made = (|| -> openxr::Result<Actions> {
        let left = instance.string_to_path("/user/hand/left")?;
        let right = instance.string_to_path("/user/hand/right")?;
        let hands = [left, right];
        let set = instance.create_action_set("cobuild", "Cobuild", 0)?;
        let name = |a: Action| (a.name(), a.localized_name());
        let (n, l) = name(Action::Aim);
        let aim = set.create_action(n, l, &hands)?;
        let (n, l) = name(Action::Select);
        let select = set.create_action(n, l, &hands)?;
        let (n, l) = name(Action::Talk);
        let talk = set.create_action(n, l, &[])?;
        let (n, l) = name(Action::Approve);
        let approve = set.create_action(n, l, &[])?;
        let (n, l) = name(Action::Grip);
        let grip = set.create_action(n, l, &hands)?;
        let (n, l) = name(Action::Locomotion);
        let locomotion = set.create_action(n, l, &[])?;
        let (n, l) = name(Action::Haptic);
        let haptic = set.create_action(n, l, &hands)?;
        Ok(Actions {
            set,
            aim,
            select,
            talk,
            approve,
            grip,
            locomotion,
            haptic,
            left,
            right,
        })
    })();
    match made {
        Ok(a) => {
            commands.insert_resource(a);
        }
        Err(e) => error!(
            "VR controllers unavailable: the runtime refused Cobuild's actions: {e} ({})",
            explain(e)
        ),
    }
}

fn suggest_bindings(
    actions: Option<Res<Actions>>,
    settings: Res<XrSettings>,
    enabled: Option<Res<OxrEnabledExtensions>>,
    mut out: MessageWriter<OxrSuggestActionBinding>,
) {
    let Some(actions) = actions else { return };
    let hand_interaction = enabled.is_some_and(|e| e.raw().ext_hand_interaction);
    out.write_batch(suggestions(
        |a| actions.raw(a),
        settings.controls.talk_button,
        hand_interaction,
    ));
}

/// What Cobuild suggests to the runtime: every binding of every profile in
/// [`bindings::PROFILES`], one message each, with `raw` giving each action's
/// handle; a profile that needs an extension only when it is enabled.
pub fn suggestions(
    raw: impl Fn(Action) -> openxr::sys::Action,
    talk: bindings::TalkButton,
    hand_interaction: bool,
) -> Vec<OxrSuggestActionBinding> {
    let mut out = Vec::new();
    for profile in bindings::PROFILES {
        if bindings::required_extension(profile).is_some() && !hand_interaction {
            continue;
        }
        for b in bindings::suggested(profile, talk) {
            out.push(OxrSuggestActionBinding {
                action: raw(b.action),
                interaction_profile: Cow::Borrowed(profile),
                bindings: vec![Cow::Borrowed(b.path)],
            });
        }
    }
    out
}

fn attach_actions(actions: Option<Res<Actions>>, mut out: MessageWriter<OxrAttachActionSet>) {
    if let Some(a) = actions {
        out.write(OxrAttachActionSet(a.set.clone()));
    }
}

fn sync_actions(actions: Res<Actions>, mut out: MessageWriter<OxrSyncActionSet>) {
    out.write(OxrSyncActionSet(actions.set.clone()));
}

/// A hand's aim space (a child of the tracking root).
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct AimSpace(pub PointerSource);

/// The headset's space (OpenXR's VIEW).
#[derive(Component, Clone, Copy, Debug)]
pub struct HeadSpace;

fn spawn_spaces(actions: Option<Res<Actions>>, session: Res<OxrSession>, mut commands: Commands) {
    let Some(a) = actions else { return };
    for (hand, path) in [
        (PointerSource::LeftHand, a.left),
        (PointerSource::RightHand, a.right),
    ] {
        match session.create_action_space(&a.aim, path, Isometry3d::IDENTITY) {
            Ok(space) => {
                commands.spawn((
                    space,
                    XrSpaceLocationFlags::default(),
                    XrTracker,
                    AimSpace(hand),
                    Name::new(format!("{hand:?} aim")),
                ));
            }
            Err(e) => warn!("VR: no aim space for {hand:?}: {e}"),
        }
    }
    match session.create_reference_space(openxr::ReferenceSpaceType::VIEW, Isometry3d::IDENTITY) {
        Ok(view) => {
            commands.spawn((
                view.0,
                XrSpaceLocationFlags::default(),
                XrTracker,
                HeadSpace,
                Name::new("head"),
            ));
        }
        Err(e) => warn!("VR: no view space: {e}"),
    }
}

fn despawn_spaces(
    spaces: Query<Entity, Or<(With<AimSpace>, With<HeadSpace>)>>,
    mut commands: Commands,
) {
    for e in &spaces {
        commands.entity(e).despawn();
    }
}

/// The tracking root is where turning and teleporting move the worker.
fn mark_origin(
    roots: Query<Entity, (With<XrTrackingRoot>, Without<XrOrigin>)>,
    mut commands: Commands,
) {
    for e in &roots {
        commands.entity(e).insert(XrOrigin);
    }
}

/// A tracked pose in the scene: the root's transform times the space's.
fn scene_pose(
    root: &Transform,
    local: &Transform,
    flags: &XrSpaceLocationFlags,
) -> Option<Transform> {
    (flags.position_tracked || flags.rotation_tracked).then(|| root.mul_transform(*local))
}

fn read_actions(
    actions: Res<Actions>,
    session: Res<OxrSession>,
    roots: Query<&Transform, With<XrTrackingRoot>>,
    aims: Query<(&AimSpace, &Transform, &XrSpaceLocationFlags), Without<XrTrackingRoot>>,
    heads: Query<(&Transform, &XrSpaceLocationFlags), (With<HeadSpace>, Without<XrTrackingRoot>)>,
    mut input: ResMut<XrInput>,
) {
    let session: &openxr::Session<openxr::AnyGraphics> = &session;
    let root = roots.iter().next().copied().unwrap_or_default();
    let on = |a: &openxr::Action<bool>, path: openxr::Path| {
        a.state(session, path)
            .is_ok_and(|s| s.is_active && s.current_state)
    };
    let mut now = XrInput::default();
    for (hand, path, out) in [
        (PointerSource::LeftHand, actions.left, &mut now.left),
        (PointerSource::RightHand, actions.right, &mut now.right),
    ] {
        let active = actions.aim.is_active(session, path).unwrap_or(false);
        out.aim = aims
            .iter()
            .find(|(a, ..)| a.0 == hand)
            .filter(|_| active)
            .and_then(|(_, t, f)| scene_pose(&root, t, f));
        out.select = on(&actions.select, path);
        out.grip = on(&actions.grip, path);
    }
    now.talk = on(&actions.talk, openxr::Path::NULL);
    now.approve = on(&actions.approve, openxr::Path::NULL);
    now.stick = actions
        .locomotion
        .state(session, openxr::Path::NULL)
        .ok()
        .filter(|s| s.is_active)
        .map_or(Vec2::ZERO, |s| {
            Vec2::new(s.current_state.x, s.current_state.y)
        });
    now.head = heads
        .iter()
        .next()
        .and_then(|(t, f)| scene_pose(&root, t, f));
    input.set_if_neq(now);
}

fn play_haptics(
    actions: Res<Actions>,
    session: Res<OxrSession>,
    mut pulses: MessageReader<HapticPulse>,
) {
    let session: &openxr::Session<openxr::AnyGraphics> = &session;
    for p in pulses.read() {
        let path = match p.hand {
            PointerSource::LeftHand => actions.left,
            _ => actions.right,
        };
        let v = openxr::HapticVibration::new()
            .amplitude(p.amplitude.clamp(0.0, 1.0))
            .duration(openxr::Duration::from_nanos((p.duration * 1e9) as i64))
            .frequency(openxr::FREQUENCY_UNSPECIFIED);
        if let Err(e) = actions.haptic.apply_feedback(session, path, &v) {
            debug!("VR: haptic pulse not played: {e}");
        }
    }
}

/// What the runtime has said: the session's state, and whether the worker
/// wears the headset (`XR_EXT_user_presence`, where the runtime has it).
#[derive(Default)]
struct Said {
    state: Option<XrPresence>,
    absent: bool,
    /// FOCUSED reached once: changes after it are news.
    seen: bool,
}

/// The runtime's session state and user presence, as [`XrPresence`].
fn session_state(event: OxrEventIn, mut presence: ResMut<XrPresence>, mut said: Local<Said>) {
    match *event {
        openxr::Event::SessionStateChanged(s) => match presence_of(s.state()) {
            Some(p) => said.state = Some(p),
            None => return,
        },
        openxr::Event::UserPresenceChangedEXT(e) => {
            said.absent = !e.is_user_present();
            debug!("VR: the runtime says the worker is {}", if said.absent { "away" } else { "there" });
        }
        _ => return,
    }
    let Some(state) = said.state.clone() else { return };
    let now = worn(state, said.absent);
    if *presence != now {
        // The states a session passes through as it starts are not news.
        said.seen |= now == XrPresence::Focused;
        if said.seen {
            info!("VR: {}", now.describe());
        } else {
            debug!("VR: starting: {now:?}");
        }
        *presence = now;
    }
}

/// A session the worker would see, with the headset off their head (its
/// proximity sensor says so), is one nobody sees: [`XrPresence::Idle`].
pub fn worn(state: XrPresence, absent: bool) -> XrPresence {
    if absent && state.is_visible() { XrPresence::Idle } else { state }
}

/// What an OpenXR session state means for the worker: FOCUSED — using the
/// app; VISIBLE — seeing it, the runtime's menu in front; IDLE, READY,
/// SYNCHRONIZED — not seeing it (headset off, asleep, starting); STOPPING;
/// EXITING or LOSS_PENDING — over.
pub fn presence_of(state: openxr::SessionState) -> Option<XrPresence> {
    use openxr::SessionState as S;
    Some(match state {
        S::FOCUSED => XrPresence::Focused,
        S::VISIBLE => XrPresence::Visible,
        S::IDLE | S::READY | S::SYNCHRONIZED => XrPresence::Idle,
        S::STOPPING => XrPresence::Stopping,
        S::EXITING | S::LOSS_PENDING => XrPresence::Ended,
        _ => return None,
    })
}

/// OpenXR failed after the probe (the runtime's Vulkan device, …):
/// `bevy_mod_openxr` went on with the desktop renderer; say so once.
fn report_unavailable(
    state: Option<Res<XrState>>,
    settings: Option<Res<XrSettings>>,
    mut presence: ResMut<XrPresence>,
) {
    if state.as_deref().is_none_or(|s| *s == XrState::Unavailable) {
        let why = "the OpenXR session did not start (the error is above)";
        *presence = XrPresence::Unavailable(why.into());
        if settings.is_none_or(|s| s.mode != crate::XrRequest::Require) {
            warn!("VR play mode unavailable: {why}; continuing in desktop mode");
        }
    }
}

/// The session was destroyed (the runtime exited it): desktop mode goes on.
fn session_gone(
    state: Option<Res<XrState>>,
    mut presence: ResMut<XrPresence>,
    mut last: Local<Option<XrState>>,
) {
    let Some(state) = state else { return };
    if *last != Some(*state) {
        if matches!(*last, Some(XrState::Exiting { .. })) && *state == XrState::Available {
            *presence = XrPresence::Ended;
            info!("VR: the session ended; the desktop window goes on");
        }
        *last = Some(*state);
    }
}
