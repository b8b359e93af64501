//! The controllers' glue, independent of where their state comes from (the
//! OpenXR action sync, or a test): [`XrInput`] is written each frame, and the
//! systems here turn it into what the other plugins take — the right aim pose
//! into a `cobuild_pointer` ray ([`PointAt`], trigger = select), the left grip
//! into grabbing the chat panel, the thumbstick into snap turns and a
//! teleport arc, and hover or select into a haptic pulse. The talk and
//! approve buttons, and both grips squeezed together, become [`XrCommand`]s,
//! for the app to act on (in a Cobuild session, `cobuild_plugins::headset`:
//! push-to-talk, approve only when the dialogue allows it, else
//! [`ApproveRefused`], and stop).

use bevy::prelude::*;
use cobuild_chat::world::{PlacePanel, WorldChatPanel};
use cobuild_pointer::{Hover, PointAt, PointerSource};

use crate::XrSettings;

/// One hand's controller this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HandInput {
    /// The aim pose in the scene (−Z forward), when tracked.
    pub aim: Option<Transform>,
    pub select: bool,
    /// The grip (squeeze, or a hand's grasp): the left takes the chat panel;
    /// both together stop the robots.
    pub grip: bool,
}

/// The controllers this frame.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct XrInput {
    pub left: HandInput,
    pub right: HandInput,
    pub talk: bool,
    pub approve: bool,
    /// Right thumbstick (or trackpad), x right, y forward, −1 … 1.
    pub stick: Vec2,
    /// The headset's pose in the scene, when tracked.
    pub head: Option<Transform>,
}

/// A haptic pulse for the OpenXR layer to play.
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct HapticPulse {
    pub hand: PointerSource,
    /// Seconds.
    pub duration: f32,
    /// 0 … 1.
    pub amplitude: f32,
}

/// The tracking space's root: turning and teleporting move it.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct XrOrigin;

/// The teleport target under the arc while the stick is pushed forward.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct TeleportAim(pub Option<Vec3>);

/// An approve press the dialogue didn't allow (for the UI to say why);
/// written by whoever acts on [`XrCommand::Approve`].
#[derive(Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ApproveRefused;

/// What the worker asked for with a button.
#[derive(Message, Clone, Copy, Debug, PartialEq, Eq)]
pub enum XrCommand {
    /// The talk button went down (`true`) or up.
    Talk { pressed: bool },
    /// The approve button was pressed.
    Approve,
    /// Both grips squeezed together: stop the robots (the same as the chat's
    /// Stop). Once per squeeze, as the second grip closes.
    Stop,
}

impl XrInput {
    /// Both grips held: the stop gesture.
    pub fn both_grips(&self) -> bool {
        self.left.grip && self.right.grip
    }
}

/// Last frame's buttons, for edges.
#[derive(Default)]
pub(crate) struct Previous {
    input: XrInput,
    turned: bool,
}

/// A pose's ray: from its position along its −Z.
pub fn aim_ray(pose: &Transform) -> Ray3d {
    Ray3d::new(pose.translation, pose.rotation * Dir3::NEG_Z)
}

/// Rays for both hands every frame; select on the trigger's press edge.
pub(crate) fn aim_to_pointer(
    input: Res<XrInput>,
    mut prev: Local<Previous>,
    mut out: MessageWriter<PointAt>,
) {
    for (hand, now, before) in [
        (PointerSource::RightHand, input.right, prev.input.right),
        (PointerSource::LeftHand, input.left, prev.input.left),
    ] {
        if let Some(pose) = now.aim {
            out.write(PointAt {
                pointer: hand,
                ray: aim_ray(&pose),
                press: now.select && !before.select,
            });
        }
    }
    prev.input = *input;
}

/// Talk: its press and its release; approve: its press edge; stop: both
/// grips, as the second closes.
pub(crate) fn buttons(input: Res<XrInput>, mut prev: Local<Previous>, mut commands: MessageWriter<XrCommand>) {
    if input.both_grips() && !prev.input.both_grips() {
        info!("VR: both grips squeezed: stop");
        commands.write(XrCommand::Stop);
    }
    if input.talk != prev.input.talk {
        commands.write(XrCommand::Talk { pressed: input.talk });
    }
    if input.approve && !prev.input.approve {
        debug!("VR: approve pressed");
        commands.write(XrCommand::Approve);
    }
    prev.input = *input;
}

/// A pulse when a hand's ray enters an element, and when it selects.
pub(crate) fn haptics(
    input: Res<XrInput>,
    hover: Option<Res<Hover>>,
    mut last: Local<[Option<Entity>; 2]>,
    mut prev: Local<Previous>,
    mut out: MessageWriter<HapticPulse>,
) {
    for (i, hand, now, before) in [
        (0, PointerSource::RightHand, input.right, prev.input.right),
        (1, PointerSource::LeftHand, input.left, prev.input.left),
    ] {
        let over = hover.as_ref().and_then(|h| h.0.get(&hand)).map(|(e, _)| *e);
        if over.is_some() && over != last[i] {
            out.write(HapticPulse {
                hand,
                duration: 0.02,
                amplitude: 0.3,
            });
        }
        if now.select && !before.select && over.is_some() {
            out.write(HapticPulse {
                hand,
                duration: 0.06,
                amplitude: 0.8,
            });
        }
        last[i] = over;
    }
    prev.input = *input;
}

/// Snap turns on the stick's sideways flick (once per flick), about the head.
pub(crate) fn snap_turn(
    input: Res<XrInput>,
    settings: Res<XrSettings>,
    mut prev: Local<Previous>,
    mut origins: Query<&mut Transform, With<XrOrigin>>,
) {
    let pushed = input.stick.x.abs() > 0.7;
    if pushed && !prev.turned {
        let angle = -input.stick.x.signum() * settings.controls.snap_turn().to_radians();
        let pivot = input.head.map_or(Vec3::ZERO, |h| h.translation);
        for mut t in &mut origins {
            let y = t.translation.y;
            t.rotate_around(Vec3::new(pivot.x, y, pivot.z), Quat::from_rotation_y(angle));
        }
        debug!("VR: snap turn by {:.0}°", angle.to_degrees());
    }
    if input.stick.x.abs() < 0.3 {
        prev.turned = false;
    } else if pushed {
        prev.turned = true;
    }
}

/// Where a throw from `pose` along its aim lands on the floor at height
/// `floor` (a parabola: 6 m/s out, 9.81 m/s² down), if within `max` metres.
pub fn teleport_target(pose: &Transform, floor: f32, max: f32) -> Option<Vec3> {
    let dir = pose.rotation * Vec3::NEG_Z;
    let v = dir * 6.0;
    let p0 = pose.translation;
    // p0.y + v.y t − g/2 t² = floor
    let (a, b, c) = (-4.905, v.y, p0.y - floor);
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / (2.0 * a);
    if t <= 0.0 {
        return None;
    }
    let hit = Vec3::new(p0.x + v.x * t, floor, p0.z + v.z * t);
    (Vec2::new(hit.x - p0.x, hit.z - p0.z).length() <= max).then_some(hit)
}

/// The arc while the stick is held forward; on release, the head lands on its target.
pub(crate) fn teleport(
    input: Res<XrInput>,
    mut aim: ResMut<TeleportAim>,
    mut origins: Query<&mut Transform, With<XrOrigin>>,
) {
    let forward = input.stick.y > 0.7 && input.stick.x.abs() < 0.5;
    if forward {
        aim.0 = input.right.aim.and_then(|p| teleport_target(&p, 0.0, 12.0));
    } else if input.stick.y.abs() < 0.3 {
        if let Some(target) = aim.0.take() {
            let head = input.head.map_or(Vec3::ZERO, |h| h.translation);
            let shift = Vec3::new(target.x - head.x, 0.0, target.z - head.z);
            for mut t in &mut origins {
                t.translation += shift;
            }
            debug!("VR: teleported by {:.2} m", shift.length());
        }
    }
}

/// Where the chat panel goes for a worker whose head is at `head`: 0.6 m out,
/// 35° to the left of where they look (so it doesn't stand between them and
/// the work they point at), 0.3 m below the eyes, turned to face them.
pub fn panel_within_reach(head: &Transform) -> Transform {
    let fwd = head.rotation * Vec3::NEG_Z;
    let ahead = Vec3::new(fwd.x, 0.0, fwd.z).normalize_or(Vec3::NEG_Z);
    let flat = Quat::from_rotation_y(35f32.to_radians()) * ahead;
    let at = head.translation + flat * 0.6 - Vec3::Y * 0.3;
    // The quad faces +Z: its −Z looks away from the head, so +Z looks at it.
    Transform::from_translation(at).looking_to(flat, Vec3::Y)
}

/// Left grip held: the panel follows the left hand; released: it stays there.
/// (Both grips are the stop, not a grab: the panel stays.)
pub(crate) fn grab_panel(
    input: Res<XrInput>,
    mut prev: Local<Previous>,
    panels: Query<&Transform, With<WorldChatPanel>>,
    mut grabbed: Local<Option<Transform>>,
    mut place: MessageWriter<PlacePanel>,
) {
    let Some(hand) = input.left.aim else {
        prev.input = *input;
        return;
    };
    let hand_m = hand.to_matrix();
    let grabbing = |i: &XrInput| i.left.grip && !i.right.grip;
    if let Some(t) = panels.iter().next() {
        if grabbing(&input) && !grabbing(&prev.input) {
            // Keep the panel where it is relative to the hand while held.
            *grabbed = Some(Transform::from_matrix(hand_m.inverse() * t.to_matrix()));
        }
        if grabbing(&input)
            && let Some(rel) = *grabbed
        {
            place.write(PlacePanel { at: Transform::from_matrix(hand_m * rel.to_matrix()) });
        }
    }
    if !grabbing(&input) {
        *grabbed = None;
    }
    prev.input = *input;
}

/// The teleport arc and its target ring (where gizmos are on).
pub(crate) fn draw_teleport(input: Res<XrInput>, aim: Res<TeleportAim>, mut gizmos: Gizmos) {
    let (Some(target), Some(pose)) = (aim.0, input.right.aim) else {
        return;
    };
    let colour = Color::srgb(0.2, 0.8, 1.0);
    // The parabola, in 16 pieces.
    let dir = pose.rotation * Vec3::NEG_Z * 6.0;
    let total = (target - pose.translation).xz().length() / dir.xz().length().max(1e-3);
    let at = |t: f32| pose.translation + dir * t - Vec3::Y * 4.905 * t * t;
    for k in 0..16 {
        let (a, b) = (total * k as f32 / 16.0, total * (k + 1) as f32 / 16.0);
        gizmos.line(at(a), at(b), colour);
    }
    gizmos.circle(
        Isometry3d::new(target, Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)),
        0.25,
        colour,
    );
}
