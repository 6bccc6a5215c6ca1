//! What every pass over a fluid's particles shares: the loops that run a per-particle
//! function on rayon's pool or on one thread, per-pair buffers split by particle, the values
//! the density pass leaves for the later passes, and the view of another fluid of the same
//! world that the passes read.

use super::boundary::WallTerms;
use super::grid::NeighbourGrid;
use super::kernel::Kernels;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Minimum work per rayon task.
pub(crate) const MIN_LEN: usize = 256;

/// Writes `f(i)` into `out[i]`, on rayon's pool or on this thread.
pub(crate) fn fill<T: Send>(parallel: bool, out: &mut [T], f: impl Fn(usize) -> T + Sync + Send) {
    if parallel {
        out.par_iter_mut()
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(|(i, o)| *o = f(i));
    } else {
        for (i, o) in out.iter_mut().enumerate() {
            *o = f(i);
        }
    }
}

/// Adds `f(i)` to `out[i]`, on rayon's pool or on this thread.
pub(crate) fn add_each(parallel: bool, out: &mut [Vec3], f: impl Fn(usize) -> Vec3 + Sync + Send) {
    if parallel {
        out.par_iter_mut()
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(|(i, o)| *o += f(i));
    } else {
        for (i, o) in out.iter_mut().enumerate() {
            *o += f(i);
        }
    }
}

/// Writes `f(i)` into `(a[i], b[i])`, on rayon's pool or on this thread (two outputs of one
/// pass: one parallel region instead of two).
pub(crate) fn fill2<A: Send, B: Send>(
    parallel: bool,
    a: &mut [A],
    b: &mut [B],
    f: impl Fn(usize) -> (A, B) + Sync + Send,
) {
    let run = |(i, (x, y)): (usize, (&mut A, &mut B))| (*x, *y) = f(i);
    if parallel {
        a.par_iter_mut()
            .zip(b.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(run);
    } else {
        a.iter_mut().zip(b.iter_mut()).enumerate().for_each(run);
    }
}

/// Writes `f(i, segment_i)` into `out[i]`, where `segment_i = buf[start[i]..start[i + 1]]`
/// is particle i's own part of a per-pair buffer (its neighbour-list entries), which `f` may
/// fill: per-pair data written in parallel without locks. `start` has `out.len() + 1` entries.
pub(crate) fn fill_segments<T: Send, R: Send>(
    parallel: bool,
    out: &mut [R],
    buf: &mut [T],
    start: &[u32],
    f: impl Fn(usize, &mut [T]) -> R + Sync + Send,
) {
    debug_assert_eq!(start.len(), out.len() + 1);
    let mut segments: Vec<&mut [T]> = Vec::with_capacity(out.len());
    let mut rest = buf;
    for w in start.windows(2) {
        let (a, b) = rest.split_at_mut((w[1] - w[0]) as usize);
        segments.push(a);
        rest = b;
    }
    let run = |(i, (o, seg)): (usize, (&mut R, &mut &mut [T]))| *o = f(i, seg);
    if parallel {
        out.par_iter_mut()
            .zip(segments.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(run);
    } else {
        out.iter_mut()
            .zip(segments.iter_mut())
            .enumerate()
            .for_each(run);
    }
}

/// `start` offsets of every particle's neighbour list in a per-pair buffer (prefix sums of
/// the list lengths, `n + 1` entries), for [`fill_segments`].
pub(crate) fn pair_offsets(grid: &NeighbourGrid, n: usize, start: &mut Vec<u32>) {
    start.clear();
    start.push(0);
    let mut total = 0u32;
    for i in 0..n {
        total += grid.neighbours(i).len() as u32;
        start.push(total);
    }
}

/// What another fluid of the same world lends to a fluid's passes: its neighbour grid
/// (after its neighbour stage) and its packed (x, p/ρ), (v, 1/ρ) (after its density stage).
/// Pairs of particles from two fluids use the larger of the two smoothing radii and the mean
/// viscosity, so the pair terms stay symmetric and momentum is conserved across fluids.
#[derive(Clone, Copy, Debug)]
pub struct FluidNeighbour<'a> {
    pub(crate) grid: &'a NeighbourGrid,
    pub(crate) passes: &'a PassScratch,
    pub(crate) mass: f32,
    pub(crate) kernels: Kernels,
    pub(crate) viscosity: f32,
    /// Whether `passes` hold this step's density and pressure.
    pub(crate) has_density: bool,
}

impl FluidNeighbour<'_> {
    /// Kernels for pairs between this fluid and one with kernels `own`.
    #[inline]
    pub(crate) fn pair_kernels(&self, own: &Kernels) -> Kernels {
        if self.kernels.h >= own.h {
            self.kernels
        } else {
            *own
        }
    }
}

/// Per-particle values the density pass leaves for the force pass: the wall terms and the
/// packed neighbour data (positions do not move in between). Reused from step to step.
#[derive(Clone, Debug, Default)]
pub struct PassScratch {
    pub(crate) walls: Vec<WallTerms>,
    /// Per particle (x, y, z, p/ρ) and (vx, vy, vz, 1/ρ): what a neighbour contributes to the
    /// force sums, in two aligned loads.
    pub(crate) position_pw: Vec<Vec4>,
    pub(crate) velocity_w: Vec<Vec4>,
}
