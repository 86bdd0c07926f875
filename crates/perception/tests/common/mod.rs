//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// `shared/data/<rel>` (`GAZENAV_SHARED_DATA` honoured; see `gazenav_testkit`).
pub fn shared_data(rel: &str) -> PathBuf {
    gazenav_testkit::shared_data!(rel)
}

/// A path inside this crate's `tests/data`.
pub fn test_data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
        .join(name)
}
