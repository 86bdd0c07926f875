//! What a training records: the per-epoch log and the state a checkpoint stores besides weights
//! and optimiser state (shared by the loop, the checkpoints and the progress sinks).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One epoch's log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    /// Phase of the run (0 for single-phase models).
    pub phase: usize,
    /// Epoch within the phase (1-based).
    pub epoch: usize,
    /// Mean total loss over the epoch's batches.
    pub loss: f64,
    /// Mean of each named loss term.
    #[serde(default)]
    pub terms: BTreeMap<String, f64>,
    /// Validation metrics after the epoch (empty without validation).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub val: BTreeMap<String, f64>,
    /// Wall time of the epoch including validation, s.
    pub secs: f64,
}

/// What a checkpoint stores besides weights and optimiser state.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FitState {
    /// Phase of the run.
    pub phase: usize,
    /// Epochs completed in this phase.
    pub epoch: usize,
    /// Optimiser steps taken in this phase (the schedule's position).
    pub step: usize,
    /// The RNG state: the seed from which the (phase, epoch) streams are derived.
    pub rng_seed: u64,
    /// Per-epoch logs of this phase.
    pub history: Vec<EpochLog>,
    /// Lowest value of [`crate::Checkpoints::best_by`] so far and its epoch.
    #[serde(default)]
    pub best: Option<(f64, usize)>,
}
