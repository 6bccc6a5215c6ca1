//! Headless runs of a scene: a Bevy `App` with `MinimalPlugins` and the sandbox's own plugins
//! (`SandboxPlugins`), no window and no GPU, stepped tick by tick under
//! `TimeUpdateStrategy::ManualDuration` (so two runs are identical). Used by `tidepool run`,
//! `tidepool bench` and the tests; writes the CSV frames and the JSON summary.

use crate::plugin::{
    FluidClock, FluidContainer, FluidReport, FluidState, SceneBody, SpawnError, spawn_scene,
};
use crate::scene::Scene;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use serde::Serialize;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;
use web_time::Instant;

/// The tick of headless runs: 60 Hz, as the window's fixed schedule.
pub const DEFAULT_TICK: f64 = 1.0 / 60.0;

/// Why a headless run stopped before it began or while writing its frames.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A run length or frame interval that is not a number of seconds.
    #[error("the run's {what} must be {expected}, got {got}")]
    Seconds {
        /// Which one (length, frame interval).
        what: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it was.
        got: f64,
    },
    /// The scene did not spawn.
    #[error(transparent)]
    Spawn(#[from] SpawnError),
    /// A frame file or folder could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
}

/// Where a headless run is, for a progress display: handed to the callback of [`run_with`]
/// after every tick.
#[derive(Clone, Copy, Debug)]
pub struct Progress<'a> {
    /// Simulated seconds so far.
    pub time: f64,
    /// Simulated seconds the run goes to.
    pub end: f64,
    /// SPH steps so far.
    pub steps: u64,
    /// Wall-clock seconds so far.
    pub wall: f64,
    /// The warnings this tick raised (blow-up, Courant, ...), as in [`Summary::warnings`]'s
    /// run log: `t = … s: message`.
    pub new_warnings: &'a [String],
}

/// A headless app with `MinimalPlugins`, `TransformPlugin` and the sandbox's plugins
/// ([`crate::plugin::SandboxPlugins`] with the `rapier` feature, else [`crate::plugin::FluidPlugin`] and
/// [`crate::plugin::FluidScenePlugin`]), ticking by exactly `tick` seconds per `update()`, with
/// `scene` spawned.
pub fn app(scene: &Scene, tick: f64) -> Result<App, SpawnError> {
    let mut app = App::new();
    let tick = Duration::from_secs_f64(tick);
    #[cfg(feature = "rapier")]
    let plugins = crate::plugin::SandboxPlugins;
    #[cfg(not(feature = "rapier"))]
    let plugins = (
        crate::plugin::FluidPlugin::default(),
        crate::plugin::FluidScenePlugin,
    );
    app.add_plugins((MinimalPlugins, TransformPlugin, plugins))
        .insert_resource(TimeUpdateStrategy::ManualDuration(tick))
        .insert_resource(Time::<Fixed>::from_duration(tick));
    app.finish();
    app.cleanup();
    // One thread runs the systems: the fluid's stages are chained and take rayon's threads
    // while they run, and the multi-threaded executor's hand-offs between systems only competed
    // with them (measured on 2 cores: `tidepool run` of the play scenes 14-47 % faster, the
    // same steps; docs/journal/2026-12-13-benchmarks.md). The windowed sandbox does this for
    // the fixed-timestep schedules only (`fixed_schedules_on_one_thread`), the fluid plugin for
    // its substep schedule in every app.
    let mut schedules = app.world_mut().resource_mut::<Schedules>();
    for (_, schedule) in schedules.iter_mut() {
        crate::plugin::on_one_thread(schedule);
    }
    spawn_scene(app.world_mut(), scene)?;
    Ok(app)
}

/// What `tidepool run` does besides stepping.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Simulated seconds to run.
    pub seconds: f64,
    /// Folder for the CSV frames (`None`: no files).
    pub out: Option<PathBuf>,
    /// Simulated seconds between frames (default 0.1).
    pub every: Option<f64>,
    /// With each frame, also write the fluids' surface (`surface_KKKKK.obj`, marching cubes
    /// at h/2) and the particles as PLY (`particles_KKKKK.ply`).
    pub surface: bool,
}

/// The summary `tidepool run` prints as JSON ([`Summary::to_json`]: these fields in this
/// order, `stage_ms` as an object of the five stages).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// The scene's name.
    pub scene: String,
    /// Fluid entities.
    pub fluids: usize,
    /// Rigid bodies from the scene.
    pub bodies: usize,
    /// Particles at the end.
    pub particles: usize,
    /// SPH steps taken.
    pub steps: u64,
    /// Simulated seconds.
    pub sim_seconds: f64,
    /// Wall-clock seconds of the stepping.
    pub wall_seconds: f64,
    /// Particle-steps per wall-clock second.
    pub particle_steps_per_second: f64,
    /// Mean |ρ − ρ0|/ρ0 at the end, per cent.
    pub density_error_mean_pct: f64,
    /// Largest |ρ − ρ0|/ρ0 at the end, per cent.
    pub density_error_max_pct: f64,
    /// Particles added by emitters over the run.
    pub emitted: u64,
    /// Particles removed by drains over the run (particles = initial + emitted − drained).
    pub drained: u64,
    /// Particles outside the container at the end.
    pub particles_outside: usize,
    /// Non-finite particles at the end.
    pub nan_count: usize,
    /// Frames written.
    pub frames: usize,
    /// Stage times over the run in milliseconds: neighbours, density, forces, pressure,
    /// integrate.
    #[serde(serialize_with = "stages")]
    pub stage_ms: [f64; 5],
    /// The pressure method(s) (`solver.method`).
    pub solver: String,
    /// The smallest, mean and largest step of the run, in seconds.
    pub dt_min: f64,
    /// See [`Summary::dt_min`].
    pub dt_mean: f64,
    /// See [`Summary::dt_min`].
    pub dt_max: f64,
    /// Mean pressure-solve iterations per step (0 for the explicit methods).
    pub iterations_mean: f64,
    /// The first warning of each kind (blow-up, Courant, dt at its minimum, a solve that did
    /// not converge), `t = … s: message`; empty for a healthy run.
    pub warnings: Vec<String>,
    /// The scene's particle sensors (bodies with `sensor: Count` or `Drain`) at the end, in
    /// the scene's order; empty without any.
    pub sensors: Vec<SensorCount>,
    /// Mean max(ρ − ρ0, 0)/ρ0 at the end, per cent: the compression alone (the free
    /// surface's density deficit, which `density_error_mean_pct` counts, left out), what the
    /// implicit solvers' tolerances bound.
    pub compression_mean_pct: f64,
    /// The first fluid's particle spacing in metres (the scene's, or the budget's).
    pub spacing: f32,
    /// Where the particle count came from: `scene` (its own spacing), `count`
    /// (`--particles N`) or `auto` (`--particles auto`: this machine measured).
    pub budget: String,
    /// The particles the budget asked for (`null` for the scene's own).
    pub particle_budget: Option<u64>,
}

/// One particle sensor in the [`Summary`].
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SensorCount {
    /// The body's name.
    pub name: String,
    /// Particles inside at the last tick (a drain: removed in the last tick).
    pub inside: usize,
    /// Particles removed over the run (0 for a counter).
    pub removed: u64,
}

/// `stage_ms` as `{"neighbours": .., "density": .., "forces": .., "pressure": .., "integrate": ..}`.
fn stages<S: serde::Serializer>(ms: &[f64; 5], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(5))?;
    for (name, v) in ["neighbours", "density", "forces", "pressure", "integrate"]
        .iter()
        .zip(ms)
    {
        m.serialize_entry(name, &round(*v, 1))?;
    }
    m.end()
}

/// `v` rounded to `digits` decimals (the JSON carries no more than the measurement holds).
fn round(v: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    if v.is_finite() {
        (v * f).round() / f
    } else {
        v
    }
}

impl Summary {
    /// One JSON object on one line (serde_json; times rounded to µs, wall clock to ms, errors
    /// to 1e-4 %).
    pub fn to_json(&self) -> String {
        let mut r = self.clone();
        for (v, d) in [
            (&mut r.sim_seconds, 6),
            (&mut r.wall_seconds, 3),
            (&mut r.particle_steps_per_second, 0),
            (&mut r.density_error_mean_pct, 4),
            (&mut r.density_error_max_pct, 4),
            (&mut r.compression_mean_pct, 4),
            (&mut r.dt_min, 6),
            (&mut r.dt_mean, 6),
            (&mut r.dt_max, 6),
            (&mut r.iterations_mean, 2),
        ] {
            *v = round(*v, d);
        }
        // A summary of plain numbers and strings always serialises; NaN becomes null.
        serde_json::to_string(&r).unwrap_or_default()
    }
}

/// The pressure the files carry for `fluid`: at the walls of its container the water's
/// pressure, extrapolated from farther in ([`crate::sph::wall_pressure`]).
fn output_pressure(fluid: &crate::sph::Fluid, container: Option<&FluidContainer>) -> Vec<f32> {
    match container {
        Some(c) => crate::sph::wall_pressure::extrapolated_pressure(fluid, &c.0),
        None => fluid.particles.pressure.clone(),
    }
}

/// Writes `particles_KKKKK.csv` for all fluids of the world.
pub fn write_particles(world: &mut World, path: &Path) -> std::io::Result<usize> {
    let mut w = BufWriter::new(std::fs::File::create(path)?);
    let rows = write_particles_to(world, &mut w)?;
    w.flush()?;
    Ok(rows)
}

/// Writes the particle CSV of [`write_particles`] (header
/// `x,y,z,vx,vy,vz,density,pressure,surface`, one row per particle) to any writer; returns the
/// row count.
pub fn write_particles_to(world: &mut World, w: &mut impl Write) -> std::io::Result<usize> {
    writeln!(w, "x,y,z,vx,vy,vz,density,pressure,surface")?;
    let mut rows = 0;
    for (s, c) in world
        .query::<(&FluidState, Option<&FluidContainer>)>()
        .iter(world)
    {
        let p = &s.0.particles;
        let pressure = output_pressure(&s.0, c);
        for (i, pr) in pressure.iter().enumerate() {
            let (x, v) = (p.position[i], p.velocity[i]);
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{}",
                x.x, x.y, x.z, v.x, v.y, v.z, p.density[i], pr, p.surface[i] as u8
            )?;
            rows += 1;
        }
    }
    Ok(rows)
}

/// Writes `bodies_KKKKK.csv` for the scene's rigid bodies.
pub fn write_bodies(world: &mut World, path: &Path) -> std::io::Result<usize> {
    let mut w = BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "name,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz")?;
    let mut rows = 0;
    for (b, t, (lv, av)) in body_states(world) {
        let (x, q) = (t.translation, t.rotation);
        // Names are the scene's: quote them if they hold a comma or quote.
        let name = if b.name.contains([',', '"', '\n']) {
            format!("\"{}\"", b.name.replace('"', "\"\""))
        } else {
            b.name.clone()
        };
        writeln!(
            w,
            "{name},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            x.x, x.y, x.z, q.x, q.y, q.z, q.w, lv.x, lv.y, lv.z, av.x, av.y, av.z
        )?;
        rows += 1;
    }
    w.flush()?;
    Ok(rows)
}

/// Each scene body with its pose and (linear, angular) velocity.
fn body_states(world: &mut World) -> Vec<(SceneBody, Transform, (Vec3, Vec3))> {
    #[cfg(feature = "rapier")]
    let rows = world
        .query::<(
            &SceneBody,
            &Transform,
            Option<&bevy_rapier3d::prelude::Velocity>,
        )>()
        .iter(world)
        .map(|(b, t, v)| {
            let v = v.map_or((Vec3::ZERO, Vec3::ZERO), |v| (v.linear, v.angular));
            (b.clone(), *t, v)
        })
        .collect();
    #[cfg(not(feature = "rapier"))]
    let rows = world
        .query::<(&SceneBody, &Transform)>()
        .iter(world)
        .map(|(b, t)| (b.clone(), *t, (Vec3::ZERO, Vec3::ZERO)))
        .collect();
    rows
}

struct Frames {
    dir: PathBuf,
    index: Option<BufWriter<std::fs::File>>,
    count: usize,
    last_time: Option<f64>,
    /// Surface export: a mesher per fluid (reused) and the frame's mesh.
    surface: Option<(
        Vec<crate::surface::SurfaceMesher>,
        crate::surface::SurfaceMesh,
    )>,
}

/// Writes the surfaces of all fluids into one OBJ (the meshes appended) and their particles
/// into one PLY (with density, pressure and surface flag); returns the triangle count.
pub fn write_surface(
    world: &mut World,
    meshers: &mut Vec<crate::surface::SurfaceMesher>,
    mesh: &mut crate::surface::SurfaceMesh,
    obj: &Path,
    ply: &Path,
) -> std::io::Result<usize> {
    let mut o = BufWriter::new(std::fs::File::create(obj)?);
    let mut p = BufWriter::new(std::fs::File::create(ply)?);
    let triangles = write_surface_to(world, meshers, mesh, &mut o, &mut p)?;
    o.flush()?;
    p.flush()?;
    Ok(triangles)
}

/// [`write_surface`] to any two writers (the web build's downloads are made in memory).
pub fn write_surface_to(
    world: &mut World,
    meshers: &mut Vec<crate::surface::SurfaceMesher>,
    mesh: &mut crate::surface::SurfaceMesh,
    obj: &mut impl Write,
    ply: &mut impl Write,
) -> std::io::Result<usize> {
    use crate::surface::{SurfaceMesh, SurfaceMesher, write_ply};
    let mut all = SurfaceMesh::default();
    let (mut points, mut density, mut pressure, mut surface) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, (s, c)) in world
        .query::<(&FluidState, Option<&FluidContainer>)>()
        .iter(world)
        .enumerate()
    {
        if meshers.len() <= k {
            meshers.push(SurfaceMesher::for_fluid(&s.0));
        }
        meshers[k].mesh(&s.0, mesh);
        let base = all.positions.len() as u32;
        all.positions.extend_from_slice(&mesh.positions);
        all.normals.extend_from_slice(&mesh.normals);
        all.triangles
            .extend(mesh.triangles.iter().map(|t| t.map(|i| i + base)));
        let p = &s.0.particles;
        points.extend_from_slice(&p.position);
        density.extend_from_slice(&p.density);
        pressure.extend(output_pressure(&s.0, c));
        surface.extend(p.surface.iter().map(|&b| b as u8 as f32));
    }
    all.write_obj(obj)?;
    write_ply(
        ply,
        &points,
        &[
            ("density", &density),
            ("pressure", &pressure),
            ("surface", &surface),
        ],
    )?;
    Ok(all.triangles.len())
}

impl Frames {
    fn write(&mut self, world: &mut World, t: f64) -> Result<(), RunError> {
        if self.last_time == Some(t) {
            return Ok(());
        }
        let k = self.count;
        let err = |source| RunError::Write {
            path: self.dir.clone(),
            source,
        };
        write_particles(world, &self.dir.join(format!("particles_{k:05}.csv"))).map_err(err)?;
        write_bodies(world, &self.dir.join(format!("bodies_{k:05}.csv"))).map_err(err)?;
        if let Some((meshers, mesh)) = &mut self.surface {
            write_surface(
                world,
                meshers,
                mesh,
                &self.dir.join(format!("surface_{k:05}.obj")),
                &self.dir.join(format!("particles_{k:05}.ply")),
            )
            .map_err(err)?;
        }
        if let Some(w) = &mut self.index {
            writeln!(w, "{k},{t:.6}")
                .and_then(|_| w.flush())
                .map_err(err)?;
        }
        self.count += 1;
        self.last_time = Some(t);
        Ok(())
    }
}

/// Runs `scene` headless for `options.seconds` simulated seconds.
pub fn run(scene: &Scene, options: &RunOptions) -> Result<Summary, RunError> {
    run_with(scene, options, |_| {})
}

/// [`run`], calling `progress` after every tick (the command line draws its progress bar
/// with it, and prints each warning as it is raised).
pub fn run_with(
    scene: &Scene,
    options: &RunOptions,
    mut progress: impl FnMut(Progress<'_>),
) -> Result<Summary, RunError> {
    let every = options.every.unwrap_or(0.1);
    if !(every.is_finite() && every > 0.0) {
        return Err(RunError::Seconds {
            what: "frame interval",
            expected: "a number of seconds > 0",
            got: every,
        });
    }
    if !(options.seconds.is_finite() && options.seconds >= 0.0) {
        return Err(RunError::Seconds {
            what: "length",
            expected: "a finite number of seconds >= 0",
            got: options.seconds,
        });
    }
    let tick = DEFAULT_TICK.min(every);
    let mut app = app(scene, tick)?;
    let mut frames = match &options.out {
        Some(dir) => {
            let at = |path: &Path| {
                let path = path.to_path_buf();
                move |source| RunError::Write { path, source }
            };
            std::fs::create_dir_all(dir).map_err(at(dir))?;
            let csv = dir.join("frames.csv");
            let index = std::fs::File::create(&csv).map_err(at(&csv))?;
            let mut index = BufWriter::new(index);
            writeln!(index, "k,t").map_err(at(&csv))?;
            Some(Frames {
                dir: dir.clone(),
                index: Some(index),
                count: 0,
                last_time: None,
                surface: options
                    .surface
                    .then(|| (Vec::new(), crate::surface::SurfaceMesh::default())),
            })
        }
        None => None,
    };
    if let Some(f) = &mut frames {
        f.write(app.world_mut(), 0.0)?;
    }
    let mut next_frame = every;
    let start = Instant::now();
    let mut warned = 0;
    // A tick never overshoots by more than half a step, so stop within half a tick.
    while app.world().resource::<FluidClock>().target + 0.5 * tick < options.seconds {
        app.update();
        let t = app.world().resource::<FluidClock>().time;
        if let Some(f) = &mut frames
            && t + 1e-9 >= next_frame
        {
            f.write(app.world_mut(), t)?;
            while next_frame <= t + 1e-9 {
                next_frame += every;
            }
        }
        let report = app.world().resource::<FluidReport>();
        let new_warnings = &report.warnings[warned.min(report.warnings.len())..];
        progress(Progress {
            time: t,
            end: options.seconds,
            steps: report.steps,
            wall: start.elapsed().as_secs_f64(),
            new_warnings,
        });
        warned = report.warnings.len();
    }
    let wall = start.elapsed().as_secs_f64();
    let t = app.world().resource::<FluidClock>().time;
    if let Some(f) = &mut frames {
        f.write(app.world_mut(), t)?;
    }
    let world = app.world_mut();
    let bodies = world.query::<&SceneBody>().iter(world).count();
    #[cfg(feature = "rapier")]
    let sensors = {
        let mut rows: Vec<(Entity, SensorCount)> = world
            .query::<(Entity, &SceneBody, &crate::plugin::FluidSensor)>()
            .iter(world)
            .map(|(e, b, s)| {
                let row = SensorCount {
                    name: b.name.clone(),
                    inside: s.inside,
                    removed: s.removed,
                };
                (e, row)
            })
            .collect();
        // Spawned in the scene's order.
        rows.sort_by_key(|(e, _)| *e);
        rows.into_iter().map(|(_, r)| r).collect()
    };
    #[cfg(not(feature = "rapier"))]
    let sensors = Vec::new();
    let r = world.resource::<FluidReport>().clone();
    // The state at the end, measured now (the report is that of the last tick; a run
    // shorter than a tick has none).
    let (mut fluids, mut particles, mut outside, mut nan) = (0, 0, 0, 0);
    let (mut err_sum, mut err_max, mut compression_sum) = (0.0, 0.0_f64, 0.0);
    for (s, c) in world.query::<(&FluidState, &FluidContainer)>().iter(world) {
        let st = crate::sph::FluidStats::measure(&s.0, &c.0);
        fluids += 1;
        particles += s.0.len();
        outside += st.outside;
        nan += st.nan_count;
        err_sum += st.density_error_mean_pct * s.0.len() as f64;
        compression_sum += st.compression_mean_pct * s.0.len() as f64;
        err_max = err_max.max(st.density_error_max_pct);
    }
    let per_particle = |sum: f64| {
        if particles > 0 {
            sum / particles as f64
        } else {
            0.0
        }
    };
    let density_error_mean = per_particle(err_sum);
    Ok(Summary {
        scene: scene.name.clone(),
        fluids,
        bodies,
        particles,
        steps: r.steps,
        sim_seconds: t,
        wall_seconds: wall,
        particle_steps_per_second: r.particle_steps as f64 / wall.max(1e-9),
        density_error_mean_pct: density_error_mean,
        density_error_max_pct: err_max,
        emitted: r.emitted,
        drained: r.drained,
        particles_outside: outside,
        nan_count: nan,
        frames: frames.map_or(0, |f| f.count),
        stage_ms: [
            r.total.neighbours,
            r.total.density,
            r.total.forces,
            r.total.pressure,
            r.total.integrate,
        ],
        solver: r.solver.clone(),
        dt_min: r.dt_min as f64,
        dt_mean: r.dt_mean(),
        dt_max: r.dt_max as f64,
        iterations_mean: r.iterations_mean(),
        warnings: r
            .health
            .warnings()
            .iter()
            .map(|(w, n)| format!("{}: {w} (in {n} checks)", w.kind.name()))
            .collect(),
        sensors,
        compression_mean_pct: per_particle(compression_sum),
        spacing: if scene.fluids.is_empty() {
            scene.solver.spacing
        } else {
            crate::scene::fluid_spacing(scene, 0)
        },
        budget: "scene".into(),
        particle_budget: None,
    })
}

/// The real-time factor (simulated over wall seconds) that `--particles auto` sizes a scene
/// for: a margin over real time for the frames' own work and a busier moment of the scene.
pub const REALTIME_GOAL: f64 = 1.2;

/// One run of [`calibrate`]: a scene at a particle count, timed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    /// Particles of the scene at this budget.
    pub particles: u64,
    /// Simulated seconds timed.
    pub sim_seconds: f64,
    /// Wall-clock seconds they took.
    pub wall_seconds: f64,
}

impl Probe {
    /// Simulated seconds per wall-clock second.
    pub fn realtime(&self) -> f64 {
        self.sim_seconds / self.wall_seconds.max(1e-9)
    }
}

/// What [`calibrate`] measured and chose.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The runs it timed, in order.
    pub probes: Vec<Probe>,
    /// The particle count it chose (before the scene's limits, [`crate::scene::budget`]).
    pub particles: u64,
    /// Wall-clock seconds the calibration took, spawning included.
    pub wall_seconds: f64,
}

impl std::fmt::Display for Calibration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} particles (", self.particles)?;
        for (i, p) in self.probes.iter().enumerate() {
            let sep = if i > 0 { ", " } else { "" };
            write!(
                f,
                "{sep}{} ran at {:.2}x real time",
                p.particles,
                p.realtime()
            )?;
        }
        write!(
            f,
            "; goal {REALTIME_GOAL}x; measured in {:.1} s)",
            self.wall_seconds
        )
    }
}

/// Simulated seconds a probe lets the scene start before it is timed (the first ticks build
/// the bodies' density maps), and the most it times.
const PROBE_WARMUP: f64 = 0.05;
const PROBE_SECONDS: f64 = 0.3;
/// The most wall-clock seconds a probe times (a slow probe stops early).
const PROBE_WALL: f64 = 1.2;
/// The cost of a simulated second grows as N^(4/3) under the Courant condition (N particles,
/// steps ∝ 1/spacing ∝ N^(1/3)): a count scales by the real-time ratio to the power 3/4.
const COST_EXPONENT: f64 = 4.0 / 3.0;

/// Times `scene` headless on this machine (the plugin's CPU step, the window's schedule;
/// a scene that fills by emitters with its water already in, [`crate::scene::budget::filled`])
/// at two particle counts and returns the count that runs at [`REALTIME_GOAL`]: the first
/// probe at the scene's own count, the second at the count the first predicts, the answer
/// from the second (within a factor of 2 of it: a prediction, not a measurement, past
/// that). The caller lays the scene at the count with [`crate::scene::budget::at_particles`].
pub fn calibrate(scene: &Scene) -> Result<Calibration, RunError> {
    use crate::scene::budget;
    let start = Instant::now();
    let predict =
        |p: &Probe| p.particles as f64 * (p.realtime() / REALTIME_GOAL).powf(1.0 / COST_EXPONENT);
    let first = budget::particles(scene).clamp(1_000, 50_000);
    let mut probes = vec![probe(scene, first)?];
    let second = (predict(&probes[0]).round() as u64).clamp(first / 8, first * 8);
    probes.push(probe(scene, second)?);
    let last = probes[1];
    let particles = (predict(&last).round() as u64)
        .clamp(last.particles / 2, last.particles * 2)
        .max(1);
    Ok(Calibration {
        probes,
        particles,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// One probe of [`calibrate`]: the scene at about `n` particles.
fn probe(scene: &Scene, n: u64) -> Result<Probe, RunError> {
    let b = crate::scene::budget::at_particles(&crate::scene::budget::filled(scene), n);
    let mut app = app(&b.scene, DEFAULT_TICK)?;
    let clock = |app: &App| app.world().resource::<FluidClock>().time;
    while clock(&app) < PROBE_WARMUP {
        app.update();
    }
    let (t0, start) = (clock(&app), Instant::now());
    let mut ticks = 0;
    while ticks < 2
        || (clock(&app) - t0 < PROBE_SECONDS && start.elapsed().as_secs_f64() < PROBE_WALL)
    {
        app.update();
        ticks += 1;
    }
    let world = app.world_mut();
    let particles: u64 = world
        .query::<&FluidState>()
        .iter(world)
        .map(|s| s.0.len() as u64)
        .sum();
    Ok(Probe {
        particles: if particles > 0 {
            particles
        } else {
            b.particles.max(1)
        },
        sim_seconds: clock(&app) - t0,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}
