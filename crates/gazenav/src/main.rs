//! `gazenav`: the command-line front of the gazenav pipeline. Each subcommand is a thin layer over
//! a library crate; the work lives there.

use clap::{Parser, Subcommand};

mod cmd_data;
// [helper-mods] one `mod cmd_x;` line per command module, added below this line.

/// Learning human-like robot navigation in crowds from egocentric video, eye gaze and walking
/// trajectories.
#[derive(Parser)]
#[command(name = "gazenav", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Import a recording into a GazeNav dataset.
    #[command(subcommand)]
    Import(cmd_data::ImportCommand),
    /// Summarise every recording of a dataset: duration, frames, gaze, events, gaps, intrinsics.
    Inspect(cmd_data::InspectArgs),
    // [helper-variants] command variants, added below this line.
}

fn main() -> anyhow::Result<()> {
    env_logger_init();
    let cli = Cli::parse();
    match cli.command {
        Command::Import(c) => cmd_data::import(c),
        Command::Inspect(a) => cmd_data::inspect(a),
        // [helper-arms] match arms, added below this line.
    }
}

/// Warnings from the library crates go to stderr (`RUST_LOG` is not needed for them).
fn env_logger_init() {
    struct Stderr;
    impl log::Log for Stderr {
        fn enabled(&self, m: &log::Metadata) -> bool {
            m.level() <= log::Level::Warn
        }
        fn log(&self, r: &log::Record) {
            if self.enabled(r.metadata()) {
                eprintln!("{}: {}", r.level().as_str().to_lowercase(), r.args());
            }
        }
        fn flush(&self) {}
    }
    static LOGGER: Stderr = Stderr;
    let _ = log::set_logger(&LOGGER).map(|()| log::set_max_level(log::LevelFilter::Warn));
}
