//! The Bevy plugin in headless apps (`MinimalPlugins`, `TimeUpdateStrategy::ManualDuration`):
//! determinism, stage order, no ambiguities, run conditions, particle conservation, fluids
//! that interact, live settings, substeps, diagnostics, scenes through the asset server.

use bevy::asset::AssetPlugin;
use bevy::diagnostic::DiagnosticsStore;
use bevy::ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tidepool::headless;
use tidepool::plugin::prelude::*;
use tidepool::plugin::{
    FluidClock, FluidSceneRoot, FluidStageRuns, SceneAsset, SlowMotion, diagnostic_paths,
};
use tidepool::scene::{self, Scene};
use tidepool::sph::Fluid;

const TICK: f64 = 1.0 / 60.0;

fn scene(name: &str) -> Scene {
    scene::load_file(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/validation")
            .join(name),
        &[],
    )
    .unwrap()
}

/// All particles of all fluids as (fluid index, id, position, velocity), sorted by id.
fn state(app: &mut App) -> Vec<(usize, u32, Vec3, Vec3)> {
    let world = app.world_mut();
    let mut out = Vec::new();
    for (k, s) in world.query::<&FluidState>().iter(world).enumerate() {
        let p = &s.0.particles;
        for i in 0..p.len() {
            out.push((k, p.id[i], p.position[i], p.velocity[i]));
        }
    }
    out.sort_by_key(|e| (e.0, e.1));
    out
}

fn run_ticks(app: &mut App, n: usize) {
    for _ in 0..n {
        app.update();
    }
}

#[test]
fn two_runs_of_a_scene_are_identical() {
    let s = scene("two_fluids.ron");
    let mut a = headless::app(&s, TICK).unwrap();
    let mut b = headless::app(&s, TICK).unwrap();
    run_ticks(&mut a, 12);
    run_ticks(&mut b, 12);
    let (sa, sb) = (state(&mut a), state(&mut b));
    assert_eq!(sa.len(), 2500);
    let moved = sa.iter().filter(|e| e.3.length() > 0.05).count();
    assert!(
        moved > 100,
        "only {moved} particles move: the test would prove nothing"
    );
    let differ = sa.iter().zip(&sb).filter(|(x, y)| x != y).count();
    assert_eq!(
        differ, 0,
        "{differ} particles differ between two identical runs"
    );
}

#[test]
fn substeps_follow_the_fixed_schedule() {
    let mut app = headless::app(&scene("resting_tank.ron"), TICK).unwrap();
    run_ticks(&mut app, 61);
    let clock = *app.world().resource::<FluidClock>();
    // dt = 1 ms, tick = 1/60 s: 16 or 17 steps a tick; the fluid's time follows the schedule.
    assert!(
        (16..=17).contains(&clock.substeps),
        "{} substeps in a tick",
        clock.substeps
    );
    assert!(
        (clock.time - clock.target).abs() <= 0.5 * clock.dt as f64 + 1e-9,
        "fluid time {} vs schedule time {}",
        clock.time,
        clock.target
    );
    assert!(
        (clock.target - 1.0).abs() < 1.5 * TICK,
        "target {}",
        clock.target
    );
    let world = app.world_mut();
    let f = world.query::<&FluidState>().single(world).unwrap();
    assert_eq!(f.0.steps(), clock.steps, "every substep stepped the fluid");
}

/// Records which stage ran, in order.
#[derive(Resource, Clone, Default)]
struct Log(Arc<Mutex<Vec<FluidSystems>>>);

#[test]
fn stages_run_in_the_declared_order() {
    let mut app = headless::app(&scene("tap.ron"), TICK).unwrap();
    let log = Log::default();
    app.insert_resource(log.clone());
    let order = [
        FluidSystems::Emit,
        FluidSystems::Pose,
        FluidSystems::Neighbours,
        FluidSystems::Density,
        FluidSystems::Forces,
        FluidSystems::Integrate,
        FluidSystems::Coupling,
    ];
    for set in order {
        app.add_systems(
            FluidSubstep,
            (move |log: Res<Log>| log.0.lock().unwrap().push(set)).in_set(set),
        );
    }
    run_ticks(&mut app, 3);
    let got = log.0.lock().unwrap().clone();
    let steps = app.world().resource::<FluidClock>().steps as usize;
    assert!(steps > 0);
    assert_eq!(
        got.len(),
        order.len() * steps,
        "one probe per stage per step"
    );
    for (k, chunk) in got.chunks(order.len()).enumerate() {
        assert_eq!(chunk, order, "step {k}: stages out of order");
    }
}

/// Fails, naming the pairs, if any of `labels`' schedules in `app` has systems with
/// conflicting access and no order between them. Also used by the render tests.
pub fn assert_no_ambiguities(
    mut app: App,
    labels: &[bevy::ecs::intern::Interned<dyn ScheduleLabel>],
) {
    for &label in labels {
        app.edit_schedule(label, |s| {
            s.set_build_settings(ScheduleBuildSettings {
                ambiguity_detection: LogLevel::Error,
                ..Default::default()
            });
        });
    }
    app.finish();
    app.cleanup();
    for &label in labels {
        app.world_mut().schedule_scope(label, |world, s| {
            if let Err(e) = s.initialize(world) {
                panic!("{label:?}: {}", e.to_string(s.graph(), world));
            }
        });
    }
}

#[test]
fn the_plugin_has_no_system_order_ambiguities() {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, FluidPlugin::default()));
    assert_no_ambiguities(app, &[FixedUpdate.intern(), FluidSubstep.intern()]);
}

#[test]
fn a_model_no_fluid_uses_runs_no_system() {
    // Pair forces and colour field off, no emitter: only gravity acts, and the neighbour,
    // density, force and emitter stages never run.
    let s = scene::load_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/validation/dam_break.ron"),
        &[
            "solver.models.pressure=false".into(),
            "solver.models.viscosity=false".into(),
            "solver.models.surface_tension=false".into(),
            "solver.models.track_surface=false".into(),
            "container.max=(0.8, 5, 0.2)".into(),
        ],
    )
    .unwrap();
    let mut app = headless::app(&s, TICK).unwrap();
    let before = state(&mut app);
    run_ticks(&mut app, 13);
    let runs = *app.world().resource::<FluidStageRuns>();
    let steps = app.world().resource::<FluidClock>().steps;
    let t = app.world().resource::<FluidClock>().time;
    assert_eq!(runs.integrate, steps);
    assert_eq!(
        (runs.emit, runs.neighbours, runs.density, runs.forces),
        (0, 0, 0, 0),
        "stages of unused models ran: {runs:?}"
    );
    // Free fall: every particle dropped by ½ g t² (leap-frog is exact for constant g, up to
    // the half kick of the first step) unless it reached the floor.
    let after = state(&mut app);
    let drop = 0.5 * 9.81 * t * t;
    for (b, a) in before.iter().zip(&after) {
        let fell = (b.2.y - a.2.y) as f64;
        if a.2.y > 1e-3 {
            assert!(
                (fell - drop).abs() < 0.02 * drop,
                "fell {fell} m, free fall {drop} m"
            );
        }
    }
}

#[test]
fn emitters_run_only_when_present_and_particles_are_never_lost() {
    let mut app = headless::app(&scene("tap.ron"), TICK).unwrap();
    run_ticks(&mut app, 31);
    let runs = *app.world().resource::<FluidStageRuns>();
    assert!(runs.emit > 0, "the emitter stage ran");
    let world = app.world_mut();
    let emitted: u64 = world
        .query::<&FluidEmitter>()
        .iter(world)
        .map(|e| e.emitter.emitted)
        .sum();
    let (rate, start) = world
        .query::<&FluidEmitter>()
        .iter(world)
        .map(|e| (e.emitter.rate as f64, e.emitter.start))
        .next()
        .unwrap();
    let t = world.resource::<FluidClock>().time;
    let expected = rate * (t - start);
    let f = world.query::<&FluidState>().single(world).unwrap();
    let layer = 9.0; // lattice points within r − s/2 = 1.5 spacings of the axis
    assert!(
        (emitted as f64 - expected).abs() <= layer,
        "{emitted} particles emitted in {t:.3} s at {rate:.0}/s (expected {expected:.0})"
    );
    assert_eq!(f.0.len() as u64, emitted, "particles = emitted");
    let mut ids = f.0.particles.id.clone();
    ids.sort_unstable();
    assert!(
        ids.iter().enumerate().all(|(k, &id)| id == k as u32),
        "ids 0..n, none lost"
    );

    let mut app = headless::app(&scene("resting_tank.ron"), TICK).unwrap();
    run_ticks(&mut app, 30);
    let n = state(&mut app).len();
    assert_eq!(n, 8000, "resting tank keeps its particles");
    assert_eq!(app.world().resource::<FluidStageRuns>().emit, 0);
}

#[test]
fn two_fluid_entities_push_each_other() {
    let mut p = tidepool::sph::FluidParams::water();
    p.models.gravity = false;
    let block = |min: Vec3, max: Vec3, v: Vec3| Fluid::block(p.clone(), min, max, v).unwrap();
    let container = BoxContainer::new(Vec3::splat(-1.0), Vec3::splat(1.0), 0.0).unwrap();
    let mut app = headless::app(&Scene::default(), TICK).unwrap();
    {
        let mut commands = app.world_mut().commands();
        spawn_fluid(
            &mut commands,
            "a",
            block(
                Vec3::new(-0.2, -0.08, -0.08),
                Vec3::new(0.0, 0.08, 0.08),
                Vec3::X,
            ),
            container,
        );
        spawn_fluid(
            &mut commands,
            "b",
            block(
                Vec3::new(0.02, -0.08, -0.08),
                Vec3::new(0.22, 0.08, 0.08),
                Vec3::ZERO,
            ),
            container,
        );
    }
    app.world_mut().flush();
    let momentum = |app: &mut App| -> Vec<f64> {
        let world = app.world_mut();
        world
            .query::<&FluidState>()
            .iter(world)
            .map(|s| {
                let m = s.0.particle_mass() as f64;
                s.0.particles.velocity.iter().map(|v| v.x as f64 * m).sum()
            })
            .collect()
    };
    let p0 = momentum(&mut app);
    run_ticks(&mut app, 13);
    let p1 = momentum(&mut app);
    assert_eq!(p0[1], 0.0);
    assert!(
        p1[1] > 0.2 * p0[0],
        "b gained {} of a's {} kg m/s",
        p1[1],
        p0[0]
    );
    let total = (p1[0] + p1[1] - p0[0]).abs() / p0[0];
    assert!(total < 1e-4, "momentum drifted by {total:.2e}");
}

#[test]
fn settings_apply_next_step_and_invalid_ones_are_refused() {
    let mut app = headless::app(&scene("resting_tank.ron"), TICK).unwrap();
    run_ticks(&mut app, 2);
    let world = app.world_mut();
    let (mut settings, _) = world
        .query::<(&mut FluidSettings, &FluidStatus)>()
        .single_mut(world)
        .unwrap();
    settings.0.viscosity = 3.0;
    run_ticks(&mut app, 1);
    let world = app.world_mut();
    let (state, status) = world
        .query::<(&FluidState, &FluidStatus)>()
        .single(world)
        .unwrap();
    assert_eq!(state.0.params().viscosity, 3.0);
    assert_eq!(status.rejected, None);

    let mut settings = world
        .query::<&mut FluidSettings>()
        .single_mut(world)
        .unwrap();
    settings.0.dt = -1.0;
    run_ticks(&mut app, 2);
    let world = app.world_mut();
    let (state, status) = world
        .query::<(&FluidState, &FluidStatus)>()
        .single(world)
        .unwrap();
    assert_eq!(state.0.params().dt, 0.001, "the last good dt stays");
    let msg = status.rejected.clone().unwrap_or_default();
    assert!(msg.contains("dt"), "refusal names the field: {msg}");
    let clock = *app.world().resource::<FluidClock>();
    assert!(
        (16..=17).contains(&clock.substeps),
        "still stepping at 1 ms"
    );
}

#[test]
fn diagnostics_report_particles_and_density_error() {
    let mut app = headless::app(&scene("resting_tank.ron"), TICK).unwrap();
    run_ticks(&mut app, 30);
    let report = app
        .world()
        .resource::<tidepool::plugin::FluidReport>()
        .clone();
    assert_eq!(report.particles, 8000);
    assert!(report.neighbours_per_particle > 20.0 && report.neighbours_per_particle < 40.0);
    assert!(
        report.density_error_mean_pct < 5.0,
        "mean density error {} %",
        report.density_error_mean_pct
    );
    assert!(report.last_tick.total() > 0.0, "stage times measured");
    let store = app.world().resource::<DiagnosticsStore>();
    let particles = store
        .get(&diagnostic_paths::PARTICLES)
        .and_then(|d| d.value())
        .unwrap();
    assert_eq!(particles, 8000.0);
    let err = store
        .get(&diagnostic_paths::DENSITY_ERROR_MEAN)
        .and_then(|d| d.value())
        .unwrap();
    assert!((err - report.density_error_mean_pct).abs() < 1e-9);
}

/// A headless sandbox app whose assets live under `root` (watched for changes if `watch`),
/// and the handle of the scene asset at `path` in it (not yet spawned).
fn scene_asset_app(root: &Path, watch: bool, path: &str) -> (App, Handle<SceneAsset>) {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        AssetPlugin {
            file_path: root.display().to_string(),
            watch_for_changes_override: watch.then_some(true),
            ..Default::default()
        },
        SandboxPlugins,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        TICK,
    )));
    app.finish();
    app.cleanup();
    let handle = app.world().resource::<AssetServer>().load(path.to_owned());
    (app, handle)
}

#[test]
fn scene_files_load_through_the_asset_server() {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let (mut app, handle) = scene_asset_app(&assets, false, "validation/drop.ron");
    app.world_mut().spawn(FluidSceneRoot(handle));
    let mut particles = 0;
    for _ in 0..500 {
        app.update();
        let world = app.world_mut();
        particles = world
            .query::<&FluidState>()
            .iter(world)
            .map(|s| s.0.len())
            .sum();
        if particles > 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(particles, 3341, "the drop scene spawned from its asset");
}

#[test]
fn a_changed_scene_file_is_spawned_anew_and_a_broken_one_keeps_the_running_scene() {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hot_reload");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("scenes")).unwrap();
    let file = root.join("scenes/pool.ron");
    let pool =
        |x: f32| format!("Scene(fluids: [(blocks: [(min: (0, 0, 0), max: ({x}, 0.1, 0.1))])])\n");
    std::fs::write(&file, pool(0.1)).unwrap();

    let (mut app, handle) = scene_asset_app(&root, true, "scenes/pool.ron");
    app.world_mut().spawn(FluidSceneRoot(handle.clone()));
    let particles = |app: &mut App| -> usize {
        let world = app.world_mut();
        world
            .query::<&FluidState>()
            .iter(world)
            .map(|s| s.0.len())
            .sum()
    };
    // Updates until `done` holds (the watcher debounces file events for a few hundred ms).
    let wait = |app: &mut App, done: &dyn Fn(&mut App) -> bool| {
        for _ in 0..1000 {
            app.update();
            if done(app) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        false
    };
    assert!(
        wait(&mut app, &|a| particles(a) == 125),
        "first load: 5³ particles"
    );
    std::fs::write(&file, pool(0.2)).unwrap();
    assert!(
        wait(&mut app, &|a| particles(a) == 250),
        "the edited file (twice as wide) was not spawned anew: {} particles",
        particles(&mut app)
    );
    std::fs::write(&file, "Scene(fluids: [(spacing: -1)])\n").unwrap();
    let failed = wait(&mut app, &|a| {
        matches!(
            a.world().resource::<AssetServer>().load_state(&handle),
            bevy::asset::LoadState::Failed(_)
        )
    });
    assert!(failed, "the broken file was reported as a failed load");
    let state = app.world().resource::<AssetServer>().load_state(&handle);
    if let bevy::asset::LoadState::Failed(e) = state {
        assert!(
            e.to_string().contains("pool.ron:1:"),
            "error names the line: {e}"
        );
    }
    run_ticks(&mut app, 5);
    assert_eq!(particles(&mut app), 250, "the running scene stays");
}

/// Slow motion (issue 11): the next speed keeps the fluid steps within their share of the wall
/// time, eases towards it, halves at most per tick, and never exceeds real time.
#[test]
fn slow_motion_speed_keeps_the_steps_within_budget() {
    let s = SlowMotion {
        budget: 0.5,
        speed: 1.0,
    };
    // 0.4 × real time at full speed: 0.2 wanted, at most halved in one tick.
    assert_eq!(s.next_speed(0.4), 0.5);
    let mut t = s;
    for _ in 0..30 {
        t.speed = t.next_speed(0.4);
    }
    assert!((t.speed - 0.2).abs() < 1e-3, "converged to {}", t.speed);
    // A fast machine: back to real time, never above.
    for _ in 0..30 {
        t.speed = t.next_speed(50.0);
    }
    assert_eq!(t.speed, 1.0);
    assert_eq!(t.next_speed(f64::NAN), 1.0, "no measurement, no change");
    assert_eq!(
        SlowMotion {
            budget: 0.5,
            speed: 0.02
        }
        .next_speed(1e-9),
        SlowMotion::MIN_SPEED
    );
}

/// With [`SlowMotion`] in the app, a scene the machine cannot step within the budget runs the
/// virtual clock at budget × its real-time factor, and fixed ticks (and SPH steps) follow.
#[test]
fn a_slow_scene_runs_in_slow_motion_instead_of_stalling() {
    let mut app = headless::app(&scene("dam_break.ron"), TICK).unwrap();
    // A budget so small that no machine steps the dam break within it.
    app.insert_resource(SlowMotion {
        budget: 0.01,
        speed: 1.0,
    });
    run_ticks(&mut app, 120);
    let speed = app.world().resource::<SlowMotion>().speed;
    let factor = app.world().resource::<FluidReport>().real_time_factor;
    let relative = app.world().resource::<Time<Virtual>>().relative_speed_f64();
    assert!(
        speed < 0.5,
        "speed {speed} at a real-time factor of {factor}"
    );
    assert_eq!(
        relative, speed,
        "the virtual clock runs at the pacer's speed"
    );
    // Eased towards 0.01 × factor; the factor of the last tick scatters a little.
    let want = (0.01 * factor).max(SlowMotion::MIN_SPEED);
    assert!(
        (speed / want - 1.0).abs() < 0.5,
        "speed {speed}, wanted {want} (factor {factor})"
    );
    // The fluid's clock follows the virtual clock: far less than 120 ticks of 1/60 s.
    let t = app.world().resource::<FluidClock>().time;
    assert!(
        t < 0.5 * 120.0 * TICK,
        "the fluid ran {t} s in 120 frames of slow motion"
    );
}

/// Every play scene (assets/scenes, what `tidepool play` and its panel offer) loads and runs
/// one simulated second headless without a warning: no blow-up, no unconverged solve, every
/// particle finite, inside its container and accounted for (initial + poured − drained),
/// none faster than 5 m/s (nothing in these scenes falls more than 40 cm or is pushed).
#[test]
fn every_play_scene_runs_a_simulated_second_healthy_at_a_small_budget() {
    use tidepool::plugin::FluidReport;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    assert!(files.len() >= 8, "only {} play scenes", files.len());
    for file in &files {
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        let s = scene::load_file(file, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        // At a small budget: the scenes scale (their reference budgets are run by
        // `play_scenes_at_their_reference_budget_float_their_floaters_and_sink_their_sinkers`).
        let s = scene::budget::at_particles(&s, 2_000).scene;
        let (lo, hi) = (
            Vec3::from_array(s.container.min),
            Vec3::from_array(s.container.max),
        );
        let mut app = headless::app(&s, TICK).unwrap();
        app.update();
        let n0 = state(&mut app).len() as i64;
        run_ticks(&mut app, 60);
        let report = app.world().resource::<FluidReport>().clone();
        assert!(
            report.warnings.is_empty(),
            "{name}: warnings {:?}",
            report.warnings
        );
        let all = state(&mut app);
        assert_eq!(
            all.len() as i64,
            n0 + report.emitted as i64 - report.drained as i64,
            "{name}: {} particles, {n0} + {} poured − {} drained",
            all.len(),
            report.emitted,
            report.drained
        );
        assert!(!all.is_empty(), "{name}: no water after a second");
        for (_, id, x, v) in &all {
            assert!(
                x.is_finite() && x.cmpge(lo - 1e-4).all() && x.cmple(hi + 1e-4).all(),
                "{name}: particle {id} at {x}, outside {lo} .. {hi}"
            );
            assert!(
                v.length() < 5.0,
                "{name}: particle {id} at {} m/s",
                v.length()
            );
        }
        assert!(
            (report.time - 1.0).abs() < 0.02,
            "{name}: {:.3} s simulated in 60 ticks",
            report.time
        );
    }
}

/// The droplet scene (issue 11): in zero gravity, surface tension pulls a cube of water into
/// a ball: the farthest particle from the centre comes in from the cube's corner (√3 × half
/// its edge) to within 15 % of the radius of a ball of the same volume, and stays there while
/// it wobbles, with either tension model at the scene's σ = 2 N/m. Akinci et al. 2013's pair
/// forces (the scene's) keep the drop's momentum: it stays where it was to a millimetre and
/// its mean velocity under 0.1 mm/s. Müller et al.'s eq. 19 (the colour field's curvature,
/// eqs. 15-19) is not pairwise symmetric, so the drop drifts: less than 4 cm in 2 s (31 mm
/// measured under DFSPH's poly6 pair gradient; how far depends on how the drop wobbles, not
/// on the pressure, whose pair forces are symmetric: under Akinci's tension it stays put).
#[test]
fn the_zero_gravity_droplet_pulls_itself_round() {
    for (model, drift) in [("Akinci2013", 0.001), ("Muller2003", 0.04)] {
        let s = scene::load_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/droplet.ron"),
            &[format!("solver.surface_tension_model={model}")],
        )
        .unwrap();
        // At 2 cm spacing (a budget of 512 particles, 8 across the cube).
        let s = scene::budget::at_particles(&s, 512).scene;
        let spacing = s.solver.spacing;
        let mut app = headless::app(&s, TICK).unwrap();
        app.update();
        let shape = |app: &mut App| {
            let all = state(app);
            let n = all.len() as f32;
            let c = all.iter().map(|e| e.2).sum::<Vec3>() / n;
            let v = all.iter().map(|e| e.3).sum::<Vec3>() / n;
            let r_max = all.iter().map(|e| (e.2 - c).length()).fold(0.0, f32::max);
            (c, r_max, all.len(), v)
        };
        let (c0, r0, n, _) = shape(&mut app);
        // Particle centres of a ball of n particles' volume reach half a spacing inside it.
        let ball = (3.0 * n as f32 / (4.0 * std::f32::consts::PI)).cbrt() * spacing - 0.5 * spacing;
        assert!(
            r0 > 1.3 * ball,
            "the cube's corner {r0} m, the ball's {ball} m"
        );
        let mut worst: f32 = 0.0;
        let mut fastest: f32 = 0.0;
        for tick in 1..=120 {
            app.update();
            let (_, r, _, v) = shape(&mut app);
            fastest = fastest.max(v.length());
            if tick >= 30 {
                worst = worst.max(r);
            }
        }
        let (c, _, _, _) = shape(&mut app);
        println!(
            "{model}: farthest particle {:.3} × the ball's radius from 0.5 s on, drift {:.2} mm, \
             mean velocity up to {:.3} mm/s",
            worst / ball,
            1000.0 * (c - c0).length(),
            1000.0 * fastest
        );
        assert!(
            worst < 1.15 * ball,
            "{model}: from 0.5 s to 2 s the farthest particle is {worst:.4} m from the centre, \
             more than 15 % beyond a ball's {ball:.4} m (the cube's corner was at {r0:.4} m)"
        );
        assert!(
            (c - c0).length() < drift,
            "{model}: the drop drifted {:.4} m in 2 s (at most {drift} m)",
            (c - c0).length()
        );
        if model == "Akinci2013" {
            assert!(
                fastest < 1e-4,
                "{model}: the drop's mean velocity reached {:.3} mm/s: its tension is not \
                 pairwise",
                1000.0 * fastest
            );
        }
    }
}

#[test]
fn the_fluid_plugin_alone_steps_a_bare_fluid_entity() {
    // No rapier plugin, no scene plugin: an app of its own with only FluidPlugin, and a fluid
    // spawned as two components (its workspace and status are required components).
    let tick = Duration::from_secs_f64(TICK);
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, FluidPlugin::default()))
        .insert_resource(TimeUpdateStrategy::ManualDuration(tick))
        .insert_resource(Time::<Fixed>::from_duration(tick));
    app.finish();
    app.cleanup();
    let mut params = FluidParams::water_with_spacing(0.03);
    (params.cfl, params.dt) = (Some(0.6), 0.01);
    params.method = PressureMethod::Dfsph(Default::default());
    let (min, max) = (Vec3::ZERO, Vec3::new(0.3, 0.6, 0.3));
    let fluid = Fluid::block(params, min, Vec3::splat(0.3), Vec3::ZERO).unwrap();
    let n = fluid.len();
    let container = BoxContainer::new(min, max, 0.0).unwrap();
    let e = app
        .world_mut()
        .spawn((FluidState(fluid), FluidContainer(container)))
        .id();
    // 30 ticks: the first update only starts the clock.
    run_ticks(&mut app, 31);
    let world = app.world();
    assert!(
        world.get::<FluidWorkspace>(e).is_some(),
        "workspace required"
    );
    assert!(world.get::<FluidStatus>(e).is_some(), "status required");
    let clock = world.resource::<FluidClock>();
    assert!(
        (clock.time - 0.5).abs() < 0.01,
        "half a second stepped: {}",
        clock.time
    );
    let state = world.get::<FluidState>(e).unwrap();
    let stats = tidepool::sph::FluidStats::measure(&state.0, &container);
    assert_eq!(stats.particles, n, "particles kept");
    assert!(
        stats.compression_mean_pct < 0.3,
        "a resting block under DFSPH at 0.1 %: compression {:.3} %",
        stats.compression_mean_pct
    );
}

/// A play scene's file, as shipped.
fn play_scene(name: &str) -> Scene {
    scene::load_file(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/scenes")
            .join(name),
        &[],
    )
    .unwrap()
}

/// The radius of the smallest ball about a shape's centre that holds it, metres.
fn bounding_radius(shape: &scene::ShapeSpec) -> f32 {
    use scene::ShapeSpec::*;
    let v = |e: [f32; 3]| Vec3::from_array(e).length();
    match *shape {
        Cuboid { half_extents } => v(half_extents),
        Ball { radius } => radius,
        Capsule {
            half_height,
            radius,
        } => half_height + radius,
        Cylinder {
            half_height,
            radius,
        } => Vec3::new(radius, half_height, 0.0).length(),
        Glass { radius, height, .. } => Vec3::new(radius, 0.5 * height, 0.0).length(),
        HollowBox {
            inner_half_extents: e,
            wall,
        }
        | Hull {
            inner_half_extents: e,
            wall,
        } => v(e) + wall * 3f32.sqrt(),
    }
}

/// Every play scene with free bodies, at its reference budget (the scene's own spacing,
/// about 8 000 particles), after 4 s: each body lighter than water (or carried by one)
/// clear of the floor by more than a spacing whatever its attitude, each heavier one on the
/// floor.
#[test]
fn play_scenes_at_their_reference_budget_float_their_floaters_and_sink_their_sinkers() {
    for file in ["pool.ron", "boat.ron"] {
        let s = play_scene(file);
        let n = scene::budget::particles(&s);
        assert!(
            (6_500..=9_500).contains(&n),
            "{file}: laid out at about 8 000 particles, holds {n}"
        );
        let spacing = scene::fluid_spacing(&s, 0);
        let rho0 = s.solver.rest_density;
        let mut app = headless::app(&s, TICK).unwrap();
        run_ticks(&mut app, 240);
        let world = app.world_mut();
        let bodies: Vec<(String, f32)> = world
            .query::<(&tidepool::plugin::SceneBody, &Transform)>()
            .iter(world)
            .map(|(b, t)| (b.name.clone(), t.translation.y))
            .collect();
        let mut floaters = 0;
        for b in s
            .bodies
            .iter()
            .filter(|b| !b.fixed && b.sensor == scene::SensorSpec::Off)
        {
            let name = b.name.clone();
            let (_, y) = bodies
                .iter()
                .find(|(n, _)| *n == name)
                .unwrap_or_else(|| panic!("{file}: no body {name}"));
            let r = bounding_radius(&b.shape);
            let density = b.density.unwrap_or(500.0);
            if density < rho0 {
                floaters += 1;
                assert!(
                    y - r > spacing,
                    "{file}: {name} ({density} kg/m³) should float clear of the floor: centre \
                     at {:.1} cm, bounding radius {:.1} cm",
                    y * 100.0,
                    r * 100.0
                );
            } else {
                assert!(
                    *y < r + spacing,
                    "{file}: {name} ({density} kg/m³) should rest on the floor: centre at \
                     {:.1} cm, bounding radius {:.1} cm",
                    y * 100.0,
                    r * 100.0
                );
            }
        }
        assert!(floaters >= 2, "{file}: {floaters} floaters");
    }
}
