//! `gazenav demo` end to end through the binary, shortened (1 epoch, 1 batch per epoch): every
//! stage runs, ViNT trains in its second process, and `results.json` holds finite metrics for
//! ViNT and both Gaze2Nav modes plus the mean-future reference.

mod common;
use common::gazenav;

#[test]
fn short_demo_writes_finite_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = gazenav(&["demo", "--out", out.to_str().unwrap(), "--epochs", "1", "--max-batches", "1"]);
    assert!(o.status.success(), "demo failed: {}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("Table 2"), "{stdout}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let models = r["models"].as_array().unwrap();
    let keys: Vec<(String, String)> = models.iter().map(|m| (m["name"].as_str().unwrap().into(), m["mode"].as_str().unwrap().into())).collect();
    assert_eq!(keys, [("vint".into(), "deployment".into()), ("gaze2nav".into(), "deployment".into()), ("gaze2nav".into(), "teacher_forced".into())]);
    for m in models {
        for k in ["ade", "fde", "frechet", "cos_sim"] {
            assert!(m[k].as_f64().unwrap().is_finite(), "{k} in {m}");
        }
        for s in ["following", "overtaking", "crossing"] {
            assert!(m["ade_by_scenario"][s].as_f64().unwrap().is_finite(), "{s} in {m}");
        }
        let gaze = m["name"] == "gaze2nav";
        assert_eq!(m["gaze_mae_px"].as_f64().is_some_and(f64::is_finite), gaze, "{m}");
        assert_eq!(m["saliency_f1"].as_f64().is_some_and(f64::is_finite), gaze, "{m}");
    }
    assert!(r["reference"]["mean_future"]["ade"].as_f64().unwrap() > 0.0);
    assert!(out.join("report.md").exists() && out.join("runs/vint/model/vint.bpk").exists() && out.join("runs/gaze2nav/model/planner.bpk").exists());
}
