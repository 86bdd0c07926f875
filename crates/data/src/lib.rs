//! gazenav data stage: the GazeNav recording model and format, synchronisation to a fixed rate,
//! training samples, and importers for Pupil Labs Neon, position logs and COCO instance masks.
//!
//! Every error names the file and the record or line it concerns ([`DataError`]).

pub mod actions;
pub mod atomic;
pub mod camera;
pub mod checksum;
pub mod error;
pub mod format;
pub mod import;
pub mod imu;
pub mod keypoints;
pub mod rle;
pub mod samples;
pub mod stats;
pub mod summary;
pub mod sync;
pub mod time;
pub mod types;
pub mod video;

pub use actions::Action;
pub use atomic::{
    sweep_temporaries, write_atomic, write_atomic_to_path, write_atomic_with, write_dir_atomic,
};
pub use camera::Camera;
pub use error::{DataError, Result, UnknownName};
pub use format::{open_dataset, Recording, RecordingWriter};
pub use keypoints::Pose;
pub use rle::Rle;
pub use stats::MeanSd;
pub use types::*;
