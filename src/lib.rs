//! # tidepool
//!
//! An interactive fluid + rigid-body sandbox: Smoothed Particle Hydrodynamics after Müller,
//! Charypar & Gross 2003, with a Bevy plugin on top of an engine-free core.
//!
//! - [`sph`]: the solver core — kernels, neighbour grid, the pressure solvers (Müller 2003,
//!   Tait, DFSPH, PBF), non-pressure forces, time-step control, box container, rigid
//!   boundaries, force fields, emitters, drains, diagnostics and health checks. No Bevy import.
//! - [`scene`]: RON scene files — schema, checks with file/line/column/field errors
//!   ([`scene::SceneErrors`]), `PATH=VALUE` overrides, and the SPH objects a scene describes
//!   ([`scene::build`]). No Bevy import.
//! - [`surface`]: the fluid's surface by marching cubes on the colour field, OBJ/PLY export.
//!   No Bevy import.
//! - `bench` (feature `bench`, which `cli` turns on): the benchmark harness behind
//!   `tidepool bench` (the step, the solvers' trade, each model's price); not the engine's API.
//! - `plugin` (feature `bevy`): `FluidPlugin`, the SPH stages as Bevy systems in
//!   `FluidSystems` sets, scenes as assets, the player's tools, diagnostics; with the feature
//!   `rapier`, two-way coupling with bevy_rapier3d bodies and `SandboxPlugins`.
//!   `plugin::prelude` has what an app needs.
//! - `headless` (feature `bevy`): windowless runs of a scene in a Bevy app, CSV frames and the
//!   JSON summary behind `tidepool run`.
//! - `app` (feature `app`, on by default): the render layer (splats, marching-cubes surface,
//!   colour modes, bodies), the windowed sandbox's panels and keys, offscreen screenshots.
//!
//! Features: none builds the core, scene and surface modules (glam, rayon, serde, ron);
//! `bench` the benchmark harness; `bevy` the headless plugin; `rapier` adds the rigid bodies;
//! `cli` the `tidepool` binary; `app` (default) the window. `examples/` shows each way of using the crate.
//!
//! Errors are typed: the core's (`sph::FluidError`, `sph::ParamError`, `sph::step::StepError`,
//! `sph::rigid::ShapeError` ...), [`scene::SceneErrors`] and [`scene::BuildError`],
//! `plugin::SpawnError`, `headless::RunError`, `bench::BenchError`; none names a command-line
//! flag.

#![warn(missing_docs)]

#[cfg(feature = "app")]
pub mod app;
#[cfg(feature = "bench")]
pub mod bench;
#[cfg(feature = "bevy")]
pub mod headless;
#[cfg(feature = "bevy")]
pub mod plugin;
pub mod scene;
pub mod sph;
pub mod surface;

/// The glam the core uses (Bevy 0.20's): its `Vec3` and `Quat` are the core's and the plugin's types.
pub use glam;

/// The types most users need.
pub mod prelude {
    pub use crate::sph::{
        BoxContainer, CellOrdering, FieldKind, Fluid, FluidParams, FluidStats, ForceField, Models,
        Solver,
    };
}
