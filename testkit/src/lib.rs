//! # cobuild_testkit — headless Bevy apps for tests
//!
//! Builds an [`App`] with `MinimalPlugins` (no window, no GPU) plus the plugins a
//! test names, and steps it frame by frame with a controllable clock, so every
//! Cobuild plugin can test its systems without a display:
//!
//! ```ignore
//! let mut h = Headless::new().with_assets().build_with(|app| { app.add_plugins(MyPlugin); });
//! h.step();                       // one frame
//! h.advance(Duration::from_millis(500)); // frames until half a second has passed
//! assert_eq!(h.drain::<Selected>().len(), 1);
//! ```

pub mod llm;
pub mod mock_llm;
pub mod cyclone;
pub mod ifc;
pub mod monado;
pub mod pulse;
pub mod speech;

pub use paths::{fixture, package_dir, repo_root};

mod paths {
    use std::path::{Path, PathBuf};

    /// The folder of the package whose test is running. Read at run time
    /// (cargo sets `CARGO_MANIFEST_DIR` for the test process too): a path
    /// compiled in goes stale when a build cache made in another checkout is
    /// reused, and the tests would read that checkout's files or none.
    pub fn package_dir() -> PathBuf {
        std::env::var_os("CARGO_MANIFEST_DIR")
            .map(PathBuf::from)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."))
    }

    /// The repository's root: the nearest folder at or above the package
    /// under test that holds `tests/fixtures/README.md`.
    pub fn repo_root() -> PathBuf {
        let start = package_dir();
        start
            .ancestors()
            .find(|d| d.join("tests/fixtures/README.md").is_file())
            .map(Path::to_path_buf)
            .unwrap_or(start)
    }

    /// A file of the repository's fixtures (`tests/fixtures/<rel>`, see its README).
    pub fn fixture(rel: &str) -> PathBuf {
        repo_root().join("tests/fixtures").join(rel)
    }
}

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;

/// The frame length a headless app steps by, unless set: 60 Hz.
pub const DEFAULT_FRAME: Duration = Duration::from_nanos(16_666_667);

/// Builder for a headless app.
#[derive(Default)]
pub struct Headless {
    assets: bool,
    frame: Option<Duration>,
}

impl Headless {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the asset server and the mesh/material asset stores that scene
    /// spawning needs (no renderer).
    pub fn with_assets(mut self) -> Self {
        self.assets = true;
        self
    }

    /// Steps the clock by this much each frame (default 1/60 s).
    pub fn frame(mut self, d: Duration) -> Self {
        self.frame = Some(d);
        self
    }

    /// Builds the app; `setup` adds the plugins and resources under test.
    pub fn build_with(self, setup: impl FnOnce(&mut App)) -> HeadlessApp {
        let mut app = App::new();
        let frame = self.frame.unwrap_or(DEFAULT_FRAME);
        app.add_plugins(MinimalPlugins)
            .add_plugins(bevy::transform::TransformPlugin)
            .insert_resource(TimeUpdateStrategy::ManualDuration(frame));
        if self.assets {
            app.add_plugins(AssetPlugin::default())
                .init_asset::<Mesh>()
                .init_asset::<StandardMaterial>();
        }
        setup(&mut app);
        app.finish();
        app.cleanup();
        HeadlessApp {
            app,
            frame,
            frames: 0,
        }
    }
}

/// A headless app under test.
pub struct HeadlessApp {
    pub app: App,
    frame: Duration,
    frames: u64,
}

impl HeadlessApp {
    /// Runs one frame (all schedules once).
    pub fn step(&mut self) -> &mut Self {
        self.app.update();
        self.frames += 1;
        self
    }

    /// Runs `n` frames.
    pub fn steps(&mut self, n: usize) -> &mut Self {
        for _ in 0..n {
            self.step();
        }
        self
    }

    /// Runs frames until at least `d` of app time has passed.
    pub fn advance(&mut self, d: Duration) -> &mut Self {
        let n = d.as_nanos().div_ceil(self.frame.as_nanos().max(1)) as usize;
        self.steps(n)
    }

    /// Frames run so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    pub fn world(&self) -> &World {
        self.app.world()
    }

    pub fn world_mut(&mut self) -> &mut World {
        self.app.world_mut()
    }

    pub fn resource<R: Resource>(&self) -> &R {
        self.app.world().resource::<R>()
    }

    /// Sends a message as if a system had written it this frame.
    pub fn send<M: Message>(&mut self, m: M) -> &mut Self {
        self.app.world_mut().write_message(m);
        self
    }

    /// Every message of type `M` written since the last call (a cursor kept in
    /// the app, so no message is seen twice).
    pub fn drain<M: Message + Clone>(&mut self) -> Vec<M> {
        let world = self.app.world_mut();
        if !world.contains_resource::<Seen<M>>() {
            world.insert_resource(Seen::<M>(Default::default()));
        }
        world.resource_scope(|world, mut seen: Mut<Seen<M>>| {
            let messages = world.resource::<Messages<M>>();
            seen.0.read(messages).cloned().collect()
        })
    }

    /// How many entities have component `C`.
    pub fn count<C: Component>(&mut self) -> usize {
        let world = self.app.world_mut();
        world.query::<&C>().iter(world).count()
    }
}

#[derive(Resource)]
struct Seen<M: Message>(bevy::ecs::message::MessageCursor<M>);
