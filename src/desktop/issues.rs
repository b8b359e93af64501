//! Issues for the team's BIM tools: a refused instruction the worker marks
//! (the chat's Flag button — on the desktop and on the VR panel — or F10, or
//! every refusal with `--mark-refusals`) and every failed task are
//! recorded beside the journal (`<journal>-issues/`): what happened, the
//! elements concerned, the camera that showed it (in the model's frame) and a
//! snapshot of the window. `cobuild bim export-bcf` turns them, with the
//! journal's failed and interrupted tasks, into BCF topics.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy_egui::input::EguiWantsInput;
use serde::{Deserialize, Serialize};

use cobuild_chat::FlagRequested;
use cobuild_dialogue::conversation::{Speaker, Verdict};
use cobuild_dialogue::{ApprovalState, Dialogue};
use cobuild_session::SiteTasks;

use crate::camera::OrbitCamera;
use super::SessionInfo;

/// The key that marks the robot's last refusal as an issue.
pub const MARK_KEY: KeyCode = KeyCode::F10;

/// One recorded issue, as its `.json` beside its `.png` says it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IssueRecord {
    /// `refused` or `failed`.
    pub kind: String,
    pub title: String,
    /// The robot's words.
    pub description: String,
    /// The elements concerned, by the IDs the site uses.
    pub components: Vec<String>,
    /// The task, where there is one (target, destination).
    pub task: Option<(String, String)>,
    pub at_ms: i64,
    /// The camera in the model's frame (Z up): position, direction, up, and
    /// the vertical field of view in degrees.
    pub camera: Option<([f64; 3], [f64; 3], [f64; 3], f64)>,
    /// The snapshot's file name beside the record, once written.
    pub snapshot: Option<String>,
}

/// Where a journal's issues are kept: `<journal stem>-issues/` beside it.
pub fn issues_dir(journal: &Path) -> PathBuf {
    super::beside_journal(journal, "-issues")
}

/// The records in `dir`, oldest first (their names are numbered).
pub fn read_records(dir: &Path) -> Vec<IssueRecord> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<PathBuf> =
        entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "json")).collect();
    files.sort();
    files
        .iter()
        .filter_map(|p| std::fs::read(p).ok().and_then(|b| serde_json::from_slice(&b).ok()))
        .collect()
}

/// `--mark-refusals`: every refusal is marked (demos, tests).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct MarkAllRefusals;

/// Snapshots being written: a screenshot run waits for them before it exits.
#[derive(Resource, Clone, Default)]
pub struct IssueCaptures(Arc<AtomicUsize>);

impl IssueCaptures {
    pub fn pending(&self) -> usize {
        self.0.load(Ordering::SeqCst)
    }
}

pub struct IssuesPlugin;

impl Plugin for IssuesPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<FlagRequested>()
            .init_resource::<IssueCaptures>()
            .add_systems(Update, (mark_key, mark_all, record).chain().after(cobuild_dialogue::DialogueSystems::Respond));
    }
}

fn mark_key(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    typing: Option<Res<EguiWantsInput>>,
    mut out: MessageWriter<FlagRequested>,
) {
    if keys.is_some_and(|k| k.just_pressed(MARK_KEY)) && !typing.is_some_and(|t| t.wants_any_keyboard_input()) {
        out.write(FlagRequested);
    }
}

fn mark_all(
    all: Option<Res<MarkAllRefusals>>,
    dialogue: Option<Res<Dialogue>>,
    mut seen: Local<usize>,
    mut out: MessageWriter<FlagRequested>,
) {
    let (Some(_), Some(d)) = (all, dialogue) else { return };
    let turns = d.robot_turns();
    if turns > *seen {
        *seen = turns;
        if cobuild_chat::last_is_refusal(&d) {
            out.write(FlagRequested);
        }
    }
}

/// What the camera sees, in the model's frame (Bevy's Y up turned back to
/// IFC's Z up).
fn camera_in_model(t: &GlobalTransform, projection: Option<&Projection>) -> ([f64; 3], [f64; 3], [f64; 3], f64) {
    let back = cobuild_plugins::scene::site_frame().inverse();
    let v = |p: Vec3| {
        let p = back * p;
        [p.x as f64, p.y as f64, p.z as f64]
    };
    let fov = match projection {
        Some(Projection::Perspective(p)) => p.fov.to_degrees() as f64,
        _ => 45.0,
    };
    (v(t.translation()), v(*t.forward()), v(*t.up()), fov)
}

#[allow(clippy::too_many_arguments)]
fn record(
    mut commands: Commands,
    mut marks: MessageReader<FlagRequested>,
    dialogue: Option<Res<Dialogue>>,
    tasks: Option<Res<SiteTasks>>,
    session: Option<Res<SessionInfo>>,
    cameras: Query<(&GlobalTransform, Option<&Projection>), With<OrbitCamera>>,
    windows: Query<(), With<bevy::window::PrimaryWindow>>,
    captures: Res<IssueCaptures>,
    mut failed_seen: Local<Option<(String, String, String)>>,
) {
    let (Some(dialogue), Some(tasks), Some(session)) = (dialogue, tasks, session) else {
        marks.clear();
        return;
    };
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_millis() as i64);
    let site = tasks.site();
    let ids_in = |text: &str| -> Vec<String> {
        text.split(|c: char| !c.is_ascii_alphanumeric())
            .filter(|w| site.role_of(w).is_some())
            .map(str::to_owned)
            .collect()
    };
    let mut new = Vec::new();
    for _ in marks.read() {
        let robot = dialogue.messages.iter().rposition(|m| m.speaker == Speaker::Robot);
        let Some(r) = robot.filter(|&r| matches!(dialogue.messages[r].verdict, Some(Verdict::Reject(_)))) else {
            info!("issue: nothing to mark (the robot's last answer is not a refusal)");
            continue;
        };
        let asked = dialogue.messages[..r].iter().rev().find(|m| m.speaker == Speaker::Worker);
        let said = asked.map_or(String::new(), |m| m.text.clone());
        let mut components = ids_in(&said);
        if let Some(m) = asked {
            components.extend(m.selections.iter().map(|s| s.element_id.to_string()));
        }
        // Not the IDs in the robot's answer, most often: those are the
        // alternatives it offers. An undo's refusal offers none, and names
        // the panel ("undo" alone names nothing) and where it is.
        if matches!(dialogue.messages[r].verdict, Some(Verdict::Reject(cobuild_task::RejectionKind::CantUndo))) {
            components.extend(ids_in(&dialogue.messages[r].text));
        }
        components.sort();
        components.dedup();
        new.push(IssueRecord {
            kind: "refused".into(),
            title: format!("Refused: {}", if said.is_empty() { "(pointing only)".into() } else { said }),
            description: dialogue.messages[r].text.clone(),
            components,
            task: None,
            at_ms: now,
            camera: None,
            snapshot: None,
        });
    }
    if !matches!(dialogue.approval, ApprovalState::Failed { .. }) {
        // (So the same task failing again, after a retry, is recorded again.)
        *failed_seen = None;
    } else if let ApprovalState::Failed { task, reason } = &dialogue.approval {
        let key = (task.target.to_string(), task.destination.to_string(), reason.clone());
        if failed_seen.as_ref() != Some(&key) {
            *failed_seen = Some(key);
            new.push(IssueRecord {
                kind: "failed".into(),
                title: format!("Failed: {}", site.trade().task_words(task)),
                description: reason.clone(),
                components: vec![task.target.to_string(), task.destination.to_string()],
                task: Some((task.target.to_string(), task.destination.to_string())),
                at_ms: now,
                camera: None,
                snapshot: None,
            });
        }
    }
    if new.is_empty() {
        return;
    }
    let dir = issues_dir(&session.journal);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        warn!("issue not recorded: {}: {e}", dir.display());
        return;
    }
    let camera = cameras.iter().next().map(|(t, p)| camera_in_model(t, p));
    for mut issue in new {
        issue.camera = camera;
        let n = std::fs::read_dir(&dir).map_or(0, |d| d.count());
        let stem = format!("{:04}-{}", n, issue.kind);
        let json = dir.join(format!("{stem}.json"));
        let write = |issue: &IssueRecord| {
            std::fs::write(&json, serde_json::to_vec_pretty(issue).expect("json"))
                .map_err(|e| warn!("issue not recorded: {}: {e}", json.display()))
        };
        if write(&issue).is_err() {
            continue;
        }
        info!("issue recorded: {} ({})", issue.title, json.display());
        if windows.is_empty() {
            continue;
        }
        // The snapshot, then the record naming it.
        let png = format!("{stem}.png");
        let path = dir.join(&png);
        let pending = captures.0.clone();
        pending.fetch_add(1, Ordering::SeqCst);
        let json = json.clone();
        commands.spawn(Screenshot::primary_window()).observe(move |captured: On<ScreenshotCaptured>| {
            let saved = super::screenshot::rgb_of(&captured.image, Some(&path)).map(|_| ());
            match saved {
                Ok(()) => {
                    issue.snapshot = Some(png.clone());
                    let _ = std::fs::write(&json, serde_json::to_vec_pretty(&issue).expect("json"));
                    println!("issue snapshot {}", path.display());
                }
                Err(e) => eprintln!("issue snapshot {}: {e}", path.display()),
            }
            pending.fetch_sub(1, Ordering::SeqCst);
        });
    }
}
