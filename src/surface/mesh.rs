//! A triangle mesh (indexed, with per-vertex normals), its measures and its export.

use glam::{DVec3, Vec3};
use std::collections::HashMap;
use std::io::{self, Write};

/// An indexed triangle mesh. Reused from frame to frame (cleared, not reallocated).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Vertex positions in metres.
    pub positions: Vec<Vec3>,
    /// Unit outward normals per vertex.
    pub normals: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl SurfaceMesh {
    /// Empties the mesh, keeping its memory.
    pub fn clear(&mut self) {
        self.positions.clear();
        self.normals.clear();
        self.triangles.clear();
    }

    /// Total area in m².
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Enclosed volume in m³ (divergence theorem; exact for a closed mesh, positive when the
    /// triangles face outwards).
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Edges not shared by exactly two triangles with opposite directions (an empty list: a
    /// closed, consistently oriented manifold).
    pub fn open_edges(&self) -> Vec<(u32, u32)> {
        // Per undirected edge: (uses, uses a → b minus uses b → a, for a < b).
        let mut count: HashMap<(u32, u32), (u32, i32)> = HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let (key, s) = if a < b { ((a, b), 1) } else { ((b, a), -1) };
                let e = count.entry(key).or_insert((0, 0));
                e.0 += 1;
                e.1 += s;
            }
        }
        let mut bad: Vec<(u32, u32)> = count
            .into_iter()
            .filter(|(_, (uses, orientation))| *uses != 2 || *orientation != 0)
            .map(|(k, _)| k)
            .collect();
        bad.sort_unstable();
        bad
    }

    /// Triangles with (numerically) no area.
    pub fn degenerate_triangles(&self) -> usize {
        self.triangles
            .iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
                let l = (b - a).length().max((c - a).length()).max((c - b).length());
                (b - a).cross(c - a).length() <= 1e-12 * l * l
                    || t[0] == t[1]
                    || t[1] == t[2]
                    || t[0] == t[2]
            })
            .count()
    }

    /// Writes the mesh as Wavefront OBJ (positions, normals, 1-based faces), readable by
    /// Blender and ParaView.
    pub fn write_obj(&self, w: &mut impl Write) -> io::Result<()> {
        writeln!(
            w,
            "# tidepool surface: {} vertices, {} triangles",
            self.positions.len(),
            self.triangles.len()
        )?;
        for p in &self.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for n in &self.normals {
            writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
        }
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| i + 1);
            writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
        }
        Ok(())
    }

    /// The centroid of the vertices (for tests and framing).
    pub fn centroid(&self) -> DVec3 {
        let n = self.positions.len().max(1) as f64;
        self.positions.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n
    }
}

/// Writes points as ASCII PLY with `x y z` and any named per-point scalars, readable by
/// ParaView and Blender.
pub fn write_ply(
    w: &mut impl Write,
    points: &[Vec3],
    scalars: &[(&str, &[f32])],
) -> io::Result<()> {
    writeln!(w, "ply\nformat ascii 1.0\nelement vertex {}", points.len())?;
    writeln!(w, "property float x\nproperty float y\nproperty float z")?;
    for (name, _) in scalars {
        writeln!(w, "property float {name}")?;
    }
    writeln!(w, "end_header")?;
    for (i, p) in points.iter().enumerate() {
        write!(w, "{} {} {}", p.x, p.y, p.z)?;
        for (_, values) in scalars {
            write!(w, " {}", values.get(i).copied().unwrap_or(0.0))?;
        }
        writeln!(w)?;
    }
    Ok(())
}
