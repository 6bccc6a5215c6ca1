//! The `tidepool` command line: headless runs of scene files (CSV frames, JSON summary),
//! scene checks, the benchmark, offscreen screenshots and the sandbox window. The web build
//! (wasm32) is the window alone, with a bundled scene.
#![cfg_attr(
    all(feature = "app", target_arch = "wasm32"),
    allow(dead_code, unused_imports)
)]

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
    tidepool bench trade [--quick] [--out DIR] [--realtime] | tidepool bench models [--particles N]
        The solvers' cost against accuracy (CSV, SVG plot), their real-time particle counts;
        what each model costs.
    tidepool play [SCENE.ron]
        The sandbox window with that scene (default: the pool; hot reload: edit the file while it runs).
    tidepool shot SCENE.ron [--seconds S] [--out DIR] [--mode M]... [--colour C] [--size WxH]
        Renders the scene offscreen (no window; lavapipe on a machine without a GPU) into PNGs.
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
    tidepool run assets/validation/dam_break.ron --seconds 2 --out frames --every 0.05";

const CHECK_HELP: &str = "tidepool check SCENE.ron [--set PATH=VALUE]...

Checks a scene file and any overrides. Prints a one-line description and exits 0 if it is
valid; otherwise prints every problem as `error: FILE:LINE:COLUMN: FIELD: what was expected`
and exits 1.

EXAMPLE:
    tidepool check assets/validation/drop.ron";

const BENCH_HELP: &str = "tidepool bench [SCENE.ron] [OPTIONS]

Runs a scene (default: dam breaks of 1k, 10k, 50k and 100k particles) through the Bevy plugin
in a headless app and prints a Markdown table: particle-steps per second of the whole step and
of each stage, and of the wall clock (scheduling included).

OPTIONS:
    --particles N       dam break of about N particles (repeatable)
    --steps K           timed SPH steps (default 100; whole ticks, so a few more may run)
    --warmup K          untimed steps first (default 50)
    --set PATH=VALUE    override a scene field, as for `run` (repeatable; also applies to the
                        dam breaks of --particles), e.g. --set solver.method=Dfsph
    --threads N         worker threads
    --core              time the SPH core alone, without Bevy (also takes --ordering z|row|none,
                        --shuffle and --serial)
    --surface           time marching cubes on dam breaks of --particles N (default 20k, 100k)
                        instead of the step
    --render            time what each render mode costs the CPU per frame (splat instances,
                        or the surface into the Bevy mesh) beside the SPH steps of a frame

    tidepool bench trade [--quick] [--out DIR]
                        the speed-versus-accuracy sweep of every pressure solver (resting
                        tank and dam break): DIR/trade.csv, DIR/trade.svg (default DIR docs)
    tidepool bench models [--particles N] [--steps K]
                        what each model costs: the dam break with the models on one at a time,
                        then with a rigid ball, a force field and an emitter

EXAMPLE:
    tidepool bench --particles 50000 --steps 200";

#[cfg_attr(not(feature = "app"), allow(dead_code))]
/// The scene `tidepool play` opens without an argument.
#[cfg_attr(not(feature = "app"), allow(dead_code))]
const DEFAULT_PLAY_SCENE: &str = "assets/scenes/pool.ron";

#[cfg_attr(not(feature = "app"), allow(dead_code))]
const PLAY_HELP: &str = "tidepool play [SCENE.ron]

Opens the sandbox window with SCENE (default assets/scenes/pool.ron: a pool with things to
throw more into); saving the file while it runs spawns it anew (a broken file keeps the
running scene and logs file:line:column and field). The panel's Scenes list offers the other
files beside it. H in the window shows every key.

KEYS:";

#[cfg_attr(
    not(all(feature = "app", not(target_arch = "wasm32"))),
    allow(dead_code)
)]
const SHOT_HELP: &str = "tidepool shot SCENE.ron [OPTIONS]

Renders SCENE offscreen (a Bevy app with the render plugins, no window): steps it S seconds,
pauses it, then writes one PNG per render mode into DIR as <scene>_<mode>.png. Without a GPU
it needs Mesa's lavapipe (Debian: mesa-vulkan-drivers).

OPTIONS:
    --seconds S     simulated seconds first (default 0.5)
    --out DIR       where the PNGs go (default shots)
    --mode M        particles, splats, surface or surface-particles (repeatable; default all)
    --colour C      water, speed, density-error or pressure (default water)
    --size WxH      image size in pixels (default 640x480)
    --set PATH=VALUE  override a scene field

EXAMPLE:
    tidepool shot assets/validation/dam_break.ron --seconds 0.6 --out docs/img";

/// The web build: the sandbox with the pool bundled (a browser page has no files to
/// read; the command line is for native builds).
#[cfg(all(feature = "app", target_arch = "wasm32"))]
fn main() {
    match scene::load_str(include_str!("../assets/scenes/pool.ron"), "pool.ron", &[]) {
        Ok(s) => {
            sandbox_app(s, None).run();
        }
        Err(e) => panic!("the bundled scene is invalid: {e}"),
    }
}

#[cfg(not(all(feature = "app", target_arch = "wasm32")))]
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
        Some("shot") => shot(&args[1..]),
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
                "ok: {}: \"{}\": {} fluid(s), {particles} particles, {} bodies, {} emitters, {} drains, {} force fields",
                file.display(),
                s.name,
                s.fluids.len(),
                s.bodies.len(),
                s.emitters.len(),
                s.drains.len(),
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

#[cfg(feature = "app")]
fn play(args: &[String]) -> Outcome {
    let file = match args.first().map(String::as_str) {
        Some("--help" | "-h") => {
            println!("{PLAY_HELP}");
            for (key, what) in tidepool::app::KEYS {
                println!("    {key:<12}{what}");
            }
            return Ok(ExitCode::SUCCESS);
        }
        Some(f) if f.starts_with('-') => return Err(format!("play: unknown option `{f}`")),
        Some(f) => PathBuf::from(f),
        None => PathBuf::from(DEFAULT_PLAY_SCENE),
    };
    if let Some(extra) = args.get(1) {
        return Err(format!("play: one scene file only, got `{extra}`"));
    }
    // Check first, so a broken file fails here with its line and field.
    let scene = load(&file, &[])?;
    if let Some(why) = no_display() {
        return Err(format!(
            "play: {why}; run it in a desktop session (or under Xvfb), or render offscreen with `tidepool shot {}`",
            file.display()
        ));
    }
    let dir = std::fs::canonicalize(
        file.parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    )
    .map_err(|e| format!("play: {}: {e}", file.display()))?;
    let name = file
        .file_name()
        .ok_or_else(|| format!("play: {} is not a file", file.display()))?
        .to_string_lossy()
        .into_owned();
    sandbox_app(scene, Some((dir, name))).run();
    Ok(ExitCode::SUCCESS)
}

/// Why no window can open here, if none can (Linux and the BSDs need an X11 display: winit
/// would panic without one).
#[cfg(feature = "app")]
fn no_display() -> Option<String> {
    let unix_desktop = cfg!(all(
        unix,
        not(target_os = "macos"),
        not(target_os = "ios"),
        not(target_os = "android")
    ));
    let has = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    (unix_desktop && !has("DISPLAY")).then(|| {
        if has("WAYLAND_DISPLAY") {
            "no X11 display (DISPLAY is unset; this build talks X11, e.g. through XWayland)".into()
        } else {
            "no display (DISPLAY is unset)".into()
        }
    })
}

/// The windowed sandbox with `scene`: loaded through the asset server from `source` (folder,
/// file name: hot reload) or, without one (the web build), spawned as it is.
#[cfg(feature = "app")]
fn sandbox_app(scene: scene::Scene, source: Option<(PathBuf, String)>) -> bevy::prelude::App {
    use bevy::prelude::*;
    use tidepool::app::SandboxAppPlugin;
    use tidepool::plugin::{FluidSceneRoot, SandboxPlugins, spawn_scene};
    let mut app = App::new();
    let window = WindowPlugin {
        primary_window: Some(Window {
            title: format!("tidepool — {}", scene.name),
            resolution: (1280, 800).into(),
            // The web page's canvas, filling its parent.
            canvas: Some("#tidepool".into()),
            fit_canvas_to_parent: true,
            ..default()
        }),
        ..default()
    };
    let assets = match &source {
        Some((dir, _)) => AssetPlugin {
            file_path: dir.display().to_string(),
            ..default()
        },
        None => AssetPlugin::default(),
    };
    app.add_plugins(DefaultPlugins.set(assets).set(window))
        .add_plugins((SandboxPlugins, SandboxAppPlugin::default()));
    match source {
        Some((dir, name)) => {
            // The panel's scene picker: the scene files beside this one.
            app.insert_resource(tidepool::app::SceneFiles::scan(dir));
            app.add_systems(
                Startup,
                move |mut commands: Commands, server: Res<AssetServer>| {
                    commands.spawn(FluidSceneRoot(server.load(name.clone())));
                },
            );
        }
        None => {
            app.add_systems(Startup, move |world: &mut World| {
                if let Err(e) = spawn_scene(world, &scene) {
                    error!("the scene does not spawn: {e}");
                }
            });
        }
    }
    app
}

#[cfg(all(feature = "app", not(target_arch = "wasm32")))]
fn shot(args: &[String]) -> Outcome {
    use tidepool::app::shot::{self, ShotOptions};
    use tidepool::app::{ColourMode, RenderMode};
    let mut a = Args { rest: args };
    let mut file = None::<PathBuf>;
    let mut sets = Vec::new();
    let mut options = ShotOptions {
        out_dir: Some(PathBuf::from("shots")),
        modes: Vec::new(),
        ..Default::default()
    };
    while let Some(arg) = a.next() {
        match arg {
            "--seconds" => options.seconds = a.value(arg)?,
            "--out" => options.out_dir = Some(a.value::<PathBuf>(arg)?),
            "--mode" => {
                let m: String = a.value(arg)?;
                options.modes.push(RenderMode::from_name(&m).ok_or_else(|| {
                    format!("shot: --mode `{m}`: expected particles, splats, surface or surface-particles")
                })?);
            }
            "--colour" | "--color" => {
                let c: String = a.value(arg)?;
                options.colour = ColourMode::from_name(&c).ok_or_else(|| {
                    format!(
                        "shot: --colour `{c}`: expected water, speed, density-error or pressure"
                    )
                })?;
            }
            "--size" => {
                let v: String = a.value(arg)?;
                let (w, h) = v
                    .split_once('x')
                    .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
                    .filter(|&(w, h)| (16..=8192).contains(&w) && (16..=8192).contains(&h))
                    .ok_or_else(|| {
                        format!("shot: --size `{v}`: expected WxH, 16 to 8192 each, e.g. 640x480")
                    })?;
                (options.width, options.height) = (w, h);
            }
            "--set" => sets.push(a.value::<String>(arg)?),
            "--help" | "-h" => {
                println!("{SHOT_HELP}");
                return Ok(ExitCode::SUCCESS);
            }
            f if f.starts_with('-') => return Err(format!("shot: unknown option `{f}`")),
            f if file.is_none() => file = Some(PathBuf::from(f)),
            f => return Err(format!("shot: one scene file only, got a second: `{f}`")),
        }
    }
    if !(options.seconds.is_finite() && options.seconds >= 0.0) {
        return Err("shot: --seconds must be a finite number ≥ 0".into());
    }
    if options.modes.is_empty() {
        options.modes = RenderMode::ALL.to_vec();
    }
    let file = file.ok_or("shot: which scene? (tidepool shot SCENE.ron)")?;
    let scene = load(&file, &sets)?;
    for s in shot::render(&scene, &options)? {
        let c = s.count(8.0);
        println!(
            "{}: {} water pixels in the fluid's rectangle of {} ({:.0} %)",
            s.path.as_deref().unwrap_or(Path::new("-")).display(),
            c.water_inside,
            c.inside,
            100.0 * c.water_inside as f64 / c.inside.max(1) as f64
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(feature = "app")]
fn render_bench(sizes: Vec<usize>, frames: usize) -> Outcome {
    use tidepool::app::bench;
    let mut rows = Vec::new();
    for n in sizes {
        rows.push(bench::render(n, frames).map_err(|e| e.to_string())?);
        eprintln!("measured the render preparation of {n} particles");
    }
    println!(
        "CPU time per frame of each render mode (splat instances and their render-world copy, or marching cubes and the Bevy mesh), {} threads, dam break 0.25 s after release; MB: handed to the GPU per frame\n",
        rayon::current_num_threads()
    );
    print!("{}", bench::render_markdown(&rows));
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "app"))]
fn render_bench(_: Vec<usize>, _: usize) -> Outcome {
    Err("bench: --render needs the `app` feature".into())
}

#[cfg(not(feature = "app"))]
fn play(_: &[String]) -> Outcome {
    Err("play: this build has no window (it was built without the `app` feature)".into())
}

#[cfg(not(all(feature = "app", not(target_arch = "wasm32"))))]
fn shot(_: &[String]) -> Outcome {
    Err("shot: this build has no renderer (it was built without the `app` feature)".into())
}

fn bench_cmd(args: &[String]) -> Outcome {
    if args.first().map(String::as_str) == Some("trade") {
        tidepool::bench::trade::main(&args[1..]).map_err(|e| format!("bench trade: {e}"))?;
        return Ok(ExitCode::SUCCESS);
    }
    if args.first().map(String::as_str) == Some("models") {
        tidepool::bench::models::main(&args[1..]).map_err(|e| format!("bench models: {e}"))?;
        return Ok(ExitCode::SUCCESS);
    }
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
    let mut render = false;
    let mut overrides: Vec<String> = Vec::new();
    while let Some(flag) = a.next() {
        match flag {
            "--particles" => sizes.push(a.value(flag)?),
            "--set" => overrides.push(a.value(flag)?),
            "--surface" => surface = true,
            "--render" => render = true,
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
    if (core || surface || render) && !overrides.is_empty() {
        return Err("bench: --set goes with a scene file or the plugin's --particles".into());
    }
    if !core && (config.shuffle || !config.parallel || config.ordering != CellOrdering::ZOrder) {
        return Err("bench: --ordering, --shuffle and --serial go with --core".into());
    }
    if render {
        if file.is_some() || core || surface {
            return Err("bench: --render goes with --particles only".into());
        }
        return render_bench(
            if sizes.is_empty() {
                vec![20_000, 100_000]
            } else {
                sizes
            },
            config.steps.min(20),
        );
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
        let s = load(f, &overrides)?;
        rows.push(bench::run_scene(&s, config.warmup, config.steps)?);
    } else {
        if sizes.is_empty() {
            sizes = vec![1_000, 10_000, 50_000, 100_000];
        }
        for n in sizes {
            let row = if core {
                bench::run(n, config).map_err(|e| e.to_string())?
            } else if overrides.is_empty() {
                bench::run_scene(&bench::dam_break_scene(n), config.warmup, config.steps)?
            } else {
                let text = bench::dam_break_scene_text(n);
                let s = tidepool::scene::load_str(&text, "dam break", &overrides)
                    .map_err(|e| e.to_string())?;
                bench::run_scene(&s, config.warmup, config.steps)?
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
