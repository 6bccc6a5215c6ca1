//! A body's motion in a step, the force the fluid exerts on it, and the one integrator of
//! free rigid bodies (the core's [`FreeBody`] and the Bevy plugin's prediction of rapier's
//! bodies within a tick both step with [`MassProperties::integrate`]).

use super::shape::{Shape, ShapeError, positive};
use glam::{Quat, Vec3};

/// Where a body is and how it moves, for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyMotion {
    /// Position of the collider's frame in metres.
    pub translation: Vec3,
    /// Orientation of the collider's frame.
    pub rotation: Quat,
    /// Velocity of the centre of mass in m/s.
    pub linear_velocity: Vec3,
    /// Angular velocity in rad/s.
    pub angular_velocity: Vec3,
    /// Centre of mass in world coordinates, in metres (torques are about it).
    pub center_of_mass: Vec3,
}

impl BodyMotion {
    /// A body at rest at `translation`, with its centre of mass there.
    pub fn at_rest(translation: Vec3, rotation: Quat) -> Self {
        Self {
            translation,
            rotation,
            linear_velocity: Vec3::ZERO,
            angular_velocity: Vec3::ZERO,
            center_of_mass: translation,
        }
    }

    /// Whether the body neither moves nor turns.
    #[inline]
    pub fn is_still(&self) -> bool {
        self.linear_velocity == Vec3::ZERO && self.angular_velocity == Vec3::ZERO
    }

    /// Velocity of the body's material at the world point `p`: v + ω × (p − c).
    #[inline]
    pub fn velocity_at(&self, p: Vec3) -> Vec3 {
        self.linear_velocity + self.angular_velocity.cross(p - self.center_of_mass)
    }
}

/// What the fluid exerts on one body in a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyForce {
    /// Force in newtons.
    pub force: Vec3,
    /// Torque about the body's centre of mass in N·m.
    pub torque: Vec3,
}

/// A free rigid body integrated by the core itself ([`MassProperties::integrate`]), for
/// engine-free use and tests. In the Bevy plugin rapier steps the bodies; the plugin's
/// prediction of a body within a tick (at the fluid's substeps) uses the same integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeBody {
    /// Mass in kg.
    pub mass: f32,
    /// Principal moments of inertia about the centre of mass, in the body frame, kg·m².
    pub inertia: Vec3,
    /// The body's pose and velocities (its frame's origin is its centre of mass).
    pub motion: BodyMotion,
}

impl FreeBody {
    /// A body of uniform `density` (kg/m³) with `shape` (a primitive), at rest at `position`.
    pub fn uniform(shape: &Shape, density: f32, position: Vec3) -> Result<Self, ShapeError> {
        use std::f32::consts::PI;
        shape.validate()?;
        positive("density", density)?;
        let (volume, inertia_per_mass) = match *shape {
            Shape::Ball { radius: r } => (4.0 / 3.0 * PI * r.powi(3), Vec3::splat(0.4 * r * r)),
            Shape::Cuboid { half_extents: h } => {
                let s = h * h;
                (
                    8.0 * h.x * h.y * h.z,
                    Vec3::new(s.y + s.z, s.x + s.z, s.x + s.y) / 3.0,
                )
            }
            Shape::Cylinder {
                half_height: a,
                radius: r,
            } => {
                let side = (3.0 * r * r + 4.0 * a * a) / 12.0;
                (PI * r * r * 2.0 * a, Vec3::new(side, 0.5 * r * r, side))
            }
            _ => {
                return Err(ShapeError(
                    "a free body needs a ball, cuboid or cylinder".into(),
                ));
            }
        };
        let mass = density * volume;
        Ok(Self {
            mass,
            inertia: inertia_per_mass * mass,
            motion: BodyMotion::at_rest(position, Quat::IDENTITY),
        })
    }

    /// Linear momentum in kg·m/s.
    pub fn momentum(&self) -> Vec3 {
        self.motion.linear_velocity * self.mass
    }

    /// Its mass properties (principal axes along the body frame's).
    pub fn mass_properties(&self) -> MassProperties {
        MassProperties {
            mass: self.mass,
            inertia: self.inertia,
            inertia_frame: Quat::IDENTITY,
        }
    }

    /// Advances by `dt` under `force` (gravity `gravity` added) and `torque`
    /// ([`MassProperties::integrate`]).
    pub fn step(&mut self, f: BodyForce, gravity: Vec3, dt: f32) {
        self.mass_properties()
            .integrate(&mut self.motion, f, gravity, dt);
    }
}

/// A rigid body's mass and principal inertia: what [`MassProperties::integrate`] needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Mass in kg (> 0).
    pub mass: f32,
    /// Principal moments of inertia about the centre of mass, kg·m²; a zero moment is an axis
    /// that torques do not turn (as a locked rotation in rapier).
    pub inertia: Vec3,
    /// The principal axes' orientation in the body frame.
    pub inertia_frame: Quat,
}

impl MassProperties {
    /// Advances `motion` by `dt` under the force and torque `f` (about the centre of mass) and
    /// `gravity`: semi-implicit Euler (velocities first, then the pose with the new ones, as
    /// rapier steps), Euler's equations `I ω̇ = τ − ω × I ω` in the principal frame for the
    /// rotation (the gyroscopic term keeps a torque-free spin's angular momentum), the
    /// orientation turned by `ω dt` about the centre of mass ([`BodyMotion::advance`]).
    pub fn integrate(&self, motion: &mut BodyMotion, f: BodyForce, gravity: Vec3, dt: f32) {
        let inv_mass = if self.mass > 0.0 {
            self.mass.recip()
        } else {
            0.0
        };
        motion.linear_velocity += (f.force * inv_mass + gravity) * dt;
        let r = motion.rotation * self.inertia_frame;
        let ri = r.inverse();
        let w = ri * motion.angular_velocity;
        let tau = ri * f.torque;
        let inv = Vec3::select(
            self.inertia.cmpgt(Vec3::ZERO),
            self.inertia.recip(),
            Vec3::ZERO,
        );
        let w_dot = (tau - w.cross(self.inertia * w)) * inv;
        motion.angular_velocity = r * (w + w_dot * dt);
        motion.advance(dt);
    }
}

impl BodyMotion {
    /// Moves the pose on by `dt` with the current velocities: the centre of mass by `v dt`,
    /// the orientation (and the frame's origin) turned by `ω dt` about the centre of mass.
    pub fn advance(&mut self, dt: f32) {
        if self.is_still() {
            return;
        }
        let spin = Quat::from_scaled_axis(self.angular_velocity * dt);
        let arm = self.translation - self.center_of_mass;
        self.center_of_mass += self.linear_velocity * dt;
        self.rotation = (spin * self.rotation).normalize();
        self.translation = self.center_of_mass + spin * arm;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(inertia: Vec3) -> MassProperties {
        MassProperties {
            mass: 2.0,
            inertia,
            inertia_frame: Quat::IDENTITY,
        }
    }

    #[test]
    fn free_fall_and_a_constant_force_follow_semi_implicit_euler() {
        let props = body(Vec3::ONE);
        let mut m = BodyMotion::at_rest(Vec3::new(0.0, 1.0, 0.0), Quat::IDENTITY);
        let (g, dt, n) = (Vec3::new(0.0, -9.81, 0.0), 1e-3, 1000);
        let f = BodyForce {
            force: Vec3::new(4.0, 0.0, 0.0), // 2 m/s² along x
            torque: Vec3::ZERO,
        };
        for _ in 0..n {
            props.integrate(&mut m, f, g, dt);
        }
        let t = n as f32 * dt;
        // Semi-implicit Euler: x = ½ a t² + ½ a t dt.
        let want = |a: f32| 0.5 * a * t * t + 0.5 * a * t * dt;
        assert!(
            (m.linear_velocity.y + 9.81 * t).abs() < 1e-4,
            "vy {}",
            m.linear_velocity.y
        );
        assert!(
            (m.translation.y - (1.0 - want(9.81))).abs() < 1e-4,
            "y {} (want {})",
            m.translation.y,
            1.0 - want(9.81)
        );
        assert!(
            (m.translation.x - want(2.0)).abs() < 1e-4,
            "x {}",
            m.translation.x
        );
        assert_eq!(
            m.center_of_mass, m.translation,
            "the centre of mass moves with the frame"
        );
    }

    #[test]
    fn a_torque_free_spin_keeps_its_angular_momentum_and_energy() {
        // An asymmetric top spinning about its intermediate axis with a little wobble: without
        // the gyroscopic term ω would stay constant in the world and |L| would change.
        let i = Vec3::new(1.0, 2.0, 3.0);
        let props = MassProperties {
            mass: 1.0,
            inertia: i,
            inertia_frame: Quat::from_rotation_z(0.3),
        };
        let mut m = BodyMotion::at_rest(Vec3::ZERO, Quat::from_rotation_x(0.2));
        m.angular_velocity = Vec3::new(0.1, 3.0, 0.2);
        let momentum = |m: &BodyMotion| {
            let r = m.rotation * props.inertia_frame;
            let w = r.inverse() * m.angular_velocity;
            (r * (i * w), 0.5 * w.dot(i * w))
        };
        let (l0, e0) = momentum(&m);
        for _ in 0..2000 {
            props.integrate(&mut m, BodyForce::default(), Vec3::ZERO, 1e-4);
        }
        let (l1, e1) = momentum(&m);
        assert!(
            (l1 - l0).length() < 0.01 * l0.length(),
            "angular momentum {l0} -> {l1}"
        );
        assert!(
            (e1 - e0).abs() < 0.01 * e0,
            "rotational energy {e0} -> {e1}"
        );
        assert!(
            m.translation.length() < 1e-6,
            "a pure spin does not move the body"
        );
    }

    #[test]
    fn a_body_turns_about_its_centre_of_mass_not_its_frame_origin() {
        let props = body(Vec3::ONE);
        let mut m = BodyMotion::at_rest(Vec3::ZERO, Quat::IDENTITY);
        m.center_of_mass = Vec3::new(0.5, 0.0, 0.0);
        m.angular_velocity = Vec3::new(0.0, 0.0, std::f32::consts::PI); // half a turn a second
        for _ in 0..1000 {
            props.integrate(&mut m, BodyForce::default(), Vec3::ZERO, 1e-3);
        }
        assert!(
            (m.center_of_mass - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-5,
            "the centre of mass stays: {}",
            m.center_of_mass
        );
        assert!(
            (m.translation - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-3,
            "the frame's origin swings to the far side: {}",
            m.translation
        );
    }

    #[test]
    fn zero_moments_of_inertia_are_axes_that_torques_do_not_turn() {
        let props = body(Vec3::new(0.0, 1.0, 0.0));
        let mut m = BodyMotion::at_rest(Vec3::ZERO, Quat::IDENTITY);
        let f = BodyForce {
            force: Vec3::ZERO,
            torque: Vec3::new(1.0, 1.0, 1.0),
        };
        props.integrate(&mut m, f, Vec3::ZERO, 0.1);
        assert!(m.angular_velocity.is_finite(), "{}", m.angular_velocity);
        assert!(
            (m.angular_velocity - Vec3::new(0.0, 0.1, 0.0)).length() < 1e-6,
            "only y turns: {}",
            m.angular_velocity
        );
    }
}
