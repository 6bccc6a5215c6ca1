//! The player's tools (issue 11) in headless apps, input injected through the
//! [`FluidTool`] resource as the app's mouse handling sets it: push, pull and stir move the
//! water as a hand would, and cost nothing once released.

use bevy::prelude::*;
use tidepool::headless;
use tidepool::plugin::prelude::*;
use tidepool::plugin::tools::{FluidTool, ToolAction, ToolField, water_hit};
use tidepool::scene;
use tidepool::sph::Fluid;

const TICK: f64 = 1.0 / 60.0;

/// A 40 × 40 cm pool 10 cm deep (2000 particles) with the tool resource, settled 10 ticks.
fn pool() -> App {
    let text = "Scene(container: (min: (0, 0, 0), max: (0.4, 0.3, 0.4)),
           fluids: [(blocks: [(min: (0, 0, 0), max: (0.4, 0.1, 0.4))])])";
    let s = scene::load_str(text, "pool.ron", &[]).expect("valid scene");
    let mut app = headless::app(&s, TICK).expect("app");
    app.init_resource::<FluidTool>();
    for _ in 0..10 {
        app.update();
    }
    app
}

fn fluid(app: &mut App) -> Fluid {
    let world = app.world_mut();
    world
        .query::<&FluidState>()
        .single(world)
        .unwrap()
        .0
        .clone()
}

fn centre_of_mass(f: &Fluid) -> Vec3 {
    let p = &f.particles.position;
    p.iter().copied().sum::<Vec3>() / p.len() as f32
}

fn tool_fields(app: &mut App) -> usize {
    let world = app.world_mut();
    world
        .query_filtered::<(), With<ToolField>>()
        .iter(world)
        .count()
}

/// Holds `action` at `point` for `ticks`, then releases it; returns the fluid before and after.
fn hold(app: &mut App, action: ToolAction, point: Vec3, ticks: usize) -> (Fluid, Fluid) {
    let before = fluid(app);
    *app.world_mut().resource_mut::<FluidTool>() = FluidTool {
        action,
        held: true,
        point,
        radius: 0.15,
        strength: 40.0,
    };
    for _ in 0..ticks {
        app.update();
    }
    assert_eq!(tool_fields(app), 1, "{action:?}: one field while held");
    let after = fluid(app);
    app.world_mut().resource_mut::<FluidTool>().held = false;
    app.update();
    assert_eq!(tool_fields(app), 0, "{action:?}: no field once released");
    (before, after)
}

#[test]
fn push_moves_the_water_away_from_the_cursor_and_pull_draws_it_in() {
    let point = Vec3::new(0.1, 0.1, 0.2);
    for (action, sign) in [(ToolAction::Push, 1.0), (ToolAction::Pull, -1.0)] {
        let mut app = pool();
        let (before, after) = hold(&mut app, action, point, 20);
        let (c0, c1) = (centre_of_mass(&before), centre_of_mass(&after));
        // The point is left of the centre: pushing moves the water right (+x), pulling left.
        let shift = (c1.x - c0.x) * sign;
        assert!(
            shift > 1e-3,
            "{action:?}: the centre of mass moved {:.2} mm along x, expected {} at least 1 mm",
            (c1.x - c0.x) * 1e3,
            if sign > 0.0 { "+" } else { "-" }
        );
        // Near the point, the water's mean distance from it grows (push) or shrinks (pull).
        let near = |f: &Fluid| {
            let d: Vec<f32> = f
                .particles
                .position
                .iter()
                .map(|x| x.distance(point))
                .filter(|&d| d < 0.2)
                .collect();
            d.iter().sum::<f32>() / d.len().max(1) as f32
        };
        assert!(
            (near(&after) - near(&before)) * sign > 0.0,
            "{action:?}: mean distance of the nearby water {:.4} → {:.4} m",
            near(&before),
            near(&after)
        );
    }
}

#[test]
fn stir_turns_the_water_about_the_vertical_in_its_sense() {
    let mut app = pool();
    let centre = Vec3::new(0.2, 0.05, 0.2);
    let (_, after) = hold(&mut app, ToolAction::Stir, centre, 30);
    // Angular momentum about the vertical through the point, per unit mass, against the
    // largest it could be at the water's rms speed and the tool's radius.
    let p = &after.particles;
    let (mut ly, mut v2) = (0.0f64, 0.0f64);
    for (x, v) in p.position.iter().zip(&p.velocity) {
        let r = *x - centre;
        // (r × v)·y: positive for a right-handed turn about +y.
        ly += (r.z * v.x - r.x * v.z) as f64;
        v2 += v.length_squared() as f64;
    }
    let n = p.len() as f64;
    let (ly, v_rms) = (ly / n, (v2 / n).sqrt());
    assert!(
        v_rms > 0.01,
        "the stir moved the water (rms {v_rms:.4} m/s)"
    );
    assert!(
        ly > 0.1 * v_rms * 0.15,
        "angular momentum about +y {ly:.5} m²/s per kg, not counter-clockwise from above \
         (rms speed {v_rms:.3} m/s)"
    );
}

#[test]
fn the_cursor_ray_meets_the_water_at_its_surface() {
    let mut app = pool();
    let world = app.world_mut();
    let states: Vec<&FluidState> = world.query::<&FluidState>().iter(world).collect();
    let top = states[0]
        .0
        .particles
        .position
        .iter()
        .filter(|x| (x.x - 0.2).abs() < 0.02 && (x.z - 0.2).abs() < 0.02)
        .map(|x| x.y)
        .fold(f32::MIN, f32::max);
    // Reach one spacing: a ray between four particle columns still meets the nearest.
    let hit = water_hit(
        states.iter().copied(),
        Vec3::new(0.2, 1.0, 0.2),
        -Vec3::Y,
        0.02,
    )
    .expect("a ray straight down into the pool hits it");
    assert!(
        hit.y >= top && hit.y <= top + 0.021 && (hit.x - 0.2).abs() < 1e-4,
        "hit {hit} against the highest particle under the cursor at y = {top}"
    );
    assert_eq!(
        water_hit(
            states.iter().copied(),
            Vec3::new(2.0, 1.0, 0.2),
            -Vec3::Y,
            0.02
        ),
        None,
        "a ray beside the pool misses"
    );
}

/// Pour and drain (issue 11): a tap fills a pool whose drain removes what reaches it; every
/// particle is accounted for (initial + emitted − drained), the report counts both, and the
/// run summary's JSON carries them.
#[test]
fn a_drain_removes_and_counts_what_a_tap_pours() {
    let text = "Scene(container: (min: (0, 0, 0), max: (0.3, 0.4, 0.3)),
           fluids: [(blocks: [(min: (0, 0, 0), max: (0.3, 0.04, 0.3))])],
           emitters: [(position: (0.08, 0.3, 0.15), speed: 1.5, radius: 0.03)],
           drains: [(position: (0.22, 0.0, 0.15), radius: 0.06, start: 0.2)])";
    let s = scene::load_str(text, "tap_and_drain.ron", &[]).expect("valid scene");
    let mut app = headless::app(&s, TICK).expect("app");
    app.update();
    let initial = 15 * 2 * 15;
    for _ in 0..60 {
        app.update();
    }
    let world = app.world_mut();
    let n = world.query::<&FluidState>().single(world).unwrap().0.len() as u64;
    let report = world.resource::<FluidReport>();
    assert!(report.emitted > 100, "the tap poured {}", report.emitted);
    assert!(report.drained > 20, "the drain took {}", report.drained);
    assert_eq!(
        n,
        initial + report.emitted - report.drained,
        "particles = initial {initial} + emitted {} − drained {}",
        report.emitted,
        report.drained
    );
    // The drain empties its sphere at each step: what is inside now entered during the last
    // step (a few particles), where the pool alone held dozens.
    let f = &world.query::<&FluidState>().single(world).unwrap().0;
    let inside = f
        .particles
        .position
        .iter()
        .filter(|x| x.distance(Vec3::new(0.22, 0.0, 0.15)) < 0.06)
        .count();
    assert!(
        inside <= 5,
        "{inside} particles inside the drain after its pass"
    );
    let summary = headless::run(
        &s,
        &headless::RunOptions {
            seconds: 0.5,
            ..Default::default()
        },
    )
    .expect("run");
    assert_eq!(
        summary.particles as u64,
        initial + summary.emitted - summary.drained
    );
    let json = summary.to_json();
    assert!(
        json.contains(&format!("\"drained\":{}", summary.drained)) && summary.drained > 0,
        "{json}"
    );
}

/// The pour and drain tools (issue 11): pouring at the cursor adds exactly what the report
/// counts as emitted, draining there removes what it counts as drained, and releasing either
/// leaves no emitter or drain behind.
#[test]
fn the_pour_and_drain_tools_add_and_remove_what_they_count() {
    let mut app = pool();
    let n0 = fluid(&mut app).len() as u64;
    let point = Vec3::new(0.2, 0.1, 0.2);
    let (_, poured) = hold(&mut app, ToolAction::Pour, point, 30);
    let report = app.world().resource::<FluidReport>().clone();
    assert!(
        report.emitted > 50,
        "30 ticks of pouring added {}",
        report.emitted
    );
    assert_eq!(
        poured.len() as u64,
        n0 + report.emitted,
        "particles = initial + poured"
    );
    let (_, drained) = hold(&mut app, ToolAction::Drain, Vec3::new(0.1, 0.05, 0.1), 20);
    let report = app.world().resource::<FluidReport>().clone();
    assert!(
        report.drained > 20,
        "20 ticks of draining removed {}",
        report.drained
    );
    assert_eq!(
        drained.len() as u64,
        n0 + report.emitted - report.drained,
        "particles = initial + poured − drained"
    );
    let world = app.world_mut();
    let flows = world.query::<&FluidEmitter>().iter(world).count()
        + world.query::<&FluidDrain>().iter(world).count();
    assert_eq!(flows, 0, "released tools leave no emitter or drain");
}

/// The throw tool (issue 11): the chosen object leaves with the chosen velocity towards the
/// point and enters the water; a heavy one sinks to the floor, a light one floats.
#[test]
fn a_throw_spawns_the_chosen_body_at_the_chosen_velocity_and_it_enters_the_water() {
    use bevy_rapier3d::prelude::Velocity;
    use tidepool::plugin::tools::{ThrowShape, Throwable, throw};
    let mut app = pool();
    let (from, toward) = (Vec3::new(0.1, 0.25, 0.2), Vec3::new(0.3, 0.05, 0.2));
    let mut thrown = Vec::new();
    for (shape, density) in [
        (ThrowShape::Box, Throwable::HEAVY),
        (ThrowShape::Capsule, Throwable::LIGHT),
    ] {
        let what = Throwable {
            shape,
            size: 0.06,
            density,
            speed: 2.0,
        };
        let world = app.world_mut();
        let e = throw(&mut world.commands(), &what, from, toward);
        world.flush();
        thrown.push((shape, density, e));
    }
    app.update();
    let dir = (toward - from).normalize();
    for &(shape, _, e) in &thrown {
        let v = app
            .world()
            .get::<Velocity>(e)
            .expect("a rapier body")
            .linear;
        // One tick of gravity on top of the launch velocity.
        assert!(
            (v - dir * 2.0).length() < 9.81 * 2.0 * TICK as f32 + 0.05,
            "{shape:?} left at {v}, thrown at {}",
            dir * 2.0
        );
    }
    for _ in 0..120 {
        app.update();
    }
    for &(shape, density, e) in &thrown {
        let y = app.world().get::<Transform>(e).unwrap().translation.y;
        if density > 1000.0 {
            assert!(
                y < 0.06,
                "the heavy {shape:?} should lie on the floor, centre at {y} m"
            );
        } else {
            assert!(
                y < 0.12 && y > 0.06,
                "the light {shape:?} should float at the surface (0.1 m), centre at {y} m"
            );
        }
    }
}
