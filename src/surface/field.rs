//! The colour field of a fluid, c_S(x) = Σ_j (m/ρ_j) W_poly6(x − x_j) (Müller et al. 2003,
//! eq. 15), and its gradient (eq. 16), evaluated at any point through a grid of the particles.

use super::march::ScalarField;
use crate::sph::{Fluid, Kernels, NeighbourGrid};
use glam::{Vec3, Vec3A};

/// The colour field of a set of particles with weights m/ρ. Reusable: [`ColourField::update`]
/// refills it without allocating once it has grown.
#[derive(Clone, Debug, Default)]
pub struct ColourField {
    grid: NeighbourGrid,
    positions: Vec<Vec3>,
    weights: Vec<f32>,
    kernels: Option<Kernels>,
}

impl ColourField {
    /// An empty field.
    pub fn new() -> Self {
        Self::default()
    }

    /// The field of `fluid`'s particles (weights m/ρ_j from the last step's densities; a
    /// particle without a density yet counts as at rest density).
    pub fn update(&mut self, fluid: &Fluid) {
        let p = &fluid.particles;
        let (m, rho0) = (fluid.particle_mass(), fluid.params().rest_density);
        self.positions.clear();
        self.positions.extend_from_slice(&p.position);
        self.weights.clear();
        self.weights.extend(p.density.iter().map(|&rho| {
            if rho > 0.0 && rho.is_finite() {
                m / rho
            } else {
                m / rho0
            }
        }));
        self.set(*fluid.kernels(), fluid.params().parallel);
    }

    /// The field of arbitrary points with weights (each w_j W(x − x_j)).
    pub fn from_points(positions: &[Vec3], weights: &[f32], kernels: Kernels) -> Self {
        let mut f = Self {
            positions: positions.to_vec(),
            weights: weights.to_vec(),
            ..Self::default()
        };
        f.set(kernels, true);
        f
    }

    fn set(&mut self, kernels: Kernels, parallel: bool) {
        self.grid.build_cells(&self.positions, kernels.h, parallel);
        self.kernels = Some(kernels);
    }

    /// A particle quantity `value(j)` at `p`: the SPH interpolation of eq. 2 normalised by
    /// Σ_j (m_j/ρ_j) W(p − x_j) (Shepard), so a constant stays constant near the surface; 0
    /// where no particle is within h.
    pub fn interpolate(&self, p: Vec3, value: impl Fn(usize) -> f32) -> f32 {
        let Some(k) = &self.kernels else { return 0.0 };
        let (mut sum, mut weight) = (0.0, 0.0);
        self.grid.for_each_within(p, k.h, |j, r2| {
            let w = self.weights[j] * k.poly6_inside(r2);
            sum += w * value(j);
            weight += w;
        });
        if weight > 0.0 { sum / weight } else { 0.0 }
    }

    /// The kernels in use (`None` before the first update).
    pub fn kernels(&self) -> Option<&Kernels> {
        self.kernels.as_ref()
    }
}

impl ScalarField for ColourField {
    fn value(&self, p: Vec3) -> f32 {
        let Some(k) = &self.kernels else { return 0.0 };
        let mut c = 0.0;
        self.grid
            .for_each_within(p, k.h, |j, r2| c += self.weights[j] * k.poly6_inside(r2));
        c
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let Some(k) = &self.kernels else {
            return Vec3::ZERO;
        };
        let pa = Vec3A::from(p);
        let mut g = Vec3A::ZERO;
        self.grid.for_each_within(p, k.h, |j, r2| {
            let r = pa - Vec3A::from(self.positions[j]);
            g += r * (self.weights[j] * k.poly6_grad_factor(r2));
        });
        Vec3::from(g)
    }
}
