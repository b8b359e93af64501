//! The `bevy_picking` backend: the mouse's rays from `RayMap` answered from
//! the index, and each hand as a picking pointer of its own.

use super::*;

pub(crate) fn picking_backend(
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

/// What each hand's last ray hit, re-sent to bevy_picking every frame (a hand
/// is where its last ray was), and the trigger presses to release next frame
/// (bevy_picking clicks on a release over what was hovered the frame before).
#[derive(Resource, Default, Debug)]
pub(crate) struct HandPicks {
    pub(crate) hits: HashMap<PointerSource, (Entity, f32, Vec3)>,
    pub(crate) release: Vec<PointerSource>,
}

pub(crate) fn hand_backend(picks: Res<HandPicks>, mut hits: MessageWriter<PointerHits>) {
    for (hand, (e, d, p)) in &picks.hits {
        let data = HitData::new(*e, *d, Some(*p), None);
        hits.write(PointerHits::new(hand.pointer_id(), vec![(*e, data)], 0.0));
    }
}

/// Where a hand pointer "is" for bevy_picking: it has no screen, only a ray.
pub(crate) fn hand_location() -> Location {
    Location {
        target: NormalizedRenderTarget::None {
            width: 1,
            height: 1,
        },
        position: Vec2::ZERO,
    }
}

pub(crate) fn spawn_hand_pointers(mut commands: Commands) {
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
