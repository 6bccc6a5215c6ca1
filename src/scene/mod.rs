//! Scenes: RON files that say what a simulation holds (container, fluids, bodies, emitters,
//! force fields, solver settings, camera), their checks, and the SPH objects built from them.
//! No Bevy here: the plugin spawns what [`build`] returns, and the command line checks files
//! with the same code.
//!
//! Every error names the file, line and column, the field (as a path such as
//! `fluids[0].spacing`) and what was expected. `--set PATH=VALUE` overrides are applied to the
//! text, so an override is checked exactly like the file; its errors name the override.

pub mod budget;
pub mod bundled;
pub mod locate;
pub mod schema;

use crate::sph::drain::Drain;
use crate::sph::emitter::Emitter;
/// A force field with its time window: the core's, which scenes build ([`BuiltScene::fields`]).
pub use crate::sph::fields::TimedField;
use crate::sph::fluid::MAX_PARTICLES;
use crate::sph::{
    BoxContainer, CellOrdering, DfsphGradient, DfsphParams, FieldKind, Fluid, FluidParams,
    ForceField, Models, PbfParams, PressureMethod, TaitParams, TensionModel,
};
use glam::Vec3;
use locate::{Segment, format_path, parse_path};
pub use schema::*;
use std::fmt;
use std::ops::Range;
use std::path::Path;

/// Bytes of memory one particle needs, state and neighbour lists (≈ 33 neighbours) together;
/// used to say how much an absurd scene would take.
const BYTES_PER_PARTICLE: u64 = 320;

/// Where an error is.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// In the file, at a 1-based line and column.
    File {
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
    },
    /// In a `PATH=VALUE` override (as given; `tidepool`'s `--set`).
    Override(String),
    /// Not tied to a place (the file could not be read).
    Nowhere,
}

/// One problem with a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The file's name as given.
    pub file: String,
    /// Where in it.
    pub origin: Origin,
    /// The field, as a path (`fluids[0].spacing`); empty for the whole scene.
    pub field: String,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.origin {
            Origin::File { line, column } => write!(f, "{}:{line}:{column}: ", self.file)?,
            Origin::Override(o) => write!(f, "{}: override `{o}`: ", self.file)?,
            Origin::Nowhere => write!(f, "{}: ", self.file)?,
        }
        if !self.field.is_empty() {
            write!(f, "{}: ", self.field)?;
        }
        f.write_str(&self.message)
    }
}

/// All problems found in a scene (at least one).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneErrors(pub Vec<SceneError>);

impl fmt::Display for SceneErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, e) in self.0.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            e.fmt(f)?;
        }
        Ok(())
    }
}

impl std::error::Error for SceneErrors {}

impl SceneErrors {
    /// The first error (there is always one).
    pub fn first(&self) -> &SceneError {
        &self.0[0]
    }
}

/// A problem found by [`validate`]: the field's path and the message.
#[derive(Clone, Debug, PartialEq)]
pub struct Invalid {
    /// Path of the field.
    pub path: String,
    /// What is wrong and what was expected.
    pub message: String,
}

fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Reads, overrides, parses and checks a scene file.
pub fn load_file(path: &Path, overrides: &[String]) -> Result<Scene, SceneErrors> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneErrors(vec![SceneError {
            file: name.clone(),
            origin: Origin::Nowhere,
            field: String::new(),
            message: format!("cannot read the scene file: {e}"),
        }])
    })?;
    load_str(&text, &name, overrides)
}

/// Parses and checks scene text; `name` is the file name used in errors. `overrides` are
/// `PATH=VALUE` strings, applied in order.
pub fn load_str(text: &str, name: &str, overrides: &[String]) -> Result<Scene, SceneErrors> {
    let one = |origin, field: String, message: String| {
        SceneErrors(vec![SceneError {
            file: name.to_string(),
            origin,
            field,
            message,
        }])
    };
    // 1. The file as written: syntax, types, unknown fields.
    parse_text(text).map_err(|(off, field, msg)| {
        let (line, column) = locate::line_col(text, off);
        one(Origin::File { line, column }, field, msg)
    })?;
    // 2. Overrides, on the text.
    let mut current = text.to_string();
    let mut applied: Vec<(Vec<Segment>, String)> = Vec::new();
    for o in overrides {
        let Some((path, value)) = o.split_once('=') else {
            return Err(one(
                Origin::Override(o.clone()),
                String::new(),
                "expected PATH=VALUE, e.g. solver.dt=0.002".into(),
            ));
        };
        let (path, value) = (path.trim(), value.trim());
        let Some(segments) = parse_path(path) else {
            return Err(one(
                Origin::Override(o.clone()),
                String::new(),
                format!("`{path}` is not a field path (write e.g. fluids[0].spacing)"),
            ));
        };
        if value.is_empty() {
            return Err(one(
                Origin::Override(o.clone()),
                path.to_string(),
                "the value is empty".into(),
            ));
        }
        let (next, range): (String, Range<usize>) =
            locate::apply_override(&current, &segments, value)
                .map_err(|e| one(Origin::Override(o.clone()), path.to_string(), e.0))?;
        if let Err((_, field, msg)) = parse_text(&next) {
            let field = if field.is_empty() {
                path.to_string()
            } else {
                field
            };
            return Err(one(Origin::Override(o.clone()), field, msg));
        }
        let _ = range;
        current = next;
        applied.push((segments, o.clone()));
    }
    let scene = parse_text(&current).map_err(|(_, f, m)| one(Origin::Nowhere, f, m))?;
    // 3. Meaning: ranges, blocks inside the container, counts.
    let problems = validate(&scene);
    if problems.is_empty() {
        return Ok(scene);
    }
    let tree = locate::parse(text);
    Err(SceneErrors(
        problems
            .into_iter()
            .map(|p| {
                let segs = parse_path(&p.path).unwrap_or_default();
                let origin = if let Some((_, o)) = applied
                    .iter()
                    .rev()
                    .find(|(s, _)| segs.starts_with(s) || s.starts_with(&segs))
                {
                    Origin::Override(o.clone())
                } else if let Some(tree) = &tree {
                    let (found, _) = locate::walk(tree, &segs);
                    let (line, column) = locate::line_col(text, found[found.len() - 1].start);
                    Origin::File { line, column }
                } else {
                    Origin::Nowhere
                };
                SceneError {
                    file: name.to_string(),
                    origin,
                    field: p.path,
                    message: p.message,
                }
            })
            .collect(),
    ))
}

/// Parses RON text into a scene: on error, the byte offset, the field path there and the
/// message.
fn parse_text(text: &str) -> Result<Scene, (usize, String, String)> {
    ron_options().from_str::<Scene>(text).map_err(|e| {
        let pos = e.span.start;
        let off = locate::offset_of(text, pos.line, pos.col);
        let field = locate::parse(text)
            .map(|t| format_path(&locate::path_at(&t, off)))
            .unwrap_or_default();
        let mut msg = e.code.to_string();
        if let Some(c) = msg.get(..1) {
            msg = c.to_lowercase() + &msg[1..];
        }
        (off, field, msg)
    })
}

fn v3(a: V3) -> Vec3 {
    Vec3::from_array(a)
}

/// The spacing fluid `i` uses (its own, from its particle count, or the solver's).
pub fn fluid_spacing(scene: &Scene, i: usize) -> f32 {
    let f = &scene.fluids[i];
    if let Some(n) = f.particles.filter(|&n| n > 0) {
        let volume: f64 = f
            .blocks
            .iter()
            .map(|b| {
                let e = v3(b.max) - v3(b.min);
                (e.x.max(0.0) * e.y.max(0.0) * e.z.max(0.0)) as f64
            })
            .sum();
        if volume > 0.0 {
            return (volume / n as f64).cbrt() as f32;
        }
    }
    f.spacing.unwrap_or(scene.solver.spacing)
}

/// The SPH parameters of fluid `i` (not yet validated).
pub fn fluid_params(scene: &Scene, i: usize) -> FluidParams {
    let s = &scene.solver;
    let f = &scene.fluids[i];
    let spacing = fluid_spacing(scene, i);
    let m = s.models;
    FluidParams {
        rest_density: f.rest_density.unwrap_or(s.rest_density),
        spacing,
        smoothing_radius: s.smoothing_radius.unwrap_or(2.0 * spacing),
        gas_constant: f.gas_constant.unwrap_or(s.gas_constant),
        viscosity: f.viscosity.unwrap_or(s.viscosity),
        surface_tension: f.surface_tension.unwrap_or(s.surface_tension),
        tension_model: match s.surface_tension_model {
            TensionModelSpec::Muller2003 => TensionModel::Muller2003,
            TensionModelSpec::Akinci2013 => TensionModel::Akinci2013,
        },
        surface_threshold: s.surface_threshold,
        clamp_negative_pressure: s.clamp_negative_pressure,
        gravity: v3(scene.gravity),
        dt: s.dt.unwrap_or(match s.method {
            MethodSpec::Muller2003 => 0.05 * spacing,
            MethodSpec::Tait => (0.4 * s.smoothing_radius.unwrap_or(2.0 * spacing)
                / s.tait.speed_of_sound.max(1e-3))
            .min(0.1),
            MethodSpec::Dfsph => 0.2 * spacing,
            MethodSpec::Pbf => PBF_DT_PER_SPACING * spacing,
        }),
        cfl: s.cfl,
        dt_min: s.dt_min,
        method: method(s),
        models: Models {
            pressure: m.pressure,
            viscosity: m.viscosity,
            surface_tension: m.surface_tension,
            track_surface: m.track_surface,
            gravity: m.gravity,
        },
        neighbour_skin: s.neighbour_skin,
        ordering: match s.ordering {
            OrderingSpec::ZOrder => CellOrdering::ZOrder,
            OrderingSpec::RowMajor => CellOrdering::RowMajor,
            OrderingSpec::Unsorted => CellOrdering::Unsorted,
        },
        parallel: s.parallel,
    }
}

/// PBF's default step per metre of spacing, s/m (see docs/scenes.md).
const PBF_DT_PER_SPACING: f32 = 0.25;

/// The core's pressure method with its knobs from the solver section.
fn method(s: &SolverSpec) -> PressureMethod {
    match s.method {
        MethodSpec::Muller2003 => PressureMethod::Muller2003,
        MethodSpec::Tait => PressureMethod::Tait(TaitParams {
            speed_of_sound: s.tait.speed_of_sound,
        }),
        MethodSpec::Dfsph => PressureMethod::Dfsph(DfsphParams {
            density_tolerance_pct: s.dfsph.density_tolerance_pct,
            divergence_tolerance_pct: s.dfsph.divergence_tolerance_pct,
            divergence: s.dfsph.divergence,
            max_iterations: s.dfsph.max_iterations,
            warm_start: s.dfsph.warm_start,
            gradient: match s.dfsph.gradient {
                DfsphGradientSpec::Poly6 => DfsphGradient::Poly6,
                DfsphGradientSpec::Spiky => DfsphGradient::Spiky,
            },
        }),
        MethodSpec::Pbf => PressureMethod::Pbf(PbfParams {
            iterations: s.pbf.iterations,
            relaxation: s.pbf.relaxation,
            tensile_k: s.pbf.tensile_k,
            tensile_dq: s.pbf.tensile_dq,
            xsph: s.pbf.xsph,
        }),
    }
}

/// The scene path of a fluid parameter named by [`crate::sph::ParamError::field`].
fn param_path(scene: &Scene, i: usize, field: &str) -> String {
    let f = &scene.fluids[i];
    let own = match field {
        "spacing" if f.particles.is_some() => return format!("fluids[{i}].particles"),
        "spacing" => f.spacing.is_some(),
        "rest_density" => f.rest_density.is_some(),
        "viscosity" => f.viscosity.is_some(),
        "gas_constant" => f.gas_constant.is_some(),
        "surface_tension" => f.surface_tension.is_some(),
        "gravity" => return "gravity".into(),
        _ => false,
    };
    if own {
        format!("fluids[{i}].{field}")
    } else {
        format!("solver.{field}")
    }
}

/// Lattice points a block holds at spacing `s`, without making them (u128: never overflows).
fn block_count(b: &BlockSpec, s: f32) -> u128 {
    let e = (v3(b.max) - v3(b.min)) / s;
    [e.x, e.y, e.z]
        .iter()
        .map(|c| {
            if c.is_finite() {
                c.floor().max(0.0) as u128
            } else {
                0
            }
        })
        .product()
}

fn finite3(a: V3) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// Checks what parsing cannot: numbers in range, blocks inside the container, counts that fit
/// in memory. Returns every problem found (empty: the scene is valid). One function per
/// section of the file; where the core has its own check (container, parameters, shapes,
/// force fields) its message is used, located at the scene's field.
pub fn validate(scene: &Scene) -> Vec<Invalid> {
    let mut c = Checks {
        out: Vec::new(),
        container: container_of(scene),
    };
    c.container_and_world(scene);
    let mut total = c.fluids(scene);
    c.drains(scene);
    total += c.emitters(scene);
    if total > MAX_PARTICLES as u128 {
        let gb = total.saturating_mul(BYTES_PER_PARTICLE as u128) as f64 / 1e9;
        c.bad(
            "fluids".into(),
            format!(
                "the scene would hold {total} particles (blocks and emitters' max_particles), about {gb:.0} GB; at most {MAX_PARTICLES} are allowed: increase the spacing or shrink the blocks"
            ),
        );
    }
    c.bodies(scene);
    c.fields(scene);
    c.camera(scene);
    if let Some(v) = scene.water_volume
        && !(v.is_finite() && v > 0.0)
    {
        c.bad(
            "water_volume".into(),
            format!("expected a volume in m³ > 0, got {v}"),
        );
    }
    c.out
}

/// The scene's container, if the core accepts its corners (the restitution is checked
/// apart, so that positions are still checked against a box with a bad restitution).
fn container_of(scene: &Scene) -> Option<BoxContainer> {
    let c = &scene.container;
    BoxContainer::new(v3(c.min), v3(c.max), 0.0)
        .ok()
        .map(|b| BoxContainer {
            restitution: c.restitution,
            ..b
        })
}

/// The problems found so far, and the container every position is checked against.
struct Checks {
    out: Vec<Invalid>,
    container: Option<BoxContainer>,
}

impl Checks {
    fn bad(&mut self, path: String, message: String) {
        self.out.push(Invalid { path, message });
    }

    /// Whether `p` is finite and inside a valid container.
    fn inside(&self, p: V3) -> bool {
        finite3(p) && self.container.is_some_and(|c| c.contains(v3(p)))
    }

    /// A time window `start` .. `stop` of an emitter, drain or field at `at`.
    fn window(&mut self, at: &str, start: f32, stop: Option<f32>) {
        if !(start.is_finite() && start >= 0.0) {
            self.bad(
                format!("{at}.start"),
                format!("expected a time >= 0 s, got {start}"),
            );
        }
        if let Some(stop) = stop
            && !(stop.is_finite() && stop > start)
        {
            self.bad(
                format!("{at}.stop"),
                format!("expected a stop time after start = {start} s, got {stop}"),
            );
        }
    }

    /// `fluid` at `at` is the index of one of the scene's fluids.
    fn fluid_index(&mut self, scene: &Scene, at: &str, fluid: usize) -> bool {
        let ok = fluid < scene.fluids.len();
        if !ok {
            self.bad(
                format!("{at}.fluid"),
                format!(
                    "expected the index of a fluid (the scene has {}), got {fluid}",
                    scene.fluids.len()
                ),
            );
        }
        ok
    }

    /// `container` (the core's own check), `gravity`, `solver.dt`.
    fn container_and_world(&mut self, scene: &Scene) {
        let c = &scene.container;
        let restitution_ok = (0.0..=1.0).contains(&c.restitution);
        // The core checks corners and restitution together; the corners are checked with a
        // valid restitution, so that each field gets its own message (as in `container_of`).
        if let Err(e) = BoxContainer::new(v3(c.min), v3(c.max), 0.0) {
            self.bad(
                "container.max".into(),
                format!(
                    "expected finite corners with min < max on every axis: {}",
                    e.0
                ),
            );
        }
        if !restitution_ok {
            self.bad(
                "container.restitution".into(),
                format!("expected a number in 0..=1, got {}", c.restitution),
            );
        }
        if !finite3(scene.gravity) || v3(scene.gravity).length() > 1000.0 {
            self.bad(
                "gravity".into(),
                format!(
                    "expected a finite vector of at most 1000 m/s², got {:?}",
                    scene.gravity
                ),
            );
        }
        if scene.solver.dt.is_some_and(|dt| !(dt > 0.0 && dt <= 0.1)) {
            self.bad(
                "solver.dt".into(),
                format!(
                    "expected a time step in (0, 0.1] s, got {}",
                    scene.solver.dt.unwrap_or_default()
                ),
            );
        }
    }

    /// `fluids`: counts, parameters (the core's [`FluidParams::validate`]) and blocks; returns
    /// the particles the blocks hold.
    fn fluids(&mut self, scene: &Scene) -> u128 {
        if scene.fluids.is_empty() {
            self.bad(
                "fluids".into(),
                "the scene has no fluid, so it would have zero particles: add fluids: [(blocks: [(min: .., max: ..)])]"
                    .into(),
            );
        }
        let mut total: u128 = 0;
        for (i, f) in scene.fluids.iter().enumerate() {
            if f.spacing.is_some() && f.particles.is_some() {
                self.bad(
                    format!("fluids[{i}].particles"),
                    "give `spacing` or `particles`, not both".into(),
                );
                continue;
            }
            if f.particles == Some(0) {
                self.bad(
                    format!("fluids[{i}].particles"),
                    "expected at least 1 particle, got 0".into(),
                );
                continue;
            }
            let has_emitter = scene.emitters.iter().any(|e| e.fluid == i);
            if f.blocks.is_empty() && !has_emitter {
                self.bad(
                    format!("fluids[{i}].blocks"),
                    "the fluid has no blocks and no emitter feeds it: it would have zero particles"
                        .into(),
                );
            }
            let params = fluid_params(scene, i);
            if let Err(e) = params.validate() {
                self.bad(
                    param_path(scene, i, e.field),
                    format!("expected {}, got {}", e.expected, e.value),
                );
                continue;
            }
            for (k, b) in f.blocks.iter().enumerate() {
                total += self.block(&format!("fluids[{i}].blocks[{k}]"), b, params.spacing);
            }
        }
        total
    }

    /// One block of a fluid of spacing `s`; returns its particles.
    fn block(&mut self, at: &str, b: &BlockSpec, s: f32) -> u128 {
        let (bmin, bmax) = (v3(b.min), v3(b.max));
        if !finite3(b.min) || !finite3(b.max) || !bmin.cmplt(bmax).all() {
            self.bad(
                format!("{at}.max"),
                format!("expected min < max on every axis, got min {bmin} and max {bmax}"),
            );
            return 0;
        }
        if !finite3(b.velocity) {
            self.bad(
                format!("{at}.velocity"),
                "expected a finite velocity".into(),
            );
        }
        let tol = 1e-4 * s;
        let inside = |p: Vec3| self.inside(p.to_array());
        if let Some(c) = self.container
            && !(inside(bmin + tol) && inside(bmax - tol))
        {
            let corner = if inside(bmin + tol) { "max" } else { "min" };
            let (cmin, cmax) = (c.min, c.max);
            self.bad(
                format!("{at}.{corner}"),
                format!("the block {bmin} .. {bmax} is not inside the container {cmin} .. {cmax}"),
            );
        }
        let n = block_count(b, s);
        if n == 0 {
            self.bad(
                format!("{at}.max"),
                format!(
                    "the block {bmin} .. {bmax} is thinner than one spacing ({s} m) on some axis: it would hold no particle"
                ),
            );
        }
        n
    }

    /// `drains`: fluid, place, size (below 100 m, which the core does not ask) and window.
    fn drains(&mut self, scene: &Scene) {
        for (i, d) in scene.drains.iter().enumerate() {
            let at = format!("drains[{i}]");
            self.fluid_index(scene, &at, d.fluid);
            if !self.inside(d.position) {
                self.bad(
                    format!("{at}.position"),
                    format!("the drain {:?} is not inside the container", d.position),
                );
            }
            if !(d.radius.is_finite() && d.radius > 0.0 && d.radius < 100.0) {
                self.bad(
                    format!("{at}.radius"),
                    format!("expected a radius in (0, 100) m, got {}", d.radius),
                );
            }
            self.window(&at, d.start, d.stop);
        }
    }

    /// `emitters`: fluid, nozzle, speed, radius against the fluid's spacing, rate, window;
    /// returns the particles they may add.
    fn emitters(&mut self, scene: &Scene) -> u128 {
        let mut total = 0;
        for (i, e) in scene.emitters.iter().enumerate() {
            let at = format!("emitters[{i}]");
            if !self.fluid_index(scene, &at, e.fluid) {
                continue;
            }
            if !self.inside(e.position) {
                self.bad(
                    format!("{at}.position"),
                    format!("the nozzle {:?} is not inside the container", e.position),
                );
            }
            if !finite3(e.direction) || v3(e.direction).length() < 1e-6 {
                self.bad(
                    format!("{at}.direction"),
                    "expected a finite, non-zero direction".into(),
                );
            }
            if !(e.speed.is_finite() && e.speed > 0.0 && e.speed < 1000.0) {
                self.bad(
                    format!("{at}.speed"),
                    format!("expected a speed in (0, 1000) m/s, got {}", e.speed),
                );
                continue;
            }
            let s = fluid_spacing(scene, e.fluid);
            if !(e.radius.is_finite() && e.radius >= 0.5 * s && e.radius < 100.0) {
                self.bad(
                    format!("{at}.radius"),
                    format!(
                        "expected a radius of at least half the fluid's spacing ({} m) and below 100 m, got {}",
                        0.5 * s,
                        e.radius
                    ),
                );
                continue;
            }
            let cont = to_emitter(e, s).continuous_rate(s);
            if let Some(r) = e.rate
                && !(r.is_finite() && r > 0.0 && r <= 2.0 * cont)
            {
                self.bad(
                    format!("{at}.rate"),
                    format!(
                        "expected particles per second in (0, {}] (twice the rate that keeps the spacing; more would stack particles), got {r}",
                        2.0 * cont
                    ),
                );
            }
            self.window(&at, e.start, e.stop);
            total += e.max_particles as u128;
        }
        total
    }

    /// `bodies`: unique names, shapes (the core's [`crate::sph::Shape::validate`]), mass,
    /// place, motion, contact coefficients.
    fn bodies(&mut self, scene: &Scene) {
        let mut names = std::collections::HashSet::new();
        for (i, b) in scene.bodies.iter().enumerate() {
            let at = format!("bodies[{i}]");
            let name = body_name(scene, i);
            if !names.insert(name.clone()) {
                self.bad(
                    format!("{at}.name"),
                    format!("the name `{name}` is used by another body (names must be unique)"),
                );
            }
            let checked = b.shape.to_shape().map(|s| s.validate());
            if let None | Some(Err(_)) = checked {
                let why = match checked {
                    Some(Err(e)) => format!(": {}", e.0),
                    _ => " (a glass's wall thinner than its radius and height)".into(),
                };
                self.bad(
                    format!("{at}.shape"),
                    format!("expected finite sizes > 0 m{why}"),
                );
            }
            let solid = b.sensor == SensorSpec::Off;
            match (b.density, b.mass) {
                (Some(_), _) | (_, Some(_)) if !solid => self.bad(
                    format!("{at}.sensor"),
                    "a sensor has no mass: leave out `density` and `mass`".into(),
                ),
                (Some(_), Some(_)) => self.bad(
                    format!("{at}.mass"),
                    "give `density` or `mass`, not both".into(),
                ),
                (Some(d), None) if !(d.is_finite() && d > 0.0) => self.bad(
                    format!("{at}.density"),
                    format!("expected a density > 0 kg/m³, got {d}"),
                ),
                (None, Some(m)) if !(m.is_finite() && m > 0.0) => self.bad(
                    format!("{at}.mass"),
                    format!("expected a mass > 0 kg, got {m}"),
                ),
                _ => {}
            }
            if !self.inside(b.position) {
                self.bad(
                    format!("{at}.position"),
                    format!(
                        "the body's centre {:?} is not inside the container",
                        b.position
                    ),
                );
            }
            for (field, v) in [
                ("rotation_degrees", b.rotation_degrees),
                ("linear_velocity", b.linear_velocity),
                ("angular_velocity", b.angular_velocity),
            ] {
                if !finite3(v) {
                    self.bad(format!("{at}.{field}"), "expected finite numbers".into());
                }
            }
            if !(b.friction.is_finite() && b.friction >= 0.0) {
                self.bad(
                    format!("{at}.friction"),
                    format!("expected a coefficient >= 0, got {}", b.friction),
                );
            }
            if !(0.0..=1.0).contains(&b.restitution) {
                self.bad(
                    format!("{at}.restitution"),
                    format!("expected a number in 0..=1, got {}", b.restitution),
                );
            }
        }
    }

    /// `fields`: the core's [`ForceField::validate`], and the window.
    fn fields(&mut self, scene: &Scene) {
        for (i, f) in scene.fields.iter().enumerate() {
            let at = format!("fields[{i}]");
            if let Err(e) = to_field(f).validate() {
                let field = ["radius", "strength", "position"]
                    .into_iter()
                    .find(|n| e.0.starts_with(n))
                    .unwrap_or("kind");
                self.bad(format!("{at}.{field}"), e.0);
            }
            self.window(&at, f.start, f.stop);
        }
    }

    /// `camera`: field of view and a view direction.
    fn camera(&mut self, scene: &Scene) {
        let Some(cam) = &scene.camera else {
            return;
        };
        if !(cam.fov_degrees > 1.0 && cam.fov_degrees < 179.0) {
            self.bad(
                "camera.fov_degrees".into(),
                format!(
                    "expected an angle in (1, 179) degrees, got {}",
                    cam.fov_degrees
                ),
            );
        }
        if !finite3(cam.position)
            || !finite3(cam.look_at)
            || (v3(cam.position) - v3(cam.look_at)).length() < 1e-6
        {
            self.bad(
                "camera.look_at".into(),
                "expected finite points with look_at away from position".into(),
            );
        }
    }
}

/// The name of body `i` (its own, or `body<i>`).
pub fn body_name(scene: &Scene, i: usize) -> String {
    let n = &scene.bodies[i].name;
    if n.is_empty() {
        format!("body{i}")
    } else {
        n.clone()
    }
}

/// The name of fluid `i` (its own, or `fluid<i>`).
pub fn fluid_name(scene: &Scene, i: usize) -> String {
    let n = &scene.fluids[i].name;
    if n.is_empty() {
        format!("fluid{i}")
    } else {
        n.clone()
    }
}

fn to_emitter(e: &EmitterSpec, spacing: f32) -> Emitter {
    let mut em = Emitter::new(
        v3(e.position),
        v3(e.direction),
        e.speed,
        1.0,
        e.radius,
        e.start as f64,
        e.stop.map(|s| s as f64),
        e.max_particles,
    );
    em.rate = e.rate.unwrap_or_else(|| em.continuous_rate(spacing));
    em
}

fn to_field(f: &FieldSpec) -> ForceField {
    ForceField {
        kind: match f.kind {
            FieldKindSpec::Radial => FieldKind::Radial,
            FieldKindSpec::Swirl { axis } => FieldKind::Swirl { axis: v3(axis) },
            FieldKindSpec::Directional { direction } => FieldKind::Directional {
                direction: v3(direction),
            },
        },
        position: v3(f.position),
        radius: f.radius,
        strength: f.strength,
    }
}

/// A drain and the index of the fluid it drains.
#[derive(Clone, Debug, PartialEq)]
pub struct FedDrain {
    /// Index into [`BuiltScene::fluids`].
    pub fluid: usize,
    /// The drain.
    pub drain: Drain,
}

/// An emitter and the index of the fluid it feeds.
#[derive(Clone, Debug, PartialEq)]
pub struct FedEmitter {
    /// Index into [`BuiltScene::fluids`].
    pub fluid: usize,
    /// The emitter.
    pub emitter: Emitter,
}

/// The SPH objects a valid scene describes.
#[derive(Clone, Debug)]
pub struct BuiltScene {
    /// The container.
    pub container: BoxContainer,
    /// The fluids with their names.
    pub fluids: Vec<(String, Fluid)>,
    /// The emitters.
    pub emitters: Vec<FedEmitter>,
    /// The drains.
    pub drains: Vec<FedDrain>,
    /// The force fields.
    pub fields: Vec<TimedField>,
}

/// Why [`build`] refused a scene: the core's own checks, which a scene that passed
/// [`validate`] does not fail.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The container.
    #[error("container: {0}")]
    Container(#[from] crate::sph::boundary::ContainerError),
    /// A fluid (its parameters or a block).
    #[error("fluids[{index}]: {source}")]
    Fluid {
        /// Index in `fluids`.
        index: usize,
        /// The core's reason.
        source: crate::sph::fluid::FluidError,
    },
    /// A drain.
    #[error("drains[{index}]: {source}")]
    Drain {
        /// Index in `drains`.
        index: usize,
        /// The core's reason.
        source: crate::sph::drain::DrainError,
    },
}

/// Builds the SPH objects of a scene that passed [`validate`]. The errors here are the core's
/// own checks, and do not happen for a validated scene.
pub fn build(scene: &Scene) -> Result<BuiltScene, BuildError> {
    let c = &scene.container;
    let container = BoxContainer::new(v3(c.min), v3(c.max), c.restitution)?;
    let mut fluids = Vec::new();
    for (i, f) in scene.fluids.iter().enumerate() {
        let params = fluid_params(scene, i);
        let err = |source| BuildError::Fluid { index: i, source };
        let mut fluid = Fluid::new(params.clone(), Vec::new(), Vec3::ZERO).map_err(err)?;
        for b in &f.blocks {
            let pts =
                crate::sph::fluid::lattice(v3(b.min), v3(b.max), params.spacing).map_err(err)?;
            fluid.add_particles(&pts, v3(b.velocity)).map_err(err)?;
        }
        fluids.push((fluid_name(scene, i), fluid));
    }
    let emitters = scene
        .emitters
        .iter()
        .map(|e| FedEmitter {
            fluid: e.fluid,
            emitter: to_emitter(e, fluid_spacing(scene, e.fluid)),
        })
        .collect();
    let drains = scene
        .drains
        .iter()
        .enumerate()
        .map(|(index, d)| {
            Drain::new(
                v3(d.position),
                d.radius,
                d.start as f64,
                d.stop.map(|s| s as f64),
            )
            .map(|drain| FedDrain {
                fluid: d.fluid,
                drain,
            })
            .map_err(|source| BuildError::Drain { index, source })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let fields = scene
        .fields
        .iter()
        .map(|f| TimedField {
            field: to_field(f),
            start: f.start as f64,
            stop: f.stop.map(|s| s as f64),
        })
        .collect();
    Ok(BuiltScene {
        container,
        fluids,
        emitters,
        drains,
        fields,
    })
}
