//! Importers on the real Neon demo recording (../shared/data/gaze) and every bad-input case:
//! each error must name the file and the record or line.

use gazenav_data::import::{import_neon, GazeStream, ImportOptions};
use gazenav_data::{open_dataset, summary::summarize, DataError, EventKind, Recording};
use std::path::{Path, PathBuf};

fn shared_gaze() -> PathBuf {
    gazenav_testkit::shared_data!("gaze")
}

fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        let mut perm = std::fs::metadata(dst.join(e.file_name()))
            .unwrap()
            .permissions();
        #[allow(clippy::permissions_set_readonly_false)]
        perm.set_readonly(false);
        std::fs::set_permissions(dst.join(e.file_name()), perm).unwrap();
    }
}

fn native_copy(tmp: &Path) -> PathBuf {
    let d = tmp.join("native");
    copy_dir(&shared_gaze().join("neon_demo_recording"), &d);
    d
}

fn csv_copy(tmp: &Path) -> PathBuf {
    let d = tmp.join("csv");
    copy_dir(&shared_gaze().join("neon_demo_recording_csv"), &d);
    d
}

fn import_one(src: &Path, out: &Path, opts: &ImportOptions) -> Result<Recording, DataError> {
    import_neon(src, out, opts).map(|d| Recording::open(d).unwrap())
}

/// The failed import left nothing in the dataset folder (no recording, no temporary folder).
fn assert_nothing_left(out: &Path) {
    if out.exists() {
        let left: Vec<_> = std::fs::read_dir(out)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert!(left.is_empty(), "partial dataset left behind: {left:?}");
    }
}

fn expect_error(src: &Path, out: &Path, needles: &[&str]) -> String {
    let err = import_one(src, out, &ImportOptions::default())
        .expect_err("import should fail")
        .to_string();
    for n in needles {
        assert!(err.contains(n), "error {err:?} should mention {n:?}");
    }
    assert_nothing_left(out);
    err
}

#[test]
fn native_demo_imports_with_expected_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let rec = import_one(
        &shared_gaze().join("neon_demo_recording"),
        &out,
        &ImportOptions::default(),
    )
    .unwrap();
    let s = summarize(&rec).unwrap();
    assert_eq!(s.gaze_samples, 1788);
    assert!((s.gaze_hz - 200.0).abs() < 0.01, "{}", s.gaze_hz);
    assert_eq!((s.fixations, s.saccades, s.blinks), (23, 22, 2));
    assert_eq!(s.frames, 292);
    assert!((s.fx - 888.41).abs() < 0.01 && (s.fy - 888.36).abs() < 0.01);
    assert!(
        rec.meta.warnings.iter().any(|w| w.contains("absent")),
        "missing video must be a warning"
    );
    assert_eq!(open_dataset(&out).unwrap().len(), 1);
}

/// The stored fixation means are the mean of the gaze inside the fixation minus `gaze_offset`
/// for app 2.9.19, so the importer adds the offset. Checked on the realtime stream the device
/// computed fixations from.
#[test]
fn neon_fixation_means_need_offset() {
    let tmp = tempfile::tempdir().unwrap();
    let opts = ImportOptions {
        gaze_stream: GazeStream::Realtime,
        ..Default::default()
    };
    let rec = import_one(
        &shared_gaze().join("neon_demo_recording"),
        &tmp.path().join("ds"),
        &opts,
    )
    .unwrap();
    let gaze = rec.gaze().unwrap();
    let fix: Vec<_> = rec
        .events()
        .unwrap()
        .into_iter()
        .filter(|e| e.kind == EventKind::Fixation)
        .collect();
    // Residuals gaze-mean − imported (offset-corrected) mean; the device's means come from its
    // own filtered signal, so single fixations scatter by a few px: compare medians.
    let (mut rx, mut ry) = (vec![], vec![]);
    for f in &fix {
        let inside: Vec<_> = gaze
            .iter()
            .filter(|g| g.t_ns >= f.start_ns && g.t_ns <= f.end_ns)
            .filter_map(|g| g.point)
            .collect();
        let n = inside.len() as f64;
        let (mx, my) = (
            inside.iter().map(|p| p.0).sum::<f64>() / n,
            inside.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let (fx, fy) = f.point.unwrap();
        rx.push(mx - fx);
        ry.push(my - fy);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v[v.len() / 2]
    };
    let (mx, my) = (median(&mut rx), median(&mut ry));
    assert!(
        mx.abs() < 0.5 && my.abs() < 0.5,
        "median residual ({mx:.2}, {my:.2}) px"
    );
    // Subtracting the offset from y (as pl-neon-recording does) would leave 2 × 6.64 px.
    let offset_y = rec.meta.source["gaze_offset"][1].as_f64().unwrap();
    assert!((my + 2.0 * offset_y).abs() > 10.0);
    assert_eq!(
        rec.meta.source["fixation_offset_applied"],
        serde_json::json!(true)
    );
}

#[test]
fn csv_copy_imports_to_the_same_gaze() {
    let tmp = tempfile::tempdir().unwrap();
    let g = shared_gaze();
    let csv = import_one(
        &g.join("neon_demo_recording_csv"),
        &tmp.path().join("a"),
        &ImportOptions::default(),
    )
    .unwrap();
    let a = csv.gaze().unwrap();
    // The CSV copy was written from the realtime stream (gaze ps1): identical to 1e-4 px.
    let rt = import_one(
        &g.join("neon_demo_recording"),
        &tmp.path().join("b"),
        &ImportOptions {
            gaze_stream: GazeStream::Realtime,
            ..Default::default()
        },
    )
    .unwrap();
    // The default, gaze_200hz, differs from the realtime stream by ≤ 0.011 px (one sample).
    let hz = import_one(
        &g.join("neon_demo_recording"),
        &tmp.path().join("c"),
        &ImportOptions::default(),
    )
    .unwrap();
    for (other, tol) in [(rt.gaze().unwrap(), 1e-4), (hz.gaze().unwrap(), 0.0111)] {
        assert_eq!(a.len(), other.len());
        for (x, y) in a.iter().zip(&other) {
            assert_eq!(x.t_ns, y.t_ns);
            let (p, q) = (x.point.unwrap(), y.point.unwrap());
            assert!(
                (p.0 - q.0).abs() <= tol && (p.1 - q.1).abs() <= tol,
                "{p:?} vs {q:?}"
            );
            assert_eq!(
                (x.fixation_id, x.saccade_id, x.blink_id, x.worn),
                (y.fixation_id, y.saccade_id, y.blink_id, y.worn)
            );
        }
    }
    assert_eq!(csv.events().unwrap().len(), rt.events().unwrap().len());
}

fn modify(path: &Path, f: impl FnOnce(&mut Vec<u8>)) {
    let mut b = std::fs::read(path).unwrap();
    f(&mut b);
    std::fs::write(path, b).unwrap();
}

#[test]
fn raw_not_whole_records() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("gaze_200hz.raw"), |b| b.truncate(b.len() - 3));
    expect_error(
        &src,
        &tmp.path().join("out"),
        &["gaze_200hz.raw", "not a whole number", "record 1787"],
    );
}

/// Two records more data than timestamps: beyond the trailing record a real device leaves
/// (`TRAILING_RECORDS_TOLERATED`), so the files do not belong together.
#[test]
fn raw_time_length_mismatch() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("gaze_200hz.time"), |b| b.truncate(b.len() - 16));
    expect_error(
        &src,
        &tmp.path().join("out"),
        &[
            "gaze_200hz.raw",
            "1788 records",
            "1786 timestamps",
            "mismatch",
        ],
    );
}

/// One trailing record without its timestamp (a part cut while writing) is read as Pupil Labs'
/// loader reads it: the first min(len(time), len(data)) records, with a warning naming both.
#[test]
fn raw_time_one_trailing_record_is_dropped_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("gaze_200hz.time"), |b| b.truncate(b.len() - 8));
    let rec = import_one(&src, &tmp.path().join("ds"), &ImportOptions::default()).unwrap();
    assert_eq!(rec.gaze().unwrap().len(), 1787);
    let w: Vec<_> = rec
        .meta
        .warnings
        .iter()
        .filter(|w| w.contains("gaze_200hz.time holds 1787 timestamps"))
        .collect();
    assert_eq!(w.len(), 2, "gaze and worn against the shorter time: {w:?}");
    assert!(w.iter().any(|w| w.contains("gaze_200hz.raw: 1788 records")));
    assert!(w.iter().any(|w| w.contains("worn_200hz.raw: 1788 records")));
}

fn set_time(b: &mut [u8], i: usize, t: i64) {
    b[i * 8..i * 8 + 8].copy_from_slice(&t.to_le_bytes());
}
fn get_time(b: &[u8], i: usize) -> i64 {
    i64::from_le_bytes(b[i * 8..i * 8 + 8].try_into().unwrap())
}

#[test]
fn non_monotonic_timestamps() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("gaze_200hz.time"), |b| {
        let t = get_time(b, 99);
        set_time(b, 100, t - 1000);
    });
    expect_error(
        &src,
        &tmp.path().join("out"),
        &["gaze_200hz.time", "record 100", "non-monotonic"],
    );
}

#[test]
fn duplicated_timestamps() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("Neon Scene Camera v1 ps1.time"), |b| {
        let t = get_time(b, 9);
        set_time(b, 10, t);
    });
    expect_error(
        &src,
        &tmp.path().join("out"),
        &["Neon Scene Camera v1 ps1.time", "record 10", "duplicated"],
    );
}

#[test]
fn nan_coordinates() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("gaze_200hz.raw"), |b| {
        b[42 * 8..42 * 8 + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    expect_error(
        &src,
        &tmp.path().join("out"),
        &["gaze_200hz.raw", "record 42", "not finite"],
    );
    let src = csv_copy(tmp.path());
    let text = std::fs::read_to_string(src.join("gaze.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[5] = lines[5]
        .replacen(",", ",inf,", 1)
        .replacen(",inf,7", ",inf,", 1);
    let parts: Vec<&str> = lines[5].split(',').collect();
    lines[5] = format!("{},inf,{},{}", parts[0], parts[3], parts[4..].join(","));
    std::fs::write(src.join("gaze.csv"), lines.join("\n") + "\n").unwrap();
    expect_error(
        &src,
        &tmp.path().join("out2"),
        &["gaze.csv", "line 6", "not finite"],
    );
}

#[test]
fn gaze_far_outside_the_image() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("gaze_200hz.raw"), |b| {
        b[7 * 8..7 * 8 + 4].copy_from_slice(&5000.0f32.to_le_bytes());
    });
    expect_error(
        &src,
        &tmp.path().join("out"),
        &["gaze_200hz.raw", "record 7", "far outside"],
    );
}

#[test]
fn missing_mandatory_file() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    std::fs::remove_file(src.join("calibration.bin")).unwrap();
    expect_error(
        &src,
        &tmp.path().join("out"),
        &["calibration.bin", "missing"],
    );
    let src = csv_copy(tmp.path());
    std::fs::remove_file(src.join("world_timestamps.csv")).unwrap();
    expect_error(
        &src,
        &tmp.path().join("out2"),
        &["world_timestamps.csv", "missing"],
    );
}

#[test]
fn malformed_csv_row() {
    let tmp = tempfile::tempdir().unwrap();
    let src = csv_copy(tmp.path());
    let text = std::fs::read_to_string(src.join("gaze.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[10] = lines[10].replacen(',', ",abc", 1);
    std::fs::write(src.join("gaze.csv"), lines.join("\n") + "\n").unwrap();
    expect_error(
        &src,
        &tmp.path().join("out"),
        &["gaze.csv", "line 11", "gaze x [px]", "abc"],
    );
    // A row with a missing field.
    let src2 = tmp.path().join("csv2");
    copy_dir(&shared_gaze().join("neon_demo_recording_csv"), &src2);
    let text = std::fs::read_to_string(src2.join("fixations.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[3] = lines[3].rsplit_once(',').unwrap().0.to_string();
    std::fs::write(src2.join("fixations.csv"), lines.join("\n") + "\n").unwrap();
    expect_error(
        &src2,
        &tmp.path().join("out2"),
        &["fixations.csv", "line 4", "fields"],
    );
}

#[test]
fn malformed_json() {
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("info.json"), |b| b.truncate(b.len() / 2));
    expect_error(&src, &tmp.path().join("out"), &["info.json", "line 1"]);
    let src = csv_copy(tmp.path());
    std::fs::write(
        src.join("scene_camera.json"),
        "{\n  \"camera_matrix\": [[1, 0],\n}",
    )
    .unwrap();
    expect_error(
        &src,
        &tmp.path().join("out2"),
        &["scene_camera.json", "line 3"],
    );
}

#[test]
fn failed_import_keeps_existing_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    import_one(
        &shared_gaze().join("neon_demo_recording"),
        &out,
        &ImportOptions {
            id: Some("good".into()),
            ..Default::default()
        },
    )
    .unwrap();
    let src = native_copy(tmp.path());
    modify(&src.join("gaze_200hz.raw"), |b| {
        b[3 * 8..3 * 8 + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    });
    assert!(import_one(
        &src,
        &out,
        &ImportOptions {
            id: Some("good".into()),
            ..Default::default()
        }
    )
    .is_err());
    // The earlier recording of the same id is intact, and no temporary folder is left.
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, vec!["good".to_string()]);
    assert_eq!(
        Recording::open(out.join("good"))
            .unwrap()
            .gaze()
            .unwrap()
            .len(),
        1788
    );
}

#[test]
fn positions_csv_with_mapping_and_clock_offset() {
    use gazenav_data::import::positions::{PositionsCsv, TimeUnit};
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("uwb.csv");
    // Seconds since the UWB system's own start; its clock starts 1760676790.0 s after the epoch.
    let mut s = String::from("time;pos_x;pos_y\n");
    for i in 0..1000 {
        s += &format!("{};{};{}\n", i as f64 * 0.005 + 0.4, i as f64 * 0.005, 0.0);
    }
    std::fs::write(&p, s).unwrap();
    let mut cfg = PositionsCsv::new(&p)
        .with_mapping("t=time,x=pos_x,y=pos_y")
        .unwrap();
    cfg.unit = TimeUnit::S;
    cfg.clock_offset_ns = 1_760_676_790_000_000_000;
    let rec = import_one(
        &shared_gaze().join("neon_demo_recording"),
        &tmp.path().join("ds"),
        &ImportOptions {
            positions: Some(cfg),
            ..Default::default()
        },
    )
    .unwrap();
    let pos = rec.positions().unwrap();
    assert_eq!(pos.len(), 1000);
    assert_eq!(pos[0].t_ns, 1_760_676_790_400_000_000);
    // A malformed row names the file and line.
    std::fs::write(&p, "time;pos_x;pos_y\n0.0;1;2\n0.1;x;2\n").unwrap();
    let mut cfg = PositionsCsv::new(&p)
        .with_mapping("t=time,x=pos_x,y=pos_y")
        .unwrap();
    cfg.unit = TimeUnit::S;
    let err = import_one(
        &shared_gaze().join("neon_demo_recording"),
        &tmp.path().join("ds2"),
        &ImportOptions {
            positions: Some(cfg),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("uwb.csv") && err.contains("line 3") && err.contains("pos_x"),
        "{err}"
    );
}

#[test]
fn coco_rle_instances_attach_by_index() {
    use gazenav_data::import::coco::CocoImport;
    use gazenav_data::Rle;
    let tmp = tempfile::tempdir().unwrap();
    let (w, h) = (16u32, 12u32);
    let mut m = vec![false; (w * h) as usize];
    for y in 2..8 {
        for x in 3..6 {
            m[(y * w + x) as usize] = true;
        }
    }
    let rle = Rle::encode(&m, w, h);
    let coco = serde_json::json!({
        "images": [{"id": 7, "file_name": "frame_000012.jpg", "width": w, "height": h}],
        "annotations": [{"id": 1, "image_id": 7, "category_id": 1, "track_id": 4, "score": 0.9,
                          "bbox": [3, 2, 3, 6], "segmentation": {"size": [h, w], "counts": rle.to_string_counts()}},
                         {"id": 2, "image_id": 7, "category_id": 3, "segmentation": {"size": [h, w], "counts": rle.to_string_counts()}}]
    });
    let p = tmp.path().join("inst.json");
    std::fs::write(&p, coco.to_string()).unwrap();
    let rec = import_one(
        &shared_gaze().join("neon_demo_recording"),
        &tmp.path().join("ds"),
        &ImportOptions {
            instances: Some(CocoImport::new(&p)),
            ..Default::default()
        },
    )
    .unwrap();
    let inst = rec.instances().unwrap();
    assert_eq!(inst.len(), 1);
    assert_eq!(inst[0].frame, 12);
    assert_eq!(inst[0].instances.len(), 1, "non-person category dropped");
    assert_eq!(inst[0].instances[0].track_id, Some(4));
    assert_eq!(
        Rle::from_json(&inst[0].instances[0].mask).unwrap().decode(),
        m
    );
    // Attaching to an existing recording gives the same instances.
    let plain = import_one(
        &shared_gaze().join("neon_demo_recording"),
        &tmp.path().join("ds3"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(
        gazenav_data::import::coco::attach_to_recording(&plain, &CocoImport::new(&p)).unwrap(),
        1
    );
    assert_eq!(plain.instances().unwrap(), inst);
    // A corrupt RLE names the file and the annotation, and leaves the attached instances intact.
    let bad = coco.to_string().replace(&rle.to_string_counts(), "0");
    std::fs::write(&p, bad).unwrap();
    let err = gazenav_data::import::coco::attach_to_recording(&plain, &CocoImport::new(&p))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("inst.json") && err.contains("annotations[0]"),
        "{err}"
    );
    assert_eq!(plain.instances().unwrap(), inst);
    // Neither the successful nor the failed attach leaves a temporary file behind.
    assert!(!std::fs::read_dir(&plain.dir).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains(".tmp")));
    let err = import_one(
        &shared_gaze().join("neon_demo_recording"),
        &tmp.path().join("ds2"),
        &ImportOptions {
            instances: Some(CocoImport::new(&p)),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("inst.json") && err.contains("annotations[0]"),
        "{err}"
    );
}

#[test]
fn mp4_video_is_attached_and_decoded() {
    if std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_err()
    {
        eprintln!("ffmpeg not installed: skipping (the project's .ci/run installs it)");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let src = native_copy(tmp.path());
    // 292 frames of a test pattern, H.264, 160×120.
    let st = std::process::Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-f",
            "lavfi",
            "-i",
            "testsrc=size=160x120:rate=30",
            "-frames:v",
            "292",
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
        ])
        .arg(src.join("Neon Scene Camera v1 ps1.mp4"))
        .status()
        .unwrap();
    assert!(st.success());
    let rec = import_one(&src, &tmp.path().join("ds"), &ImportOptions::default()).unwrap();
    assert!(
        !rec.meta.warnings.iter().any(|w| w.contains("video")),
        "{:?}",
        rec.meta.warnings
    );
    let img = rec.frame_image(100).unwrap();
    assert_eq!(img.dimensions(), (160, 120));
}
