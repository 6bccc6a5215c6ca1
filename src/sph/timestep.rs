//! The time-step controller: with [`FluidParams::cfl`] set, each step takes the largest dt
//! that every stability criterion of the fluid's method allows, within
//! [`FluidParams::dt_min`] .. [`FluidParams::dt`]; without it, every step is `dt`.
//!
//! Criteria (h the smoothing radius, C the Courant number):
//! - Courant: `dt ≤ C h / (c + v_max)`, with `c` the speed of sound of the explicit methods
//!   ([`super::pressure::eos::sound_speed`]) and 0 for the implicit ones, which need only the
//!   flow speed (Bender & Koschier 2017, section 4);
//! - forces: `dt ≤ 0.25 √(h / a_max)` with the last step's largest acceleration (Monaghan
//!   1992, "Smoothed particle hydrodynamics", ARAA 30, eq. 4.12; Becker & Teschner 2007,
//!   eq. 9), for the implicit methods too (a strong force field would otherwise throw
//!   particles across the tank in one step), and of the force fields acting on the coming
//!   step ([`max_dt_with`]: the first step from rest has no last acceleration). For the
//!   implicit methods `a_max` is what drove their last step (non-pressure forces, gravity,
//!   fields), for DFSPH at least a running mean of its steps' largest acceleration, pressure
//!   included ([`ImplicitAcceleration`]): DFSPH's pressure acceleration is what holds a deep
//!   tank, so it bounds the step too, but a step that followed its peaks down and up would
//!   pump the water under a heavy floating body;
//! - viscosity: `dt ≤ 0.04 h² ρ0 / μ`, the explicit diffusion limit of eq. 14: the viscosity
//!   kernel's Laplacian (eq. 22) summed over a full neighbourhood is `15 ν / h²`, a pair's
//!   stiffest mode decays at up to twice that, and explicit Euler needs `dt λ < 2` (Monaghan's
//!   usual 0.125 h² ρ0/μ is beyond that bound for very viscous fluids);
//! - surface tension: `dt ≤ √(ρ0 h³ / (2π σ))` (Brackbill, Kothe & Zemach 1992, eq. 61).

use super::fields::ForceField;
use super::fluid::Fluid;
pub use super::fluid::ImplicitAcceleration;
use super::params::FluidParams;
use super::pressure::PressureMethod;
use super::pressure::eos::sound_speed;
use glam::Vec3;
use rayon::prelude::*;

/// The weight of the newest step in DFSPH's [`ImplicitAcceleration::mean`] (a memory of about
/// ten steps). Measured (docs/journal/2026-12-13-benchmarks.md, "Buoyancy"): the buoyancy
/// study's 40 cm cube pair bobbed at 140 mm/s rms following the last step's acceleration and
/// floats at 2.5 mm/s with this mean; a 40 cm deep tank at the play scenes' setting stays at 40
/// mm/s rms (52 before; 0.9 m/s on the driving acceleration alone); 0.05 moved PBF's and
/// DFSPH's small bodies' rows by 2-6 points, 0.2 let the cube bob again (31 mm/s).
pub const DFSPH_ACCELERATION_MEAN_WEIGHT: f32 = 0.1;

/// The weight of the newest step in the running mean of `method`'s largest acceleration,
/// `None` where the force criterion reads only what drove the step: PBF, whose position
/// projection has no explicit stiffness to keep stable (a 40 cm deep tank at its setting is
/// as calm either way, 15-16 mm/s rms, and its 40 cm pairs float still instead of bobbing
/// at 456-825 mm/s rms). Explicit methods keep no mean (their criterion reads the last
/// step's acceleration).
pub fn acceleration_mean_weight(method: &PressureMethod) -> Option<f32> {
    match method {
        PressureMethod::Dfsph(_) => Some(DFSPH_ACCELERATION_MEAN_WEIGHT),
        _ => None,
    }
}

/// The step the controller chose, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DtChoice {
    /// The step in seconds.
    pub dt: f32,
    /// The criterion that set it: `"fixed"`, `"max"` (dt), `"courant"`, `"forces"`,
    /// `"viscosity"`, `"surface_tension"` or `"min"` (dt_min: the criteria wanted less).
    pub limit: &'static str,
    /// What the criteria allowed before the clamp to `dt_min .. dt`, in seconds.
    pub wanted: f32,
}

/// The largest speed and acceleration of `fluid`'s particles (the last step's acceleration).
pub fn extremes(fluid: &Fluid) -> (f32, f32) {
    let p = &fluid.particles;
    let max2 = |v: &[Vec3]| largest(v, fluid.threads(), |x| x.length_squared());
    (max2(&p.velocity).sqrt(), max2(&p.acceleration).sqrt())
}

/// The largest `f(x)` over `xs` (0 for none), on rayon's pool if `parallel` and there are
/// enough to split: a pass of one piece would only pay the pool's wake-up (dearer from a
/// thread outside the pool, where the plugin's clock asks for the step).
fn largest<T: Sync>(xs: &[T], parallel: bool, f: impl Fn(&T) -> f32 + Sync + Send) -> f32 {
    const PIECE: usize = 4096;
    if parallel && xs.len() >= 2 * PIECE {
        xs.par_iter()
            .with_min_len(PIECE)
            .map(f)
            .reduce(|| 0.0, f32::max)
    } else {
        xs.iter().map(f).fold(0.0, f32::max)
    }
}

/// The step `fluid` may take next (see the module documentation).
pub fn max_dt(fluid: &Fluid) -> DtChoice {
    let params = fluid.params();
    let Some(c) = params.cfl else {
        return DtChoice {
            dt: params.dt,
            limit: "fixed",
            wanted: params.dt,
        };
    };
    let (v_max, a_max) = extremes(fluid);
    let a_max = fluid.implicit_acceleration.map_or(a_max, |i| i.criterion());
    choose(params, c, v_max, a_max)
}

/// [`max_dt`] with `fields` acting on the coming step: their acceleration at the particles
/// (and gravity) also limits it by the force criterion, where the last step's acceleration
/// does not include them yet (the first step, a field just switched on).
pub fn max_dt_with(fluid: &Fluid, fields: &[ForceField]) -> DtChoice {
    let params = fluid.params();
    let Some(c) = params.cfl else {
        return max_dt(fluid);
    };
    let (v_max, a_max) = extremes(fluid);
    let mut a = fluid.implicit_acceleration.map_or(a_max, |i| i.criterion());
    if !fields.is_empty() {
        let g = if params.models.gravity {
            params.gravity
        } else {
            Vec3::ZERO
        };
        let at = |x: &Vec3| {
            fields
                .iter()
                .fold(g, |acc, f| acc + f.acceleration(*x))
                .length_squared()
        };
        let max2 = largest(&fluid.particles.position, fluid.threads(), at);
        a = a.max(max2.sqrt());
    }
    choose(params, c, v_max, a)
}

/// [`max_dt`] for given extremes (Courant number `c`, largest speed and acceleration).
pub fn choose(params: &FluidParams, c: f32, v_max: f32, a_max: f32) -> DtChoice {
    let h = params.smoothing_radius;
    let mut best = (f32::INFINITY, "max");
    let mut limit = |dt: f32, name: &'static str| {
        if dt.is_finite() && dt < best.0 {
            best = (dt, name);
        } else if dt.is_nan() {
            best = (0.0, name);
        }
    };
    let sound = sound_speed(params).unwrap_or(0.0);
    let speed = sound
        + if v_max.is_finite() {
            v_max
        } else {
            f32::INFINITY
        };
    if speed > 0.0 {
        limit(c * h / speed, "courant");
    }
    if a_max > 0.0 {
        limit(0.25 * (h / a_max).sqrt(), "forces");
    }
    if params.models.viscosity && params.viscosity > 0.0 {
        limit(
            0.04 * h * h * params.rest_density / params.viscosity,
            "viscosity",
        );
    }
    if params.models.surface_tension && params.surface_tension > 0.0 {
        limit(
            (params.rest_density * h * h * h
                / (2.0 * std::f32::consts::PI * params.surface_tension))
                .sqrt(),
            "surface_tension",
        );
    }
    let (wanted, name) = best;
    if wanted >= params.dt {
        DtChoice {
            dt: params.dt,
            limit: "max",
            wanted,
        }
    } else if wanted < params.dt_min {
        DtChoice {
            dt: params.dt_min,
            limit: "min",
            wanted,
        }
    } else {
        DtChoice {
            dt: wanted,
            limit: name,
            wanted,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::pressure::{DfsphParams, PressureMethod};

    #[test]
    fn each_criterion_limits_the_step() {
        let mut p = FluidParams::water();
        p.dt = 0.01;
        // Müller at rest: the sound speed √(k/2) = 14.1 m/s sets dt = 0.4 h / c = 1.13 ms.
        let d = choose(&p, 0.4, 0.0, 9.81);
        assert_eq!(d.limit, "courant");
        assert!((d.dt - 0.4 * 0.04 / 200f32.sqrt()).abs() < 1e-6, "{d:?}");
        // DFSPH at rest: no sound speed, nothing limits below dt.
        p.method = PressureMethod::Dfsph(DfsphParams::default());
        let d = choose(&p, 0.4, 0.0, 9.81);
        assert_eq!((d.dt, d.limit), (0.01, "max"));
        // ... and at 4 m/s the Courant limit 0.4 h / v = 4 ms.
        let d = choose(&p, 0.4, 4.0, 9.81);
        assert_eq!(d.limit, "courant");
        assert!((d.dt - 0.004).abs() < 1e-6, "{d:?}");
        // Viscosity × 1000: 0.04 h² ρ0 / μ = 32 µs.
        p.viscosity = 2000.0;
        let d = choose(&p, 0.4, 0.0, 9.81);
        assert_eq!(d.limit, "viscosity");
        assert!(
            (d.dt - 0.04 * 0.0016 * 998.29 / 2000.0).abs() < 1e-7,
            "{d:?}"
        );
        // Below dt_min the step is dt_min, and says so.
        p.dt_min = 0.001;
        let d = choose(&p, 0.4, 0.0, 9.81);
        assert_eq!((d.dt, d.limit), (0.001, "min"));
        assert!(d.wanted < 0.001);
        // A non-finite speed (a diverged state) gives the smallest step.
        let d = choose(&p, 0.4, f32::NAN, 9.81);
        assert_eq!(d.limit, "min");
    }

    #[test]
    fn implicit_methods_step_by_what_drove_them_dfsph_by_a_mean_of_its_acceleration_too() {
        use crate::sph::pressure::PbfParams;
        use crate::sph::scenario::resting_tank;
        use crate::sph::step::Solver;
        let g = 9.81;
        for method in [
            PressureMethod::Dfsph(DfsphParams::default()),
            PressureMethod::Pbf(PbfParams::default()),
        ] {
            let params = FluidParams {
                method,
                cfl: Some(0.4),
                dt: 0.005,
                ..FluidParams::water()
            };
            let mut s = resting_tank(params.clone(), 1000, 1.0).unwrap();
            let mut solver = Solver::new();
            let mut mean = None;
            for k in 0..20 {
                solver.step(&mut s.fluid, &s.container, &[]).unwrap();
                let (v_max, largest) = extremes(&s.fluid);
                let i = s.fluid.implicit_acceleration.expect("the solve ran");
                // Gravity, viscosity and tension drove the tank.
                assert!(
                    (0.9 * g..3.0 * g).contains(&i.driving),
                    "{method:?}, step {k}: driving acceleration {} m/s²",
                    i.driving
                );
                match acceleration_mean_weight(&method) {
                    Some(w) => {
                        let expected = mean.map_or(largest, |m| w * largest + (1.0 - w) * m);
                        let got = i.mean.expect("DFSPH keeps a mean");
                        assert!(
                            (got - expected).abs() <= 1e-5 * expected,
                            "{method:?}, step {k}: mean {got} against {expected}"
                        );
                        mean = Some(got);
                    }
                    None => assert_eq!(i.mean, None, "{method:?} keeps no mean"),
                }
                assert_eq!(
                    max_dt(&s.fluid),
                    choose(&params, 0.4, v_max, i.criterion()),
                    "{method:?}, step {k}: the step follows the criterion's acceleration"
                );
            }
        }
    }

    #[test]
    fn the_mean_starts_at_the_step_where_none_was_kept_and_pbf_keeps_none() {
        let a = |driving, mean| ImplicitAcceleration { driving, mean };
        // First step, and the first DFSPH step after PBF: the mean starts at the step's own.
        for previous in [None, Some(a(10.0, None))] {
            let i = ImplicitAcceleration::after(previous, 10.0, 50.0, Some(0.1));
            assert_eq!(i.mean, Some(50.0), "after {previous:?}");
            assert_eq!(i.criterion(), 50.0);
        }
        // A peak moves the mean by its weight only; a driving acceleration above it wins.
        let i = ImplicitAcceleration::after(Some(a(10.0, Some(100.0))), 10.0, 200.0, Some(0.1));
        assert!((i.mean.unwrap() - 110.0).abs() < 1e-4, "{i:?}");
        let i = ImplicitAcceleration::after(Some(a(10.0, Some(100.0))), 300.0, 200.0, Some(0.1));
        assert_eq!(i.criterion(), 300.0);
        // PBF: the driving acceleration alone, whatever its pressure did.
        let i = ImplicitAcceleration::after(Some(a(10.0, Some(100.0))), 12.0, 900.0, None);
        assert_eq!((i.mean, i.criterion()), (None, 12.0));
    }

    #[test]
    fn a_field_switched_on_limits_the_coming_step() {
        use crate::sph::fields::{FieldKind, ForceField};
        use crate::sph::scenario::resting_tank;
        let params = FluidParams {
            method: PressureMethod::Dfsph(DfsphParams::default()),
            cfl: Some(0.4),
            dt: 0.005,
            ..FluidParams::water()
        };
        // From rest: no last acceleration, so without the fields nothing but dt limits it.
        let s = resting_tank(params.clone(), 1000, 1.0).unwrap();
        assert_eq!(max_dt_with(&s.fluid, &[]), max_dt(&s.fluid));
        assert_eq!(max_dt(&s.fluid).limit, "max");
        // A field of 50 g across the tank: the force criterion at 50 g (its centre on a
        // particle, where it is strongest).
        let g = 9.81;
        let field = ForceField::new(
            FieldKind::Directional { direction: Vec3::X },
            s.fluid.particles.position[0],
            1.0,
            50.0 * g,
        )
        .unwrap();
        let d = max_dt_with(&s.fluid, &[field]);
        assert_eq!(d.limit, "forces", "{d:?}");
        let a = (50.0 * g * Vec3::X + params.gravity).length();
        assert!(
            (d.dt - 0.25 * (params.smoothing_radius / a).sqrt()).abs() < 1e-6,
            "{d:?} under a 50 g field"
        );
        // Out of reach of every particle, only gravity's acceleration is left of it.
        let far = ForceField::new(
            FieldKind::Directional { direction: Vec3::X },
            Vec3::splat(50.0),
            1.0,
            50.0 * g,
        )
        .unwrap();
        let d = max_dt_with(&s.fluid, &[far]);
        assert!(
            (d.wanted - 0.25 * (params.smoothing_radius / g).sqrt()).abs() < 1e-6,
            "{d:?} with a field out of reach"
        );
    }
}
