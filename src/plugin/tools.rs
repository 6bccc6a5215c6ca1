//! The player's hand in the water: push, pull and stir as a force field that
//! follows the cursor while the tool is held — the paper's mouse interaction (Müller et al.
//! 2003, section 3.3 and figure 4: "the user can interact with the fluid ... by applying
//! forces") and its stirred glass (figure 3) — pour and drain as an emitter or a drain
//! at the cursor, and grab: a spring through rapier that drags a body ([`Grab`]).
//!
//! The app (or a test, or a script) sets [`FluidTool`]: what the tool does, where the cursor
//! ray meets the water, its radius and strength. `sync_tool` keeps one [`ToolField`] entity
//! with the matching [`FluidForceField`], [`FluidEmitter`] or [`FluidDrain`] while the tool
//! is held and removes it on release, so the tool costs nothing when unused (no field, no
//! pass). [`water_hit`] finds where a ray meets the water.

use super::{FluidClock, FluidDrain, FluidEmitter, FluidForceField, FluidState};
use crate::scene::TimedField;
use crate::sph::{Drain, Emitter, FieldKind, ForceField};
use bevy::prelude::*;

/// What the tool does while held.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ToolAction {
    /// Pushes the water radially away from the point (the paper's figure 4).
    #[default]
    Push,
    /// Pulls it towards the point.
    Pull,
    /// Swirls it about a vertical axis through the point, counter-clockwise seen from above
    /// (right-handed about +y; the paper's figure 3).
    Stir,
    /// Pours water from a nozzle of the tool's radius (1.5 spacings to 4 cm) `POUR_HEIGHT`
    /// above the point, straight down at `POUR_SPEED`, into the first fluid.
    Pour,
    /// Removes the first fluid's particles within the tool's radius of the point.
    Drain,
    /// Drags a rigid body by a spring ([`Grab`]); no field.
    Grab,
}

/// How far above the cursor's hit the pour tool's nozzle sits, m.
pub const POUR_HEIGHT: f32 = 0.1;
/// The pour tool's jet speed, m/s.
pub const POUR_SPEED: f32 = 1.5;

impl ToolAction {
    /// A short name for the panel.
    pub fn name(&self) -> &'static str {
        match self {
            ToolAction::Push => "push",
            ToolAction::Pull => "pull",
            ToolAction::Stir => "stir",
            ToolAction::Pour => "pour",
            ToolAction::Drain => "drain",
            ToolAction::Grab => "grab",
        }
    }
}

/// The tool's state. `held: false` (the default) means no field.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct FluidTool {
    /// What the tool does.
    pub action: ToolAction,
    /// Whether it acts now (the mouse button is down).
    pub held: bool,
    /// Where it acts, m (the cursor ray's hit on the water, [`water_hit`]).
    pub point: Vec3,
    /// Radius of action, m (> 0). Default 0.1.
    pub radius: f32,
    /// Acceleration at the centre, m/s² (> 0; falls off linearly to the radius). Default 40.
    pub strength: f32,
}

impl Default for FluidTool {
    fn default() -> Self {
        Self {
            action: ToolAction::Push,
            held: false,
            point: Vec3::ZERO,
            radius: 0.1,
            strength: 40.0,
        }
    }
}

impl FluidTool {
    /// The force field the tool applies now, if held and a field tool.
    pub fn field(&self) -> Option<ForceField> {
        if !self.held {
            return None;
        }
        let (kind, strength) = match self.action {
            ToolAction::Push => (FieldKind::Radial, self.strength),
            ToolAction::Pull => (FieldKind::Radial, -self.strength),
            ToolAction::Stir => (FieldKind::Swirl { axis: Vec3::Y }, self.strength),
            ToolAction::Pour | ToolAction::Drain | ToolAction::Grab => return None,
        };
        ForceField::new(kind, self.point, self.radius, strength).ok()
    }

    /// Where the pour tool's nozzle is.
    pub fn nozzle(&self) -> Vec3 {
        self.point + Vec3::Y * POUR_HEIGHT
    }
}

/// Marks the force-field entity of [`FluidTool`].
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct ToolField;

/// What the tool entity currently is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Held {
    Field(ForceField),
    Pour(Vec3, f32),
    Drain(Vec3, f32),
}

/// [`super::FluidSystems::Settings`], with [`FluidTool`]: one [`ToolField`] entity carries the
/// tool's field, emitter or drain while it is held (moved with the cursor), none otherwise.
/// Pour and drain act on the first fluid.
#[allow(clippy::type_complexity)]
pub(crate) fn sync_tool(
    mut commands: Commands,
    tool: Res<FluidTool>,
    clock: Res<FluidClock>,
    fluids: Query<(Entity, &FluidState)>,
    mut held: Query<
        (
            Entity,
            Option<&mut FluidForceField>,
            Option<&mut FluidEmitter>,
            Option<&mut FluidDrain>,
        ),
        With<ToolField>,
    >,
) {
    let first = fluids.iter().next();
    let want = match (tool.held, tool.action) {
        (false, _) => None,
        (true, ToolAction::Pour) => first.map(|(_, f)| {
            let s = f.0.params().spacing;
            // At least 1.5 spacings: a nozzle of one particle stacks a column that nothing
            // tips over; at most 4 cm (or 2 spacings if coarser).
            Held::Pour(
                tool.nozzle(),
                tool.radius.clamp(1.5 * s, (2.0 * s).max(0.04)),
            )
        }),
        (true, ToolAction::Drain) => first.map(|_| Held::Drain(tool.point, tool.radius)),
        (true, ToolAction::Grab) => None,
        (true, _) => tool.field().map(Held::Field),
    };
    let mut current = held.iter_mut();
    if let Some((e, field, emitter, drain)) = current.next() {
        // Moved: update in place; changed kind or released: replace.
        let kept = match (want, field, emitter, drain) {
            (Some(Held::Field(f)), Some(mut ff), None, None) => {
                if ff.0.field != f {
                    ff.0.field = f;
                }
                true
            }
            (Some(Held::Pour(at, r)), None, Some(mut em), None) if em.emitter.radius == r => {
                if em.emitter.position != at {
                    em.emitter.position = at;
                }
                true
            }
            (Some(Held::Drain(at, r)), None, None, Some(mut d)) => {
                if d.drain.position != at || d.drain.radius != r {
                    d.drain.position = at;
                    d.drain.radius = r;
                }
                true
            }
            _ => false,
        };
        if kept {
            for (e, ..) in current {
                commands.entity(e).despawn();
            }
            return;
        }
        commands.entity(e).despawn();
    }
    for (e, ..) in current {
        commands.entity(e).despawn();
    }
    let Some(want) = want else {
        return;
    };
    let mut entity = commands.spawn((Name::new("tool"), ToolField));
    match want {
        Held::Field(field) => {
            entity.insert(FluidForceField(TimedField {
                field,
                start: 0.0,
                stop: None,
            }));
        }
        Held::Pour(at, radius) => {
            let Some((fluid, state)) = first else { return };
            let s = state.0.params().spacing;
            let mut emitter = Emitter::new(
                at,
                Vec3::NEG_Y,
                POUR_SPEED,
                1.0,
                radius,
                clock.time,
                None,
                u64::MAX,
            );
            emitter.rate = emitter.continuous_rate(s);
            entity.insert(FluidEmitter { fluid, emitter });
        }
        Held::Drain(at, radius) => {
            let Some((fluid, _)) = first else { return };
            if let Ok(drain) = Drain::new(at, radius, 0.0, None) {
                entity.insert(FluidDrain { fluid, drain });
            }
        }
    }
}

/// Where the ray from `origin` along `direction` first passes within `reach` of a particle
/// of `fluids` (the water's surface as the cursor sees it), or `None` if it misses all water.
/// Brute force over the particles (a few thousand in play), once per frame while a tool is
/// held.
pub fn water_hit<'a>(
    fluids: impl IntoIterator<Item = &'a FluidState>,
    origin: Vec3,
    direction: Vec3,
    reach: f32,
) -> Option<Vec3> {
    let d = direction.try_normalize()?;
    let mut best = f32::INFINITY;
    for f in fluids {
        for &x in &f.0.particles.position {
            let along = (x - origin).dot(d);
            // Its entry point is at least `along − reach` down the ray.
            if along <= 0.0 || along - reach >= best {
                continue;
            }
            let off2 = (x - origin).length_squared() - along * along;
            if off2 < reach * reach {
                // The entry point of the ray into this particle's ball.
                let t = along - (reach * reach - off2).max(0.0).sqrt();
                best = best.min(t.max(0.0));
            }
        }
    }
    best.is_finite().then(|| origin + d * best)
}

/// The shape of a thrown object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ThrowShape {
    /// A ball of diameter `size`.
    #[default]
    Ball,
    /// A cube of edge `size`.
    Box,
    /// A capsule `size` long, half as wide.
    Capsule,
}

/// What the throw tool throws: shape, size, density and speed (all editable in the panel).
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Throwable {
    /// The shape.
    pub shape: ThrowShape,
    /// Its size, m (> 0). Default 0.08.
    pub size: f32,
    /// Its density, kg/m³ (> 0): below the water's it floats. Default 500 (light); 3000 is a
    /// heavy stone.
    pub density: f32,
    /// Launch speed, m/s. Default 3.
    pub speed: f32,
}

impl Default for Throwable {
    fn default() -> Self {
        Self {
            shape: ThrowShape::Ball,
            size: 0.08,
            density: 500.0,
            speed: 3.0,
        }
    }
}

impl Throwable {
    /// The light and the heavy variant of the panel (floats, sinks).
    pub const LIGHT: f32 = 500.0;
    /// See [`Throwable::LIGHT`].
    pub const HEAVY: f32 = 3000.0;

    #[cfg(feature = "rapier")]
    /// Its collider.
    pub fn collider(&self) -> bevy_rapier3d::prelude::Collider {
        use bevy_rapier3d::prelude::Collider;
        let s = self.size.max(1e-3);
        match self.shape {
            ThrowShape::Ball => Collider::ball(0.5 * s),
            ThrowShape::Box => Collider::cuboid(0.5 * s, 0.5 * s, 0.5 * s),
            ThrowShape::Capsule => Collider::capsule_y(0.25 * s, 0.25 * s),
        }
    }
}

#[cfg(feature = "rapier")]
/// Throws `what` from `from` towards `toward` at its speed: a dynamic rapier body (with
/// continuous collision detection, so a fast throw does not tunnel) that is a member of the
/// scene (a reset removes it). Returns the entity.
pub fn throw(commands: &mut Commands, what: &Throwable, from: Vec3, toward: Vec3) -> Entity {
    use bevy_rapier3d::prelude::{Ccd, ColliderMassProperties, RigidBody, Velocity};
    let dir = (toward - from).normalize_or(Vec3::NEG_Y);
    commands
        .spawn((
            Name::new("thrown"),
            super::SceneMember,
            RigidBody::Dynamic,
            what.collider(),
            ColliderMassProperties::Density(what.density.max(1.0)),
            Velocity::linear(dir * what.speed),
            Transform::from_translation(from),
            Ccd::enabled(),
        ))
        .id()
}

/// The grab tool: a body held at a point of it (`anchor`, in the body's frame) by a
/// critically damped spring towards `target` (world), through rapier: each tick the body gets
/// the spring's impulse at the anchor, its weight's opposite and a damping of its spin
/// (`grab_spring`). `body: None` (the default) holds nothing. The app picks the body under
/// the cursor (a rapier ray cast) and moves the target with the cursor; a test sets it.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Grab {
    /// The held body.
    pub body: Option<Entity>,
    /// The held point in the body's frame, m.
    pub anchor: Vec3,
    /// Where the spring pulls the anchor, m.
    pub target: Vec3,
    /// The spring's natural frequency, Hz (> 0). Default 2.
    pub frequency: f32,
}

impl Default for Grab {
    fn default() -> Self {
        Self {
            body: None,
            anchor: Vec3::ZERO,
            target: Vec3::ZERO,
            frequency: 2.0,
        }
    }
}

/// The most acceleration the grab spring gives a body, m/s² (a target far away does not fling
/// it).
pub const GRAB_MAX_ACCELERATION: f32 = 60.0;

#[cfg(feature = "rapier")]
/// [`super::FluidSystems::Apply`], with [`Grab`]: adds the spring's impulse over the tick to
/// the held body's `ExternalImpulse`, F = m (ω² (target − anchor) − 2ω v_anchor − g) at the
/// anchor (ω = 2π × frequency: critically damped; −g holds its weight), capped at
/// [`GRAB_MAX_ACCELERATION`], and the angular impulse −I ω_body ω dt (its spin damped at the
/// same rate). Nothing while paused; a despawned body is let go.
#[allow(clippy::type_complexity)]
pub(crate) fn grab_spring(
    mut commands: Commands,
    mut grab: ResMut<Grab>,
    clock: Res<FluidClock>,
    time: Res<Time>,
    config: Query<&bevy_rapier3d::prelude::RapierConfiguration>,
    mut bodies: Query<(
        &Transform,
        &bevy_rapier3d::prelude::Velocity,
        Option<&bevy_rapier3d::prelude::ReadMassProperties>,
        Option<&mut bevy_rapier3d::prelude::ExternalImpulse>,
    )>,
) {
    let Some(e) = grab.body else { return };
    let Ok((t, v, mass, impulse)) = bodies.get_mut(e) else {
        grab.body = None;
        return;
    };
    let dt = time.delta_secs();
    if clock.paused || dt <= 0.0 {
        return;
    }
    let (m, com_local, inertia) = mass.map_or((1.0, Vec3::ZERO, Vec3::splat(1e-3)), |p| {
        let p = p.get();
        (p.mass, p.local_center_of_mass, p.principal_inertia)
    });
    let gravity = config
        .iter()
        .next()
        .map_or(Vec3::new(0.0, -9.81, 0.0), |c| c.gravity);
    let anchor = t.transform_point(grab.anchor);
    let com = t.transform_point(com_local);
    let w = std::f32::consts::TAU * grab.frequency.max(1e-3);
    let v_anchor = v.linear + v.angular.cross(anchor - com);
    let accel = (w * w * (grab.target - anchor) - 2.0 * w * v_anchor)
        .clamp_length_max(GRAB_MAX_ACCELERATION)
        - gravity;
    let j = accel * m * dt;
    let l = (anchor - com).cross(j) - v.angular * (inertia.element_sum() / 3.0) * (w * dt).min(1.0);
    match impulse {
        Some(mut ext) => {
            ext.impulse += j;
            ext.torque_impulse += l;
        }
        None => {
            commands
                .entity(e)
                .insert(bevy_rapier3d::prelude::ExternalImpulse {
                    impulse: j,
                    torque_impulse: l,
                });
        }
    }
}
