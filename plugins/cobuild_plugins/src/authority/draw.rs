//! The space the other workers' robots reserve and where they stand, drawn
//! as boxes (where the app draws gizmos).

use super::*;

/// The space the other workers' robots have reserved for their motions,
/// drawn as orange boxes in the scene (where the app draws gizmos).
pub(super) fn draw_reserved_space(authority: Res<SiteAuthority>, mut gizmos: Gizmos) {
    for h in authority.held.iter().filter(|h| h.worker != authority.worker) {
        let colour = if h.started { Color::srgb(1.0, 0.45, 0.0) } else { Color::srgb(1.0, 0.8, 0.3) };
        draw_boxes(&mut gizmos, &h.swept, colour);
    }
}

/// The other workers' robots where they stand, drawn as blue-grey boxes (one
/// per part) in the scene: this app does not have their descriptions.
pub(super) fn draw_others_standing(authority: Res<SiteAuthority>, mut gizmos: Gizmos) {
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
