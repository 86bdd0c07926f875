//! CSV files read by header name (exports reorder and add columns between versions), with
//! errors that name the file, line and column.

use crate::error::{DataError, Result};
use std::path::{Path, PathBuf};

/// A CSV file whose columns are found by header name.
pub struct ColumnCsv {
    path: PathBuf,
    reader: csv::Reader<std::io::BufReader<std::fs::File>>,
    headers: Vec<String>,
    record: csv::StringRecord,
    line: usize,
}

impl ColumnCsv {
    /// Opens a CSV file with a header row. The delimiter is `,` unless the header contains `;`
    /// and no `,` (European spreadsheet exports).
    pub fn open(path: &Path) -> Result<ColumnCsv> {
        let first = {
            use std::io::BufRead;
            let f = std::fs::File::open(path)
                .map_err(|e| DataError::unreadable(path, "CSV file", e))?;
            let mut l = String::new();
            std::io::BufReader::new(f)
                .read_line(&mut l)
                .map_err(|e| DataError::io(path, e))?;
            l
        };
        if first.trim().is_empty() {
            return Err(DataError::file(path, "empty file (no header row)"));
        }
        let delim = if first.contains(';') && !first.contains(',') {
            b';'
        } else {
            b','
        };
        let f = std::fs::File::open(path).map_err(|e| DataError::io(path, e))?;
        let mut reader = csv::ReaderBuilder::new()
            .delimiter(delim)
            .flexible(true)
            .from_reader(std::io::BufReader::new(f));
        let headers = reader
            .headers()
            .map_err(|e| DataError::line(path, 1, format!("header: {e}")))?
            .iter()
            .map(|h| h.trim().trim_start_matches('\u{feff}').to_string())
            .collect();
        Ok(ColumnCsv {
            path: path.to_path_buf(),
            reader,
            headers,
            record: csv::StringRecord::new(),
            line: 1,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Index of the first header among `names` (case-insensitive), or None.
    pub fn find(&self, names: &[&str]) -> Option<usize> {
        names
            .iter()
            .find_map(|n| self.headers.iter().position(|h| h.eq_ignore_ascii_case(n)))
    }

    /// Index of a mandatory column.
    pub fn require(&self, names: &[&str]) -> Result<usize> {
        self.find(names).ok_or_else(|| {
            DataError::line(
                &self.path,
                1,
                format!("no column {:?} in header {:?}", names[0], self.headers),
            )
        })
    }

    /// Advances to the next row; false at the end. Rows with a different field count are errors.
    pub fn next_row(&mut self) -> Result<bool> {
        match self.reader.read_record(&mut self.record) {
            Ok(true) => {
                self.line = self
                    .record
                    .position()
                    .map(|p| p.line() as usize)
                    .unwrap_or(self.line + 1);
                if self.record.len() != self.headers.len() {
                    return Err(DataError::line(
                        &self.path,
                        self.line,
                        format!(
                            "{} fields, header has {}",
                            self.record.len(),
                            self.headers.len()
                        ),
                    ));
                }
                Ok(true)
            }
            Ok(false) => Ok(false),
            Err(e) => Err(DataError::line(
                &self.path,
                e.position()
                    .map(|p| p.line() as usize)
                    .unwrap_or(self.line + 1),
                e.to_string(),
            )),
        }
    }

    /// 1-based line of the current row.
    pub fn line(&self) -> usize {
        self.line
    }

    /// Raw text of column `i` of the current row.
    pub fn text(&self, i: usize) -> &str {
        self.record.get(i).unwrap_or("").trim()
    }

    /// An error about the current row.
    pub fn error(&self, msg: impl Into<String>) -> DataError {
        DataError::line(&self.path, self.line, msg)
    }

    /// Parses column `i` of the current row.
    pub fn parse<T: std::str::FromStr>(&self, i: usize) -> Result<T> {
        let s = self.text(i);
        s.parse()
            .map_err(|_| self.error(format!("column {:?}: cannot parse {s:?}", self.headers[i])))
    }

    /// Parses column `i`, empty = None.
    pub fn parse_opt<T: std::str::FromStr>(&self, i: usize) -> Result<Option<T>> {
        if self.text(i).is_empty() {
            Ok(None)
        } else {
            self.parse(i).map(Some)
        }
    }

    /// Parses an integer nanosecond timestamp; also accepts a float in exponent form.
    pub fn parse_ns(&self, i: usize) -> Result<i64> {
        let s = self.text(i);
        if let Ok(v) = s.parse::<i64>() {
            return Ok(v);
        }
        match s.parse::<f64>() {
            // Beyond ±2^63 the cast would saturate silently to another timestamp.
            Ok(v) if v.is_finite() && v.abs() < 9.2e18 => Ok(v.round() as i64),
            _ => Err(self.error(format!(
                "column {:?}: cannot parse timestamp {s:?}",
                self.headers[i]
            ))),
        }
    }

    /// Parses a finite float.
    pub fn parse_finite(&self, i: usize) -> Result<f64> {
        let v: f64 = self.parse(i)?;
        if !v.is_finite() {
            return Err(self.error(format!(
                "column {:?}: not a finite number ({v})",
                self.headers[i]
            )));
        }
        Ok(v)
    }
}
