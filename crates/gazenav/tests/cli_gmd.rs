//! `gazenav gmd` through the binary: the tiny study's `results.json` fields (the issue's public
//! interface), and the closed loop of its policies with the expert and zero-steering bounds.

mod common;
use common::{gazenav, ok};

#[test]
fn the_tiny_study_and_its_closed_loop_write_the_issues_tables() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().to_str().unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(&[
        "gmd", "study", "--out", out, "--preset", "tiny", "--json",
    ]))
    .unwrap();
    for (table, fields) in [
        ("table1", &["model", "split", "kl", "cc"][..]),
        (
            "table2",
            &["model", "gaze", "split", "mae_deg", "seeds"][..],
        ),
        ("table4", &["model", "split", "uncertainty"][..]),
    ] {
        let rows = j[table].as_array().unwrap();
        assert!(!rows.is_empty(), "{table}");
        for f in fields {
            assert!(!rows[0][*f].is_null(), "{table} lacks {f}");
        }
    }
    assert!(
        j["table2"][0]["mae_deg"]["mean"].is_number()
            && j["table2"][0]["mae_deg"]["sd"].is_number()
    );
    let rows: serde_json::Value = serde_json::from_str(&ok(&[
        "gmd",
        "closed-loop",
        "--out",
        out,
        "--runs",
        "no_gaze,gaze_dropout-estimated",
        "--episodes",
        "1",
        "--seconds",
        "3",
        "--json",
    ]))
    .unwrap();
    let rows = rows.as_array().unwrap();
    // expert, zero and two policies, without and with the crowd.
    assert_eq!(rows.len(), 8);
    let models: std::collections::BTreeSet<&str> =
        rows.iter().map(|r| r["model"].as_str().unwrap()).collect();
    assert_eq!(models.len(), 4, "{models:?}");
    for r in rows {
        for f in [
            "model",
            "success_rate",
            "distance_per_infraction_m",
            "episodes",
        ] {
            assert!(r.get(f).is_some(), "table3 row lacks {f}");
        }
        assert_eq!(r["episodes"], 1);
    }
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("results.json")).unwrap())
            .unwrap();
    assert_eq!(results["table3"].as_array().unwrap().len(), 8);
    // A policy trained on recorded gaze has no eye tracker in the loop.
    let o = gazenav(&[
        "gmd",
        "closed-loop",
        "--out",
        out,
        "--runs",
        "gaze_dropout-real",
        "--episodes",
        "1",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("recorded gaze"));
    // The tables end with the study's cost, from the ledger.
    let tables = ok(&["gmd", "study", "--out", out, "--preset", "tiny"]);
    assert!(
        tables.contains("cost so far:") && tables.contains("peak resident set"),
        "{tables}"
    );
    // The probe: Huber loss, the epoch chosen on validation, zero steering's breakdown beside.
    let p: serde_json::Value = serde_json::from_str(&ok(&[
        "gmd", "probe", "--out", out, "--runs", "no_gaze", "--loss", "huber0.1", "--epochs", "1",
        "--best", "--json",
    ]))
    .unwrap();
    assert_eq!(p["recipe"]["loss"]["huber"]["delta"], 0.1);
    assert!(p["runs"][0]["mae_deg"]["train"].is_number());
    assert!(p["zero_steering"]["unseen"]["turn_zero_deg"].is_number());
    let o = gazenav(&["gmd", "probe", "--out", out, "--loss", "huber"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown loss"));
}
