//! Marching cubes over a sparse band (Lorensen & Cline 1987; the walk of Müller et al. 2003,
//! section 5: start from the cells of surface particles and follow the surface from cell to
//! cell with a hash set, never visiting a cell twice), and the dense pass over every cell
//! that tests it.

use super::mesh::SurfaceMesh;
use super::table::{corner, edges, table};
use glam::{IVec3, Vec3};
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// A scalar field and its gradient; the surface is where it equals the iso-value, with the
/// inside where it is larger.
pub trait ScalarField: Sync {
    /// The value at `p`.
    fn value(&self, p: Vec3) -> f32;
    /// The gradient at `p`.
    fn gradient(&self, p: Vec3) -> Vec3;
}

/// A multiplicative hash for small integer keys (cells, grid points): the std SipHash costs
/// more than the field lookups it guards.
#[derive(Default, Clone, Copy)]
pub struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(*b as u64);
        }
    }
    fn write_i32(&mut self, v: i32) {
        self.write_u64(v as u32 as u64);
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type Build = BuildHasherDefault<CellHasher>;

/// Marching cubes with a reusable workspace: the field values of grid points, the visited
/// cells and the vertex of each cut grid edge persist between calls (cleared, not freed).
#[derive(Clone, Debug)]
pub struct Mesher {
    /// Grid spacing in metres.
    pub cell: f32,
    /// The iso-value.
    pub iso: f32,
    values: HashMap<IVec3, f32, Build>,
    visited: HashSet<IVec3, Build>,
    vertex_of_edge: HashMap<(IVec3, u8), u32, Build>,
    queue: Vec<IVec3>,
}

impl Mesher {
    /// A mesher with grid spacing `cell` and iso-value `iso`.
    pub fn new(cell: f32, iso: f32) -> Self {
        Self {
            cell,
            iso,
            values: HashMap::default(),
            visited: HashSet::default(),
            vertex_of_edge: HashMap::default(),
            queue: Vec::new(),
        }
    }

    fn clear(&mut self, out: &mut SurfaceMesh) {
        self.values.clear();
        self.visited.clear();
        self.vertex_of_edge.clear();
        self.queue.clear();
        out.clear();
    }

    fn value(&mut self, field: &dyn ScalarField, g: IVec3) -> f32 {
        let cell = self.cell;
        *self
            .values
            .entry(g)
            .or_insert_with(|| field.value(g.as_vec3() * cell))
    }

    /// The inside mask of cell `c` (its corner `i` at grid point c + corner(i)).
    fn mask(&mut self, field: &dyn ScalarField, c: IVec3) -> usize {
        let mut mask = 0;
        for i in 0..8 {
            if self.value(field, c + corner(i).as_ivec3()) >= self.iso {
                mask |= 1 << i;
            }
        }
        mask
    }

    /// Emits the triangles of cell `c` with case `mask` into `out`.
    fn emit(&mut self, field: &dyn ScalarField, c: IVec3, mask: usize, out: &mut SurfaceMesh) {
        for tri in &table().cases[mask] {
            let mut idx = [0u32; 3];
            for (k, &e) in tri.iter().enumerate() {
                let (a, b, axis) = edges()[e as usize];
                let ga = c + corner(a).as_ivec3();
                let key = (ga, axis as u8);
                idx[k] = match self.vertex_of_edge.get(&key) {
                    Some(&v) => v,
                    None => {
                        let gb = c + corner(b).as_ivec3();
                        let (fa, fb) = (self.value(field, ga), self.value(field, gb));
                        // Linear interpolation along the edge, kept off the corners so that
                        // no triangle collapses.
                        let t = ((self.iso - fa) / (fb - fa)).clamp(1e-4, 1.0 - 1e-4);
                        let p = (ga.as_vec3() + (gb - ga).as_vec3() * t) * self.cell;
                        let v = out.positions.len() as u32;
                        out.positions.push(p);
                        self.vertex_of_edge.insert(key, v);
                        v
                    }
                };
            }
            out.triangles.push(idx);
        }
    }

    /// The surface by the walk: from each seed (a point near the surface and the outward
    /// direction), the first cut cell within `reach` cells along the direction starts a walk
    /// over the cut cells connected to it. Cells of a component already walked are not
    /// walked again. Finds every surface component that some seed leads to.
    pub fn walk(
        &mut self,
        field: &dyn ScalarField,
        seeds: impl IntoIterator<Item = (Vec3, Vec3)>,
        reach: u32,
        out: &mut SurfaceMesh,
    ) {
        self.clear(out);
        let inv = 1.0 / self.cell;
        let cell = self.cell;
        for (p, dir) in seeds {
            let dir = dir.normalize_or(Vec3::Y);
            let cell_at = |k: u32| ((p + dir * (k as f32 * cell)) * inv).floor().as_ivec3();
            // A path that meets a walked cell leads to a walked component: no field values
            // needed (the common case once the first seed has walked its surface).
            if (0..=reach).any(|k| self.visited.contains(&cell_at(k))) {
                continue;
            }
            for k in 0..=reach {
                let c = cell_at(k);
                let mask = self.mask(field, c);
                if mask != 0 && mask != 255 {
                    self.visited.insert(c);
                    self.queue.push(c);
                    self.flood(field, out);
                    break;
                }
            }
        }
        Self::normals(field, out);
    }

    /// Vertex normals from the field's gradient (−∇f/|∇f|: outwards), on rayon's pool.
    fn normals(field: &dyn ScalarField, out: &mut SurfaceMesh) {
        use rayon::prelude::*;
        let positions = &out.positions;
        out.normals.clear();
        out.normals.par_extend(
            positions
                .par_iter()
                .with_min_len(256)
                .map(|p| -field.gradient(*p).normalize_or(Vec3::Y)),
        );
    }

    /// Walks from the queued cells over the cut cells connected through cut faces.
    fn flood(&mut self, field: &dyn ScalarField, out: &mut SurfaceMesh) {
        const FACES: [(IVec3, [usize; 4]); 6] = [
            (IVec3::NEG_X, [0, 2, 4, 6]),
            (IVec3::X, [1, 3, 5, 7]),
            (IVec3::NEG_Y, [0, 1, 4, 5]),
            (IVec3::Y, [2, 3, 6, 7]),
            (IVec3::NEG_Z, [0, 1, 2, 3]),
            (IVec3::Z, [4, 5, 6, 7]),
        ];
        while let Some(c) = self.queue.pop() {
            let mask = self.mask(field, c);
            self.emit(field, c, mask, out);
            for (d, corners) in FACES {
                let bits = corners.iter().filter(|&&i| mask & (1 << i) != 0).count();
                // A face with corners on both sides is cut: the cell beyond it is cut too.
                if bits != 0 && bits != 4 {
                    let n = c + d;
                    if self.visited.insert(n) {
                        self.queue.push(n);
                    }
                }
            }
        }
    }

    /// The surface by visiting every cell whose corners lie in `min..max` (the slow oracle).
    pub fn dense(&mut self, field: &dyn ScalarField, min: Vec3, max: Vec3, out: &mut SurfaceMesh) {
        self.clear(out);
        let inv = 1.0 / self.cell;
        let lo = (min * inv).floor().as_ivec3();
        let hi = (max * inv).ceil().as_ivec3();
        for z in lo.z..hi.z {
            for y in lo.y..hi.y {
                for x in lo.x..hi.x {
                    let c = IVec3::new(x, y, z);
                    let mask = self.mask(field, c);
                    if mask != 0 && mask != 255 {
                        self.emit(field, c, mask, out);
                    }
                }
            }
        }
        Self::normals(field, out);
    }

    /// Grid points whose field value was computed in the last call (its cost).
    pub fn evaluated_points(&self) -> usize {
        self.values.len()
    }
}
