//! # cobuild_pointer — pointing at building elements
//!
//! A ray — from the mouse through `bevy_picking`, or from an XR controller's aim
//! pose sent as a [`PointAt`] message — selects the nearest [`Pointable`]
//! element: it flashes red for a moment ([`PointerSettings::flash`]) and gets its
//! own material back exactly (shared materials stay untouched, the handle is
//! swapped on that one entity), and one [`Selected`] message goes out with its ID
//! and role. Selecting it again deselects it; Escape (or [`ClearSelection`],
//! from a controller button) clears the selection.
//!
//! - [`bvh`]: the ray-query structure, so a query costs O(log n) with many elements.
//! - A `bevy_picking` backend: the mouse's rays from `RayMap` are answered from the
//!   same index, so a plain Bevy app gets hover and click by adding the plugin.
//!   Each hand is a `bevy_picking` pointer too (`PointerId::Custom`, see
//!   [`PointerSource::pointer_id`]): while picking runs, its rays' hits and its
//!   trigger presses go through bevy_picking, so `Pointer<Over/Out/Click>` fire
//!   for the hands as for the mouse. Without bevy_picking (headless tools),
//!   [`PointAt`] selects directly.
//! - [`Hover`]: what each pointer is over; the hovered element gets a subtle
//!   tint ([`PointerSettings::hover_tint`], on a copy of its own material, put
//!   back exactly when the pointer leaves), and the chat panel shows a label.
//! - [`PointerRays`]: where each controller ray starts and ends (at the hit or
//!   at [`PointerSettings::ray_length`]); drawn as a line with a reticle at the
//!   hit when gizmos are on (VR).
//!
//! Elements give their pick shape with [`PickBox`] (an oriented box in the
//! entity's frame); without it the box comes from the entity's mesh.
//!

pub mod bvh;

use std::collections::HashMap;
use std::time::Duration;

use bevy::camera::primitives::MeshAabb;
use bevy::picking::PickingSystems;
use bevy::picking::backend::ray::RayMap;
use bevy::picking::backend::{HitData, PointerHits};
use bevy::picking::events::{Click, Out, Over, Pointer};
use bevy::camera::NormalizedRenderTarget;
use bevy::picking::pointer::{
    Location, PointerAction, PointerButton, PointerId, PointerInput, PointerLocation,
};
use bevy::prelude::*;
use bevy::transform::TransformSystems;
pub use cobuild_task::Role;

use crate::bvh::{Bvh, Obb};

/// Marks an entity that reacts to pointing: its ID (what people say, e.g.
/// "501") and the role it plays.
#[derive(Component, Clone, Debug, PartialEq, Eq, Reflect)]
#[reflect(Component)]
pub struct Pointable {
    pub id: String,
    pub role: Role,
}

/// The shape a ray hits: a box of these half extents centred on the entity, in
/// its own frame (scale applies).
#[derive(Component, Clone, Copy, Debug, PartialEq, Reflect)]
#[reflect(Component)]
pub struct PickBox {
    pub half_extents: Vec3,
}

/// Which pointer selected: the mouse, or an XR hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Reflect)]
pub enum PointerSource {
    Mouse,
    LeftHand,
    RightHand,
}

impl PointerSource {
    /// The hand as a `bevy_picking` pointer (`PointerId::Custom`), the mouse as
    /// the mouse.
    pub fn pointer_id(self) -> PointerId {
        use bevy::asset::uuid::Uuid;
        match self {
            PointerSource::Mouse => PointerId::Mouse,
            PointerSource::LeftHand => {
                PointerId::Custom(Uuid::from_u128(0xc0b1_1d00_0000_4000_8000_1ef7_0000_0001))
            }
            PointerSource::RightHand => {
                PointerId::Custom(Uuid::from_u128(0xc0b1_1d00_0000_4000_8000_0019_0000_0002))
            }
        }
    }

    /// The source a `bevy_picking` pointer stands for, where it is one of ours.
    pub fn of(id: PointerId) -> Option<PointerSource> {
        [
            PointerSource::Mouse,
            PointerSource::LeftHand,
            PointerSource::RightHand,
        ]
        .into_iter()
        .find(|s| s.pointer_id() == id)
    }
}

/// Sent once when an element is selected (or deselected, `selected: false`).
#[derive(Message, Clone, Debug, PartialEq)]
pub struct Selected {
    pub entity: Entity,
    pub element_id: String,
    pub role: Role,
    pub pointer: PointerSource,
    pub selected: bool,
}

/// A ray from a pointer that is not the mouse (an XR controller's aim pose, a
/// test): hover along it, and select what it hits if `press`.
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct PointAt {
    pub pointer: PointerSource,
    pub ray: Ray3d,
    pub press: bool,
}

/// Select (or deselect) an element by its ID, as if it were clicked: for
/// scripts, demos and other input paths (chips, voice).
#[derive(Message, Clone, Debug, PartialEq)]
pub struct SelectById {
    pub id: String,
    pub pointer: PointerSource,
}

/// Drop the whole selection (Escape does it on the desktop; a controller button
/// sends this in VR).
#[derive(Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClearSelection {
    pub pointer: PointerSource,
}

/// What each pointer is over now.
#[derive(Resource, Default, Debug, Clone)]
pub struct Hover(pub HashMap<PointerSource, (Entity, Pointable)>);

/// The selected elements, in the order they were selected.
#[derive(Resource, Default, Debug, Clone)]
pub struct Selection(pub Vec<Entity>);

/// The ray-query index over every pointable element: a BVH over the elements
/// that stand still, and a short list of those that moved lately (a panel on
/// the gripper), so a moving element costs a list update per frame instead of
/// a rebuild of the tree; once nothing has moved for [`SETTLE_FRAMES`] frames
/// the tree takes them back.
#[derive(Resource, Default)]
pub struct PickIndex {
    bvh: Bvh<Entity>,
    /// Elements that moved since the tree was built, where they are now.
    moving: Vec<(bvh::Obb, Entity)>,
    /// Frames since anything moved.
    quiet: u32,
    /// Full rebuilds so far (for tests and figures).
    pub rebuilds: u64,
}

/// More moving elements than this and the tree is rebuilt instead.
pub const MAX_MOVING: usize = 64;
/// Quiet frames before the moving elements go back into the tree.
pub const SETTLE_FRAMES: u32 = 30;

impl PickIndex {
    /// The nearest pointable element along a ray, with its distance.
    pub fn cast(&self, ray: Ray3d, max_distance: f32) -> Option<(Entity, f32)> {
        let moved = |e: &Entity| self.moving.iter().any(|(_, m)| m == e);
        let tree = self.bvh.nearest(ray.origin, *ray.direction, max_distance, |e| !moved(e));
        let list = self
            .moving
            .iter()
            .filter_map(|(obb, e)| obb.ray_hit(ray.origin, *ray.direction).map(|d| (*e, d)))
            .filter(|(_, d)| *d <= max_distance)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match (tree, list) {
            (Some(a), Some(b)) => Some(if b.1 < a.1 { b } else { a }),
            (a, b) => a.or(b),
        }
    }

    /// Elements indexed (the tree's; moved ones are in it too, stale).
    pub fn len(&self) -> usize {
        self.bvh.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bvh.is_empty()
    }

    /// How many elements are in the moving list now.
    pub fn moving(&self) -> usize {
        self.moving.len()
    }
}

/// A hovered element wearing the tint: its own material, to put back.
#[derive(Component)]
pub struct Tint {
    pub original: Handle<StandardMaterial>,
}

/// One controller ray as drawn: from its origin to the hit (or its length).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RaySegment {
    pub start: Vec3,
    pub end: Vec3,
    /// The hit point and distance, where it hit an element.
    pub hit: Option<f32>,
}

/// How far each pointer's ray reaches this frame before something that is not
/// an element stops it (a world-space UI panel): hits beyond are ignored.
#[derive(Resource, Default, Debug, Clone)]
pub struct RayBlockers(pub HashMap<PointerSource, f32>);

/// The last ray of each pointer that is not the mouse.
#[derive(Resource, Default, Debug, Clone)]
pub struct PointerRays(pub HashMap<PointerSource, RaySegment>);

/// A flashing element: its own material, to put back.
#[derive(Component)]
pub struct Flash {
    pub original: Handle<StandardMaterial>,
    pub timer: Timer,
}

/// Settings of the pointer plugin.
#[derive(Clone, Debug, Resource)]
pub struct PointerSettings {
    /// How long a selected element flashes.
    pub flash: Duration,
    /// The flash colour (red, as in the paper).
    pub flash_color: Color,
    /// Rays longer than this hit nothing, metres.
    pub max_distance: f32,
    /// Mixed into a hovered element's colour (`None`: no tint).
    pub hover_tint: Option<Color>,
    /// How far a controller ray is drawn when it hits nothing, metres.
    pub ray_length: f32,
}

impl Default for PointerSettings {
    fn default() -> Self {
        PointerSettings {
            flash: Duration::from_millis(500),
            flash_color: Color::srgb(1.0, 0.0, 0.0),
            max_distance: 200.0,
            hover_tint: Some(Color::srgb(1.0, 0.85, 0.35)),
            ray_length: 5.0,
        }
    }
}

/// Ordering points other plugins can use.
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum PointerSystems {
    /// Where selections are turned into [`Selected`] messages (Update).
    Select,
    /// Where the index of pointable elements is rebuilt (PostUpdate).
    Index,
}

#[derive(Default)]
pub struct PointerPlugin {
    pub settings: PointerSettings,
}

impl Plugin for PointerPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<Pointable>()
            .register_type::<PickBox>()
            .insert_resource(self.settings.clone())
            .init_resource::<PickIndex>()
            .init_resource::<Hover>()
            .init_resource::<Selection>()
            .init_resource::<PointerRays>()
            .init_resource::<RayBlockers>()
            .add_message::<Selected>()
            .add_message::<PointAt>()
            .add_message::<SelectById>()
            .add_message::<ClearSelection>()
            // Written for bevy_picking when it runs; harmless when it does not.
            .add_message::<PointerHits>()
            .add_message::<PointerInput>()
            .add_systems(
                PostUpdate,
                rebuild_index
                    .in_set(PointerSystems::Index)
                    .after(TransformSystems::Propagate),
            )
            .add_systems(
                Update,
                (
                    point_at,
                    select_by_id,
                    mouse_clicks,
                    mouse_hover,
                    clear_on_escape,
                    end_flashes,
                    hover_tint,
                )
                    .chain()
                    .in_set(PointerSystems::Select),
            );
        app.add_systems(
            PostUpdate,
            draw_rays.run_if(resource_exists::<GizmoConfigStore>),
        );
        // With bevy_picking running, the mouse's rays are answered from our index,
        // and the hands are pointers of its own (PointerId::Custom) whose rays
        // come in as PointAt: their hits and trigger presses go through it, so
        // Pointer<Over/Out/Click> fire for them as for the mouse.
        app.init_resource::<HandPicks>().add_systems(
            PreUpdate,
            (picking_backend, hand_backend)
                .in_set(PickingSystems::Backend)
                .run_if(resource_exists::<RayMap>),
        )
        .add_systems(Startup, spawn_hand_pointers.run_if(resource_exists::<RayMap>));
    }
}

fn obb_of(t: &GlobalTransform, half: Vec3, center: Vec3) -> Obb {
    let (scale, rot, trans) = t.to_scale_rotation_translation();
    Obb {
        center: trans + rot * (center * scale),
        axes: Mat3::from_quat(rot),
        half: (half * scale).abs(),
    }
}

fn rebuild_index(
    mut index: ResMut<PickIndex>,
    changed: Query<
        Entity,
        (
            With<Pointable>,
            Or<(
                Changed<GlobalTransform>,
                Changed<Pointable>,
                Changed<PickBox>,
            )>,
        ),
    >,
    mut removed: RemovedComponents<Pointable>,
    all: Query<(Entity, &GlobalTransform, Option<&PickBox>, Option<&Mesh3d>), With<Pointable>>,
    meshes: Option<Res<Assets<Mesh>>>,
) {
    let removed_any = removed.read().count() > 0;
    let obb = |t: &GlobalTransform, pick: Option<&PickBox>, mesh: Option<&Mesh3d>| {
        let (half, center) = match (pick, mesh) {
            (Some(p), _) => (p.half_extents, Vec3::ZERO),
            (None, Some(m)) => {
                let aabb = meshes.as_ref().and_then(|a| a.get(&m.0)).and_then(|m| m.compute_aabb())?;
                (Vec3::from(aabb.half_extents), Vec3::from(aabb.center))
            }
            (None, None) => return None,
        };
        Some(obb_of(t, half, center))
    };
    let moved: Vec<Entity> = changed.iter().collect();
    let settle = moved.is_empty() && !index.moving.is_empty() && index.quiet >= SETTLE_FRAMES;
    if moved.is_empty() && !removed_any && !settle {
        index.quiet = index.quiet.saturating_add(1);
        return;
    }
    index.quiet = 0;
    // A few elements moved in a built tree: they go to the moving list.
    let few = !removed_any
        && !settle
        && !index.bvh.is_empty()
        && index.moving.len() + moved.len() <= MAX_MOVING
        && moved.len() * 8 < index.bvh.len();
    if few {
        for e in moved {
            let Ok((_, t, pick, mesh)) = all.get(e) else { continue };
            index.moving.retain(|(_, m)| *m != e);
            if let Some(o) = obb(t, pick, mesh) {
                index.moving.push((o, e));
            }
        }
        return;
    }
    let items: Vec<(bvh::Obb, Entity)> = all
        .iter()
        .filter_map(|(e, t, pick, mesh)| obb(t, pick, mesh).map(|o| (o, e)))
        .collect();
    index.bvh = Bvh::build(items);
    index.moving.clear();
    index.rebuilds += 1;
}

fn picking_backend(
    rays: Res<RayMap>,
    index: Res<PickIndex>,
    settings: Res<PointerSettings>,
    cameras: Query<&Camera>,
    mut hits: MessageWriter<PointerHits>,
) {
    for (&ray_id, &ray) in rays.iter() {
        let Ok(camera) = cameras.get(ray_id.camera) else {
            continue;
        };
        if let Some((entity, depth)) = index.cast(ray, settings.max_distance) {
            let point = ray.origin + *ray.direction * depth;
            let data = HitData::new(ray_id.camera, depth, Some(point), None);
            hits.write(PointerHits::new(
                ray_id.pointer,
                vec![(entity, data)],
                camera.order as f32,
            ));
        }
    }
}

/// What selecting needs: the elements, the selection, the flash material and the
/// messages out. One place toggles, whichever pointer asked.
#[derive(bevy::ecs::system::SystemParam)]
struct Selector<'w, 's> {
    pointables: Query<
        'w,
        's,
        (
            &'static Pointable,
            Option<&'static MeshMaterial3d<StandardMaterial>>,
            Option<&'static Flash>,
            Option<&'static Tint>,
        ),
    >,
    selection: ResMut<'w, Selection>,
    out: MessageWriter<'w, Selected>,
    commands: Commands<'w, 's>,
    settings: Res<'w, PointerSettings>,
    materials: Option<ResMut<'w, Assets<StandardMaterial>>>,
    red: Local<'s, Option<Handle<StandardMaterial>>>,
}

impl Selector<'_, '_> {
    /// The flash material, made once.
    fn red(&mut self) -> Handle<StandardMaterial> {
        if let Some(h) = self.red.as_ref() {
            return h.clone();
        }
        let colour = self.settings.flash_color;
        let h = match self.materials.as_mut() {
            Some(m) => m.add(StandardMaterial {
                base_color: colour,
                unlit: true,
                ..default()
            }),
            None => Handle::default(),
        };
        *self.red = Some(h.clone());
        h
    }

    /// Selects or deselects one element, with the flash.
    fn toggle(&mut self, entity: Entity, pointer: PointerSource) {
        let Ok((p, material, flashing, tint)) = self.pointables.get(entity) else {
            return;
        };
        // A tinted element's own material is the one under the tint.
        let (p, material, flashing) = (
            p.clone(),
            tint.map(|t| t.original.clone())
                .or_else(|| material.map(|m| m.0.clone())),
            flashing.map(|f| f.original.clone()),
        );
        let was = self.selection.0.contains(&entity);
        if was {
            self.selection.0.retain(|e| *e != entity);
        } else {
            self.selection.0.push(entity);
            let timer = Timer::new(self.settings.flash, TimerMode::Once);
            match (material, flashing) {
                // Already flashing: its own material is kept in the Flash; start over.
                (_, Some(original)) => {
                    self.commands
                        .entity(entity)
                        .insert(Flash { original, timer });
                }
                (Some(original), None) => {
                    let red = self.red();
                    self.commands
                        .entity(entity)
                        .insert((Flash { original, timer }, MeshMaterial3d(red)));
                }
                (None, None) => {}
            }
        }
        self.out.write(Selected {
            entity,
            element_id: p.id,
            role: p.role,
            pointer,
            selected: !was,
        });
    }
}

fn point_at(
    mut rays: MessageReader<PointAt>,
    index: Res<PickIndex>,
    mut hover: ResMut<Hover>,
    mut drawn: ResMut<PointerRays>,
    blockers: Res<RayBlockers>,
    picking: Option<Res<RayMap>>,
    mut picks: ResMut<HandPicks>,
    mut inputs: MessageWriter<PointerInput>,
    mut sel: Selector,
) {
    for hand in std::mem::take(&mut picks.release) {
        let release = PointerAction::Release(PointerButton::Primary);
        inputs.write(PointerInput::new(hand.pointer_id(), hand_location(), release));
    }
    for at in rays.read() {
        let blocked = blockers.0.get(&at.pointer).copied();
        let reach = blocked.map_or(sel.settings.max_distance, |b| b.min(sel.settings.max_distance));
        let cast = index.cast(at.ray, reach);
        let length = cast.map_or(blocked.unwrap_or(sel.settings.ray_length), |(_, d)| d);
        drawn.0.insert(
            at.pointer,
            RaySegment {
                start: at.ray.origin,
                end: at.ray.get_point(length),
                hit: cast.map(|(_, d)| d),
            },
        );
        let hit = cast.map(|(e, _)| e);
        match hit.and_then(|e| sel.pointables.get(e).ok().map(|(p, ..)| (e, p.clone()))) {
            Some((e, p)) => {
                hover.0.insert(at.pointer, (e, p));
            }
            None => {
                hover.0.remove(&at.pointer);
            }
        }
        if picking.is_some() && at.pointer != PointerSource::Mouse {
            // Through bevy_picking: the hit for its hover map, the press as input
            // (released the next frame).
            match cast {
                Some((e, d)) => {
                    picks.hits.insert(at.pointer, (e, d, at.ray.get_point(d)));
                }
                None => {
                    picks.hits.remove(&at.pointer);
                }
            }
            if at.press {
                let press = PointerAction::Press(PointerButton::Primary);
                inputs.write(PointerInput::new(at.pointer.pointer_id(), hand_location(), press));
                picks.release.push(at.pointer);
            }
        } else if at.press
            && let Some(e) = hit
        {
            sel.toggle(e, at.pointer);
        }
    }
}

fn select_by_id(mut requests: MessageReader<SelectById>, ids: Query<(Entity, &Pointable)>, mut sel: Selector) {
    for r in requests.read() {
        if let Some((e, _)) = ids.iter().find(|(_, p)| p.id == r.id) {
            sel.toggle(e, r.pointer);
        } else {
            warn!("select {}: no pointable element has that ID", r.id);
        }
    }
}

/// What each hand's last ray hit, re-sent to bevy_picking every frame (a hand
/// is where its last ray was), and the trigger presses to release next frame
/// (bevy_picking clicks on a release over what was hovered the frame before).
#[derive(Resource, Default, Debug)]
struct HandPicks {
    hits: HashMap<PointerSource, (Entity, f32, Vec3)>,
    release: Vec<PointerSource>,
}

fn hand_backend(picks: Res<HandPicks>, mut hits: MessageWriter<PointerHits>) {
    for (hand, (e, d, p)) in &picks.hits {
        let data = HitData::new(*e, *d, Some(*p), None);
        hits.write(PointerHits::new(hand.pointer_id(), vec![(*e, data)], 0.0));
    }
}

/// Where a hand pointer "is" for bevy_picking: it has no screen, only a ray.
fn hand_location() -> Location {
    Location {
        target: NormalizedRenderTarget::None {
            width: 1,
            height: 1,
        },
        position: Vec2::ZERO,
    }
}

fn spawn_hand_pointers(mut commands: Commands) {
    for (hand, name) in [
        (PointerSource::LeftHand, "Left hand pointer"),
        (PointerSource::RightHand, "Right hand pointer"),
    ] {
        commands.spawn((
            Name::new(name),
            hand.pointer_id(),
            PointerLocation::new(hand_location()),
        ));
    }
}

/// Clicks from bevy_picking: the mouse's, and the hands' (their presses come from
/// PointAt while picking runs).
fn mouse_clicks(clicks: Option<MessageReader<Pointer<Click>>>, mut sel: Selector) {
    let Some(mut clicks) = clicks else { return };
    for c in clicks.read() {
        if c.event.button == PointerButton::Primary
            && sel.pointables.contains(c.entity)
            && let Some(source) = PointerSource::of(c.pointer_id)
        {
            sel.toggle(c.entity, source);
        }
    }
}

fn mouse_hover(
    over: Option<MessageReader<Pointer<Over>>>,
    out: Option<MessageReader<Pointer<Out>>>,
    pointables: Query<&Pointable>,
    mut hover: ResMut<Hover>,
) {
    if let Some(mut out) = out {
        for o in out.read().filter(|o| o.pointer_id == PointerId::Mouse) {
            if hover
                .0
                .get(&PointerSource::Mouse)
                .is_some_and(|(e, _)| *e == o.entity)
            {
                hover.0.remove(&PointerSource::Mouse);
            }
        }
    }
    if let Some(mut over) = over {
        for o in over.read().filter(|o| o.pointer_id == PointerId::Mouse) {
            if let Ok(p) = pointables.get(o.entity) {
                hover.0.insert(PointerSource::Mouse, (o.entity, p.clone()));
            }
        }
    }
}

fn clear_on_escape(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    mut requests: MessageReader<ClearSelection>,
    pointables: Query<&Pointable>,
    mut selection: ResMut<Selection>,
    mut out: MessageWriter<Selected>,
) {
    let by = requests.read().last().map(|r| r.pointer).or_else(|| {
        keys.is_some_and(|k| k.just_pressed(KeyCode::Escape))
            .then_some(PointerSource::Mouse)
    });
    let Some(pointer) = by else { return };
    for e in selection.0.drain(..) {
        if let Ok(p) = pointables.get(e) {
            out.write(Selected {
                entity: e,
                element_id: p.id.clone(),
                role: p.role,
                pointer,
                selected: false,
            });
        }
    }
}

fn end_flashes(time: Res<Time>, mut flashing: Query<(Entity, &mut Flash)>, mut commands: Commands) {
    for (e, mut f) in &mut flashing {
        if f.timer.tick(time.delta()).is_finished() {
            commands
                .entity(e)
                .insert(MeshMaterial3d(f.original.clone()))
                .remove::<Flash>();
        }
    }
}

/// Tints what a pointer is over, on a copy of its own material (one copy per
/// material, so shared materials stay shared), and puts the material back when
/// the pointer leaves. A flash takes precedence and ends on the element's own.
fn hover_tint(
    hover: Res<Hover>,
    settings: Res<PointerSettings>,
    mut materials: Option<ResMut<Assets<StandardMaterial>>>,
    mut tinted: Query<(Entity, &Tint, Option<&mut Flash>)>,
    candidates: Query<(&MeshMaterial3d<StandardMaterial>, Has<Flash>), (With<Pointable>, Without<Tint>)>,
    mut copies: Local<HashMap<AssetId<StandardMaterial>, Handle<StandardMaterial>>>,
    mut commands: Commands,
) {
    let hovered: Vec<Entity> = hover.0.values().map(|(e, _)| *e).collect();
    for (e, tint, flash) in &mut tinted {
        if hovered.contains(&e) && flash.is_none() {
            continue;
        }
        match flash {
            // Flashing: the flash puts the element's own material back.
            Some(mut f) => f.original = tint.original.clone(),
            None => {
                commands.entity(e).insert(MeshMaterial3d(tint.original.clone()));
            }
        }
        commands.entity(e).remove::<Tint>();
    }
    let (Some(colour), Some(materials)) = (settings.hover_tint, materials.as_mut()) else {
        return;
    };
    for e in hovered {
        let Ok((material, flashing)) = candidates.get(e) else {
            continue;
        };
        if flashing {
            continue;
        }
        let original = material.0.clone();
        let copy = match copies.get(&original.id()) {
            Some(h) => h.clone(),
            None => {
                let Some(mut m) = materials.get(&original).cloned() else {
                    continue;
                };
                m.base_color = m.base_color.mix(&colour, 0.35);
                m.emissive = (LinearRgba::from(colour) * 0.15).with_alpha(1.0);
                let h = materials.add(m);
                copies.insert(original.id(), h.clone());
                h
            }
        };
        commands
            .entity(e)
            .insert((Tint { original }, MeshMaterial3d(copy)));
    }
}

/// The controller rays: a line to the hit (or its length) and a reticle there.
fn draw_rays(rays: Res<PointerRays>, mut gizmos: Gizmos) {
    for seg in rays.0.values() {
        let colour = if seg.hit.is_some() {
            Color::srgb(1.0, 0.85, 0.35)
        } else {
            Color::srgba(1.0, 1.0, 1.0, 0.5)
        };
        gizmos.line(seg.start, seg.end, colour);
        if seg.hit.is_some()
            && let Ok(dir) = Dir3::new(seg.start - seg.end)
        {
            let iso = Isometry3d::new(seg.end + *dir * 0.002, Quat::from_rotation_arc(Vec3::Z, *dir));
            gizmos.circle(iso, 0.02, colour);
            gizmos.circle(iso, 0.006, colour);
        }
    }
}

pub mod prelude {
    pub use crate::{
        ClearSelection, Flash, Hover, PickBox, PickIndex, PointAt, Pointable, PointerPlugin,
        PointerRays, RayBlockers, SelectById,
        PointerSystems, PointerSettings, PointerSource, RaySegment, Selected, Selection,
        Role, Tint,
    };
}
