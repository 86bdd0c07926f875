//! Run folders (issue 18, item 2): a structured property test of what `gazenav eval`, `demo` and
//! `experiment` read from a run folder: `config.json`, `split.json`, `log.json`. Valid files
//! written by gazenav are mutated ([`gazenav_fuzz::mutate`]) and truncated at every length; the
//! readers must never panic, and a refused `config.json` or `split.json` must be named.
//!
//! Structured rather than AFL-driven: these readers are serde on gazenav-train's types, and the
//! AFL build would have to instrument Burn, which gazenav-train pulls in (docs/fuzzing.md).

use gazenav_engine::EpochLog;
use gazenav_fuzz::mutate::Mutator;
use gazenav_train::config::Split;
use gazenav_train::{ModelKind, RunDir, TrainConfig};
use std::collections::BTreeMap;

fn valid_files() -> [(&'static str, Vec<u8>); 3] {
    let cfg = TrainConfig::new(ModelKind::Gaze2nav, "/data/ds", "/runs/g2n");
    let split = Split {
        train: vec!["a".into(), "b".into()],
        test: vec!["c".into()],
    };
    let log = vec![EpochLog {
        phase: 0,
        epoch: 1,
        loss: 0.5,
        terms: BTreeMap::from([("ade".to_string(), 0.25)]),
        val: BTreeMap::new(),
        secs: 1.5,
    }];
    [
        ("config.json", serde_json::to_vec_pretty(&cfg).unwrap()),
        ("split.json", serde_json::to_vec_pretty(&split).unwrap()),
        ("log.json", serde_json::to_vec_pretty(&log).unwrap()),
    ]
}

/// Opens the run folder as its readers do; the error of a refused file, if any.
fn read_all(dir: &std::path::Path) -> Option<String> {
    let run = match RunDir::open(dir) {
        Ok(r) => r,
        Err(e) => return Some(e.to_string()),
    };
    std::hint::black_box(run.log());
    run.split().err().map(|e| e.to_string())
}

#[test]
fn run_folder_readers_survive_mutated_and_truncated_files() {
    let valid = valid_files();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let write_all = |files: &[(&str, Vec<u8>)]| {
        for (n, b) in files {
            std::fs::write(dir.join(n), b).unwrap();
        }
    };
    write_all(&valid);
    assert_eq!(read_all(dir), None, "the valid run folder reads");
    assert_eq!(RunDir::open(dir).unwrap().log().len(), 1);

    let mut m = Mutator::new(18);
    for k in 0..valid.len() {
        let (name, base) = (&valid[k].0, &valid[k].1);
        // Every truncation (a file cut by a kill), then mutations.
        let cuts = (0..base.len()).map(|n| base[..n].to_vec());
        let muts: Vec<Vec<u8>> = (0..1500)
            .map(|_| m.mutate(base, &valid[(k + 1) % 3].1))
            .collect();
        for bytes in cuts.chain(muts) {
            let mut files = valid.clone();
            files[k].1 = bytes;
            write_all(&files);
            let got = std::panic::catch_unwind(|| read_all(dir));
            let got = got.unwrap_or_else(|_| panic!("{name}: a reader panicked"));
            if let Some(msg) = got {
                assert!(
                    msg.contains(name),
                    "{name}: refusal {msg:?} does not name the file"
                );
                assert!(!msg.contains('\n'), "one line: {msg:?}");
            }
        }
    }
}
