//! Refusal is clean (issue 18, item 4, input half): every user-facing reader and writer behind
//! `import`, `inspect`, `events` and `track`, given a path that does not exist, a file of the
//! wrong kind, or an output location it cannot write, fails with one line that names the path
//! and says what is wrong, writes nothing, and leaves earlier results as they were.
//!
//! Unwritable locations are made with a file where a folder must be: the tests run as root in
//! CI, for whom permission bits do not refuse anything.

use gazenav_data::import::{import_neon, ImportOptions};
use gazenav_data::{open_dataset, summary::summarize, Recording};
use std::path::{Path, PathBuf};

fn demo() -> PathBuf {
    gazenav_testkit::shared_data!("gaze/neon_demo_recording")
}

/// The message is one line, names `path` and says `what`.
fn check(msg: &str, path: &Path, what: &[&str]) {
    assert!(!msg.contains('\n'), "one line: {msg:?}");
    assert!(
        msg.contains(&path.display().to_string()),
        "{msg:?} should name {}",
        path.display()
    );
    for w in what {
        assert!(msg.contains(w), "{msg:?} should say {w:?}");
    }
}

/// Names in `dir`, sorted (empty when it does not exist).
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn import_from_a_path_that_does_not_exist() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("no-such-recording");
    let out = tmp.path().join("ds");
    let e = import_neon(&src, &out, &ImportOptions::default()).unwrap_err();
    check(&e.to_string(), &src, &["does not exist"]);
    assert!(!out.exists(), "nothing written");
}

#[test]
fn import_from_files_of_the_wrong_kind() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    // A file where the recording folder belongs.
    let file = demo().join("gaze ps1.raw");
    let e = import_neon(&file, &out, &ImportOptions::default()).unwrap_err();
    check(&e.to_string(), &file, &["is a file, not a folder"]);
    // A folder of something else (ETH/UCY trajectories).
    let other = gazenav_testkit::shared_data!("ethucy/eth/test");
    let e = import_neon(&other, &out, &ImportOptions::default()).unwrap_err();
    check(&e.to_string(), &other, &["neither a Neon native recording"]);
    // A Neon folder whose calibration is a text file.
    let bad = tmp.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    for f in ["info.json", "gaze ps1.raw", "gaze ps1.time"] {
        std::fs::copy(demo().join(f), bad.join(f)).unwrap();
    }
    std::fs::write(bad.join("calibration.bin"), "not a calibration\n").unwrap();
    let e = import_neon(&bad, &out, &ImportOptions::default()).unwrap_err();
    check(
        &e.to_string(),
        &bad.join("calibration.bin"),
        &["too short for a calibration"],
    );
    assert_eq!(listing(&out), Vec::<String>::new(), "nothing written");
}

#[test]
fn import_into_an_unwritable_location_keeps_earlier_results() {
    let tmp = tempfile::tempdir().unwrap();
    // A file where the dataset folder belongs.
    let file_out = tmp.path().join("results.txt");
    std::fs::write(&file_out, "earlier results\n").unwrap();
    let e = import_neon(&demo(), &file_out, &ImportOptions::default()).unwrap_err();
    check(
        &e.to_string(),
        &file_out,
        &["is a file, not a dataset folder"],
    );
    assert_eq!(
        std::fs::read_to_string(&file_out).unwrap(),
        "earlier results\n"
    );
    // A dataset folder below a file.
    let below = file_out.join("ds");
    let e = import_neon(&demo(), &below, &ImportOptions::default()).unwrap_err();
    check(&e.to_string(), &below, &[]);
    // A dataset whose recording id is taken by a file (or a folder that is not a recording): the
    // import refuses before writing, and the file and the other recordings stay.
    let ds = tmp.path().join("ds");
    let first = import_neon(&demo(), &ds, &ImportOptions::default()).unwrap();
    let before = std::fs::read(first.join("gaze.csv")).unwrap();
    let opts = ImportOptions {
        id: Some("taken".into()),
        ..Default::default()
    };
    std::fs::write(ds.join("taken"), "a file\n").unwrap();
    let e = import_neon(&demo(), &ds, &opts).unwrap_err();
    check(
        &e.to_string(),
        &ds.join("taken"),
        &["not a GazeNav recording"],
    );
    let id = first.file_name().unwrap().to_string_lossy().into_owned();
    assert_eq!(
        listing(&ds),
        vec![id, "taken".to_string()],
        "no partial recording"
    );
    assert_eq!(std::fs::read(first.join("gaze.csv")).unwrap(), before);
    assert_eq!(
        std::fs::read_to_string(ds.join("taken")).unwrap(),
        "a file\n"
    );
}

#[test]
fn inspect_refuses_missing_and_wrong_paths() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nothing-here");
    check(
        &open_dataset(&missing).unwrap_err().to_string(),
        &missing,
        &["does not exist"],
    );
    let file = demo().join("info.json");
    check(
        &open_dataset(&file).unwrap_err().to_string(),
        &file,
        &["is a file"],
    );
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    check(
        &open_dataset(&empty).unwrap_err().to_string(),
        &empty,
        &["no recordings"],
    );
    // A recording whose gaze.csv is a binary file: summarize names the file and line.
    let ds = tmp.path().join("ds");
    let rec = import_neon(&demo(), &ds, &ImportOptions::default()).unwrap();
    std::fs::copy(demo().join("gaze ps1.raw"), rec.join("gaze.csv")).unwrap();
    let r = Recording::open(&rec).unwrap();
    check(
        &summarize(&r).unwrap_err().to_string(),
        &rec.join("gaze.csv"),
        &[],
    );
}

#[test]
fn events_refuse_missing_inputs_and_unwritable_outputs() {
    use gazenav_gaze::detect::Params;
    use gazenav_gaze::output::label_file;
    use gazenav_gaze::Projection;
    let tmp = tempfile::tempdir().unwrap();
    let samples = tmp.path().join("samples.csv");
    std::fs::write(
        &samples,
        (0..400)
            .map(|i| format!("{},{},{}\n", i * 5_000_000, 800 + i % 7, 600))
            .fold("t_ns,x_px,y_px\n".to_string(), |a, l| a + &l),
    )
    .unwrap();
    let proj = || Projection::DegPerPx(0.05);
    // The input does not exist.
    let missing = tmp.path().join("missing.csv");
    let e = label_file(
        &missing,
        &tmp.path().join("l.csv"),
        proj(),
        Params::default(),
    )
    .unwrap_err();
    check(&e.to_string(), &missing, &[]);
    // A file of the wrong kind (Neon binary gaze).
    let raw = demo().join("gaze ps1.raw");
    let e = label_file(&raw, &tmp.path().join("l.csv"), proj(), Params::default()).unwrap_err();
    check(&e.to_string(), &raw, &[]);
    // The output's folder is a file: refused, the earlier labels stay.
    let labels = tmp.path().join("labels.csv");
    std::fs::write(&labels, "earlier\n").unwrap();
    let below = labels.join("out.csv");
    let e = label_file(&samples, &below, proj(), Params::default()).unwrap_err();
    check(
        &e.to_string(),
        &below,
        &["cannot write", "is a file, not a folder"],
    );
    assert_eq!(std::fs::read_to_string(&labels).unwrap(), "earlier\n");
    assert_eq!(
        listing(tmp.path()),
        vec!["labels.csv".to_string(), "samples.csv".to_string()]
    );
}

#[test]
fn track_refuses_missing_inputs_and_unwritable_outputs() {
    use gazenav_perception::{track_file, SortConfig};
    let tmp = tempfile::tempdir().unwrap();
    let det = gazenav_testkit::shared_data!("mot15/TUD-Campus/det/det.txt");
    let missing = tmp.path().join("det.txt");
    let e = track_file(&missing, tmp.path().join("out.txt"), SortConfig::default()).unwrap_err();
    check(&e.to_string(), &missing, &[]);
    // Wrong kind: a JSON file given as detections.
    let json = demo().join("info.json");
    let e = track_file(&json, tmp.path().join("out.txt"), SortConfig::default()).unwrap_err();
    check(&e.to_string(), &json, &["line 1"]);
    // Output below a file: refused, nothing written, the file intact.
    let earlier = tmp.path().join("tracks.txt");
    std::fs::write(&earlier, "1,1,0,0,1,1,1,-1,-1,-1\n").unwrap();
    let below = earlier.join("out.txt");
    let e = track_file(&det, &below, SortConfig::default()).unwrap_err();
    check(
        &e.to_string(),
        &below,
        &["cannot write", "is a file, not a folder"],
    );
    assert_eq!(
        std::fs::read_to_string(&earlier).unwrap(),
        "1,1,0,0,1,1,1,-1,-1,-1\n"
    );
    assert_eq!(listing(tmp.path()), vec!["tracks.txt".to_string()]);
}
