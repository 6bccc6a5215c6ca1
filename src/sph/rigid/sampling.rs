//! Boundary samples on a shape's surface at an even spacing, with outward normals: Fibonacci
//! spheres, box lattices, cylinder rings and caps, triangle grids (Akinci et al. 2012 sample
//! the surface; the spacing is [`super::SAMPLES_PER_SPACING`] per fluid spacing).

use super::MAX_SAMPLES_PER_BODY;
use super::shape::{Shape, ShapeError, positive};
use glam::Vec3;
use std::collections::HashMap;

impl Shape {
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
