//! The simulation step as the paper's algorithm (Müller et al. 2003, sections 3 and 5):
//! neighbours → density and pressure → forces → integrate (leap-frog) and collide, each stage
//! timed. A stage whose models are all off does not run.

use super::boundary::{BoxContainer, ContainerError};
use super::fields::{FieldError, ForceField};
use super::fluid::Fluid;
use super::forces::{FluidNeighbour, PassScratch, coupling_force_pass, density_pass, force_pass};
use super::grid::NeighbourGrid;
use super::particles::PermuteScratch;
use super::rigid::BoundarySet;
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
    /// Pressure, viscosity and surface-tension forces.
    pub forces: Duration,
    /// Gravity, force fields, leap-frog integration and container collisions.
    pub integrate: Duration,
}

impl StageTimings {
    /// Sum of all stages.
    pub fn total(&self) -> Duration {
        self.neighbours + self.density + self.forces + self.integrate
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
/// [`Solver::integrate`].
#[derive(Clone, Debug, Default)]
pub struct Solver {
    grid: NeighbourGrid,
    scratch: PermuteScratch,
    passes: PassScratch,
    bodies: BoundarySet,
    /// Whether the density stage of the current step has run (the packed data are current).
    density_done: bool,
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
        self.neighbours(fluid);
        self.density(fluid, container, &[]);
        self.forces(fluid, &[]);
        let dt = fluid.params().dt;
        self.integrate(fluid, container, fields, dt);
        Ok(())
    }

    /// What this solver's fluid lends to the other fluids of its world: valid for
    /// [`Solver::density`] after this fluid's [`Solver::neighbours`], and for
    /// [`Solver::forces`] after its [`Solver::density`] (before, its contribution is left
    /// out). `None` if the fluid does not take part in the particle interactions.
    pub fn neighbour<'a>(&'a self, fluid: &Fluid) -> Option<FluidNeighbour<'a>> {
        let models = fluid.params().models;
        models.needs_density().then_some(FluidNeighbour {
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
        let params = fluid.params();
        if !params.models.needs_density() {
            return;
        }
        let (h, ordering, parallel) = (fluid.kernels().h, params.ordering, params.parallel);
        let t0 = Instant::now();
        self.grid.rebuild(
            &mut fluid.particles,
            h,
            ordering,
            parallel,
            &mut self.scratch,
        );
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
        if !fluid.params().models.needs_density() {
            return;
        }
        let t0 = Instant::now();
        let (kernels, mass) = (*fluid.kernels(), fluid.particle_mass());
        self.bodies.prepare(kernels.h, fluid.params.parallel);
        density_pass(
            &mut fluid.particles,
            &self.grid,
            &kernels,
            mass,
            &fluid.params,
            container,
            &self.bodies,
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
        let models = fluid.params().models;
        let runs_forces = models.pressure || models.viscosity || models.needs_colour_field();
        if runs_forces && self.density_done {
            let t0 = Instant::now();
            let (kernels, mass) = (*fluid.kernels(), fluid.particle_mass());
            force_pass(
                &mut fluid.particles,
                &self.grid,
                &kernels,
                mass,
                &fluid.params,
                &self.passes,
            );
            let others: Vec<FluidNeighbour> =
                others.iter().filter(|o| o.has_density).copied().collect();
            coupling_force_pass(
                &mut fluid.particles,
                &kernels,
                &fluid.params,
                &others,
                &self.passes,
            );
            if !self.bodies.is_empty() {
                self.bodies.gather_forces(
                    &self.grid,
                    (&self.passes.position_pw, &self.passes.velocity_w),
                    &kernels,
                    mass,
                    &fluid.params,
                );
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
        if models.needs_colour_field() {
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

    /// Stage 4: gravity and external fields, leap-frog integration over `dt` (normally the
    /// parameters' dt; fluids that interact step together with a common one), container
    /// collisions, and the rigid bodies' safety net ([`BoundarySet::resolve`]). Ends the step.
    pub fn integrate(
        &mut self,
        fluid: &mut Fluid,
        container: &BoxContainer,
        fields: &[ForceField],
        dt: f32,
    ) {
        let t0 = Instant::now();
        let params = &fluid.params;
        let gravity = if params.models.gravity {
            params.gravity
        } else {
            Vec3::ZERO
        };
        let parallel = params.parallel;
        // Leap-frog (kick-drift): v(t+dt/2) = v(t−dt/2) + a(t) dt, x(t+dt) = x(t) + v(t+dt/2) dt.
        // The first step starts the half-step velocity from v(0) with a half kick.
        let kick = if fluid.primed { dt } else { 0.5 * dt };
        let mass = fluid.particle_mass();
        let p = &mut fluid.particles;
        let integrate = |(((x, v), vh), a): (((&mut Vec3, &mut Vec3), &mut Vec3), &mut Vec3)| {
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
        };
        if parallel {
            p.position
                .par_iter_mut()
                .zip(p.velocity.par_iter_mut())
                .zip(p.velocity_half.par_iter_mut())
                .zip(p.acceleration.par_iter_mut())
                .with_min_len(1024)
                .for_each(integrate);
        } else {
            p.position
                .iter_mut()
                .zip(p.velocity.iter_mut())
                .zip(p.velocity_half.iter_mut())
                .zip(p.acceleration.iter_mut())
                .for_each(integrate);
        }
        self.bodies.resolve_particles(
            &mut p.position,
            &mut p.velocity,
            &mut p.velocity_half,
            mass,
            dt,
            container,
            parallel,
        );
        self.last.integrate = t0.elapsed();
        self.total.integrate += self.last.integrate;
        self.density_done = false;
        fluid.primed = true;
        fluid.time += dt as f64;
        fluid.steps += 1;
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
/// They step together by the smallest of their dt.
pub fn step_coupled(
    slots: &mut [(&mut Fluid, &mut Solver)],
    container: &BoxContainer,
    fields: &[ForceField],
) -> Result<(), StepError> {
    validate_inputs(container, fields)?;
    let dt = slots
        .iter()
        .map(|(f, _)| f.params().dt)
        .fold(f32::INFINITY, f32::min);
    for (fluid, solver) in slots.iter_mut() {
        solver.neighbours(fluid);
    }
    for_each_with_others(slots, |f, s, o| s.density(f, container, o));
    for_each_with_others(slots, |f, s, o| s.forces(f, o));
    for (fluid, solver) in slots.iter_mut() {
        solver.integrate(fluid, container, fields, dt);
    }
    Ok(())
}
