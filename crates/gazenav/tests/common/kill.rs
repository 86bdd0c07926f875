//! Kill-anywhere checks: a job killed with SIGKILL at random moments and started again until it
//! finishes must leave the same outputs as a run that was never interrupted.
//!
//! "The same" is byte for byte, for every file the job leaves (hidden ones included: a killed
//! writer's temporaries must be cleaned up on resume), with three documented exceptions, all of
//! which measure the machine rather than the result (and the folders' own paths, which text files
//! such as a run's `config.json` name, are read as one): wall times in JSON (`secs`, `train_s`) are
//! compared as zero, the progress logs of child trainings (`*.log`) are not compared, and the
//! report line that states training times (`Training (side by side` in `report.md`) is not
//! compared. Every `SHA256SUMS` left behind must match its folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// JSON keys whose values are wall times.
const TIMING_KEYS: [&str; 2] = ["secs", "train_s"];

/// splitmix64: the kill moments of a test are fixed by its seed, so a failure can be replayed.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn run_to_end(args: &[String]) -> Duration {
    let t0 = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_gazenav"))
        .args(args)
        .output()
        .expect("run gazenav");
    assert!(
        o.status.success(),
        "gazenav {} failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr)
    );
    t0.elapsed()
}

/// Runs the job once uninterrupted into `base/straight`, then into `base/killed` with
/// `kills` SIGKILLs at seeded random moments within the uninterrupted run's wall time (each
/// start after the first with the resume arguments), then once more to the end; compares the
/// two folders. `args(out, resume)` gives the command line. Returns the kill moments (s).
pub fn kill_anywhere(
    base: &Path,
    args: &dyn Fn(&Path, bool) -> Vec<String>,
    kills: usize,
    seed: u64,
) -> Vec<f64> {
    let straight = base.join("straight");
    let killed = base.join("killed");
    let full = run_to_end(&args(&straight, false)).as_secs_f64();
    let mut rng = seed;
    let mut moments = vec![];
    for k in 0..kills {
        let at = full * (0.05 + 0.9 * splitmix(&mut rng));
        moments.push(at);
        let mut child = Command::new(env!("CARGO_BIN_EXE_gazenav"))
            .args(args(&killed, k > 0))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start gazenav");
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < at {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // `Child::kill` is SIGKILL on Unix: no clean-up, no destructors.
        let _ = child.kill();
        let _ = child.wait();
        // Children of the killed process notice within 200 ms that their parent is gone.
        std::thread::sleep(Duration::from_millis(500));
    }
    run_to_end(&args(&killed, kills > 0));
    compare_trees(&straight, &killed);
    moments
}

fn files(root: &Path) -> BTreeMap<PathBuf, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(root).unwrap().to_path_buf(), p);
            }
        }
    }
    out
}

fn zero_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m.iter_mut() {
                if TIMING_KEYS.contains(&k.as_str()) {
                    *x = 0.into();
                } else {
                    zero_timings(x);
                }
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(zero_timings),
        _ => {}
    }
}

/// `bytes` with the text of `root`'s path replaced by `<ROOT>` (unchanged when not UTF-8).
fn rooted(bytes: &[u8], root: &Path) -> Vec<u8> {
    match std::str::from_utf8(bytes) {
        Ok(t) => t.replace(root.to_str().unwrap(), "<ROOT>").into_bytes(),
        Err(_) => bytes.to_vec(),
    }
}

/// Asserts that two output folders are the same (see the module documentation).
pub fn compare_trees(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &BTreeMap<PathBuf, PathBuf>| f.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb), "the two runs left different files");
    for (rel, pa) in &fa {
        let pb = &fb[rel];
        let name = rel.file_name().unwrap().to_string_lossy().to_string();
        if name == "SHA256SUMS" {
            for dir in [pa.parent().unwrap(), pb.parent().unwrap()] {
                gazenav_data::checksum::verify_sums(dir)
                    .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
            }
            continue;
        }
        if name.ends_with(".log") {
            continue;
        }
        let (ba, bb) = (std::fs::read(pa).unwrap(), std::fs::read(pb).unwrap());
        if ba == bb {
            continue;
        }
        // Files that name their own output folder (a run's `config.json`) name two folders.
        let (ba, bb) = (rooted(&ba, a), rooted(&bb, b));
        if ba == bb {
            continue;
        }
        let same = if name.ends_with(".json") {
            let parse = |b: &[u8]| -> Option<serde_json::Value> {
                let mut v = serde_json::from_slice(b).ok()?;
                zero_timings(&mut v);
                Some(v)
            };
            parse(&ba).is_some() && parse(&ba) == parse(&bb)
        } else if name == "report.md" {
            let keep = |b: &[u8]| -> Vec<String> {
                String::from_utf8_lossy(b)
                    .lines()
                    .filter(|l| !l.starts_with("Training (side by side"))
                    .map(str::to_string)
                    .collect()
            };
            keep(&ba) == keep(&bb)
        } else {
            false
        };
        assert!(
            same,
            "{} differs between the uninterrupted and the killed-and-resumed run",
            rel.display()
        );
    }
}
