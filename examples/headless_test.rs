//! Headless stepping as in a test: `MinimalPlugins`, manual time (every `update()` is one
//! 60 Hz tick, so runs are reproducible), the fluid plugin without rapier or a window, and an
//! assertion on the physics. `cargo run --release --no-default-features --features bevy --example headless_test`

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use std::time::Duration;
use tidepool::plugin::prelude::*;
use tidepool::sph::FluidStats;

fn main() {
    let tick = Duration::from_secs_f64(1.0 / 60.0);
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, FluidPlugin::default()))
        .insert_resource(TimeUpdateStrategy::ManualDuration(tick))
        .insert_resource(Time::<Fixed>::from_duration(tick));
    app.finish();
    app.cleanup();

    // A resting block of water, 3 cm spacing, DFSPH with adaptive steps.
    let mut params = FluidParams::water_with_spacing(0.03);
    params.method = PressureMethod::Dfsph(Default::default());
    (params.cfl, params.dt) = (Some(0.6), 0.01);
    let (min, max) = (Vec3::ZERO, Vec3::new(0.3, 0.6, 0.3));
    let fluid = Fluid::block(params, min, Vec3::new(0.3, 0.3, 0.3), Vec3::ZERO).unwrap();
    let container = BoxContainer::new(min, max, 0.0).unwrap();
    let entity = spawn_fluid(&mut app.world_mut().commands(), "water", fluid, container);
    app.world_mut().flush();

    // One simulated second: 60 ticks (the first update only starts the clock).
    for _ in 0..61 {
        app.update();
    }
    let state = app.world().get::<FluidState>(entity).unwrap();
    let stats = FluidStats::measure(&state.0, &container);
    let clock = app.world().resource::<FluidClock>();
    println!(
        "t = {:.3} s after {} steps: {} particles, density error {:.3} %, max speed {:.3} m/s",
        clock.time, clock.steps, stats.particles, stats.density_error_mean_pct, stats.max_speed
    );
    // At rest after a second: the water barely moves and keeps its density.
    assert!((clock.time - 1.0).abs() < 0.01, "one simulated second");
    assert!(
        stats.density_error_mean_pct < 1.0,
        "density error {:.2} %",
        stats.density_error_mean_pct
    );
    assert!(
        stats.max_speed < 0.3,
        "max speed {} m/s at rest",
        stats.max_speed
    );
}
