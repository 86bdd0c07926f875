//! Why training, evaluation or the deployed pipeline failed. Every variant names what to look
//! at: the file, the recording and step, or the setting.

use crate::saliency::MaskError;
use std::path::PathBuf;

/// A failure of the train stage.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Reading a recording or writing a file (the data stage's error names the file and record).
    #[error(transparent)]
    Data(#[from] gazenav_data::DataError),
    /// The training engine (weights, optimiser state, checkpoints, non-finite losses).
    #[error(transparent)]
    Engine(#[from] gazenav_engine::EngineError),
    /// The device named in the configuration is unknown or not built.
    #[error(transparent)]
    Device(#[from] gazenav_models::device::DeviceError),
    /// An instance mask of a recording's step that cannot be used.
    #[error("{recording}: step {step}: {source}")]
    Mask {
        /// Recording id.
        recording: String,
        /// 5 Hz step of the recording (0-based).
        step: usize,
        /// What is wrong with the mask.
        #[source]
        source: MaskError,
    },
    /// An instance mask of a frame given to the deployed pipeline.
    #[error("frame {frame}: {source}")]
    FrameMask {
        /// Frames since the pipeline's last reset (0-based).
        frame: u64,
        /// What is wrong with the mask.
        #[source]
        source: MaskError,
    },
    /// A run-folder file (`config.json`, `split.json`) that cannot be read or parsed.
    #[error("{}: {msg}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// Nothing to train or evaluate on.
    #[error("no {what} in {}", path.display())]
    Empty {
        /// What is missing (`recordings`, `training samples`, `test samples`).
        what: &'static str,
        /// The dataset folder.
        path: PathBuf,
    },
    /// Settings or inputs that cannot be used together (the message says which and why).
    #[error("{0}")]
    Invalid(String),
}

impl TrainError {
    /// A [`TrainError::File`] error.
    pub fn file(path: impl Into<PathBuf>, msg: impl std::fmt::Display) -> Self {
        TrainError::File {
            path: path.into(),
            msg: msg.to_string(),
        }
    }
}

/// Result alias of the train stage.
pub type Result<T> = std::result::Result<T, TrainError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mask_error_names_the_recording_step_and_sizes() {
        let e = TrainError::Mask {
            recording: "following-sim-p01-01".into(),
            step: 37,
            source: MaskError::Size {
                width: 80,
                height: 60,
                camera_width: 160,
                camera_height: 120,
            },
        };
        assert_eq!(
            e.to_string(),
            "following-sim-p01-01: step 37: mask is 80×60, expected the camera's 160×120"
        );
        let e = TrainError::Empty {
            what: "test samples",
            path: "data/x".into(),
        };
        assert_eq!(e.to_string(), "no test samples in data/x");
    }
}
