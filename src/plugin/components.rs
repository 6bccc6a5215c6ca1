//! Components and resources of the fluid plugin.

use crate::scene::TimedField;
use crate::sph::{BoxContainer, Emitter, Fluid, FluidParams, Solver};
use bevy::prelude::*;

/// The particle state of one fluid entity: the core's [`Fluid`] (parameters in force, particle
/// mass, one array per field in cell order). Systems and users read the arrays directly.
///
/// Spawning it with a [`FluidContainer`] is enough to have it stepped: it brings its
/// [`FluidWorkspace`] and [`FluidStatus`] (`#[require]`). Add [`FluidSettings`] (as
/// [`spawn_fluid`] does) to edit its parameters while it runs.
#[derive(Component, Clone, Debug)]
#[require(FluidWorkspace, FluidStatus)]
pub struct FluidState(pub Fluid);

/// The reusable workspace of one fluid (grid, neighbour lists, scratch) and its stage
/// timings.
#[derive(Component, Clone, Debug, Default)]
pub struct FluidWorkspace(pub Solver);

/// The parameters a user or UI edits: the edit buffer of the fluid's parameters (those in
/// force are [`FluidState`]'s own, `Fluid::params`). A change takes effect on the next step;
/// invalid values are refused (see [`FluidStatus::rejected`]) and the last good ones stay in
/// force.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct FluidSettings(pub FluidParams);

/// What happened to the last edit of [`FluidSettings`].
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct FluidStatus {
    /// Why the last edit was refused (`None`: it was applied).
    pub rejected: Option<String>,
}

/// The box the fluid lives in.
#[derive(Component, Clone, Copy, Debug)]
pub struct FluidContainer(pub BoxContainer);

/// An emitter feeding the fluid entity `fluid`.
#[derive(Component, Clone, Debug)]
pub struct FluidEmitter {
    /// The fluid entity that receives the particles.
    pub fluid: Entity,
    /// The nozzle.
    pub emitter: Emitter,
}

/// A drain: removes the particles of `fluid` that enter its sphere (counted in
/// [`crate::plugin::FluidReport::drained`]).
#[derive(Component, Clone, Debug)]
pub struct FluidDrain {
    /// The fluid entity it drains.
    pub fluid: Entity,
    /// The sink.
    pub drain: crate::sph::Drain,
}

/// A force field acting on every fluid in its time window (times are the fluids' own).
#[derive(Component, Clone, Debug)]
pub struct FluidForceField(pub TimedField);

/// A rigid body spawned from a scene, with its scene name (for `bodies_*.csv`).
#[derive(Component, Clone, Debug)]
pub struct SceneBody {
    /// The body's name in the scene.
    pub name: String,
}

/// Marks everything a scene spawned, so a reload can replace it.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct SceneMember;

/// The fluids' clock: simulated time and the tick's target.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidClock {
    /// Simulated time of the fluids in seconds.
    pub time: f64,
    /// Time the fluids are stepped towards (the schedule's elapsed time).
    pub target: f64,
    /// The common dt of the last step in seconds.
    pub dt: f32,
    /// SPH steps in the last tick.
    pub substeps: u32,
    /// SPH steps since the start.
    pub steps: u64,
    /// When set, ticks advance neither the fluids nor rapier's bodies (the plugin turns
    /// rapier's pipeline off, see [`super::FluidSystems::Settings`]): everything holds still,
    /// bit for bit, and no time is owed on resume.
    pub paused: bool,
    /// While paused: run exactly the next tick (fluids and bodies), then hold again. Cleared
    /// by that tick.
    pub step_once: bool,
}

/// Spawns one fluid entity, named, in `container`, with its [`FluidSettings`]; returns it.
pub fn spawn_fluid(
    commands: &mut Commands,
    name: impl Into<String>,
    fluid: Fluid,
    container: BoxContainer,
) -> Entity {
    commands
        .spawn((
            Name::new(name.into()),
            FluidSettings(fluid.params().clone()),
            FluidState(fluid),
            FluidContainer(container),
        ))
        .id()
}
