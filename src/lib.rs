//! # tidepool
//!
//! An interactive fluid + rigid-body sandbox: Smoothed Particle Hydrodynamics after Müller,
//! Charypar & Gross 2003, with a Bevy plugin (to come) on top of an engine-free core.
//!
//! - [`sph`]: the solver core — kernels, neighbour grid, forces, leap-frog step, box container,
//!   force fields, diagnostics. No Bevy import.
//! - [`bench`]: the particle-steps-per-second benchmark behind `tidepool bench`.

#![warn(missing_docs)]

pub mod bench;
pub mod sph;

/// The types most users need.
pub mod prelude {
    pub use crate::sph::{
        BoxContainer, CellOrdering, FieldKind, Fluid, FluidParams, FluidStats, ForceField, Models,
        Solver,
    };
}
