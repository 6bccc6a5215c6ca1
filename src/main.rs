//! The `tidepool` command line: headless runs of scene files (CSV frames, JSON summary),
//! scene checks, the benchmarks, offscreen screenshots and the sandbox window. Flags and
//! `--help` come from one clap definition ([`cli::args`]); errors are one line on stderr
//! and exit status 1. The web build (wasm32) is the window alone, with the play scenes bundled.
#![cfg_attr(
    all(feature = "app", target_arch = "wasm32"),
    allow(dead_code, unused_imports)
)]

mod cli;

use std::process::ExitCode;

/// The web build: the sandbox with the play scenes bundled (a browser page has no files to
/// read; the command line is for native builds). The page's address picks the scene and
/// overrides: `?scene=dam_break&set=solver.method=Dfsph`; a bad one opens what it can and the
/// panel and the console say why.
#[cfg(all(feature = "app", target_arch = "wasm32"))]
fn main() {
    use tidepool::scene::bundled::PageQuery;
    let query = PageQuery::parse(&tidepool::app::web::page_search());
    let (file, text, mut error) = query.scene();
    let scene = match tidepool::scene::load_str(text, file, &query.sets) {
        Ok(s) => s,
        Err(e) => {
            error = Some(format!("{e}; opened {file} without the page's overrides"));
            match tidepool::scene::load_str(text, file, &[]) {
                Ok(s) => s,
                Err(e) => panic!("the bundled scene {file} is invalid: {e}"),
            }
        }
    };
    let mut app = cli::commands::sandbox_app(scene, None);
    app.insert_resource(tidepool::plugin::ParticleBudget {
        particles: Some(
            query
                .particles
                .unwrap_or(tidepool::scene::bundled::WEB_PARTICLES),
        ),
        source: tidepool::plugin::BudgetSource::Count,
        ..Default::default()
    });
    if let Some(e) = &error {
        bevy::log::error!("{e}");
    }
    app.insert_resource(tidepool::app::SceneFiles {
        open_error: error,
        ..tidepool::app::SceneFiles::bundled()
    });
    app.run();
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
