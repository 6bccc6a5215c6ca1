//! Neighbour search on a uniform grid of cell size h (Müller et al. 2003, section 5).
//!
//! Each step:
//! 1. every particle gets the key of its cell, a Morton (Z-order) code of the cell's integer
//!    coordinates ([`CellOrdering::ZOrder`]) or a row-major code ([`CellOrdering::RowMajor`]);
//! 2. the particles are sorted by key and the particle arrays themselves are reordered
//!    ("copies of the particles in the cells"), so each cell is a contiguous run and cells near
//!    in space are near in memory;
//! 3. the non-empty cells go into a hash table keyed by cell code: memory grows with the
//!    number of particles, never with the extent of the domain (a particle 1 km away costs one
//!    cell, not a dense array over the bounding box);
//! 4. each cell gets the index runs of its 27 neighbour cells; their particles are gathered
//!    once per cell into a flat candidate buffer, and each particle of the cell gets the list
//!    of candidates closer than h.
//!
//! With a skin s (`FluidParams::neighbour_skin`, Verlet's lists), steps 1-4 run with cells and
//! candidate lists of radius h + s, and while no particle has moved s/2 since, later steps
//! skip them: each particle's exact list (closer than h now) is filtered out of its candidate
//! list, a scan of ~1.7× its neighbours instead of the ~200 particles of 27 cells, and the
//! particles are not resorted. The lists are the same exact lists either way. Whether a skin
//! pays is decided at each build from how far the particles moved per step: a flow that
//! would outrun it within two steps gets exact lists rebuilt every step, as without one.
//!
//! [`brute_force_neighbours`] is the O(n²) oracle the tests compare against.

use super::particles::{ParticleSet, PermuteScratch};
use glam::{Vec3, Vec3A};
use rayon::prelude::*;

/// How the cells of the neighbour grid are laid out in memory (paper section 5: particles are
/// stored as copies in cell order; a space-filling curve improves locality).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CellOrdering {
    /// Cells sorted along the Z-order (Morton) curve; particle arrays reordered each step.
    #[default]
    ZOrder,
    /// Cells sorted row by row (x fastest, then y, then z); particle arrays reordered each step.
    RowMajor,
    /// Particle arrays left in their original order; the grid refers to them by index.
    /// Kept as the baseline that measures what reordering buys.
    Unsorted,
}

/// Particles per neighbour-list chunk (the unit of parallel work).
const CHUNK: usize = 512;
/// Cell coordinates are clamped to ±2²⁰ cells (21 bits per axis in a 63-bit key). Clamping is
/// monotone and never widens a gap, so particles closer than h stay in adjacent cells and the
/// search stays exact even beyond this range (±42 km at h = 4 cm); it only gets slower there.
const COORD_LIMIT: i64 = (1 << 20) - 1;
const COORD_OFFSET: i64 = 1 << 20;
const EMPTY: u64 = u64::MAX;

/// Neighbour lists of a run of [`CHUNK`] consecutive particles.
#[derive(Clone, Debug, Default)]
struct NeighbourChunk {
    /// `offsets[l]..offsets[l + 1]` indexes `list` for the chunk's `l`-th particle.
    offsets: Vec<u32>,
    /// The lists, back to back; only ever grows (entries past the last offset are scratch).
    list: Vec<u32>,
    /// Positions and particle indices of the current cell's candidates.
    cand_position: Vec<Vec3A>,
    cand_index: Vec<u32>,
    /// With a skin: the lists within h + s of the last build (offsets and entries as above),
    /// from which each step's exact lists are filtered.
    skin_offsets: Vec<u32>,
    skin_list: Vec<u32>,
}

/// The index runs of the (at most 27) non-empty cells around one cell.
#[derive(Clone, Copy, Debug, Default)]
struct CellRuns {
    len: usize,
    runs: [(u32, u32); 27],
}

/// The grid and the neighbour lists of one fluid, reused from step to step (nothing is
/// allocated once the buffers have grown to the particle count).
#[derive(Clone, Debug, Default)]
pub struct NeighbourGrid {
    h: f32,
    /// Cell width and list radius of the last build: h + skin.
    cell: f32,
    /// The skin of the last build (0: exact lists, rebuilt every step).
    skin: f32,
    /// Positions at the last build with a skin, by particle index.
    built_at: Vec<Vec3A>,
    /// Steps the lists of the last build have served.
    served: u32,
    /// Rebuilds and reuses since creation (see [`NeighbourGrid::reuse_stats`]).
    builds: u64,
    reuses: u64,
    ordering: CellOrdering,
    /// (cell key, particle index), sorted by key (stable, so ties keep their order).
    sorted: Vec<(u64, u32)>,
    order: Vec<u32>,
    /// Positions by particle index, 16-byte aligned (one SSE load per candidate).
    aligned: Vec<Vec3A>,
    /// The same in sorted order (only for [`CellOrdering::Unsorted`]).
    sorted_aligned: Vec<Vec3A>,
    cell_key: Vec<u64>,
    cell_coord: Vec<[i64; 3]>,
    /// `cell_start[c]..cell_start[c + 1]`: the cell's run in sorted order.
    cell_start: Vec<u32>,
    /// Open-addressing table: (key, cell index).
    table: Vec<(u64, u32)>,
    /// Index runs (in sorted order) of the 27 cells around each cell.
    cell_runs: Vec<CellRuns>,
    /// Cell of each particle, by particle index.
    particle_cell: Vec<u32>,
    chunks: Vec<NeighbourChunk>,
    neighbour_pairs: usize,
}

impl NeighbourGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sorts `particles` into cell order (unless `ordering` is `Unsorted`) and builds the grid
    /// and the neighbour lists for radius `h`, or, with a `skin` (metres, ≥ 0) and while
    /// the lists of the last build still hold every pair closer than `h`, only refreshes the
    /// exact lists from them (see the module docs). Returns whether the particles were
    /// resorted (then [`NeighbourGrid::order`] is the permutation). After this call,
    /// [`NeighbourGrid::neighbours`] refers to the particles' current indices. Only the
    /// integrated state (ids, positions, velocities) is reordered: the derived fields are
    /// stale until the step's passes rewrite them, which [`crate::sph::Solver::step`] always
    /// does.
    pub(crate) fn rebuild(
        &mut self,
        particles: &mut ParticleSet,
        h: f32,
        skin: f32,
        ordering: CellOrdering,
        parallel: bool,
        scratch: &mut PermuteScratch,
    ) -> bool {
        let positions = &particles.position;
        // How far the particles moved since the last build (only where its lists could serve
        // again: same particles, radius and layout).
        let same = self.h == h
            && self.ordering == ordering
            && ordering != CellOrdering::Unsorted
            && self.built_at.len() == positions.len()
            && self.aligned.len() == positions.len()
            && !positions.is_empty();
        let moved = if same {
            max_displacement(&self.built_at, positions, parallel)
        } else {
            f32::INFINITY
        };
        if self.skin > 0.0 && moved < 0.5 * self.skin {
            self.served += 1;
            self.reuses += 1;
            self.refresh(positions, parallel);
            return false;
        }
        // A skin pays if it lasts at least two steps at the pace the particles moved since the
        // last build; a first build tries one, a change of particles (an emitter, a drain)
        // says nothing about the pace and gets exact lists.
        let pace = if same {
            moved / (self.served + 1) as f32
        } else if self.builds == 0 {
            0.0
        } else {
            f32::INFINITY
        };
        let skin = if skin > 0.0 && pace * 4.0 <= skin && ordering != CellOrdering::Unsorted {
            skin
        } else {
            0.0
        };
        self.served = 0;
        self.builds += 1;
        self.skin = skin;
        self.sort(&particles.position, h, ordering, parallel);
        let sorted = ordering != CellOrdering::Unsorted;
        if sorted {
            particles.permute_state(&self.order, scratch, parallel);
            // The arrays are now in sorted order: the sorted index of a particle is its index.
            for (k, e) in self.sorted.iter_mut().enumerate() {
                e.1 = k as u32;
            }
        }
        self.build(&particles.position, parallel, true);
        self.built_at.clear();
        if ordering != CellOrdering::Unsorted {
            self.built_at.extend_from_slice(&self.aligned);
        }
        if skin > 0.0 {
            self.filter_lists(parallel);
        }
        sorted
    }

    /// (Builds of the lists, steps that reused the last build's) since creation.
    pub fn reuse_stats(&self) -> (u64, u64) {
        (self.builds, self.reuses)
    }

    /// The skin of the last build, m (0: exact lists).
    pub fn skin(&self) -> f32 {
        self.skin
    }

    /// A reuse: the current positions, and the exact lists filtered from the skin's.
    fn refresh(&mut self, positions: &[Vec3], parallel: bool) {
        if parallel {
            self.aligned
                .par_iter_mut()
                .zip(positions.par_iter())
                .with_min_len(1024)
                .for_each(|(a, &p)| *a = Vec3A::from(p));
        } else {
            for (a, &p) in self.aligned.iter_mut().zip(positions) {
                *a = Vec3A::from(p);
            }
        }
        self.filter_lists(parallel);
    }

    /// Each particle's exact list: the entries of its skin list closer than h now.
    fn filter_lists(&mut self, parallel: bool) {
        let (h2, aligned) = (self.h * self.h, &self.aligned);
        let run = |(ci, chunk): (usize, &mut NeighbourChunk)| chunk.filter(ci, aligned, h2);
        if parallel {
            self.chunks.par_iter_mut().enumerate().for_each(run);
        } else {
            self.chunks.iter_mut().enumerate().for_each(run);
        }
        self.neighbour_pairs = self
            .chunks
            .iter()
            .map(|c| *c.offsets.last().unwrap_or(&0) as usize)
            .sum();
    }

    /// The permutation of the last [`NeighbourGrid::rebuild`]: new index `k` held old
    /// particle `order[k]` (for state that must follow the cell sort).
    pub(crate) fn order(&self) -> &[u32] {
        &self.order
    }

    /// Builds the grid and neighbour lists over `positions` as they are (no reordering), for
    /// radius `h`. Neighbour indices refer to `positions`.
    pub fn build_unsorted(&mut self, positions: &[Vec3], h: f32, parallel: bool) {
        self.skin = 0.0;
        self.built_at.clear();
        self.sort(positions, h, CellOrdering::Unsorted, parallel);
        self.build(positions, parallel, true);
    }

    /// Builds only the cells over `positions` as they are, for [`NeighbourGrid::for_each_within`]
    /// queries with radius up to `h` (no neighbour lists: [`NeighbourGrid::neighbours`] must
    /// not be called). Indices refer to `positions`. Used for the boundary particles of rigid bodies.
    pub fn build_cells(&mut self, positions: &[Vec3], h: f32, parallel: bool) {
        self.skin = 0.0;
        self.built_at.clear();
        self.sort(positions, h, CellOrdering::Unsorted, parallel);
        self.build(positions, parallel, false);
    }

    /// Neighbours of particle `i`: indices `j != i` with `|x_i − x_j|² < h²`, in a
    /// deterministic order.
    #[inline]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        let c = &self.chunks[i / CHUNK];
        let l = i % CHUNK;
        &c.list[c.offsets[l] as usize..c.offsets[l + 1] as usize]
    }

    /// The current positions by particle index (those of the last build or refresh), as
    /// aligned vectors (for the passes' neighbour loops).
    pub fn aligned_positions(&self) -> &[Vec3A] {
        &self.aligned
    }

    /// Number of ordered neighbour pairs (i, j) found by the last build.
    pub fn neighbour_pairs(&self) -> usize {
        self.neighbour_pairs
    }

    /// Number of non-empty cells of the last build.
    pub fn cell_count(&self) -> usize {
        self.cell_key.len()
    }

    /// The radius of the last build.
    pub fn radius(&self) -> f32 {
        self.h
    }

    /// Calls `f(j, r²)` for every particle `j` of the last build with `|p − x_j|² < r²`, for a
    /// point `p` that need not be one of the grid's particles and any radius `r` (the cells
    /// overlapping the ball are visited). Particles come in a fixed order for a given grid.
    /// Used by the coupling between fluids, whose smoothing radii may differ.
    pub fn for_each_within(&self, p: Vec3, r: f32, mut f: impl FnMut(usize, f32)) {
        if self.table.is_empty() || r.is_nan() || r <= 0.0 || !p.is_finite() {
            return;
        }
        let inv_cell = 1.0 / (self.cell as f64 * (1.0 + 1e-6));
        // The cells hold the positions of the last build: a particle within r now was within
        // r + s/2 then.
        let reach = r + 0.5 * self.skin;
        let lo = cell_coord(p - Vec3::splat(reach), inv_cell);
        let hi = cell_coord(p + Vec3::splat(reach), inv_cell);
        let morton = self.ordering != CellOrdering::RowMajor;
        let mask = self.table.len() - 1;
        let (r2, pa) = (r * r, Vec3A::from(p));
        let positions = if self.ordering == CellOrdering::Unsorted {
            &self.sorted_aligned
        } else {
            &self.aligned
        };
        let mut visit = |start: usize, end: usize| {
            for (k, x) in (start..end).zip(&positions[start..end]) {
                let d2 = (pa - *x).length_squared();
                if d2 < r2 {
                    let j = match self.ordering {
                        CellOrdering::Unsorted => self.order[k] as usize,
                        _ => k,
                    };
                    f(j, d2);
                }
            }
        };
        // Within a cell's width of a point in a non-empty cell: that cell's 27 runs, built with
        // the grid in the same (z, y, x) order, cost one hash lookup instead of 27.
        if reach <= self.cell {
            let c = cell_coord(p, inv_cell);
            if let Some(c) = lookup(&self.table, mask, cell_key(c, morton)) {
                let runs = &self.cell_runs[c];
                for &(start, end) in &runs.runs[..runs.len] {
                    visit(start as usize, end as usize);
                }
                return;
            }
        }
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let Some(c) = lookup(&self.table, mask, cell_key([x, y, z], morton)) else {
                        continue;
                    };
                    visit(self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
                }
            }
        }
    }

    /// Step 1 and 2: cell keys and the sorted order.
    fn sort(&mut self, positions: &[Vec3], h: f32, ordering: CellOrdering, parallel: bool) {
        self.h = h;
        self.cell = h + self.skin;
        self.ordering = ordering;
        // A cell a hair wider than h + s, with coordinates computed in f64: a pair the f32
        // distance test accepts is then never two cells apart.
        let inv_cell = 1.0 / (self.cell as f64 * (1.0 + 1e-6));
        let morton = ordering != CellOrdering::RowMajor;
        let key = |(i, p): (usize, &Vec3)| (cell_key(cell_coord(*p, inv_cell), morton), i as u32);
        self.sorted.clear();
        if parallel {
            self.sorted
                .par_extend(positions.par_iter().enumerate().map(key));
        } else {
            self.sorted.extend(positions.iter().enumerate().map(key));
        }
        // Stable sort: adaptive (nearly linear) on the almost-sorted keys of the last step.
        if parallel {
            self.sorted.par_sort_by_key(|e| e.0);
        } else {
            self.sorted.sort_by_key(|e| e.0);
        }
        self.order.clear();
        self.order.extend(self.sorted.iter().map(|e| e.1));
    }

    /// Steps 3 and 4, over positions in either sorted order (reordered arrays) or original order.
    fn build(&mut self, positions: &[Vec3], parallel: bool, lists: bool) {
        let n = positions.len();
        let inv_cell = 1.0 / (self.cell as f64 * (1.0 + 1e-6));

        // Cells: runs of equal keys.
        self.cell_key.clear();
        self.cell_coord.clear();
        self.cell_start.clear();
        self.particle_cell.clear();
        self.particle_cell.resize(n, 0);
        for (k, &(key, i)) in self.sorted.iter().enumerate() {
            if self.cell_key.last() != Some(&key) {
                self.cell_key.push(key);
                self.cell_coord
                    .push(cell_coord(positions[i as usize], inv_cell).map(|c| c - COORD_OFFSET));
                self.cell_start.push(k as u32);
            }
            self.particle_cell[i as usize] = (self.cell_key.len() - 1) as u32;
        }
        self.cell_start.push(n as u32);

        // Hash table over the non-empty cells (load factor ≤ 1/2).
        let cells = self.cell_key.len();
        let cap = (2 * cells).next_power_of_two().max(16);
        self.table.clear();
        self.table.resize(cap, (EMPTY, 0));
        let mask = cap - 1;
        for (c, &key) in self.cell_key.iter().enumerate() {
            let mut s = hash(key) & mask;
            while self.table[s].0 != EMPTY {
                s = (s + 1) & mask;
            }
            self.table[s] = (key, c as u32);
        }

        // The runs of the 27 cells around each cell, in a fixed (dz, dy, dx) order (in
        // parallel: one hash lookup per cell of the 3×3×3 block). Cells at the clamp limit can
        // name one cell twice; only there are duplicates looked for.
        let morton = self.ordering != CellOrdering::RowMajor;
        let (table, cell_coord, cell_start) = (&self.table, &self.cell_coord, &self.cell_start);
        let runs_of = |c: usize, out: &mut CellRuns| {
            let [x, y, z] = cell_coord[c];
            let at_limit = [x, y, z].iter().any(|v| v.abs() >= COORD_LIMIT);
            // The keys of the 27 cells from nine per-axis parts (a key is an OR of them).
            let part = |v: i64, d: i64, shift: u32| -> u64 {
                let c = ((v + d).clamp(-COORD_LIMIT, COORD_LIMIT) + COORD_OFFSET) as u64;
                if morton {
                    spread3(c) << shift
                } else {
                    c << (21 * shift)
                }
            };
            let px = [-1, 0, 1].map(|d| part(x, d, 0));
            let py = [-1, 0, 1].map(|d| part(y, d, 1));
            let pz = [-1, 0, 1].map(|d| part(z, d, 2));
            out.len = 0;
            for kz in pz {
                for ky in py {
                    for kx in px {
                        if let Some(nc) = lookup(table, mask, kx | ky | kz) {
                            let run = (cell_start[nc], cell_start[nc + 1]);
                            if !(at_limit && out.runs[..out.len].contains(&run)) {
                                out.runs[out.len] = run;
                                out.len += 1;
                            }
                        }
                    }
                }
            }
        };
        self.cell_runs.resize(cells, CellRuns::default());
        if parallel {
            self.cell_runs
                .par_iter_mut()
                .enumerate()
                .with_min_len(64)
                .for_each(|(c, out)| runs_of(c, out));
        } else {
            for (c, out) in self.cell_runs.iter_mut().enumerate() {
                runs_of(c, out);
            }
        }

        // Positions as aligned vectors (a copy costs less than the unaligned loads it saves in
        // the candidate loop and the passes), by particle index and, if the arrays are not
        // reordered, in sorted order too.
        let unsorted = self.ordering == CellOrdering::Unsorted;
        self.aligned.clear();
        if parallel {
            self.aligned
                .par_extend(positions.par_iter().map(|&p| Vec3A::from(p)));
        } else {
            self.aligned
                .extend(positions.iter().map(|&p| Vec3A::from(p)));
        }
        if unsorted {
            self.sorted_aligned.clear();
            let aligned = &self.aligned;
            self.sorted_aligned
                .extend(self.order.iter().map(|&i| aligned[i as usize]));
        }

        // Neighbour lists, chunk by chunk.
        let chunk_count = if lists { n.div_ceil(CHUNK) } else { 0 };
        self.chunks.resize_with(chunk_count, Default::default);
        self.chunks.truncate(chunk_count);
        let ctx = ListContext {
            h2: self.cell * self.cell,
            aligned: &self.aligned,
            sorted_position: if unsorted {
                &self.sorted_aligned
            } else {
                &self.aligned
            },
            order: if unsorted { Some(&self.order) } else { None },
            particle_cell: &self.particle_cell,
            cell_runs: &self.cell_runs,
        };
        if parallel {
            self.chunks
                .par_iter_mut()
                .enumerate()
                .for_each(|(ci, chunk)| ctx.fill(ci, chunk));
        } else {
            for (ci, chunk) in self.chunks.iter_mut().enumerate() {
                ctx.fill(ci, chunk);
            }
        }
        if self.skin > 0.0 {
            // These are the lists within h + s; the exact ones are filtered from them.
            for chunk in &mut self.chunks {
                std::mem::swap(&mut chunk.offsets, &mut chunk.skin_offsets);
                std::mem::swap(&mut chunk.list, &mut chunk.skin_list);
            }
        }
        self.neighbour_pairs = self
            .chunks
            .iter()
            .map(|c| *c.offsets.last().unwrap_or(&0) as usize)
            .sum();
    }
}

impl NeighbourChunk {
    /// The exact lists of the chunk `ci` (entries closer than `√h2` at `aligned`), filtered
    /// from its skin lists with the same branch-free compaction as [`ListContext::fill`].
    fn filter(&mut self, ci: usize, aligned: &[Vec3A], h2: f32) {
        let start = ci * CHUNK;
        let count = self.skin_offsets.len().saturating_sub(1);
        self.offsets.clear();
        self.offsets.push(0);
        let total = self.skin_offsets.last().copied().unwrap_or(0) as usize;
        if self.list.len() < total {
            self.list.resize(total, 0);
        }
        let mut used = 0;
        for l in 0..count {
            let xi = aligned[start + l];
            let (a, b) = (
                self.skin_offsets[l] as usize,
                self.skin_offsets[l + 1] as usize,
            );
            for &j in &self.skin_list[a..b] {
                let d2 = (xi - aligned[j as usize]).length_squared();
                self.list[used] = j;
                used += (d2 < h2) as usize;
            }
            self.offsets.push(used as u32);
        }
    }
}

/// How far any particle is from where it was: max |x − x0|, m (∞ if any is not finite).
fn max_displacement(before: &[Vec3A], now: &[Vec3], parallel: bool) -> f32 {
    let d2 = |(a, b): (&Vec3A, &Vec3)| {
        let d = (*a - Vec3A::from(*b)).length_squared();
        if d.is_nan() { f32::INFINITY } else { d }
    };
    let max2 = if parallel {
        before
            .par_iter()
            .zip(now.par_iter())
            .with_min_len(4096)
            .map(d2)
            .reduce(|| 0.0, f32::max)
    } else {
        before.iter().zip(now).map(d2).fold(0.0, f32::max)
    };
    max2.sqrt()
}

/// What a chunk's neighbour-list fill reads.
struct ListContext<'a> {
    h2: f32,
    aligned: &'a [Vec3A],
    sorted_position: &'a [Vec3A],
    order: Option<&'a [u32]>,
    particle_cell: &'a [u32],
    cell_runs: &'a [CellRuns],
}

impl ListContext<'_> {
    /// Neighbour lists of the chunk's particles. The candidates of a cell (the particles of its
    /// 27 neighbour cells, in run order) are gathered once into a flat, aligned buffer that all
    /// of the cell's particles then scan in one loop: no per-run overhead, whatever the number
    /// of runs the cell ordering leaves. Candidates keep their run order, so lists are identical
    /// whatever the threading.
    fn fill(&self, ci: usize, chunk: &mut NeighbourChunk) {
        let start = ci * CHUNK;
        let end = (start + CHUNK).min(self.aligned.len());
        chunk.offsets.clear();
        chunk.offsets.push(0);
        let mut used = 0;
        let mut gathered = u32::MAX;
        for i in start..end {
            let c = self.particle_cell[i];
            if c != gathered {
                self.gather(c as usize, chunk);
                gathered = c;
            }
            let xi = self.aligned[i];
            // Branch-free compaction straight into the list: write every candidate, advance
            // only past neighbours (a data-dependent branch here mispredicts on a good part of
            // the ~200 candidates). `list` only ever grows; `used` is its logical length.
            let n = chunk.cand_index.len();
            if chunk.list.len() < used + n {
                chunk.list.resize(used + n, 0);
            }
            let out = &mut chunk.list[used..used + n];
            let mut found = 0;
            for (xk, &j) in chunk.cand_position.iter().zip(&chunk.cand_index) {
                let d2 = (xi - *xk).length_squared();
                out[found] = j;
                found += (d2 < self.h2) as usize;
            }
            // The particle found itself (at distance 0, unless its position is not finite):
            // take it out here rather than test every candidate for it.
            if let Some(p) = out[..found].iter().position(|&j| j as usize == i) {
                out.copy_within(p + 1..found, p);
                found -= 1;
            }
            used += found;
            chunk.offsets.push(used as u32);
        }
    }

    /// Copies the candidates of cell `c` (positions and particle indices) into the chunk.
    fn gather(&self, c: usize, chunk: &mut NeighbourChunk) {
        chunk.cand_position.clear();
        chunk.cand_index.clear();
        let runs = &self.cell_runs[c];
        let runs = &runs.runs[..runs.len];
        for &(a, b) in runs {
            let (a, b) = (a as usize, b as usize);
            chunk
                .cand_position
                .extend_from_slice(&self.sorted_position[a..b]);
            match self.order {
                Some(order) => chunk.cand_index.extend_from_slice(&order[a..b]),
                None => chunk.cand_index.extend(a as u32..b as u32),
            }
        }
    }
}

/// Integer cell coordinates (offset to be non-negative), clamped to the key range.
#[inline]
fn cell_coord(p: Vec3, inv_cell: f64) -> [i64; 3] {
    [p.x, p.y, p.z].map(|v| {
        // `as` saturates and maps NaN to 0: a broken position cannot index out of range.
        let c = (v as f64 * inv_cell).floor() as i64;
        c.clamp(-COORD_LIMIT, COORD_LIMIT) + COORD_OFFSET
    })
}

/// Cell key: Morton code (interleaved bits) or row-major code of non-negative coordinates.
#[inline]
fn cell_key(c: [i64; 3], morton: bool) -> u64 {
    let [x, y, z] = c.map(|v| v as u64);
    if morton {
        spread3(x) | (spread3(y) << 1) | (spread3(z) << 2)
    } else {
        (z << 42) | (y << 21) | x
    }
}

/// Spreads the low 21 bits of `v` to every third bit (Morton encoding).
#[inline]
fn spread3(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

#[inline]
fn hash(key: u64) -> usize {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize
}

#[inline]
fn lookup(table: &[(u64, u32)], mask: usize, key: u64) -> Option<usize> {
    let mut s = hash(key) & mask;
    loop {
        let (k, c) = table[s];
        if k == key {
            return Some(c as usize);
        }
        if k == EMPTY {
            return None;
        }
        s = (s + 1) & mask;
    }
}

/// The O(n²) oracle: for each particle, the sorted indices of all others closer than `h`
/// (same `|x_i − x_j|² < h²` test as the grid).
pub fn brute_force_neighbours(positions: &[Vec3], h: f32) -> Vec<Vec<u32>> {
    let h2 = h * h;
    positions
        .iter()
        .enumerate()
        .map(|(i, &xi)| {
            positions
                .iter()
                .enumerate()
                .filter(|&(j, &xj)| j != i && (xi - xj).length_squared() < h2)
                .map(|(j, _)| j as u32)
                .collect()
        })
        .collect()
}

/// A reproducible uniform number in [0, 1) for the core's tests (a 64-bit LCG, Knuth's
/// MMIX constants).
#[cfg(test)]
pub(crate) fn lcg(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 40) as f32 / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_against_oracle(positions: &[Vec3], h: f32, what: &str) {
        let expected = brute_force_neighbours(positions, h);
        for parallel in [false, true] {
            let mut g = NeighbourGrid::new();
            g.build_unsorted(positions, h, parallel);
            for (i, exp) in expected.iter().enumerate() {
                let mut got = g.neighbours(i).to_vec();
                got.sort_unstable();
                assert_eq!(
                    &got, exp,
                    "{what}: neighbours of particle {i} at {} differ from brute force",
                    positions[i]
                );
            }
            let pairs: usize = expected.iter().map(Vec::len).sum();
            assert_eq!(g.neighbour_pairs(), pairs, "{what}: pair count");
        }
    }

    #[test]
    fn point_queries_match_brute_force() {
        let mut seed = 7;
        let positions: Vec<Vec3> = (0..2000)
            .map(|_| Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.5)
            .collect();
        let h = 0.04;
        for ordering in [
            CellOrdering::ZOrder,
            CellOrdering::RowMajor,
            CellOrdering::Unsorted,
        ] {
            let mut g = NeighbourGrid::new();
            let mut set = ParticleSet::new(positions.clone(), Vec3::ZERO);
            g.rebuild(
                &mut set,
                h,
                0.0,
                ordering,
                false,
                &mut PermuteScratch::default(),
            );
            // Indices refer to the reordered arrays (or the original ones, unsorted).
            let positions = &set.position;
            // Radii below, at and above the cell size (another fluid's h may be larger).
            for r in [0.01, 0.04, 0.1] {
                for q in 0..50 {
                    let p = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.6
                        - Vec3::splat(0.05);
                    let mut got = Vec::new();
                    g.for_each_within(p, r, |j, _| got.push(j));
                    got.sort_unstable();
                    let expected: Vec<usize> = (0..positions.len())
                        .filter(|&j| (p - positions[j]).length_squared() < r * r)
                        .collect();
                    assert_eq!(got, expected, "{ordering:?}, r = {r}, query {q} at {p}");
                }
            }
        }
    }

    #[test]
    fn matches_oracle_on_random_sets() {
        let mut seed = 7;
        for (n, extent) in [(10, 0.1), (500, 0.3), (2000, 0.5), (3000, 2.0)] {
            let pos: Vec<Vec3> = (0..n)
                .map(|_| {
                    Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * extent
                        - Vec3::splat(extent * 0.3)
                })
                .collect();
            check_against_oracle(&pos, 0.04, &format!("random n={n} extent={extent}"));
        }
    }

    #[test]
    fn pairs_exactly_h_apart_and_on_cell_borders() {
        let h = 0.04_f32;
        let mut pos = Vec::new();
        // Pairs exactly h apart along each axis, starting on cell borders and off them.
        for (k, base) in [0.0_f32, h, -h, 0.5 * h, 3.0 * h].iter().enumerate() {
            let o = Vec3::new(*base, k as f32 * 10.0 * h, 0.0);
            pos.push(o);
            pos.push(o + Vec3::X * h);
            pos.push(o + Vec3::Y * h);
            pos.push(o + Vec3::Z * h);
            pos.push(o + Vec3::X * (h * 0.99999));
            pos.push(o + Vec3::new(h, h, 0.0) * 0.70710677);
        }
        // A lattice with spacing h/2 laid exactly on cell borders.
        for i in -3..3 {
            for j in -3..3 {
                for l in -3..3 {
                    pos.push(Vec3::new(i as f32, j as f32 + 40.0, l as f32) * (0.5 * h));
                }
            }
        }
        check_against_oracle(&pos, h, "border pairs");
    }

    #[test]
    fn negative_coordinates() {
        let mut seed = 99;
        let pos: Vec<Vec3> = (0..1500)
            .map(|_| -Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.4 - 0.05)
            .collect();
        check_against_oracle(&pos, 0.04, "negative coordinates");
    }

    #[test]
    fn all_particles_in_one_cell() {
        let mut seed = 3;
        let pos: Vec<Vec3> = (0..600)
            .map(|_| Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.01 + 0.001)
            .collect();
        check_against_oracle(&pos, 0.04, "one cell");
        let mut g = NeighbourGrid::new();
        g.build_unsorted(&pos, 0.04, true);
        assert_eq!(g.cell_count(), 1, "all particles should share one cell");
    }

    #[test]
    fn very_sparse_set_far_away_allocates_little() {
        let mut pos = vec![
            Vec3::ZERO,
            Vec3::new(0.01, 0.0, 0.0),
            Vec3::new(1000.0, 0.0, 0.0),
            Vec3::new(1000.0, 0.02, 0.0),
            Vec3::new(-1000.0, 500.0, 1000.0),
            Vec3::new(1.0e7, -1.0e7, 3.0e6), // far beyond the key range: clamped, still exact
            Vec3::new(1.0e7, -1.0e7, 3.0e6 + 0.01),
        ];
        pos.push(Vec3::new(0.0, 1.0e6, 0.0));
        check_against_oracle(&pos, 0.04, "sparse");
        let mut g = NeighbourGrid::new();
        g.build_unsorted(&pos, 0.04, false);
        assert!(g.table.len() <= 64, "hash table grew to {}", g.table.len());
        assert!(g.cell_count() <= pos.len());
    }

    #[test]
    fn non_finite_positions_do_not_panic() {
        let pos = vec![
            Vec3::ZERO,
            Vec3::splat(f32::NAN),
            Vec3::splat(f32::INFINITY),
            Vec3::X * 0.01,
        ];
        let mut g = NeighbourGrid::new();
        g.build_unsorted(&pos, 0.04, true);
        assert_eq!(g.neighbours(0), &[3]);
        assert!(g.neighbours(1).is_empty(), "NaN has no neighbours");
    }

    /// With a skin, steps of small moves reuse the lists and steps of large ones rebuild them;
    /// either way every list equals the oracle's at the current positions, and so do point
    /// queries (which search the cells of the last build).
    #[test]
    fn lists_reused_within_the_skin_match_the_oracle() {
        let (h, skin) = (0.05, 0.01);
        let mut seed = 5;
        let pos: Vec<Vec3> = (0..3000)
            .map(|_| Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.5)
            .collect();
        let mut p = ParticleSet::new(pos, Vec3::ZERO);
        let mut g = NeighbourGrid::new();
        let mut scratch = PermuteScratch::default();
        // Moves per step as a fraction of the skin: reuses, then a jump that forces a build,
        // then the fast pace that turns the skin off, then slow again.
        let paces = [
            0.1, 0.1, 0.1, 0.1, 0.8, 0.1, 0.3, 0.3, 0.3, 0.05, 0.05, 0.05,
        ];
        let mut reuses_seen = 0;
        for (step, pace) in paces.iter().enumerate() {
            let (builds0, reuses0) = g.reuse_stats();
            let sorted = g.rebuild(
                &mut p,
                h,
                skin,
                CellOrdering::ZOrder,
                step % 2 == 0,
                &mut scratch,
            );
            let (builds1, reuses1) = g.reuse_stats();
            assert_eq!(
                builds1 + reuses1,
                builds0 + reuses0 + 1,
                "step {step}: one of the two"
            );
            assert_eq!(
                sorted,
                builds1 > builds0,
                "step {step}: resorted only on a build"
            );
            reuses_seen += reuses1 - reuses0;
            let expected = brute_force_neighbours(&p.position, h);
            let mut pairs = 0;
            for (i, want) in expected.iter().enumerate() {
                let mut got = g.neighbours(i).to_vec();
                got.sort_unstable();
                assert_eq!(
                    &got, want,
                    "step {step} (pace {pace}): list of particle {i}"
                );
                pairs += got.len();
                let mut queried = Vec::new();
                g.for_each_within(p.position[i], h, |j, _| queried.push(j as u32));
                queried.retain(|&j| j as usize != i);
                queried.sort_unstable();
                assert_eq!(&queried, want, "step {step}: point query at particle {i}");
            }
            assert_eq!(pairs, g.neighbour_pairs(), "step {step}: pair count");
            // Move every particle by `pace` × skin in a pseudo-random direction.
            for x in p.position.iter_mut() {
                let d = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) - 0.5;
                *x += d.normalize_or_zero() * (pace * skin);
            }
        }
        assert!(
            reuses_seen >= 4,
            "slow steps reused the lists: {reuses_seen} reuses"
        );
        // The 0.8 jump forced a build and the 0.3 pace outruns the skin within two steps, so
        // exact lists follow; the slow pace at the end brings the skin back.
        assert_eq!(g.skin(), skin, "the skin returns at a slow pace");
    }

    #[test]
    fn reordering_keeps_neighbour_sets() {
        let mut seed = 11;
        let pos: Vec<Vec3> = (0..4000)
            .map(|_| Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.6)
            .collect();
        let expected = brute_force_neighbours(&pos, 0.05);
        for ordering in [
            CellOrdering::ZOrder,
            CellOrdering::RowMajor,
            CellOrdering::Unsorted,
        ] {
            let mut p = ParticleSet::new(pos.clone(), Vec3::ZERO);
            let mut g = NeighbourGrid::new();
            g.rebuild(
                &mut p,
                0.05,
                0.0,
                ordering,
                true,
                &mut PermuteScratch::default(),
            );
            for k in 0..p.len() {
                let mut got: Vec<u32> = g.neighbours(k).iter().map(|&j| p.id[j as usize]).collect();
                got.sort_unstable();
                let id = p.id[k] as usize;
                assert_eq!(got, expected[id], "{ordering:?}: particle id {id}");
                assert_eq!(
                    p.position[k], pos[id],
                    "{ordering:?}: position moved with its id"
                );
            }
        }
    }

    #[test]
    fn z_order_keeps_cells_contiguous_and_morton_sorted() {
        // Morton codes of the 8 cells of a 2×2×2 block are consecutive.
        let mut keys: Vec<u64> = (0..8)
            .map(|i| {
                cell_key(
                    [(i & 1) as i64, ((i >> 1) & 1) as i64, ((i >> 2) & 1) as i64],
                    true,
                )
            })
            .collect();
        keys.sort_unstable();
        assert_eq!(keys, (0..8).collect::<Vec<u64>>());
        assert_eq!(spread3(0x1f_ffff).count_ones(), 21);
    }
}
