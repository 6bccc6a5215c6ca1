//! Laplacian smoothing of a surface mesh without shrinking it: Taubin's λ|μ scheme (Taubin
//! 1995, "A signal processing approach to fair surface design", eq. 8 with the umbrella
//! operator of uniform weights). A step with λ > 0 moves each vertex towards the mean of its
//! neighbours (the plain Laplacian, which also shrinks the mesh); the step after it with
//! μ < −λ moves it back out, so bumps at the grid's scale go and the volume stays.

use super::SurfaceMesh;
use glam::Vec3;
use rayon::prelude::*;

/// Taubin's λ (the smoothing step).
pub const LAMBDA: f32 = 0.5;
/// Taubin's μ (the inflating step; |μ| slightly above λ, pass-band k_PB = 1/λ + 1/μ ≈ 0.1).
pub const MU: f32 = -0.53;

/// Smoothing with a reusable workspace: the vertex adjacency (compressed rows) and a scratch
/// copy of the positions; nothing is allocated per call once they have grown.
#[derive(Clone, Debug, Default)]
pub struct Smoother {
    edges: Vec<(u32, u32)>,
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
    scratch: Vec<Vec3>,
}

impl Smoother {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// `iterations` λ|μ pairs on `mesh`'s vertices (topology unchanged), then vertex normals
    /// recomputed from the smoothed triangles (area-weighted). Zero iterations leave the mesh
    /// as it is.
    pub fn smooth(&mut self, mesh: &mut SurfaceMesh, iterations: u32) {
        if iterations == 0 || mesh.triangles.is_empty() {
            return;
        }
        self.adjacency(mesh);
        for _ in 0..iterations {
            self.pass(&mut mesh.positions, LAMBDA);
            self.pass(&mut mesh.positions, MU);
        }
        recompute_normals(mesh);
    }

    /// The vertices' neighbours from the triangles' edges, as compressed rows.
    fn adjacency(&mut self, mesh: &SurfaceMesh) {
        self.edges.clear();
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                self.edges.push((a, b));
                self.edges.push((b, a));
            }
        }
        self.edges.par_sort_unstable();
        self.edges.dedup();
        let n = mesh.positions.len();
        self.offsets.clear();
        self.offsets.resize(n + 1, 0);
        for &(a, _) in &self.edges {
            self.offsets[a as usize + 1] += 1;
        }
        for i in 0..n {
            self.offsets[i + 1] += self.offsets[i];
        }
        self.neighbours.clear();
        self.neighbours.extend(self.edges.iter().map(|&(_, b)| b));
    }

    /// x_i ← x_i + f · (mean of the neighbours − x_i) for every vertex at once.
    fn pass(&mut self, positions: &mut [Vec3], f: f32) {
        self.scratch.clear();
        self.scratch.extend_from_slice(positions);
        let (old, offsets, neighbours) = (&self.scratch, &self.offsets, &self.neighbours);
        positions.par_iter_mut().enumerate().for_each(|(i, x)| {
            let row = &neighbours[offsets[i] as usize..offsets[i + 1] as usize];
            if row.is_empty() {
                return;
            }
            let mean = row.iter().map(|&j| old[j as usize]).sum::<Vec3>() / row.len() as f32;
            *x = old[i] + f * (mean - old[i]);
        });
    }
}

/// Vertex normals as the area-weighted mean of the adjacent triangles' normals (for a mesh
/// whose vertices moved off the field they came from).
pub fn recompute_normals(mesh: &mut SurfaceMesh) {
    let fallback: Vec3 = Vec3::Y;
    mesh.normals.clear();
    mesh.normals.resize(mesh.positions.len(), Vec3::ZERO);
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        // |(b − a) × (c − a)| is twice the area: the cross product is already area-weighted.
        let n = (b - a).cross(c - a);
        for &i in t {
            mesh.normals[i as usize] += n;
        }
    }
    for n in &mut mesh.normals {
        *n = n.normalize_or(fallback);
    }
}
