//! Particle sensors (issue 12): a `FluidSensor` collider counts the particles inside it and
//! lets the water through; a draining one removes exactly what it counts as drained.

use crate::tools::fluid;
use bevy::prelude::*;
use tidepool::headless::{self, RunOptions};
use tidepool::plugin::prelude::*;
use tidepool::plugin::{FluidReport, FluidSensor};
use tidepool::scene;
use tidepool::sph::Region;

const TICK: f64 = 1.0 / 60.0;

/// A 30 × 30 cm tank with 15 cm of water at 3 cm (DFSPH, adaptive steps) and `bodies` (RON).
fn tank(bodies: &str) -> scene::Scene {
    let text = format!(
        "Scene(container: (min: (0, 0, 0), max: (0.3, 0.4, 0.3)),
           solver: (method: Dfsph, spacing: 0.03, cfl: 0.6, dt: 0.01),
           fluids: [(blocks: [(min: (0, 0, 0), max: (0.3, 0.15, 0.3))])],
           bodies: [{bodies}])"
    );
    scene::load_str(&text, "tank.ron", &[]).expect("valid scene")
}

/// The sensor entity's region (its collider's shape at its pose) and the sensor.
fn sensor(app: &mut App) -> (Entity, Region, FluidSensor) {
    let world = app.world_mut();
    let mut q = world.query::<(
        Entity,
        &bevy_rapier3d::prelude::Collider,
        &GlobalTransform,
        &FluidSensor,
    )>();
    let (e, collider, at, s) = q.single(world).expect("one sensor");
    let (_, r, t) = at.to_scale_rotation_translation();
    let shape = tidepool::plugin::shape_of(collider).expect("a primitive");
    (e, Region::new(shape, t, r).expect("region"), s.clone())
}

#[test]
fn a_sensor_counts_the_particles_inside_it_and_the_water_flows_through_it() {
    // The lower 9 cm of the water's middle: three layers of 6 × 6 lattice points (108).
    let s = tank(
        "(name: \"gauge\", shape: Cuboid(half_extents: (0.1, 0.045, 0.1)),
          position: (0.15, 0.045, 0.15), sensor: Count)",
    );
    let mut app = headless::app(&s, TICK).expect("app");
    let lattice = {
        for _ in 0..2 {
            app.update();
        }
        let (_, region, _) = sensor(&mut app);
        region.count(&fluid(&mut app))
    };
    for _ in 0..60 {
        app.update();
    }
    let (e, region, gauge) = sensor(&mut app);
    let f = fluid(&mut app);
    let brute = region.count(&f);
    assert_eq!(
        gauge.inside, brute,
        "the sensor's count is the particles inside its shape after the tick"
    );
    assert_eq!(gauge.counts.len(), 1, "one count per fluid");
    assert_eq!(gauge.removed, 0, "a counter removes nothing");
    assert_eq!(f.len(), 500, "nothing removed: 10 × 5 × 10 particles");
    // A solid block there would push the water out of its volume; a sensor holds the
    // resting water's share (the lattice's 108 at the start, within 15 %).
    assert!(
        (gauge.inside as f32 - lattice as f32).abs() < 0.15 * lattice as f32 && lattice > 90,
        "inside after 1 s: {} (at the start {lattice})",
        gauge.inside
    );
    let world = app.world_mut();
    assert!(
        world.get::<FluidBoundary>(e).is_none(),
        "a sensor is no boundary of the fluid"
    );
}

#[test]
fn a_draining_sensor_removes_what_enters_it_and_counts_it_as_drained() {
    // A ball of 6 cm radius in a floor corner of the tank drains the water.
    let s = tank(
        "(name: \"sink\", shape: Ball(radius: 0.06), position: (0.06, 0.06, 0.06),
          sensor: Drain)",
    );
    let mut app = headless::app(&s, TICK).expect("app");
    for _ in 0..61 {
        app.update();
    }
    let (_, region, sink) = sensor(&mut app);
    let f = fluid(&mut app);
    let drained = app.world().resource::<FluidReport>().drained;
    assert!(sink.removed > 50, "drained {} in 1 s", sink.removed);
    assert_eq!(
        drained, sink.removed,
        "the report counts the sensor's removals"
    );
    assert_eq!(
        f.len() as u64 + drained,
        500,
        "particles = initial − drained"
    );
    assert_eq!(
        region.count(&f),
        0,
        "nothing is left inside the drain after its tick"
    );

    // The command line's JSON summary reports it too.
    let summary = headless::run(
        &s,
        &RunOptions {
            seconds: 0.5,
            ..Default::default()
        },
    )
    .expect("run");
    assert_eq!(summary.sensors.len(), 1);
    let row = &summary.sensors[0];
    assert_eq!(row.name, "sink");
    assert_eq!(row.removed, summary.drained, "{summary:?}");
    assert!(row.removed > 0);
    assert_eq!(summary.particles as u64 + summary.drained, 500);
}

#[test]
fn a_sensor_with_a_mass_is_refused_with_its_field() {
    let text = "Scene(fluids: [(blocks: [(min: (0, 0, 0), max: (0.2, 0.2, 0.2))])],
        bodies: [(shape: Ball(radius: 0.05), density: 300, sensor: Count)])";
    let e = scene::load_str(text, "bad.ron", &[]).expect_err("a sensor has no mass");
    let msg = e.to_string();
    assert!(
        msg.contains("bodies[0].sensor") && msg.contains("no mass"),
        "{msg}"
    );
}
