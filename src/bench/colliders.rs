//! What a collider costs the fluid step (`tidepool bench colliders`): a resting tank of N
//! particles stepped alone, then with one body of each collider type floating at its surface
//! (a primitive, or a box as a triangle mesh, as a convex hull becomes), and the same water
//! held by a fixed triangle-mesh glass instead of the box's walls (the pour scene's case):
//! ns per particle-step of each, its excess over the tank alone (a step, and a simulated
//! second: an adaptive solver's calmer water takes longer steps of more iterations), and how
//! many of the particles are within h of the collider (the ones that pay for it). Under
//! Müller's method, the play scenes' DFSPH (adaptive steps), and that DFSPH at a fixed dt,
//! the tank's mean step under its CFL condition: there every row takes the same steps.

use super::BenchError;
use crate::sph::rigid::{BodyMotion, RigidBoundary, Shape};
use crate::sph::{BoxContainer, Fluid, FluidParams, Solver, StageTimings, scenario};
use glam::{Quat, Vec3};
use std::fmt::Write;

/// One measured configuration.
#[derive(Clone, Debug)]
pub struct ColliderRow {
    /// The pressure solver.
    pub solver: &'static str,
    /// What the fluid meets.
    pub name: &'static str,
    /// Particles.
    pub particles: usize,
    /// Boundary samples of the collider.
    pub samples: usize,
    /// Particles within h of a sample, at the end.
    pub touching: usize,
    /// Timed steps.
    pub steps: usize,
    /// Summed stage timings over the timed steps.
    pub timings: StageTimings,
    /// Pressure-solve iterations per timed step (both solves; 0 for explicit methods): a
    /// body can make the solve iterate more, which is the water's cost, not the collider's
    /// passes.
    pub iterations: f64,
    /// The water's rms speed at the end, m/s: whether it had settled (water that keeps moving
    /// cannot reuse its neighbour lists, and its row measures that too; the Müller glass can
    /// keep boiling at ~0.19 m/s, docs/journal/2026-12-13-benchmarks.md).
    pub v_rms: f64,
    /// The timed steps' mean time step, s: an adaptive solver's water that is calmer takes
    /// longer steps, each of more iterations, so its cost a simulated second is the fairer
    /// comparison.
    pub dt_mean: f64,
}

impl ColliderRow {
    /// Nanoseconds per particle-step of the whole step.
    pub fn ns_per_particle_step(&self) -> f64 {
        self.timings.total().as_secs_f64() * 1e9 / (self.particles * self.steps).max(1) as f64
    }

    /// Nanoseconds per particle and simulated millisecond.
    pub fn ns_per_particle_sim_ms(&self) -> f64 {
        self.ns_per_particle_step() / (1e3 * self.dt_mean).max(1e-9)
    }
}

/// What the water meets in a configuration.
enum Meets {
    Nothing,
    /// A floating body (its reaction computed: a dynamic body), through its map (its solid
    /// or its samples' sums tabulated) or (`sampled`, the maps' reference) its samples.
    Body {
        shape: Shape,
        sampled: bool,
    },
    /// The water in a fixed glass (no reaction: a fixed collider), through its density map
    /// or (`sampled`, the map's reference) through its samples.
    Glass {
        sampled: bool,
    },
}

/// The untimed steps before the timed ones: at least `steps`, and until `seconds` of
/// simulated time have passed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Warmup {
    /// At least this many steps.
    pub steps: usize,
    /// And at least this much simulated time, in seconds.
    pub seconds: f64,
}

impl Warmup {
    /// Whether a run that took `steps` steps to simulated time `time` is warm.
    fn done(&self, steps: usize, time: f64) -> bool {
        steps >= self.steps && time >= self.seconds
    }
}

/// What [`run`] measures: about `n` particles, the `warmup`'s untimed steps, then `rounds`
/// rounds of `steps` timed steps of each configuration in turn (their sums reported), for
/// every configuration or those whose name contains `only` (and the tank alone, their
/// reference).
#[derive(Clone, Copy, Debug)]
pub struct Sweep<'a> {
    /// Particles of the resting tank.
    pub n: usize,
    /// The untimed steps.
    pub warmup: Warmup,
    /// Timed steps of a round.
    pub steps: usize,
    /// Rounds over the configurations, each `steps` timed steps of every one in turn.
    pub rounds: usize,
    /// Only the rows whose name contains this (and the tank alone).
    pub only: Option<&'a str>,
}

/// Runs the configurations of `sweep` under Müller's method, the play scenes' DFSPH, and
/// that DFSPH at a fixed dt, the tank's mean step under its CFL condition: every row then
/// takes the same steps, so that a row's excess a step is what its collider costs, not its
/// water's calm (a calmer water takes longer steps, each of more iterations).
pub fn run(sweep: &Sweep) -> Result<Vec<ColliderRow>, BenchError> {
    let dfsph = FluidParams::water().with_play_solver();
    let mut rows = run_solver("Muller2003 (dt 1 ms)", &FluidParams::water(), sweep)?;
    let play = run_solver("Dfsph (0.2 %, cfl 0.6: the play scenes')", &dfsph, sweep)?;
    // The tank alone is every solver's first row (`--only` keeps it).
    let tank_dt = play.first().map_or(dfsph.dt, |r| r.dt_mean as f32);
    rows.extend(play);
    let fixed = FluidParams {
        cfl: None,
        dt: tank_dt,
        ..dfsph
    };
    rows.extend(run_solver(
        "Dfsph (0.2 %, fixed dt: the tank's mean step at cfl 0.6)",
        &fixed,
        sweep,
    )?);
    Ok(rows)
}

/// [`run`] for one solver's parameters.
fn run_solver(
    solver: &'static str,
    params: &FluidParams,
    sweep: &Sweep,
) -> Result<Vec<ColliderRow>, BenchError> {
    let &Sweep {
        n,
        warmup,
        steps,
        rounds,
        only,
    } = sweep;
    let tank = scenario::resting_tank(params.clone(), n, 1.0)?;
    let w = tank.container.max.x - tank.container.min.x;
    let r = 0.2 * w;
    let configs: Vec<(&'static str, Meets)> = vec![
        ("the tank alone (box walls)", Meets::Nothing),
        ("+ a ball", body(Shape::Ball { radius: r })),
        (
            "+ a box",
            body(Shape::Cuboid {
                half_extents: Vec3::splat(r),
            }),
        ),
        (
            "+ a box through its samples (the maps' reference)",
            Meets::Body {
                shape: Shape::Cuboid {
                    half_extents: Vec3::splat(r),
                },
                sampled: true,
            },
        ),
        (
            "+ a capsule",
            body(Shape::Capsule {
                half_height: 0.5 * r,
                radius: 0.6 * r,
            }),
        ),
        (
            "+ a cylinder",
            body(Shape::Cylinder {
                half_height: r,
                radius: r,
            }),
        ),
        (
            "+ the box as a triangle mesh (a convex hull)",
            body(Shape::box_mesh(Vec3::splat(r))),
        ),
        (
            "the water in a fixed mesh glass instead (its samples alone)",
            Meets::Glass { sampled: true },
        ),
        (
            "the water in a fixed mesh glass instead (its density map)",
            Meets::Glass { sampled: false },
        ),
    ];
    let names: Vec<&str> = configs.iter().map(|(name, _)| *name).collect();
    let configs: Vec<_> = configs
        .into_iter()
        .filter(|(name, meets)| {
            matches!(meets, Meets::Nothing) || only.is_none_or(|text| name.contains(text))
        })
        .collect();
    if let Some(text) = only
        && configs.len() < 2
    {
        return Err(BenchError::Options(format!(
            "--only {text:?} names no row (the rows: {})",
            names.join("; ")
        )));
    }
    // Every configuration warmed up, then stepped in turn, `steps` timed steps a round: a
    // slow minute of the machine then falls on every row alike (rows run one after the
    // other, each its fastest of several runs, had moved by ±25 % against one another).
    let mut runs = configs
        .iter()
        .map(|(name, meets)| Run::warm(solver, name, meets, params, n, warmup))
        .collect::<Result<Vec<_>, _>>()?;
    for _ in 0..rounds {
        for run in &mut runs {
            run.advance(steps)?;
        }
    }
    Ok(runs.into_iter().map(Run::row).collect())
}

/// A floating body through its map.
fn body(shape: Shape) -> Meets {
    Meets::Body {
        shape,
        sampled: false,
    }
}

/// One configuration's water, warmed up, and what its timed steps measured so far.
struct Run {
    solver_name: &'static str,
    name: &'static str,
    fluid: Fluid,
    container: BoxContainer,
    boundary: Option<RigidBoundary>,
    motion: BodyMotion,
    react: bool,
    solver: Solver,
    steps: usize,
    iterations: u64,
    timed_from: f64,
}

impl Run {
    /// The configuration's water after the `warmup`'s untimed steps.
    fn warm(
        solver_name: &'static str,
        name: &'static str,
        meets: &Meets,
        params: &FluidParams,
        n: usize,
        warmup: Warmup,
    ) -> Result<Self, BenchError> {
        let s = params.spacing;
        let (fluid, container, boundary, motion, react) = match meets {
            Meets::Glass { .. } => {
                // A cylinder of water as high as wide, in a glass of walls a spacing thick.
                let r_in = (n as f32 * s * s * s / (2.0 * std::f32::consts::PI)).cbrt();
                let wall = s;
                let (radius, height) = (r_in + wall, 2.0 * r_in * 1.5 + wall);
                let glass = Shape::glass(radius, height, wall, 48)?;
                let base = -0.5 * height + wall;
                let lattice = crate::sph::fluid::lattice(
                    Vec3::new(-r_in, base, -r_in),
                    Vec3::new(r_in, base + 2.0 * r_in, r_in),
                    s,
                )?;
                let inside: Vec<Vec3> = lattice
                    .into_iter()
                    .filter(|p| Vec3::new(p.x, 0.0, p.z).length() < r_in - 0.5 * s)
                    .collect();
                let fluid = Fluid::new(params.clone(), inside, Vec3::ZERO)?;
                let pad = Vec3::splat(2.0 * s);
                let container = BoxContainer::new(
                    Vec3::new(-radius, -0.5 * height, -radius) - pad,
                    Vec3::new(radius, 0.5 * height, radius) + pad,
                    0.0,
                )
                .map_err(|e| crate::sph::FluidError::Region(e.0))?;
                let boundary = RigidBoundary::new(glass, params)?;
                (
                    fluid,
                    container,
                    Some(boundary),
                    BodyMotion::at_rest(Vec3::ZERO, Quat::IDENTITY),
                    false,
                )
            }
            Meets::Nothing | Meets::Body { .. } => {
                let t = scenario::resting_tank(params.clone(), n, 1.0)?;
                let top = t.fluid.particles.highest().y;
                let centre = 0.5 * (t.container.min + t.container.max);
                let at = Vec3::new(centre.x, top, centre.z);
                let (fluid, boundary) = match meets {
                    Meets::Body { shape, .. } => {
                        // The particles the body displaces make room for it.
                        let kept: Vec<Vec3> = t
                            .fluid
                            .particles
                            .position
                            .iter()
                            .copied()
                            .filter(|p| !shape.contains(*p - at) && (*p - at).length() > 0.0)
                            .collect();
                        (
                            Fluid::new(params.clone(), kept, Vec3::ZERO)?,
                            Some(RigidBoundary::new(shape.clone(), params)?),
                        )
                    }
                    _ => (t.fluid, None),
                };
                (
                    fluid,
                    t.container,
                    boundary,
                    BodyMotion::at_rest(at, Quat::IDENTITY),
                    true,
                )
            }
        };
        let mut solver = Solver::new();
        solver.bodies_mut().sampled_only = matches!(meets, Meets::Glass { sampled: true });
        solver.bodies_mut().sampled_free_bodies =
            matches!(meets, Meets::Body { sampled: true, .. });
        let mut run = Run {
            solver_name,
            name,
            fluid,
            container,
            boundary,
            motion,
            react,
            solver,
            steps: 0,
            iterations: 0,
            timed_from: 0.0,
        };
        let mut k = 0;
        while !warmup.done(k, run.fluid.time()) {
            run.step()?;
            k += 1;
        }
        run.solver.reset_timings();
        run.timed_from = run.fluid.time();
        Ok(run)
    }

    /// One step, the body posed anew.
    fn step(&mut self) -> Result<(), BenchError> {
        if let Some(b) = &self.boundary {
            let set = self.solver.bodies_mut();
            set.clear();
            if self.react {
                set.add(b, self.motion);
            } else {
                set.add_driven(b, self.motion);
            }
        }
        self.solver.step(&mut self.fluid, &self.container, &[])?;
        Ok(())
    }

    /// `steps` more timed steps.
    fn advance(&mut self, steps: usize) -> Result<(), BenchError> {
        for _ in 0..steps {
            self.step()?;
            let l = self.solver.last_solve;
            self.iterations += (l.density_iterations + l.divergence_iterations) as u64;
            self.steps += 1;
        }
        Ok(())
    }

    /// What the timed steps measured.
    fn row(self) -> ColliderRow {
        let fluid = &self.fluid;
        let steps = self.steps;
        let (samples, touching) = match &self.boundary {
            Some(b) => {
                let motion = self.motion;
                let posed: Vec<Vec3> = b
                    .points()
                    .iter()
                    .map(|p| motion.translation + motion.rotation * *p)
                    .collect();
                let mut grid = crate::sph::NeighbourGrid::new();
                let h = fluid.params().smoothing_radius;
                grid.build_cells(&posed, h, true);
                let touching = fluid
                    .particles
                    .position
                    .iter()
                    .filter(|p| {
                        let mut near = false;
                        grid.for_each_within(**p, h, |_, _| near = true);
                        near
                    })
                    .count();
                (posed.len(), touching)
            }
            None => (0, 0),
        };
        ColliderRow {
            solver: self.solver_name,
            name: self.name,
            particles: fluid.len(),
            samples,
            touching,
            steps,
            timings: self.solver.total,
            iterations: self.iterations as f64 / steps.max(1) as f64,
            dt_mean: (fluid.time() - self.timed_from) / steps.max(1) as f64,
            v_rms: (fluid
                .particles
                .velocity
                .iter()
                .map(|v| v.length_squared() as f64)
                .sum::<f64>()
                / fluid.len().max(1) as f64)
                .sqrt(),
        }
    }
}

/// The rows as a Markdown table: ns per particle-step of the step and of its stages, and the
/// excess over the solver's first row (the tank alone) in per cent.
pub fn markdown(rows: &[ColliderRow]) -> String {
    let mut out = String::from(
        "| solver | fluid meets | particles | samples | particles within h % | ns / particle-step | over the tank alone | neighbours | density | forces | pressure | integrate | iterations/step | water's v rms mm/s | dt mean ms | over the tank a simulated second |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        // Each solver's first row is its tank alone.
        let first = rows.iter().find(|b| b.solver == r.solver);
        let base = first.map(ColliderRow::ns_per_particle_step);
        let ns = r.ns_per_particle_step();
        let per =
            |d: std::time::Duration| d.as_secs_f64() * 1e9 / (r.particles * r.steps).max(1) as f64;
        let t = &r.timings;
        let is_first = first.is_some_and(|f| std::ptr::eq(r, f));
        let over = match base {
            Some(b) if b > 0.0 && !is_first => format!("{:+.0} %", (ns / b - 1.0) * 100.0),
            _ => String::new(),
        };
        let over_sim = match first.map(ColliderRow::ns_per_particle_sim_ms) {
            Some(b) if b > 0.0 && !is_first => {
                format!("{:+.0} %", (r.ns_per_particle_sim_ms() / b - 1.0) * 100.0)
            }
            _ => String::new(),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {:.0} | {:.0} | {} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.2} | {:.0} | {:.2} | {} |",
            r.solver,
            r.name,
            r.particles,
            r.samples,
            100.0 * r.touching as f64 / r.particles.max(1) as f64,
            ns,
            over,
            per(t.neighbours),
            per(t.density),
            per(t.forces),
            per(t.pressure),
            per(t.integrate),
            r.iterations,
            1000.0 * r.v_rms,
            1000.0 * r.dt_mean,
            over_sim,
        );
    }
    out
}

/// `tidepool bench colliders`: [`run`] on `n` particles, 30 untimed steps or `settle`
/// simulated seconds of them if more, then `steps` timed ones in `rounds` turns.
pub fn report(
    n: usize,
    steps: usize,
    settle: f64,
    rounds: usize,
    only: Option<&str>,
) -> Result<(), BenchError> {
    let warmup = Warmup {
        steps: 30,
        seconds: settle,
    };
    // `steps` in all, in `rounds` turns of the rows.
    let rounds = rounds.clamp(1, steps.max(1));
    let rows = run(&Sweep {
        n,
        warmup,
        steps: steps.max(1).div_ceil(rounds),
        rounds,
        only,
    })?;
    print!("{}", markdown(&rows));
    Ok(())
}
