//! The speed-versus-accuracy sweep of `tidepool bench trade`, on the SPH core alone (no Bevy to
//! build): `cargo run --release --no-default-features --example trade -- [--quick] [--out DIR]`.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = tidepool::bench::trade::main(&args) {
        eprintln!("trade: {e}");
        std::process::exit(2);
    }
}
