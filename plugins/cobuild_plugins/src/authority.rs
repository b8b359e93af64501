//! The site authority, from one worker's app ([`SiteAuthorityPlugin`]; none:
//! the app is its own authority, as one app alone always was). Each task the
//! worker approves is claimed from `cobuild site-server` once its robot has a
//! plan, with the space the plan's motion sweeps, before the robot starts
//! it: the first worker to claim an element gets it, the others are told who
//! has it, and a claim whose space another robot's motion sweeps waits its
//! turn. Starts and ends are reported to the authority; what the authority
//! says is installed (by anyone) is installed in this session too, so the
//! guard refuses it here at once. With no site state from the authority for
//! [`AuthoritySettings::lost_after`], the app says so and refuses to approve
//! until it is back; started again after a crash, it hands back the tasks it
//! no longer has in hand once its robot stands still ([`STILL_FOR`]: the
//! robot's controller may still be making the motion the old app sent, whose
//! space stays reserved until then), and claims nothing before.
//!
//! The app says where each of its robots stands (a box per part) with each
//! heartbeat and each task's end; a claim whose motion would pass through
//! another worker's robot standing there waits until that robot has moved
//! away. So that robots stay out of each other's way between tasks, each
//! motion ends back at the robot's park ([`crate::robot::RobotPark`] where
//! configured, else where the robot first stood still), and the other
//! workers' robots are drawn where they stand (blue-grey boxes) beside the
//! space their motions reserve (orange).
//!
//! [`SiteAuthority`] is this plugin's, written only here; the robots' jobs
//! read each task's [`Claim`] and start a task only once it is granted.

use std::collections::HashMap;
use std::time::Instant;

use bevy::prelude::*;
use cobuild_ros::authority::client::{AuthorityClient, ClientEvent};
use cobuild_ros::authority::{AuthoritySettings, Request, RequestKind, Standing};
use cobuild_session::{SiteReported, TaskEnd, TaskEnded, TaskStarted};
use cobuild_robot::prelude::*;
use cobuild_robot::swept::{space_at, swept_space};
use cobuild_task::{HoldRecord, SpaceBox, Task};

use crate::robot::{RobotCollision, RobotJob};

/// How long a claim told to wait waits before it asks again.
pub const RETRY_AFTER: std::time::Duration = std::time::Duration::from_secs(1);

/// How long this app's robot must stand still before the tasks the app had
/// under way when it died go back to the site, and before it claims anything
/// new: the robot's controller goes on with the last motion it was sent
/// (a ROS 2 controller does not stop when its client is gone), and that
/// motion's space stays reserved until the robot is done with it.
pub const STILL_FOR: std::time::Duration = std::time::Duration::from_secs(1);

/// Joint positions closer than this (rad or m) are the same (a real arm's
/// encoders jitter by less).
const STILL_EPSILON: f64 = 1e-3;

/// Claims tasks from a site authority over ROS 2.
#[derive(Clone, Debug)]
pub struct SiteAuthorityPlugin {
    pub settings: AuthoritySettings,
    /// The worker this app is for, as the other workers are told it.
    pub worker: String,
    /// This app's robot, as the authority lists it; an app with several
    /// names each by its [`cobuild_session::RobotName`].
    pub robot: String,
    /// Tasks this app's journal had open when it started (closed there as
    /// interrupted): the authority is told so before anything else.
    pub interrupted: Vec<Task>,
}

/// Where the authority's systems run, in `Update`: after the dialogue
/// approves, before the jobs start what it grants
/// ([`crate::frame::CobuildSystems::Coordinate`]).
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub struct AuthoritySystems;

/// Where a task's claim stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Claim {
    /// Asked; request `id` not answered yet.
    Pending(u64),
    /// Not yet: another robot's motion is in the way (why); asked again
    /// [`RETRY_AFTER`] after `since`.
    Waiting { reason: String, since: Instant },
    Granted,
    /// Not this worker's to do, and why.
    Refused(String),
    /// Not asked yet, and why: the robot has not stood still since the app
    /// started ([`STILL_FOR`]). The authority has not seen this claim, so
    /// nothing about it is told to it should the task end meanwhile.
    NotYet(String),
}

/// The app's link to the site authority and its claims.
#[derive(Resource)]
pub struct SiteAuthority {
    client: Option<AuthorityClient>,
    /// Why there is no client.
    error: Option<String>,
    pub worker: String,
    pub robot: String,
    settings: AuthoritySettings,
    /// When the last site state came.
    last_state: Option<Instant>,
    /// When the plugin was built.
    started: Instant,
    /// The newest site state's stamp, seconds since the epoch.
    last_stamp: Option<f64>,
    held: Vec<HoldRecord>,
    installed: Vec<Task>,
    claims: HashMap<Task, Claim>,
    /// Answers owed for the robot's reports (their ids), kept only to log.
    reports: HashMap<u64, (RequestKind, Task)>,
    /// Tasks to tell the authority were interrupted, once it is heard from.
    interrupted: Vec<Task>,
    /// The robot each task was claimed for: its [`cobuild_session::RobotName`]
    /// where the app has several robots, else [`SiteAuthorityPlugin::robot`].
    robot_of: HashMap<Task, String>,
    /// Tasks whose end this app has told the authority (its robot's, or
    /// ones it found still held for it after a restart).
    closed: std::collections::HashSet<Task>,
    /// Since when this app's robots have not moved, and their joints then;
    /// `None`: not known (a robot's joint states don't come).
    still_since: Option<Instant>,
    last_positions: Vec<f64>,
    /// The robot has been seen standing still since the app started.
    settled: bool,
    /// Where this app's robots stand, as last told to the authority, by name.
    told_standing: HashMap<String, Vec<SpaceBox>>,
    /// Where the site's robots stand, as the authority last said (this
    /// app's own included).
    standing: Vec<Standing>,
    /// Each of this app's robots' park: where it stood once it first stood
    /// still after the app started. Each task's motion ends there, out of
    /// the other robots' way.
    park: HashMap<Entity, Vec<f64>>,
}

/// The app's link to the authority.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Link {
    /// Site states come.
    Up,
    /// Not heard from yet, since the app started less than
    /// [`AuthoritySettings::lost_after`] ago: claims wait.
    Connecting(String),
    /// Not reachable: claims are refused, saying why.
    Down(String),
}

impl SiteAuthority {
    /// Where the link to the authority stands.
    pub fn link(&self) -> Link {
        let domain = self.client.as_ref().map_or("?".to_string(), |c| c.domain.to_string());
        if let Some(e) = &self.error {
            return Link::Down(format!("the site authority can't be reached: {e}"));
        }
        match self.last_state {
            None => {
                let why = format!(
                    "no site state on {} (ROS domain {domain}) yet",
                    self.settings.site_topic
                );
                if self.started.elapsed() < self.settings.lost_after {
                    Link::Connecting(format!("waiting for the site authority: {why}"))
                } else {
                    Link::Down(format!("the site authority is not reachable: {why}"))
                }
            }
            Some(t) if t.elapsed() > self.settings.lost_after => Link::Down(format!(
                "the site authority is not reachable: no site state on {} (ROS domain {domain}) for {:.0} s",
                self.settings.site_topic,
                t.elapsed().as_secs_f64()
            )),
            Some(_) => Link::Up,
        }
    }

    /// Why the app can't use the authority now; `None` while it can.
    pub fn problem(&self) -> Option<String> {
        match self.link() {
            Link::Up => None,
            Link::Connecting(why) | Link::Down(why) => Some(why),
        }
    }

    pub fn is_connected(&self) -> bool {
        self.problem().is_none()
    }

    /// Whether this app's robot has stood still for [`STILL_FOR`], its joint
    /// states coming: only then are the tasks the app had under way when it
    /// died handed back, and new ones claimed.
    pub fn robot_still(&self) -> bool {
        self.still_since.is_some_and(|t| t.elapsed() >= STILL_FOR)
    }

    /// Whether claims wait: until the robot has first been seen standing
    /// still, and the tasks from before a restart are handed back.
    fn settling(&self) -> bool {
        !self.settled || !self.interrupted.is_empty()
    }

    /// Where `task`'s claim stands; `None`: not claimed.
    pub fn claim(&self, task: &Task) -> Option<&Claim> {
        self.claims.get(task)
    }

    /// Who holds which task, as the authority last said.
    pub fn held(&self) -> &[HoldRecord] {
        &self.held
    }

    /// What the authority last said is installed.
    pub fn installed(&self) -> &[Task] {
        &self.installed
    }

    /// Where `robot` goes back to after each task (its posture once it first
    /// stood still since the app started); `None` until then.
    pub fn park(&self, robot: Entity) -> Option<&[f64]> {
        self.park.get(&robot).map(Vec::as_slice)
    }

    /// Where the other workers' robots stand, as the authority last said.
    pub fn others_standing(&self) -> impl Iterator<Item = &Standing> {
        self.standing.iter().filter(|s| s.worker != self.worker)
    }

    /// The name the site knows `name`'s robot by: its own where the app has
    /// several, else [`SiteAuthorityPlugin::robot`].
    fn site_name(&self, name: Option<&cobuild_session::RobotName>, several: bool) -> String {
        match name {
            Some(n) if several => n.0.clone(),
            _ => self.robot.clone(),
        }
    }

    /// What the other workers' robots are doing, a line each (the chat's
    /// [`cobuild_session::SiteActivity`]).
    pub fn others(&self, trade: &cobuild_task::Trade) -> Vec<String> {
        self.lines(trade, |h| h.worker != self.worker)
    }

    /// Who does what on the site, a line per task held: "robot1 of ana:
    /// installing panel 503 on stud 608" (this app's own first).
    pub fn summary(&self, trade: &cobuild_task::Trade) -> Vec<String> {
        self.lines(trade, |_| true)
    }

    fn lines(&self, trade: &cobuild_task::Trade, keep: impl Fn(&HoldRecord) -> bool) -> Vec<String> {
        let mut held: Vec<&HoldRecord> = self.held.iter().filter(|h| keep(h)).collect();
        held.sort_by_key(|h| h.worker != self.worker);
        held.iter()
            .map(|h| {
                let doing = if h.started { "installing" } else { "about to install" };
                format!("{} of {}: {doing} {}", h.robot, h.worker, trade.task_words(&h.task))
            })
            .collect()
    }

    /// Tells the authority a task began or ended (an end with where the
    /// robot now stands); its answer is only logged.
    fn tell(&mut self, kind: RequestKind, task: &Task, detail: String) {
        let robot = self.robot_of.get(task).cloned().unwrap_or_else(|| self.robot.clone());
        let standing = match kind {
            RequestKind::Claim | RequestKind::Start => Vec::new(),
            _ => self.told_standing.get(&robot).cloned().unwrap_or_default(),
        };
        if let Some(id) = self.send(kind, task, detail, Vec::new(), standing, robot) {
            self.reports.insert(id, (kind, task.clone()));
        }
    }

    /// Hands back, interrupted, a task this app no longer has in hand (it was
    /// restarted while the task was under way): where the panel is, the
    /// worker checks.
    fn hand_back(&mut self, task: Task, trade: &cobuild_task::Trade) {
        let detail = format!(
            "the app was restarted during the task; check {} {} by hand",
            trade.target.noun, task.target
        );
        warn!("authority: {task}: {detail}");
        self.tell(RequestKind::Interrupt, &task, detail);
        self.closed.insert(task);
    }

    fn send(
        &mut self,
        kind: RequestKind,
        task: &Task,
        detail: String,
        swept: Vec<SpaceBox>,
        standing: Vec<SpaceBox>,
        robot: String,
    ) -> Option<u64> {
        let r = Request {
            kind,
            worker: self.worker.clone(),
            robot,
            task: task.clone(),
            detail,
            swept,
            standing,
        };
        self.client.as_mut().map(|c| c.send(&r))
    }
}

impl Plugin for SiteAuthorityPlugin {
    fn build(&self, app: &mut App) {
        let (client, error) = match AuthorityClient::start(self.settings.clone(), &self.worker) {
            Ok(c) => {
                info!("authority: worker {:?} on ROS domain {}", self.worker, c.domain);
                (Some(c), None)
            }
            Err(e) => {
                error!("authority: {e}");
                (None, Some(e.to_string()))
            }
        };
        app.insert_resource(SiteAuthority {
            client,
            error,
            worker: self.worker.clone(),
            robot: self.robot.clone(),
            settings: self.settings.clone(),
            last_state: None,
            started: Instant::now(),
            last_stamp: None,
            held: Vec::new(),
            installed: Vec::new(),
            claims: HashMap::new(),
            reports: HashMap::new(),
            closed: Default::default(),
            interrupted: self.interrupted.clone(),
            robot_of: HashMap::new(),
            still_since: None,
            last_positions: Vec::new(),
            settled: false,
            told_standing: HashMap::new(),
            standing: Vec::new(),
            park: HashMap::new(),
        })
        .init_resource::<cobuild_session::SiteActivity>()
        .add_message::<SiteReported>()
        .add_systems(
            Update,
            (watch_robot, tell_standing, receive, claim_planned, report, refuse_while_lost)
                .chain()
                .in_set(AuthoritySystems),
        )
        .add_systems(
            Update,
            (draw_reserved_space, draw_others_standing)
                .in_set(AuthoritySystems)
                .run_if(resource_exists::<bevy::gizmos::config::GizmoConfigStore>),
        );
    }
}

/// Answers to claims; the site state, with what it says is installed handed
/// to the session.
fn receive(
    mut authority: ResMut<SiteAuthority>,
    mut reported: MessageWriter<SiteReported>,
    site: Res<cobuild_session::SiteTasks>,
    mut activity: ResMut<cobuild_session::SiteActivity>,
) {
    let Some(client) = authority.client.as_ref() else { return };
    let events: Vec<ClientEvent> = client.events().collect();
    for e in events {
        match e {
            ClientEvent::Reply { id, reply } => {
                if let Some((kind, task)) = authority.reports.remove(&id) {
                    if !reply.accepted {
                        warn!("authority: {kind:?} {task} refused: {}", reply.reason);
                    }
                    continue;
                }
                let Some(task) = authority
                    .claims
                    .iter()
                    .find(|(_, c)| **c == Claim::Pending(id))
                    .map(|(t, _)| t.clone())
                else {
                    continue;
                };
                let claim = if reply.accepted {
                    info!("authority: {task} is ours");
                    Claim::Granted
                } else if reply.wait {
                    info!("authority: {task} waits: {}", reply.reason);
                    Claim::Waiting { reason: reply.reason, since: Instant::now() }
                } else {
                    info!("authority: {task} refused: {}", reply.reason);
                    Claim::Refused(reply.reason)
                };
                authority.claims.insert(task, claim);
            }
            ClientEvent::State(s) => {
                // A late joiner may be handed older samples first: only newer ones count.
                let stamp = s.header.stamp.as_secs_f64();
                if authority.last_stamp.is_some_and(|last| stamp < last) {
                    continue;
                }
                authority.last_stamp = Some(stamp);
                if authority.last_state.is_none_or(|t| t.elapsed() > authority.settings.lost_after) {
                    info!("authority: site {:?}: {} installed, {} held", s.site, s.installed.len(), s.held.len());
                }
                authority.last_state = Some(Instant::now());
                let installed: Vec<Task> = s.installed.iter().map(Task::from).collect();
                authority.held = s.held.iter().map(HoldRecord::from).collect();
                authority.standing = s.standing.iter().map(Standing::from).collect();
                if installed != authority.installed {
                    reported.write(SiteReported(installed.clone()));
                    authority.installed = installed;
                }
                let others = authority.others(site.site().trade());
                if activity.0 != others {
                    activity.0 = others;
                }
                // What the authority holds for this worker now, not what it
                // held a while ago (its state comes again every second).
                let age = cobuild_ros::msg::Time::now().as_secs_f64() - stamp;
                if age < 2.0 * cobuild_ros::authority::HEARTBEAT.as_secs_f64() && authority.robot_still() {
                    release_forgotten(&mut authority, site.site().trade());
                }
            }
        }
    }
}

/// Whether this app's robots stand still ([`SiteAuthority::robot_still`]):
/// their joints unchanged, and, for a robot over ROS 2, its joint states
/// coming.
fn watch_robot(
    mut authority: ResMut<SiteAuthority>,
    robots: Query<(Entity, &RobotRoot, Option<&cobuild_ros::RosLink>, Has<crate::robot::RobotPark>)>,
    states: Query<&JointState>,
) {
    if robots.iter().any(|(_, _, link, _)| link.is_some_and(|l| !l.is_connected())) {
        if authority.still_since.is_some() {
            authority.still_since = None;
        }
        return;
    }
    let now: Vec<f64> = robots.iter().flat_map(|(_, root, _, _)| root.positions(&states)).collect();
    let moved = now.len() != authority.last_positions.len()
        || now.iter().zip(&authority.last_positions).any(|(a, b)| (a - b).abs() > STILL_EPSILON);
    if moved || authority.still_since.is_none() {
        authority.still_since = Some(Instant::now());
        authority.last_positions = now;
    }
    if authority.robot_still() {
        authority.settled = true;
        // A robot's park, where none is configured: where it first stood still.
        for (e, root, _, configured) in &robots {
            if !configured && !authority.park.contains_key(&e) {
                let q = root.positions(&states);
                info!("authority: robot {} parks at {q:.2?} after each task", root.model.name);
                authority.park.insert(e, q);
            }
        }
    }
}

/// How far a robot's part must move for where it stands to be told again, metres.
const STANDING_MOVED: f64 = 0.01;

/// Where each of this app's robots stands, to the authority (its client says
/// it with every heartbeat): once its joints are known, and again whenever
/// a part of it has moved by [`STANDING_MOVED`].
fn tell_standing(
    mut authority: ResMut<SiteAuthority>,
    robots: Query<(&RobotRoot, &RobotCollision, Option<&cobuild_session::RobotName>, Option<&cobuild_ros::RosLink>)>,
    states: Query<&JointState>,
) {
    if authority.client.is_none() {
        return;
    }
    let several = robots.iter().count() > 1;
    for (root, collision, name, link) in &robots {
        // Over ROS 2, only once its joint states come: before, the app only
        // has the posture it spawned it at.
        if link.is_some_and(|l| !l.is_connected()) {
            continue;
        }
        let name = authority.site_name(name, several);
        let space = space_at(&collision.0, &root.kinematics, &root.positions(&states), None);
        let moved = authority.told_standing.get(&name).is_none_or(|then| {
            then.len() != space.len()
                || then.iter().zip(&space).any(|(a, b)| {
                    (0..3).any(|i| (a.min[i] - b.min[i]).abs() > STANDING_MOVED || (a.max[i] - b.max[i]).abs() > STANDING_MOVED)
                })
        });
        if moved {
            if let Some(c) = authority.client.as_ref() {
                c.stand(&name, &space);
            }
            authority.told_standing.insert(name, space);
        }
    }
}

/// Tasks the authority still has as this worker's that this app does not
/// have in hand — it was restarted (killed, crashed) while they were under
/// way — are told as interrupted once its robot stands still: where the
/// panel is, the worker checks.
fn release_forgotten(authority: &mut SiteAuthority, trade: &cobuild_task::Trade) {
    let forgotten: Vec<Task> = authority
        .held
        .iter()
        .filter(|h| h.worker == authority.worker && !authority.claims.contains_key(&h.task) && !authority.closed.contains(&h.task))
        .map(|h| h.task.clone())
        .collect();
    for task in forgotten {
        authority.hand_back(task, trade);
    }
}

/// An approved task is claimed once its robot has a plan, with the space the
/// plan's motion sweeps; one told to wait is asked again after
/// [`RETRY_AFTER`]. While the authority can't be reached it is refused at
/// once, saying so.
fn claim_planned(
    mut authority: ResMut<SiteAuthority>,
    robots: Query<(&RobotRoot, &RobotJob, &RobotCollision, Option<&cobuild_session::RobotName>)>,
    site: Res<cobuild_session::SiteTasks>,
) {
    let several = robots.iter().count() > 1;
    // First, what the app's journal closed at start, before any new claim,
    // once the robot is done with the motion it may still be making.
    if authority.link() == Link::Up && authority.robot_still() {
        for task in std::mem::take(&mut authority.interrupted) {
            authority.hand_back(task, site.site().trade());
        }
    }
    for (root, job, collision, name) in &robots {
        let Some(task) = job.approved() else { continue };
        let Some((planned, Ok(plan))) = job.ready() else { continue };
        if planned != task {
            continue;
        }
        match authority.claim(task) {
            None | Some(Claim::NotYet(_)) => {}
            Some(Claim::Waiting { since, .. }) if since.elapsed() >= RETRY_AFTER => {}
            Some(_) => continue,
        }
        let claim = match authority.link() {
            // Asked once the authority is heard from.
            Link::Connecting(_) => continue,
            Link::Up if authority.settling() => Claim::NotYet(
                "the robot must stand still first (it may be finishing a motion from before the app started)".into(),
            ),
            Link::Down(why) => Claim::Refused(format!("{why}; approve again once it is back")),
            Link::Up => {
                let pp = job.ready_pick_place();
                let load = pp.map(|p| p.attached());
                let held = pp.is_some_and(|p| p.held);
                let swept = swept_space(&collision.0, &root.kinematics, &plan.trajectory, load.as_ref(), held);
                authority.closed.remove(task);
                let name = authority.site_name(name, several);
                authority.robot_of.insert(task.clone(), name.clone());
                match authority.send(RequestKind::Claim, task, String::new(), swept, Vec::new(), name) {
                    Some(id) => Claim::Pending(id),
                    None => Claim::Refused("the site authority's client is not running".into()),
                }
            }
        };
        authority.claims.insert(task.clone(), claim);
    }
}

/// The robot's starts and ends of granted tasks, to the authority; a claim
/// still pending when its task ended (it could not even be planned) is
/// withdrawn, should the authority have granted it meanwhile.
fn report(
    mut authority: ResMut<SiteAuthority>,
    mut started: MessageReader<TaskStarted>,
    mut ended: MessageReader<TaskEnded>,
    site: Res<cobuild_session::SiteTasks>,
) {
    for s in started.read() {
        if authority.claim(&s.task) == Some(&Claim::Granted) {
            authority.tell(RequestKind::Start, &s.task, String::new());
        }
    }
    for e in ended.read() {
        let Some(claim) = authority.claims.remove(&e.task) else { continue };
        let kind = match (&claim, &e.end) {
            (Claim::Refused(_) | Claim::NotYet(_), _) => continue,
            (Claim::Granted, TaskEnd::Completed) => RequestKind::Complete,
            (_, TaskEnd::Interrupted { .. }) => RequestKind::Interrupt,
            _ => RequestKind::Fail,
        };
        if let (Claim::Pending(id), Some(c)) = (&claim, authority.client.as_ref()) {
            c.forget(*id);
        }
        authority.tell(kind, &e.task, e.reason(site.site().trade()).unwrap_or_default());
        authority.closed.insert(e.task.clone());
    }
}

/// A claim still waiting when the authority goes quiet is refused: the worker
/// is told, and may approve again once it is back. The claim is withdrawn,
/// should the authority have granted it meanwhile.
fn refuse_while_lost(mut authority: ResMut<SiteAuthority>) {
    let Link::Down(why) = authority.link() else { return };
    let waiting: Vec<(Task, Option<u64>)> = authority
        .claims
        .iter()
        .filter_map(|(t, c)| match c {
            Claim::Pending(id) => Some((t.clone(), Some(*id))),
            Claim::Waiting { .. } => Some((t.clone(), None)),
            _ => None,
        })
        .collect();
    for (task, id) in waiting {
        if let (Some(c), Some(id)) = (authority.client.as_ref(), id) {
            c.forget(id);
        }
        warn!("authority: {task} not approved: {why}");
        authority.tell(RequestKind::Fail, &task, "withdrawn: the site authority was not reachable".into());
        authority.closed.insert(task.clone());
        authority
            .claims
            .insert(task, Claim::Refused(format!("{why}; approve again once it is back")));
    }
}

/// The space the other workers' robots have reserved for their motions,
/// drawn as orange boxes in the scene (where the app draws gizmos).
fn draw_reserved_space(authority: Res<SiteAuthority>, mut gizmos: Gizmos) {
    for h in authority.held.iter().filter(|h| h.worker != authority.worker) {
        let colour = if h.started { Color::srgb(1.0, 0.45, 0.0) } else { Color::srgb(1.0, 0.8, 0.3) };
        draw_boxes(&mut gizmos, &h.swept, colour);
    }
}

/// The other workers' robots where they stand, drawn as blue-grey boxes (one
/// per part) in the scene: this app does not have their descriptions.
fn draw_others_standing(authority: Res<SiteAuthority>, mut gizmos: Gizmos) {
    for s in authority.others_standing() {
        draw_boxes(&mut gizmos, &s.space, Color::srgb(0.45, 0.55, 0.75));
    }
}

fn draw_boxes(gizmos: &mut Gizmos, boxes: &[SpaceBox], colour: Color) {
    let r = crate::scene::site_frame();
    for b in boxes {
        let min = Vec3::new(b.min[0] as f32, b.min[1] as f32, b.min[2] as f32);
        let max = Vec3::new(b.max[0] as f32, b.max[1] as f32, b.max[2] as f32);
        let t = Transform {
            translation: r * ((min + max) / 2.0),
            rotation: r,
            scale: max - min,
        };
        gizmos.cube(t, colour);
    }
}
