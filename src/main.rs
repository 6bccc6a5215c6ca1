//! The `tidepool` command line. Until the sandbox window exists, it runs the SPH core headless.

use std::process::ExitCode;
use tidepool::bench;
use tidepool::sph::{CellOrdering, FluidParams, FluidStats, Solver, scenario};

const USAGE: &str = "tidepool — SPH fluid sandbox (Müller et al. 2003)

USAGE:
    tidepool run [--scenario dam-break|resting-tank] [--particles N] [--seconds S] [--serial]
        Headless run of a built-in scenario; prints a JSON summary on stdout.
    tidepool bench [--particles N]... [--steps K] [--warmup K] [--ordering z|row|none] [--shuffle] [--serial] [--threads N]
        Particle-steps per second of the whole step and of each stage (Markdown table).
    tidepool help
        This text. (The sandbox window comes with the Bevy app.)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        None | Some("help" | "--help" | "-h") => {
            println!("{USAGE}");
            Ok(())
        }
        Some("run") => run(&args[1..]),
        Some("bench") => bench_cmd(&args[1..]),
        Some(other) => Err(format!("unknown command `{other}` (try `tidepool help`)")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Minimal flag reader: `--name value` pairs and bare `--flag`s.
struct Args<'a> {
    rest: &'a [String],
}

impl<'a> Args<'a> {
    fn next(&mut self) -> Option<&'a str> {
        let (first, rest) = self.rest.split_first()?;
        self.rest = rest;
        Some(first)
    }

    fn value<T: std::str::FromStr>(&mut self, flag: &str) -> Result<T, String> {
        let v = self.next().ok_or_else(|| format!("{flag} needs a value"))?;
        v.parse().map_err(|_| format!("{flag}: cannot read `{v}`"))
    }
}

fn run(args: &[String]) -> Result<(), String> {
    let mut a = Args { rest: args };
    let (mut name, mut n, mut seconds, mut parallel) =
        ("dam-break".to_string(), 10_000usize, 1.0f64, true);
    while let Some(flag) = a.next() {
        match flag {
            "--scenario" => name = a.value(flag)?,
            "--particles" => n = a.value(flag)?,
            "--seconds" => seconds = a.value(flag)?,
            "--serial" => parallel = false,
            "--help" | "-h" => {
                println!("{USAGE}");
                return Ok(());
            }
            _ => return Err(format!("run: unknown option `{flag}`")),
        }
    }
    if !(seconds.is_finite() && seconds >= 0.0) {
        return Err(format!(
            "--seconds must be a finite number >= 0, got {seconds}"
        ));
    }
    if n == 0 {
        return Err("--particles must be at least 1".into());
    }
    let params = FluidParams {
        parallel,
        ..FluidParams::water()
    };
    let mut s = match name.as_str() {
        "dam-break" => scenario::dam_break(params, n),
        "resting-tank" => scenario::resting_tank(params, n, 1.0),
        other => {
            return Err(format!(
                "unknown scenario `{other}` (dam-break, resting-tank)"
            ));
        }
    }
    .map_err(|e| e.to_string())?;
    let mut solver = Solver::new();
    let steps = (seconds / s.fluid.params().dt as f64).round() as u64;
    let start = web_time::Instant::now();
    for _ in 0..steps {
        solver
            .step(&mut s.fluid, &s.container, &[])
            .map_err(|e| e.to_string())?;
    }
    let wall = start.elapsed().as_secs_f64();
    let st = FluidStats::measure(&s.fluid, &s.container);
    println!(
        "{{\"scenario\":\"{name}\",\"particles\":{},\"steps\":{},\"sim_seconds\":{:.6},\"wall_seconds\":{:.3},\"particle_steps_per_second\":{:.0},\"density_error_mean_pct\":{:.3},\"density_error_max_pct\":{:.3},\"max_speed\":{:.4},\"surface_particles\":{},\"particles_outside\":{},\"nan_count\":{}}}",
        st.particles,
        steps,
        s.fluid.time(),
        wall,
        (st.particles as f64 * steps as f64) / wall.max(1e-9),
        st.density_error_mean_pct,
        st.density_error_max_pct,
        st.max_speed,
        st.surface,
        st.outside,
        st.nan_count
    );
    Ok(())
}

fn bench_cmd(args: &[String]) -> Result<(), String> {
    let mut a = Args { rest: args };
    let mut sizes = Vec::new();
    let mut config = bench::BenchConfig {
        warmup: 50,
        steps: 100,
        ordering: CellOrdering::ZOrder,
        parallel: true,
        shuffle: false,
    };
    let mut threads = None::<usize>;
    while let Some(flag) = a.next() {
        match flag {
            "--particles" => sizes.push(a.value(flag)?),
            "--steps" => config.steps = a.value(flag)?,
            "--warmup" => config.warmup = a.value(flag)?,
            "--serial" => config.parallel = false,
            "--shuffle" => config.shuffle = true,
            "--threads" => threads = Some(a.value(flag)?),
            "--ordering" => {
                config.ordering = match a.value::<String>(flag)?.as_str() {
                    "z" => CellOrdering::ZOrder,
                    "row" => CellOrdering::RowMajor,
                    "none" => CellOrdering::Unsorted,
                    o => return Err(format!("--ordering: expected z, row or none, got `{o}`")),
                }
            }
            "--help" | "-h" => {
                println!("{USAGE}");
                return Ok(());
            }
            _ => return Err(format!("bench: unknown option `{flag}`")),
        }
    }
    if sizes.is_empty() {
        sizes = vec![1_000, 10_000, 50_000, 100_000];
    }
    if config.steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    if sizes.contains(&0) {
        return Err("--particles must be at least 1".into());
    }
    if let Some(t) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| format!("--threads: {e}"))?;
    }
    let mut rows = Vec::new();
    for n in sizes {
        let row = bench::run(n, config).map_err(|e| e.to_string())?;
        eprintln!("measured {} particles", row.particles);
        rows.push(row);
    }
    println!(
        "ordering {:?}{}, {} threads, {} steps after {} warm-up steps (Mp·steps/s = million particle-steps per second)\n",
        config.ordering,
        if config.shuffle {
            ", shuffled start"
        } else {
            ""
        },
        if config.parallel {
            rayon::current_num_threads()
        } else {
            1
        },
        config.steps,
        config.warmup
    );
    print!("{}", bench::markdown(&rows));
    Ok(())
}
