//! The Bevy side: robot entities, kinematics, playback, stop, preview.

use std::sync::{Arc, Mutex, mpsc};

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use k::nalgebra as na;

use crate::kinematics::Kinematics;
use crate::model::{RobotError, RobotModel, Shape};
use crate::plan::{self, Plan, PlanError};
use crate::trajectory::{EventKind, Phase, Trajectory};
use crate::collision;

/// The state of one joint, in its own units (rad or m).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct JointState {
    pub position: f64,
    pub velocity: f64,
}

/// A movable joint's entity: which robot, which joint.
#[derive(Component, Clone, Debug)]
pub struct RobotJoint {
    pub robot: Entity,
    pub index: usize,
    pub name: String,
}

/// A link's entity.
#[derive(Component, Clone, Debug)]
pub struct RobotLink {
    pub robot: Entity,
    pub index: usize,
    pub name: String,
}

/// The robot's root entity: its transform places the robot's world frame.
#[derive(Component)]
pub struct RobotRoot {
    pub model: Arc<RobotModel>,
    /// Joint entities, in the model's joint order.
    pub joints: Vec<Entity>,
    /// Link entities, in the model's link order.
    pub links: Vec<Entity>,
    pub kinematics: Kinematics,
}

impl RobotRoot {
    /// The joint positions now.
    pub fn positions(&self, states: &Query<&JointState>) -> Vec<f64> {
        self.joints
            .iter()
            .map(|e| states.get(*e).map_or(0.0, |s| s.position))
            .collect()
    }
}

/// Settings of [`RobotPlugin`].
#[derive(Clone, Debug, Resource)]
pub struct RobotSettings {
    /// The robot (default: the built-in arm on its track) and how it is
    /// mounted; `base` says where.
    pub description: crate::RobotDescription,
    /// The site's fixed elements, which the robot must stand clear of where
    /// it is spawned at start-up (else it is not spawned and
    /// [`RobotStatus`] says why); empty: not checked.
    pub site: Arc<Vec<collision::Obstacle>>,
    /// Spawn the robot at start-up (with `base` and `home`); off: call
    /// [`spawn_robot`] yourself.
    pub spawn_on_startup: bool,
    /// The robot's base pose in its world frame.
    pub base: na::Isometry3<f64>,
    /// Joint positions at start; `None`: zero, within limits.
    pub home: Option<Vec<f64>>,
    /// Transform of the robot's world frame in the scene.
    pub frame: Transform,
    /// Playback speed (1 = real time).
    pub playback_speed: f64,
}

impl Default for RobotSettings {
    fn default() -> Self {
        RobotSettings {
            description: crate::RobotDescription::default(),
            site: Arc::default(),
            spawn_on_startup: false,
            base: na::Isometry3::identity(),
            home: None,
            frame: Transform::IDENTITY,
            playback_speed: 1.0,
        }
    }
}

impl RobotSettings {
    /// Loads the model the settings name, mounted as placed.
    pub fn load(&self) -> Result<RobotModel, RobotError> {
        self.description.load()
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum RobotSystems {
    /// Joint states are written (trajectory playback, ROS).
    Drive,
    /// Link transforms follow the joint states; held objects follow the tool.
    Kinematics,
}

/// A trajectory being played on a robot (insert it on the [`RobotRoot`]).
#[derive(Component, Clone)]
pub struct RobotMotion {
    pub trajectory: Arc<Trajectory>,
    /// Seconds into it.
    pub t: f64,
    /// The entity the gripper takes at the attach event.
    pub object: Option<Entity>,
    /// Who moves the joints: `false`, this plugin plays the trajectory;
    /// `true`, someone else does (a ROS controller, whose joint states drive
    /// the joints) and sets `t` from its feedback. Gripper events happen as
    /// `t` passes them either way, and the motion finishes when `t` reaches
    /// the end.
    pub external: bool,
    /// What the tool carries between the attach and release events, for
    /// the people monitor's distances ([`crate::people`]); `None`: the arm only.
    pub load: Option<collision::Attached>,
    held: Option<Mat4>,
    next_event: usize,
}

impl RobotMotion {
    pub fn new(trajectory: Arc<Trajectory>, object: Option<Entity>) -> Self {
        RobotMotion {
            trajectory,
            t: 0.0,
            object,
            external: false,
            load: None,
            held: None,
            next_event: 0,
        }
    }

    /// The same, carrying `load` between its attach and release events.
    pub fn with_load(self, load: collision::Attached) -> Self {
        RobotMotion { load: Some(load), ..self }
    }

    /// A motion someone else executes (see [`RobotMotion::external`]).
    pub fn external(trajectory: Arc<Trajectory>, object: Option<Entity>) -> Self {
        RobotMotion {
            external: true,
            ..RobotMotion::new(trajectory, object)
        }
    }

    pub fn phase(&self) -> Option<Phase> {
        self.trajectory.phase_at(self.t)
    }

    pub fn is_holding(&self) -> bool {
        self.held.is_some()
    }
}

/// An object the tool holds outside any motion (after a stop mid-carry).
#[derive(Component, Clone, Copy, Debug)]
pub struct HeldObject {
    pub entity: Entity,
    /// The object's transform relative to the tool link's (scene space).
    pub relative: Mat4,
}

/// Halt every motion of this robot (or all robots) at once.
#[derive(Message, Clone, Copy, Debug)]
pub struct StopRobot(pub Option<Entity>);

/// Where a motion someone else executes has got to ([`RobotMotion::external`]):
/// `t` seconds into its trajectory, from the executor's feedback (a time past
/// the end: it is done). The motion's clock only moves forward.
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct MotionProgress {
    pub robot: Entity,
    pub t: f64,
}

/// `source` holds the motion previews where they are (`paused`: the worker
/// can't see them, the VR headset is off) or lets them play on; they play
/// when no source holds them.
#[derive(Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct PausePreview {
    pub source: &'static str,
    pub paused: bool,
}

/// `source` hides the motion previews (`hidden`: the worker turned them off,
/// the chat's "Preview motion") or shows them again; they are drawn when no
/// source hides them.
#[derive(Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct HidePreview {
    pub source: &'static str,
    pub hidden: bool,
}

/// The sources pausing ([`PausePreview`]) and hiding ([`HidePreview`]) the
/// previews; kept by this plugin alone, from those messages.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct PreviewHolds {
    paused: std::collections::BTreeSet<&'static str>,
    hidden: std::collections::BTreeSet<&'static str>,
}

impl PreviewHolds {
    pub fn is_paused(&self) -> bool {
        !self.paused.is_empty()
    }

    pub fn is_hidden(&self) -> bool {
        !self.hidden.is_empty()
    }
}

/// A motion played to its end.
#[derive(Message, Clone, Copy, Debug)]
pub struct MotionFinished {
    pub robot: Entity,
}

/// A motion halted by [`StopRobot`] before its end.
#[derive(Message, Clone, Copy, Debug)]
pub struct MotionStopped {
    pub robot: Entity,
    pub phase: Option<Phase>,
    /// Whether the gripper still holds the object.
    pub holding: bool,
}

/// A planned motion shown as a translucent ghost, looping (insert on the
/// [`RobotRoot`]; remove to hide it).
#[derive(Component, Clone)]
pub struct MotionPreview {
    pub trajectory: Arc<Trajectory>,
    /// The carried object, shown between attach and release.
    pub object: Option<GhostBox>,
    pub t: f64,
    ghost: Vec<Entity>,
    ghost_object: Option<Entity>,
}

impl MotionPreview {
    pub fn new(trajectory: Arc<Trajectory>, object: Option<GhostBox>) -> Self {
        MotionPreview {
            trajectory,
            object,
            t: 0.0,
            ghost: Vec::new(),
            ghost_object: None,
        }
    }
}

/// A box carried by the tool, as the preview shows it.
#[derive(Clone, Copy, Debug)]
pub struct GhostBox {
    /// Half extents along the box's own axes.
    pub half_extents: [f64; 3],
    /// The box centre's pose in the tool frame.
    pub in_tool: na::Isometry3<f64>,
}

impl GhostBox {
    /// The panel of a pick-and-place, as its tool holds it.
    pub fn of_panel(task: &plan::PickPlace) -> Self {
        let [w, h, t] = task.size;
        GhostBox {
            half_extents: [h / 2.0, w / 2.0, t / 2.0],
            in_tool: task.attached().in_tool,
        }
    }
}

/// Marks the ghost's entities.
#[derive(Component)]
pub struct Ghost;

/// A plan made on a worker thread.
pub struct PlanJob {
    rx: Mutex<mpsc::Receiver<Result<Plan, PlanError>>>,
}

impl PlanJob {
    /// Plans on a new thread with its own kinematics and collision model.
    pub fn spawn(
        model: Arc<RobotModel>,
        base: na::Isometry3<f64>,
        start: Vec<f64>,
        task: plan::PickPlace,
        obstacles: Vec<collision::Obstacle>,
        settings: plan::PlanSettings,
    ) -> Self {
        let (tx, rx) = mpsc::channel();
        std::thread::Builder::new()
            .name("cobuild-planner".into())
            .spawn(move || {
                let kin = Kinematics::new(&model, base);
                let col = collision::CollisionModel::new(&model, &kin);
                let r = plan::plan_pick_place(&model, &kin, &col, &start, &task, &obstacles, &settings);
                let _ = tx.send(r);
            })
            .expect("a thread for the planner");
        PlanJob { rx: Mutex::new(rx) }
    }

    /// The result, once there is one.
    pub fn try_take(&self) -> Option<Result<Plan, PlanError>> {
        let rx = self.rx.lock().unwrap_or_else(|p| p.into_inner());
        match rx.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err(PlanError::NoPath {
                what: "plan the motion".into(),
                detail: "the planner stopped unexpectedly".into(),
            })),
        }
    }
}

/// Why the robot is not there, when it isn't.
#[derive(Resource, Clone, Debug, Default)]
pub struct RobotStatus {
    pub error: Option<String>,
}

#[derive(Default)]
pub struct RobotPlugin {
    pub settings: RobotSettings,
}

impl Plugin for RobotPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<JointState>()
            .insert_resource(self.settings.clone())
            .init_resource::<RobotStatus>()
            .add_message::<StopRobot>()
            .add_message::<MotionFinished>()
            .add_message::<MotionStopped>()
            .add_message::<MotionProgress>()
            .add_message::<PausePreview>()
            .add_message::<HidePreview>()
            .init_resource::<PreviewHolds>()
            .configure_sets(Update, (RobotSystems::Drive, RobotSystems::Kinematics).chain())
            .add_systems(Startup, spawn_from_settings)
            .add_systems(Update, (stop, follow_progress, play_motion).chain().in_set(RobotSystems::Drive))
            // The preview's pauses first, after the drive: a pause asked for
            // before it (the headset's) holds this frame.
            .add_systems(
                Update,
                (apply_preview_holds, update_links, carry_held, show_preview).chain().in_set(RobotSystems::Kinematics),
            );
    }
}

fn spawn_from_settings(
    mut commands: Commands,
    settings: Res<RobotSettings>,
    mut status: ResMut<RobotStatus>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if !settings.spawn_on_startup {
        return;
    }
    match place_robot(&settings.description, settings.base, settings.home.clone(), &settings.site) {
        Ok((model, home)) => {
            spawn_robot(
                &mut commands,
                &mut meshes,
                &mut materials,
                Arc::new(model),
                settings.base,
                home.as_deref(),
                settings.frame,
            );
        }
        Err(e) => {
            error!("robot: {e}");
            status.error = Some(e);
        }
    }
}

/// Loads `description` and checks it where it stands: mounted at `base`, at
/// `home` (else the SRDF's named home), clear of `site`'s fixed elements
/// (not checked where `site` is empty). Returns the model and its home, or
/// why it can't stand there, naming the file.
pub fn place_robot(
    description: &crate::RobotDescription,
    base: na::Isometry3<f64>,
    home: Option<Vec<f64>>,
    site: &[collision::Obstacle],
) -> Result<(RobotModel, Option<Vec<f64>>), String> {
    let model = description.load().map_err(|e| e.to_string())?;
    // The home given, else the one the SRDF names.
    let home = home.or_else(|| model.named_home());
    if !site.is_empty() {
        crate::placement::check_on_site(&model, &description.placement, base, home.as_deref().unwrap_or_default(), site)
            .map_err(|e| format!("{}: {e}", model.source))?;
    }
    Ok((model, home))
}

/// Spawns `model` with its base at `base`, at joint positions `home` (zero
/// where `None`); returns the [`RobotRoot`] entity.
pub fn spawn_robot(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    model: Arc<RobotModel>,
    base: na::Isometry3<f64>,
    home: Option<&[f64]>,
    frame: Transform,
) -> Entity {
    let root = commands.spawn_empty().id();
    spawn_robot_on(commands, root, meshes, materials, model, base, home, frame);
    root
}

/// [`spawn_robot`] on an entity of the caller's: components already on
/// `root` (a name on the site, a ROS 2 namespace) are there when its
/// [`RobotRoot`] is added, for the observers of that.
#[allow(clippy::too_many_arguments)]
pub fn spawn_robot_on(
    commands: &mut Commands,
    root: Entity,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    model: Arc<RobotModel>,
    base: na::Isometry3<f64>,
    home: Option<&[f64]>,
    frame: Transform,
) {
    let kin = Kinematics::new(&model, base);
    let q: Vec<f64> = match home {
        Some(h) if h.len() == model.dof() => h.to_vec(),
        _ => (0..model.dof()).map(|i| 0f64.clamp(kin.lower[i], kin.upper[i])).collect(),
    };
    let poses = kin.link_poses(&q);
    commands.entity(root).insert((Name::new(format!("Robot {}", model.name)), frame, Visibility::default()));
    let links: Vec<Entity> = model
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let link = commands
                .spawn((
                    Name::new(l.name.clone()),
                    RobotLink {
                        robot: root,
                        index: i,
                        name: l.name.clone(),
                    },
                    to_transform(&poses[i]),
                    Visibility::default(),
                    ChildOf(root),
                ))
                .id();
            for part in &l.visuals {
                // A mesh with its own materials (COLLADA) is drawn in their
                // colours (vertex colours times white).
                let own_colors = matches!(&part.shape, Shape::Mesh { mesh, .. } if !mesh.colors.is_empty());
                let color = if own_colors { [1.0; 4] } else { part.color.unwrap_or([0.6, 0.6, 0.62, 1.0]) };
                let material = materials.add(StandardMaterial {
                    base_color: Color::linear_rgba(color[0], color[1], color[2], color[3]),
                    perceptual_roughness: 0.6,
                    metallic: 0.1,
                    ..default()
                });
                let (mesh, fix) = visual_mesh(&part.shape);
                commands.spawn((
                    Mesh3d(meshes.add(mesh)),
                    MeshMaterial3d(material),
                    Transform::from_matrix(to_mat4(&part.origin) * fix),
                    ChildOf(link),
                ));
            }
            link
        })
        .collect();
    let joints: Vec<Entity> = model
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            commands
                .spawn((
                    Name::new(format!("joint {}", j.name)),
                    RobotJoint {
                        robot: root,
                        index: i,
                        name: j.name.clone(),
                    },
                    JointState {
                        position: q[i],
                        velocity: 0.0,
                    },
                    ChildOf(root),
                ))
                .id()
        })
        .collect();
    commands.entity(root).insert(RobotRoot {
        model,
        joints,
        links,
        kinematics: kin,
    });
}

/// A visual's mesh, and the fix from Bevy's primitive axes (y) to URDF's (z).
fn visual_mesh(shape: &Shape) -> (Mesh, Mat4) {
    let z_from_y = Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    match shape {
        Shape::Box { size } => (
            Cuboid::new(size[0] as f32, size[1] as f32, size[2] as f32).into(),
            Mat4::IDENTITY,
        ),
        Shape::Cylinder { radius, length } => {
            (Cylinder::new(*radius as f32, *length as f32).into(), z_from_y)
        }
        Shape::Capsule { radius, length } => {
            (Capsule3d::new(*radius as f32, *length as f32).into(), z_from_y)
        }
        Shape::Sphere { radius } => (Sphere::new(*radius as f32).into(), Mat4::IDENTITY),
        Shape::Mesh { scale, mesh, .. } => {
            // Flat shading: three vertices per triangle.
            let mut positions = Vec::with_capacity(mesh.triangles.len() * 3);
            let mut normals = Vec::with_capacity(mesh.triangles.len() * 3);
            let mut colors = Vec::with_capacity(if mesh.colors.is_empty() { 0 } else { mesh.triangles.len() * 3 });
            let s = Vec3::new(scale[0] as f32, scale[1] as f32, scale[2] as f32);
            for t in &mesh.triangles {
                let p = t.map(|i| Vec3::from(mesh.positions[i as usize]) * s);
                let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                for v in p {
                    positions.push(v.to_array());
                    normals.push(n.to_array());
                }
                if !mesh.colors.is_empty() {
                    colors.extend(t.map(|i| mesh.colors[i as usize]));
                }
            }
            let n = positions.len() as u32;
            let mut m = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
                .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
                .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
                .with_inserted_indices(Indices::U32((0..n).collect()));
            if !colors.is_empty() {
                m.insert_attribute(Mesh::ATTRIBUTE_COLOR, colors);
            }
            (m, Mat4::IDENTITY)
        }
    }
}

pub fn to_mat4(iso: &na::Isometry3<f64>) -> Mat4 {
    let m = iso.to_homogeneous();
    Mat4::from_cols_array(&std::array::from_fn(|i| m[(i % 4, i / 4)] as f32))
}

pub fn to_transform(iso: &na::Isometry3<f64>) -> Transform {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Transform {
        translation: Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        rotation: Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
        scale: Vec3::ONE,
    }
}

pub(crate) fn stop(
    mut commands: Commands,
    mut stops: MessageReader<StopRobot>,
    robots: Query<(Entity, &RobotRoot, Option<&RobotMotion>)>,
    mut states: Query<&mut JointState>,
    mut stopped: MessageWriter<MotionStopped>,
) {
    for StopRobot(which) in stops.read() {
        for (e, root, motion) in &robots {
            if which.is_some_and(|w| w != e) {
                continue;
            }
            let Some(motion) = motion else { continue };
            at_rest(root, &mut states);
            let mut ec = commands.entity(e);
            ec.remove::<RobotMotion>();
            if let (Some(object), Some(rel)) = (motion.object, motion.held) {
                ec.insert(HeldObject {
                    entity: object,
                    relative: rel,
                });
            }
            info!(
                "robot: stopped during {}",
                motion.phase().map_or("the motion", Phase::label)
            );
            stopped.write(MotionStopped {
                robot: e,
                phase: motion.phase(),
                holding: motion.held.is_some(),
            });
        }
    }
}

/// An external motion's clock, from its executor's feedback.
fn follow_progress(mut progress: MessageReader<MotionProgress>, mut robots: Query<&mut RobotMotion>) {
    for p in progress.read() {
        if let Ok(mut m) = robots.get_mut(p.robot)
            && m.external
        {
            let t = p.t.min(m.trajectory.duration());
            if t > m.t {
                m.t = t;
            }
        }
    }
}

/// Each source's hold on the previews, set or lifted.
fn apply_preview_holds(
    mut holds: ResMut<PreviewHolds>,
    mut pauses: MessageReader<PausePreview>,
    mut hides: MessageReader<HidePreview>,
) {
    for p in pauses.read() {
        if p.paused != holds.paused.contains(p.source) {
            if p.paused {
                info!("robot: previews paused by {}", p.source);
                holds.paused.insert(p.source);
            } else {
                info!("robot: {} lifted its pause on the previews", p.source);
                holds.paused.remove(p.source);
            }
        }
    }
    for h in hides.read() {
        if h.hidden != holds.hidden.contains(h.source) {
            if h.hidden {
                info!("robot: previews hidden by {}", h.source);
                holds.hidden.insert(h.source);
            } else {
                info!("robot: previews shown again by {}", h.source);
                holds.hidden.remove(h.source);
            }
        }
    }
}

fn play_motion(
    mut commands: Commands,
    time: Res<Time>,
    settings: Res<RobotSettings>,
    mut robots: Query<(Entity, &RobotRoot, &mut RobotMotion, Option<&crate::people::SafetyMonitor>)>,
    mut states: Query<&mut JointState>,
    globals: Query<&GlobalTransform>,
    parents: Query<&ChildOf>,
    mut objects: Query<&mut Transform, Without<RobotLink>>,
    mut finished: MessageWriter<MotionFinished>,
) {
    for (e, root, mut motion, monitor) in &mut robots {
        let t = if motion.external {
            motion.t.min(motion.trajectory.duration())
        } else {
            // Time-scaled for the people near (the path unchanged; 0: held).
            let scale = monitor.map_or(1.0, |m| m.scale());
            let dt = time.delta_secs_f64() * settings.playback_speed * scale;
            let t = (motion.t + dt).min(motion.trajectory.duration());
            motion.t = t;
            let Some((q, qd)) = motion.trajectory.sample(t) else { continue };
            for (i, j) in root.joints.iter().enumerate() {
                if let Ok(mut s) = states.get_mut(*j) {
                    s.position = q[i];
                    s.velocity = qd[i] * scale;
                }
            }
            t
        };
        // Gripper events up to now.
        while let Some(&(at, kind)) = motion.trajectory.events.get(motion.next_event) {
            if at > t {
                break;
            }
            motion.next_event += 1;
            match kind {
                EventKind::Attach => {
                    if let Some(object) = motion.object
                        && let Some((q_at, _)) = motion.trajectory.sample(at)
                    {
                        // The tool where it was at the event (not where this
                        // frame has it), in scene space.
                        let tool = tool_in_scene(root, &globals, e, &q_at);
                        if let Ok(og) = globals.get(object) {
                            motion.held = Some(tool.inverse() * og.to_matrix());
                        }
                    }
                }
                EventKind::Release => {
                    // Put the object where the tool let it go, then let go.
                    if let (Some(object), Some(rel), Some((q_at, _))) =
                        (motion.object, motion.held, motion.trajectory.sample(at))
                    {
                        let world = tool_in_scene(root, &globals, e, &q_at) * rel;
                        place_in_scene(object, world, &parents, &globals, &mut objects);
                    }
                    motion.held = None;
                }
            }
        }
        if t >= motion.trajectory.duration() {
            if !motion.external {
                at_rest(root, &mut states);
            }
            commands.entity(e).remove::<RobotMotion>();
            finished.write(MotionFinished { robot: e });
        }
    }
}

/// Every joint of `root` stands still.
fn at_rest(root: &RobotRoot, states: &mut Query<&mut JointState>) {
    for j in &root.joints {
        if let Ok(mut s) = states.get_mut(*j) {
            s.velocity = 0.0;
        }
    }
}

/// The tool link's transform in scene space at joint state `q`.
fn tool_in_scene(root: &RobotRoot, globals: &Query<&GlobalTransform>, e: Entity, q: &[f64]) -> Mat4 {
    let frame = globals.get(e).map_or(Mat4::IDENTITY, |g| g.to_matrix());
    frame * to_mat4(&root.kinematics.tool_pose(q))
}

fn update_links(
    robots: Query<&RobotRoot>,
    changed: Query<(), Changed<JointState>>,
    states: Query<&JointState>,
    mut links: Query<&mut Transform, With<RobotLink>>,
) {
    for root in &robots {
        if !root.joints.iter().any(|j| changed.contains(*j)) {
            continue;
        }
        let q = root.positions(&states);
        // The scene follows k's chain.
        let poses = root.kinematics.link_poses_k(&q);
        for (l, pose) in root.links.iter().zip(&poses) {
            if let Ok(mut t) = links.get_mut(*l) {
                *t = to_transform(pose);
            }
        }
    }
}

/// Moves held objects with the tool.
fn carry_held(
    robots: Query<(Entity, &RobotRoot, Option<&RobotMotion>, Option<&HeldObject>)>,
    states: Query<&JointState>,
    globals: Query<&GlobalTransform>,
    parents: Query<&ChildOf>,
    mut transforms: Query<&mut Transform, Without<RobotLink>>,
) {
    for (e, root, motion, held) in &robots {
        let (object, rel) = match (motion, held) {
            (Some(m), _) => match (m.object, m.held) {
                (Some(o), Some(r)) => (o, r),
                _ => continue,
            },
            (None, Some(h)) => (h.entity, h.relative),
            _ => continue,
        };
        let q = root.positions(&states);
        let world = tool_in_scene(root, &globals, e, &q) * rel;
        place_in_scene(object, world, &parents, &globals, &mut transforms);
    }
}

/// Sets `object`'s local transform so that its scene transform is `world`.
fn place_in_scene(
    object: Entity,
    world: Mat4,
    parents: &Query<&ChildOf>,
    globals: &Query<&GlobalTransform>,
    transforms: &mut Query<&mut Transform, Without<RobotLink>>,
) {
    let parent = parents
        .get(object)
        .ok()
        .and_then(|p| globals.get(p.parent()).ok())
        .map_or(Mat4::IDENTITY, |g| g.to_matrix());
    if let Ok(mut t) = transforms.get_mut(object) {
        *t = Transform::from_matrix(parent.inverse() * world);
    }
}

fn show_preview(
    mut commands: Commands,
    time: Res<Time>,
    holds: Res<PreviewHolds>,
    mut robots: Query<(Entity, &RobotRoot, &mut MotionPreview)>,
    mut removed: RemovedComponents<MotionPreview>,
    ghosts: Query<Entity, With<Ghost>>,
    mut transforms: Query<&mut Transform, With<Ghost>>,
    mut visibility: Query<&mut Visibility, With<Ghost>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if removed.read().next().is_some() {
        // A preview was taken away: drop the ghosts of robots that have none.
        let keep: Vec<Entity> = robots
            .iter()
            .flat_map(|(_, _, p)| p.ghost.iter().copied().chain(p.ghost_object))
            .collect();
        for g in &ghosts {
            if !keep.contains(&g) {
                commands.entity(g).despawn();
            }
        }
    }
    for (e, root, mut preview) in &mut robots {
        if preview.ghost.is_empty() {
            let material = materials.add(StandardMaterial {
                base_color: Color::linear_rgba(0.2, 0.75, 1.0, 0.28),
                alpha_mode: AlphaMode::Blend,
                unlit: true,
                ..default()
            });
            let mut ghost = Vec::new();
            for l in &root.model.links {
                let link = commands
                    .spawn((Ghost, Transform::IDENTITY, Visibility::Hidden, ChildOf(e)))
                    .id();
                // The base never moves: a ghost of it would only cloud it.
                if l.name == root.model.root_link {
                    ghost.push(link);
                    continue;
                }
                for part in &l.visuals {
                    let (mesh, fix) = visual_mesh(&part.shape);
                    commands.spawn((
                        Mesh3d(meshes.add(mesh)),
                        MeshMaterial3d(material.clone()),
                        Transform::from_matrix(to_mat4(&part.origin) * fix),
                        ChildOf(link),
                    ));
                }
                ghost.push(link);
            }
            preview.ghost = ghost;
            if let Some(b) = preview.object {
                let [x, y, z] = b.half_extents.map(|v| 2.0 * v as f32);
                preview.ghost_object = Some(
                    commands
                        .spawn((
                            Ghost,
                            Mesh3d(meshes.add(Cuboid::new(x, y, z))),
                            MeshMaterial3d(material),
                            Transform::IDENTITY,
                            Visibility::Hidden,
                            ChildOf(e),
                        ))
                        .id(),
                );
            }
            continue; // the entities exist from the next frame
        }
        let duration = preview.trajectory.duration();
        if duration > 0.0 && !holds.is_paused() {
            // Loop, with a short pause at the end.
            preview.t = (preview.t + time.delta_secs_f64()) % (duration + 1.0);
        }
        let t = preview.t.min(duration);
        let visible = !holds.is_hidden();
        let shown = if visible { Visibility::Inherited } else { Visibility::Hidden };
        let Some((q, _)) = preview.trajectory.sample(t) else { continue };
        let poses = root.kinematics.link_poses(&q);
        for (g, pose) in preview.ghost.iter().zip(&poses) {
            if let Ok(mut tr) = transforms.get_mut(*g) {
                *tr = to_transform(pose);
            }
            if let Ok(mut v) = visibility.get_mut(*g) {
                *v = shown;
            }
        }
        if let (Some(g), Some(b)) = (preview.ghost_object, preview.object) {
            let holding = preview.trajectory.holding_at(t);
            if let Ok(mut tr) = transforms.get_mut(g) {
                *tr = to_transform(&(poses[root.kinematics.tool_index] * b.in_tool));
            }
            if let Ok(mut v) = visibility.get_mut(g) {
                *v = if holding && visible { Visibility::Inherited } else { Visibility::Hidden };
            }
        }
    }
}

