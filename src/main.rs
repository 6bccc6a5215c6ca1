//! The `tidepool` command line: headless runs of scene files (CSV frames, JSON summary),
//! scene checks, the benchmark, and (with the window, to come) the sandbox.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tidepool::bench;
use tidepool::headless::{self, RunOptions};
use tidepool::scene;
use tidepool::sph::CellOrdering;

const USAGE: &str = "tidepool — SPH fluid + rigid-body sandbox (Müller et al. 2003)

USAGE:
    tidepool run SCENE.ron --seconds S [--out DIR] [--every T] [--surface] [--set PATH=VALUE]... [--threads N] [--quiet]
        Runs a scene headless (no window, no GPU) and prints a JSON summary on stdout.
    tidepool check SCENE.ron [--set PATH=VALUE]...
        Checks a scene file: every problem with file:line:column, field and what was expected.
    tidepool bench [SCENE.ron] [--particles N]... [--steps K] [--warmup K] [--threads N] [--core ...]
        Particle-steps per second of the step and of each stage, through the Bevy plugin.
    tidepool play SCENE.ron
        The sandbox window with that scene (not built yet: use `run`).
    tidepool help | COMMAND --help

Scenes ship in assets/scenes/ (resting_tank, dam_break, drop, tap, two_fluids, crate);
docs/scenes.md documents every field.";

const RUN_HELP: &str = "tidepool run SCENE.ron --seconds S [OPTIONS]

Runs SCENE headless for S simulated seconds: a Bevy app with MinimalPlugins and the sandbox's
plugins (fluid, rapier, scenes), no window. Prints one JSON object on stdout: particles, steps,
sim_seconds, wall_seconds, particle_steps_per_second, density_error_mean_pct,
density_error_max_pct, particles_outside, nan_count, frames, stage_ms.

OPTIONS:
    --seconds S         simulated seconds to run (required)
    --out DIR           write DIR/particles_KKKKK.csv (x,y,z,vx,vy,vz,density,pressure,surface),
                        DIR/bodies_KKKKK.csv (name,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz) and
                        DIR/frames.csv (k,t) at t = 0, every T seconds and at the end
    --every T           simulated seconds between frames (default 0.1)
    --surface           with each frame also DIR/surface_KKKKK.obj (the fluids' surface by
                        marching cubes on the colour field, cell h/2) and
                        DIR/particles_KKKKK.ply (x, y, z, density, pressure, surface)
    --set PATH=VALUE    override a scene field, e.g. --set solver.dt=0.002 or
                        --set fluids[0].spacing=0.01 (VALUE is RON); checked like the file
    --threads N         worker threads for the SPH passes (default: all cores)
    --quiet             no progress bar (it is drawn on stderr only when that is a terminal)

EXAMPLE:
    tidepool run assets/scenes/dam_break.ron --seconds 2 --out frames --every 0.05";

const CHECK_HELP: &str = "tidepool check SCENE.ron [--set PATH=VALUE]...

Checks a scene file and any overrides. Prints a one-line description and exits 0 if it is
valid; otherwise prints every problem as `error: FILE:LINE:COLUMN: FIELD: what was expected`
and exits 1.

EXAMPLE:
    tidepool check assets/scenes/drop.ron";

const BENCH_HELP: &str = "tidepool bench [SCENE.ron] [OPTIONS]

Runs a scene (default: dam breaks of 1k, 10k, 50k and 100k particles) through the Bevy plugin
in a headless app and prints a Markdown table: particle-steps per second of the whole step and
of each stage, and of the wall clock (scheduling included).

OPTIONS:
    --particles N       dam break of about N particles (repeatable)
    --steps K           timed SPH steps (default 100; whole ticks, so a few more may run)
    --warmup K          untimed steps first (default 50)
    --threads N         worker threads
    --core              time the SPH core alone, without Bevy (also takes --ordering z|row|none,
                        --shuffle and --serial)
    --surface           time marching cubes on dam breaks of --particles N (default 20k, 100k)
                        instead of the step

EXAMPLE:
    tidepool bench --particles 50000 --steps 200";

const PLAY_HELP: &str = "tidepool play SCENE.ron

Opens the sandbox window with SCENE. The window is not built yet: this checks the scene and
says so. `tidepool run SCENE.ron --seconds S` runs it headless.";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        None | Some("help" | "--help" | "-h") => {
            println!("{USAGE}");
            Ok(ExitCode::SUCCESS)
        }
        Some("run") => run(&args[1..]),
        Some("check") => check(&args[1..]),
        Some("bench") => bench_cmd(&args[1..]),
        Some("play") => play(&args[1..]),
        Some(other) => Err(format!("unknown command `{other}` (try `tidepool help`)")),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // One line: the reason.
            eprintln!("error: {}", e.replace('\n', " "));
            ExitCode::FAILURE
        }
    }
}

type Outcome = Result<ExitCode, String>;

/// Minimal flag reader: `--name value` pairs, bare `--flag`s and positional arguments.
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

fn threads(n: usize) -> Result<(), String> {
    if n == 0 {
        return Err("--threads must be at least 1".into());
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| format!("--threads: {e}"))
}

/// Loads a scene, reporting the first problem (and how many more there are).
fn load(path: &Path, sets: &[String]) -> Result<scene::Scene, String> {
    scene::load_file(path, sets).map_err(|e| {
        let more = e.0.len() - 1;
        if more > 0 {
            format!("{} (and {more} more: see `tidepool check`)", e.first())
        } else {
            e.first().to_string()
        }
    })
}

fn run(args: &[String]) -> Outcome {
    let mut a = Args { rest: args };
    let mut file = None::<PathBuf>;
    let mut seconds = None::<f64>;
    let mut options = RunOptions {
        progress: true,
        ..Default::default()
    };
    let mut sets = Vec::new();
    while let Some(arg) = a.next() {
        match arg {
            "--seconds" => seconds = Some(a.value(arg)?),
            "--out" => options.out = Some(a.value::<PathBuf>(arg)?),
            "--every" => options.every = Some(a.value(arg)?),
            "--set" => sets.push(a.value::<String>(arg)?),
            "--threads" => threads(a.value(arg)?)?,
            "--quiet" | "-q" => options.progress = false,
            "--surface" => options.surface = true,
            "--help" | "-h" => {
                println!("{RUN_HELP}");
                return Ok(ExitCode::SUCCESS);
            }
            f if f.starts_with('-') => return Err(format!("run: unknown option `{f}`")),
            f if file.is_none() => file = Some(PathBuf::from(f)),
            f => return Err(format!("run: one scene file only, got a second: `{f}`")),
        }
    }
    let file = file.ok_or("run: which scene? (tidepool run SCENE.ron --seconds S)")?;
    options.seconds = seconds.ok_or("run: --seconds S is required")?;
    let scene = load(&file, &sets)?;
    let summary = headless::run(&scene, &options)?;
    println!("{}", summary.to_json());
    Ok(ExitCode::SUCCESS)
}

fn check(args: &[String]) -> Outcome {
    let mut a = Args { rest: args };
    let mut file = None::<PathBuf>;
    let mut sets = Vec::new();
    while let Some(arg) = a.next() {
        match arg {
            "--set" => sets.push(a.value::<String>(arg)?),
            "--help" | "-h" => {
                println!("{CHECK_HELP}");
                return Ok(ExitCode::SUCCESS);
            }
            f if f.starts_with('-') => return Err(format!("check: unknown option `{f}`")),
            f if file.is_none() => file = Some(PathBuf::from(f)),
            f => return Err(format!("check: one scene file only, got a second: `{f}`")),
        }
    }
    let file = file.ok_or("check: which scene? (tidepool check SCENE.ron)")?;
    match scene::load_file(&file, &sets) {
        Ok(s) => {
            let built = scene::build(&s)?;
            let particles: usize = built.fluids.iter().map(|(_, f)| f.len()).sum();
            println!(
                "ok: {}: \"{}\": {} fluid(s), {particles} particles, {} bodies, {} emitters, {} force fields",
                file.display(),
                s.name,
                s.fluids.len(),
                s.bodies.len(),
                s.emitters.len(),
                s.fields.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(errors) => {
            for e in &errors.0 {
                eprintln!("error: {e}");
            }
            Ok(ExitCode::FAILURE)
        }
    }
}

fn play(args: &[String]) -> Outcome {
    match args.first().map(String::as_str) {
        Some("--help" | "-h") => {
            println!("{PLAY_HELP}");
            Ok(ExitCode::SUCCESS)
        }
        Some(f) => {
            load(Path::new(f), &[])?;
            Err(format!(
                "play: the sandbox window is not built yet; `tidepool run {f} --seconds S` runs the scene headless"
            ))
        }
        None => Err("play: which scene? (tidepool play SCENE.ron)".into()),
    }
}

fn bench_cmd(args: &[String]) -> Outcome {
    let mut a = Args { rest: args };
    let mut sizes = Vec::new();
    let mut file = None::<PathBuf>;
    let mut config = bench::BenchConfig {
        warmup: 50,
        steps: 100,
        ordering: CellOrdering::ZOrder,
        parallel: true,
        shuffle: false,
    };
    let mut core = false;
    let mut surface = false;
    while let Some(flag) = a.next() {
        match flag {
            "--particles" => sizes.push(a.value(flag)?),
            "--surface" => surface = true,
            "--steps" => config.steps = a.value(flag)?,
            "--warmup" => config.warmup = a.value(flag)?,
            "--serial" => config.parallel = false,
            "--shuffle" => config.shuffle = true,
            "--core" => core = true,
            "--threads" => threads(a.value(flag)?)?,
            "--ordering" => {
                config.ordering = match a.value::<String>(flag)?.as_str() {
                    "z" => CellOrdering::ZOrder,
                    "row" => CellOrdering::RowMajor,
                    "none" => CellOrdering::Unsorted,
                    o => return Err(format!("--ordering: expected z, row or none, got `{o}`")),
                }
            }
            "--help" | "-h" => {
                println!("{BENCH_HELP}");
                return Ok(ExitCode::SUCCESS);
            }
            f if f.starts_with('-') => return Err(format!("bench: unknown option `{f}`")),
            f if file.is_none() => file = Some(PathBuf::from(f)),
            f => return Err(format!("bench: one scene file only, got a second: `{f}`")),
        }
    }
    if config.steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    if sizes.contains(&0) {
        return Err("--particles must be at least 1".into());
    }
    if file.is_some() && (core || !sizes.is_empty()) {
        return Err("bench: give a scene file or --particles/--core, not both".into());
    }
    if !core && (config.shuffle || !config.parallel || config.ordering != CellOrdering::ZOrder) {
        return Err("bench: --ordering, --shuffle and --serial go with --core".into());
    }
    if surface {
        if file.is_some() || core {
            return Err("bench: --surface goes with --particles only".into());
        }
        if sizes.is_empty() {
            sizes = vec![20_000, 100_000];
        }
        let mut rows = Vec::new();
        for n in sizes {
            rows.push(bench::surface(n, config.steps.min(20)).map_err(|e| e.to_string())?);
            eprintln!("measured the surface of {n} particles");
        }
        println!(
            "Marching cubes on the colour field, walked from the surface particles, {} threads, dam break 0.25 s after release\n",
            rayon::current_num_threads()
        );
        print!("{}", bench::surface_markdown(&rows));
        return Ok(ExitCode::SUCCESS);
    }
    let mut rows = Vec::new();
    if let Some(f) = &file {
        let s = load(f, &[])?;
        rows.push(bench::run_scene(&s, config.warmup, config.steps)?);
    } else {
        if sizes.is_empty() {
            sizes = vec![1_000, 10_000, 50_000, 100_000];
        }
        for n in sizes {
            let row = if core {
                bench::run(n, config).map_err(|e| e.to_string())?
            } else {
                bench::run_scene(&bench::dam_break_scene(n), config.warmup, config.steps)?
            };
            eprintln!("measured {} particles", row.particles);
            rows.push(row);
        }
    }
    println!(
        "{}, {} threads, {} steps after {} warm-up steps (Mp·steps/s = million particle-steps per second)\n",
        if core {
            format!(
                "SPH core alone, ordering {:?}{}",
                config.ordering,
                if config.shuffle {
                    ", shuffled start"
                } else {
                    ""
                }
            )
        } else {
            "through the Bevy plugin".to_string()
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
    Ok(ExitCode::SUCCESS)
}
