//! Malformed ETH/UCY files give errors naming the file and the line.

use std::io::Write;

use gazenav_data::DataError;
use gazenav_traj::ethucy::{read_file, EthUcyError};

fn write(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".txt").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

fn err_of(text: &str) -> (String, String) {
    let f = write(text);
    let e = read_file(f.path()).unwrap_err();
    (e.to_string(), f.path().display().to_string())
}

#[test]
fn malformed_lines_name_file_and_line() {
    let cases = [
        ("0\t1\t1.0\t2.0\n10\t1\t1.5\n", 2, "expected 4"),
        (
            "0\t1\t1.0\t2.0\n10\t1\tabc\t2.0\n",
            2,
            "column 3 (x) is not a number",
        ),
        ("0\t1\t1.0\t2.0\n\n10\t1\t1.0\t2.0\t7\n", 3, "found 5"),
        ("0\t1\t1.0\tnan\n", 1, "not finite"),
    ];
    for (text, line, what) in cases {
        let (msg, path) = err_of(text);
        assert!(msg.starts_with(&format!("{path}: line {line}: ")), "{msg}");
        assert!(msg.contains(what), "{msg}");
    }
}

#[test]
fn pedestrian_jumping_frames_is_an_error() {
    let text =
        "0\t1\t1.0\t2.0\n0\t2\t5.0\t5.0\n10\t1\t1.1\t2.0\n10\t2\t5.0\t5.1\n30\t1\t1.3\t2.0\n";
    let (msg, path) = err_of(text);
    assert!(msg.starts_with(&format!("{path}: line 5: ")), "{msg}");
    assert!(
        msg.contains("pedestrian 1 jumps to frame 30 after frame 10 (line 3)"),
        "{msg}"
    );
    // Going back in time or repeating a frame.
    let (msg, _) = err_of("10\t1\t1.0\t2.0\n10\t1\t1.0\t2.0\n");
    assert!(
        msg.contains(": line 2: pedestrian 1 goes back to frame 10"),
        "{msg}"
    );
}

#[test]
fn empty_and_missing_files() {
    let f = write("\n\n");
    let e = read_file(f.path()).unwrap_err();
    assert!(matches!(e, EthUcyError::Empty { .. }));
    assert!(
        e.to_string().contains(&f.path().display().to_string()) && e.to_string().contains("empty")
    );
    let e = read_file("/nonexistent/x.txt").unwrap_err();
    assert!(e.to_string().starts_with("/nonexistent/x.txt: "), "{e}");
    assert!(matches!(e, EthUcyError::Data(DataError::Io { .. })), "{e}");
}
