//! Fuzz harnesses for every parser a user can feed gazenav (issue 18, item 2; `docs/fuzzing.md`).
//!
//! Each function of [`targets`] takes arbitrary bytes, lays them out as the file or folder the
//! parser reads ([`scratch`]), and runs the parser; it must return (with `Ok` or a clean error)
//! and never panic, hang or allocate without bound. The same functions are driven by
//! coverage-guided AFL++ (the binaries in the repository's `fuzz/` folder, outside the workspace
//! so that `cargo test --workspace` needs no AFL) and by the CI smoke run (`tests/smoke.rs`),
//! which replays seed inputs cut from the shared real data ([`seeds`]) and a few thousand
//! deterministic mutations of them ([`mutate`]).

pub mod mutate;
pub mod scratch;
pub mod seeds;
pub mod targets;

/// The ETH/UCY parser, compiled from `gazenav-traj`'s own source file.
///
/// `gazenav-traj` depends on Burn; building it with AFL's instrumentation would add a 16-minute
/// (uninstrumented) Burn build to every fuzz build. `ethucy.rs` itself uses only `std`,
/// `thiserror` and `gazenav-data`, so the very file the project ships is compiled here again;
/// it cannot drift from the real parser because it is the same file.
#[allow(dead_code, clippy::all)]
#[path = "../../traj/src/ethucy.rs"]
pub mod ethucy;
