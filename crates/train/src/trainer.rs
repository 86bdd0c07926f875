//! Gaze2Nav's models on the training engine ([`gazenav_engine`]): a [`WindowTask`] says what a
//! model needs from a batch of sample windows and what its loss is; [`fit`] cuts the epochs into
//! batches ([`Batching`]) and hands them to [`gazenav_engine::fit`], which does the optimisation,
//! seeds, checkpoints and resume for every model of the workspace.
//!
//! # Batches
//! Consecutive samples share T of their T+1 frames. Each epoch cuts every recording's samples
//! into runs of `run_len` consecutive samples, shuffles the runs (seeded by the epoch's stream
//! seed) and fills batches of `batch_size` from them: a batch of 64 samples in runs of 8 needs
//! ≈ 8·(8+5) = 104 distinct frames instead of 384, and each is encoded once per batch.
//! `run_len = 1` is a fully shuffled order.

use crate::batch::{Batch, Window};
use crate::dataset::Data;
use burn::module::Module;
use burn::tensor::Device;
use gazenav_engine::{FitConfig, FitState, Loss, Progress};
use gazenav_models::losses::LossParts;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use crate::batch::Needs;

/// A Gaze2Nav-family model trained on sample windows, and its loss.
pub trait WindowTask {
    /// The model trained.
    type Model: Module;
    /// What the batches must carry.
    fn needs(&self) -> Needs;
    /// Forward pass and loss on a batch.
    fn loss(&self, model: &Self::Model, batch: &Batch) -> LossParts;
    /// A batch from windows (the task knows its gaze/mask sources).
    fn batch(&self, data: &Data, windows: &[Window], device: &Device) -> Batch;
}

/// How an epoch's windows are cut into batches (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Batching {
    /// Samples per batch (the paper's 64).
    pub batch_size: usize,
    /// Consecutive samples per shuffled run.
    pub run_len: usize,
}

/// The batches (window indices) of the epoch whose stream seed is `stream_seed`: runs of
/// `run_len` consecutive windows per recording, shuffled, cut into batches.
pub fn epoch_batches(train: &[Window], b: &Batching, stream_seed: u64) -> Vec<Vec<usize>> {
    let mut runs: Vec<Vec<usize>> = vec![];
    let mut cur: Vec<usize> = vec![];
    for (i, w) in train.iter().enumerate() {
        let brk = cur
            .last()
            .is_some_and(|&j: &usize| train[j].rec != w.rec || cur.len() >= b.run_len.max(1));
        if brk {
            runs.push(std::mem::take(&mut cur));
        }
        cur.push(i);
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(stream_seed);
    runs.shuffle(&mut rng);
    let flat: Vec<usize> = runs.into_iter().flatten().collect();
    flat.chunks(b.batch_size.max(1))
        .map(<[usize]>::to_vec)
        .collect()
}

/// A [`WindowTask`] over a dataset's training windows, as the engine sees it.
struct Epochs<'a, T> {
    task: &'a T,
    data: &'a Data,
    train: &'a [Window],
    batching: Batching,
}

impl<T: WindowTask> gazenav_engine::Task for Epochs<'_, T> {
    type Model = T::Model;
    type Plan = Vec<usize>;
    type Batch = Batch;

    fn plan(&self, stream_seed: u64) -> Vec<Vec<usize>> {
        epoch_batches(self.train, &self.batching, stream_seed)
    }

    fn batch(&self, plan: &Vec<usize>, device: &Device) -> Batch {
        let wins: Vec<Window> = plan.iter().map(|&i| self.train[i].clone()).collect();
        self.task.batch(self.data, &wins, device)
    }

    fn loss(&self, model: &T::Model, batch: &Batch) -> Loss {
        let parts = self.task.loss(model, batch);
        let mut terms = vec![("task", parts.task)];
        if let Some(kl) = parts.kl {
            terms.push(("kl", kl));
        }
        Loss {
            total: parts.total,
            terms,
        }
    }
}

/// Trains `model` on the windows `train` of `data` for one phase through the engine (see
/// [`gazenav_engine::fit`] for `cfg`, `phase`, `ckpt_dir`, `resume` and `device`).
#[allow(clippy::too_many_arguments)]
pub fn fit<T: WindowTask>(
    task: &T,
    model: T::Model,
    data: &Data,
    train: &[Window],
    cfg: &FitConfig,
    batching: Batching,
    phase: usize,
    label: &str,
    ckpt_dir: &Path,
    resume: bool,
    device: &Device,
    progress: &mut dyn Progress,
) -> Result<(T::Model, FitState), gazenav_engine::EngineError> {
    let epochs = Epochs {
        task,
        data,
        train,
        batching,
    };
    gazenav_engine::fit(
        &epochs, model, cfg, phase, label, ckpt_dir, resume, device, progress,
    )
}
