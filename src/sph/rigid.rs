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
//! - the pressure force that conserves that energy, `−½ m (p_i ρ0 / ρ_i²) ∇D_i` (the ½ as in
//!   eq. 10 of Müller et al.),
//! - viscosity `μ m/ρ_i Σ_b V_b (v_b − v_i) ∇²W_visc` (eq. 14 with the sample as a fluid
//!   particle of volume `V_b` moving with the body: no-slip friction and drag),
//! - the walls' part of the colour field (a particle touching a body is not a surface one).
//!
//! `γ` (Akinci's is 1) scales a flat sampled wall to the continuum wall of the box
//! container at the first fluid layer, half a spacing `s` out:
//! `γ = Φ(s/2) / (Ψ(s/2) / Ψ(0))` with `Φ`, `Ψ` the half-space and plane integrals of poly6
//! ([`Kernels::poly6_half_space`], [`Kernels::poly6_plane`]): a flat sampled wall has
//! `D(d) ≈ γ Ψ(d)/Ψ(0)`. With `γ = 1` the wall's share at the first layer is 3.6× the
//! continuum's (h = 2s) and the fluid keeps a gap of about a spacing from every body, which
//! inflates the displaced volume (a floating cube rides high).

use super::kernel::Kernels;
use super::params::FluidParams;
use glam::{Quat, Vec3, Vec3A, Vec4};
use std::collections::HashMap;
use std::fmt;
use std::sync::Arc;

use super::boundary::{BoxContainer, WallTerms};
use super::grid::NeighbourGrid;
use rayon::prelude::*;

/// The most boundary samples one body may have: more is refused (a finer spacing than the
/// body's size warrants would exhaust memory).
pub const MAX_SAMPLES_PER_BODY: usize = 4_000_000;

/// Boundary samples per fluid spacing along a surface (sample spacing = fluid spacing / 2):
/// on a flat wall the density share then varies by under 1 % from point to point.
pub const SAMPLES_PER_SPACING: f32 = 2.0;

/// A collider shape, in its local frame (centre at the origin, y the axis of capsules and
/// cylinders, as rapier's `capsule_y` and `cylinder`).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A sphere.
    Ball {
        /// Radius in metres.
        radius: f32,
    },
    /// A box.
    Cuboid {
        /// Half the size along each axis, in metres.
        half_extents: Vec3,
    },
    /// A cylinder with hemispherical caps along y.
    Capsule {
        /// Half the length of the cylindrical part, in metres.
        half_height: f32,
        /// Radius in metres.
        radius: f32,
    },
    /// A cylinder along y.
    Cylinder {
        /// Half the height, in metres.
        half_height: f32,
        /// Radius in metres.
        radius: f32,
    },
    /// A triangle mesh (also convex hulls, as their triangles). Triangles wound
    /// counter-clockwise seen from outside (outward normals), as rapier expects. A container
    /// such as a glass is a closed mesh of its walls.
    TriMesh {
        /// Vertex positions in metres.
        vertices: Vec<Vec3>,
        /// Vertex indices of each triangle.
        triangles: Vec<[u32; 3]>,
    },
}

/// An invalid shape, or one that would need too many samples.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeError(pub String);

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid boundary shape: {}", self.0)
    }
}

impl std::error::Error for ShapeError {}

fn positive(name: &str, v: f32) -> Result<(), ShapeError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ShapeError(format!(
            "{name} must be positive and finite, got {v}"
        )))
    }
}

impl Shape {
    /// Checks sizes and mesh indices.
    pub fn validate(&self) -> Result<(), ShapeError> {
        match self {
            Shape::Ball { radius } => positive("radius", *radius),
            Shape::Cuboid { half_extents: h } => {
                positive("half extent x", h.x)?;
                positive("half extent y", h.y)?;
                positive("half extent z", h.z)
            }
            Shape::Capsule {
                half_height,
                radius,
            } => {
                positive("radius", *radius)?;
                if half_height.is_finite() && *half_height >= 0.0 {
                    Ok(())
                } else {
                    Err(ShapeError(format!(
                        "half height must be non-negative and finite, got {half_height}"
                    )))
                }
            }
            Shape::Cylinder {
                half_height,
                radius,
            } => {
                positive("radius", *radius)?;
                positive("half height", *half_height)
            }
            Shape::TriMesh {
                vertices,
                triangles,
            } => {
                if triangles.is_empty() {
                    return Err(ShapeError("the mesh has no triangles".into()));
                }
                if let Some((i, v)) = vertices.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(ShapeError(format!("vertex {i} is not finite: {v}")));
                }
                let n = vertices.len();
                if let Some((t, tri)) = triangles
                    .iter()
                    .enumerate()
                    .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
                {
                    return Err(ShapeError(format!(
                        "triangle {t} refers to vertex {tri:?}, the mesh has {n} vertices"
                    )));
                }
                Ok(())
            }
        }
    }

    /// Surface area in m².
    pub fn area(&self) -> f32 {
        use std::f32::consts::PI;
        match self {
            Shape::Ball { radius: r } => 4.0 * PI * r * r,
            Shape::Cuboid { half_extents: h } => 8.0 * (h.x * h.y + h.y * h.z + h.z * h.x),
            Shape::Capsule {
                half_height,
                radius: r,
            } => 4.0 * PI * r * r + 4.0 * PI * r * half_height,
            Shape::Cylinder {
                half_height,
                radius: r,
            } => 2.0 * PI * r * r + 4.0 * PI * r * half_height,
            Shape::TriMesh {
                vertices,
                triangles,
            } => triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| vertices[i as usize]);
                    0.5 * (b - a).cross(c - a).length()
                })
                .sum(),
        }
    }

    /// Samples on the surface about `spacing` apart, with outward unit normals.
    pub fn sample(&self, spacing: f32) -> Result<(Vec<Vec3>, Vec<Vec3>), ShapeError> {
        self.validate()?;
        positive("sample spacing", spacing)?;
        let estimate = (self.area() / (spacing * spacing)) as f64 * 1.5;
        if estimate.is_nan() || estimate >= MAX_SAMPLES_PER_BODY as f64 {
            return Err(ShapeError(format!(
                "about {estimate:.0} boundary samples at spacing {spacing} m, at most \
                 {MAX_SAMPLES_PER_BODY} per body (a larger fluid spacing or a smaller body)"
            )));
        }
        let mut out = Samples::default();
        match self {
            Shape::Ball { radius } => sphere(&mut out, *radius, spacing, Vec3::ZERO, 0.0),
            Shape::Cuboid { half_extents } => cuboid(&mut out, *half_extents, spacing),
            Shape::Capsule {
                half_height,
                radius,
            } => {
                // The end rings would double the hemispheres' equators: the side goes between.
                side(&mut out, *half_height, *radius, spacing, false);
                sphere(&mut out, *radius, spacing, Vec3::Y * *half_height, 1.0);
                sphere(&mut out, *radius, spacing, -Vec3::Y * *half_height, -1.0);
            }
            Shape::Cylinder {
                half_height,
                radius,
            } => {
                side(&mut out, *half_height, *radius, spacing, true);
                for sign in [-1.0, 1.0] {
                    disc(&mut out, *half_height * sign, *radius, spacing, sign);
                }
            }
            Shape::TriMesh {
                vertices,
                triangles,
            } => trimesh(&mut out, vertices, triangles, spacing),
        }
        Ok((out.points, out.normals))
    }

    /// A drinking glass centred at the origin: outer `radius`, `height` along y, walls and base
    /// `wall` thick, open at the top; a closed triangle mesh of its material with `segments`
    /// around (normals pointing out of the material: into the air and into the cavity).
    pub fn glass(radius: f32, height: f32, wall: f32, segments: u32) -> Result<Self, ShapeError> {
        positive("radius", radius)?;
        positive("height", height)?;
        positive("wall", wall)?;
        if wall >= radius || wall >= height {
            return Err(ShapeError(format!(
                "the wall ({wall} m) must be thinner than the radius ({radius} m) and the height \
                 ({height} m)"
            )));
        }
        let n = segments.max(8);
        let (y0, y1, inner) = (-0.5 * height, 0.5 * height, radius - wall);
        // Profile rings, in order around the material: outer bottom, outer top (rim), inner
        // top, inner bottom (the floor of the cavity).
        let rings = [(radius, y0), (radius, y1), (inner, y1), (inner, y0 + wall)];
        let mut vertices = Vec::new();
        for (r, y) in rings {
            for j in 0..n {
                let phi = std::f32::consts::TAU * j as f32 / n as f32;
                vertices.push(Vec3::new(r * phi.cos(), y, r * phi.sin()));
            }
        }
        let (bottom, floor) = (4 * n, 4 * n + 1);
        vertices.push(Vec3::new(0.0, y0, 0.0));
        vertices.push(Vec3::new(0.0, y0 + wall, 0.0));
        let mut triangles = Vec::new();
        let at = |ring: u32, j: u32| ring * n + j % n;
        for ring in 0..3 {
            for j in 0..n {
                let (a0, a1, b0, b1) = (
                    at(ring, j),
                    at(ring, j + 1),
                    at(ring + 1, j),
                    at(ring + 1, j + 1),
                );
                triangles.push([a0, b0, b1]);
                triangles.push([a0, b1, a1]);
            }
        }
        for j in 0..n {
            triangles.push([bottom, at(0, j), at(0, j + 1)]);
            triangles.push([floor, at(3, j + 1), at(3, j)]);
        }
        Ok(Shape::TriMesh {
            vertices,
            triangles,
        })
    }

    /// A sealed box-shaped tank centred at the origin: a cavity of `inner_half_extents` inside
    /// walls `wall` thick on every side (lid included), as a closed triangle mesh of the walls
    /// (the outer surface facing out, the cavity's facing in).
    pub fn hollow_box(inner_half_extents: Vec3, wall: f32) -> Result<Self, ShapeError> {
        positive("wall", wall)?;
        for (axis, v) in ["x", "y", "z"].iter().zip(inner_half_extents.to_array()) {
            positive(&format!("inner half extent {axis}"), v)?;
        }
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for (h, outward) in [
            (inner_half_extents + Vec3::splat(wall), true),
            (inner_half_extents, false),
        ] {
            let base = vertices.len() as u32;
            for k in 0..8 {
                vertices.push(Vec3::new(
                    if k & 1 == 0 { -h.x } else { h.x },
                    if k & 2 == 0 { -h.y } else { h.y },
                    if k & 4 == 0 { -h.z } else { h.z },
                ));
            }
            // The six faces, wound counter-clockwise seen from outside the box.
            let faces = [
                [0, 4, 6, 2], // −x
                [1, 3, 7, 5], // +x
                [0, 1, 5, 4], // −y
                [2, 6, 7, 3], // +y
                [0, 2, 3, 1], // −z
                [4, 5, 7, 6], // +z
            ];
            for [a, b, c, d] in faces {
                let (a, b, c, d) = (base + a, base + b, base + c, base + d);
                if outward {
                    triangles.push([a, b, c]);
                    triangles.push([a, c, d]);
                } else {
                    triangles.push([a, c, b]);
                    triangles.push([a, d, c]);
                }
            }
        }
        Ok(Shape::TriMesh {
            vertices,
            triangles,
        })
    }

    /// An open box, a boat's hull, centred at the origin: a cavity of `inner_half_extents`
    /// open at the top (y = +inner y), inside walls and a bottom `wall` thick, as a closed
    /// triangle mesh of the walls (outer faces out, cavity faces in, a rim along the top).
    pub fn hull(inner_half_extents: Vec3, wall: f32) -> Result<Self, ShapeError> {
        positive("wall", wall)?;
        for (axis, v) in ["x", "y", "z"].iter().zip(inner_half_extents.to_array()) {
            positive(&format!("inner half extent {axis}"), v)?;
        }
        let top = inner_half_extents.y;
        let mut vertices = Vec::new();
        for (h, bottom) in [
            (inner_half_extents + Vec3::splat(wall), -top - wall),
            (inner_half_extents, -top),
        ] {
            for k in 0..8 {
                vertices.push(Vec3::new(
                    if k & 1 == 0 { -h.x } else { h.x },
                    if k & 2 == 0 { bottom } else { top },
                    if k & 4 == 0 { -h.z } else { h.z },
                ));
            }
        }
        // The faces of each box but the top, counter-clockwise seen from outside the box;
        // the cavity's (vertices 8..16) reversed; the rim's four strips face up.
        let faces = [
            [0, 4, 6, 2], // −x
            [1, 3, 7, 5], // +x
            [0, 1, 5, 4], // −y
            [0, 2, 3, 1], // −z
            [4, 5, 7, 6], // +z
        ];
        let mut quads: Vec<[u32; 4]> = faces.to_vec();
        quads.extend(
            faces
                .iter()
                .map(|&[a, b, c, d]| [a + 8, d + 8, c + 8, b + 8]),
        );
        quads.extend([
            [2, 10, 11, 3],
            [3, 11, 15, 7],
            [7, 15, 14, 6],
            [6, 14, 10, 2],
        ]);
        let triangles = quads
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .collect();
        Ok(Shape::TriMesh {
            vertices,
            triangles,
        })
    }

    /// Whether the local point `p` lies inside the shape's material. Exact for primitives; for
    /// meshes by the parity of a ray's crossings (the mesh must be closed). A slow oracle for
    /// tests and scene building, not for the step.
    pub fn contains(&self, p: Vec3) -> bool {
        match self {
            Shape::TriMesh {
                vertices,
                triangles,
            } => {
                // Three rays in directions no mesh is likely aligned with; a ray through an
                // edge counts it twice, so the majority decides.
                let rays = [
                    Vec3::new(0.3113, 0.8414, 0.4416),
                    Vec3::new(-0.6923, 0.2218, 0.6867),
                    Vec3::new(0.1722, -0.5129, 0.8410),
                ];
                let odd = rays
                    .iter()
                    .filter(|d| crossings(vertices, triangles, p, d.normalize()) % 2 == 1)
                    .count();
                odd >= 2
            }
            shape => shape.penetration(p).is_some(),
        }
    }

    /// If the local point `p` lies inside the shape: the nearest point of the surface and the
    /// outward normal there. `None` outside, and always for meshes (their samples serve, see
    /// `BoundarySet::resolve`).
    pub fn penetration(&self, p: Vec3) -> Option<(Vec3, Vec3)> {
        match self {
            Shape::Ball { radius } => {
                let d = p.length();
                (d < *radius).then(|| {
                    let n = if d > 0.0 { p / d } else { Vec3::Y };
                    (n * *radius, n)
                })
            }
            Shape::Cuboid { half_extents: h } => {
                let depth = *h - p.abs();
                if depth.min_element() <= 0.0 {
                    return None;
                }
                let axis = if depth.x <= depth.y && depth.x <= depth.z {
                    0
                } else if depth.y <= depth.z {
                    1
                } else {
                    2
                };
                let sign = if p[axis] >= 0.0 { 1.0 } else { -1.0 };
                let mut n = Vec3::ZERO;
                n[axis] = sign;
                let mut q = p;
                q[axis] = sign * h[axis];
                Some((q, n))
            }
            Shape::Capsule {
                half_height,
                radius,
            } => {
                let c = Vec3::new(0.0, p.y.clamp(-*half_height, *half_height), 0.0);
                let d = (p - c).length();
                (d < *radius).then(|| {
                    let n = if d > 0.0 { (p - c) / d } else { Vec3::X };
                    (c + n * *radius, n)
                })
            }
            Shape::Cylinder {
                half_height,
                radius,
            } => {
                let rho = (p.x * p.x + p.z * p.z).sqrt();
                let (radial, axial) = (*radius - rho, *half_height - p.y.abs());
                if radial <= 0.0 || axial <= 0.0 {
                    return None;
                }
                if radial < axial {
                    let n = if rho > 0.0 {
                        Vec3::new(p.x / rho, 0.0, p.z / rho)
                    } else {
                        Vec3::X
                    };
                    Some((Vec3::new(n.x * *radius, p.y, n.z * *radius), n))
                } else {
                    let sign = if p.y >= 0.0 { 1.0 } else { -1.0 };
                    Some((Vec3::new(p.x, sign * *half_height, p.z), Vec3::Y * sign))
                }
            }
            Shape::TriMesh { .. } => None,
        }
    }
}

/// How many triangles the ray from `p` along `dir` crosses (Möller & Trumbore 1997).
fn crossings(vertices: &[Vec3], triangles: &[[u32; 3]], p: Vec3, dir: Vec3) -> usize {
    let mut n = 0;
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let (e1, e2) = (b - a, c - a);
        let q = dir.cross(e2);
        let det = e1.dot(q);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / det;
        let s = p - a;
        let u = s.dot(q) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let r = s.cross(e1);
        let v = dir.dot(r) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        if e2.dot(r) * inv > 0.0 {
            n += 1;
        }
    }
    n
}

/// Samples being gathered.
#[derive(Default)]
struct Samples {
    points: Vec<Vec3>,
    normals: Vec<Vec3>,
}

impl Samples {
    fn push(&mut self, p: Vec3, n: Vec3) {
        self.points.push(p);
        self.normals.push(n.normalize_or(Vec3::Y));
    }
}

/// Points on a sphere of `radius` about `centre` (a Fibonacci lattice: even spacing, no
/// poles); with `hemisphere` ±1 only the half with that sign of y.
fn sphere(out: &mut Samples, radius: f32, spacing: f32, centre: Vec3, hemisphere: f32) {
    use std::f32::consts::PI;
    let n = ((4.0 * PI * radius * radius) / (spacing * spacing))
        .ceil()
        .max(12.0) as usize;
    let golden = PI * (3.0 - 5.0_f32.sqrt());
    for k in 0..n {
        let y = 1.0 - 2.0 * (k as f32 + 0.5) / n as f32;
        if hemisphere * y < 0.0 {
            continue;
        }
        let rho = (1.0 - y * y).max(0.0).sqrt();
        let phi = golden * k as f32;
        let dir = Vec3::new(rho * phi.cos(), y, rho * phi.sin());
        out.push(centre + dir * radius, dir);
    }
}

/// The lattice points of a box's surface; edge and corner normals are the mean of the faces'.
fn cuboid(out: &mut Samples, h: Vec3, spacing: f32) {
    let n = (2.0 * h / spacing).ceil().max(Vec3::ONE).as_uvec3();
    for k in 0..=n.z {
        for j in 0..=n.y {
            for i in 0..=n.x {
                let idx = [i, j, k];
                let on_face = (0..3).any(|a| idx[a] == 0 || idx[a] == n[a]);
                if !on_face {
                    continue;
                }
                let mut p = Vec3::ZERO;
                let mut normal = Vec3::ZERO;
                for a in 0..3 {
                    p[a] = -h[a] + 2.0 * h[a] * idx[a] as f32 / n[a] as f32;
                    if idx[a] == 0 {
                        normal[a] = -1.0;
                    } else if idx[a] == n[a] {
                        normal[a] = 1.0;
                    }
                }
                out.push(p, normal);
            }
        }
    }
}

/// Rings on the side of a y cylinder, from −half_height to +half_height; with `rims` the
/// end rings' normals lean towards the caps.
fn side(out: &mut Samples, half_height: f32, radius: f32, spacing: f32, rims: bool) {
    use std::f32::consts::TAU;
    let rings = (2.0 * half_height / spacing).ceil().max(1.0) as u32;
    let per_ring = (TAU * radius / spacing).ceil().max(6.0) as u32;
    let ends = if rims {
        0..=rings
    } else {
        1..=rings.saturating_sub(1)
    };
    for j in ends {
        let y = -half_height + 2.0 * half_height * j as f32 / rings as f32;
        let end = if rims && j == 0 {
            -1.0
        } else if rims && j == rings {
            1.0
        } else {
            0.0
        };
        for k in 0..per_ring {
            // Rings staggered by half a step: an even triangular pattern.
            let phi = TAU * (k as f32 + 0.5 * (j % 2) as f32) / per_ring as f32;
            let radial = Vec3::new(phi.cos(), 0.0, phi.sin());
            out.push(radial * radius + Vec3::Y * y, radial + Vec3::Y * end);
        }
    }
}

/// A cap of a cylinder at height `y`: concentric rings inside the rim (the rim is a side ring).
fn disc(out: &mut Samples, y: f32, radius: f32, spacing: f32, sign: f32) {
    use std::f32::consts::TAU;
    let rings = (radius / spacing).ceil().max(1.0) as u32;
    for k in 0..rings {
        let r = radius * k as f32 / rings as f32;
        let count = (TAU * r / spacing).ceil().max(1.0) as u32;
        for m in 0..count {
            let phi = TAU * (m as f32 + 0.5 * (k % 2) as f32) / count as f32;
            out.push(Vec3::new(r * phi.cos(), y, r * phi.sin()), Vec3::Y * sign);
        }
    }
}

/// Each vertex once, each edge once (evenly divided), and a barycentric grid strictly inside
/// each triangle; vertex and edge samples get the mean normal of their triangles.
fn trimesh(out: &mut Samples, vertices: &[Vec3], triangles: &[[u32; 3]], spacing: f32) {
    let mut vertex_normal: HashMap<u32, Vec3> = HashMap::new();
    let mut edge_normal: HashMap<(u32, u32), Vec3> = HashMap::new();
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        if normal == Vec3::ZERO {
            continue; // degenerate: no area, nothing to sample
        }
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            *vertex_normal.entry(i).or_default() += normal;
            *edge_normal.entry((i.min(j), i.max(j))).or_default() += normal;
        }
        // Interior: the grid spans the two edges at the corner opposite the longest edge.
        let (ab, bc, ca) = ((b - a).length(), (c - b).length(), (a - c).length());
        let (a, b, c) = if bc >= ab && bc >= ca {
            (a, b, c)
        } else if ca >= ab {
            (b, c, a)
        } else {
            (c, a, b)
        };
        // Each edge divided at the spacing on its own: a sliver (a glass's side, one segment
        // wide and its height long) gets a row or none, not the long edge's count squared.
        let divisions = |e: Vec3| (e.length() / spacing).ceil().max(1.0) as u32;
        let (nb, nc) = (divisions(b - a), divisions(c - a));
        for i in 1..nb {
            for j in (1..nc).take_while(|j| i * nc + j * nb < nb * nc) {
                let p = a + (b - a) * (i as f32 / nb as f32) + (c - a) * (j as f32 / nc as f32);
                out.push(p, normal);
            }
        }
    }
    // Sorted, so that the samples do not depend on the hash order.
    let mut vertex_normal: Vec<_> = vertex_normal.into_iter().collect();
    vertex_normal.sort_unstable_by_key(|e| e.0);
    for (i, n) in vertex_normal {
        out.push(vertices[i as usize], n);
    }
    let mut edge_normal: Vec<_> = edge_normal.into_iter().collect();
    edge_normal.sort_unstable_by_key(|e| e.0);
    for ((i, j), n) in edge_normal {
        let (a, b) = (vertices[i as usize], vertices[j as usize]);
        let m = ((b - a).length() / spacing).ceil().max(1.0) as u32;
        for k in 1..m {
            out.push(a + (b - a) * (k as f32 / m as f32), n);
        }
    }
}

/// Exact closest-point queries on a closed triangle mesh, for the safety net: triangles
/// bucketed in a uniform grid, and the angle-weighted pseudo-normals of faces, edges and
/// vertices, whose sign tells inside from outside at any closest feature (Bærentzen & Aanæs
/// 2005, "Signed distance computation using the angle weighted pseudonormal").
#[derive(Clone, Debug, PartialEq)]
pub struct MeshQuery {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    face_normal: Vec<Vec3>,
    edge_normal: HashMap<(u32, u32), Vec3>,
    vertex_normal: Vec<Vec3>,
    cell: f32,
    cells: HashMap<[i32; 3], Vec<u32>>,
}

impl MeshQuery {
    /// The query structure for a mesh; triangles within `cell` of a point are found by one
    /// lookup.
    pub fn new(vertices: &[Vec3], triangles: &[[u32; 3]], cell: f32) -> Self {
        let mut face_normal = Vec::with_capacity(triangles.len());
        let mut edge_normal: HashMap<(u32, u32), Vec3> = HashMap::new();
        let mut vertex_normal = vec![Vec3::ZERO; vertices.len()];
        let mut cells: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
        let key = |p: Vec3| (p / cell).floor().as_ivec3().to_array();
        for (t, tri) in triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| vertices[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            face_normal.push(n);
            for k in 0..3 {
                let (i, j, l) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                *edge_normal.entry((i.min(j), i.max(j))).or_default() += n;
                let (p, q, r) = (
                    vertices[i as usize],
                    vertices[j as usize],
                    vertices[l as usize],
                );
                let angle = (q - p)
                    .normalize_or_zero()
                    .dot((r - p).normalize_or_zero())
                    .clamp(-1.0, 1.0)
                    .acos();
                vertex_normal[i as usize] += n * angle;
            }
            let (lo, hi) = (
                a.min(b).min(c) - Vec3::splat(cell),
                a.max(b).max(c) + Vec3::splat(cell),
            );
            let (lo, hi) = (key(lo), key(hi));
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        cells.entry([x, y, z]).or_default().push(t as u32);
                    }
                }
            }
        }
        Self {
            vertices: vertices.to_vec(),
            triangles: triangles.to_vec(),
            face_normal,
            edge_normal,
            vertex_normal,
            cell,
            cells,
        }
    }

    /// The point of the mesh nearest to `p` among the triangles within the cell size whose
    /// plane `from` is not behind (so that the far side of a thin wall is never chosen), and
    /// the pseudo-normal of its feature; `None` if no triangle qualifies.
    pub fn closest(&self, p: Vec3, from: Vec3) -> Option<(Vec3, Vec3)> {
        let list = self
            .cells
            .get(&(p / self.cell).floor().as_ivec3().to_array())?;
        let tolerance = 1e-4 * self.cell;
        let mut best: Option<(f32, Vec3, Vec3)> = None;
        for &t in list {
            let tri = self.triangles[t as usize];
            let [a, b, c] = tri.map(|i| self.vertices[i as usize]);
            let n = self.face_normal[t as usize];
            if n == Vec3::ZERO || (from - a).dot(n) < -tolerance {
                continue;
            }
            let (q, feature) = closest_on_triangle(p, a, b, c);
            let d2 = (p - q).length_squared();
            if best.is_some_and(|(b2, _, _)| b2 <= d2) {
                continue;
            }
            let pseudo = match feature {
                Feature::Face => n,
                Feature::Edge(k) => {
                    let (i, j) = (tri[k], tri[(k + 1) % 3]);
                    self.edge_normal[&(i.min(j), i.max(j))]
                }
                Feature::Vertex(k) => self.vertex_normal[tri[k] as usize],
            };
            best = Some((d2, q, pseudo.normalize_or(n)));
        }
        best.map(|(_, q, n)| (q, n))
    }
}

/// Where on a triangle the closest point lies.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Feature {
    Face,
    /// Edge k: from vertex k to vertex k + 1.
    Edge(usize),
    Vertex(usize),
}

/// The closest point of triangle abc to p, and its feature (Ericson 2005, "Real-Time
/// Collision Detection", 5.1.5).
fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (a + ab * v + ac * w, Feature::Face)
}

/// One collider's boundary samples in its local frame, with their volumes for one fluid's
/// kernel. Built once per collider and fluid; posed each step with [`BoundarySet::add`].
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBoundary {
    shape: Arc<Shape>,
    /// For meshes: the closest-point structure of the safety net.
    mesh: Option<Arc<MeshQuery>>,
    points: Vec<Vec3>,
    normals: Vec<Vec3>,
    /// `V_b` in m³ (see the module documentation).
    volumes: Vec<f32>,
    spacing: f32,
    /// The fluid smoothing radius the volumes are for, m.
    smoothing_radius: f32,
    /// Bounds of the samples in the local frame.
    local_bounds: (Vec3, Vec3),
}

impl RigidBoundary {
    /// Samples `shape` for a fluid with `params` (sample spacing = fluid spacing /
    /// [`SAMPLES_PER_SPACING`]) and computes the sample volumes for its kernel.
    pub fn new(shape: Shape, params: &FluidParams) -> Result<Self, ShapeError> {
        let spacing = params.spacing / SAMPLES_PER_SPACING;
        let (points, normals) = shape.sample(spacing)?;
        let kernels = Kernels::new(params.smoothing_radius);
        let h = kernels.h;
        let s = params.spacing;
        // γ: a flat sampled wall matches the continuum wall at the first fluid layer (d = s/2).
        let gamma = kernels.poly6_half_space(0.5 * s)
            / (kernels.poly6_plane(0.5 * s) / kernels.poly6_plane(0.0));
        let mut grid = NeighbourGrid::new();
        grid.build_cells(&points, h, true);
        let volumes = points
            .iter()
            .map(|&p| {
                let mut sum = 0.0;
                grid.for_each_within(p, h, |_, r2| sum += kernels.poly6_inside(r2));
                gamma / sum // the sample itself is in the sum: never zero
            })
            .collect();
        let mesh = match &shape {
            Shape::TriMesh {
                vertices,
                triangles,
            } => Some(Arc::new(MeshQuery::new(vertices, triangles, h))),
            _ => None,
        };
        let local_bounds = points.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        Ok(Self {
            shape: Arc::new(shape),
            mesh,
            points,
            normals,
            volumes,
            spacing,
            smoothing_radius: params.smoothing_radius,
            local_bounds,
        })
    }

    /// Whether these samples were made for a fluid with `params`: the same spacing (the
    /// samples') and smoothing radius (their volumes). A fluid whose spacing or h changed
    /// needs new ones.
    pub fn fits(&self, params: &FluidParams) -> bool {
        self.spacing == params.spacing / SAMPLES_PER_SPACING
            && self.smoothing_radius == params.smoothing_radius
    }

    /// The shape.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// If the world point `x` (which was at `from` a moment before) lies inside this body
    /// posed by `motion`: the nearest surface point and the outward normal there. Exact for
    /// primitives; meshes judged from `from`'s side (see [`MeshQuery::closest`]).
    pub fn penetration(&self, motion: &BodyMotion, x: Vec3, from: Vec3) -> Option<(Vec3, Vec3)> {
        let inv = motion.rotation.inverse();
        let local = inv * (x - motion.translation);
        let hit = match (&*self.shape, &self.mesh) {
            (Shape::TriMesh { .. }, Some(mesh)) => {
                let from = inv * (from - motion.translation);
                mesh.closest(local, from)
                    .filter(|(q, n)| (local - *q).dot(*n) < 0.0)
            }
            (Shape::TriMesh { .. }, None) => None,
            (shape, _) => shape.penetration(local),
        };
        hit.map(|(q, n)| {
            (
                motion.translation + motion.rotation * q,
                motion.rotation * n,
            )
        })
    }

    /// The world-space bounds of the samples when posed by `motion`, widened by `pad`.
    pub fn bounds(&self, motion: &BodyMotion, pad: f32) -> (Vec3, Vec3) {
        let (lo, hi) = self.local_bounds;
        let (c, e) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        // The rotated box's extent along each world axis: |R| e.
        let m = glam::Mat3::from_quat(motion.rotation);
        let extent = Vec3::new(
            m.row(0).abs().dot(e),
            m.row(1).abs().dot(e),
            m.row(2).abs().dot(e),
        ) + Vec3::splat(pad);
        let centre = motion.translation + motion.rotation * c;
        (centre - extent, centre + extent)
    }

    /// Sample positions in the local frame.
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// Outward unit normals of the samples in the local frame.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// Sample volumes `V_b` in m³.
    pub fn volumes(&self) -> &[f32] {
        &self.volumes
    }

    /// The sample spacing in metres.
    pub fn spacing(&self) -> f32 {
        self.spacing
    }
}

/// Where a body is and how it moves, for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyMotion {
    /// Position of the collider's frame in metres.
    pub translation: Vec3,
    /// Orientation of the collider's frame.
    pub rotation: Quat,
    /// Velocity of the centre of mass in m/s.
    pub linear_velocity: Vec3,
    /// Angular velocity in rad/s.
    pub angular_velocity: Vec3,
    /// Centre of mass in world coordinates, in metres (torques are about it).
    pub center_of_mass: Vec3,
}

impl BodyMotion {
    /// A body at rest at `translation`, with its centre of mass there.
    pub fn at_rest(translation: Vec3, rotation: Quat) -> Self {
        Self {
            translation,
            rotation,
            linear_velocity: Vec3::ZERO,
            angular_velocity: Vec3::ZERO,
            center_of_mass: translation,
        }
    }

    /// Velocity of the body's material at the world point `p`: v + ω × (p − c).
    #[inline]
    pub fn velocity_at(&self, p: Vec3) -> Vec3 {
        self.linear_velocity + self.angular_velocity.cross(p - self.center_of_mass)
    }
}

/// What the fluid exerts on one body in a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyForce {
    /// Force in newtons.
    pub force: Vec3,
    /// Torque about the body's centre of mass in N·m.
    pub torque: Vec3,
}

/// What the safety net did to one particle: the body, the point, the impulse it received.
type Hit = Option<(u32, Vec3, Vec3)>;

/// One body in a [`BoundarySet`].
#[derive(Clone, Debug)]
struct BodySlot {
    shape: Arc<Shape>,
    mesh: Option<Arc<MeshQuery>>,
    motion: BodyMotion,
    /// Whether the fluid's force on it is gathered.
    react: bool,
    /// Its samples: `start..end` of the set's arrays.
    start: usize,
    end: usize,
    /// Bounds of its samples, and the same widened by the kernel radius.
    lo: Vec3,
    hi: Vec3,
    min: Vec3,
    max: Vec3,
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
    grid: NeighbourGrid,
    /// Radius the grid was built for; 0 when it must be rebuilt.
    grid_h: f32,
    /// Bounds of all samples, widened by h.
    min: Vec3,
    max: Vec3,
    forces: Vec<BodyForce>,
    sample_force: Vec<Vec3>,
    sample_react: Vec<bool>,
    /// Per particle: the body the safety net pushed it out of, where, and the impulse.
    hits: Vec<Hit>,
    /// Particles put back out of a body by the safety net, summed over steps.
    pub resolved: u64,
}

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
        self.forces.clear();
        self.grid_h = 0.0;
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    /// Whether there are no bodies.
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    /// Number of boundary samples of all bodies.
    pub fn sample_count(&self) -> usize {
        self.position.len()
    }

    /// World positions of all samples.
    pub fn positions(&self) -> &[Vec3] {
        &self.position
    }

    /// Adds a body with its boundary posed by `motion`; returns its index (as in
    /// [`BoundarySet::forces`]).
    pub fn add(&mut self, boundary: &RigidBoundary, motion: BodyMotion) -> usize {
        self.add_body(boundary, motion, true)
    }

    /// Adds a body that moves the fluid but that nothing moves (a fixed or kinematic
    /// collider): the fluid's force on it is not computed (its entry in
    /// [`BoundarySet::forces`] stays zero), which saves a pass over its samples.
    pub fn add_driven(&mut self, boundary: &RigidBoundary, motion: BodyMotion) -> usize {
        self.add_body(boundary, motion, false)
    }

    fn add_body(&mut self, boundary: &RigidBoundary, motion: BodyMotion, react: bool) -> usize {
        let start = self.position.len();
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
        }
        self.bodies.push(BodySlot {
            shape: boundary.shape.clone(),
            mesh: boundary.mesh.clone(),
            react,
            motion,
            start,
            end: self.position.len(),
            lo: min,
            hi: max,
            min,
            max,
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

    /// Adds the bodies' share to a particle's wall terms: `D`, `∇D`, `∇²D` of the samples
    /// within h of `p`, and the viscosity sums `Σ V_b v_b ∇²W_visc`, `Σ V_b ∇²W_visc`.
    #[inline]
    pub(crate) fn add_terms(&self, p: Vec3, kernels: &Kernels, terms: &mut WallTerms) {
        if !self.near(p) {
            return;
        }
        let pa = Vec3A::from(p);
        let (mut d, mut grad, mut lap) = (0.0, Vec3A::ZERO, 0.0);
        let (mut vis_v, mut vis_w, mut flux) = (Vec3A::ZERO, 0.0, 0.0);
        let (position, velocity, volume) = (&self.position, &self.velocity, &self.volume);
        self.grid.for_each_within(p, kernels.h, |b, r2| {
            let v_b = volume[b];
            let r = pa - Vec3A::from(position[b]);
            d += v_b * kernels.poly6_inside(r2);
            let g = r * (v_b * kernels.poly6_grad_factor(r2));
            grad += g;
            flux += Vec3A::from(velocity[b]).dot(g);
            lap += v_b * kernels.poly6_laplacian(r2);
            let w = v_b * kernels.viscosity_laplacian(r2.sqrt());
            vis_v += Vec3A::from(velocity[b]) * w;
            vis_w += w;
        });
        terms.density_fraction += d;
        terms.density_gradient += Vec3::from(grad);
        terms.density_laplacian += lap;
        terms.viscous_velocity += Vec3::from(vis_v);
        terms.viscous_weight += vis_w;
        terms.boundary_flux += flux;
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
        let react = &mut self.sample_react;
        react.clear();
        for slot in &self.bodies {
            react.extend(std::iter::repeat_n(slot.react, slot.end - slot.start));
        }
        let react = &*react;
        let per_sample = |b: usize| -> Vec3 {
            if !react[b] {
                return Vec3::ZERO;
            }
            let xb = Vec3A::from(position[b]);
            let vb = Vec3A::from(velocity[b]);
            let mut f = Vec3A::ZERO;
            fluid_grid.for_each_within(position[b], kernels.h, |i, r2| {
                let (xi, vi) = (position_pw[i], velocity_w[i]);
                let r = Vec3A::from_vec4(xi) - xb;
                let inv_rho = vi.w;
                if pressure_on {
                    // Opposite of −½ m (p_i ρ0/ρ_i²) V_b ∇W_poly6(x_i − x_b) on the particle.
                    let p_over_rho2 = xi.w * inv_rho;
                    f += r * (0.5 * rho0 * p_over_rho2 * kernels.poly6_grad_factor(r2));
                }
                if viscosity_on {
                    // Opposite of μ m/ρ_i V_b (v_b − v_i) ∇²W_visc on the particle.
                    let w = kernels.viscosity_laplacian(r2.sqrt());
                    f -= (vb - Vec3A::from_vec4(vi)) * (mu * inv_rho * w);
                }
            });
            Vec3::from(f * (mass * volume[b]))
        };
        super::forces::fill(params.parallel, &mut self.sample_force, per_sample);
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
    }

    /// Zeroes the forces (a step in which the fluid exerted none).
    pub(crate) fn zero_forces(&mut self) {
        self.forces
            .iter_mut()
            .for_each(|f| *f = BodyForce::default());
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
        let this = &*self;
        let per_particle =
            |(((x, v), vh), hit): (((&mut Vec3, &mut Vec3), &mut Vec3), &mut Hit)| {
                let before = *vh;
                *hit = this.resolve(x, v, vh, dt).map(|(k, point)| {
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
                .with_min_len(1024)
                .for_each(per_particle);
        } else {
            x.iter_mut()
                .zip(v.iter_mut())
                .zip(v_half.iter_mut())
                .zip(hits.iter_mut())
                .for_each(per_particle);
        }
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
    #[inline]
    fn resolve(
        &self,
        x: &mut Vec3,
        v: &mut Vec3,
        v_half: &mut Vec3,
        dt: f32,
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
            let hit = match (&*body.shape, &body.mesh) {
                (Shape::TriMesh { .. }, Some(mesh)) => {
                    let inv = m.rotation.inverse();
                    let local = inv * (*x - m.translation);
                    let from = inv * (before - m.translation);
                    mesh.closest(local, from).and_then(|(q, n)| {
                        ((local - q).dot(n) < 0.0)
                            .then(|| (m.translation + m.rotation * q, m.rotation * n))
                    })
                }
                (Shape::TriMesh { .. }, None) => None,
                (shape, _) => {
                    let local = m.rotation.inverse() * (*x - m.translation);
                    shape
                        .penetration(local)
                        .map(|(q, n)| (m.translation + m.rotation * q, m.rotation * n))
                }
            };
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

/// A free rigid body integrated by the core itself (semi-implicit Euler on the centre of mass
/// and the orientation, Euler's equations for the rotation), for engine-free use and tests:
/// the Bevy plugin lets rapier do this.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeBody {
    /// Mass in kg.
    pub mass: f32,
    /// Principal moments of inertia about the centre of mass, in the body frame, kg·m².
    pub inertia: Vec3,
    /// The body's pose and velocities (its frame's origin is its centre of mass).
    pub motion: BodyMotion,
}

impl FreeBody {
    /// A body of uniform `density` (kg/m³) with `shape` (a primitive), at rest at `position`.
    pub fn uniform(shape: &Shape, density: f32, position: Vec3) -> Result<Self, ShapeError> {
        use std::f32::consts::PI;
        shape.validate()?;
        positive("density", density)?;
        let (volume, inertia_per_mass) = match *shape {
            Shape::Ball { radius: r } => (4.0 / 3.0 * PI * r.powi(3), Vec3::splat(0.4 * r * r)),
            Shape::Cuboid { half_extents: h } => {
                let s = h * h;
                (
                    8.0 * h.x * h.y * h.z,
                    Vec3::new(s.y + s.z, s.x + s.z, s.x + s.y) / 3.0,
                )
            }
            Shape::Cylinder {
                half_height: a,
                radius: r,
            } => {
                let side = (3.0 * r * r + 4.0 * a * a) / 12.0;
                (PI * r * r * 2.0 * a, Vec3::new(side, 0.5 * r * r, side))
            }
            _ => {
                return Err(ShapeError(
                    "a free body needs a ball, cuboid or cylinder".into(),
                ));
            }
        };
        let mass = density * volume;
        Ok(Self {
            mass,
            inertia: inertia_per_mass * mass,
            motion: BodyMotion::at_rest(position, Quat::IDENTITY),
        })
    }

    /// Linear momentum in kg·m/s.
    pub fn momentum(&self) -> Vec3 {
        self.motion.linear_velocity * self.mass
    }

    /// Advances by `dt` under `force` (gravity `gravity` added) and `torque`.
    pub fn step(&mut self, f: BodyForce, gravity: Vec3, dt: f32) {
        let m = &mut self.motion;
        m.linear_velocity += (f.force / self.mass + gravity) * dt;
        // Euler's equations in the body frame: I ω̇ = τ − ω × I ω.
        let (q, qi) = (m.rotation, m.rotation.inverse());
        let w = qi * m.angular_velocity;
        let tau = qi * f.torque;
        let w_dot = (tau - w.cross(self.inertia * w)) / self.inertia;
        m.angular_velocity = q * (w + w_dot * dt);
        m.translation += m.linear_velocity * dt;
        let spin = Quat::from_scaled_axis(m.angular_velocity * dt);
        m.rotation = (spin * m.rotation).normalize();
        m.center_of_mass = m.translation;
    }
}
