//! The rigid bodies a fluid sees in one step: their samples posed in world coordinates with a
//! grid to find them, their share of each particle's wall terms, the forces on them, and the
//! safety net that pushes a particle found inside a body back out.

use super::body::{BodyForce, BodyMotion};
use super::collider::{RigidBoundary, penetration};
use super::map::BoundaryMap;
use super::mesh::{MeshQuery, NearestCache};
use super::shape::Shape;
use super::{BODY_PRESSURE_FACTOR, SOLID_PRESSURE_FACTOR};
use crate::sph::boundary::{BoxContainer, WallTerms};
use crate::sph::grid::NeighbourGrid;
use crate::sph::kernel::Kernels;
use crate::sph::params::FluidParams;
use glam::{Vec3, Vec3A, Vec4};
use rayon::prelude::*;
use std::sync::Arc;

/// What the safety net did to one particle: the body, the point, the impulse it received.
type Hit = Option<(u32, Vec3, Vec3)>;

/// One body in a [`BoundarySet`].
#[derive(Clone, Debug)]
struct BodySlot {
    shape: Arc<Shape>,
    mesh: Option<Arc<MeshQuery>>,
    motion: BodyMotion,
    /// Its samples: `start..end` of the set's arrays.
    start: usize,
    end: usize,
    /// Bounds of its samples, and the same widened by the kernel radius.
    lo: Vec3,
    hi: Vec3,
    min: Vec3,
    max: Vec3,
    /// Its samples' tabulated terms ([`RigidBoundary::map`]) or a free body's solid ones
    /// ([`RigidBoundary::solid_map`]), in place of its samples (`start == end`).
    map: Option<Arc<BoundaryMap>>,
    /// Whether the fluid's force on it is gathered (a free body, [`BoundarySet::add`]).
    react: bool,
    /// Whether `map` is the body's solid (pressure factor [`SOLID_PRESSURE_FACTOR`]; its
    /// samples' terms take [`BODY_PRESSURE_FACTOR`], mapped or not).
    solid: bool,
}

/// The rigid bodies a fluid sees in one step: their samples in world coordinates, with a grid
/// to find them. A [`crate::sph::Solver`] holds one ([`crate::sph::Solver::bodies_mut`]); fill
/// it before each step with [`BoundarySet::clear`] and [`BoundarySet::add`]. After the force
/// stage, [`BoundarySet::forces`] holds what the fluid exerted on each body (equal and
/// opposite to what the particles received). Empty, it costs the step nothing.
#[derive(Clone, Debug, Default)]
pub struct BoundarySet {
    bodies: Vec<BodySlot>,
    position: Vec<Vec3>,
    velocity: Vec<Vec3>,
    normal: Vec<Vec3>,
    volume: Vec<f32>,
    /// Per sample: 1 for a free body's (one the fluid moves, whose force is gathered), 0 for
    /// a driven one's.
    free: Vec<f32>,
    grid: NeighbourGrid,
    /// Radius the grid was built for; 0 when it must be rebuilt.
    grid_h: f32,
    /// Bounds of all samples, widened by h.
    min: Vec3,
    max: Vec3,
    forces: Vec<BodyForce>,
    sample_force: Vec<Vec3>,
    /// Per particle: the body the safety net pushed it out of, where, and the impulse.
    hits: Vec<Hit>,
    /// Particles put back out of a body by the safety net, summed over steps.
    pub resolved: u64,
    /// Every body through its samples, none through a [`BoundaryMap`] (the slow reference
    /// of the maps; see [`BoundarySet::add_driven`]).
    pub sampled_only: bool,
    /// The reaction gathered by querying the fluid's grid around every sample (the slow
    /// reference of the (particle, sample) pairs the density stage records as it finds each
    /// particle's samples).
    pub reference_gather: bool,
    /// The safety net reads each particle's distance from a still mapped body's map again
    /// and asks every mesh query in full (the slow reference of the clearance the density
    /// stage keeps for it and of the queries' [`NearestCache`]).
    pub reference_net: bool,
    /// Every free body through its samples' sums, none through a map (its solid,
    /// [`RigidBoundary::solid_map`], or its samples' terms tabulated, [`RigidBoundary::map`]):
    /// the boundary model before the solid maps, kept to compare against
    /// (docs/journal/2026-12-13-benchmarks.md, "Buoyancy"), and the slow reference of the
    /// tabulated sums.
    pub sampled_free_bodies: bool,
    /// The (particle, free mapped body, ∇D, viscosity weight) the density stage found, per
    /// chunk of [`PAIR_CHUNK`] particles, in particle order.
    map_pair_chunks: Vec<Vec<MapPair>>,
    /// The (particle, free sample) pairs within h the density stage found, per chunk of
    /// [`PAIR_CHUNK`] particles, in particle order.
    pair_chunks: Vec<PairChunk>,
    /// The same pairs by sample: `sample_particle[sample_start[b]..sample_start[b + 1]]` are
    /// the particles within h of sample b, in increasing index.
    sample_start: Vec<u32>,
    sample_particle: Vec<u32>,
    /// Whether the pairs are this step's (set by the density stage, cleared with the bodies).
    pairs_valid: bool,
    /// Per particle, from the density stage: where it was (xyz) and a lower bound of its
    /// distance to every mapped body's surface (w), so that the safety net skips the
    /// particles that cannot have reached a mapped body since without reading the map again.
    clearance: Vec<Vec4>,
    /// Whether `clearance` is for the bodies in the set (set by the density stage when a
    /// body is mapped, cleared with the bodies).
    clearance_valid: bool,
    /// Per particle, what its last mesh query in the safety net leaves for the next (see
    /// [`NearestCache`]): the layer of water resting on a glass is queried in every step,
    /// from nearly the same place.
    nearest: Vec<NearestCache>,
    /// The buffer [`BoundarySet::follow`] sorts `nearest` into (kept: a step allocates
    /// nothing after warm-up).
    nearest_sorted: Vec<NearestCache>,
}

/// Particles per chunk of the density stage's pair recording.
const PAIR_CHUNK: usize = 256;

/// How many particles ahead the density stage asks for the nodes of the maps' lookups
/// ([`super::map::BoundaryMap::prefetch`]): far enough for its misses to come back while
/// the lookups between run.
const PREFETCH_AHEAD: usize = 6;

/// One chunk's (particle, sample) pairs.
type PairChunk = Vec<(u32, u32)>;

/// A particle near a free mapped body: its index, the body's, the body's `∇D` there (world
/// frame) and its viscosity weight.
type MapPair = (u32, u32, Vec3, f32);

/// One chunk of the density stage's outputs: wall terms, pairs, clearances.
type WallChunk<'a> = ((&'a mut [WallTerms], &'a mut PairChunk), &'a mut [Vec4]);

/// One particle of the safety net: position, velocity, half-step velocity, what it did, its
/// mesh queries' cache.
type NetParticle<'a> = (
    (((&'a mut Vec3, &'a mut Vec3), &'a mut Vec3), &'a mut Hit),
    &'a mut NearestCache,
);

impl BoundarySet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Removes all bodies (keeps the memory).
    pub fn clear(&mut self) {
        self.bodies.clear();
        self.position.clear();
        self.velocity.clear();
        self.normal.clear();
        self.volume.clear();
        self.free.clear();
        self.forces.clear();
        self.grid_h = 0.0;
        self.pairs_valid = false;
        self.clearance_valid = false;
        self.map_pair_chunks.iter_mut().for_each(Vec::clear);
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    /// Whether there are no bodies.
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    /// Number of boundary samples of the bodies given through their samples (a mapped body
    /// has none in the set).
    pub fn sample_count(&self) -> usize {
        self.position.len()
    }

    /// World positions of the samples in the set (of the bodies given through their samples).
    pub fn positions(&self) -> &[Vec3] {
        &self.position
    }

    /// Adds a free body (one the fluid moves: its force is gathered) with its boundary posed
    /// by `motion`, through its solid map, else its samples' tabulated terms, else (a map
    /// too large, or [`BoundarySet::sampled_free_bodies`]) its samples; returns its index
    /// (as in [`BoundarySet::forces`]).
    pub fn add(&mut self, boundary: &RigidBoundary, motion: BodyMotion) -> usize {
        self.add_body(boundary, motion, true)
    }

    /// Adds a body that moves the fluid but that nothing moves (a fixed or kinematic
    /// collider): the fluid's force on it is not computed (its entry in
    /// [`BoundarySet::forces`] stays zero), which saves a pass over its samples. A still one
    /// (no velocity: a fixed glass) gives the fluid its terms through its
    /// [`RigidBoundary::map`], one lookup per particle instead of a gather over samples,
    /// unless [`BoundarySet::sampled_only`] is set or the map would be too large.
    pub fn add_driven(&mut self, boundary: &RigidBoundary, motion: BodyMotion) -> usize {
        self.add_body(boundary, motion, false)
    }

    /// Number of bodies given through their [`BoundaryMap`].
    pub fn mapped_count(&self) -> usize {
        self.bodies.iter().filter(|b| b.map.is_some()).count()
    }

    fn add_body(&mut self, boundary: &RigidBoundary, motion: BodyMotion, react: bool) -> usize {
        self.clearance_valid = false;
        let start = self.position.len();
        // A free body: its solid if it gives one, else its samples' sums tabulated (the
        // same terms, one lookup a particle instead of a gather over ~27 cells of samples);
        // a driven one its tabulated wall while it is still (a mesh's samples corrected to
        // the walls' continuum).
        let (map, solid) = if !react {
            let still = motion.is_still() && !self.sampled_only;
            (still.then(|| boundary.wall_map().cloned()).flatten(), false)
        } else if self.sampled_free_bodies {
            (None, false)
        } else if let Some(solid) = boundary.solid_map() {
            (Some(solid.clone()), true)
        } else {
            (boundary.map().cloned(), false)
        };
        let (lo, hi) = if map.is_some() {
            // Its terms come from the map: no samples in the set.
            boundary.bounds(&motion, 0.0)
        } else {
            let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            for ((p, n), v) in boundary
                .points
                .iter()
                .zip(&boundary.normals)
                .zip(&boundary.volumes)
            {
                let x = motion.translation + motion.rotation * *p;
                min = min.min(x);
                max = max.max(x);
                self.position.push(x);
                self.velocity.push(motion.velocity_at(x));
                self.normal.push(motion.rotation * *n);
                self.volume.push(*v);
                self.free.push(if react { 1.0 } else { 0.0 });
            }
            (min, max)
        };
        self.bodies.push(BodySlot {
            shape: boundary.shape.clone(),
            mesh: boundary.mesh.clone(),
            motion,
            start,
            end: self.position.len(),
            lo,
            hi,
            min: lo,
            max: hi,
            map,
            react,
            solid,
        });
        self.forces.push(BodyForce::default());
        self.grid_h = 0.0;
        self.bodies.len() - 1
    }

    /// What the fluid exerted on each body in the last force stage, by index of
    /// [`BoundarySet::add`].
    pub fn forces(&self) -> &[BodyForce] {
        &self.forces
    }

    /// Builds the grid for kernel radius `h` (once per step, before the density stage).
    pub(crate) fn prepare(&mut self, h: f32, parallel: bool) {
        if self.bodies.is_empty() || self.grid_h == h {
            return;
        }
        self.grid.build_cells(&self.position, h, parallel);
        self.grid_h = h;
        let pad = Vec3::splat(h);
        for b in &mut self.bodies {
            b.min = b.lo - pad;
            b.max = b.hi + pad;
        }
        self.min = self
            .bodies
            .iter()
            .fold(Vec3::splat(f32::INFINITY), |m, b| m.min(b.min));
        self.max = self
            .bodies
            .iter()
            .fold(Vec3::splat(f32::NEG_INFINITY), |m, b| m.max(b.max));
    }

    /// Whether `p` is within h of some body's sample bounds: the union of the bounds first,
    /// then each body's (a particle between small bodies skips the 27 cell lookups).
    #[inline]
    fn near(&self, p: Vec3) -> bool {
        !self.bodies.is_empty()
            && p.cmpge(self.min).all()
            && p.cmple(self.max).all()
            && self
                .bodies
                .iter()
                .any(|b| p.cmpge(b.min).all() && p.cmple(b.max).all())
    }

    /// Whether some body may have terms for a particle at `p`: [`BoundarySet::near`], and for
    /// a sampled primitive also within h of its surface (a ball's bounding box has corners
    /// where nothing is near, which would otherwise pay the samples' grid search).
    #[inline]
    fn touches(&self, p: Vec3, h: f32) -> bool {
        if self.bodies.is_empty() || !(p.cmpge(self.min).all() && p.cmple(self.max).all()) {
            return false;
        }
        // The kernel radius with room for rounding (samples lie on the surface).
        let reach = h * (1.0 + 1e-4);
        self.bodies.iter().any(|b| {
            p.cmpge(b.min).all()
                && p.cmple(b.max).all()
                && (b.map.is_some()
                    || b.shape
                        .outside_distance(b.motion.rotation.inverse() * (p - b.motion.translation))
                        .is_none_or(|d| d < reach))
        })
    }

    /// Every particle's wall terms, the container's ([`BoxContainer::wall_terms`]) and the
    /// bodies' ([`BoundarySet::add_terms`]), at `position`; records the (particle, sample)
    /// pairs within h of the free bodies' samples on the way, so that
    /// [`BoundarySet::gather_forces`] visits only those instead of searching the fluid's
    /// grid around every sample (measured: a 1538-sample box in an 8000-particle tank, the
    /// search visited ~25 particles for each one within h).
    pub(crate) fn fill_wall_terms(
        &mut self,
        position: &[Vec3A],
        container: &BoxContainer,
        kernels: &Kernels,
        out: &mut [WallTerms],
        parallel: bool,
    ) {
        let record = !self.reference_gather
            && self
                .bodies
                .iter()
                .any(|b| b.start < b.end && self.free[b.start] != 0.0);
        let mapped = self.bodies.iter().any(|b| b.map.is_some() && !b.react);
        let any_map = self.bodies.iter().any(|b| b.map.is_some());
        let chunks = out.len().div_ceil(PAIR_CHUNK);
        let mut pool = std::mem::take(&mut self.pair_chunks);
        if pool.len() < chunks {
            pool.resize_with(chunks, Vec::new);
        }
        let mut map_pool = std::mem::take(&mut self.map_pair_chunks);
        if map_pool.len() < chunks {
            map_pool.resize_with(chunks, Vec::new);
        }
        let mut clearance = std::mem::take(&mut self.clearance);
        clearance.resize(out.len(), Vec4::ZERO);
        let this = &*self;
        let run =
            |(c, (((walls, pairs), clear), map_pairs)): (usize, (WallChunk, &mut Vec<MapPair>))| {
                pairs.clear();
                map_pairs.clear();
                for (k, w) in walls.iter_mut().enumerate() {
                    let i = c * PAIR_CHUNK + k;
                    if any_map && let Some(&ahead) = position.get(i + PREFETCH_AHEAD) {
                        this.prefetch_maps(ahead.into());
                    }
                    let x = position[i].into();
                    let mut terms = container.wall_terms(x, kernels).unwrap_or_default();
                    let d = this.add_terms(
                        x,
                        kernels,
                        &mut terms,
                        |b| {
                            if record && this.free[b] != 0.0 {
                                pairs.push((i as u32, b as u32));
                            }
                        },
                        |body, g, w| map_pairs.push((i as u32, body as u32, g, w)),
                    );
                    if mapped {
                        clear[k] = x.extend(d);
                    }
                    *w = terms;
                }
            };
        if parallel {
            out.par_chunks_mut(PAIR_CHUNK)
                .zip(pool[..chunks].par_iter_mut())
                .zip(clearance.par_chunks_mut(PAIR_CHUNK))
                .zip(map_pool[..chunks].par_iter_mut())
                .enumerate()
                .for_each(run);
        } else {
            out.chunks_mut(PAIR_CHUNK)
                .zip(pool[..chunks].iter_mut())
                .zip(clearance.chunks_mut(PAIR_CHUNK))
                .zip(map_pool[..chunks].iter_mut())
                .enumerate()
                .for_each(run);
        }
        map_pool[chunks..].iter_mut().for_each(Vec::clear);
        self.map_pair_chunks = map_pool;
        self.clearance = clearance;
        self.clearance_valid = mapped;
        self.pairs_valid = record;
        if record {
            // By sample (a counting sort; particles stay in increasing order per sample).
            let start = &mut self.sample_start;
            start.clear();
            start.resize(self.position.len() + 1, 0);
            for &(_, b) in pool[..chunks].iter().flatten() {
                start[b as usize + 1] += 1;
            }
            for k in 1..start.len() {
                start[k] += start[k - 1];
            }
            self.sample_particle
                .resize(start[self.position.len()] as usize, 0);
            for &(i, b) in pool[..chunks].iter().flatten() {
                // `start[b]` runs ahead as a cursor; shifted back below.
                let k = &mut start[b as usize];
                self.sample_particle[*k as usize] = i;
                *k += 1;
            }
            for k in (1..start.len()).rev() {
                start[k] = start[k - 1];
            }
            start[0] = 0;
        }
        self.pair_chunks = pool;
    }

    /// Brings the nodes the mapped bodies' lookups at `p` read into the cache.
    #[inline]
    fn prefetch_maps(&self, p: Vec3) {
        for b in &self.bodies {
            if let Some(map) = &b.map
                && p.cmpge(b.min).all()
                && p.cmple(b.max).all()
            {
                let m = &b.motion;
                map.prefetch(m.rotation.inverse() * (p - m.translation));
            }
        }
    }

    /// Adds the bodies' share to a particle's wall terms: `D`, `∇D`, `∇²D` of the samples
    /// within h of `p`, and the viscosity sums `Σ V_b v_b ∇²W_visc`, `Σ V_b ∇²W_visc`;
    /// calls `on_pair(b)` for every sample `b` within h. Returns a lower bound of the
    /// distance from `p` to the mapped bodies' surfaces (infinite where no map reaches:
    /// farther than h from their samples).
    #[inline]
    fn add_terms(
        &self,
        p: Vec3,
        kernels: &Kernels,
        terms: &mut WallTerms,
        mut on_pair: impl FnMut(usize),
        mut on_map_pair: impl FnMut(usize, Vec3, f32),
    ) -> f32 {
        let mut clearance = f32::INFINITY;
        if !self.touches(p, kernels.h) {
            return clearance;
        }
        for (k, b) in self.bodies.iter().enumerate() {
            if let Some(map) = &b.map
                && p.cmpge(b.min).all()
                && p.cmple(b.max).all()
            {
                let m = &b.motion;
                let (t, d) = map.terms_and_clearance(m.rotation.inverse() * (p - m.translation));
                let g = m.rotation * t.density_gradient;
                terms.density_fraction += t.density_fraction;
                terms.density_gradient += g;
                terms.density_laplacian += t.density_laplacian;
                terms.viscous_weight += t.viscous_weight;
                if b.react {
                    // A free body: it moves, and the fluid's force on it is gathered. Its
                    // solid's pressure factor is the walls' ½ (SOLID_PRESSURE_FACTOR), so its
                    // gradient adds nothing to `free_body_gradient`; its samples' sums take
                    // BODY_PRESSURE_FACTOR, as through the samples.
                    if !b.solid {
                        terms.free_body_gradient += g;
                    }
                    let v = m.velocity_at(p);
                    terms.viscous_velocity += v * t.viscous_weight;
                    terms.boundary_flux += v.dot(g);
                    if t.density_fraction > 0.0 || t.viscous_weight > 0.0 {
                        on_map_pair(k, g, t.viscous_weight);
                    }
                } else {
                    clearance = clearance.min(d);
                }
            }
        }
        if self.position.is_empty() {
            return clearance;
        }
        let pa = Vec3A::from(p);
        let (mut d, mut grad, mut free_grad, mut lap) = (0.0, Vec3A::ZERO, Vec3A::ZERO, 0.0);
        let (mut vis_v, mut vis_w, mut flux) = (Vec3A::ZERO, 0.0, 0.0);
        let (position, velocity, volume) = (&self.position, &self.velocity, &self.volume);
        let free = &self.free;
        self.grid.for_each_within(p, kernels.h, |b, r2| {
            on_pair(b);
            let v_b = volume[b];
            let r = pa - Vec3A::from(position[b]);
            d += v_b * kernels.poly6_inside(r2);
            let g = r * (v_b * kernels.poly6_grad_factor(r2));
            grad += g;
            free_grad += g * free[b];
            flux += Vec3A::from(velocity[b]).dot(g);
            lap += v_b * kernels.poly6_laplacian(r2);
            let w = v_b * kernels.viscosity_laplacian(r2.sqrt());
            vis_v += Vec3A::from(velocity[b]) * w;
            vis_w += w;
        });
        terms.density_fraction += d;
        terms.density_gradient += Vec3::from(grad);
        terms.free_body_gradient += Vec3::from(free_grad);
        terms.density_laplacian += lap;
        terms.viscous_velocity += Vec3::from(vis_v);
        terms.viscous_weight += vis_w;
        terms.boundary_flux += flux;
        clearance
    }

    /// The forces on the samples from a fluid's particles: for each sample, the opposite of
    /// what it adds to the particles' accelerations (times their mass), then summed per body
    /// (force and torque about its centre of mass), in a fixed order.
    /// `position_pw`, `velocity_w` are the fluid's packed (x, p/ρ), (v, 1/ρ).
    pub(crate) fn gather_forces(
        &mut self,
        fluid_grid: &NeighbourGrid,
        packed: (&[Vec4], &[Vec4]),
        kernels: &Kernels,
        mass: f32,
        params: &FluidParams,
    ) {
        let (position_pw, velocity_w) = packed;
        let models = params.models;
        let (pressure_on, viscosity_on) = (models.pressure, models.viscosity);
        let (rho0, mu) = (params.rest_density, params.viscosity);
        let (position, velocity, volume) = (&self.position, &self.velocity, &self.volume);
        self.sample_force.resize(position.len(), Vec3::ZERO);
        // Samples of driven bodies get no force (nothing reads it).
        let free = &self.free;
        let (pairs, start) = (&self.sample_particle, &self.sample_start);
        let use_pairs = self.pairs_valid;
        let per_sample = |b: usize| -> Vec3 {
            if free[b] == 0.0 {
                return Vec3::ZERO;
            }
            let xb = Vec3A::from(position[b]);
            let vb = Vec3A::from(velocity[b]);
            let mut f = Vec3A::ZERO;
            let mut pair = |i: usize, r2: f32| {
                let (xi, vi) = (position_pw[i], velocity_w[i]);
                let r = Vec3A::from_vec4(xi) - xb;
                let inv_rho = vi.w;
                if pressure_on {
                    // Opposite of −c m (p_i ρ0/ρ_i²) V_b ∇W_poly6(x_i − x_b) on the particle, c
                    // the free bodies' BODY_PRESSURE_FACTOR (only they react).
                    let p_over_rho2 = xi.w * inv_rho;
                    f += r
                        * (BODY_PRESSURE_FACTOR
                            * rho0
                            * p_over_rho2
                            * kernels.poly6_grad_factor(r2));
                }
                if viscosity_on {
                    // Opposite of μ m/ρ_i V_b (v_b − v_i) ∇²W_visc on the particle.
                    let w = kernels.viscosity_laplacian(r2.sqrt());
                    f -= (vb - Vec3A::from_vec4(vi)) * (mu * inv_rho * w);
                }
            };
            if use_pairs {
                // The pairs the density stage found, at the same positions.
                for &i in &pairs[start[b] as usize..start[b + 1] as usize] {
                    let i = i as usize;
                    let r2 = (xb - Vec3A::from_vec4(position_pw[i])).length_squared();
                    pair(i, r2);
                }
            } else {
                fluid_grid.for_each_within(position[b], kernels.h, pair);
            }
            Vec3::from(f * (mass * volume[b]))
        };
        crate::sph::pass::fill(params.parallel, &mut self.sample_force, per_sample);
        for (slot, out) in self.bodies.iter().zip(self.forces.iter_mut()) {
            let c = slot.motion.center_of_mass;
            let mut total = BodyForce::default();
            for b in slot.start..slot.end {
                let f = self.sample_force[b];
                total.force += f;
                total.torque += (self.position[b] - c).cross(f);
            }
            *out = total;
        }
        // The free mapped bodies: the opposite of each nearby particle's force from them,
        // applied where the particle is, in particle order.
        for &(i, k, g, w) in self.map_pair_chunks.iter().flatten() {
            let (xi, vi) = (position_pw[i as usize], velocity_w[i as usize]);
            let x = xi.truncate();
            let slot = &self.bodies[k as usize];
            let inv_rho = vi.w;
            let mut f = Vec3::ZERO;
            if pressure_on {
                let c = if slot.solid {
                    SOLID_PRESSURE_FACTOR
                } else {
                    BODY_PRESSURE_FACTOR
                };
                f += g * (c * rho0 * xi.w * inv_rho);
            }
            if viscosity_on {
                f -= (slot.motion.velocity_at(x) - vi.truncate()) * (mu * inv_rho * w);
            }
            let f = f * mass;
            let out = &mut self.forces[k as usize];
            out.force += f;
            out.torque += (x - slot.motion.center_of_mass).cross(f);
        }
    }

    /// Zeroes the forces (a step in which the fluid exerted none).
    pub(crate) fn zero_forces(&mut self) {
        self.forces
            .iter_mut()
            .for_each(|f| *f = BodyForce::default());
    }

    /// Moves the safety net's per-particle query caches with the cell sort (`order[k]`: the
    /// index before the sort of the particle now at `k`), so that each particle finds its own
    /// last query (left where they were, the layer resting on the glass found another
    /// particle's, a centimetre or more away, in 530 of its 625 misses a step). Caches of
    /// another count of particles are left: an entry is a fact of the mesh's space, only less
    /// likely to serve another particle.
    pub(crate) fn follow(&mut self, order: &[u32]) {
        if self.nearest.len() == order.len() {
            let mut moved = std::mem::take(&mut self.nearest_sorted);
            moved.clear();
            moved.extend(order.iter().map(|&i| self.nearest[i as usize]));
            self.nearest_sorted = std::mem::replace(&mut self.nearest, moved);
        }
    }

    /// The safety net (Müller et al. 2003, section 3.4, against a moving surface), after the
    /// integration: a particle found inside a body is put back on its surface and the normal
    /// component of its velocity relative to the body is cancelled if it points inwards: an
    /// inelastic collision, whose opposite impulse goes to the body (added to
    /// [`BoundarySet::forces`] as impulse / dt), so momentum is conserved even here.
    /// Primitives are tested exactly; meshes by the nearest sample within h and its normal.
    /// `mass` is the particle mass.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn resolve_particles(
        &mut self,
        x: &mut [Vec3],
        v: &mut [Vec3],
        v_half: &mut [Vec3],
        mass: f32,
        dt: f32,
        container: &BoxContainer,
        parallel: bool,
    ) {
        if self.bodies.is_empty() {
            return;
        }
        let mut hits = std::mem::take(&mut self.hits);
        hits.resize(x.len(), None);
        // The density stage's clearances, where they are for these bodies and particles.
        let clearance = &self.clearance[..];
        let recorded = !self.reference_net && self.clearance_valid && clearance.len() == x.len();
        let mut nearest = std::mem::take(&mut self.nearest);
        nearest.resize(x.len(), NearestCache::default());
        let cached = !self.reference_net;
        let this = &*self;
        let per_particle = |(i, ((((x, v), vh), hit), near)): (usize, NetParticle)| {
            let before = *vh;
            let clear = recorded.then(|| clearance[i]);
            let near = cached.then_some(near);
            *hit = this.resolve(x, v, vh, dt, clear, near).map(|(k, point)| {
                // A body may have pushed it out through a container wall.
                container.resolve(x, v, vh);
                (k as u32, point, (*vh - before) * mass)
            });
        };
        if parallel {
            x.par_iter_mut()
                .zip(v.par_iter_mut())
                .zip(v_half.par_iter_mut())
                .zip(hits.par_iter_mut())
                .zip(nearest.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .for_each(per_particle);
        } else {
            x.iter_mut()
                .zip(v.iter_mut())
                .zip(v_half.iter_mut())
                .zip(hits.iter_mut())
                .zip(nearest.iter_mut())
                .enumerate()
                .for_each(per_particle);
        }
        self.nearest = nearest;
        // The opposite impulses, summed in particle order (deterministic).
        let inv_dt = 1.0 / dt;
        for (k, point, impulse) in hits.iter().flatten() {
            let slot = &self.bodies[*k as usize];
            let f = -*impulse * inv_dt;
            let out = &mut self.forces[*k as usize];
            out.force += f;
            out.torque += (*point - slot.motion.center_of_mass).cross(f);
            self.resolved += 1;
        }
        self.hits = hits;
    }

    /// One particle through the safety net: the body it was last pushed out of, and where.
    /// `clear`: where the density stage saw it and its clearance of the mapped bodies there.
    #[inline]
    fn resolve(
        &self,
        x: &mut Vec3,
        v: &mut Vec3,
        v_half: &mut Vec3,
        dt: f32,
        clear: Option<Vec4>,
        mut cache: Option<&mut NearestCache>,
    ) -> Option<(usize, Vec3)> {
        if !self.near(*x) {
            return None;
        }
        let mut moved = None;
        // Where the particle was before this step (before any body moved it): meshes are
        // judged from there, so that a thin wall is seen from the right side.
        let before = *x - *v_half * dt;
        for (k, body) in self.bodies.iter().enumerate() {
            if !(x.cmpge(body.min).all() && x.cmple(body.max).all()) {
                continue;
            }
            let m = &body.motion;
            // A still mapped body: a particle farther from its surface than it moved in this
            // step cannot have crossed it (it was outside before: the net put it there), so
            // it needs no mesh query (the glass's safety net cost 235 ns a particle-step).
            if let Some(map) = body.map.as_ref().filter(|_| !body.react) {
                // The same from where the density stage saw it (outside: the net put it
                // there), whose clearance it kept: nothing to read but that.
                let far = match clear {
                    Some(c) => c.w > (*x - c.truncate()).length(),
                    None => {
                        let local = m.rotation.inverse() * (*x - m.translation);
                        map.surface_distance_at_least(local) > (*x - before).length()
                    }
                };
                if far {
                    continue;
                }
            }
            // ... relative to the body, whose pose also moved on since (by its velocity): a
            // wall that moved onto a particle at rest (a sinking hull) is seen from the side
            // the particle came from, not from behind it.
            let before = before + m.velocity_at(*x) * dt;
            let hit = penetration(
                &body.shape,
                body.mesh.as_deref(),
                m,
                *x,
                before,
                cache.as_deref_mut(),
            );
            if let Some((surface, n)) = hit {
                *x = surface;
                let vb = m.velocity_at(surface);
                for vel in [&mut *v, &mut *v_half] {
                    let vn = (*vel - vb).dot(n);
                    if vn < 0.0 {
                        *vel -= n * vn;
                    }
                }
                moved = Some((k, surface));
            }
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use crate::sph::Solver;
    use crate::sph::boundary::BoxContainer;
    use crate::sph::fluid::Fluid;
    use crate::sph::params::FluidParams;
    use crate::sph::pressure::{DfsphParams, PressureMethod};
    use crate::sph::rigid::{BodyMotion, RigidBoundary, Shape};
    use glam::{Quat, Vec3};

    /// Water poured into a fixed mesh glass (through its map) settles on its floor and
    /// walls: the safety net that skips the particles by the density stage's clearance and
    /// answers its mesh queries through their cache puts back the same particles to the same
    /// places, bit for bit, as the net that reads the map again at each particle and asks
    /// every query in full (its reference), under both solvers.
    #[test]
    fn the_net_by_the_density_stage_clearance_matches_its_reference() {
        for method in [
            PressureMethod::Muller2003,
            PressureMethod::Dfsph(DfsphParams::default()),
        ] {
            let params = FluidParams {
                method,
                ..FluidParams::water()
            };
            let glass = Shape::glass(0.12, 0.2, 0.02, 48).unwrap();
            let boundary = RigidBoundary::new(glass, &params).unwrap();
            let s = params.spacing;
            let inside: Vec<Vec3> = crate::sph::fluid::lattice(
                Vec3::new(-0.09, -0.07, -0.09),
                Vec3::new(0.09, 0.05, 0.09),
                s,
            )
            .unwrap()
            .into_iter()
            .filter(|p| Vec3::new(p.x, 0.0, p.z).length() < 0.09)
            .collect();
            let fluid = Fluid::new(params.clone(), inside, Vec3::ZERO).unwrap();
            let container = BoxContainer::new(Vec3::splat(-0.2), Vec3::splat(0.2), 0.0).unwrap();
            let mut runs = [(fluid.clone(), Solver::new()), (fluid, Solver::new())];
            runs[1].1.bodies_mut().reference_net = true;
            for (fluid, solver) in &mut runs {
                for _ in 0..150 {
                    let set = solver.bodies_mut();
                    set.clear();
                    set.add_driven(&boundary, BodyMotion::at_rest(Vec3::ZERO, Quat::IDENTITY));
                    assert_eq!(set.mapped_count(), 1, "the glass goes through its map");
                    solver.step(fluid, &container, &[]).unwrap();
                }
            }
            let [(fast, a), (slow, b)] = &runs;
            assert!(
                a.bodies().resolved > 1000,
                "{method:?}: only {} particles put back over 150 steps",
                a.bodies().resolved
            );
            assert_eq!(
                a.bodies().resolved,
                b.bodies().resolved,
                "{method:?}: particles put back"
            );
            for (i, (p, q)) in fast
                .particles
                .position
                .iter()
                .zip(&slow.particles.position)
                .enumerate()
            {
                assert_eq!(p, q, "{method:?}: particle {i}");
            }
        }
    }

    /// The forces on a moving half-submerged box and a ball through the density stage's
    /// pairs against the reference that searches the fluid's grid around every sample.
    fn pairs_match_the_search(method: PressureMethod) {
        let params = FluidParams {
            method,
            ..FluidParams::water()
        };
        let container = BoxContainer::new(Vec3::ZERO, Vec3::new(0.3, 0.3, 0.3), 0.0).unwrap();
        let fluid = Fluid::block(
            params.clone(),
            Vec3::ZERO,
            Vec3::new(0.3, 0.16, 0.3),
            Vec3::ZERO,
        )
        .unwrap();
        let bodies = [
            (
                RigidBoundary::new(
                    Shape::Cuboid {
                        half_extents: Vec3::splat(0.05),
                    },
                    &params,
                )
                .unwrap(),
                Vec3::new(0.09, 0.15, 0.1),
            ),
            (
                RigidBoundary::new(Shape::Ball { radius: 0.04 }, &params).unwrap(),
                Vec3::new(0.2, 0.14, 0.2),
            ),
        ];
        let mut runs = [(fluid.clone(), Solver::new()), (fluid, Solver::new())];
        runs[1].1.bodies_mut().reference_gather = true;
        // The pairs are the samples' (a solid map's reaction is gathered per particle).
        for (_, solver) in &mut runs {
            solver.bodies_mut().sampled_free_bodies = true;
        }
        for step in 0..4 {
            let mut forces = Vec::new();
            for (fluid, solver) in &mut runs {
                let set = solver.bodies_mut();
                set.clear();
                for (b, at) in &bodies {
                    let mut motion = BodyMotion::at_rest(*at, Quat::from_rotation_z(0.3));
                    motion.linear_velocity = Vec3::new(0.0, -0.5, 0.2);
                    set.add(b, motion);
                }
                solver.step(fluid, &container, &[]).unwrap();
                forces.push(solver.bodies().forces().to_vec());
            }
            for (k, (fast, slow)) in forces[0].iter().zip(&forces[1]).enumerate() {
                let scale = slow.force.length().max(1e-3);
                assert!(
                    slow.force.length() > 1e-3,
                    "step {step}, body {k}: the water must push the body, got {:?}",
                    slow.force
                );
                assert!(
                    (fast.force - slow.force).length() < 1e-4 * scale
                        && (fast.torque - slow.torque).length() < 1e-4 * scale,
                    "step {step}, body {k}: pairs give {:?}, the search {:?}",
                    fast,
                    slow
                );
            }
        }
    }

    /// Free bodies that do not give their solid (a box, the box as a triangle mesh, and a
    /// ball under DFSPH with its poly6 gradient) through their samples' sums tabulated give
    /// the water what their samples give it: over the first steps of a moving, tilted,
    /// half-submerged body, every particle's density within 0.05 % of ρ0 and the body's
    /// force and torque within 1 % (measured: 0.15-0.45 % at the small bodies' h/12 nodes,
    /// 0.2-0.9 % at h/8; the torque's lever taken as 5 cm).
    #[test]
    fn a_free_body_through_its_tabulated_samples_matches_its_samples() {
        let box_shape = Shape::Cuboid {
            half_extents: Vec3::splat(0.05),
        };
        let cases = [
            (PressureMethod::Muller2003, box_shape.clone()),
            (
                PressureMethod::Dfsph(DfsphParams::default()),
                Shape::box_mesh(Vec3::splat(0.05)),
            ),
            (
                PressureMethod::Dfsph(DfsphParams {
                    gradient: crate::sph::pressure::DfsphGradient::Poly6,
                    ..DfsphParams::default()
                }),
                Shape::Ball { radius: 0.05 },
            ),
        ];
        for (method, shape) in cases {
            let params = FluidParams {
                method,
                ..FluidParams::water()
            };
            let container = BoxContainer::new(Vec3::ZERO, Vec3::new(0.3, 0.3, 0.3), 0.0).unwrap();
            let at = Vec3::new(0.14, 0.15, 0.15);
            let lattice: Vec<Vec3> = Fluid::block(
                params.clone(),
                Vec3::ZERO,
                Vec3::new(0.3, 0.16, 0.3),
                Vec3::ZERO,
            )
            .unwrap()
            .particles
            .position
            .into_iter()
            .filter(|p| !shape.contains(*p - at))
            .collect();
            let fluid = Fluid::new(params.clone(), lattice, Vec3::ZERO).unwrap();
            let body = RigidBoundary::new(shape.clone(), &params).unwrap();
            let mut runs = [(fluid.clone(), Solver::new()), (fluid, Solver::new())];
            runs[1].1.bodies_mut().sampled_free_bodies = true;
            let rho0 = params.rest_density;
            for step in 0..3 {
                let mut out = Vec::new();
                for (fluid, solver) in &mut runs {
                    let set = solver.bodies_mut();
                    set.clear();
                    let mut motion = BodyMotion::at_rest(at, Quat::from_rotation_z(0.3));
                    motion.linear_velocity = Vec3::new(0.0, -0.3, 0.1);
                    motion.angular_velocity = Vec3::new(0.0, 0.0, 2.0);
                    set.add(&body, motion);
                    solver.step(fluid, &container, &[]).unwrap();
                    let p = &fluid.particles;
                    out.push((
                        solver.bodies().forces()[0],
                        solver.bodies().mapped_count(),
                        p.in_id_order(&p.density),
                    ));
                }
                let [(mapped, n_mapped, rho_m), (sampled, n_sampled, rho_s)] = &out[..] else {
                    unreachable!()
                };
                assert_eq!((*n_mapped, *n_sampled), (1, 0), "{shape:?}: mapped bodies");
                if step == 0 {
                    let worst = rho_m
                        .iter()
                        .zip(rho_s)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f32::max);
                    assert!(
                        worst < 5e-4 * rho0,
                        "{method:?} {shape:?}: a density {:.4} % of ρ0 off its samples'",
                        100.0 * worst / rho0
                    );
                }
                let scale = sampled.force.length();
                let (df, dt) = (
                    (mapped.force - sampled.force).length() / scale,
                    (mapped.torque - sampled.torque).length() / (scale * 0.05),
                );
                assert!(
                    scale > 1.0 && df < 0.01 && dt < 0.01,
                    "{method:?} {shape:?}, step {step}: the map gives {mapped:?}, the samples \
                     {sampled:?} ({:.1} % and {:.1} % of the force)",
                    100.0 * df,
                    100.0 * dt
                );
            }
        }
    }

    #[test]
    fn the_terms_are_the_sums_over_all_samples_where_the_shapes_cull() {
        use crate::sph::boundary::WallTerms;
        use crate::sph::kernel::Kernels;
        let params = FluidParams::water();
        let kernels = Kernels::new(params.smoothing_radius);
        let shapes = [
            Shape::Ball { radius: 0.06 },
            Shape::Cuboid {
                half_extents: Vec3::new(0.05, 0.03, 0.04),
            },
            Shape::Capsule {
                half_height: 0.05,
                radius: 0.03,
            },
            Shape::Cylinder {
                half_height: 0.03,
                radius: 0.05,
            },
        ];
        let mut set = super::BoundarySet::new();
        // Their samples (the solid maps' terms are the map's own, see map.rs).
        set.sampled_free_bodies = true;
        for (k, shape) in shapes.iter().enumerate() {
            let b = RigidBoundary::new(shape.clone(), &params).unwrap();
            let at = Vec3::new(0.3 * k as f32, 0.0, 0.0);
            set.add(
                &b,
                BodyMotion::at_rest(at, Quat::from_rotation_x(0.4 * k as f32)),
            );
        }
        set.prepare(kernels.h, false);
        let mut seed = 3_u64;
        let mut next = || crate::sph::grid::lcg(&mut seed);
        let (mut culled, mut touching) = (0, 0);
        for _ in 0..4000 {
            let p = Vec3::new(-0.1, -0.1, -0.1)
                + Vec3::new(1.1, 0.2, 0.2) * Vec3::new(next(), next(), next());
            let mut terms = WallTerms::default();
            set.add_terms(p, &kernels, &mut terms, |_| {}, |_, _, _| {});
            let (mut d, mut g) = (0.0_f32, Vec3::ZERO);
            for (x, v) in set.position.iter().zip(&set.volume) {
                let r = p - *x;
                if r.length_squared() < kernels.h * kernels.h {
                    d += v * kernels.poly6(r.length_squared());
                    g += r * (v * kernels.poly6_grad_factor(r.length_squared()));
                }
            }
            if d > 0.0 {
                touching += 1;
            } else if set.near(p) && !set.touches(p, kernels.h) {
                culled += 1;
            }
            assert!(
                (terms.density_fraction - d).abs() <= 1e-5 * d.max(1e-3)
                    && (terms.density_gradient - g).length() <= 1e-4 * g.length().max(1e-2),
                "at {p}: D {} against {d}, ∇D {:?} against {g}",
                terms.density_fraction,
                terms.density_gradient
            );
        }
        assert!(
            touching > 100 && culled > 100,
            "{touching} points touched a body, {culled} were culled"
        );
    }

    #[test]
    fn the_recorded_pairs_give_the_searched_reaction_explicit() {
        pairs_match_the_search(PressureMethod::Muller2003);
    }

    #[test]
    fn the_recorded_pairs_give_the_searched_reaction_implicit() {
        pairs_match_the_search(PressureMethod::Dfsph(DfsphParams::default()));
    }
}
