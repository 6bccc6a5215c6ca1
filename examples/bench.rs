//! The core's benchmarks of `tidepool bench trade` and `tidepool bench models`, without
//! building Bevy: `cargo run --release --no-default-features --features bench --example bench -- trade
//! [--quick] [--out DIR] [--realtime]`, `... -- models [--particles N] [--steps K]`,
//! `... -- buoyancy [--size S] [--solver M] [--shape K] [--float S] [--average S]` or
//! `... -- colliders [--particles N] [--steps K] [--settle S] [--rounds R] [--only TEXT]`.

use clap::Parser;
use tidepool::bench::args::{BuoyancyArgs, CollidersArgs, ModelsArgs, TradeArgs};

/// The core's benchmark sweeps (the same flags as `tidepool bench trade|models`).
#[derive(Parser)]
#[command(name = "bench")]
enum Sweep {
    /// Every pressure solver over a sweep of its knobs: DIR/trade.csv, DIR/trade.svg.
    Trade(TradeArgs),
    /// What each model costs on a dam break.
    Models(ModelsArgs),
    /// Pairs of floating bodies against Archimedes per solver, shape and size.
    Buoyancy(BuoyancyArgs),
    /// What each collider type adds to a fluid step.
    Colliders(CollidersArgs),
}

fn main() -> std::process::ExitCode {
    let result = match Sweep::parse() {
        Sweep::Trade(t) => tidepool::bench::trade::report(&t.options()),
        Sweep::Models(m) => tidepool::bench::models::report(m.particles as usize, m.steps as usize),
        Sweep::Buoyancy(b) => b.run(),
        Sweep::Colliders(c) => tidepool::bench::colliders::report(
            c.particles as usize,
            c.steps as usize,
            c.settle,
            c.rounds as usize,
            c.only.as_deref(),
        ),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: bench: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
