//! Agreement with Neon's own fixation detector on the real demo recording.

use gazenav_gaze::{read_camera, stats::cohen_kappa, Label, Method, Params, Projection};
use std::path::PathBuf;

/// `shared/data/gaze/neon_demo_recording_csv` (`GAZENAV_SHARED_DATA` honoured).
fn neon_demo() -> PathBuf {
    gazenav_testkit::shared_data!("gaze/neon_demo_recording_csv")
}

/// Reference labels: Neon's fixation id column of gaze.csv (sample inside a Neon fixation).
fn neon_reference(dir: &std::path::Path) -> Vec<bool> {
    let text = std::fs::read_to_string(dir.join("gaze.csv")).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| !l.split(',').nth(4).unwrap_or("").trim().is_empty())
        .collect()
}

fn kappa(method: Method, dispersion_deg: f64) -> f64 {
    kappa_head(method, dispersion_deg, false)
}

fn kappa_head(method: Method, dispersion_deg: f64, head: bool) -> f64 {
    let dir = neon_demo();
    let cam = read_camera(dir.join("scene_camera.json")).unwrap();
    let mut ours = vec![];
    let params = Params {
        method,
        dispersion_threshold_deg: dispersion_deg,
        ..Params::default()
    };
    let samples: Vec<gazenav_gaze::Sample> = gazenav_gaze::SampleReader::open(dir.join("gaze.csv"))
        .unwrap()
        .map(|s| s.unwrap())
        .collect();
    let imu = gazenav_gaze::imu::read_imu_csv(&dir.join("imu.csv")).unwrap();
    let head_rot = head.then(|| gazenav_gaze::imu::HeadRotation::from_neon_imu(&imu).unwrap());
    let (labels, events) =
        gazenav_gaze::label_samples_head(&samples, Projection::Camera(cam), params, head_rot);
    ours.extend(labels.iter().map(|l| *l == Label::Fixation));
    let reference = neon_reference(&dir);
    assert_eq!(ours.len(), reference.len());
    let k = cohen_kappa(&ours, &reference);
    let nfix = events
        .iter()
        .filter(|e| e.kind == gazenav_data::EventKind::Fixation)
        .count();
    let nsac = events
        .iter()
        .filter(|e| e.kind == gazenav_data::EventKind::Saccade)
        .count();
    eprintln!("{method:?} head {head} (I-DT dispersion {dispersion_deg}°): kappa {k:.3}, {nfix} fixations, {nsac} saccades (Neon: 23, 22)");
    k
}

/// The default detector resolves to the adaptive I-VT for a scene camera (≥ 0.70). REMoDNaV's
/// figures, with and without the head's rotation from the IMU, are printed for docs/gaze.md.
#[test]
fn default_detector_agrees_with_neon_fixations() {
    let k = kappa(Method::Auto, 1.0);
    assert!(k >= 0.70, "default detector kappa {k}");
    let k = kappa_head(Method::Auto, 1.0, true);
    assert!(k >= 0.70, "default detector with the IMU: kappa {k}");
    let k0 = kappa_head(Method::Remodnav, 1.0, false);
    let k1 = kappa_head(Method::Remodnav, 1.0, true);
    assert!(k0.is_finite() && k1.is_finite());
}

#[test]
fn ivt_agrees_with_neon_fixations() {
    let k = kappa(Method::Ivt, 1.0);
    assert!(k >= 0.70, "I-VT kappa {k}");
}

/// I-DT has no head-motion or noise adaptation: on walking data its 1° default finds few
/// fixations. The figures are printed for docs/gaze.md; the test checks they are computed.
#[test]
fn idt_kappa_is_reported() {
    for d in [1.0, 2.0, 3.0] {
        let k = kappa(Method::Idt, d);
        assert!(k.is_finite() && k > -1.0 && k <= 1.0, "I-DT kappa {k}");
    }
}
