//! What the fluid and rapier's bodies exchange in the headless app (issue 12): the momentum
//! a splash moves between them balances, for every pressure solver, and a body at rest
//! reports a velocity at rest.

use crate::tools::fluid;
use bevy::prelude::*;
use bevy_rapier3d::prelude::{ReadMassProperties, Velocity};
use tidepool::headless;
use tidepool::plugin::prelude::*;
use tidepool::scene;

const TICK: f64 = 1.0 / 60.0;

/// The pressure solvers of the ladder, as `--set` overrides (each at a setting that keeps
/// its step stable at the splash's speeds).
const SOLVERS: [(&str, &[&str]); 4] = [
    ("Muller2003", &[]),
    (
        "Tait",
        &["solver.method=Tait", "solver.cfl=0.4", "solver.dt=0.002"],
    ),
    (
        "Dfsph",
        &["solver.method=Dfsph", "solver.cfl=0.4", "solver.dt=0.005"],
    ),
    (
        "Pbf",
        &["solver.method=Pbf", "solver.cfl=0.4", "solver.dt=0.005"],
    ),
];

fn app(text: &str, overrides: &[&str]) -> App {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let s = scene::load_str(text, "exchange.ron", &overrides).expect("valid scene");
    headless::app(&s, TICK).expect("app")
}

/// Each scene body's name, position, velocity (rapier's) and mass.
fn bodies(app: &mut App) -> Vec<(String, Vec3, Vec3, f32)> {
    let world = app.world_mut();
    let mut q = world.query::<(&SceneBody, &Transform, &Velocity, &ReadMassProperties)>();
    let mut rows: Vec<_> = q
        .iter(world)
        .map(|(b, t, v, m)| (b.name.clone(), t.translation, v.linear, m.get().mass))
        .collect();
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    rows
}

/// The fluid's momentum: Σ m v over the particles, with the velocity the last drift moved
/// them with (`velocity_half`: the leap-frog's v(t − dt/2) + a dt, which every impulse of
/// the steps so far has changed; for the implicit solvers it is v(t)).
fn fluid_momentum(app: &mut App) -> Vec3 {
    let f = fluid(app);
    f.particles.velocity_half.iter().copied().sum::<Vec3>() * f.particle_mass()
}

/// Zero gravity (the scene's, which rapier follows): a 20 cm cube of water floats still in the
/// middle of an 80 cm box, and a ball of 4 cm radius and 800 kg/m³ flies into it at 1.5 m/s.
/// Over the splash (0.3 s) the ball gives the water momentum through its boundary samples'
/// pressure and viscosity (and the safety net), and rapier takes the opposite from the fluid's
/// impulses: the total must stay what the ball brought, within 1 % of it (it stays within 0.05
/// %), while no particle touches the box's walls (they would take momentum too). Each solver
/// runs without surface tension and with Akinci et al. 2013's pair forces (σ = 0.5 N/m, seven
/// times water's, so that the tension matters at 2 cm). Müller et al.'s eq. 19 is no pair
/// force: with it the splashed water's own tension drifts 3-4 % of the ball's momentum with any
/// solver (docs/journal/2026-12-13-benchmarks.md), so it is not run here.
#[test]
fn a_splash_conserves_the_momentum_of_fluid_and_body_for_every_solver() {
    let text = "Scene(container: (min: (0, 0, 0), max: (0.8, 0.8, 0.8)), gravity: (0, 0, 0),
        fluids: [(blocks: [(min: (0.3, 0.3, 0.3), max: (0.5, 0.5, 0.5))])],
        bodies: [(name: \"ball\", shape: Ball(radius: 0.04), density: 800,
                  position: (0.4, 0.41, 0.2), linear_velocity: (0, 0, 1.5))])";
    let mut failures = Vec::new();
    let tensions: [(&str, &[&str]); 2] = [
        ("no tension", &["solver.models.surface_tension=false"]),
        (
            "Akinci2013",
            &[
                "solver.surface_tension_model=Akinci2013",
                "solver.surface_tension=0.5",
            ],
        ),
    ];
    for (solver, overrides) in SOLVERS {
        for (tension, extra) in tensions {
            let name = format!("{solver}, {tension}");
            let mut o: Vec<&str> = overrides.to_vec();
            o.extend_from_slice(extra);
            let mut app = app(text, &o);
            // The first ticks give rapier the ball's mass; the ball is still 5 cm from the water.
            app.update();
            app.update();
            let (_, _, v0, m) = bodies(&mut app)[0].clone();
            let p0 = m * v0 + fluid_momentum(&mut app);
            let brought = (m * v0).length();
            let mut worst = 0.0_f32;
            let mut gave = 0.0_f32;
            for k in 0..(0.3 / TICK).round() as usize {
                app.update();
                let (_, _, v, _) = bodies(&mut app)[0].clone();
                let pf = fluid_momentum(&mut app);
                let p = m * v + pf;
                worst = worst.max((p - p0).length() / brought);
                gave = gave.max(pf.z / brought);
                let f = fluid(&mut app);
                let h = f.kernels().h;
                let near_wall = f
                    .particles
                    .position
                    .iter()
                    .any(|x| x.min_element() < h || x.max_element() > 0.8 - h);
                assert!(
                    !near_wall,
                    "{name}, tick {k}: a particle came within h of the box, which the test \
                     cannot tell from a momentum leak"
                );
            }
            // The splash happened: the water took a good part of the ball's momentum.
            assert!(
                gave > 0.3,
                "{name}: the water took only {:.0} % of the ball's momentum: no splash",
                100.0 * gave
            );
            println!(
                "{name}: worst momentum imbalance {:.3} % of the ball's {brought:.4} kg m/s, \
                 water took {:.0} %",
                100.0 * worst,
                100.0 * gave
            );
            if worst > 0.01 {
                failures.push(format!("{name}: {:.2} %", 100.0 * worst));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "fluid + ball momentum drifted by more than 1 % of what the ball brought: {failures:?}"
    );
}

/// A ball of 500 kg/m³ floating in a still pool (Müller's water, 2 cm, 1 ms substeps, 60 Hz
/// ticks): after 4 s it floats still to a tenth of a millimetre, and the velocity it reports
/// (rapier's `Velocity`, the `vx, vy, vz` of `bodies_*.csv`) must say what its motion says.
/// Over 1 s the mean reported velocity is within 0.5 mm/s of its displacement over that second
/// and its vertical part under 1 mm/s; at each tick the reported velocity is within 10 mm/s of
/// the tick's displacement over the tick (the pressure's noise on a ball of 2 spacings moves it
/// ±3 mm/s from tick to tick). With the tick's impulse applied at the start of rapier's step
/// (before issue 12) it reported −61 mm/s on average while moving 0.4 mm/s.
#[test]
fn a_floating_ball_at_rest_reports_the_velocity_of_its_motion() {
    let text = "Scene(container: (min: (0, 0, 0), max: (0.4, 0.3, 0.4)),
        fluids: [(name: \"water\", blocks: [(min: (0, 0, 0), max: (0.4, 0.12, 0.4))])],
        bodies: [(name: \"ball\", shape: Ball(radius: 0.04), density: 500,
                  position: (0.2, 0.125, 0.2))])";
    let mut app = app(text, &[]);
    for _ in 0..(4.0 / TICK).round() as usize {
        app.update();
    }
    let ticks = (1.0 / TICK).round() as usize;
    let start = bodies(&mut app)[0].1;
    let mut last = start;
    let (mut sum_reported, mut worst_tick, mut worst_speed) = (Vec3::ZERO, 0.0f32, 0.0f32);
    let (mut low, mut high) = (f32::INFINITY, f32::NEG_INFINITY);
    for _ in 0..ticks {
        app.update();
        let (_, x, v, _) = bodies(&mut app)[0].clone();
        let implied = (x - last) / TICK as f32;
        sum_reported += v;
        worst_tick = worst_tick.max((v - implied).length());
        worst_speed = worst_speed.max(v.length());
        (low, high) = (low.min(x.y), high.max(x.y));
        last = x;
    }
    let reported = sum_reported / ticks as f32;
    let moved = (last - start) / (ticks as f64 * TICK) as f32;
    println!(
        "floating ball: height within {:.3} mm; mean velocity reported {reported} m/s, by its motion {moved} m/s; per tick |v| ≤ {:.1} mm/s, ≤ {:.1} mm/s off its motion",
        1e3 * (high - low),
        1e3 * worst_speed,
        1e3 * worst_tick
    );
    assert!(
        high - low < 5e-4,
        "the ball is not at rest after 4 s: its height varies by {:.2} mm",
        1e3 * (high - low)
    );
    assert!(
        (reported - moved).length() < 5e-4,
        "the ball reports a mean velocity of {reported} m/s while its motion says {moved} m/s"
    );
    assert!(
        reported.y.abs() < 1e-3,
        "the ball at rest reports a mean vertical velocity of {:.2} mm/s",
        1e3 * reported.y
    );
    assert!(
        worst_tick < 1e-2,
        "at some tick the ball reports a velocity {:.1} mm/s off its motion over the tick",
        1e3 * worst_tick
    );
}
