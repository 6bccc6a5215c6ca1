//! The simulation step as the paper's algorithm (Müller et al. 2003, sections 3 and 5), with
//! the pressure solver as a seam ([`super::pressure`]): neighbours → density → forces (the
//! non-pressure forces, and the pressure of the explicit methods, in one fused pass) →
//! pressure (the implicit methods' solve) → integrate and collide, each stage timed. A stage
//! whose models are all off does not run.

use super::boundary::{BoxContainer, ContainerError};
use super::fields::{FieldError, ForceField, TimedField};
use super::fluid::Fluid;
use super::forces::{coupling_force_pass, density_pass, force_pass};
use super::grid::NeighbourGrid;
use super::params::Stages;
use super::particles::PermuteScratch;
use super::pass::{FluidNeighbour, PassScratch};
use super::pressure::{
    ImplicitSolver, PressureMethod, SolveInput, SolveStats, SolverState, state_in,
};
use super::rigid::BoundarySet;
use super::world::CommonStep;
use glam::Vec3;
use rayon::prelude::*;
use std::fmt;
use std::time::Duration;
use web_time::Instant;

/// Wall-clock time spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    /// Cell sort, reordering of the particle arrays, grid and neighbour lists.
    pub neighbours: Duration,
    /// Density and pressure.
    pub density: Duration,
    /// Viscosity and surface-tension forces, and the explicit methods' pressure force.
    pub forces: Duration,
    /// The implicit methods' pressure solve (zero for the explicit ones).
    pub pressure: Duration,
    /// Gravity, force fields, integration and container collisions.
    pub integrate: Duration,
}

impl StageTimings {
    /// Sum of all stages.
    pub fn total(&self) -> Duration {
        self.neighbours + self.density + self.forces + self.pressure + self.integrate
    }
}

/// Why a step was refused (nothing was changed).
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The container is invalid.
    Container(ContainerError),
    /// A force field is invalid.
    Field(usize, FieldError),
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::Container(e) => e.fmt(f),
            StepError::Field(i, e) => write!(f, "force field {i}: {e}"),
        }
    }
}

impl std::error::Error for StepError {}

/// Steps fluids. Holds the reusable workspace (grid, neighbour lists, scratch), so nothing is
/// allocated per step once it has grown, and the stage timings.
///
/// [`Solver::step`] runs the four stages of one step. They are also public one by one, so that
/// a scheduler (the Bevy plugin) can run each stage for every fluid of a world before the next
/// stage starts; fluids that share a world then see each other through [`Solver::neighbour`]:
/// stage by stage, for each fluid, [`Solver::neighbours`], [`Solver::density`] (reads the
/// other fluids' grids), [`Solver::forces`] (reads their densities and pressures),
/// [`Solver::integrate`]. When a step runs in parallel, each stage (and [`Solver::step`]
/// as a whole) runs on a thread of rayon's pool, so that a calling thread outside it waits
/// once a stage instead of once a pass.
#[derive(Clone, Debug, Default)]
pub struct Solver {
    grid: NeighbourGrid,
    scratch: PermuteScratch,
    passes: PassScratch,
    bodies: BoundarySet,
    /// The fluid's implicit solver's state between steps (none for the explicit methods).
    implicit: Option<Box<dyn SolverState>>,
    /// Whether the density stage of the current step has run (the packed data are current).
    density_done: bool,
    /// Whether this step's passes run on rayon's pool ([`Fluid::threads`], set by
    /// [`Solver::neighbours`]).
    threads: bool,
    /// What the pressure solve of the last step did (iterations, residual).
    pub last_solve: SolveStats,
    /// Timings of the last step.
    pub last: StageTimings,
    /// Timings summed over all steps since creation or [`Solver::reset_timings`].
    pub total: StageTimings,
}

/// Checks a container and force fields before they are used in a step.
pub fn validate_inputs(container: &BoxContainer, fields: &[ForceField]) -> Result<(), StepError> {
    container.validate().map_err(StepError::Container)?;
    for (i, f) in fields.iter().enumerate() {
        f.validate().map_err(|e| StepError::Field(i, e))?;
    }
    Ok(())
}

impl Solver {
    /// A solver with an empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// The neighbour grid of the last step.
    pub fn grid(&self) -> &NeighbourGrid {
        &self.grid
    }

    /// The rigid bodies the fluid sees (boundary samples), and after the force stage the forces
    /// it exerted on them.
    pub fn bodies(&self) -> &BoundarySet {
        &self.bodies
    }

    /// The rigid bodies for the next step: clear and add them before its density stage.
    pub fn bodies_mut(&mut self) -> &mut BoundarySet {
        &mut self.bodies
    }

    /// The packed per-particle data the last density pass left for the force passes.
    #[cfg(test)]
    pub(crate) fn passes(&self) -> &PassScratch {
        &self.passes
    }

    /// Zeroes the summed timings.
    pub fn reset_timings(&mut self) {
        self.total = StageTimings::default();
    }

    /// Advances `fluid` by one time step `dt` of its parameters, inside `container`, under the
    /// external `fields`.
    pub fn step(
        &mut self,
        fluid: &mut Fluid,
        container: &BoxContainer,
        fields: &[ForceField],
    ) -> Result<(), StepError> {
        validate_inputs(container, fields)?;
        on_pool(self.wants_threads(fluid), || {
            let dt = super::timestep::max_dt_with(fluid, fields).dt;
            self.neighbours(fluid);
            self.density(fluid, container, &[]);
            self.forces(fluid, &[]);
            self.pressure(fluid, fields, dt, &[]);
            self.integrate(fluid, container, fields, dt);
        });
        Ok(())
    }

    /// Whether a step of `fluid` runs its passes on rayon's pool: [`Fluid::threads_with`] the
    /// bodies' boundary samples (their own neighbour loops in the reaction gather, and those
    /// of the particles near them).
    fn wants_threads(&self, fluid: &Fluid) -> bool {
        fluid.threads_with(self.bodies.sample_count())
    }

    /// What this solver's fluid lends to the other fluids of its world: valid for
    /// [`Solver::density`] after this fluid's [`Solver::neighbours`], and for
    /// [`Solver::forces`] after its [`Solver::density`] (before, its contribution is left
    /// out). `None` if the fluid does not take part in the particle interactions.
    pub fn neighbour<'a>(&'a self, fluid: &Fluid) -> Option<FluidNeighbour<'a>> {
        Stages::of(fluid.params())
            .density
            .then_some(FluidNeighbour {
                grid: &self.grid,
                passes: &self.passes,
                mass: fluid.particle_mass(),
                kernels: *fluid.kernels(),
                viscosity: fluid.params().viscosity,
                has_density: self.density_done,
            })
    }

    /// Stage 1, neighbours: sorts the particles into cell order and builds the grid and the
    /// neighbour lists (section 5). Starts a step: the last step's timings are cleared.
    pub fn neighbours(&mut self, fluid: &mut Fluid) {
        self.last = StageTimings::default();
        self.density_done = false;
        self.threads = self.wants_threads(fluid);
        on_pool(self.threads, || self.neighbours_here(fluid));
    }

    /// [`Solver::neighbours`] on the calling thread.
    fn neighbours_here(&mut self, fluid: &mut Fluid) {
        let params = fluid.params();
        if !Stages::of(params).density {
            return;
        }
        let (h, ordering, parallel) = (fluid.kernels().h, params.ordering, self.threads);
        let skin = params.neighbour_skin * h;
        let implicit = params.method.is_implicit();
        let t0 = Instant::now();
        let sorted = self.grid.rebuild(
            &mut fluid.particles,
            h,
            skin,
            ordering,
            parallel,
            &mut self.scratch,
        );
        if sorted {
            self.bodies.follow(self.grid.order());
        }
        if implicit && let Some(state) = &mut self.implicit {
            // The solver's warm start follows the cell sort.
            state.follow(fluid.particles.len(), sorted.then(|| self.grid.order()));
        }
        self.last.neighbours = t0.elapsed();
        self.total.neighbours += self.last.neighbours;
    }

    /// Stage 2, density and pressure (eqs. 3, 12), with the other fluids' particles counted.
    pub fn density(
        &mut self,
        fluid: &mut Fluid,
        container: &BoxContainer,
        others: &[FluidNeighbour],
    ) {
        on_pool(self.threads, || self.density_here(fluid, container, others));
    }

    /// [`Solver::density`] on the calling thread.
    fn density_here(
        &mut self,
        fluid: &mut Fluid,
        container: &BoxContainer,
        others: &[FluidNeighbour],
    ) {
        if !Stages::of(fluid.params()).density {
            return;
        }
        let t0 = Instant::now();
        let (kernels, mass) = (*fluid.kernels(), fluid.particle_mass());
        self.bodies.prepare(kernels.h, self.threads);
        let params = self.run_params(fluid);
        density_pass(
            &mut fluid.particles,
            &self.grid,
            &kernels,
            mass,
            &params,
            container,
            &mut self.bodies,
            others,
            &mut self.passes,
        );
        self.density_done = true;
        self.last.density = t0.elapsed();
        self.total.density += self.last.density;
    }

    /// Stage 3, internal forces (eqs. 10, 14, 19), the pressure and viscosity forces of the
    /// other fluids' particles and of the rigid bodies' samples, and the opposite forces on
    /// the bodies ([`BoundarySet::forces`]).
    pub fn forces(&mut self, fluid: &mut Fluid, others: &[FluidNeighbour]) {
        on_pool(self.threads, || self.forces_here(fluid, others));
    }

    /// [`Solver::forces`] on the calling thread.
    fn forces_here(&mut self, fluid: &mut Fluid, others: &[FluidNeighbour]) {
        if Stages::of(fluid.params()).forces && self.density_done {
            let t0 = Instant::now();
            let (kernels, mass) = (*fluid.kernels(), fluid.particle_mass());
            let params = self.run_params(fluid);
            force_pass(
                &mut fluid.particles,
                &self.grid,
                &kernels,
                mass,
                &params,
                &self.passes,
            );
            let others: Vec<FluidNeighbour> =
                others.iter().filter(|o| o.has_density).copied().collect();
            coupling_force_pass(
                &mut fluid.particles,
                &kernels,
                &params,
                &others,
                &self.passes,
            );
            if !self.bodies.is_empty() && !fluid.params.method.is_implicit() {
                self.bodies.gather_forces(
                    &self.grid,
                    (&self.passes.position_pw, &self.passes.velocity_w),
                    &kernels,
                    mass,
                    &params,
                );
            }
            if !fluid.params.method.is_implicit() {
                // The force used twice the physical pressure (eq. 10 yields ½∇p), through
                // sums that feel `gradient_factor` of a gradient: store the pressure whose
                // gradient it applied (see `pressure`).
                let scale = 0.5 * fluid.gradient_factor();
                fluid
                    .particles
                    .pressure
                    .iter_mut()
                    .for_each(|p| *p *= scale);
            }
            self.last.forces = t0.elapsed();
            self.total.forces += self.last.forces;
        } else {
            fluid
                .particles
                .acceleration
                .iter_mut()
                .for_each(|a| *a = Vec3::ZERO);
            self.bodies.zero_forces();
        }
        if fluid.params.models.needs_colour_field() {
            fluid.colour_field_valid = true;
        } else if fluid.colour_field_valid {
            // The model was switched off: clear its outputs once rather than leave stale flags.
            fluid.particles.surface.iter_mut().for_each(|s| *s = false);
            fluid
                .particles
                .normal
                .iter_mut()
                .for_each(|n| *n = Vec3::ZERO);
            fluid.colour_field_valid = false;
        }
    }

    /// Stage 4, pressure, for the implicit methods: gravity, the `fields` and the forces of
    /// stage 3 predict the velocities at `t + dt`, which the method's solve corrects
    /// ([`PressureMethod::Dfsph`]: a divergence-free solve first, then the constant-density
    /// solve, [`super::pressure::dfsph`]; [`PressureMethod::Pbf`]: density constraints on the
    /// positions they lead to, [`super::pressure::pbf`]). Writes the physical pressure and the
    /// forces on the rigid bodies. Does nothing for the explicit methods (their pressure acted
    /// in stage 3).
    pub fn pressure(
        &mut self,
        fluid: &mut Fluid,
        fields: &[ForceField],
        dt: f32,
        others: &[FluidNeighbour],
    ) {
        on_pool(self.threads, || {
            self.pressure_here(fluid, fields, dt, others)
        });
    }

    /// [`Solver::pressure`] on the calling thread: the one place that names the implicit
    /// solvers.
    fn pressure_here(
        &mut self,
        fluid: &mut Fluid,
        fields: &[ForceField],
        dt: f32,
        others: &[FluidNeighbour],
    ) {
        self.last_solve = SolveStats::default();
        let previous = fluid.implicit_acceleration.take();
        if !(Stages::of(&fluid.params).implicit && self.density_done) {
            return;
        }
        match fluid.params.method {
            PressureMethod::Dfsph(knobs) => {
                self.implicit_step(&knobs, fluid, fields, dt, others, previous)
            }
            PressureMethod::Pbf(knobs) => {
                self.implicit_step(&knobs, fluid, fields, dt, others, previous)
            }
            PressureMethod::Muller2003 | PressureMethod::Tait(_) => {}
        }
    }

    /// One implicit pressure step with `solver`: what every implicit method shares around
    /// its solve (see [`ImplicitSolver`]).
    fn implicit_step<S: ImplicitSolver>(
        &mut self,
        solver: &S,
        fluid: &mut Fluid,
        fields: &[ForceField],
        dt: f32,
        others: &[FluidNeighbour],
        previous: Option<super::fluid::ImplicitAcceleration>,
    ) {
        let t0 = Instant::now();
        let method = fluid.params.method;
        let (kernels, mass) = (*fluid.kernels(), fluid.particle_mass());
        let c = fluid.gradient_factor();
        let params = &self.run_params(fluid);
        let gravity = if params.models.gravity {
            params.gravity
        } else {
            Vec3::ZERO
        };
        let p = &mut fluid.particles;
        let mut stats = SolveStats::default();
        let input = SolveInput {
            grid: &self.grid,
            kernels: &kernels,
            mass,
            rest_density: params.rest_density,
            spacing: params.spacing,
            walls: &self.passes.walls,
            others,
            parallel: params.parallel,
        };
        let state = state_in::<S>(&mut self.implicit);
        solver.before_prediction(state, &input, p, dt, &mut stats);
        // v* = v + dt (a_non-pressure + g + fields); `velocity_half` keeps v(t) meanwhile.
        // What drove the step (the force criterion's first part): the largest |v* − v| / dt.
        let driving = max_over_particles(p, params.parallel, |x, v, vh, a| {
            let mut acc = *a + gravity;
            for f in fields {
                acc += f.acceleration(*x);
            }
            *vh = *v;
            *v += acc * dt;
            (*v - *vh).length_squared()
        })
        .sqrt()
            / dt;
        solver.solve(state, &input, &p.density, &mut p.velocity, dt, &mut stats);
        // κ = p/ρ² per particle, of what the solve applied.
        let state = &*state;
        let kappa = |i: usize| solver.kappa(state, &input, dt, i);
        // The step's acceleration, everything included (v(t) was kept in `velocity_half`),
        // and the physical pressure p = κ ρ² of what the solve applied.
        let inv_dt = 1.0 / dt;
        let mut a_max2 = 0.0_f32;
        for ((a, v), v0) in p
            .acceleration
            .iter_mut()
            .zip(&p.velocity)
            .zip(&p.velocity_half)
        {
            *a = (*v - *v0) * inv_dt;
            a_max2 = a_max2.max(a.length_squared());
        }
        for (i, (pr, rho)) in p.pressure.iter_mut().zip(&p.density).enumerate() {
            *pr = c * kappa(i) * rho * rho;
        }
        if !self.bodies.is_empty() {
            // The bodies' reaction, through the packed pressure the explicit gather reads:
            // its (x, p/ρ) carries eq. 10's doubled pressure, 2 κ ρ² / ρ.
            for (i, (x, rho)) in self
                .passes
                .position_pw
                .iter_mut()
                .zip(&p.density)
                .enumerate()
            {
                x.w = 2.0 * kappa(i) * rho;
            }
            self.bodies.gather_forces(
                &self.grid,
                (&self.passes.position_pw, &self.passes.velocity_w),
                &kernels,
                mass,
                params,
            );
        }
        self.last_solve = stats;
        fluid.implicit_acceleration = Some(super::fluid::ImplicitAcceleration::after(
            previous,
            driving,
            a_max2.sqrt(),
            super::timestep::acceleration_mean_weight(&method),
        ));
        self.last.pressure = t0.elapsed();
        self.total.pressure += self.last.pressure;
    }

    /// Stage 5: gravity and external fields, integration over `dt` (the parameters' dt, or
    /// the adaptive one of [`super::timestep::max_dt`]; fluids that interact step together
    /// with a common one), container collisions, and the rigid bodies' safety net
    /// (`BoundarySet::resolve`). Ends the step. The explicit methods integrate with
    /// leap-frog; the implicit ones, whose stage 4 already set the velocity at `t + dt`,
    /// move the particles with it (symplectic Euler).
    pub fn integrate(
        &mut self,
        fluid: &mut Fluid,
        container: &BoxContainer,
        fields: &[ForceField],
        dt: f32,
    ) {
        on_pool(self.threads, || {
            self.integrate_here(fluid, container, fields, dt)
        });
    }

    /// [`Solver::integrate`] on the calling thread.
    fn integrate_here(
        &mut self,
        fluid: &mut Fluid,
        container: &BoxContainer,
        fields: &[ForceField],
        dt: f32,
    ) {
        if Stages::of(&fluid.params).implicit && self.density_done {
            self.drift(fluid, container, dt);
            return;
        }
        let t0 = Instant::now();
        let params = &fluid.params;
        let gravity = if params.models.gravity {
            params.gravity
        } else {
            Vec3::ZERO
        };
        let parallel = self.threads;
        // Leap-frog (kick-drift): v(t+dt/2) = v(t−dt'/2) + a(t) (dt' + dt)/2,
        // x(t+dt) = x(t) + v(t+dt/2) dt, with dt' the last step (= dt at fixed steps). The
        // first step starts the half-step velocity from v(0) with a half kick.
        let kick = if fluid.primed {
            0.5 * (fluid.last_dt + dt)
        } else {
            0.5 * dt
        };
        for_each_particle(&mut fluid.particles, parallel, |x, v, vh, a| {
            let mut acc = *a + gravity;
            for f in fields {
                acc += f.acceleration(*x);
            }
            *a = acc;
            *vh += acc * kick;
            *x += *vh * dt;
            // Velocity at the new time, estimated with this step's acceleration (used by
            // viscosity and reported to users): v(t+dt) ≈ v(t+dt/2) + a dt/2.
            *v = *vh + acc * (0.5 * dt);
            container.resolve(x, v, vh);
        });
        self.end_step(fluid, container, t0, dt);
    }

    /// Stage 5 of the implicit methods: `x += v dt` with the solved velocity, container, the
    /// bodies' safety net.
    fn drift(&mut self, fluid: &mut Fluid, container: &BoxContainer, dt: f32) {
        let t0 = Instant::now();
        let parallel = self.threads;
        for_each_particle(&mut fluid.particles, parallel, |x, v, vh, _| {
            *x += *v * dt;
            *vh = *v;
            container.resolve(x, v, vh);
        });
        self.end_step(fluid, container, t0, dt);
    }

    /// The fluid's parameters with this step's threading (`threads`).
    fn run_params(&self, fluid: &Fluid) -> super::params::FluidParams {
        super::params::FluidParams {
            parallel: self.threads,
            ..fluid.params.clone()
        }
    }

    /// The bodies' safety net ([`BoundarySet::resolve_particles`]), then the step's end.
    fn end_step(&mut self, fluid: &mut Fluid, container: &BoxContainer, t0: Instant, dt: f32) {
        let (mass, parallel) = (fluid.particle_mass(), self.threads);
        let p = &mut fluid.particles;
        self.bodies.resolve_particles(
            &mut p.position,
            &mut p.velocity,
            &mut p.velocity_half,
            mass,
            dt,
            container,
            parallel,
        );
        self.finish(fluid, t0, dt);
    }

    fn finish(&mut self, fluid: &mut Fluid, t0: Instant, dt: f32) {
        self.last.integrate = t0.elapsed();
        self.total.integrate += self.last.integrate;
        self.density_done = false;
        fluid.primed = true;
        fluid.last_dt = dt;
        fluid.time += dt as f64;
        fluid.steps += 1;
    }
}

/// Runs `f(x, v, v_half, a)` on every particle of `p`, on rayon's pool or on this thread.
fn for_each_particle(
    p: &mut super::particles::ParticleSet,
    parallel: bool,
    f: impl Fn(&mut Vec3, &mut Vec3, &mut Vec3, &mut Vec3) + Sync + Send,
) {
    max_over_particles(p, parallel, |x, v, vh, a| {
        f(x, v, vh, a);
        0.0
    });
}

/// [`for_each_particle`] with an `f` that returns a number: the largest of them (0 for none).
fn max_over_particles(
    p: &mut super::particles::ParticleSet,
    parallel: bool,
    f: impl Fn(&mut Vec3, &mut Vec3, &mut Vec3, &mut Vec3) -> f32 + Sync + Send,
) -> f32 {
    let run = |(((x, v), vh), a): (((&mut Vec3, &mut Vec3), &mut Vec3), &mut Vec3)| f(x, v, vh, a);
    if parallel {
        p.position
            .par_iter_mut()
            .zip(p.velocity.par_iter_mut())
            .zip(p.velocity_half.par_iter_mut())
            .zip(p.acceleration.par_iter_mut())
            .with_min_len(1024)
            .map(run)
            .reduce(|| 0.0, f32::max)
    } else {
        p.position
            .iter_mut()
            .zip(p.velocity.iter_mut())
            .zip(p.velocity_half.iter_mut())
            .zip(p.acceleration.iter_mut())
            .map(run)
            .fold(0.0, f32::max)
    }
}

/// Runs `f` on each fluid of `slots` in turn, with what the other fluids lend it
/// ([`Solver::neighbour`]).
pub fn for_each_with_others(
    slots: &mut [(&mut Fluid, &mut Solver)],
    mut f: impl FnMut(&mut Fluid, &mut Solver, &[FluidNeighbour]),
) {
    for i in 0..slots.len() {
        let (left, rest) = slots.split_at_mut(i);
        let Some(((fluid, solver), right)) = rest.split_first_mut() else {
            break;
        };
        let others: Vec<FluidNeighbour> = left
            .iter()
            .chain(right.iter())
            .filter_map(|(fl, so)| so.neighbour(fl))
            .collect();
        f(fluid, solver, &others);
    }
}

/// Advances several fluids that share `container` and `fields` by one step each, stage by
/// stage, so that their particles interact (density, pressure and viscosity across fluids).
/// They step together by the smallest of their dt (each fluid's adaptive one, if it has a
/// `cfl`).
pub fn step_coupled(
    slots: &mut [(&mut Fluid, &mut Solver)],
    container: &BoxContainer,
    fields: &[ForceField],
) -> Result<(), StepError> {
    validate_inputs(container, fields)?;
    let parallel = slots.iter().any(|(f, s)| s.wants_threads(f));
    on_pool(parallel, || {
        let timed: Vec<TimedField> = fields.iter().copied().map(TimedField::always).collect();
        let dt = CommonStep::of(slots.iter().map(|(f, _)| &**f), &timed).dt;
        for (fluid, solver) in slots.iter_mut() {
            solver.neighbours(fluid);
        }
        for_each_with_others(slots, |f, s, o| s.density(f, container, o));
        for_each_with_others(slots, |f, s, o| s.forces(f, o));
        for_each_with_others(slots, |f, s, o| s.pressure(f, fields, dt, o));
        for (fluid, solver) in slots.iter_mut() {
            solver.integrate(fluid, container, fields, dt);
        }
    });
    Ok(())
}

/// Runs `f` on a thread of rayon's pool when `parallel` and the calling thread is not one of
/// its (the main thread, a Bevy system's): a pass started from outside the pool hands all its
/// work to the pool and sleeps until it is done, so every pass costs a wake-up of a pool thread
/// and one back, and the serial code between passes leaves the pool idle; started on a pool
/// thread, the pass runs there too and only the other threads need waking (the gain is in
/// docs/journal/2026-12-13-benchmarks.md).
fn on_pool<R: Send>(parallel: bool, f: impl FnOnce() -> R + Send) -> R {
    if parallel && rayon::current_thread_index().is_none() {
        rayon::scope(|_| f())
    } else {
        f()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A parallel stage started outside rayon's pool runs on one of its threads (its passes
    /// then wake no thread outside the pool); a serial one, or one started inside the pool,
    /// stays on the calling thread.
    #[test]
    fn parallel_stages_run_on_the_pool_and_serial_ones_where_called() {
        assert_eq!(
            rayon::current_thread_index(),
            None,
            "the test's thread is not one of the pool's"
        );
        assert!(
            on_pool(true, rayon::current_thread_index).is_some(),
            "a parallel stage from outside the pool must run on it"
        );
        assert_eq!(
            on_pool(false, rayon::current_thread_index),
            None,
            "a serial stage must stay on the calling thread"
        );
        let (outer, inner) = rayon::scope(|_| {
            (
                rayon::current_thread_index(),
                on_pool(true, rayon::current_thread_index),
            )
        });
        assert!(outer.is_some());
        assert_eq!(
            outer, inner,
            "inside the pool a stage runs where it was called"
        );
    }
}
