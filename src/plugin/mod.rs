//! The Bevy layer: [`FluidPlugin`] runs the SPH core's stages as systems, [`FluidScenePlugin`]
//! loads scene files as assets and spawns them (fluids, rapier bodies, emitters, force
//! fields), and [`SandboxPlugins`] is the set the game and the headless command line share.
//!
//! A fluid is one entity: its particle arrays live in its [`FluidState`] component (one array
//! per field, in cell order), its workspace in [`FluidWorkspace`], its editable parameters in
//! [`FluidSettings`]. Each tick of the plugin's schedule (`FixedUpdate` unless configured)
//! runs, in order:
//!
//! 1. [`FluidSystems::Settings`]: edited settings are checked and applied (or refused, with the
//!    message in [`FluidStatus`], keeping the last good ones); rapier's pipeline follows the
//!    pause of [`FluidClock`]; the player's tool ([`tools::FluidTool`]) becomes a force field;
//! 2. [`FluidSystems::Bodies`]: the rapier bodies' state for this tick (the coupling systems);
//! 3. [`FluidSystems::Step`]: as many SPH steps as fit in the tick (substeps of the fluids'
//!    common dt), each running the [`FluidSubstep`] schedule, whose sets are chained:
//!    [`FluidSystems::Emit`] (emitters, then drains) → [`FluidSystems::Pose`] (bodies to the solvers) →
//!    [`FluidSystems::Neighbours`] → [`FluidSystems::Density`] → [`FluidSystems::Forces`]
//!    (viscosity, surface tension and surface flags, and the explicit methods' pressure, in
//!    one neighbour loop) → [`FluidSystems::Pressure`] (the implicit methods' solve) →
//!    [`FluidSystems::Integrate`] → [`FluidSystems::Coupling`] (forces to the bodies);
//! 4. [`FluidSystems::Apply`]: the fluids' impulses to the dynamic bodies, before rapier steps;
//! 5. [`FluidSystems::Diagnostics`]: [`FluidReport`] and the Bevy diagnostics, then, if the
//!    app has a [`SlowMotion`], the virtual clock's speed.
//!
//! A stage that no fluid needs does not run (run conditions on [`FluidModelsInUse`]); inside a
//! stage, a model a fluid does not use costs nothing (the core compiles one pass per model set).
//! Fluids of one world interact: the stages run for every fluid before the next stage starts.

mod components;
#[cfg(feature = "rapier")]
mod coupling;
mod scene;
#[cfg(feature = "rapier")]
mod sensor;
mod systems;
pub mod tools;

pub use components::*;
#[cfg(feature = "rapier")]
pub use coupling::{
    BodyKind, CoupledBodies, FLUID_GROUP, FluidBoundary, FluidShape, IgnoreBodies, NoFluidContact,
    shape_of,
};
pub use scene::*;
#[cfg(feature = "rapier")]
pub use sensor::FluidSensor;
pub use systems::{FluidModelsInUse, FluidReport, FluidStageRuns, SlowMotion, StageMillis};

#[cfg(feature = "rapier")]
use bevy::app::{PluginGroup, PluginGroupBuilder};
use bevy::diagnostic::{Diagnostic, DiagnosticPath, RegisterDiagnostic};
use bevy::ecs::intern::Interned;
use bevy::ecs::schedule::{ScheduleLabel, SystemSet};
use bevy::prelude::*;

/// The types a user of the plugin needs: `use tidepool::plugin::prelude::*;`.
pub mod prelude {
    #[cfg(feature = "rapier")]
    pub use super::{
        FluidBoundary, FluidSensor, FluidShape, IgnoreBodies, NoFluidContact, SandboxPlugins,
    };
    pub use super::{
        FluidClock, FluidContainer, FluidDrain, FluidEmitter, FluidForceField, FluidPlugin,
        FluidReport, FluidScenePlugin, FluidSceneRoot, FluidSettings, FluidState, FluidStatus,
        FluidSubstep, FluidSystems, FluidWorkspace, SceneBody, SceneMember, spawn_fluid,
        spawn_scene,
    };
    pub use crate::scene::TimedField;
    pub use crate::sph::{BoxContainer, FieldKind, Fluid, FluidParams, ForceField, PressureMethod};
}

/// The plugin's system sets. `Settings`, `Bodies`, `Step`, `Apply` and `Diagnostics` run,
/// chained, in the plugin's schedule (`FixedUpdate` by default, before rapier's
/// `PhysicsSet::SyncBackend`); the stages `Emit` … `Coupling` run, chained, in
/// [`FluidSubstep`], once per SPH step.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FluidSystems {
    /// Checks and applies edited [`FluidSettings`].
    Settings,
    /// Reads the rapier bodies' state for this tick ([`FluidBoundary`]; only if there are
    /// colliders).
    Bodies,
    /// Runs the SPH steps of this tick.
    Step,
    /// Gives the dynamic bodies the tick's impulses from the fluids (only if there are
    /// coupled colliders).
    Apply,
    /// Updates [`FluidReport`] and the Bevy diagnostics.
    Diagnostics,
    /// Emitters add particles (only if there are emitters).
    Emit,
    /// The bodies, posed for this step, go to each fluid's solver (only if there are coupled
    /// colliders).
    Pose,
    /// Sort into cell order, grid, neighbour lists (section 5 of the paper).
    Neighbours,
    /// Density and pressure (eqs. 3, 12), across fluids.
    Density,
    /// Viscosity, surface tension (eqs. 14, 19), surface flags, and the pressure force of
    /// the explicit methods (eq. 10).
    Forces,
    /// The pressure solve of the implicit methods (only if a fluid uses one).
    Pressure,
    /// Gravity, force fields, leap-frog integration, container, bodies' safety net.
    Integrate,
    /// The forces the fluid exerted on the bodies in this step go to the bodies (only if
    /// there are coupled colliders).
    Coupling,
}

/// The schedule that holds one SPH step's stages; [`FluidSystems::Step`] runs it as many
/// times per tick as the fluids' dt fits into the tick.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct FluidSubstep;

/// Diagnostic paths ([`bevy::diagnostic::DiagnosticsStore`]).
pub mod diagnostic_paths {
    use bevy::diagnostic::DiagnosticPath;
    /// Particles in all fluids.
    pub const PARTICLES: DiagnosticPath = DiagnosticPath::const_new("tidepool/particles");
    /// Mean neighbours per particle.
    pub const NEIGHBOURS: DiagnosticPath =
        DiagnosticPath::const_new("tidepool/neighbours_per_particle");
    /// Mean |ρ − ρ0|/ρ0 in per cent.
    pub const DENSITY_ERROR_MEAN: DiagnosticPath =
        DiagnosticPath::const_new("tidepool/density_error_mean_pct");
    /// Largest |ρ − ρ0|/ρ0 in per cent.
    pub const DENSITY_ERROR_MAX: DiagnosticPath =
        DiagnosticPath::const_new("tidepool/density_error_max_pct");
    /// Mean max(ρ − ρ0, 0)/ρ0 in per cent (the compression alone).
    pub const COMPRESSION_MEAN: DiagnosticPath =
        DiagnosticPath::const_new("tidepool/compression_mean_pct");
    /// The common time step in seconds.
    pub const DT: DiagnosticPath = DiagnosticPath::const_new("tidepool/dt");
    /// SPH steps taken in all.
    pub const STEPS: DiagnosticPath = DiagnosticPath::const_new("tidepool/steps");
    /// SPH steps in the last tick.
    pub const SUBSTEPS: DiagnosticPath = DiagnosticPath::const_new("tidepool/substeps");
    /// Milliseconds per tick in the neighbour stage.
    pub const NEIGHBOURS_MS: DiagnosticPath =
        DiagnosticPath::const_new("tidepool/stage/neighbours_ms");
    /// Milliseconds per tick in the density stage.
    pub const DENSITY_MS: DiagnosticPath = DiagnosticPath::const_new("tidepool/stage/density_ms");
    /// Milliseconds per tick in the force stage.
    pub const FORCES_MS: DiagnosticPath = DiagnosticPath::const_new("tidepool/stage/forces_ms");
    /// Milliseconds per tick in the pressure stage (implicit solvers).
    pub const PRESSURE_MS: DiagnosticPath = DiagnosticPath::const_new("tidepool/stage/pressure_ms");
    /// Pressure-solve iterations in the last tick.
    pub const ITERATIONS: DiagnosticPath = DiagnosticPath::const_new("tidepool/iterations");
    /// Milliseconds per tick in the integration stage.
    pub const INTEGRATE_MS: DiagnosticPath =
        DiagnosticPath::const_new("tidepool/stage/integrate_ms");
    /// All of them.
    pub const ALL: [DiagnosticPath; 14] = [
        PARTICLES,
        NEIGHBOURS,
        DENSITY_ERROR_MEAN,
        DENSITY_ERROR_MAX,
        COMPRESSION_MEAN,
        DT,
        STEPS,
        SUBSTEPS,
        NEIGHBOURS_MS,
        DENSITY_MS,
        FORCES_MS,
        PRESSURE_MS,
        ITERATIONS,
        INTEGRATE_MS,
    ];
}

/// Runs the SPH core on the fluid entities of a world.
pub struct FluidPlugin {
    schedule: Interned<dyn ScheduleLabel>,
    /// The most SPH steps one tick may run (a tick longer than that many dt is cut short, so a
    /// stalled frame cannot snowball). Default 1000.
    pub max_substeps: u32,
}

impl Default for FluidPlugin {
    fn default() -> Self {
        Self {
            schedule: FixedUpdate.intern(),
            max_substeps: 1000,
        }
    }
}

impl FluidPlugin {
    /// Runs the plugin's systems in `schedule` instead of `FixedUpdate` (for instance `Update`
    /// to step by the frame time).
    pub fn in_schedule(mut self, schedule: impl ScheduleLabel) -> Self {
        self.schedule = schedule.intern();
        self
    }
}

impl Plugin for FluidPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<FluidClock>()
            .init_resource::<FluidReport>()
            .init_resource::<FluidModelsInUse>()
            .init_resource::<FluidStageRuns>()
            .insert_resource(systems::MaxSubsteps(self.max_substeps));
        #[cfg(feature = "rapier")]
        app.init_resource::<CoupledBodies>();
        for path in diagnostic_paths::ALL {
            app.register_diagnostic(Diagnostic::new(path as DiagnosticPath));
        }
        let sets = (
            FluidSystems::Settings,
            FluidSystems::Bodies,
            FluidSystems::Step,
            FluidSystems::Apply,
            FluidSystems::Diagnostics,
        )
            .chain();
        // Before rapier reads the bodies, so this tick's impulses go into its step.
        #[cfg(feature = "rapier")]
        let sets = sets.before(bevy_rapier3d::plugin::PhysicsSet::SyncBackend);
        app.configure_sets(self.schedule, sets).add_systems(
            self.schedule,
            (
                (
                    systems::apply_settings,
                    tools::sync_tool.run_if(resource_exists::<tools::FluidTool>),
                )
                    .chain()
                    .in_set(FluidSystems::Settings),
                systems::run_substeps.in_set(FluidSystems::Step),
                (
                    systems::report,
                    systems::slow_motion.run_if(resource_exists::<systems::SlowMotion>),
                )
                    .chain()
                    .in_set(FluidSystems::Diagnostics),
            ),
        );
        #[cfg(feature = "rapier")]
        app.add_systems(
            self.schedule,
            (
                systems::follow_pause
                    .after(systems::apply_settings)
                    .before(tools::sync_tool)
                    .in_set(FluidSystems::Settings),
                coupling::read_bodies
                    .in_set(FluidSystems::Bodies)
                    .run_if(coupling::has_colliders),
                (
                    coupling::apply_impulses.run_if(coupling::has_boundaries),
                    tools::grab_spring.run_if(resource_exists::<tools::Grab>),
                    sensor::sense.run_if(any_with_component::<FluidSensor>),
                )
                    .chain()
                    .in_set(FluidSystems::Apply),
            ),
        );

        app.init_schedule(FluidSubstep);
        // Its sets are chained and the stages spread their passes over rayon's pool: the
        // multi-threaded executor's hand-offs between them only competed with rayon's threads
        // (see `fixed_schedules_on_one_thread`).
        app.edit_schedule(FluidSubstep, on_one_thread);
        app.configure_sets(
            FluidSubstep,
            (
                FluidSystems::Emit,
                FluidSystems::Pose,
                FluidSystems::Neighbours,
                FluidSystems::Density,
                FluidSystems::Forces,
                FluidSystems::Pressure,
                FluidSystems::Integrate,
                FluidSystems::Coupling,
            )
                .chain(),
        )
        .add_systems(
            FluidSubstep,
            (
                (systems::emit, systems::drain)
                    .chain()
                    .in_set(FluidSystems::Emit)
                    .run_if(systems::uses_emitters),
                systems::neighbours
                    .in_set(FluidSystems::Neighbours)
                    .run_if(systems::uses_density),
                systems::density
                    .in_set(FluidSystems::Density)
                    .run_if(systems::uses_density),
                systems::forces
                    .in_set(FluidSystems::Forces)
                    .run_if(systems::uses_forces),
                systems::pressure
                    .in_set(FluidSystems::Pressure)
                    .run_if(systems::uses_implicit),
                systems::integrate.in_set(FluidSystems::Integrate),
            ),
        );
        #[cfg(feature = "rapier")]
        app.add_systems(
            FluidSubstep,
            (
                // Always: a body that left (or opted out) must leave the solvers too.
                coupling::pose_bodies.in_set(FluidSystems::Pose),
                coupling::take_forces
                    .in_set(FluidSystems::Coupling)
                    .run_if(coupling::has_boundaries),
            ),
        );
    }
}

/// Puts the fixed-timestep schedules (`FixedFirst` to `FixedLast`, where the plugin's tick and
/// rapier's step run) on Bevy's single-threaded executor, as [`FluidPlugin`] does for its own
/// [`FluidSubstep`] schedule. The plugin's and rapier's systems there run one after another
/// (their sets are chained), and the fluid's stages spread their passes over rayon's pool
/// themselves; on a machine of few cores the multi-threaded executor's hand-offs between
/// systems only compete with rayon's threads. Measured on 2 cores (headless, the play scenes,
/// docs/journal/2026-12-13-benchmarks.md, real time ×): the substep schedule on one thread
/// +3-14 %, with these +7-36 %, every schedule on one thread (which the headless app does)
/// +7-39 %. `tidepool play` calls it; an app whose other fixed-timestep systems are heavy and
/// independent may prefer not to.
pub fn fixed_schedules_on_one_thread(app: &mut App) {
    app.edit_schedule(FixedFirst, on_one_thread)
        .edit_schedule(FixedPreUpdate, on_one_thread)
        .edit_schedule(FixedUpdate, on_one_thread)
        .edit_schedule(FixedPostUpdate, on_one_thread)
        .edit_schedule(FixedLast, on_one_thread);
}

/// Puts `schedule` on Bevy's single-threaded executor (see
/// [`fixed_schedules_on_one_thread`]).
pub(crate) fn on_one_thread(schedule: &mut Schedule) {
    schedule.set_executor(bevy::ecs::schedule::SingleThreadedExecutor::new());
}

/// The plugins the sandbox uses with or without a window: rapier (stepped in `FixedUpdate`),
/// [`FluidPlugin`] and [`FluidScenePlugin`]. An app with its own rapier setup adds
/// [`FluidPlugin`] and [`FluidScenePlugin`] itself instead.
#[cfg(feature = "rapier")]
pub struct SandboxPlugins;

#[cfg(feature = "rapier")]
impl PluginGroup for SandboxPlugins {
    fn build(self) -> PluginGroupBuilder {
        PluginGroupBuilder::start::<Self>()
            .add(bevy_rapier3d::plugin::RapierPhysicsPlugin::<()>::default().in_fixed_schedule())
            .add(FluidPlugin::default())
            .add(FluidScenePlugin)
    }
}
