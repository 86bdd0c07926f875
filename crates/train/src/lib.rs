//! gazenav train stage: what training and evaluation share.
//!
//! - [`metrics`]: ADE, FDE, discrete Fréchet distance, displacement cosine similarity, ADE per
//!   scenario, gaze MAE, micro-averaged saliency F1;
//! - [`clip`]: gradient clipping by the global norm (PyTorch's `clip_grad_norm_`);
//! - [`schedule`]: warm-up + cosine learning-rate schedule;
//! - [`saliency`]: Semantic Saliency Matching (predicted gaze + tracked masks → `M_t`).

#![warn(missing_docs)]

pub mod clip;
pub mod metrics;
pub mod saliency;
pub mod schedule;

pub use clip::clip_grad_norm;
pub use saliency::{Saliency, SaliencyMatcher, DEFAULT_TAU};
pub use schedule::WarmupCosine;
