//! Test support for gazenav's crates — a dev-dependency only, so nothing here reaches a
//! library's public API or the binary.
//!
//! Tests, benchmarks and examples read the project's shared real data (`../shared/data`: ETH/UCY,
//! MOT15, the Neon recordings) by relative path and never copy it. [`shared_data!`] finds it
//! from the calling crate's folder; `GAZENAV_SHARED_DATA` (the `data` folder itself) overrides
//! the search, e.g. for a checkout that does not sit beside `shared/`.

#![warn(missing_docs)]

use std::path::{Path, PathBuf};

/// The environment variable that points at the shared `data` folder.
pub const SHARED_DATA_ENV: &str = "GAZENAV_SHARED_DATA";

/// `shared/data/REL`: `$GAZENAV_SHARED_DATA/REL` when that variable is set, else the first
/// `ANCESTOR/shared/data/REL` above `start` that exists — also through the resolved path, for a
/// crate reached via a symbolic link. `None` if it is not found.
pub fn find_shared_data(start: &Path, rel: &str) -> Option<PathBuf> {
    if let Some(root) = std::env::var_os(SHARED_DATA_ENV) {
        let p = PathBuf::from(root).join(rel);
        return p.exists().then_some(p);
    }
    let search = |s: &Path| {
        s.ancestors()
            .map(|a| a.join("shared").join("data").join(rel))
            .find(|p| p.exists())
    };
    search(start).or_else(|| start.canonicalize().ok().and_then(|c| search(&c)))
}

/// [`find_shared_data`] from `start`, panicking with a message that says where it looked and how
/// to point the tests at the data. A missing folder fails the test: it never passes silently.
pub fn shared_data_from(start: &str, rel: &str) -> PathBuf {
    find_shared_data(Path::new(start), rel).unwrap_or_else(|| {
        match std::env::var_os(SHARED_DATA_ENV) {
            Some(root) => panic!(
                "{SHARED_DATA_ENV} is set to {} but {rel} is not in it",
                Path::new(&root).display()
            ),
            None => panic!(
            "shared/data/{rel} not found above {start} (check out the repository beside shared/, \
             or set {SHARED_DATA_ENV} to the shared data folder)"
        ),
        }
    })
}

/// `shared/data/REL` found from the calling crate's folder (see [`shared_data_from`]).
#[macro_export]
macro_rules! shared_data {
    ($rel:expr) => {
        $crate::shared_data_from(env!("CARGO_MANIFEST_DIR"), $rel)
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The search walks up from the start folder; the variable, when set, wins. (One test, so the
    /// process-wide variable is not raced by another test of this crate.)
    #[test]
    fn finds_upwards_and_honours_the_variable() {
        let d = std::env::temp_dir().join(format!("gazenav-testkit-{}", std::process::id()));
        let deep = d.join("repo").join("crates").join("x");
        std::fs::create_dir_all(&deep).unwrap();
        std::fs::create_dir_all(d.join("shared").join("data").join("ethucy")).unwrap();
        std::env::remove_var(SHARED_DATA_ENV);
        assert_eq!(
            find_shared_data(&deep, "ethucy"),
            Some(d.join("shared").join("data").join("ethucy"))
        );
        assert_eq!(find_shared_data(&deep, "absent"), None);
        let other = d.join("elsewhere");
        std::fs::create_dir_all(other.join("ethucy")).unwrap();
        std::env::set_var(SHARED_DATA_ENV, &other);
        assert_eq!(
            find_shared_data(&deep, "ethucy"),
            Some(other.join("ethucy"))
        );
        std::env::remove_var(SHARED_DATA_ENV);
        let _ = std::fs::remove_dir_all(&d);
    }
}
