//! gazenav gaze stage: where do pedestrians look?
//!
//! * [`samples`]: reading gaze sample files and camera files, with errors naming file and line;
//! * [`angles`], [`velocity`], [`detect`](mod@detect): eye-movement events (I-VT, I-DT) on
//!   undistorted gaze directions, streaming; [`headmotion`]: optional scene-flow head-motion
//!   compensation;
//! * [`stats`]: Cohen's κ, Mann–Whitney U, summary statistics;
//! * [`view`], [`table1`], [`coupling`]: the GazeNav paper's Table 1 and Fig. 4 on any dataset;
//! * [`output`], [`report`]: atomic label/event files and the `gazenav analyze` report;
//! * [`saliency`]: gaze heatmaps, sliding-window gaze maps and the MIT saliency benchmark metrics;
//! * [`gtmap`]: ground-truth gaze maps over a cropped camera for gaze-modulated dropout.
//!
//! See `docs/gaze.md` for the definitions, defaults and measured figures.

pub mod angles;
pub mod coupling;
pub mod detect;
pub mod eval;
pub mod eventstats;
pub mod gtmap;
pub mod headmotion;
pub mod imu;
pub mod output;
pub mod report;
pub mod saliency;
pub mod samples;
pub mod stats;
pub mod table1;
pub mod velocity;
pub mod view;

pub use angles::{Angles, Projection};
pub use detect::{
    detect, detect_file, estimate_noise, estimate_noise_flow, label_samples, label_samples_head,
    Detector, EventBuilder, Label, Labelled, LarssonParams, LarssonScope, Method, Noise, Params,
    PursuitParams, RemodnavParams, Stimulus, Threshold,
};
pub use headmotion::SceneFlow;
pub use samples::{read_camera, Sample, SampleReader};
pub use view::RecordingView;
