//! The simulation step as the paper's algorithm (Müller et al. 2003, sections 3 and 5):
//! neighbours → density and pressure → forces → integrate (leap-frog) and collide, each stage
//! timed. A stage whose models are all off does not run.

use super::boundary::{BoxContainer, ContainerError};
use super::fields::{FieldError, ForceField};
use super::fluid::Fluid;
use super::forces::{PassScratch, density_pass, force_pass};
use super::grid::NeighbourGrid;
use super::particles::PermuteScratch;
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

    fn add(&mut self, o: &StageTimings) {
        self.neighbours += o.neighbours;
        self.density += o.density;
        self.forces += o.forces;
        self.integrate += o.integrate;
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
#[derive(Clone, Debug, Default)]
pub struct Solver {
    grid: NeighbourGrid,
    scratch: PermuteScratch,
    passes: PassScratch,
    /// Timings of the last step.
    pub last: StageTimings,
    /// Timings summed over all steps since creation or [`Solver::reset_timings`].
    pub total: StageTimings,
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
        container.validate().map_err(StepError::Container)?;
        for (i, f) in fields.iter().enumerate() {
            f.validate().map_err(|e| StepError::Field(i, e))?;
        }
        let params = fluid.params().clone();
        let kernels = *fluid.kernels();
        let mass = fluid.particle_mass();
        let models = params.models;
        let mut t = StageTimings::default();

        // 1. Neighbours: sort into cell order, grid, neighbour lists (section 5).
        let needs_density = models.needs_density();
        let runs_forces = models.pressure || models.viscosity || models.needs_colour_field();
        if needs_density {
            let t0 = Instant::now();
            self.grid.rebuild(
                &mut fluid.particles,
                kernels.h,
                params.ordering,
                params.parallel,
                &mut self.scratch,
            );
            t.neighbours = t0.elapsed();

            // 2. Density and pressure (eqs. 3, 12).
            let t0 = Instant::now();
            density_pass(
                &mut fluid.particles,
                &self.grid,
                &kernels,
                mass,
                &params,
                container,
                &mut self.passes,
            );
            t.density = t0.elapsed();
        }

        // 3. Internal forces (eqs. 10, 14, 19).
        if runs_forces {
            let t0 = Instant::now();
            force_pass(
                &mut fluid.particles,
                &self.grid,
                &kernels,
                mass,
                &params,
                &self.passes,
            );
            t.forces = t0.elapsed();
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

        // 4. Integrate: gravity and fields, leap-frog, container.
        let t0 = Instant::now();
        let gravity = if models.gravity {
            params.gravity
        } else {
            Vec3::ZERO
        };
        let dt = params.dt;
        // Leap-frog (kick-drift): v(t+dt/2) = v(t−dt/2) + a(t) dt, x(t+dt) = x(t) + v(t+dt/2) dt.
        // The first step starts the half-step velocity from v(0) with a half kick.
        let kick = if fluid.primed { dt } else { 0.5 * dt };
        let p = &mut fluid.particles;
        let integrate = |(((x, v), vh), a): (((&mut Vec3, &mut Vec3), &mut Vec3), &mut Vec3)| {
            let mut acc = if runs_forces { *a } else { Vec3::ZERO } + gravity;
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
        if params.parallel {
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
        t.integrate = t0.elapsed();

        fluid.primed = true;
        fluid.time += dt as f64;
        fluid.steps += 1;
        self.last = t;
        self.total.add(&t);
        Ok(())
    }
}
