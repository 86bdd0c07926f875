//! gazenav models stage.
