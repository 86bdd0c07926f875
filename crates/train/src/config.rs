//! What a run *is*: the model, data, preset, schedule and protocol settings saved as a run
//! folder's `config.json` ([`TrainConfig`]), and the train/test [`Split`].

use crate::dataset::{ContextMasks, LoadConfig};
use crate::saliency::SaliencyParams;
use crate::trainer::Batching;
use gazenav_data::samples::{SampleConfig, PAPER_WAYPOINT_SPACING};
use gazenav_engine::FitConfig;
use gazenav_models::ModelPreset;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Which model a run trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Gaze Predictor + Semantic Saliency Matching + Motion Planner.
    Gaze2nav,
    /// The ViNT baseline in the planner's token layout: the Motion Planner without its mask
    /// stream (per-frame global tokens, the current frame's patch tokens, readout, the same
    /// Transformer and decoder), so Gaze2Nav − ViNT measures the saliency stream alone.
    Vint,
    /// ViNT with one pooled token per frame (visualnav-transformer's `vint.py`; gazenav's ViNT
    /// before the shared layout).
    VintPooled,
    /// The GNM baseline: MobileNetV2 over the context frames stacked along channels
    /// ([`gazenav_models::Gnm`]).
    Gnm,
    /// The paper's SalientMaskPred: a per-pedestrian salient scorer
    /// ([`gazenav_models::SalientMaskPredictor`]) instead of Gaze Predictor + Semantic Saliency
    /// Matching, feeding the Motion Planner its predicted set (no gaze at test time; the planner
    /// trains as Gaze2Nav's on recorded-gaze masks, with β = 0: there is no `A_gaze`).
    SalientMaskPred,
}

impl ModelKind {
    /// Name as on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Gaze2nav => "gaze2nav",
            ModelKind::Vint => "vint",
            ModelKind::VintPooled => "vint_pooled",
            ModelKind::Gnm => "gnm",
            ModelKind::SalientMaskPred => "salient_mask_pred",
        }
    }

    /// Whether the model is Gaze2Nav's planner with a salient-set route (Gaze2Nav itself or
    /// SalientMaskPred): trained in phases, its planner on saliency masks.
    pub fn has_planner_phases(self) -> bool {
        matches!(self, ModelKind::Gaze2nav | ModelKind::SalientMaskPred)
    }

    /// The weights file a finished run of this model has last (`model/<name>.bpk`).
    pub fn final_weights(self) -> &'static str {
        match self {
            ModelKind::Gaze2nav | ModelKind::SalientMaskPred => "planner",
            ModelKind::Vint | ModelKind::VintPooled => "vint",
            ModelKind::Gnm => "gnm",
        }
    }
}

/// How a baseline (ViNT or GNM) uses recorded gaze (`--gaze-method`): the paper's two
/// gaze-integration methods.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GazeMethod {
    /// No gaze.
    #[default]
    None,
    /// Coverage-based gaze loss (Saran et al. 2021): `(1−w)·MSE + w·KL(G ‖ A)`, `G` the recorded
    /// gaze map of the current frame pooled to the model's attention grid, `A` its spatial
    /// attention (see `docs/models.md`, "Gaze-integration baselines"). Training only: at test the
    /// model sees no gaze.
    Cgl,
    /// Foveated input (after Zhang et al. 2020): every frame blurred away from its gaze point
    /// ([`crate::preprocess::foveate`]); recorded gaze in training and in the paper protocol,
    /// the run's own Gaze Predictor (trained with α = 0) in deployment.
    Foveated,
}

impl GazeMethod {
    /// Name as on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            GazeMethod::None => "none",
            GazeMethod::Cgl => "cgl",
            GazeMethod::Foveated => "foveated",
        }
    }
}

impl std::str::FromStr for GazeMethod {
    type Err = gazenav_data::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(GazeMethod::None),
            "cgl" => Ok(GazeMethod::Cgl),
            "foveated" => Ok(GazeMethod::Foveated),
            _ => Err(gazenav_data::UnknownName::new(
                "gaze method",
                s,
                "none, cgl, foveated",
            )),
        }
    }
}

/// What the Motion Planner trains on (`--planner-masks`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerMasks {
    /// Semantic Saliency Matching of the recorded gaze (the method).
    #[default]
    Recorded,
    /// The ablation "saliency without information": each step gets the recorded-gaze mask of
    /// the same recording half its length away — the same scenes, mask statistics,
    /// architecture, schedule and β term, but nothing about this moment. (All-empty masks
    /// cannot be trained on: a constant input gives the mask encoder's BatchNorm a zero variance
    /// and an infinite gradient.)
    Shuffled,
    /// The paper's "w/o Gaze": the masks of **every** tracked pedestrian (the salient set is
    /// everyone visible) — the same stream and architecture, with no selection by gaze.
    AllPedestrians,
    /// The paper's "w/o Semantic": the gaze **heatmap** of each context step in the mask
    /// stream instead of Semantic Saliency Matching's masks (recorded gaze in training and the
    /// paper protocol, predicted gaze in deployment) — the same stream, architecture and β term.
    GazeHeatmap,
}

impl PlannerMasks {
    /// Name as on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            PlannerMasks::Recorded => "recorded",
            PlannerMasks::Shuffled => "shuffled",
            PlannerMasks::AllPedestrians => "all_pedestrians",
            PlannerMasks::GazeHeatmap => "gaze_heatmap",
        }
    }
}

impl std::str::FromStr for PlannerMasks {
    type Err = gazenav_data::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "recorded" => Ok(PlannerMasks::Recorded),
            "shuffled" => Ok(PlannerMasks::Shuffled),
            "all_pedestrians" | "all-pedestrians" => Ok(PlannerMasks::AllPedestrians),
            "gaze_heatmap" | "gaze-heatmap" => Ok(PlannerMasks::GazeHeatmap),
            _ => Err(gazenav_data::UnknownName::new(
                "planner masks",
                s,
                "recorded, shuffled, all_pedestrians, gaze_heatmap",
            )),
        }
    }
}

fn legacy_one() -> usize {
    1
}

fn legacy_window() -> u32 {
    1
}

fn legacy_context() -> ContextMasks {
    ContextMasks::PerStep
}

fn default_cgl_weight() -> f64 {
    DEFAULT_CGL_WEIGHT
}

fn default_fovea_sigma() -> f64 {
    crate::preprocess::FOVEA_SIGMA_DEG
}

fn default_blur_sigma() -> f64 {
    crate::preprocess::PERIPHERY_BLUR_SIGMA_DEG
}

/// CGL's default weight `w` in `(1−w)·MSE + w·KL`: the authors' 0.5 (`compute_aux_loss`).
pub const DEFAULT_CGL_WEIGHT: f64 = 0.5;

/// Everything a run needs (saved as `config.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Model to train.
    pub model: ModelKind,
    /// Dataset folder.
    pub data: PathBuf,
    /// Run folder.
    pub out: PathBuf,
    /// `tiny` or `paper`.
    pub preset: String,
    /// Epochs per phase.
    pub epochs: usize,
    /// Seed (split, initialisation, order, dropout).
    pub seed: u64,
    /// α of the Gaze Predictor's loss.
    pub alpha: f64,
    /// β of the Motion Planner's loss.
    pub beta: f64,
    /// Batch size (paper 64).
    pub batch_size: usize,
    /// Peak learning rate ([`preset_lr`]: the paper's 1e-4 for `paper`, 1e-3 for `tiny`).
    pub lr: f64,
    /// Consecutive samples per shuffled run (see [`crate::trainer`]).
    pub run_len: usize,
    /// Batches per epoch cap (quick runs, tests).
    pub max_batches: Option<usize>,
    /// Saliency memory τ, steps (the authors' 13: 2.8 s at 5 Hz). Read as `tau` from older runs.
    #[serde(alias = "tau")]
    pub memory_steps: u64,
    /// Side of the saliency hit window, px at 160 px width (the authors' 15). Missing in older
    /// runs: their exact-pixel test (1).
    #[serde(default = "legacy_window")]
    pub hit_window_px: u32,
    /// Steps between waypoints (the paper's 3: 0.6 s apart, horizon 1.2 s). Missing in older
    /// runs: 1 (0.4 s).
    #[serde(default = "legacy_one")]
    pub waypoint_spacing: usize,
    /// Steps between context frames (1).
    #[serde(default = "legacy_one")]
    pub context_spacing: usize,
    /// Which salient set the planner's context masks show (default: each frame's own; the
    /// authors': the current one). Missing in older runs: each frame's own.
    #[serde(default = "legacy_context")]
    pub context_masks: ContextMasks,
    /// Held-out fraction of recordings.
    pub test_fraction: f64,
    /// Device name (`flex`, `cuda[:N]`, `wgpu`).
    pub device: String,
    /// Masks the planner trains on (default: from recorded gaze).
    #[serde(default)]
    pub planner_masks: PlannerMasks,
    /// How a ViNT or GNM run uses recorded gaze (none, CGL, foveated).
    #[serde(default)]
    pub gaze_method: GazeMethod,
    /// CGL's weight `w` ([`DEFAULT_CGL_WEIGHT`]).
    #[serde(default = "default_cgl_weight")]
    pub cgl_weight: f64,
    /// Foveated input: σ of the sharp region around the gaze point, degrees of visual angle.
    #[serde(default = "default_fovea_sigma")]
    pub fovea_sigma_deg: f64,
    /// Foveated input: σ of the periphery's Gaussian blur, degrees of visual angle.
    #[serde(default = "default_blur_sigma")]
    pub blur_sigma_deg: f64,
    /// Epochs of a foveated run's Gaze Predictor (default: `epochs`); the experiment runner
    /// gives it Gaze2Nav's predictor budget.
    #[serde(default)]
    pub gaze_epochs: Option<usize>,
}

/// Default peak learning rate of a preset: the paper's 1e-4 for `paper`; 1e-3 for `tiny`.
///
/// Why `tiny` differs: the paper's rate is set for 200 epochs. In the demo's budget (4 epochs,
/// ≈ 130 AdamW steps, half of them warm-up) the tiny ViNT at 1e-4 ends no better than always
/// predicting the mean training future, and at 1e-3 well below it (measured in docs/train.md,
/// "Why the tiny preset's learning rate").
pub fn preset_lr(preset: &str) -> f64 {
    if preset == "tiny" {
        1e-3
    } else {
        1e-4
    }
}

impl TrainConfig {
    /// Defaults of the paper's optimisation (AdamW, batch 64, 80/20 split), α = β = 0.5 (the paper
    /// does not state its weights), the paper's horizon (waypoints 3 steps apart, 1.2 s) and the
    /// authors' saliency window and memory (15 px, τ = 13; each context frame its own mask), the
    /// tiny preset and its learning rate ([`preset_lr`]), 10 epochs. Set `lr` again after
    /// changing `preset`.
    pub fn new(model: ModelKind, data: impl Into<PathBuf>, out: impl Into<PathBuf>) -> Self {
        TrainConfig {
            model,
            data: data.into(),
            out: out.into(),
            preset: "tiny".into(),
            epochs: 10,
            seed: 0,
            alpha: 0.5,
            beta: 0.5,
            batch_size: 64,
            lr: preset_lr("tiny"),
            run_len: 8,
            max_batches: None,
            memory_steps: SaliencyParams::default().memory_steps,
            hit_window_px: SaliencyParams::default().hit_window_px,
            waypoint_spacing: PAPER_WAYPOINT_SPACING,
            context_spacing: 1,
            context_masks: ContextMasks::PerStep,
            test_fraction: 0.2,
            device: "flex".into(),
            planner_masks: PlannerMasks::Recorded,
            gaze_method: GazeMethod::None,
            cgl_weight: DEFAULT_CGL_WEIGHT,
            fovea_sigma_deg: crate::preprocess::FOVEA_SIGMA_DEG,
            blur_sigma_deg: crate::preprocess::PERIPHERY_BLUR_SIGMA_DEG,
            gaze_epochs: None,
        }
    }

    /// The model preset.
    pub fn model_preset(&self) -> crate::error::Result<ModelPreset> {
        ModelPreset::by_name(&self.preset).ok_or_else(|| {
            crate::error::TrainError::Invalid(format!(
                "unknown preset {:?} (tiny, paper)",
                self.preset
            ))
        })
    }

    /// Semantic Saliency Matching's parameters.
    pub fn saliency(&self) -> SaliencyParams {
        SaliencyParams {
            memory_steps: self.memory_steps,
            hit_window_px: self.hit_window_px,
        }
    }

    /// How the dataset is loaded for this run's model preset `p`.
    pub fn load_config(&self, p: &ModelPreset) -> LoadConfig {
        LoadConfig {
            input: p.input,
            samples: SampleConfig {
                past: p.past,
                future: p.future,
                stride: 1,
                require_gaze: false,
                waypoint_spacing: self.waypoint_spacing,
                context_spacing: self.context_spacing,
            },
            saliency: self.saliency(),
            context_masks: self.context_masks,
            gaze_maps: self.planner_masks == PlannerMasks::GazeHeatmap,
        }
    }

    /// The weights a finished run has (`model/<name>.bpk`).
    pub fn weights(&self) -> Vec<&'static str> {
        let mut w = vec![self.model.final_weights()];
        if self.has_gaze_predictor() {
            w.push("gaze");
        }
        if self.model == ModelKind::SalientMaskPred {
            w.push("salient");
        }
        w
    }

    /// Whether the run has a Gaze Predictor (`model/gaze.bpk`): Gaze2Nav, and foveated
    /// baselines (for deployment).
    pub fn has_gaze_predictor(&self) -> bool {
        self.model == ModelKind::Gaze2nav || self.gaze_method == GazeMethod::Foveated
    }

    /// The prediction horizon, s, at the dataset's 5 Hz steps (k · spacing / 5).
    pub fn horizon_s(&self, p: &ModelPreset) -> f64 {
        (p.future * self.waypoint_spacing) as f64
            / gazenav_data::sync::SyncConfig::default().rate_hz
    }

    /// The engine's optimisation settings for one phase of `epochs` epochs (AdamW with
    /// PyTorch's weight decay 0.01, global-norm clipping at the paper's 1.0, warm-up + cosine).
    pub fn fit_config(&self) -> FitConfig {
        FitConfig {
            seed: self.seed,
            max_batches: self.max_batches,
            ..FitConfig::new(self.epochs, self.lr)
        }
    }

    /// How epochs are cut into batches.
    pub fn batching(&self) -> Batching {
        Batching {
            batch_size: self.batch_size,
            run_len: self.run_len,
        }
    }

    /// Whether `other` (a saved config) describes the same training (for `--resume`): equal but
    /// for the data and run paths and the device.
    pub fn same_training(&self, other: &TrainConfig) -> bool {
        let strip = |c: &TrainConfig| TrainConfig {
            data: PathBuf::new(),
            out: PathBuf::new(),
            device: String::new(),
            ..c.clone()
        };
        strip(self) == strip(other)
    }
}

/// The train/test split of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Split {
    /// Training recordings.
    pub train: Vec<String>,
    /// Held-out recordings.
    pub test: Vec<String>,
}
