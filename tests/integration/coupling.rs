//! Two-way coupling with rapier bodies in the headless app (the game's plugins): Archimedes,
//! a body on the floor, a fast ball, opt-outs.

use crate::rigid::{cube_corners, submerged_fraction, water_level};
use crate::tools::fluid;
use bevy::prelude::*;
use tidepool::headless;
use tidepool::plugin::FluidClock;
use tidepool::plugin::prelude::*;
use tidepool::scene;
use tidepool::sph::BodyMotion;

const TICK: f64 = 1.0 / 60.0;

/// A 60 × 60 cm pool 36 cm deep with `bodies` (RON), as a headless app.
fn pool(bodies: &str, extra: &[&str]) -> App {
    let text = format!(
        "Scene(container: (min: (0, 0, 0), max: (0.6, 0.72, 0.6)),
           fluids: [(blocks: [(min: (0, 0, 0), max: (0.6, 0.36, 0.6))])],
           bodies: [{bodies}])"
    );
    let overrides: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
    let s = scene::load_str(&text, "pool.ron", &overrides).expect("valid scene");
    headless::app(&s, TICK).expect("app")
}

fn body(app: &mut App, name: &str) -> (Transform, Vec3) {
    let world = app.world_mut();
    let mut q = world.query::<(&SceneBody, &Transform, &bevy_rapier3d::prelude::Velocity)>();
    let (_, t, v) = q
        .iter(world)
        .find(|(b, _, _)| b.name == name)
        .expect("the body");
    (*t, v.linear)
}

/// The submerged fraction of a 20 cm cube of `density` released a quarter submerged,
/// averaged over the last 0.5 s of 3 s.
fn floating_fraction(density: f32) -> f32 {
    let mut app = pool(
        &format!(
            "(name: \"cube\", shape: Cuboid(half_extents: (0.1, 0.1, 0.1)), density: {density},
              position: (0.3, 0.41, 0.3))"
        ),
        &[],
    );
    let ticks = (3.0 / TICK).round() as usize;
    let (mut sum, mut n) = (0.0, 0);
    for k in 0..ticks {
        app.update();
        if k >= ticks - (0.5 / TICK) as usize {
            let (t, _) = body(&mut app, "cube");
            let f = fluid(&mut app);
            let level = water_level(&f, t.translation, 0.2);
            let motion = BodyMotion::at_rest(t.translation, t.rotation);
            sum += submerged_fraction(Vec3::splat(0.1), &motion, level);
            n += 1;
        }
    }
    sum / n as f32
}

#[test]
fn a_cube_of_density_500_floats_half_submerged() {
    let f = floating_fraction(500.0);
    assert!(
        (f - 0.5).abs() < 0.05,
        "ρ = 500 kg/m³: submerged fraction {f:.3}, Archimedes 0.50 ± 0.05"
    );
}

#[test]
fn a_cube_of_density_250_floats_a_quarter_submerged() {
    let f = floating_fraction(250.0);
    assert!(
        (f - 0.25).abs() < 0.05,
        "ρ = 250 kg/m³: submerged fraction {f:.3}, Archimedes 0.25 ± 0.05"
    );
}

#[test]
fn a_cube_of_density_2000_sinks_and_rests_on_the_floor() {
    let mut app = pool(
        "(name: \"cube\", shape: Cuboid(half_extents: (0.1, 0.1, 0.1)), density: 2000,
          position: (0.3, 0.3, 0.3))",
        &[],
    );
    for _ in 0..(2.5 / TICK) as usize {
        app.update();
    }
    let mut lowest_seen = f32::INFINITY;
    let mut max_speed = 0.0_f32;
    for _ in 0..(0.5 / TICK) as usize {
        app.update();
        let (t, v) = body(&mut app, "cube");
        let lowest = cube_corners()
            .iter()
            .map(|u| (t.translation + t.rotation * (*u * 0.1)).y)
            .fold(f32::INFINITY, f32::min);
        lowest_seen = lowest_seen.min(lowest);
        max_speed = max_speed.max(v.length());
        assert!(
            lowest < 0.01,
            "the cube's lowest corner is {lowest:.4} m above the floor: it does not rest on it"
        );
    }
    assert!(
        lowest_seen > -0.005,
        "the cube was pushed {:.4} m into the floor",
        -lowest_seen
    );
    assert!(
        max_speed < 0.05,
        "the sunk cube still moves at {max_speed:.3} m/s"
    );
}

#[test]
fn a_ball_thrown_at_20_m_per_s_leaves_no_particle_inside_or_outside() {
    let mut app = pool(
        "(name: \"ball\", shape: Ball(radius: 0.05), density: 2000,
          position: (0.1, 0.55, 0.3), linear_velocity: (8, -18, 0))",
        &[],
    );
    let n0 = fluid(&mut app).len();
    let mut max_speed = 0.0_f32;
    for k in 0..(1.0 / TICK) as usize {
        app.update();
        let (_, v) = body(&mut app, "ball");
        max_speed = max_speed.max(v.length());
        // The pose the fluid saw last (rapier may since have bounced the ball off the floor).
        let world = app.world_mut();
        let seen = world
            .query::<(&SceneBody, &FluidBoundary)>()
            .iter(world)
            .find(|(b, _)| b.name == "ball")
            .map(|(_, fb)| fb.motion);
        let Some(seen) = seen else { continue };
        let f = fluid(&mut app);
        assert_eq!(f.len(), n0, "tick {k}: particle count changed");
        let container =
            tidepool::sph::BoxContainer::new(Vec3::ZERO, Vec3::new(0.6, 0.72, 0.6), 0.0).unwrap();
        for p in &f.particles.position {
            assert!(p.is_finite(), "tick {k}: a particle position is not finite");
            assert!(
                container.contains(*p),
                "tick {k}: particle {p} outside the container"
            );
            // That pose is one fluid step (1 ms) past the one of the last step.
            let d = (*p - seen.translation).length();
            let slack = seen.linear_velocity.length() * 0.001 + 1e-3;
            assert!(
                d > 0.05 - slack,
                "tick {k}: particle {p} inside the ball at {}",
                seen.translation
            );
        }
    }
    assert!(
        max_speed < 25.0,
        "the ball reached {max_speed:.1} m/s: the fluid pushed energy into it"
    );
}

#[test]
fn a_collider_marked_no_fluid_contact_is_not_a_boundary() {
    let mut app = pool(
        "(name: \"cube\", shape: Cuboid(half_extents: (0.1, 0.1, 0.1)), density: 500,
          position: (0.3, 0.41, 0.3))",
        &[],
    );
    for _ in 0..3 {
        app.update();
    }
    let world = app.world_mut();
    let coupled = world
        .query::<(&SceneBody, &FluidBoundary)>()
        .iter(world)
        .count();
    assert_eq!(
        coupled, 1,
        "the cube is a boundary, the container walls are not"
    );
    let e = world
        .query_filtered::<Entity, With<SceneBody>>()
        .single(world)
        .unwrap();
    world
        .entity_mut(e)
        .insert(NoFluidContact)
        .remove::<FluidBoundary>();
    // Without the cube's support the water level falls back: the cube sinks through the fluid
    // under gravity until rapier's floor stops it.
    for _ in 0..60 {
        app.update();
    }
    let (t, _) = body(&mut app, "cube");
    assert!(
        t.translation.y < 0.2,
        "an opted-out cube of density 500 still floats at y = {:.3}",
        t.translation.y
    );
}

/// Whether `p` lies inside `shape`'s material deeper than 0.1 mm (on the surface is outside:
/// the safety net puts particles there).
fn deep_inside(shape: &tidepool::sph::Shape, p: Vec3) -> bool {
    let e = 1e-4;
    let axes = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let diagonals = cube_corners().map(Vec3::normalize);
    shape.contains(p)
        && axes
            .into_iter()
            .chain(diagonals)
            .all(|o| shape.contains(p + o * e))
}

/// The motion the fluid last saw of the body `name`.
fn seen(app: &mut App, name: &str) -> Option<BodyMotion> {
    let world = app.world_mut();
    world
        .query::<(&SceneBody, &FluidBoundary)>()
        .iter(world)
        .find(|(b, _)| b.name == name)
        .map(|(_, fb)| fb.motion)
}

#[test]
fn a_ball_thrown_at_20_m_per_s_into_a_sealed_mesh_tank_leaks_nothing() {
    // A tank of 5 mm walls (a triangle-mesh collider) holding water at 1 cm spacing, and a
    // 7800 kg/m³ ball thrown in at 20 m/s; 2 s.
    let text = "Scene(container: (min: (0, 0, 0), max: (0.4, 0.4, 0.4)),
        solver: (spacing: 0.01),
        fluids: [(blocks: [(min: (0.05, 0.05, 0.05), max: (0.35, 0.15, 0.35))])],
        bodies: [
          (name: \"tank\", shape: HollowBox(inner_half_extents: (0.15, 0.15, 0.15), wall: 0.005),
           fixed: true, position: (0.2, 0.2, 0.2)),
          (name: \"ball\", shape: Ball(radius: 0.03), density: 7800,
           position: (0.12, 0.3, 0.2), linear_velocity: (10, -17.32, 0)),
        ])";
    let s = scene::load_str(text, "tank.ron", &[]).unwrap();
    let tank = s.bodies[0].shape.to_shape().unwrap();
    let mut app = headless::app(&s, TICK).unwrap();
    let n0 = fluid(&mut app).len();
    assert!(n0 > 8000, "{n0} particles");
    let centre = Vec3::splat(0.2);
    let mut max_speed = 0.0_f32;
    for k in 0..(2.0 / TICK) as usize {
        app.update();
        let (_, v) = body(&mut app, "ball");
        max_speed = max_speed.max(v.length());
        let ball = seen(&mut app, "ball");
        let f = fluid(&mut app);
        assert_eq!(f.len(), n0, "tick {k}: particle count changed");
        for p in &f.particles.position {
            assert!(p.is_finite(), "tick {k}: a particle is not finite");
            assert!(
                !deep_inside(&tank, *p - centre),
                "tick {k}: particle {p} inside the tank's wall"
            );
            assert!(
                ((*p - centre).abs() - Vec3::splat(0.15)).max_element() <= 1e-4,
                "tick {k}: particle {p} outside the tank"
            );
            if let Some(b) = ball {
                let slack = b.linear_velocity.length() * 0.0005 + 1e-3;
                assert!(
                    (*p - b.translation).length() > 0.03 - slack,
                    "tick {k}: particle {p} inside the ball at {}",
                    b.translation
                );
            }
        }
    }
    let (t, _) = body(&mut app, "ball");
    assert!(
        ((t.translation - centre).abs() - Vec3::splat(0.15 - 0.03)).max_element() < 2e-3,
        "the ball left the tank: {}",
        t.translation
    );
    assert!(max_speed < 21.0, "the ball sped up to {max_speed:.1} m/s");
}

#[test]
fn water_rests_in_a_glass_with_walls_half_a_spacing_thick() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/validation/glass.ron");
    let s = scene::load_file(&path, &[]).unwrap();
    let glass_body = s.bodies.iter().find(|b| b.name == "glass").unwrap();
    let glass = glass_body.shape.to_shape().unwrap();
    let centre = Vec3::from_array(glass_body.position);
    let tidepool::scene::ShapeSpec::Glass {
        radius,
        height,
        wall,
    } = glass_body.shape
    else {
        panic!("the glass is a Glass");
    };
    let mut app = headless::app(&s, TICK).unwrap();
    let n0 = fluid(&mut app).len();
    for k in 0..(1.5 / TICK) as usize {
        app.update();
        let f = fluid(&mut app);
        assert_eq!(f.len(), n0);
        for p in &f.particles.position {
            let l = *p - centre;
            assert!(
                !deep_inside(&glass, l),
                "tick {k}: particle {p} inside the glass's wall"
            );
            let rho = (l.x * l.x + l.z * l.z).sqrt();
            assert!(
                rho < radius - wall + 1e-4 && l.y > -0.5 * height + wall - 1e-4,
                "tick {k}: particle {p} outside the glass's cavity"
            );
        }
    }
    let f = fluid(&mut app);
    let v_rms = (f
        .particles
        .velocity
        .iter()
        .map(|v| v.length_squared())
        .sum::<f32>()
        / f.len() as f32)
        .sqrt();
    assert!(
        v_rms < 0.05,
        "the water in the glass still moves: rms {v_rms:.3} m/s"
    );
}

#[test]
fn very_light_and_very_heavy_balls_thrown_fast_stay_bounded() {
    for density in [50.0, 10000.0] {
        let mut app = pool(
            &format!(
                "(name: \"ball\", shape: Ball(radius: 0.05), density: {density},
                  position: (0.1, 0.55, 0.3), linear_velocity: (8, -18.3, 0))"
            ),
            &[],
        );
        let n0 = fluid(&mut app).len();
        let mut max_speed = 0.0_f32;
        let mut max_particle = 0.0_f32;
        for _ in 0..(0.6 / TICK) as usize {
            app.update();
            let (t, v) = body(&mut app, "ball");
            assert!(
                t.translation.is_finite() && v.is_finite(),
                "ρ = {density}: NaN body"
            );
            max_speed = max_speed.max(v.length());
            let f = fluid(&mut app);
            assert_eq!(f.len(), n0);
            for u in &f.particles.velocity {
                assert!(u.is_finite(), "ρ = {density}: NaN particle velocity");
                max_particle = max_particle.max(u.length());
            }
        }
        assert!(
            max_speed < 21.0,
            "ρ = {density} kg/m³: the ball reached {max_speed:.1} m/s (thrown at 20)"
        );
        assert!(
            max_particle < 40.0,
            "ρ = {density} kg/m³: particles reached {max_particle:.1} m/s"
        );
    }
}

#[test]
fn a_body_of_a_hundred_thousand_times_the_waters_mass_sinks_to_the_floor_and_loses_nothing() {
    // The pool's water is 0.6 × 0.36 × 0.6 m³ ≈ 129 kg; the ball weighs 10⁵ times that.
    let water_mass = 0.6 * 0.36 * 0.6 * 998.29_f64;
    let radius = 0.05_f64;
    let density = 1e5 * water_mass / (4.0 / 3.0 * std::f64::consts::PI * radius.powi(3));
    let mut app = pool(
        &format!(
            "(name: \"ball\", shape: Ball(radius: {radius}), density: {density:.6e},
              position: (0.3, 0.5, 0.3))"
        ),
        &[],
    );
    let n0 = fluid(&mut app).len();
    let mut max_particle = 0.0_f32;
    for _ in 0..(0.6 / TICK) as usize {
        app.update();
        let (t, v) = body(&mut app, "ball");
        assert!(t.translation.is_finite() && v.is_finite(), "NaN body");
        let f = fluid(&mut app);
        assert_eq!(f.len(), n0, "particles lost");
        for (x, u) in f.particles.position.iter().zip(&f.particles.velocity) {
            assert!(x.is_finite() && u.is_finite(), "NaN particle");
            assert!(
                x.cmpge(Vec3::ZERO).all() && x.cmple(Vec3::new(0.6, 0.72, 0.6)).all(),
                "a particle left the container: {x}"
            );
            max_particle = max_particle.max(u.length());
        }
    }
    let (t, _) = body(&mut app, "ball");
    assert!(
        t.translation.y < (radius + 0.02) as f32,
        "the ball of 10⁵ × the water's mass did not reach the floor: centre at y = {:.3} m",
        t.translation.y
    );
    // Free fall from 0.5 m reaches 3 m/s; the water it displaces may splash several times
    // faster, not without bound.
    assert!(
        max_particle < 40.0,
        "particles reached {max_particle:.1} m/s under the falling ball"
    );
}

#[test]
fn far_bodies_and_colliders_filtering_out_the_fluid_group_cost_the_fluid_nothing() {
    use bevy_rapier3d::prelude::{CollisionGroups, Group};
    use tidepool::plugin::FLUID_GROUP;
    // A fixed block 20 cm above the water, and a floating cube.
    let mut app = pool(
        "(name: \"shelf\", shape: Cuboid(half_extents: (0.1, 0.02, 0.1)), fixed: true,
          position: (0.3, 0.62, 0.3)),
         (name: \"cube\", shape: Cuboid(half_extents: (0.05, 0.05, 0.05)), density: 500,
          position: (0.3, 0.38, 0.3))",
        &[],
    );
    for _ in 0..3 {
        app.update();
    }
    let in_solver = |app: &mut App| -> usize {
        let world = app.world_mut();
        world
            .query::<&FluidWorkspace>()
            .single(world)
            .unwrap()
            .0
            .bodies()
            .len()
    };
    assert_eq!(in_solver(&mut app), 1, "only the cube is near the water");
    // The cube's collision groups leave the fluid's group out: it stops being a boundary.
    let world = app.world_mut();
    let cube = world
        .query::<(Entity, &SceneBody)>()
        .iter(world)
        .find(|(_, b)| b.name == "cube")
        .unwrap()
        .0;
    world
        .entity_mut(cube)
        .insert(CollisionGroups::new(Group::ALL, Group::ALL ^ FLUID_GROUP));
    for _ in 0..2 {
        app.update();
    }
    assert_eq!(
        in_solver(&mut app),
        0,
        "the filtered cube is still a boundary"
    );
    let world = app.world_mut();
    assert!(
        world.get::<FluidBoundary>(cube).is_none(),
        "the filtered cube kept its FluidBoundary"
    );
}

#[test]
fn every_supported_collider_shape_becomes_a_boundary_of_the_right_size() {
    use bevy_rapier3d::prelude::Collider;
    use tidepool::plugin::shape_of;
    use tidepool::sph::Shape;
    let hull = Collider::convex_hull(&[
        Vec3::ZERO,
        Vec3::X * 0.2,
        Vec3::Y * 0.2,
        Vec3::Z * 0.2,
        Vec3::splat(0.05),
    ])
    .expect("a hull");
    let mesh = Collider::trimesh(
        vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
    .expect("a mesh");
    let cases = [
        (Collider::ball(0.1), 4.0 * std::f32::consts::PI * 0.01),
        (Collider::cuboid(0.1, 0.2, 0.3), 8.0 * (0.02 + 0.06 + 0.03)),
        (
            Collider::capsule_y(0.1, 0.05),
            4.0 * std::f32::consts::PI * (0.0025 + 0.005),
        ),
        (
            Collider::cylinder(0.1, 0.05),
            2.0 * std::f32::consts::PI * (0.0025 + 0.01),
        ),
        // The tetrahedron of the hull: three right triangles and one equilateral.
        (hull, 3.0 * 0.02 + 3f32.sqrt() / 4.0 * 0.08),
        (mesh, 1.5 + 3f32.sqrt() / 2.0),
    ];
    for (collider, area) in cases {
        let shape = shape_of(&collider).expect("supported");
        let got = shape.area();
        assert!(
            (got / area - 1.0).abs() < 1e-3,
            "{shape:?}: area {got}, expected {area}"
        );
        if let Shape::TriMesh { .. } = shape {
            assert!(
                shape.contains(Vec3::splat(0.04)),
                "a mesh contains its inside"
            );
        }
    }
    let e = shape_of(&Collider::cone(0.1, 0.1)).unwrap_err();
    assert!(e.contains("not a fluid boundary"), "{e}");
}

#[test]
fn a_kinematic_paddle_pushes_the_water_it_moves_through() {
    use bevy_rapier3d::prelude::{Collider, RigidBody, Velocity};
    // Two identical runs (the plugin is deterministic), one with a paddle moving at 0.5 m/s
    // through the water from t = 0.5 s. The water's total momentum is no measure (the tank's
    // walls take and give it); the water beside the paddle is.
    let mut runs = Vec::new();
    let mut paddle_x = 0.0;
    for paddle in [false, true] {
        let mut app = pool("", &["solver.models.surface_tension=false"]);
        for _ in 0..30 {
            app.update();
        }
        if paddle {
            app.world_mut().spawn((
                RigidBody::KinematicVelocityBased,
                Collider::cuboid(0.01, 0.1, 0.1),
                Velocity::linear(Vec3::X * 0.5),
                Transform::from_xyz(0.1, 0.3, 0.3),
            ));
        }
        for _ in 0..10 {
            app.update();
        }
        if paddle {
            let world = app.world_mut();
            paddle_x = world
                .query_filtered::<&Transform, With<FluidBoundary>>()
                .single(world)
                .unwrap()
                .translation
                .x;
        }
        runs.push(fluid(&mut app));
    }
    // Mean x velocity of the water within 6 cm of the paddle's plane, beside its face.
    let near = |f: &tidepool::sph::Fluid| -> f32 {
        let (sum, n) = f
            .particles
            .position
            .iter()
            .zip(&f.particles.velocity)
            .filter(|(p, _)| (p.x - paddle_x).abs() < 0.06 && (p.z - 0.3).abs() < 0.1 && p.y > 0.2)
            .fold((0.0, 0), |(s, n), (_, v)| (s + v.x, n + 1));
        sum / n.max(1) as f32
    };
    let (without, with) = (near(&runs[0]), near(&runs[1]));
    assert!(
        with - without > 0.1,
        "water beside a paddle moving at 0.5 m/s moves at {with:.3} m/s (without it: {without:.3})"
    );
}

/// A small pool (1350 particles) with a ball falling into it, as a headless app.
fn small_pool() -> App {
    let text = "Scene(container: (min: (0, 0, 0), max: (0.3, 0.4, 0.3)),
           fluids: [(blocks: [(min: (0, 0, 0), max: (0.3, 0.12, 0.3))])],
           bodies: [(name: \"ball\", shape: Ball(radius: 0.04), density: 700,
                     position: (0.15, 0.3, 0.15))])";
    let s = scene::load_str(text, "small_pool.ron", &[]).expect("valid scene");
    headless::app(&s, TICK).expect("app")
}

/// Pause freezes everything (issue 11): rapier's bodies as well as the water, bit for bit over
/// 100 paused ticks; a single step then advances both by exactly one tick.
#[test]
fn pause_freezes_bodies_and_water_and_a_single_step_advances_one_tick() {
    let mut app = small_pool();
    // 8 ticks: the ball has fallen 9 cm, still above the water.
    for _ in 0..8 {
        app.update();
    }
    let (t0, v0) = body(&mut app, "ball");
    assert!(
        v0.length() > 0.5,
        "the ball should be falling when paused (v = {v0}), or the test proves nothing"
    );
    app.world_mut().resource_mut::<FluidClock>().paused = true;
    app.update();
    let frozen = (
        body(&mut app, "ball"),
        fluid(&mut app).particles.position.clone(),
    );
    let time = app.world().resource::<FluidClock>().time;
    for _ in 0..100 {
        app.update();
    }
    let (t1, v1) = body(&mut app, "ball");
    assert_eq!(
        (t1.translation, t1.rotation, v1),
        (frozen.0.0.translation, frozen.0.0.rotation, frozen.0.1),
        "the ball moved while paused"
    );
    let positions = fluid(&mut app).particles.position;
    let moved = positions
        .iter()
        .zip(&frozen.1)
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(moved, 0, "{moved} particles moved while paused");
    assert_eq!(app.world().resource::<FluidClock>().time, time);
    // One step: one tick of fluid and bodies, then still again.
    app.world_mut().resource_mut::<FluidClock>().step_once = true;
    app.update();
    let clock = *app.world().resource::<FluidClock>();
    // One tick of whole fluid steps (1 ms each): within one step of the tick.
    assert!(
        (clock.time - time - TICK).abs() <= clock.dt as f64 + 1e-9,
        "one step advanced the fluid by {} s, not one tick ({TICK} s)",
        clock.time - time
    );
    assert!(!clock.step_once, "the step request is consumed");
    let (t2, _) = body(&mut app, "ball");
    let fell = t1.translation.y - t2.translation.y;
    assert!(
        fell > 0.5 * v1.length() * TICK as f32 && fell < 2.0 * v1.length() * TICK as f32 + 0.01,
        "the ball fell {fell} m in the step, not about one tick at {} m/s",
        v1.length()
    );
    for _ in 0..10 {
        app.update();
    }
    assert_eq!(
        body(&mut app, "ball").0.translation,
        t2.translation,
        "held again"
    );
    assert!(t0.translation.y > t2.translation.y);
}

/// Reset (issue 11) restores everything: the water's particles and the ball as at the start,
/// the clock at zero, and a ball thrown in meanwhile (a scene member) gone.
#[test]
fn reset_restores_the_water_the_bodies_and_the_clock() {
    let mut app = small_pool();
    let start = (
        body(&mut app, "ball").0.translation,
        fluid(&mut app).particles.position.clone(),
    );
    app.world_mut().spawn((
        Name::new("thrown ball"),
        SceneMember,
        bevy_rapier3d::prelude::RigidBody::Dynamic,
        bevy_rapier3d::prelude::Collider::ball(0.03),
        Transform::from_xyz(0.1, 0.3, 0.1),
    ));
    for _ in 0..20 {
        app.update();
    }
    let moved = body(&mut app, "ball").0.translation;
    assert!(
        (moved - start.0).length() > 0.05,
        "the ball should have fallen before the reset, or the test proves nothing"
    );
    tidepool::plugin::reset_scene(app.world_mut()).expect("reset");
    assert_eq!(
        body(&mut app, "ball").0.translation,
        start.0,
        "the ball is back"
    );
    let positions = fluid(&mut app).particles.position;
    assert_eq!(positions.len(), start.1.len());
    let differ = positions
        .iter()
        .zip(&start.1)
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differ, 0, "{differ} particles not back at the start");
    assert_eq!(app.world().resource::<FluidClock>().time, 0.0);
    let world = app.world_mut();
    let thrown = world
        .query::<&Name>()
        .iter(world)
        .filter(|n| n.as_str() == "thrown ball")
        .count();
    assert_eq!(thrown, 0, "the thrown ball is gone");
}

#[test]
fn a_live_edit_of_spacing_and_h_rebuilds_the_bodies_samples() {
    // A fixed cube in the pool; the fluid's spacing and h are edited through FluidSettings
    // while it runs: the cube's samples follow (sample spacing = spacing / 2, volumes for
    // the new h), and the water stays out of the cube.
    let mut app = pool(
        "(name: \"block\", shape: Cuboid(half_extents: (0.08, 0.08, 0.08)), fixed: true,
          position: (0.3, 0.2, 0.3))",
        &["solver.spacing=0.03"],
    );
    let samples = |app: &mut App| {
        let world = app.world_mut();
        let fe = world
            .query_filtered::<Entity, With<FluidState>>()
            .single(world)
            .unwrap();
        let mut q = world.query::<(&SceneBody, &FluidBoundary)>();
        let (_, b) = q.iter(world).find(|(b, _)| b.name == "block").unwrap();
        let rb = b
            .samples_for(fe)
            .expect("the block has samples for the fluid");
        (
            rb.spacing(),
            rb.points().len(),
            rb.volumes().iter().sum::<f32>(),
        )
    };
    for _ in 0..3 {
        app.update();
    }
    let (s0, n0, v0) = samples(&mut app);
    assert!(
        (s0 - 0.015).abs() < 1e-6,
        "sample spacing {s0} for a 3 cm fluid"
    );
    {
        let world = app.world_mut();
        let mut settings = world
            .query::<&mut FluidSettings>()
            .single_mut(world)
            .unwrap();
        settings.0.spacing = 0.02;
        settings.0.smoothing_radius *= 0.02 / 0.03;
    }
    for _ in 0..3 {
        app.update();
    }
    let (s1, n1, v1) = samples(&mut app);
    assert!(
        (s1 - 0.01).abs() < 1e-6,
        "sample spacing {s1} after the edit to 2 cm"
    );
    assert!(
        n1 as f32 > 1.8 * n0 as f32,
        "a finer sampling: {n0} samples before, {n1} after"
    );
    // V_b ∝ (sample spacing)² h on a flat face: (2/3)³ ≈ 0.3 of the old mean volume.
    let ratio = (v1 / n1 as f32) / (v0 / n0 as f32);
    assert!(
        (0.15..0.6).contains(&ratio),
        "volumes for the new h: the mean sample volume became {ratio:.2} of the old"
    );
    let f = fluid(&mut app);
    let inside = f
        .particles
        .position
        .iter()
        .filter(|p| {
            ((**p - Vec3::new(0.3, 0.2, 0.3)).abs() - Vec3::splat(0.08)).max_element() < -0.005
        })
        .count();
    assert_eq!(inside, 0, "no particle inside the block after the edit");
}
