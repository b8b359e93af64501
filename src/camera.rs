//! The desktop orbit camera: right mouse drag (or Q/E) orbits, middle drag (or
//! Shift + right drag, or W/A/S/D and the arrows) pans, the wheel (or +/−) zooms,
//! Home frames the site again. Mouse input over the chat/status panels goes to
//! the panels, not the camera.

use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll, MouseScrollUnit};
use bevy::prelude::*;

/// Where the camera looks from, as angles around a focus point.
#[derive(Component, Clone, Copy, Debug, PartialEq, Reflect)]
#[reflect(Component)]
pub struct OrbitCamera {
    pub focus: Vec3,
    /// Radians around +Y; 0 looks along −Z.
    pub yaw: f32,
    /// Radians above the horizon.
    pub pitch: f32,
    pub distance: f32,
    /// Where Home returns to.
    pub home: (Vec3, f32, f32, f32),
}

impl OrbitCamera {
    pub fn new(focus: Vec3, yaw: f32, pitch: f32, distance: f32) -> Self {
        OrbitCamera {
            focus,
            yaw,
            pitch,
            distance,
            home: (focus, yaw, pitch, distance),
        }
    }

    /// The camera transform for these angles.
    pub fn transform(&self) -> Transform {
        let rot = Quat::from_euler(EulerRot::YXZ, self.yaw, -self.pitch, 0.0);
        let eye = self.focus + rot * Vec3::new(0.0, 0.0, self.distance);
        Transform::from_translation(eye).looking_at(self.focus, Vec3::Y)
    }

    pub fn orbit(&mut self, d_yaw: f32, d_pitch: f32) {
        self.yaw = (self.yaw + d_yaw).rem_euclid(std::f32::consts::TAU);
        self.pitch = (self.pitch + d_pitch).clamp(-1.45, 1.45);
    }

    /// Pans in the view plane, by a fraction of the distance so it feels the same
    /// near and far.
    pub fn pan(&mut self, right: f32, up: f32) {
        let t = self.transform();
        let scale = self.distance;
        self.focus += (t.right() * right + t.up() * up) * scale;
    }

    /// Zooms by a factor (< 1 closer), within sensible bounds.
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(0.3, 500.0);
    }

    pub fn reset(&mut self) {
        (self.focus, self.yaw, self.pitch, self.distance) = self.home;
    }
}

/// Orders camera control against other input handling.
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub struct CameraControlSystems;

/// Set by the UI when the pointer is over a panel, so the camera leaves it alone.
#[derive(Resource, Default, Debug)]
pub struct PointerOverUi(pub bool);

pub struct OrbitCameraPlugin;

impl Plugin for OrbitCameraPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<OrbitCamera>()
            .init_resource::<PointerOverUi>()
            .add_systems(
                Update,
                (control_orbit, apply_orbit)
                    .chain()
                    .in_set(CameraControlSystems),
            );
    }
}

fn control_orbit(
    mut cams: Query<&mut OrbitCamera>,
    buttons: Option<Res<ButtonInput<MouseButton>>>,
    keys: Option<Res<ButtonInput<KeyCode>>>,
    motion: Option<Res<AccumulatedMouseMotion>>,
    scroll: Option<Res<AccumulatedMouseScroll>>,
    over_ui: Res<PointerOverUi>,
    time: Res<Time>,
) {
    let dt = time.delta_secs();
    for mut cam in &mut cams {
        if let (Some(buttons), Some(motion)) = (&buttons, &motion)
            && !over_ui.0
        {
            let d = motion.delta;
            let shift = keys
                .as_ref()
                .is_some_and(|k| k.any_pressed([KeyCode::ShiftLeft, KeyCode::ShiftRight]));
            if buttons.pressed(MouseButton::Middle)
                || (shift && buttons.pressed(MouseButton::Right))
            {
                cam.pan(-d.x * 0.0015, d.y * 0.0015);
            } else if buttons.pressed(MouseButton::Right) {
                cam.orbit(-d.x * 0.005, d.y * 0.005);
            }
        }
        if let Some(scroll) = &scroll
            && !over_ui.0
            && scroll.delta.y != 0.0
        {
            let lines = match scroll.unit {
                MouseScrollUnit::Line => scroll.delta.y,
                MouseScrollUnit::Pixel => scroll.delta.y / 40.0,
            };
            cam.zoom(0.9f32.powf(lines));
        }
        if let Some(keys) = &keys {
            let k = |c| keys.pressed(c);
            let (mut right, mut up) = (0.0, 0.0);
            if k(KeyCode::KeyA) || k(KeyCode::ArrowLeft) {
                right -= 1.0;
            }
            if k(KeyCode::KeyD) || k(KeyCode::ArrowRight) {
                right += 1.0;
            }
            if k(KeyCode::KeyW) || k(KeyCode::ArrowUp) {
                up += 1.0;
            }
            if k(KeyCode::KeyS) || k(KeyCode::ArrowDown) {
                up -= 1.0;
            }
            if right != 0.0 || up != 0.0 {
                cam.pan(right * 0.5 * dt, up * 0.5 * dt);
            }
            if k(KeyCode::KeyQ) {
                cam.orbit(1.2 * dt, 0.0);
            }
            if k(KeyCode::KeyE) {
                cam.orbit(-1.2 * dt, 0.0);
            }
            if k(KeyCode::Equal) || k(KeyCode::NumpadAdd) {
                cam.zoom(1.0 - 1.5 * dt);
            }
            if k(KeyCode::Minus) || k(KeyCode::NumpadSubtract) {
                cam.zoom(1.0 + 1.5 * dt);
            }
            if keys.just_pressed(KeyCode::Home) {
                cam.reset();
            }
        }
    }
}

fn apply_orbit(mut cams: Query<(&OrbitCamera, &mut Transform), Changed<OrbitCamera>>) {
    for (cam, mut t) in &mut cams {
        *t = cam.transform();
    }
}
