//! The speed-versus-accuracy trade (`tidepool bench trade`): every pressure solver over a
//! sweep of its knobs, on a resting tank and a dam break, measured for cost (wall seconds per
//! simulated second) and error (density, hydrostatic pressure at the floor, the dam break's
//! surge front against the finest run), written as CSV and as an SVG plot of cost against
//! error with the Pareto front marked.

use super::BenchError;
use super::svg::{Plot, Series};
use crate::sph::health::{HealthInput, HealthMonitor, check};
use crate::sph::{
    DfsphGradient, DfsphParams, FluidParams, FluidStats, PbfParams, PressureMethod, Solver,
    TaitParams, max_dt, scenario,
};
use std::fmt::Write;

/// The two scenes of the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TradeScene {
    /// A tank that only has to settle: density and hydrostatic pressure.
    RestingTank,
    /// A dam break: density and the surge front.
    DamBreak,
}

impl TradeScene {
    /// The scene's name in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            TradeScene::RestingTank => "resting_tank",
            TradeScene::DamBreak => "dam_break",
        }
    }
}

/// One setting of the sweep: a solver with its knobs.
#[derive(Clone, Debug)]
pub struct Setting {
    /// What the CSV calls the swept knob (`gas_constant`, `speed_of_sound`, ...).
    pub knob: &'static str,
    /// Its value, as text.
    pub value: String,
    /// The parameters (spacing included).
    pub params: FluidParams,
}

/// How big and long the runs are.
#[derive(Clone, Copy, Debug)]
pub struct TradeConfig {
    /// Particles of each scene at the default 2 cm spacing (finer spacings keep the scene's
    /// size and take more).
    pub particles: usize,
    /// Simulated seconds of the resting tank; its errors are averaged over the second half.
    pub tank_seconds: f64,
    /// Simulated seconds of the dam break; the front is compared every 0.02 s.
    pub dam_seconds: f64,
    /// Also sweep the spacing (each solver's default at 1.5 cm).
    pub spacing_sweep: bool,
}

impl TradeConfig {
    /// `tidepool bench trade --quick`: about a minute on 2 cores.
    pub fn quick() -> Self {
        Self {
            particles: 1000,
            tank_seconds: 0.6,
            dam_seconds: 0.3,
            spacing_sweep: false,
        }
    }

    /// `tidepool bench trade`: the numbers of docs/performance.md.
    pub fn full() -> Self {
        Self {
            particles: 3000,
            tank_seconds: 3.0,
            dam_seconds: 0.4,
            spacing_sweep: true,
        }
    }
}

/// What one run measured.
#[derive(Clone, Debug)]
pub struct TradeRow {
    /// The scene.
    pub scene: TradeScene,
    /// The solver's name (`solver.method`).
    pub solver: &'static str,
    /// The swept knob and its value.
    pub knob: &'static str,
    /// Its value.
    pub value: String,
    /// Spacing in m.
    pub spacing: f32,
    /// Particles.
    pub particles: usize,
    /// Courant number, if adaptive.
    pub cfl: Option<f32>,
    /// Mean step, s.
    pub dt_mean: f64,
    /// Mean pressure-solve iterations per step.
    pub iterations_mean: f64,
    /// Wall seconds per simulated second (the cost).
    pub wall_per_sim_second: f64,
    /// Time mean of the mean density error |ρ − ρ0|/ρ0, per cent (tank: second half).
    pub density_error_mean_pct: f64,
    /// Largest mean density error of any sample, per cent.
    pub density_error_max_pct: f64,
    /// Time mean of the mean compression max(ρ − ρ0, 0)/ρ0, per cent.
    pub compression_mean_pct: f64,
    /// Time mean of the mean |ρ − ρ0|/ρ0 of the particles off the free surface, per cent.
    pub density_error_interior_pct: f64,
    /// Tank: |p_floor A / (M g) − 1|, the fluid's pressure at the floor against the water's
    /// weight per unit area, time mean, per cent.
    pub hydrostatic_error_pct: Option<f64>,
    /// Dam break: mean |x_front − x_front,ref| over the samples, per cent of the column width,
    /// against the finest run ([`reference_index`]).
    pub front_error_pct: Option<f64>,
    /// The front positions every 0.02 s (dam break), m.
    pub front: Vec<f64>,
    /// Warnings the health monitor raised.
    pub warnings: usize,
}

/// A knob of the sweep: its CSV name, its values (quick, full), and the parameters at a value.
type Knob = (
    &'static str,
    &'static [f32],
    &'static [f32],
    fn(f32) -> FluidParams,
);

/// PBF's largest step in the sweep, s: the scene default at 2 cm (`solver.dt` 0.25 s/m ×
/// spacing). At 8 ms a resting tank keeps jittering (rms 0.06-0.12 m/s) even at 8 iterations.
const PBF_DT: f32 = 0.005;

/// The sweep: each solver over its knobs (and, with `spacing_sweep`, at 1.5 cm).
pub fn settings(config: &TradeConfig) -> Vec<Setting> {
    // Adaptive steps (Courant 0.4) within each method's largest dt.
    fn adaptive(method: PressureMethod, dt: f32) -> FluidParams {
        FluidParams {
            method,
            cfl: Some(0.4),
            dt,
            ..FluidParams::water()
        }
    }
    // DFSPH at tolerance `t` (both solves; the divergence one within 0.1-0.5 %).
    fn dfsph(t: f32, gradient: DfsphGradient) -> FluidParams {
        adaptive(
            PressureMethod::Dfsph(DfsphParams {
                density_tolerance_pct: t,
                divergence_tolerance_pct: t.clamp(0.1, 0.5),
                gradient,
                ..DfsphParams::default()
            }),
            0.005,
        )
    }
    let knobs: [Knob; 7] = [
        // Müller 2003 as the paper runs it: fixed 1 ms.
        ("dt", &[0.001], &[0.001], |dt| FluidParams {
            dt,
            ..FluidParams::water()
        }),
        (
            "gas_constant",
            &[400.0, 3200.0],
            &[400.0, 1600.0, 6400.0],
            |k| FluidParams {
                gas_constant: k,
                ..adaptive(PressureMethod::Muller2003, 0.002)
            },
        ),
        ("speed_of_sound", &[15.0, 30.0], &[15.0, 30.0, 60.0], |c| {
            adaptive(
                PressureMethod::Tait(TaitParams { speed_of_sound: c }),
                0.002,
            )
        }),
        (
            "density_tolerance_pct",
            &[0.5, 0.05],
            &[0.5, 0.3, 0.1, 0.02],
            |t| dfsph(t, DfsphGradient::Poly6),
        ),
        (
            "spiky_density_tolerance_pct",
            &[0.05],
            &[0.3, 0.1, 0.02],
            |t| dfsph(t, DfsphGradient::Spiky),
        ),
        ("iterations", &[4.0, 12.0], &[2.0, 4.0, 8.0, 16.0], |it| {
            adaptive(
                PressureMethod::Pbf(PbfParams {
                    iterations: it as u32,
                    ..PbfParams::default()
                }),
                PBF_DT,
            )
        }),
        // PBF's jitter grows with dt whatever the iterations (docs/scenes.md).
        ("dt", &[], &[0.004, 0.008], |dt| {
            adaptive(PressureMethod::Pbf(PbfParams::default()), dt)
        }),
    ];
    let mut out = Vec::new();
    for (knob, quick, full, params) in knobs {
        let values = if config.spacing_sweep { full } else { quick };
        out.extend(values.iter().map(|&v| Setting {
            knob,
            value: format!("{v}"),
            params: params(v),
        }));
    }
    if config.spacing_sweep {
        for (method, dt) in [
            (PressureMethod::Muller2003, 0.002),
            (PressureMethod::Tait(TaitParams::default()), 0.002),
            (PressureMethod::Dfsph(DfsphParams::default()), 0.005),
            (PressureMethod::Pbf(PbfParams::default()), PBF_DT),
        ] {
            out.push(Setting {
                knob: "spacing",
                value: "0.015".into(),
                params: FluidParams {
                    spacing: 0.015,
                    smoothing_radius: 0.03,
                    ..adaptive(method, dt)
                },
            });
        }
    }
    out
}

/// Particles of a scene at `spacing` that keep its size at `n` particles of 2 cm.
fn particles_at(n: usize, spacing: f32) -> usize {
    (n as f64 * (0.02 / spacing as f64).powi(3)).round() as usize
}

/// Runs one setting on one scene.
pub fn run_one(
    scene: TradeScene,
    setting: &Setting,
    config: &TradeConfig,
) -> Result<TradeRow, BenchError> {
    let params = setting.params.clone();
    let n = particles_at(config.particles, params.spacing);
    let mut s = match scene {
        TradeScene::RestingTank => scenario::resting_tank(params, n, 1.0),
        TradeScene::DamBreak => scenario::dam_break(params, n),
    }?;
    let (seconds, sample) = match scene {
        TradeScene::RestingTank => (config.tank_seconds, 0.05),
        TradeScene::DamBreak => (config.dam_seconds, 0.02),
    };
    let column = s.fluid.particles.highest().x as f64;
    let mut solver = Solver::new();
    let mut monitor = HealthMonitor::default();
    let (mut steps, mut dt_sum, mut iterations) = (0u64, 0.0_f64, 0u64);
    let mut wall = 0.0_f64;
    let (mut err_sum, mut err_max, mut comp_sum, mut hydro_sum, mut samples) =
        (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64, 0usize);
    let mut interior_sum = 0.0_f64;
    let mut front = Vec::new();
    let mut next = sample;
    while s.fluid.time() < seconds - 1e-9 {
        let t0 = web_time::Instant::now();
        let choice = max_dt(&s.fluid);
        solver.step(&mut s.fluid, &s.container, &[])?;
        wall += t0.elapsed().as_secs_f64();
        steps += 1;
        dt_sum += choice.dt as f64;
        let l = solver.last_solve;
        iterations += (l.density_iterations + l.divergence_iterations) as u64;
        if s.fluid.time() + 1e-9 < next {
            continue;
        }
        next += sample;
        let st = FluidStats::measure(&s.fluid, &s.container);
        monitor.record(check(&HealthInput {
            stats: &st,
            dt: choice.dt,
            h: s.fluid.kernels().h,
            choice: s.fluid.params().cfl.map(|_| choice),
            solve: &solver.last_solve,
            time: s.fluid.time(),
        }));
        monitor.record_energy(
            &st,
            true,
            s.fluid.total_mass(),
            s.fluid.params().gravity.length() as f64,
            s.fluid.kernels().h as f64,
            s.fluid.time(),
        );
        let measured = match scene {
            TradeScene::RestingTank => s.fluid.time() >= 0.5 * seconds,
            TradeScene::DamBreak => true,
        };
        if measured {
            err_sum += st.density_error_mean_pct;
            err_max = err_max.max(st.density_error_mean_pct);
            comp_sum += st.compression_mean_pct;
            interior_sum += st.density_error_interior_pct;
            samples += 1;
            match scene {
                TradeScene::RestingTank => hydro_sum += floor_pressure_error(&s) * 100.0,
                TradeScene::DamBreak => front.push(s.fluid.particles.highest().x as f64 / column),
            }
        }
    }
    let k = samples.max(1) as f64;
    let p = s.fluid.params();
    Ok(TradeRow {
        scene,
        solver: p.method.name(),
        knob: setting.knob,
        value: setting.value.clone(),
        spacing: p.spacing,
        particles: s.fluid.len(),
        cfl: p.cfl,
        dt_mean: dt_sum / steps.max(1) as f64,
        iterations_mean: iterations as f64 / steps.max(1) as f64,
        wall_per_sim_second: wall / s.fluid.time().max(1e-9),
        density_error_mean_pct: err_sum / k,
        density_error_max_pct: err_max,
        compression_mean_pct: comp_sum / k,
        density_error_interior_pct: interior_sum / k,
        hydrostatic_error_pct: (scene == TradeScene::RestingTank).then_some(hydro_sum / k),
        front_error_pct: None,
        front,
        warnings: monitor.warnings().len(),
    })
}

/// `|p_floor A / (M g) − 1|`: the pressure at the floor, from a least-squares line p(y)
/// through the particles at least two spacings from the walls, the floor and the highest
/// particle (the layers touching a wall read the wall model, not the fluid's pressure field),
/// against the weight of the water per unit floor area (no free-surface estimate).
fn floor_pressure_error(s: &scenario::Scenario) -> f64 {
    let f = &s.fluid;
    let p = f.params();
    let c = &s.container;
    let area = ((c.max.x - c.min.x) * (c.max.z - c.min.z)) as f64;
    let g = p.gravity.length() as f64;
    let weight = f.len() as f64 * f.particle_mass() as f64 * g / area;
    let margin = 2.0 * p.spacing;
    let top = f.particles.highest().y;
    let (mut sx, mut sy, mut sxx, mut sxy, mut n) = (0.0_f64, 0.0, 0.0, 0.0, 0.0);
    for (x, pr) in f.particles.position.iter().zip(&f.particles.pressure) {
        let inside = x.x > c.min.x + margin
            && x.x < c.max.x - margin
            && x.z > c.min.z + margin
            && x.z < c.max.z - margin
            && x.y > c.min.y + margin
            && x.y < top - margin;
        if inside {
            let (y, pr) = ((x.y - c.min.y) as f64, *pr as f64);
            sx += y;
            sy += pr;
            sxx += y * y;
            sxy += y * pr;
            n += 1.0;
        }
    }
    let det = n * sxx - sx * sx;
    if n < 10.0 || det.abs() < 1e-12 {
        return f64::NAN;
    }
    // p(y) = a + b y; the floor is y = 0.
    let a = (sy * sxx - sx * sxy) / det;
    (a / weight - 1.0).abs()
}

/// The finest dam-break run: the smallest spacing, then the tightest DFSPH tolerance (the
/// most accurate solver and setting of the sweep), else the first dam-break row.
pub fn reference_index(rows: &[TradeRow]) -> Option<usize> {
    let dam: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].scene == TradeScene::DamBreak)
        .collect();
    let finest = dam
        .iter()
        .map(|&i| rows[i].spacing)
        .fold(f32::INFINITY, f32::min);
    let at_finest: Vec<usize> = dam
        .iter()
        .copied()
        .filter(|&i| rows[i].spacing == finest)
        .collect();
    at_finest
        .iter()
        .copied()
        .filter(|&i| rows[i].solver == "Dfsph")
        .min_by(|&a, &b| {
            rows[a]
                .compression_mean_pct
                .total_cmp(&rows[b].compression_mean_pct)
        })
        .or_else(|| at_finest.first().copied())
}

/// Fills each dam-break row's [`TradeRow::front_error_pct`] against the reference run.
pub fn compare_fronts(rows: &mut [TradeRow]) {
    let Some(r) = reference_index(rows) else {
        return;
    };
    let reference = rows[r].front.clone();
    for row in rows.iter_mut().filter(|r| r.scene == TradeScene::DamBreak) {
        let n = row.front.len().min(reference.len());
        if n == 0 {
            continue;
        }
        let sum: f64 = (0..n).map(|k| (row.front[k] - reference[k]).abs()).sum();
        row.front_error_pct = Some(sum / n as f64 * 100.0);
    }
}

/// Indices of the rows on the Pareto front of (cost, error): no other row is both cheaper
/// and more accurate. Rows with a non-finite cost or error are never on it.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut front = Vec::new();
    for (i, &(c, e)) in points.iter().enumerate() {
        if !(c.is_finite() && e.is_finite()) {
            continue;
        }
        let dominated = points
            .iter()
            .enumerate()
            .any(|(j, &(c2, e2))| j != i && c2 <= c && e2 <= e && (c2 < c || e2 < e));
        if !dominated {
            front.push(i);
        }
    }
    front.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    front
}

/// The CSV columns, in order (a contract: scripts read them by name).
pub const CSV_HEADER: &str = "scene,solver,knob,value,spacing,particles,cfl,dt_mean,iterations_mean,wall_per_sim_second,density_error_mean_pct,density_error_max_pct,compression_mean_pct,density_error_interior_pct,hydrostatic_error_pct,front_error_pct,warnings,pareto";

/// The rows as CSV ([`CSV_HEADER`]); `pareto` is 1 for rows on their scene's Pareto front
/// of cost against mean compression (see [`svg`]).
pub fn csv(rows: &[TradeRow]) -> String {
    let mut on_front = vec![false; rows.len()];
    for scene in [TradeScene::RestingTank, TradeScene::DamBreak] {
        let idx: Vec<usize> = (0..rows.len())
            .filter(|&i| rows[i].scene == scene)
            .collect();
        let pts: Vec<(f64, f64)> = idx.iter().map(|&i| point(&rows[i])).collect();
        for k in pareto_front(&pts) {
            on_front[idx[k]] = true;
        }
    }
    let opt = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_default();
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for (r, front) in rows.iter().zip(on_front) {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.6},{:.2},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{},{}",
            r.scene.name(),
            r.solver,
            r.knob,
            r.value,
            r.spacing,
            r.particles,
            r.cfl.map(|c| c.to_string()).unwrap_or_default(),
            r.dt_mean,
            r.iterations_mean,
            r.wall_per_sim_second,
            r.density_error_mean_pct,
            r.density_error_max_pct,
            r.compression_mean_pct,
            r.density_error_interior_pct,
            opt(r.hydrostatic_error_pct),
            opt(r.front_error_pct),
            r.warnings,
            u8::from(front)
        );
    }
    s
}

/// A point's label in the plot: the swept knob in a few characters.
fn short_label(r: &TradeRow) -> String {
    match r.knob {
        "gas_constant" => format!("k={}", r.value),
        "speed_of_sound" => format!("c={}", r.value),
        "density_tolerance_pct" => format!("tol={}%", r.value),
        "iterations" => format!("{} it", r.value),
        "dt" => format!("dt={} s", r.value),
        "spacing" => format!("s={} m", r.value),
        k => format!("{k}={}", r.value),
    }
}

/// (cost, error) of a row as plotted and ranked: wall s per simulated s, and the mean
/// compression, the density error a pressure solver is responsible for (the free surface's
/// density deficit, a property of SPH's sampling that no solver removes, is left out; it is
/// in `density_error_mean_pct`).
fn point(r: &TradeRow) -> (f64, f64) {
    (r.wall_per_sim_second, r.compression_mean_pct)
}

/// The plot: one panel per scene, cost against mean density error (both logarithmic), a
/// colour per solver, the Pareto front drawn as a line.
pub fn svg(rows: &[TradeRow]) -> String {
    let solvers = ["Muller2003", "Tait", "Dfsph", "Pbf"];
    let panels: Vec<Plot> = [TradeScene::RestingTank, TradeScene::DamBreak]
        .into_iter()
        .map(|scene| {
            let idx: Vec<usize> = (0..rows.len())
                .filter(|&i| rows[i].scene == scene)
                .collect();
            let pts: Vec<(f64, f64)> = idx.iter().map(|&i| point(&rows[i])).collect();
            let front: Vec<(f64, f64)> = pareto_front(&pts).into_iter().map(|k| pts[k]).collect();
            let series = solvers
                .iter()
                .map(|name| Series {
                    name: name.to_string(),
                    points: idx
                        .iter()
                        .filter(|&&i| rows[i].solver == *name)
                        .map(|&i| {
                            let r = &rows[i];
                            (point(r), short_label(r))
                        })
                        .collect(),
                })
                .collect();
            Plot {
                title: match scene {
                    TradeScene::RestingTank => "resting tank".into(),
                    TradeScene::DamBreak => "dam break".into(),
                },
                x_label: "wall seconds per simulated second (log)".into(),
                y_label: "mean compression max(ρ − ρ0, 0)/ρ0, % (log)".into(),
                series,
                front,
            }
        })
        .collect();
    super::svg::render(
        &panels,
        "the speed-versus-accuracy trade: lower left is better; line: Pareto front",
    )
}

/// Runs the whole sweep, printing a line per run to `log`.
pub fn run(
    config: &TradeConfig,
    mut log: impl FnMut(&TradeRow),
) -> Result<Vec<TradeRow>, BenchError> {
    let mut rows = Vec::new();
    for setting in settings(config) {
        for scene in [TradeScene::RestingTank, TradeScene::DamBreak] {
            let row = run_one(scene, &setting, config)?;
            log(&row);
            rows.push(row);
        }
    }
    compare_fronts(&mut rows);
    Ok(rows)
}

/// The table of docs/performance.md's trade: for each solver and scene, the cheapest setting
/// whose mean compression (the solver's density error, see [`csv`]) is at most each limit, in
/// per cent, as a Markdown table.
pub fn cheapest_markdown(rows: &[TradeRow], limits: &[f64]) -> String {
    let mut s = String::from(
        "| scene | solver | compression ≤ | cheapest setting | wall s / sim s | mean compression % | mean \\|ρ − ρ0\\|/ρ0 % | iterations/step | dt mean ms |\n|---|---|---:|---|---:|---:|---:|---:|---:|\n",
    );
    for scene in [TradeScene::RestingTank, TradeScene::DamBreak] {
        for solver in ["Muller2003", "Tait", "Dfsph", "Pbf"] {
            for &limit in limits {
                let best = rows
                    .iter()
                    .filter(|r| {
                        r.scene == scene
                            && r.solver == solver
                            && r.warnings == 0
                            && r.compression_mean_pct <= limit
                    })
                    .min_by(|a, b| a.wall_per_sim_second.total_cmp(&b.wall_per_sim_second));
                let _ = match best {
                    Some(r) => writeln!(
                        s,
                        "| {} | {solver} | {limit} % | {}={} (spacing {}) | {:.2} | {:.3} | {:.2} | {:.1} | {:.2} |",
                        scene.name(),
                        r.knob,
                        r.value,
                        r.spacing,
                        r.wall_per_sim_second,
                        r.compression_mean_pct,
                        r.density_error_mean_pct,
                        r.iterations_mean,
                        r.dt_mean * 1e3
                    ),
                    None => writeln!(
                        s,
                        "| {} | {solver} | {limit} % | none in the sweep | | | | | |",
                        scene.name()
                    ),
                };
            }
        }
    }
    s
}

/// Water with `method`, adaptive steps at Courant number 0.4 up to `dt`: the benchmarks'
/// setting for the adaptive solvers.
pub(crate) fn adaptive(method: PressureMethod, dt: f32) -> FluidParams {
    FluidParams {
        method,
        cfl: Some(0.4),
        dt,
        ..FluidParams::water()
    }
}

/// The real-time setting of each solver: the cheapest of the sweep at ≤ 1 % mean compression on
/// the resting tank that stays healthy over 3 s (docs/journal/2026-12-13-benchmarks.md), and
/// DFSPH's default (whose dam-break front is right), then the play scenes' setting with each of
/// DFSPH's pair gradients, as (name, parameters), after Müller's paper setting without the
/// neighbour-list skin (the step as it was when the solver issue was filed). DFSPH at 0.5 % is
/// left out: its tank blows up after 1.4 s (the energy watch says so).
pub fn realtime_settings() -> Vec<(&'static str, FluidParams)> {
    vec![
        (
            "Muller2003 (k = 400, dt 1 ms, lists rebuilt every step: the issue's baseline)",
            FluidParams {
                neighbour_skin: 0.0,
                ..FluidParams::water()
            },
        ),
        ("Muller2003 (k = 400, dt 1 ms)", FluidParams::water()),
        (
            "Tait (c = 15 m/s, cfl 0.4)",
            adaptive(
                PressureMethod::Tait(TaitParams {
                    speed_of_sound: 15.0,
                }),
                0.002,
            ),
        ),
        (
            "Dfsph (tolerance 0.3 %, cfl 0.4)",
            adaptive(
                PressureMethod::Dfsph(DfsphParams {
                    density_tolerance_pct: 0.3,
                    divergence_tolerance_pct: 0.3,
                    ..DfsphParams::default()
                }),
                0.005,
            ),
        ),
        (
            "Dfsph (tolerance 0.1 %, cfl 0.4: the dam break's front right)",
            adaptive(PressureMethod::Dfsph(DfsphParams::default()), 0.005),
        ),
        (
            "Pbf (4 iterations, dt 5 ms, cfl 0.4)",
            adaptive(PressureMethod::Pbf(PbfParams::default()), PBF_DT),
        ),
        (
            "Dfsph (the play setting: tolerance 0.2 %, cfl 0.6, spiky pairs)",
            FluidParams::water().with_play_solver(),
        ),
        (
            "Dfsph (the play setting with poly6 pairs)",
            play_with(DfsphGradient::Poly6),
        ),
    ]
}

/// The play setting ([`FluidParams::with_play_solver`]) with `gradient` for its fluid pairs.
fn play_with(gradient: DfsphGradient) -> FluidParams {
    let mut params = FluidParams::water().with_play_solver();
    if let PressureMethod::Dfsph(d) = &mut params.method {
        d.gradient = gradient;
    }
    params
}

/// What one real-time probe found: the wall seconds per simulated second, or why the count
/// does not qualify.
enum Probe {
    Cost(f64),
    /// Warned (blew up) or compressed more than 1 % (the reason is kept in `unfit`).
    Unfit,
}

/// The most particles of a resting tank that `params` steps in real time (wall seconds ≤
/// simulated seconds over `seconds`, healthy and at ≤ 1 % mean compression over the second
/// half), by doubling from 250 and then bisecting in particle count to within 10 % (each
/// count the faster of two runs); with the wall seconds per simulated second at that count,
/// and, if a count failed for accuracy or health rather than speed, why.
pub fn realtime_particles(
    params: &FluidParams,
    seconds: f64,
) -> Result<(usize, f64, Option<String>), BenchError> {
    let mut unfit = None;
    let mut probe = |n: usize| -> Result<Probe, BenchError> {
        let config = TradeConfig {
            particles: n,
            tank_seconds: seconds,
            dam_seconds: seconds,
            spacing_sweep: false,
        };
        let setting = Setting {
            knob: "realtime",
            value: n.to_string(),
            params: params.clone(),
        };
        // The faster of two runs: the first run of a process also pays for the thread pool
        // and the first allocations.
        let a = run_one(TradeScene::RestingTank, &setting, &config)?;
        if a.warnings > 0 || a.compression_mean_pct > 1.0 {
            let why = format!(
                "{} particles: {} warnings, {:.2} % compression",
                a.particles, a.warnings, a.compression_mean_pct
            );
            unfit = Some(why);
            return Ok(Probe::Unfit);
        }
        let b = run_one(TradeScene::RestingTank, &setting, &config)?.wall_per_sim_second;
        Ok(Probe::Cost(a.wall_per_sim_second.min(b)))
    };
    let fits = |p: &Probe| matches!(p, Probe::Cost(c) if *c <= 1.0);
    let (mut lo, mut hi) = (0usize, 250usize);
    let mut lo_cost = f64::NAN;
    loop {
        let p = probe(hi)?;
        if !fits(&p) {
            break;
        }
        if let Probe::Cost(c) = p {
            (lo, lo_cost) = (hi, c);
        }
        hi *= 2;
        if hi > 2_000_000 {
            return Ok((lo, lo_cost, unfit));
        }
    }
    while lo > 0 && (hi - lo) as f64 > 0.1 * lo as f64 {
        let mid = (lo + hi) / 2;
        match probe(mid)? {
            Probe::Cost(c) if c <= 1.0 => (lo, lo_cost) = (mid, c),
            _ => hi = mid,
        }
    }
    Ok((lo, lo_cost, unfit))
}

/// What `tidepool bench trade` runs (also `examples/bench.rs`).
#[derive(Clone, Debug)]
pub struct TradeOptions {
    /// Smaller and shorter runs (about a minute).
    pub quick: bool,
    /// Where `trade.csv` and `trade.svg` go.
    pub out: std::path::PathBuf,
    /// Instead of the sweep: the most particles of a resting tank that each solver's
    /// real-time setting steps in real time, healthy and at ≤ 1 % compression.
    pub realtime: bool,
}

impl Default for TradeOptions {
    fn default() -> Self {
        Self {
            quick: false,
            out: "docs".into(),
            realtime: false,
        }
    }
}

/// `tidepool bench trade`: runs the sweep, prints a line per run to stderr and the headline
/// table to stdout, writes `out/trade.csv` and `out/trade.svg`; or, with `realtime`, prints
/// the real-time particle counts.
pub fn report(options: &TradeOptions) -> Result<(), BenchError> {
    let config = if options.quick {
        TradeConfig::quick()
    } else {
        TradeConfig::full()
    };
    let (out, realtime) = (&options.out, options.realtime);
    if realtime {
        println!(
            "| solver (setting) | particles in real time | wall s / sim s | a larger count failed on |\n|---|---:|---:|---|"
        );
        for (name, params) in realtime_settings() {
            let seconds = if config.spacing_sweep { 3.0 } else { 0.5 };
            let (n, c, unfit) = realtime_particles(&params, seconds)?;
            let why = unfit.unwrap_or_else(|| "speed".into());
            if n == 0 {
                println!("| {name} | fewer than 250 | | {why} |");
            } else {
                println!("| {name} | {n} | {c:.2} | {why} |");
            }
        }
        return Ok(());
    }
    std::fs::create_dir_all(out).map_err(|source| BenchError::Write {
        path: out.clone(),
        source,
    })?;
    let rows = run(&config, |r| {
        eprintln!(
            "{:<12} {:<10} {}={:<6} spacing {} n {:>6}: {:>8.2} wall s/sim s, density error {:.3} % (max {:.3}, interior {:.3}), compression {:.3} %, hydrostatic {:.1} %, dt {:.2} ms, {:.1} it/step, {} warnings",
            r.scene.name(),
            r.solver,
            r.knob,
            r.value,
            r.spacing,
            r.particles,
            r.wall_per_sim_second,
            r.density_error_mean_pct,
            r.density_error_max_pct,
            r.density_error_interior_pct,
            r.compression_mean_pct,
            r.hydrostatic_error_pct.unwrap_or(f64::NAN),
            r.dt_mean * 1e3,
            r.iterations_mean,
            r.warnings
        );
    })?;
    for (name, text) in [("trade.csv", csv(&rows)), ("trade.svg", svg(&rows))] {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|source| BenchError::Write {
            path: path.clone(),
            source,
        })?;
        eprintln!("wrote {}", path.display());
    }
    print!("{}", cheapest_markdown(&rows, &[1.0, 0.1]));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        // (cost, error): b dominates c; a and b trade; d is worst; e is not finite.
        let pts = [
            (1.0, 5.0),
            (2.0, 1.0),
            (3.0, 2.0),
            (4.0, 6.0),
            (f64::NAN, 0.1),
            (0.5, 9.0),
        ];
        assert_eq!(pareto_front(&pts), vec![5, 0, 1]);
    }

    #[test]
    fn particles_scale_with_spacing_to_keep_the_scene_size() {
        assert_eq!(particles_at(1000, 0.02), 1000);
        assert_eq!(particles_at(1000, 0.01), 8000);
    }
}
