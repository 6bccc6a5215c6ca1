//! Boundaries: an axis-aligned box container (Müller et al. 2003, section 3.4, collision
//! handling: a particle that has left the container is put back on the wall and the normal
//! component of its velocity is reflected, scaled by a restitution coefficient).
//!
//! The walls also act through SPH, so that pressure is smooth at the walls and the fluid rests
//! on the floor instead of piling up on it. Each wall is continuum fluid at rest beyond its
//! plane: its share of the kernel, `D(x) = ∫_walls W_poly6`, adds `ρ0 D` to the density (the
//! wall weight function of Harada, Koshizuka & Kawaguchi 2007, "Smoothed particle hydrodynamics
//! on GPUs"), `D` to the colour field, and the pressure force is the one that conserves the
//! energy stored in that share of the density, `−½ (p_i ρ0 / ρ_i²) ∇D` (the ½ matches eq. 10,
//! which yields ½∇p/ρ in the bulk). `D`, `∇D` and `∇²D` are tabulated once over the distances
//! to the three nearest walls, so edges and corners are integrated exactly instead of counted
//! twice; for a single wall they have closed forms ([`Kernels::poly6_half_space`] and friends)
//! that test the table.
//!
//! Measured on a resting 8000-particle tank (k = 400, μ = 1, 3 s): with this wall the rms
//! speed decays to 0.035 m/s; with no wall terms (collisions only) the wall-side density is
//! deficient by half, the floor layers are squashed onto the wall and the rms speed stays near
//! 1 m/s; with the mirrored-pressure wall `(p_i/ρ_i) ∫∇W_spiky` (2.4× stronger) the tank boils
//! at 0.3-1 m/s whatever the viscosity; summing single-wall terms instead of the table
//! overcounts edges (+25 %) and corners (+71 %) and jets particles along the edges.
//!
//! Rigid bodies are boundaries too, through particles sampled on their surfaces: see
//! [`super::rigid`].

use super::kernel::Kernels;
use glam::Vec3;
use std::fmt;

/// An axis-aligned box that holds the fluid. Particles can never end up outside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxContainer {
    /// Lower corner in metres.
    pub min: Vec3,
    /// Upper corner in metres.
    pub max: Vec3,
    /// Fraction of the normal velocity kept after hitting a wall, in [0, 1] (0: the particle
    /// stops at the wall, 1: perfect bounce). Default 0.
    pub restitution: f32,
}

/// An invalid container.
#[derive(Clone, Debug, PartialEq)]
pub struct ContainerError(pub String);

impl fmt::Display for ContainerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid container: {}", self.0)
    }
}

impl std::error::Error for ContainerError {}

impl BoxContainer {
    /// A container from `min` to `max`, checked.
    pub fn new(min: Vec3, max: Vec3, restitution: f32) -> Result<Self, ContainerError> {
        let c = Self {
            min,
            max,
            restitution,
        };
        c.validate()?;
        Ok(c)
    }

    /// Checks that the box is finite with `min < max` on every axis and `restitution` in [0, 1].
    pub fn validate(&self) -> Result<(), ContainerError> {
        if !self.min.is_finite() || !self.max.is_finite() {
            return Err(ContainerError(format!(
                "corners must be finite, got min = {}, max = {}",
                self.min, self.max
            )));
        }
        if !self.min.cmplt(self.max).all() {
            return Err(ContainerError(format!(
                "min must be below max on every axis, got min = {}, max = {}",
                self.min, self.max
            )));
        }
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(ContainerError(format!(
                "restitution must be in [0, 1], got {}",
                self.restitution
            )));
        }
        Ok(())
    }

    /// Whether `p` lies inside or on the walls.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Puts `p` back inside and reflects the outward normal components of the velocities
    /// `v` (both leap-frog velocities are passed, so they stay consistent).
    #[inline]
    pub fn resolve(&self, p: &mut Vec3, v: &mut Vec3, v_half: &mut Vec3) {
        for axis in 0..3 {
            if p[axis] < self.min[axis] {
                p[axis] = self.min[axis];
                if v_half[axis] < 0.0 {
                    v_half[axis] *= -self.restitution;
                }
                if v[axis] < 0.0 {
                    v[axis] *= -self.restitution;
                }
            } else if p[axis] > self.max[axis] {
                p[axis] = self.max[axis];
                if v_half[axis] > 0.0 {
                    v_half[axis] *= -self.restitution;
                }
                if v[axis] > 0.0 {
                    v[axis] *= -self.restitution;
                }
            }
        }
        // A non-finite position (a diverged simulation) is still put inside, at the centre:
        // it must not leave the box; the NaN counter of the diagnostics reports it.
        if !p.is_finite() {
            *p = 0.5 * (self.min + self.max);
        }
    }
}

/// What the walls near a particle add to its SPH sums (see the module documentation). The
/// walls are continuum fluid at rest, so they enter through `D(x) = ∫_walls W_poly6(x − y) dy`,
/// their share of the kernel, and its derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallTerms {
    /// `D`: the walls' share of the density sum, as a fraction of ρ0 (½ on a flat wall).
    pub density_fraction: f32,
    /// `∇D` in 1/m; it points towards the walls. It is also the walls' part of the colour
    /// gradient n = ∇c_S, and sets the wall pressure force.
    pub density_gradient: Vec3,
    /// `∇²D` in 1/m²: the walls' part of ∇²c_S.
    pub density_laplacian: f32,
    /// `Σ_b V_b v_b ∇²W_visc` over rigid-body boundary samples, in 1/s (zero for the box
    /// walls, which are free-slip): with `viscous_weight` it gives the bodies' viscous force.
    pub viscous_velocity: Vec3,
    /// `Σ_b V_b ∇²W_visc` over rigid-body boundary samples, in 1/m².
    pub viscous_weight: f32,
    /// `Σ_b V_b v_b·∇W_poly6(x − x_b)` over rigid-body boundary samples, in 1/s (zero for the
    /// box walls, which do not move): the bodies' part of the density rate, `ρ0 (v·∇D − this)`,
    /// which the implicit pressure solvers predict.
    pub boundary_flux: f32,
    /// The part of `density_gradient` that free bodies' samples give (those the fluid moves,
    /// [`crate::sph::rigid::BoundarySet::add`]), in 1/m: its pressure force is
    /// [`crate::sph::rigid::BODY_PRESSURE_FACTOR`] of −(p_i ρ0/ρ_i²)∇D instead of the walls' ½.
    pub free_body_gradient: Vec3,
}

/// Nodes per axis of the wall table over distances 0..h.
const TABLE_NODES: usize = 33;
/// Quadrature cells per h.
const CELLS_PER_H: usize = TABLE_NODES - 1;

/// The wall integrals for a particle at distances (a, b, c) · h from three mutually
/// perpendicular walls (at −a, −b, −c along x, y, z), for h = 1, on a 33³ table. The region
/// beyond the walls is the complement of the octant {x > −a, y > −b, z > −c}, so edges and
/// corners are integrated exactly rather than counted twice. Computed once per process by a
/// midpoint quadrature (h/32 cells) and suffix sums.
struct WallTable {
    /// [D, ∇D (3), ∇²D] per node.
    data: Vec<[f32; 5]>,
}

fn wall_table() -> &'static WallTable {
    static TABLE: std::sync::OnceLock<WallTable> = std::sync::OnceLock::new();
    TABLE.get_or_init(WallTable::compute)
}

impl WallTable {
    fn compute() -> Self {
        let k = Kernels::new(1.0);
        let m = 2 * CELLS_PER_H; // cells across [−1, 1]
        let d = 1.0 / CELLS_PER_H as f64;
        let idx = |i: usize, j: usize, l: usize| (i * (m + 1) + j) * (m + 1) + l;
        // Suffix sums S[i][j][l] = Σ over cells i' >= i, j' >= j, l' >= l (extra zero layer at m).
        let mut s = vec![[0.0_f64; 5]; (m + 1) * (m + 1) * (m + 1)];
        for i in (0..m).rev() {
            for j in (0..m).rev() {
                for l in (0..m).rev() {
                    let y = Vec3::new(
                        (-1.0 + (i as f64 + 0.5) * d) as f32,
                        (-1.0 + (j as f64 + 0.5) * d) as f32,
                        (-1.0 + (l as f64 + 0.5) * d) as f32,
                    );
                    let r2 = y.length_squared();
                    // With y = wall point − particle: D = ∫W(y), ∇_x D = −∫∇W(y), ∇²D = ∫∇²W(y).
                    let g = k.poly6_grad(y);
                    let f = [
                        k.poly6(r2) as f64,
                        -g.x as f64,
                        -g.y as f64,
                        -g.z as f64,
                        k.poly6_laplacian(r2) as f64,
                    ];
                    let mut v = [0.0; 5];
                    for q in 0..5 {
                        // Inclusion-exclusion of the three neighbouring suffix sums.
                        v[q] = f[q] * d * d * d
                            + s[idx(i + 1, j, l)][q]
                            + s[idx(i, j + 1, l)][q]
                            + s[idx(i, j, l + 1)][q]
                            - s[idx(i + 1, j + 1, l)][q]
                            - s[idx(i + 1, j, l + 1)][q]
                            - s[idx(i, j + 1, l + 1)][q]
                            + s[idx(i + 1, j + 1, l + 1)][q];
                    }
                    s[idx(i, j, l)] = v;
                }
            }
        }
        let total = s[idx(0, 0, 0)];
        let mut data = Vec::with_capacity(TABLE_NODES.pow(3));
        for a in 0..TABLE_NODES {
            for b in 0..TABLE_NODES {
                for c in 0..TABLE_NODES {
                    // The fluid octant starts at cell index CELLS_PER_H − a on each axis.
                    let inside = s[idx(CELLS_PER_H - a, CELLS_PER_H - b, CELLS_PER_H - c)];
                    let mut v = [0.0_f32; 5];
                    for q in 0..5 {
                        v[q] = (total[q] - inside[q]) as f32;
                    }
                    data.push(v);
                }
            }
        }
        WallTable { data }
    }

    /// Trilinear interpolation at distances `q` (in units of h, each in [0, 1]).
    #[inline]
    fn sample(&self, q: Vec3) -> [f32; 5] {
        let f = q.clamp(Vec3::ZERO, Vec3::ONE) * CELLS_PER_H as f32;
        let i0 = f.floor().min(Vec3::splat((CELLS_PER_H - 1) as f32));
        let t = f - i0;
        let [a, b, c] = [i0.x as usize, i0.y as usize, i0.z as usize];
        let n = TABLE_NODES;
        let mut out = [0.0_f32; 5];
        for (da, wa) in [(0, 1.0 - t.x), (1, t.x)] {
            for (db, wb) in [(0, 1.0 - t.y), (1, t.y)] {
                for (dc, wc) in [(0, 1.0 - t.z), (1, t.z)] {
                    let w = wa * wb * wc;
                    let v = &self.data[((a + da) * n + b + db) * n + c + dc];
                    for q in 0..5 {
                        out[q] += w * v[q];
                    }
                }
            }
        }
        out
    }
}

impl BoxContainer {
    /// The wall terms at `p`, or `None` when `p` is at least `h` from every wall (the common
    /// case, decided with two comparisons). On each axis the nearer wall counts (a box less
    /// than 2h wide would need both; such a box holds no meaningful fluid).
    #[inline]
    pub fn wall_terms(&self, p: Vec3, kernels: &Kernels) -> Option<WallTerms> {
        let h = kernels.h;
        let lo = p - self.min;
        let hi = self.max - p;
        if lo.min_element() >= h && hi.min_element() >= h {
            return None;
        }
        // Distance to the nearer wall per axis, and which side it is on (+1: the min wall,
        // which lies at −d in the table's frame; −1: the max wall, mirrored).
        let dist = lo.min(hi).max(Vec3::ZERO);
        let side = Vec3::select(lo.cmple(hi), Vec3::ONE, -Vec3::ONE);
        let v = wall_table().sample(dist / h);
        let inv_h = 1.0 / h;
        Some(WallTerms {
            density_fraction: v[0],
            density_gradient: Vec3::new(v[1], v[2], v[3]) * side * inv_h,
            density_laplacian: v[4] * inv_h * inv_h,
            ..WallTerms::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particles_are_put_back_and_reflected() {
        let c = BoxContainer::new(Vec3::ZERO, Vec3::ONE, 0.5).unwrap();
        let mut p = Vec3::new(-0.1, 0.5, 1.2);
        let mut v = Vec3::new(-2.0, 1.0, 4.0);
        let mut vh = v;
        c.resolve(&mut p, &mut v, &mut vh);
        assert_eq!(p, Vec3::new(0.0, 0.5, 1.0));
        assert_eq!(v, Vec3::new(1.0, 1.0, -2.0));
        assert_eq!(vh, v);
        assert!(c.contains(p));
    }

    #[test]
    fn wall_terms_vanish_inside_and_point_inwards() {
        let k = Kernels::new(0.04);
        let c = BoxContainer::new(Vec3::ZERO, Vec3::ONE, 0.0).unwrap();
        assert_eq!(c.wall_terms(Vec3::splat(0.5), &k), None);
        let t = c.wall_terms(Vec3::new(0.5, 0.0, 0.5), &k).unwrap();
        assert!(
            (t.density_fraction - 0.5).abs() < 2e-3,
            "half the kernel is beyond the floor"
        );
        let g = t.density_gradient;
        assert!(
            g.y < 0.0 && g.x.abs() < 1e-3 * g.y.abs(),
            "D rises towards the floor: {g}"
        );
        let corner = c.wall_terms(Vec3::new(1.0, 0.0, 1.0), &k).unwrap();
        assert!(
            (corner.density_fraction - 0.875).abs() < 2e-3,
            "at a corner 7/8 of the kernel is beyond the walls, got {}",
            corner.density_fraction
        );
        let g = corner.density_gradient;
        assert!(
            g.x > 0.0 && g.z > 0.0 && g.y < 0.0,
            "towards the corner's three walls: {g}"
        );
        let edge = c.wall_terms(Vec3::new(0.0, 0.0, 0.5), &k).unwrap();
        assert!(
            (edge.density_fraction - 0.75).abs() < 2e-3,
            "edge: {}",
            edge.density_fraction
        );
    }

    #[test]
    fn wall_table_matches_closed_forms_for_one_wall() {
        // The tabulated quadrature against the exact single-plane integrals of kernel.rs.
        let k = Kernels::new(0.04);
        let c = BoxContainer::new(Vec3::ZERO, Vec3::ONE, 0.0).unwrap();
        for i in 0..=40 {
            let d = 0.04 * i as f32 / 40.0 * 0.999;
            let t = c.wall_terms(Vec3::new(0.5, d, 0.5), &k).unwrap();
            let checks = [
                ("D", t.density_fraction, k.poly6_half_space(d), 1.0),
                ("|∇D|", -t.density_gradient.y, k.poly6_plane(d), 1.0 / k.h),
                (
                    "∇²D",
                    t.density_laplacian,
                    k.poly6_half_space_laplacian(d),
                    1.0 / (k.h * k.h),
                ),
            ];
            for (name, got, exact, scale) in checks {
                assert!(
                    (got - exact).abs() < 0.01 * scale,
                    "{name} at d = {d}: table {got}, exact {exact}"
                );
            }
            let g = t.density_gradient;
            assert!(
                g.x.abs() < 1e-3 / k.h && g.z.abs() < 1e-3 / k.h,
                "no sideways gradient: {g}"
            );
        }
    }

    #[test]
    fn invalid_boxes_are_refused() {
        assert!(BoxContainer::new(Vec3::ONE, Vec3::ZERO, 0.0).is_err());
        assert!(BoxContainer::new(Vec3::ZERO, Vec3::new(1.0, 0.0, 1.0), 0.0).is_err());
        assert!(BoxContainer::new(Vec3::ZERO, Vec3::splat(f32::NAN), 0.0).is_err());
        assert!(BoxContainer::new(Vec3::ZERO, Vec3::ONE, 1.5).is_err());
    }
}
