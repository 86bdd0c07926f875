//! gazenav train stage: what training and evaluation share.
//!
//! - [`metrics`]: ADE, FDE, discrete Fréchet distance, displacement cosine similarity, ADE per
//!   scenario, gaze MAE, micro-averaged saliency F1;
//! - [`saliency`]: Semantic Saliency Matching (predicted gaze + tracked masks → `M_t`);
//! - [`preprocess`]: frames, gaze heatmaps and instance masks at the model input (shared by
//!   training, evaluation and deployment); [`dataset`], [`batch`]: recordings in memory (frames
//!   decoded once, resized, cached) and batches that carry each distinct frame once;
//! - [`trainer`]: these models on the workspace's training engine ([`gazenav_engine`]):
//!   [`trainer::WindowTask`], batches of consecutive windows; [`tasks`]: ViNT, GNM, Motion
//!   Planner and Gaze Predictor tasks (and the CGL baselines);
//! - [`config`]: what a run is ([`TrainConfig`]); [`rundir`]: where it lives ([`RunDir`]);
//!   [`run`]: how it is trained (`train`: Gaze2Nav's alternating schedule, ViNT, GNM);
//! - [`eval`]: `evaluate` in teacher-forced and deployment modes, and [`deploy`]: the real-time
//!   pipeline — both read a run folder without going through training code;
//! - [`experiment`]: paired experiments over split seeds and their tables (the paper's rows
//!   and ablations); [`tune`]: the α/β grid search on a validation split of the training
//!   recordings.

#![warn(missing_docs)]

pub mod batch;
pub mod config;
pub mod dataset;
pub mod deploy;
pub mod error;
pub mod eval;
pub mod experiment;
pub mod metrics;
pub mod preprocess;
pub mod run;
pub mod rundir;
pub mod saliency;
pub mod tasks;
pub mod trainer;
pub mod tune;

pub use config::{GazeMethod, ModelKind, PlannerMasks, TrainConfig};
pub use error::TrainError;
pub use eval::{
    evaluate, gaze_references, mean_future_reference, EvalMode, EvalResult, GazeReferences,
    MeanFutureReference,
};
pub use run::train;
pub use rundir::RunDir;
pub use saliency::{Saliency, SaliencyMatcher, SaliencyParams};
