//! A minimal Bevy app with the fluid plugin and a scene file: rapier, the SPH stages, the scene
//! loader and the fluid's renderer, a camera. `cargo run --release --example minimal_plugin`

use bevy::prelude::*;
use tidepool::app::{FluidViewPlugin, StagePlugin};
use tidepool::plugin::prelude::*;

fn main() {
    App::new()
        // Scene paths are relative to the asset folder: this repository's assets/.
        .add_plugins((DefaultPlugins, SandboxPlugins)) // rapier + FluidPlugin + FluidScenePlugin
        .add_plugins((FluidViewPlugin, StagePlugin)) // splats of the water, bodies, sun
        .add_systems(Startup, setup)
        .run();
}

fn setup(mut commands: Commands, assets: Res<AssetServer>) {
    commands.spawn(FluidSceneRoot(assets.load("scenes/pool.ron")));
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.9, 0.8, 1.4).looking_at(Vec3::new(0.3, 0.1, 0.2), Vec3::Y),
    ));
}
