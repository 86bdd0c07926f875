//! The tiny study end to end: every table filled, the JSON fields, and a second run in
//! the same folder that reads every stage back and writes the same results.

use gazenav_engine::{EpochLog, Progress};
use gazenav_gmd::{run_study, StudyConfig, StudyProgress};

struct Log(Vec<String>);
impl Progress for Log {
    fn epoch_start(&mut self, _: &str, _: usize, _: usize, _: usize) {}
    fn batch(&mut self, _: f64, _: &[(&str, f64)]) {}
    fn epoch_end(&mut self, label: &str, log: &EpochLog) {
        self.0
            .push(format!("{label} epoch {} loss {}", log.epoch, log.loss));
    }
}
impl StudyProgress for Log {
    fn stage(&mut self, what: &str) {
        self.0.push(what.to_string());
    }
}

#[test]
fn the_tiny_study_fills_every_table_and_resumes_to_the_same_results() {
    let d = tempfile::tempdir().unwrap();
    let cfg = StudyConfig::tiny();
    let mut log = Log(vec![]);
    let t0 = std::time::Instant::now();
    let s = run_study(&cfg, d.path(), &mut log).unwrap();
    eprintln!(
        "tiny study {:.1} s: {:?}",
        t0.elapsed().as_secs_f64(),
        s.tuples
    );
    let j = s.results_json();
    for t in ["table1", "table2", "table4", "gradcam", "fig5", "fig6"] {
        assert!(!j[t].as_array().unwrap().is_empty(), "{t} empty");
    }
    let row = &j["table2"][0];
    for k in ["model", "gaze", "split", "mae_deg", "seeds"] {
        assert!(!row[k].is_null(), "table2 row lacks {k}");
    }
    assert!(row["mae_deg"]["mean"].as_f64().unwrap().is_finite());
    let models: std::collections::BTreeSet<&str> = j["table2"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["model"].as_str().unwrap())
        .collect();
    assert_eq!(models.len(), 5, "{models:?}");
    let first = std::fs::read_to_string(d.path().join("results.json")).unwrap();
    // Again: nothing is trained, the same results are written.
    let mut log2 = Log(vec![]);
    run_study(&cfg, d.path(), &mut log2).unwrap();
    assert!(!log2.0.iter().any(|l| l.contains("epoch")), "{:?}", log2.0);
    let again = std::fs::read_to_string(d.path().join("results.json")).unwrap();
    assert!(again == first, "results.json changed on resume");
    // The cost ledger: every stage timed once, the resumed invocation added no stage time.
    let cost = gazenav_gmd::study::Cost::read(d.path()).unwrap();
    for stage in ["simulate", "tuples", "gaze_net", "policies"] {
        assert!(cost.stages_s[stage] > 0.0, "{stage}: {cost:?}");
    }
    assert_eq!(cost.invocations, 2);
    assert!(cost.peak_rss_mb > 10.0, "{cost:?}");
    let policies: f64 = s.runs.iter().chain(&s.figures).map(|r| r.train_s).sum();
    assert!(
        (cost.stages_s["policies"] - policies).abs() < 1e-6,
        "{cost:?}"
    );
    // The probe: another recipe into its own runs, counted apart from the study's time.
    let recipe = gazenav_gmd::study::Recipe {
        loss: gazenav_gmd::PilotLoss::L1,
        epochs: 2,
        best_on_validation: true,
    };
    let probe = gazenav_gmd::study::run_probe(
        d.path(),
        &["no_gaze".to_string()],
        &[0],
        &recipe,
        &mut Log(vec![]),
    )
    .unwrap();
    let runs = &probe.runs;
    assert_eq!(runs[0].recipe.as_ref(), Some(&recipe));
    assert!(d
        .path()
        .join("runs/no_gaze-l1-e2-best/seed-0/result.json")
        .exists());
    for split in ["train", "seen", "unseen"] {
        let b = runs[0].mae_by_label[split];
        assert!(
            (b.mae() - runs[0].mae_deg[split]).abs() < 1e-6,
            "{split}: {b:?}"
        );
        // Zero steering's reference: its MAE on turns is the mean |label|, on quiet tuples
        // below the quiet threshold, and the split's counts are the run's.
        let z = probe.zero_steering[split];
        assert_eq!((z.n_quiet, z.n_turn), (b.n_quiet, b.n_turn), "{split}");
        assert_eq!(z.turn_deg, z.turn_zero_deg, "{split}");
        assert!(
            z.quiet_deg < gazenav_gmd::study::QUIET_DEG,
            "{split}: {z:?}"
        );
        assert_eq!(z.quiet_pred_deg, 0.0);
    }
    let after = gazenav_gmd::study::Cost::read(d.path()).unwrap();
    assert!(after.stages_s["probe"] > 0.0);
    assert_eq!(after.study_s(), cost.study_s());
    let e =
        gazenav_gmd::study::run_probe(d.path(), &["nope".into()], &[0], &recipe, &mut Log(vec![]))
            .unwrap_err()
            .to_string();
    assert!(e.contains("unknown policy") && e.contains("no_gaze"), "{e}");
    // Fig. 7's panels: a row per tuple, the crop and one column per run.
    let labels = ["no_gaze".to_string(), "gaze_dropout-estimated".to_string()];
    let png = gazenav_gmd::study::gradcam_figure(&cfg, d.path(), &labels, 3).unwrap();
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (3 * 200, 3 * 66));
    // A deployed policy steers a rendered frame with its live-estimated gaze; one trained on
    // recorded gaze refuses to deploy.
    let rec = std::fs::read_dir(d.path().join("data"))
        .unwrap()
        .flatten()
        .find(|e| e.path().is_dir())
        .unwrap();
    let frame = gazenav_data::Recording::open(rec.path())
        .unwrap()
        .frame_image(3)
        .unwrap();
    for label in ["gaze_dropout-estimated", "no_gaze", "centre_dropout"] {
        let live = gazenav_gmd::live::LiveSteering::load(d.path(), label, 0).unwrap();
        let s = live.steer(&frame, 1).unwrap();
        assert!((-1.0..=1.0).contains(&s), "{label}: {s}");
        assert_eq!(
            s,
            live.steer(&frame, 1).unwrap(),
            "{label} is deterministic"
        );
    }
    let e = gazenav_gmd::live::LiveSteering::load(d.path(), "gaze_dropout-real", 0)
        .err()
        .unwrap();
    assert!(e.to_string().contains("recorded gaze"), "{e}");
    // Another configuration in the same folder is refused.
    let other = StudyConfig { epochs: 2, ..cfg };
    let e = run_study(&other, d.path(), &mut Log(vec![]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("another configuration"), "{e}");
}
