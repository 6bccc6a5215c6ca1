//! The buoyancy convergence study (`tidepool bench buoyancy`): how well floating bodies obey
//! Archimedes at a given size in fluid spacings, per pressure solver and shape, measured
//! without a free-surface estimate.
//!
//! Two bodies of one shape float side by side in one pool, one displacing a quarter of its
//! volume's worth of water and one three quarters (densities 0.25 and 0.75 ρ0). Both float at
//! the same water level, so the difference of their centre heights does not depend on where
//! one puts the free surface (half a spacing of ambiguity, which at 2.5 spacings is 20 % of a
//! ball's radius): Archimedes says it is `z(0.75) − z(0.25)`, where `z(f)` is the height in the
//! body's frame below which a fraction `f` of its displacement lies. The bodies move only
//! vertically (their horizontal position and orientation are held, a guide rail), which
//! Archimedes' vertical balance does not depend on and which keeps them off the walls and off
//! each other.

use super::BenchError;
use crate::sph::rigid::ShapeError;
use crate::sph::{
    BodyForce, BodyMotion, BoxContainer, DfsphGradient, DfsphParams, Fluid, FluidParams, FreeBody,
    PbfParams, PressureMethod, RigidBoundary, Shape, Solver, TaitParams, max_dt,
};
use glam::{Quat, Vec3};
use std::fmt::Write;

/// The shapes of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyKind {
    /// A ball of radius L.
    Ball,
    /// An upright cube of half edge L.
    Cube,
    /// A capsule lying on its side along x: radius L, cylinder half length L (4 L long).
    Capsule,
    /// An open box (a boat's hull) of outer half extents L, walls a spacing thick, whose
    /// displacement is its outer box.
    Hull,
}

impl BodyKind {
    /// Every shape of the study.
    pub const ALL: [BodyKind; 4] = [
        BodyKind::Ball,
        BodyKind::Cube,
        BodyKind::Capsule,
        BodyKind::Hull,
    ];

    /// The name in the table.
    pub fn name(self) -> &'static str {
        match self {
            BodyKind::Ball => "ball",
            BodyKind::Cube => "cube",
            BodyKind::Capsule => "capsule",
            BodyKind::Hull => "hull",
        }
    }

    /// The collider's shape at size `l` (m) and spacing `s`, its orientation, and the solid
    /// whose volume it displaces (a primitive in the body frame, with its offset there).
    fn shapes(self, l: f32, s: f32) -> Result<(Shape, Quat, Shape, Vec3), ShapeError> {
        Ok(match self {
            BodyKind::Ball => {
                let b = Shape::Ball { radius: l };
                (b.clone(), Quat::IDENTITY, b, Vec3::ZERO)
            }
            BodyKind::Cube => {
                let c = Shape::Cuboid {
                    half_extents: Vec3::splat(l),
                };
                (c.clone(), Quat::IDENTITY, c, Vec3::ZERO)
            }
            BodyKind::Capsule => {
                // Radius L, axis along x: 4 L long, 2 L wide and high.
                let c = Shape::Capsule {
                    half_height: l,
                    radius: l,
                };
                (
                    c.clone(),
                    Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
                    c,
                    Vec3::ZERO,
                )
            }
            BodyKind::Hull => {
                let wall = s;
                let inner = Vec3::new(l - wall, l - 0.5 * wall, l - wall);
                // The outer box spans y from −inner.y − wall to inner.y: centred 0.5 wall down.
                let mesh = Shape::hull(inner, wall)?;
                (
                    mesh,
                    Quat::IDENTITY,
                    Shape::Cuboid {
                        half_extents: Vec3::splat(l),
                    },
                    Vec3::new(0.0, -0.5 * wall, 0.0),
                )
            }
        })
    }
}

/// The interior of a solid as a lattice of points in the world-aligned frame of the body
/// (rotation applied, centred on the body's origin): `n` × `n` columns of `layers` points.
fn interior(
    solid: &Shape,
    offset: Vec3,
    rotation: Quat,
    n: usize,
    layers: usize,
) -> (Vec<Vec3>, f32) {
    let (lo, hi) = solid.local_bounds();
    let (mut wlo, mut whi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for c in 0..8 {
        let corner = Vec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        );
        let p = rotation * (corner + offset);
        wlo = wlo.min(p);
        whi = whi.max(p);
    }
    let cell = (whi - wlo) / Vec3::new(n as f32, layers as f32, n as f32);
    let inverse = rotation.inverse();
    let mut out = Vec::new();
    for i in 0..n {
        for k in 0..n {
            for j in 0..layers {
                let p = wlo + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * cell;
                if solid.contains(inverse * p - offset) {
                    out.push(p);
                }
            }
        }
    }
    let volume = out.len() as f32 * cell.x * cell.y * cell.z;
    (out, volume)
}

/// Archimedes' waterline: the height in the body's (world-aligned) frame below which the
/// fraction `f` of its displacement lies, from the interior lattice's sorted heights.
fn waterline(sorted_heights: &[f32], f: f32) -> f32 {
    let i = ((f * sorted_heights.len() as f32) as usize).min(sorted_heights.len() - 1);
    sorted_heights[i]
}

/// The solvers of the study, each at the setting of the solver ladder's real-time table (and
/// Müller's paper setting).
pub fn solvers() -> Vec<(&'static str, FluidParams)> {
    use super::trade::adaptive;
    vec![
        ("Muller2003", FluidParams::water()),
        (
            "Tait",
            adaptive(
                PressureMethod::Tait(TaitParams {
                    speed_of_sound: 15.0,
                }),
                0.002,
            ),
        ),
        (
            "Dfsph",
            adaptive(PressureMethod::Dfsph(DfsphParams::default()), 0.005),
        ),
        // DFSPH with the poly6 pair gradient, on which curved bodies keep their samples
        // (with the default spiky gradient they give the fluid their solid; see
        // `crate::sph::rigid`).
        (
            "DfsphPoly6",
            adaptive(
                PressureMethod::Dfsph(DfsphParams {
                    gradient: DfsphGradient::Poly6,
                    ..DfsphParams::default()
                }),
                0.005,
            ),
        ),
        // The play scenes' setting (`assets/scenes/*.ron`).
        ("Play", FluidParams::water().with_play_solver()),
        (
            "Pbf",
            adaptive(PressureMethod::Pbf(PbfParams::default()), 0.005),
        ),
    ]
}

/// One pair of bodies measured.
#[derive(Clone, Debug)]
pub struct BuoyancyRow {
    /// The solver's name.
    pub solver: String,
    /// The shape.
    pub kind: BodyKind,
    /// Body size L in fluid spacings (ball radius, cube half edge, ...).
    pub size_spacings: f32,
    /// Fluid particles.
    pub particles: usize,
    /// Archimedes' difference of the centre heights, light minus heavy, m.
    pub expected: f32,
    /// The measured one (time mean over the last second), m.
    pub measured: f32,
    /// Each body's vertical velocity's rms over the averaging window, m/s (how still they are).
    pub rms_velocity: f32,
    /// How fast Δz still changed over the averaging window (its least-squares slope), m/s:
    /// a pair that has not come to rest yet (the heavy body of a pair still sinking) reads
    /// a few tenths of a mm/s, and its Δz is not the converged one (`--float` longer).
    pub drift: f32,
    /// Wall seconds of the run.
    pub wall_seconds: f64,
}

impl BuoyancyRow {
    /// |measured / expected − 1| in per cent.
    pub fn error_pct(&self) -> f32 {
        (self.measured / self.expected - 1.0).abs() * 100.0
    }
}

/// How long the study runs.
#[derive(Clone, Copy, Debug)]
pub struct BuoyancyTimes {
    /// The fluid settles alone this long before the bodies are put in, s.
    pub settle: f32,
    /// Then the bodies float this long, s.
    pub float: f32,
    /// Their vertical motion is damped (a dashpot of 50 ms) for this first part of it, s.
    pub damped: f32,
    /// The heights are averaged over this last part of it, s.
    pub average: f32,
}

impl Default for BuoyancyTimes {
    fn default() -> Self {
        Self {
            settle: 0.4,
            float: 2.5,
            damped: 1.0,
            average: 1.0,
        }
    }
}

impl BuoyancyTimes {
    /// Long enough for the pairs to have come to rest: afloat 6 s, Δz averaged over the last 2.
    /// The default's window (1.5-2.5 s) comes before that: the heavy bodies still sink by
    /// 0.3-0.6 mm/s there and settle over the next 2-3 s (a 5-spacing ball pair under Tait: 5.3
    /// % at 2.5 s, 6.3 % from 4 s on, unchanged to 12 s;
    /// docs/journal/2026-12-13-benchmarks.md).
    pub fn converged() -> Self {
        Self {
            float: 6.0,
            average: 2.0,
            ..Self::default()
        }
    }
}

/// Floats the pair of `kind` at size `size` spacings with `params` (a fraction 0.25 and 0.75
/// of each one's displacement in mass) and measures the difference of their heights.
pub fn float_pair(
    solver_name: &str,
    params: &FluidParams,
    kind: BodyKind,
    size: f32,
    times: BuoyancyTimes,
) -> Result<BuoyancyRow, BenchError> {
    let s = params.spacing;
    let l = size * s;
    let (shape, rotation, solid, offset) = kind.shapes(l, s)?;
    let (inside, volume) = interior(&solid, offset, rotation, 64, 640);
    let mut heights: Vec<f32> = inside.iter().map(|p| p.y).collect();
    heights.sort_by(f32::total_cmp);
    let (lo, hi) = inside.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    let fractions = [0.25_f32, 0.75];
    // The pool: the two bodies along x, 4 spacings of water between them and the walls.
    let gap = 4.0 * s;
    let (w, d) = (hi.x - lo.x, hi.z - lo.z);
    let size_x = 3.0 * gap + 2.0 * w;
    let size_z = 2.0 * gap + d;
    let depth_below = waterline(&heights, fractions[1]) - lo.y;
    // Water under the heavy body twice as deep as the body's size (8 spacings at least):
    // between a level bottom and the floor a thinner layer holds the body by more or less
    // than its pressure (as deep as the body, DFSPH's cubes came out 3-6 % off at 4-10
    // spacings, of either sign; twice as deep, 1.3 and 1.5 % at 5 and 7; docs).
    let depth = ((depth_below + 2.0 * gap.max(l)) / s).ceil() * s;
    let round = |v: f32| (v / s).ceil() * s;
    let (size_x, size_z) = (round(size_x), round(size_z));
    let container = BoxContainer::new(
        Vec3::ZERO,
        Vec3::new(size_x, depth + 2.0 * (hi.y - lo.y) + 4.0 * s, size_z),
        0.0,
    )
    .map_err(|e| crate::sph::FluidError::Region(e.0))?;
    let mut fluid = Fluid::block(
        params.clone(),
        Vec3::ZERO,
        Vec3::new(size_x, depth, size_z),
        Vec3::ZERO,
    )?;
    let mut solver = Solver::new();
    let start = web_time::Instant::now();
    while fluid.time() < times.settle as f64 {
        solver.step(&mut fluid, &container, &[])?;
    }
    // The bodies start at their rest heights for the block's top as the level (the settled
    // water stands lower; the measurement does not use the level).
    let level = depth;
    let centres: Vec<Vec3> = (0..2)
        .map(|i| {
            let x = gap + 0.5 * w + i as f32 * (gap + w) - 0.5 * (lo.x + hi.x);
            let y = level - waterline(&heights, fractions[i]);
            Vec3::new(x, y, 0.5 * size_z - 0.5 * (lo.z + hi.z))
        })
        .collect();
    // Room for the bodies: the particles within half a spacing of their displacement go.
    let keep: Vec<Vec3> = fluid
        .particles
        .position
        .iter()
        .copied()
        .filter(|p| {
            centres.iter().all(|c| {
                let local = rotation.inverse() * (*p - *c) - offset;
                !inflated(&solid, 0.5 * s).contains(local)
            })
        })
        .collect();
    let mut fluid = Fluid::new(fluid.params().clone(), keep, Vec3::ZERO)?;
    let boundary = RigidBoundary::new(shape, fluid.params())?;
    let mut bodies: Vec<FreeBody> = centres
        .iter()
        .zip(fractions)
        .map(|(c, f)| FreeBody {
            mass: f * params.rest_density * volume,
            // Rotation held: no moment of inertia turns.
            inertia: Vec3::ZERO,
            motion: BodyMotion::at_rest(*c, rotation),
        })
        .collect();
    let g = params.gravity;
    // The new fluid's clock starts at 0 with the bodies in.
    let end = times.float;
    let from = end - times.average;
    let (mut dz, mut sum_v2) = (LineFit::default(), 0.0_f64);
    while fluid.time() < end as f64 {
        let dt = max_dt(&fluid).dt;
        let set = solver.bodies_mut();
        set.clear();
        for b in &bodies {
            set.add(&boundary, b.motion);
        }
        solver.step(&mut fluid, &container, &[])?;
        let forces: Vec<BodyForce> = solver.bodies().forces().to_vec();
        for ((b, mut f), c) in bodies.iter_mut().zip(forces).zip(&centres) {
            // A dashpot (50 ms) until `times.damped`: the bodies start from an estimate of
            // their rest (the water settles lower than its block's top) and would bob for
            // seconds. A force, so that the velocity stays the one the pose moved by.
            if fluid.time() < times.damped as f64 {
                f.force.y -= b.mass * b.motion.linear_velocity.y / 0.05;
            }
            b.step(f, g, dt);
            // The guide rail: vertical motion only.
            let m = &mut b.motion;
            m.linear_velocity.x = 0.0;
            m.linear_velocity.z = 0.0;
            m.angular_velocity = Vec3::ZERO;
            m.translation = Vec3::new(c.x, m.translation.y, c.z);
            m.rotation = rotation;
            m.center_of_mass = m.translation;
            // Diverged: not finite, or out of the pool's box (it has no floor contact).
            if !m.translation.is_finite()
                || m.translation.y < -l
                || m.translation.y > container.max.y + l
            {
                return Err(BenchError::Unstable(format!(
                    "{solver_name} {} at {size} spacings: a body left the pool at t = {:.3} s",
                    kind.name(),
                    fluid.time()
                )));
            }
        }
        if fluid.time() >= from as f64 {
            let dy = bodies[0].motion.translation.y - bodies[1].motion.translation.y;
            dz.add(fluid.time(), dy as f64);
            sum_v2 += bodies
                .iter()
                .map(|b| (b.motion.linear_velocity.y as f64).powi(2))
                .sum::<f64>()
                / 2.0;
        }
    }
    let expected = waterline(&heights, fractions[1]) - waterline(&heights, fractions[0]);
    Ok(BuoyancyRow {
        solver: solver_name.to_string(),
        kind,
        size_spacings: size,
        particles: fluid.len(),
        expected,
        measured: dz.mean() as f32,
        rms_velocity: (sum_v2 / dz.n.max(1.0)).sqrt() as f32,
        drift: dz.slope() as f32,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// A least-squares line through samples `(t, y)`: their mean and slope (0 for fewer than two
/// distinct times).
#[derive(Clone, Copy, Debug, Default)]
struct LineFit {
    n: f64,
    t: f64,
    tt: f64,
    y: f64,
    ty: f64,
}

impl LineFit {
    fn add(&mut self, t: f64, y: f64) {
        self.n += 1.0;
        self.t += t;
        self.tt += t * t;
        self.y += y;
        self.ty += t * y;
    }

    fn mean(&self) -> f64 {
        self.y / self.n.max(1.0)
    }

    fn slope(&self) -> f64 {
        let n = self.n.max(1.0);
        let spread = self.tt - self.t * self.t / n;
        if spread > 1e-12 * self.tt.max(1e-300) {
            (self.ty - self.t * self.y / n) / spread
        } else {
            0.0
        }
    }
}

/// `solid` grown by `by` (primitives only: what [`BodyKind::shapes`] gives as displacement).
fn inflated(solid: &Shape, by: f32) -> Shape {
    match *solid {
        Shape::Ball { radius } => Shape::Ball {
            radius: radius + by,
        },
        Shape::Cuboid { half_extents } => Shape::Cuboid {
            half_extents: half_extents + by,
        },
        Shape::Capsule {
            half_height,
            radius,
        } => Shape::Capsule {
            half_height,
            radius: radius + by,
        },
        Shape::Cylinder {
            half_height,
            radius,
        } => Shape::Cylinder {
            half_height: half_height + by,
            radius: radius + by,
        },
        ref mesh => mesh.clone(),
    }
}

/// The study's table as Markdown: one row per solver, shape and size.
pub fn markdown(rows: &[BuoyancyRow]) -> String {
    let mut out = String::from(
        "| solver | shape | size (spacings) | particles | Δz Archimedes mm | Δz measured mm | error % | rms v_y mm/s | Δz drift mm/s | wall s |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.1} | {:.1} | {:+.2} | {:.1} |",
            r.solver,
            r.kind.name(),
            r.size_spacings,
            r.particles,
            r.expected * 1e3,
            r.measured * 1e3,
            r.error_pct(),
            r.rms_velocity * 1e3,
            r.drift * 1e3,
            r.wall_seconds
        );
    }
    out
}

/// Runs the study (every solver, shape and size in `sizes`, the pairs floating for `times`)
/// and prints the table row by row; a case that goes unstable is a row saying so.
pub fn report(
    sizes: &[f32],
    kinds: &[BodyKind],
    solver: Option<&str>,
    times: BuoyancyTimes,
) -> Result<(), BenchError> {
    println!("{}", markdown(&[]).trim_end());
    for (name, params) in solvers() {
        if solver.is_some_and(|s| !s.eq_ignore_ascii_case(name)) {
            continue;
        }
        for &kind in kinds {
            for &size in sizes {
                match float_pair(name, &params, kind, size, times) {
                    Ok(row) => {
                        let line = markdown(std::slice::from_ref(&row));
                        println!("{}", line.lines().last().unwrap_or_default());
                    }
                    // A failed case is a row of the table, not the end of the study.
                    Err(BenchError::Unstable(why)) => {
                        println!("| {name} | {} | {size} | | | | {why} | | | |", kind.name());
                    }
                    Err(e) => return Err(e),
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drift_is_the_least_squares_slope() {
        let mut fit = LineFit::default();
        for k in 0..200 {
            let t = 1.5 + k as f64 * 0.005;
            // A pair drifting at 0.4 mm/s about Δz = 73 mm (a zigzag of ±0.1 mm on it would
            // tilt the fit by 3 µm/s).
            fit.add(t, 0.073 + 4e-4 * (t - 2.0));
        }
        assert!(
            (fit.slope() - 4e-4).abs() < 1e-9,
            "slope {} m/s, want 4e-4",
            fit.slope()
        );
        assert!(
            (fit.mean() - (0.073 + 4e-4 * (1.9975 - 2.0))).abs() < 1e-9,
            "mean {}",
            fit.mean()
        );
        let mut one = LineFit::default();
        one.add(2.0, 0.07);
        assert_eq!(one.slope(), 0.0, "one sample has no slope");
        assert_eq!(one.mean(), 0.07);
        assert_eq!(LineFit::default().mean(), 0.0, "no samples: 0, not NaN");
    }

    #[test]
    fn archimedes_waterlines_match_closed_forms() {
        // A cube's waterline is linear in the fraction; a ball's solves x²(3 − x) = 4f.
        let s = 0.02;
        for (kind, expect) in [
            (BodyKind::Cube, 0.5_f32 * 2.0 * 0.1),
            (BodyKind::Ball, 2.0 * 0.1 * (1.0 - 0.652_704)),
        ] {
            let (_, rot, solid, off) = kind.shapes(0.1, s).unwrap();
            let (points, volume) = interior(&solid, off, rot, 64, 640);
            let exact = match solid {
                Shape::Ball { radius } => 4.0 / 3.0 * std::f32::consts::PI * radius.powi(3),
                _ => 8.0 * 0.1_f32.powi(3),
            };
            assert!(
                (volume / exact - 1.0).abs() < 0.01,
                "{kind:?}: volume {volume} against {exact}"
            );
            let mut h: Vec<f32> = points.iter().map(|p| p.y).collect();
            h.sort_by(f32::total_cmp);
            let dz = waterline(&h, 0.75) - waterline(&h, 0.25);
            assert!(
                (dz - expect).abs() < 0.005 * expect,
                "{kind:?}: Δz {dz} against {expect}"
            );
        }
    }
}
