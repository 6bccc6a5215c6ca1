//! Divergence-free SPH (Bender & Koschier 2015, "Divergence-free smoothed particle
//! hydrodynamics", SCA; 2017, IEEE TVCG 23(3)): an implicit pressure found by two Jacobi
//! solves per step, one that makes the velocity field divergence-free (algorithm 3) and one
//! that keeps the density at ρ0 (algorithm 2), each with the per-particle factor α_i (eq. 9).
//!
//! Notation, with `∇W_ij` for fluid pairs the gradient of the density's kernel (poly6)
//! beyond its peak and rising like spiky's inside it (see `grad` for why) and boundaries
//! entering like in the density: box walls and rigid-body samples as `ρ0 ∇D_i`
//! ([`crate::sph::boundary`], [`crate::sph::rigid`]), other fluids' particles as
//! `m_o ∇W_io`, both at their own velocity:
//!
//! - density rate (continuity): `Dρ_i/Dt = Σ_j m (v_i − v_j)·∇W_ij + v_i·B_i − F_i`, with
//!   `B_i = ρ0 ∇D_i + Σ_o m_o ∇W_io` and `F_i = ρ0 Σ_b V_b v_b·∇W_ib + Σ_o m_o v_o·∇W_io`;
//! - pressure acceleration: `a_i = −Σ_j m (κ_i + κ_j) ∇W_ij − κ_i P_i`, with `κ = p/ρ²` (so
//!   the physical pressure is `p_i = κ_i ρ_i²`) and `P_i = B_i + (2c − 1) ρ0 ∇D_i^free`, the
//!   free bodies' share pushed harder ([`crate::sph::rigid::BODY_PRESSURE_FACTOR`] `c`; the
//!   walls' `κ_i B_i` is eq. 10's `(p_i + 0)/2`); `S_i` below keeps `B_i` (Jacobi's factor is
//!   an estimate either way);
//! - Jacobi factor (eq. 9): keeping only `κ_i`, a change of `κ_i` changes `Dρ_i/Dt` by
//!   `−dt κ_i S_i` with `S_i = |Σ_j m ∇W_ij + B_i|² + Σ_j |m ∇W_ij|²`; `α_i = 1 / S_i`.
//!
//! The constant-density solve predicts `ρ*_i = ρ_i + dt Dρ_i/Dt(v*)` and sets
//! `κ_i = max(ρ*_i − ρ0, 0) α_i / dt²`; the divergence solve sets
//! `κ_i = max(Dρ_i/Dt, 0) α_i / dt` (skipped for particles with fewer than 20 neighbours,
//! the free surface, as in Bender & Koschier). Only compression is corrected: a free surface
//! has no tension. The constant-density solve is warm-started from the last step's κ (which
//! follows the cell sort), scaled by the `warm_start` knob. Rigid bodies receive the reaction of their part of `κ_i P_i`
//! through [`crate::sph::BoundarySet`]'s pressure gather.

use super::{DfsphGradient, DfsphParams, ImplicitSolver, SolveInput, SolveStats, SolverState};
use crate::sph::kernel::Kernels;
use crate::sph::particles::ParticleSet;
use crate::sph::pass::{fill, fill_segments, fill2, pair_offsets};
use crate::sph::rigid::free_body_push;
use glam::{Vec3, Vec3A};

/// `∇W_ij` of the fluid pairs for `r = x_i − x_j`. [`DfsphGradient::Spiky`], the default:
/// spiky's (eq. 21's) throughout. [`DfsphGradient::Poly6`]: poly6's gradient (eq. 20's, the
/// kernel of the density the solve corrects) beyond its peak at `r_p = h/√5`, and inside `r_p`
/// the spiky gradient's shape (eq. 21's `(h − r)²`) scaled to meet it, so it keeps rising as a
/// pair closes in.
///
/// Why two: the solve predicts the density change with this gradient and corrects the poly6
/// density, so poly6's agrees with the prediction where the neighbours are (at h = 2 spacings
/// the nearest shell sits at 0.5 h, beyond `r_p`) and takes fewer iterations in a resting tank;
/// spiky's is the same gradient the bodies' pressure reaction uses, which keeps small bodies'
/// buoyancy and the dam-break front right (docs/physics.md). Poly6's own gradient vanishes as
/// two particles meet, so under compression pairs would clump and their α grow without bound:
/// inside `r_p` it rises like spiky's (Müller et al. 2003, section 3.5). Boundaries keep their
/// poly6 `∇D`.
#[inline(always)]
fn grad(kind: DfsphGradient, kernels: &Kernels, r: Vec3A) -> Vec3A {
    let (d2, h2) = (r.length_squared(), kernels.h * kernels.h);
    if d2 >= h2 || d2 < 1e-12 * h2 {
        return Vec3A::ZERO;
    }
    if kind == DfsphGradient::Poly6 && d2 >= PEAK_FRACTION_SQ * h2 {
        return r * kernels.poly6_grad_factor(d2);
    }
    let d = d2.sqrt();
    r * (grad_magnitude(kind, kernels, d) / d)
}

/// `(r_p / h)²`: poly6's gradient `r (h² − r²)²` peaks at `r_p = h/√5`.
const PEAK_FRACTION_SQ: f32 = 0.2;

/// The signed radial factor of [`grad`] at distance `d` (`∇W_ij = (r/d) × it`), in 1/m⁴.
#[inline(always)]
pub(crate) fn grad_magnitude(kind: DfsphGradient, kernels: &Kernels, d: f32) -> f32 {
    let h = kernels.h;
    if d >= h {
        return 0.0;
    }
    if kind == DfsphGradient::Spiky {
        return kernels.spiky_grad_magnitude(d);
    }
    let peak_sq = PEAK_FRACTION_SQ * h * h;
    if d * d >= peak_sq {
        return kernels.poly6_grad_factor(d * d) * d;
    }
    let rp = peak_sq.sqrt();
    let q = (h - d) / (h - rp);
    kernels.poly6_grad_factor(peak_sq) * rp * q * q
}

/// A solve stops when its mean error is within the tolerance and no particle's error is above
/// this many tolerances (PCISPH's criterion is the largest error alone). The mean alone can be
/// met while the most compressed particles of a surge are far above ρ0, which at a loose
/// tolerance lets a dam break blow up; with this bound it takes an iteration or two more and
/// holds.
const MAX_ERROR_FACTOR: f64 = 10.0;

/// Fewer neighbours than this: the divergence solve leaves the particle alone (free surface).
const MIN_NEIGHBOURS_DIVERGENCE: usize = 20;

/// The per-particle state DFSPH owns, in the fluid's cell order (reordered with it).
#[derive(Clone, Debug, Default)]
pub struct DfsphState {
    /// α_i (eq. 9), in m⁸/kg².
    alpha: Vec<f32>,
    /// B_i: the boundaries' and other fluids' mass gradient, in kg/m⁴.
    boundary_gradient: Vec<Vec3A>,
    /// `P_i`, what κ_i pushes the particle away from the boundaries with: `B_i` with the free
    /// bodies' share scaled (see [`DfsphState::prepare`]).
    push_gradient: Vec<Vec3A>,
    /// F_i: their mass flux, in kg/(m³ s).
    boundary_flux: Vec<f32>,
    /// κ of the current iteration, in m⁵/(kg s²).
    kappa: Vec<f32>,
    /// Σ κ of this step's constant-density solve (warm start of the next), m⁵/(kg s²).
    kappa_density: Vec<f32>,
    /// Σ κ of this step's divergence solve, as an acceleration over dt, m⁵/(kg s²).
    kappa_divergence: Vec<f32>,
    /// Scratch: compression per particle.
    error: Vec<f32>,
    /// Scratch: velocities being corrected, and the next iterate.
    velocity: Vec<Vec3A>,
    next_velocity: Vec<Vec3A>,
    /// `m ∇W_ij` of every neighbour pair of this step, in neighbour-list order: computed once
    /// in [`DfsphState::prepare`], read by every iteration (each iteration then gathers only
    /// the neighbours' velocity or κ; measured 2.4× faster per iteration than recomputing).
    pair_gradient: Vec<Vec3A>,
    /// `pair_start[i]..pair_start[i + 1]` indexes `pair_gradient` for particle i.
    pair_start: Vec<u32>,
}

/// What DFSPH's solves read, fixed for the step: the shared input and what DFSPH derives
/// from it.
#[derive(Clone, Copy)]
pub struct DfsphInput<'a> {
    /// What every implicit solve reads.
    pub base: SolveInput<'a>,
    /// The smallest `S_i` (see the module documentation) a particle may have, in kg²/m⁸:
    /// that of a pair at one spacing. Coincident or isolated particles have a vanishing
    /// `S_i`, and `α_i = 1/S_i` would turn a small density error into an unbounded κ.
    pub s_floor: f32,
    /// The fluid pairs' kernel gradient.
    pub gradient: DfsphGradient,
}

impl<'a> DfsphInput<'a> {
    /// DFSPH's input for the step `base` with the pairs' `gradient`.
    pub fn new(base: SolveInput<'a>, gradient: DfsphGradient) -> Self {
        Self {
            s_floor: Self::floor_for(gradient, base.kernels, base.mass, base.spacing),
            base,
            gradient,
        }
    }

    /// [`DfsphInput::s_floor`] for particles of mass `mass` at `spacing`, with `gradient`.
    pub fn floor_for(gradient: DfsphGradient, kernels: &Kernels, mass: f32, spacing: f32) -> f32 {
        let g = mass * grad_magnitude(gradient, kernels, spacing);
        2.0 * g * g
    }
}

impl ImplicitSolver for DfsphParams {
    type State = DfsphState;

    /// α, B and F at the step's positions, then the divergence-free solve (if on).
    fn before_prediction(
        &self,
        state: &mut DfsphState,
        input: &SolveInput,
        particles: &mut ParticleSet,
        dt: f32,
        stats: &mut SolveStats,
    ) {
        let input = DfsphInput::new(*input, self.gradient);
        state.prepare(&input, particles);
        if self.divergence {
            state.divergence_solve(
                &input,
                &mut particles.velocity,
                dt,
                self.divergence_tolerance_pct,
                self.max_iterations,
                stats,
            );
        }
    }

    fn solve(
        &self,
        state: &mut DfsphState,
        input: &SolveInput,
        density: &[f32],
        velocity: &mut [Vec3],
        dt: f32,
        stats: &mut SolveStats,
    ) {
        let input = DfsphInput::new(*input, self.gradient);
        state.density_solve(&input, density, velocity, dt, self, stats);
    }

    fn kappa(&self, state: &DfsphState, _input: &SolveInput, _dt: f32, i: usize) -> f32 {
        state.kappa_total(i)
    }
}

impl SolverState for DfsphState {
    fn follow(&mut self, n: usize, order: Option<&[u32]>) {
        DfsphState::follow(self, n, order);
    }

    fn clone_box(&self) -> Box<dyn SolverState> {
        Box::new(self.clone())
    }
}

impl DfsphState {
    /// Resizes to `n` particles (new ones start with no warm start) and reorders the
    /// persistent state by `order` (new index k holds old particle `order[k]`), if given.
    pub fn follow(&mut self, n: usize, order: Option<&[u32]>) {
        if n < self.kappa_density.len() {
            // Particles were removed (a drain, or another fluid stepped by this solver): the
            // indices no longer name the particles whose κ they hold, and a κ from elsewhere
            // in the water kicks a particle as hard as a real one (measured: a pool refilled
            // around two 40 cm bodies boiled at 0.2-0.8 m/s rms with the stale warm start).
            // Appended particles (an emitter) keep the others' indices.
            self.kappa_density.clear();
        }
        self.kappa_density.resize(n, 0.0);
        if let Some(order) = order {
            debug_assert_eq!(order.len(), n);
            self.error.clear();
            self.error
                .extend(order.iter().map(|&i| self.kappa_density[i as usize]));
            std::mem::swap(&mut self.error, &mut self.kappa_density);
        }
        for v in [
            &mut self.alpha,
            &mut self.boundary_flux,
            &mut self.kappa,
            &mut self.kappa_divergence,
            &mut self.error,
        ] {
            v.resize(n, 0.0);
        }
        self.boundary_gradient.resize(n, Vec3A::ZERO);
        self.push_gradient.resize(n, Vec3A::ZERO);
        self.velocity.resize(n, Vec3A::ZERO);
        self.next_velocity.resize(n, Vec3A::ZERO);
    }

    /// Forgets the warm start (parameters changed, fluid replaced).
    pub fn reset(&mut self) {
        self.kappa_density.iter_mut().for_each(|k| *k = 0.0);
    }

    /// The total κ = p/ρ² this step applied (both solves), per particle.
    pub fn kappa_total(&self, i: usize) -> f32 {
        self.kappa_density[i] + self.kappa_divergence[i]
    }

    /// α_i, B_i and F_i at the step's positions (one neighbour loop), with the other fluids'
    /// particles counted as moving boundaries.
    pub fn prepare(&mut self, input: &DfsphInput, particles: &ParticleSet) {
        let n = particles.len();
        self.follow(n, None);
        let DfsphInput {
            base:
                SolveInput {
                    grid,
                    kernels,
                    mass,
                    rest_density: rho0,
                    walls,
                    others,
                    parallel,
                    ..
                },
            s_floor,
            gradient,
        } = *input;
        let position = grid.aligned_positions();
        let mut bf: Vec<(Vec3A, f32)> = vec![(Vec3A::ZERO, 0.0); n];
        fill(parallel, &mut bf, |i| {
            let xi = position[i];
            let w = &walls[i];
            let mut b = Vec3A::from(w.density_gradient) * rho0;
            let mut f = rho0 * w.boundary_flux;
            for o in others.iter().filter(|o| o.has_density) {
                let k = o.pair_kernels(kernels);
                let (mut g, mut fl) = (Vec3A::ZERO, 0.0);
                o.grid.for_each_within(xi.into(), k.h, |j, _| {
                    let r = xi - Vec3A::from_vec4(o.passes.position_pw[j]);
                    let gr = grad(gradient, &k, r);
                    g += gr;
                    fl += Vec3A::from_vec4(o.passes.velocity_w[j]).dot(gr);
                });
                b += g * o.mass;
                f += fl * o.mass;
            }
            (b, f)
        });
        for (i, (b, f)) in bf.into_iter().enumerate() {
            self.boundary_gradient[i] = b;
            self.push_gradient[i] = b + free_body_push(&walls[i], rho0);
            self.boundary_flux[i] = f;
        }
        // The pairs' gradients, once per step, and α from them in the same loop.
        pair_offsets(grid, n, &mut self.pair_start);
        self.pair_gradient
            .resize(self.pair_start[n] as usize, Vec3A::ZERO);
        let bgrad = &self.boundary_gradient;
        fill_segments(
            parallel,
            &mut self.alpha,
            &mut self.pair_gradient,
            &self.pair_start,
            |i, out| {
                let xi = position[i];
                let (mut sum, mut sum2) = (bgrad[i], 0.0_f32);
                for (g, &j) in out.iter_mut().zip(grid.neighbours(i)) {
                    let gij = grad(gradient, kernels, xi - position[j as usize]) * mass;
                    *g = gij;
                    sum += gij;
                    sum2 += gij.length_squared();
                }
                (sum.length_squared() + sum2).max(s_floor).recip()
            },
        );
    }

    /// Dρ_i/Dt at the velocities `v` (see the module documentation).
    #[inline]
    fn density_rate(&self, input: &DfsphInput, v: &[Vec3A], i: usize) -> f32 {
        let vi = v[i];
        let range = self.pair_start[i] as usize..self.pair_start[i + 1] as usize;
        // Σ_j (v_i − v_j)·g_ij as a vector sum reduced once (a scalar sum of dot products
        // waits on a horizontal add per pair), in two chains for the adder's latency.
        let (g, nb) = (&self.pair_gradient[range], input.base.grid.neighbours(i));
        let mut acc = [Vec3A::ZERO; 2];
        for (g2, j2) in g.chunks_exact(2).zip(nb.chunks_exact(2)) {
            acc[0] += (vi - v[j2[0] as usize]) * g2[0];
            acc[1] += (vi - v[j2[1] as usize]) * g2[1];
        }
        if g.len() % 2 == 1 {
            acc[0] += (vi - v[nb[g.len() - 1] as usize]) * g[g.len() - 1];
        }
        (acc[0] + acc[1]).element_sum() + vi.dot(self.boundary_gradient[i]) - self.boundary_flux[i]
    }

    /// `v_i −= dt (Σ_j m (κ_i + κ_j) ∇W_ij + κ_i P_i)` for the current κ (Jacobi: every
    /// particle reads the κ of this iteration), and the solve's total `+= κ`.
    fn apply(&mut self, input: &DfsphInput, dt: f32, density: bool) {
        let (kappa, bgrad, v) = (&self.kappa, &self.push_gradient, &self.velocity);
        let (pg, start) = (&self.pair_gradient, &self.pair_start);
        fill(input.base.parallel, &mut self.next_velocity, |i| {
            let ki = kappa[i];
            let range = start[i] as usize..start[i + 1] as usize;
            let (g, nb) = (&pg[range], input.base.grid.neighbours(i));
            // Two chains, as in `density_rate`.
            let mut a = [Vec3A::ZERO; 2];
            for (g2, j2) in g.chunks_exact(2).zip(nb.chunks_exact(2)) {
                a[0] += g2[0] * (ki + kappa[j2[0] as usize]);
                a[1] += g2[1] * (ki + kappa[j2[1] as usize]);
            }
            if g.len() % 2 == 1 {
                a[0] += g[g.len() - 1] * (ki + kappa[nb[g.len() - 1] as usize]);
            }
            v[i] - (a[0] + a[1] + bgrad[i] * ki) * dt
        });
        std::mem::swap(&mut self.velocity, &mut self.next_velocity);
        let total = if density {
            &mut self.kappa_density
        } else {
            &mut self.kappa_divergence
        };
        for (t, k) in total.iter_mut().zip(kappa) {
            *t += *k;
        }
    }

    /// The Jacobi loop both solves share: each iteration computes every particle's error
    /// `e_i = error(i, v)` (≥ 0) and `κ_i = e_i α_i · scale` in one pass, stops once the
    /// mean error is at most `tolerance` (in the error's units), no error is above
    /// [`MAX_ERROR_FACTOR`] × `tolerance`, and `min_iterations` are
    /// done, or at `max_iterations`, and otherwise applies κ ([`DfsphState::apply`]).
    /// Returns (iterations, mean error).
    #[allow(clippy::too_many_arguments)]
    fn jacobi(
        &mut self,
        input: &DfsphInput,
        dt: f32,
        scale: f32,
        tolerance: f64,
        min_iterations: u32,
        max_iterations: u32,
        density: bool,
        error: impl Fn(&Self, &[Vec3A], usize) -> f32 + Sync + Send,
    ) -> (u32, f64) {
        let n = self.velocity.len();
        let mut iterations = 0;
        loop {
            let mut kappa = std::mem::take(&mut self.kappa);
            let mut err = std::mem::take(&mut self.error);
            fill2(input.base.parallel, &mut err, &mut kappa, |i| {
                let e = error(self, &self.velocity, i).max(0.0);
                (e, e * self.alpha[i] * scale)
            });
            let (sum, max) = err
                .iter()
                .fold((0.0_f64, 0.0_f32), |(s, m), &e| (s + e as f64, m.max(e)));
            let mean = sum / n.max(1) as f64;
            let converged = mean <= tolerance && max as f64 <= MAX_ERROR_FACTOR * tolerance;
            self.kappa = kappa;
            self.error = err;
            if (converged && iterations >= min_iterations) || iterations >= max_iterations {
                return (iterations, mean);
            }
            self.apply(input, dt, density);
            iterations += 1;
        }
    }

    /// The divergence-free solve on the particles' velocities (algorithm 3), at the step's
    /// positions; writes the corrected velocities back.
    pub fn divergence_solve(
        &mut self,
        input: &DfsphInput,
        velocity: &mut [Vec3],
        dt: f32,
        tolerance_pct: f32,
        max_iterations: u32,
        stats: &mut SolveStats,
    ) {
        let n = velocity.len();
        self.kappa_divergence.iter_mut().for_each(|k| *k = 0.0);
        if n == 0 {
            return;
        }
        for (w, v) in self.velocity.iter_mut().zip(velocity.iter()) {
            *w = (*v).into();
        }
        // Error: the compression rate Dρ/Dt (kg/(m³ s)); tolerance: its mean × dt, per cent
        // of ρ0.
        let tolerance = tolerance_pct as f64 / 100.0 * input.base.rest_density as f64 / dt as f64;
        let (iterations, mean) = self.jacobi(
            input,
            dt,
            1.0 / dt,
            tolerance,
            0,
            max_iterations,
            false,
            |s, v, i| {
                if input.base.grid.neighbours(i).len() < MIN_NEIGHBOURS_DIVERGENCE {
                    0.0
                } else {
                    s.density_rate(input, v, i)
                }
            },
        );
        let residual = (mean * dt as f64 / input.base.rest_density as f64 * 100.0) as f32;
        stats.divergence_iterations = iterations;
        stats.divergence_residual_pct = residual;
        stats.hit_iteration_limit |= residual > tolerance_pct;
        for (v, w) in velocity.iter_mut().zip(&self.velocity) {
            *v = (*w).into();
        }
    }

    /// The constant-density solve (algorithm 2) on the predicted velocities `velocity` (after
    /// the non-pressure forces), warm-started from `warm_start` × the last step's κ; writes
    /// the corrected velocities back.
    #[allow(clippy::too_many_arguments)]
    pub fn density_solve(
        &mut self,
        input: &DfsphInput,
        density: &[f32],
        velocity: &mut [Vec3],
        dt: f32,
        knobs: &DfsphParams,
        stats: &mut SolveStats,
    ) {
        let (tolerance_pct, max_iterations) = (knobs.density_tolerance_pct, knobs.max_iterations);
        let n = velocity.len();
        if n == 0 {
            return;
        }
        for (w, v) in self.velocity.iter_mut().zip(velocity.iter()) {
            *w = (*v).into();
        }
        // Warm start: κ = p/ρ² does not depend on dt, so the last step's is a good guess of
        // this one's; a fraction of it (`warm_start`), as all of it overshoots.
        std::mem::swap(&mut self.kappa, &mut self.kappa_density);
        let w = knobs.warm_start;
        self.kappa.iter_mut().for_each(|k| *k *= w);
        self.kappa_density.iter_mut().for_each(|k| *k = 0.0);
        self.apply(input, dt, true);
        let rho0 = input.base.rest_density;
        // Error: the predicted compression ρ* − ρ0 (kg/m³); at least one correction (Bender
        // & Koschier iterate at least twice).
        let (iterations, mean) = self.jacobi(
            input,
            dt,
            1.0 / (dt * dt),
            tolerance_pct as f64 / 100.0 * rho0 as f64,
            1,
            max_iterations,
            true,
            |s, v, i| density[i] + dt * s.density_rate(input, v, i) - rho0,
        );
        let residual = (mean / rho0 as f64 * 100.0) as f32;
        stats.density_iterations = iterations;
        stats.density_residual_pct = residual;
        stats.hit_iteration_limit |= residual > tolerance_pct;
        for (v, w) in velocity.iter_mut().zip(&self.velocity) {
            *v = (*w).into();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_warm_start_follows_the_sort_and_is_forgotten_when_particles_go() {
        let mut s = DfsphState::default();
        s.follow(4, None);
        s.kappa_density = vec![1.0, 2.0, 3.0, 4.0];
        s.follow(4, Some(&[3, 2, 1, 0]));
        assert_eq!(
            s.kappa_density,
            [4.0, 3.0, 2.0, 1.0],
            "κ must move with its particle through the cell sort"
        );
        s.follow(6, None);
        assert_eq!(
            s.kappa_density,
            [4.0, 3.0, 2.0, 1.0, 0.0, 0.0],
            "appended particles start cold, the others keep theirs"
        );
        s.follow(5, None);
        assert!(
            s.kappa_density.iter().all(|&k| k == 0.0),
            "a removed particle shifts the indices: every warm start must go, got {:?}",
            s.kappa_density
        );
    }

    #[test]
    fn the_pair_gradient_is_the_density_kernels_beyond_its_peak_and_rises_inside_it() {
        let k = Kernels::new(0.04);
        let dir = Vec3A::new(0.6, -0.48, 0.64);
        let rp = (PEAK_FRACTION_SQ * k.h * k.h).sqrt();
        // Beyond the peak: poly6's gradient itself (the density's kernel).
        for q in [0.46_f32, 0.5, 0.707, 0.866, 0.99] {
            let r = dir * (q * k.h);
            let want = Vec3A::from(k.poly6_grad(r.into()));
            let got = grad(DfsphGradient::Poly6, &k, r);
            assert!(
                (got - want).length() <= 1e-5 * want.length(),
                "at {q} h: {got} against poly6's {want}"
            );
        }
        // Continuous at the peak, and its magnitude never falls as a pair closes in.
        let below = grad_magnitude(DfsphGradient::Poly6, &k, rp * (1.0 - 1e-4));
        let above = grad_magnitude(DfsphGradient::Poly6, &k, rp * (1.0 + 1e-4));
        assert!(
            (below - above).abs() <= 1e-3 * above.abs(),
            "a jump at the peak: {below} against {above}"
        );
        let mut last = 0.0_f32;
        for step in (1..=400).rev() {
            let d = k.h * step as f32 / 400.0;
            let m = grad_magnitude(DfsphGradient::Poly6, &k, d).abs();
            assert!(
                m >= last * (1.0 - 1e-6),
                "|∇W| falls from {last} to {m} at {:.3} h as the pair closes in",
                d / k.h
            );
            last = m;
        }
        // Inside the peak it keeps rising (spiky's shape): at r → 0 it is (h / (h − r_p))² ≈
        // 3.27 times the peak's, where poly6's own would vanish.
        let ratio = grad_magnitude(DfsphGradient::Poly6, &k, 1e-6 * k.h)
            / grad_magnitude(DfsphGradient::Poly6, &k, rp);
        assert!(
            (ratio - (k.h / (k.h - rp)).powi(2)).abs() < 1e-3,
            "at r → 0: {ratio} × the peak"
        );
        // It points from i to j (W falls with distance), so `−κ ∇W` repels; never NaN.
        for kind in [DfsphGradient::Poly6, DfsphGradient::Spiky] {
            assert!(grad(kind, &k, dir * (0.3 * k.h)).dot(dir) < 0.0);
            assert_eq!(grad(kind, &k, Vec3A::ZERO), Vec3A::ZERO);
        }
        // The spiky choice is eq. 21's gradient.
        let r = dir * (0.5 * k.h);
        let spiky = Vec3A::from(k.spiky_grad(r.into()));
        assert!((grad(DfsphGradient::Spiky, &k, r) - spiky).length() <= 1e-5 * spiky.length());
    }
}
