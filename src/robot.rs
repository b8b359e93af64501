//! The robot in the app: the arm on its track placed along the site's wall, the
//! site as obstacles, a plan made as soon as the robot restates a task (so the
//! worker can preview it), played on Approve, and the task closed as the motion
//! ends: completed, failed with the planner's reason, or interrupted by Stop.

use std::sync::Arc;

use bevy::prelude::*;
use cobuild_robot::nalgebra as na;

use cobuild_dialogue::{
    ApprovalState, Dialogue, DialogueSet, StopRequested, TaskApproved, TaskCompleted, TaskFailed,
    TaskStarted,
};
use cobuild_robot::collision::Obstacle;
use cobuild_robot::plan::{PickPlace, Plan, PlanError, PlanSettings};
use cobuild_robot::prelude::*;
use cobuild_task::{Pose, Site, Task, TaskState};

use crate::scene::{SiteElement, site_frame};

/// How far the track runs from the wall's drywall face, metres.
pub const TRACK_FROM_WALL: f64 = 1.35;
/// The built-in arm's resting posture: track, a1..a6.
pub const BUILT_IN_HOME: [f64; 7] = [2.5, 0.0, 0.0, 1.0, 0.0, 0.57, 0.0];
/// Said when the worker stops the robot; the journal marks such a task interrupted.
pub const INTERRUPTED: &str = "interrupted: stopped by the worker";

/// The pose of the robot's base (the track's start) for a site: along the line
/// of its destinations, [`TRACK_FROM_WALL`] in front of them on the side where
/// the panels are, starting half a metre before the first.
pub fn robot_base_for(site: &Site) -> na::Isometry3<f64> {
    let dests: Vec<na::Vector3<f64>> =
        site.destinations().iter().map(|d| vec3(&d.pose)).collect();
    let targets: Vec<na::Vector3<f64>> = site.targets().iter().map(|t| vec3(&t.pose)).collect();
    let Some(first) = dests.first().copied() else {
        return na::Isometry3::identity();
    };
    let mut along = dests.last().map_or(na::Vector3::x(), |l| l - first);
    along.z = 0.0;
    let along = along.try_normalize(1e-9).unwrap_or_else(na::Vector3::x);
    let mut normal = na::Vector3::new(-along.y, along.x, 0.0);
    if let Some(mean) = (!targets.is_empty())
        .then(|| targets.iter().sum::<na::Vector3<f64>>() / targets.len() as f64)
        && (mean - first).dot(&normal) > 0.0
    {
        // Keep the normal pointing at the rack.
    } else {
        normal = -normal;
    }
    let start = dests.iter().map(|d| (d - first).dot(&along)).fold(f64::INFINITY, f64::min);
    let origin = first + along * (start - 0.5) + normal * TRACK_FROM_WALL;
    let yaw = along.y.atan2(along.x);
    na::Isometry3::new(na::Vector3::new(origin.x, origin.y, 0.0), na::Vector3::z() * yaw)
}

fn vec3(p: &Pose) -> na::Vector3<f64> {
    na::Vector3::new(p.translation[0], p.translation[1], p.translation[2])
}

pub fn isometry(p: &Pose) -> na::Isometry3<f64> {
    let [x, y, z, w] = p.rotation;
    na::Isometry3::from_parts(
        na::Translation3::new(p.translation[0], p.translation[1], p.translation[2]),
        na::UnitQuaternion::from_quaternion(na::Quaternion::new(w, x, y, z)),
    )
}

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
        None => {
            use cobuild_bim::generate::{PLATE_HEIGHT, STUD_DEPTH, STUD_WIDTH, WALL_HEIGHT};
            for d in site.destinations() {
                let h = WALL_HEIGHT - 2.0 * PLATE_HEIGHT;
                let centre = isometry(&d.pose)
                    * na::Translation3::new(0.0, STUD_DEPTH / 2.0, PLATE_HEIGHT + h / 2.0);
                out.push(Obstacle::cuboid(
                    format!("stud {}", d.id),
                    [STUD_WIDTH / 2.0, STUD_DEPTH / 2.0, h / 2.0],
                    &centre,
                ));
            }
            out.push(Obstacle::cuboid(
                "the floor",
                [100.0, 100.0, 0.1],
                &na::Isometry3::translation(0.0, 0.0, -0.1),
            ));
        }
    }
    out
}

/// Where a panel is now: installed at its destination, or where the site has it.
pub fn panel_pose(site: &Site, state: &TaskState, target: &cobuild_task::Target) -> Pose {
    match state.installed_at(target.id.as_str()).and_then(|d| site.destination(d.as_str())) {
        Some(d) => site.placement(target, d),
        None => target.pose,
    }
}

/// Every panel where it is now, as a box.
pub fn panel_obstacles(site: &Site, state: &TaskState) -> Vec<Obstacle> {
    site.targets()
        .iter()
        .map(|t| {
            let task = PickPlace {
                object: t.id.to_string(),
                size: t.dimensions,
                pick: isometry(&panel_pose(site, state, t)),
                place: na::Isometry3::identity(),
                destination: String::new(),
            };
            task.obstacle_at(&task.pick)
        })
        .collect()
}

/// The pick-and-place for a task in the current state.
pub fn pick_place(site: &Site, state: &TaskState, task: &Task) -> Option<PickPlace> {
    let t = site.target(task.target.as_str())?;
    let d = site.destination(task.destination.as_str())?;
    Some(PickPlace {
        object: t.id.to_string(),
        size: t.dimensions,
        pick: isometry(&panel_pose(site, state, t)),
        place: isometry(&site.placement(t, d)),
        destination: d.id.to_string(),
    })
}

/// What the worker is told when a plan fails: the planner's reason, and for an
/// unreachable destination the nearest free one that takes the panel.
pub fn failure_reason(site: &Site, state: &TaskState, task: &Task, e: &PlanError) -> String {
    let mut why = e.to_string();
    if let PlanError::PlaceUnreachable { .. } = e
        && let (Some(t), Some(d)) = (
            site.target(task.target.as_str()),
            site.destination(task.destination.as_str()),
        )
    {
        let here = vec3(&d.pose);
        let nearest = site
            .destinations()
            .iter()
            .filter(|o| o.id != d.id && o.accepts_size(&t.size))
            .filter(|o| !state.installed().any(|i| i.destination == o.id))
            .min_by(|a, b| {
                let da = (vec3(&a.pose) - here).norm();
                let db = (vec3(&b.pose) - here).norm();
                da.total_cmp(&db)
            });
        if let Some(n) = nearest {
            why.push_str(&format!("; the nearest free destination for a {} panel is {}", t.size, n.id));
        }
    }
    why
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
    /// Shown under the chat's time bar.
    pub status: Option<String>,
}

/// Puts the robot in the app: spawns it along the site's wall and drives it
/// from the dialogue's tasks. Needs `SiteModel`, [`SiteObstacles`] and the
/// dialogue and robot plugins.
pub struct AppRobotPlugin {
    pub urdf: Option<std::path::PathBuf>,
    pub package_paths: Vec<std::path::PathBuf>,
}

impl Plugin for AppRobotPlugin {
    fn build(&self, app: &mut App) {
        let site = app.world().resource::<crate::scene::SiteModel>().site.clone();
        let home = self.urdf.is_none().then(|| BUILT_IN_HOME.to_vec());
        app.add_plugins(RobotPlugin {
            settings: RobotSettings {
                urdf: self.urdf.clone(),
                package_paths: self.package_paths.clone(),
                spawn_on_startup: true,
                base: robot_base_for(&site),
                home,
                frame: Transform::from_rotation(site_frame()),
                ..default()
            },
        })
        .init_resource::<RobotTasks>()
        .init_resource::<SiteObstacles>()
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
    let key = keys.is_some_and(|k| k.just_pressed(KeyCode::Escape));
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

fn current_state(dialogue: &Dialogue, model: &crate::scene::SiteModel) -> TaskState {
    dialogue
        .conversation()
        .map_or_else(|| model.state.clone(), |c| c.state().clone())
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
        let state = current_state(&dialogue, &model);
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
    let state = current_state(&dialogue, &model);
    let Some(pp) = pick_place(&model.site, &state, &task) else {
        return;
    };
    let start = root.positions(&states);
    let mut all: Vec<Obstacle> = obstacles.0.as_ref().clone();
    all.extend(panel_obstacles(&model.site, &state));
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

/// Plays the plan of an approved task.
fn execute_approved(
    mut commands: Commands,
    mut tasks: ResMut<RobotTasks>,
    robots: Query<Entity, With<RobotRoot>>,
    elements: Query<(Entity, &SiteElement)>,
    mut started: MessageWriter<TaskStarted>,
    mut failed: MessageWriter<TaskFailed>,
) {
    let Some(task) = tasks.approved.clone() else { return };
    let Some((ready_task, result, _)) = &tasks.ready else { return };
    if *ready_task != task {
        return;
    }
    match result {
        Err(why) => {
            failed.write(TaskFailed { task, reason: why.clone() });
            tasks.approved = None;
            tasks.ready = None;
        }
        Ok(plan) => {
            let Some(robot) = robots.iter().next() else { return };
            let panel = elements
                .iter()
                .find(|(_, e)| e.id == task.target.as_str())
                .map(|(e, _)| e);
            commands
                .entity(robot)
                .remove::<MotionPreview>()
                .remove::<cobuild_robot::HeldObject>()
                .insert(RobotMotion::new(Arc::new(plan.trajectory.clone()), panel));
            info!("robot: executing {task} ({:.1} s)", plan.trajectory.duration());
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
        if let Some(task) = tasks.executing.take() {
            info!("robot: {task} done");
            tasks.status = Some(format!("Panel {} is installed on {}.", task.target, task.destination));
            completed.write(TaskCompleted(task));
        }
    }
    for s in stopped.read() {
        if let Some(task) = tasks.executing.take() {
            let during = s.phase.map_or("the motion", |p| p.label());
            let reason = if s.holding {
                format!("{INTERRUPTED} during {during}; the gripper still holds panel {}", task.target)
            } else {
                format!("{INTERRUPTED} during {during}")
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
