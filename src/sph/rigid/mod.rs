//! Rigid bodies as boundaries of the fluid, with forces both ways: boundary particles sampled
//! on each collider's surface (Akinci, Ihmsen, Akinci, Solenthaler & Teschner 2012,
//! "Versatile rigid-fluid coupling for incompressible SPH", ACM TOG 31(4), section 3).
//!
//! Why boundary particles: they give a smooth density and pressure at any surface (curved,
//! moving, thin), they act on the fluid through the same sums as fluid particles, and the
//! force on each sample is exactly the opposite of what the particles receive, so momentum
//! goes both ways and buoyancy, drag and splashes come out of it with no separate formula.
//! The paper's push-out-and-reflect (Müller et al. 2003, section 3.4) stays as a safety net
//! (`BoundarySet::resolve`) for the rare particle that still gets inside.
//!
//! Each sample `b` has a volume `V_b = γ / Σ_k W_poly6(x_b − x_k)` over the samples `k` of its
//! body (Akinci eq. 4: a dense patch of samples weighs as much as a sparse one). A fluid
//! particle `i` then gets, as from the box walls (see [`super::boundary`]):
//! - density `ρ0 D_i` with `D_i = Σ_b V_b W_poly6(x_i − x_b)` (Akinci eqs. 5-6),
//! - the pressure force of that share, `−c m (p_i ρ0 / ρ_i²) ∇D_i`: `c = ½` for fixed and
//!   driven colliders, as for the box walls (eq. 10 of Müller et al. with the wall's pressure
//!   0: (p_i + 0)/2), and `c =` [`BODY_PRESSURE_FACTOR`] `= ¾` for free bodies (a sample's
//!   pressure half the particle's, (p_i + p_i/2)/2; see there why),
//! - viscosity `μ m/ρ_i Σ_b V_b (v_b − v_i) ∇²W_visc` (eq. 14 with the sample as a fluid
//!   particle of volume `V_b` moving with the body: no-slip friction and drag),
//! - the walls' part of the colour field (a particle touching a body is not a surface one).
//!
//! `γ` (Akinci's is 1) scales a flat sampled wall to the continuum wall of the box
//! container at the first fluid layer, half a spacing `s` out:
//! `γ = Φ(s/2) / (Ψ(s/2) / Ψ(0))` with `Φ`, `Ψ` the half-space and plane integrals of poly6
//! ([`Kernels::poly6_half_space`](crate::sph::Kernels::poly6_half_space),
//! [`Kernels::poly6_plane`](crate::sph::Kernels::poly6_plane)): a flat sampled wall has
//! `D(d) ≈ γ Ψ(d)/Ψ(0)`. With `γ = 1` the wall's share at the first layer is 3.6× the
//! continuum's (h = 2s) and the fluid keeps a gap of about a spacing from every body, which
//! inflates the displaced volume (a floating cube rides high).
//!
//! **Solid maps** (Koschier & Bender 2017; Bender et al. 2019): a free curved body (ball,
//! capsule, cylinder) gives the fluid `D = ∫_body W_poly6(x − y) dy` and its derivatives
//! instead of its samples' sums, tabulated once on a grid in its frame
//! ([`map::BoundaryMap::solid`]), with the walls' pressure factor ½
//! ([`SOLID_PRESSURE_FACTOR`]). On one sample layer `∇D` has no normal component at the layer,
//! so the first water layer sits on the safety net and a curved body loses effective volume
//! under load (balls 5-13 % off Archimedes); the solid's `∇D` keeps pushing inside the face, as
//! the box walls' does. Flat faces keep their samples' sums, whose layer is calibrated there
//! (γ, [`BODY_PRESSURE_FACTOR`]): boxes float closer to Archimedes on samples than on the
//! solid, whose rounded `D` at the edges widens a small box's bottom, and a mesh's map would
//! take every ray through every triangle; so does every body of a DFSPH fluid with the poly6
//! pair gradient (its pairs come out no closer on the solid, and restless; they take their
//! samples' sums, tabulated below), while with the spiky gradient, as the other three solvers'
//! pairs, DFSPH's balls and capsules float close to Archimedes on the solid (docs/physics.md,
//! "Buoyancy: floating pairs against Archimedes").
//!
//! **Tabulated samples** (the same density map, of the samples' own sums): a free body that
//! does not give its solid (a box, a mesh, every body of a DFSPH fluid with the poly6
//! gradient) and a still driven collider give the fluid their samples' terms tabulated on a
//! grid in their frame ([`collider::RigidBoundary::map`]) instead of gathering their samples
//! at each particle: one lookup a particle for the ~27 cells of samples, the same terms
//! within the map's interpolation (a free box's force within 1 %), and the free body's
//! reaction gathered per particle as the solid's (what it costs: `tidepool bench colliders`,
//! docs/performance.md). Small bodies' maps take nodes h/12 apart
//! ([`map::FINE_NODES_PER_H`]); a body's map is built on its first step and shared by the
//! bodies of its shape. [`set::BoundarySet::sampled_free_bodies`] keeps the samples (the reference).
//!
//! **Still meshes on the walls' continuum** (a glass, a fixed container or obstacle of
//! triangles, [`collider::RigidBoundary::wall_map`]): the samples' map plus, at each node,
//! the difference between the half-space behind the nearest face (the box walls' `Φ(s)` of
//! the signed distance `s`) and a flat sheet of samples there (`γ Ψ(|s|)/Ψ(0)`), so that a
//! flat face gives the box walls' terms in front of it and behind it, and where two walls
//! meet the samples still count the other ([`map::BoundaryMap::continuum`]). On their own
//! layer the samples give half the continuum's `D` and no push, so the water resting on a
//! glass lay on the safety net (a fifth of `bench colliders`' glass put back each step,
//! 1.2 % now), and by their model their second layer gets 80 % more of the wall than the
//! continuum gives.
//! Free meshes keep their samples' sums, on which their floating is calibrated.
//!
//! One file a concern: [`shape`] (collider shapes, their checks, inside tests, chords and
//! penetration), [`sampling`] (boundary samples on a shape's surface), [`mesh`] (the signed
//! closest-point query of triangle meshes), [`collider`] (one collider's samples and volumes
//! for one fluid), [`map`] (a collider's terms tabulated on a grid), [`set`] (the
//! bodies a fluid sees in a step, their terms and forces),
//! [`body`] (a body's motion, the force on it and the one integrator of free bodies) and
//! [`contact`] (the contact clamps of a body's predicted motion at walls and fixed colliders).

pub mod body;
pub mod collider;
pub mod contact;
pub mod map;
pub mod mesh;
pub mod sampling;
pub mod set;
pub mod shape;

pub use body::{BodyForce, BodyMotion, FreeBody, MassProperties};
pub use collider::RigidBoundary;
pub use map::BoundaryMap;
pub use mesh::MeshQuery;
pub use set::BoundarySet;
pub use shape::{Shape, ShapeError};

/// The factor `c` of a free body's boundary pressure force `−c m (p_i ρ0/ρ_i²) ∇D_i` on a
/// particle (and its opposite on the samples), against the walls' ½: in eq. 10's pair average
/// `(p_i + p_b)/2` a sample's pressure is taken as half the particle's. Measured, not derived
/// (docs/journal/2026-12-13-benchmarks.md, "Buoyancy"): with the walls' ½ the particles that
/// cross into a body each step carry a quarter to a half of a floating body's weight through
/// the safety net, whose share does not grow with the draft as ρ0 g A does, and the 0.25/0.75
/// ρ0 pairs of the buoyancy study float 11-19 % off Archimedes at 2.5 spacings; at ¾ they are
/// within 0.4-7.4 % under every solver. 1.0 (the mirrored pressure) overshoots (−13 % for
/// cubes), and the same factor on the box walls keeps a resting tank restless (rms velocities
/// of a floating pair 10-100 mm/s), so fixed colliders keep ½.
pub const BODY_PRESSURE_FACTOR: f32 = 0.75;

/// The factor `c` of a free body's pressure force where the body gives the fluid its solid
/// ([`RigidBoundary::solid_map`]): the walls' ½. The solid's `D` is the kernel's integral over
/// the body, as the box walls' is over the half-space, so it takes the walls' pair average too;
/// measured (docs/journal/2026-12-13-benchmarks.md, "Buoyancy: solid maps"): the ball and
/// capsule pairs of the buoyancy study under Müller's, Tait's and PBF's methods float within
/// 0.5-3.3 % of Archimedes at 2.5 and 5 spacings with it (DFSPH's with the spiky gradient
/// 0.5-1.8 %), and ¾ on the solid made the Δz of DFSPH's ball pairs (poly6 gradient) 5-8 % too
/// small and 1.0 15 %.
pub const SOLID_PRESSURE_FACTOR: f32 = 0.5;

/// What the implicit solvers add to a particle's boundary gradient `B_i` for the push `κ_i P_i`
/// (DFSPH) or `λ_i P_i` (PBF): `(2c − 1) ρ0 ∇D_i^free`, since their `κ_i B_i` alone is eq.
/// 10's `(p_i + 0)/2` of the walls and `c` is [`BODY_PRESSURE_FACTOR`].
#[inline]
pub(crate) fn free_body_push(terms: &crate::sph::boundary::WallTerms, rho0: f32) -> glam::Vec3A {
    glam::Vec3A::from(terms.free_body_gradient) * (rho0 * (2.0 * BODY_PRESSURE_FACTOR - 1.0))
}

/// The most boundary samples one body may have: more is refused (a finer spacing than the
/// body's size warrants would exhaust memory).
pub const MAX_SAMPLES_PER_BODY: usize = 4_000_000;

/// Boundary samples per fluid spacing along a surface (sample spacing = fluid spacing / 2):
/// on a flat wall the density share then varies by under 1 % from point to point.
pub const SAMPLES_PER_SPACING: f32 = 2.0;
