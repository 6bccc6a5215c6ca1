//! The core's benchmarks of `tidepool bench trade` and `tidepool bench models`, without
//! building Bevy: `cargo run --release --no-default-features --example bench -- trade
//! [--quick] [--out DIR]` or `... -- models [--particles N] [--steps K]`.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("trade") => tidepool::bench::trade::main(&args[1..]),
        Some("models") => tidepool::bench::models::main(&args[1..]),
        _ => Err(
            "usage: bench trade [--quick] [--out DIR] | bench models [--particles N] [--steps K]"
                .into(),
        ),
    };
    if let Err(e) = result {
        eprintln!("bench: {e}");
        std::process::exit(2);
    }
}
