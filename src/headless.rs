//! Windowless apps: the tools that run the session's plugins without a
//! display (`cobuild replay`, `cobuild bench`, `cobuild ros bench`), and
//! `--headless`, a whole session without a window ([`session_app`]).

use std::time::Duration;

use bevy::prelude::*;
use cobuild_task::{Journal, TaskState};

use cobuild_plugins::CobuildPlugins;

/// No window, no renderer: the schedules, transforms and the asset stores the
/// scene spawns into. `frame`: the clock's step per update (`None`: real time).
pub fn app(frame: Option<Duration>) -> App {
    let mut app = App::new();
    app.add_plugins(MinimalPlugins);
    add_scene_stores(&mut app);
    if let Some(d) = frame {
        app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(d));
    }
    app
}

/// Transforms and the asset stores the scene spawns into, without a renderer.
fn add_scene_stores(app: &mut App) {
    app.add_plugins(bevy::transform::TransformPlugin)
        .add_plugins(AssetPlugin::default())
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>();
}

/// The session's plugins on a site, as the desktop has them less the window
/// and the UI ([`CobuildPlugins`]): the scene (from the BIM model where there
/// is one), the dialogue (offline), the journal glue and the robot, played
/// locally.
pub fn add_session(
    app: &mut App,
    state: TaskState,
    bim: Option<cobuild_bim::BimModel>,
    journal: Journal,
    robots: Vec<cobuild_plugins::robot::SiteRobotSpec>,
) {
    app.add_plugins(CobuildPlugins {
        robots,
        ..CobuildPlugins::new(state, bim, journal)
    });
}

/// Finishes building `app` so it can be updated by hand.
pub fn ready(mut app: App) -> App {
    app.finish();
    app.cleanup();
    app
}

/// `cobuild --headless`: the session as the configuration has it (dialogue,
/// robot and its backend, site authority), no window: `--say`, `--say-at`
/// and `--approve` drive it ([`crate::desktop::AutomationPlugin`]),
/// `--mark-refusals` records every refusal as an issue, and `--person`
/// puts scripted people on the site; every line of the
/// conversation, each new robot line and each change of a robot's people
/// monitor ("safety: …") is printed, and it exits once the `--say` and
/// `--say-at` messages are all answered and nothing is under way.
pub fn session_app(
    config: &crate::config::Config,
    state: TaskState,
    bim: Option<cobuild_bim::BimModel>,
    journal: Journal,
    session: &crate::desktop::SessionInfo,
    args: &crate::cli::RunArgs,
) -> App {
    let mut app = crate::desktop::new_app();
    app.add_plugins(
        MinimalPlugins.set(bevy::app::ScheduleRunnerPlugin::run_loop(Duration::from_secs_f64(1.0 / 60.0))),
    )
    .add_plugins(bevy::log::LogPlugin {
        filter: format!("{},{}", bevy::log::DEFAULT_FILTER, crate::QUIET_DEPENDENCIES),
        ..default()
    });
    add_scene_stores(&mut app);
    app.add_plugins(crate::desktop::session_plugins(config, state, bim, journal, session))
    .add_plugins(crate::desktop::AutomationPlugin)
    // Refusals marked (`--mark-refusals`) and failed tasks are recorded as
    // issues here too, with the robot's words and the elements (no window:
    // no snapshot), for `bim export-bcf`.
    .add_plugins(crate::desktop::issues::IssuesPlugin)
    .insert_resource(session.clone())
    .insert_resource(crate::desktop::ScriptedMessages(args.say.clone()))
    .insert_resource(Script { scripted: !args.say.is_empty() || !args.say_at.is_empty() })
    .add_systems(
        Update,
        (print_lines, print_safety, exit_when_done).chain().after(cobuild_dialogue::DialogueSystems::Respond),
    );
    if args.approve {
        app.insert_resource(crate::desktop::AutoApprove);
    }
    if args.mark_refusals {
        app.insert_resource(crate::desktop::issues::MarkAllRefusals);
    }
    app
}

/// Whether the session had `--say` messages (it exits once they are done).
#[derive(Resource)]
struct Script {
    scripted: bool,
}

/// Each new line of the conversation, and each new robot line, to stdout
/// ("robot: …", or "robot2: …" where the app has several robots).
fn print_lines(
    dialogue: Res<cobuild_dialogue::Dialogue>,
    robots: Query<(&cobuild_session::RobotLine, Option<&cobuild_session::RobotName>), Changed<cobuild_session::RobotLine>>,
    all: Query<(), With<cobuild_session::RobotLine>>,
    mut printed: Local<usize>,
) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    for m in dialogue.messages.iter().skip(*printed) {
        let _ = writeln!(out, "{}> {}", m.speaker.as_str(), m.text);
    }
    *printed = dialogue.messages.len();
    let several = all.iter().count() > 1;
    for (line, name) in &robots {
        if let Some(l) = &line.0 {
            let who = name.filter(|_| several).map_or("robot", |n| n.0.as_str());
            let _ = writeln!(out, "{who}: {l}");
        }
    }
}

/// Each change of a robot's people monitor, as a line: "safety: robot
/// SLOWED 40 % (ana): d 2.10 m, S_p 2.23 m, speed 40 %".
fn print_safety(
    mut changes: MessageReader<cobuild_robot::people::SafetyChanged>,
    names: Query<&cobuild_session::RobotName>,
) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    for c in changes.read() {
        let who = names.get(c.robot).map_or("robot", |n| n.0.as_str());
        let _ = writeln!(out, "safety: {who} {}{}", c.transition.state.line(), c.transition.summary());
    }
}

/// Exits once the script is done: every message answered, no task waiting
/// or under way (a confirmed task waits for `--approve`, where it is given).
fn exit_when_done(
    script: Res<Script>,
    scripted: Res<crate::desktop::ScriptedMessages>,
    timed: Res<crate::desktop::TimedMessages>,
    dialogue: Res<cobuild_dialogue::Dialogue>,
    auto: Option<Res<crate::desktop::AutoApprove>>,
    jobs: Query<&cobuild_plugins::robot::RobotJob>,
    mut quiet: Local<u32>,
    mut exit: MessageWriter<AppExit>,
) {
    use cobuild_dialogue::ApprovalState;
    if !script.scripted {
        return;
    }
    let busy = !scripted.0.is_empty()
        || !timed.0.is_empty()
        || dialogue.streaming.is_some()
        || matches!(dialogue.approval, ApprovalState::Approved { .. } | ApprovalState::Executing { .. })
        || (auto.is_some() && matches!(dialogue.approval, ApprovalState::Confirmed { .. }))
        || jobs.iter().any(|j| j.executing().is_some() || j.approved().is_some());
    // A few quiet frames: the last message's answer (and its sequence's
    // next step) come a frame after it is sent.
    *quiet = if busy { 0 } else { *quiet + 1 };
    if *quiet >= 10 {
        println!("cobuild: the script is done");
        exit.write(AppExit::Success);
    }
}
