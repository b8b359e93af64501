//! When the picture is whole: the renderer has compiled every pipeline it
//! was asked for, and asked for no new one, for a few frames in a row.
//!
//! Bevy compiles render pipelines in the background and draws an entity only
//! once its pipeline is ready, so the first frames of a run lack parts of the
//! scene. Under software Vulkan (lavapipe) a frame takes a third of a second
//! and the pipelines several seconds, so `--screenshot`, `--screenshots` and
//! the scripted selections wait for this, not for a fixed number of frames:
//! as long as compiling takes, and not a frame longer.
//!
//! The count is kept in the render world (after the pipeline queue is
//! processed each frame) and read in the main world through a shared atomic;
//! with pipelined rendering the render world runs a frame behind, so a
//! pipeline first asked for in one frame is seen in the next.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

use bevy::prelude::*;
use bevy::render::render_resource::PipelineCache;
use bevy::render::{Render, RenderApp, RenderSystems};

/// Frames in a row with every pipeline compiled and none new before the
/// picture counts as whole.
pub const SETTLED_FRAMES: u32 = 5;

/// Frames in a row after which a run stops waiting for the pipelines, with
/// a warning (the fixed wait the shots had before: 90 frames, and more).
pub const GIVE_UP_FRAMES: u32 = 600;

/// Frames in a row the renderer has had every pipeline it was asked for
/// compiled, and no new one queued ([`RenderReadyPlugin`]).
#[derive(Resource, Clone, Default, Debug)]
pub struct RenderReady {
    settled: Arc<AtomicU32>,
    /// Frames the main world has waited (for [`GIVE_UP_FRAMES`]).
    waited: u32,
    gave_up: bool,
}

impl RenderReady {
    /// The picture is whole (or the wait was given up on).
    pub fn is_ready(&self) -> bool {
        self.gave_up || self.settled.load(Ordering::Relaxed) >= SETTLED_FRAMES
    }
}

/// Counts, in the render world, the frames in a row with no pipeline waiting;
/// without a renderer (no render sub-app), the picture is ready at once.
pub struct RenderReadyPlugin;

impl Plugin for RenderReadyPlugin {
    fn build(&self, app: &mut App) {
        let ready = RenderReady::default();
        match app.get_sub_app_mut(RenderApp) {
            Some(render) => {
                render
                    .insert_resource(ready.clone())
                    .add_systems(Render, count_settled_frames.in_set(RenderSystems::Cleanup));
            }
            None => ready.settled.store(SETTLED_FRAMES, Ordering::Relaxed),
        }
        app.insert_resource(ready).add_systems(First, give_up_waiting);
    }
}

/// Render world: one more settled frame, or back to none when a pipeline is
/// queued, compiling, or new since the frame before.
fn count_settled_frames(cache: Res<PipelineCache>, ready: Res<RenderReady>, mut known: Local<usize>) {
    let pipelines = cache.pipelines().count();
    let settled = pipelines > 0 && pipelines == *known && cache.waiting_pipelines().next().is_none();
    *known = pipelines;
    if settled {
        ready.settled.fetch_add(1, Ordering::Relaxed);
    } else {
        ready.settled.store(0, Ordering::Relaxed);
    }
}

/// Main world: past [`GIVE_UP_FRAMES`] in a row without a whole picture
/// the shots go ahead, saying why, until the renderer settles again.
fn give_up_waiting(mut ready: ResMut<RenderReady>) {
    if ready.settled.load(Ordering::Relaxed) >= SETTLED_FRAMES {
        ready.waited = 0;
        ready.gave_up = false;
        return;
    }
    if ready.gave_up {
        return;
    }
    ready.waited += 1;
    if ready.waited >= GIVE_UP_FRAMES {
        warn!(
            "the renderer still compiles pipelines after {GIVE_UP_FRAMES} frames; taking the pictures as they are"
        );
        ready.gave_up = true;
    }
}
