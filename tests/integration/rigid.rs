//! Rigid bodies in the SPH core, without an engine (the core's own [`FreeBody`]): boundary
//! samples on the shapes, buoyancy (Archimedes), momentum exchanged between fluid and body,
//! the safety net.

use glam::{DVec3, Quat, Vec3};
use std::collections::HashMap;
use tidepool::sph::{
    BodyMotion, BoxContainer, Fluid, FluidParams, FreeBody, RigidBoundary, Shape, Solver,
};

/// The mean height of the free surface over the columns (two spacings wide, so that each
/// holds particles of the top layer) whose centre lies farther than `clear` from `centre`
/// horizontally: the highest particle of each column plus half a spacing (a particle stands
/// for a cell of the lattice).
pub fn water_level(fluid: &Fluid, centre: Vec3, clear: f32) -> f32 {
    let s = fluid.params().spacing;
    let bin = 2.0 * s;
    let mut top: HashMap<(i32, i32), f32> = HashMap::new();
    for p in &fluid.particles.position {
        let d = Vec3::new(p.x - centre.x, 0.0, p.z - centre.z);
        if d.x.abs() < clear && d.z.abs() < clear {
            continue;
        }
        let key = ((p.x / bin).floor() as i32, (p.z / bin).floor() as i32);
        let e = top.entry(key).or_insert(f32::NEG_INFINITY);
        *e = e.max(p.y);
    }
    top.values().sum::<f32>() / top.len() as f32 + 0.5 * s
}

/// The eight corners of the cube [−1, 1]³.
pub fn cube_corners() -> [Vec3; 8] {
    std::array::from_fn(|c| {
        Vec3::new(
            if c & 1 == 0 { -1.0 } else { 1.0 },
            if c & 2 == 0 { -1.0 } else { 1.0 },
            if c & 4 == 0 { -1.0 } else { 1.0 },
        )
    })
}

/// The fraction of a cuboid's volume below the plane y = `level` (a 20³ lattice of points).
pub fn submerged_fraction(half: Vec3, motion: &BodyMotion, level: f32) -> f32 {
    let n = 20;
    let mut below = 0;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let u = (Vec3::new(i as f32, j as f32, k as f32) + 0.5) / n as f32 * 2.0 - 1.0;
                let p = motion.translation + motion.rotation * (u * half);
                if p.y < level {
                    below += 1;
                }
            }
        }
    }
    below as f32 / (n * n * n) as f32
}

#[test]
fn samples_lie_on_each_shape_with_outward_normals_and_even_spacing() {
    let s = 0.01;
    let shapes = [
        Shape::Ball { radius: 0.1 },
        Shape::Cuboid {
            half_extents: Vec3::new(0.1, 0.05, 0.2),
        },
        Shape::Capsule {
            half_height: 0.1,
            radius: 0.05,
        },
        Shape::Cylinder {
            half_height: 0.1,
            radius: 0.08,
        },
        // A tetrahedron wound outward.
        Shape::TriMesh {
            vertices: vec![Vec3::ZERO, Vec3::X * 0.2, Vec3::Y * 0.2, Vec3::Z * 0.2],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        },
    ];
    for shape in shapes {
        let (points, normals) = shape.sample(s).unwrap();
        let expected = shape.area() / (s * s);
        let ratio = points.len() as f32 / expected;
        assert!(
            (0.8..1.6).contains(&ratio),
            "{shape:?}: {} samples for area/s² = {expected:.0}",
            points.len()
        );
        let centroid = points.iter().sum::<Vec3>() / points.len() as f32;
        for (p, n) in points.iter().zip(&normals) {
            assert!(
                (n.length() - 1.0).abs() < 1e-4,
                "{shape:?}: normal {n} not unit"
            );
            // Convex shapes: the normal points away from the centroid.
            assert!(
                n.dot(*p - centroid) > 0.0,
                "{shape:?}: normal {n} at {p} points inwards"
            );
            // On the surface: just inside along −n, outside along +n.
            if !matches!(shape, Shape::TriMesh { .. }) {
                assert!(
                    shape.penetration(*p - *n * 1e-3).is_some(),
                    "{shape:?}: {p} is not on the surface (not inside below it)"
                );
                assert!(
                    shape.penetration(*p + *n * 1e-3).is_none(),
                    "{shape:?}: {p} is not on the surface (inside above it)"
                );
            }
        }
        // No two samples closer than a fifth of the spacing (no duplicates at edges).
        let mut grid = tidepool::sph::NeighbourGrid::new();
        grid.build_cells(&points, 0.2 * s, false);
        for (i, p) in points.iter().enumerate() {
            grid.for_each_within(*p, 0.2 * s, |j, _| {
                assert!(j == i, "{shape:?}: samples {i} and {j} coincide at {p}");
            });
        }
    }
}

#[test]
fn oversized_or_invalid_shapes_are_refused() {
    let p = FluidParams::water_with_spacing(0.001);
    let huge = Shape::Cuboid {
        half_extents: Vec3::splat(10.0),
    };
    let e = RigidBoundary::new(huge, &p).unwrap_err();
    assert!(e.0.contains("boundary samples"), "{e}");
    let bad = Shape::Ball { radius: -1.0 };
    assert!(RigidBoundary::new(bad, &p).is_err());
    let mesh = Shape::TriMesh {
        vertices: vec![Vec3::ZERO],
        triangles: vec![[0, 1, 2]],
    };
    let e = RigidBoundary::new(mesh, &p).unwrap_err();
    assert!(e.0.contains("triangle 0"), "{e}");
}

/// Still water `depth` deep in a `width` × `width` tank, settled for `settle` steps.
fn still_water(width: f32, depth: f32, settle: usize) -> (Fluid, BoxContainer, Solver) {
    let params = FluidParams::water();
    let container = BoxContainer::new(Vec3::ZERO, Vec3::new(width, 2.0 * depth, width), 0.0)
        .expect("valid box");
    let mut fluid = Fluid::block(
        params,
        Vec3::ZERO,
        Vec3::new(width, depth, width),
        Vec3::ZERO,
    )
    .expect("valid block");
    let mut solver = Solver::new();
    for _ in 0..settle {
        solver.step(&mut fluid, &container, &[]).unwrap();
    }
    (fluid, container, solver)
}

/// Releases a cube of `density` a quarter submerged and returns its
/// submerged volume fraction averaged over the last 0.5 s of `seconds`.
fn float_cube(density: f32, seconds: f32) -> f32 {
    let (width, depth, edge) = (0.6, 0.36, 0.2);
    let (fluid, container, mut solver) = still_water(width, depth, 500);
    let half = Vec3::splat(0.5 * edge);
    let shape = Shape::Cuboid { half_extents: half };
    let boundary = RigidBoundary::new(shape.clone(), fluid.params()).unwrap();
    let level = water_level(&fluid, Vec3::ZERO, -1.0);
    eprintln!("still water level {level:.4} (block {depth})");
    let centre = Vec3::new(0.5 * width, level + 0.25 * edge, 0.5 * width);
    // The particles the cube displaces make room for it (the water rises).
    let inside: Vec<bool> = fluid
        .particles
        .position
        .iter()
        .map(|p| {
            shape.penetration(*p - centre).is_some()
                || ((*p - centre).abs() - half).max_element() < 0.5 * fluid.params().spacing
        })
        .collect();
    let kept = fluid
        .particles
        .position
        .iter()
        .zip(&inside)
        .filter(|(_, i)| !**i)
        .map(|(p, _)| *p)
        .collect::<Vec<_>>();
    let mut fluid = Fluid::new(fluid.params().clone(), kept, Vec3::ZERO).unwrap();
    let mut body = FreeBody::uniform(&shape, density, centre).unwrap();
    let (dt, g) = (fluid.params().dt, fluid.params().gravity);
    let steps = (seconds / dt).round() as usize;
    let average_from = steps - (0.5 / dt).round() as usize;
    let (mut sum, mut count) = (0.0, 0);
    for k in 0..steps {
        let bodies = solver.bodies_mut();
        bodies.clear();
        bodies.add(&boundary, body.motion);
        solver.step(&mut fluid, &container, &[]).unwrap();
        body.step(solver.bodies().forces()[0], g, dt);
        assert!(
            body.motion.translation.is_finite(),
            "the body diverged at step {k}"
        );
        if k >= average_from && k % 10 == 0 {
            let level = water_level(&fluid, body.motion.translation, 0.2);
            sum += submerged_fraction(half, &body.motion, level);
            count += 1;
        }
    }
    sum / count as f32
}

#[test]
fn a_cube_of_half_the_density_of_water_floats_half_submerged() {
    let fraction = float_cube(500.0, 3.0);
    assert!(
        (fraction - 0.5).abs() < 0.05,
        "submerged fraction {fraction:.3} for ρ = 500 kg/m³ (Archimedes: 0.50 ± 0.05)"
    );
}

#[test]
fn momentum_lost_by_a_body_in_resting_fluid_is_gained_by_the_fluid() {
    // Zero gravity: a ball moving at 1 m/s through a resting blob in the middle of a big box.
    let mut params = FluidParams::water();
    params.gravity = Vec3::ZERO;
    params.models.gravity = false;
    let container = BoxContainer::new(Vec3::splat(-1.0), Vec3::splat(1.0), 0.0).unwrap();
    let shape = Shape::Ball { radius: 0.04 };
    let start = Vec3::new(-0.15, 0.0, 0.0);
    // The blob, less the particles the ball displaces.
    let s = params.spacing;
    let lattice =
        tidepool::sph::fluid::lattice(Vec3::new(-0.2, -0.1, -0.1), Vec3::new(0.2, 0.1, 0.1), s)
            .unwrap();
    let outside: Vec<Vec3> = lattice
        .into_iter()
        .filter(|p| (*p - start).length() > 0.04 + 0.5 * s)
        .collect();
    let mut fluid = Fluid::new(params, outside, Vec3::ZERO).unwrap();
    let boundary = RigidBoundary::new(shape.clone(), fluid.params()).unwrap();
    let mut body = FreeBody::uniform(&shape, 2000.0, start).unwrap();
    body.motion.linear_velocity = Vec3::X;
    let mut solver = Solver::new();
    let fluid_momentum = |f: &Fluid| -> DVec3 {
        let m = f.particle_mass() as f64;
        f.particles.velocity.iter().map(|v| v.as_dvec3() * m).sum()
    };
    let p0 = body.momentum().as_dvec3() + fluid_momentum(&fluid);
    let dt = fluid.params().dt;
    for _ in 0..200 {
        let bodies = solver.bodies_mut();
        bodies.clear();
        bodies.add(&boundary, body.motion);
        solver.step(&mut fluid, &container, &[]).unwrap();
        body.step(solver.bodies().forces()[0], Vec3::ZERO, dt);
    }
    let lost = p0.x - body.momentum().x as f64;
    let gained = fluid_momentum(&fluid).x;
    assert!(
        lost > 0.1 * p0.x,
        "the body kept {:.4} of {:.4} kg·m/s: the fluid did not slow it",
        body.momentum().x,
        p0.x
    );
    let total = body.momentum().as_dvec3() + fluid_momentum(&fluid);
    let drift = (total - p0).length() / p0.length();
    assert!(
        drift < 0.02,
        "momentum drifted by {:.2} % (body lost {lost:.4}, fluid gained {gained:.4})",
        drift * 100.0
    );
    eprintln!("safety net: {} particles", solver.bodies().resolved);
}

#[test]
fn no_particle_ends_inside_a_ball_pushed_fast_through_the_water() {
    // A ball driven at 10 m/s (kinematic: its motion is imposed) through a pool.
    let (mut fluid, container, mut solver) = still_water(0.4, 0.2, 100);
    let shape = Shape::Ball { radius: 0.05 };
    let boundary = RigidBoundary::new(shape, fluid.params()).unwrap();
    let n0 = fluid.len();
    let dt = fluid.params().dt;
    let v = Vec3::new(10.0, 0.0, 0.0);
    let start = Vec3::new(0.06, 0.1, 0.2);
    let mut max_speed = 0.0_f32;
    for k in 0..28 {
        let mut motion = BodyMotion::at_rest(start + v * (k as f32 * dt), Quat::IDENTITY);
        motion.linear_velocity = v;
        let bodies = solver.bodies_mut();
        bodies.clear();
        bodies.add(&boundary, motion);
        solver.step(&mut fluid, &container, &[]).unwrap();
        // The pose the step used (the next step sees the next pose).
        let centre = start + v * (k as f32 * dt);
        for p in &fluid.particles.position {
            assert!(
                (*p - centre).length() >= 0.05 - 1e-4,
                "step {k}: particle at {p} inside the ball at {centre}"
            );
        }
        max_speed = fluid
            .particles
            .velocity
            .iter()
            .fold(max_speed, |m, v| m.max(v.length()));
    }
    assert_eq!(fluid.len(), n0);
    assert!(
        max_speed < 40.0,
        "particles reached {max_speed:.1} m/s behind a 10 m/s ball"
    );
}

#[test]
fn mesh_containers_contain_their_walls_and_not_their_cavity() {
    let tank = Shape::hollow_box(Vec3::splat(0.15), 0.005).unwrap();
    let glass = Shape::glass(0.1, 0.16, 0.005, 48).unwrap();
    let s = 0.01;
    // A lattice over the cavity (as a fluid block fills it): none inside the material.
    let mut wrong = Vec::new();
    for i in 0..30 {
        for j in 0..30 {
            for k in 0..30 {
                let p = Vec3::new(i as f32, j as f32, k as f32) * s - Vec3::splat(0.145);
                if tank.contains(p) {
                    wrong.push(p);
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} cavity points inside the tank's walls, e.g. {:?}",
        wrong.len(),
        wrong.first()
    );
    for p in [
        Vec3::new(0.1525, 0.0, 0.0),
        Vec3::new(0.0, -0.1525, 0.03),
        Vec3::new(0.01, 0.02, 0.1549),
    ] {
        assert!(tank.contains(p), "{p} is in the tank's wall");
    }
    for p in [
        Vec3::new(0.16, 0.0, 0.0),
        Vec3::splat(0.0),
        Vec3::new(0.0, 0.2, 0.0),
    ] {
        assert!(!tank.contains(p), "{p} is not in the tank's wall");
    }
    // The glass: wall, base, cavity, air above and around.
    assert!(glass.contains(Vec3::new(0.0975, 0.0, 0.0)), "in the wall");
    assert!(glass.contains(Vec3::new(0.0, -0.0775, 0.0)), "in the base");
    assert!(
        !glass.contains(Vec3::new(0.05, -0.05, 0.02)),
        "in the cavity"
    );
    assert!(!glass.contains(Vec3::new(0.0, 0.1, 0.0)), "above");
    assert!(!glass.contains(Vec3::new(0.12, 0.0, 0.0)), "beside");
}

#[test]
fn water_stays_in_a_sealed_mesh_tank_with_walls_half_a_spacing_thick() {
    // As a body (its samples) and as a fixed collider (its density map, and the safety net
    // skipping the particles too far from its surface to have crossed it).
    for driven in [false, true] {
        let params = FluidParams::water_with_spacing(0.01);
        let container = BoxContainer::new(Vec3::ZERO, Vec3::splat(0.4), 0.0).unwrap();
        let centre = Vec3::splat(0.2);
        let tank = Shape::hollow_box(Vec3::splat(0.15), 0.005).unwrap();
        let boundary = RigidBoundary::new(tank.clone(), &params).unwrap();
        let mut fluid = Fluid::block(
            params,
            Vec3::splat(0.05),
            Vec3::new(0.35, 0.15, 0.35),
            Vec3::ZERO,
        )
        .unwrap();
        let n0 = fluid.len();
        let mut solver = Solver::new();
        for k in 0..400 {
            let bodies = solver.bodies_mut();
            bodies.clear();
            let pose = BodyMotion::at_rest(centre, Quat::IDENTITY);
            if driven {
                bodies.add_driven(&boundary, pose);
                assert_eq!(bodies.mapped_count(), 1, "the fixed tank is mapped");
            } else {
                bodies.add(&boundary, pose);
            }
            solver.step(&mut fluid, &container, &[]).unwrap();
            let low = fluid
                .particles
                .position
                .iter()
                .fold(f32::INFINITY, |m, p| m.min(p.y));
            assert!(
                low >= 0.05 - 1e-4,
                "fixed {driven}, step {k}: a particle fell through the tank's floor to y = {low:.4} (safety net acted {} times)",
                solver.bodies().resolved
            );
        }
        assert_eq!(fluid.len(), n0);
    }
}

/// A fixed glass's walls give the water resting on them the box walls' continuum (its map
/// corrected at the nearest face, `RigidBoundary::wall_map`): after a second of settling
/// under Müller's method the layer of water along the side wall is as dense as the water
/// away from it at the same depth (within 1 % of ρ0; measured 0.3-0.4 %), and the safety
/// net puts back few particles (under 10 % a step; measured 5.2 %). Through the samples
/// alone, whose `D` falls to about half the continuum's on their layer and whose push
/// vanishes there, the water rests on the net: 41 % of the particles put back every step.
#[test]
fn a_still_glass_gives_the_water_on_its_walls_the_continuum() {
    let params = FluidParams::water();
    let s = params.spacing;
    let (r_in, wall) = (0.1, s);
    let glass = Shape::glass(r_in + wall, 0.32, wall, 48).unwrap();
    let boundary = RigidBoundary::new(glass, &params).unwrap();
    let floor = -0.16 + wall;
    let depth = 0.24;
    let lattice: Vec<Vec3> = Fluid::block(
        params.clone(),
        Vec3::new(-r_in, floor, -r_in),
        Vec3::new(r_in, floor + depth, r_in),
        Vec3::ZERO,
    )
    .unwrap()
    .particles
    .position
    .into_iter()
    .filter(|p| Vec3::new(p.x, 0.0, p.z).length() < r_in - 0.5 * s)
    .collect();
    let container = BoxContainer::new(Vec3::splat(-0.2), Vec3::splat(0.2), 0.0).unwrap();
    let run = |sampled: bool| {
        // Off the map's nodes (the lattice would sit on them).
        let pose = BodyMotion::at_rest(Vec3::new(1.3e-3, 2.1e-3, 0.7e-3), Quat::IDENTITY);
        let mut fluid = Fluid::new(params.clone(), lattice.clone(), Vec3::ZERO).unwrap();
        let mut solver = Solver::new();
        solver.bodies_mut().sampled_only = sampled;
        // Over the last 200 steps: the side layer's and the inner water's (farther than h
        // from the wall) densities in slabs of 2 spacings from 3 spacings above the floor to
        // 5 below the lattice's top (the surface's deficit and meniscus above), and the
        // particles put back.
        let slabs = ((depth - 8.0 * s) / (2.0 * s)) as usize;
        let (mut side, mut inner) = (vec![(0.0f64, 0usize); slabs], vec![(0.0f64, 0usize); slabs]);
        let mut put_back = 0;
        for k in 0..1000 {
            let bodies = solver.bodies_mut();
            bodies.clear();
            bodies.add_driven(&boundary, pose);
            assert_eq!(
                bodies.mapped_count(),
                usize::from(!sampled),
                "mapped bodies"
            );
            let before = solver.bodies().resolved;
            solver.step(&mut fluid, &container, &[]).unwrap();
            if k < 800 {
                continue;
            }
            put_back += solver.bodies().resolved - before;
            for (p, rho) in fluid
                .particles
                .position
                .iter()
                .zip(&fluid.particles.density)
            {
                let l = *p - pose.translation;
                let slab = (l.y - floor - 3.0 * s) / (2.0 * s);
                if slab < 0.0 || slab as usize >= slabs {
                    continue;
                }
                let r = Vec3::new(l.x, 0.0, l.z).length();
                let bin = if r > r_in - s {
                    &mut side[slab as usize]
                } else if r < r_in - params.smoothing_radius {
                    &mut inner[slab as usize]
                } else {
                    continue;
                };
                bin.0 += *rho as f64;
                bin.1 += 1;
            }
        }
        let worst = side
            .iter()
            .zip(&inner)
            .filter(|(a, b)| a.1 > 0 && b.1 > 0)
            .map(|(a, b)| (a.0 / a.1 as f64 - b.0 / b.1 as f64) as f32 / params.rest_density)
            .fold(0.0f32, |w, d| if d.abs() > w.abs() { d } else { w });
        (worst, put_back as f32 / (200.0 * fluid.len() as f32))
    };
    let (map_gap, map_net) = run(false);
    let (samples_gap, samples_net) = run(true);
    eprintln!(
        "glass: side layer's density off the inner water's by {:+.2} % of ρ0 at worst, {:.2} % \
         of the particles put back a step (the samples alone: {:+.2} %, {:.2} %)",
        100.0 * map_gap,
        100.0 * map_net,
        100.0 * samples_gap,
        100.0 * samples_net
    );
    assert!(
        map_gap.abs() < 0.01,
        "the layer along the side wall is {:+.2} % of ρ0 off the water beside it",
        100.0 * map_gap
    );
    assert!(
        map_net < 0.1,
        "{:.2} % of the particles put back a step",
        100.0 * map_net
    );
}

#[test]
fn samples_fit_the_spacing_and_h_they_were_made_for() {
    let params = FluidParams::water();
    let cube = Shape::Cuboid {
        half_extents: Vec3::splat(0.1),
    };
    let rb = RigidBoundary::new(cube, &params).unwrap();
    assert!(rb.fits(&params), "made for these parameters");
    let mut finer = params.clone();
    finer.spacing *= 0.5;
    assert!(!rb.fits(&finer), "another spacing needs new samples");
    let mut wider = params.clone();
    wider.smoothing_radius *= 1.2;
    assert!(!rb.fits(&wider), "another h needs new volumes");
    let mut viscous = params;
    viscous.viscosity *= 10.0;
    assert!(rb.fits(&viscous), "a viscosity edit keeps the samples");
}
