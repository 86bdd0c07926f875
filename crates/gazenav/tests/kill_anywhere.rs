//! Kill anywhere, resume exactly: every long job — `simulate`, `train`, `traj train`,
//! `experiment`, `demo` — killed with SIGKILL at seeded random moments (several per job) and
//! restarted until it finishes leaves the same outputs as an uninterrupted run
//! (`common::kill` says what "the same" allows: wall times, progress logs).

mod common;
use common::kill::kill_anywhere;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// A job's command line: `fixed`, then `--data DATA` when given, `--out OUT`, and `--resume` on
/// restarts of a job that takes it (`resume_flag`; the others resume by being run again).
fn cli(
    fixed: &[&str],
    data: Option<&Path>,
    out: &Path,
    resume_flag: bool,
    resume: bool,
) -> Vec<String> {
    let mut a: Vec<String> = fixed.iter().map(|x| (*x).to_string()).collect();
    if let Some(d) = data {
        a.extend(["--data".into(), s(d)]);
    }
    a.extend(["--out".into(), s(out)]);
    if resume_flag && resume {
        a.push("--resume".into());
    }
    a
}

/// A small simulated dataset shared by the tests of this file (made once, never killed).
fn dataset() -> &'static PathBuf {
    static DATA: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DATA
        .get_or_init(|| {
            let d = tempfile::tempdir().unwrap();
            let p = d.path().join("data");
            let o = common::gazenav(&[
                "simulate",
                "--scenario",
                "all",
                "--minutes",
                "0.6",
                "--chunk-s",
                "18",
                "--seed",
                "3",
                "--out",
                p.to_str().unwrap(),
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            (d, p)
        })
        .1
}

#[test]
fn simulate_killed_anywhere_resumes_exactly() {
    let d = tempfile::tempdir().unwrap();
    let args = |out: &Path, resume: bool| {
        let fixed = [
            "simulate",
            "--scenario",
            "all",
            "--minutes",
            "0.6",
            "--chunk-s",
            "12",
            "--seed",
            "5",
        ];
        cli(&fixed, None, out, false, resume)
    };
    let at = kill_anywhere(d.path(), &args, 4, 11);
    eprintln!("simulate killed at {at:.2?} s");
}

#[test]
fn train_killed_anywhere_resumes_exactly() {
    let d = tempfile::tempdir().unwrap();
    let data = dataset();
    let args = |out: &Path, resume: bool| {
        let fixed = [
            "train",
            "--model",
            "gaze2nav",
            "--epochs",
            "2",
            "--max-batches",
            "2",
        ];
        cli(&fixed, Some(data), out, true, resume)
    };
    let at = kill_anywhere(d.path(), &args, 4, 12);
    eprintln!("train killed at {at:.2?} s");
}

#[test]
fn traj_train_killed_anywhere_resumes_exactly() {
    let d = tempfile::tempdir().unwrap();
    let eth = common::shared("ethucy");
    let args = |out: &Path, resume: bool| {
        let fixed = [
            "traj",
            "train",
            "--fold",
            "eth",
            "--epochs",
            "4",
            "--max-train-windows",
            "96",
            "--val-windows",
            "16",
        ];
        cli(&fixed, Some(&eth), out, true, resume)
    };
    let at = kill_anywhere(d.path(), &args, 3, 13);
    eprintln!("traj train killed at {at:.2?} s");
}

#[test]
fn experiment_killed_anywhere_resumes_exactly() {
    let d = tempfile::tempdir().unwrap();
    let data = dataset();
    let args = |out: &Path, resume: bool| {
        let fixed = [
            "experiment",
            "--rows",
            "vint,gaze2nav",
            "--seeds",
            "0",
            "--epochs",
            "1",
            "--max-batches",
            "1",
            "--jobs",
            "2",
        ];
        cli(&fixed, Some(data), out, false, resume)
    };
    let at = kill_anywhere(d.path(), &args, 3, 14);
    eprintln!("experiment killed at {at:.2?} s");
}

#[test]
fn demo_killed_anywhere_resumes_exactly() {
    let d = tempfile::tempdir().unwrap();
    let args = |out: &Path, resume: bool| {
        let fixed = ["demo", "--epochs", "1", "--max-batches", "1"];
        cli(&fixed, None, out, false, resume)
    };
    let at = kill_anywhere(d.path(), &args, 2, 15);
    eprintln!("demo killed at {at:.2?} s");
}

/// Same seed, same numbers, whatever the thread count: a Gaze2Nav training at 1 and at 2 rayon
/// threads leaves the same run folder (weights bytes included).
#[test]
fn same_weights_at_one_and_two_threads() {
    let d = tempfile::tempdir().unwrap();
    let data = dataset();
    for threads in ["1", "2"] {
        let out = d.path().join(format!("t{threads}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_gazenav"))
            .args([
                "train",
                "--model",
                "gaze2nav",
                "--epochs",
                "1",
                "--max-batches",
                "2",
            ])
            .args([
                "--data",
                data.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    common::kill::compare_trees(&d.path().join("t1"), &d.path().join("t2"));
}
