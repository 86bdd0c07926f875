//! gazenav's gaze-modulated-dropout study (Liu, Chen, Liu & Shi, "Using Eye Gaze to Enhance
//! Generalization of Imitation Networks to Unseen Environments", IEEE TNNLS 2020), on the
//! simulated walker: a PilotNet steering policy per command branch whose dropout after conv1 and
//! conv2 keeps activations where the person looked (Eq. 1), against no gaze, uniform dropout,
//! gaze as an input and a centre-blob control, with real (recorded) or estimated (Pix2Pix)
//! gaze maps.
//!
//! - [`set`]: the tuples (crop, gaze map, action) as bytes, and the input normalisation;
//! - [`variant`]: the Table II policies and their inputs and keep probabilities;
//! - [`gaze_net`]: the Pix2Pix gaze network's training task and its estimated maps;
//! - [`gradcam`]: Grad-CAM on conv2 (Fig. 7) and the CAM mass on pedestrians;
//! - [`live`]: a trained policy deployed on rendered frames, with live gaze estimation;
//! - [`policy`]: the branched PilotNet, its training task for the engine, MAE;
//! - [`build`]: tuples from simulated environment recordings (crops, centred GT maps, labels);
//! - [`study`], [`store`]: the resumable study (Tables I, II, IV) and its files;
//! - [`uncertainty`]: MC-dropout variance (Eqs. 2–3) and the KP-scaling check.

#![warn(missing_docs)]

pub mod build;
pub mod gaze_net;
pub mod gradcam;
pub mod live;
pub mod policy;
pub mod set;
pub mod store;
pub mod study;
pub mod uncertainty;
pub mod variant;

pub use policy::{mae_deg, predict, BranchedPilot, PilotLoss, PilotTask};
pub use set::{Normalisation, Split, TupleMeta, TupleSet};
pub use study::{run_study, Study, StudyConfig, StudyProgress};
pub use variant::{GazeSource, ModelKind, Variant};

#[cfg(test)]
mod tests;
