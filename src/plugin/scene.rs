//! Scenes in a Bevy world: the asset loader for scene files, and spawning a scene's fluids,
//! rapier bodies (with the container's walls as fixed colliders), emitters, drains and force
//! fields.

use super::FluidReport;
use super::components::*;
#[cfg(feature = "rapier")]
use super::coupling::{FluidShape, NoFluidContact};
#[cfg(feature = "rapier")]
use super::sensor::FluidSensor;
use crate::scene::{self, BuildError, Scene, SceneErrors};
#[cfg(feature = "rapier")]
use crate::scene::{SensorSpec, ShapeSpec};
use crate::sph::for_each_with_others;
use bevy::asset::io::Reader;
use bevy::asset::{AssetLoader, LoadContext};
use bevy::prelude::*;
#[cfg(feature = "rapier")]
use bevy_rapier3d::prelude::{
    Ccd, Collider, ColliderMassProperties, Friction, Restitution, RigidBody, Sensor, Velocity,
};

/// A checked scene file, loaded through the asset server.
#[derive(Asset, TypePath, Clone, Debug)]
pub struct SceneAsset(pub Scene);

/// Why a scene file did not load.
#[derive(Debug, thiserror::Error)]
pub enum SceneLoadError {
    /// The file could not be read.
    #[error("cannot read the scene: {0}")]
    Io(std::io::Error),
    /// The file is not a valid scene (file, line, field, what was expected).
    #[error(transparent)]
    Scene(SceneErrors),
}

/// Why a scene did not spawn.
#[derive(Debug, thiserror::Error)]
pub enum SpawnError {
    /// The core refused a fluid, drain or the container (not for a validated scene).
    #[error(transparent)]
    Build(#[from] BuildError),
    /// Rapier refused a body's shape.
    #[error("bodies[{index}].shape: {reason}")]
    BodyShape {
        /// Index in `bodies`.
        index: usize,
        /// Rapier's reason.
        reason: String,
    },
    /// The scene has rigid bodies and this build has no rapier.
    #[error(
        "the scene has {count} rigid bodies, and this build of tidepool has no rigid bodies (its `rapier` feature is off)"
    )]
    NoRapier {
        /// Bodies in the scene.
        count: usize,
    },
}

/// Loads `.ron` scene files as [`SceneAsset`]s with the checks of [`scene::load_str`].
#[derive(Default, TypePath)]
pub struct SceneLoader;

impl AssetLoader for SceneLoader {
    type Asset = SceneAsset;
    type Settings = ();
    type Error = SceneLoadError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        ctx: &mut LoadContext<'_>,
    ) -> Result<SceneAsset, SceneLoadError> {
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(SceneLoadError::Io)?;
        let text = String::from_utf8_lossy(&bytes);
        let name = ctx.path().to_string();
        scene::load_str(&text, &name, &[])
            .map(SceneAsset)
            .map_err(SceneLoadError::Scene)
    }

    fn extensions(&self) -> &[&str] {
        &["ron"]
    }
}

/// Marks the fixed colliders a scene adds as the container's walls for the rigid bodies
/// (the fluid has its own box walls); the renderer draws the container instead of them.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct ContainerWall;

/// Put on an entity to have the scene of this handle spawned when it loads, and spawned anew
/// whenever the file changes (hot reload). A file that fails to load keeps the running scene.
#[derive(Component, Clone, Debug)]
pub struct FluidSceneRoot(pub Handle<SceneAsset>);

/// The scene in the world, as last spawned (at the [`ParticleBudget`], if there is one).
#[derive(Resource, Clone, Debug)]
pub struct ActiveScene(pub Scene);

/// The particle budget every scene is spawned at ([`crate::scene::budget::at_particles`]):
/// without this resource, or with no count, each scene at its own spacing. The sandbox's
/// `--particles` and its panel set it; a reset or a new scene applies a new count.
#[derive(Resource, Clone, Debug, Default)]
pub struct ParticleBudget {
    /// The particles a scene is laid at (`None`: the scene's own spacing).
    pub particles: Option<u64>,
    /// Where the count came from, for the panel and the summary.
    pub source: BudgetSource,
    /// What this machine measured, if it was timed (`--particles auto`): the count it holds
    /// in real time and the calibration's account.
    pub calibration: Option<(u64, String)>,
    /// What the last spawn made of the count: the particles laid, the spacing, a limit.
    pub last: Option<(u64, f32, Option<crate::scene::budget::BudgetLimit>)>,
}

/// Where a [`ParticleBudget`]'s count came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BudgetSource {
    /// No budget: the scene's spacing.
    #[default]
    Scene,
    /// A count that was asked for (`--particles N`, the panel's slider).
    Count,
    /// This machine measured (`--particles auto`).
    Auto,
}

impl BudgetSource {
    /// `scene`, `count` or `auto` (the JSON summary's `budget`).
    pub fn name(&self) -> &'static str {
        match self {
            BudgetSource::Scene => "scene",
            BudgetSource::Count => "count",
            BudgetSource::Auto => "auto",
        }
    }
}

/// Registers the scene asset and its loader (when an `AssetPlugin` is present) and spawns
/// scenes named by [`FluidSceneRoot`].
pub struct FluidScenePlugin;

impl Plugin for FluidScenePlugin {
    fn build(&self, app: &mut App) {
        if app.is_plugin_added::<AssetPlugin>() {
            app.init_asset::<SceneAsset>()
                .register_asset_loader(SceneLoader)
                .add_systems(Update, spawn_loaded_scenes);
        }
        #[cfg(feature = "rapier")]
        app.add_systems(PreUpdate, scene_gravity);
    }
}

/// Rapier's gravity is the scene's (`gravity`, which the fluids already have): set when a
/// scene is spawned and when a rapier context appears, so that a body in a zero-gravity
/// scene floats with its water instead of falling through it.
#[cfg(feature = "rapier")]
fn scene_gravity(
    scene: Option<Res<ActiveScene>>,
    mut configs: Query<&mut bevy_rapier3d::plugin::RapierConfiguration>,
) {
    let Some(scene) = scene else { return };
    let g = v3(scene.0.gravity);
    for mut c in &mut configs {
        if (scene.is_changed() || c.is_added()) && c.gravity != g {
            c.gravity = g;
        }
    }
}

fn spawn_loaded_scenes(
    mut commands: Commands,
    mut events: MessageReader<AssetEvent<SceneAsset>>,
    roots: Query<&FluidSceneRoot>,
    assets: Res<Assets<SceneAsset>>,
) {
    for ev in events.read() {
        let id = match ev {
            AssetEvent::LoadedWithDependencies { id } | AssetEvent::Modified { id } => *id,
            _ => continue,
        };
        if !roots.iter().any(|r| r.0.id() == id) {
            continue;
        }
        if let Some(s) = assets.get(id) {
            let s = s.0.clone();
            commands.queue(move |world: &mut World| {
                if let Err(e) = spawn_scene(world, &s) {
                    // Cannot happen for a checked scene; keep the world as it is.
                    bevy::log::error!("scene not spawned: {e}");
                }
            });
        }
    }
}

/// Reset: spawns the [`ActiveScene`] anew (fluids, bodies, emitters, drains and fields back to
/// their start, everything marked [`SceneMember`] replaced, the clock at zero, a pause kept).
/// Does nothing without an active scene.
pub fn reset_scene(world: &mut World) -> Result<(), SpawnError> {
    let Some(active) = world.get_resource::<ActiveScene>() else {
        return Ok(());
    };
    let scene = active.0.clone();
    spawn_scene(world, &scene)
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

/// Replaces whatever a previous scene spawned ([`SceneMember`]s) with `scene`: fluid
/// entities, rigid bodies, the container's walls, emitters and force fields. Resets the fluid
/// clock. `scene` must have passed [`scene::validate`] (files loaded by [`scene::load_file`] or
/// the asset loader have).
pub fn spawn_scene(world: &mut World, scene: &Scene) -> Result<(), SpawnError> {
    let budgeted;
    let scene = match world
        .get_resource::<ParticleBudget>()
        .and_then(|b| b.particles)
    {
        Some(n) => {
            let b = scene::budget::at_particles(scene, n);
            info!(
                "scene \"{}\" at a budget of {n} particles: {} at {:.4} m spacing{}",
                b.scene.name,
                b.particles,
                b.spacing,
                b.limit
                    .as_ref()
                    .map(|l| format!(", {l}"))
                    .unwrap_or_default()
            );
            if let Some(mut r) = world.get_resource_mut::<ParticleBudget>() {
                r.last = Some((b.particles, b.spacing, b.limit.clone()));
            }
            budgeted = b.scene;
            &budgeted
        }
        None => scene,
    };
    #[cfg(not(feature = "rapier"))]
    if !scene.bodies.is_empty() {
        return Err(SpawnError::NoRapier {
            count: scene.bodies.len(),
        });
    }
    let built = scene::build(scene)?;
    let old: Vec<Entity> = world
        .query_filtered::<Entity, With<SceneMember>>()
        .iter(world)
        .collect();
    for e in old {
        world.despawn(e);
    }
    if let Some(mut clock) = world.get_resource_mut::<FluidClock>() {
        let paused = clock.paused;
        *clock = FluidClock {
            paused,
            ..Default::default()
        };
    }
    if let Some(mut report) = world.get_resource_mut::<FluidReport>() {
        report.emitted = 0;
        report.drained = 0;
    }
    let container = built.container;
    let mut fluids = built.fluids;
    // The bodies' room: lattice points inside a body (or within 0.4 spacing of it) are
    // not created, so that no particle starts inside a body (a sensor is no body: water may
    // start in it).
    let shapes: Vec<(crate::sph::Shape, Vec3, Quat)> = scene
        .bodies
        .iter()
        .filter(|b| b.sensor == scene::SensorSpec::Off)
        .filter_map(|b| {
            let r = b.rotation_degrees.map(f32::to_radians);
            Some((
                b.shape.to_shape()?,
                v3(b.position),
                Quat::from_euler(EulerRot::XYZ, r[0], r[1], r[2]),
            ))
        })
        .collect();
    for (name, fluid) in &mut fluids {
        let margin = 0.4 * fluid.params().spacing;
        let before = fluid.len();
        let offsets = [
            Vec3::ZERO,
            Vec3::X * margin,
            -Vec3::X * margin,
            Vec3::Y * margin,
            -Vec3::Y * margin,
            Vec3::Z * margin,
            -Vec3::Z * margin,
        ];
        fluid.retain_particles(|p| {
            !shapes.iter().any(|(shape, t, q)| {
                let local = q.inverse() * (p - *t);
                offsets.iter().any(|o| shape.contains(local + *o))
            })
        });
        if fluid.len() < before {
            info!(
                "fluid {name}: {} lattice points inside bodies were left out",
                before - fluid.len()
            );
        }
    }
    let mut fluid_entities = Vec::new();
    {
        let mut commands = world.commands();
        for (name, fluid) in fluids {
            let e = spawn_fluid(&mut commands, name, fluid, container);
            commands.entity(e).insert(SceneMember);
            fluid_entities.push(e);
        }
        for fe in built.emitters {
            commands.spawn((
                Name::new("emitter"),
                SceneMember,
                FluidEmitter {
                    fluid: fluid_entities[fe.fluid],
                    emitter: fe.emitter,
                },
            ));
        }
        for fd in built.drains {
            commands.spawn((
                Name::new("drain"),
                SceneMember,
                FluidDrain {
                    fluid: fluid_entities[fd.fluid],
                    drain: fd.drain,
                },
            ));
        }
        for f in built.fields {
            commands.spawn((Name::new("force field"), SceneMember, FluidForceField(f)));
        }
        #[cfg(feature = "rapier")]
        spawn_bodies(&mut commands, scene, &container)?;
    }
    world.flush();
    // Densities and pressures at t = 0, so the first frame a user sees (or exports) is the
    // real state; the first step recomputes them anyway.
    let mut q = world.query::<(&mut FluidState, &mut FluidWorkspace)>();
    let mut slots: Vec<_> = q
        .iter_mut(world)
        .map(|(s, w)| (&mut s.into_inner().0, &mut w.into_inner().0))
        .collect();
    for (f, s) in slots.iter_mut() {
        s.neighbours(f);
    }
    for_each_with_others(&mut slots, |f, s, o| s.density(f, &container, o));
    world.insert_resource(ActiveScene(scene.clone()));
    Ok(())
}

/// The scene's rigid bodies (rapier), and the container's six walls as fixed colliders for them.
#[cfg(feature = "rapier")]
fn spawn_bodies(
    commands: &mut Commands,
    scene: &Scene,
    container: &crate::sph::BoxContainer,
) -> Result<(), SpawnError> {
    for (i, b) in scene.bodies.iter().enumerate() {
        let name = scene::body_name(scene, i);
        let collider = match b.shape {
            ShapeSpec::Cuboid { half_extents: e } => Collider::cuboid(e[0], e[1], e[2]),
            ShapeSpec::Ball { radius } => Collider::ball(radius),
            ShapeSpec::Capsule {
                half_height,
                radius,
            } => Collider::capsule_y(half_height, radius),
            ShapeSpec::Cylinder {
                half_height,
                radius,
            } => Collider::cylinder(half_height, radius),
            ShapeSpec::Hull {
                inner_half_extents: e,
                wall: w,
            } => hull_collider(v3(e), w),
            ShapeSpec::Glass { .. } | ShapeSpec::HollowBox { .. } => {
                let Some(crate::sph::Shape::TriMesh {
                    vertices,
                    triangles,
                }) = b.shape.to_shape()
                else {
                    return Err(SpawnError::BodyShape {
                        index: i,
                        reason: "invalid sizes".into(),
                    });
                };
                Collider::trimesh(vertices, triangles).map_err(|e| SpawnError::BodyShape {
                    index: i,
                    reason: e.to_string(),
                })?
            }
        };
        let fluid_shape = match b.shape {
            ShapeSpec::Hull { .. } => b.shape.to_shape().map(FluidShape),
            _ => None,
        };
        let r = b.rotation_degrees.map(f32::to_radians);
        let transform = Transform::from_translation(v3(b.position))
            .with_rotation(Quat::from_euler(EulerRot::XYZ, r[0], r[1], r[2]));
        if b.sensor != SensorSpec::Off {
            // A particle sensor: a fixed rapier sensor (nothing collides with it, the water
            // flows through) that counts or drains.
            let mut sensor = commands.spawn((
                Name::new(name.clone()),
                SceneMember,
                SceneBody { name },
                collider,
                Sensor,
                if b.sensor == SensorSpec::Drain {
                    FluidSensor::drain()
                } else {
                    FluidSensor::counter()
                },
                transform,
            ));
            if let Some(shape) = fluid_shape {
                sensor.insert(shape);
            }
            continue;
        }
        let mass = match (b.mass, b.density) {
            (Some(m), _) => ColliderMassProperties::Mass(m),
            (None, d) => ColliderMassProperties::Density(d.unwrap_or(500.0)),
        };
        let mut body = commands.spawn((
            Name::new(name.clone()),
            SceneMember,
            SceneBody { name },
            if b.fixed {
                RigidBody::Fixed
            } else {
                RigidBody::Dynamic
            },
            collider,
            mass,
            Velocity {
                linear: v3(b.linear_velocity),
                angular: v3(b.angular_velocity),
            },
            Friction {
                coefficient: b.friction,
                ..Default::default()
            },
            Restitution {
                coefficient: b.restitution,
                ..Default::default()
            },
            transform,
            // Fast bodies (a ball thrown at 20 m/s) must not tunnel through thin walls.
            Ccd::enabled(),
        ));
        if let Some(shape) = fluid_shape {
            body.insert(shape);
        }
    }
    // The container's six walls, 10 cm thick, as fixed colliders for the bodies.
    let (min, max) = (container.min, container.max);
    let (centre, half) = ((min + max) * 0.5, (max - min) * 0.5);
    let t = 0.05;
    for axis in 0..3 {
        for side in [-1.0f32, 1.0] {
            let mut offset = Vec3::ZERO;
            offset[axis] = side * (half[axis] + t);
            let mut h = half + Vec3::splat(2.0 * t);
            h[axis] = t;
            commands.spawn((
                Name::new("container wall"),
                SceneMember,
                ContainerWall,
                // The fluid has its own walls (the box container).
                NoFluidContact,
                RigidBody::Fixed,
                Collider::cuboid(h.x, h.y, h.z),
                Transform::from_translation(centre + offset),
            ));
        }
    }
    Ok(())
}

/// A hull for rapier: its bottom and four walls as cuboids (a compound has the mass, centre of
/// mass and inertia of the walls, which a dynamic triangle mesh would not).
#[cfg(feature = "rapier")]
fn hull_collider(e: Vec3, w: f32) -> Collider {
    let (hw, o) = (0.5 * w, e + Vec3::splat(0.5 * w));
    let wall_y = e.y; // half height of the side walls: the cavity's
    let bottom = (
        Vec3::new(0.0, -e.y - hw, 0.0),
        Quat::IDENTITY,
        Collider::cuboid(e.x + w, hw, e.z + w),
    );
    let sides = [
        (
            Vec3::new(-o.x, 0.0, 0.0),
            Collider::cuboid(hw, wall_y, e.z + w),
        ),
        (
            Vec3::new(o.x, 0.0, 0.0),
            Collider::cuboid(hw, wall_y, e.z + w),
        ),
        (Vec3::new(0.0, 0.0, -o.z), Collider::cuboid(e.x, wall_y, hw)),
        (Vec3::new(0.0, 0.0, o.z), Collider::cuboid(e.x, wall_y, hw)),
    ];
    let mut parts = vec![bottom];
    parts.extend(sides.into_iter().map(|(p, c)| (p, Quat::IDENTITY, c)));
    Collider::compound(parts)
}
