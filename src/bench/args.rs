//! The flags of `tidepool bench trade|models|buoyancy|colliders` (clap), shared by the binary
//! and `examples/bench.rs` (which builds them without Bevy).

use super::trade::TradeOptions;
use clap::Args;
use std::path::PathBuf;

/// `tidepool bench trade`.
#[derive(Args, Debug, Clone)]
pub struct TradeArgs {
    /// Smaller and shorter runs (about a minute).
    #[arg(long)]
    pub quick: bool,
    /// Where trade.csv and trade.svg go.
    #[arg(long, value_name = "DIR", default_value = "docs")]
    pub out: PathBuf,
    /// Instead of the sweep: the most particles of a resting tank each solver's real-time
    /// setting steps in real time, healthy and at ≤ 1 % compression (3 s runs; 0.5 s with
    /// --quick).
    #[arg(long)]
    pub realtime: bool,
}

impl TradeArgs {
    /// The library's options.
    pub fn options(&self) -> TradeOptions {
        TradeOptions {
            quick: self.quick,
            out: self.out.clone(),
            realtime: self.realtime,
        }
    }
}

/// `tidepool bench models`.
#[derive(Args, Debug, Clone)]
pub struct ModelsArgs {
    /// Particles of the dam break.
    #[arg(long, value_name = "N", default_value_t = 10_000, value_parser = clap::value_parser!(u32).range(1..))]
    pub particles: u32,
    /// Timed steps (after 50 untimed ones).
    #[arg(long, value_name = "K", default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    pub steps: u32,
}

/// `tidepool bench buoyancy`.
#[derive(Args, Debug, Clone)]
pub struct BuoyancyArgs {
    /// Body sizes in fluid spacings (ball radius, cube half edge, ...), repeatable.
    #[arg(long = "size", value_name = "SPACINGS", default_values_t = [2.5_f32, 5.0, 10.0])]
    pub sizes: Vec<f32>,
    /// Only this pressure solver.
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// Only these shapes, repeatable (default: all four).
    #[arg(long = "shape", value_enum)]
    pub shapes: Vec<ShapeArg>,
    /// Seconds the bodies float (the first second damped); Δz is averaged over the last
    /// `--average` seconds of it. The default lets the pairs come to rest (the table's
    /// "drift" column says whether a pair still sinks or rises in the window).
    #[arg(long, value_name = "S", default_value_t = 6.0, value_parser = float_seconds)]
    pub float: f32,
    /// Seconds at the end of `--float` over which Δz is averaged.
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = float_seconds)]
    pub average: f32,
}

/// `--float`, `--average`: a finite number of simulated seconds, above 0 and at most 600.
fn float_seconds(s: &str) -> Result<f32, String> {
    seconds_within(s, f64::MIN_POSITIVE, 600.0, "above 0 and at most 600").map(|v| v as f32)
}

/// A finite number of simulated seconds in `min..=max` (`range` says so in the message).
fn seconds_within(s: &str, min: f64, max: f64, range: &str) -> Result<f64, String> {
    let wrong = || format!("expected seconds of simulated time ({range}), got `{s}`");
    let v: f64 = s.parse().map_err(|_| wrong())?;
    if v.is_finite() && (min..=max).contains(&v) {
        Ok(v)
    } else {
        Err(wrong())
    }
}

/// The solvers of `bench buoyancy --solver`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum SolverArg {
    /// Müller et al. 2003.
    #[value(name = "Muller2003")]
    Muller2003,
    /// Becker & Teschner 2007.
    #[value(name = "Tait")]
    Tait,
    /// Bender & Koschier 2015 (the spiky pair gradient, on which curved bodies give their
    /// solid).
    #[value(name = "Dfsph")]
    Dfsph,
    /// Bender & Koschier 2015 with poly6's gradient for its pairs (curved bodies keep their
    /// samples).
    #[value(name = "DfsphPoly6")]
    DfsphPoly6,
    /// The play scenes' setting (DFSPH at 0.2 %, Courant number 0.6, steps up to 10 ms).
    #[value(name = "Play")]
    Play,
    /// Macklin & Müller 2013.
    #[value(name = "Pbf")]
    Pbf,
}

/// The shapes of `bench buoyancy --shape`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ShapeArg {
    /// A ball.
    Ball,
    /// An upright cube.
    Cube,
    /// A capsule on its side.
    Capsule,
    /// An open box (a boat's hull).
    Hull,
}

impl BuoyancyArgs {
    /// Runs the study with these flags.
    pub fn run(&self) -> Result<(), super::BenchError> {
        use super::buoyancy::{BodyKind, BuoyancyTimes, report};
        let mut times = BuoyancyTimes::converged();
        // The damped first part and the averaged last part must not overlap.
        if self.average + times.damped > self.float {
            return Err(super::BenchError::Options(format!(
                "--average {} s and the damped first {} s do not fit in --float {} s",
                self.average, times.damped, self.float
            )));
        }
        times.float = self.float;
        times.average = self.average;
        let kinds: Vec<BodyKind> = if self.shapes.is_empty() {
            BodyKind::ALL.to_vec()
        } else {
            self.shapes
                .iter()
                .map(|s| match s {
                    ShapeArg::Ball => BodyKind::Ball,
                    ShapeArg::Cube => BodyKind::Cube,
                    ShapeArg::Capsule => BodyKind::Capsule,
                    ShapeArg::Hull => BodyKind::Hull,
                })
                .collect()
        };
        let solver = self.solver.map(|s| format!("{s:?}"));
        report(&self.sizes, &kinds, solver.as_deref(), times)
    }
}

/// `tidepool bench colliders`.
#[derive(Args, Debug, Clone)]
pub struct CollidersArgs {
    /// Particles of the resting tank.
    #[arg(long, value_name = "N", default_value_t = 8000, value_parser = clap::value_parser!(u32).range(1..))]
    pub particles: u32,
    /// Timed steps of each row (after 30 untimed ones, or `--settle`'s), taken in `--rounds`
    /// turns.
    #[arg(long, value_name = "K", default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..))]
    pub steps: u32,
    /// Simulated seconds of untimed steps before the timed ones (at least 30 steps): the
    /// water settled around each collider (the default window ends before it has).
    #[arg(long, value_name = "S", default_value_t = 0.0, value_parser = settle_seconds)]
    pub settle: f64,
    /// Turns the rows take, each stepping its warmed-up water K/R timed steps in turn, so
    /// that a slow minute of the machine falls on every row alike (more on a noisy one).
    #[arg(long, value_name = "R", default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=50))]
    pub rounds: u32,
    /// Only the rows whose name contains TEXT (and the tank alone, their reference), e.g.
    /// `--only glass`.
    #[arg(long, value_name = "TEXT")]
    pub only: Option<String>,
}

/// `--settle`: a finite number of seconds, 0 to 60.
fn settle_seconds(s: &str) -> Result<f64, String> {
    seconds_within(s, 0.0, 60.0, "0 to 60")
}
