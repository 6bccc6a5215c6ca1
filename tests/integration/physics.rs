//! Whole-solver physics: a resting tank, a dam break, momentum conservation, determinism,
//! models that are off, force fields.

use glam::{DVec3, Vec3};
use std::time::Duration;
use tidepool::sph::diagnostics::net_force;
use tidepool::sph::{
    BoxContainer, FieldKind, Fluid, FluidParams, FluidStats, ForceField, Solver, scenario,
};

fn run(s: &mut scenario::Scenario, solver: &mut Solver, steps: usize, fields: &[ForceField]) {
    for _ in 0..steps {
        solver
            .step(&mut s.fluid, &s.container, fields)
            .expect("valid step");
    }
}

#[test]
fn resting_tank_settles_at_rest_density() {
    // 8000 particles, 40 cm of water in a 40 × 60 × 40 cm box, default water, 3 s.
    let mut s = scenario::resting_tank(FluidParams::water(), 8000, 1.0).unwrap();
    let n0 = s.fluid.len();
    let mut ids0 = s.fluid.particles.id.clone();
    ids0.sort_unstable();
    let mut solver = Solver::new();
    run(&mut s, &mut solver, 2500, &[]);
    // After settling (2.5 s), watch the last 0.5 s.
    let mut max_speed = 0.0_f64;
    for _ in 0..5 {
        run(&mut s, &mut solver, 100, &[]);
        let st = FluidStats::measure(&s.fluid, &s.container);
        max_speed = max_speed.max(st.max_speed);
        assert_eq!(st.outside, 0, "particles outside the box");
        assert_eq!(st.nan_count, 0, "NaN in the state");
    }
    let st = FluidStats::measure(&s.fluid, &s.container);
    let rho0 = s.fluid.params().rest_density as f64;
    let mean_err = (st.mean_density - rho0).abs() / rho0 * 100.0;
    assert!(
        mean_err < 2.0,
        "mean density {:.1} kg/m³ is {mean_err:.2} % from ρ0",
        st.mean_density
    );
    assert!(
        st.density_error_mean_pct < 2.0,
        "mean |ρ − ρ0|/ρ0 = {:.2} % (max {:.1} %)",
        st.density_error_mean_pct,
        st.density_error_max_pct
    );
    // The bulk is at rest; a few free-surface particles (no pressure support under the
    // clamped equation of state) keep hopping at 0.1-0.2 m/s, against √(gH) ≈ 2 m/s.
    assert!(
        max_speed < 0.3,
        "the settled tank still moves at up to {max_speed:.3} m/s"
    );
    let v_rms = (2.0 * st.kinetic_energy / (s.fluid.particle_mass() as f64 * n0 as f64)).sqrt();
    assert!(v_rms < 0.03, "rms speed {v_rms:.4} m/s in a settled tank");
    let moving = s
        .fluid
        .particles
        .velocity
        .iter()
        .filter(|v| v.length() > 0.05)
        .count();
    assert!(
        moving * 100 < n0,
        "{moving} of {n0} particles still faster than 5 cm/s"
    );
    assert_eq!(s.fluid.len(), n0, "particle count changed");
    let mut ids = s.fluid.particles.id.clone();
    ids.sort_unstable();
    assert_eq!(ids, ids0, "a particle was lost or duplicated");
    // The free surface settles near the initial fill height (40 cm, compressed by ~1 %).
    let top = s.fluid.particles.highest().y;
    assert!(
        (top - 0.39).abs() < 0.02,
        "free surface at {top:.3} m, expected ≈ 0.39 m"
    );
}

#[test]
fn dam_break_front_advances_and_energy_never_grows() {
    let mut s = scenario::dam_break(FluidParams::water(), 4000).unwrap();
    let n0 = s.fluid.len();
    let height = s.fluid.particles.highest().y as f64;
    let mut solver = Solver::new();
    let e0 = FluidStats::measure(&s.fluid, &s.container).mechanical_energy();
    let front = |f: &Fluid| f.particles.highest().x;
    let mut last_front = front(&s.fluid);
    let x0 = last_front;
    let wall = s.container.max.x;
    let mut t_wall = None;
    for k in 1..=100 {
        run(&mut s, &mut solver, 20, &[]); // 2 s in 0.02 s samples
        let st = FluidStats::measure(&s.fluid, &s.container);
        assert_eq!(st.nan_count, 0, "NaN at t = {:.2}", s.fluid.time());
        assert_eq!(
            st.outside,
            0,
            "particles outside at t = {:.2}",
            s.fluid.time()
        );
        let e = st.mechanical_energy();
        assert!(
            e <= e0 * 1.005,
            "energy grew to {:.4} E0 at t = {:.2} s",
            e / e0,
            s.fluid.time()
        );
        let f = front(&s.fluid);
        assert!(
            f >= last_front - 0.25 * s.fluid.params().spacing,
            "front went back from {last_front:.3} to {f:.3} m at t = {:.2} s",
            s.fluid.time()
        );
        last_front = last_front.max(f);
        if t_wall.is_none() && f >= wall - 1e-4 {
            t_wall = Some(k as f64 * 0.02);
        }
    }
    assert_eq!(s.fluid.len(), n0);
    // The surge reaches the far wall, at a mean front speed below Ritter's inviscid dry-bed
    // value 2√(gH) (an upper bound) and above √(gH)/2.
    let t_wall = t_wall.expect("the front never reached the far wall in 2 s");
    let speed = (wall - x0) as f64 / t_wall;
    let c = (9.81 * height).sqrt();
    assert!(
        speed < 2.0 * c && speed > 0.5 * c,
        "front speed {speed:.2} m/s, expected between {:.2} and {:.2}",
        0.5 * c,
        2.0 * c
    );
    // Viscosity and wall impacts dissipate: by 2 s much of the energy is gone.
    let e = FluidStats::measure(&s.fluid, &s.container).mechanical_energy();
    assert!(
        e < 0.8 * e0,
        "only {:.1} % of the energy dissipated",
        (1.0 - e / e0) * 100.0
    );
}

/// A random cloud far from any wall, without gravity: only pair forces act.
fn cloud(n: usize, params: FluidParams) -> (Fluid, BoxContainer) {
    let mut seed = 42_u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 40) as f32 / (1u64 << 24) as f32
    };
    let positions: Vec<Vec3> = (0..n)
        .map(|_| Vec3::new(rnd(), rnd(), rnd()) * 0.2 + Vec3::splat(0.4))
        .collect();
    let mut fluid = Fluid::new(params, positions, Vec3::ZERO).unwrap();
    for v in fluid.particles.velocity.iter_mut() {
        *v = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
    }
    fluid.particles.velocity_half = fluid.particles.velocity.clone();
    // Walls 100 m away: nothing but pair forces acts on the cloud.
    (
        fluid,
        BoxContainer::new(Vec3::splat(-100.0), Vec3::splat(100.0), 0.0).unwrap(),
    )
}

#[test]
fn pressure_and_viscosity_forces_cancel_in_pairs() {
    for clamp in [true, false] {
        let mut p = FluidParams::water();
        p.models.gravity = false;
        p.models.surface_tension = false;
        p.clamp_negative_pressure = clamp;
        let (mut fluid, container) = cloud(3000, p);
        let mut solver = Solver::new();
        solver.step(&mut fluid, &container, &[]).unwrap();
        let m = fluid.particle_mass() as f64;
        let scale: f64 = fluid
            .particles
            .acceleration
            .iter()
            .map(|a| a.as_dvec3().length() * m)
            .sum();
        let net = net_force(&fluid);
        assert!(
            scale > 1.0,
            "the cloud should feel strong pair forces (Σ|F| = {scale} N)"
        );
        assert!(
            net.length() < 1e-5 * scale,
            "net internal force {net} N against Σ|F| = {scale:.3} N (clamp {clamp})"
        );
    }
}

#[test]
fn momentum_is_conserved_without_external_forces() {
    let mut p = FluidParams::water();
    p.models.gravity = false;
    p.models.surface_tension = false;
    let (mut fluid, container) = cloud(2000, p);
    let m = fluid.particle_mass() as f64;
    let momentum = |f: &Fluid| -> DVec3 {
        f.particles
            .velocity_half
            .iter()
            .map(|v| v.as_dvec3() * m)
            .sum()
    };
    let mut solver = Solver::new();
    solver.step(&mut fluid, &container, &[]).unwrap();
    let p0 = momentum(&fluid);
    for _ in 0..100 {
        solver.step(&mut fluid, &container, &[]).unwrap();
    }
    let st = FluidStats::measure(&fluid, &container);
    assert_eq!(st.outside, 0);
    let drift = (momentum(&fluid) - p0).length();
    let scale = m * fluid.len() as f64; // 1 m/s on the whole mass
    assert!(
        drift < 1e-4 * scale,
        "momentum drifted by {drift:.3e} kg·m/s in 100 steps"
    );
}

#[test]
fn serial_and_parallel_steps_agree_and_runs_repeat() {
    let run_once = |parallel: bool| {
        let p = FluidParams {
            parallel,
            ..FluidParams::water()
        };
        let mut s = scenario::dam_break(p, 3000).unwrap();
        let mut solver = Solver::new();
        run(&mut s, &mut solver, 150, &[]);
        s.fluid
    };
    let a = run_once(true);
    let b = run_once(false);
    let c = run_once(true);
    assert_eq!(a.particles.id, b.particles.id, "same cell order");
    let max_diff = a
        .particles
        .position
        .iter()
        .zip(&b.particles.position)
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0_f32, f32::max);
    assert!(
        max_diff <= 1e-6,
        "serial and parallel differ by {max_diff} m after 150 steps"
    );
    assert_eq!(
        a.particles.position, c.particles.position,
        "two parallel runs differ"
    );
    assert_eq!(a.particles.density, c.particles.density);
}

#[test]
fn with_pair_models_off_particles_fall_freely_and_no_pass_runs() {
    let mut p = FluidParams::water();
    p.models.pressure = false;
    p.models.viscosity = false;
    p.models.surface_tension = false;
    p.models.track_surface = false;
    let container =
        BoxContainer::new(Vec3::new(-1.0, -10.0, -1.0), Vec3::new(1.0, 1.0, 1.0), 0.0).unwrap();
    let mut fluid =
        Fluid::block(p, Vec3::ZERO, Vec3::splat(0.1), Vec3::new(0.5, 0.0, 0.0)).unwrap();
    let y0: Vec<f32> = fluid.particles.position.iter().map(|p| p.y).collect();
    let mut solver = Solver::new();
    for _ in 0..500 {
        solver.step(&mut fluid, &container, &[]).unwrap();
        assert_eq!(
            solver.last.neighbours,
            Duration::ZERO,
            "neighbour search ran"
        );
        assert_eq!(solver.last.density, Duration::ZERO, "density pass ran");
        assert_eq!(solver.last.forces, Duration::ZERO, "force pass ran");
    }
    let t = fluid.time() as f32;
    for (i, p) in fluid.particles.position.iter().enumerate() {
        // Leap-frog is exact for constant acceleration: y = y0 − g t²/2.
        let expected = y0[fluid.particles.id[i] as usize] - 0.5 * 9.81 * t * t;
        assert!(
            (p.y - expected).abs() < 1e-4,
            "particle at y = {} instead of {expected}",
            p.y
        );
        assert!(fluid.particles.velocity[i].distance(Vec3::new(0.5, -9.81 * t, 0.0)) < 1e-3);
    }
}

#[test]
fn swirl_field_spins_the_fluid_about_its_axis() {
    let mut p = FluidParams::water();
    p.models.gravity = false;
    let mut s = scenario::resting_tank(p, 3000, 0.5).unwrap();
    let centre = (s.container.min + s.container.max) * 0.5;
    let field = ForceField::new(FieldKind::Swirl { axis: Vec3::Y }, centre, 0.3, 5.0).unwrap();
    let mut solver = Solver::new();
    run(&mut s, &mut solver, 200, &[field]);
    let m = s.fluid.particle_mass() as f64;
    let l: DVec3 = s
        .fluid
        .particles
        .position
        .iter()
        .zip(&s.fluid.particles.velocity)
        .map(|(x, v)| (*x - centre).as_dvec3().cross(v.as_dvec3()) * m)
        .sum();
    // A right-handed swirl about +y gives positive angular momentum about +y.
    let total_mass = m * s.fluid.len() as f64;
    assert!(l.y > 1e-3 * total_mass, "L_y = {:.4} kg·m²/s", l.y);
    assert!(
        l.x.abs() < 0.05 * l.y && l.z.abs() < 0.05 * l.y,
        "tilted swirl: L = {l}"
    );
    assert_eq!(FluidStats::measure(&s.fluid, &s.container).outside, 0);
}

#[test]
fn radial_field_pushes_particles_out_of_its_sphere() {
    let mut p = FluidParams::water();
    p.models.gravity = false;
    let mut s = scenario::resting_tank(p, 3000, 0.5).unwrap();
    let centre = (s.container.min + s.container.max) * 0.5 - Vec3::Y * 0.05;
    let radius = 0.08;
    let count_inside = |f: &Fluid| {
        f.particles
            .position
            .iter()
            .filter(|p| p.distance(centre) < radius * 0.5)
            .count()
    };
    let before = count_inside(&s.fluid);
    let field = ForceField::new(FieldKind::Radial, centre, radius, 200.0).unwrap();
    let mut solver = Solver::new();
    run(&mut s, &mut solver, 200, &[field]);
    let after = count_inside(&s.fluid);
    assert!(
        before > 10,
        "test set-up: {before} particles near the centre"
    );
    assert!(
        after * 2 < before,
        "{after} of {before} particles still near the field's centre"
    );
}

#[test]
fn invalid_fields_and_containers_are_refused_without_change() {
    let mut s = scenario::dam_break(FluidParams::water(), 500).unwrap();
    let before = s.fluid.particles.clone();
    let mut solver = Solver::new();
    let mut bad = ForceField::new(FieldKind::Radial, Vec3::ZERO, 1.0, 1.0).unwrap();
    bad.radius = f32::NAN;
    let err = solver.step(&mut s.fluid, &s.container, &[bad]).unwrap_err();
    assert!(err.to_string().contains("radius"), "{err}");
    let mut c = s.container;
    c.restitution = 2.0;
    assert!(solver.step(&mut s.fluid, &c, &[]).is_err());
    assert_eq!(
        s.fluid.particles, before,
        "a refused step changed the fluid"
    );
    assert_eq!(s.fluid.steps(), 0);
}

#[test]
fn surface_particles_are_the_outer_layers() {
    let mut p = FluidParams::water();
    p.models.gravity = false;
    let container = BoxContainer::new(Vec3::splat(-1.0), Vec3::splat(1.0), 0.0).unwrap();
    let mut fluid = Fluid::block(p, Vec3::ZERO, Vec3::splat(0.3), Vec3::ZERO).unwrap();
    let mut solver = Solver::new();
    solver.step(&mut fluid, &container, &[]).unwrap();
    let (mut inner_flagged, mut outer_flagged, mut outer) = (0, 0, 0);
    for (x, s) in fluid
        .particles
        .position
        .iter()
        .zip(&fluid.particles.surface)
    {
        let depth = x.min_element().min((Vec3::splat(0.3) - *x).min_element());
        if depth > 0.045 {
            inner_flagged += *s as usize;
        } else if depth < 0.015 {
            outer += 1;
            outer_flagged += *s as usize;
        }
    }
    assert_eq!(
        inner_flagged, 0,
        "particles deeper than h flagged as surface"
    );
    assert!(
        outer_flagged as f64 > 0.95 * outer as f64,
        "{outer_flagged} of {outer} outer particles flagged"
    );
    // On the outer layer the normal n = ∇c_S points into the fluid. (One layer in, the
    // weights m/ρ_j of the density-deficient outer layer tilt it outwards: eq. 15 as written.)
    let centre = Vec3::splat(0.15);
    for (x, n) in fluid.particles.position.iter().zip(&fluid.particles.normal) {
        let depth = x.min_element().min((Vec3::splat(0.3) - *x).min_element());
        if depth < 0.015 {
            assert!(
                n.dot(centre - *x) > 0.0,
                "surface normal at {x} points outwards: {n}"
            );
        }
    }
}

/// Two blocks of water without gravity, `a` moving at 1 m/s towards `b` at rest.
fn colliding_blocks(gap: f32) -> (Fluid, Fluid, BoxContainer) {
    let mut p = FluidParams::water();
    p.models.gravity = false;
    p.parallel = false;
    let a = Fluid::block(
        p.clone(),
        Vec3::new(-0.2, -0.08, -0.08),
        Vec3::new(0.0, 0.08, 0.08),
        Vec3::X,
    )
    .unwrap();
    let b = Fluid::block(
        p,
        Vec3::new(gap, -0.08, -0.08),
        Vec3::new(gap + 0.2, 0.08, 0.08),
        Vec3::ZERO,
    )
    .unwrap();
    let c = BoxContainer::new(Vec3::splat(-1.0), Vec3::splat(1.0), 0.0).unwrap();
    (a, b, c)
}

fn momentum(f: &Fluid) -> DVec3 {
    let m = f.particle_mass() as f64;
    f.particles.velocity.iter().map(|v| v.as_dvec3() * m).sum()
}

#[test]
fn two_fluids_in_one_world_push_each_other_and_conserve_momentum() {
    let (mut a, mut b, c) = colliding_blocks(0.02);
    let (mut sa, mut sb) = (Solver::new(), Solver::new());
    let p0 = momentum(&a) + momentum(&b);
    for _ in 0..200 {
        tidepool::sph::step_coupled(&mut [(&mut a, &mut sa), (&mut b, &mut sb)], &c, &[]).unwrap();
    }
    let (pa, pb) = (momentum(&a), momentum(&b));
    // b was at rest: all its momentum came from a, through the cross-fluid pressure.
    assert!(
        pb.x > 0.2 * p0.x,
        "fluid b gained only {:.4} of a's {:.4} kg m/s",
        pb.x,
        p0.x
    );
    let drift = (pa + pb - p0).length() / p0.length();
    assert!(drift < 1e-4, "total momentum drifted by {drift:.2e} of p0");
}

#[test]
fn two_fluids_of_the_same_water_move_as_one_fluid() {
    // The same particles as one fluid, or split into two coupled fluids: identical physics
    // (sums in another order only), so the positions agree to round-off amplified by 150 steps.
    let (mut a, mut b, c) = colliding_blocks(0.0);
    // The colour field is each fluid's own (two fluids have an interface where one has none).
    for f in [&mut a, &mut b] {
        let mut p = f.params().clone();
        p.models.surface_tension = false;
        p.models.track_surface = false;
        f.set_params(p).unwrap();
    }
    let mut positions = a.particles.position.clone();
    positions.extend_from_slice(&b.particles.position);
    let mut velocities = a.particles.velocity.clone();
    velocities.extend_from_slice(&b.particles.velocity);
    let mut one = Fluid::new(a.params().clone(), positions, Vec3::ZERO).unwrap();
    one.particles.velocity.copy_from_slice(&velocities);
    one.particles.velocity_half.copy_from_slice(&velocities);
    let na = a.len() as u32;
    let (mut sa, mut sb, mut so) = (Solver::new(), Solver::new(), Solver::new());
    for _ in 0..150 {
        tidepool::sph::step_coupled(&mut [(&mut a, &mut sa), (&mut b, &mut sb)], &c, &[]).unwrap();
        so.step(&mut one, &c, &[]).unwrap();
    }
    let mut by_id = vec![Vec3::ZERO; one.len()];
    for (id, x) in one.particles.id.iter().zip(&one.particles.position) {
        by_id[*id as usize] = *x;
    }
    let mut worst = 0.0_f32;
    for (id, x) in a.particles.id.iter().zip(&a.particles.position) {
        worst = worst.max((by_id[*id as usize] - *x).length());
    }
    for (id, x) in b.particles.id.iter().zip(&b.particles.position) {
        worst = worst.max((by_id[(*id + na) as usize] - *x).length());
    }
    assert!(
        worst < 1e-4,
        "split fluids differ from the single fluid by up to {worst:.2e} m after 0.15 s"
    );
}
