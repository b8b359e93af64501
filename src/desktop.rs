//! Desktop (dev) mode: a window with the lit site, the orbit camera and a status
//! line. Later plugins (pointer, chat, dialogue, robot) join the same app.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::WindowResolution;
use bevy_egui::input::EguiWantsInput;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};

use cobuild_dialogue::{
    ApprovalState, ApproveRequested, Backend, Dialogue, DialogueSet,
    DialogueSettings, SendMessage, TaskApproved, TaskCompleted, TaskFailed, TaskStarted,
};
use cobuild_pointer::{Hover, PointerSource};
use cobuild_task::{EventKind, Journal};

use crate::camera::{OrbitCamera, OrbitCameraPlugin, PointerOverUi};
use crate::cli::RunArgs;
use crate::config::{Config, DialogueBackend};
use crate::scene::{SiteModel, site_centre, site_to_bevy};

/// What the status line shows about where the state lives.
#[derive(Resource, Clone, Debug)]
pub struct SessionInfo {
    pub mode: String,
    pub journal: PathBuf,
    /// A line from start-up worth showing (recovered tasks, fall-backs).
    pub notice: Option<String>,
}

/// `--screenshot`: after `frames_left` frames, capture, check and save; then,
/// with a robot in the scene, hide it, capture again and count the pixels
/// that changed (the robot and its shadow, whatever its colours); exit.
#[derive(Resource, Clone, Debug)]
pub struct ScreenshotRequest {
    pub path: PathBuf,
    pub frames_left: u32,
    pub taken: bool,
    /// The first capture (RGB) and its figures, while the robot is hidden
    /// for the second.
    pub with_robot: Option<(Vec<u8>, ImageStats)>,
}

/// Frames between hiding the robot and the second capture.
const HIDDEN_FRAMES: u32 = 6;

/// The journal the app writes to: approvals and the conversation.
#[derive(Resource)]
pub struct AppJournal(pub std::sync::Mutex<Journal>);

/// `--say`: messages to send once the app runs.
#[derive(Resource, Default)]
pub struct ScriptedMessages(pub Vec<String>);

/// The app's session glue, headless-testable: scripted messages in; approvals,
/// starts, completions, failures and interruptions, and the conversation, out to
/// the [`AppJournal`]. Needs the [`Dialogue`] and [`AppJournal`] resources; the
/// robot comes with [`crate::robot::AppRobotPlugin`].
pub struct SessionPlugin;

impl Plugin for SessionPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<ScriptedMessages>().add_systems(
            Update,
            (
                send_scripted.before(DialogueSet::Respond),
                auto_approve
                    .before(DialogueSet::Respond)
                    .run_if(resource_exists::<AutoApprove>)
                    .run_if(resource_exists::<crate::robot::RobotTasks>),
                persist
                    .after(DialogueSet::Respond)
                    .after(cobuild_robot::RobotSet::Drive),
            )
                .run_if(resource_exists::<Dialogue>)
                .run_if(resource_exists::<AppJournal>),
        );
    }
}

/// An empty app with Cobuild's error policy: an error a system or command
/// returns is logged as a warning, in the main world and every sub-app
/// (the render world among them), instead of Bevy's default panic. On a site
/// a lost frame beats a crash: bevy_mod_openxr 0.6 ends a session by
/// despawning the XR cameras from the render world at a point its schedule
/// leaves unordered, so a view command queued in the same frame can find its
/// camera gone ("Entity despawned", seen on CI when the runtime ended the
/// session).
pub fn new_app() -> App {
    let mut app = App::new();
    app.set_error_handler(bevy::ecs::error::warn);
    app
}

/// Builds the desktop app (not yet run).
pub fn desktop_app(
    config: &Config,
    model: SiteModel,
    bim: Option<cobuild_bim::BimModel>,
    session: SessionInfo,
    journal: Journal,
    args: &RunArgs,
    mode: &crate::DisplayMode,
) -> App {
    let xr = matches!(mode, crate::DisplayMode::Xr { .. });
    let screenshot = args.screenshot.clone();
    let mut app = new_app();
    let backend = match config.dialogue.backend {
        DialogueBackend::Offline => Backend::Offline,
        DialogueBackend::Openai => Backend::OpenAi(config.dialogue.llm.clone()),
    };
    let title = format!("Cobuild — {}", model.site.name());
    let (mut voice_settings, no_voice) = crate::voice::voice_settings(config);
    voice_settings.no_model_reason = no_voice;
    let plugins = DefaultPlugins
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title,
                    resolution: WindowResolution::new(config.window.width, config.window.height),
                    ..default()
                }),
                ..default()
            })
            .set(bevy::log::LogPlugin {
                // k narrates every URDF it reads at info level, whisper.cpp
                // every tensor it loads.
                filter: format!(
                    "{},k=warn,whisper_rs=warn,rustdds=error,ros2_client=error",
                    bevy::log::DEFAULT_FILTER
                ),
                ..default()
            });
    if xr {
        // OpenXR in place of Bevy's renderer; the window stays, as the
        // spectator's view.
        let mut settings = cobuild_xr::XrSettings {
            mode: match mode {
                crate::DisplayMode::Xr { require: true, .. } => cobuild_xr::XrRequest::Require,
                _ => cobuild_xr::XrRequest::Auto,
            },
            start: xr_start(&model.site),
            ..default()
        };
        config.vr.apply(&mut settings);
        app.add_plugins(cobuild_xr::session::xr_plugins(plugins)).add_plugins((
            cobuild_xr::XrPlugin { settings },
            cobuild_xr::session::OpenXrPlugin,
        ))
        .add_systems(Update, xr_fell_back);
    } else {
        app.add_plugins(plugins);
    }
    let ros = (config.robot_backend == crate::config::RobotBackend::Ros).then(|| config.ros.settings());
    app.add_plugins(EguiPlugin::default())
    .insert_resource(ClearColor(Color::srgb(0.62, 0.72, 0.82)))
    .insert_resource(session)
    .add_plugins(crate::plugins::CobuildPlugins {
        dialogue: DialogueSettings {
            backend,
            prompt: None,
        },
        robot: crate::plugins::robot_from_config(&config),
        ros,
        ui: Some(crate::plugins::UiSettings {
            pointer: cobuild_pointer::PointerSettings {
                // A screenshot of a selection shows its flash, however slow the frames.
                flash: if args.screenshot.is_some() {
                    std::time::Duration::from_secs(30)
                } else {
                    cobuild_pointer::PointerSettings::default().flash
                },
                ..default()
            },
            chat: default(),
            voice: voice_settings,
        }),
        ..crate::plugins::CobuildPlugins::new(model, bim, journal)
    })
    .add_plugins(OrbitCameraPlugin)
    .insert_resource(ScriptedMessages(args.say.clone()))
    .insert_resource(ScriptedSelections {
        ids: args.select.clone(),
        at_frame: if args.screenshot.is_some() { 80 } else { 5 },
    })
    .add_systems(
        Update,
        send_selections.before(cobuild_pointer::PointerSet::Select),
    )
    .add_systems(Startup, spawn_camera)
    .insert_resource(WorldPanelWanted(args.world_panel || xr))
    .add_systems(Startup, spawn_world_panel.after(spawn_camera))
    .insert_resource(StartupModels(config.load.clone()))
    .add_systems(
        Update,
        (load_models, report_bim_loads).before(cobuild_bim::BimSet::Load),
    )
    .add_systems(PreUpdate, track_ui_pointer)
    .add_systems(
        EguiPrimaryContextPass,
        status_line.before(cobuild_chat::ChatSet::Ui),
    );
    if args.approve {
        app.insert_resource(AutoApprove);
    }
    if let Some(dir) = &args.screenshots {
        app.insert_resource(ScreenshotSequence::new(dir.clone()))
            .add_systems(Update, screenshot_sequence.after(DialogueSet::Respond));
    }
    if let Some(path) = screenshot {
        // Enough frames for the pipelines to compile and shadows to settle under
        // software rendering.
        app.insert_resource(ScreenshotRequest {
            path,
            frames_left: 90,
            taken: false,
            with_robot: None,
        })
        .add_systems(Update, take_screenshot);
    }
    app
}

/// `--approve`: approve each task as soon as the dialogue allows it and its
/// plan is ready (demos, screenshot runs).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct AutoApprove;

/// One scripted message at a time: each once the robot has answered the one
/// before, and with [`AutoApprove`], once the task it confirmed has ended.
fn send_scripted(
    mut scripted: ResMut<ScriptedMessages>,
    dialogue: Res<Dialogue>,
    auto: Option<Res<AutoApprove>>,
    shots: Option<Res<ScreenshotSequence>>,
    mut waiting: Local<Option<usize>>,
    mut send: MessageWriter<SendMessage>,
) {
    if scripted.0.is_empty() || shots.is_some_and(|s| s.busy()) {
        return;
    }
    let turns = dialogue.robot_turns();
    if waiting.is_some_and(|n| turns <= n) {
        return;
    }
    let busy = matches!(
        dialogue.approval,
        ApprovalState::Confirmed { .. }
            | ApprovalState::Approved { .. }
            | ApprovalState::Executing { .. }
    );
    if auto.is_some() && busy {
        return;
    }
    let text = scripted.0.remove(0);
    *waiting = Some(turns);
    send.write(SendMessage {
        text,
        selections: vec![],
    });
}

fn auto_approve(
    dialogue: Res<Dialogue>,
    tasks: Res<crate::robot::RobotTasks>,
    shots: Option<Res<ScreenshotSequence>>,
    mut sent_for: Local<Option<cobuild_task::Task>>,
    mut approve: MessageWriter<ApproveRequested>,
) {
    if shots.is_some_and(|s| s.busy()) {
        return;
    }
    let ApprovalState::Confirmed { task } = &dialogue.approval else {
        return;
    };
    let planned = tasks
        .ready
        .as_ref()
        .is_some_and(|(t, r, _)| t == task && r.is_ok());
    if dialogue.can_approve() && planned && sent_for.as_ref() != Some(task) {
        *sent_for = Some(task.clone());
        approve.write(ApproveRequested);
    }
}

/// Approvals, starts, completions, failures and every new line of the
/// conversation go to the journal; a task the worker stopped is marked
/// interrupted.
fn persist(
    mut dialogue: ResMut<Dialogue>,
    journal: Res<AppJournal>,
    mut approved: MessageReader<TaskApproved>,
    mut started: MessageReader<TaskStarted>,
    mut completed: MessageReader<TaskCompleted>,
    mut failed: MessageReader<TaskFailed>,
) {
    let mut j = journal.0.lock().unwrap_or_else(|p| p.into_inner());
    for TaskApproved(task) in approved.read() {
        if let Err(e) = j.append(EventKind::Approved, task, "approved in the chat") {
            error!("{e}");
        }
    }
    for TaskStarted(task) in started.read() {
        if let Err(e) = j.append(EventKind::Started, task, "the robot started") {
            error!("{e}");
        }
    }
    for TaskCompleted(task) in completed.read() {
        if let Err(e) = j.append(EventKind::Completed, task, "installed by the robot") {
            error!("{e}");
        }
    }
    for f in failed.read() {
        let kind = if f.reason.starts_with(crate::robot::INTERRUPTED_PREFIX) {
            EventKind::Interrupted
        } else {
            EventKind::Failed
        };
        if let Err(e) = j.append(kind, &f.task, &f.reason) {
            error!("{e}");
        }
    }
    if let Some(conv) = dialogue.conversation_mut()
        && let Err(e) = conv.save_to(&mut j)
    {
        error!("{e}");
    }
}

fn spawn_camera(mut commands: Commands, model: Res<SiteModel>) {
    let focus = site_centre(&model.site);
    // From the worker's side and above the rack, so the arm between rack and
    // wall is in view.
    let orbit = OrbitCamera::new(focus, 0.95, 0.62, 11.0);
    commands.spawn((
        Name::new("Desktop camera"),
        Camera3d::default(),
        // The docked chat panel and the status line draw here (not on the
        // world-space panel's image camera).
        bevy_egui::PrimaryEguiContext,
        orbit.transform(),
        orbit,
    ));
}

/// Where the worker stands at the start of VR play mode: on the floor 1.5 m
/// behind the material (the targets), on the side away from where it goes
/// (the destinations), facing the work — the panels within a step, the wall
/// beyond them. Sites without both face the centre from the camera's side.
pub fn xr_start(site: &cobuild_task::Site) -> Transform {
    let mean = |pts: Vec<Vec3>| (!pts.is_empty()).then(|| pts.iter().sum::<Vec3>() / pts.len() as f32);
    let targets = mean(site.targets().iter().map(|t| site_to_bevy(&t.pose).translation).collect());
    let dests = mean(site.destinations().iter().map(|d| site_to_bevy(&d.pose).translation).collect());
    let (from, out) = match (targets, dests) {
        (Some(t), Some(d)) if (t - d).xz().length() > 0.1 => (t, (t - d).with_y(0.0).normalize()),
        _ => {
            let centre = site_centre(site);
            let side = OrbitCamera::new(centre, 0.95, 0.62, 11.0).transform().translation - centre;
            (centre, side.with_y(0.0).normalize_or(Vec3::Z))
        }
    };
    let at = from.with_y(0.0) + out * 1.5;
    Transform::from_translation(at).looking_to(-out, Vec3::Y)
}

/// The status line follows the VR session: ended, the desktop goes on; OpenXR
/// failed after the probe said yes (`bevy_mod_openxr` went on with the
/// desktop renderer): it says so, and `--xr=require` exits.
fn xr_fell_back(
    presence: Res<cobuild_xr::XrPresence>,
    settings: Res<cobuild_xr::XrSettings>,
    mut session: ResMut<SessionInfo>,
    mut exit: MessageWriter<AppExit>,
) {
    if !presence.is_changed() {
        return;
    }
    if *presence == cobuild_xr::XrPresence::Ended {
        session.mode = "desktop mode (the VR session ended)".into();
    }
    if let cobuild_xr::XrPresence::Unavailable(why) = &*presence {
        if settings.mode == cobuild_xr::XrRequest::Require {
            eprintln!("cobuild: --xr=require: VR play mode unavailable: {why}");
            exit.write(AppExit::error());
        } else {
            session.mode = "desktop mode".into();
            session.notice = Some(format!("VR play mode unavailable: {why}"));
        }
    }
}

#[derive(Resource)]
struct WorldPanelWanted(bool);

/// `--world-panel`: the VR chat panel, standing left of the wall, facing the worker.
fn spawn_world_panel(
    wanted: Res<WorldPanelWanted>,
    mut commands: Commands,
    mut images: ResMut<Assets<Image>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if !wanted.0 {
        return;
    }
    cobuild_chat::world::spawn_world_panel(
        &mut commands,
        &mut images,
        &mut meshes,
        &mut materials,
        Transform::from_xyz(-0.9, 1.4, 4.2).with_rotation(Quat::from_rotation_y(0.7)),
        Vec2::new(0.8, 0.6),
        UVec2::new(1200, 900),
    );
}

/// IFC models to load once the window is up.
#[derive(Resource, Default)]
struct StartupModels(Vec<std::path::PathBuf>);

/// `--load` files, and IFC files dropped on the window, load in the background.
fn load_models(
    mut startup: ResMut<StartupModels>,
    mut dropped: MessageReader<bevy::window::FileDragAndDrop>,
    mut load: MessageWriter<cobuild_bim::LoadBim>,
) {
    for path in startup.0.drain(..) {
        load.write(cobuild_bim::LoadBim { path });
    }
    for d in dropped.read() {
        if let bevy::window::FileDragAndDrop::DroppedFile { path_buf, .. } = d {
            load.write(cobuild_bim::LoadBim {
                path: path_buf.clone(),
            });
        }
    }
}

/// A model that could not be loaded is said on the status line.
fn report_bim_loads(
    mut failed: MessageReader<cobuild_bim::BimLoadFailed>,
    mut loaded: MessageReader<cobuild_bim::BimLoaded>,
    mut session: ResMut<SessionInfo>,
) {
    for f in failed.read() {
        session.notice = Some(f.error.clone());
    }
    for l in loaded.read() {
        if l.skipped > 0 {
            session.notice = Some(format!(
                "{}: {} elements, {} skipped (see the log)",
                l.source, l.elements, l.skipped
            ));
        }
    }
}

/// `--select` IDs, sent once the scene is in (or just before a screenshot).
#[derive(Resource, Default)]
struct ScriptedSelections {
    ids: Vec<String>,
    at_frame: u32,
}

fn send_selections(
    mut scripted: ResMut<ScriptedSelections>,
    mut frames: Local<u32>,
    mut out: MessageWriter<cobuild_pointer::SelectById>,
) {
    *frames += 1;
    if *frames < scripted.at_frame {
        return;
    }
    for id in scripted.ids.drain(..) {
        out.write(cobuild_pointer::SelectById {
            id,
            pointer: PointerSource::Mouse,
        });
    }
}

fn track_ui_pointer(wants: Option<Res<EguiWantsInput>>, mut over: ResMut<PointerOverUi>) {
    over.0 = wants.is_some_and(|w| w.wants_any_pointer_input());
}

fn status_line(
    mut contexts: EguiContexts,
    model: Res<SiteModel>,
    session: Res<SessionInfo>,
    dialogue: Option<Res<Dialogue>>,
    hover: Option<Res<Hover>>,
    loads: Query<&cobuild_bim::BimLoading>,
) -> Result {
    let mut root = cobuild_chat::viewport_ui(contexts.ctx_mut()?, "cobuild-desktop");
    egui::Panel::bottom("status").show(&mut root, |ui| {
        ui.horizontal(|ui| {
            let site = &model.site;
            let installed = dialogue
                .as_ref()
                .map(|d| d.task_state().installed_count())
                .unwrap_or(model.state.installed_count());
            ui.strong(format!("Site {}", site.name()));
            ui.separator();
            ui.label(format!(
                "{installed} of {} panels installed · {} destinations",
                site.targets().len(),
                site.areas().len()
            ));
            ui.separator();
            ui.label(&session.mode);
            ui.separator();
            ui.label(format!("journal {}", session.journal.display()));
            if let Some((_, p)) = hover.as_ref().and_then(|h| h.0.get(&PointerSource::Mouse)) {
                ui.separator();
                let noun = match p.role {
                    cobuild_pointer::SelectionRole::Target => "panel",
                    cobuild_pointer::SelectionRole::Destination => "stud",
                };
                ui.strong(format!("pointing at {noun} {}", p.id));
            }
            for l in &loads {
                ui.separator();
                let name = std::path::Path::new(&l.source)
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| l.source.clone());
                ui.add(
                    egui::ProgressBar::new(l.progress.overall())
                        .desired_width(220.0)
                        .text(format!("{name}: {}", l.progress.phase.label())),
                );
            }
            if let Some(n) = &session.notice {
                ui.separator();
                ui.colored_label(egui::Color32::from_rgb(200, 120, 0), n);
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                ui.weak("click select · Esc clear · F3 stop robot · right-drag orbit · middle-drag pan · wheel zoom · Home reset");
            });
        });
    });
    Ok(())
}

fn take_screenshot(mut commands: Commands, mut req: ResMut<ScreenshotRequest>) {
    if req.taken {
        return;
    }
    if req.frames_left > 0 {
        req.frames_left -= 1;
        return;
    }
    req.taken = true;
    let path = req.path.clone();
    commands.spawn(Screenshot::primary_window()).observe(
        move |captured: On<ScreenshotCaptured>,
              mut req: ResMut<ScreenshotRequest>,
              mut robots: Query<&mut Visibility, With<cobuild_robot::RobotRoot>>,
              mut exit: MessageWriter<AppExit>| {
            let report = |line: String, ok: bool, exit: &mut MessageWriter<AppExit>| {
                if ok {
                    info!("screenshot {}: {line}", path.display());
                    println!("screenshot {}: {line}", path.display());
                    exit.write(AppExit::Success);
                } else {
                    error!("screenshot {}: {line}", path.display());
                    eprintln!("screenshot {}: {line}", path.display());
                    exit.write(AppExit::error());
                }
            };
            match req.with_robot.take() {
                // The second capture: what hiding the robot changed.
                Some((first, stats)) => match to_rgb(&captured.image) {
                    Ok(second) => {
                        let robot = changed_pixels(&first, &second);
                        report(format!("{stats}, {robot} robot pixels"), true, &mut exit);
                    }
                    Err(e) => report(e, false, &mut exit),
                },
                None => match check_and_save(&captured.image, &path) {
                    Ok((rgb, stats)) if !robots.is_empty() => {
                        for mut v in &mut robots {
                            *v = Visibility::Hidden;
                        }
                        req.with_robot = Some((rgb, stats));
                        req.frames_left = HIDDEN_FRAMES;
                        req.taken = false;
                    }
                    Ok((_, stats)) => report(format!("{stats}, 0 robot pixels"), true, &mut exit),
                    Err(e) => report(e, false, &mut exit),
                },
            }
        },
    );
}

/// Pixels that differ clearly between two captures of the same size.
pub fn changed_pixels(a: &[u8], b: &[u8]) -> usize {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 24))
        .count()
}

/// `--screenshots DIR`: a picture at each step of the session — the site,
/// each robot reply, each phase of each motion, each installed panel — and,
/// once the scripted messages are all answered and nothing moves, exit.
#[derive(Resource, Debug)]
pub struct ScreenshotSequence {
    pub dir: PathBuf,
    next: u32,
    /// Steps waiting for their shot: a label and frames to wait first.
    queue: std::collections::VecDeque<(String, u32)>,
    in_flight: bool,
    seen_turns: usize,
    seen_phase: Option<cobuild_robot::prelude::Phase>,
    seen_done: usize,
    pub failed: bool,
}

impl ScreenshotSequence {
    /// Shots are waiting or being taken: the session holds still.
    pub fn busy(&self) -> bool {
        self.in_flight || !self.queue.is_empty()
    }

    pub fn new(dir: PathBuf) -> Self {
        ScreenshotSequence {
            dir,
            next: 0,
            // The site once the pipelines have compiled and shadows settled.
            queue: [("site".to_string(), 90)].into(),
            in_flight: false,
            seen_turns: 0,
            seen_phase: None,
            seen_done: 0,
            failed: false,
        }
    }
}

/// Shot results come back from the capture observer: done, failed.
#[derive(Clone, Default)]
struct ShotFlags(
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::sync::Arc<std::sync::atomic::AtomicBool>,
);

fn screenshot_sequence(
    mut commands: Commands,
    mut seq: ResMut<ScreenshotSequence>,
    flags: Local<ShotFlags>,
    dialogue: Res<Dialogue>,
    scripted: Res<ScriptedMessages>,
    motions: Query<&cobuild_robot::prelude::RobotMotion>,
    mut time: ResMut<Time<Virtual>>,
    mut exit: MessageWriter<AppExit>,
) {
    use std::sync::atomic::Ordering;
    // Steps, whether or not a shot is under way.
    let phase = motions.iter().next().and_then(|m| m.phase());
    if phase != seq.seen_phase {
        seq.seen_phase = phase;
        if let Some(p) = phase {
            seq.queue.push_back((p.label().replace(' ', "-"), 1));
        }
    }
    let turns = dialogue.robot_turns();
    if turns > seq.seen_turns {
        seq.seen_turns = turns;
        if phase.is_none() {
            seq.queue.push_back(("robot-reply".into(), 4));
        }
    }
    let installed = dialogue.task_state().installed_count();
    if installed > seq.seen_done && phase.is_none() {
        seq.seen_done = installed;
        seq.queue.push_back((format!("installed-{installed}"), 12));
    }
    if seq.in_flight {
        if !flags.0.swap(false, Ordering::SeqCst) {
            return;
        }
        seq.in_flight = false;
        if flags.1.swap(false, Ordering::SeqCst) {
            seq.failed = true;
        }
    }
    // The session's clock stands still while shots wait or are taken (software
    // rendering takes its time): each picture shows the step it is named for.
    // The first waits on a running clock, for the pipelines to compile.
    if seq.next > 0 && seq.busy() {
        time.pause();
    } else {
        time.unpause();
    }
    if let Some((label, wait)) = seq.queue.pop_front() {
        if wait > 0 {
            seq.queue.push_front((label, wait - 1));
            return;
        }
        let path = seq.dir.join(format!("{:02}-{label}.png", seq.next));
        seq.next += 1;
        seq.in_flight = true;
        let flags = flags.clone();
        commands.spawn(Screenshot::primary_window()).observe(
            move |captured: On<ScreenshotCaptured>| {
                match check_and_save(&captured.image, &path) {
                    Ok((_, stats)) => println!("screenshot {}: {stats}", path.display()),
                    Err(e) => {
                        eprintln!("screenshot {}: {e}", path.display());
                        flags.1.store(true, Ordering::SeqCst);
                    }
                }
                flags.0.store(true, Ordering::SeqCst);
            },
        );
        return;
    }
    let idle = !matches!(
        dialogue.approval,
        ApprovalState::Confirmed { .. }
            | ApprovalState::Approved { .. }
            | ApprovalState::Executing { .. }
    );
    if scripted.0.is_empty() && idle && phase.is_none() && seq.next > 0 {
        exit.write(if seq.failed {
            AppExit::error()
        } else {
            AppExit::Success
        });
    }
}

/// A capture as RGB bytes, row by row.
fn to_rgb(image: &Image) -> Result<Vec<u8>, String> {
    Ok(image.clone().try_into_dynamic().map_err(|e| format!("can't convert: {e}"))?.to_rgb8().into_raw())
}

fn check_and_save(image: &Image, path: &std::path::Path) -> Result<(Vec<u8>, ImageStats), String> {
    let rgb = image
        .clone()
        .try_into_dynamic()
        .map_err(|e| format!("can't convert: {e}"))?
        .to_rgb8();
    let stats = ImageStats::of_rgb(rgb.as_raw());
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("can't create {}: {e}", dir.display()))?;
    }
    rgb.save(path).map_err(|e| format!("can't save: {e}"))?;
    if stats.is_blank() {
        return Err(format!("the frame is blank ({stats})"));
    }
    Ok((rgb.into_raw(), stats))
}

/// How much is in a picture: enough to tell a rendered scene from a blank or
/// single-colour frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageStats {
    pub pixels: usize,
    /// Distinct colours, quantised to 5 bits a channel.
    pub distinct_colours: usize,
    /// Share of pixels that differ clearly from the most common colour.
    pub non_background: f32,
    /// Pixels of the selection flash's red.
    pub red_pixels: usize,
    /// Pixels of the robot's orange.
    pub orange_pixels: usize,
}

impl ImageStats {
    pub fn of_rgb(rgb: &[u8]) -> ImageStats {
        let mut counts = std::collections::HashMap::<u16, usize>::new();
        let mut red_pixels = 0;
        let mut orange_pixels = 0;
        for px in rgb.chunks_exact(3) {
            if px[0] >= 200 && px[1] <= 60 && px[2] <= 60 {
                red_pixels += 1;
            }
            // Lit or shaded, the arm's orange: red high, green between, blue low.
            let (r, g, b) = (i32::from(px[0]), i32::from(px[1]), i32::from(px[2]));
            if r >= 150 && g >= r * 35 / 100 && g <= r * 80 / 100 && b <= r * 35 / 100 {
                orange_pixels += 1;
            }
            let q = (u16::from(px[0] >> 3) << 10)
                | (u16::from(px[1] >> 3) << 5)
                | u16::from(px[2] >> 3);
            *counts.entry(q).or_default() += 1;
        }
        let pixels = rgb.len() / 3;
        let most = counts.values().copied().max().unwrap_or(0);
        ImageStats {
            pixels,
            distinct_colours: counts.len(),
            non_background: if pixels == 0 {
                0.0
            } else {
                1.0 - most as f32 / pixels as f32
            },
            red_pixels,
            orange_pixels,
        }
    }

    /// A frame with almost one colour, or hardly anything but the background.
    pub fn is_blank(&self) -> bool {
        self.pixels == 0 || self.distinct_colours < 16 || self.non_background < 0.05
    }
}

impl std::fmt::Display for ImageStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} pixels, {} distinct colours, {:.0}% not background, {} red pixels, {} orange \
             (robot) pixels",
            self.pixels,
            self.distinct_colours,
            self.non_background * 100.0,
            self.red_pixels,
            self.orange_pixels
        )
    }
}
