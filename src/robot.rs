//! The robot in the app: the arm on its track placed along the site's wall, the
//! site as obstacles, a plan made as soon as the robot restates a task (so the
//! worker can preview it), played on Approve, and the task closed as the motion
//! ends: completed, failed with the planner's reason, or interrupted by Stop.

use std::sync::Arc;

use bevy::prelude::*;

use cobuild_dialogue::{
    ApprovalState, Dialogue, DialogueSet, StopRequested, TaskApproved, TaskCompleted, TaskFailed,
    TaskStarted,
};
use cobuild_robot::collision::Obstacle;
use cobuild_robot::plan::{PickPlace, Plan, PlanSettings};
use cobuild_robot::prelude::*;
use cobuild_task::{Site, Task};

use crate::scene::{SiteElement, site_frame};

pub use cobuild_robot::site::{
    BUILT_IN_HOME, TRACK_FROM_WALL, failure_reason, isometry, panel_obstacles, panel_pose,
    pick_place, robot_base_for,
};

/// The desktop's stop key (F1 is talk, F2 approve, Escape clears the selection). It works
/// while typing too.
pub const STOP_KEY: KeyCode = KeyCode::F3;

/// How the reason of an interrupted task begins; the journal marks such a task
/// interrupted (not failed): nothing was installed, the worker decides what next.
pub const INTERRUPTED_PREFIX: &str = "interrupted:";

/// Said when the worker stops the robot.
pub const INTERRUPTED: &str = "interrupted: stopped by the worker";

/// The site's fixed elements as obstacles: from the BIM model (each part's
/// convex hull), or for a site without one, its studs as boxes and a floor.
/// Panels are not here: they move, see [`panel_obstacles`].
pub fn static_obstacles(site: &Site, bim: Option<&cobuild_bim::BimModel>) -> Vec<Obstacle> {
    let mut out = Vec::new();
    match bim {
        Some(model) => {
            for e in &model.elements {
                let id = e.bim.element_id().to_string();
                if site.target(&id).is_some() {
                    continue;
                }
                let label = if site.destination(&id).is_some() {
                    format!("stud {id}")
                } else {
                    e.bim.name.clone().unwrap_or_else(|| e.bim.class.clone()).to_lowercase()
                };
                for part in &e.parts {
                    let pts = part.world_points(&model.geometries);
                    if let Some(o) = Obstacle::convex_hull(label.clone(), &pts) {
                        out.push(o);
                    }
                }
            }
        }
        None => out = cobuild_robot::site::frame_obstacles(site),
    }
    out
}

/// `ROS_PACKAGE_PATH`'s folders, where `package://` meshes are looked for.
pub fn ros_package_path() -> Vec<std::path::PathBuf> {
    std::env::var_os("ROS_PACKAGE_PATH")
        .map(|v| std::env::split_paths(&v).collect())
        .unwrap_or_default()
}

/// The site's fixed obstacles (computed while the BIM model is at hand).
#[derive(Resource, Clone, Default)]
pub struct SiteObstacles(pub Arc<Vec<Obstacle>>);

/// What the robot is doing about the dialogue's tasks.
#[derive(Resource, Default)]
pub struct RobotTasks {
    /// A plan being made, for this task.
    planning: Option<(Task, PlanJob, PickPlace)>,
    /// The last plan made, for this task.
    pub ready: Option<(Task, Result<Arc<Plan>, String>, PickPlace)>,
    /// Approved and waiting for its plan.
    approved: Option<Task>,
    /// Under way.
    pub executing: Option<Task>,
    /// The panel the gripper still holds after a stop mid-carry.
    pub holding: Option<String>,
    /// Panels let go at their destination by a motion stopped before it ended:
    /// where they are is for the worker to check, not for the robot to guess.
    pub let_go: Vec<String>,
    /// Shown under the chat's time bar.
    pub status: Option<String>,
    /// Why the motion under way was stopped, when not by the worker (the ROS
    /// controller aborted it, the robot was lost).
    pub stop_reason: Option<String>,
    /// The ROS job under way (ROS backend).
    pub ros_job: Option<u64>,
    next_job: u64,
}

impl RobotTasks {
    /// Whether a plan is being made.
    pub fn is_planning(&self) -> bool {
        self.planning.is_some()
    }
}

/// Who moves the robot (see [`crate::config::RobotBackend`]).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Backend(pub crate::config::RobotBackend);

/// Puts the robot in the app: spawns it along the site's wall and drives it
/// from the dialogue's tasks. Needs `SiteModel`, [`SiteObstacles`] and the
/// dialogue and robot plugins.
pub struct AppRobotPlugin {
    /// The robot, where it stands and what it may carry.
    pub robot: cobuild_robot::RobotDescription,
    /// Local playback, or a controller over ROS 2 (then add
    /// [`crate::ros::AppRosPlugin`] too).
    pub backend: crate::config::RobotBackend,
}

impl Plugin for AppRobotPlugin {
    fn build(&self, app: &mut App) {
        let site = app.world().resource::<crate::scene::SiteModel>().site.clone();
        let obstacles = app.world().get_resource::<SiteObstacles>().map(|o| o.0.clone()).unwrap_or_default();
        let home = spawn_home(&self.robot);
        app.add_plugins(RobotPlugin {
            settings: RobotSettings {
                description: self.robot.clone(),
                site: obstacles,
                spawn_on_startup: true,
                base: self.robot.placement.base(&site),
                home,
                frame: Transform::from_rotation(site_frame()),
                ..default()
            },
        })
        .init_resource::<RobotTasks>()
        .init_resource::<SiteObstacles>()
        .insert_resource(Backend(self.backend))
        .add_message::<cobuild_ros::RosCommand>()
        .add_systems(
            Update,
            (
                stop_keys,
                (plan_proposed, execute_approved, show_plan_preview)
                    .chain()
                    .after(DialogueSet::Respond)
                    .before(RobotSet::Drive),
                (close_tasks, chat_status).chain().after(RobotSet::Drive),
            ),
        );
    }
}

fn stop_keys(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    mut asks: MessageReader<StopRequested>,
    mut stop: MessageWriter<StopRobot>,
) {
    let key = keys.is_some_and(|k| k.just_pressed(STOP_KEY));
    if key || asks.read().count() > 0 {
        stop.write(StopRobot(None));
    }
}

/// The task the robot restated, while it waits for confirmation or approval.
fn proposed_task(dialogue: &Dialogue) -> Option<&Task> {
    match &dialogue.approval {
        ApprovalState::Proposed { task } | ApprovalState::Confirmed { task } => Some(task),
        _ => None,
    }
}

/// Starts planning when a task is proposed (or approved without a plan), and
/// collects finished plans.
#[allow(clippy::too_many_arguments)]
fn plan_proposed(
    dialogue: Res<Dialogue>,
    model: Res<crate::scene::SiteModel>,
    obstacles: Res<SiteObstacles>,
    mut tasks: ResMut<RobotTasks>,
    robots: Query<(&RobotRoot, Option<&RobotMotion>)>,
    states: Query<&JointState>,
    mut approved: MessageReader<TaskApproved>,
    status: Res<RobotStatus>,
    mut failed: MessageWriter<TaskFailed>,
) {
    for TaskApproved(task) in approved.read() {
        tasks.approved = Some(task.clone());
    }
    // A finished plan.
    if let Some((task, job, pp)) = &tasks.planning
        && let Some(result) = job.try_take()
    {
        let (task, pp) = (task.clone(), pp.clone());
        let state = dialogue.task_state().clone();
        let result = result.map(Arc::new).map_err(|e| failure_reason(&model.site, &state, &task, &e));
        tasks.status = Some(match &result {
            Ok(plan) => format!(
                "Motion planned in {:.0} ms: {:.1} s",
                plan.stats.planning_time.as_secs_f64() * 1e3,
                plan.trajectory.duration()
            ),
            Err(why) => format!("The robot can't do this: {why}"),
        });
        info!("robot: plan for {task}: {}", tasks.status.as_deref().unwrap_or(""));
        tasks.planning = None;
        tasks.ready = Some((task, result, pp));
    }
    let wanted = tasks.approved.clone().or_else(|| proposed_task(&dialogue).cloned());
    let Some(task) = wanted else { return };
    let have = |t: &Task| {
        tasks.planning.as_ref().is_some_and(|(p, ..)| p == t)
            || tasks.ready.as_ref().is_some_and(|(r, ..)| r == t)
    };
    if have(&task) || tasks.executing.is_some() {
        return;
    }
    let Some((root, motion)) = robots.iter().next() else {
        if tasks.approved.take().is_some() {
            let reason = status
                .error
                .clone()
                .unwrap_or_else(|| "no robot is in the scene".into());
            failed.write(TaskFailed { task, reason });
        }
        return;
    };
    if motion.is_some() {
        return;
    }
    let state = dialogue.task_state().clone();
    let Some(mut pp) = pick_place(&model.site, &state, &task) else {
        return;
    };
    let mut all: Vec<Obstacle> = obstacles.0.as_ref().clone();
    all.extend(panel_obstacles(&model.site, &state));
    if tasks.let_go.iter().any(|p| p == task.target.as_str()) {
        let why = format!(
            "panel {} was let go when the robot was stopped during its retreat; it is not where \
             the site says, so check it by hand",
            task.target
        );
        tasks.status = Some(format!("The robot can't do this: {why}"));
        tasks.ready = Some((task, Err(why), pp));
        return;
    }
    if let Some(held) = tasks.holding.clone() {
        if held != task.target.as_str() {
            let why = format!(
                "the gripper still holds panel {held} since the robot was stopped; \
                 install panel {held} first"
            );
            tasks.status = Some(format!("The robot can't do this: {why}"));
            tasks.ready = Some((task, Err(why), pp));
            return;
        }
        // Carry on from where it stopped: the panel is on the tool, not on the rack.
        pp.held = true;
        all.retain(|o| o.id != held);
    }
    let start = root.positions(&states);
    let job = PlanJob::spawn(
        root.model.clone(),
        root.kinematics.base(),
        start,
        pp.clone(),
        all,
        PlanSettings::default(),
    );
    tasks.status = Some(format!("Planning how to move panel {}…", task.target));
    tasks.planning = Some((task, job, pp));
}

/// Plays the plan of an approved task, or sends it to the ROS controller.
#[allow(clippy::too_many_arguments)]
fn execute_approved(
    mut commands: Commands,
    mut tasks: ResMut<RobotTasks>,
    backend: Res<Backend>,
    link: Option<Res<cobuild_ros::RosLink>>,
    robots: Query<Entity, With<RobotRoot>>,
    elements: Query<(Entity, &SiteElement)>,
    mut started: MessageWriter<TaskStarted>,
    mut failed: MessageWriter<TaskFailed>,
    mut ros: MessageWriter<cobuild_ros::RosCommand>,
) {
    let Some(task) = tasks.approved.clone() else { return };
    let Some((ready_task, result, _)) = &tasks.ready else { return };
    if *ready_task != task {
        return;
    }
    match result.clone() {
        Err(why) => {
            failed.write(TaskFailed { task, reason: why });
            tasks.approved = None;
            tasks.ready = None;
        }
        Ok(plan) => {
            let Some(robot) = robots.iter().next() else { return };
            let panel = elements
                .iter()
                .find(|(_, e)| e.id == task.target.as_str())
                .map(|(e, _)| e);
            let trajectory = Arc::new(plan.trajectory.clone());
            let motion = match backend.0 {
                crate::config::RobotBackend::Local => RobotMotion::new(trajectory, panel),
                crate::config::RobotBackend::Ros => {
                    let problem = match &link {
                        Some(l) => l.problem(),
                        None => Some("the ROS bridge is not running".into()),
                    };
                    if let Some(why) = problem {
                        tasks.status = Some(format!("The robot can't start: {why}"));
                        failed.write(TaskFailed { task, reason: format!("the robot can't start: {why}") });
                        tasks.approved = None;
                        tasks.ready = None;
                        return;
                    }
                    tasks.next_job += 1;
                    let id = tasks.next_job;
                    ros.write(cobuild_ros::RosCommand(cobuild_ros::bridge::Command::Execute(
                        cobuild_ros::convert::job(id, &plan.trajectory),
                    )));
                    tasks.ros_job = Some(id);
                    RobotMotion::external(trajectory, panel)
                }
            };
            commands
                .entity(robot)
                .remove::<MotionPreview>()
                .remove::<cobuild_robot::HeldObject>()
                .insert(motion);
            info!("robot: executing {task} ({:.1} s, {:?})", plan.trajectory.duration(), backend.0);
            tasks.status = Some(format!("Installing panel {} on {}…", task.target, task.destination));
            started.write(TaskStarted(task.clone()));
            tasks.executing = Some(task);
            tasks.approved = None;
            tasks.ready = None;
        }
    }
}

/// The ghost of the planned motion while the worker decides.
fn show_plan_preview(
    mut commands: Commands,
    dialogue: Res<Dialogue>,
    tasks: Res<RobotTasks>,
    chat: Option<Res<cobuild_chat::ChatState>>,
    mut robots: Query<(Entity, Option<&mut MotionPreview>), With<RobotRoot>>,
) {
    let want = chat.as_ref().is_none_or(|c| c.preview_motion);
    let plan = match (proposed_task(&dialogue), &tasks.ready) {
        (Some(t), Some((rt, Ok(plan), pp))) if t == rt && tasks.executing.is_none() => Some((plan, pp)),
        _ => None,
    };
    for (e, preview) in &mut robots {
        match (plan, preview) {
            (Some((plan, pp)), None) => {
                let mut p = MotionPreview::new(
                    Arc::new(plan.trajectory.clone()),
                    Some(cobuild_robot::GhostBox::of_panel(pp)),
                );
                p.visible = want;
                commands.entity(e).insert(p);
            }
            (Some(_), Some(mut p)) => {
                if p.visible != want {
                    p.visible = want;
                }
            }
            (None, Some(_)) => {
                commands.entity(e).remove::<MotionPreview>();
            }
            (None, None) => {}
        }
    }
}

/// Closes the task under way when its motion ends.
fn close_tasks(
    mut tasks: ResMut<RobotTasks>,
    mut done: MessageReader<MotionFinished>,
    mut stopped: MessageReader<MotionStopped>,
    mut completed: MessageWriter<TaskCompleted>,
    mut failed: MessageWriter<TaskFailed>,
) {
    for _ in done.read() {
        tasks.holding = None;
        tasks.ros_job = None;
        // The site changed: an earlier plan or refusal no longer holds.
        tasks.ready = None;
        if let Some(task) = tasks.executing.take() {
            info!("robot: {task} done");
            tasks.status = Some(format!("Panel {} is installed on {}.", task.target, task.destination));
            completed.write(TaskCompleted(task));
        }
    }
    for s in stopped.read() {
        tasks.ready = None;
        tasks.ros_job = None;
        let why = tasks.stop_reason.take().unwrap_or_else(|| INTERRUPTED.to_string());
        if let Some(task) = tasks.executing.take() {
            let during = s.phase.map_or("the motion", |p| p.label());
            tasks.holding = s.holding.then(|| task.target.to_string());
            let released = s.phase == Some(Phase::Retreat);
            if released {
                tasks.let_go.push(task.target.to_string());
            }
            let reason = if s.holding {
                format!("{why} during {during}; the gripper still holds panel {}", task.target)
            } else if released {
                format!(
                    "{why} during {during}; panel {} was already let go at {} — check it \
                     by hand before going on",
                    task.target, task.destination
                )
            } else {
                format!("{why} during {during}")
            };
            tasks.status = Some(format!("Stopped: {reason}"));
            failed.write(TaskFailed { task, reason });
        }
    }
}

/// The robot's line in the chat panel.
fn chat_status(tasks: Res<RobotTasks>, chat: Option<ResMut<cobuild_chat::ChatState>>) {
    if let Some(mut chat) = chat
        && tasks.is_changed()
        && chat.robot_status != tasks.status
    {
        chat.robot_status = tasks.status.clone();
    }
}

/// The posture the app spawns `robot` at, where it names one: the built-in
/// arm's home; otherwise [`RobotPlugin`] takes the SRDF's, else zero.
fn spawn_home(robot: &cobuild_robot::RobotDescription) -> Option<Vec<f64>> {
    robot.file.is_none().then(|| BUILT_IN_HOME.to_vec())
}

/// The robot `file` names (the built-in one for `None`) as the
/// configuration places it, with its xacro arguments and joint limits, its
/// packages along `ROS_PACKAGE_PATH`.
pub fn description(file: Option<&std::path::Path>, config: &crate::config::Config) -> cobuild_robot::RobotDescription {
    cobuild_robot::RobotDescription {
        file: file.map(std::path::Path::to_path_buf),
        package_paths: if file.is_some() { ros_package_path() } else { Vec::new() },
        ..crate::plugins::robot_from_config(config)
    }
}

/// `cobuild robot inspect [FILE]`: FILE, else the configuration's robot,
/// with the configuration's xacro arguments, placement and payload, checked
/// on the configured site (exit 1 where it would stand in it).
pub fn inspect(
    file: Option<&std::path::Path>,
    config: &crate::config::Config,
) -> Result<std::process::ExitCode, crate::StartError> {
    let robot = description(file.or(config.robot.as_deref()), config);
    let model = robot.load()?;
    // Where it would stand on the configured site, checked as the app checks it.
    let loaded = crate::load_site(config)?;
    let base = robot.placement.base(&loaded.site);
    // The posture the app spawns it at (as RobotPlugin resolves it).
    let home = spawn_home(&robot).or_else(|| model.named_home()).unwrap_or_default();
    let obstacles = static_obstacles(&loaded.site, loaded.bim.as_ref());
    let on_site = cobuild_robot::placement::check_on_site(&model, &robot.placement, base, &home, &obstacles);
    let t = base.translation.vector;
    let site_line = match &on_site {
        Ok(()) => format!("on site    {}: clear, its root at ({:.2}, {:.2}) m\n", loaded.site.name(), t.x, t.y),
        Err(why) => format!("on site    {}: {why}\n", loaded.site.name()),
    };
    // A closed pipe (`| head`) is not an error worth a panic.
    let text = inspect_text(&model, &robot) + &site_line;
    let _ = std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes());
    Ok(if on_site.is_ok() { std::process::ExitCode::SUCCESS } else { std::process::ExitCode::from(1) })
}

/// What `cobuild robot inspect` prints about a loaded model and how it is
/// placed.
pub fn inspect_text(model: &cobuild_robot::model::RobotModel, robot: &cobuild_robot::RobotDescription) -> String {
    use cobuild_robot::model::{JointKind, Shape};
    use std::fmt::Write as _;
    let kin = Kinematics::new(model, cobuild_robot::nalgebra::Isometry3::identity());
    let col = CollisionModel::new(model, &kin);
    let mut out = String::new();
    let _ = writeln!(out, "robot      {} ({})", model.name, model.source);
    let _ = writeln!(out, "links      {} (root {}, tool {})", model.links.len(), model.root_link, model.tool_link);
    let _ = writeln!(out, "dof        {}", model.dof());
    let _ = writeln!(out, "joints");
    for j in &model.joints {
        let (unit, kind) = match j.kind {
            JointKind::Prismatic => ("m", "prismatic"),
            JointKind::Revolute => ("rad", "revolute"),
            JointKind::Continuous => ("rad", "continuous"),
        };
        let range = if j.kind == JointKind::Continuous {
            "unlimited".to_string()
        } else {
            format!("{:.3} … {:.3} {unit}", j.lower, j.upper)
        };
        let speed = if j.velocity > 0.0 {
            format!("{:.2} {unit}/s", j.velocity)
        } else {
            "no speed limit given".into()
        };
        let _ = writeln!(out, "  {:<16} {:<10} {:<24} {}", j.name, kind, range, speed);
    }
    let meshes = model
        .links
        .iter()
        .flat_map(|l| l.visuals.iter().chain(&l.collisions))
        .filter(|p| matches!(p.shape, Shape::Mesh { .. }))
        .count();
    let visuals: usize = model.links.iter().map(|l| l.visuals.len()).sum();
    let collisions: usize = model.links.iter().map(|l| l.collisions.len()).sum();
    let _ = writeln!(out, "geometry   {visuals} visuals, {collisions} collision shapes, {meshes} from mesh files");
    let mut formats: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    for l in &model.links {
        for (parts, visual) in [(&l.visuals, true), (&l.collisions, false)] {
            for p in parts.iter() {
                if let Shape::Mesh { path, .. } = &p.shape {
                    let ext = path.extension().map_or("?".into(), |e| e.to_string_lossy().to_lowercase());
                    let slot = formats.entry(ext).or_default();
                    if visual { slot.0 += 1 } else { slot.1 += 1 }
                }
            }
        }
    }
    if !formats.is_empty() {
        let list: Vec<String> =
            formats.iter().map(|(ext, (v, c))| format!("{ext}: {v} visual, {c} collision")).collect();
        let _ = writeln!(out, "meshes     {}", list.join("; "));
    }
    if let Some(x) = &model.xacro {
        let args: Vec<String> = x.args.iter().map(|(k, v)| format!("{k}:={v}")).collect();
        let _ = writeln!(
            out,
            "xacro      expanded{} from {} more files",
            if args.is_empty() { String::new() } else { format!(" with {}", args.join(" ")) },
            x.read.len()
        );
        for (name, dir) in &x.packages {
            let _ = writeln!(out, "package    {name} at {}", dir.display());
        }
        for w in &x.warnings {
            let _ = writeln!(out, "warning    {w}");
        }
    }
    if let Some(f) = &model.joint_limits {
        let accel = model.joints.iter().filter(|j| j.acceleration.is_some()).count();
        let _ = writeln!(out, "limits     from {} ({accel} joints with an acceleration limit)", f.display());
    }
    match &model.srdf {
        Some(srdf) => {
            let groups: Vec<&str> = srdf.groups.iter().map(|g| g.name.as_str()).collect();
            let _ = writeln!(
                out,
                "srdf       {}: {} disabled collision pairs, groups {}{}",
                srdf.source.display(),
                srdf.disabled.len(),
                if groups.is_empty() { "none".to_string() } else { groups.join(", ") },
                srdf.home().map(|h| format!(", home posture '{}'", h.name)).unwrap_or_default()
            );
        }
        None => {
            let _ = writeln!(out, "srdf       none beside the description: self-collision pairs computed");
        }
    }
    for f in &model.fallbacks {
        let _ = writeln!(out, "fallback   {f}");
    }
    let zero: Vec<f64> = (0..kin.dof()).map(|i| 0f64.clamp(kin.lower[i], kin.upper[i])).collect();
    let t = kin.tool_pose(&zero).translation.vector;
    let _ = writeln!(out, "tool at 0  ({:.3}, {:.3}, {:.3}) m from the root", t.x, t.y, t.z);
    let pairs = col.self_pairs();
    let pairs = if pairs.is_empty() {
        "none".to_string()
    } else {
        pairs.iter().map(|(a, b)| format!("{a}–{b}")).collect::<Vec<_>>().join(", ")
    };
    let _ = writeln!(out, "self pairs {pairs}");
    let _ = writeln!(out, "placement  {}", robot.placement.describe());
    let _ = match robot.payload() {
        Some(p) if p.configured => writeln!(out, "payload    {:.1} kg ({}, from the configuration)", p.kg, p.robot),
        Some(p) => writeln!(out, "payload    {:.1} kg ({}, its maker's rating)", p.kg, p.robot),
        None => writeln!(
            out,
            "payload    unknown: set robot_payload_kg (--robot-payload) for the guard to check the panels' mass"
        ),
    };
    out
}
