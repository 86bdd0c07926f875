//! gazenav's training engine, independent of any one model: every model of the workspace
//! (ViNT, Gaze2Nav's Motion Planner and Gaze Predictor, Social-LSTM, and the models to come)
//! trains through [`fit`].
//!
//! A model plugs in as a [`Task`]: it plans an epoch's batches from a seed, builds a batch, and
//! computes its loss (and, optionally, validation metrics). The engine owns everything else:
//!
//! - AdamW with PyTorch's defaults (ε = 1e-8, decoupled weight decay) — [`FitConfig`]; Adagrad
//!   and SGD(-Nesterov), and further parameter groups with their own optimiser — [`optimiser`];
//! - gradient clipping by the global L2 norm, as PyTorch's `clip_grad_norm_` — [`clip`];
//! - the learning-rate [`Schedule`] (warm-up + cosine, constant, step halving), also across
//!   several phases of one model ([`ScheduleSpan`]);
//! - seeds: one stream seed per (run seed, phase, epoch) for the device RNG and the batch plan,
//!   so a checkpoint's (seed, phase, epoch, step) *is* the RNG state — [`stream_seed`];
//! - a checkpoint folder per epoch, written atomically, with keep-last and keep-best strategies
//!   as burn-train's `checkpoint/strategy` ([`Checkpoints`]), and exact `--resume`;
//! - progress bars and per-epoch logs ([`Progress`], [`Bar`]).
//!
//! Why not burn-train's `Learner`: it owns the data loader (batches as `Dataset` items sent
//! through worker threads), which cannot express Gaze2Nav's batches of consecutive windows that
//! share their frames, and its checkpoint and RNG state do not make a resumed run equal an
//! uninterrupted one.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod clip;
pub mod error;
pub mod fit;
pub mod ids;
pub mod optimiser;
pub mod progress;
pub mod schedule;
pub mod state;

#[cfg(test)]
mod tests;

pub use checkpoint::{best_model, load_model, save_model, save_model_atomic, Checkpoints};
pub use clip::clip_grad_norm;
pub use error::EngineError;
pub use fit::{
    fit, init_seed, scalar, stream_seed, weights, EpochLog, FitConfig, FitState, Loss,
    ScheduleSpan, Task,
};
pub use ids::{canonical_param_ids, param_ids};
pub use optimiser::{GroupConfig, Optimiser};
pub use progress::{Bar, Progress, Quiet};
pub use schedule::{Schedule, WarmupCosine};
