//! The command line's definition (clap derive): every subcommand, flag and `--help` text
//! comes from here, and so do the shell completions (`tidepool completions bash`).

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use tidepool::bench::args::{BuoyancyArgs, CollidersArgs, ModelsArgs, TradeArgs};

/// Each subcommand's `--help` opens with its usage line (`tidepool run [OPTIONS] ...`).
const HELP: &str = "{usage}\n\n{about-with-newline}\n{all-args}{after-help}";

/// tidepool — SPH fluid + rigid-body sandbox (Müller, Charypar & Gross 2003).
#[derive(Parser, Debug)]
#[command(
    name = "tidepool",
    version,
    help_template = "{name} {version} — SPH fluid + rigid-body sandbox (Müller et al. 2003)\n\n{usage-heading} {usage}\n\n{all-args}{after-help}",
    after_help = "Play scenes ship in assets/scenes/ (pool, dam_break, splash, stirred_glass, pour, tap, boat, droplet); validation and benchmark scenes in assets/validation/. docs/scenes.md documents every field.\n\nExit status: 0 on success, 1 on any error (one line on stderr: `error: ...`)."
)]
pub struct Cli {
    /// What to do (without one: this help).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Runs a scene headless (no window, no GPU) and prints a JSON summary on stdout.
    #[command(help_template = HELP, after_help = RUN_AFTER)]
    Run(RunArgs),
    /// Checks a scene file: every problem with file:line:column, field and what was expected.
    #[command(help_template = HELP, after_help = CHECK_AFTER)]
    Check(CheckArgs),
    /// Particle-steps per second of the step and of each stage, through the Bevy plugin;
    /// `trade` and `models` for the solvers' cost against accuracy and each model's price.
    #[command(help_template = HELP, after_help = BENCH_AFTER, args_conflicts_with_subcommands = true)]
    Bench(BenchArgs),
    /// The sandbox window with a scene (default: the pool; hot reload: edit the file while it
    /// runs).
    #[command(help_template = HELP)]
    Play(PlayArgs),
    /// Renders a scene offscreen (no window; lavapipe on a machine without a GPU) into PNGs.
    #[command(help_template = HELP, after_help = SHOT_AFTER)]
    Shot(ShotArgs),
    /// Prints a shell completion script, e.g. `tidepool completions bash > ~/.local/share/bash-completion/completions/tidepool`.
    #[command(help_template = HELP)]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

const RUN_AFTER: &str = "The summary is one JSON object on one line: scene, fluids, bodies, particles, steps, sim_seconds, wall_seconds, particle_steps_per_second, density_error_mean_pct, density_error_max_pct, emitted, drained, particles_outside, nan_count, frames, stage_ms {neighbours, density, forces, pressure, integrate}, solver, dt_min, dt_mean, dt_max, iterations_mean, warnings, sensors, compression_mean_pct (the compression alone: mean max(ρ − ρ0, 0)/ρ0, what the implicit solvers' tolerances bound), spacing (the first fluid's, m), budget (scene, count or auto: where the particle count came from), particle_budget (the count asked for; null for the scene's own). Warnings (blow-up, Courant, a solve that did not converge) also go to stderr as `warning: ...` when raised.

With --out: DIR/particles_KKKKK.csv (x,y,z,vx,vy,vz,density,pressure,surface; pressure in Pa, within h of the container's walls extrapolated from the water farther in), DIR/bodies_KKKKK.csv (name,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz) and DIR/frames.csv (k,t) at t = 0, every T seconds and at the end.

Example:
    tidepool run assets/validation/dam_break.ron --seconds 2 --out frames --every 0.05";

const CHECK_AFTER: &str = "Prints a one-line description and exits 0 if the scene is valid; otherwise prints every problem as `error: FILE:LINE:COLUMN: FIELD: what was expected` and exits 1.

Example:
    tidepool check assets/validation/drop.ron";

const BENCH_AFTER: &str = "Without a scene: dam breaks of 1k, 10k, 50k and 100k particles (or --particles). Prints a Markdown table.

Example:
    tidepool bench --particles 50000 --steps 200";

const SHOT_AFTER: &str = "Steps the scene S seconds, pauses it, then writes one PNG per render mode into DIR as <scene>_<mode>.png. Without a GPU it needs Mesa's lavapipe (Debian: mesa-vulkan-drivers).

Example:
    tidepool shot assets/validation/dam_break.ron --seconds 0.6 --out docs/img";

/// `tidepool run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// The scene file.
    #[arg(value_name = "SCENE.ron")]
    pub scene: PathBuf,
    /// Simulated seconds to run.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub seconds: f64,
    /// Write CSV frames into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Simulated seconds between frames [default: 0.1].
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub every: Option<f64>,
    /// With each frame also DIR/surface_KKKKK.obj (the fluids' surface by marching cubes on
    /// the colour field, cell h/2) and DIR/particles_KKKKK.ply (x, y, z, density, pressure,
    /// surface).
    #[arg(long)]
    pub surface: bool,
    #[command(flatten)]
    pub common: SceneArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
    /// No progress bar (it is drawn on stderr only when that is a terminal).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Flags every scene-running subcommand takes.
#[derive(Args, Debug, Clone, Default)]
pub struct SceneArgs {
    /// Override a scene field, e.g. --set solver.dt=0.002 or --set fluids[0].spacing=0.01
    /// (VALUE is RON); checked like the file. Repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// Worker threads for the SPH passes [default: all cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
}

/// The particle budget of `run`, `play` and `shot`.
#[derive(Args, Debug, Clone, Default)]
pub struct BudgetArgs {
    /// Lay the scene's water at about N particles (the spacing, h, a step the scene sets and
    /// the emitters' rates follow; never coarser than 2.5 spacings across the smallest body),
    /// `auto` (time this machine for a few seconds and take the most particles it steps at
    /// 1.2x real time) or `scene` (the scene's own spacing) [default: `scene`; for `play`:
    /// `auto`].
    #[arg(long, value_name = "N|auto|scene", value_parser = budget)]
    pub particles: Option<Budget>,
}

/// A `--particles` value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Budget {
    /// The scene's own spacing.
    Scene,
    /// Measure this machine.
    Auto,
    /// About this many particles.
    Count(u64),
}

/// `N` (1 to 20 000 000), `auto` or `scene`.
fn budget(v: &str) -> Result<Budget, String> {
    match v {
        "auto" => Ok(Budget::Auto),
        "scene" => Ok(Budget::Scene),
        _ => v
            .parse::<u64>()
            .ok()
            .filter(|n| (1..=tidepool::sph::fluid::MAX_PARTICLES as u64).contains(n))
            .map(Budget::Count)
            .ok_or_else(|| {
                format!(
                    "expected a particle count from 1 to {}, `auto` or `scene`, got `{v}`",
                    tidepool::sph::fluid::MAX_PARTICLES
                )
            }),
    }
}

/// `tidepool check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The scene file.
    #[arg(value_name = "SCENE.ron")]
    pub scene: PathBuf,
    /// Override a scene field, as for `run` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
}

/// `tidepool bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// `trade` or `models` (else the step benchmark).
    #[command(subcommand)]
    pub sweep: Option<BenchSweep>,
    /// A scene to time (default: the dam breaks of --particles).
    #[arg(value_name = "SCENE.ron")]
    pub scene: Option<PathBuf>,
    /// A dam break of about N particles (repeatable).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub particles: Vec<u32>,
    /// Timed SPH steps (whole ticks, so a few more may run).
    #[arg(long, value_name = "K", default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    pub steps: u32,
    /// Untimed steps first.
    #[arg(long, value_name = "K", default_value_t = 50)]
    pub warmup: u32,
    #[command(flatten)]
    pub common: SceneArgs,
    /// Time the SPH core alone, without Bevy (also takes --ordering, --shuffle, --serial).
    #[arg(long)]
    pub core: bool,
    /// Cell order of the particles (with --core).
    #[arg(long, value_enum, default_value_t = Ordering::Z)]
    pub ordering: Ordering,
    /// Start from shuffled particles (with --core).
    #[arg(long)]
    pub shuffle: bool,
    /// One thread (with --core).
    #[arg(long)]
    pub serial: bool,
    /// Time marching cubes on dam breaks of --particles N (default 20k, 100k) instead of the
    /// step.
    #[arg(long)]
    pub surface: bool,
    /// Time what each render mode costs the CPU per frame (splat instances, or the surface
    /// into the Bevy mesh) beside the SPH steps of a frame.
    #[arg(long)]
    pub render: bool,
}

/// The benchmark sweeps.
#[derive(Subcommand, Debug)]
pub enum BenchSweep {
    /// Every pressure solver over a sweep of its knobs on a resting tank and a dam break:
    /// DIR/trade.csv, DIR/trade.svg, the cheapest setting per accuracy.
    #[command(help_template = HELP)]
    Trade(TradeArgs),
    /// The dam break with the models switched on one at a time, then with a rigid ball, a
    /// force field and an emitter: ns per particle-step and each model's price.
    #[command(help_template = HELP)]
    Models(ModelsArgs),
    /// Pairs of floating bodies (0.25 and 0.75 ρ0) against Archimedes for every pressure
    /// solver, shape (ball, cube, capsule, hull) and size in spacings: the convergence table.
    #[command(help_template = HELP)]
    Buoyancy(BuoyancyArgs),
    /// A resting tank alone, then with one body of each collider type at its surface, and
    /// held by a fixed mesh glass: what each collider adds to a fluid step (Müller's method,
    /// the play scenes' DFSPH, and that DFSPH at the tank's mean step held fixed).
    #[command(help_template = HELP)]
    Colliders(CollidersArgs),
}

/// The particle orders of `bench --core --ordering`.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ordering {
    /// Z-order (Morton) cells.
    Z,
    /// Row-major cells.
    Row,
    /// Unsorted.
    None,
}

/// `tidepool play`.
#[derive(Args, Debug)]
pub struct PlayArgs {
    /// The scene file [default: assets/scenes/pool.ron: a pool with things to throw more
    /// into]. Saving it while it runs spawns it anew (a broken file keeps the running scene
    /// and logs file:line:column and field); the panel's Scenes list offers the files beside
    /// it. H in the window shows every key.
    #[arg(value_name = "SCENE.ron")]
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

/// `tidepool shot`.
#[derive(Args, Debug)]
pub struct ShotArgs {
    /// The scene file.
    #[arg(value_name = "SCENE.ron")]
    pub scene: PathBuf,
    /// Simulated seconds first.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.5,
        allow_negative_numbers = true
    )]
    pub seconds: f64,
    /// Where the PNGs go.
    #[arg(long, value_name = "DIR", default_value = "shots")]
    pub out: PathBuf,
    /// Render mode (repeatable) [default: all].
    #[arg(long, value_name = "M", value_parser = ["particles", "splats", "surface", "surface-particles"])]
    pub mode: Vec<String>,
    /// Colour mode.
    #[arg(long, alias = "color", value_name = "C", default_value = "water", value_parser = ["water", "speed", "density-error", "pressure"])]
    pub colour: String,
    /// Image size in pixels, 16 to 8192 each.
    #[arg(long, value_name = "WxH", default_value = "640x480", value_parser = size)]
    pub size: (u32, u32),
    /// Override a scene field (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

/// `WxH`, 16 to 8192 each.
fn size(v: &str) -> Result<(u32, u32), String> {
    v.split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .filter(|&(w, h)| (16..=8192).contains(&w) && (16..=8192).contains(&h))
        .ok_or_else(|| format!("expected WxH, 16 to 8192 each, e.g. 640x480, got `{v}`"))
}
