//! What each subcommand does, once clap has read its flags ([`super::args`]).

use super::args::{
    BenchArgs, BenchSweep, Budget, CheckArgs, Ordering, PlayArgs, RunArgs, SceneArgs, ShotArgs,
};
use anyhow::{Context, bail};
use std::path::Path;
use std::process::ExitCode;
use tidepool::bench;
use tidepool::headless::{self, RunOptions};
use tidepool::scene;
use tidepool::sph::CellOrdering;

/// The scene `tidepool play` opens without an argument.
#[cfg_attr(not(feature = "app"), allow(dead_code))]
const DEFAULT_PLAY_SCENE: &str = "assets/scenes/pool.ron";

/// The worker threads of the SPH passes.
fn threads(common: &SceneArgs) -> anyhow::Result<()> {
    if let Some(n) = common.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.into())
            .build_global()
            .context("--threads")?;
    }
    Ok(())
}

/// Loads a scene, reporting the first problem (and how many more there are).
fn load(path: &Path, sets: &[String]) -> anyhow::Result<scene::Scene> {
    scene::load_file(path, sets).map_err(|e| {
        let more = e.0.len() - 1;
        if more > 0 {
            anyhow::anyhow!("{} (and {more} more: see `tidepool check`)", e.first())
        } else {
            anyhow::anyhow!("{}", e.first())
        }
    })
}

/// The particle count `budget` asks of `scene` and where it came from: `auto` times this
/// machine first ([`headless::calibrate`], its account on stderr).
fn budget_count(
    scene: &scene::Scene,
    budget: Budget,
) -> anyhow::Result<tidepool::plugin::ParticleBudget> {
    use tidepool::plugin::{BudgetSource, ParticleBudget};
    Ok(match budget {
        Budget::Scene => ParticleBudget::default(),
        Budget::Count(n) => ParticleBudget {
            particles: Some(n),
            source: BudgetSource::Count,
            ..Default::default()
        },
        Budget::Auto => {
            eprintln!(
                "budget: timing this machine on \"{}\" (a few seconds) ...",
                scene.name
            );
            let c = headless::calibrate(scene).context("--particles auto")?;
            eprintln!("budget: auto: {c}");
            ParticleBudget {
                particles: Some(c.particles),
                source: BudgetSource::Auto,
                calibration: Some((c.particles, c.to_string())),
                last: None,
            }
        }
    })
}

/// `scene` at the particle count `budget` asks for (the scene itself for `scene`), with the
/// count and where it came from; a limit that held the count back goes to stderr.
fn budgeted(
    scene: scene::Scene,
    budget: Budget,
) -> anyhow::Result<(scene::Scene, Option<u64>, tidepool::plugin::BudgetSource)> {
    let b = budget_count(&scene, budget)?;
    let (source, Some(n)) = (b.source, b.particles) else {
        return Ok((scene, None, b.source));
    };
    let b = scene::budget::at_particles(&scene, n);
    if let Some(l) = &b.limit {
        eprintln!("budget: {n} particles asked, {} laid: {l}", b.particles);
    }
    Ok((b.scene, Some(n), source))
}

/// `tidepool run`: the JSON summary on stdout, warnings on stderr as they are raised, a
/// progress bar on stderr if it is a terminal.
pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    threads(&a.common)?;
    let options = RunOptions {
        seconds: a.seconds,
        out: a.out,
        every: a.every,
        surface: a.surface,
    };
    let scene = load(&a.scene, &a.common.sets)?;
    let (scene, asked, source) = budgeted(scene, a.budget.particles.unwrap_or(Budget::Scene))?;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        // Hidden by itself when stderr is not a terminal.
        let bar = indicatif::ProgressBar::new(1000);
        bar.set_style(
            indicatif::ProgressStyle::with_template("[{bar:30}] {msg}  ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("#>."),
        );
        bar
    };
    let summary = headless::run_with(&scene, &options, |p| {
        for w in p.new_warnings {
            bar.suspend(|| eprintln!("warning: {w}"));
        }
        if bar.is_hidden() {
            return;
        }
        let frac = (p.time / p.end.max(1e-12)).clamp(0.0, 1.0);
        bar.set_position((frac * 1000.0) as u64);
        bar.set_message(format!(
            "t = {:.3}/{:.3} s  {:.0} steps/s",
            p.time,
            p.end,
            p.steps as f64 / p.wall.max(1e-9)
        ));
    });
    bar.finish_and_clear();
    let mut summary = summary.with_context(|| format!("run {}", a.scene.display()))?;
    summary.budget = source.name().into();
    summary.particle_budget = asked;
    println!("{}", summary.to_json());
    Ok(ExitCode::SUCCESS)
}

/// `tidepool check`: `ok: ...` and 0, or every problem and 1.
pub fn check(a: CheckArgs) -> anyhow::Result<ExitCode> {
    match scene::load_file(&a.scene, &a.sets) {
        Ok(s) => {
            let built = scene::build(&s)?;
            let particles: usize = built.fluids.iter().map(|(_, f)| f.len()).sum();
            println!(
                "ok: {}: \"{}\": {} fluid(s), {particles} particles, {} bodies, {} emitters, {} drains, {} force fields",
                a.scene.display(),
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

/// `tidepool bench`: the step benchmark, or its `trade`, `models`, `buoyancy` and `colliders`
/// sweeps.
pub fn bench(a: BenchArgs) -> anyhow::Result<ExitCode> {
    match &a.sweep {
        Some(BenchSweep::Trade(t)) => {
            bench::trade::report(&t.options()).context("bench trade")?;
            return Ok(ExitCode::SUCCESS);
        }
        Some(BenchSweep::Models(m)) => {
            bench::models::report(m.particles as usize, m.steps as usize)
                .context("bench models")?;
            return Ok(ExitCode::SUCCESS);
        }
        Some(BenchSweep::Buoyancy(b)) => {
            b.run().context("bench buoyancy")?;
            return Ok(ExitCode::SUCCESS);
        }
        Some(BenchSweep::Colliders(c)) => {
            bench::colliders::report(
                c.particles as usize,
                c.steps as usize,
                c.settle,
                c.rounds as usize,
                c.only.as_deref(),
            )
            .context("bench colliders")?;
            return Ok(ExitCode::SUCCESS);
        }
        None => {}
    }
    threads(&a.common)?;
    let config = bench::BenchConfig {
        warmup: a.warmup as usize,
        steps: a.steps as usize,
        ordering: match a.ordering {
            Ordering::Z => CellOrdering::ZOrder,
            Ordering::Row => CellOrdering::RowMajor,
            Ordering::None => CellOrdering::Unsorted,
        },
        parallel: !a.serial,
        shuffle: a.shuffle,
    };
    let mut sizes: Vec<usize> = a.particles.iter().map(|&n| n as usize).collect();
    let overrides = &a.common.sets;
    let (core, surface, render) = (a.core, a.surface, a.render);
    if a.scene.is_some() && (core || !sizes.is_empty()) {
        bail!("bench: give a scene file or --particles/--core, not both");
    }
    if (core || surface || render) && !overrides.is_empty() {
        bail!("bench: --set goes with a scene file or the plugin's --particles");
    }
    if !core && (config.shuffle || !config.parallel || config.ordering != CellOrdering::ZOrder) {
        bail!("bench: --ordering, --shuffle and --serial go with --core");
    }
    if render {
        if a.scene.is_some() || core || surface {
            bail!("bench: --render goes with --particles only");
        }
        if sizes.is_empty() {
            sizes = vec![20_000, 100_000];
        }
        return render_bench(sizes, config.steps.min(20));
    }
    if surface {
        if a.scene.is_some() || core {
            bail!("bench: --surface goes with --particles only");
        }
        if sizes.is_empty() {
            sizes = vec![20_000, 100_000];
        }
        let mut rows = Vec::new();
        for n in sizes {
            rows.push(bench::surface(n, config.steps.min(20))?);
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
    if let Some(f) = &a.scene {
        let s = load(f, overrides)?;
        rows.push(bench::run_scene(&s, config.warmup, config.steps)?);
    } else {
        if sizes.is_empty() {
            sizes = vec![1_000, 10_000, 50_000, 100_000];
        }
        for n in sizes {
            let row = if core {
                bench::run(n, config)?
            } else {
                let text = bench::dam_break_scene_text(n);
                let s = scene::load_str(&text, "dam break", overrides)?;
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

#[cfg(feature = "app")]
fn render_bench(sizes: Vec<usize>, frames: usize) -> anyhow::Result<ExitCode> {
    use tidepool::app::bench;
    let mut rows = Vec::new();
    for n in sizes {
        rows.push(bench::render(n, frames)?);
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
fn render_bench(_: Vec<usize>, _: usize) -> anyhow::Result<ExitCode> {
    bail!("bench: --render needs the `app` feature")
}

/// `tidepool play`: the sandbox window.
#[cfg(feature = "app")]
pub fn play(a: PlayArgs) -> anyhow::Result<ExitCode> {
    use std::path::PathBuf;
    let file = a.scene.unwrap_or_else(|| PathBuf::from(DEFAULT_PLAY_SCENE));
    // Check first, so a broken file fails here with its line and field.
    let scene = load(&file, &[])?;
    if let Some(why) = no_display() {
        bail!(
            "play: {why}; run it in a desktop session (or under Xvfb), or render offscreen with `tidepool shot {}`",
            file.display()
        );
    }
    let dir = std::fs::canonicalize(
        file.parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    )
    .with_context(|| format!("play: {}", file.display()))?;
    let name = file
        .file_name()
        .with_context(|| format!("play: {} is not a file", file.display()))?
        .to_string_lossy()
        .into_owned();
    let budget = budget_count(&scene, a.budget.particles.unwrap_or(Budget::Auto))?;
    let mut app = sandbox_app(scene, Some((dir, name)));
    app.insert_resource(budget);
    app.run();
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "app"))]
pub fn play(_: PlayArgs) -> anyhow::Result<ExitCode> {
    bail!("play: this build has no window (it was built without the `app` feature)")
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
pub fn sandbox_app(
    scene: scene::Scene,
    source: Option<(std::path::PathBuf, String)>,
) -> bevy::prelude::App {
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
    tidepool::plugin::fixed_schedules_on_one_thread(&mut app);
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

/// `tidepool shot`: one PNG per render mode, and each picture's water pixels.
#[cfg(all(feature = "app", not(target_arch = "wasm32")))]
pub fn shot(a: ShotArgs) -> anyhow::Result<ExitCode> {
    use tidepool::app::shot::{self, ShotOptions};
    use tidepool::app::{ColourMode, RenderMode};
    if !(a.seconds.is_finite() && a.seconds >= 0.0) {
        bail!("shot: --seconds must be a finite number ≥ 0");
    }
    let mut modes: Vec<RenderMode> = a
        .mode
        .iter()
        .filter_map(|m| RenderMode::from_name(m))
        .collect();
    if modes.is_empty() {
        modes = RenderMode::ALL.to_vec();
    }
    let options = ShotOptions {
        seconds: a.seconds,
        out_dir: Some(a.out),
        modes,
        colour: ColourMode::from_name(&a.colour).unwrap_or_default(),
        width: a.size.0,
        height: a.size.1,
    };
    let scene = load(&a.scene, &a.sets)?;
    let (scene, _, _) = budgeted(scene, a.budget.particles.unwrap_or(Budget::Scene))?;
    let shots = shot::render(&scene, &options).context("shot")?;
    for s in shots {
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

#[cfg(not(all(feature = "app", not(target_arch = "wasm32"))))]
pub fn shot(_: ShotArgs) -> anyhow::Result<ExitCode> {
    bail!("shot: this build has no renderer (it was built without the `app` feature)")
}
