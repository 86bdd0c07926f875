//! gazenav viz stage.
