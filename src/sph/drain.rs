//! Drains: the only way particles leave a fluid. A drain removes
//! every particle inside its sphere while it is open and counts them, so that a run's
//! particle count is always initial + emitted − drained.

use super::fluid::Fluid;
use glam::Vec3;
use std::fmt;

/// A sphere that removes the particles entering it between `start` and `stop`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drain {
    /// Centre in metres.
    pub position: Vec3,
    /// Radius in metres (> 0).
    pub radius: f32,
    /// Opening time in seconds.
    pub start: f64,
    /// Closing time in seconds (`None`: never).
    pub stop: Option<f64>,
    /// Particles removed so far.
    pub drained: u64,
}

/// An invalid drain.
#[derive(Clone, Debug, PartialEq)]
pub struct DrainError(pub String);

impl fmt::Display for DrainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid drain: {}", self.0)
    }
}

impl std::error::Error for DrainError {}

impl Drain {
    /// A checked drain that has removed nothing yet.
    pub fn new(
        position: Vec3,
        radius: f32,
        start: f64,
        stop: Option<f64>,
    ) -> Result<Self, DrainError> {
        if !position.is_finite() {
            return Err(DrainError(format!(
                "position must be finite, got {position}"
            )));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(DrainError(format!(
                "radius must be a positive length in m, got {radius}"
            )));
        }
        if !start.is_finite() || stop.is_some_and(|s| !(s.is_finite() && s >= start)) {
            return Err(DrainError(format!(
                "start and stop must be finite times with stop ≥ start, got {start} and {stop:?}"
            )));
        }
        Ok(Self {
            position,
            radius,
            start,
            stop,
            drained: 0,
        })
    }

    /// Whether the drain is open at time `t`.
    pub fn open(&self, t: f64) -> bool {
        t >= self.start && self.stop.is_none_or(|s| t < s)
    }

    /// Removes from `fluid` the particles inside the sphere, if open at the fluid's time;
    /// returns how many.
    pub fn drain(&mut self, fluid: &mut Fluid) -> usize {
        if !self.open(fluid.time()) {
            return 0;
        }
        let (c, r2) = (self.position, self.radius * self.radius);
        let removed = fluid.remove_particles(|x| (x - c).length_squared() >= r2);
        self.drained += removed as u64;
        removed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::FluidParams;

    #[test]
    fn removes_what_is_inside_while_open_and_counts_it() {
        let positions: Vec<Vec3> = (0..10)
            .map(|i| Vec3::new(i as f32 * 0.1, 0.0, 0.0))
            .collect();
        let mut f = Fluid::new(FluidParams::water(), positions, Vec3::ZERO).unwrap();
        let ids_before: Vec<u32> = f.particles.id.clone();
        let mut d = Drain::new(Vec3::ZERO, 0.25, 0.5, Some(1.0)).unwrap();
        assert_eq!(d.drain(&mut f), 0, "closed before its start");
        f.time = 0.5;
        assert_eq!(d.drain(&mut f), 3, "x = 0, 0.1, 0.2 are inside 0.25 m");
        assert_eq!(f.len(), 7);
        assert_eq!(d.drained, 3);
        // The others keep their ids (a drain does not renumber a running fluid).
        assert_eq!(f.particles.id, ids_before[3..].to_vec());
        assert!(f.particles.position.iter().all(|p| p.x > 0.25));
        f.time = 1.0;
        f.particles.position[0] = Vec3::ZERO;
        assert_eq!(d.drain(&mut f), 0, "closed at its stop");
        assert!(Drain::new(Vec3::ZERO, 0.0, 0.0, None).is_err());
        assert!(Drain::new(Vec3::ZERO, 0.1, 1.0, Some(0.5)).is_err());
        assert!(Drain::new(Vec3::splat(f32::NAN), 0.1, 0.0, None).is_err());
    }
}
