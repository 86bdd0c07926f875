//! One AFL++ binary for every target: `fuzz_target NAME` runs target NAME of
//! `gazenav_fuzz::targets` on each input AFL gives it (persistent mode), and
//! `fuzz_target NAME --corpus DIR` writes the target's seeds (cut from the shared data) to DIR.

use cap::Cap;
use std::alloc::System;

/// As in the smoke run (crates/fuzz/tests/smoke.rs): a hostile length or count field must not
/// allocate past this.
#[global_allocator]
static ALLOC: Cap<System> = Cap::new(System, 512 << 20);

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args
        .get(1)
        .expect("usage: fuzz_target NAME [--corpus DIR SHARED_DATA]");
    let target =
        gazenav_fuzz::targets::by_name(name).unwrap_or_else(|| panic!("unknown target {name}"));
    if args.get(2).map(String::as_str) == Some("--corpus") {
        let dir = std::path::PathBuf::from(&args[3]);
        let data = std::path::PathBuf::from(&args[4]);
        std::fs::create_dir_all(&dir).unwrap();
        for (i, seed) in gazenav_fuzz::seeds::for_target(name, &data)
            .iter()
            .enumerate()
        {
            std::fs::write(dir.join(format!("seed{i}")), seed).unwrap();
        }
        return;
    }
    let mut scratch = gazenav_fuzz::scratch::Scratch::new(name);
    afl::fuzz!(|data: &[u8]| {
        let _ = (target.run)(&mut scratch, data);
    });
}
