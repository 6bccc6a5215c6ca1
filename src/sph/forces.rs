//! The SPH passes of Müller et al. 2003, section 3: density (eq. 3), pressure (eq. 12), and the
//! pressure (eq. 10), viscosity (eq. 14) and colour-field surface-tension (eqs. 15-19) forces.
//!
//! Forces are computed as accelerations `a_i = f_i / ρ_i` (eq. 9) by gathering over each
//! particle's neighbours, so each particle's sum is independent of thread count and order of
//! the other sums. The symmetrised pair terms are equal and opposite when multiplied by the
//! masses (momentum is conserved to round-off).
//!
//! The force pass is compiled once per combination of models (const generics), so a model that
//! is off costs nothing inside the neighbour loop.

use super::boundary::{BoxContainer, WallTerms};
use super::grid::NeighbourGrid;
use super::kernel::Kernels;
use super::params::{FluidParams, TensionModel};
use super::particles::ParticleSet;
use super::pass::{FluidNeighbour, MIN_LEN, PassScratch, add_each, fill};
use super::pressure::eos;
use super::rigid::{BODY_PRESSURE_FACTOR, BoundarySet};
use super::tension::{AkinciTerms, akinci_coefficient, akinci_tension_pass};
use glam::{Vec3, Vec3A, Vec4};
use rayon::prelude::*;

/// Density `ρ_i = Σ_j m W_poly6(x_i − x_j)` with the self term (eq. 3) plus the walls' share
/// `ρ0 D` (see [`BoxContainer::wall_terms`]), then the pressure of the state equation
/// ([`eos::force_pressure`]: `p_i = k (ρ_i − ρ0)`, eq. 12, for Müller's method), clamped at
/// zero if the parameters say so. The wall terms
/// and the packed neighbour data (x, p/ρ), (v, 1/ρ) go into `scratch` for [`force_pass`].
/// The particles of `others` (other fluids of the same world) count in the density too, and
/// the boundary samples of `bodies` add their share to the wall terms ([`super::rigid`]).
// Nine distinct borrows of the fluid, its solver and the world; a struct would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn density_pass(
    particles: &mut ParticleSet,
    grid: &NeighbourGrid,
    kernels: &Kernels,
    mass: f32,
    params: &FluidParams,
    container: &BoxContainer,
    bodies: &mut BoundarySet,
    others: &[FluidNeighbour],
    scratch: &mut PassScratch,
) {
    let parallel = params.parallel;
    let position = grid.aligned_positions();
    let self_term = kernels.poly6(0.0);
    let rho0 = params.rest_density;
    let n = particles.len();
    scratch.walls.resize(n, WallTerms::default());
    bodies.fill_wall_terms(position, container, kernels, &mut scratch.walls, parallel);
    let walls = &scratch.walls;
    fill(parallel, &mut particles.density, |i| {
        let xi = position[i];
        let sum: f32 = grid
            .neighbours(i)
            .iter()
            .map(|&j| kernels.poly6_inside((xi - position[j as usize]).length_squared()))
            .sum();
        let own = mass * (self_term + sum) + rho0 * walls[i].density_fraction;
        // Other fluids in the same world count in the density like this fluid's own
        // particles (eq. 3 summed over all particles), with the pair's kernel.
        others.iter().fold(own, |rho, o| {
            let k = o.pair_kernels(kernels);
            let mut sum = 0.0;
            o.grid
                .for_each_within(xi.into(), k.h, |_, r2| sum += k.poly6_inside(r2));
            rho + o.mass * sum
        })
    });
    // The pressure the force pass applies (eq. 12 for Müller's method, Tait's for Tait's;
    // twice the physical pressure, see `pressure::eos`); 0 for the implicit methods.
    let density = &particles.density;
    fill(parallel, &mut particles.pressure, |i| {
        eos::force_pressure(params, density[i])
    });
    let (pressure, velocity) = (&particles.pressure, &particles.velocity);
    scratch.position_pw.resize(n, Vec4::ZERO);
    scratch.velocity_w.resize(n, Vec4::ZERO);
    fill(parallel, &mut scratch.position_pw, |i| {
        position[i].extend(pressure[i] / density[i])
    });
    fill(parallel, &mut scratch.velocity_w, |i| {
        velocity[i].extend(density[i].recip())
    });
}

/// Pressure and viscosity accelerations from the particles of other fluids (eqs. 10 and 14
/// summed over their particles with the pair's kernel), added to this fluid's accelerations.
/// `scratch` holds this fluid's packed data from [`density_pass`].
pub fn coupling_force_pass(
    particles: &mut ParticleSet,
    kernels: &Kernels,
    params: &FluidParams,
    others: &[FluidNeighbour],
    scratch: &PassScratch,
) {
    let m = params.models;
    let pressure_on = m.pressure && !params.method.is_implicit();
    if others.is_empty() || !(pressure_on || m.viscosity) {
        return;
    }
    let (position_pw, velocity_w) = (&scratch.position_pw, &scratch.velocity_w);
    let ParticleSet {
        pressure,
        acceleration,
        ..
    } = particles;
    let pressure = &*pressure;
    let per_particle = |i: usize| -> Vec3 {
        let xi = Vec3A::from_vec4(position_pw[i]);
        let vi = Vec3A::from_vec4(velocity_w[i]);
        let (p_i, inv_rho_i) = (pressure[i], velocity_w[i].w);
        let mut a = Vec3A::ZERO;
        for o in others {
            let k = o.pair_kernels(kernels);
            let mu = 0.5 * (params.viscosity + o.viscosity);
            let coincident2 = (1e-6 * k.h) * (1e-6 * k.h);
            let (mut sum_p, mut sum_v) = (Vec3A::ZERO, Vec3A::ZERO);
            o.grid.for_each_within(xi.into(), k.h, |j, r2| {
                let (xj, vj) = (o.passes.position_pw[j], o.passes.velocity_w[j]);
                let d = r2.sqrt();
                if pressure_on && r2 > coincident2 {
                    // Eq. 10 across fluids: −m_j/(2ρ_i) (p_i + p_j)/ρ_j ∇W_spiky.
                    let r = xi - Vec3A::from_vec4(xj);
                    sum_p += r * (d.recip() * k.spiky_grad_magnitude(d) * (p_i * vj.w + xj.w));
                }
                if m.viscosity {
                    // Eq. 14 across fluids: μ m_j/ρ_i (v_j − v_i)/ρ_j ∇²W_visc.
                    sum_v += (Vec3A::from_vec4(vj) - vi) * (k.viscosity_laplacian(d) * vj.w);
                }
            });
            a += sum_p * (-0.5 * inv_rho_i * o.mass) + sum_v * (mu * inv_rho_i * o.mass);
        }
        Vec3::from(a)
    };
    add_each(params.parallel, acceleration, per_particle);
}

/// What the force pass produces for one particle.
#[derive(Clone, Copy, Default)]
struct ForceOut {
    acceleration: Vec3,
    normal: Vec3,
    surface: bool,
}

/// Pressure, viscosity and surface-tension accelerations (and the colour-field normal and
/// surface flag) for every particle, with the models chosen in `params.models` (surface
/// tension as eq. 19, or Akinci et al.'s cohesion in the pair loop and their curvature term
/// after it, per `params.tension_model`); `scratch`
/// comes from [`density_pass`] on the same positions. Gravity and
/// external fields are added by the integrator.
pub fn force_pass(
    particles: &mut ParticleSet,
    grid: &NeighbourGrid,
    kernels: &Kernels,
    mass: f32,
    params: &FluidParams,
    scratch: &PassScratch,
) {
    let input = ForceInput {
        grid,
        kernels,
        mass,
        params,
        walls: &scratch.walls,
        position_pw: &scratch.position_pw,
        velocity_w: &scratch.velocity_w,
    };
    let m = params.models;
    // Implicit methods solve for the pressure after this pass (`pressure::dfsph`).
    let pressure = m.pressure && !params.method.is_implicit();
    // Akinci et al.'s cohesion (`super::tension`) rides along in this pass's pair loop; their
    // curvature term, which needs every particle's normal first, runs after it.
    let cohesion = m.surface_tension && params.tension_model == TensionModel::Akinci2013;
    let pass = match (pressure, m.viscosity, m.needs_colour_field(), cohesion) {
        (true, true, true, true) => force_pass_with::<true, true, true, true>,
        (true, true, true, false) => force_pass_with::<true, true, true, false>,
        (true, true, false, _) => force_pass_with::<true, true, false, false>,
        (true, false, true, true) => force_pass_with::<true, false, true, true>,
        (true, false, true, false) => force_pass_with::<true, false, true, false>,
        (true, false, false, _) => force_pass_with::<true, false, false, false>,
        (false, true, true, true) => force_pass_with::<false, true, true, true>,
        (false, true, true, false) => force_pass_with::<false, true, true, false>,
        (false, true, false, _) => force_pass_with::<false, true, false, false>,
        (false, false, true, true) => force_pass_with::<false, false, true, true>,
        (false, false, true, false) => force_pass_with::<false, false, true, false>,
        (false, false, false, _) => return,
    };
    pass(particles, &input);
    if cohesion {
        // Akinci's curvature term, now that every particle's normal is known.
        akinci_tension_pass(
            particles,
            grid,
            kernels,
            mass,
            params,
            scratch,
            AkinciTerms::Curvature,
        );
    }
}

/// The read-only inputs of the force pass.
struct ForceInput<'a> {
    grid: &'a NeighbourGrid,
    kernels: &'a Kernels,
    mass: f32,
    params: &'a FluidParams,
    walls: &'a [WallTerms],
    position_pw: &'a [Vec4],
    velocity_w: &'a [Vec4],
}

fn force_pass_with<
    const PRESSURE: bool,
    const VISCOSITY: bool,
    const COLOUR: bool,
    const COHESION: bool,
>(
    particles: &mut ParticleSet,
    input: &ForceInput,
) {
    let ForceInput {
        grid,
        kernels,
        mass,
        params,
        walls,
        position_pw,
        velocity_w,
    } = *input;
    let ParticleSet {
        pressure,
        acceleration,
        normal,
        surface,
        ..
    } = particles;
    let pressure = &*pressure;
    let mu = params.viscosity;
    let rho0 = params.rest_density;
    let sigma = params.surface_tension;
    // Akinci et al.'s pair forces replace eq. 19 (`super::tension`); the colour field stays.
    let apply_tension =
        params.models.surface_tension && params.tension_model == TensionModel::Muller2003;
    let cohesion_factor = akinci_coefficient(sigma, rho0, kernels.h) * mass;
    let two_rho0 = 2.0 * rho0;
    let threshold2 = params.surface_threshold * params.surface_threshold;
    // Below this distance two particles count as coincident (see below).
    let coincident2 = (1e-6 * kernels.h) * (1e-6 * kernels.h);
    let colour_self_laplacian = kernels.poly6_laplacian(0.0);

    let per_particle = |i: usize| -> ForceOut {
        let xi = Vec3A::from_vec4(position_pw[i]);
        let vi = Vec3A::from_vec4(velocity_w[i]);
        let p_i = pressure[i];
        // The sums below carry 1/ρ_j per pair; the common factors m/ρ_i are applied once after.
        let mut sum_pressure = Vec3A::ZERO;
        let mut sum_viscosity = Vec3A::ZERO;
        let mut n = Vec3A::ZERO;
        let mut lap = 0.0_f32;
        let mut sum_cohesion = Vec3A::ZERO;
        let w_i = velocity_w[i].w;
        for &j in grid.neighbours(i) {
            let j = j as usize;
            let (xj, vj) = (position_pw[j], velocity_w[j]);
            let r = xi - Vec3A::from_vec4(xj);
            let r2 = r.length_squared();
            let w_j = vj.w;
            if PRESSURE || VISCOSITY || COHESION {
                let d = r2.sqrt();
                if COHESION && r2 > coincident2 && d < kernels.h {
                    // Akinci et al. 2013, eq. 1 with K_ij = 2ρ0/(ρ_i + ρ_j) = 2ρ0 w_i w_j /
                    // (w_i + w_j) from the packed w = 1/ρ: Σ_j K_ij C(|r|) r/|r| here (one
                    // division), times −γ m after the loop (`super::tension`, whose
                    // reference pass this matches).
                    let c = kernels.cohesion_inside(d);
                    sum_cohesion += r * (two_rho0 * w_i * w_j * c / ((w_i + w_j) * d));
                }
                if PRESSURE {
                    // Eq. 10 with the spiky gradient (eq. 21), as acceleration:
                    // a_i = −m/(2ρ_i) Σ_j (p_i + p_j)/ρ_j ∇W_spiky(x_i − x_j),
                    // with p_j/ρ_j packed beside x_j. Coincident particles get a direction
                    // from their index order instead of r/|r| (undefined): still
                    // antisymmetric, and they separate.
                    let dir = if r2 > coincident2 {
                        r * d.recip()
                    } else if i < j {
                        Vec3A::Y
                    } else {
                        -Vec3A::Y
                    };
                    sum_pressure += dir * (kernels.spiky_grad_magnitude(d) * (p_i * w_j + xj.w));
                }
                if VISCOSITY {
                    // Eq. 14 with the viscosity Laplacian (eq. 22), as acceleration:
                    // a_i = μ m/ρ_i Σ_j (v_j − v_i)/ρ_j ∇²W_visc(|x_i − x_j|).
                    sum_viscosity +=
                        (Vec3A::from_vec4(vj) - vi) * (kernels.viscosity_laplacian(d) * w_j);
                }
            }
            if COLOUR {
                // Eqs. 15-16: n = ∇c_S = Σ m/ρ_j ∇W_poly6, and ∇²c_S for the curvature.
                n += r * (kernels.poly6_grad_factor(r2) * w_j);
                lap += kernels.poly6_laplacian(r2) * w_j;
            }
        }
        let inv_rho_i = velocity_w[i].w;
        let a_pressure = Vec3::from(sum_pressure * (-0.5 * inv_rho_i));
        let a_viscosity = Vec3::from(sum_viscosity * inv_rho_i);
        let mut n = Vec3::from(n);
        let mut a = Vec3::ZERO;
        let wall = &walls[i];
        if PRESSURE {
            a += a_pressure * mass;
            // The walls' share ρ0 D of the density stores internal energy like any other; the
            // force that conserves it is −(p_i ρ0 / ρ_i²) ∇D, halved as eq. 10 halves the
            // pressure gradient (Σ_j m (p_i + p_j)/(2ρ_j) ∇W ≈ ½ ∇p in the bulk). The mirrored
            // form (p_i/ρ_i) ∫∇W_spiky is 2.4× stronger and pumps energy: a resting tank never
            // settles with it (see boundary.rs). Free bodies' share is pushed harder,
            // BODY_PRESSURE_FACTOR instead of ½ (see there). Zero away from the walls.
            a -= (wall.density_gradient * 0.5
                + wall.free_body_gradient * (BODY_PRESSURE_FACTOR - 0.5))
                * (p_i * rho0 * inv_rho_i * inv_rho_i);
        }
        if VISCOSITY {
            a += a_viscosity * (mu * mass);
            // Rigid-body samples as fluid particles of volume V_b moving with their body
            // (eq. 14 with m_j/ρ_j = V_b): μ/ρ_i Σ_b V_b (v_b − v_i) ∇²W_visc. Zero elsewhere.
            a += (wall.viscous_velocity - Vec3::from(vi) * wall.viscous_weight) * (mu * inv_rho_i);
        }
        if COHESION {
            a -= Vec3::from(sum_cohesion) * cohesion_factor;
        }
        let mut out = ForceOut::default();
        if COLOUR {
            n *= mass;
            // c_S of the walls is D itself (m/ρ → dV, ρ → ρ0).
            n += wall.density_gradient;
            lap = (lap + colour_self_laplacian * inv_rho_i) * mass + wall.density_laplacian;
            let n2 = n.length_squared();
            // Section 4: surface particles are those with |n| > l; the tension acts only there.
            out.surface = n2 > threshold2;
            if apply_tension && out.surface {
                // Eq. 19: f = −σ ∇²c_S n/|n|, as acceleration f/ρ_i.
                a -= n * (sigma * lap * inv_rho_i / n2.sqrt());
            }
            out.normal = n;
        }
        out.acceleration = a;
        out
    };

    if params.parallel {
        acceleration
            .par_iter_mut()
            .zip(normal.par_iter_mut())
            .zip(surface.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(|(i, ((a, n), s))| store::<COLOUR>(per_particle(i), a, n, s));
    } else {
        for (i, ((a, n), s)) in acceleration
            .iter_mut()
            .zip(normal.iter_mut())
            .zip(surface.iter_mut())
            .enumerate()
        {
            store::<COLOUR>(per_particle(i), a, n, s);
        }
    }
}

#[inline(always)]
fn store<const COLOUR: bool>(o: ForceOut, a: &mut Vec3, n: &mut Vec3, s: &mut bool) {
    *a = o.acceleration;
    if COLOUR {
        *n = o.normal;
        *s = o.surface;
    }
}
