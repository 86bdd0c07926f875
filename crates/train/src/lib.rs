//! gazenav train stage.
