//! The binary's own modules: the clap definition ([`args`]; the bench subcommands' flags are
//! the library's `tidepool::bench::args`, shared with `examples/bench.rs`) and what each
//! subcommand does ([`commands`]).

pub mod args;
pub mod commands;

use args::{Cli, Command};
use clap::{CommandFactory, FromArgMatches};
use std::process::ExitCode;

/// Parses the command line and runs the subcommand. A usage error comes back as one line
/// (clap's first line, with a pointer to `--help`); `--help` and `--version` print and
/// succeed.
pub fn main() -> anyhow::Result<ExitCode> {
    let command = Cli::command();
    #[cfg(feature = "app")]
    let command = {
        let keys: String = tidepool::app::KEYS
            .iter()
            .map(|(key, what)| format!("    {key:<12}{what}\n"))
            .collect();
        command.mut_subcommand("play", |c| c.after_help(format!("Keys:\n{keys}")))
    };
    let matches = match command.try_get_matches() {
        Ok(m) => m,
        Err(e) => return usage_error(e),
    };
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => return usage_error(e),
    };
    match cli.command {
        None => {
            Cli::command().print_help()?;
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Run(a)) => commands::run(a),
        Some(Command::Check(a)) => commands::check(a),
        Some(Command::Bench(a)) => commands::bench(a),
        Some(Command::Play(a)) => commands::play(a),
        Some(Command::Shot(a)) => commands::shot(a),
        Some(Command::Completions { shell }) => {
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "tidepool",
                &mut std::io::stdout(),
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `--help`/`--version` print as clap renders them; any other parse error becomes the one
/// error line `main` prints.
fn usage_error(e: clap::Error) -> anyhow::Result<ExitCode> {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            e.print()?;
            Ok(ExitCode::SUCCESS)
        }
        _ => {
            // clap's first paragraph ("error: ..." and, for a missing argument, its name on
            // the next lines), on one line.
            let rendered = e.render().to_string();
            let first: Vec<&str> = rendered
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let reason = first.join(" ");
            let reason = reason.trim_start_matches("error: ");
            // Point at the subcommand's own help when there is one.
            let sub = std::env::args()
                .nth(1)
                .filter(|a| Cli::command().find_subcommand(a).is_some())
                .map(|a| format!(" {a}"))
                .unwrap_or_default();
            anyhow::bail!("{reason} (see `tidepool{sub} --help`)")
        }
    }
}
