//! `gazenav train` and `gazenav eval`: Gaze2Nav and the ViNT baseline on a GazeNav dataset. The
//! work is done by `gazenav_train::{train, evaluate}`; this module parses arguments and prints.
//!
//! `eval --json` prints `{"model", "mode", "ade", "fde", "frechet", "cos_sim",
//! "ade_by_scenario": {"following", "overtaking", "crossing"}, "gaze_mae_px", "gaze_mae_norm",
//! "saliency_f1", "samples"}` (null where a field does not apply, e.g. gaze for ViNT).

use clap::{Args, ValueEnum};
use gazenav_train::trainer::Bar;
use gazenav_train::eval::{evaluate_with, MaskSource};
use gazenav_train::{EvalMode, ModelKind, TrainConfig};
use std::path::PathBuf;

/// Model to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Gaze Predictor + Semantic Saliency Matching + Motion Planner.
    Gaze2nav,
    /// ViNT baseline (no goal image, k waypoints).
    Vint,
}

/// Arguments of `gazenav train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// Model.
    #[arg(long, value_enum)]
    pub model: ModelArg,
    /// Dataset folder.
    #[arg(long)]
    pub data: PathBuf,
    /// Run folder (config, split, checkpoints, weights).
    #[arg(long)]
    pub out: PathBuf,
    /// Preset: `tiny` (CPU, minutes) or `paper` (EfficientNet-B0, d = 512).
    #[arg(long, default_value = "tiny")]
    pub preset: String,
    /// Epochs per phase (Gaze2Nav trains three phases).
    #[arg(long, default_value_t = 10)]
    pub epochs: usize,
    /// Seed (split, initialisation, order, dropout).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// α: weight of KL(A_act ‖ A_gaze) in the Gaze Predictor's loss.
    #[arg(long, default_value_t = 0.5)]
    pub alpha: f64,
    /// β: weight of KL(A_gaze ‖ A_act) in the Motion Planner's loss.
    #[arg(long, default_value_t = 0.5)]
    pub beta: f64,
    /// Batch size.
    #[arg(long, default_value_t = 64)]
    pub batch_size: usize,
    /// Cap on batches per epoch (quick runs).
    #[arg(long)]
    pub max_batches: Option<usize>,
    /// Peak learning rate (default: 1e-3 for `tiny`, the paper's 1e-4 for `paper`).
    #[arg(long)]
    pub lr: Option<f64>,
    /// Continue from the run's latest checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Device: flex (CPU), cuda[:N], wgpu (GPU backends need their build feature).
    #[arg(long, default_value = "flex")]
    pub device: String,
    /// Masks the Gaze2Nav planner trains on: `recorded` (Semantic Saliency Matching of the
    /// recorded gaze, the method) or `shuffled` (ablation: each step gets the mask of the same
    /// recording half its length away — real masks that say nothing about the moment).
    #[arg(long, default_value = "recorded")]
    pub planner_masks: String,
}

/// Arguments of `gazenav eval`.
#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    /// Run folder written by `gazenav train`.
    #[arg(long)]
    pub run: PathBuf,
    /// Dataset folder (the run's held-out recordings are evaluated).
    #[arg(long)]
    pub data: PathBuf,
    /// `teacher_forced` (recorded gaze history) or `deployment` (own past predictions).
    #[arg(long, default_value = "deployment")]
    pub mode: String,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Planner masks (diagnostic): `predicted` (the method), `recorded` (oracle gaze), `empty`.
    #[arg(long, default_value = "predicted")]
    pub masks: String,
}

/// Runs `gazenav train`.
pub fn train(a: TrainArgs) -> anyhow::Result<()> {
    let model = match a.model {
        ModelArg::Gaze2nav => ModelKind::Gaze2nav,
        ModelArg::Vint => ModelKind::Vint,
    };
    let mut cfg = TrainConfig::new(model, &a.data, &a.out);
    cfg.preset = a.preset;
    cfg.epochs = a.epochs;
    cfg.seed = a.seed;
    cfg.alpha = a.alpha;
    cfg.beta = a.beta;
    cfg.batch_size = a.batch_size;
    cfg.max_batches = a.max_batches;
    cfg.lr = a.lr.unwrap_or_else(|| gazenav_train::run::preset_lr(&cfg.preset));
    cfg.device = a.device;
    cfg.planner_masks = a.planner_masks.parse().map_err(|e: String| anyhow::anyhow!(e))?;
    let run = gazenav_train::train(&cfg, a.resume, &mut Bar::default())?;
    eprintln!("trained {} into {}", model.name(), run.path.display());
    Ok(())
}

/// Runs `gazenav eval`.
pub fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let mode: EvalMode = a.mode.parse().map_err(|e: String| anyhow::anyhow!(e))?;
    let masks: MaskSource = a.masks.parse().map_err(|e: String| anyhow::anyhow!(e))?;
    let r = evaluate_with(&a.run, &a.data, mode, masks)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.3}"));
        println!("{} ({:?}, {} samples)", r.model, r.mode, r.samples);
        println!("ADE {:.3} m  FDE {:.3} m  Fréchet {:.3} m  cos {:.3}", r.ade, r.fde, r.frechet, r.cos_sim);
        for (k, v) in &r.ade_by_scenario {
            println!("  ADE {k}: {}", opt(*v));
        }
        println!("gaze MAE {} px  saliency F1 {}", opt(r.gaze_mae_px), opt(r.saliency_f1));
    }
    Ok(())
}
