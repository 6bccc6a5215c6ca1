//! The same physical tests for every pressure solver of the ladder (Müller 2003, Tait,
//! DFSPH, PBF), written once and run per solver: a resting tank (density error, hydrostatic
//! pressure), a dam break (front speed, energy), and stability at the extremes (no NaN, no
//! particle lost or outside, bounded energy, and a warning where the input is unreasonable).

use glam::Vec3;
use tidepool::sph::health::{HealthInput, HealthMonitor, WarningKind, check};
use tidepool::sph::{
    BoxContainer, DfsphGradient, DfsphParams, FieldKind, Fluid, FluidParams, FluidStats,
    ForceField, PbfParams, PressureMethod, Solver, TaitParams, max_dt, scenario,
};

/// Steps `fluid` until `seconds`, checking its health every 10 steps.
fn run(
    fluid: &mut Fluid,
    container: &BoxContainer,
    fields: &[ForceField],
    seconds: f64,
    monitor: &mut HealthMonitor,
) -> Solver {
    let mut solver = Solver::new();
    run_with(&mut solver, fluid, container, fields, seconds, monitor);
    solver
}

/// The means of `measure` over `samples` moments 0.05 s apart after `start` (s), stepping the
/// scenario on to each (no fields).
fn time_mean<const N: usize>(
    solver: &mut Solver,
    s: &mut scenario::Scenario,
    monitor: &mut HealthMonitor,
    (start, samples): (f64, usize),
    mut measure: impl FnMut(&Fluid, &BoxContainer) -> [f64; N],
) -> [f64; N] {
    let mut mean = [0.0; N];
    for k in 1..=samples {
        let until = start + 0.05 * k as f64;
        run_with(solver, &mut s.fluid, &s.container, &[], until, monitor);
        for (m, v) in mean.iter_mut().zip(measure(&s.fluid, &s.container)) {
            *m += v / samples as f64;
        }
    }
    mean
}

/// [`run`] with a given workspace (kept across calls, with its warm start).
fn run_with(
    solver: &mut Solver,
    fluid: &mut Fluid,
    container: &BoxContainer,
    fields: &[ForceField],
    seconds: f64,
    monitor: &mut HealthMonitor,
) {
    let mut k = 0u64;
    while fluid.time() < seconds - 1e-9 {
        let choice = max_dt(fluid);
        solver.step(fluid, container, fields).expect("valid step");
        k += 1;
        if k.is_multiple_of(10) {
            let st = FluidStats::measure(fluid, container);
            monitor.record(check(&HealthInput {
                stats: &st,
                dt: choice.dt,
                h: fluid.kernels().h,
                choice: fluid.params().cfl.map(|_| choice),
                solve: &solver.last_solve,
                time: fluid.time(),
            }));
            monitor.record_energy(
                &st,
                fields.is_empty(),
                fluid.total_mass(),
                fluid.params().gravity.length() as f64,
                fluid.kernels().h as f64,
                fluid.time(),
            );
        }
    }
}

/// The least-squares slope of pressure against depth below the free surface, over the
/// particles at least `margin` from the walls, the floor and the surface, in Pa/m, and
/// those particles' mean density (kg/m³: at rest `dp/dd = ρ g` with the fluid's own
/// density, which a solver that leaves some compression keeps above ρ0).
fn hydrostatic_slope(fluid: &Fluid, c: &BoxContainer, margin: f32) -> (f64, f64) {
    let p = &fluid.particles;
    let top = p.highest().y;
    let (mut sx, mut sy, mut sxx, mut sxy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut rho = 0.0;
    for ((x, pr), r) in p.position.iter().zip(&p.pressure).zip(&p.density) {
        let inside = x.x > c.min.x + margin
            && x.z > c.min.z + margin
            && x.x < c.max.x - margin
            && x.z < c.max.z - margin
            && x.y > c.min.y + margin
            && x.y < top - margin;
        if inside {
            let (d, pr) = ((top - x.y) as f64, *pr as f64);
            sx += d;
            sy += pr;
            sxx += d * d;
            sxy += d * pr;
            rho += *r as f64;
            n += 1.0;
        }
    }
    assert!(n > 50.0, "only {n} interior particles");
    ((n * sxy - sx * sy) / (n * sxx - sx * sx), rho / n)
}

/// Layers of the profile of [`pressure_layers`] (enough for the 28 cm tank at 2 cm).
const LAYERS: usize = 16;

/// What [`pressure_layers`] returns: four rows of [`LAYERS`] values.
const PROFILE: usize = 4 * LAYERS;

/// The exported pressure ([`tidepool::sph::wall_pressure`], what the CSV carries) of the
/// layers of particles one spacing thick from the floor up, beside the hydrostatic pressure
/// there: the weight of the water above each particle over the floor's area (the particles
/// higher than it, half its own, `m g` each), which is `ρ0 g d` with `d` the depth that water
/// fills at rest density, whatever the free surface's shape. Rows: the exported pressure of
/// every particle of the layer, its hydrostatic pressure, the same two of the layer's
/// particles within h of a side wall.
fn pressure_layers(fluid: &Fluid, c: &BoxContainer) -> [f64; PROFILE] {
    let pressure = tidepool::sph::wall_pressure::extrapolated_pressure(fluid, c);
    let (s, h) = (fluid.params().spacing, fluid.params().smoothing_radius);
    let floor = (c.max.x - c.min.x) as f64 * (c.max.z - c.min.z) as f64;
    let weight = fluid.particle_mass() as f64 * 9.81 / floor;
    let position = &fluid.particles.position;
    let mut order: Vec<usize> = (0..position.len()).collect();
    order.sort_by(|&a, &b| position[b].y.total_cmp(&position[a].y));
    let mut sum = [0.0; PROFILE];
    let mut count = [0.0; PROFILE];
    for (above, &i) in order.iter().enumerate() {
        let x = position[i];
        let k = ((x.y - c.min.y) / s) as usize;
        if k >= LAYERS {
            continue;
        }
        let hydrostatic = (above as f64 + 0.5) * weight;
        let side = (x.x - c.min.x)
            .min(c.max.x - x.x)
            .min(x.z - c.min.z)
            .min(c.max.z - x.z);
        let rows: &[usize] = if side < h { &[0, 2] } else { &[0] };
        for &row in rows {
            sum[row * LAYERS + k] += pressure[i] as f64;
            sum[(row + 1) * LAYERS + k] += hydrostatic;
            count[row * LAYERS + k] += 1.0;
            count[(row + 1) * LAYERS + k] += 1.0;
        }
    }
    std::array::from_fn(|i| {
        if count[i] > 0.0 {
            sum[i] / count[i]
        } else {
            f64::NAN
        }
    })
}

/// Every layer of a settled tank whose water above is at least 2h deep (beyond the reach of
/// the free surface's missing neighbours), the floor's included, and the particles along its
/// side walls alone, read their hydrostatic pressure within `tolerance` (the time means
/// `mean` of [`pressure_layers`]).
fn exported_pressure_profile(name: &str, fluid: &Fluid, mean: &[f64], tolerance: f64) {
    let (s, h) = (
        fluid.params().spacing as f64,
        fluid.params().smoothing_radius as f64,
    );
    let shallowest = fluid.params().rest_density as f64 * 9.81 * 2.0 * h;
    let mut rows = Vec::new();
    let mut worst: (f64, String) = (0.0, String::new());
    for k in 0..LAYERS {
        let y = (k as f64 + 0.5) * s;
        for (what, row) in [("layer", 0), ("side walls", 2)] {
            let (p, want) = (mean[row * LAYERS + k], mean[(row + 1) * LAYERS + k]);
            if want.is_nan() || want < shallowest {
                continue;
            }
            let ratio = p / want;
            rows.push(format!("y {:.0} mm {what}: {ratio:.3}", y * 1e3));
            if !ratio.is_finite() || (ratio - 1.0).abs() > worst.0 {
                worst = (
                    (ratio - 1.0).abs(),
                    format!("{what} at y = {:.0} mm", y * 1e3),
                );
            }
        }
    }
    eprintln!("{name}: exported pressure / ρ0 g d: {}", rows.join(", "));
    assert!(
        worst.0 <= tolerance,
        "{name}: the exported pressure of the {} reads {:.1} % off ρ0 g d (at most {:.0} %); \
         layer by layer: {}",
        worst.1,
        worst.0 * 100.0,
        tolerance * 100.0,
        rows.join(", ")
    );
}

/// The checks every extreme case must pass, whatever its warnings.
fn assert_contained(name: &str, case: &str, fluid: &Fluid, c: &BoxContainer, n0: usize) {
    let st = FluidStats::measure(fluid, c);
    assert_eq!(st.nan_count, 0, "{name}, {case}: non-finite particles");
    assert_eq!(st.outside, 0, "{name}, {case}: particles outside the box");
    assert_eq!(fluid.len(), n0, "{name}, {case}: particle count changed");
}

/// The tests, instantiated once per solver below.
macro_rules! solver_tests {
    ($($module:ident: $params:expr, density_limit_pct: $limit:expr, hydrostatic_tolerance: $tol:expr, wall_pressure_tolerance: $wall:expr;)*) => {$(
        mod $module {
            use super::*;

            fn params() -> FluidParams {
                $params
            }

            #[test]
            fn resting_tank_holds_rest_density_with_hydrostatic_pressure() {
                resting_tank(stringify!($module), params(), $limit, $tol, $wall);
            }

            #[test]
            fn dam_break_front_runs_at_a_physical_speed_and_energy_never_grows() {
                dam_break(stringify!($module), params());
            }

            #[test]
            fn adaptive_steps_keep_extreme_inputs_stable() {
                extremes_with_cfl(stringify!($module), params());
            }

            #[test]
            fn the_loosest_setting_holds_a_dam_break() {
                loosest_setting_holds_a_dam_break(stringify!($module), params());
            }

            #[test]
            fn two_hundred_thousand_particles_step_without_loss() {
                huge_tank(stringify!($module), params(), $limit);
            }

            #[test]
            fn fixed_steps_ten_times_too_long_are_reported() {
                too_long_fixed_step(stringify!($module), params());
            }
        }
    )*};
}

solver_tests! {
    // Müller's stored pressure reads 4-9 % above the weight of the water at every depth (the
    // lattice's gradient factor, taken at rest, is not the settled tank's).
    muller2003: FluidParams::water(), density_limit_pct: 2.0, hydrostatic_tolerance: 0.05,
    wall_pressure_tolerance: 0.12;
    tait: FluidParams {
        method: PressureMethod::Tait(TaitParams::default()),
        cfl: Some(0.4),
        dt: 0.002,
        ..FluidParams::water()
    },
    // Tait damps the tank's sloshing mode (T ≈ 0.6 s, excited by the release from the
    // lattice) least: its 0.5 s mean slope measured 0.92-1.11 ρ0 g across runs and settings.
    density_limit_pct: 1.0, hydrostatic_tolerance: 0.15, wall_pressure_tolerance: 0.10;
    dfsph: FluidParams {
        method: PressureMethod::Dfsph(DfsphParams::default()),
        cfl: Some(0.4),
        dt: 0.005,
        ..FluidParams::water()
    }, density_limit_pct: 0.5, hydrostatic_tolerance: 0.05, wall_pressure_tolerance: 0.10;
    // DFSPH with the poly6 pair gradient (`dfsph.gradient: Poly6`).
    dfsph_poly6: FluidParams {
        method: PressureMethod::Dfsph(DfsphParams {
            gradient: DfsphGradient::Poly6,
            ..DfsphParams::default()
        }),
        cfl: Some(0.4),
        dt: 0.005,
        ..FluidParams::water()
    }, density_limit_pct: 0.5, hydrostatic_tolerance: 0.05, wall_pressure_tolerance: 0.10;
    // The play scenes' setting (`FluidParams::with_play_solver`): what a player sees.
    play: FluidParams::water().with_play_solver(),
    density_limit_pct: 0.5, hydrostatic_tolerance: 0.05, wall_pressure_tolerance: 0.10;
    pbf: FluidParams {
        method: PressureMethod::Pbf(PbfParams::default()),
        cfl: Some(0.4),
        dt: 0.005,
        ..FluidParams::water()
    },
    // Four Jacobi iterations (the paper's real-time setting) leave about 2 % compression; the
    // stored pressure is the λ's, without the tensile term's push, which holds up part of
    // the upper layers (they read up to 15 % low).
    density_limit_pct: 4.0, hydrostatic_tolerance: 0.05, wall_pressure_tolerance: 0.20;
}

fn resting_tank(name: &str, params: FluidParams, limit_pct: f64, tolerance: f64, wall: f64) {
    // 3000 particles, 28 cm of water: settle for 1 s, then measure over 1.5 s.
    let mut s = scenario::resting_tank(params, 3000, 1.0).unwrap();
    let n0 = s.fluid.len();
    let mut monitor = HealthMonitor::default();
    let mut solver = Solver::new();
    run_with(
        &mut solver,
        &mut s.fluid,
        &s.container,
        &[],
        1.0,
        &mut monitor,
    );
    // The pressure at rest is a time mean: the weakly compressible methods keep ringing
    // acoustically (Tait's instantaneous slope swings by ±10 % at 1-3 s), and PBF's λ is
    // noisy (its instantaneous slope ±15 %; the mean over 0.5 s 1.047 ρ g, over 1.5 s 1.038,
    // over 3 s 1.037). Measured over 1.5 s (2026-12-18): Müller 1.038, Tait 1.040, DFSPH
    // 1.034 (spiky pair gradient 0.990), PBF 1.037.
    let m: [f64; 2 + PROFILE] = time_mean(
        &mut solver,
        &mut s,
        &mut monitor,
        (1.0, 30),
        |fluid, container| {
            let (k, r) = hydrostatic_slope(fluid, container, 0.06);
            let mut out = [0.0; 2 + PROFILE];
            out[0] = k;
            out[1] = r;
            out[2..].copy_from_slice(&pressure_layers(fluid, container));
            out
        },
    );
    let (slope, rho) = (m[0], m[1]);
    exported_pressure_profile(name, &s.fluid, &m[2..], wall);
    assert_contained(name, "resting tank", &s.fluid, &s.container, n0);
    assert!(
        monitor.is_healthy(),
        "{name}: a resting tank raised {:?}",
        monitor.warnings()
    );
    let st = FluidStats::measure(&s.fluid, &s.container);
    assert!(
        st.density_error_mean_pct < limit_pct,
        "{name}: mean density error {:.3} % (limit {limit_pct} %)",
        st.density_error_mean_pct
    );
    let v_rms = (2.0 * st.kinetic_energy / (s.fluid.particle_mass() as f64 * n0 as f64)).sqrt();
    assert!(
        v_rms < 0.1 && st.max_speed < 0.5,
        "{name}: the tank still moves, rms {v_rms:.3} m/s, max {:.3} m/s",
        st.max_speed
    );
    // The exported pressure is physical for every solver: dp/dd = ρ g, the fluid's own
    // density (PBF's 4 iterations leave the interior 0.8 % dense).
    let rho0 = s.fluid.params().rest_density as f64;
    assert!(
        (slope / (rho * 9.81) - 1.0).abs() < tolerance,
        "{name}: mean dp/dd = {slope:.0} Pa/m = {:.3} ρ g ({:.3} ρ0 g; interior ρ = {:.3} ρ0), \
         expected ρ g within {:.0} %",
        slope / (rho * 9.81),
        slope / (rho0 * 9.81),
        rho / rho0,
        tolerance * 100.0
    );
}

fn dam_break(name: &str, params: FluidParams) {
    let mut s = scenario::dam_break(params, 2000).unwrap();
    let n0 = s.fluid.len();
    let height = s.fluid.particles.highest().y as f64;
    let x0 = s.fluid.particles.highest().x;
    let e0 = FluidStats::measure(&s.fluid, &s.container).mechanical_energy();
    let wall = s.container.max.x;
    let mut t_wall = None;
    let mut monitor = HealthMonitor::default();
    let mut solver = Solver::new();
    let mut t = 0.0;
    // The surge's leading edge (half a spacing beyond its front particles) every 0.02 s.
    let edge = 0.5 * s.fluid.params().spacing;
    let mut fronts = vec![(0.0, (surge_front(&s.fluid) + edge) as f64)];
    for _ in 0..50 {
        t += 0.02;
        run_with(
            &mut solver,
            &mut s.fluid,
            &s.container,
            &[],
            t,
            &mut monitor,
        );
        let st = FluidStats::measure(&s.fluid, &s.container);
        let e = st.mechanical_energy();
        // The lattice starts slightly over-dense against the walls; the stiffer methods turn
        // that stored energy into motion in the first steps (Tait: +3 %), then it decays.
        assert!(
            e <= e0 * 1.05,
            "{name}: energy grew to {:.4} E0 at t = {t:.2} s",
            e / e0
        );
        let front = s.fluid.particles.highest().x;
        fronts.push((t, (surge_front(&s.fluid) + edge) as f64));
        if t_wall.is_none() && front >= wall - 1e-4 {
            t_wall = Some(t);
        }
    }
    let rms = martin_moyce_rms(&fronts, fronts[0].1, wall as f64);
    eprintln!("{name}: surge front against Martin & Moyce (1952): RMS dZ {rms:.3}");
    assert!(
        rms < MARTIN_MOYCE_RMS,
        "{name}: the surge front is RMS dZ {rms:.3} off Martin & Moyce's (1952) measured \
         front, expected below {MARTIN_MOYCE_RMS}"
    );
    assert_contained(name, "dam break", &s.fluid, &s.container, n0);
    assert!(
        monitor.is_healthy(),
        "{name}: a dam break raised {:?}",
        monitor.warnings()
    );
    let t_wall = t_wall.unwrap_or_else(|| panic!("{name}: the front never reached the wall"));
    let speed = (wall - x0) as f64 / t_wall;
    let c = (9.81 * height).sqrt();
    assert!(
        speed < 2.0 * c && speed > 0.5 * c,
        "{name}: front speed {speed:.2} m/s, expected between {:.2} and {:.2} (√(gH) = {c:.2})",
        0.5 * c,
        2.0 * c
    );
}

/// Martin & Moyce (1952), "An experimental study of the collapse of liquid columns on a rigid
/// horizontal plane", Phil. Trans. R. Soc. A 244, fig. 3: the surge front of a column of width
/// a = 2.25 in and height 2a (n² = 2), as (T, Z) = (t √(2g/a), z/a), z the front's distance
/// from the column's back wall.
const MARTIN_MOYCE: [(f64, f64); 15] = [
    (0.832, 1.217),
    (1.219, 1.474),
    (1.997, 2.292),
    (2.547, 2.995),
    (3.345, 4.134),
    (4.034, 4.944),
    (4.418, 5.881),
    (5.091, 6.980),
    (5.685, 7.945),
    (6.306, 8.966),
    (6.822, 9.986),
    (7.439, 10.963),
    (8.031, 11.977),
    (8.633, 13.005),
    (9.237, 13.970),
];

/// The most RMS dZ a solver's dam-break front may stray from [`MARTIN_MOYCE`] (the solvers'
/// own figures are in docs/physics.md, "A dam break").
const MARTIN_MOYCE_RMS: f64 = 0.2;

/// The surge front of a dam break: the 99th percentile of the particles' x, so that the few
/// particles sprayed ahead of the surge do not count as its front.
fn surge_front(fluid: &Fluid) -> f32 {
    let mut xs: Vec<f32> = fluid.particles.position.iter().map(|p| p.x).collect();
    xs.sort_by(f32::total_cmp);
    xs[(xs.len() - 1) * 99 / 100]
}

/// The RMS of the front's `Z` against [`MARTIN_MOYCE`]'s at their `T`, over the points whose
/// front is still short of the far wall (a quarter column width before it). `fronts` holds
/// (t, front x) from the release, `a` is the column's width and `wall` the far wall's x.
fn martin_moyce_rms(fronts: &[(f64, f64)], a: f64, wall: f64) -> f64 {
    let scale = (2.0 * 9.81 / a).sqrt();
    let z_at = |tt: f64| {
        let t = tt / scale;
        let i = fronts
            .partition_point(|&(ti, _)| ti <= t)
            .clamp(1, fronts.len() - 1);
        let ((t0, x0), (t1, x1)) = (fronts[i - 1], fronts[i]);
        (x0 + (x1 - x0) * (t - t0) / (t1 - t0)) / a
    };
    let points: Vec<f64> = MARTIN_MOYCE
        .iter()
        .filter(|&&(_, z)| z < wall / a - 0.25)
        .map(|&(tt, z)| z_at(tt) - z)
        .collect();
    assert!(
        points.len() >= 3,
        "too few of Martin & Moyce's points in the tank"
    );
    (points.iter().map(|d| d * d).sum::<f64>() / points.len() as f64).sqrt()
}

/// A small tank for the extreme cases: about 500 particles, 16 cm deep.
fn small_tank(params: FluidParams) -> scenario::Scenario {
    scenario::resting_tank(params, 500, 1.0).unwrap()
}

/// The bound on the speed a fluid of height `h` in gravity `g` can reach, with a margin for
/// splashes: 3 √(2 g h) + 1 m/s.
fn speed_bound(g: f32, h: f32) -> f64 {
    3.0 * (2.0 * g as f64 * h as f64).sqrt() + 1.0
}

fn extremes_with_cfl(name: &str, base: FluidParams) {
    let with_cfl = |p: FluidParams| FluidParams {
        cfl: Some(0.4),
        dt: p.dt.max(0.002),
        ..p
    };
    type Edit = fn(&mut FluidParams);
    let cases: Vec<(&str, Edit, bool, f64)> = vec![
        // (case, edit, must not blow up: no density-error, Courant or non-finite warning,
        // simulated seconds: the stiff cases take dt of tens of µs)
        ("dt × 10", |p| p.dt *= 10.0, true, 0.3),
        (
            "stiffness × 1000",
            |p| {
                p.gas_constant *= 1000.0;
                if let PressureMethod::Tait(t) = &mut p.method {
                    t.speed_of_sound *= 1000f32.sqrt();
                }
            },
            true,
            0.05,
        ),
        (
            "stiffness ÷ 1000",
            |p| {
                p.gas_constant /= 1000.0;
                if let PressureMethod::Tait(t) = &mut p.method {
                    t.speed_of_sound /= 1000f32.sqrt();
                }
            },
            false,
            0.3,
        ),
        ("viscosity 0", |p| p.viscosity = 0.0, true, 0.3),
        ("viscosity × 1000", |p| p.viscosity *= 1000.0, true, 0.02),
        (
            "surface tension × 100",
            |p| p.surface_tension *= 100.0,
            true,
            0.3,
        ),
        (
            "surface tension × 100 as Akinci 2013's pair forces",
            |p| {
                p.surface_tension *= 100.0;
                p.tension_model = tidepool::sph::TensionModel::Akinci2013;
            },
            true,
            0.3,
        ),
        ("gravity 0", |p| p.gravity = Vec3::ZERO, true, 0.3),
        ("gravity × 50", |p| p.gravity *= 50.0, false, 0.1),
        (
            "gravity sideways",
            |p| p.gravity = Vec3::new(9.81, 0.0, 0.0),
            true,
            0.3,
        ),
    ];
    for (case, edit, healthy, seconds) in cases {
        let mut p = with_cfl(base.clone());
        edit(&mut p);
        let g = p.gravity.length().max(9.81);
        let mut s = small_tank(p);
        let n0 = s.fluid.len();
        let mut monitor = HealthMonitor::default();
        run(&mut s.fluid, &s.container, &[], seconds, &mut monitor);
        assert_contained(name, case, &s.fluid, &s.container, n0);
        let st = FluidStats::measure(&s.fluid, &s.container);
        // A stiff fluid turns the lattice's small over-density at the walls into a violent
        // but physical pop; it must stay below its own speed of sound.
        let bound = match (
            case,
            tidepool::sph::pressure::eos::sound_speed(s.fluid.params()),
        ) {
            ("stiffness × 1000", Some(c)) => c as f64,
            _ => speed_bound(g, s.container.max.y),
        };
        assert!(
            st.max_speed < bound,
            "{name}, {case}: max speed {:.1} m/s above {bound:.1}",
            st.max_speed
        );
        if healthy {
            assert!(
                !monitor.warnings().iter().any(|(w, _)| matches!(
                    w.kind,
                    WarningKind::DensityError | WarningKind::Courant | WarningKind::NonFinite
                )),
                "{name}, {case}: blew up with cfl set: {:?}",
                monitor.warnings()
            );
        }
    }
    // A force field of 10⁴ g over the whole tank, with adaptive steps.
    let mut s = small_tank(with_cfl(base.clone()));
    let n0 = s.fluid.len();
    let centre = 0.5 * (s.container.min + s.container.max);
    let field = ForceField::new(FieldKind::Radial, centre, 0.1, 9.81e4).unwrap();
    let mut monitor = HealthMonitor::default();
    run(&mut s.fluid, &s.container, &[field], 0.05, &mut monitor);
    assert_contained(name, "field of 10⁴ g", &s.fluid, &s.container, n0);
    // Coincident particles and overlapping blocks: 100 doubled particles.
    let mut p = with_cfl(base.clone());
    p.dt = p.dt.min(0.005);
    let mut s = small_tank(p);
    let doubles: Vec<Vec3> = s.fluid.particles.position[..100].to_vec();
    s.fluid.add_particles(&doubles, Vec3::ZERO).unwrap();
    let n0 = s.fluid.len();
    let mut monitor = HealthMonitor::default();
    run(&mut s.fluid, &s.container, &[], 0.3, &mut monitor);
    assert_contained(name, "coincident particles", &s.fluid, &s.container, n0);
    // One particle and none.
    for n in [0, 1] {
        let mut f = Fluid::new(
            with_cfl(base.clone()),
            vec![Vec3::splat(0.1); n],
            Vec3::ZERO,
        )
        .unwrap();
        let c = BoxContainer::new(Vec3::ZERO, Vec3::splat(0.2), 0.0).unwrap();
        let mut monitor = HealthMonitor::default();
        run(&mut f, &c, &[], 0.3, &mut monitor);
        assert_contained(name, &format!("{n} particles"), &f, &c, n);
        if n == 1 {
            // Free fall for 0.3 s from 10 cm: it lands on the floor and stays.
            assert!(
                f.particles.position[0].y < 0.01,
                "{name}: the lone particle is at {}",
                f.particles.position[0]
            );
        }
    }
}

/// The loosest setting the method accepts, on a dam break (for the explicit methods, their
/// softest state equation that still holds the column: Müller's k ÷ 4, Tait's c = 15 m/s).
fn loosest_setting_holds_a_dam_break(name: &str, base: FluidParams) {
    let mut p = FluidParams {
        cfl: Some(0.4),
        dt: base.dt.max(0.002),
        ..base
    };
    match &mut p.method {
        PressureMethod::Muller2003 => p.gas_constant /= 4.0,
        PressureMethod::Tait(t) => t.speed_of_sound = 15.0,
        PressureMethod::Dfsph(d) => {
            d.density_tolerance_pct = tidepool::sph::pressure::MAX_TOLERANCE_PCT;
            d.divergence_tolerance_pct = tidepool::sph::pressure::MAX_TOLERANCE_PCT;
        }
        PressureMethod::Pbf(b) => b.iterations = 1,
    }
    p.validate().expect("the loosest setting is accepted");
    let mut s = scenario::dam_break(p, 1000).unwrap();
    let n0 = s.fluid.len();
    let mut monitor = HealthMonitor::default();
    run(&mut s.fluid, &s.container, &[], 0.6, &mut monitor);
    assert_contained(name, "loosest setting", &s.fluid, &s.container, n0);
    assert!(
        monitor.is_healthy(),
        "{name}: the loosest setting raised {:?}",
        monitor.warnings()
    );
}

/// The largest case: a tank of 200k particles (58 × 58 × 58 cm of water) for a few
/// adaptive steps from rest: nothing lost, nothing outside, no warning, and the mean
/// compression within the solver's resting-tank limit (PBF's 4 iterations let the 58 cm column
/// settle by 1.8 % in its first 80 ms).
fn huge_tank(name: &str, base: FluidParams, limit_pct: f64) {
    let p = FluidParams {
        cfl: Some(0.4),
        dt: base.dt.max(0.002),
        ..base
    };
    let mut s = scenario::resting_tank(p, 200_000, 1.0).unwrap();
    let n0 = s.fluid.len();
    assert!(n0 >= 190_000, "{name}: only {n0} particles");
    let mut monitor = HealthMonitor::default();
    let mut solver = Solver::new();
    for _ in 0..10 {
        solver
            .step(&mut s.fluid, &s.container, &[])
            .expect("valid step");
    }
    let st = FluidStats::measure(&s.fluid, &s.container);
    monitor.record(check(&HealthInput {
        stats: &st,
        dt: max_dt(&s.fluid).dt,
        h: s.fluid.kernels().h,
        choice: None,
        solve: &solver.last_solve,
        time: s.fluid.time(),
    }));
    assert_contained(name, "200k particles", &s.fluid, &s.container, n0);
    assert!(
        monitor.is_healthy(),
        "{name}: 200k particles raised {:?}",
        monitor.warnings()
    );
    assert!(
        st.compression_mean_pct < limit_pct,
        "{name}: 200k particles at rest compressed by {:.3} % on average (limit {limit_pct} %)",
        st.compression_mean_pct
    );
}

fn too_long_fixed_step(name: &str, base: FluidParams) {
    // Ten times the step each method is stable at, fixed: the run must say it blew up.
    let mut p = FluidParams { cfl: None, ..base };
    p.dt = match p.method {
        PressureMethod::Muller2003 => 0.01,
        PressureMethod::Tait(_) => 0.005,
        PressureMethod::Dfsph(_) => 0.05,
        PressureMethod::Pbf(_) => 0.08,
    };
    // At least 20 steps: health is checked every 10.
    let seconds = (20.0 * p.dt as f64).max(0.5);
    let mut s = scenario::dam_break(p, 1000).unwrap();
    let n0 = s.fluid.len();
    let mut monitor = HealthMonitor::default();
    run(&mut s.fluid, &s.container, &[], seconds, &mut monitor);
    assert_contained(name, "dt × 10", &s.fluid, &s.container, n0);
    assert!(
        !monitor.is_healthy(),
        "{name}: a dam break at ten times its stable dt raised no warning"
    );
}

/// DFSPH at the play scenes' setting (0.2 %, Courant 0.6, steps up to 10 ms) in a tank 32 cm
/// deep: the step controller's force criterion must keep reading DFSPH's pressure
/// acceleration (its running mean, `timestep::acceleration_mean_weight`), which is what
/// holds deep water at long steps. Measured: 30 mm/s rms and 0.43 % compression over the
/// last second; on the driving acceleration alone 120 mm/s and 0.95 % (a 40 cm tank boiled
/// at 0.9 m/s).
#[test]
fn a_deep_dfsph_tank_at_the_play_setting_stays_calm() {
    let params = FluidParams::water().with_play_solver();
    let mut s = scenario::resting_tank(params, 4000, 1.0).unwrap();
    let n0 = s.fluid.len();
    let mut monitor = HealthMonitor::default();
    let mut solver = run(&mut s.fluid, &s.container, &[], 2.0, &mut monitor);
    let [rms, compression] = time_mean(
        &mut solver,
        &mut s,
        &mut monitor,
        (2.0, 20),
        |fluid, container| {
            let st = FluidStats::measure(fluid, container);
            let rms = (2.0 * st.kinetic_energy / (fluid.particle_mass() as f64 * n0 as f64)).sqrt();
            [rms, st.compression_mean_pct]
        },
    );
    assert_contained("dfsph", "deep tank", &s.fluid, &s.container, n0);
    assert!(
        monitor.is_healthy(),
        "the deep tank raised {:?}",
        monitor.warnings()
    );
    assert!(
        rms < 0.06 && compression < 0.7,
        "a 32 cm DFSPH tank at the play setting boils: rms {:.1} mm/s, compression {compression:.2} % \
         over its third second (calm: 30 mm/s, 0.43 %)",
        rms * 1e3
    );
}
