//! The flags of `tidepool bench trade` and `tidepool bench models`, shared by the binary and
//! `examples/bench.rs` (which builds them without Bevy).

use clap::Args;
use std::path::PathBuf;
use tidepool::bench::trade::TradeOptions;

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
