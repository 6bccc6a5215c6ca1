//! Reading particle data each tick into your own system: a water-level gauge at a point of a
//! dam break, in a system that runs after the fluid's step (`FluidSystems::Step`).
//! `cargo run --release --no-default-features --features bevy --example water_gauge`

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use std::time::Duration;
use tidepool::plugin::prelude::*;

/// The gauge: the water's height at (x, z), within a column of half width `half`.
#[derive(Resource)]
struct Gauge {
    x: f32,
    z: f32,
    half: f32,
    level: f32,
}

/// Your system: reads every fluid's particle positions (one array, in cell order).
fn read_gauge(fluids: Query<&FluidState>, mut gauge: ResMut<Gauge>) {
    let (x, z, half) = (gauge.x, gauge.z, gauge.half);
    let spacing = |f: &FluidState| f.0.params().spacing;
    gauge.level = fluids
        .iter()
        .flat_map(|f| {
            let s = spacing(f);
            f.0.particles
                .position
                .iter()
                .filter(move |p| (p.x - x).abs() < half && (p.z - z).abs() < half)
                // A particle stands for a cube of one spacing: the level is its top.
                .map(move |p| p.y + 0.5 * s)
        })
        .fold(0.0, f32::max);
}

fn main() {
    let tick = Duration::from_secs_f64(1.0 / 60.0);
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, FluidPlugin::default()))
        .insert_resource(TimeUpdateStrategy::ManualDuration(tick))
        .insert_resource(Time::<Fixed>::from_duration(tick))
        .insert_resource(Gauge {
            x: 0.8,
            z: 0.1,
            half: 0.05,
            level: 0.0,
        })
        .add_systems(FixedUpdate, read_gauge.after(FluidSystems::Step));
    app.finish();
    app.cleanup();

    let mut params = FluidParams::water_with_spacing(0.025);
    params.method = PressureMethod::Dfsph(Default::default());
    (params.cfl, params.dt) = (Some(0.6), 0.01);
    let container = BoxContainer::new(Vec3::ZERO, Vec3::new(1.0, 0.6, 0.2), 0.0).unwrap();
    let column = Fluid::block(params, Vec3::ZERO, Vec3::new(0.3, 0.4, 0.2), Vec3::ZERO).unwrap();
    spawn_fluid(&mut app.world_mut().commands(), "water", column, container);
    app.world_mut().flush();

    for tick in 1..=120 {
        app.update();
        if tick % 10 == 0 {
            let t = app.world().resource::<FluidClock>().time;
            let level = app.world().resource::<Gauge>().level;
            println!(
                "t = {t:.2} s  water level at x = 0.8 m: {:.1} cm",
                level * 100.0
            );
        }
    }
}
