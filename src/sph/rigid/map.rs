//! A collider's share of the fluid's sums, tabulated once on a grid in its frame: the density
//! map of Koschier & Bender 2017 ("Density maps for improved SPH boundary handling", SCA 2017,
//! section 4), here of the sampled boundary's own sums, so that a mapped collider and a sampled
//! one give the fluid the same terms. A particle near a fixed mesh glass then reads eight nodes
//! instead of gathering a hundred samples out of nine hundred candidates (the glass cost the
//! fluid step 164-299 %, docs/journal/2026-12-13-benchmarks.md).
//!
//! Per node: `D = Σ_b V_b W_poly6`, `∇D`, `∇²D` and `Σ_b V_b ∇²W_visc` (the terms of
//! [`crate::sph::boundary::WallTerms`] that do not depend on the body's velocity, which is zero
//! for a still body; a free body's velocity at the particle is applied to them, see
//! [`super::set`]). `D` is interpolated to second order from the values and gradients of
//! the eight corners (the mean of the trilinear interpolant and of the trilinear blend of the
//! corners' first-order Taylor expansions: their quadratic errors are equal and opposite, so
//! the mean is exact for any quadratic); the other terms trilinearly.
//!
//! Storage: the nodes are kept in bricks of [`BRICK`]³ cells, each brick holding its own
//! (`BRICK` + 1)³ nodes (the faces it shares with its neighbours included), so that a
//! lookup's eight corners lie in one brick, at most 1.5 kB apart; a brick with nothing
//! within h of any of its nodes is not stored. A node is 16 bytes: `D` in f32, the other
//! five terms as 16-bit fractions of the map's largest value of each (a quantum of 1/65 534
//! of that value, far under the interpolation's error) and its distance byte. As rows of
//! 24-byte nodes beside a distance array the mesh glass's map (1.9 M nodes) took 48 MB, and a
//! particle's lookup touched lines in up to eight pages of it: the density stage waited on
//! them (270-370 ns a particle near the glass in the step, 54 alone in a loop). The density
//! stage also asks for a particle's nodes a few particles ahead
//! ([`BoundaryMap::prefetch`]), so that the misses of several lookups overlap, and a bit a
//! cell says where all eight of its nodes are far (a fifth of the bench's glass water lies
//! in such cells of stored bricks), so that a lookup there reads one word, not its nodes:
//! the glass's density stage 10 % shorter (a settled glass of 6972 particles, Müller's
//! method, alternated runs: 206 and 224 ns a particle-step against 234 and 246).

use super::shape::Shape;
use crate::sph::grid::NeighbourGrid;
use crate::sph::kernel::Kernels;
use glam::Vec3;
use rayon::prelude::*;

/// Map nodes per smoothing radius h (node spacing h/8, a quarter of the fluid spacing at
/// h = 2 s): outside the body `D` within 0.02 % of ρ0 of the sampled sums, its gradient within
/// 3 % of its largest value (h/5: 7 %; the error goes as the node spacing squared); the unit
/// tests measure it.
pub const NODES_PER_H: f32 = 8.0;

/// Map nodes per h of a small collider's map ([`BoundaryMap::new`]): the interpolation's
/// error goes as the node spacing squared, and a free box's force through its map came out
/// 0.15-0.45 % short of its samples' at h/12 against 0.2-0.9 % at h/8 and 0.04-0.3 % at h/16
/// (set.rs's test).
pub const FINE_NODES_PER_H: f32 = 12.0;

/// The most nodes a map takes at [`FINE_NODES_PER_H`] or between it and [`NODES_PER_H`]
/// before it takes [`NODES_PER_H`]: what keeps a thrown body's first step short (a 10 cm box
/// at a 3 cm spacing is about 100 000 nodes at h/12).
pub const FINE_MAX_NODES: usize = 200_000;

/// The fewest nodes per h a map may have (node spacing h/5: `D` within 0.06 % of ρ0, its
/// gradient within 7 %; h/4 gave 13 %).
pub const MIN_NODES_PER_H: f32 = 5.0;

/// The most nodes a map's grid may have (built at 25 bytes a node, kept in at most 23: 50
/// MB): a larger collider gets coarser nodes, and beyond [`MIN_NODES_PER_H`] keeps its
/// samples.
pub const MAX_NODES: usize = 2_000_000;

/// Cells along a brick's edge (a brick's nodes: 9³ = 729, 11.7 kB).
pub const BRICK: usize = 8;

/// Nodes along a brick's edge.
const SIDE: usize = BRICK + 1;

/// Nodes of a brick.
const BRICK_NODES: usize = SIDE * SIDE * SIDE;

/// Cells of a brick, and so bits of its far mask ([`BoundaryMap::far`]).
const BRICK_CELLS: usize = BRICK * BRICK * BRICK;

/// The index within its brick's nodes of cell `c`'s lowest node (`c < BRICK_CELLS`, x
/// fastest, as the far mask counts cells).
#[inline]
fn cell_low_node(c: usize) -> usize {
    let (a, rest) = (c % BRICK, c / BRICK);
    a + SIDE * (rest % BRICK + SIDE * (rest / BRICK))
}

/// The offsets of a cell's eight nodes from its lowest within a brick, corner c = di + 2 dj
/// + 4 dk.
const CORNERS: [usize; 8] = [
    0,
    1,
    SIDE,
    SIDE + 1,
    SIDE * SIDE,
    SIDE * SIDE + 1,
    SIDE * SIDE + SIDE,
    SIDE * SIDE + SIDE + 1,
];

/// A brick not stored (every node of it far: zero terms).
const EMPTY: u32 = u32::MAX;

/// The distance byte of a node with no sample within h (its terms are all zero) and, for a
/// mesh's map, no surface within h either.
const FAR: u8 = 255;

/// One stored node: `D` (as a fraction of ρ0), `∇D` (3), `∇²D` and `Σ V_b ∇²W_visc` in
/// units of the map's [`BoundaryMap::scale`], and its distance byte (see
/// [`BoundaryMap::decode`]). Sixteen bytes: four nodes a cache line, a cell's pair of nodes
/// along x in one line three times in four.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(16))]
struct Node {
    density: f32,
    terms: [i16; 5],
    distance: u8,
}

/// The tabulated terms of one collider's samples for one kernel, in the collider's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryMap {
    origin: Vec3,
    cell: f32,
    inv_cell: f32,
    /// Nodes along each axis.
    dims: [usize; 3],
    /// Bricks along each axis.
    bricks: [usize; 3],
    /// Each brick's index into `nodes` (in bricks), or [`EMPTY`].
    table: Vec<u32>,
    /// The stored bricks' nodes, [`BRICK_NODES`] a brick, x fastest.
    nodes: Vec<Node>,
    /// A bit a cell of each stored brick ([`BRICK_CELLS`] a brick, x fastest): set where
    /// all eight of the cell's nodes are [`FAR`], so that a lookup there reads this word
    /// instead of its nodes (the terms are zero). A fifth of the bench's glass water lies in
    /// such cells: in a stored brick, farther than h from the glass.
    far: Vec<u64>,
    /// What a unit of each 16-bit term of a node is (`∇D`'s three components, `∇²D`, the
    /// viscosity weight): the largest magnitude of that term over the map over 32 767 (the
    /// gradient's components share theirs).
    scale: [f32; 5],
    /// h / 254: the step of the quantised distances.
    distance_step: f32,
    /// How far a point of the surface may lie from the tabulated distance's feature: the
    /// sample spacing when the nodes hold the nearest sample's distance, 0 for the surface's.
    surface_gap: f32,
}

/// What a map gives at a point: the density share, its gradient and Laplacian, and the
/// viscosity weight (in the collider's frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MapTerms {
    /// `D`, as a fraction of ρ0.
    pub density_fraction: f32,
    /// `∇D` in 1/m.
    pub density_gradient: Vec3,
    /// `∇²D` in 1/m².
    pub density_laplacian: f32,
    /// `Σ_b V_b ∇²W_visc` in 1/m².
    pub viscous_weight: f32,
}

/// The sampled sums at `p`: what [`BoundaryMap`] tabulates (and the reference it is tested
/// against).
pub fn sampled_terms(
    grid: &NeighbourGrid,
    points: &[Vec3],
    volumes: &[f32],
    kernels: &Kernels,
    p: Vec3,
) -> MapTerms {
    sampled_terms_and_nearest(grid, points, volumes, kernels, p).0
}

/// [`sampled_terms`] and the squared distance to the nearest sample (h² if none is within
/// h), in one search: the node-by-node reference of the maps' build a row at a time
/// ([`Columns::row`]), which the unit tests compare it with.
fn sampled_terms_and_nearest(
    grid: &NeighbourGrid,
    points: &[Vec3],
    volumes: &[f32],
    kernels: &Kernels,
    p: Vec3,
) -> (MapTerms, f32) {
    let mut t = MapTerms::default();
    let mut nearest = kernels.h * kernels.h;
    grid.for_each_within(p, kernels.h, |b, r2| {
        let v = volumes[b];
        t.density_fraction += v * kernels.poly6_inside(r2);
        t.density_gradient += (p - points[b]) * (v * kernels.poly6_grad_factor(r2));
        t.density_laplacian += v * kernels.poly6_laplacian(r2);
        t.viscous_weight += v * kernels.viscosity_laplacian(r2.sqrt());
        nearest = nearest.min(r2);
    });
    (t, nearest)
}

/// The samples near a row of map nodes, as the row sees them, an array a quantity: x, the
/// offset from the row's line in y and z and its square, the volume; in x order, padded
/// with [`LANES`] samples far beyond the row's end that add nothing. Scratch of
/// [`Columns::row`], kept between the rows of one thread.
#[derive(Default)]
struct RowSamples {
    /// The same, a sample at a time, before the sort.
    found: Vec<[f32; 5]>,
    x: Vec<f32>,
    dy: Vec<f32>,
    dz: Vec<f32>,
    dyz2: Vec<f32>,
    volume: Vec<f32>,
}

/// Samples a node sums at once (the sums of [`Columns::row`] in lanes, which the compiler
/// turns into vector instructions).
const LANES: usize = 8;

/// The samples bucketed by (y, z) in squares of h, each bucket sorted by x, for the map's
/// build a row of nodes at a time ([`Columns::row`]): a row along x meets the samples of
/// the 3 × 3 buckets around its line, and each of its nodes those of them within h in x,
/// a window that slides along the row. The same sums as [`sampled_terms_and_nearest`] at
/// every node, in another order (the unit tests compare them), over about a quarter of
/// the candidates a node's 27 cells give it, read in order and eight at a time.
struct Columns {
    lo: Vec3,
    inv_h: f32,
    dims: [usize; 2],
    /// `start[b]..start[b + 1]` indexes `samples` for bucket `b = by + bz · dims[0]`.
    start: Vec<u32>,
    /// (x, y, z, volume), bucket by bucket, each bucket by x.
    samples: Vec<[f32; 4]>,
}

impl Columns {
    fn new(points: &[Vec3], volumes: &[f32], lo: Vec3, h: f32) -> Self {
        let inv_h = 1.0 / h;
        let bucket = |p: Vec3| {
            let c = ((p - lo) * inv_h).max(Vec3::ZERO);
            (c.y as usize, c.z as usize)
        };
        let hi = points.iter().fold((0, 0), |(a, b), p| {
            let (y, z) = bucket(*p);
            (a.max(y), b.max(z))
        });
        let dims = [hi.0 + 1, hi.1 + 1];
        let mut order: Vec<(usize, f32, usize)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (y, z) = bucket(*p);
                (y + z * dims[0], p.x, i)
            })
            .collect();
        order.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut start = vec![0u32; dims[0] * dims[1] + 1];
        for &(b, _, _) in &order {
            start[b + 1] += 1;
        }
        for b in 0..dims[0] * dims[1] {
            start[b + 1] += start[b];
        }
        let samples = order
            .iter()
            .map(|&(_, _, i)| [points[i].x, points[i].y, points[i].z, volumes[i]])
            .collect();
        Self {
            lo,
            inv_h,
            dims,
            start,
            samples,
        }
    }

    /// `f(i, terms, nearest)` at the nodes `start + (i cell, 0, 0)`, i < `n`, of a row: the
    /// samples' terms there and the squared distance to the nearest sample (h² if none is
    /// within h); `near` is scratch.
    fn row(
        &self,
        start: Vec3,
        cell: f32,
        n: usize,
        kernels: &Kernels,
        near: &mut RowSamples,
        mut f: impl FnMut(usize, MapTerms, f32),
    ) {
        let h = kernels.h;
        let h2 = h * h;
        let found = &mut near.found;
        found.clear();
        let c = (start - self.lo) * self.inv_h;
        let (cy, cz) = (c.y.floor() as i64, c.z.floor() as i64);
        for bz in (cz - 1).max(0)..=(cz + 1).min(self.dims[1] as i64 - 1) {
            for by in (cy - 1).max(0)..=(cy + 1).min(self.dims[0] as i64 - 1) {
                let b = by as usize + bz as usize * self.dims[0];
                for s in &self.samples[self.start[b] as usize..self.start[b + 1] as usize] {
                    let (dy, dz) = (start.y - s[1], start.z - s[2]);
                    let dyz2 = dy * dy + dz * dz;
                    if dyz2 < h2 {
                        found.push([s[0], dy, dz, dyz2, s[3]]);
                    }
                }
            }
        }
        found.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let len = found.len();
        // Padding: far beyond the row (r² ≈ 10³⁰ ≥ h², finite: every term exactly 0).
        found.extend([[1e15, 0.0, 0.0, 0.0, 0.0]; LANES]);
        let RowSamples {
            found,
            x: xs,
            dy,
            dz,
            dyz2,
            volume,
        } = near;
        for (v, k) in [&mut *xs, dy, dz, dyz2, volume].into_iter().zip(0..) {
            v.clear();
            v.extend(found.iter().map(|s| s[k]));
        }
        // Eq. 20's poly6 terms and eq. 22's viscosity Laplacian, as the kernels' own
        // functions give them (their coefficients read back from them at r = 0).
        let c_w = kernels.poly6_inside(0.0) / (h2 * h2 * h2);
        let c_g = kernels.poly6_grad_factor(0.0) / (h2 * h2);
        let c_l = kernels.poly6_laplacian(0.0) / (3.0 * h2 * h2);
        let c_v = kernels.viscosity_laplacian(0.0) / h;
        let (mut first, mut last) = (0, 0);
        for i in 0..n {
            let x = start.x + i as f32 * cell;
            while first < len && xs[first] <= x - h {
                first += 1;
            }
            while last < len && xs[last] < x + h {
                last += 1;
            }
            let mut acc = [[0.0_f32; LANES]; 6];
            let mut nearest = [h2; LANES];
            let mut k = first;
            while k < last {
                // In bounds: k < last ≤ len, and the columns hold LANES more (the slice is
                // always LANES long; the fallback is never taken).
                let lanes = |a: &[f32]| -> [f32; LANES] {
                    a[k..k + LANES].try_into().unwrap_or([0.0; LANES])
                };
                let (sx, sdy, sdz, syz, sv) =
                    (lanes(xs), lanes(dy), lanes(dz), lanes(dyz2), lanes(volume));
                for l in 0..LANES {
                    let dx = x - sx[l];
                    let r2 = dx * dx + syz[l];
                    // Outside h (a sample of the window's corners, or the padding): d = 0 and
                    // every term vanishes.
                    let d = (h2 - r2).max(0.0);
                    let v = sv[l];
                    let g = v * c_g * d * d;
                    acc[0][l] += v * c_w * d * d * d;
                    acc[1][l] += dx * g;
                    acc[2][l] += sdy[l] * g;
                    acc[3][l] += sdz[l] * g;
                    acc[4][l] += v * c_l * d * (3.0 * h2 - 7.0 * r2);
                    acc[5][l] += v * c_v * (h - r2.sqrt()).max(0.0);
                    nearest[l] = nearest[l].min(r2);
                }
                k += LANES;
            }
            let sum = |a: &[f32; LANES]| a.iter().sum::<f32>();
            let t = MapTerms {
                density_fraction: sum(&acc[0]),
                density_gradient: Vec3::new(sum(&acc[1]), sum(&acc[2]), sum(&acc[3])),
                density_laplacian: sum(&acc[4]),
                viscous_weight: sum(&acc[5]),
            };
            f(i, t, nearest.iter().fold(h2, |m, &r2| m.min(r2)));
        }
    }
}

/// The solid terms of `shape` at `p` (collider frame) by the map's quadrature with `rays`
/// rays: the reference [`BoundaryMap::solid`] tabulates (`D`, `∇D`, `∇²D`; the viscosity
/// weight is left zero).
pub fn solid_terms(shape: &Shape, kernels: &Kernels, p: Vec3, rays: usize) -> MapTerms {
    let [d, gx, gy, gz, lap] = SolidQuadrature::new(kernels, rays).integrate(p, shape);
    MapTerms {
        density_fraction: d,
        density_gradient: Vec3::new(gx, gy, gz),
        density_laplacian: lap,
        viscous_weight: 0.0,
    }
}

/// A map while it is built: every node of its grid in rows, x fastest, its terms in f32.
struct Dense {
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
    nodes: Vec<[f32; 6]>,
    distance: Vec<u8>,
    distance_step: f32,
}

impl Dense {
    /// The samples' map with nodes h / `per_h` apart, coarser where that takes more than
    /// `max_nodes`; `None` where that takes nodes coarser than h / `coarsest_per_h`.
    fn within(
        points: &[Vec3],
        volumes: &[f32],
        kernels: &Kernels,
        per_h: f32,
        max_nodes: usize,
        coarsest_per_h: f32,
    ) -> Option<Self> {
        let h = kernels.h;
        let (lo, hi) = points.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        // Nodes h / per_h apart; a collider too large for that many nodes gets coarser ones,
        // down to h / coarsest_per_h (the error grows as the spacing squared).
        let layout = |cell: f32| {
            let origin = lo - Vec3::splat(h + cell);
            let extent = hi + Vec3::splat(h + cell) - origin;
            let n = (extent / cell).ceil().as_uvec3() + 1;
            let dims = [n.x as usize, n.y as usize, n.z as usize];
            let count = dims[0]
                .checked_mul(dims[1])
                .and_then(|c| c.checked_mul(dims[2]));
            (origin, dims, count)
        };
        let mut cell = h / per_h;
        let (mut origin, mut dims, mut count) = layout(cell);
        while count.is_none_or(|c| c > max_nodes) {
            let c = count.unwrap_or(usize::MAX) as f32;
            cell *= (c / max_nodes as f32).cbrt().max(1.01);
            if cell > h / coarsest_per_h {
                return None;
            }
            (origin, dims, count) = layout(cell);
        }
        let count = count.filter(|c| *c <= max_nodes)?;
        let columns = Columns::new(points, volumes, lo, h);
        let mut nodes = vec![[0.0; 6]; count];
        let mut distance = vec![0u8; count];
        let distance_step = h / 254.0;
        nodes
            .par_chunks_mut(dims[0])
            .zip(distance.par_chunks_mut(dims[0]))
            .enumerate()
            .for_each_init(RowSamples::default, |near, (row, (out, dist))| {
                let (j, k) = (row % dims[1], row / dims[1]);
                let start = origin + Vec3::new(0.0, j as f32, k as f32) * cell;
                columns.row(start, cell, out.len(), kernels, near, |i, t, nearest| {
                    out[i] = [
                        t.density_fraction,
                        t.density_gradient.x,
                        t.density_gradient.y,
                        t.density_gradient.z,
                        t.density_laplacian,
                        t.viscous_weight,
                    ];
                    dist[i] = quantise(nearest.sqrt(), h, distance_step);
                });
            });
        Some(Self {
            origin,
            cell,
            dims,
            nodes,
            distance,
            distance_step,
        })
    }

    /// Calls `f` with every node's position, terms and distance byte, in parallel rows.
    fn for_each_node(&mut self, f: impl Fn(Vec3, &mut [f32; 6], &mut u8) + Sync) {
        let [nx, ny, _] = self.dims;
        let (origin, cell) = (self.origin, self.cell);
        self.nodes
            .par_chunks_mut(nx)
            .zip(self.distance.par_chunks_mut(nx))
            .enumerate()
            .for_each(|(row, (out, dist))| {
                let (j, k) = (row % ny, row / ny);
                for (i, (node, d)) in out.iter_mut().zip(dist).enumerate() {
                    let p = origin + Vec3::new(i as f32, j as f32, k as f32) * cell;
                    f(p, node, d);
                }
            });
    }

    /// The map in bricks, its terms quantised ([`Node`]), the bricks where every node is
    /// far left out.
    fn pack(self, surface_gap: f32) -> BoundaryMap {
        let dims = self.dims;
        let bricks = dims.map(|n| (n - 1).div_ceil(BRICK));
        // Each 16-bit term's largest magnitude (the gradient's components together).
        let mut max = [0.0f32; 5];
        for node in &self.nodes {
            for (m, v) in max.iter_mut().zip(&node[1..]) {
                *m = m.max(v.abs());
            }
        }
        let g = max[0].max(max[1]).max(max[2]);
        max[..3].fill(g);
        let scale = max.map(|m| if m > 0.0 { m / 32_767.0 } else { 1.0 });
        // A node's global index within the grid, if it is one.
        let global = |b: [usize; 3], n: usize| {
            let (a, rest) = (n % SIDE, n / SIDE);
            let (bj, ck) = (rest % SIDE, rest / SIDE);
            let (i, j, k) = (b[0] * BRICK + a, b[1] * BRICK + bj, b[2] * BRICK + ck);
            (i < dims[0] && j < dims[1] && k < dims[2]).then(|| i + dims[0] * (j + dims[1] * k))
        };
        let brick_at = |index: usize| {
            let (bi, rest) = (index % bricks[0], index / bricks[0]);
            [bi, rest % bricks[1], rest / bricks[1]]
        };
        let count = bricks[0] * bricks[1] * bricks[2];
        let kept: Vec<bool> = (0..count)
            .into_par_iter()
            .map(|index| {
                let b = brick_at(index);
                (0..BRICK_NODES).any(|n| global(b, n).is_some_and(|g| self.distance[g] != FAR))
            })
            .collect();
        let mut table = vec![EMPTY; count];
        let mut stored = Vec::new();
        for (index, keep) in kept.iter().enumerate() {
            if *keep {
                table[index] = stored.len() as u32;
                stored.push(index);
            }
        }
        let far = Node {
            density: 0.0,
            terms: [0; 5],
            distance: FAR,
        };
        let mut nodes = vec![far; stored.len() * BRICK_NODES];
        nodes
            .par_chunks_mut(BRICK_NODES)
            .zip(&stored)
            .for_each(|(out, &index)| {
                let b = brick_at(index);
                for (n, node) in out.iter_mut().enumerate() {
                    if let Some(g) = global(b, n) {
                        let v = &self.nodes[g];
                        *node = Node {
                            density: v[0],
                            terms: std::array::from_fn(|t| {
                                (v[t + 1] / scale[t]).round().clamp(-32_767.0, 32_767.0) as i16
                            }),
                            distance: self.distance[g],
                        };
                    }
                }
            });
        let far = nodes
            .par_chunks(BRICK_NODES)
            .flat_map_iter(|brick| {
                let mut words = [0u64; BRICK_CELLS / 64];
                for c in 0..BRICK_CELLS {
                    let low = cell_low_node(c);
                    if CORNERS.iter().all(|&o| brick[low + o].distance == FAR) {
                        words[c / 64] |= 1 << (c % 64);
                    }
                }
                words
            })
            .collect();
        BoundaryMap {
            origin: self.origin,
            cell: self.cell,
            inv_cell: 1.0 / self.cell,
            dims,
            bricks,
            table,
            nodes,
            far,
            scale,
            distance_step: self.distance_step,
            surface_gap,
        }
    }
}

impl BoundaryMap {
    /// The map of the samples `points` (collider frame) with volumes `volumes` for
    /// `kernels`, over their bounds widened by h: nodes h / [`FINE_NODES_PER_H`] apart where
    /// that takes at most [`FINE_MAX_NODES`] (a body a player throws), else h /
    /// [`NODES_PER_H`] (or coarser, to fit in [`MAX_NODES`]); `None` if even h /
    /// [`MIN_NODES_PER_H`] takes more.
    pub fn new(points: &[Vec3], volumes: &[f32], kernels: &Kernels) -> Option<Self> {
        Self::dense(points, volumes, kernels).map(|d| d.pack(0.0))
    }

    /// [`BoundaryMap::new`] with the surface's own distance at the nodes, `distance(p)`
    /// (capped at h; a triangle mesh's closest-point query), in place of the nearest
    /// sample's.
    pub fn with_surface(
        points: &[Vec3],
        volumes: &[f32],
        kernels: &Kernels,
        distance: impl Fn(Vec3) -> f32 + Sync,
    ) -> Option<Self> {
        let h = kernels.h;
        let mut dense = Self::dense(points, volumes, kernels)?;
        let step = dense.distance_step;
        dense.for_each_node(|p, _, d| {
            let q = quantise(distance(p), h, step);
            // FAR only where both the samples (the terms) and the surface are far.
            *d = if *d == FAR { q } else { q.min(FAR - 1) };
        });
        Some(dense.pack(0.0))
    }

    /// The samples' map corrected to the walls' continuum at the nearest face: a node at
    /// signed distance `s` from the surface (`signed(p)`: the distance, positive outside, and
    /// the unit direction `n` it grows in; `None` farther than h) adds the difference between
    /// the half-space behind a plane ([`half_space_terms`]: the box walls' `Φ(s)`) and a flat
    /// sampled sheet at the plane (`γ Ψ(|s|)/Ψ(0)`, the samples' model in [`super`], with
    /// the γ that makes the two agree at `first`, the first fluid layer's distance), and the
    /// difference's gradient along `n` and its Laplacian. On a flat face that is the box
    /// walls' `Φ(s)` within the samples' discreteness, in front of the face and behind it;
    /// where two walls meet, the samples still count the other. Without it the samples' `D`
    /// falls to about half the continuum's on their layer and their push to nothing (the
    /// water resting on a glass was held by the safety net alone), and by their model the
    /// second fluid layer gets 80 % more of the wall than the continuum gives (`D` 0.089
    /// against 0.049 at h = 2 spacings). The distance bytes are the surface's, as in
    /// [`BoundaryMap::with_surface`].
    pub fn continuum(
        points: &[Vec3],
        volumes: &[f32],
        kernels: &Kernels,
        first: f32,
        signed: impl Fn(Vec3) -> Option<(f32, Vec3)> + Sync,
    ) -> Option<Self> {
        let h = kernels.h;
        let mut dense = Self::dense(points, volumes, kernels)?;
        let step = dense.distance_step;
        let scale = sheet_scale(kernels, first);
        dense.for_each_node(|p, node, d| {
            let found = signed(p);
            let q = quantise(found.map_or(h, |(s, _)| s.abs()), h, step);
            *d = if *d == FAR { q } else { q.min(FAR - 1) };
            if let Some((s, n)) = found {
                let add = continuum_correction(kernels, scale, s, n);
                for (v, a) in node.iter_mut().zip(add) {
                    *v += a;
                }
            }
        });
        Some(dense.pack(0.0))
    }

    /// The grid of [`BoundaryMap::new`] before it is packed.
    fn dense(points: &[Vec3], volumes: &[f32], kernels: &Kernels) -> Option<Dense> {
        Dense::within(
            points,
            volumes,
            kernels,
            FINE_NODES_PER_H,
            FINE_MAX_NODES,
            NODES_PER_H,
        )
        .or_else(|| {
            Dense::within(
                points,
                volumes,
                kernels,
                NODES_PER_H,
                MAX_NODES,
                MIN_NODES_PER_H,
            )
        })
    }

    /// [`BoundaryMap::new`] with nodes h / `per_h` apart (or coarser, to fit).
    pub fn with_resolution(
        points: &[Vec3],
        volumes: &[f32],
        kernels: &Kernels,
        per_h: f32,
    ) -> Option<Self> {
        Dense::within(points, volumes, kernels, per_h, MAX_NODES, MIN_NODES_PER_H)
            .map(|d| d.pack(0.0))
    }

    /// The map of a solid body (the density map of Koschier & Bender 2017 over the body's
    /// material; Bender et al. 2019's volume maps likewise): `D`, `∇D` and `∇²D` are the
    /// kernel's integrals over the material, `∫_B W(x − y) dy` and its derivatives, as the
    /// box walls' are over the half-space (so a flat face gives the walls' continuum `Φ(d)`,
    /// and `∇D` keeps pointing into the body inside its face), instead of the sampled layer's
    /// sums; the viscosity weight stays the samples'. `shape` is the collider's
    /// ([`Shape::chords`]); `None` where it has no chords (a mesh) or the map would be too
    /// large. Nodes where no sample is within h keep zero terms (farther than h outside, or
    /// deep inside).
    pub fn solid(
        points: &[Vec3],
        volumes: &[f32],
        kernels: &Kernels,
        shape: &Shape,
    ) -> Option<Self> {
        if !shape.has_chords() {
            return None;
        }
        // Nodes h/8 apart, coarser (down to h/5) where that takes more than
        // SOLID_MAX_NODES, and within MAX_NODES at h/5 beyond.
        let mut dense = Dense::within(
            points,
            volumes,
            kernels,
            NODES_PER_H,
            SOLID_MAX_NODES,
            MIN_NODES_PER_H,
        )
        .or_else(|| {
            Dense::within(
                points,
                volumes,
                kernels,
                MIN_NODES_PER_H,
                MAX_NODES,
                MIN_NODES_PER_H,
            )
        })?;
        let quad = SolidQuadrature::new(kernels, SOLID_RAYS);
        let profile = SolidProfile::new(&quad, shape, dense.nodes.len());
        dense.for_each_node(|p, node, d| {
            if *d != FAR {
                let terms = match &profile {
                    Some(profile) => profile.terms(p),
                    None => quad.integrate(p, shape),
                };
                node[..5].copy_from_slice(&terms);
            }
        });
        Some(dense.pack(0.0))
    }

    /// The same map, its nodes holding the nearest sample's distance, with samples
    /// `spacing` apart on the surface (every point of the surface within that of a sample).
    pub fn with_sample_spacing(mut self, spacing: f32) -> Self {
        self.surface_gap = spacing;
        self
    }

    /// A lower bound of the distance from `local` (collider frame) to the collider's surface
    /// ([`BoundaryMap::sample_distance_at_least`] less the surface's gap from what the nodes
    /// hold); infinite farther than h from every sample.
    #[inline]
    pub fn surface_distance_at_least(&self, local: Vec3) -> f32 {
        self.sample_distance_at_least(local) - self.surface_gap
    }

    /// A stored distance byte as metres: a lower bound of the node's distance.
    #[inline(always)]
    fn decode(&self, q: u8) -> f32 {
        // FAR: at least h = 254 steps.
        q.min(FAR - 1) as f32 * self.distance_step
    }

    /// The node spacing in metres.
    pub fn cell(&self) -> f32 {
        self.cell
    }

    /// Nodes of the map's grid (stored or not).
    pub fn node_count(&self) -> usize {
        self.dims.iter().product()
    }

    /// Bytes the map keeps (its stored bricks' nodes, their far masks and its brick table).
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.far.len() * 8 + self.table.len() * 4
    }

    /// A lower bound of the distance from `local` (collider frame) to what the nodes hold the
    /// distance of (the nearest sample, or the surface): that distance interpolated
    /// trilinearly, less the interpolation's largest error (the distance changes by at most
    /// the node spacing times √3 across a cell); infinite outside the map (farther than h
    /// from every sample).
    #[inline]
    pub fn sample_distance_at_least(&self, local: Vec3) -> f32 {
        let slack = self.cell * 3f32.sqrt();
        match self.cell_of(local) {
            Some((Some((base, _)), t)) => {
                let corners = &self.nodes[base..=base + CORNERS[7]];
                let mut d = 0.0;
                for (c, o) in CORNERS.into_iter().enumerate() {
                    d += corner_weight(c, t) * self.decode(corners[o].distance);
                }
                d - slack
            }
            // A brick not stored: every corner far.
            Some((None, _)) => self.decode(FAR) - slack,
            None => f32::INFINITY,
        }
    }

    /// The terms at `local` (collider frame); zero outside the map (farther than h from
    /// every sample).
    #[inline]
    pub fn terms(&self, local: Vec3) -> MapTerms {
        self.terms_and_clearance(local).0
    }

    /// [`BoundaryMap::terms`] and a lower bound of the distance to the surface at `local`, in
    /// one lookup: the density stage's, which keeps the distance for the safety net (read
    /// there again, the distance bytes had left the cache: the glass's net spent most of its
    /// time waiting for them). The bound is the first corner's distance with something within
    /// h, less the corner's distance from `local` (the distance to a set changes no faster
    /// than that); h less that where all are far.
    #[inline]
    pub fn terms_and_clearance(&self, local: Vec3) -> (MapTerms, f32) {
        let Some((stored, t)) = self.cell_of(local) else {
            return (MapTerms::default(), f32::INFINITY);
        };
        let offset = |c: usize| {
            let corner = Vec3::new((c & 1) as f32, ((c >> 1) & 1) as f32, ((c >> 2) & 1) as f32);
            (t - corner).length() * self.cell
        };
        // A brick not stored, or a cell of it whose eight nodes are far: nothing within h of
        // any corner, so zero terms, and the nearest corner's h less its offset as the bound
        // (what the corners' loop below gives there, to the bit).
        let Some((base, _)) = stored.filter(|&(_, cell)| !self.is_far(cell)) else {
            let nearest = t.min(Vec3::ONE - t).length() * self.cell;
            return (
                MapTerms::default(),
                self.decode(FAR) - nearest - self.surface_gap,
            );
        };
        let corners = &self.nodes[base..=base + CORNERS[7]];
        // Each corner's distance less its distance from `local` bounds the distance there;
        // the largest of the eight is the tightest (within half a cell's diagonal).
        let mut clearance = f32::NEG_INFINITY;
        let mut near = false;
        for (c, o) in CORNERS.into_iter().enumerate() {
            let d = corners[o].distance;
            near |= d != FAR;
            clearance = clearance.max(self.decode(d) - offset(c));
        }
        let clearance = clearance - self.surface_gap;
        // Nothing within h of any corner: every corner's terms are zero, and so is the
        // interpolation.
        if !near {
            return (MapTerms::default(), clearance);
        }
        // The 16-bit terms summed in the nodes' units, scaled once at the end (the
        // interpolation is linear).
        let (mut density, mut out, mut taylor) = (0.0f32, [0.0f32; 5], 0.0f32);
        for (c, offset) in CORNERS.into_iter().enumerate() {
            let (di, dj, dk) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
            let w = corner_weight(c, t);
            let node = &corners[offset];
            let q = node.terms.map(f32::from);
            density += w * node.density;
            for (o, v) in out.iter_mut().zip(q) {
                *o += w * v;
            }
            // The corner's first-order Taylor term of D at the point (its gradient part).
            let d = (t - Vec3::new(di as f32, dj as f32, dk as f32)) * self.cell;
            taylor += w * (q[0] * d.x + q[1] * d.y + q[2] * d.z);
        }
        let s = &self.scale;
        let terms = MapTerms {
            density_fraction: density + 0.5 * s[0] * taylor,
            density_gradient: Vec3::new(out[0], out[1], out[2]) * s[0],
            density_laplacian: out[3] * s[3],
            viscous_weight: out[4] * s[4],
        };
        (terms, clearance)
    }

    /// Asks the processor to bring the nodes a lookup at `local` reads into the cache (a
    /// particle a few ahead of the one being looked up), so that their misses overlap.
    #[inline(always)]
    pub fn prefetch(&self, local: Vec3) {
        #[cfg(target_arch = "x86_64")]
        if let Some((Some((base, cell)), _)) = self.cell_of(local)
            && !self.is_far(cell)
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            for o in [CORNERS[0], CORNERS[2], CORNERS[4], CORNERS[6]] {
                let row = self.nodes[base + o..=base + o + 1].as_ptr();
                // SAFETY: a prefetch reads nothing and cannot fault; both addresses lie in
                // `nodes` (the slice above checked it).
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>(row.cast());
                    _mm_prefetch::<_MM_HINT_T0>(row.add(1).cast());
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = local;
    }

    /// Whether the stored cell `cell` (its index among the stored bricks' cells, as
    /// [`Self::cell_of`] gives it) has all eight nodes far.
    #[inline(always)]
    fn is_far(&self, cell: usize) -> bool {
        (self.far[cell / 64] >> (cell % 64)) & 1 == 1
    }

    /// The cell holding `local`: the index in `nodes` of its lowest node and the cell's
    /// index among the stored bricks' cells ([`Self::is_far`]), `None` where its brick is
    /// not stored; and the point's fraction across it. `None` outside the map.
    #[inline(always)]
    fn cell_of(&self, local: Vec3) -> Option<(Option<(usize, usize)>, Vec3)> {
        let f = (local - self.origin) * self.inv_cell;
        let [nx, ny, nz] = self.dims;
        if !(f.x >= 0.0 && f.y >= 0.0 && f.z >= 0.0) {
            return None;
        }
        let (i, j, k) = (f.x as usize, f.y as usize, f.z as usize);
        if i + 1 >= nx || j + 1 >= ny || k + 1 >= nz {
            return None;
        }
        let t = f - Vec3::new(i as f32, j as f32, k as f32);
        let [bx, by, _] = self.bricks;
        let brick = self.table[i / BRICK + bx * (j / BRICK + by * (k / BRICK))];
        let (a, b, c) = (i % BRICK, j % BRICK, k % BRICK);
        let stored = (brick != EMPTY).then(|| {
            (
                brick as usize * BRICK_NODES + a + SIDE * (b + SIDE * c),
                brick as usize * BRICK_CELLS + a + BRICK * (b + BRICK * c),
            )
        });
        Some((stored, t))
    }
}

/// The quadrature of [`BoundaryMap::solid`]: the kernel's support around a point in rays of
/// even solid angle (a Fibonacci sphere), each cut where the shape's chords end, and the
/// radial integrals of `W r²`, `W' r²` and `∇²W r²` over the chords read from cumulative
/// tables (`∫_B f = Σ_rays (4π / rays) ∫_chord f(r) r² dr`).
struct SolidQuadrature {
    h: f32,
    directions: Vec<Vec3>,
    /// Cumulative `∫_0^r (W, W', ∇²W) s² ds` at `r = h k / (len − 1)`.
    table: Vec<[f64; 3]>,
}

/// Rays of the solid quadrature.
pub const SOLID_RAYS: usize = 256;

/// The most nodes a solid map has at the samples' [`NODES_PER_H`] before it takes coarser
/// ones (down to [`MIN_NODES_PER_H`]): its quadrature costs 256 rays a node where the shape
/// has no symmetry to tabulate (a box; a ball, capsule or cylinder reads its profile), so
/// a large body gets h/5 (the unit test holds `D` within 0.3 % of ρ0 and `∇D` within 5 %
/// there, 2 % at h/8) and a small one, whose floating height the node spacing sets most (a
/// cube of 2.5 spacings on its solid under Müller's method: 7.1 % off Archimedes at h/8, 9.0
/// % at h/5), h/8.
pub const SOLID_MAX_NODES: usize = 150_000;

impl SolidQuadrature {
    fn new(kernels: &Kernels, rays: usize) -> Self {
        let h = kernels.h;
        let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
        let directions = (0..rays)
            .map(|k| {
                let y = 1.0 - (k as f32 + 0.5) * 2.0 / rays as f32;
                let r = (1.0 - y * y).max(0.0).sqrt();
                let phi = golden * k as f32;
                Vec3::new(r * phi.cos(), y, r * phi.sin())
            })
            .collect();
        let n = 4097;
        let sub = 8;
        let dr = h as f64 / ((n - 1) * sub) as f64;
        let mut table = vec![[0.0f64; 3]; n];
        let mut acc = [0.0f64; 3];
        for (k, entry) in table.iter_mut().enumerate().skip(1) {
            for q in 0..sub {
                let r = ((k - 1) * sub + q) as f64 * dr + 0.5 * dr;
                let r2 = (r * r) as f32;
                let w = kernels.poly6_inside(r2) as f64;
                let dw = kernels.poly6_grad_factor(r2) as f64 * r;
                let lap = kernels.poly6_laplacian(r2) as f64;
                acc[0] += w * r * r * dr;
                acc[1] += dw * r * r * dr;
                acc[2] += lap * r * r * dr;
            }
            *entry = acc;
        }
        Self {
            h,
            directions,
            table,
        }
    }

    /// The cumulative integrals at radius `r` (linear between the table's entries).
    fn cumulative(&self, r: f32) -> [f64; 3] {
        let f = (r / self.h).clamp(0.0, 1.0) as f64 * (self.table.len() - 1) as f64;
        let k = (f as usize).min(self.table.len() - 2);
        let t = f - k as f64;
        let (a, b) = (self.table[k], self.table[k + 1]);
        [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ]
    }

    /// `[D, ∇D, ∇²D]` at `p` of `shape`'s material (collider frame).
    fn integrate(&self, p: Vec3, shape: &Shape) -> [f32; 5] {
        let weight = 4.0 * std::f64::consts::PI / self.directions.len() as f64;
        let (mut d, mut g, mut lap) = (0.0f64, [0.0f64; 3], 0.0f64);
        for &u in &self.directions {
            let (mut sum_w, mut sum_dw, mut sum_lap) = (0.0, 0.0, 0.0);
            shape.chords(p, u, self.h, |a, b| {
                let (ca, cb) = (self.cumulative(a), self.cumulative(b));
                sum_w += cb[0] - ca[0];
                sum_dw += cb[1] - ca[1];
                sum_lap += cb[2] - ca[2];
            });
            d += sum_w;
            // ∇_x W(x − y) at y = x + r u is −W'(r) u.
            for (gq, uq) in g.iter_mut().zip([u.x, u.y, u.z]) {
                *gq -= sum_dw * uq as f64;
            }
            lap += sum_lap;
        }
        [
            (d * weight) as f32,
            (g[0] * weight) as f32,
            (g[1] * weight) as f32,
            (g[2] * weight) as f32,
            (lap * weight) as f32,
        ]
    }
}

/// Entries of a [`SolidProfile`] per h along each of its axes: a ball's radial profile
/// and a capsule's or cylinder's table in (distance from the axis, height).
const PROFILE_PER_H: [f32; 2] = [128.0, 32.0];

/// A curved primitive's solid terms by its symmetry, for [`BoundaryMap::solid`]'s nodes:
/// [`SolidQuadrature::integrate`] tabulated once where the terms depend on fewer than three
/// coordinates, and read back by linear interpolation. A ball's `D` and `∇²D` depend on the
/// distance r from its centre alone and `∇D` points along `r̂`; a capsule's and a
/// cylinder's (axis y) on the distance ρ from the axis and |y|, `∇D` in the plane of the
/// axis, mirrored below the middle. The quadrature at every node within h of the surface
/// (at h = 6 cm: 58 000 nodes for a ball of 15 cm radius, 15 000-19 000 for a capsule or
/// cylinder of 5 cm) becomes 240-260 evaluations for a ball and 4 200-4 400 for those two;
/// `a_solid_map_gives_the_kernel_integrals_over_the_body` holds every shape's map to the
/// quadrature at 4096 rays.
enum SolidProfile {
    /// `[D, ∇D·r̂, ∇²D]` at `r = r0 + k step`.
    Radial {
        r0: f32,
        step: f32,
        rows: Vec<[f32; 3]>,
    },
    /// `[D, ∇D·ρ̂, ∇D·ŷ, ∇²D]` at `(ρ, |y|) = (i, j) step`, `i` fastest, `width` a row.
    Axial {
        step: f32,
        width: usize,
        table: Vec<[f32; 4]>,
    },
}

impl SolidProfile {
    /// The profile of `shape`, or `None` for one without these symmetries (a box) or whose
    /// table would take more than `most` entries (a long, wide cylinder at a small h: the
    /// nodes' own quadrature is then cheaper).
    fn new(quad: &SolidQuadrature, shape: &Shape, most: usize) -> Option<Self> {
        match *shape {
            Shape::Ball { radius } => Self::radial(quad, shape, radius, most),
            // The axial table reaches h beyond the shape's extent along y.
            Shape::Capsule {
                half_height,
                radius,
            } => Self::axial(quad, shape, radius, half_height + radius, most),
            Shape::Cylinder {
                half_height,
                radius,
            } => Self::axial(quad, shape, radius, half_height, most),
            _ => None,
        }
    }

    /// A ball's profile over the radii within h of its surface (the nodes that take terms
    /// have a sample, on the surface, within h).
    fn radial(quad: &SolidQuadrature, ball: &Shape, radius: f32, most: usize) -> Option<Self> {
        let (h, step) = (quad.h, quad.h / PROFILE_PER_H[0]);
        let r0 = (radius - h - step).max(0.0);
        let count = ((radius + h + step - r0) / step).ceil() as usize + 2;
        if count > most {
            return None;
        }
        let rows = (0..count)
            .into_par_iter()
            .map(|k| {
                let t = quad.integrate(Vec3::X * (r0 + k as f32 * step), ball);
                [t[0], t[1], t[4]]
            })
            .collect();
        Some(Self::Radial { r0, step, rows })
    }

    /// The table of a body about the y axis of `radius` and reaching `half_length` along
    /// it, over (ρ, |y|) up to h beyond both.
    fn axial(
        quad: &SolidQuadrature,
        shape: &Shape,
        radius: f32,
        half_length: f32,
        most: usize,
    ) -> Option<Self> {
        let (h, step) = (quad.h, quad.h / PROFILE_PER_H[1]);
        let width = ((radius + h + step) / step).ceil() as usize + 2;
        let height = ((half_length + h + step) / step).ceil() as usize + 2;
        if width.saturating_mul(height) > most {
            return None;
        }
        let table = (0..width * height)
            .into_par_iter()
            .map(|c| {
                let p = Vec3::new((c % width) as f32, (c / width) as f32, 0.0) * step;
                let t = quad.integrate(p, shape);
                [t[0], t[1], t[2], t[4]]
            })
            .collect();
        Some(Self::Axial { step, width, table })
    }

    /// `[D, ∇D, ∇²D]` at `p` (collider frame), as [`SolidQuadrature::integrate`] gives them.
    fn terms(&self, p: Vec3) -> [f32; 5] {
        match self {
            Self::Radial { r0, step, rows } => {
                let r = p.length();
                let (k, t) = table_cell((r - r0) / step, rows.len());
                let [d, g, lap] = lerp(rows[k], rows[k + 1], t);
                let dir = if r > 0.0 { p / r } else { Vec3::ZERO };
                [d, g * dir.x, g * dir.y, g * dir.z, lap]
            }
            Self::Axial { step, width, table } => {
                let height = table.len() / width;
                let rho = (p.x * p.x + p.z * p.z).sqrt();
                let (i, ti) = table_cell(rho / step, *width);
                let (j, tj) = table_cell(p.y.abs() / step, height);
                let at = |i: usize, j: usize| table[j * width + i];
                let [d, gr, gy, lap] = lerp(
                    lerp(at(i, j), at(i + 1, j), ti),
                    lerp(at(i, j + 1), at(i + 1, j + 1), ti),
                    tj,
                );
                let (cx, cz) = if rho > 0.0 {
                    (p.x / rho, p.z / rho)
                } else {
                    (0.0, 0.0)
                };
                [d, gr * cx, gy * p.y.signum(), gr * cz, lap]
            }
        }
    }
}

/// The entry `k` below `f` (in entries) of a table of `n ≥ 2` and the fraction `t` on to
/// `k + 1`, clamped to the table's ends.
fn table_cell(f: f32, n: usize) -> (usize, f32) {
    let f = f.clamp(0.0, (n - 1) as f32);
    let k = (f as usize).min(n - 2);
    (k, f - k as f32)
}

/// `a + t (b − a)`, entry by entry.
fn lerp<const N: usize>(a: [f32; N], b: [f32; N], t: f32) -> [f32; N] {
    std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
}

/// The trilinear weight of a cell's corner c (= di + 2 dj + 4 dk) at fraction `t` across it.
#[inline(always)]
fn corner_weight(c: usize, t: Vec3) -> f32 {
    (if c & 1 == 1 { t.x } else { 1.0 - t.x })
        * (if c & 2 == 2 { t.y } else { 1.0 - t.y })
        * (if c & 4 == 4 { t.z } else { 1.0 - t.z })
}

/// `[D, dD/ds, d²D/ds²]` of the half-space behind a plane at signed distance `s` (positive
/// on the fluid's side): the box walls' continuum `Φ(s)`, `−Ψ(s)` and `Φ''(s)` in closed
/// form ([`Kernels::poly6_half_space`] and its kin), continued inside the wall (`s < 0`) by
/// `Φ(−s) = 1 − Φ(s)`. Along the direction `s` grows in, `dD/ds` is `∇D` (it points into
/// the wall); `Φ''` is `∇²D` of a flat wall.
pub fn half_space_terms(kernels: &Kernels, s: f32) -> [f32; 3] {
    let d = s.abs();
    let (phi, psi, lap) = (
        kernels.poly6_half_space(d),
        kernels.poly6_plane(d),
        kernels.poly6_half_space_laplacian(d),
    );
    if s >= 0.0 {
        [phi, -psi, lap]
    } else {
        [1.0 - phi, -psi, -lap]
    }
}

/// The scale `γ/Ψ(0)` of a flat sampled sheet's `D` against [`sheet_terms`], with the γ
/// that makes the sheet and the half-space agree at `first` (the samples' calibration).
fn sheet_scale(kernels: &Kernels, first: f32) -> f32 {
    let plane0 = kernels.poly6_plane(0.0);
    let gamma = kernels.poly6_half_space(first) / (kernels.poly6_plane(first) / plane0);
    gamma / plane0
}

/// What [`BoundaryMap::continuum`] adds to the samples' `[D, ∇D, ∇²D]` at signed distance
/// `s` from the surface, `n` the direction `s` grows in: the half-space's terms less a flat
/// sampled sheet's, `scale` ([`sheet_scale`]) times [`sheet_terms`].
fn continuum_correction(kernels: &Kernels, scale: f32, s: f32, n: Vec3) -> [f32; 5] {
    let [density, slope, curvature] = half_space_terms(kernels, s);
    let [sheet, sheet_slope, sheet_curvature] = sheet_terms(kernels, s);
    let g = n * (slope - scale * sheet_slope);
    [
        density - scale * sheet,
        g.x,
        g.y,
        g.z,
        curvature - scale * sheet_curvature,
    ]
}

/// [`BoundaryMap::continuum`]'s terms at `p` without the grid: the samples' sums there and
/// the correction for `signed` (`p`'s signed distance and its direction; `None`: farther
/// than h). The reference the map is tested against.
pub fn continuum_terms(
    grid: &NeighbourGrid,
    points: &[Vec3],
    volumes: &[f32],
    kernels: &Kernels,
    first: f32,
    signed: Option<(f32, Vec3)>,
    p: Vec3,
) -> MapTerms {
    let mut t = sampled_terms(grid, points, volumes, kernels, p);
    if let Some((s, n)) = signed {
        let [d, gx, gy, gz, lap] = continuum_correction(kernels, sheet_scale(kernels, first), s, n);
        t.density_fraction += d;
        t.density_gradient += Vec3::new(gx, gy, gz);
        t.density_laplacian += lap;
    }
    t
}

/// `[Ψ(|s|), d/ds, d²/ds²]` of poly6's plane integral ([`Kernels::poly6_plane`]) at signed
/// distance `s`: a flat sheet of samples' `D` up to its scale (even in `s`, smooth at 0).
/// `Ψ' = −Φ''`, `Ψ'' = −Φ''' = −315/(32 h³) (1 − q²)² (1 − 7q²)`.
fn sheet_terms(kernels: &Kernels, s: f32) -> [f32; 3] {
    let h = kernels.h;
    let d = s.abs();
    if d >= h {
        return [0.0; 3];
    }
    let q = d / h;
    let a = 1.0 - q * q;
    [
        kernels.poly6_plane(d),
        -kernels.poly6_half_space_laplacian(d) * s.signum(),
        -315.0 / (32.0 * h * h * h) * a * a * (1.0 - 7.0 * q * q),
    ]
}

/// A distance `d` as a byte: [`FAR`] from h on, else `d` rounded down to a step (at most
/// 254 steps = h, so the byte decodes to a lower bound of `d`).
fn quantise(d: f32, h: f32, step: f32) -> u8 {
    if d >= h {
        FAR
    } else {
        // Shaved by a millionth, so that the division's rounding never rounds up past d.
        ((d / step * (1.0 - 1e-6)).floor().max(0.0) as u32).min(FAR as u32 - 1) as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::FluidParams;
    use crate::sph::rigid::{RigidBoundary, Shape};

    /// The largest errors of `map` against the sampled sums at 4000 points outside `shape`
    /// and within h of its samples: |ΔD| (of ρ0), and |Δ∇D|, |Δ∇²D|, Δ(viscosity weight) as
    /// fractions of their largest values.
    fn errors(map: &BoundaryMap, rb: &RigidBoundary, kernels: &Kernels) -> [f32; 4] {
        let (points, volumes, h) = (rb.points(), rb.volumes(), kernels.h);
        let mut grid = NeighbourGrid::new();
        grid.build_cells(points, h, false);
        let mut max = [0.0f32; 3];
        let mut errs = [0.0f32; 4];
        // A fixed pseudo-random sequence of points within h of the samples' bounds.
        let (lo, hi) = rb.local_bounds;
        let mut seed = 12345u32;
        let mut rand = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        for _ in 0..4000 {
            let u = Vec3::new(rand(), rand(), rand());
            let p = lo - Vec3::splat(h) + u * (hi - lo + Vec3::splat(2.0 * h));
            // Where particles are: outside the body.
            if rb.shape().contains(p) {
                continue;
            }
            let want = sampled_terms(&grid, points, volumes, kernels, p);
            let got = map.terms(p);
            max[0] = max[0].max(want.density_gradient.length());
            max[1] = max[1].max(want.density_laplacian.abs());
            max[2] = max[2].max(want.viscous_weight);
            errs[0] = errs[0].max((got.density_fraction - want.density_fraction).abs());
            errs[1] = errs[1].max((got.density_gradient - want.density_gradient).length());
            errs[2] = errs[2].max((got.density_laplacian - want.density_laplacian).abs());
            errs[3] = errs[3].max((got.viscous_weight - want.viscous_weight).abs());
        }
        [
            errs[0],
            errs[1] / max[0],
            errs[2] / max[1],
            errs[3] / max[2],
        ]
    }

    /// The maps' build a row at a time against each node's own search of the samples' grid
    /// (`sampled_terms_and_nearest`, the reference): every term within 1e-5 of its largest
    /// value and the nearest sample's distance, on rows through, beside and beyond a ball, a
    /// box, a capsule and a thin plate (its samples in few buckets), none NaN.
    #[test]
    fn a_row_of_nodes_sums_what_each_node_sums_alone() {
        let params = FluidParams::water_with_spacing(0.03);
        let kernels = Kernels::new(params.smoothing_radius);
        let h = kernels.h;
        let shapes = [
            Shape::Ball { radius: 0.05 },
            Shape::Cuboid {
                half_extents: Vec3::new(0.1, 0.04, 0.06),
            },
            Shape::Capsule {
                half_height: 0.05,
                radius: 0.035,
            },
            Shape::Cuboid {
                half_extents: Vec3::new(0.15, 0.01, 0.12),
            },
        ];
        for shape in shapes {
            let rb = RigidBoundary::new(shape.clone(), &params).unwrap();
            let (points, volumes) = (rb.points(), rb.volumes());
            let mut grid = NeighbourGrid::new();
            grid.build_cells(points, h, false);
            let (lo, hi) = rb.local_bounds;
            let columns = Columns::new(points, volumes, lo, h);
            let mut near = RowSamples::default();
            let cell = h / 7.3;
            let n = ((hi.x - lo.x + 2.0 * h) / cell) as usize + 2;
            let (mut worst, mut scale, mut nearest_off) = ([0.0f32; 4], [0.0f32; 4], 0.0f32);
            // Rows through the body, past its edges and out of reach (nothing within h).
            for (fy, fz) in [(0.5, 0.5), (0.1, 0.9), (-0.2, 0.5), (0.5, 1.3), (1.9, 1.9)] {
                let start = Vec3::new(
                    lo.x - h - 0.37 * cell,
                    lo.y + fy * (hi.y - lo.y),
                    lo.z + fz * (hi.z - lo.z),
                );
                columns.row(start, cell, n, &kernels, &mut near, |i, t, nearest| {
                    let p = start + Vec3::X * (i as f32 * cell);
                    let (want, want_nearest) =
                        sampled_terms_and_nearest(&grid, points, volumes, &kernels, p);
                    let d = [
                        (t.density_fraction - want.density_fraction).abs(),
                        (t.density_gradient - want.density_gradient).length(),
                        (t.density_laplacian - want.density_laplacian).abs(),
                        (t.viscous_weight - want.viscous_weight).abs(),
                    ];
                    let m = [
                        want.density_fraction.abs(),
                        want.density_gradient.length(),
                        want.density_laplacian.abs(),
                        want.viscous_weight.abs(),
                    ];
                    for k in 0..4 {
                        // NaN counts as the worst (`max` would pass it over).
                        worst[k] = if d[k].is_nan() {
                            f32::INFINITY
                        } else {
                            worst[k].max(d[k])
                        };
                        scale[k] = scale[k].max(m[k]);
                    }
                    let off = (nearest - want_nearest).abs();
                    nearest_off = if off.is_nan() {
                        f32::INFINITY
                    } else {
                        nearest_off.max(off)
                    };
                });
            }
            assert!(
                scale[0] > 0.1,
                "{shape:?}: the rows never came near the samples"
            );
            for k in 0..4 {
                assert!(
                    worst[k] <= 1e-5 * scale[k],
                    "{shape:?}: term {k} of a row's nodes off by {} against their own sums (largest {})",
                    worst[k],
                    scale[k]
                );
            }
            assert!(
                nearest_off <= 1e-6 * h * h,
                "{shape:?}: the nearest sample's squared distance off by {nearest_off}"
            );
        }
    }

    /// A thin wall (a spacing thick, as a glass's) and a ball: at the default resolution
    /// (h/8) D within 0.05 % of ρ0 of the sampled sums, the gradient within 4 % of its largest
    /// value, the Laplacian within 8 % and the viscosity weight within 3 %; at the coarsest
    /// (h/5) within 0.1 %, 9 %, 15 % and 5 %.
    #[test]
    fn a_map_gives_the_sampled_sums_of_its_collider_outside_it() {
        let params = FluidParams::water();
        let kernels = Kernels::new(params.smoothing_radius);
        for shape in [
            Shape::Cuboid {
                half_extents: Vec3::new(0.15, 0.01, 0.12),
            },
            Shape::Ball { radius: 0.07 },
        ] {
            let rb = RigidBoundary::new(shape.clone(), &params).unwrap();
            for (per_h, bounds) in [
                (NODES_PER_H, [5e-4, 0.04, 0.08, 0.03]),
                (MIN_NODES_PER_H, [1e-3, 0.09, 0.15, 0.05]),
            ] {
                let map = BoundaryMap::with_resolution(rb.points(), rb.volumes(), &kernels, per_h)
                    .expect("a small map");
                let got = errors(&map, &rb, &kernels);
                eprintln!(
                    "{shape:?}, h/{per_h}: {} nodes; |ΔD| ≤ {:.5}, |Δ∇D| ≤ {:.2} %, Δ∇²D ≤ {:.2} %, Δviscosity ≤ {:.2} %",
                    map.node_count(),
                    got[0],
                    100.0 * got[1],
                    100.0 * got[2],
                    100.0 * got[3]
                );
                for (k, name) in ["D (of ρ0)", "∇D", "∇²D", "viscosity weight"]
                    .iter()
                    .enumerate()
                {
                    assert!(
                        got[k] < bounds[k],
                        "{shape:?}, h/{per_h}: {name} off by {:.5} (bound {})",
                        got[k],
                        bounds[k]
                    );
                }
                // Farther than h from every sample: nothing.
                let far = rb.local_bounds.1 + Vec3::splat(1.01 * kernels.h);
                assert_eq!(map.terms(far), MapTerms::default());
                let bound = map.sample_distance_at_least(far);
                assert!(
                    bound >= kernels.h - map.cell() * 3f32.sqrt() - 1e-6,
                    "{shape:?}: {bound} at h from the samples"
                );
                assert_eq!(
                    map.sample_distance_at_least(far + Vec3::splat(kernels.h)),
                    f32::INFINITY
                );
                // The distance bound is a lower bound, and not a loose one.
                let mut grid = NeighbourGrid::new();
                grid.build_cells(rb.points(), kernels.h, false);
                let mut slack = 0.0f32;
                for k in 0..500 {
                    let u = spread(k);
                    let (lo, hi) = rb.local_bounds;
                    let p = lo + u * (hi - lo);
                    let mut nearest = f32::INFINITY;
                    grid.for_each_within(p, kernels.h, |_, r2| nearest = nearest.min(r2.sqrt()));
                    if nearest < 0.9 * kernels.h {
                        let bound = map.sample_distance_at_least(p);
                        assert!(
                            bound <= nearest,
                            "{shape:?}: distance bound {bound} above the nearest sample's {nearest}"
                        );
                        slack = slack.max(nearest - bound);
                        // The density stage's bound, from one corner, holds the same way.
                        let (terms, clearance) = map.terms_and_clearance(p);
                        let clearance = clearance + map.surface_gap;
                        assert!(
                            clearance <= nearest
                                && nearest - clearance < 2.0 * map.cell() * 3f32.sqrt(),
                            "{shape:?}: clearance {clearance} against the nearest sample's {nearest}"
                        );
                        assert_eq!(terms, map.terms(p));
                    }
                }
                assert!(
                    slack < 2.0 * map.cell() * 3f32.sqrt(),
                    "{shape:?}: the distance bound is {slack} loose"
                );
            }
        }
    }

    /// A solid map against what it tabulates: beside a large box's face (outside, and inside
    /// the face, where the safety net puts particles) `D` is the walls' half-space integral
    /// `Φ(d)` within 0.3 % of ρ0 and `∇D` is `Ψ(d)` along the face's inward normal within 4 %
    /// of Ψ(0); for every primitive the map is within 0.3 % of ρ0 and 5 % of the largest
    /// gradient of the quadrature at 4096 rays; beside a ball of radius h/2 `D` is
    /// within 0.3 % of ρ0 of a midpoint lattice sum over the ball (h/64 cells).
    #[test]
    fn a_solid_map_gives_the_kernel_integrals_over_the_body() {
        let params = FluidParams::water();
        let kernels = Kernels::new(params.smoothing_radius);
        let h = kernels.h;
        let half = Vec3::new(0.1, 0.06, 0.08);
        let cube = Shape::Cuboid { half_extents: half };
        let rb = RigidBoundary::new(cube.clone(), &params).unwrap();
        let map = BoundaryMap::solid(rb.points(), rb.volumes(), &kernels, &cube).expect("a map");
        for k in 0..24 {
            // From 0.3 h inside the top face to 0.9 h above it, near its centre.
            let d = -0.3 * h + 1.2 * h * k as f32 / 23.0;
            let p = Vec3::new(0.01, half.y + d, -0.02);
            let t = map.terms(p);
            let (want, push) = if d >= 0.0 {
                (kernels.poly6_half_space(d), kernels.poly6_plane(d))
            } else {
                (1.0 - kernels.poly6_half_space(-d), kernels.poly6_plane(-d))
            };
            assert!(
                (t.density_fraction - want).abs() < 3e-3,
                "{d:.4} m from the face: D {} against Φ {want}",
                t.density_fraction
            );
            let g = t.density_gradient;
            assert!(
                (g - Vec3::new(0.0, -push, 0.0)).length() < 0.04 * kernels.poly6_plane(0.0),
                "{d:.4} m from the face: ∇D {g} against {}",
                -push
            );
        }
        // Every shape against the quadrature at 4096 rays, at points outside it within h.
        for shape in Shape::one_of_each()
            .into_iter()
            .filter(|s| !matches!(s, Shape::TriMesh { .. }))
        {
            let rb = RigidBoundary::new(shape.clone(), &params).unwrap();
            // The map directly: free boxes take their samples' sums (see `super`).
            let map = BoundaryMap::solid(rb.points(), rb.volumes(), &kernels, &shape)
                .expect("a small map");
            let (lo, hi) = rb.local_bounds;
            let (mut err_d, mut err_g, mut max_g) = (0.0f32, 0.0f32, 0.0f32);
            for k in 0..400 {
                let p = lo - Vec3::splat(h) + spread(k) * (hi - lo + Vec3::splat(2.0 * h));
                if shape.contains(p) {
                    continue;
                }
                let (got, want) = (map.terms(p), solid_terms(&shape, &kernels, p, 4096));
                err_d = err_d.max((got.density_fraction - want.density_fraction).abs());
                err_g = err_g.max((got.density_gradient - want.density_gradient).length());
                max_g = max_g.max(want.density_gradient.length());
            }
            eprintln!(
                "{shape:?}: {} nodes, |ΔD| ≤ {err_d:.5}, |Δ∇D| ≤ {:.2} %",
                map.node_count(),
                100.0 * err_g / max_g
            );
            assert!(
                err_d < 3e-3 && err_g < 0.05 * max_g,
                "{shape:?}: map against the quadrature: |ΔD| {err_d}, |Δ∇D| {err_g} of {max_g}"
            );
        }
        let radius = 0.5 * h;
        let ball = RigidBoundary::new(Shape::Ball { radius }, &params).unwrap();
        let map = ball.solid_map().expect("a small map");
        let n = 64;
        let cell = h / n as f32;
        let oracle = |p: Vec3| {
            let mut sum = 0.0f64;
            let m = (radius / cell).ceil() as i32;
            for i in -m..m {
                for j in -m..m {
                    for l in -m..m {
                        let y = (Vec3::new(i as f32, j as f32, l as f32) + 0.5) * cell;
                        let r2 = (p - y).length_squared();
                        if y.length() < radius && r2 < h * h {
                            sum += kernels.poly6_inside(r2) as f64;
                        }
                    }
                }
            }
            (sum * (cell as f64).powi(3)) as f32
        };
        for k in 0..12 {
            let u = spread(k) * 2.0 - Vec3::ONE;
            let p = u.normalize() * (radius + 0.1 * h + 0.8 * h * k as f32 / 11.0);
            let (got, want) = (map.terms(p).density_fraction, oracle(p));
            assert!(
                (got - want).abs() < 3e-3,
                "{:.4} m from the ball's centre: D {got} against the lattice's {want}",
                p.length()
            );
        }
    }

    #[test]
    fn a_solid_profile_gives_the_quadrature_at_each_point() {
        let kernels = Kernels::new(FluidParams::water().smoothing_radius);
        let quad = SolidQuadrature::new(&kernels, SOLID_RAYS);
        let fine = SolidQuadrature::new(&kernels, 4096);
        for shape in Shape::one_of_each() {
            let Some(profile) = SolidProfile::new(&quad, &shape, usize::MAX) else {
                // A box's or a mesh's terms have no symmetry to tabulate.
                assert!(
                    matches!(shape, Shape::Cuboid { .. } | Shape::TriMesh { .. }),
                    "{shape:?}: a curved primitive has a profile"
                );
                continue;
            };
            assert!(
                SolidProfile::new(&quad, &shape, 100).is_none(),
                "{shape:?}: a table larger than the nodes it serves is not built"
            );
            // The largest error of the profile and of the quadrature itself at 256 rays,
            // against 4096 rays: D, |∇D|, ∇²D.
            let (mut table, mut direct, mut largest) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
            let mut tested = 0;
            // Points of the whole box around the shape (every octant), off its axes too.
            for k in 0..600 {
                let p = (spread(k) * 2.0 - Vec3::ONE) * 0.12;
                let want = fine.integrate(p, &shape);
                if want[0] == 0.0 || want[0] > 0.999 {
                    continue; // beyond h outside, or deep inside: no surface within h
                }
                tested += 1;
                let g = |t: [f32; 5]| Vec3::new(t[1], t[2], t[3]);
                let errors = |t: [f32; 5]| {
                    [
                        (t[0] - want[0]).abs(),
                        (g(t) - g(want)).length(),
                        (t[4] - want[4]).abs(),
                    ]
                };
                let (a, b) = (errors(profile.terms(p)), errors(quad.integrate(p, &shape)));
                for q in 0..3 {
                    table[q] = table[q].max(a[q]);
                    direct[q] = direct[q].max(b[q]);
                }
                let w = [want[0], g(want).length(), want[4].abs()];
                for (l, w) in largest.iter_mut().zip(w) {
                    *l = l.max(w);
                }
            }
            assert!(tested > 100, "{shape:?}: {tested} points near the surface");
            eprintln!("{shape:?}: profile {table:?}, direct {direct:?} of {largest:?}");
            // The profile reads the quadrature's ray noise at its own points instead of at
            // each node's, and adds its interpolation (the table's h/32 where the capsule's
            // ends meet its side: 0.7 % of the largest ∇²D more; a wrong mirror or axis would
            // be off by the terms themselves).
            for q in 0..3 {
                assert!(
                    table[q] <= direct[q] + 0.01 * largest[q],
                    "{shape:?}: term {q}: profile {} against the quadrature's {} (of {})",
                    table[q],
                    direct[q],
                    largest[q]
                );
            }
        }
    }

    /// The k-th point of a low-discrepancy sequence in the unit cube (golden-ratio and √2
    /// steps).
    fn spread(k: usize) -> Vec3 {
        Vec3::new(
            (k as f32 * 0.618_034).fract(),
            (k as f32 * 0.414_214).fract(),
            (k as f32 * 0.732_051).fract(),
        )
    }

    /// A triangle mesh's map holds the surface's own distance: its bound lies under the
    /// exact distance and within twice the interpolation's slack of it, at 2000 points within
    /// h of a box mesh.
    #[test]
    fn a_mesh_map_bounds_the_distance_to_its_surface() {
        let params = FluidParams::water();
        let kernels = Kernels::new(params.smoothing_radius);
        let h = kernels.h;
        let shape = Shape::box_mesh(Vec3::new(0.08, 0.05, 0.06));
        let rb = RigidBoundary::new(shape, &params).unwrap();
        let map = rb.map().expect("a small map");
        let exact = |p: Vec3| {
            // Distance to the box's surface, inside or out.
            let half = Vec3::new(0.08, 0.05, 0.06);
            let q = p.abs() - half;
            if q.max_element() > 0.0 {
                q.max(Vec3::ZERO).length()
            } else {
                -q.max_element()
            }
        };
        let (lo, hi) = rb.local_bounds;
        let mut slack = 0.0f32;
        for k in 0..2000 {
            let u = spread(k);
            let p = lo - Vec3::splat(h) + u * (hi - lo + Vec3::splat(2.0 * h));
            let d = exact(p);
            if d > 0.9 * h {
                continue;
            }
            let bound = map.surface_distance_at_least(p);
            assert!(
                bound <= d + 1e-6,
                "bound {bound} above the distance {d} at {p}"
            );
            slack = slack.max(d - bound);
            let clearance = map.terms_and_clearance(p).1;
            assert!(
                clearance <= d + 1e-6,
                "clearance {clearance} above the distance {d} at {p}"
            );
            slack = slack.max(d - clearance);
        }
        assert!(
            slack < 2.0 * map.cell() * 3f32.sqrt(),
            "the bound is up to {slack} under the distance (node spacing {})",
            map.cell()
        );
    }

    /// The half-space terms are the box walls' continuum: the closed forms against the box
    /// container's own table (a quadrature of h/32 cells, interpolated) within h of a wall,
    /// and inside the wall `D` rises to 1 with `∇D` still pointing into it.
    #[test]
    fn the_half_space_terms_are_the_box_walls() {
        let kernels = Kernels::new(0.04);
        let h = kernels.h;
        let walls = crate::sph::BoxContainer::new(Vec3::ZERO, Vec3::ONE, 0.0).unwrap();
        let (slope_max, lap_max) = (kernels.poly6_plane(0.0), 315.0 / (32.0 * h * h) * 0.33);
        let mut worst = [0.0f32; 3];
        for k in 0..40 {
            let d = h * k as f32 / 40.0;
            // Above the floor (s grows along +y), far from the other walls.
            let t = walls.wall_terms(Vec3::new(0.5, d, 0.5), &kernels).unwrap();
            let [density, slope, curvature] = half_space_terms(&kernels, d);
            let g = t.density_gradient;
            assert!(
                g.x.abs() + g.z.abs() < 1e-3 * slope_max,
                "{d} m above the floor: the walls' ∇D {g} has a tangential part"
            );
            worst[0] = worst[0].max((t.density_fraction - density).abs());
            worst[1] = worst[1].max((g.y - slope).abs() / slope_max);
            worst[2] = worst[2].max((t.density_laplacian - curvature).abs() / lap_max);
        }
        eprintln!("half-space terms against the box walls' table: {worst:?}");
        assert!(worst[0] < 5e-4, "D differs by up to {}", worst[0]);
        assert!(
            worst[1] < 3e-3,
            "∇D differs by up to {} of its largest",
            worst[1]
        );
        assert!(
            worst[2] < 5e-3,
            "∇²D differs by up to {} of its largest",
            worst[2]
        );
        let mut last = half_space_terms(&kernels, 0.0)[0];
        assert!((last - 0.5).abs() < 1e-6, "D at the face: {last}");
        for k in 1..=20 {
            let s = -h * k as f32 / 20.0;
            let [density, slope, _] = half_space_terms(&kernels, s);
            assert!(
                density > last && density <= 1.0,
                "D {density} at {s} m inside"
            );
            assert!(
                slope <= 0.0,
                "∇D turns out of the wall at {s} m inside: {slope}"
            );
            last = density;
        }
        assert!((last - 1.0).abs() < 1e-6, "D a support deep: {last}");
    }

    /// A triangle mesh's wall map gives the walls' continuum `Φ(s)` and its push near a face,
    /// in front of it and behind it (within the samples' discreteness), where the samples'
    /// own `D` falls to about half of it on their layer and their push to nothing.
    #[test]
    fn a_mesh_wall_map_gives_the_continuum_at_a_face() {
        let params = FluidParams::water();
        let kernels = Kernels::new(params.smoothing_radius);
        let h = kernels.h;
        let half = Vec3::new(0.08, 0.05, 0.06);
        let shape = Shape::box_mesh(half);
        let rb = RigidBoundary::new(shape, &params).unwrap();
        let (wall, samples) = (rb.wall_map().expect("a small map"), rb.map().unwrap());
        let slope_max = kernels.poly6_plane(0.0);
        let at = |s: f32| Vec3::new(0.013, half.y + s, -0.021);
        let on_layer = samples.terms(at(0.0));
        assert!(
            on_layer.density_fraction < 0.6 * 0.5
                && on_layer.density_gradient.y.abs() < 0.05 * slope_max,
            "the samples on their layer: D {}, ∇D·n {}",
            on_layer.density_fraction,
            on_layer.density_gradient.y
        );
        let mut worst = [0.0f32; 3];
        for k in 0..60 {
            // From a quarter of h inside the top face to 0.95 h above it, off its centre.
            let s = -0.25 * h + 1.2 * h * k as f32 / 59.0;
            let t = wall.terms(at(s));
            let [density, slope, _] = half_space_terms(&kernels, s);
            let g = t.density_gradient;
            worst[0] = worst[0].max((t.density_fraction - density).abs());
            worst[1] = worst[1].max((g.y - slope).abs() / slope_max);
            worst[2] = worst[2].max((g.x.abs() + g.z.abs()) / slope_max);
        }
        eprintln!(
            "wall map against the continuum at a face: |ΔD|, |Δ∇D·n|, tangential ≤ {worst:?}"
        );
        // The samples' discreteness: their D at the first layer is 0.011 below Φ there.
        assert!(worst[0] < 0.02, "D up to {} off Φ", worst[0]);
        assert!(
            worst[1] < 0.05,
            "∇D·n up to {} of its largest off the continuum's",
            worst[1]
        );
        // The samples' ripple along the face (their spacing is a third of the fluid's).
        assert!(
            worst[2] < 0.05,
            "∇D's tangential part up to {} of the largest",
            worst[2]
        );
    }

    /// A glass's wall map against its reference (the samples' sums and the correction at
    /// the point, [`continuum_terms`]) within h of its surface, its wall's inner half left
    /// out (where the nearest face flips from one side of the wall to the other): the nodes'
    /// interpolation error. Where the floor meets the side wall, and inside the rim's
    /// corners, the nearest face flips too and the reference's `∇D` jumps, which the nodes
    /// smooth over: the largest errors are there (measured: a thousandth of the points 0.01
    /// off in `D`, 0.7 of the largest `∇D` in its gradient), so quantiles are held.
    #[test]
    fn a_glass_wall_map_matches_its_reference() {
        let params = FluidParams::water();
        let kernels = Kernels::new(params.smoothing_radius);
        let (h, s) = (kernels.h, params.spacing);
        let first = 0.5 * s;
        let shape = Shape::glass(0.08, 0.12, s, 48).unwrap();
        let rb = RigidBoundary::new(shape.clone(), &params).unwrap();
        let Shape::TriMesh {
            vertices,
            triangles,
        } = &shape
        else {
            panic!("a glass is a mesh");
        };
        let mesh = crate::sph::rigid::mesh::MeshQuery::new(vertices, triangles, h);
        let map = rb.wall_map().expect("a map");
        let mut grid = NeighbourGrid::new();
        grid.build_cells(rb.points(), h, true);
        let slope_max = kernels.poly6_plane(0.0);
        let (lo, hi) = rb.local_bounds;
        let (mut density, mut gradient) = (Vec::new(), Vec::new());
        for k in 0..20000 {
            let p = lo - Vec3::splat(h) + spread(k) * (hi - lo + Vec3::splat(2.0 * h));
            let Some((d, n)) = mesh.signed_distance(p) else {
                continue;
            };
            if d < -0.25 * s || d > 0.95 * h {
                continue;
            }
            let want = continuum_terms(
                &grid,
                rb.points(),
                rb.volumes(),
                &kernels,
                first,
                Some((d, n)),
                p,
            );
            let got = map.terms(p);
            density.push((got.density_fraction - want.density_fraction).abs());
            gradient.push((got.density_gradient - want.density_gradient).length() / slope_max);
        }
        let quantile = |v: &mut Vec<f32>, q: f32| {
            v.sort_by(f32::total_cmp);
            v[((v.len() - 1) as f32 * q) as usize]
        };
        let n = density.len();
        let (d_99, d_max) = (quantile(&mut density, 0.99), quantile(&mut density, 1.0));
        let (g_50, g_95) = (quantile(&mut gradient, 0.5), quantile(&mut gradient, 0.95));
        let g_max = quantile(&mut gradient, 1.0);
        eprintln!(
            "glass wall map, {n} points (nodes {} m apart): |ΔD| ≤ {d_99} at 99 %, {d_max} at \
             all; |Δ∇D| ≤ {g_50} at half, {g_95} at 95 %, {g_max} at all",
            map.cell()
        );
        assert!(n > 2000, "only {n} points near the glass");
        assert!(
            d_99 < 5e-3,
            "D off its reference by more than {d_99} at 1 % of the points"
        );
        assert!(
            g_50 < 0.01,
            "∇D off its reference by more than {g_50} of its largest at half the points"
        );
        assert!(
            g_95 < 0.07,
            "∇D off its reference by more than {g_95} of its largest at 5 % of the points"
        );
    }

    #[test]
    fn a_map_too_large_is_refused() {
        let kernels = Kernels::new(0.04);
        let points = [Vec3::ZERO, Vec3::new(10.0, 10.0, 10.0)];
        assert!(BoundaryMap::new(&points, &[1e-6, 1e-6], &kernels).is_none());
    }

    /// The far mask marks exactly the stored cells whose eight nodes are far, and a lookup
    /// in one gives what the corners' loop gives there: zero terms and, to the bit, the
    /// nearest corner's h less its offset (the largest of `h − offset` over the corners).
    #[test]
    fn the_far_mask_marks_the_cells_with_every_node_far() {
        let params = FluidParams::water();
        let shape = Shape::box_mesh(Vec3::new(0.08, 0.05, 0.06));
        let rb = RigidBoundary::new(shape, &params).unwrap();
        let map = rb.wall_map().expect("a small map");
        let (mut far, mut near) = (0, 0);
        for (slot, brick) in map.nodes.chunks(BRICK_NODES).enumerate() {
            for c in 0..BRICK_CELLS {
                let low = cell_low_node(c);
                let all_far = CORNERS.iter().all(|&o| brick[low + o].distance == FAR);
                assert_eq!(
                    map.is_far(slot * BRICK_CELLS + c),
                    all_far,
                    "brick {slot}, cell {c}"
                );
                if all_far { far += 1 } else { near += 1 }
            }
        }
        assert!(far > 1000 && near > 1000, "{far} far cells, {near} near");
        // A lattice of points over the map's bounds: those in far cells of stored bricks.
        let extent = Vec3::new(0.08, 0.05, 0.06) + Vec3::splat(2.0 * params.smoothing_radius);
        let mut checked = 0;
        for k in 0..27_000 {
            let f = Vec3::new((k % 30) as f32, (k / 30 % 30) as f32, (k / 900) as f32) / 29.0;
            let p = extent * (2.0 * f - Vec3::ONE) * 0.999;
            let Some((Some((base, cell)), t)) = map.cell_of(p) else {
                continue;
            };
            if !map.is_far(cell) {
                continue;
            }
            let corners = CORNERS.map(|o| map.nodes[base + o].distance);
            assert!(corners.iter().all(|&d| d == FAR));
            let by_corners = (0..8)
                .map(|c| {
                    let corner =
                        Vec3::new((c & 1) as f32, ((c >> 1) & 1) as f32, ((c >> 2) & 1) as f32);
                    map.decode(FAR) - (t - corner).length() * map.cell
                })
                .fold(f32::NEG_INFINITY, f32::max)
                - map.surface_gap;
            let (terms, clearance) = map.terms_and_clearance(p);
            assert_eq!(terms, MapTerms::default(), "at {p}");
            assert_eq!(clearance.to_bits(), by_corners.to_bits(), "at {p}");
            checked += 1;
        }
        assert!(
            checked > 500,
            "only {checked} points in far cells of stored bricks"
        );
    }
}
