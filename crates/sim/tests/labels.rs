//! Action labels from simulated recordings (`actions.csv`) and the environments planner, end
//! to end: every control step is written, the steering label needs no clamp beyond rounding,
//! frames find their action, and the scripted manoeuvres show up as mode 1.

use gazenav_data::{open_dataset, Scenario};
use gazenav_sim::environments::{plan_environments, planned, EnvironmentsSpec, Split};
use gazenav_sim::geom::wrap_angle;
use gazenav_sim::labels::{frame_labels, recording_steer_scale};
use gazenav_sim::preset::{plan, simulate_dataset, DatasetSpec};

#[test]
fn recorded_commands_stay_within_the_steer_scale() {
    let spec = DatasetSpec {
        scenarios: Scenario::GAZENAV.to_vec(),
        minutes_per_scenario: 0.2,
        chunk_s: 12.0,
        participants: 1,
        width: 64,
        height: 48,
        seed: 3,
    };
    let d = tempfile::tempdir().unwrap();
    simulate_dataset(d.path(), &plan(&spec), &mut |_, _| {}).unwrap();
    for rec in open_dataset(d.path()).unwrap() {
        let id = &rec.meta.id;
        let actions = rec.actions().unwrap();
        // One row per 50 Hz control step, from t = 0.
        assert_eq!(actions.len(), 600, "{id}");
        assert_eq!(actions[0].t_ns, 0);
        assert!(actions
            .windows(2)
            .all(|w| w[1].t_ns - w[0].t_ns == 20_000_000));
        let th = recording_steer_scale(&rec).unwrap();
        let raw: Vec<f64> = actions
            .iter()
            .map(|a| wrap_angle(a.cmd_heading_rad - a.heading_rad) / th)
            .collect();
        let worst = raw.iter().fold(0f64, |m, s| m.max(s.abs()));
        assert!(worst <= 1.0 + 1e-9, "{id}: |s| up to {worst}");
        // The walker steers: the labels are not all zero, and some reach the limit.
        assert!(worst > 0.5, "{id}: |s| only up to {worst}");
        let frames = rec.frames().unwrap();
        let labels = frame_labels(&frames, &actions, th);
        assert!(labels
            .iter()
            .all(|l| l.is_some_and(|l| l.steer.abs() <= 1.0)));
        for (f, l) in frames.iter().zip(&labels) {
            let l = l.unwrap();
            assert!(l.action_t_ns <= f.t_ns && f.t_ns - l.action_t_ns < 20_000_000);
        }
        let passing = actions.iter().filter(|a| a.mode == 1).count();
        assert!(actions.iter().all(|a| a.mode <= 1));
        if rec.meta.scenario != Scenario::Following {
            assert!(passing > 0, "{id}: no manoeuvre in 12 s");
        }
    }
}

#[test]
fn tiny_environments_dataset_simulates_with_labels() {
    let spec = EnvironmentsSpec {
        participants: 2,
        trials: 2,
        train_trials: 1,
        seconds: 1.0,
        ..EnvironmentsSpec::study(Scenario::Overtaking, 4)
    };
    let plan = plan_environments(&spec);
    assert_eq!(plan.len(), 20);
    let n = |s| plan.iter().filter(|r| r.split == s).count();
    assert_eq!(
        [
            Split::Train,
            Split::Validation,
            Split::SeenTest,
            Split::UnseenTest
        ]
        .map(n),
        [2, 2, 4, 12]
    );
    let d = tempfile::tempdir().unwrap();
    let dirs = simulate_dataset(d.path(), &planned(&plan), &mut |_, _| {}).unwrap();
    assert_eq!(dirs.len(), 20);
    let recs = open_dataset(d.path()).unwrap();
    for rec in &recs {
        assert_eq!((rec.meta.camera.width, rec.meta.camera.height), (200, 150));
        assert_eq!(rec.frames().unwrap().len(), 15, "15 fps");
        assert_eq!(rec.actions().unwrap().len(), 50);
    }
    // Two trials in one environment: the same scene and light, another crowd.
    let img = |id: &str| {
        let r = recs.iter().find(|r| r.meta.id == id).unwrap();
        r.frame_image(0).unwrap()
    };
    let (a, b) = (
        img("overtaking-e1-street-10m-sim-p01-t1"),
        img("overtaking-e1-street-10m-sim-p01-t2"),
    );
    assert_ne!(a, b);
    // The sky (top row, above every facade at the camera's pitch) is lit the same.
    assert_eq!(a.get_pixel(100, 0), b.get_pixel(100, 0));
}
