//! Windowless apps for the tools that run the session's plugins without a
//! display (`cobuild replay`, `cobuild bench`, `cobuild ros bench`).

use std::time::Duration;

use bevy::prelude::*;
use cobuild_task::{Journal, TaskState};

use cobuild_plugins::CobuildPlugins;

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

/// The session's plugins on a site, as the desktop has them less the window
/// and the UI ([`CobuildPlugins`]): the scene (from the BIM model where there
/// is one), the dialogue (offline), the journal glue and the robot, played
/// locally.
pub fn add_session(
    app: &mut App,
    state: TaskState,
    bim: Option<cobuild_bim::BimModel>,
    journal: Journal,
    robot: cobuild_robot::RobotDescription,
) {
    app.add_plugins(CobuildPlugins {
        robot,
        ..CobuildPlugins::new(state, bim, journal)
    });
}

/// Finishes building `app` so it can be updated by hand.
pub fn ready(mut app: App) -> App {
    app.finish();
    app.cleanup();
    app
}
