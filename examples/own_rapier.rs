//! A fluid in your own app's rapier world: your rapier plugin and settings, your bodies,
//! your camera; tidepool adds only the fluid (`FluidPlugin`) and draws it.
//! `cargo run --release --example own_rapier`

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;
use tidepool::app::{FluidViewPlugin, StagePlugin};
use tidepool::plugin::prelude::*;

fn main() {
    App::new()
        .add_plugins(DefaultPlugins)
        // Your rapier, stepped in FixedUpdate like the fluid, so each tick's impulses from the
        // water go into the same tick's rapier step (FluidPlugin runs before rapier's sets).
        .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
        .add_plugins((FluidPlugin::default(), FluidViewPlugin, StagePlugin))
        .add_systems(Startup, setup)
        .run();
}

fn setup(mut commands: Commands) {
    // A 3 cm water block in a 0.6 m box, with the play scenes' real-time solver setting.
    let params = FluidParams::water_with_spacing(0.03).with_play_solver();
    let (min, max) = (Vec3::ZERO, Vec3::new(0.6, 0.5, 0.4));
    let water =
        Fluid::block(params, min, Vec3::new(0.6, 0.12, 0.4), Vec3::ZERO).expect("a valid block");
    let container = BoxContainer::new(min, max, 0.0).expect("a valid box");
    spawn_fluid(&mut commands, "water", water, container);

    // Your bodies: a floor under the box (rapier only: the water has its own walls) and a
    // light ball dropped into the water; any collider is a boundary of the fluid.
    commands.spawn((
        RigidBody::Fixed,
        Collider::cuboid(1.0, 0.05, 1.0),
        Transform::from_xyz(0.3, -0.05, 0.2),
        NoFluidContact,
    ));
    commands.spawn((
        RigidBody::Dynamic,
        Collider::ball(0.06),
        ColliderMassProperties::Density(400.0),
        Transform::from_xyz(0.3, 0.35, 0.2),
    ));
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.9, 0.6, 1.2).looking_at(Vec3::new(0.3, 0.1, 0.2), Vec3::Y),
    ));
}
