//! Two-way coupling between the fluids and rapier (bevy_rapier3d) colliders.
//!
//! Every collider (static, kinematic or dynamic; ball, cuboid, capsule, cylinder, convex hull,
//! triangle mesh) is a boundary of every fluid, through boundary samples on its surface (see
//! [`crate::sph::rigid`]), unless the collider has [`NoFluidContact`], is a sensor (rapier's
//! `Sensor`, or a [`super::FluidSensor`]) or the fluid has [`IgnoreBodies`]. Per tick of the
//! fixed schedule:
//!
//! 1. [`FluidSystems::Bodies`](super::FluidSystems::Bodies) (before the SPH steps): each
//!    coupled collider gets a [`FluidBoundary`] (samples built once per fluid), and its motion
//!    for the tick is read from rapier (pose, velocity, mass properties).
//! 2. In each SPH substep, [`FluidSystems::Pose`](super::FluidSystems::Pose) hands the bodies
//!    to each fluid's solver, and after the integration
//!    [`FluidSystems::Coupling`](super::FluidSystems::Coupling) takes the forces the fluid
//!    exerted (equal and opposite to the particles'), adds their impulse to the body's tally
//!    and advances the body's predicted motion by them (and gravity), so within a tick a body
//!    answers the fluid at the fluid's dt.
//! 3. After the steps, [`FluidSystems::Apply`](super::FluidSystems::Apply) gives each dynamic
//!    body the tick's impulse and angular impulse as a force and torque over rapier's step
//!    (its `ExternalForce`, the fluid's share added to what else is there), before rapier
//!    steps: rapier then moves it with exactly the momentum the fluid lost, spread over the
//!    step as the fluid gave it. (An impulse at the start of the step, against gravity over
//!    the step, left a body at rest reporting −g dt/2 or so of velocity: −5 cm/s at 60 Hz.)
//!
//! With no collider in the world none of these systems runs.

use super::components::{FluidState, FluidWorkspace};
use crate::sph::rigid::{BodyForce, MassProperties};
use crate::sph::world;
use crate::sph::{BodyMotion, RigidBoundary, Shape};
use bevy::prelude::*;
use bevy_rapier3d::geometry::ColliderView;
use bevy_rapier3d::prelude::{
    Collider, CollisionGroups, ExternalForce, ExternalImpulse, Group, ReadMassProperties,
    RigidBody, Sensor, TimestepMode, Velocity,
};

/// The rapier collision group of the fluids: a collider whose `CollisionGroups` filter leaves
/// it out is not a boundary (as it would not collide with a collider in this group).
pub const FLUID_GROUP: Group = Group::GROUP_32;
use std::collections::HashMap;
use std::sync::Arc;

/// On a collider entity: the fluids ignore this collider.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct NoFluidContact;

/// On a fluid entity: this fluid sees no rigid bodies.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct IgnoreBodies;

/// How a collider takes part in the coupling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyKind {
    /// A dynamic rigid body: the fluid's forces move it.
    Dynamic,
    /// A kinematic body or a static collider: it moves the fluid, nothing moves it.
    Driven,
}

/// The coupling state of one collider: its boundary samples per fluid, its motion in the
/// current tick and what the fluid did to it.
#[derive(Component, Clone, Debug)]
pub struct FluidBoundary {
    /// The shape, converted from the collider (`None` if it cannot be a boundary, see
    /// `error`).
    shape: Option<Shape>,
    /// Samples per fluid entity (each fluid's kernel gives its own volumes).
    samples: Vec<(Entity, Arc<RigidBoundary>)>,
    /// Why the collider is not a boundary (an unsupported shape, too many samples).
    pub error: Option<String>,
    /// Dynamic or driven.
    pub kind: BodyKind,
    /// The body's motion as the fluid sees it now (predicted within the tick).
    pub motion: BodyMotion,
    /// Mass in kg (dynamic bodies).
    pub mass: f32,
    /// Principal moments of inertia and their frame, in the body frame.
    inertia: Vec3,
    inertia_frame: Quat,
    /// Impulse (N·s) and angular impulse about the centre of mass (N·m·s) the fluids gave in
    /// this tick.
    pub impulse: Vec3,
    /// See `impulse`.
    pub angular_impulse: Vec3,
    /// Mean force (N) and torque (N·m) of the fluids over the last tick that had steps.
    pub force: Vec3,
    /// See `force`.
    pub torque: Vec3,
    /// Simulated seconds of fluid steps in this tick.
    elapsed: f32,
    /// The fluids' share of the body's `ExternalForce` (force, torque), as last applied, and
    /// the value the component was left at: a component found at another value was written
    /// by someone else since, and is taken as their share.
    applied: (Vec3, Vec3),
    left: Option<(Vec3, Vec3)>,
}

impl FluidBoundary {
    /// This collider's boundary samples for the fluid entity `fluid` (made for its current
    /// spacing and smoothing radius), if it has any.
    pub fn samples_for(&self, fluid: Entity) -> Option<&RigidBoundary> {
        self.samples
            .iter()
            .find(|(f, _)| *f == fluid)
            .map(|(_, rb)| &**rb)
    }
}

/// The bodies each fluid was given in the current substep, in the order of its
/// [`crate::sph::BoundarySet`].
#[derive(Resource, Clone, Debug, Default)]
pub struct CoupledBodies(pub HashMap<Entity, Vec<Entity>>);

/// The core shape of a collider, or why it has none.
pub fn shape_of(collider: &Collider) -> Result<Shape, String> {
    let scale = collider.scale();
    if (scale - Vec3::ONE).abs().max_element() > 1e-6 {
        return Err(format!(
            "a scaled collider (scale {scale}) is not a fluid boundary yet"
        ));
    }
    Ok(match collider.as_typed_shape() {
        ColliderView::Ball(b) => Shape::Ball { radius: b.radius() },
        ColliderView::Cuboid(c) => Shape::Cuboid {
            half_extents: c.half_extents(),
        },
        ColliderView::Capsule(c) => {
            let seg = c.segment();
            let (a, b) = (seg.a(), seg.b());
            if a.x != 0.0 || a.z != 0.0 || b.x != 0.0 || b.z != 0.0 || a.y != -b.y {
                return Err(
                    "only capsules along y about the origin (capsule_y) are fluid \
                     boundaries"
                        .into(),
                );
            }
            Shape::Capsule {
                half_height: c.half_height(),
                radius: c.radius(),
            }
        }
        ColliderView::Cylinder(c) => Shape::Cylinder {
            half_height: c.half_height(),
            radius: c.radius(),
        },
        ColliderView::TriMesh(m) => Shape::TriMesh {
            vertices: m.vertices().collect(),
            triangles: m.indices().to_vec(),
        },
        ColliderView::ConvexPolyhedron(_) => {
            let Some(hull) = collider.raw.as_convex_polyhedron() else {
                return Err("a convex polyhedron without its data".into());
            };
            let (vertices, triangles) = hull.to_trimesh();
            Shape::TriMesh {
                vertices,
                triangles,
            }
        }
        other => {
            let name = format!("{other:?}");
            let name = name.split('(').next().unwrap_or("this shape").to_owned();
            return Err(format!("a {name} collider is not a fluid boundary yet"));
        }
    })
}

/// Whether any collider is coupled (the run condition of the coupling systems).
pub(crate) fn has_boundaries(q: Query<(), With<FluidBoundary>>) -> bool {
    !q.is_empty()
}

/// The colliders that may be boundaries: not opted out, not rapier sensors (nothing collides
/// with them) and not particle sensors.
type MayBeBoundary = (
    Without<NoFluidContact>,
    Without<Sensor>,
    Without<super::FluidSensor>,
);

/// Whether any collider could be coupled.
pub(crate) fn has_colliders(q: Query<(), (With<Collider>, MayBeBoundary)>) -> bool {
    !q.is_empty()
}

type BodyQuery<'a> = (
    Entity,
    &'a Collider,
    Option<&'a RigidBody>,
    &'a Transform,
    &'a GlobalTransform,
    Option<&'a Velocity>,
    Option<&'a ReadMassProperties>,
    Option<&'a CollisionGroups>,
    Option<&'a mut FluidBoundary>,
    Option<&'a FluidShape>,
    Option<&'a mut ExternalForce>,
);

/// The shape the fluid sees for a collider, in place of the collider's own: for colliders
/// that are no fluid boundary themselves (a compound) or that should meet the water with
/// another shape (a boat's hull: five cuboids for rapier, one closed mesh for the water).
/// Read when the body gets its [`FluidBoundary`].
#[derive(Component, Clone, Debug, PartialEq)]
pub struct FluidShape(pub Shape);

/// [`super::FluidSystems::Bodies`]: gives new colliders their [`FluidBoundary`] and reads
/// every coupled body's state from rapier for this tick.
pub(crate) fn read_bodies(
    mut commands: Commands,
    mut colliders: Query<BodyQuery, MayBeBoundary>,
    fluids: Query<(Entity, &FluidState), Without<IgnoreBodies>>,
) {
    for (entity, collider, body, transform, global, velocity, mass, groups, boundary, own, ext) in
        &mut colliders
    {
        if groups.is_some_and(|g| !g.filters.contains(FLUID_GROUP)) {
            if let Some(mut b) = boundary {
                // The fluids' share of its force goes with the boundary.
                if let Some(mut ext) = ext {
                    share_force(&mut b, &mut ext, (Vec3::ZERO, Vec3::ZERO));
                }
                commands.entity(entity).remove::<FluidBoundary>();
            }
            continue;
        }
        let kind = match body {
            Some(RigidBody::Dynamic) => BodyKind::Dynamic,
            _ => BodyKind::Driven,
        };
        // Bodies are moved by rapier's writeback (Transform, this tick); a bare collider is
        // placed by its global transform.
        let (translation, rotation) = if body.is_some() {
            (transform.translation, transform.rotation)
        } else {
            let (_, r, t) = global.to_scale_rotation_translation();
            (t, r)
        };
        let (v, w) = velocity.map_or((Vec3::ZERO, Vec3::ZERO), |v| (v.linear, v.angular));
        let props = mass.map(|m| *m.get());
        let local_com = props.map_or(Vec3::ZERO, |p| p.local_center_of_mass);
        let motion = BodyMotion {
            translation,
            rotation,
            linear_velocity: v,
            angular_velocity: w,
            center_of_mass: translation + rotation * local_com,
        };
        let (m, inertia, frame) = props.map_or((0.0, Vec3::ZERO, Quat::IDENTITY), |p| {
            (p.mass, p.principal_inertia, p.principal_inertia_local_frame)
        });
        // Until rapier has computed its mass, a dynamic body is driven.
        let kind = if kind == BodyKind::Dynamic
            && m.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            BodyKind::Driven
        } else {
            kind
        };
        match boundary {
            Some(mut b) => {
                b.kind = kind;
                b.motion = motion;
                b.mass = m;
                b.inertia = inertia;
                b.inertia_frame = frame;
                b.impulse = Vec3::ZERO;
                b.angular_impulse = Vec3::ZERO;
                b.elapsed = 0.0;
                let b = &mut *b;
                ensure_samples(b, &fluids, entity);
            }
            None => {
                let found = own.map_or_else(|| shape_of(collider), |s| Ok(s.0.clone()));
                let (shape, error) = match found {
                    Ok(s) => (Some(s), None),
                    Err(e) => {
                        warn!("collider {entity}: {e}; the fluid ignores it");
                        (None, Some(e))
                    }
                };
                let mut b = FluidBoundary {
                    shape,
                    samples: Vec::new(),
                    error,
                    kind,
                    motion,
                    mass: m,
                    inertia,
                    inertia_frame: frame,
                    impulse: Vec3::ZERO,
                    angular_impulse: Vec3::ZERO,
                    force: Vec3::ZERO,
                    torque: Vec3::ZERO,
                    elapsed: 0.0,
                    applied: (Vec3::ZERO, Vec3::ZERO),
                    left: None,
                };
                ensure_samples(&mut b, &fluids, entity);
                let mut e = commands.entity(entity);
                e.insert(b);
                if kind == BodyKind::Dynamic || body == Some(&RigidBody::Dynamic) {
                    if velocity.is_none() {
                        e.insert(Velocity::zero());
                    }
                    e.insert_if_new((ExternalForce::default(), ExternalImpulse::default()));
                }
            }
        }
    }
}

/// Samples the boundary for every fluid that has none yet, or whose spacing or smoothing
/// radius changed since (a live edit, a hot reload); drops those of removed fluids.
fn ensure_samples(
    b: &mut FluidBoundary,
    fluids: &Query<(Entity, &FluidState), Without<IgnoreBodies>>,
    entity: Entity,
) {
    let Some(shape) = &b.shape else { return };
    b.samples.retain(|(f, rb)| {
        fluids
            .get(*f)
            .is_ok_and(|(_, state)| rb.fits(state.0.params()))
    });
    for (fe, state) in fluids {
        if b.samples.iter().any(|(f, _)| *f == fe) {
            continue;
        }
        match RigidBoundary::new(shape.clone(), state.0.params()) {
            Ok(rb) => b.samples.push((fe, Arc::new(rb))),
            Err(e) => {
                if b.error.is_none() {
                    warn!("collider {entity}: {e}; the fluid ignores it");
                    b.error = Some(e.to_string());
                }
            }
        }
    }
}

/// What a fluid's boundary set holds: per body, its entity, samples, pose and kind.
type Posed = Vec<(Entity, Arc<RigidBoundary>, BodyMotion, BodyKind)>;

/// [`super::FluidSystems::Pose`]: each fluid's solver gets the bodies near it, posed for this
/// substep (a body whose samples are farther than the fluid's h plus a step's travel from
/// every particle is left out: it costs the step nothing). A fluid whose bodies are the same,
/// with the same samples and the same motion, as in its last substep (fixed colliders, bodies
/// at rest) keeps its set as it is, grid included.
pub(crate) fn pose_bodies(
    mut fluids: Query<(
        Entity,
        &FluidState,
        &mut FluidWorkspace,
        Option<&IgnoreBodies>,
    )>,
    bodies: Query<(Entity, &FluidBoundary)>,
    mut coupled: ResMut<CoupledBodies>,
    mut last: Local<HashMap<Entity, Posed>>,
) {
    for (fe, state, mut w, ignore) in &mut fluids {
        let mut want: Posed = Vec::new();
        if ignore.is_none() && !state.0.is_empty() {
            let reach = world::reach(&state.0, state.0.params().dt);
            let h = state.0.kernels().h;
            // Dynamic bodies first: the safety net resolves in this order, so a particle
            // caught between a moving body and a fixed wall ends on the wall's side.
            for pass in [BodyKind::Dynamic, BodyKind::Driven] {
                for (be, b) in &bodies {
                    if b.kind != pass {
                        continue;
                    }
                    if let Some((_, rb)) = b.samples.iter().find(|(f, _)| *f == fe)
                        && world::within_reach(rb, &b.motion, reach, h)
                    {
                        want.push((be, rb.clone(), b.motion, b.kind));
                    }
                }
            }
        }
        let same = last.get(&fe).is_some_and(|had| {
            had.len() == want.len()
                && had
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| a.0 == b.0 && Arc::ptr_eq(&a.1, &b.1) && a.2 == b.2 && a.3 == b.3)
        });
        let order = coupled.0.entry(fe).or_default();
        if same && order.len() == want.len() {
            continue;
        }
        let set = w.0.bodies_mut();
        set.clear();
        order.clear();
        for (be, rb, motion, kind) in &want {
            match kind {
                BodyKind::Dynamic => set.add(rb, *motion),
                BodyKind::Driven => set.add_driven(rb, *motion),
            };
            order.push(*be);
        }
        last.insert(fe, want);
    }
    coupled.0.retain(|f, _| fluids.contains(*f));
    last.retain(|f, _| fluids.contains(*f));
}

/// [`super::FluidSystems::Coupling`]: the forces the fluids exerted in this substep go into
/// each body's impulse, and advance its predicted motion (semi-implicit Euler, as rapier).
pub(crate) fn take_forces(
    fluids: Query<(Entity, &FluidWorkspace)>,
    mut bodies: Query<(Entity, &mut FluidBoundary)>,
    coupled: Res<CoupledBodies>,
    clock: Res<super::FluidClock>,
    gravity: Query<&bevy_rapier3d::plugin::RapierConfiguration>,
    containers: Query<&super::FluidContainer>,
) {
    let dt = clock.dt;
    // The box the fluids live in (its walls are rapier colliders too, in scenes).
    let walls = containers
        .iter()
        .fold(None, |acc: Option<(Vec3, Vec3)>, c| {
            let (lo, hi) = (c.0.min, c.0.max);
            Some(acc.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))))
        });
    let g = gravity.iter().next().map_or(Vec3::ZERO, |c| c.gravity);
    let mut totals: HashMap<Entity, (Vec3, Vec3)> = HashMap::new();
    for (fe, w) in &fluids {
        let Some(order) = coupled.0.get(&fe) else {
            continue;
        };
        for (be, f) in order.iter().zip(w.0.bodies().forces()) {
            let t = totals.entry(*be).or_default();
            t.0 += f.force;
            t.1 += f.torque;
        }
    }
    // The driven bodies' boundaries and poses, for the contact clamp below.
    let driven: Vec<(Arc<RigidBoundary>, BodyMotion)> = bodies
        .iter()
        .filter(|(_, b)| b.kind == BodyKind::Driven)
        .filter_map(|(_, b)| b.samples.first().map(|(_, rb)| (rb.clone(), b.motion)))
        .collect();
    // Every body in entity order, so that runs repeat exactly.
    let mut all: Vec<Entity> = bodies.iter().map(|b| b.0).collect();
    all.sort_unstable();
    for be in all {
        let Ok((_, mut b)) = bodies.get_mut(be) else {
            continue;
        };
        let (force, torque) = totals.get(&be).copied().unwrap_or_default();
        if totals.contains_key(&be) {
            b.elapsed += dt;
            b.impulse += force * dt;
            b.angular_impulse += torque * dt;
        }
        let props = MassProperties {
            mass: b.mass,
            inertia: b.inertia,
            inertia_frame: b.inertia_frame,
        };
        let b = &mut *b;
        // The core's prediction of free bodies, with the contacts rapier will resolve at the
        // container's walls and at fixed and kinematic colliders (a mesh tank's floor); driven
        // bodies move on with their velocity (kinematic, velocity-based).
        match (b.kind, b.samples.first()) {
            (BodyKind::Dynamic, Some((_, rb))) => world::predict_free_body(
                &mut b.motion,
                &props,
                BodyForce { force, torque },
                g,
                dt,
                rb.points(),
                walls,
                &driven,
            ),
            (BodyKind::Dynamic, None) => {
                props.integrate(&mut b.motion, BodyForce { force, torque }, g, dt)
            }
            (BodyKind::Driven, _) => b.motion.advance(dt),
        }
    }
}

/// [`super::FluidSystems::Apply`]: each dynamic body gets the tick's impulses from the fluids,
/// as the force and torque that give them over rapier's step (its `ExternalForce`: rapier
/// integrates it with gravity, so a floating body's velocity stays at rest between ticks),
/// or as an `ExternalImpulse` where rapier's step is not one per tick (an interpolated
/// timestep mode); the mean force and torque are kept for users.
pub(crate) fn apply_impulses(
    mut bodies: Query<(
        &mut FluidBoundary,
        Option<&mut ExternalForce>,
        Option<&mut ExternalImpulse>,
    )>,
    mode: Option<Res<TimestepMode>>,
    time: Res<Time>,
) {
    // The seconds of rapier's next step, when it makes one step of the schedule's tick.
    let step = match mode.as_deref().copied().unwrap_or_default() {
        TimestepMode::Fixed { dt, .. } => Some(dt),
        TimestepMode::Variable {
            max_dt, time_scale, ..
        } => Some((time.delta_secs() * time_scale).min(max_dt)),
        TimestepMode::Interpolated { .. } => None,
    }
    .filter(|dt| *dt > 0.0);
    for (mut b, force, impulse) in &mut bodies {
        let b = &mut *b;
        let (j, l, t) = (b.impulse, b.angular_impulse, b.elapsed);
        if t > 0.0 {
            b.force = j / t;
            b.torque = l / t;
        }
        let dynamic = b.kind == BodyKind::Dynamic && t > 0.0;
        match (step, force, impulse) {
            (Some(dt), Some(mut ext), _) => {
                let share = if dynamic {
                    (j / dt, l / dt)
                } else {
                    (Vec3::ZERO, Vec3::ZERO)
                };
                share_force(b, &mut ext, share);
            }
            (_, force, Some(mut ext)) if dynamic => {
                if let Some(mut f) = force {
                    share_force(b, &mut f, (Vec3::ZERO, Vec3::ZERO));
                }
                ext.impulse += j;
                ext.torque_impulse += l;
            }
            _ => {}
        }
    }
}

/// Sets the fluids' share of a body's `ExternalForce` to `share` (force, torque), keeping
/// what others put there.
fn share_force(b: &mut FluidBoundary, ext: &mut Mut<ExternalForce>, share: (Vec3, Vec3)) {
    let now = (ext.force, ext.torque);
    let others = if b.left == Some(now) {
        (now.0 - b.applied.0, now.1 - b.applied.1)
    } else {
        now
    };
    let want = (others.0 + share.0, others.1 + share.1);
    if want != now {
        ext.force = want.0;
        ext.torque = want.1;
    }
    b.applied = share;
    b.left = Some(want);
}
