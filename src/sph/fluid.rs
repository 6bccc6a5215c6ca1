//! One body of fluid: its parameters, particle mass and particle state.

use super::kernel::Kernels;
use super::params::{FluidParams, ParamError};
use super::particles::ParticleSet;
use glam::Vec3;
use std::fmt;

/// Below this many particles a fluid steps on one thread whatever
/// [`FluidParams::parallel`] says: a parallel pass costs its dispatch and wake-up, and a step
/// has 10-50 of them, so below a few hundred particles one thread is as fast as two (the
/// crossing is measured in docs/journal/2026-12-13-benchmarks.md). The solver counts
/// rigid-body boundary samples with the particles.
pub const PARALLEL_MIN_PARTICLES: usize = 500;

/// Whether rayon has more than one thread to give: not in the browser (wasm32 without
/// threads: rayon would run every pass on the calling thread through its job machinery) nor
/// on a one-core machine, where the passes run serially.
pub fn threads_available() -> bool {
    !cfg!(target_arch = "wasm32") && rayon::current_num_threads() > 1
}

/// The most particles one fluid may hold (≈ 6 GB of state and neighbour lists): more is
/// refused with an error instead of exhausting memory.
pub const MAX_PARTICLES: usize = 20_000_000;

/// A fluid: parameters, the particle mass they imply, and the particle state.
#[derive(Clone, Debug)]
pub struct Fluid {
    pub(crate) params: FluidParams,
    kernels: Kernels,
    mass: f32,
    gradient_factor: f32,
    /// The particle state (one array per field, in cell order after each step).
    pub particles: ParticleSet,
    pub(crate) time: f64,
    pub(crate) steps: u64,
    /// Whether the leap-frog half-step velocity has been started (first step kicks by dt/2).
    pub(crate) primed: bool,
    /// The last step's dt (leap-frog with varying steps kicks by the mean of two).
    pub(crate) last_dt: f32,
    /// Whether `normal`/`surface` hold the colour field of the last step.
    pub(crate) colour_field_valid: bool,
    /// What the implicit methods' last steps tell the time-step controller's force criterion
    /// (set by their pressure stage; `None` where no solve ran).
    pub(crate) implicit_acceleration: Option<ImplicitAcceleration>,
}

/// Why a fluid could not be made.
#[derive(Clone, Debug, PartialEq)]
pub enum FluidError {
    /// A parameter was invalid.
    Param(ParamError),
    /// A block region was empty, inverted or not finite.
    Region(String),
    /// A particle position or the initial velocity was not finite.
    NonFinite(String),
    /// More than [`MAX_PARTICLES`] particles were asked for.
    TooManyParticles(u128),
}

impl fmt::Display for FluidError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FluidError::Param(e) => e.fmt(f),
            FluidError::Region(s) => write!(f, "invalid fluid region: {s}"),
            FluidError::NonFinite(s) => write!(f, "non-finite value: {s}"),
            FluidError::TooManyParticles(n) => write!(
                f,
                "{n} particles requested, at most {MAX_PARTICLES} are allowed per fluid (increase the spacing)"
            ),
        }
    }
}

impl std::error::Error for FluidError {}

impl From<ParamError> for FluidError {
    fn from(e: ParamError) -> Self {
        FluidError::Param(e)
    }
}

impl Fluid {
    /// A fluid with particles at `positions`, all moving at `velocity`.
    pub fn new(
        params: FluidParams,
        positions: Vec<Vec3>,
        velocity: Vec3,
    ) -> Result<Self, FluidError> {
        params.validate()?;
        if positions.len() > MAX_PARTICLES {
            return Err(FluidError::TooManyParticles(positions.len() as u128));
        }
        if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(FluidError::NonFinite(format!("particle {i} at {p}")));
        }
        if !velocity.is_finite() {
            return Err(FluidError::NonFinite(format!(
                "initial velocity {velocity}"
            )));
        }
        let kernels = Kernels::new(params.smoothing_radius);
        let mass = lattice_mass(&params, &kernels);
        let gradient_factor = lattice_gradient_factor(&params, &kernels, mass);
        Ok(Self {
            params,
            kernels,
            mass,
            gradient_factor,
            particles: ParticleSet::new(positions, velocity),
            time: 0.0,
            steps: 0,
            primed: false,
            last_dt: 0.0,
            colour_field_valid: false,
            implicit_acceleration: None,
        })
    }

    /// A block of particles on a cubic lattice of the parameters' spacing filling the box
    /// `min..max` (the first particle half a spacing in from `min`).
    pub fn block(
        params: FluidParams,
        min: Vec3,
        max: Vec3,
        velocity: Vec3,
    ) -> Result<Self, FluidError> {
        params.validate()?;
        let positions = lattice(min, max, params.spacing)?;
        Self::new(params, positions, velocity)
    }

    /// The parameters in force.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Replaces the parameters from the next step on. Invalid ones are refused and the last
    /// good ones kept. The particle mass stays as it was at creation (changing `spacing` does
    /// not resample the fluid).
    pub fn set_params(&mut self, params: FluidParams) -> Result<(), ParamError> {
        params.validate()?;
        self.kernels = Kernels::new(params.smoothing_radius);
        self.gradient_factor = lattice_gradient_factor(&params, &self.kernels, self.mass);
        self.params = params;
        Ok(())
    }

    /// The kernels for the current smoothing radius.
    pub fn kernels(&self) -> &Kernels {
        &self.kernels
    }

    /// Mass of each particle in kg.
    pub fn particle_mass(&self) -> f32 {
        self.mass
    }

    /// Mass of all particles in kg.
    pub fn total_mass(&self) -> f64 {
        self.mass as f64 * self.len() as f64
    }

    /// How much of a pressure gradient the spiky-gradient sums of the pressure force feel
    /// inside the fluid's lattice ([`lattice_gradient_factor`]); the stored pressure is
    /// scaled by it, so that it is the pressure whose gradient the force applies.
    pub fn gradient_factor(&self) -> f32 {
        self.gradient_factor
    }

    /// Keeps only the particles whose position satisfies `keep` (all arrays alike, in
    /// order) and renumbers the ids 0..n; returns how many were removed. For building a
    /// fluid (room for bodies); a running fluid loses particles only through
    /// [`Fluid::remove_particles`] (drains).
    pub fn retain_particles(&mut self, keep: impl Fn(Vec3) -> bool) -> usize {
        let removed = self.remove_particles(keep);
        if removed > 0 {
            for (i, id) in self.particles.id.iter_mut().enumerate() {
                *id = i as u32;
            }
        }
        removed
    }

    /// Removes the particles whose position fails `keep` (all arrays alike, in order; the
    /// others keep their ids); returns how many. What a [`super::Drain`] does.
    pub fn remove_particles(&mut self, keep: impl Fn(Vec3) -> bool) -> usize {
        let p = &mut self.particles;
        if p.position.iter().all(|x| keep(*x)) {
            return 0;
        }
        let mask: Vec<bool> = p.position.iter().map(|x| keep(*x)).collect();
        let removed = mask.iter().filter(|k| !**k).count();
        fn filter<T: Copy>(v: &mut Vec<T>, mask: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                mask[k - 1]
            });
        }
        filter(&mut p.id, &mask);
        filter(&mut p.position, &mask);
        filter(&mut p.velocity, &mask);
        filter(&mut p.velocity_half, &mask);
        filter(&mut p.acceleration, &mask);
        filter(&mut p.density, &mask);
        filter(&mut p.pressure, &mask);
        filter(&mut p.normal, &mask);
        filter(&mut p.surface, &mask);
        removed
    }

    /// Simulated time in seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Whether this step runs its passes on rayon's pool: [`FluidParams::parallel`], at
    /// least [`PARALLEL_MIN_PARTICLES`] particles and [`threads_available`].
    pub fn threads(&self) -> bool {
        self.threads_with(0)
    }

    /// [`Fluid::threads`] with `samples` rigid-body boundary samples counted with the
    /// particles (they cost a pass about what particles do).
    pub fn threads_with(&self, samples: usize) -> bool {
        self.params.parallel
            && self.len() + samples >= PARALLEL_MIN_PARTICLES
            && threads_available()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Whether the fluid has no particles.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Adds particles (for emitters); they start on the next step.
    pub fn add_particles(&mut self, positions: &[Vec3], velocity: Vec3) -> Result<(), FluidError> {
        if self.len() + positions.len() > MAX_PARTICLES {
            return Err(FluidError::TooManyParticles(
                (self.len() + positions.len()) as u128,
            ));
        }
        if let Some(p) = positions.iter().find(|p| !p.is_finite()) {
            return Err(FluidError::NonFinite(format!("particle at {p}")));
        }
        self.particles.extend(positions, velocity);
        Ok(())
    }
}

/// Lattice points of spacing `s` filling `min..max`.
pub fn lattice(min: Vec3, max: Vec3, s: f32) -> Result<Vec<Vec3>, FluidError> {
    if !min.is_finite() || !max.is_finite() {
        return Err(FluidError::Region(format!(
            "corners must be finite, got {min} .. {max}"
        )));
    }
    let extent = max - min;
    if !extent.cmpgt(Vec3::ZERO).all() {
        return Err(FluidError::Region(format!(
            "min {min} must be below max {max} on every axis"
        )));
    }
    let counts = (extent / s).floor();
    if counts.min_element() < 1.0 {
        return Err(FluidError::Region(format!(
            "the box {min} .. {max} is thinner than one spacing ({s} m): it would hold no particle"
        )));
    }
    let total = counts.x as u128 * counts.y as u128 * counts.z as u128;
    if total > MAX_PARTICLES as u128 {
        return Err(FluidError::TooManyParticles(total));
    }
    let [nx, ny, nz] = [counts.x as u32, counts.y as u32, counts.z as u32];
    let mut out = Vec::with_capacity(total as usize);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                out.push(min + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * s);
            }
        }
    }
    Ok(out)
}

/// Particle mass such that a particle inside an infinite lattice of the parameters' spacing has
/// exactly the rest density: m = ρ0 / Σ_j W_poly6(x_j) (eq. 3 solved for m). With m = ρ0 s³ the
/// lattice sum would be off by the kernel's quadrature error (a few per cent at h = 2s) and the
/// fluid would expand or shrink as it settles.
pub fn lattice_mass(params: &FluidParams, kernels: &Kernels) -> f32 {
    let sum = lattice_sum(params.spacing, params.smoothing_radius, |r2| {
        kernels.poly6(r2 as f32) as f64
    });
    (params.rest_density as f64 / sum) as f32
}

/// `Σ f(r²)` over the points of a cubic lattice of `spacing` within `reach` of one of them
/// (itself included, r² = 0; a few points beyond `reach` too, where kernels vanish): the
/// lattice sums that calibrate the kernels against the rest state.
pub fn lattice_sum(spacing: f32, reach: f32, f: impl Fn(f64) -> f64) -> f64 {
    let s = spacing as f64;
    let n = (reach as f64 / s).ceil() as i32;
    let mut sum = 0.0_f64;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                sum += f((i * i + j * j + k * k) as f64 * s * s);
            }
        }
    }
    sum
}

/// The pressure gradient's normalisation on the lattice of the parameters' spacing:
/// `c = (1/3) Σ_j (m/ρ0) (x_j − x_i)·∇W(x_i − x_j)`, the factor by which the SPH sum
/// `Σ_j (m/ρ_j) p_j ∇W_ij` (the core of eq. 10 and of every pressure force here) recovers
/// `∇p` for a linear `p` (1 in the continuum limit; below 1 at h = 2 spacings, where the
/// lattice samples the kernel coarsely), with the method's pair gradient: spiky's (eq. 21),
/// DFSPH's its own ([`crate::sph::pressure::dfsph`]). A settled tank's pressure, stored as
/// `c` times what the force was computed from, then reads `ρ0 g d`.
pub fn lattice_gradient_factor(params: &FluidParams, kernels: &Kernels, mass: f32) -> f32 {
    let dfsph = match params.method {
        super::pressure::PressureMethod::Dfsph(d) => Some(d.gradient),
        _ => None,
    };
    // (x_j − x_i)·∇_i W = −r W'(r), with the signed radial factor W' < 0.
    let sum = lattice_sum(params.spacing, params.smoothing_radius, |r2| {
        let r = r2.sqrt() as f32;
        if r > 0.0 {
            let w = match dfsph {
                Some(g) => super::pressure::dfsph::grad_magnitude(g, kernels, r),
                None => kernels.spiky_grad_magnitude(r),
            };
            -(r as f64) * w as f64
        } else {
            0.0
        }
    });
    (sum * mass as f64 / params.rest_density as f64 / 3.0) as f32
}

/// What the implicit methods' last steps tell the force criterion, m/s².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImplicitAcceleration {
    /// The largest acceleration the last solve was given: non-pressure forces, gravity,
    /// fields.
    pub driving: f32,
    /// A running mean of the steps' largest acceleration, pressure included (the newest
    /// weighted by
    /// [`acceleration_mean_weight`](super::timestep::acceleration_mean_weight)); `None` where the method keeps none.
    pub mean: Option<f32>,
}

impl ImplicitAcceleration {
    /// After a step whose solve was given `driving` and whose largest acceleration was
    /// `largest`, following `previous`, with the mean's `weight` (none: no mean). The mean
    /// starts at `largest` where the last step kept none (the first step, or a switch from
    /// PBF).
    pub fn after(previous: Option<Self>, driving: f32, largest: f32, weight: Option<f32>) -> Self {
        let last = previous.and_then(|p| p.mean);
        let mean = weight.map(|w| last.map_or(largest, |m| w * largest + (1.0 - w) * m));
        Self { driving, mean }
    }

    /// The acceleration the force criterion reads.
    pub fn criterion(&self) -> f32 {
        self.mean.map_or(self.driving, |m| self.driving.max(m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_mass_is_close_to_rho0_s3() {
        let p = FluidParams::water();
        let m = lattice_mass(&p, &Kernels::new(p.smoothing_radius));
        let naive = p.rest_density * p.spacing.powi(3);
        assert!((m / naive - 1.0).abs() < 0.1, "m = {m}, ρ0 s³ = {naive}");
    }

    #[test]
    fn lattice_gradient_factor_tends_to_one_with_resolution() {
        // h/s = 2 (the default) samples the spiky kernel coarsely; h/s = 4 nearly exactly.
        let coarse = FluidParams::water();
        let k = Kernels::new(coarse.smoothing_radius);
        let c2 = lattice_gradient_factor(&coarse, &k, lattice_mass(&coarse, &k));
        let mut fine = coarse.clone();
        fine.smoothing_radius = 4.0 * fine.spacing;
        let k = Kernels::new(fine.smoothing_radius);
        let c4 = lattice_gradient_factor(&fine, &k, lattice_mass(&fine, &k));
        assert!((0.7..1.05).contains(&c2), "h = 2s: {c2}");
        assert!((c4 - 1.0).abs() < 0.05, "h = 4s: {c4}");
        assert!((c4 - 1.0).abs() < (c2 - 1.0).abs(), "{c2} → {c4}");
    }

    #[test]
    fn bad_blocks_are_refused() {
        let p = FluidParams::water();
        assert!(matches!(
            Fluid::block(p.clone(), Vec3::ZERO, Vec3::new(1.0, 0.01, 1.0), Vec3::ZERO),
            Err(FluidError::Region(_))
        ));
        assert!(matches!(
            Fluid::block(p.clone(), Vec3::ONE, Vec3::ZERO, Vec3::ZERO),
            Err(FluidError::Region(_))
        ));
        assert!(matches!(
            Fluid::block(p.clone(), Vec3::ZERO, Vec3::splat(100.0), Vec3::ZERO),
            Err(FluidError::TooManyParticles(_))
        ));
        assert!(matches!(
            Fluid::new(p.clone(), vec![Vec3::splat(f32::NAN)], Vec3::ZERO),
            Err(FluidError::NonFinite(_))
        ));
        let mut bad = p;
        bad.dt = -1.0;
        assert!(matches!(
            Fluid::block(bad, Vec3::ZERO, Vec3::ONE, Vec3::ZERO),
            Err(FluidError::Param(_))
        ));
    }

    #[test]
    fn set_params_keeps_last_good_values() {
        let mut f = Fluid::block(
            FluidParams::water(),
            Vec3::ZERO,
            Vec3::splat(0.1),
            Vec3::ZERO,
        )
        .unwrap();
        let mut bad = f.params().clone();
        bad.smoothing_radius = -1.0;
        assert!(f.set_params(bad).is_err());
        assert_eq!(f.params(), &FluidParams::water());
        let mut good = f.params().clone();
        good.viscosity = 0.5;
        f.set_params(good).unwrap();
        assert_eq!(f.params().viscosity, 0.5);
    }
}
