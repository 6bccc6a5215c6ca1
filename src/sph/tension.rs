//! Surface tension as pair forces: cohesion and curvature after Akinci, Akinci & Teschner
//! 2013, "Versatile Surface Tension and Adhesion for SPH Fluids" (SIGGRAPH Asia 2013).
//!
//! Müller et al.'s colour-field force (eq. 19, in [`super::forces`]) acts on each surface
//! particle alone, so its sum over a drop is not zero: a splash's own tension pushes the water
//! (measured: 3-4 % of a thrown ball's momentum over 0.3 s,
//! docs/journal/2026-12-13-benchmarks.md). Akinci's forces act between pairs, equal and
//! opposite, so the fluid's momentum is kept to rounding:
//!
//! `a_i = Σ_j K_ij (−γ m C(|x_ij|) x_ij/|x_ij| − γ (ñ_i − ñ_j))`, `K_ij = 2ρ0/(ρ_i + ρ_j)`
//!
//! (their eqs. 1-4 as accelerations: cohesion through the spline `C` of
//! [`Kernels::cohesion`], curvature through the difference of the particles' normals, and
//! `K_ij`, symmetric in `i` and `j`, which strengthens the pull where the density is
//! deficient, at the surface). The normal is their eq. 3, `ñ = h Σ m/ρ_j ∇W = h ∇c_S`, the
//! colour field's gradient of the force pass (eq. 15) scaled by `h`: it points into the
//! fluid. So oriented, the curvature term alone pushes a ball's outermost particles outward
//! (it spreads a drop on its own; tested below) and balances the cohesion, which alone packs
//! the surface layer tightest: together they pull a cube of water round and hold it still
//! (tests/integration/plugin.rs). Turned the other way (ñ pointing out) it draws a convex
//! surface in, and blows up: a zero-gravity drop gained 0.6 M g h of energy within 0.1 s
//! under DFSPH and under Müller's method at dt = 1 ms.
//!
//! Akinci's `γ` is a bare coefficient; here it follows from the scene's σ in N/m, so one
//! σ means about the same tension with either model: a pair force `f(r) = γ m² C(r)` in a fluid
//! of uniform number density `ρ0/m` has the surface energy `σ = (π ρ0²/8) γ ∫ r⁴ C(r) dr`
//! (Kirkwood & Buff 1949, the integral over a half-space of the pairs a cut separates), and
//! `∫₀ʰ r⁴ C dr = (32 h²/π) · 21/28160`, so `γ = σ · 7040/(21 ρ0² h²)`
//! ([`akinci_coefficient`]). The curvature term takes the same `γ`, as in Akinci et al. and
//! SPlisHSPlasH. Adhesion to walls and bodies (their eq. 6) is left out: bodies exchange no
//! tension with the fluid, which keeps fluid and bodies' momentum balance exact.

use super::grid::NeighbourGrid;
use super::kernel::Kernels;
use super::params::FluidParams;
use super::particles::ParticleSet;
use super::pass::{PassScratch, add_each};
use glam::{Vec3, Vec3A};

/// `∫₀¹ x⁴ c(x) dx` for the cohesion spline in units of `h` (`c = C h³ π/32`), exactly.
const COHESION_R4_MOMENT: f64 = 21.0 / 28160.0;

/// Akinci's `γ` for a surface tension `sigma` (N/m) in a fluid of rest density `rest_density`
/// and smoothing radius `h`: `γ = σ / (4 ρ0² h² · 21/28160)`, the coefficient whose cohesion
/// has surface energy σ (Kirkwood-Buff; see the module notes). Units N m³/kg².
pub fn akinci_coefficient(sigma: f32, rest_density: f32, h: f32) -> f32 {
    let (sigma, rho0, h) = (sigma as f64, rest_density as f64, h as f64);
    (sigma / (4.0 * rho0 * rho0 * h * h * COHESION_R4_MOMENT)) as f32
}

/// Which of Akinci et al.'s terms [`akinci_tension_pass`] adds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AkinciTerms {
    /// Cohesion and curvature in this pass: the reference.
    Both,
    /// The curvature term alone (eq. 4): the solver's fast path, whose cohesion
    /// [`super::forces::force_pass`] sums in its pair loop (which has the distances already);
    /// a test holds the fast path to the reference.
    Curvature,
}

/// Adds Akinci et al.'s `terms` to every particle's acceleration. Needs this step's
/// colour-field gradients in `particles.normal` (the force pass writes them) and the packed
/// positions and densities of [`super::forces::density_pass`] in `scratch`.
pub fn akinci_tension_pass(
    particles: &mut ParticleSet,
    grid: &NeighbourGrid,
    kernels: &Kernels,
    mass: f32,
    params: &FluidParams,
    scratch: &PassScratch,
    terms: AkinciTerms,
) {
    let input = (grid, kernels, mass, params, scratch);
    match terms {
        AkinciTerms::Both => pass_with::<true, true>(particles, input),
        AkinciTerms::Curvature => pass_with::<false, true>(particles, input),
    }
}

/// The pass with either term on (the tests look at each alone).
fn pass_with<const COHESION: bool, const CURVATURE: bool>(
    particles: &mut ParticleSet,
    (grid, kernels, mass, params, scratch): (
        &NeighbourGrid,
        &Kernels,
        f32,
        &FluidParams,
        &PassScratch,
    ),
) {
    let gamma = akinci_coefficient(params.surface_tension, params.rest_density, kernels.h);
    if gamma == 0.0 {
        return;
    }
    let (position_pw, velocity_w) = (&scratch.position_pw, &scratch.velocity_w);
    let ParticleSet {
        acceleration,
        normal,
        ..
    } = particles;
    let normal = &*normal;
    let two_rho0 = 2.0 * params.rest_density;
    let gamma_m = gamma * mass;
    let h2 = kernels.h * kernels.h;
    let h = kernels.h;
    let coincident2 = (1e-6 * h) * (1e-6 * h);
    let per_particle = |i: usize| -> Vec3 {
        let xi = Vec3A::from_vec4(position_pw[i]);
        let w_i = velocity_w[i].w;
        // ñ = h ∇c_S, Akinci's normal (eq. 3), pointing into the fluid (module notes).
        let n_i = Vec3A::from(normal[i]) * h;
        let mut a = Vec3A::ZERO;
        for &j in grid.neighbours(i) {
            let j = j as usize;
            let r = xi - Vec3A::from_vec4(position_pw[j]);
            let r2 = r.length_squared();
            // K_ij = 2ρ0/(ρ_i + ρ_j), from the packed 1/ρ: 2ρ0 w_i w_j/(w_i + w_j).
            let w_j = velocity_w[j].w;
            let k_ij = two_rho0 * w_i * w_j / (w_i + w_j);
            let mut pair = Vec3A::ZERO;
            if CURVATURE {
                // Curvature, eq. 4 over m_i: −γ (ñ_i − ñ_j).
                pair -= (n_i - Vec3A::from(normal[j]) * h) * gamma;
            }
            if COHESION && r2 > coincident2 && r2 < h2 {
                let d = r2.sqrt();
                // Cohesion, eq. 1 over m_i: −γ m_j C(|r|) r/|r|.
                pair -= r * (gamma_m * kernels.cohesion_inside(d) / d);
            }
            a += pair * k_ij;
        }
        Vec3::from(a)
    };
    add_each(params.parallel, acceleration, per_particle);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::forces::force_pass;
    use crate::sph::{BoxContainer, Fluid, FluidParams, Solver, TensionModel};

    /// `∫₀ʰ r⁴ C(r) dr` by the midpoint rule against the closed form the coefficient uses.
    #[test]
    fn the_cohesion_moment_matches_its_closed_form() {
        for h in [0.02_f32, 0.04, 1.0] {
            let k = Kernels::new(h);
            let n = 100_000;
            let dr = h as f64 / n as f64;
            let numeric: f64 = (0..n)
                .map(|i| {
                    let r = (i as f64 + 0.5) * dr;
                    r.powi(4) * k.cohesion(r as f32) as f64 * dr
                })
                .sum();
            let exact = 32.0 * (h as f64).powi(2) / std::f64::consts::PI * COHESION_R4_MOMENT;
            assert!(
                (numeric / exact - 1.0).abs() < 1e-3,
                "h = {h}: ∫ r⁴ C dr = {numeric:e}, the closed form {exact:e}"
            );
        }
        // The spline is continuous at h/2 and vanishes at h.
        let k = Kernels::new(1.0);
        assert!((k.cohesion(0.5 - 1e-6) - k.cohesion(0.5 + 1e-6)).abs() < 1e-4);
        assert!(k.cohesion(1.0 - 1e-4).abs() < 1e-6);
        assert!(k.cohesion(0.2) < 0.0 && k.cohesion(0.3) > 0.0);
    }

    /// A jittered ball of 2 cm water at rest, 6 spacings in radius, centred at (0.3, 0.3, 0.3).
    fn ball_fluid(params: FluidParams) -> Fluid {
        let s = params.spacing;
        let mut positions = Vec::new();
        for x in -6..=6_i32 {
            for y in -6..=6_i32 {
                for z in -6..=6_i32 {
                    let p = Vec3::new(x as f32, y as f32, z as f32) * s;
                    // A slight jitter, so that no symmetry hides a one-sided sum.
                    let jitter = Vec3::new(
                        (x * 7 + y * 3 + z).rem_euclid(5) as f32,
                        (y * 5 + z * 3 + x).rem_euclid(7) as f32,
                        (z * 3 + x * 5 + y).rem_euclid(3) as f32,
                    ) * (0.02 * s);
                    if p.length() <= 6.0 * s {
                        positions.push(Vec3::splat(0.3) + p + jitter);
                    }
                }
            }
        }
        Fluid::new(params, positions, Vec3::ZERO).expect("fluid")
    }

    /// The ball's accelerations from the solver's force stage with Akinci's tension at σ.
    fn ball_accelerations(sigma: f32) -> (Vec<Vec3>, Vec<Vec3>, Vec3) {
        let mut params = FluidParams::water();
        params.surface_tension = sigma;
        params.tension_model = TensionModel::Akinci2013;
        params.parallel = false;
        let mut fluid = ball_fluid(params);
        let container = BoxContainer::new(Vec3::ZERO, Vec3::splat(0.6), 0.0).expect("box");
        let mut solver = Solver::new();
        solver.neighbours(&mut fluid);
        solver.density(&mut fluid, &container, &[]);
        solver.forces(&mut fluid, &[]);
        let p = &fluid.particles;
        (p.position.clone(), p.acceleration.clone(), Vec3::splat(0.3))
    }

    /// The ball's densities and colour field from the solver's stages (without tension),
    /// and the accelerations of the reference pass with the chosen terms alone.
    fn ball_tension<const COHESION: bool, const CURVATURE: bool>(
        sigma: f32,
    ) -> (Vec<Vec3>, Vec<Vec3>, Vec3) {
        let mut params = FluidParams::water();
        params.surface_tension = sigma;
        params.parallel = false;
        let mut fluid = ball_fluid(params);
        let container = BoxContainer::new(Vec3::ZERO, Vec3::splat(0.6), 0.0).expect("box");
        let mut solver = Solver::new();
        solver.neighbours(&mut fluid);
        solver.density(&mut fluid, &container, &[]);
        solver.forces(&mut fluid, &[]);
        let (kernels, mass) = (*fluid.kernels(), fluid.particle_mass());
        let params = fluid.params().clone();
        let p = &mut fluid.particles;
        p.acceleration.iter_mut().for_each(|a| *a = Vec3::ZERO);
        let input = (solver.grid(), &kernels, mass, &params, solver.passes());
        pass_with::<COHESION, CURVATURE>(p, input);
        (p.position.clone(), p.acceleration.clone(), Vec3::splat(0.3))
    }

    /// The solver's fast path (cohesion in the force pass, then the curvature pass) gives the
    /// reference's accelerations: the force pass without tension plus the separate pass of
    /// both terms, with pressure and viscosity on.
    #[test]
    fn the_fast_path_matches_the_reference_pass() {
        let (_, fast, _) = ball_accelerations(2.0);
        let mut params = FluidParams::water();
        params.surface_tension = 2.0;
        params.parallel = false;
        let mut fluid = ball_fluid(params);
        let container = BoxContainer::new(Vec3::ZERO, Vec3::splat(0.6), 0.0).expect("box");
        let mut solver = Solver::new();
        solver.neighbours(&mut fluid);
        solver.density(&mut fluid, &container, &[]);
        let (kernels, mass) = (*fluid.kernels(), fluid.particle_mass());
        let mut off = fluid.params().clone();
        off.models.surface_tension = false;
        let p = &mut fluid.particles;
        force_pass(p, solver.grid(), &kernels, mass, &off, solver.passes());
        let on = FluidParams {
            tension_model: TensionModel::Akinci2013,
            ..off.clone()
        };
        let both = AkinciTerms::Both;
        akinci_tension_pass(p, solver.grid(), &kernels, mass, &on, solver.passes(), both);
        let scale = fast.iter().map(|a| a.length()).fold(0.0, f32::max);
        for (i, (f, r)) in fast.iter().zip(&p.acceleration).enumerate() {
            assert!(
                (*f - *r).length() <= 1e-5 * scale,
                "particle {i}: fast path {f}, reference {r} (largest |a| {scale})"
            );
        }
    }

    /// Σ a over the particles against the mean |a|, and the mean radial acceleration of the
    /// outermost shell (negative: inward).
    fn balance_and_pull(x: &[Vec3], a: &[Vec3], c: Vec3) -> (f32, f32, f32) {
        let n = x.len() as f32;
        let total: Vec3 = a.iter().copied().sum();
        let typical = a.iter().map(|a| a.length()).sum::<f32>() / n;
        let r_max = x.iter().map(|p| (*p - c).length()).fold(0.0, f32::max);
        let (mut radial, mut count) = (0.0, 0);
        for (p, a) in x.iter().zip(a) {
            let d = *p - c;
            if d.length() > r_max - 0.03 {
                radial += a.dot(d.normalize());
                count += 1;
            }
        }
        (total.length() / n, typical, radial / count as f32)
    }

    /// Each term is a sum of pairs: over a jittered ball the accelerations sum to zero to
    /// rounding (eq. 19's would not). Cohesion, and both terms together, pull the ball's
    /// outermost shell in; the curvature term alone, with Akinci's inward normal, pushes it
    /// out (the orientation that is stable, see the module notes).
    #[test]
    fn each_akinci_term_conserves_momentum_and_pulls_or_pushes_as_it_should() {
        for (name, (x, a, c), inward) in [
            ("cohesion", ball_tension::<true, false>(2.0), true),
            ("curvature", ball_tension::<false, true>(2.0), false),
            ("both", ball_tension::<true, true>(2.0), true),
        ] {
            let (net, typical, radial) = balance_and_pull(&x, &a, c);
            println!("{name}: mean |a| {typical:.4} m/s², net {net:e}, surface radial {radial:.4}");
            assert!(
                typical > 1e-3,
                "{name}: mean |a| {typical} m/s²: nothing acted"
            );
            assert!(
                net < 1e-5 * typical,
                "{name}: |Σ a|/n = {net:e} against a mean |a| of {typical}: not pairwise"
            );
            let signed = if inward { -radial } else { radial };
            assert!(
                signed > 0.1 * typical,
                "{name}: the surface's mean radial acceleration {radial} m/s² (mean |a| \
                 {typical}): expected {}",
                if inward { "inward" } else { "outward" }
            );
        }
        // γ doubles with σ, and so does every acceleration.
        let (_, a1, _) = ball_tension::<true, true>(1.0);
        let (_, a2, _) = ball_tension::<true, true>(2.0);
        for (a, b) in a1.iter().zip(&a2) {
            assert!((*b - *a * 2.0).length() <= 1e-4 * b.length().max(1e-3));
        }
    }
}
