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

/// The one fluid of a headless app (the plugin tests share it).
pub fn fluid(app: &mut App) -> Fluid {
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

/// The grab tool (issue 11): a spring through rapier lifts a floating body out of the water,
/// holds it at the target while held, and lets it fall back in when released.
#[test]
fn grab_lifts_a_body_out_of_the_water_and_drops_it_back() {
    use tidepool::plugin::tools::{Grab, ThrowShape, Throwable, throw};
    let mut app = pool();
    app.init_resource::<Grab>();
    let what = Throwable {
        shape: ThrowShape::Box,
        size: 0.06,
        density: 600.0,
        speed: 0.0,
    };
    let world = app.world_mut();
    let e = throw(
        &mut world.commands(),
        &what,
        Vec3::new(0.2, 0.14, 0.2),
        Vec3::new(0.2, 0.0, 0.2),
    );
    world.flush();
    for _ in 0..90 {
        app.update();
    }
    let y = |app: &App| app.world().get::<Transform>(e).unwrap().translation.y;
    let floating = y(&app);
    assert!(
        (0.07..0.12).contains(&floating),
        "the 600 kg/m³ box floats at the 0.1 m surface, centre at {floating} m"
    );
    // Held by its centre 12 cm above the water for 1.5 s.
    let target = Vec3::new(0.2, 0.22, 0.2);
    *app.world_mut().resource_mut::<Grab>() = Grab {
        body: Some(e),
        anchor: Vec3::ZERO,
        target,
        ..Default::default()
    };
    for _ in 0..90 {
        app.update();
    }
    let held = app.world().get::<Transform>(e).unwrap().translation;
    assert!(
        (held - target).length() < 0.02,
        "held at {held}, the target is {target}: more than 2 cm off"
    );
    assert!(
        held.y - 0.5 * what.size > 0.11,
        "the box's bottom ({} m) should be out of the water (surface 0.1 m)",
        held.y - 0.5 * what.size
    );
    app.world_mut().resource_mut::<Grab>().body = None;
    for _ in 0..120 {
        app.update();
    }
    let back = y(&app);
    assert!(
        (0.06..0.13).contains(&back),
        "dropped, it should float again near the surface, centre at {back} m"
    );
    let f = fluid(&mut app);
    assert!(
        f.particles.position.iter().all(|p| p.is_finite()),
        "the splash left non-finite particles"
    );
}

/// Soak (issue 11): 10 000 scripted tool actions, drawn from a fixed pseudo-random sequence,
/// over a minute of simulated time on the default scene (the pool): push, pull, stir, pour,
/// drain, grab, throw, pause and single steps. Nothing panics, no particle becomes
/// non-finite or leaves the container, and every particle is accounted for: the count is the
/// initial one plus what was poured minus what was drained.
#[test]
fn soak_ten_thousand_tool_actions_on_the_pool_lose_nothing() {
    use tidepool::plugin::tools::{Grab, ThrowShape, Throwable, throw};
    use tidepool::plugin::{FluidClock, FluidReport, SceneBody};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/pool.ron");
    let s = scene::load_file(&path, &[]).expect("the pool loads");
    // A minute of simulated time: at the pool's smallest budget (the capsule holds it at
    // 3.2 cm spacing, about 1 700 particles).
    let s = scene::budget::at_particles(&s, 800).scene;
    let (lo, hi) = (
        Vec3::from_array(s.container.min),
        Vec3::from_array(s.container.max),
    );
    let mut app = headless::app(&s, TICK).expect("app");
    app.init_resource::<FluidTool>().init_resource::<Grab>();
    app.update();
    let n0 = fluid(&mut app).len() as i64;
    // xorshift64*: the same sequence every run.
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut next = move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        state.wrapping_mul(0x2545_F491_4F6C_DD1D)
    };
    // Three actions a tick until all are done, ticks until a minute is simulated (a pause
    // lasts at most five ticks).
    let actions = 10_000_usize;
    let (mut done, mut throws, mut paused_ticks, mut paused_run) = (0, 0, 0, 0);
    let mut tick = 0;
    while done < actions || app.world().resource::<FluidReport>().time < 60.0 {
        tick += 1;
        assert!(tick < 10_000, "the minute never ended");
        for _ in 0..3.min(actions - done) {
            done += 1;
            let r = next();
            let unit = |k: u32| ((r >> (8 * k)) & 0xff) as f32 / 255.0;
            let point = lo + (hi - lo) * Vec3::new(unit(1), 0.3 * unit(2), unit(3));
            let world = app.world_mut();
            match r % 16 {
                0..=2 => {
                    *world.resource_mut::<FluidTool>() = FluidTool {
                        action: [ToolAction::Push, ToolAction::Pull, ToolAction::Stir]
                            [(r % 3) as usize],
                        held: true,
                        point,
                        radius: 0.05 + 0.15 * unit(4),
                        strength: 10.0 + 190.0 * unit(5),
                    }
                }
                3 | 4 | 6 => {
                    *world.resource_mut::<FluidTool>() = FluidTool {
                        action: ToolAction::Pour,
                        held: true,
                        // The nozzle above the water, 2 cm under the lid.
                        point: point.with_y(hi.y - tidepool::plugin::tools::POUR_HEIGHT - 0.02),
                        radius: 0.03 + 0.05 * unit(4),
                        strength: 40.0,
                    }
                }
                5 | 7 => {
                    *world.resource_mut::<FluidTool>() = FluidTool {
                        action: ToolAction::Drain,
                        held: true,
                        point,
                        radius: 0.03 + 0.05 * unit(4),
                        strength: 40.0,
                    }
                }
                8..=10 => world.resource_mut::<FluidTool>().held = false,
                11 => {
                    let bodies: Vec<Entity> = world
                        .query_filtered::<Entity, With<SceneBody>>()
                        .iter(world)
                        .collect();
                    let mut g = world.resource_mut::<Grab>();
                    g.body = bodies
                        .get((r >> 40) as usize % bodies.len().max(1))
                        .copied();
                    g.target = point + Vec3::Y * 0.2;
                }
                12 => world.resource_mut::<Grab>().body = None,
                13 if throws < 12 => {
                    throws += 1;
                    let what = Throwable {
                        shape: [ThrowShape::Ball, ThrowShape::Box, ThrowShape::Capsule]
                            [(r >> 20) as usize % 3],
                        size: 0.04 + 0.06 * unit(4),
                        density: 200.0 + 3000.0 * unit(5),
                        speed: 8.0 * unit(6),
                    };
                    let from = (point + Vec3::Y * 0.2).min(hi - Vec3::splat(0.06));
                    throw(&mut world.commands(), &what, from, point);
                    world.flush();
                }
                14 => {
                    let mut c = world.resource_mut::<FluidClock>();
                    c.paused = !c.paused;
                }
                _ => world.resource_mut::<FluidClock>().step_once = true,
            }
        }
        if app.world().resource::<FluidClock>().paused {
            paused_ticks += 1;
            paused_run += 1;
            if paused_run > 5 {
                app.world_mut().resource_mut::<FluidClock>().paused = false;
                paused_run = 0;
            }
        }
        app.update();
        if tick % 60 == 59 {
            let f = fluid(&mut app);
            let report = app.world().resource::<FluidReport>().clone();
            let expect = n0 + report.emitted as i64 - report.drained as i64;
            assert_eq!(
                f.len() as i64,
                expect,
                "tick {tick}: {} particles, but {n0} + {} poured − {} drained = {expect}",
                f.len(),
                report.emitted,
                report.drained
            );
            for p in &f.particles.position {
                assert!(p.is_finite(), "tick {tick}: a particle is not finite");
                assert!(
                    p.cmpge(lo - 1e-4).all() && p.cmple(hi + 1e-4).all(),
                    "tick {tick}: particle {p} outside the container"
                );
            }
            assert_eq!(report.nan_count, 0, "tick {tick}: non-finite particles");
        }
    }
    assert_eq!(done, actions, "every action was taken");
    let report = app.world().resource::<FluidReport>().clone();
    assert!(
        report.emitted > 0 && report.drained > 0 && throws > 0 && paused_ticks > 0,
        "the script poured {}, drained {}, threw {throws}, paused {paused_ticks} ticks",
        report.emitted,
        report.drained
    );
    eprintln!(
        "soak: {tick} ticks, {:.1} s, {} particles ({n0} + {} poured − {} drained), {throws} \
         throws, {paused_ticks} paused ticks",
        report.time,
        fluid(&mut app).len(),
        report.emitted,
        report.drained
    );
}

/// The boat scene (issue 11): the hull floats with its crates aboard, upright and with dry
/// freeboard; heavy boxes thrown onto one side capsize it (its deck tilts past 60°) or swamp
/// it (its rim goes under).
#[test]
fn the_boat_floats_upright_and_capsizes_when_loaded_on_one_side() {
    use tidepool::plugin::SceneBody;
    use tidepool::plugin::tools::{ThrowShape, Throwable, throw};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/boat.ron");
    let s = scene::load_file(&path, &[]).expect("the boat loads");
    let spacing = scene::fluid_spacing(&s, 0);
    let mut app = headless::app(&s, TICK).expect("app");
    for _ in 0..120 {
        app.update();
    }
    let boat = {
        let world = app.world_mut();
        world
            .query::<(Entity, &SceneBody)>()
            .iter(world)
            .find(|(_, b)| b.name == "boat")
            .map(|(e, _)| e)
            .expect("a body named boat")
    };
    let pose = |app: &App| *app.world().get::<Transform>(boat).unwrap();
    let surface = |app: &mut App| {
        // The water's level: the mean height of the top layer's particles away from the boat.
        let f = fluid(app);
        let x = pose(app).translation.x;
        let mut ys: Vec<f32> = f
            .particles
            .position
            .iter()
            .filter(|p| (p.x - x).abs() > 0.2)
            .map(|p| p.y)
            .collect();
        ys.sort_by(f32::total_cmp);
        let top = &ys[ys.len() * 9 / 10..];
        top.iter().sum::<f32>() / top.len() as f32 + 0.5 * spacing
    };
    let (t, level) = (pose(&app), surface(&mut app));
    let rim = t.translation.y + 0.04; // inner half height 0.04 above the centre
    let tilt = |t: &Transform| (t.rotation * Vec3::Y).angle_between(Vec3::Y).to_degrees();
    assert!(
        tilt(&t) < 15.0,
        "afloat, the boat lists {:.0}° (more than 15°)",
        tilt(&t)
    );
    assert!(
        rim - level > 0.02,
        "the rim ({rim:.3} m) should be 2 cm or more above the water ({level:.3} m)"
    );
    assert!(
        t.translation.y - 0.052 < level,
        "the hull's bottom ({:.3} m) should be in the water ({level:.3} m)",
        t.translation.y - 0.052
    );
    // Four 5 cm stones of 3000 kg/m³ (0.375 kg each; the boat is 0.6 kg) dropped into its
    // empty −x half (its crates ride at +x), inside the hull: a stone dropped onto the rim
    // or onto a crate may fall either way, and the outcome would hang on rounding.
    for k in 0..4 {
        let what = Throwable {
            shape: ThrowShape::Box,
            size: 0.05,
            density: 3000.0,
            speed: 0.5,
        };
        let side = t.translation + t.rotation * Vec3::new(-0.06, 0.0, -0.04 + 0.03 * k as f32);
        let world = app.world_mut();
        throw(&mut world.commands(), &what, side + Vec3::Y * 0.12, side);
        world.flush();
        for _ in 0..10 {
            app.update();
        }
    }
    for _ in 0..180 {
        app.update();
    }
    let (t2, level2) = (pose(&app), surface(&mut app));
    // The lowest corner of the rim (the hull's outer top corners): under the water, the
    // water pours in.
    let rim2 = [-1.0, 1.0]
        .into_iter()
        .flat_map(|x| [-1.0, 1.0].map(|z| Vec3::new(0.112 * x, 0.04, 0.072 * z)))
        .map(|c| (t2.translation + t2.rotation * c).y)
        .fold(f32::INFINITY, f32::min);
    eprintln!(
        "boat: afloat tilt {:.1}°, rim {rim:.3} m, water {level:.3} m; loaded tilt {:.1}°, \
         lowest rim corner {rim2:.3} m, water {level2:.3} m",
        tilt(&t),
        tilt(&t2)
    );
    assert!(
        tilt(&t2) > 60.0 || rim2 < level2,
        "loaded on one side the boat should capsize or swamp: tilt {:.0}°, lowest rim corner \
         {rim2:.3} m, water {level2:.3} m",
        tilt(&t2)
    );
}
