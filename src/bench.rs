//! The step benchmark: particle-steps per second of the whole step and of each stage, for a
//! dam break of N particles (what `tidepool bench` prints and docs/benchmarks.md records).

use crate::sph::particles::PermuteScratch;
use crate::sph::{
    CellOrdering, FluidParams, FluidStats, Solver, StageTimings, StepError, scenario,
};
use std::fmt::Write;
use std::time::Duration;

/// One measured row.
#[derive(Clone, Debug)]
pub struct BenchRow {
    /// Particles.
    pub particles: usize,
    /// Steps timed.
    pub steps: usize,
    /// Neighbours per particle (mean, last step).
    pub neighbours_per_particle: f64,
    /// Summed stage timings over the timed steps.
    pub timings: StageTimings,
    /// Mean density error at the end, per cent (a sanity check that the run was physical).
    pub density_error_mean_pct: f64,
}

impl BenchRow {
    /// Particle-steps per second for a stage time summed over `steps`.
    pub fn rate(&self, d: Duration) -> f64 {
        (self.particles * self.steps) as f64 / d.as_secs_f64().max(1e-12)
    }

    /// Nanoseconds per particle-step of the whole step.
    pub fn ns_per_particle_step(&self) -> f64 {
        self.timings.total().as_secs_f64() * 1e9 / (self.particles * self.steps) as f64
    }
}

/// How a benchmark run is set up.
#[derive(Clone, Copy, Debug)]
pub struct BenchConfig {
    /// Untimed steps first (so the column is moving).
    pub warmup: usize,
    /// Timed steps.
    pub steps: usize,
    /// Grid memory layout.
    pub ordering: CellOrdering,
    /// Use rayon's pool.
    pub parallel: bool,
    /// Start from the particles in a random memory order, as in a fluid that has mixed for a
    /// long time (the lattice a scene starts from is already in near cell order).
    pub shuffle: bool,
}

/// Runs a dam break of about `n` particles as `config` says.
pub fn run(n: usize, config: BenchConfig) -> Result<BenchRow, Box<dyn std::error::Error>> {
    let BenchConfig {
        warmup,
        steps,
        ordering,
        parallel,
        shuffle,
    } = config;
    let params = FluidParams {
        ordering,
        parallel,
        ..FluidParams::water()
    };
    let mut s = scenario::dam_break(params, n)?;
    if shuffle {
        let mut order: Vec<u32> = (0..s.fluid.len() as u32).collect();
        let mut seed = 0x9E37_79B9_7F4A_7C15_u64;
        for i in (1..order.len()).rev() {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            order.swap(i, (seed >> 33) as usize % (i + 1));
        }
        s.fluid
            .particles
            .permute(&order, &mut PermuteScratch::default(), false);
    }
    let mut solver = Solver::new();
    let mut step = |solver: &mut Solver| -> Result<(), StepError> {
        solver.step(&mut s.fluid, &s.container, &[])
    };
    for _ in 0..warmup {
        step(&mut solver)?;
    }
    solver.reset_timings();
    for _ in 0..steps {
        step(&mut solver)?;
    }
    let stats = FluidStats::measure(&s.fluid, &s.container);
    Ok(BenchRow {
        particles: s.fluid.len(),
        steps,
        neighbours_per_particle: solver.grid().neighbour_pairs() as f64
            / s.fluid.len().max(1) as f64,
        timings: solver.total,
        density_error_mean_pct: stats.density_error_mean_pct,
    })
}

/// The rows as a Markdown table (million particle-steps per second per stage).
pub fn markdown(rows: &[BenchRow]) -> String {
    let mut s = String::new();
    s.push_str("| particles | neighbours/particle | step Mp·steps/s | steps/s | ns per particle-step | neighbours | density | forces | integrate | density error % |\n");
    s.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        let t = &r.timings;
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.2} | {:.1} | {:.0} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            r.particles,
            r.neighbours_per_particle,
            r.rate(t.total()) / 1e6,
            r.steps as f64 / t.total().as_secs_f64(),
            r.ns_per_particle_step(),
            r.rate(t.neighbours) / 1e6,
            r.rate(t.density) / 1e6,
            r.rate(t.forces) / 1e6,
            r.rate(t.integrate) / 1e6,
            r.density_error_mean_pct,
        );
    }
    s
}
