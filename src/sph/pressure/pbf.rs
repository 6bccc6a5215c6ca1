//! Position-based fluids (Macklin & Müller 2013, "Position based fluids", ACM TOG 32(4),
//! algorithm 1): the density constraint `C_i = ρ_i/ρ0 − 1` (eq. 1) solved on predicted
//! positions by a fixed number of Jacobi iterations, the game-engine standard.
//!
//! Each iteration, at the predicted positions `x*`, with the step's neighbour lists:
//!
//! - `ρ*_i = m Σ_j W_poly6(x*_i − x*_j) + ρ_b,i + B_i·(x*_i − x_i)` (eq. 2); the boundaries'
//!   and other fluids' share `ρ_b,i` is taken from the step's density pass and moved to first
//!   order along its gradient `B_i = ρ0 ∇D_i + Σ_o m_o ∇W_io` (box walls, rigid-body samples
//!   and other fluids, which hold still during the solve);
//! - `λ_i = −C_i / (Σ_k |∇_k C_i|² + ε)` (eq. 11), with `∇_i C_i = (Σ_j m ∇W_ij + B_i)/ρ0`,
//!   `∇_j C_i = −m ∇W_ij/ρ0` (eq. 8, spiky gradients as the paper), so
//!   `Σ_k |∇_k C_i|² = S_i/ρ0²` with DFSPH's `S_i` ([`super::dfsph`]). Only compression is
//!   corrected (`C_i ≥ 0`): a free surface has no tension, and the tensile term below keeps
//!   particles from clumping;
//! - `Δx_i = (Σ_j (λ_i + λ_j + s_corr,ij) m ∇W_ij + λ_i P_i) / ρ0` (eq. 12, 14), with the
//!   artificial pressure `s_corr = −k (W(x*_i − x*_j)/W(Δq))ⁿ` (eq. 13; n = 4) and DFSPH's
//!   `P_i`: `B_i` with the free bodies' share pushed harder
//!   ([`crate::sph::rigid::BODY_PRESSURE_FACTOR`]).
//!
//! Units: the paper writes ε and k for unit mass; here both are dimensionless, relative to
//! `S_rest`, the `S` of a particle inside the lattice at rest: the relaxation adds
//! `ε S_rest` to `S_i`, and `s_corr` is `k (…)ⁿ ρ0²/S_rest` (what a compression `C = k`
//! gives). After the iterations `v = (x* − x)/dt` (the viscosity and surface tension of
//! the force stage are in the predicted velocity; no vorticity confinement). The pressure
//! that moved the particles is `p_i = −ρ_i² Σ λ_i / (ρ0 dt²)` (a position correction
//! `Δx = −dt² Σ_j m (κ_i + κ_j) ∇W_ij` is DFSPH's with `κ = p/ρ²`), which is what is stored
//! and what the rigid bodies feel.

use super::{ImplicitSolver, PbfParams, SolveInput, SolveStats, SolverState};
use crate::sph::kernel::Kernels;
use crate::sph::pass::{fill, fill_segments, pair_offsets};
use crate::sph::rigid::free_body_push;
use glam::Vec4;
use glam::{Vec3, Vec3A};

/// The exponent n of the artificial pressure (Macklin & Müller 2013, eq. 13: "n = 4").
const TENSILE_EXPONENT: i32 = 4;

/// What PBF's solve reads, fixed for the step: the shared input, the density pass's
/// densities and the rest lattice's `S`.
#[derive(Clone, Copy)]
pub struct PbfInput<'a> {
    /// What every implicit solve reads.
    pub base: SolveInput<'a>,
    /// The density pass's densities (everything counted), kg/m³.
    pub density: &'a [f32],
    /// `S` of a particle inside the rest lattice, kg²/m⁸ ([`rest_s`]).
    pub s_rest: f32,
}

impl ImplicitSolver for PbfParams {
    type State = PbfState;

    fn solve(
        &self,
        state: &mut PbfState,
        input: &SolveInput,
        density: &[f32],
        velocity: &mut [Vec3],
        dt: f32,
        stats: &mut SolveStats,
    ) {
        let input = PbfInput {
            base: *input,
            density,
            s_rest: rest_s(input.kernels, input.mass, input.spacing),
        };
        state.solve(&input, velocity, dt, self, stats);
    }

    /// `Δx = −dt² Σ m (κ_i + κ_j) ∇W_ij` against `Δx = Σ m (λ_i + λ_j) ∇W_ij / ρ0`.
    fn kappa(&self, state: &PbfState, input: &SolveInput, dt: f32, i: usize) -> f32 {
        let scale = -1.0 / (input.rest_density * dt * dt);
        state.lambda_total(i) * scale
    }
}

impl SolverState for PbfState {
    /// Nothing carries over between steps.
    fn follow(&mut self, _n: usize, _order: Option<&[u32]>) {}

    fn clone_box(&self) -> Box<dyn SolverState> {
        Box::new(self.clone())
    }
}

/// `S = Σ_j |m ∇W_spiky|²` of a particle inside the rest lattice of `spacing` (the
/// `|Σ_j m ∇W|²` part vanishes by symmetry): the scale of [`PbfInput::s_rest`].
pub fn rest_s(kernels: &Kernels, mass: f32, spacing: f32) -> f32 {
    crate::sph::fluid::lattice_sum(spacing, kernels.h, |r2| {
        if r2 > 0.0 {
            let g = mass as f64 * kernels.spiky_grad_magnitude(r2.sqrt() as f32) as f64;
            g * g
        } else {
            0.0
        }
    }) as f32
}

/// The per-particle state PBF owns (scratch only: nothing carries over between steps).
#[derive(Clone, Debug, Default)]
pub struct PbfState {
    /// The predicted positions being corrected, and the next iterate.
    predicted: Vec<Vec3A>,
    next: Vec<Vec3A>,
    /// λ of the current iteration (m²), and their sum over the step's iterations.
    lambda: Vec<f32>,
    lambda_sum: Vec<f32>,
    /// The boundaries' and other fluids' density at the step's positions, kg/m³.
    boundary_density: Vec<f32>,
    /// Its gradient B_i, kg/m⁴.
    boundary_gradient: Vec<Vec3A>,
    /// The same with the free bodies' share scaled: what λ_i moves the particle by.
    push_gradient: Vec<Vec3A>,
    /// Scratch: (compression in kg/m³, λ in m²) per particle.
    scratch: Vec<(f32, f32)>,
    /// Per neighbour pair of the current iteration: `m ∇W_ij` (kg/m⁴) and `W_poly6`
    /// (1/m³), written by the λ pass, read by the position pass (both at the
    /// same positions, so the kernels are evaluated once per iteration).
    pair: Vec<Vec4>,
    /// `pair_start[i]..pair_start[i + 1]` indexes `pair` for particle i.
    pair_start: Vec<u32>,
}

impl PbfState {
    /// `Σ λ` of the last solve for particle `i`, in m².
    pub fn lambda_total(&self, i: usize) -> f32 {
        self.lambda_sum[i]
    }

    /// Corrects `velocity` (predicted, at `t + dt`, with gravity and the non-pressure forces)
    /// so that the positions it leads to keep the density at ρ0, in `iterations` Jacobi
    /// iterations (see the module documentation).
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        input: &PbfInput,
        velocity: &mut [Vec3],
        dt: f32,
        knobs: &PbfParams,
        stats: &mut SolveStats,
    ) {
        let n = velocity.len();
        let PbfInput {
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
            density,
            s_rest,
        } = *input;
        for v in [
            &mut self.lambda,
            &mut self.lambda_sum,
            &mut self.boundary_density,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.boundary_gradient.resize(n, Vec3A::ZERO);
        self.push_gradient.resize(n, Vec3A::ZERO);
        self.scratch.resize(n, (0.0, 0.0));
        if n == 0 {
            return;
        }
        let x0 = grid.aligned_positions();
        let self_term = kernels.poly6(0.0);
        // The boundaries' share of the density and its gradient, at the step's positions.
        let mut share: Vec<(f32, Vec3A)> = vec![(0.0, Vec3A::ZERO); n];
        fill(parallel, &mut share, |i| {
            let xi = x0[i];
            let own: f32 = grid
                .neighbours(i)
                .iter()
                .map(|&j| kernels.poly6_inside((xi - x0[j as usize]).length_squared()))
                .sum();
            let mut g = Vec3A::from(walls[i].density_gradient) * rho0;
            for o in others.iter().filter(|o| o.has_density) {
                let k = o.pair_kernels(kernels);
                let mut sum = Vec3A::ZERO;
                o.grid.for_each_within(xi.into(), k.h, |j, r2| {
                    let r = xi - Vec3A::from_vec4(o.passes.position_pw[j]);
                    sum += r * k.poly6_grad_factor(r2);
                });
                g += sum * o.mass;
            }
            (density[i] - mass * (self_term + own), g)
        });
        for (i, (d, g)) in share.into_iter().enumerate() {
            self.boundary_density[i] = d;
            self.boundary_gradient[i] = g;
            self.push_gradient[i] = g + free_body_push(&walls[i], rho0);
        }
        self.predicted.clear();
        self.predicted.extend(
            x0.iter()
                .zip(velocity.iter())
                .map(|(x, v)| *x + Vec3A::from(*v) * dt),
        );
        self.next.resize(n, Vec3A::ZERO);
        pair_offsets(grid, n, &mut self.pair_start);
        self.pair.resize(self.pair_start[n] as usize, Vec4::ZERO);

        let relax = knobs.relaxation * s_rest;
        let rho0_2 = rho0 * rho0;
        let inv_w_dq = 1.0 / kernels.poly6((knobs.tensile_dq * kernels.h).powi(2));
        let tensile = knobs.tensile_k * rho0_2 / s_rest;
        let inv_rho0 = 1.0 / rho0;
        let h2 = kernels.h * kernels.h;
        let grad = |r: Vec3A, d2: f32| -> Vec3A {
            if d2 >= h2 || d2 < 1e-12 * h2 {
                return Vec3A::ZERO;
            }
            let d = d2.sqrt();
            r * (kernels.spiky_grad_magnitude(d) / d)
        };
        let mut residual = 0.0_f64;
        for _ in 0..knobs.iterations {
            // λ_i at x* (eqs. 2, 8, 11).
            {
                let (xp, bd, bg) = (
                    &self.predicted,
                    &self.boundary_density,
                    &self.boundary_gradient,
                );
                let out = &mut self.scratch;
                fill_segments(
                    parallel,
                    out,
                    &mut self.pair,
                    &self.pair_start,
                    |i, pairs| {
                        let xi = xp[i];
                        let (mut rho, mut sum, mut sum2) = (self_term, Vec3A::ZERO, 0.0_f32);
                        for (pair, &j) in pairs.iter_mut().zip(grid.neighbours(i)) {
                            let r = xi - xp[j as usize];
                            let d2 = r.length_squared();
                            let w = if d2 < h2 {
                                kernels.poly6_inside(d2)
                            } else {
                                0.0
                            };
                            rho += w;
                            let g = grad(r, d2) * mass;
                            sum += g;
                            sum2 += g.length_squared();
                            *pair = g.extend(w);
                        }
                        let rho = mass * rho + bd[i] + bg[i].dot(xi - x0[i]);
                        let compression = (rho - rho0).max(0.0);
                        let s = (sum + bg[i]).length_squared() + sum2 + relax;
                        (compression, -compression * inv_rho0 * rho0_2 / s)
                    },
                );
                residual =
                    out.iter().map(|e| e.0 as f64).sum::<f64>() / n as f64 / rho0 as f64 * 100.0;
                for ((l, t), o) in self
                    .lambda
                    .iter_mut()
                    .zip(&mut self.lambda_sum)
                    .zip(out.iter())
                {
                    *l = o.1;
                    *t += o.1;
                }
            }
            // Δx_i (eqs. 12-14), Jacobi: every particle reads this iteration's λ.
            let (xp, lambda, bg) = (&self.predicted, &self.lambda, &self.push_gradient);
            let (pairs, start) = (&self.pair, &self.pair_start);
            fill(parallel, &mut self.next, |i| {
                let li = lambda[i];
                let mut dx = bg[i] * li;
                let range = start[i] as usize..start[i + 1] as usize;
                for (p, &j) in pairs[range].iter().zip(grid.neighbours(i)) {
                    let s_corr = -tensile * (p.w * inv_w_dq).powi(TENSILE_EXPONENT);
                    dx += Vec3A::from_vec4(*p) * (li + lambda[j as usize] + s_corr);
                }
                xp[i] + dx * inv_rho0
            });
            std::mem::swap(&mut self.predicted, &mut self.next);
        }
        let inv_dt = 1.0 / dt;
        for ((v, x), x0) in self.next.iter_mut().zip(&self.predicted).zip(x0) {
            *v = (*x - *x0) * inv_dt;
        }
        // XSPH viscosity (eq. 17), in the normalised form `c Σ_j (m/ρ0) (v_j − v_i) W_ij`:
        // `c` is the fraction of the velocity relative to the neighbourhood removed per step.
        let (v, pairs, start) = (&self.next, &self.pair, &self.pair_start);
        let c = knobs.xsph * mass * inv_rho0;
        fill(parallel, velocity, |i| {
            let vi = v[i];
            let mut dv = Vec3A::ZERO;
            if c > 0.0 {
                let range = start[i] as usize..start[i + 1] as usize;
                for (p, &j) in pairs[range].iter().zip(grid.neighbours(i)) {
                    dv += (v[j as usize] - vi) * p.w;
                }
            }
            (vi + dv * c).into()
        });
        stats.density_iterations = knobs.iterations;
        stats.density_residual_pct = residual as f32;
    }
}
