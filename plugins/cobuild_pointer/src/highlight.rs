//! What pointing looks like on the element: the red flash of a selection,
//! ended on time, and the hover tint, each on the element's own material
//! and put back exactly.

use super::*;


/// A hovered element wearing the tint: its own material, to put back.
#[derive(Component)]
pub struct Tint {
    pub original: Handle<StandardMaterial>,
}

pub(crate) fn end_flashes(time: Res<Time>, mut flashing: Query<(Entity, &mut Flash)>, mut commands: Commands) {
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
pub(crate) fn hover_tint(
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
