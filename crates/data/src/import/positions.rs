//! Walker position logs (UWB or any tracker) as CSV with a column mapping and a clock offset.

use super::columns::ColumnCsv;
use crate::error::{DataError, MonotonicCheck, Result};
use crate::format::RecordingWriter;
use crate::types::Position;
use std::path::PathBuf;

/// Unit of the time column of a position log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Nanoseconds.
    Ns,
    /// Microseconds.
    Us,
    /// Milliseconds.
    Ms,
    /// Seconds (may be fractional).
    S,
}

impl TimeUnit {
    fn ns_per_unit(self) -> f64 {
        match self {
            TimeUnit::Ns => 1.0,
            TimeUnit::Us => 1e3,
            TimeUnit::Ms => 1e6,
            TimeUnit::S => 1e9,
        }
    }
}

impl std::str::FromStr for TimeUnit {
    type Err = crate::error::UnknownName;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Ok(match s {
            "ns" => TimeUnit::Ns,
            "us" => TimeUnit::Us,
            "ms" => TimeUnit::Ms,
            "s" => TimeUnit::S,
            _ => {
                return Err(crate::error::UnknownName::new(
                    "time unit",
                    s,
                    "ns, us, ms, s",
                ))
            }
        })
    }
}

/// A malformed column mapping ([`PositionsCsv::with_mapping`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MappingError {
    /// A comma-separated part is not of the form `key=column`.
    #[error("column mapping {0:?}: expected key=column")]
    NotKeyValue(String),
    /// A key other than `t`, `x` or `y`.
    #[error("column mapping: unknown key {0:?} (t, x, y)")]
    UnknownKey(String),
}

/// How to read a position log.
#[derive(Debug, Clone)]
pub struct PositionsCsv {
    /// The CSV file.
    pub path: PathBuf,
    /// Time column (None: try `t_ns`, `timestamp [ns]`, `timestamp`, `time`, `t`).
    pub t_col: Option<String>,
    /// x column (None: `x_m`, `x`).
    pub x_col: Option<String>,
    /// y column (None: `y_m`, `y`).
    pub y_col: Option<String>,
    /// Unit of the time column.
    pub unit: TimeUnit,
    /// Added to every converted timestamp to bring it onto the gaze clock, ns.
    pub clock_offset_ns: i64,
    /// Multiplies coordinates into metres (e.g. 0.001 for millimetres).
    pub scale: f64,
}

impl PositionsCsv {
    /// Default mapping for `path`: auto-detected columns, ns, no offset, metres.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        PositionsCsv {
            path: path.into(),
            t_col: None,
            x_col: None,
            y_col: None,
            unit: TimeUnit::Ns,
            clock_offset_ns: 0,
            scale: 1.0,
        }
    }

    /// Applies a mapping such as `t=time,x=pos_x,y=pos_y`.
    pub fn with_mapping(mut self, mapping: &str) -> std::result::Result<Self, MappingError> {
        for part in mapping.split(',').filter(|p| !p.trim().is_empty()) {
            let (k, v) = part
                .split_once('=')
                .ok_or_else(|| MappingError::NotKeyValue(part.to_string()))?;
            let v = Some(v.trim().to_string());
            match k.trim() {
                "t" => self.t_col = v,
                "x" => self.x_col = v,
                "y" => self.y_col = v,
                other => return Err(MappingError::UnknownKey(other.to_string())),
            }
        }
        Ok(self)
    }

    fn col(c: &ColumnCsv, given: &Option<String>, defaults: &[&str]) -> Result<usize> {
        match given {
            Some(n) => c.require(&[n.as_str()]),
            None => c.require(defaults),
        }
    }

    /// Reads every position, converted to ns on the gaze clock and metres.
    pub fn for_each(&self, mut f: impl FnMut(Position) -> Result<()>) -> Result<usize> {
        let mut c = ColumnCsv::open(&self.path)?;
        let t = Self::col(
            &c,
            &self.t_col,
            &["t_ns", "timestamp [ns]", "timestamp", "time", "t"],
        )?;
        let x = Self::col(&c, &self.x_col, &["x_m", "x [m]", "x"])?;
        let y = Self::col(&c, &self.y_col, &["y_m", "y [m]", "y"])?;
        let mut order = MonotonicCheck::default();
        let mut n = 0;
        while c.next_row()? {
            let raw = if self.unit == TimeUnit::Ns {
                c.parse_ns(t)?
            } else {
                let ns = (c.parse_finite(t)? * self.unit.ns_per_unit()).round();
                if ns.abs() >= 9.2e18 {
                    return Err(c.error(format!("timestamp {ns:e} ns is beyond ±9.2e18 ns")));
                }
                ns as i64
            };
            // AFL++ found the plain `+` overflowing (a panic with overflow checks).
            let t_ns = raw.checked_add(self.clock_offset_ns).ok_or_else(|| {
                c.error(format!(
                    "timestamp {raw} ns + clock offset {} ns is beyond ±9.2e18 ns",
                    self.clock_offset_ns
                ))
            })?;
            order.check(t_ns).map_err(|m| c.error(m.to_string()))?;
            let p = Position {
                t_ns,
                x_m: c.parse_finite(x)? * self.scale,
                y_m: c.parse_finite(y)? * self.scale,
            };
            f(p)?;
            n += 1;
        }
        if n == 0 {
            return Err(DataError::file(&self.path, "no position rows"));
        }
        Ok(n)
    }

    /// Streams the positions into a recording.
    pub fn import_into(&self, w: &mut RecordingWriter) -> Result<usize> {
        self.for_each(|p| w.position(&p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_errors_name_the_part_or_key() {
        let e = PositionsCsv::new("p.csv")
            .with_mapping("t=time,xpos")
            .unwrap_err();
        assert_eq!(e, MappingError::NotKeyValue("xpos".into()));
        assert_eq!(
            e.to_string(),
            "column mapping \"xpos\": expected key=column"
        );
        let e = PositionsCsv::new("p.csv")
            .with_mapping("z=height")
            .unwrap_err();
        assert_eq!(e.to_string(), "column mapping: unknown key \"z\" (t, x, y)");
        assert!("h"
            .parse::<TimeUnit>()
            .unwrap_err()
            .to_string()
            .contains("\"h\""));
    }
}
