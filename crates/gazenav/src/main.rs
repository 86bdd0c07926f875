//! `gazenav`: the command-line front of the gazenav pipeline. Each subcommand is a thin layer over
//! a library crate; the work lives there.

use clap::{Parser, Subcommand};

mod cmd_analyze;
mod cmd_data;
mod cmd_demo;
mod cmd_deploy;
mod cmd_drive;
mod cmd_drive_learned;
mod cmd_events;
mod cmd_experiment;
mod cmd_export;
mod cmd_gmd;
mod cmd_simulate;
mod cmd_track;
mod cmd_train;
mod cmd_traj;
mod cmd_tune;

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
    /// The main job: simulate the default dataset, inspect and analyse it, and check the
    /// perception stage on the shared real data.
    Demo(cmd_demo::DemoArgs),
    /// Summarise every recording of a dataset: duration, frames, gaze, events, gaps, intrinsics.
    Inspect(cmd_data::InspectArgs),
    /// Train Gaze2Nav, a baseline (ViNT, GNM, their CGL and foveated variants) or an ablation.
    Train(cmd_train::TrainArgs),
    /// Metrics of a trained run on its held-out recordings (teacher-forced or deployment).
    Eval(cmd_train::EvalArgs),
    /// Train and evaluate several rows over several split seeds, paired; write the tables.
    Experiment(cmd_experiment::ExperimentArgs),
    /// Play a recording at its real rate through a trained run, deployed: per-step latency
    /// (p50/p95/p99) and missed 5 Hz deadlines.
    Replay(cmd_deploy::ReplayArgs),
    /// Fig. 1 / Fig. 7 overlays of a run's evaluation samples on a recording: attention, gaze,
    /// salient masks, predicted and true paths (PNG, and MP4 with --mp4).
    Overlay(cmd_deploy::OverlayArgs),
    /// Grid-search Gaze2Nav's α and β on a validation split of the training recordings.
    Tune(cmd_tune::TuneArgs),
    /// Generate simulated recordings: crowd, ego-walker, human-like gaze, egocentric camera.
    Simulate(cmd_simulate::SimulateArgs),
    /// Eye-movement events (I-VT / I-DT) of a samples file or of every recording of a dataset.
    Events(cmd_events::EventsArgs),
    /// Table 1 statistics, gaze–motion coupling (Fig. 4) and violin plots of a dataset.
    Analyze(cmd_analyze::AnalyzeArgs),
    /// Track people in MOTChallenge detections with SORT.
    Track(cmd_track::TrackArgs),
    /// CLEAR-MOT and identity metrics (py-motmetrics) of tracker output against ground truth.
    TrackEval(cmd_track::TrackEvalArgs),
    /// Trajectory prediction on ETH/UCY.
    Traj(cmd_traj::TrajArgs),
    /// Closed loop: a policy walks the simulated crowd; social-navigation metrics and plots.
    Drive(cmd_drive::DriveArgs),
    /// Export a recording or a closed-loop episode (MCAP for Foxglove Studio).
    #[command(subcommand)]
    Export(cmd_export::ExportCommand),
    /// Gaze-modulated dropout (Liu et al. 2020): PilotNet steering with gaze-shaped dropout,
    /// Pix2Pix gaze maps, seen and unseen environments.
    #[command(subcommand)]
    Gmd(cmd_gmd::GmdCommand),
}

fn main() {
    // mimalloc rather than glibc's malloc, with freed pages kept across training steps
    // (gazenav-alloc; issue 14, docs/models.md).
    gazenav_alloc::init();
    env_logger_init();
    exit_with_parent();
    let cli = Cli::parse();
    // Print the error chain on one line ("context: cause"), without a backtrace: messages name
    // the file and line, which is what a user needs.
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Import(c) => cmd_data::import(c),
        Command::Inspect(a) => cmd_data::inspect(a),
        Command::Demo(a) => cmd_demo::run(a),
        Command::Drive(a) => cmd_drive::run(a),
        Command::Train(a) => cmd_train::train(a),
        Command::Eval(a) => cmd_train::eval(a),
        Command::Experiment(a) => cmd_experiment::run(a),
        Command::Replay(a) => cmd_deploy::replay(a),
        Command::Overlay(a) => cmd_deploy::overlay(a),
        Command::Tune(a) => cmd_tune::run(a),
        Command::Simulate(a) => cmd_simulate::run(a),
        Command::Events(a) => cmd_events::run(a),
        Command::Analyze(a) => cmd_analyze::run(a),
        Command::Track(a) => cmd_track::run(a),
        Command::TrackEval(a) => cmd_track::run_eval(a),
        Command::Traj(a) => cmd_traj::run(a),
        Command::Export(c) => cmd_export::run(c),
        Command::Gmd(c) => cmd_gmd::run(c),
    }
}

/// The running `gazenav` executable, for child processes (the demo's and the experiment's
/// trainings). On Linux `/proc/self/exe`: it still runs this very binary when the file on disk
/// was replaced meanwhile (a rebuild during a long experiment), where the path from
/// `current_exe` would name a deleted file and the spawn would fail.
pub(crate) fn self_exe() -> anyhow::Result<std::path::PathBuf> {
    let proc = std::path::Path::new("/proc/self/exe");
    if proc.exists() {
        return Ok(proc.to_path_buf());
    }
    std::env::current_exe().map_err(|e| anyhow::anyhow!("locating the gazenav binary: {e}"))
}

/// Environment variable naming the process that started this one as a child training (the
/// demo's and the experiment's): the child exits when that process is gone.
const PARENT_PID_VAR: &str = "GAZENAV_PARENT_PID";

/// A `gazenav` child process of this one (see [`exit_with_parent`]).
pub(crate) fn child_command() -> anyhow::Result<std::process::Command> {
    let mut cmd = std::process::Command::new(self_exe()?);
    cmd.env(PARENT_PID_VAR, std::process::id().to_string());
    Ok(cmd)
}

/// A child training whose parent was killed (SIGKILL leaves it no chance to stop its children)
/// would go on writing into the run folder while the resumed parent starts a new training there.
/// So a child started by [`child_command`] watches its parent id and exits as soon as it
/// changes (re-parented to init or a subreaper): whatever it was writing is atomic, and the
/// resumed parent continues from the last checkpoint. Polling `getppid` needs no unsafe code,
/// where `prctl(PR_SET_PDEATHSIG)` would.
fn exit_with_parent() {
    #[cfg(unix)]
    if let Some(want) = std::env::var(PARENT_PID_VAR)
        .ok()
        .and_then(|v| v.parse::<u32>().ok())
    {
        std::thread::spawn(move || loop {
            if std::os::unix::process::parent_id() != want {
                eprintln!("error: the parent process {want} is gone; stopping");
                std::process::exit(1);
            }
            std::thread::sleep(std::time::Duration::from_millis(200));
        });
    }
}

/// Log records of the library crates go to stderr through `env_logger`: warnings and progress
/// notes (`info`) by default, `RUST_LOG` (e.g. `RUST_LOG=debug`, `RUST_LOG=gazenav_data=warn`)
/// overrides. One line per record, `level: message`, no timestamps (progress bars carry time).
fn env_logger_init() {
    use std::io::Write;
    let _ = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info"))
        .format(|buf, r| writeln!(buf, "{}: {}", r.level().as_str().to_lowercase(), r.args()))
        .try_init();
}
