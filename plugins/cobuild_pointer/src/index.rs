//! The ray-query index over every pointable element ([`PickIndex`]): a BVH
//! over the elements that stand still and a short list of those moving,
//! rebuilt in `PostUpdate` after transforms propagate.

use super::*;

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

pub(crate) fn obb_of(t: &GlobalTransform, half: Vec3, center: Vec3) -> Obb {
    let (scale, rot, trans) = t.to_scale_rotation_translation();
    Obb {
        center: trans + rot * (center * scale),
        axes: Mat3::from_quat(rot),
        half: (half * scale).abs(),
    }
}

pub(crate) fn rebuild_index(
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
