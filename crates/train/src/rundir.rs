//! Where a run *lives*: the run folder (`config.json`, `split.json`, `model/*.bpk`, `log.json`,
//! `ckpt/`) and what evaluation and deployment read from it, without going through training.

use crate::batch::Window;
use crate::config::{Split, TrainConfig};
use crate::dataset::Data;
use crate::error::{Result, TrainError};
use burn::module::Module;
use burn::tensor::Device;
use gazenav_engine::EpochLog;
use gazenav_models::DeviceChoice;
use std::path::{Path, PathBuf};

/// A finished run folder.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// Its path.
    pub path: PathBuf,
    /// Its configuration.
    pub config: TrainConfig,
}

impl RunDir {
    /// Opens a run folder.
    pub fn open(path: &Path) -> Result<Self> {
        let config = read_json(&path.join("config.json"))?;
        Ok(RunDir {
            path: path.to_path_buf(),
            config,
        })
    }

    /// The split.
    pub fn split(&self) -> Result<Split> {
        read_json(&self.path.join("split.json"))
    }

    /// The per-epoch logs of every phase so far (`log.json`; empty when there is none yet).
    pub fn log(&self) -> Vec<EpochLog> {
        read_log(&self.path)
    }

    /// Path of a saved model.
    pub fn model_path(&self, name: &str) -> PathBuf {
        self.path.join("model").join(format!("{name}.bpk"))
    }
}

/// The device named `name` (`flex`, `cuda[:N]`, `wgpu`).
pub fn device_of(name: &str) -> Result<Device> {
    Ok(name
        .parse::<DeviceChoice>()
        .and_then(gazenav_models::DeviceChoice::device)?)
}

/// A JSON file of the run folder.
fn read_json<T: serde::de::DeserializeOwned>(p: &Path) -> Result<T> {
    let bytes = std::fs::read(p).map_err(|e| TrainError::file(p, e))?;
    serde_json::from_slice(&bytes).map_err(|e| TrainError::file(p, e))
}

/// Loads the run's device (plain, for inference).
pub fn inference_device(cfg: &TrainConfig) -> Result<Device> {
    device_of(&cfg.device)
}

/// Windows of every sample of the recordings in `ids`.
pub fn windows(data: &Data, ids: &[String]) -> Vec<Window> {
    let mut out = vec![];
    for (r, rec) in data.recs.iter().enumerate() {
        if ids.contains(&rec.id) {
            out.extend(rec.samples.iter().map(|s| Window {
                rec: r,
                step: s.step,
                future: Some(s.future.clone()),
            }));
        }
    }
    out
}

/// `log.json` of the run folder `out` (empty when absent or unreadable).
pub fn read_log(out: &Path) -> Vec<EpochLog> {
    std::fs::read(out.join("log.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default()
}

/// Loads a module of a run on `dev`.
pub fn load_module<M: Module>(run: &RunDir, name: &str, m: M) -> Result<M> {
    Ok(gazenav_engine::load_model(m, &run.model_path(name))?)
}
