//! The controller rays drawn as lines with a reticle at the hit (gizmos).

use super::*;

/// The controller rays: a line to the hit (or its length) and a reticle there.
pub(crate) fn draw_rays(rays: Res<PointerRays>, mut gizmos: Gizmos) {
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
