//! What each model costs (`tidepool bench models`): the same dam break stepped with the
//! models switched on one at a time, and with a rigid body, a force field and an emitter
//! added, so that each row's difference to the one above is that model's price, and a model
//! a scene does not use is seen to cost nothing.

use super::BenchError;
use crate::sph::rigid::{BodyMotion, RigidBoundary, Shape};
use crate::sph::{
    Emitter, FieldKind, FluidParams, ForceField, Models, Solver, StageTimings, TensionModel,
    scenario,
};
use glam::{Quat, Vec3};
use std::fmt::Write;

/// One measured configuration.
#[derive(Clone, Debug)]
pub struct ModelRow {
    /// What is on.
    pub name: &'static str,
    /// Particles at the end.
    pub particles: usize,
    /// Timed steps.
    pub steps: usize,
    /// Particle-steps timed (particles change with an emitter).
    pub particle_steps: u64,
    /// Summed stage timings.
    pub timings: StageTimings,
}

impl ModelRow {
    /// Nanoseconds per particle-step of the whole step.
    pub fn ns_per_particle_step(&self) -> f64 {
        self.timings.total().as_secs_f64() * 1e9 / self.particle_steps.max(1) as f64
    }
}

/// What a configuration adds to the dam break.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Extra {
    None,
    Body,
    Field,
    Emitter,
    /// Surface tension as Akinci et al. 2013's pair forces instead of eq. 19.
    AkinciTension,
}

/// Runs the configurations on a dam break of about `n` particles: `warmup` untimed steps,
/// then `steps` timed ones each, three times, keeping the fastest.
pub fn run(n: usize, warmup: usize, steps: usize) -> Result<Vec<ModelRow>, BenchError> {
    let off = Models {
        pressure: true,
        viscosity: false,
        surface_tension: false,
        track_surface: false,
        gravity: true,
    };
    let configs: [(&'static str, Models, Extra); 8] = [
        ("pressure and gravity only", off, Extra::None),
        (
            "+ viscosity",
            Models {
                viscosity: true,
                ..off
            },
            Extra::None,
        ),
        (
            "+ surface tracking (colour field)",
            Models {
                viscosity: true,
                track_surface: true,
                ..off
            },
            Extra::None,
        ),
        (
            "+ surface tension (all models: the default)",
            Models::default(),
            Extra::None,
        ),
        (
            "default, tension as Akinci 2013's pair forces (not eq. 19)",
            Models::default(),
            Extra::AkinciTension,
        ),
        (
            "default + a rigid ball (coupling)",
            Models::default(),
            Extra::Body,
        ),
        ("default + a force field", Models::default(), Extra::Field),
        ("default + an emitter", Models::default(), Extra::Emitter),
    ];
    let mut rows = Vec::new();
    for (name, models, extra) in configs {
        rows.extend(super::fastest_of(
            3,
            || run_one(name, models, extra, n, warmup, steps),
            ModelRow::ns_per_particle_step,
        )?);
    }
    Ok(rows)
}

fn run_one(
    name: &'static str,
    models: Models,
    extra: Extra,
    n: usize,
    warmup: usize,
    steps: usize,
) -> Result<ModelRow, BenchError> {
    let tension_model = if extra == Extra::AkinciTension {
        TensionModel::Akinci2013
    } else {
        TensionModel::Muller2003
    };
    let params = FluidParams {
        models,
        tension_model,
        ..FluidParams::water()
    };
    let mut s = scenario::dam_break(params.clone(), n)?;
    let (lo, hi) = (s.container.min, s.container.max);
    let centre = 0.5 * (lo + hi);
    // A ball resting on the floor in the surge's path, a swirl over the far half, a tap
    // above the far end: each where the flow reaches it within the run.
    let ball = RigidBoundary::new(
        Shape::Ball {
            radius: 0.2 * (hi.y - lo.y),
        },
        &params,
    )?;
    let ball_at = Vec3::new(
        lo.x + 0.6 * (hi.x - lo.x),
        lo.y + 0.2 * (hi.y - lo.y),
        centre.z,
    );
    let fields = match extra {
        Extra::Field => vec![ForceField::new(
            FieldKind::Swirl { axis: Vec3::Y },
            ball_at,
            0.5 * (hi.x - lo.x),
            20.0,
        )?],
        _ => Vec::new(),
    };
    let mut emitter = Emitter::new(
        Vec3::new(
            lo.x + 0.8 * (hi.x - lo.x),
            lo.y + 0.9 * (hi.y - lo.y),
            centre.z,
        ),
        Vec3::NEG_Y,
        1.0,
        2000.0,
        2.0 * params.spacing,
        0.0,
        None,
        n as u64,
    );
    let mut solver = Solver::new();
    let (mut particle_steps, mut timed) = (0u64, false);
    for k in 0..warmup + steps {
        if k == warmup {
            solver.reset_timings();
            timed = true;
        }
        if extra == Extra::Body {
            let bodies = solver.bodies_mut();
            bodies.clear();
            bodies.add(&ball, BodyMotion::at_rest(ball_at, Quat::IDENTITY));
        }
        if extra == Extra::Emitter {
            let dt = s.fluid.params().dt as f64;
            emitter.emit(&mut s.fluid, dt)?;
        }
        if timed {
            particle_steps += s.fluid.len() as u64;
        }
        solver.step(&mut s.fluid, &s.container, &fields)?;
    }
    Ok(ModelRow {
        name,
        particles: s.fluid.len(),
        steps,
        particle_steps,
        timings: solver.total,
    })
}

/// `tidepool bench models`: runs [`run`] on `n` particles (the command line's default
/// 10 000), `steps` timed steps after 50, and prints [`markdown`].
pub fn report(n: usize, steps: usize) -> Result<(), BenchError> {
    let steps = steps.max(1);
    let rows = run(n, 50, steps)?;
    print!("{}", markdown(&rows));
    Ok(())
}

/// The rows as a Markdown table: ns per particle-step of the step and of each stage, and
/// the difference to the row above (that model's price; the extras are priced against the
/// default row).
pub fn markdown(rows: &[ModelRow]) -> String {
    let mut s = String::from(
        "| models | particles | ns / particle-step | Δ | neighbours | density | forces | pressure | integrate |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let default = rows
        .iter()
        .position(|r| r.name.contains("the default"))
        .unwrap_or(0);
    for (i, r) in rows.iter().enumerate() {
        let per = |d: std::time::Duration| d.as_secs_f64() * 1e9 / r.particle_steps.max(1) as f64;
        let base = if i > default {
            Some(&rows[default])
        } else {
            i.checked_sub(1).map(|j| &rows[j])
        };
        let delta = base
            .map(|b| {
                format!(
                    "{:+.0}",
                    r.ns_per_particle_step() - b.ns_per_particle_step()
                )
            })
            .unwrap_or_default();
        let t = &r.timings;
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {delta} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            r.name,
            r.particles,
            r.ns_per_particle_step(),
            per(t.neighbours),
            per(t.density),
            per(t.forces),
            per(t.pressure),
            per(t.integrate)
        );
    }
    s
}
