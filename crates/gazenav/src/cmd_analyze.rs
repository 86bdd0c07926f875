//! `gazenav analyze`: Table 1, gaze–motion coupling and violin plots of a dataset. The work is
//! done by `gazenav_gaze::report`; this module parses arguments and prints.

use clap::Args;
use gazenav_gaze::report::{analyze, AnalyzeOptions};
use gazenav_gaze::table1;
use std::path::PathBuf;

/// Arguments of `gazenav analyze`.
#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// Dataset folder (or one recording).
    pub dir: PathBuf,
    /// Report folder: table1.{md,csv,json}, event_stats.{md,csv,json}, coupling.csv,
    /// coupling_tests.csv, violin_*.{png,svg}.
    #[arg(long)]
    pub out: PathBuf,
    /// Print Table 1 as JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Detect events even where recordings store them.
    #[arg(long)]
    pub redetect: bool,
    /// Detector for the recordings whose events are detected: auto (default: I-VT for a scene
    /// camera), remodnav (with PSO and smooth pursuit), remodnav-larsson (with Larsson et al.
    /// 2015's fixation / pursuit criteria), ivt or idt.
    #[arg(long, default_value = "auto")]
    pub method: String,
    /// Detect eye-in-head movement even where a recording has an IMU stream.
    #[arg(long)]
    pub no_imu: bool,
    /// Near/far threshold for the coupling, metres.
    #[arg(long, default_value_t = 3.0)]
    pub near_m: f64,
    /// Window after a fixation's onset for heading change and acceleration, seconds.
    #[arg(long, default_value_t = 1.0)]
    pub window_s: f64,
    /// Window of the gaze dispersion, ms.
    #[arg(long, default_value_t = 200.0)]
    pub dispersion_window_ms: f64,
}

/// Runs `gazenav analyze`.
pub fn run(a: AnalyzeArgs) -> anyhow::Result<()> {
    let method: gazenav_gaze::Method = a.method.parse().map_err(anyhow::Error::msg)?;
    let mut o = AnalyzeOptions {
        redetect: a.redetect,
        no_imu: a.no_imu,
        ..AnalyzeOptions::default()
    };
    o.params.method = method;
    o.coupling.near_m = a.near_m;
    o.coupling.window_s = a.window_s;
    o.table1.dispersion_window_ms = a.dispersion_window_ms;
    let r = analyze(&a.dir, &a.out, &o)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&table1::json(&r.rows))?);
    } else {
        print!("{}", table1::markdown(&r.rows));
        print!(
            "\nEvents:\n\n{}",
            gazenav_gaze::eventstats::markdown(&r.event_rows)
        );
        println!(
            "\n{} coupling points ({} fixations on pedestrians skipped); events detected in {} recording(s); report in {}",
            r.coupling_points,
            r.coupling_skipped,
            r.detected,
            a.out.display()
        );
    }
    Ok(())
}
