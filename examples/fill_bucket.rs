//! Fill the bucket: a particle sensor (`FluidSensor` on a rapier `Sensor` collider) counts the
//! water a tap pours into a bucket, shown in a panel. `cargo run --release --example fill_bucket`

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use bevy_rapier3d::prelude::{Collider, RigidBody, Sensor};
use tidepool::app::{FluidViewPlugin, StagePlugin};
use tidepool::plugin::prelude::*;
use tidepool::sph::{Emitter, Shape};

/// The bucket: a glass of 10 cm radius, 18 cm tall, 1 cm walls, standing on the floor.
const BUCKET: Vec3 = Vec3::new(0.3, 0.09, 0.2);
const RADIUS: f32 = 0.1;
const HEIGHT: f32 = 0.18;
const WALL: f32 = 0.01;

fn main() {
    App::new()
        .add_plugins((DefaultPlugins, SandboxPlugins)) // rapier + FluidPlugin + FluidScenePlugin
        .add_plugins((FluidViewPlugin, StagePlugin, EguiPlugin::default()))
        .add_systems(Startup, setup)
        .add_systems(EguiPrimaryContextPass, counter)
        .run();
}

fn setup(mut commands: Commands) {
    // No water yet: a tap pours it (2.5 cm particles, the play scenes' solver setting).
    let params = FluidParams::water_with_spacing(0.025).with_play_solver();
    let spacing = params.spacing;
    let container =
        BoxContainer::new(Vec3::ZERO, Vec3::new(0.6, 0.5, 0.4), 0.0).expect("a valid box");
    let water = Fluid::new(params, Vec::new(), Vec3::ZERO).expect("valid parameters");
    let water = spawn_fluid(&mut commands, "water", water, container);
    let mut tap = Emitter::new(
        BUCKET + Vec3::new(0.02, 0.25, 0.0),
        Vec3::NEG_Y,
        0.8,
        1.0,
        0.04,
        0.0,
        None,
        4000,
    );
    tap.rate = tap.continuous_rate(spacing);
    commands.spawn(FluidEmitter {
        fluid: water,
        emitter: tap,
    });

    // The bucket: a fixed triangle-mesh collider, a boundary of the water.
    let Ok(Shape::TriMesh {
        vertices,
        triangles,
    }) = Shape::glass(RADIUS, HEIGHT, WALL, 48)
    else {
        panic!("a valid glass");
    };
    commands.spawn((
        RigidBody::Fixed,
        Collider::trimesh(vertices, triangles).expect("a valid mesh"),
        Transform::from_translation(BUCKET),
    ));
    // Its cavity: a sensor that counts the particles inside it each tick (the water flows
    // through a sensor; `FluidSensor::drain()` would remove them instead).
    commands.spawn((
        Name::new("bucket"),
        Collider::cylinder(0.5 * (HEIGHT - WALL), RADIUS - WALL),
        Sensor,
        FluidSensor::counter(),
        Transform::from_translation(BUCKET + Vec3::Y * 0.5 * WALL),
    ));
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.9, 0.6, 1.2).looking_at(Vec3::new(0.3, 0.1, 0.2), Vec3::Y),
    ));
}

/// The panel: the water in the bucket, as particles, litres and a fill bar.
fn counter(
    mut contexts: EguiContexts,
    sensors: Query<(&Name, &FluidSensor)>,
    fluids: Query<&FluidState>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    // A particle holds mass / ρ0 of water.
    let litres = fluids.iter().next().map_or(0.0, |f| {
        1e3 * f.0.particle_mass() / f.0.params().rest_density
    });
    let capacity = std::f32::consts::PI * (RADIUS - WALL).powi(2) * (HEIGHT - WALL) * 1e3;
    egui::Window::new("fill the bucket").show(ctx, |ui| {
        for (name, sensor) in &sensors {
            let l = sensor.inside as f32 * litres;
            ui.label(format!("{name}: {} particles, {l:.2} L", sensor.inside));
            ui.add(egui::ProgressBar::new(l / capacity).text(format!("of {capacity:.2} L")));
        }
    });
    Ok(())
}
