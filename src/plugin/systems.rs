//! The plugin's systems: settings, the substep runner, one system per SPH stage, the report.

use super::FluidSubstep;
use super::components::*;
use super::diagnostic_paths as paths;
use crate::sph::{Fluid, FluidStats, ForceField, Solver, StageTimings, for_each_with_others};
use bevy::diagnostic::Diagnostics;
use bevy::prelude::*;

/// The most substeps per tick ([`super::FluidPlugin::max_substeps`]).
#[derive(Resource, Clone, Copy, Debug)]
pub(crate) struct MaxSubsteps(pub u32);

/// Which stages some fluid needs this tick (the stages' run conditions).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FluidModelsInUse {
    /// Some fluid needs densities (and so neighbours): pressure, viscosity or colour field.
    pub density: bool,
    /// Some fluid has a pair force or the colour field on.
    pub forces: bool,
    /// There is at least one emitter.
    pub emitters: bool,
}

/// How many times each stage system has run (a stage whose models no fluid uses does not).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FluidStageRuns {
    /// [`super::FluidSystems::Emit`].
    pub emit: u64,
    /// [`super::FluidSystems::Neighbours`].
    pub neighbours: u64,
    /// [`super::FluidSystems::Density`].
    pub density: u64,
    /// [`super::FluidSystems::Forces`].
    pub forces: u64,
    /// [`super::FluidSystems::Integrate`].
    pub integrate: u64,
}

/// Stage times in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageMillis {
    /// Neighbour search.
    pub neighbours: f64,
    /// Density and pressure.
    pub density: f64,
    /// Forces.
    pub forces: f64,
    /// Integration.
    pub integrate: f64,
}

impl StageMillis {
    fn add(&mut self, t: &StageTimings) {
        self.neighbours += t.neighbours.as_secs_f64() * 1e3;
        self.density += t.density.as_secs_f64() * 1e3;
        self.forces += t.forces.as_secs_f64() * 1e3;
        self.integrate += t.integrate.as_secs_f64() * 1e3;
    }

    fn sum(&mut self, o: &StageMillis) {
        self.neighbours += o.neighbours;
        self.density += o.density;
        self.forces += o.forces;
        self.integrate += o.integrate;
    }

    /// All stages together.
    pub fn total(&self) -> f64 {
        self.neighbours + self.density + self.forces + self.integrate
    }
}

/// Counters and timings of all fluids, updated each tick (also published as Bevy
/// diagnostics under [`super::diagnostic_paths`]).
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct FluidReport {
    /// Fluid entities.
    pub fluids: usize,
    /// Particles in all fluids.
    pub particles: usize,
    /// Mean neighbours per particle (last step).
    pub neighbours_per_particle: f64,
    /// Mean |ρ − ρ0|/ρ0 over all particles, per cent.
    pub density_error_mean_pct: f64,
    /// Largest |ρ − ρ0|/ρ0, per cent.
    pub density_error_max_pct: f64,
    /// Particles outside their container.
    pub particles_outside: usize,
    /// Particles with a non-finite position, velocity or density.
    pub nan_count: usize,
    /// The common dt in seconds.
    pub dt: f32,
    /// Simulated time in seconds.
    pub time: f64,
    /// SPH steps since the start.
    pub steps: u64,
    /// SPH steps in the last tick.
    pub substeps: u32,
    /// Particle-steps since the start (particles × steps, summed over steps).
    pub particle_steps: u64,
    /// Stage times of the last tick.
    pub last_tick: StageMillis,
    /// Stage times since the start.
    pub total: StageMillis,
    /// Force fields skipped because they were invalid (non-finite, zero radius).
    pub invalid_fields: usize,
    /// Stage times of the tick in progress.
    accumulating: StageMillis,
}

/// Checks and applies edited settings; a refused edit keeps the last good parameters.
pub(crate) fn apply_settings(
    mut q: Query<(&mut FluidState, &FluidSettings, &mut FluidStatus), Changed<FluidSettings>>,
) {
    for (mut state, settings, mut status) in &mut q {
        if state.0.params() == &settings.0 {
            continue;
        }
        let rejected = state
            .0
            .set_params(settings.0.clone())
            .err()
            .map(|e| e.to_string());
        if status.rejected != rejected {
            status.rejected = rejected;
        }
    }
}

/// Runs as many SPH steps as fit in this tick: all fluids step together with the smallest of
/// their dt until their time reaches the schedule's elapsed time.
pub(crate) fn run_substeps(world: &mut World) {
    let delta = world.resource::<Time>().delta_secs_f64();
    let max = world.resource::<MaxSubsteps>().0;
    let mut use_ = FluidModelsInUse::default();
    let mut dt = f32::INFINITY;
    for s in world.query::<&FluidState>().iter(world) {
        let p = s.0.params();
        dt = dt.min(p.dt);
        use_.density |= p.models.needs_density();
        use_.forces |= p.models.pressure || p.models.viscosity || p.models.needs_colour_field();
    }
    use_.emitters = world.query::<&FluidEmitter>().iter(world).next().is_some();
    if *world.resource::<FluidModelsInUse>() != use_ {
        world.insert_resource(use_);
    }
    let mut clock = *world.resource::<FluidClock>();
    clock.substeps = 0;
    if clock.paused {
        world.insert_resource(clock);
        return;
    }
    clock.target += delta;
    if !dt.is_finite() {
        // No fluid: nothing to step, time just passes.
        clock.time = clock.target;
        world.insert_resource(clock);
        return;
    }
    clock.dt = dt;
    while clock.time + 0.5 * dt as f64 <= clock.target && clock.substeps < max {
        world.insert_resource(clock);
        world.run_schedule(FluidSubstep);
        clock.time += dt as f64;
        clock.steps += 1;
        clock.substeps += 1;
    }
    if clock.substeps == max {
        // Drop the backlog rather than try to catch up next tick.
        clock.target = clock.time;
    }
    world.insert_resource(clock);
}

pub(crate) fn uses_density(m: Res<FluidModelsInUse>) -> bool {
    m.density
}

pub(crate) fn uses_forces(m: Res<FluidModelsInUse>) -> bool {
    m.forces
}

pub(crate) fn uses_emitters(m: Res<FluidModelsInUse>) -> bool {
    m.emitters
}

/// [`super::FluidSystems::Emit`]: emitters add the layers that fall due in this step.
pub(crate) fn emit(
    mut emitters: Query<&mut FluidEmitter>,
    mut fluids: Query<&mut FluidState>,
    clock: Res<FluidClock>,
    mut runs: ResMut<FluidStageRuns>,
) {
    runs.emit += 1;
    for mut e in &mut emitters {
        let FluidEmitter { fluid, emitter } = &mut *e;
        if let Ok(mut f) = fluids.get_mut(*fluid) {
            // The only error is the particle limit; the emitter then stops adding.
            let _ = emitter.emit(&mut f.0, clock.dt as f64);
        }
    }
}

/// The fluids as (fluid, solver) pairs in query order, with their containers.
fn slots<'a>(
    q: impl Iterator<Item = (Mut<'a, FluidState>, Mut<'a, FluidWorkspace>)>,
) -> Vec<(&'a mut Fluid, &'a mut Solver)> {
    q.map(|(s, w)| (&mut s.into_inner().0, &mut w.into_inner().0))
        .collect()
}

/// [`super::FluidSystems::Neighbours`].
pub(crate) fn neighbours(
    mut q: Query<(&mut FluidState, &mut FluidWorkspace)>,
    mut runs: ResMut<FluidStageRuns>,
) {
    runs.neighbours += 1;
    for (mut s, mut w) in &mut q {
        w.0.neighbours(&mut s.0);
    }
}

/// [`super::FluidSystems::Density`]: every fluid sees the others' particles.
pub(crate) fn density(
    mut q: Query<(&mut FluidState, &mut FluidWorkspace, &FluidContainer)>,
    mut runs: ResMut<FluidStageRuns>,
) {
    runs.density += 1;
    let containers: Vec<_> = q.iter().map(|(_, _, c)| c.0).collect();
    let mut slots = slots(q.iter_mut().map(|(s, w, _)| (s, w)));
    let mut k = 0;
    for_each_with_others(&mut slots, |f, s, others| {
        s.density(f, &containers[k], others);
        k += 1;
    });
}

/// [`super::FluidSystems::Forces`].
pub(crate) fn forces(
    mut q: Query<(&mut FluidState, &mut FluidWorkspace)>,
    mut runs: ResMut<FluidStageRuns>,
) {
    runs.forces += 1;
    let mut slots = slots(q.iter_mut());
    for_each_with_others(&mut slots, |f, s, others| s.forces(f, others));
}

/// [`super::FluidSystems::Integrate`]: gravity, the force fields active at each fluid's time,
/// leap-frog over the common dt, container.
pub(crate) fn integrate(
    mut q: Query<(&mut FluidState, &mut FluidWorkspace, &FluidContainer)>,
    fields: Query<&FluidForceField>,
    clock: Res<FluidClock>,
    mut report: ResMut<FluidReport>,
    mut runs: ResMut<FluidStageRuns>,
    mut active: Local<Vec<ForceField>>,
) {
    runs.integrate += 1;
    let invalid = fields
        .iter()
        .filter(|f| f.0.field.validate().is_err())
        .count();
    if report.invalid_fields != invalid {
        report.invalid_fields = invalid;
    }
    for (mut s, mut w, c) in &mut q {
        let t = s.0.time();
        active.clear();
        active.extend(
            fields
                .iter()
                .filter(|f| f.0.active(t) && f.0.field.validate().is_ok())
                .map(|f| f.0.field),
        );
        w.0.integrate(&mut s.0, &c.0, &active, clock.dt);
        report.particle_steps += s.0.len() as u64;
        let last = w.0.last;
        report.accumulating.add(&last);
    }
}

/// [`super::FluidSystems::Diagnostics`]: fills [`FluidReport`] and the Bevy diagnostics.
pub(crate) fn report(
    q: Query<(&FluidState, &FluidWorkspace, &FluidContainer)>,
    clock: Res<FluidClock>,
    mut report: ResMut<FluidReport>,
    mut diagnostics: Diagnostics,
) {
    let r = &mut *report;
    r.fluids = 0;
    r.particles = 0;
    r.particles_outside = 0;
    r.nan_count = 0;
    r.density_error_max_pct = 0.0;
    let (mut err_sum, mut pairs) = (0.0, 0usize);
    for (s, w, c) in &q {
        let st = FluidStats::measure(&s.0, &c.0);
        r.fluids += 1;
        r.particles += st.particles;
        r.particles_outside += st.outside;
        r.nan_count += st.nan_count;
        r.density_error_max_pct = r.density_error_max_pct.max(st.density_error_max_pct);
        err_sum += st.density_error_mean_pct * st.particles as f64;
        pairs += w.0.grid().neighbour_pairs();
    }
    let n = r.particles.max(1) as f64;
    r.density_error_mean_pct = err_sum / n;
    r.neighbours_per_particle = pairs as f64 / n;
    r.dt = clock.dt;
    r.time = clock.time;
    r.steps = clock.steps;
    r.substeps = clock.substeps;
    r.last_tick = std::mem::take(&mut r.accumulating);
    let last = r.last_tick;
    r.total.sum(&last);

    let r = &*report;
    let values = [
        (paths::PARTICLES, r.particles as f64),
        (paths::NEIGHBOURS, r.neighbours_per_particle),
        (paths::DENSITY_ERROR_MEAN, r.density_error_mean_pct),
        (paths::DENSITY_ERROR_MAX, r.density_error_max_pct),
        (paths::DT, r.dt as f64),
        (paths::STEPS, r.steps as f64),
        (paths::SUBSTEPS, r.substeps as f64),
        (paths::NEIGHBOURS_MS, r.last_tick.neighbours),
        (paths::DENSITY_MS, r.last_tick.density),
        (paths::FORCES_MS, r.last_tick.forces),
        (paths::INTEGRATE_MS, r.last_tick.integrate),
    ];
    for (path, v) in values {
        diagnostics.add_measurement(&path, || v);
    }
}
