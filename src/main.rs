//! The `tidepool` command line: headless runs of scene files (CSV frames, JSON summary),
//! scene checks, the benchmarks, offscreen screenshots and the sandbox window. Flags and
//! `--help` come from one clap definition ([`cli::args`]); errors are one line on stderr
//! and exit status 1. The web build (wasm32) is the window alone, with a bundled scene.
#![cfg_attr(
    all(feature = "app", target_arch = "wasm32"),
    allow(dead_code, unused_imports)
)]

mod cli;

use std::process::ExitCode;

/// The web build: the sandbox with the pool bundled (a browser page has no files to
/// read; the command line is for native builds).
#[cfg(all(feature = "app", target_arch = "wasm32"))]
fn main() {
    match tidepool::scene::load_str(include_str!("../assets/scenes/pool.ron"), "pool.ron", &[]) {
        Ok(s) => {
            cli::commands::sandbox_app(s, None).run();
        }
        Err(e) => panic!("the bundled scene is invalid: {e}"),
    }
}

#[cfg(not(all(feature = "app", target_arch = "wasm32")))]
fn main() -> ExitCode {
    match cli::main() {
        Ok(code) => code,
        Err(e) => {
            // One line: the reason, with its causes.
            let text = format!("{e:#}");
            eprintln!("error: {}", text.replace('\n', " "));
            ExitCode::FAILURE
        }
    }
}
