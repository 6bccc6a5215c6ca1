//! Emitters: circular nozzles that add particles to a fluid over time (a tap, a hose).
//!
//! An emitter lays down discs of particles on a square lattice of the fluid's spacing, in the
//! plane normal to its direction, and launches them at its speed. Layer `k` is due at
//! `start + k / layers_per_second`; a layer that falls due inside a step is emitted already
//! moved along the jet by the time it has flown, so the jet is the same whatever the step.
//! Nothing random: two runs emit the same particles.

use super::fluid::{Fluid, FluidError};
use glam::Vec3;

/// A circular nozzle.
#[derive(Clone, Debug, PartialEq)]
pub struct Emitter {
    /// Centre of the nozzle in metres.
    pub position: Vec3,
    /// Unit direction of the jet.
    pub direction: Vec3,
    /// Jet speed in m/s (> 0).
    pub speed: f32,
    /// Particles per second (> 0).
    pub rate: f32,
    /// Nozzle radius in metres.
    pub radius: f32,
    /// Start time in seconds.
    pub start: f64,
    /// Stop time in seconds (`None`: never).
    pub stop: Option<f64>,
    /// The most particles this emitter adds in all.
    pub max_particles: u64,
    /// Particles added so far.
    pub emitted: u64,
    layers: u64,
}

impl Emitter {
    /// An emitter that has emitted nothing yet. `direction` is normalised.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        position: Vec3,
        direction: Vec3,
        speed: f32,
        rate: f32,
        radius: f32,
        start: f64,
        stop: Option<f64>,
        max_particles: u64,
    ) -> Self {
        Self {
            position,
            direction: direction.normalize_or(Vec3::NEG_Y),
            speed,
            rate,
            radius,
            start,
            stop,
            max_particles,
            emitted: 0,
            layers: 0,
        }
    }

    /// Offsets of one layer's particles from the nozzle centre at lattice spacing `s`: every
    /// lattice point within `radius − s/2` of the centre (at least the centre itself).
    pub fn layer(&self, s: f32) -> Vec<Vec3> {
        let u = self.direction.any_orthonormal_vector();
        let w = self.direction.cross(u);
        let n = (self.radius / s).floor() as i32;
        let reach = (self.radius - 0.5 * s).max(0.0);
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let p = u * (i as f32 * s) + w * (j as f32 * s);
                if p.length() <= reach + 1e-6 * s {
                    out.push(p);
                }
            }
        }
        if out.is_empty() {
            out.push(Vec3::ZERO);
        }
        out
    }

    /// The rate (particles/s) at which consecutive layers are one spacing `s` apart:
    /// layer size × speed / s.
    pub fn continuous_rate(&self, s: f32) -> f32 {
        self.layer(s).len() as f32 * self.speed / s
    }

    /// Adds to `fluid` the layers that fall due in `(t, t + dt]`, where `t` is the fluid's
    /// time. Returns the number of particles added.
    pub fn emit(&mut self, fluid: &mut Fluid, dt: f64) -> Result<usize, FluidError> {
        let s = fluid.params().spacing;
        let layer = self.layer(s);
        let per_layer = layer.len() as u64;
        let layers_per_second = self.rate as f64 / per_layer as f64;
        let t_end = fluid.time() + dt;
        let velocity = self.direction * self.speed;
        let mut added = 0;
        loop {
            let due = self.start + self.layers as f64 / layers_per_second;
            if due > t_end
                || self.stop.is_some_and(|stop| due > stop)
                || self.emitted + per_layer > self.max_particles
            {
                return Ok(added);
            }
            let flown = velocity * (t_end - due) as f32;
            let positions: Vec<Vec3> = layer.iter().map(|o| self.position + *o + flown).collect();
            fluid.add_particles(&positions, velocity)?;
            self.layers += 1;
            self.emitted += per_layer;
            added += layer.len();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::FluidParams;

    #[test]
    fn emits_its_rate_and_stops() {
        let mut f = Fluid::new(FluidParams::water(), vec![], Vec3::ZERO).unwrap();
        let mut e = Emitter::new(
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(0.0, -2.0, 0.0),
            1.0,
            0.0,
            0.05,
            0.1,
            Some(0.6),
            1_000_000,
        );
        let s = f.params().spacing;
        let per_layer = e.layer(s).len();
        assert_eq!(per_layer, 13, "lattice points within r − s/2 = 2 spacings");
        e.rate = e.continuous_rate(s);
        // 1 s in steps of 1 ms: layers from 0.1 s to 0.6 s every s/speed = 0.02 s.
        for _ in 0..1000 {
            e.emit(&mut f, 0.001).unwrap();
            f.time += 0.001;
        }
        let layers = f.len() / per_layer;
        assert_eq!(f.len() % per_layer, 0);
        assert!(
            (25..=26).contains(&layers),
            "{layers} layers in 0.5 s at 50 layers/s"
        );
        assert!(
            f.particles
                .velocity
                .iter()
                .all(|v| (*v - Vec3::NEG_Y).length() < 1e-6)
        );
        // Every particle lies in the jet, within the nozzle radius of its axis.
        assert!(
            f.particles
                .position
                .iter()
                .all(|p| (p.x - 0.5).abs() <= 0.05)
        );
    }

    #[test]
    fn max_particles_caps_the_total() {
        let mut f = Fluid::new(FluidParams::water(), vec![], Vec3::ZERO).unwrap();
        let mut e = Emitter::new(Vec3::ZERO, Vec3::X, 5.0, 5000.0, 0.05, 0.0, None, 100);
        for _ in 0..1000 {
            e.emit(&mut f, 0.001).unwrap();
            f.time += 0.001;
        }
        assert!(
            f.len() <= 100 && f.len() > 100 - 13,
            "{} particles",
            f.len()
        );
    }
}
