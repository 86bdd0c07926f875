//! gazenav gaze stage.
