//! Each robot's job, on its entity ([`RobotJob`]): the task it plans, the plan
//! it has ready, the approved task it waits to start, the one it executes,
//! and the panel it still holds after a stop. A task is taken by one robot:
//! the one executing it or holding its panel, else the one the guard gives
//! it to (the worker named it, or it is the nearest that reaches), else the
//! one that planned it, else the first free one.
//! A plan goes around the app's other robots where they stand, and waits
//! while one of them moves. Every message about a robot names it; the
//! robot's line for the worker is its [`RobotLine`].

use std::sync::Arc;

use bevy::prelude::*;

use cobuild_dialogue::{ApprovalState, Dialogue, StopRequested};
use cobuild_robot::collision::Obstacle;
use cobuild_robot::plan::{PickPlace, Plan, PlanSettings};
use cobuild_robot::prelude::*;
use cobuild_session::{
    FailCause, InterruptCause, MotionStop, TargetAfter, RobotLine, RobotName, RobotWords, SiteTasks, TaskApproved,
    TaskEnd, TaskEnded, TaskStarted,
};
use cobuild_task::Task;

use crate::JobsSystems;
use crate::authority::{Claim, SiteAuthority};
use super::{
    RobotBackend, RobotCollision, STOP_KEY, SiteObstacles, failure_reason, panel_obstacles, pick_place, space_obstacle,
};
use cobuild_pointer::Pointable;

/// Why the motion under way is being stopped, when not by the worker.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StopCause {
    /// The task ends interrupted (the controller canceled it, the robot was lost).
    Interrupt(InterruptCause),
    /// The task ends failed (the controller aborted it).
    Fail(FailCause),
}

/// Where a robot's job is.
#[derive(Default)]
enum Stage {
    #[default]
    Idle,
    /// A plan is being made for `task`, around the app's other robots
    /// standing as `around` has them.
    Planning { task: Task, job: PlanJob, pp: PickPlace, around: Around },
    /// The plan for `task` (or why there is none).
    Planned { task: Task, plan: Result<Arc<Plan>, String>, pp: PickPlace, around: Around },
    /// `task` is under way.
    Executing { task: Task },
}

/// The app's other robots' joints when a plan was made (it goes around them
/// standing there).
type Around = Vec<(Entity, Vec<f64>)>;

/// What one robot is doing about the session's tasks: a component on the
/// robot's entity (added with its [`RobotRoot`]), kept by the systems here.
#[derive(Component, Default)]
pub struct RobotJob {
    stage: Stage,
    /// Approved and waiting for its plan, or for its start.
    approved: Option<Task>,
    /// The panel the gripper still holds after a stop mid-carry.
    holding: Option<String>,
    /// Panels let go at their destination by a motion stopped before it ended:
    /// where they are is for the worker to check, not for the robot to guess.
    let_go: Vec<String>,
    /// Why the motion under way is being stopped, when not by the worker (the
    /// ROS controller aborted it, the robot was lost).
    pub stop_cause: Option<StopCause>,
    /// The ROS job under way (ROS backend).
    pub ros_job: Option<u64>,
    /// A stopped ROS job the controller has not yet said is over: no new one
    /// is sent until it has (a controller takes one goal at a time).
    pub ending_ros_job: Option<u64>,
    next_job: u64,
}

impl RobotJob {
    /// Whether a plan is being made.
    pub fn is_planning(&self) -> bool {
        matches!(self.stage, Stage::Planning { .. })
    }

    /// The last plan made, and its task.
    pub fn ready(&self) -> Option<(&Task, &Result<Arc<Plan>, String>)> {
        match &self.stage {
            Stage::Planned { task, plan, .. } => Some((task, plan)),
            _ => None,
        }
    }

    /// The approved task waiting for its plan or its start.
    pub fn approved(&self) -> Option<&Task> {
        self.approved.as_ref()
    }

    /// The panel of the last plan made, as the planner had it.
    pub fn ready_pick_place(&self) -> Option<&PickPlace> {
        match &self.stage {
            Stage::Planned { pp, .. } => Some(pp),
            _ => None,
        }
    }

    /// The task under way.
    pub fn executing(&self) -> Option<&Task> {
        match &self.stage {
            Stage::Executing { task } => Some(task),
            _ => None,
        }
    }

    /// This robot has `task` in hand: planning, planned or under way.
    fn has(&self, task: &Task) -> bool {
        match &self.stage {
            Stage::Idle => false,
            Stage::Planning { task: t, .. } | Stage::Planned { task: t, .. } | Stage::Executing { task: t } => {
                t == task
            }
        }
    }

    /// Free to take another task.
    fn is_free(&self) -> bool {
        self.executing().is_none() && self.approved.is_none()
    }

    /// A new ROS job number for this robot.
    pub fn next_ros_job(&mut self) -> u64 {
        self.next_job += 1;
        self.next_job
    }
}

/// Whether some robot's job satisfies `f` (tools and tests).
pub fn any_job(world: &mut World, f: impl Fn(&RobotJob) -> bool) -> bool {
    let mut q = world.query::<&RobotJob>();
    q.iter(world).any(f)
}

/// The systems of [`RobotJob`].
pub(crate) struct JobsPlugin;

impl Plugin for JobsPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<cobuild_ros::RosCommand>()
            .add_observer(give_each_robot_a_job)
            .add_systems(
                Update,
                (
                    // A stop comes first: an approved task it ends is not started.
                    (stop_keys, drop_stale_plans, plan_tasks, execute_approved, show_plan_preview, chat_hides_previews)
                        .chain()
                        .in_set(JobsSystems::Plan),
                    (say_safety, close_tasks).chain().in_set(JobsSystems::Close),
                ),
            );
    }
}

/// Every robot spawned gets a job, a line and, where it was not spawned
/// with one, its collision model.
fn give_each_robot_a_job(
    added: On<Add, RobotRoot>,
    roots: Query<(&RobotRoot, Has<RobotCollision>)>,
    mut commands: Commands,
) {
    let mut robot = commands.entity(added.entity);
    robot.insert((RobotJob::default(), RobotLine::default()));
    if let Ok((root, false)) = roots.get(added.entity) {
        robot.insert(RobotCollision(Arc::new(CollisionModel::new(&root.model, &root.kinematics))));
    }
}

/// The people monitor's verdicts on the robot's line: why it slows or
/// stops, as it does, and again as a task starts while it is held (the
/// start's own line would hide why nothing moves); once nobody holds it
/// back, what it is doing again, or nothing.
fn say_safety(
    mut changes: MessageReader<cobuild_robot::people::SafetyChanged>,
    mut started: MessageReader<TaskStarted>,
    mut robots: Query<(&RobotJob, &mut RobotLine)>,
    feeds: Query<&cobuild_robot::people::PeopleFeed>,
    words: Res<RobotWords>,
    site: Res<SiteTasks>,
    mut held: Local<std::collections::HashMap<Entity, String>>,
) {
    use cobuild_robot::separation::{SafetyState, StopCause};
    let mut say = Vec::new();
    for c in changes.read() {
        let t = &c.transition;
        let metres = |m: f64| format!("{m:.1}");
        let (distance, needed) = t.figures.map_or((String::new(), String::new()), |(d, sp)| (metres(d), metres(sp.distance())));
        let line = match &t.state {
            SafetyState::Slowed { person: Some(p), .. } => {
                Some(cobuild_task::fill(&words.slowed, &[("person", p), ("distance", &distance)]))
            }
            SafetyState::Stopped(StopCause::Person(p)) => {
                Some(cobuild_task::fill(&words.person_stop, &[("person", p), ("distance", &distance), ("needed", &needed)]))
            }
            // A source gone silent, or one person's data.
            SafetyState::Stopped(StopCause::NoData(p)) if feeds.iter().any(|f| &f.name == p) => {
                Some(cobuild_task::fill(&words.no_data_feed_stop, &[("feed", p)]))
            }
            SafetyState::Stopped(StopCause::NoData(p)) => Some(cobuild_task::fill(&words.no_data_stop, &[("person", p)])),
            SafetyState::Running | SafetyState::Slowed { person: None, .. } | SafetyState::Untracked => None,
        };
        let was_held = match &line {
            Some(l) => held.insert(c.robot, l.clone()).is_some(),
            None => held.remove(&c.robot).is_some(),
        };
        if line.is_some() || was_held {
            say.push((c.robot, line));
        }
    }
    for s in started.read() {
        if let Some(l) = held.get(&s.robot) {
            say.push((s.robot, Some(l.clone())));
        }
    }
    for (robot, line) in say {
        let Ok((job, mut robot_line)) = robots.get_mut(robot) else { continue };
        match (line, job.executing()) {
            (Some(l), _) => RobotLine::say(robot_line, l),
            (None, Some(task)) => RobotLine::say(robot_line, words.say(&words.installing, task, site.site().trade(), &[])),
            (None, None) => robot_line.0 = None,
        }
    }
}

/// Stop (the chat's button, its key, "stop" said, both grips in VR): every
/// robot's motion halts (the robot plugin, on [`StopRobot`]; the task ends
/// when it has), and a task approved but not started yet — waiting for its
/// plan or the site authority — is not started: it ends interrupted by the
/// worker, nothing having moved.
fn stop_keys(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    mut asks: MessageReader<StopRequested>,
    mut stop: MessageWriter<StopRobot>,
    mut robots: Query<(Entity, &mut RobotJob, &mut RobotLine)>,
    mut ended: MessageWriter<TaskEnded>,
    site: Res<SiteTasks>,
    words: Res<RobotWords>,
) {
    let key = keys.is_some_and(|k| k.just_pressed(STOP_KEY));
    if !key && asks.read().count() == 0 {
        return;
    }
    stop.write(StopRobot(None));
    let trade = site.site().trade();
    for (robot, mut job, line) in &mut robots {
        let Some(task) = job.approved.take() else { continue };
        let target = if job.holding.as_deref() == Some(task.target.as_str()) { TargetAfter::Held } else { TargetAfter::Untouched };
        let end = TaskEnd::Interrupted { cause: InterruptCause::Worker, motion: MotionStop { during: None, target } };
        info!("robot: {task} stopped before it started");
        say_stopped(line, &words, trade, &task, &end);
        ended.write(TaskEnded { task, robot: Some(robot), end });
    }
}

/// A stopped task's line: "Stopped: " and why, as its end tells it.
fn say_stopped(line: Mut<RobotLine>, words: &RobotWords, trade: &cobuild_task::Trade, task: &Task, end: &TaskEnd) {
    let reason = end.told(task, &words.ends, trade).unwrap_or_default();
    RobotLine::say(line, words.say(&words.stopped, task, trade, &[("reason", &reason)]));
}

/// The task the robot restated, while it waits for confirmation or approval.
fn proposed_task(dialogue: &Dialogue) -> Option<&Task> {
    match &dialogue.approval {
        ApprovalState::Proposed { task } | ApprovalState::Confirmed { task } => Some(task),
        _ => None,
    }
}

type Robots<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static RobotRoot,
        Option<&'static RobotMotion>,
        &'static mut RobotJob,
        &'static mut RobotLine,
        Option<&'static RobotName>,
    ),
>;

/// The robot that takes `task`: the one executing it or holding its panel; else the one the
/// guard gives it to (`chosen`: the worker named it, or it is the nearest
/// that reaches), free or not — so a task planned on one robot and then
/// given to another by name goes to the one named; else the one that has it
/// planned; else, where robots have no names, the first free one without a
/// motion.
fn taker(robots: &Robots, task: &Task, chosen: Option<&str>) -> Option<Entity> {
    // Under way, or its panel still in (or let go by) this robot's gripper
    // since a stop: only this robot can finish it, or say why not.
    let target = task.target.as_str();
    if let Some(e) = robots.iter().find(|(_, _, _, job, ..)| {
        job.executing() == Some(task) || job.holding.as_deref() == Some(target) || job.let_go.iter().any(|p| p == target)
    }) {
        return Some(e.0);
    }
    if let Some(name) = chosen
        && let Some(e) = robots.iter().find(|(.., n)| n.is_some_and(|n| n.0 == name))
    {
        return Some(e.0);
    }
    if let Some(e) = robots.iter().find(|(_, _, _, job, ..)| job.has(task)) {
        return Some(e.0);
    }
    robots.iter().find(|(_, _, motion, job, ..)| motion.is_none() && job.is_free()).map(|(e, ..)| e)
}

/// Plans made before the site changed (another robot, here or in another
/// worker's app, installed something) no longer hold: they are made again.
/// Nor does a plan that starts elsewhere than where a ROS robot's joint
/// states now put it (it was planned before they came, or the arm was moved
/// from outside). A task the site authority already gave, on the space its
/// plan sweeps, keeps its plan.
fn drop_stale_plans(
    site: Res<SiteTasks>,
    authority: Option<Res<SiteAuthority>>,
    mut jobs: Query<(&RobotRoot, &mut RobotJob, Has<cobuild_ros::RosLink>)>,
    roots: Query<&RobotRoot>,
    states: Query<&JointState>,
) {
    let site_changed = site.is_changed() && !site.is_added();
    for (root, mut job, over_ros) in &mut jobs {
        let (Stage::Planned { task, around, .. } | Stage::Planning { task, around, .. }) = &job.stage else {
            continue;
        };
        if authority.as_ref().is_some_and(|a| a.claim(task) == Some(&Claim::Granted)) {
            continue;
        }
        // Another robot of the app has moved since: the plan went around it
        // where it stood.
        let others_moved = around.iter().any(|(e, then)| {
            roots.get(*e).is_ok_and(|r| r.positions(&states).iter().zip(then).any(|(a, b)| (a - b).abs() > MOVED))
        });
        let moved = over_ros
            && match &job.stage {
                Stage::Planned { plan: Ok(plan), .. } => plan.trajectory.sample(0.0).is_some_and(|(start, _)| {
                    let now = root.positions(&states);
                    start.iter().zip(&now).any(|(a, b)| (a - b).abs() > MOVED)
                }),
                _ => false,
            };
        if site_changed || moved || others_moved {
            job.stage = Stage::Idle;
        }
    }
}

/// How far a joint may be from a plan's start for the plan to still hold
/// (radians, or metres on a track).
const MOVED: f64 = 0.01;

/// Collects finished plans; gives each approval to its robot (a task no robot
/// can take ends at once, with the reason); starts planning the task the
/// dialogue proposed (for the worker's preview), or an approved one without
/// a plan.
fn plan_tasks(
    dialogue: Res<Dialogue>,
    site: Res<SiteTasks>,
    obstacles: Res<SiteObstacles>,
    mut robots: Robots,
    collisions: Query<&RobotCollision>,
    states: Query<&JointState>,
    mut approved: MessageReader<TaskApproved>,
    status: Res<RobotStatus>,
    mut ended: MessageWriter<TaskEnded>,
    authority: Option<Res<SiteAuthority>>,
    parks: Query<&super::RobotPark>,
    words: Res<RobotWords>,
) {
    for (_, _, _, mut job, line, _) in &mut robots {
        let Stage::Planning { task, job: plan_job, pp, around } = &job.stage else { continue };
        let Some(result) = plan_job.try_take() else { continue };
        let (task, pp, around) = (task.clone(), pp.clone(), around.clone());
        let plan = result.map(Arc::new).map_err(|e| failure_reason(site.site(), site.state(), &task, &e));
        let said = match &plan {
            Ok(plan) => {
                let ms = format!("{:.0}", plan.stats.planning_time.as_secs_f64() * 1e3);
                let seconds = format!("{:.1}", plan.trajectory.duration());
                words.say(&words.planned, &task, site.site().trade(), &[("ms", &ms), ("seconds", &seconds)])
            }
            Err(why) => words.say(&words.cant_do, &task, site.site().trade(), &[("why", why)]),
        };
        info!("robot: plan for {task}: {said}");
        RobotLine::say(line, said);
        job.stage = Stage::Planned { task, plan, pp, around };
    }
    // An approved task goes to the robot the dialogue approved it for.
    for TaskApproved { task, robot } in approved.read() {
        let chosen = robot.as_ref().map(|r| r.0.as_str());
        match taker(&robots, task, chosen).and_then(|e| robots.get_mut(e).ok()) {
            Some((_, _, _, mut job, ..)) => job.approved = Some(task.clone()),
            None => {
                let reason = status.error.clone().unwrap_or_else(|| "no robot is in the scene".into());
                ended.write(TaskEnded {
                    task: task.clone(),
                    robot: None,
                    end: TaskEnd::Failed { cause: FailCause::NoRobot(reason), motion: None },
                });
            }
        }
    }
    let proposed = proposed_task(&dialogue).cloned();
    let proposer = proposed
        .as_ref()
        .and_then(|t| taker(&robots, t, site.state().robot_for(t, dialogue.named_robot.clone()).as_deref()));
    // Where the app's robots stand, and which of them move: a plan goes
    // around the others standing, and waits while one moves.
    let standing: Vec<(Entity, String, Vec<f64>, bool, Vec<Obstacle>)> = robots
        .iter()
        .map(|(e, root, motion, _, _, name)| {
            let n = name.map_or_else(|| root.model.name.clone(), |n| n.0.clone());
            let q = root.positions(&states);
            let boxes = collisions.get(e).map_or_else(
                |_| Vec::new(),
                |c| cobuild_robot::swept::space_at(&c.0, &root.kinematics, &q, None),
            );
            let space = boxes.iter().map(|b| space_obstacle(&n, b)).collect();
            (e, n, q, motion.is_some(), space)
        })
        .collect();
    for (e, root, motion, mut job, line, _) in &mut robots {
        // The proposed task given to another robot (the worker named it):
        // this one's plan of it, and its preview, go.
        if proposer != Some(e)
            && job.approved.is_none()
            && job.executing().is_none()
            && proposed.as_ref().is_some_and(|t| job.has(t))
        {
            job.stage = Stage::Idle;
        }
        let wanted = job.approved.clone().or_else(|| proposed.clone().filter(|_| proposer == Some(e)));
        let Some(task) = wanted else { continue };
        if job.has(&task) || job.executing().is_some() || motion.is_some() {
            continue;
        }
        let Some(mut pp) = pick_place(site.site(), site.state(), &task) else { continue };
        let refuse = |why: String, job: &mut RobotJob, line: Mut<RobotLine>| {
            RobotLine::say(line, words.say(&words.cant_do, &task, site.site().trade(), &[("why", &why)]));
            job.stage = Stage::Planned { task: task.clone(), plan: Err(why), pp: pp.clone(), around: Vec::new() };
        };
        if job.let_go.iter().any(|p| p == task.target.as_str()) {
            let why = format!(
                "{} {} was let go when the robot was stopped during its retreat; it is not where \
                 the site says, so check it by hand",
                pp.noun, task.target
            );
            refuse(why, &mut job, line);
            continue;
        }
        if let Some(held) = job.holding.as_deref()
            && held != task.target.as_str()
        {
            let why = format!(
                "the gripper still holds {noun} {held} since the robot was stopped; \
                 install {noun} {held} first",
                noun = pp.noun
            );
            refuse(why, &mut job, line);
            continue;
        }
        if let Some((_, other, ..)) = standing.iter().find(|(o, _, _, moving, _)| *o != e && *moving) {
            RobotLine::say(line, words.say(&words.waiting_for_motion, &task, site.site().trade(), &[("other", &other)]));
            continue;
        }
        // The site's obstacles, the panels where they are (a panel still on
        // the tool, carried on from where the robot stopped, is not on the
        // rack), and the app's other robots where they stand.
        let mut all: Vec<Obstacle> = obstacles.0.as_ref().clone();
        all.extend(panel_obstacles(site.site(), site.state()));
        if let Some(held) = &job.holding {
            pp.held = true;
            all.retain(|o| &o.id != held);
        }
        let mut around = Vec::new();
        for (other, _, q, _, space) in standing.iter().filter(|(o, ..)| *o != e) {
            all.extend(space.iter().cloned());
            around.push((*other, q.clone()));
        }
        // Each motion ends back at the robot's park where it has one (on a
        // site with an authority, where it first stood still), out of the
        // other robots' way.
        let park = match (parks.get(e), authority.as_ref()) {
            (Ok(park), _) => Some(park.0.clone()),
            (_, None) => None,
            (_, Some(a)) => match a.park(e) {
                Some(q) => Some(q.to_vec()),
                None => {
                    RobotLine::say(line, words.waiting_still.clone());
                    continue;
                }
            },
        };
        let start = root.positions(&states);
        let plan_job = PlanJob::spawn(
            root.model.clone(),
            root.kinematics.base(),
            start,
            pp.clone(),
            all,
            PlanSettings { park, ..PlanSettings::default() },
        );
        RobotLine::say(line, words.say(&words.planning, &task, site.site().trade(), &[]));
        job.stage = Stage::Planning { task, job: plan_job, pp, around };
    }
}

/// Plays the plan of an approved task, or sends it to the ROS controller.
fn execute_approved(
    mut commands: Commands,
    backend: Res<RobotBackend>,
    links: Query<&cobuild_ros::RosLink>,
    mut robots: Query<(Entity, &mut RobotJob, &mut RobotLine)>,
    elements: Query<(Entity, &Pointable)>,
    mut started: MessageWriter<TaskStarted>,
    mut ended: MessageWriter<TaskEnded>,
    mut ros: MessageWriter<cobuild_ros::RosCommand>,
    site: Res<SiteTasks>,
    authority: Option<Res<SiteAuthority>>,
    words: Res<RobotWords>,
) {
    for (robot, mut job, mut line) in &mut robots {
        let Some(task) = job.approved.clone() else { continue };
        let Some((ready_task, plan)) = job.ready() else { continue };
        if *ready_task != task {
            continue;
        }
        let fail = |cause: FailCause| TaskEnded {
            task: task.clone(),
            robot: Some(robot),
            end: TaskEnd::Failed { cause, motion: None },
        };
        // With a site authority, only a task it gave this worker starts.
        match authority.as_ref().map(|a| a.claim(&task)) {
            None | Some(Some(Claim::Granted)) => {}
            Some(None | Some(Claim::Pending(_))) => {
                RobotLine::say(line.reborrow(), words.asking.clone());
                continue;
            }
            Some(Some(Claim::Waiting { reason, .. } | Claim::NotYet(reason))) => {
                RobotLine::say(line.reborrow(), words.say(&words.waiting, &task, site.site().trade(), &[("reason", reason)]));
                continue;
            }
            Some(Some(Claim::Refused(why))) => {
                RobotLine::say(line, words.say(&words.refused, &task, site.site().trade(), &[("why", why)]));
                ended.write(fail(FailCause::Refused(why.clone())));
                job.approved = None;
                job.stage = Stage::Idle;
                continue;
            }
        }
        let plan = match plan.clone() {
            Ok(plan) => plan,
            Err(why) => {
                ended.write(fail(FailCause::NoPlan(why)));
                job.approved = None;
                job.stage = Stage::Idle;
                continue;
            }
        };
        let panel = elements.iter().find(|(_, e)| e.id == task.target.as_str()).map(|(e, _)| e);
        // The board as the planner had it: the people monitor measures to it too.
        let load = job.ready_pick_place().map(PickPlace::attached);
        let trajectory = Arc::new(plan.trajectory.clone());
        let motion = match *backend {
            RobotBackend::Local => RobotMotion::new(trajectory, panel),
            RobotBackend::Ros => {
                if job.ending_ros_job.is_some() {
                    RobotLine::say(line, words.waiting_for_controller.clone());
                    continue;
                }
                let problem = match links.get(robot) {
                    Ok(l) => l.problem(),
                    Err(_) => Some("the ROS bridge is not running".into()),
                };
                if let Some(why) = problem {
                    RobotLine::say(line, words.say(&words.cant_start, &task, site.site().trade(), &[("why", &why)]));
                    ended.write(fail(FailCause::CantStart(why)));
                    job.approved = None;
                    job.stage = Stage::Idle;
                    continue;
                }
                let id = job.next_ros_job();
                ros.write(cobuild_ros::RosCommand {
                    robot,
                    command: cobuild_ros::bridge::Command::Execute(cobuild_ros::convert::job(id, &plan.trajectory)),
                });
                job.ros_job = Some(id);
                RobotMotion::external(trajectory, panel)
            }
        };
        let motion = match load {
            Some(load) => motion.with_load(load),
            None => motion,
        };
        commands
            .entity(robot)
            .remove::<MotionPreview>()
            .remove::<cobuild_robot::HeldObject>()
            .insert(motion);
        info!("robot: executing {task} ({:.1} s, {:?})", plan.trajectory.duration(), *backend);
        RobotLine::say(line, words.say(&words.installing, &task, site.site().trade(), &[]));
        started.write(TaskStarted { task: task.clone(), robot });
        job.stage = Stage::Executing { task };
        job.approved = None;
    }
}

/// The ghost of the planned motion while the worker decides (drawn unless
/// something hides the previews: [`chat_hides_previews`]).
fn show_plan_preview(
    mut commands: Commands,
    dialogue: Res<Dialogue>,
    robots: Query<(Entity, &RobotJob, Has<MotionPreview>)>,
) {
    let proposed = proposed_task(&dialogue);
    for (e, job, previewed) in &robots {
        let plan = match (proposed, &job.stage) {
            (Some(t), Stage::Planned { task, plan: Ok(plan), pp, .. }) if t == task => Some((plan, pp)),
            _ => None,
        };
        match (plan, previewed) {
            (Some((plan, pp)), false) => {
                commands.entity(e).insert(MotionPreview::new(
                    Arc::new(plan.trajectory.clone()),
                    Some(cobuild_robot::GhostBox::of_panel(pp)),
                ));
            }
            (None, true) => {
                commands.entity(e).remove::<MotionPreview>();
            }
            _ => {}
        }
    }
}

/// The chat's "Preview motion" box, unticked, hides the previews: said to the
/// robot crate (which keeps who hides them) as it changes.
fn chat_hides_previews(
    chat: Option<Res<cobuild_chat::ChatState>>,
    mut said: Local<Option<bool>>,
    mut hide: MessageWriter<cobuild_robot::HidePreview>,
) {
    let hidden = chat.is_some_and(|c| !c.preview_motion);
    if *said != Some(hidden) {
        *said = Some(hidden);
        hide.write(cobuild_robot::HidePreview { source: "the chat's Preview motion", hidden });
    }
}

/// Closes the task under way on a robot when its motion ends.
fn close_tasks(
    mut robots: Query<(&mut RobotJob, &mut RobotLine)>,
    monitors: Query<&cobuild_robot::people::SafetyMonitor>,
    people: Res<cobuild_robot::people::PeopleSettings>,
    backend: Res<RobotBackend>,
    mut done: MessageReader<MotionFinished>,
    mut stopped: MessageReader<MotionStopped>,
    mut ended: MessageWriter<TaskEnded>,
    site: Res<SiteTasks>,
    words: Res<RobotWords>,
) {
    let trade = site.site().trade();
    for d in done.read() {
        let Ok((mut job, line)) = robots.get_mut(d.robot) else { continue };
        job.holding = None;
        job.ros_job = None;
        // The site changed: an earlier plan or refusal no longer holds.
        let Stage::Executing { task } = std::mem::take(&mut job.stage) else { continue };
        info!("robot: {task} done");
        RobotLine::say(line, words.say(&words.installed, &task, trade, &[]));
        ended.write(TaskEnded { task, robot: Some(d.robot), end: TaskEnd::Completed });
    }
    for s in stopped.read() {
        let Ok((mut job, line)) = robots.get_mut(s.robot) else { continue };
        // Canceled: over once the controller says so (`crate::ros`).
        job.ending_ros_job = job.ros_job.take();
        let cause = job.stop_cause.take();
        let Stage::Executing { task } = std::mem::take(&mut job.stage) else { continue };
        job.holding = s.holding.then(|| task.target.to_string());
        let released = s.phase == Some(Phase::Retreat);
        if released {
            job.let_go.push(task.target.to_string());
        }
        let motion = MotionStop {
            during: s.phase.map(|p| p.label().to_string()),
            target: if s.holding {
                TargetAfter::Held
            } else if released {
                TargetAfter::LetGo
            } else {
                TargetAfter::Untouched
            },
        };
        // No cause said: the worker's Stop, or over ROS 2 without a speed
        // scaling input a protective stop for a person (which halts a motion
        // a controller executes; one played here, or slowed through that
        // input, is held instead).
        let cancels = *backend == RobotBackend::Ros && !people.scaled_externally;
        let protective = monitors
            .get(s.robot)
            .ok()
            .filter(|m| cancels && m.state().is_stopped())
            .and_then(|m| m.state().person().map(str::to_owned));
        let end = match cause {
            None => TaskEnd::Interrupted { cause: protective.map_or(InterruptCause::Worker, InterruptCause::PersonNear), motion },
            Some(StopCause::Interrupt(cause)) => TaskEnd::Interrupted { cause, motion },
            Some(StopCause::Fail(cause)) => TaskEnd::Failed { cause, motion: Some(motion) },
        };
        say_stopped(line, &words, trade, &task, &end);
        ended.write(TaskEnded { task, robot: Some(s.robot), end });
    }
}
