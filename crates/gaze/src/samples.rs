//! Reading gaze samples (`t_ns,x_px,y_px` CSV, any rate) and Neon's `scene_camera.json`.
//!
//! The reader is an iterator so that event detection can stream a file of any length in constant
//! memory. Every error names the file and the 1-based line, as the data stage does.

use gazenav_data::error::MonotonicCheck;
use gazenav_data::{Camera, DataError, Result};
use std::fs::File;
use std::io::{BufRead, BufReader, Lines};
use std::path::{Path, PathBuf};

/// One gaze sample as the detectors see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Timestamp, ns.
    pub t_ns: i64,
    /// Gaze point in (distorted) scene-camera pixels; None = missing (empty cell or NaN).
    pub point: Option<(f64, f64)>,
    /// Whether the tracker reported a blink at this sample.
    pub blink: bool,
    /// Whether the glasses were worn (true when the file has no `worn` column).
    pub worn: bool,
}

impl Sample {
    /// A worn, non-blink sample.
    pub fn new(t_ns: i64, point: Option<(f64, f64)>) -> Self {
        Sample {
            t_ns,
            point,
            blink: false,
            worn: true,
        }
    }

    /// From a recording's gaze sample (its blink id and worn flag carry over).
    pub fn from_gaze(g: &gazenav_data::GazeSample) -> Self {
        Sample {
            t_ns: g.t_ns,
            point: g.point,
            blink: g.blink_id.is_some(),
            worn: g.worn,
        }
    }
}

/// Column positions found in the header.
#[derive(Debug, Clone, Copy)]
struct Columns {
    t: usize,
    x: usize,
    y: usize,
    worn: Option<usize>,
    blink: Option<usize>,
}

/// Accepted column names: ours first, then Neon's Cloud export and gazenav's `gaze.csv`, so the
/// same command reads all three without conversion.
const T_NAMES: &[&str] = &["t_ns", "timestamp [ns]"];
const X_NAMES: &[&str] = &["x_px", "gaze x [px]"];
const Y_NAMES: &[&str] = &["y_px", "gaze y [px]"];
const WORN_NAMES: &[&str] = &["worn"];
const BLINK_NAMES: &[&str] = &["blink", "blink id", "blink_id"];

fn find(cols: &[String], names: &[&str]) -> Option<usize> {
    cols.iter().position(|c| names.contains(&c.as_str()))
}

/// Streams the samples of a CSV file whose header names `t_ns,x_px,y_px` (further columns are
/// ignored, except `worn` (0/1) and `blink` (non-empty and not 0 = blink)).
pub struct SampleReader {
    path: PathBuf,
    lines: Lines<BufReader<File>>,
    line: usize,
    cols: Columns,
    order: MonotonicCheck,
}

impl SampleReader {
    /// Opens `path` and validates its header.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let f = File::open(&path).map_err(|e| DataError::io(&path, e))?;
        let mut lines = BufReader::with_capacity(1 << 16, f).lines();
        let header = match lines.next() {
            Some(l) => l.map_err(|e| DataError::io(&path, e))?,
            None => {
                return Err(DataError::file(
                    &path,
                    "empty file (no header; expected t_ns,x_px,y_px)",
                ))
            }
        };
        let names: Vec<String> = header
            .trim_start_matches('\u{feff}')
            .split(',')
            .map(|s| s.trim().to_ascii_lowercase())
            .collect();
        if names.first().is_some_and(|n| n.parse::<f64>().is_ok()) {
            return Err(DataError::line(
                &path,
                1,
                "no header row (expected t_ns,x_px,y_px)",
            ));
        }
        let need = |names_: &[&str], what: &str| {
            find(&names, names_).ok_or_else(|| {
                DataError::line(
                    &path,
                    1,
                    format!(
                        "header {:?} has no {what} column (expected t_ns,x_px,y_px)",
                        header.trim_end()
                    ),
                )
            })
        };
        let cols = Columns {
            t: need(T_NAMES, "t_ns")?,
            x: need(X_NAMES, "x_px")?,
            y: need(Y_NAMES, "y_px")?,
            worn: find(&names, WORN_NAMES),
            blink: find(&names, BLINK_NAMES),
        };
        Ok(SampleReader {
            path,
            lines,
            line: 1,
            cols,
            order: MonotonicCheck::default(),
        })
    }

    fn parse(&mut self, l: &str) -> Result<Sample> {
        let n = self.line;
        let p: Vec<&str> = l.split(',').collect();
        let get = |i: usize, name: &str| {
            p.get(i).map(|s| s.trim()).ok_or_else(|| {
                DataError::line(
                    &self.path,
                    n,
                    format!("{} fields, no column {name}", p.len()),
                )
            })
        };
        let ts = get(self.cols.t, "t_ns")?;
        let t_ns: i64 = ts.parse().map_err(|_| {
            DataError::line(
                &self.path,
                n,
                format!("field t_ns: cannot parse {ts:?} as integer nanoseconds"),
            )
        })?;
        self.order
            .check(t_ns)
            .map_err(|m| DataError::line(&self.path, n, m.to_string()))?;
        let coord = |s: &str, name: &str| -> Result<Option<f64>> {
            if s.is_empty() {
                return Ok(None);
            }
            let v: f64 = s.parse().map_err(|_| {
                DataError::line(&self.path, n, format!("field {name}: cannot parse {s:?}"))
            })?;
            // NaN (and inf) mark missing data in many exports: not an error.
            Ok(v.is_finite().then_some(v))
        };
        let x = coord(get(self.cols.x, "x_px")?, "x_px")?;
        let y = coord(get(self.cols.y, "y_px")?, "y_px")?;
        let worn = match self.cols.worn {
            Some(i) => !matches!(get(i, "worn")?, "0" | "false"),
            None => true,
        };
        let blink = match self.cols.blink {
            Some(i) => !matches!(get(i, "blink")?, "" | "0" | "false"),
            None => false,
        };
        Ok(Sample {
            t_ns,
            point: x.zip(y),
            blink,
            worn,
        })
    }
}

impl Iterator for SampleReader {
    type Item = Result<Sample>;
    fn next(&mut self) -> Option<Result<Sample>> {
        loop {
            let l = match self.lines.next()? {
                Ok(l) => l,
                Err(e) => return Some(Err(DataError::io(&self.path, e))),
            };
            self.line += 1;
            if l.trim().is_empty() {
                continue;
            }
            return Some(self.parse(&l));
        }
    }
}

/// Neon's scene camera resolution, used when a camera file does not give one.
pub const NEON_SCENE_SIZE: (u32, u32) = (1600, 1200);

/// Reads a camera: Neon's `scene_camera.json` (`camera_matrix` 3×3, `dist_coefs` 1×N or N, optional
/// `width`/`height`, default 1600×1200) or a gazenav `Camera` object (`fx`, `fy`, `cx`, `cy`, ...)
/// as in `meta.json`.
pub fn read_camera(path: impl AsRef<Path>) -> Result<Camera> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| DataError::line(path, e.line(), e.to_string()))?;
    let v = v.get("camera").cloned().unwrap_or(v);
    if v.get("fx").is_some() {
        return serde_json::from_value(v)
            .map_err(|e| DataError::file(path, format!("camera: {e}")));
    }
    let Some(k) = v.get("camera_matrix") else {
        return Err(DataError::file(
            path,
            "no intrinsics: neither camera_matrix (Neon) nor fx/fy/cx/cy (gazenav)",
        ));
    };
    let k: Vec<Vec<f64>> = serde_json::from_value(k.clone())
        .map_err(|e| DataError::file(path, format!("camera_matrix: {e}")))?;
    if k.len() != 3 || k.iter().any(|r| r.len() != 3) {
        return Err(DataError::file(path, "camera_matrix is not 3×3"));
    }
    let dist: Vec<f64> = match v.get("dist_coefs") {
        None => vec![],
        Some(d) => {
            let flat: std::result::Result<Vec<f64>, _> = serde_json::from_value(d.clone());
            match flat {
                Ok(f) => f,
                Err(_) => {
                    let nested: Vec<Vec<f64>> = serde_json::from_value(d.clone())
                        .map_err(|e| DataError::file(path, format!("dist_coefs: {e}")))?;
                    nested.into_iter().flatten().collect()
                }
            }
        }
    };
    let dim = |name: &str, d: u32| {
        v.get(name)
            .and_then(serde_json::Value::as_u64)
            .map(|x| x as u32)
            .unwrap_or(d)
    };
    let (fx, fy, cx, cy) = (k[0][0], k[1][1], k[0][2], k[1][2]);
    if !(fx > 0.0 && fy > 0.0) {
        return Err(DataError::file(
            path,
            format!("camera_matrix has non-positive focal lengths ({fx}, {fy})"),
        ));
    }
    Ok(Camera {
        width: dim("width", NEON_SCENE_SIZE.0),
        height: dim("height", NEON_SCENE_SIZE.1),
        fx,
        fy,
        cx,
        cy,
        dist,
        height_m: None,
        pitch_deg: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::File::create(&p)
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
        p
    }

    #[test]
    fn reads_missing_and_nan_as_missing() {
        let d = tempfile::tempdir().unwrap();
        let p = write(d.path(), "s.csv", "t_ns,x_px,y_px\n0,1,2\n5,,\n10,NaN,3\n");
        let s: Vec<Sample> = SampleReader::open(&p)
            .unwrap()
            .collect::<Result<_>>()
            .unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(s[0].point, Some((1.0, 2.0)));
        assert_eq!(s[1].point, None);
        assert_eq!(s[2].point, None);
    }

    #[test]
    fn errors_name_file_and_line() {
        let d = tempfile::tempdir().unwrap();
        let p = write(d.path(), "s.csv", "t_ns,x_px,y_px\n0,1,2\n10,1,2\n5,1,2\n");
        let e = SampleReader::open(&p)
            .unwrap()
            .collect::<Result<Vec<_>>>()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.csv: line 4") && e.contains("non-monotonic"),
            "{e}"
        );
        let p = write(d.path(), "h.csv", "0,1,2\n");
        let e = SampleReader::open(&p).err().unwrap().to_string();
        assert!(
            e.contains("h.csv: line 1") && e.contains("no header"),
            "{e}"
        );
        let p = write(d.path(), "b.csv", "t_ns,x_px,y_px\n0,abc,2\n");
        let e = SampleReader::open(&p)
            .unwrap()
            .next()
            .unwrap()
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.csv: line 2") && e.contains("x_px"), "{e}");
        let e = SampleReader::open(d.path().join("nope.csv"))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("nope.csv"), "{e}");
    }

    #[test]
    fn camera_without_intrinsics_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let p = write(d.path(), "cam.json", "{\"serial_number\": \"1\"}");
        let e = read_camera(&p).unwrap_err().to_string();
        assert!(e.contains("cam.json") && e.contains("intrinsics"), "{e}");
        let p = write(d.path(), "bad.json", "{\n\"camera_matrix\": [1,\n");
        let e = read_camera(&p).unwrap_err().to_string();
        assert!(e.contains("bad.json: line"), "{e}");
        let p = write(
            d.path(),
            "ok.json",
            "{\"camera_matrix\":[[800,0,400],[0,800,300],[0,0,1]],\"dist_coefs\":[[0.1,0,0,0,0]]}",
        );
        let c = read_camera(&p).unwrap();
        assert_eq!((c.fx, c.cy, c.dist.len(), c.width), (800.0, 300.0, 5, 1600));
    }
}
