//! Head compensation on a simulated walk: the simulator knows the head's rotation (its IMU
//! stream, `imu.csv` in Neon's axes) and the true events (`gaze.csv` ids).

use gazenav_data::{Recording, Scenario};
use gazenav_gaze::eval::{kappa, recording_labels};
use gazenav_gaze::output::recording_head;
use gazenav_gaze::velocity::{Differentiator, Point, Velocity};
use gazenav_gaze::{Label, Params, Projection, Sample};
use gazenav_sim::participant::Participant;
use gazenav_sim::scene::Scene;
use gazenav_sim::{simulate_recording, SimConfig};

fn simulate(dir: &std::path::Path) -> Recording {
    let cfg = SimConfig::new(
        Scenario::Crossing,
        Scene::street(12.0, 2),
        Participant::generate(1, 2),
        12.0,
        5,
    );
    Recording::open(simulate_recording(dir, "walk", &cfg, &mut |_| {}).unwrap()).unwrap()
}

/// Median speed (deg/s) inside the simulator's true fixations, eye in head and gaze in world.
fn fixation_speeds(rec: &Recording) -> (f64, f64) {
    let gaze = rec.gaze().unwrap();
    let samples: Vec<Sample> = gaze.iter().map(Sample::from_gaze).collect();
    let head = recording_head(rec, &samples)
        .unwrap()
        .expect("the simulator writes an IMU");
    let proj = Projection::Camera(rec.meta.camera.clone());
    let fix: std::collections::HashMap<i64, bool> = gaze
        .iter()
        .map(|g| (g.t_ns, g.fixation_id.is_some()))
        .collect();
    let (mut eye, mut world) = (vec![], vec![]);
    let mut diff = Differentiator::new(10.0);
    let mut add = |q: Point, v: Velocity| {
        if fix[&q.t_ns] && v.speed().is_finite() {
            eye.push(v.speed());
            world.push(head.compensate(&q, v).speed());
        }
    };
    for s in &samples {
        match s.point {
            Some(px) => diff.push(
                Point {
                    t_ns: s.t_ns,
                    px,
                    ang: proj.angles(px.0, px.1),
                },
                &mut add,
            ),
            None => diff.end_segment(&mut add),
        }
    }
    diff.end_segment(&mut add);
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut eye), median(&mut world))
}

#[test]
fn simulated_imu_removes_the_heads_rotation_from_true_fixations() {
    let d = tempfile::tempdir().unwrap();
    let rec = simulate(d.path());
    let imu = rec.imu().unwrap();
    let span_s = (imu.last().unwrap().t_ns - imu[0].t_ns) as f64 * 1e-9;
    let rate = (imu.len() - 1) as f64 / span_s;
    assert!((rate - 110.0).abs() < 0.5, "IMU at {rate} Hz");
    // The gyroscope matches the head's motion: adding it to the eye-in-head velocity cancels
    // the VOR and sway inside fixations (a wrong sign or axis would add them instead).
    let (eye, world) = fixation_speeds(&rec);
    eprintln!("median speed in true fixations: eye in head {eye:.1} deg/s, gaze in world {world:.1} deg/s");
    assert!(world < 0.9 * eye, "{eye} → {world}");
    // Agreement with the true events, printed for docs/gaze.md (the full dataset's figures are
    // there; a single short walk varies).
    for use_imu in [false, true] {
        let l = recording_labels(&rec, Params::default(), use_imu).unwrap();
        assert_eq!(l.imu, use_imu);
        let kf = kappa(&l.detected, &l.reference, Label::Fixation);
        let ks = kappa(&l.detected, &l.reference, Label::Saccade);
        eprintln!("IMU {use_imu}: κ fixation {kf:.3}, saccade {ks:.3}");
        assert!(kf > 0.5 && ks > 0.5, "κ {kf} {ks}");
    }
}
