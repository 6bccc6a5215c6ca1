//! The plugin's systems: settings, the substep runner, one system per SPH stage, the report.

use super::FluidSubstep;
use super::components::*;
use super::diagnostic_paths as paths;
use crate::sph::fields::{self, TimedField};
use crate::sph::health::{self, HealthInput, HealthMonitor};
use crate::sph::{
    CommonStep, DtChoice, Fluid, FluidStats, ForceField, Solver, StageTimings, Stages,
    for_each_with_others,
};
use bevy::diagnostic::Diagnostics;
use bevy::prelude::*;

/// The most substeps per tick ([`super::FluidPlugin::max_substeps`]).
#[derive(Resource, Clone, Copy, Debug)]
pub(crate) struct MaxSubsteps(pub u32);

/// Which stages some fluid needs this tick (the stages' run conditions): the union of the
/// fluids' [`Stages`], and whether there is an emitter or drain.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FluidModelsInUse {
    /// Some fluid needs densities (and so neighbours): pressure, viscosity or colour field.
    pub density: bool,
    /// Some fluid has a pair force or the colour field on.
    pub forces: bool,
    /// Some fluid solves for its pressure (an implicit method with pressure on).
    pub implicit: bool,
    /// There is at least one emitter or drain.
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
    /// [`super::FluidSystems::Pressure`].
    pub pressure: u64,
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
    /// Forces (non-pressure, and the explicit methods' pressure).
    pub forces: f64,
    /// The implicit methods' pressure solve.
    pub pressure: f64,
    /// Integration.
    pub integrate: f64,
}

impl StageMillis {
    fn add(&mut self, t: &StageTimings) {
        self.neighbours += t.neighbours.as_secs_f64() * 1e3;
        self.density += t.density.as_secs_f64() * 1e3;
        self.forces += t.forces.as_secs_f64() * 1e3;
        self.pressure += t.pressure.as_secs_f64() * 1e3;
        self.integrate += t.integrate.as_secs_f64() * 1e3;
    }

    fn sum(&mut self, o: &StageMillis) {
        self.neighbours += o.neighbours;
        self.density += o.density;
        self.forces += o.forces;
        self.pressure += o.pressure;
        self.integrate += o.integrate;
    }

    /// All stages together.
    pub fn total(&self) -> f64 {
        self.neighbours + self.density + self.forces + self.pressure + self.integrate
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
    /// Particles the emitters (the scene's and the pour tool's) have added since the scene
    /// was spawned.
    pub emitted: u64,
    /// Particles the drains (the scene's and the drain tool's) have removed since the scene
    /// was spawned.
    pub drained: u64,
    /// Mean neighbours per particle (last step).
    pub neighbours_per_particle: f64,
    /// Mean |ρ − ρ0|/ρ0 over all particles, per cent.
    pub density_error_mean_pct: f64,
    /// Largest |ρ − ρ0|/ρ0, per cent.
    pub density_error_max_pct: f64,
    /// Mean max(ρ − ρ0, 0)/ρ0 over all particles, per cent: the compression alone, what the
    /// implicit solvers' tolerances bound (the free surface's density deficit, which the
    /// mean error counts, left out).
    pub compression_mean_pct: f64,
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
    /// The fluids' pressure methods (`sph::PressureMethod::name`), joined by `+` if they differ.
    pub solver: String,
    /// The smallest, largest and summed dt of the steps since the start, in seconds.
    pub dt_min: f32,
    /// See [`FluidReport::dt_min`].
    pub dt_max: f32,
    /// See [`FluidReport::dt_min`].
    pub dt_sum: f64,
    /// What limited the last step (`sph::DtChoice::limit`; `"fixed"` without `cfl`).
    pub dt_limit: String,
    /// Pressure-solve iterations (density and divergence) summed over all steps and fluids.
    pub iterations: u64,
    /// The same in the last tick.
    pub iterations_last: u64,
    /// Simulated seconds per second of SPH stage time in the last tick (the solver's own
    /// real-time factor, rendering not counted).
    pub real_time_factor: f64,
    /// The first warning of each kind so far (blow-up, Courant, dt at its minimum, a solve
    /// that did not converge), as `t = … s: message`; each also goes to the log once.
    pub warnings: Vec<String>,
    /// The health checks behind [`FluidReport::warnings`].
    pub health: HealthMonitor,
    /// The step controller's last choice.
    pub last_choice: Option<DtChoice>,
    /// Stage times of the tick in progress.
    accumulating: StageMillis,
    iterations_accumulating: u64,
}

impl FluidReport {
    /// The mean dt since the start, in seconds (0 before the first step).
    pub fn dt_mean(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.dt_sum / self.steps as f64
        }
    }

    /// Mean pressure-solve iterations per step (0 for explicit methods).
    pub fn iterations_mean(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.iterations as f64 / self.steps as f64
        }
    }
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

/// The common step of the fluids of `world` ([`CommonStep::of`]) with its force fields.
fn world_step(world: &mut World) -> CommonStep {
    let timed: Vec<TimedField> = world
        .query::<&FluidForceField>()
        .iter(world)
        .map(|f| f.0.clone())
        .collect();
    let mut fluids = world.query::<&FluidState>();
    CommonStep::of(fluids.iter(world).map(|s| &s.0), &timed)
}

/// Runs as many SPH steps as fit in this tick: all fluids step together with the smallest of
/// their dt until their time reaches the schedule's elapsed time. With adaptive steps
/// (`cfl`), each step takes the controller's dt, shortened so that the tick ends on a step.
pub(crate) fn run_substeps(world: &mut World) {
    let delta = world.resource::<Time>().delta_secs_f64();
    let max = world.resource::<MaxSubsteps>().0;
    let mut stages = Stages::default();
    let mut fixed_dt = f32::INFINITY;
    let mut methods: Vec<&'static str> = Vec::new();
    for s in world.query::<&FluidState>().iter(world) {
        let p = s.0.params();
        fixed_dt = fixed_dt.min(p.dt);
        stages = stages.union(Stages::of(p));
        if !methods.contains(&p.method.name()) {
            methods.push(p.method.name());
        }
    }
    let solver = methods.join("+");
    if world.resource::<FluidReport>().solver != solver {
        world.resource_mut::<FluidReport>().solver = solver;
    }
    let use_ = FluidModelsInUse {
        density: stages.density,
        forces: stages.forces,
        implicit: stages.implicit,
        emitters: world.query::<&FluidEmitter>().iter(world).next().is_some()
            || world.query::<&FluidDrain>().iter(world).next().is_some(),
    };
    if *world.resource::<FluidModelsInUse>() != use_ {
        world.insert_resource(use_);
    }
    let mut clock = *world.resource::<FluidClock>();
    clock.substeps = 0;
    if clock.paused && !clock.step_once {
        world.insert_resource(clock);
        return;
    }
    clock.step_once = false;
    clock.target += delta;
    if !fixed_dt.is_finite() {
        // No fluid: nothing to step, time just passes.
        clock.time = clock.target;
        world.insert_resource(clock);
        return;
    }
    while clock.substeps < max {
        let step = world_step(world);
        let Some(dt) = step.fit(clock.target - clock.time) else {
            break;
        };
        let choice = step.choice;
        clock.dt = dt;
        world.insert_resource(clock);
        world.run_schedule(FluidSubstep);
        clock.time += dt as f64;
        clock.steps += 1;
        clock.substeps += 1;
        let mut r = world.resource_mut::<FluidReport>();
        if r.dt_sum == 0.0 {
            r.dt_min = dt;
        }
        r.dt_min = r.dt_min.min(dt);
        r.dt_max = r.dt_max.max(dt);
        r.dt_sum += dt as f64;
        r.last_choice = choice;
    }
    if clock.substeps == max {
        // Drop the backlog rather than try to catch up next tick.
        clock.target = clock.time;
    }
    world.insert_resource(clock);
}

/// [`super::FluidSystems::Settings`]: rapier's pipeline follows [`FluidClock::paused`] (and
/// runs the tick of a [`FluidClock::step_once`]), so that pausing freezes the bodies with the
/// water instead of letting them sink through it. Written only when the clock's state
/// changes, so an app that turns rapier off for its own reasons is not overridden each tick.
#[cfg(feature = "rapier")]
pub(crate) fn follow_pause(
    clock: Res<FluidClock>,
    mut configs: Query<&mut bevy_rapier3d::plugin::RapierConfiguration>,
    mut applied: Local<Option<bool>>,
) {
    let active = !clock.paused || clock.step_once;
    if *applied == Some(active) || configs.is_empty() {
        return;
    }
    *applied = Some(active);
    for mut c in &mut configs {
        c.physics_pipeline_active = active;
    }
}

/// Slow motion instead of a stalled sandbox: with this resource present (the windowed app
/// inserts it; headless runs do not), the plugin runs Bevy's virtual clock slower when the
/// fluid steps cannot keep up, so that they take at most `budget` of the wall time and input,
/// camera and rendering keep their frame rate. `speed` is what the clock runs at (1: real
/// time), for a "slow motion ×0.4" badge.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct SlowMotion {
    /// The share of wall time the fluid steps may take, (0, 1]. Default 0.6.
    pub budget: f64,
    /// The virtual clock's speed now, in (0, 1].
    pub speed: f64,
}

impl Default for SlowMotion {
    fn default() -> Self {
        Self {
            budget: 0.6,
            speed: 1.0,
        }
    }
}

impl SlowMotion {
    /// The slowest the clock is run, so that a pathological scene still moves.
    pub const MIN_SPEED: f64 = 0.02;

    /// The next speed from the current one and the last tick's real-time factor (simulated
    /// seconds per wall second of the fluid steps): the steps cost `speed / factor` of the
    /// wall time, so `budget × factor` keeps them within budget. Eased (a third of the way
    /// per tick) so that one slow tick does not jerk the clock; never above real time.
    pub fn next_speed(&self, real_time_factor: f64) -> f64 {
        if !(real_time_factor.is_finite() && real_time_factor > 0.0) {
            return self.speed;
        }
        let want = (self.budget * real_time_factor).clamp(Self::MIN_SPEED, 1.0);
        let eased = self.speed + (want - self.speed) / 3.0;
        if (eased - want).abs() < 1e-3 {
            return want;
        }
        // Slowing down must not lag a collapse in speed by much; speeding up may.
        eased
            .min(want.max(self.speed / 2.0))
            .clamp(Self::MIN_SPEED, 1.0)
    }
}

/// [`super::FluidSystems::Diagnostics`], with [`SlowMotion`]: sets the virtual clock's
/// speed from the tick just stepped.
pub(crate) fn slow_motion(
    report: Res<FluidReport>,
    clock: Res<FluidClock>,
    mut slow: ResMut<SlowMotion>,
    mut time: ResMut<Time<Virtual>>,
) {
    if clock.paused || clock.substeps == 0 {
        return;
    }
    let speed = slow.next_speed(report.real_time_factor);
    if speed != slow.speed {
        slow.speed = speed;
        time.set_relative_speed_f64(speed);
    }
}

pub(crate) fn uses_density(m: Res<FluidModelsInUse>) -> bool {
    m.density
}

pub(crate) fn uses_forces(m: Res<FluidModelsInUse>) -> bool {
    m.forces
}

pub(crate) fn uses_implicit(m: Res<FluidModelsInUse>) -> bool {
    m.implicit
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
    mut report: ResMut<FluidReport>,
) {
    runs.emit += 1;
    for mut e in &mut emitters {
        let FluidEmitter { fluid, emitter } = &mut *e;
        if let Ok(mut f) = fluids.get_mut(*fluid) {
            // The only error is the particle limit; the emitter then stops adding.
            if let Ok(n) = emitter.emit(&mut f.0, clock.dt as f64) {
                report.emitted += n as u64;
            }
        }
    }
}

/// [`super::FluidSystems::Emit`], after the emitters: drains remove the particles inside
/// them (the only way particles leave a fluid).
pub(crate) fn drain(
    mut drains: Query<&mut FluidDrain>,
    mut fluids: Query<&mut FluidState>,
    mut report: ResMut<FluidReport>,
) {
    for mut d in &mut drains {
        let FluidDrain { fluid, drain } = &mut *d;
        if let Ok(mut f) = fluids.get_mut(*fluid) {
            report.drained += drain.drain(&mut f.0) as u64;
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

/// The force fields acting at time `t` ([`TimedField::acts_at`]), into `out`.
fn active_fields(fields: &Query<&FluidForceField>, t: f64, out: &mut Vec<ForceField>) {
    fields::active_fields(fields.iter().map(|f| &f.0), t, out);
}

/// [`super::FluidSystems::Pressure`]: the implicit methods' pressure solve (gravity and the
/// active force fields predict the velocities it corrects), across fluids.
pub(crate) fn pressure(
    mut q: Query<(&mut FluidState, &mut FluidWorkspace)>,
    fields: Query<&FluidForceField>,
    clock: Res<FluidClock>,
    mut report: ResMut<FluidReport>,
    mut runs: ResMut<FluidStageRuns>,
    mut active: Local<Vec<ForceField>>,
) {
    runs.pressure += 1;
    let mut slots = slots(q.iter_mut());
    for_each_with_others(&mut slots, |f, s, others| {
        active_fields(&fields, f.time(), &mut active);
        s.pressure(f, &active, clock.dt, others);
        report.iterations_accumulating +=
            (s.last_solve.density_iterations + s.last_solve.divergence_iterations) as u64;
    });
}

/// [`super::FluidSystems::Integrate`]: gravity, the force fields active at each fluid's time,
/// integration over the common dt, container.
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
        active_fields(&fields, s.0.time(), &mut active);
        w.0.integrate(&mut s.0, &c.0, &active, clock.dt);
        report.particle_steps += s.0.len() as u64;
        let last = w.0.last;
        report.accumulating.add(&last);
    }
}

/// [`super::FluidSystems::Diagnostics`]: fills [`FluidReport`] and the Bevy diagnostics.
pub(crate) fn report(
    q: Query<(&FluidState, &FluidWorkspace, &FluidContainer)>,
    fields: Query<&FluidForceField>,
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
    let (mut err_sum, mut compression_sum, mut pairs) = (0.0, 0.0, 0usize);
    let mut found = Vec::new();
    // The energy watch needs a fluid that nothing does work on: one fluid, no rigid body
    // and no active force field.
    let alone = q.iter().count() == 1;
    let no_fields = !fields.iter().any(|f| f.0.acts_at(clock.time));
    for (s, w, c) in &q {
        let st = FluidStats::measure(&s.0, &c.0);
        if clock.substeps > 0 {
            found.extend(health::check(&HealthInput {
                stats: &st,
                dt: clock.dt,
                h: s.0.kernels().h,
                choice: r.last_choice.filter(|_| s.0.params().cfl.is_some()),
                solve: &w.0.last_solve,
                time: clock.time,
            }));
            if alone {
                let closed = no_fields && w.0.bodies().is_empty();
                found.extend(r.health.energy_watch().update(
                    &st,
                    closed,
                    s.0.total_mass(),
                    s.0.params().gravity.length() as f64,
                    s.0.kernels().h as f64,
                    clock.time,
                ));
            }
        }
        r.fluids += 1;
        r.particles += st.particles;
        r.particles_outside += st.outside;
        r.nan_count += st.nan_count;
        r.density_error_max_pct = r.density_error_max_pct.max(st.density_error_max_pct);
        err_sum += st.density_error_mean_pct * st.particles as f64;
        compression_sum += st.compression_mean_pct * st.particles as f64;
        pairs += w.0.grid().neighbour_pairs();
    }
    let n = r.particles.max(1) as f64;
    r.density_error_mean_pct = err_sum / n;
    r.compression_mean_pct = compression_sum / n;
    r.neighbours_per_particle = pairs as f64 / n;
    r.dt = clock.dt;
    r.time = clock.time;
    r.steps = clock.steps;
    r.substeps = clock.substeps;
    r.last_tick = std::mem::take(&mut r.accumulating);
    let last = r.last_tick;
    r.total.sum(&last);
    r.iterations_last = std::mem::take(&mut r.iterations_accumulating);
    r.iterations += r.iterations_last;
    if let Some(c) = r.last_choice {
        r.dt_limit = c.limit.to_string();
    }
    let stage_s = last.total() * 1e-3;
    if clock.substeps > 0 && stage_s > 0.0 {
        r.real_time_factor = clock.substeps as f64 * clock.dt as f64 / stage_s;
    }
    for w in r.health.record(found) {
        warn!("tidepool: {w}");
        r.warnings.push(w.to_string());
    }

    let r = &*report;
    let values = [
        (paths::PARTICLES, r.particles as f64),
        (paths::NEIGHBOURS, r.neighbours_per_particle),
        (paths::DENSITY_ERROR_MEAN, r.density_error_mean_pct),
        (paths::DENSITY_ERROR_MAX, r.density_error_max_pct),
        (paths::COMPRESSION_MEAN, r.compression_mean_pct),
        (paths::DT, r.dt as f64),
        (paths::STEPS, r.steps as f64),
        (paths::SUBSTEPS, r.substeps as f64),
        (paths::NEIGHBOURS_MS, r.last_tick.neighbours),
        (paths::DENSITY_MS, r.last_tick.density),
        (paths::FORCES_MS, r.last_tick.forces),
        (paths::PRESSURE_MS, r.last_tick.pressure),
        (paths::ITERATIONS, r.iterations_last as f64),
        (paths::INTEGRATE_MS, r.last_tick.integrate),
    ];
    for (path, v) in values {
        diagnostics.add_measurement(&path, || v);
    }
}
