//! `--record FILE` and `cobuild replay FILE`.
//!
//! A record is JSON lines: a header (the site's name and fingerprint, and
//! the robots the session had: each one's name, description and placement),
//! then
//! what the worker did, as the dialogue got it — each message sent (its words,
//! as typed or heard, and what was pointed at), each Approve and Stop — at the
//! session's clock, and after every task that ended (and at exit) the state it
//! left: what is installed, the conversation, where each panel stands. Each
//! line is flushed as it is written: a crash loses nothing recorded.
//!
//! Replay runs the same plugins headless, on the recorded robots, on a fixed
//! 60 Hz clock, gives the
//! dialogue the same inputs at the same moments, holds its clock while the
//! planner works (so a motion starts when it did), and compares the state it
//! ends in with the last one recorded.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bevy::prelude::*;
use cobuild_dialogue::composer::Selection;
use cobuild_dialogue::prelude::*;
use cobuild_task::{ElementId, Journal, Role, Site, TaskState};
use serde::{Deserialize, Serialize};

use crate::StartError;
use cobuild_plugins::scene::SiteTasks;
use cobuild_pointer::Pointable;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Line {
    Header {
        version: u32,
        site: String,
        fingerprint: String,
        /// The session's robots (none in a version 1 record: those replay on
        /// the built-in arm).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        robots: Vec<RecordedRobot>,
    },
    Send {
        t: f64,
        text: String,
        targets: Vec<String>,
        destinations: Vec<String>,
    },
    Approve {
        t: f64,
    },
    Stop {
        t: f64,
    },
    State(Snapshot),
}

/// The record format this writes: 2 keeps the session's robots (1 did not).
pub const RECORD_VERSION: u32 = 2;

/// A robot of the recorded session, as a replay loads it again (a
/// description's files by the paths they had: a record replays where its
/// robots' files are).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedRobot {
    pub name: String,
    /// The URDF or xacro file (`None`: the built-in arm), its arguments,
    /// packages, limits, tool, placement and payload.
    #[serde(flatten)]
    pub description: cobuild_robot::RobotDescription,
    pub park: Option<Vec<f64>>,
}

impl From<&cobuild_plugins::robot::SiteRobotSpec> for RecordedRobot {
    fn from(r: &cobuild_plugins::robot::SiteRobotSpec) -> Self {
        RecordedRobot { name: r.name.clone(), description: r.description.clone(), park: r.park.clone() }
    }
}

impl RecordedRobot {
    /// The robot, placed as it was (driven locally: a replay has no ROS).
    pub fn spec(&self) -> cobuild_plugins::robot::SiteRobotSpec {
        let mut spec = cobuild_plugins::robot::SiteRobotSpec::new(self.name.clone(), self.description.clone());
        spec.park = self.park.clone();
        spec
    }
}

/// What a session left.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub t: f64,
    /// (panel, stud), sorted.
    pub installed: Vec<(String, String)>,
    /// (speaker, words) of every turn.
    pub conversation: Vec<(String, String)>,
    /// Each panel's place in the scene: id, translation (m), rotation (xyzw).
    pub panels: Vec<(String, [f32; 3], [f32; 4])>,
}

impl Snapshot {
    fn of(world: &mut World, t: f64) -> Snapshot {
        let tasks = world.resource::<SiteTasks>();
        let mut installed: Vec<(String, String)> = tasks
            .state()
            .installed()
            .map(|t| (t.target.to_string(), t.destination.to_string()))
            .collect();
        installed.sort();
        let site = tasks.site().clone();
        let conversation = match world.resource::<Dialogue>().conversation() {
            Some(c) => c
                .messages()
                .iter()
                .map(|m| (m.speaker.as_str().to_string(), m.text.clone()))
                .collect(),
            None => Vec::new(),
        };
        let mut q = world.query::<(&Pointable, &Transform)>();
        let mut panels: Vec<(String, [f32; 3], [f32; 4])> = q
            .iter(world)
            .filter(|(e, _)| site.target(&e.id).is_some())
            .map(|(e, t)| {
                (
                    e.id.clone(),
                    t.translation.to_array(),
                    t.rotation.to_array(),
                )
            })
            .collect();
        panels.sort_by(|a, b| a.0.cmp(&b.0));
        Snapshot {
            t,
            installed,
            conversation,
            panels,
        }
    }

    /// How this differs from `other`, in words (empty: the same). Panels may
    /// differ by 1 mm / 0.1°.
    pub fn differences(&self, other: &Snapshot) -> Vec<String> {
        let mut out = Vec::new();
        if self.installed != other.installed {
            out.push(format!(
                "installed: {:?} vs {:?}",
                self.installed, other.installed
            ));
        }
        if self.conversation.len() != other.conversation.len() {
            out.push(format!(
                "{} turns vs {}",
                self.conversation.len(),
                other.conversation.len()
            ));
        }
        for (i, (a, b)) in self
            .conversation
            .iter()
            .zip(&other.conversation)
            .enumerate()
        {
            if a != b {
                out.push(format!("turn {}: {a:?} vs {b:?}", i + 1));
            }
        }
        for (a, b) in self.panels.iter().zip(&other.panels) {
            let da = Vec3::from_array(a.1).distance(Vec3::from_array(b.1));
            let ang = Quat::from_array(a.2)
                .angle_between(Quat::from_array(b.2))
                .to_degrees();
            if a.0 != b.0 || da > 0.001 || ang > 0.1 {
                out.push(format!(
                    "element {}: {:.1} mm and {ang:.2}° apart",
                    a.0,
                    da * 1e3
                ));
            }
        }
        out
    }
}

/// Writes the record as the session goes.
#[derive(Resource, Clone)]
pub struct Recorder(Arc<Mutex<std::io::BufWriter<std::fs::File>>>);

impl Recorder {
    /// A record of a session on `site` with `robots`.
    pub fn create(
        path: &Path,
        site: &Site,
        robots: &[cobuild_plugins::robot::SiteRobotSpec],
    ) -> Result<Recorder, StartError> {
        let f = std::fs::File::create(path)
            .map_err(|source| StartError::File { path: path.to_owned(), doing: "create", source })?;
        let r = Recorder(Arc::new(Mutex::new(std::io::BufWriter::new(f))));
        r.write(&Line::Header {
            version: RECORD_VERSION,
            site: site.name().to_string(),
            fingerprint: format!("{:016x}", site.fingerprint()),
            robots: robots.iter().map(RecordedRobot::from).collect(),
        });
        Ok(r)
    }

    fn write(&self, line: &Line) {
        let mut w = self.0.lock().unwrap_or_else(|p| p.into_inner());
        let json = serde_json::to_string(line).expect("a record line serialises");
        let _ = writeln!(w, "{json}").and_then(|_| w.flush());
    }
}

/// Records the session (add with a [`Recorder`] resource).
pub struct RecordPlugin;

impl Plugin for RecordPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Update, record_inputs.before(DialogueSystems::Respond))
            .add_systems(Last, record_state);
    }
}

fn ids(selections: &[Selection], role: Role) -> Vec<String> {
    selections
        .iter()
        .filter(|s| s.role == role)
        .map(|s| s.element_id.to_string())
        .collect()
}

fn record_inputs(
    rec: Res<Recorder>,
    time: Res<Time>,
    mut sent: MessageReader<SendMessage>,
    mut approved: MessageReader<ApproveRequested>,
    mut stopped: MessageReader<StopRequested>,
) {
    let t = time.elapsed_secs_f64();
    for m in sent.read() {
        rec.write(&Line::Send {
            t,
            text: m.text.clone(),
            targets: ids(&m.selections, Role::Target),
            destinations: ids(&m.selections, Role::Destination),
        });
    }
    for _ in approved.read() {
        rec.write(&Line::Approve { t });
    }
    for _ in stopped.read() {
        rec.write(&Line::Stop { t });
    }
}

/// The state after every task that ended, and at exit.
fn record_state(world: &mut World) {
    let ended = {
        let ended = world.resource::<Messages<TaskEnded>>();
        let exit = world
            .get_resource::<Messages<AppExit>>()
            .is_some_and(|m| !m.is_empty());
        !ended.is_empty() || exit
    };
    if !ended {
        return;
    }
    let t = world.resource::<Time>().elapsed_secs_f64();
    let snap = Snapshot::of(world, t);
    let rec = world.resource::<Recorder>().clone();
    let last = world.get_resource::<LastRecorded>().map(|l| l.0.clone());
    if last.as_ref().is_none_or(|l| {
        l.installed != snap.installed
            || l.conversation != snap.conversation
            || l.panels != snap.panels
    }) {
        rec.write(&Line::State(snap.clone()));
        world.insert_resource(LastRecorded(snap));
    }
}

#[derive(Resource)]
struct LastRecorded(Snapshot);

/// Reads a record; errors name the file and line.
pub fn read(path: &Path) -> Result<Vec<Line>, StartError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| StartError::File { path: path.to_owned(), doing: "read", source })?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l)
                .map_err(|e| StartError::Record(format!("{}:{}: {e}", path.display(), i + 1)))
        })
        .collect()
}

/// Replays `lines` on `loaded` (the site the record was made on); the state it ends in.
pub fn replay(
    lines: &[Line],
    loaded: crate::LoadedSite,
    source: &str,
) -> Result<Snapshot, StartError> {
    let Some(Line::Header {
        fingerprint, site, robots, version,
    }) = lines.first()
    else {
        return Err(StartError::Record(format!("{source}: no header line")));
    };
    if *version > RECORD_VERSION {
        return Err(StartError::Record(format!(
            "{source} is a version {version} record; this cobuild reads versions up to {RECORD_VERSION}"
        )));
    }
    let have = format!("{:016x}", loaded.site.fingerprint());
    if *fingerprint != have {
        return Err(StartError::Record(format!(
            "{source} was recorded on site {site:?} ({fingerprint}); this is {:?} ({have}): give the same --site",
            loaded.site.name()
        )));
    }
    let dir = std::env::temp_dir().join(format!("cobuild-replay-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let journal_path = dir.join("journal.sqlite");
    let _ = std::fs::remove_file(&journal_path);
    let journal = Journal::open(&journal_path, &loaded.site)?;
    let state = TaskState::new(loaded.site);
    let mut app = crate::headless::app(Some(Duration::from_secs_f64(1.0 / 60.0)));
    crate::headless::add_session(
        &mut app,
        state,
        loaded.bim,
        journal,
        if robots.is_empty() {
            eprintln!("cobuild replay: {source} names no robots (an older record): replayed on the built-in arm");
            vec![cobuild_plugins::robot::SiteRobotSpec::new("robot", Default::default())]
        } else {
            robots.iter().map(RecordedRobot::spec).collect()
        },
    );
    let mut app = crate::headless::ready(app);
    let end = lines
        .iter()
        .rev()
        .find_map(|l| {
            if let Line::State(s) = l {
                Some(s.t)
            } else {
                None
            }
        })
        .unwrap_or(0.0);
    let inputs: Vec<&Line> = lines
        .iter()
        .filter(|l| {
            matches!(
                l,
                Line::Send { .. } | Line::Approve { .. } | Line::Stop { .. }
            )
        })
        .collect();
    let mut next = 0;
    let frame = 1.0 / 60.0;
    let mut guard = 0u64;
    loop {
        let t = app.world().resource::<Time>().elapsed_secs_f64();
        // Hold the clock while the planner works: the motion starts when it did.
        let planning = cobuild_plugins::robot::any_job(app.world_mut(), |j| j.is_planning());
        if planning {
            app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(
                Duration::ZERO,
            ));
            std::thread::sleep(Duration::from_millis(1));
        } else {
            app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(
                Duration::from_secs_f64(frame),
            ));
        }
        while let Some(line) = inputs.get(next) {
            let at = match line {
                Line::Send { t, .. } | Line::Approve { t } | Line::Stop { t } => *t,
                _ => unreachable!(),
            };
            if at > t + frame / 2.0 {
                break;
            }
            let w = app.world_mut();
            match line {
                Line::Send {
                    text,
                    targets,
                    destinations,
                    ..
                } => {
                    let mut selections: Vec<Selection> = targets
                        .iter()
                        .map(|id| Selection::new(ElementId::from(id.as_str()), Role::Target))
                        .collect();
                    selections.extend(
                        destinations.iter().map(|id| {
                            Selection::new(ElementId::from(id.as_str()), Role::Destination)
                        }),
                    );
                    w.write_message(SendMessage {
                        text: text.clone(),
                        selections,
                    });
                }
                Line::Approve { .. } => {
                    w.write_message(ApproveRequested);
                }
                Line::Stop { .. } => {
                    w.write_message(StopRequested);
                }
                _ => {}
            }
            next += 1;
        }
        app.update();
        guard += 1;
        let busy = planning || cobuild_plugins::robot::any_job(app.world_mut(), |j| j.executing().is_some());
        if next >= inputs.len() && t >= end && !busy {
            break;
        }
        if guard > 10_000_000 {
            return Err(StartError::Record(format!(
                "{source}: the replay did not settle"
            )));
        }
    }
    let t = app.world().resource::<Time>().elapsed_secs_f64();
    let snap = Snapshot::of(app.world_mut(), t);
    drop(app);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(snap)
}

/// `cobuild replay FILE`: exit 0 when the replay ends where the record did.
pub fn run(config: &crate::config::Config, file: &PathBuf) -> Result<ExitCode, StartError> {
    let lines = read(file)?;
    let recorded = lines
        .iter()
        .rev()
        .find_map(|l| {
            if let Line::State(s) = l {
                Some(s.clone())
            } else {
                None
            }
        })
        .ok_or_else(|| {
            StartError::Record(format!(
                "{}: no state line (nothing ended in that session)",
                file.display()
            ))
        })?;
    let loaded = crate::load_site(config)?;
    let replayed = replay(&lines, loaded, &file.display().to_string())?;
    let diffs = recorded.differences(&replayed);
    let inputs = lines
        .iter()
        .filter(|l| !matches!(l, Line::Header { .. } | Line::State(_)))
        .count();
    if diffs.is_empty() {
        println!(
            "replayed {inputs} inputs over {:.1} s: the same end state ({} installed, {} turns, {} targets in place)",
            replayed.t,
            replayed.installed.len(),
            replayed.conversation.len(),
            replayed.panels.len()
        );
        Ok(ExitCode::SUCCESS)
    } else {
        println!("replayed {inputs} inputs: the end state differs from the record:");
        for d in diffs {
            println!("  {d}");
        }
        Ok(ExitCode::from(1))
    }
}
