//! MOTChallenge text files: detections (`det.txt`), ground truth (`gt.txt`) and tracker results.
//!
//! Every line is `frame, id, bb_left, bb_top, bb_width, bb_height[, conf[, x/class[, y/visibility[, z]]]]`
//! (6 to 10 comma-separated numbers; whitespace-separated lines are accepted too, as py-motmetrics'
//! reader accepts them). Frames are 1-based; boxes are in pixels.
//!
//! Which rows count follows py-motmetrics' `mm.io.loadtxt(fmt="mot16")`: every row whose
//! confidence is at least `min_confidence` is kept. py-motmetrics' own MOTChallenge evaluation
//! (`apps/eval_motchallenge.py`) loads ground truth with `min_confidence = 1`, which drops the
//! "ignore" rows (conf 0) of MOT16/17/20 ground truth, and hypotheses with the default −1, which
//! keeps everything (tracker results often write conf −1). [`read_ground_truth`] and
//! [`read_results`] use these defaults. The class and visibility columns are not used for
//! filtering, exactly as in py-motmetrics (the MOT16 devkit's distractor handling is not part of
//! it). The MOT15 fixture's ground truth has conf 1 on every row, so nothing is dropped there.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::bbox::BBox;
use gazenav_data::DataError;

/// One row of a MOTChallenge file.
#[derive(Debug, Clone, PartialEq)]
pub struct MotRow {
    /// Frame number (1-based).
    pub frame: u32,
    /// Object / track id (−1 in detection files).
    pub id: i64,
    /// `bb_left`.
    pub left: f64,
    /// `bb_top`.
    pub top: f64,
    /// `bb_width`.
    pub width: f64,
    /// `bb_height`.
    pub height: f64,
    /// Confidence (detector score, gt's "consider" flag, or −1); 1 when the column is absent.
    pub conf: f64,
    /// Columns 8 to 10 as given (class/visibility in MOT16+ gt, world x/y/z in MOT15), if present.
    pub extra: Vec<f64>,
    /// 1-based line number in the file it was read from (0 for rows made in memory).
    pub line: usize,
}

impl MotRow {
    /// The row's box in corner form.
    pub fn bbox(&self) -> BBox {
        BBox::from_ltwh(self.left, self.top, self.width, self.height)
    }
}

/// Why a MOTChallenge file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum MotError {
    /// The file could not be read or written ([`DataError::Io`]), or a line is malformed
    /// ([`DataError::Line`], with the 1-based line number); the message names the file.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The file has no data rows.
    #[error("{}: file is empty (no MOTChallenge rows)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// The largest frame number accepted: 9¼ hours at 30 fps, where MOTChallenge's longest sequence
/// has 3,315 frames. [`group_by_frame`] (and so SORT and the metrics) holds one entry per frame up
/// to the largest, so without a bound a one-line file naming frame 111111117 made it allocate
/// 2.7 GB (found by AFL++, `docs/fuzzing.md`); with it, at most 24 MB.
pub const MAX_FRAME: u32 = 1_000_000;

/// What kind of MOTChallenge file is being read; decides the checks and the default filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotKind {
    /// `det.txt`: ids are −1 and may repeat within a frame.
    Detections,
    /// `gt.txt`: one row per object and frame.
    GroundTruth,
    /// Tracker output: one row per track and frame.
    Results,
}

/// Parses MOTChallenge text. `path` is only used in error messages.
///
/// Rows with `conf < min_confidence` are dropped (after checking they are well formed). Blank
/// lines are skipped. For ground truth and results a repeated `(frame, id)` is an error, since
/// both py-motmetrics and the MOTChallenge devkit assume ids are unique within a frame.
pub fn parse_mot(
    text: &str,
    path: &Path,
    kind: MotKind,
    min_confidence: f64,
) -> Result<Vec<MotRow>, MotError> {
    let err = |line: usize, msg: String| MotError::from(DataError::line(path, line, msg));
    let mut rows = Vec::new();
    let mut seen: std::collections::HashMap<(u32, i64), usize> = std::collections::HashMap::new();
    let mut any = false;
    for (idx, raw) in text.lines().enumerate() {
        let lineno = idx + 1;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        any = true;
        let fields: Vec<&str> = if line.contains(',') {
            line.split(',').map(str::trim).collect()
        } else {
            line.split_whitespace().collect()
        };
        if fields.len() < 6 || fields.len() > 10 {
            return Err(err(
                lineno,
                format!("expected 6 to 10 comma-separated columns (frame,id,left,top,width,height,...), found {}", fields.len()),
            ));
        }
        const NAMES: [&str; 10] = [
            "frame",
            "id",
            "bb_left",
            "bb_top",
            "bb_width",
            "bb_height",
            "conf",
            "x",
            "y",
            "z",
        ];
        let mut vals = [0.0f64; 10];
        for (k, f) in fields.iter().enumerate() {
            if f.is_empty() {
                return Err(err(
                    lineno,
                    format!("column {} ({}) is empty", k + 1, NAMES[k]),
                ));
            }
            let v: f64 = f.parse().map_err(|_| {
                err(
                    lineno,
                    format!("column {} ({}) is not a number: {f:?}", k + 1, NAMES[k]),
                )
            })?;
            if !v.is_finite() {
                return Err(err(
                    lineno,
                    format!("column {} ({}) is not finite: {f:?}", k + 1, NAMES[k]),
                ));
            }
            vals[k] = v;
        }
        let (frame, id) = (vals[0], vals[1]);
        if frame.fract() != 0.0 || frame < 1.0 {
            return Err(err(
                lineno,
                format!(
                    "frame must be a positive integer (frames are 1-based), found {}",
                    fields[0]
                ),
            ));
        }
        if frame > f64::from(MAX_FRAME) {
            return Err(err(
                lineno,
                format!(
                    "frame {} is beyond the last frame gazenav reads ({MAX_FRAME})",
                    fields[0]
                ),
            ));
        }
        if id.fract() != 0.0 || id.abs() > 9.0e15 {
            return Err(err(
                lineno,
                format!("id must be an integer, found {}", fields[1]),
            ));
        }
        if vals[4] < 0.0 || vals[5] < 0.0 {
            return Err(err(
                lineno,
                format!(
                    "box width and height must not be negative, found {} x {}",
                    fields[4], fields[5]
                ),
            ));
        }
        let row = MotRow {
            frame: frame as u32,
            id: id as i64,
            left: vals[2],
            top: vals[3],
            width: vals[4],
            height: vals[5],
            conf: if fields.len() > 6 { vals[6] } else { 1.0 },
            extra: vals[7..fields.len().max(7)].to_vec(),
            line: lineno,
        };
        if kind != MotKind::Detections {
            if let Some(first) = seen.insert((row.frame, row.id), lineno) {
                return Err(err(
                    lineno,
                    format!(
                        "id {} appears twice in frame {} (first on line {first})",
                        row.id, row.frame
                    ),
                ));
            }
        }
        if row.conf >= min_confidence {
            rows.push(row);
        }
    }
    if !any {
        return Err(MotError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(rows)
}

/// Reads and parses a MOTChallenge file (see [`parse_mot`]).
pub fn read_mot(
    path: impl AsRef<Path>,
    kind: MotKind,
    min_confidence: f64,
) -> Result<Vec<MotRow>, MotError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    parse_mot(&text, path, kind, min_confidence)
}

/// Reads `det.txt`, keeping every detection (SORT's demo applies no score threshold).
pub fn read_detections(path: impl AsRef<Path>) -> Result<Vec<MotRow>, MotError> {
    read_mot(path, MotKind::Detections, f64::NEG_INFINITY)
}

/// Reads `gt.txt` with py-motmetrics' MOTChallenge evaluation filter (`conf >= 1`).
pub fn read_ground_truth(path: impl AsRef<Path>) -> Result<Vec<MotRow>, MotError> {
    read_mot(path, MotKind::GroundTruth, 1.0)
}

/// Reads a tracker result file, keeping every row (py-motmetrics' default `min_confidence = -1`
/// keeps conf −1, which is what trackers usually write).
pub fn read_results(path: impl AsRef<Path>) -> Result<Vec<MotRow>, MotError> {
    read_mot(path, MotKind::Results, -1.0)
}

/// Formats tracker results the way sort.py writes them:
/// `frame,id,left,top,width,height,1,-1,-1,-1` with two decimals.
pub fn format_results(rows: &[MotRow]) -> String {
    let mut s = String::with_capacity(rows.len() * 48);
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{:.2},{:.2},{:.2},{:.2},1,-1,-1,-1",
            r.frame, r.id, r.left, r.top, r.width, r.height
        );
    }
    s
}

/// Writes tracker results (see [`format_results`]) atomically ([`gazenav_data::write_atomic`]):
/// an interrupted run leaves the old file or none, never a part.
pub fn write_results(path: impl AsRef<Path>, rows: &[MotRow]) -> Result<(), MotError> {
    Ok(gazenav_data::write_atomic(
        path.as_ref(),
        format_results(rows).as_bytes(),
    )?)
}

/// Groups rows by frame: entry `f - 1` holds the rows of frame `f`, for frames 1 to the largest
/// frame present (so frames without rows are present and empty), keeping file order.
pub fn group_by_frame(rows: &[MotRow]) -> Vec<Vec<&MotRow>> {
    let max = rows.iter().map(|r| r.frame).max().unwrap_or(0) as usize;
    let mut out = vec![Vec::new(); max];
    for r in rows {
        out[r.frame as usize - 1].push(r);
    }
    out
}
