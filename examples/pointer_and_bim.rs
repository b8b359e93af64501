//! Reusing Cobuild plugins in a plain Bevy app: only `cobuild_bim` and
//! `cobuild_pointer`, no Cobuild app, no dialogue, no robot.
//!
//! Run: `cargo run --example pointer_and_bim`. It spawns three elements with
//! `BimElement` + `Pointable`, prints what the `BimIndex` finds, and logs every
//! selection: click a panel and it flashes red.

use bevy::prelude::*;
use cobuild_bim::prelude::*;
use cobuild_pointer::prelude::*;

fn main() {
    App::new()
        .add_plugins(DefaultPlugins)
        .add_plugins((BimPlugin::default(), PointerPlugin::default()))
        .add_systems(Startup, setup)
        .add_systems(Update, (report_index, log_selections))
        .run();
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let board = meshes.add(Cuboid::new(1.2, 2.4, 0.0127));
    let white = materials.add(Color::srgb(0.93, 0.92, 0.89));
    for (i, tag) in ["501", "502", "503"].into_iter().enumerate() {
        commands.spawn((
            BimElement {
                global_id: format!("example-panel-{tag}"),
                class: "IfcPlate".into(),
                tag: Some(tag.into()),
                name: Some(format!("Panel {tag}")),
                ..default()
            },
            Pointable {
                id: tag.into(),
                role: Role::Target,
            },
            Mesh3d(board.clone()),
            MeshMaterial3d(white.clone()),
            Transform::from_xyz(i as f32 * 1.5 - 1.5, 1.2, 0.0),
        ));
    }
    commands.spawn((
        DirectionalLight::default(),
        Transform::from_xyz(3.0, 6.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.0, 1.5, 6.0).looking_at(Vec3::new(0.0, 1.2, 0.0), Vec3::Y),
    ));
}

fn report_index(index: Res<BimIndex>, mut done: Local<bool>) {
    if !*done && !index.is_empty() {
        *done = true;
        let e = index.by_tag("502");
        info!("BimIndex holds {} elements; tag 502 is {e:?}", index.len());
    }
}

fn log_selections(mut selected: MessageReader<Selected>) {
    for s in selected.read() {
        info!(
            "selected {} ({:?}) with {:?}",
            s.element_id, s.role, s.pointer
        );
    }
}
