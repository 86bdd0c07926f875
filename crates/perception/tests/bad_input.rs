//! Malformed MOTChallenge files give errors naming the file and the line.

use std::io::Write;

use gazenav_data::DataError;
use gazenav_perception::mot::{read_detections, read_ground_truth, read_results, MotError};
use gazenav_perception::{evaluate_files, track_file, SortConfig};

fn write(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".txt").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

const GOOD: &str = "1,1,10,20,30,40,1,-1,-1,-1\n";

#[test]
fn malformed_lines_name_file_and_line() {
    let cases = [
        ("1,1,10,20,30\n", 1, "expected 6 to 10"),
        ("1,1,10,20,30,40,1,-1,-1,-1,5\n", 1, "found 11"),
        (
            "1,1,10,abc,30,40,1\n",
            1,
            "column 4 (bb_top) is not a number: \"abc\"",
        ),
        ("1,1,10,,30,40,1\n", 1, "column 4 (bb_top) is empty"),
        ("0,1,10,20,30,40,1\n", 1, "frame must be a positive integer"),
        (
            "1.5,1,10,20,30,40,1\n",
            1,
            "frame must be a positive integer",
        ),
        ("1,2.5,10,20,30,40,1\n", 1, "id must be an integer"),
        ("1,1,10,20,-30,40,1\n", 1, "must not be negative"),
        ("1,1,10,20,inf,40,1\n", 1, "not finite"),
        // AFL++'s crash (crates/fuzz/regressions/mot): a frame number this large made
        // group_by_frame allocate 2.7 GB.
        (
            "111111117,-1,2.131,56.161,161.993,1\n",
            1,
            "beyond the last frame gazenav reads (1000000)",
        ),
    ];
    for (bad, line_in_bad, what) in cases {
        // Put the bad line after two good ones so the reported line number is checked.
        let text = format!("{GOOD}\n{bad}");
        let line = line_in_bad + 2;
        let f = write(&text);
        for e in [
            read_ground_truth(f.path()).unwrap_err(),
            read_results(f.path()).unwrap_err(),
            read_detections(f.path()).unwrap_err(),
        ] {
            let msg = e.to_string();
            assert!(
                msg.starts_with(&format!("{}: line {line}: ", f.path().display())),
                "{msg}"
            );
            assert!(msg.contains(what), "{msg}");
            assert!(matches!(e, MotError::Data(DataError::Line { line: l, .. }) if l == line));
        }
    }
}

#[test]
fn duplicate_ids_in_a_frame() {
    let f = write("1,1,10,20,30,40,1\n1,2,10,20,30,40,1\n1,1,50,20,30,40,1\n");
    let msg = read_ground_truth(f.path()).unwrap_err().to_string();
    assert!(
        msg.starts_with(&format!(
            "{}: line 3: id 1 appears twice in frame 1 (first on line 1)",
            f.path().display()
        )),
        "{msg}"
    );
    // Detections all have id -1 and may share a frame.
    assert_eq!(read_detections(f.path()).unwrap().len(), 3);
}

#[test]
fn empty_and_missing_files() {
    for text in ["", "\n  \n"] {
        let f = write(text);
        let e = read_results(f.path()).unwrap_err();
        assert!(matches!(e, MotError::Empty { .. }));
        assert_eq!(
            e.to_string(),
            format!(
                "{}: file is empty (no MOTChallenge rows)",
                f.path().display()
            )
        );
    }
    let e = read_detections("/nonexistent/det.txt").unwrap_err();
    assert!(e.to_string().starts_with("/nonexistent/det.txt: "), "{e}");
    assert!(matches!(e, MotError::Data(DataError::Io { .. })), "{e}");
    // The command-level functions pass the same errors through.
    let good = write(GOOD);
    let bad = write("1,1,x,2,3,4\n");
    let e = evaluate_files(good.path(), bad.path())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&format!(
            "{}: line 1: column 3 (bb_left)",
            bad.path().display()
        )),
        "{e}"
    );
    let out = tempfile::tempdir().unwrap();
    let e = track_file(
        bad.path(),
        out.path().join("hyp.txt"),
        SortConfig::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains(": line 1: column 3"), "{e}");
    // A result file that cannot be written names it.
    let e = track_file(
        good.path(),
        out.path().join("no-such-folder").join("hyp.txt"),
        SortConfig::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no-such-folder"), "{e}");
}

#[test]
fn confidence_filter_follows_py_motmetrics() {
    // gt rows with conf 0 are MOT16 "ignore" rows, dropped with min_confidence = 1;
    // result rows with conf -1 are kept (py-motmetrics' default min_confidence = -1).
    let f = write("1,1,10,20,30,40,0,1,1\n1,2,10,20,30,40,1,1,1\n2,3,1,2,3,4,-1\n");
    let gt = read_ground_truth(f.path()).unwrap();
    assert_eq!(gt.iter().map(|r| r.id).collect::<Vec<_>>(), vec![2]);
    assert_eq!(read_results(f.path()).unwrap().len(), 3);
    assert_eq!(gt[0].extra, vec![1.0, 1.0]);
    assert_eq!(gt[0].line, 2);
}
