//! External force fields: user interaction as accelerations (Müller et al. 2003, section 3.3:
//! external forces are applied directly to the particles, without SPH).
//!
//! Each field acts inside a sphere of `radius` around `position`, with a strength that falls
//! off linearly from `strength` at the centre to zero at the radius.

use glam::Vec3;
use std::fmt;

/// The shape of a force field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FieldKind {
    /// Radially away from the centre (a negative strength pulls towards it).
    Radial,
    /// Tangentially about an axis through the centre (right-handed about `axis`), as the
    /// paper's swirl in a glass.
    Swirl {
        /// The swirl axis; need not be normalised, must be non-zero.
        axis: Vec3,
    },
    /// Along a fixed direction.
    Directional {
        /// The push direction; need not be normalised, must be non-zero.
        direction: Vec3,
    },
}

/// A force field acting on every fluid particle within `radius` of `position`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceField {
    /// The field's shape.
    pub kind: FieldKind,
    /// Centre in metres.
    pub position: Vec3,
    /// Radius of action in metres (> 0).
    pub radius: f32,
    /// Acceleration at the centre in m/s² (it falls off linearly to 0 at `radius`).
    pub strength: f32,
}

/// An invalid force field.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldError(pub String);

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid force field: {}", self.0)
    }
}

impl std::error::Error for FieldError {}

impl ForceField {
    /// A checked field.
    pub fn new(
        kind: FieldKind,
        position: Vec3,
        radius: f32,
        strength: f32,
    ) -> Result<Self, FieldError> {
        let f = Self {
            kind,
            position,
            radius,
            strength,
        };
        f.validate()?;
        Ok(f)
    }

    /// Checks that every number is finite, the radius positive and any axis non-zero.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !self.position.is_finite() {
            return Err(FieldError(format!(
                "position must be finite, got {}",
                self.position
            )));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(FieldError(format!(
                "radius must be a finite number > 0 m, got {}",
                self.radius
            )));
        }
        if !self.strength.is_finite() {
            return Err(FieldError(format!(
                "strength must be finite (m/s²), got {}",
                self.strength
            )));
        }
        match self.kind {
            FieldKind::Swirl { axis: v } | FieldKind::Directional { direction: v } => {
                if !v.is_finite() || v.length_squared() < 1e-12 {
                    return Err(FieldError(format!(
                        "axis/direction must be finite and non-zero, got {v}"
                    )));
                }
            }
            FieldKind::Radial => {}
        }
        Ok(())
    }

    /// The acceleration this field gives a particle at `p`, in m/s².
    #[inline]
    pub fn acceleration(&self, p: Vec3) -> Vec3 {
        let d = p - self.position;
        let dist2 = d.length_squared();
        if dist2 >= self.radius * self.radius {
            return Vec3::ZERO;
        }
        let dist = dist2.sqrt();
        let s = self.strength * (1.0 - dist / self.radius);
        match self.kind {
            FieldKind::Radial => d.normalize_or_zero() * s,
            FieldKind::Swirl { axis } => axis.normalize().cross(d).normalize_or_zero() * s,
            FieldKind::Directional { direction } => direction.normalize() * s,
        }
    }
}

/// A force field with the time window in which it acts (times are the fluids' own).
#[derive(Clone, Debug, PartialEq)]
pub struct TimedField {
    /// The field.
    pub field: ForceField,
    /// Start time in seconds.
    pub start: f64,
    /// Stop time in seconds (`None`: never).
    pub stop: Option<f64>,
}

impl TimedField {
    /// A field that acts at every time.
    pub fn always(field: ForceField) -> Self {
        Self {
            field,
            start: f64::NEG_INFINITY,
            stop: None,
        }
    }

    /// Whether the field's window holds time `t`.
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && self.stop.is_none_or(|s| t < s)
    }

    /// Whether the field acts on the fluid at time `t`: in its window and valid (an invalid
    /// field, such as one edited to a zero radius, acts nowhere and is reported instead).
    pub fn acts_at(&self, t: f64) -> bool {
        self.active(t) && self.field.validate().is_ok()
    }
}

/// The fields of `timed` that act at time `t` ([`TimedField::acts_at`]), into `out`.
pub fn active_fields<'a>(
    timed: impl IntoIterator<Item = &'a TimedField>,
    t: f64,
    out: &mut Vec<ForceField>,
) {
    out.clear();
    out.extend(timed.into_iter().filter(|f| f.acts_at(t)).map(|f| f.field));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_point_where_they_should_and_fall_off() {
        let r = ForceField::new(FieldKind::Radial, Vec3::ZERO, 1.0, 10.0).unwrap();
        assert!((r.acceleration(Vec3::X * 0.5) - Vec3::X * 5.0).length() < 1e-5);
        assert_eq!(r.acceleration(Vec3::X * 1.5), Vec3::ZERO);
        assert_eq!(
            r.acceleration(Vec3::ZERO),
            Vec3::ZERO,
            "no direction at the centre"
        );
        let s = ForceField::new(
            FieldKind::Swirl {
                axis: Vec3::Y * 3.0,
            },
            Vec3::ZERO,
            1.0,
            4.0,
        )
        .unwrap();
        let a = s.acceleration(Vec3::X * 0.5);
        assert!(
            (a - Vec3::new(0.0, 0.0, -2.0)).length() < 1e-5,
            "swirl about +y at +x: {a}"
        );
        let d = ForceField::new(
            FieldKind::Directional { direction: Vec3::Z },
            Vec3::ZERO,
            2.0,
            2.0,
        )
        .unwrap();
        assert!((d.acceleration(Vec3::Y) - Vec3::Z).length() < 1e-5);
    }

    #[test]
    fn invalid_fields_are_refused() {
        assert!(ForceField::new(FieldKind::Radial, Vec3::ZERO, 0.0, 1.0).is_err());
        assert!(ForceField::new(FieldKind::Radial, Vec3::ZERO, 1.0, f32::NAN).is_err());
        assert!(
            ForceField::new(FieldKind::Swirl { axis: Vec3::ZERO }, Vec3::ZERO, 1.0, 1.0).is_err()
        );
        assert!(ForceField::new(FieldKind::Radial, Vec3::splat(f32::INFINITY), 1.0, 1.0).is_err());
    }
}
