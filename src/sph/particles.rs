//! Particle state, one contiguous array per field ("structure of arrays").
//!
//! The solver reorders every array into cell order each step (paper section 5: the grid holds
//! copies of the particles, not references), so neighbours sit next to each other in memory.
//! [`ParticleSet::id`] follows each particle through the reordering.

use glam::Vec3;
use rayon::prelude::*;

/// All per-particle fields of one fluid. Every `Vec` has the same length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleSet {
    /// Stable identifier, unchanged by reordering (0..n at creation).
    pub id: Vec<u32>,
    /// Position in metres.
    pub position: Vec<Vec3>,
    /// Velocity at the current time in m/s (leap-frog estimate `v(t−dt/2) + a dt/2`).
    pub velocity: Vec<Vec3>,
    /// Leap-frog half-step velocity `v(t − dt/2)` in m/s: the integrated state.
    pub velocity_half: Vec<Vec3>,
    /// Acceleration of the last step in m/s², all forces included.
    pub acceleration: Vec<Vec3>,
    /// SPH density ρ in kg/m³ (eq. 3).
    pub density: Vec<f32>,
    /// Pressure p in Pa (eq. 12).
    pub pressure: Vec<f32>,
    /// Colour-field gradient n = ∇c_S in 1/m (eq. 16); it points into the fluid.
    pub normal: Vec<Vec3>,
    /// Surface particle: |n| > l (section 4).
    pub surface: Vec<bool>,
}

/// Reusable buffers for [`ParticleSet::permute`], so a step allocates nothing after warm-up.
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch {
    v3: Vec<Vec3>,
    f: Vec<f32>,
    u: Vec<u32>,
    b: Vec<bool>,
}

impl ParticleSet {
    /// `values` (one per particle, in the set's order) in the order of the particles' ids:
    /// what the cell sort reorders, compared particle by particle across runs.
    pub fn in_id_order<T: Copy>(&self, values: &[T]) -> Vec<T> {
        let mut by_id: Vec<(u32, T)> = self
            .id
            .iter()
            .copied()
            .zip(values.iter().copied())
            .collect();
        by_id.sort_by_key(|(id, _)| *id);
        by_id.into_iter().map(|(_, v)| v).collect()
    }

    /// Particles at `positions`, all with velocity `velocity`.
    pub fn new(positions: Vec<Vec3>, velocity: Vec3) -> Self {
        let n = positions.len();
        Self {
            id: (0..n as u32).collect(),
            position: positions,
            velocity: vec![velocity; n],
            velocity_half: vec![velocity; n],
            acceleration: vec![Vec3::ZERO; n],
            density: vec![0.0; n],
            pressure: vec![0.0; n],
            normal: vec![Vec3::ZERO; n],
            surface: vec![false; n],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// The largest coordinate of the particles along each axis (a free surface's top is its
    /// `y`, a surge front's its `x`); `-∞` on each axis when there are none.
    pub fn highest(&self) -> Vec3 {
        self.position
            .iter()
            .fold(Vec3::NEG_INFINITY, |m, p| m.max(*p))
    }

    /// Appends particles (ids continue after the largest present).
    pub fn extend(&mut self, positions: &[Vec3], velocity: Vec3) {
        let next = self.id.iter().max().map_or(0, |m| m + 1);
        self.id.extend(next..next + positions.len() as u32);
        self.position.extend_from_slice(positions);
        let n = self.position.len();
        self.velocity.resize(n, velocity);
        self.velocity_half.resize(n, velocity);
        self.acceleration.resize(n, Vec3::ZERO);
        self.density.resize(n, 0.0);
        self.pressure.resize(n, 0.0);
        self.normal.resize(n, Vec3::ZERO);
        self.surface.resize(n, false);
    }

    /// Reorders every field so that new index `k` holds old particle `order[k]`.
    /// `order` must be a permutation of `0..len`. `parallel` gathers on rayon's pool.
    pub fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch, parallel: bool) {
        self.permute_state(order, scratch, parallel);
        permute_field(&mut self.acceleration, order, &mut scratch.v3, parallel);
        permute_field(&mut self.density, order, &mut scratch.f, parallel);
        permute_field(&mut self.pressure, order, &mut scratch.f, parallel);
        permute_field(&mut self.normal, order, &mut scratch.v3, parallel);
        permute_field(&mut self.surface, order, &mut scratch.b, parallel);
    }
}

impl ParticleSet {
    /// Reorders only the integrated state (`id`, `position`, `velocity`, `velocity_half`), as
    /// [`ParticleSet::permute`] does; the derived fields (density, pressure, acceleration,
    /// normal, surface) are left as they are, in the old order. For the solver, which rewrites
    /// all of them in the same step before anyone reads them.
    pub(crate) fn permute_state(
        &mut self,
        order: &[u32],
        scratch: &mut PermuteScratch,
        parallel: bool,
    ) {
        debug_assert_eq!(order.len(), self.len());
        permute_field(&mut self.id, order, &mut scratch.u, parallel);
        permute_field(&mut self.position, order, &mut scratch.v3, parallel);
        permute_field(&mut self.velocity, order, &mut scratch.v3, parallel);
        permute_field(&mut self.velocity_half, order, &mut scratch.v3, parallel);
    }
}

/// Gathers `field` through `order` into `scratch`, then swaps the two (no allocation once
/// `scratch` has grown to the field's length).
fn permute_field<T: Copy + Send + Sync>(
    field: &mut Vec<T>,
    order: &[u32],
    scratch: &mut Vec<T>,
    parallel: bool,
) {
    scratch.clear();
    if parallel {
        let f = &*field;
        scratch.par_extend(order.par_iter().map(|&i| f[i as usize]));
    } else {
        scratch.extend(order.iter().map(|&i| field[i as usize]));
    }
    std::mem::swap(field, scratch);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_moves_every_field_together() {
        let pos: Vec<Vec3> = (0..5).map(|i| Vec3::splat(i as f32)).collect();
        let mut p = ParticleSet::new(pos, Vec3::ZERO);
        for i in 0..5 {
            p.density[i] = 10.0 * i as f32;
            p.surface[i] = i.is_multiple_of(2);
        }
        let mut s = PermuteScratch::default();
        p.permute(&[3, 0, 4, 1, 2], &mut s, false);
        assert_eq!(p.id, vec![3, 0, 4, 1, 2]);
        for k in 0..5 {
            let old = p.id[k] as usize;
            assert_eq!(p.position[k], Vec3::splat(old as f32));
            assert_eq!(p.density[k], 10.0 * old as f32);
            assert_eq!(p.surface[k], old.is_multiple_of(2));
        }
    }
}
