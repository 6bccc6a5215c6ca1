//! # tidepool
//!
//! An interactive fluid + rigid-body sandbox: Smoothed Particle Hydrodynamics after Müller,
//! Charypar & Gross 2003, with a Bevy plugin on top of an engine-free core.
//!
//! - [`sph`]: the solver core — kernels, neighbour grid, forces, leap-frog step, box container,
//!   force fields, emitters, diagnostics. No Bevy import.
//! - [`scene`]: RON scene files — schema, checks with file/line/field errors, `--set`
//!   overrides, and the SPH objects a scene describes. No Bevy import.
//! - `plugin` (feature `bevy`, on by default): [`plugin::FluidPlugin`], the SPH stages as
//!   Bevy systems, scenes as assets, rapier bodies, diagnostics.
//! - `headless` (feature `bevy`): windowless runs of a scene in a Bevy app, CSV frames and the
//!   JSON summary behind `tidepool run`.
//! - [`surface`]: the fluid's surface by marching cubes on the colour field, OBJ/PLY export.
//!   No Bevy import.
//! - `app` (feature `app`, on by default): the render layer (splats, marching-cubes surface,
//!   colour modes, bodies), the windowed sandbox's panels and keys, offscreen screenshots.
//! - [`bench`]: the particle-steps-per-second benchmark behind `tidepool bench`.

#![warn(missing_docs)]

#[cfg(feature = "app")]
pub mod app;
pub mod bench;
#[cfg(feature = "bevy")]
pub mod headless;
#[cfg(feature = "bevy")]
pub mod plugin;
pub mod scene;
pub mod sph;
pub mod surface;

/// The types most users need.
pub mod prelude {
    pub use crate::sph::{
        BoxContainer, CellOrdering, FieldKind, Fluid, FluidParams, FluidStats, ForceField, Models,
        Solver,
    };
}
