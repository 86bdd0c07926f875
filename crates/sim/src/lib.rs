//! gazenav sim stage.
