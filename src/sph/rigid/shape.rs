//! Collider shapes in their local frame: their checks, areas, the built-in containers (glass,
//! hollow box, hull), inside tests and penetration (the nearest surface point and normal).

use glam::Vec3;
use std::fmt;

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

pub(super) fn positive(name: &str, v: f32) -> Result<(), ShapeError> {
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

    /// A box as a closed triangle mesh (12 triangles, wound outward): what a convex hull or a
    /// mesh collider of that box is to the fluid.
    pub fn box_mesh(half: Vec3) -> Self {
        let vertices = (0..8)
            .map(|k| {
                Vec3::new(
                    if k & 1 == 0 { -half.x } else { half.x },
                    if k & 2 == 0 { -half.y } else { half.y },
                    if k & 4 == 0 { -half.z } else { half.z },
                )
            })
            .collect();
        let quads: [[u32; 4]; 6] = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let triangles = quads
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .collect();
        Self::TriMesh {
            vertices,
            triangles,
        }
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

    /// The shape's bounds in its local frame (lowest and highest corner).
    pub fn local_bounds(&self) -> (Vec3, Vec3) {
        let e = match *self {
            Shape::Ball { radius } => Vec3::splat(radius),
            Shape::Cuboid { half_extents } => half_extents,
            Shape::Capsule {
                half_height,
                radius,
            } => Vec3::new(radius, half_height + radius, radius),
            Shape::Cylinder {
                half_height,
                radius,
            } => Vec3::new(radius, half_height, radius),
            Shape::TriMesh { ref vertices, .. } => {
                return vertices.iter().fold(
                    (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                    |(lo, hi), v| (lo.min(*v), hi.max(*v)),
                );
            }
        };
        (-e, e)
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

    /// A lower bound of the distance from the local point `p` to the shape (0 inside it), for
    /// the primitives, whose boundary samples lie on their surface: a particle farther than
    /// h has none within its kernel. `None` for meshes (their bounds serve).
    pub fn outside_distance(&self, p: Vec3) -> Option<f32> {
        Some(match *self {
            Shape::Ball { radius } => (p.length() - radius).max(0.0),
            Shape::Cuboid { half_extents } => (p.abs() - half_extents).max(Vec3::ZERO).length(),
            Shape::Capsule {
                half_height,
                radius,
            } => {
                let c = Vec3::new(0.0, p.y.clamp(-half_height, half_height), 0.0);
                ((p - c).length() - radius).max(0.0)
            }
            Shape::Cylinder {
                half_height,
                radius,
            } => {
                let radial = ((p.x * p.x + p.z * p.z).sqrt() - radius).max(0.0);
                let axial = (p.y.abs() - half_height).max(0.0);
                (radial * radial + axial * axial).sqrt()
            }
            Shape::TriMesh { .. } => return None,
        })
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

#[cfg(test)]
impl Shape {
    /// One shape of each kind, a few centimetres across (a hull for the meshes): the unit
    /// tests' set.
    pub(crate) fn one_of_each() -> [Shape; 5] {
        [
            Shape::Ball { radius: 0.05 },
            Shape::Cuboid {
                half_extents: Vec3::new(0.05, 0.03, 0.04),
            },
            Shape::Capsule {
                half_height: 0.04,
                radius: 0.03,
            },
            Shape::Cylinder {
                half_height: 0.03,
                radius: 0.05,
            },
            Shape::hull(Vec3::new(0.05, 0.03, 0.04), 0.01).expect("a valid hull"),
        ]
    }
}

impl Shape {
    /// Whether [`Shape::chords`] has them: the primitives, not meshes (a free mesh keeps its
    /// samples: its map would take every ray through every triangle, see `super`).
    pub fn has_chords(&self) -> bool {
        !matches!(self, Shape::TriMesh { .. })
    }

    /// The piece of the ray `p + t u` (`u` a unit vector), `0 ≤ t ≤ reach`, that lies in the
    /// material, through `emit(t0, t1)`: closed forms for the primitives (one interval: they
    /// are convex). Nothing for a mesh ([`Shape::has_chords`]).
    pub fn chords(&self, p: Vec3, u: Vec3, reach: f32, mut emit: impl FnMut(f32, f32)) {
        let mut clip = |t0: f32, t1: f32| {
            let (a, b) = (t0.max(0.0), t1.min(reach));
            if a < b {
                emit(a, b);
            }
        };
        match self {
            Shape::Ball { radius } => {
                if let Some((t0, t1)) = sphere_chord(p, u, *radius) {
                    clip(t0, t1);
                }
            }
            Shape::Cuboid { half_extents } => {
                if let Some((t0, t1)) = slab_chord(p, u, -*half_extents, *half_extents) {
                    clip(t0, t1);
                }
            }
            Shape::Capsule {
                half_height,
                radius,
            } => {
                // The union of the side's cylinder and the two end balls, one interval (convex).
                let mut span: Option<(f32, f32)> = None;
                let mut join = |c: Option<(f32, f32)>| {
                    if let Some((a, b)) = c {
                        span = Some(span.map_or((a, b), |(x, y)| (x.min(a), y.max(b))));
                    }
                };
                join(cylinder_chord(p, u, *half_height, *radius));
                join(sphere_chord(p - Vec3::Y * *half_height, u, *radius));
                join(sphere_chord(p + Vec3::Y * *half_height, u, *radius));
                if let Some((t0, t1)) = span {
                    clip(t0, t1);
                }
            }
            Shape::Cylinder {
                half_height,
                radius,
            } => {
                if let Some((t0, t1)) = cylinder_chord(p, u, *half_height, *radius) {
                    clip(t0, t1);
                }
            }
            Shape::TriMesh { .. } => {}
        }
    }
}

/// The ray `p + t u` inside a ball of `radius` about the origin: `(t0, t1)`, or `None`.
fn sphere_chord(p: Vec3, u: Vec3, radius: f32) -> Option<(f32, f32)> {
    // |p + t u|² = r²: t² + 2 b t + c = 0.
    let b = p.dot(u);
    let c = p.length_squared() - radius * radius;
    let disc = b * b - c;
    (disc > 0.0).then(|| {
        let q = disc.sqrt();
        (-b - q, -b + q)
    })
}

/// The ray `p + t u` inside the box `lo..hi` (the slab method): `(t0, t1)`, or `None`.
fn slab_chord(p: Vec3, u: Vec3, lo: Vec3, hi: Vec3) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = (f32::NEG_INFINITY, f32::INFINITY);
    for k in 0..3 {
        if u[k].abs() < 1e-12 {
            if p[k] < lo[k] || p[k] > hi[k] {
                return None;
            }
        } else {
            let (a, b) = ((lo[k] - p[k]) / u[k], (hi[k] - p[k]) / u[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 < t1).then_some((t0, t1))
}

/// The ray `p + t u` inside the cylinder of axis y, `|y| ≤ half_height`, of `radius`.
fn cylinder_chord(p: Vec3, u: Vec3, half_height: f32, radius: f32) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = if u.y.abs() < 1e-12 {
        if p.y.abs() > half_height {
            return None;
        }
        (f32::NEG_INFINITY, f32::INFINITY)
    } else {
        let (a, b) = ((-half_height - p.y) / u.y, (half_height - p.y) / u.y);
        (a.min(b), a.max(b))
    };
    // The radial part: |(p + t u)_xz|² = r².
    let (px, ux) = (glam::Vec2::new(p.x, p.z), glam::Vec2::new(u.x, u.z));
    let a = ux.length_squared();
    let c = px.length_squared() - radius * radius;
    if a < 1e-12 {
        if c > 0.0 {
            return None;
        }
    } else {
        let b = px.dot(ux);
        let disc = b * b - a * c;
        if disc <= 0.0 {
            return None;
        }
        let q = disc.sqrt();
        t0 = t0.max((-b - q) / a);
        t1 = t1.min((-b + q) / a);
    }
    (t0 < t1).then_some((t0, t1))
}

/// Where the ray `p + t u` crosses the triangle (Möller & Trumbore 1997): `t`, or `None`.
fn ray_triangle(vertices: &[Vec3], t: &[u32; 3], p: Vec3, dir: Vec3) -> Option<f32> {
    let [a, b, c] = t.map(|i| vertices[i as usize]);
    let (e1, e2) = (b - a, c - a);
    let q = dir.cross(e2);
    let det = e1.dot(q);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = p - a;
    let u = s.dot(q) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let r = s.cross(e1);
    let v = dir.dot(r) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(r) * inv)
}

/// How many triangles the ray from `p` along `dir` crosses (Möller & Trumbore 1997).
fn crossings(vertices: &[Vec3], triangles: &[[u32; 3]], p: Vec3, dir: Vec3) -> usize {
    triangles
        .iter()
        .filter_map(|t| ray_triangle(vertices, t, p, dir))
        .filter(|&t| t > 0.0)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chords of every primitive against its inside test, at 200 points along each of 300
    /// rays (points within 10 µm of a chord's end not judged); a mesh has none.
    #[test]
    fn chords_are_where_the_inside_test_holds() {
        let shapes = Shape::one_of_each();
        let mut seed = 7_u64;
        let mut next = || crate::sph::grid::lcg(&mut seed);
        for shape in &shapes {
            if matches!(shape, Shape::TriMesh { .. }) {
                assert!(!shape.has_chords(), "no mesh chords");
                continue;
            }
            let mut inside_points = 0;
            for _ in 0..300 {
                let p = Vec3::new(next(), next(), next()) * 0.16 - Vec3::splat(0.08);
                let u = (Vec3::new(next(), next(), next()) * 2.0 - Vec3::ONE).normalize();
                let reach = 0.08;
                let mut pieces = Vec::new();
                shape.chords(p, u, reach, |a, b| pieces.push((a, b)));
                for k in 0..200 {
                    let t = reach * (k as f32 + 0.5) / 200.0;
                    if pieces
                        .iter()
                        .any(|&(a, b)| (t - a).abs() < 1e-5 || (t - b).abs() < 1e-5)
                    {
                        continue;
                    }
                    let chord = pieces.iter().any(|&(a, b)| a < t && t < b);
                    inside_points += usize::from(chord);
                    assert_eq!(
                        chord,
                        shape.contains(p + u * t),
                        "{shape:?}: ray from {p} along {u} at t = {t}: chords {pieces:?}"
                    );
                }
            }
            assert!(
                inside_points > 1000,
                "{shape:?}: {inside_points} points inside"
            );
        }
    }

    #[test]
    fn outside_distance_never_exceeds_the_distance_to_a_sample() {
        let shapes = [
            Shape::Ball { radius: 0.07 },
            Shape::Cuboid {
                half_extents: Vec3::new(0.05, 0.08, 0.03),
            },
            Shape::Capsule {
                half_height: 0.06,
                radius: 0.03,
            },
            Shape::Cylinder {
                half_height: 0.04,
                radius: 0.06,
            },
        ];
        let mut seed = 7_u64;
        let mut next = || crate::sph::grid::lcg(&mut seed);
        for shape in &shapes {
            let (samples, _) = shape.sample(0.01).unwrap();
            let (lo, hi) = shape.local_bounds();
            let (lo, hi) = (lo - Vec3::splat(0.05), hi + Vec3::splat(0.05));
            let mut tight = 0;
            for _ in 0..2000 {
                let p = lo + (hi - lo) * Vec3::new(next(), next(), next());
                let bound = shape.outside_distance(p).unwrap();
                let nearest = samples
                    .iter()
                    .map(|s| (*s - p).length())
                    .fold(f32::INFINITY, f32::min);
                assert!(
                    bound <= nearest + 1e-6,
                    "{shape:?} at {p}: bound {bound} m but a sample {nearest} m away"
                );
                // The bound is worth having: off the surface it is within a sample spacing.
                if bound > 0.0 && nearest - bound < 0.01 {
                    tight += 1;
                }
            }
            assert!(
                tight > 500,
                "{shape:?}: the bound was tight for {tight} of 2000 points"
            );
        }
        assert_eq!(
            Shape::TriMesh {
                vertices: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
                triangles: vec![[0, 1, 2]],
            }
            .outside_distance(Vec3::ONE),
            None
        );
    }
}
