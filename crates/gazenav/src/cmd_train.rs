//! `gazenav train` and `gazenav eval`: Gaze2Nav and the ViNT baseline on a GazeNav dataset. The
//! work is done by `gazenav_train::{train, evaluate}`; this module parses arguments and prints.
//!
//! `eval --json` prints `{"model", "mode", "masks", "horizon_s", "ade", "fde", "frechet",
//! "cos_sim", "ade_by_scenario": {"following", "overtaking", "crossing"}, "gaze_mae_px",
//! "gaze_mae_norm", "saliency_f1", "samples", "paper_units": {"ade_mse", "fde", "frechet",
//! "cos_sim", "gaze_mae_px", "saliency_f1"}}` (null where a field does not apply, e.g. gaze for
//! ViNT).

use anyhow::Context;
use clap::{Args, ValueEnum};
use gazenav_engine::Bar;
use gazenav_train::eval::{evaluate_with, MaskSource};
use gazenav_train::PlannerMasks;
use gazenav_train::{EvalMode, TrainConfig};
use std::path::PathBuf;

/// Model to train: a model kind of the paper's tables (`gazenav_train::experiment::row_spec`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Gaze Predictor + Semantic Saliency Matching + Motion Planner.
    Gaze2nav,
    /// ViNT baseline in the planner's token layout (the planner without its mask stream).
    Vint,
    /// ViNT with one pooled token per frame (visualnav-transformer's layout).
    #[value(name = "vint_pooled", alias = "vint-pooled")]
    VintPooled,
    /// ViNT trained with coverage-based gaze loss (Saran et al. 2021).
    #[value(name = "vint_cgl")]
    VintCgl,
    /// ViNT on foveated frames (recorded gaze in training; its own Gaze Predictor in deployment).
    #[value(name = "vint_foveated")]
    VintFoveated,
    /// GNM: MobileNetV2 over the stacked context frames.
    Gnm,
    /// GNM with coverage-based gaze loss on a 1×1-conv attention head.
    #[value(name = "gnm_cgl")]
    GnmCgl,
    /// GNM on foveated frames.
    #[value(name = "gnm_foveated")]
    GnmFoveated,
    /// Ablation "w/o Gaze": the planner sees every tracked pedestrian's mask.
    #[value(name = "wo_gaze")]
    WoGaze,
    /// Ablation "w/o Semantic": the planner's second stream is the gaze heatmap.
    #[value(name = "wo_semantic")]
    WoSemantic,
    /// Ablation "w/o GazeReg": β = 0.
    #[value(name = "wo_gazereg")]
    WoGazereg,
    /// Ablation "w/o MotionReg": α = 0.
    #[value(name = "wo_motionreg")]
    WoMotionreg,
    /// SalientMaskPred: a per-pedestrian salient scorer instead of the gaze route.
    #[value(name = "salient_mask_pred")]
    SalientMaskPred,
}

impl ModelArg {
    /// The row name (`gazenav_train::experiment::ROW_NAMES`).
    fn row(self) -> &'static str {
        match self {
            ModelArg::Gaze2nav => "gaze2nav",
            ModelArg::Vint => "vint",
            ModelArg::VintPooled => "vint_pooled",
            ModelArg::VintCgl => "vint_cgl",
            ModelArg::VintFoveated => "vint_foveated",
            ModelArg::Gnm => "gnm",
            ModelArg::GnmCgl => "gnm_cgl",
            ModelArg::GnmFoveated => "gnm_foveated",
            ModelArg::WoGaze => "wo_gaze",
            ModelArg::WoSemantic => "wo_semantic",
            ModelArg::WoGazereg => "wo_gazereg",
            ModelArg::WoMotionreg => "wo_motionreg",
            ModelArg::SalientMaskPred => "salient_mask_pred",
        }
    }
}

/// Masks the Gaze2Nav planner trains on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlannerMasksArg {
    /// Semantic Saliency Matching of the recorded gaze (the method).
    Recorded,
    /// Control: each step gets the masks of the same recording half its length away.
    Shuffled,
    /// Control ("w/o Gaze"): every tracked pedestrian's mask.
    AllPedestrians,
}

/// Planner masks at evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MasksArg {
    /// From predicted gaze (deployment protocol).
    Predicted,
    /// From recorded gaze (the paper protocol).
    Recorded,
    /// The shuffled control's.
    Shuffled,
    /// Every tracked pedestrian's.
    AllPedestrians,
    /// All-zero (diagnostic).
    Empty,
}

/// Evaluation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// The Gaze Predictor's history is the recorded gaze.
    TeacherForced,
    /// Its history is its own past predictions (no human gaze at test time).
    Deployment,
}

/// Arguments of `gazenav train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// A whole training configuration (JSON, as the run's `config.json`); every other option
    /// but `--resume` is then ignored.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Model.
    #[arg(long, value_enum, required_unless_present = "config")]
    pub model: Option<ModelArg>,
    /// Dataset folder.
    #[arg(long, required_unless_present = "config")]
    pub data: Option<PathBuf>,
    /// Run folder (config, split, checkpoints, weights).
    #[arg(long, required_unless_present = "config")]
    pub out: Option<PathBuf>,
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
    /// Masks the Gaze2Nav planner trains on.
    #[arg(long, value_enum, default_value_t = PlannerMasksArg::Recorded)]
    pub planner_masks: PlannerMasksArg,
    /// CGL's weight w in (1−w)·MSE + w·KL(G ‖ A) (the `*_cgl` models).
    #[arg(long, default_value_t = gazenav_train::config::DEFAULT_CGL_WEIGHT)]
    pub cgl_weight: f64,
    /// Foveated models: σ of the sharp region around the gaze point, degrees.
    #[arg(long, default_value_t = gazenav_train::preprocess::FOVEA_SIGMA_DEG)]
    pub fovea_sigma_deg: f64,
    /// 5 Hz steps between the k waypoints (3: the paper's t + 0.6 s, t + 1.2 s; 1: 0.4 s; 5: 2 s).
    #[arg(long, default_value_t = gazenav_data::samples::PAPER_WAYPOINT_SPACING)]
    pub waypoint_spacing: usize,
    /// 5 Hz steps between context frames.
    #[arg(long, default_value_t = 1)]
    pub context_spacing: usize,
    /// Which salient set the planner's context masks show: each frame's own (`per-step`) or
    /// frame t's in every context frame (`current-set`, the authors'; ≈ 2.6× slower planner).
    #[arg(long, value_enum, default_value_t = ContextMasksArg::PerStep)]
    pub context_masks: ContextMasksArg,
}

/// `--context-masks`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ContextMasksArg {
    /// Each context frame shows its own salient set.
    PerStep,
    /// Every context frame shows frame t's salient set (the authors').
    CurrentSet,
}

impl ContextMasksArg {
    /// The library's value.
    pub fn value(self) -> gazenav_train::dataset::ContextMasks {
        match self {
            ContextMasksArg::PerStep => gazenav_train::dataset::ContextMasks::PerStep,
            ContextMasksArg::CurrentSet => gazenav_train::dataset::ContextMasks::CurrentSet,
        }
    }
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
    /// Gaze history of the predictor.
    #[arg(long, value_enum, default_value_t = ModeArg::Deployment)]
    pub mode: ModeArg,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Planner masks (default: from predicted gaze; a control run's own masks).
    #[arg(long, value_enum)]
    pub masks: Option<MasksArg>,
}

/// The configuration `gazenav train` runs: `--config FILE`, or the options.
pub fn train_config(a: &TrainArgs) -> anyhow::Result<TrainConfig> {
    if let Some(path) = &a.config {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        return serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a training configuration", path.display()));
    }
    let row = gazenav_train::experiment::row_spec(a.model.expect("clap requires --model").row())
        .expect("every --model is a row");
    let a = a.clone();
    let mut cfg = TrainConfig::new(
        row.model,
        a.data.expect("clap requires --data"),
        a.out.expect("clap requires --out"),
    );
    cfg.preset = a.preset;
    cfg.epochs = a.epochs;
    cfg.seed = a.seed;
    cfg.alpha = a.alpha;
    cfg.beta = a.beta;
    cfg.batch_size = a.batch_size;
    cfg.max_batches = a.max_batches;
    cfg.lr =
        a.lr.unwrap_or_else(|| gazenav_train::config::preset_lr(&cfg.preset));
    cfg.device = a.device;
    cfg.cgl_weight = a.cgl_weight;
    cfg.fovea_sigma_deg = a.fovea_sigma_deg;
    // The row's own settings (a row that fixes α or β wins over the options), with this
    // command's epochs per phase.
    row.apply(&mut cfg, a.epochs);
    cfg.epochs = a.epochs;
    cfg.gaze_epochs = None;
    match a.planner_masks {
        PlannerMasksArg::Recorded => {}
        PlannerMasksArg::Shuffled => cfg.planner_masks = PlannerMasks::Shuffled,
        PlannerMasksArg::AllPedestrians => cfg.planner_masks = PlannerMasks::AllPedestrians,
    }
    anyhow::ensure!(
        a.waypoint_spacing >= 1 && a.context_spacing >= 1,
        "--waypoint-spacing and --context-spacing must be at least 1"
    );
    cfg.waypoint_spacing = a.waypoint_spacing;
    cfg.context_spacing = a.context_spacing;
    cfg.context_masks = a.context_masks.value();
    Ok(cfg)
}

/// Runs `gazenav train`.
pub fn train(a: TrainArgs) -> anyhow::Result<()> {
    let cfg = train_config(&a)?;
    let run = gazenav_train::train(&cfg, a.resume, &mut Bar::default())?;
    eprintln!("trained {} into {}", cfg.model.name(), run.path.display());
    Ok(())
}

/// Runs `gazenav eval`.
pub fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let mode = match a.mode {
        ModeArg::TeacherForced => EvalMode::TeacherForced,
        ModeArg::Deployment => EvalMode::Deployment,
    };
    let masks = match a.masks {
        None => match gazenav_train::RunDir::open(&a.run)?.config.planner_masks {
            PlannerMasks::Recorded | PlannerMasks::GazeHeatmap => MaskSource::Predicted,
            m => MaskSource::of_training(m),
        },
        Some(MasksArg::Predicted) => MaskSource::Predicted,
        Some(MasksArg::Recorded) => MaskSource::Recorded,
        Some(MasksArg::Shuffled) => MaskSource::Shuffled,
        Some(MasksArg::AllPedestrians) => MaskSource::AllPedestrians,
        Some(MasksArg::Empty) => MaskSource::Empty,
    };
    let r = evaluate_with(&a.run, &a.data, mode, masks)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.3}"));
        println!(
            "{} ({:?}, masks {}, horizon {:.1} s, {} samples)",
            r.model, r.mode, r.masks, r.horizon_s, r.samples
        );
        println!(
            "ADE {:.3} m  FDE {:.3} m  Fréchet {:.3} m  cos {:.3}",
            r.ade, r.fde, r.frechet, r.cos_sim
        );
        for (k, v) in &r.ade_by_scenario {
            println!("  ADE {k}: {}", opt(*v));
        }
        println!(
            "gaze MAE {} px  saliency F1 {}",
            opt(r.gaze_mae_px),
            opt(r.saliency_f1)
        );
        let u = &r.paper_units;
        println!("paper units: \"ADE\" (MSE) {:.4} m²  FDE {:.3} m  Fréchet {:.3} m  cos {:.3}  gaze MAE {} px@160×128  set F1 {}", u.ade_mse, u.fde, u.frechet, u.cos_sim, opt(u.gaze_mae_px), opt(u.saliency_f1));
    }
    Ok(())
}
