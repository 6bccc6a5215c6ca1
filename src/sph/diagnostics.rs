//! Physical measurements of a fluid's state: density error, energy, momentum, containment and
//! NaN counts. Tests and the command line report these.

use super::boundary::BoxContainer;
use super::fluid::Fluid;
use glam::{DVec3, Vec3};

/// A summary of one fluid's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidStats {
    /// Number of particles.
    pub particles: usize,
    /// Mean of |ρ − ρ0| / ρ0 over all particles, in per cent.
    pub density_error_mean_pct: f64,
    /// Largest |ρ − ρ0| / ρ0, in per cent.
    pub density_error_max_pct: f64,
    /// Mean of max(ρ − ρ0, 0) / ρ0 over all particles, in per cent: the compression alone
    /// (the free surface's density deficit left out; a blow-up compresses).
    pub compression_mean_pct: f64,
    /// Mean of |ρ − ρ0| / ρ0 over particles that are not surface particles, in per cent (the
    /// SPH density is deficient within h of a free surface or a wall by construction).
    pub density_error_interior_pct: f64,
    /// Mean density in kg/m³.
    pub mean_density: f64,
    /// Largest speed in m/s.
    pub max_speed: f64,
    /// Kinetic energy ½ Σ m v² in J.
    pub kinetic_energy: f64,
    /// Gravitational potential energy Σ m |g| (y − y_floor) in J.
    pub potential_energy: f64,
    /// Total linear momentum Σ m v in kg·m/s.
    pub momentum: DVec3,
    /// Particles outside the container.
    pub outside: usize,
    /// Particles with a non-finite position, velocity or density.
    pub nan_count: usize,
    /// Surface particles (|n| > l).
    pub surface: usize,
}

impl FluidStats {
    /// Measures `fluid` in `container` (potential energy relative to the container floor).
    pub fn measure(fluid: &Fluid, container: &BoxContainer) -> Self {
        let p = &fluid.particles;
        let m = fluid.particle_mass() as f64;
        let rho0 = fluid.params().rest_density as f64;
        let g = fluid.params().gravity.length() as f64;
        let mut s = FluidStats {
            particles: p.len(),
            ..Default::default()
        };
        let mut interior = 0usize;
        for i in 0..p.len() {
            let rho = p.density[i] as f64;
            let err = ((rho - rho0) / rho0).abs() * 100.0;
            s.mean_density += rho;
            s.density_error_mean_pct += err;
            s.compression_mean_pct += ((rho - rho0) / rho0).max(0.0) * 100.0;
            s.density_error_max_pct = s.density_error_max_pct.max(err);
            if !p.surface[i] {
                s.density_error_interior_pct += err;
                interior += 1;
            }
            let v = p.velocity[i].as_dvec3();
            s.max_speed = s.max_speed.max(v.length());
            s.kinetic_energy += 0.5 * m * v.length_squared();
            s.potential_energy += m * g * (p.position[i].y - container.min.y) as f64;
            s.momentum += m * v;
            if !container.contains(p.position[i]) {
                s.outside += 1;
            }
            if !(p.position[i].is_finite() && p.velocity[i].is_finite() && p.density[i].is_finite())
            {
                s.nan_count += 1;
            }
            if p.surface[i] {
                s.surface += 1;
            }
        }
        if !p.is_empty() {
            s.mean_density /= p.len() as f64;
            s.density_error_mean_pct /= p.len() as f64;
            s.compression_mean_pct /= p.len() as f64;
        }
        if interior > 0 {
            s.density_error_interior_pct /= interior as f64;
        }
        s
    }

    /// Total mechanical energy (kinetic + potential) in J.
    pub fn mechanical_energy(&self) -> f64 {
        self.kinetic_energy + self.potential_energy
    }
}

/// Σ m a over all particles (the net internal force when gravity and fields are off), in N.
pub fn net_force(fluid: &Fluid) -> DVec3 {
    let m = fluid.particle_mass() as f64;
    fluid
        .particles
        .acceleration
        .iter()
        .map(|a: &Vec3| a.as_dvec3() * m)
        .sum()
}
