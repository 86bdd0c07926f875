//! The CI fuzz smoke run (issue 18, item 2; `docs/fuzzing.md`): every target's seeds (cut from
//! the shared real data), then a few thousand deterministic mutations of them, then every
//! regression input in `crates/fuzz/regressions/`. No input may panic, take longer than
//! [`SLOW`], or allocate more than [`ALLOC_LIMIT`]; every refusal must name a file of the input.
//!
//! One `#[test]` runs the targets one after another so that the allocation limit measures one
//! input at a time.

use cap::Cap;
use gazenav_fuzz::{mutate::Mutator, scratch::Scratch, seeds, targets};
use std::alloc::System;
use std::time::{Duration, Instant};

/// Past this the allocator refuses and the process aborts: a hostile length or count field must
/// not be able to make a parser allocate gigabytes. The seeds and their mutations are at most
/// 64 KiB; a parser needs a few MB for them (a 1600×1200 mask decodes to 1.9 MB).
const ALLOC_LIMIT: usize = 512 << 20;

#[global_allocator]
static ALLOC: Cap<System> = Cap::new(System, ALLOC_LIMIT);

/// Mutated inputs per target.
const MUTATIONS: usize = 1500;

/// The slowest one input may be (a hang in a smoke run would otherwise look like slowness).
const SLOW: Duration = Duration::from_secs(2);

/// Runs one input; whether the parser accepted it.
fn run_one(t: &targets::Target, s: &mut Scratch, input: &[u8], what: &str) -> bool {
    let start = Instant::now();
    let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (t.run)(s, input)));
    let took = start.elapsed();
    let accepted = matches!(out, Ok(Ok(())));
    let save = || {
        let p = std::env::temp_dir().join(format!("gazenav-fuzz-failure-{}.bin", t.name));
        std::fs::write(&p, input).unwrap();
        p
    };
    match out {
        Err(_) => panic!(
            "{}: {what} panicked; input saved to {}",
            t.name,
            save().display()
        ),
        Ok(Err(msg)) => {
            let root = s.root().display().to_string();
            assert!(
                msg.contains(&root),
                "{}: {what}: the error does not name the file: {msg:?} (input {})",
                t.name,
                save().display()
            );
            assert!(
                !msg.contains('\n'),
                "{}: {what}: a refusal is one line: {msg:?} (input {})",
                t.name,
                save().display()
            );
        }
        Ok(Ok(())) => {}
    }
    assert!(
        took < SLOW,
        "{}: {what} took {took:?}; input saved to {}",
        t.name,
        save().display()
    );
    accepted
}

fn regressions(name: &str) -> Vec<(String, Vec<u8>)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("regressions")
        .join(name);
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn fuzz_smoke_every_parser() {
    let data = gazenav_testkit::shared_data!("");
    let start = Instant::now();
    for (k, t) in targets::TARGETS.iter().enumerate() {
        let t0 = Instant::now();
        let mut s = Scratch::new(t.name);
        let seeds = seeds::for_target(t.name, &data);
        assert!(!seeds.is_empty());
        for (i, seed) in seeds.iter().enumerate() {
            // A seed is a valid input: mutations start from what the parser accepts.
            assert!(
                run_one(t, &mut s, seed, &format!("seed {i}")),
                "{}: seed {i} refused: {:?}",
                t.name,
                (t.run)(&mut s, seed)
            );
        }
        let mut m = Mutator::new(0x5eed_0000 + k as u64);
        let mut ok = 0;
        for i in 0..MUTATIONS {
            let base = &seeds[i % seeds.len()];
            let other = &seeds[(i / seeds.len()) % seeds.len()];
            let input = m.mutate(base, other);
            ok += usize::from(run_one(t, &mut s, &input, &format!("mutation {i}")));
        }
        let regs = regressions(t.name);
        for (name, input) in &regs {
            run_one(t, &mut s, input, &format!("regression {name}"));
        }
        eprintln!(
            "{}: {} seeds, {MUTATIONS} mutations ({ok} accepted), {} regressions in {:.1?}",
            t.name,
            seeds.len(),
            regs.len(),
            t0.elapsed()
        );
    }
    eprintln!(
        "fuzz smoke run: {:.1?}, peak allocation {} MiB",
        start.elapsed(),
        ALLOC.max_allocated() >> 20
    );
}
