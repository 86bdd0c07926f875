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
/// figures and those with Larsson et al.'s fixation / pursuit criteria, with and without the
/// head's rotation from the IMU, are printed for docs/gaze.md.
#[test]
fn default_detector_agrees_with_neon_fixations() {
    let k = kappa(Method::Auto, 1.0);
    assert!(k >= 0.70, "default detector kappa {k}");
    let k = kappa_head(Method::Auto, 1.0, true);
    assert!(k >= 0.70, "default detector with the IMU: kappa {k}");
    let k0 = kappa_head(Method::Remodnav, 1.0, false);
    let k1 = kappa_head(Method::Remodnav, 1.0, true);
    assert!(k0.is_finite() && k1.is_finite());
    let k0 = kappa_head(Method::RemodnavLarsson, 1.0, false);
    let k1 = kappa_head(Method::RemodnavLarsson, 1.0, true);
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

/// The path `gazenav events DATASET` takes: Neon's recordings imported into the recording format,
/// detected with the recording's own IMU stream (`imu.csv`) when it has one. Figures for
/// docs/gaze.md: fixation κ against the imported Neon fixations, eye in head and gaze in world.
#[test]
fn imported_neon_recordings_use_their_imu_by_default() {
    use gazenav_gaze::eval::{kappa, recording_labels};
    let d = tempfile::tempdir().unwrap();
    // (`neon_multipart_recording` is not imported: its worn_200hz.raw holds one record more than
    // gaze_200hz.time has timestamps, which the native importer rejects; its IMU is only in the
    // protobuf `extimu` stream anyway.)
    for name in ["gaze/neon_demo_recording_csv", "gaze/neon_demo_recording"] {
        let src = gazenav_testkit::shared_data!(name);
        let dir = gazenav_data::import::import_neon(
            &src,
            d.path(),
            &gazenav_data::import::ImportOptions {
                id: Some(name.replace('/', "-")),
                ..Default::default()
            },
        )
        .unwrap();
        let rec = gazenav_data::Recording::open(dir).unwrap();
        let has_imu = !rec.imu().unwrap().is_empty();
        let plain = recording_labels(&rec, Params::default(), false).unwrap();
        let world = recording_labels(&rec, Params::default(), true).unwrap();
        assert_eq!(world.imu, has_imu, "{name}");
        let count = |l: &[Label], c: Label| {
            l.iter()
                .zip(l.iter().skip(1))
                .filter(|(a, b)| **a != c && **b == c)
                .count()
                + usize::from(l.first() == Some(&c))
        };
        let (k0, k1) = (
            kappa(&plain.detected, &plain.reference, Label::Fixation),
            kappa(&world.detected, &world.reference, Label::Fixation),
        );
        eprintln!(
            "{name}: IMU {has_imu}, {} samples; fixations {} → {}, saccades {} → {}; fixation κ vs Neon {k0:.3} → {k1:.3}",
            plain.detected.len(),
            count(&plain.detected, Label::Fixation),
            count(&world.detected, Label::Fixation),
            count(&plain.detected, Label::Saccade),
            count(&world.detected, Label::Saccade),
        );
        assert!(has_imu, "{name}: the demo has an IMU stream");
        assert!(k1 >= 0.70, "{name}: default with the IMU, κ {k1}");
    }
}
