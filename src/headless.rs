//! Windowless apps for the tools that run the session's plugins without a
//! display (`cobuild replay`, `cobuild bench`, `cobuild ros bench`).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use bevy::prelude::*;
use cobuild_dialogue::conversation::Conversation;
use cobuild_dialogue::prelude::*;
use cobuild_task::Journal;

use crate::desktop::{AppJournal, SessionPlugin};
use crate::robot::{AppRobotPlugin, SiteObstacles};
use crate::scene::{SiteModel, SiteScenePlugin};

/// No window, no renderer: the schedules, transforms and the asset stores the
/// scene spawns into. `frame`: the clock's step per update (`None`: real time).
pub fn app(frame: Option<Duration>) -> App {
    let mut app = App::new();
    app.add_plugins(MinimalPlugins)
        .add_plugins(bevy::transform::TransformPlugin)
        .add_plugins(AssetPlugin::default())
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>();
    if let Some(d) = frame {
        app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(d));
    }
    app
}

/// The session's plugins on a site, as the desktop has them less the window:
/// the scene (from the BIM model where there is one), the dialogue (offline),
/// the journal glue and the robot, played locally.
pub fn add_session(
    app: &mut App,
    model: SiteModel,
    bim: Option<cobuild_bim::BimModel>,
    journal: Journal,
    urdf: Option<std::path::PathBuf>,
) {
    let obstacles = crate::robot::static_obstacles(&model.site, bim.as_ref());
    let conv = Conversation::new(model.state.clone());
    app.insert_resource(model)
        .insert_resource(crate::scene::SiteBim(bim))
        .add_plugins(SiteScenePlugin)
        .add_plugins((DialoguePlugin::default(), SessionPlugin))
        .insert_resource(Dialogue::new(conv))
        .insert_resource(AppJournal(Mutex::new(journal)))
        .insert_resource(SiteObstacles(Arc::new(obstacles)))
        .add_plugins(AppRobotPlugin {
            package_paths: if urdf.is_some() {
                crate::robot::ros_package_path()
            } else {
                vec![]
            },
            urdf,
            backend: crate::config::RobotBackend::Local,
        });
}

/// Finishes building `app` so it can be updated by hand.
pub fn ready(mut app: App) -> App {
    app.finish();
    app.cleanup();
    app
}
