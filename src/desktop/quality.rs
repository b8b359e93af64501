//! How much the renderer draws (`[window] quality`): `full` is Bevy's
//! picture (4× multisampling, 2048-pixel shadow cascades); `light` draws
//! without multisampling and with 1024-pixel cascades, filtered with one hardware 2×2 lookup, for a machine without
//! a GPU, where a software renderer (Mesa's llvmpipe/lavapipe, as in a VM)
//! spends most of each frame on those two; `auto`, the default, is `light`
//! on a software renderer and `full` on any GPU.
//!
//! Measured under Xvfb on lavapipe (two cores, the built-in lab at
//! 1280 × 800): a desktop frame 420 ms full, 250 ms light; a VR frame with
//! its spectator window 600 ms full, 415 ms light.
//!
//! The renderer is known once its adapter is (`RenderAdapterInfo`, in the
//! main world from the renderer's start, or from the OpenXR session's in VR):
//! the choice is made then, said once in the log, and applied to every
//! camera there is and every camera spawned later — the desktop's, the chat
//! panel's, VR's eyes (bevy_mod_openxr's): the app, which assembles the
//! session, sets how all of them draw.

use bevy::light::{DirectionalLightShadowMap, ShadowFilteringMethod};
use bevy::prelude::*;
use bevy::render::renderer::RenderAdapterInfo;
use bevy::render::view::Msaa;
use serde::{Deserialize, Serialize};

/// `[window] quality`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RenderQuality {
    /// `light` on a software renderer, `full` on a GPU.
    #[default]
    Auto,
    Full,
    Light,
}

/// Shadow cascades' size in `light` (Bevy's default is 2048).
pub const LIGHT_SHADOW_MAP: usize = 1024;

/// What a camera draws with in `light`: one sample a pixel, one hardware
/// 2×2 shadow lookup (Bevy's default filter takes many).
const LIGHT: (Msaa, ShadowFilteringMethod) = (Msaa::Off, ShadowFilteringMethod::Hardware2x2);

impl RenderQuality {
    /// What `auto` comes to on this adapter: `Full` or `Light`.
    pub fn on(self, adapter: &RenderAdapterInfo) -> RenderQuality {
        match self {
            RenderQuality::Auto if adapter.device_type == wgpu_types::DeviceType::Cpu => {
                RenderQuality::Light
            }
            RenderQuality::Auto => RenderQuality::Full,
            q => q,
        }
    }
}

/// Chooses the quality once the adapter is known and applies it.
pub struct RenderQualityPlugin(pub RenderQuality);

/// The quality chosen: `None` until the adapter is known; then `Full` or
/// `Light`.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DrawnQuality(pub Option<RenderQuality>);

#[derive(Resource, Clone, Copy)]
struct WantedQuality(RenderQuality);

impl Plugin for RenderQualityPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(WantedQuality(self.0))
            .init_resource::<DrawnQuality>()
            .add_systems(First, choose_quality.run_if(|q: Res<DrawnQuality>| q.0.is_none()))
            .add_observer(light_camera);
    }
}

fn choose_quality(
    mut commands: Commands,
    wanted: Res<WantedQuality>,
    adapter: Option<Res<RenderAdapterInfo>>,
    mut drawn: ResMut<DrawnQuality>,
    cameras: Query<Entity, With<Camera>>,
) {
    let Some(adapter) = adapter else { return };
    let quality = wanted.0.on(&adapter);
    drawn.0 = Some(quality);
    let why = match wanted.0 {
        RenderQuality::Auto if quality == RenderQuality::Light => format!("{} is a software renderer", adapter.name),
        RenderQuality::Auto => format!("on {}", adapter.name),
        _ => "as configured".into(),
    };
    if quality == RenderQuality::Light {
        info!(
            "rendering: light ({why}): no multisampling, {LIGHT_SHADOW_MAP}-pixel shadow maps \
             ([window] quality = \"full\" for the full picture)"
        );
        commands.insert_resource(DirectionalLightShadowMap { size: LIGHT_SHADOW_MAP });
        for camera in &cameras {
            commands.entity(camera).insert(LIGHT);
        }
    } else {
        info!("rendering: full ({why})");
    }
}

/// A camera spawned once `light` is chosen draws light too.
fn light_camera(added: On<Add, Camera>, drawn: Res<DrawnQuality>, mut commands: Commands) {
    if drawn.0 == Some(RenderQuality::Light) {
        commands.entity(added.entity).try_insert(LIGHT);
    }
}
