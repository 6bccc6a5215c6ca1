//! The particle budget: a scene's water laid at the spacing that gives about N particles.
//!
//! A scene describes geometry (the container, the water's blocks, the bodies); its spacing is
//! only the reference resolution. [`at_particles`] scales every length of the particle
//! lattice by one factor, so the same scene runs at 2 000 particles on a slow laptop and at a
//! million on a GPU: the fluids' spacings, the smoothing radius h when the scene sets one, the
//! solver's step when the scene sets one (a step bound scales with h, as the Courant
//! condition's does), and the emitters' rates and totals (particles per second and per
//! emitter scale with the inverse cube). The geometry does not move.
//!
//! Two limits keep a budget physical: no spacing coarser than the smallest body needs
//! ([`MIN_SPACINGS_ACROSS`] spacings across it, where buoyancy and drag are still resolved:
//! `docs/journal/2026-12-13-benchmarks.md`, "Buoyancy") or than an emitter's nozzle takes (two
//! spacings across), and no scene finer than [`super::validate`] accepts.

use super::{Scene, SensorSpec, ShapeSpec, block_count, fluid_spacing, v3};

/// The fewest spacings across the smallest body that a budget may make (its smallest outer
/// extent; sensors are no bodies).
pub const MIN_SPACINGS_ACROSS: f32 = 2.5;

/// The share of the container a scene without blocks is taken to fill when it sets no
/// `water_volume` (emitters fill it over time).
pub const DEFAULT_FILL: f64 = 0.25;

/// How far off a count a scene may be for [`at_particles`] to leave it as it is.
const KEPT: f64 = 0.05;

/// A scene at a particle budget ([`at_particles`]).
#[derive(Clone, Debug)]
pub struct Budgeted {
    /// The scene with its lattice scaled.
    pub scene: Scene,
    /// The particles asked for.
    pub asked: u64,
    /// The particles the scaled scene's water holds (its blocks' lattice, or for a scene that
    /// fills by emitters the water volume at its spacing).
    pub particles: u64,
    /// The first fluid's spacing in metres.
    pub spacing: f32,
    /// What held the count back from the one asked for, if anything.
    pub limit: Option<BudgetLimit>,
}

/// Why a budget's count was not met.
#[derive(Clone, Debug, PartialEq)]
pub enum BudgetLimit {
    /// The spacing would have been coarser than a body or a nozzle allows.
    Coarsest {
        /// What sets the limit (`bodies[2] "capsule"`, `emitters[0]`).
        what: String,
        /// The coarsest spacing it allows, metres.
        spacing: f32,
    },
    /// The scene would have held more particles than a scene may.
    Finest {
        /// The scene check's message.
        reason: String,
    },
}

impl std::fmt::Display for BudgetLimit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BudgetLimit::Coarsest { what, spacing } => write!(
                f,
                "no coarser than {spacing:.4} m spacing ({what} needs {MIN_SPACINGS_ACROSS} spacings across)"
            ),
            BudgetLimit::Finest { reason } => write!(f, "no finer: {reason}"),
        }
    }
}

/// The volume of water, m³, that a budget spreads its particles over: the fluids' blocks,
/// or the scene's `water_volume`, or for a scene with neither [`DEFAULT_FILL`] of its
/// container.
pub fn water_volume(scene: &Scene) -> f64 {
    if let Some(v) = scene.water_volume {
        return v as f64;
    }
    let blocks: f64 = scene
        .fluids
        .iter()
        .flat_map(|f| &f.blocks)
        .map(|b| {
            let e = (v3(b.max) - v3(b.min)).max(glam::Vec3::ZERO);
            e.x as f64 * e.y as f64 * e.z as f64
        })
        .sum();
    if blocks > 0.0 {
        return blocks;
    }
    let e = (v3(scene.container.max) - v3(scene.container.min)).max(glam::Vec3::ZERO);
    DEFAULT_FILL * e.x as f64 * e.y as f64 * e.z as f64
}

/// The particles `scene` holds at its spacings: its blocks' lattice points (before the
/// points inside bodies are left out), or for a scene without blocks its water volume over
/// the first fluid's spacing cubed.
pub fn particles(scene: &Scene) -> u64 {
    let lattice: u128 = scene
        .fluids
        .iter()
        .enumerate()
        .flat_map(|(i, f)| {
            let s = fluid_spacing(scene, i);
            f.blocks.iter().map(move |b| block_count(b, s))
        })
        .sum();
    if lattice > 0 && scene.water_volume.is_none() {
        return lattice.min(u64::MAX as u128) as u64;
    }
    let s = scene
        .fluids
        .first()
        .map_or(scene.solver.spacing, |_| fluid_spacing(scene, 0)) as f64;
    (water_volume(scene) / (s * s * s)).round() as u64
}

/// The smallest outer extent of a body's shape, metres.
fn smallest_extent(shape: &ShapeSpec) -> f32 {
    match *shape {
        ShapeSpec::Cuboid { half_extents: e } => 2.0 * e[0].min(e[1]).min(e[2]),
        ShapeSpec::Ball { radius } | ShapeSpec::Capsule { radius, .. } => 2.0 * radius,
        ShapeSpec::Cylinder {
            half_height,
            radius,
        } => 2.0 * half_height.min(radius),
        ShapeSpec::Glass { radius, height, .. } => height.min(2.0 * radius),
        ShapeSpec::HollowBox {
            inner_half_extents: e,
            wall,
        } => 2.0 * (e[0].min(e[1]).min(e[2]) + wall),
        ShapeSpec::Hull {
            inner_half_extents: e,
            wall,
        } => (2.0 * (e[0].min(e[2]) + wall)).min(2.0 * e[1] + wall),
    }
}

/// The coarsest first-fluid spacing the scene's bodies and nozzles allow, and what sets it
/// (`None`: nothing limits it).
pub fn coarsest_spacing(scene: &Scene) -> Option<(f32, String)> {
    if scene.fluids.is_empty() {
        return None;
    }
    // Each limit is on its own fluid's spacing; the first fluid's follows by the ratio.
    let first = fluid_spacing(scene, 0);
    let bodies = scene
        .bodies
        .iter()
        .enumerate()
        .filter(|(_, b)| b.sensor == SensorSpec::Off)
        .map(|(i, b)| {
            let name = super::body_name(scene, i);
            (
                smallest_extent(&b.shape) / MIN_SPACINGS_ACROSS,
                format!("bodies[{i}] \"{name}\""),
            )
        });
    let nozzles = scene.emitters.iter().enumerate().map(|(i, e)| {
        let own = fluid_spacing(scene, e.fluid.min(scene.fluids.len() - 1));
        // The scene check asks a nozzle radius of at least half a spacing.
        (2.0 * e.radius * first / own, format!("emitters[{i}]"))
    });
    bodies
        .chain(nozzles)
        .filter(|(s, _)| s.is_finite() && *s > 0.0)
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// `scene` as it will be once full: a scene whose fluids have no blocks (emitters fill it)
/// gets its [`water_volume`] as a block over the container's floor in its first fluid; any
/// other comes back as it is. What a calibration times.
pub fn filled(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    if s.fluids.is_empty() || s.fluids.iter().any(|f| !f.blocks.is_empty()) {
        return s;
    }
    let (lo, hi) = (v3(s.container.min), v3(s.container.max));
    let e = (hi - lo).max(glam::Vec3::splat(1e-6));
    let depth = (water_volume(scene) as f32 / (e.x * e.z)).min(e.y);
    s.fluids[0].blocks.push(super::BlockSpec {
        min: lo.to_array(),
        max: [hi.x, lo.y + depth, hi.z],
        ..Default::default()
    });
    s.water_volume = None;
    s
}

/// `scene` with every length of its lattice times `f` (the geometry unchanged): each fluid's
/// spacing (a fluid given as a particle count gets the spacing that count gave), the solver's
/// spacing, its h and its step if the scene sets them, and the emitters' rates and totals
/// over `f³`.
pub fn scaled(scene: &Scene, f: f32) -> Scene {
    let mut s = scene.clone();
    for i in 0..s.fluids.len() {
        s.fluids[i].spacing = Some(fluid_spacing(scene, i) * f);
        s.fluids[i].particles = None;
    }
    s.solver.spacing *= f;
    s.solver.smoothing_radius = s.solver.smoothing_radius.map(|h| h * f);
    s.solver.dt = s.solver.dt.map(|dt| dt * f);
    let per_volume = 1.0 / (f as f64).powi(3);
    for e in &mut s.emitters {
        e.rate = e.rate.map(|r| (r as f64 * per_volume) as f32);
        e.max_particles = ((e.max_particles as f64 * per_volume).round() as u64).max(1);
    }
    s
}

/// `scene` laid at about `n` particles ([`particles`] within a few per cent, the lattice's
/// rounding), within the limits of the module doc. A scene without fluids comes back as it
/// is.
pub fn at_particles(scene: &Scene, n: u64) -> Budgeted {
    let n = n.max(1);
    let done = |scene: Scene, limit| Budgeted {
        particles: particles(&scene),
        spacing: if scene.fluids.is_empty() {
            scene.solver.spacing
        } else {
            fluid_spacing(&scene, 0)
        },
        scene,
        asked: n,
        limit,
    };
    if scene.fluids.is_empty() {
        return done(scene.clone(), None);
    }
    let s0 = fluid_spacing(scene, 0);
    // The volume law first; then, since a lattice's count jumps by a layer at a time (a few
    // per cent at a few thousand particles), the spacings at which some block's axis holds a
    // whole number of layers near the law's, whichever count is closest. A scene already
    // within [`KEPT`] of the count stays as it is (a budget applied twice, as at a reset, is
    // the budget applied once).
    let off = |f: f32| (particles(&scaled(scene, f)) as f64 / n as f64 - 1.0).abs();
    let mut f = 1.0;
    if off(1.0) >= KEPT {
        f = (particles(scene) as f64 / n as f64).cbrt() as f32;
        let mut best = (off(f), f);
        for (i, fluid) in scene.fluids.iter().enumerate() {
            let own = fluid_spacing(scene, i);
            for b in &fluid.blocks {
                for e in (v3(b.max) - v3(b.min)).to_array() {
                    let layers = e / (own * f);
                    let k0 = layers.floor() as i64;
                    for k in (k0 - 2).max(1)..=k0 + 3 {
                        // Just under the spacing at which the axis holds k layers.
                        let candidate = e / k as f32 * (1.0 - 1e-5) / own;
                        let o = off(candidate);
                        if o < best.0 {
                            best = (o, candidate);
                        }
                    }
                }
            }
        }
        f = best.1;
    }
    let mut limit = None;
    if let Some((coarsest, what)) = coarsest_spacing(scene)
        && s0 * f > coarsest
    {
        f = coarsest / s0;
        limit = Some(BudgetLimit::Coarsest {
            what,
            spacing: coarsest,
        });
    }
    let mut out = scaled(scene, f);
    // Too fine for the scene check (particles that do not fit in memory): back off until
    // it passes.
    for _ in 0..40 {
        let problem = super::validate(&out)
            .into_iter()
            .find(|p| p.path == "fluids" && p.message.contains("particles"));
        let Some(p) = problem else { break };
        f *= 1.1;
        out = scaled(scene, f);
        limit = Some(BudgetLimit::Finest { reason: p.message });
    }
    done(out, limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool() -> Scene {
        super::super::load_str(
            r#"Scene(container: (min: (0, 0, 0), max: (0.6, 0.5, 0.4)),
                solver: (spacing: 0.03),
                fluids: [(blocks: [(min: (0, 0, 0), max: (0.6, 0.3, 0.4))])],
                bodies: [(name: "ball", shape: Ball(radius: 0.05), density: 500,
                          position: (0.3, 0.4, 0.2))])"#,
            "pool",
            &[],
        )
        .unwrap()
    }

    #[test]
    fn a_budget_gives_its_count_within_a_few_per_cent() {
        let scene = pool();
        for n in [2_000, 8_000, 32_000, 1_000_000] {
            let b = at_particles(&scene, n);
            let built = super::super::build(&b.scene).unwrap();
            let got: usize = built.fluids.iter().map(|(_, f)| f.len()).sum();
            let err = (got as f64 / n as f64 - 1.0).abs();
            assert!(
                err < 0.05,
                "asked {n}, the lattice holds {got} ({:.1} % off)",
                100.0 * err
            );
            assert_eq!(b.limit, None, "{n}: {:?}", b.limit);
        }
    }

    #[test]
    fn a_budget_stops_at_the_smallest_body_and_the_scene_limit() {
        let scene = pool();
        // 10 cm ball: no spacing coarser than 4 cm.
        let b = at_particles(&scene, 50);
        assert!(
            (b.spacing - 0.04).abs() < 1e-5,
            "spacing {} m, wanted the ball's 0.04 m",
            b.spacing
        );
        assert!(matches!(b.limit, Some(BudgetLimit::Coarsest { .. })));
        assert!(b.particles > 50, "{} particles", b.particles);
        let b = at_particles(&scene, 10_000_000_000);
        assert!(
            matches!(b.limit, Some(BudgetLimit::Finest { .. })),
            "{:?}",
            b.limit
        );
        assert!(super::super::validate(&b.scene).is_empty());
    }

    #[test]
    fn scaling_keeps_h_over_spacing_and_scales_steps_and_rates() {
        let mut scene = pool();
        scene.solver.smoothing_radius = Some(0.075);
        scene.solver.dt = Some(0.01);
        let s = scaled(&scene, 0.5);
        assert_eq!(s.fluids[0].spacing, Some(0.015));
        assert_eq!(s.solver.smoothing_radius, Some(0.0375));
        assert_eq!(s.solver.dt, Some(0.005));
        // Idempotent: the same budget twice is the same scene.
        let a = at_particles(&scene, 12_000);
        let b = at_particles(&a.scene, 12_000);
        assert!(
            (a.spacing - b.spacing).abs() < 1e-3 * a.spacing,
            "{} ({} particles) then {} ({})",
            a.spacing,
            a.particles,
            b.spacing,
            b.particles
        );
    }
}
