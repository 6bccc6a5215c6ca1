//! The step benchmark: particle-steps per second of the whole step and of each stage, for a
//! dam break of N particles (what `tidepool bench` prints and docs/performance.md records), and
//! the speed-versus-accuracy sweep of the pressure solvers ([`trade`]) and the price of each
//! model ([`models`]).

pub mod args;
pub mod buoyancy;
pub mod colliders;
pub mod models;
pub mod svg;
pub mod trade;

use crate::sph::particles::PermuteScratch;
use crate::sph::{
    CellOrdering, FluidParams, FluidStats, Solver, StageTimings, StepError, scenario,
};
use std::fmt::Write;
use std::time::Duration;

/// Why a benchmark stopped: the core refused its setup or a step, or its output could not be
/// written.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A fluid or scenario.
    #[error(transparent)]
    Fluid(#[from] crate::sph::FluidError),
    /// A step.
    #[error(transparent)]
    Step(#[from] StepError),
    /// Parameters.
    #[error(transparent)]
    Params(#[from] crate::sph::ParamError),
    /// A rigid body's shape.
    #[error(transparent)]
    Shape(#[from] crate::sph::rigid::ShapeError),
    /// A force field.
    #[error(transparent)]
    Field(#[from] crate::sph::fields::FieldError),
    /// A scene (the dam breaks as text with overrides).
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneErrors),
    /// The scene did not spawn in the plugin.
    #[cfg(feature = "bevy")]
    #[error(transparent)]
    Spawn(#[from] crate::plugin::SpawnError),
    /// A run went unstable (a body or the fluid diverged).
    #[error("unstable: {0}")]
    Unstable(String),
    /// The benchmark's own options do not fit together.
    #[error("{0}")]
    Options(String),
    /// An output file.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
}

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
    /// Wall-clock time of the timed steps, scheduling included (runs through the plugin).
    pub wall: Option<Duration>,
    /// Simulated seconds of the timed steps (runs through the plugin).
    pub sim_seconds: Option<f64>,
    /// The pressure method.
    pub solver: String,
    /// Mean pressure-solve iterations per step.
    pub iterations_per_step: f64,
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
pub fn run(n: usize, config: BenchConfig) -> Result<BenchRow, BenchError> {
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
    let mut iterations = 0u64;
    for _ in 0..steps {
        step(&mut solver)?;
        let l = solver.last_solve;
        iterations += (l.density_iterations + l.divergence_iterations) as u64;
    }
    let stats = FluidStats::measure(&s.fluid, &s.container);
    Ok(BenchRow {
        particles: s.fluid.len(),
        steps,
        neighbours_per_particle: solver.grid().neighbour_pairs() as f64
            / s.fluid.len().max(1) as f64,
        timings: solver.total,
        density_error_mean_pct: stats.density_error_mean_pct,
        wall: None,
        sim_seconds: None,
        solver: s.fluid.params().method.name().to_string(),
        iterations_per_step: iterations as f64 / steps.max(1) as f64,
    })
}

/// The fastest of `runs` runs of `run` by `cost` (ns per particle-step): the differences
/// between a benchmark's rows are often a few per cent of a step, below the run-to-run noise
/// of one run on a shared machine.
pub(crate) fn fastest_of<R>(
    runs: usize,
    mut run: impl FnMut() -> Result<R, BenchError>,
    cost: impl Fn(&R) -> f64,
) -> Result<Option<R>, BenchError> {
    let mut best: Option<R> = None;
    for _ in 0..runs {
        let row = run()?;
        if best.as_ref().is_none_or(|b| cost(&row) < cost(b)) {
            best = Some(row);
        }
    }
    Ok(best)
}

/// [`dam_break_scene`] as RON text, so that `--set` overrides apply to it as to a file.
pub fn dam_break_scene_text(n: usize) -> String {
    let s = FluidParams::water().spacing;
    let nx = ((n.max(2) as f32 / 2.0).cbrt().round() as usize).max(1);
    let w = nx as f32 * s;
    format!(
        "Scene(name: \"dam break, {n} particles\", container: (min: (0, 0, 0), max: ({}, {}, {w})), \
         fluids: [(name: \"water\", blocks: [(min: (0, 0, 0), max: ({w}, {}, {w}))])])",
        4.0 * w,
        2.5 * w,
        2.0 * w
    )
}

/// The dam break of [`scenario::dam_break`] as a scene: a column of about `n` particles.
pub fn dam_break_scene(n: usize) -> crate::scene::Scene {
    use crate::scene::{BlockSpec, ContainerSpec, FluidSpec, Scene};
    let s = FluidParams::water().spacing;
    let nx = ((n.max(2) as f32 / 2.0).cbrt().round() as usize).max(1);
    let w = nx as f32 * s;
    Scene {
        name: format!("dam break, {n} particles"),
        container: ContainerSpec {
            min: [0.0; 3],
            max: [4.0 * w, 2.5 * w, w],
            restitution: 0.0,
        },
        fluids: vec![FluidSpec {
            name: "water".into(),
            blocks: vec![BlockSpec {
                min: [0.0; 3],
                max: [w, 2.0 * w, w],
                velocity: [0.0; 3],
            }],
            ..Default::default()
        }],
        ..Default::default()
    }
}

/// Runs `scene` through the plugin in a headless app ([`crate::headless::app`]): `warmup`
/// untimed SPH steps, then at least `steps` timed ones (whole ticks of the schedule). The
/// stage times come from the plugin's report; `wall` includes the scheduling.
#[cfg(feature = "bevy")]
pub fn run_scene(
    scene: &crate::scene::Scene,
    warmup: usize,
    steps: usize,
) -> Result<BenchRow, BenchError> {
    use crate::plugin::{FluidClock, FluidReport};
    let mut app = crate::headless::app(scene, crate::headless::DEFAULT_TICK)?;
    let steps_done = |app: &bevy::app::App| app.world().resource::<FluidClock>().steps;
    while steps_done(&app) < warmup as u64 {
        app.update();
    }
    let r0 = app.world().resource::<FluidReport>().clone();
    let t0 = web_time::Instant::now();
    while steps_done(&app) < (warmup + steps) as u64 {
        app.update();
    }
    let wall = t0.elapsed();
    let r1 = app.world().resource::<FluidReport>().clone();
    let ms = |a: f64, b: f64| Duration::from_secs_f64(((a - b) / 1e3).max(0.0));
    Ok(BenchRow {
        particles: r1.particles,
        steps: (r1.steps - r0.steps) as usize,
        neighbours_per_particle: r1.neighbours_per_particle,
        timings: StageTimings {
            neighbours: ms(r1.total.neighbours, r0.total.neighbours),
            density: ms(r1.total.density, r0.total.density),
            forces: ms(r1.total.forces, r0.total.forces),
            pressure: ms(r1.total.pressure, r0.total.pressure),
            integrate: ms(r1.total.integrate, r0.total.integrate),
        },
        density_error_mean_pct: r1.density_error_mean_pct,
        wall: Some(wall),
        sim_seconds: Some(r1.time - r0.time),
        solver: r1.solver.clone(),
        iterations_per_step: (r1.iterations - r0.iterations) as f64
            / (r1.steps - r0.steps).max(1) as f64,
    })
}

/// The rows as a Markdown table (million particle-steps per second per stage).
pub fn markdown(rows: &[BenchRow]) -> String {
    let mut s = String::new();
    let with_wall = rows.iter().any(|r| r.wall.is_some());
    s.push_str("| solver | particles | neighbours/particle | step Mp·steps/s | steps/s | ns per particle-step | neighbours | density | forces | pressure | integrate | iterations/step | density error % |");
    s.push_str(if with_wall {
        " wall Mp·steps/s | real time × |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    } else {
        "\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    });
    for r in rows {
        let t = &r.timings;
        let _ = write!(
            s,
            "| {} | {} | {:.1} | {:.2} | {:.1} | {:.0} | {:.2} | {:.2} | {:.2} | {} | {:.2} | {:.1} | {:.2} |",
            r.solver,
            r.particles,
            r.neighbours_per_particle,
            r.rate(t.total()) / 1e6,
            r.steps as f64 / t.total().as_secs_f64(),
            r.ns_per_particle_step(),
            r.rate(t.neighbours) / 1e6,
            r.rate(t.density) / 1e6,
            r.rate(t.forces) / 1e6,
            if t.pressure.is_zero() {
                "—".to_string()
            } else {
                format!("{:.2}", r.rate(t.pressure) / 1e6)
            },
            r.rate(t.integrate) / 1e6,
            r.iterations_per_step,
            r.density_error_mean_pct,
        );
        match r.wall {
            Some(w) => {
                let rtf = r.sim_seconds.unwrap_or(0.0) / w.as_secs_f64().max(1e-12);
                let _ = writeln!(s, " {:.2} | {rtf:.2} |", r.rate(w) / 1e6);
            }
            None if with_wall => s.push_str(" |\n"),
            None => s.push('\n'),
        }
    }
    s
}

/// One row of the surface benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceRow {
    /// Particles of the dam break.
    pub particles: usize,
    /// Marching-cubes cell in metres.
    pub cell: f32,
    /// Triangles of the surface.
    pub triangles: usize,
    /// Grid points at which the colour field was evaluated.
    pub grid_points: usize,
    /// Median wall time of one surface extraction (field grid, walk, mesh).
    pub median: Duration,
    /// Fastest extraction.
    pub min: Duration,
    /// Mean time building the field's particle grid.
    pub grid: Duration,
    /// Mean time of the walk (field values, cells, triangles).
    pub walk: Duration,
}

/// Times the surface of a dam break of about `n` particles, 0.25 s after the dam broke, at
/// cell h/2: the median of `frames` extractions after two warm-up ones (the workspace
/// reused, as a frame loop does).
pub fn surface(n: usize, frames: usize) -> Result<SurfaceRow, BenchError> {
    use crate::surface::{SurfaceMesh, SurfaceMesher};
    let mut s = scenario::dam_break(FluidParams::water(), n)?;
    let mut solver = Solver::new();
    for _ in 0..250 {
        solver.step(&mut s.fluid, &s.container, &[])?;
    }
    let mut mesher = SurfaceMesher::for_fluid(&s.fluid);
    let mut mesh = SurfaceMesh::default();
    for _ in 0..2 {
        mesher.mesh(&s.fluid, &mut mesh);
    }
    let (mut grid, mut walk) = (Duration::ZERO, Duration::ZERO);
    let mut times: Vec<Duration> = (0..frames.max(1))
        .map(|_| {
            let t0 = web_time::Instant::now();
            mesher.mesh(&s.fluid, &mut mesh);
            grid += mesher.last_timings.0;
            walk += mesher.last_timings.1;
            t0.elapsed()
        })
        .collect();
    let count = frames.max(1) as u32;
    times.sort_unstable();
    Ok(SurfaceRow {
        particles: s.fluid.len(),
        cell: mesher.mesher.cell,
        triangles: mesh.triangles.len(),
        grid_points: mesher.mesher.evaluated_points(),
        median: times[times.len() / 2],
        min: times[0],
        grid: grid / count,
        walk: walk / count,
    })
}

/// The surface benchmark as a markdown table.
pub fn surface_markdown(rows: &[SurfaceRow]) -> String {
    let mut s = String::from(
        "| particles | cell (m) | triangles | grid points | median ms | min ms | particle grid ms | walk ms |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
            r.particles,
            r.cell,
            r.triangles,
            r.grid_points,
            r.median.as_secs_f64() * 1e3,
            r.min.as_secs_f64() * 1e3,
            r.grid.as_secs_f64() * 1e3,
            r.walk.as_secs_f64() * 1e3
        );
    }
    s
}
