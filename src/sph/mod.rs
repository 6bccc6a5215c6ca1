//! The engine-free SPH core after Müller, Charypar & Gross 2003, "Particle-Based Fluid
//! Simulation for Interactive Applications" (SCA 2003). Plain Rust over glam and rayon: no
//! Bevy anywhere in this module, so it can be tested and benchmarked alone.
//!
//! A [`Fluid`] owns its parameters and particles; a [`Solver`] owns the reusable workspace and
//! steps a fluid inside a [`BoxContainer`] under a list of [`ForceField`]s:
//!
//! ```
//! use tidepool::sph::{scenario, FluidParams, Solver};
//! let mut s = scenario::dam_break(FluidParams::water(), 1000)?;
//! let mut solver = Solver::new();
//! for _ in 0..10 {
//!     solver.step(&mut s.fluid, &s.container, &[])?;
//! }
//! assert_eq!(s.fluid.len(), 1024);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Several fluids of one world step together ([`step_coupled`]); what they decide together,
//! the common time step and how a frame is cut into steps, is [`world`]'s, and which stages a
//! step runs is [`Stages`]'.

pub mod boundary;
pub mod diagnostics;
pub mod drain;
pub mod emitter;
pub mod fields;
pub mod fluid;
pub mod forces;
pub mod grid;
pub mod health;
pub mod kernel;
pub mod params;
pub mod particles;
pub mod pass;
pub mod pressure;
pub mod region;
pub mod rigid;
pub mod scenario;
pub mod step;
pub mod tension;
pub mod timestep;
pub mod validate;
pub mod wall_pressure;
pub mod world;

pub use boundary::BoxContainer;
pub use diagnostics::FluidStats;
pub use drain::Drain;
pub use emitter::Emitter;
pub use fields::{FieldKind, ForceField, TimedField};
pub use fluid::{Fluid, FluidError};
pub use grid::NeighbourGrid;
pub use health::{EnergyWatch, HealthMonitor, Warning, WarningKind};
pub use kernel::Kernels;
pub use params::TensionModel;
pub use params::{CellOrdering, FluidParams, Models, ParamError, Stages};
pub use particles::ParticleSet;
pub use pass::FluidNeighbour;
pub use pressure::{DfsphGradient, DfsphParams, PbfParams, PressureMethod, SolveStats, TaitParams};
pub use region::Region;
pub use rigid::{
    BodyForce, BodyMotion, BoundarySet, FreeBody, MassProperties, RigidBoundary, Shape, ShapeError,
};
pub use step::{
    Solver, StageTimings, StepError, for_each_with_others, step_coupled, validate_inputs,
};
pub use timestep::{DtChoice, max_dt, max_dt_with};
pub use world::CommonStep;
