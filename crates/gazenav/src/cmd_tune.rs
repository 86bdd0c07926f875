//! `gazenav tune`: the α/β grid search for Gaze2Nav on a validation split carved from a split
//! seed's training recordings (`gazenav_train::tune`); `gazenav experiment --tuned OUT/tune.json`
//! then trains with the chosen values (recorded as `alpha`/`beta` in every run's config).

use clap::Args;
use gazenav_engine::Bar;
use gazenav_train::{ModelKind, TrainConfig};
use std::path::PathBuf;

/// Arguments of `gazenav tune`.
#[derive(Debug, Clone, Args)]
pub struct TuneArgs {
    /// Dataset folder.
    #[arg(long)]
    pub data: PathBuf,
    /// Output folder (validation view, runs, points, `tune.json`).
    #[arg(long)]
    pub out: PathBuf,
    /// Split seed whose training recordings are searched on.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// α values (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0,0.25,0.5,0.75")]
    pub alphas: Vec<f64>,
    /// β values (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0,0.25,0.5,0.75")]
    pub betas: Vec<f64>,
    /// ViNT's epoch budget, as `gazenav experiment --epochs` (each Gaze2Nav phase trains half).
    #[arg(long, default_value_t = 4)]
    pub epochs: usize,
    /// Model preset.
    #[arg(long, default_value = "tiny")]
    pub preset: String,
    /// 5 Hz steps between waypoints (3: the paper's 1.2 s horizon).
    #[arg(long, default_value_t = gazenav_data::samples::PAPER_WAYPOINT_SPACING)]
    pub waypoint_spacing: usize,
    /// Cap on batches per epoch (quick runs).
    #[arg(long)]
    pub max_batches: Option<usize>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `gazenav tune`.
pub fn run(a: TuneArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.alphas
            .iter()
            .chain(&a.betas)
            .all(|w| (0.0..1.0).contains(w)),
        "α and β must lie in [0, 1)"
    );
    let mut cfg = TrainConfig::new(ModelKind::Gaze2nav, &a.data, a.out.join("runs"));
    cfg.preset = a.preset.clone();
    cfg.lr = gazenav_train::config::preset_lr(&cfg.preset);
    cfg.seed = a.seed;
    cfg.epochs = a.epochs.div_ceil(2);
    cfg.max_batches = a.max_batches;
    cfg.waypoint_spacing = a.waypoint_spacing;
    let r =
        gazenav_train::tune::grid_search(&cfg, &a.alphas, &a.betas, &a.out, &mut Bar::default())?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "validation: {} of split seed {}'s {} training recordings",
            r.validation.len(),
            r.split_seed,
            r.train.len() + r.validation.len()
        );
        println!("| α | β | val ADE deployment m | val ADE paper m | gaze MAE px |\n|---|---|---|---|---|");
        for p in &r.points {
            println!(
                "| {} | {} | {:.4} | {:.4} | {} |",
                p.alpha,
                p.beta,
                p.val_ade_deployment,
                p.val_ade_paper,
                p.val_gaze_mae_px.map_or("—".into(), |g| format!("{g:.1}"))
            );
        }
        println!("chosen: α = {}, β = {}", r.chosen.alpha, r.chosen.beta);
    }
    Ok(())
}
