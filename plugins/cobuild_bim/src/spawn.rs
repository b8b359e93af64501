//! Loading off the main thread and spawning the imported model, a chunk a frame.

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::time::{Duration, Instant};

use bevy::asset::RenderAssetUsages;
use bevy::math::DMat4;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;

use crate::import::{self, BimModel, Element, ImportError, Phase, Progress, Skipped, Timings};
use crate::{BimSystems, BimSettings};

/// Load an IFC file into the world.
#[derive(Message, Clone, Debug)]
pub struct LoadBim {
    pub path: PathBuf,
}

/// A model finished loading: its root entity and what came in.
#[derive(Message, Clone, Debug)]
pub struct BimLoaded {
    pub root: Entity,
    pub source: String,
    pub elements: usize,
    pub skipped: usize,
}

/// A model could not be loaded at all (see the error for the file and why).
#[derive(Message, Clone, Debug)]
pub struct BimLoadFailed {
    pub source: String,
    pub error: String,
}

/// A node of the spatial structure (project, site, building, storey, space).
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
pub struct BimSpatial {
    pub class: String,
    pub name: Option<String>,
    pub global_id: Option<String>,
    pub express_id: u32,
}

/// An element's `ObjectPlacement` in the site frame (metres, Z up), in `f64`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct BimPlacement(pub DMat4);

/// What a loaded model's root entity knows about it.
#[derive(Component, Clone, Debug)]
pub struct BimModelInfo {
    pub source: String,
    pub schema: String,
    pub length_unit: f64,
    /// Site frame → the file's own coordinates (the offset taken off).
    pub to_source: DMat4,
    pub counts: BTreeMap<String, usize>,
    pub mesh_count: usize,
    pub skipped: Vec<Skipped>,
    pub warnings: Vec<String>,
    pub timings: Timings,
    pub spawn_time: Duration,
}

enum WorkerMsg {
    Progress(Progress),
    Done(Box<Result<BimModel, ImportError>>),
}

enum LoadState {
    Working(Mutex<Receiver<WorkerMsg>>),
    Spawning(Box<SpawnJob>),
}

struct SpawnJob {
    model: BimModel,
    next: usize,
    spatial: HashMap<u32, Entity>,
    meshes: Vec<Option<Handle<Mesh>>>,
    materials: HashMap<[u32; 4], Handle<StandardMaterial>>,
    spawn_time: Duration,
}

/// A model on its way in, on its root entity; removed when it is in.
#[derive(Component)]
pub struct BimLoading {
    pub source: String,
    pub progress: Progress,
    state: LoadState,
}

impl BimLoading {
    /// Reads, parses and meshes `path` on a worker thread.
    pub fn start(path: PathBuf) -> Self {
        let (tx, rx) = mpsc::channel();
        let source = path.display().to_string();
        let spawned = std::thread::Builder::new()
            .name("cobuild-bim-import".into())
            .spawn(move || {
                let tx2 = tx.clone();
                let result = import::import_ifc_file(&path, &mut |p| {
                    let _ = tx2.send(WorkerMsg::Progress(p));
                });
                let _ = tx.send(WorkerMsg::Done(Box::new(result)));
            });
        if let Err(e) = spawned {
            let (tx, rx2) = mpsc::channel();
            let _ = tx.send(WorkerMsg::Done(Box::new(Err(ImportError::Crashed {
                path: source.clone(),
                message: format!("cannot start the import thread: {e}"),
            }))));
            return Self::working(source, rx2);
        }
        Self::working(source, rx)
    }

    /// Spawns an already imported model.
    pub fn from_model(model: BimModel) -> Self {
        BimLoading {
            source: model.source.clone(),
            progress: Progress {
                phase: Phase::Spawning,
                done: 0,
                total: model.elements.len(),
            },
            state: LoadState::Spawning(Box::new(SpawnJob::new(model))),
        }
    }

    fn working(source: String, rx: Receiver<WorkerMsg>) -> Self {
        BimLoading {
            source,
            progress: Progress {
                phase: Phase::Reading,
                done: 0,
                total: 1,
            },
            state: LoadState::Working(Mutex::new(rx)),
        }
    }
}

impl SpawnJob {
    fn new(model: BimModel) -> Self {
        SpawnJob {
            meshes: vec![None; model.geometries.len()],
            model,
            next: 0,
            spatial: HashMap::new(),
            materials: HashMap::new(),
            spawn_time: Duration::ZERO,
        }
    }
}

pub(crate) fn build(app: &mut App) {
    app.register_type::<BimSpatial>()
        .add_message::<LoadBim>()
        .add_message::<BimLoaded>()
        .add_message::<BimLoadFailed>()
        .add_systems(
            Update,
            (start_loads, poll_loads).chain().in_set(BimSystems::Load),
        );
}

/// The rotation from IFC's Z-up site frame to Bevy's Y-up.
pub fn z_up_to_y_up() -> Quat {
    Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)
}

fn start_loads(mut requests: MessageReader<LoadBim>, mut commands: Commands) {
    for LoadBim { path } in requests.read() {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        commands.spawn((
            Name::new(format!("BIM model {name}")),
            BimLoading::start(path.clone()),
            Transform::from_rotation(z_up_to_y_up()),
            Visibility::default(),
        ));
    }
}

fn poll_loads(
    mut commands: Commands,
    mut loads: Query<(Entity, &mut BimLoading)>,
    settings: Res<BimSettings>,
    mut meshes: Option<ResMut<Assets<Mesh>>>,
    mut materials: Option<ResMut<Assets<StandardMaterial>>>,
    mut loaded: MessageWriter<BimLoaded>,
    mut failed: MessageWriter<BimLoadFailed>,
) {
    for (root, mut load) in &mut loads {
        let load = &mut *load;
        if let LoadState::Working(rx) = &load.state {
            let rx = rx.lock().unwrap_or_else(|p| p.into_inner());
            let mut done = None;
            loop {
                match rx.try_recv() {
                    Ok(WorkerMsg::Progress(p)) => load.progress = p,
                    Ok(WorkerMsg::Done(r)) => {
                        done = Some(*r);
                        break;
                    }
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        done = Some(Err(ImportError::Crashed {
                            path: load.source.clone(),
                            message: "the import thread stopped without a result".into(),
                        }));
                        break;
                    }
                }
            }
            drop(rx);
            match done {
                None => continue,
                Some(Err(e)) => {
                    warn!("{e}");
                    failed.write(BimLoadFailed {
                        source: load.source.clone(),
                        error: e.to_string(),
                    });
                    commands.entity(root).despawn();
                    continue;
                }
                Some(Ok(model)) => {
                    for w in &model.warnings {
                        warn!("{}: {w}", model.source);
                    }
                    load.progress = Progress {
                        phase: Phase::Spawning,
                        done: 0,
                        total: model.elements.len(),
                    };
                    load.state = LoadState::Spawning(Box::new(SpawnJob::new(model)));
                }
            }
        }
        let LoadState::Spawning(job) = &mut load.state else {
            continue;
        };
        let t = Instant::now();
        if job.next == 0 && job.spatial.is_empty() {
            let (mut m, mut mt) = (meshes.as_deref_mut(), materials.as_deref_mut());
            spawn_spatial(&mut commands, root, job, &mut m, &mut mt);
        }
        let end = (job.next + settings.spawn_per_frame.max(1)).min(job.model.elements.len());
        for i in job.next..end {
            spawn_element(
                &mut commands,
                root,
                job,
                i,
                meshes.as_deref_mut(),
                materials.as_deref_mut(),
            );
        }
        job.next = end;
        job.spawn_time += t.elapsed();
        load.progress = Progress {
            phase: Phase::Spawning,
            done: end,
            total: job.model.elements.len(),
        };
        if end == job.model.elements.len() {
            let m = &job.model;
            let info = BimModelInfo {
                source: m.source.clone(),
                schema: m.schema.clone(),
                length_unit: m.length_unit,
                to_source: m.to_source,
                counts: m
                    .counts()
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), v))
                    .collect(),
                mesh_count: m.mesh_count(),
                skipped: m.skipped.clone(),
                warnings: m.warnings.clone(),
                timings: m.timings,
                spawn_time: job.spawn_time,
            };
            for s in &m.skipped {
                warn!(
                    "{}: skipped {} {} (#{}): {}",
                    m.source,
                    s.class,
                    s.global_id.as_deref().unwrap_or("without GlobalId"),
                    s.express_id,
                    s.reason
                );
            }
            info!(
                "{}: {} elements, {} meshes, {} skipped",
                m.source,
                m.elements.len(),
                info.mesh_count,
                m.skipped.len()
            );
            loaded.write(BimLoaded {
                root,
                source: m.source.clone(),
                elements: m.elements.len(),
                skipped: m.skipped.len(),
            });
            commands.entity(root).remove::<BimLoading>().insert(info);
        }
    }
}

fn spawn_spatial(
    commands: &mut Commands,
    root: Entity,
    job: &mut SpawnJob,
    meshes: &mut Option<&mut Assets<Mesh>>,
    materials: &mut Option<&mut Assets<StandardMaterial>>,
) {
    // Every node first, then its parent (the tree may list children first).
    for node in &job.model.spatial {
        let label = match &node.name {
            Some(n) => format!("{} {n}", node.class),
            None => node.class.clone(),
        };
        let e = commands
            .spawn((
                Name::new(label),
                BimSpatial {
                    class: node.class.clone(),
                    name: node.name.clone(),
                    global_id: node.global_id.clone(),
                    express_id: node.express_id,
                },
                Transform::default(),
                Visibility::default(),
            ))
            .id();
        job.spatial.insert(node.express_id, e);
    }
    for node in &job.model.spatial {
        let parent = node
            .parent
            .and_then(|p| job.spatial.get(&p).copied())
            .unwrap_or(root);
        commands.entity(job.spatial[&node.express_id]).insert(ChildOf(parent));
    }
    // A site's terrain, a space's volume: drawn as children of the node.
    let drawn: Vec<(u32, Vec<PartKey>)> = job
        .model
        .spatial
        .iter()
        .filter(|n| !n.parts.is_empty())
        .map(|n| (n.express_id, keys(&n.parts)))
        .collect();
    for (id, parts) in drawn {
        let node = job.spatial[&id];
        spawn_parts(commands, node, job, &parts, meshes, materials);
    }
}

fn material_for(
    job: &mut SpawnJob,
    colour: [f32; 4],
    materials: &mut Option<&mut Assets<StandardMaterial>>,
) -> Option<Handle<StandardMaterial>> {
    let materials = materials.as_mut()?;
    let key = colour.map(f32::to_bits);
    Some(
        job.materials
            .entry(key)
            .or_insert_with(|| {
                let [r, g, b, a] = colour;
                materials.add(StandardMaterial {
                    base_color: Color::srgba(r, g, b, a),
                    perceptual_roughness: 0.85,
                    alpha_mode: if a < 0.99 {
                        AlphaMode::Blend
                    } else {
                        AlphaMode::Opaque
                    },
                    // IFC meshes do not promise a winding: draw both sides.
                    cull_mode: None,
                    double_sided: true,
                    ..default()
                })
            })
            .clone(),
    )
}

fn mesh_for(
    job: &mut SpawnJob,
    geometry: usize,
    meshes: &mut Option<&mut Assets<Mesh>>,
) -> Option<Handle<Mesh>> {
    if let Some(h) = &job.meshes[geometry] {
        return Some(h.clone());
    }
    let meshes = meshes.as_mut()?;
    let g = &job.model.geometries[geometry];
    let mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, g.positions.clone())
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, g.normals.clone())
        .with_inserted_indices(Indices::U32(g.indices.clone()));
    let h = meshes.add(mesh);
    job.meshes[geometry] = Some(h.clone());
    Some(h)
}

fn transform_of(m: DMat4) -> Transform {
    Transform::from_matrix(m.as_mat4())
}

fn spawn_element(
    commands: &mut Commands,
    root: Entity,
    job: &mut SpawnJob,
    index: usize,
    mut meshes: Option<&mut Assets<Mesh>>,
    mut materials: Option<&mut Assets<StandardMaterial>>,
) {
    let element: &Element = &job.model.elements[index];
    let parent = element
        .container
        .and_then(|c| job.spatial.get(&c).copied())
        .unwrap_or(root);
    let label = match (&element.bim.tag, &element.bim.name) {
        (Some(t), Some(n)) if !n.contains(t.as_str()) => format!("{n} [{t}]"),
        (_, Some(n)) => n.clone(),
        (Some(t), None) => format!("{} {t}", element.bim.class),
        (None, None) => format!("{} {}", element.bim.class, element.bim.global_id),
    };
    let bim = element.bim.clone();
    let placement = element.placement;
    let parts = keys(&element.parts);
    let mut e = commands.spawn((Name::new(label), bim, Visibility::default(), ChildOf(parent)));
    if let Some(p) = placement {
        e.insert(BimPlacement(p));
    }
    let id = e.id();
    match parts.as_slice() {
        [] => {
            commands.entity(id).insert(Transform::default());
        }
        [part] => {
            let visual = visual(job, part, &mut meshes, &mut materials);
            let mut e = commands.entity(id);
            e.insert(transform_of(part.1));
            if let Some(v) = visual {
                e.insert(v);
            }
        }
        many => {
            commands.entity(id).insert(Transform::default());
            spawn_parts(commands, id, job, many, &mut meshes, &mut materials);
        }
    }
}

/// What a part needs to be drawn, copied out of the model so the job can lend
/// its mesh and material caches: geometry index, transform, colour.
type PartKey = (usize, DMat4, [f32; 4]);

fn keys(parts: &[crate::import::Part]) -> Vec<PartKey> {
    parts.iter().map(|p| (p.geometry, p.transform, p.colour)).collect()
}

/// A part's mesh and material (made once per geometry and per colour).
fn visual(
    job: &mut SpawnJob,
    &(geometry, _, colour): &PartKey,
    meshes: &mut Option<&mut Assets<Mesh>>,
    materials: &mut Option<&mut Assets<StandardMaterial>>,
) -> Option<(Mesh3d, MeshMaterial3d<StandardMaterial>)> {
    let mesh = mesh_for(job, geometry, meshes);
    let mat = material_for(job, colour, materials);
    Some((Mesh3d(mesh?), MeshMaterial3d(mat?)))
}

/// One child entity per drawn part.
fn spawn_parts(
    commands: &mut Commands,
    parent: Entity,
    job: &mut SpawnJob,
    parts: &[PartKey],
    meshes: &mut Option<&mut Assets<Mesh>>,
    materials: &mut Option<&mut Assets<StandardMaterial>>,
) {
    for part in parts {
        let visual = visual(job, part, meshes, materials);
        let mut child = commands.spawn((transform_of(part.1), Visibility::default(), ChildOf(parent)));
        if let Some(v) = visual {
            child.insert(v);
        }
    }
}
