//! Neon's binary streams: packed little-endian `.raw` records described by a `.dtype` file, with
//! a sibling `.time` file of int64 nanosecond timestamps.

use crate::error::{DataError, Result};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// A numpy scalar type as named in `.dtype` files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// `uint8`
    U8,
    /// `int32`
    I32,
    /// `int64`
    I64,
    /// `float32`
    F32,
    /// `float64`
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "uint8" | "u1" | "<u1" => Scalar::U8,
            "int32" | "i4" | "<i4" => Scalar::I32,
            "int64" | "i8" | "<i8" => Scalar::I64,
            "float32" | "f4" | "<f4" => Scalar::F32,
            "float64" | "f8" | "<f8" => Scalar::F64,
            _ => return None,
        })
    }
    /// Size in bytes.
    pub fn size(self) -> usize {
        match self {
            Scalar::U8 => 1,
            Scalar::I32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::F64 => 8,
        }
    }
}

/// A packed record layout: field names, types and byte offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    fields: Vec<(String, Scalar, usize)>,
    size: usize,
}

impl Layout {
    /// A layout from `(name, type)` pairs, packed without padding.
    pub fn new(fields: &[(&str, Scalar)]) -> Layout {
        let mut off = 0;
        let mut v = Vec::new();
        for (n, t) in fields {
            v.push((n.to_string(), *t, off));
            off += t.size();
        }
        Layout {
            fields: v,
            size: off,
        }
    }

    /// Parses a `.dtype` file: a Python list of `("name", "type")` tuples.
    pub fn parse_dtype(path: &Path) -> Result<Layout> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        let mut fields = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let l = line.trim();
            if l.is_empty() || l == "[" || l == "]" {
                continue;
            }
            let quoted: Vec<&str> = l.split('"').skip(1).step_by(2).collect();
            let quoted = if quoted.len() == 2 {
                quoted
            } else {
                l.split('\'').skip(1).step_by(2).collect()
            };
            if quoted.len() != 2 {
                return Err(DataError::line(
                    path,
                    i + 1,
                    format!("expected (\"name\", \"type\"), got {l:?}"),
                ));
            }
            let t = Scalar::parse(quoted[1]).ok_or_else(|| {
                DataError::line(path, i + 1, format!("unsupported type {:?}", quoted[1]))
            })?;
            fields.push((quoted[0].to_string(), t));
        }
        if fields.is_empty() {
            return Err(DataError::file(path, "no fields"));
        }
        let refs: Vec<(&str, Scalar)> = fields.iter().map(|(n, t)| (n.as_str(), *t)).collect();
        Ok(Layout::new(&refs))
    }

    /// The layout from `dtype_path` if that file exists, else `default`; the fields in
    /// `required` must be present.
    pub fn load_or(dtype_path: &Path, default: Layout, required: &[&str]) -> Result<Layout> {
        let layout = if dtype_path.exists() {
            Layout::parse_dtype(dtype_path)?
        } else {
            default
        };
        for r in required {
            if layout.offset(r).is_none() {
                return Err(DataError::file(
                    dtype_path,
                    format!("field {r:?} missing from the record layout"),
                ));
            }
        }
        Ok(layout)
    }

    /// Record size in bytes.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Byte offset and type of a field.
    pub fn offset(&self, name: &str) -> Option<(usize, Scalar)> {
        self.fields
            .iter()
            .find(|(n, _, _)| n == name)
            .map(|(_, t, o)| (*o, *t))
    }

    /// Reads a field of a record as f64.
    pub fn get_f64(&self, rec: &[u8], name: &str) -> f64 {
        let (o, t) = self.offset(name).expect("field checked at load");
        let b = &rec[o..o + t.size()];
        match t {
            Scalar::U8 => b[0] as f64,
            Scalar::I32 => i32::from_le_bytes(b.try_into().unwrap()) as f64,
            Scalar::I64 => i64::from_le_bytes(b.try_into().unwrap()) as f64,
            Scalar::F32 => f32::from_le_bytes(b.try_into().unwrap()) as f64,
            Scalar::F64 => f64::from_le_bytes(b.try_into().unwrap()),
        }
    }

    /// Reads an integer field of a record exactly.
    pub fn get_i64(&self, rec: &[u8], name: &str) -> i64 {
        let (o, t) = self.offset(name).expect("field checked at load");
        let b = &rec[o..o + t.size()];
        match t {
            Scalar::U8 => b[0] as i64,
            Scalar::I32 => i32::from_le_bytes(b.try_into().unwrap()) as i64,
            Scalar::I64 => i64::from_le_bytes(b.try_into().unwrap()),
            Scalar::F32 => f32::from_le_bytes(b.try_into().unwrap()) as i64,
            Scalar::F64 => f64::from_le_bytes(b.try_into().unwrap()) as i64,
        }
    }
}

fn file_len(path: &Path) -> Result<u64> {
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|e| DataError::io(path, e))
}

/// Checks that a file is a whole number of `record` bytes; returns the number of records.
pub fn record_count(path: &Path, record: usize) -> Result<usize> {
    let len = file_len(path)?;
    if len % record as u64 != 0 {
        return Err(DataError::file(
            path,
            format!("size {len} B is not a whole number of {record}-byte records (record {} is truncated)", len / record as u64),
        ));
    }
    Ok((len / record as u64) as usize)
}

/// Streams packed records one at a time.
pub struct RawReader {
    path: PathBuf,
    inner: BufReader<File>,
    buf: Vec<u8>,
    index: usize,
    count: usize,
}

impl RawReader {
    /// Opens `path`, checking its size against the record size.
    pub fn open(path: &Path, record: usize) -> Result<RawReader> {
        let count = record_count(path, record)?;
        let f = File::open(path).map_err(|e| DataError::io(path, e))?;
        Ok(RawReader {
            path: path.to_path_buf(),
            inner: BufReader::with_capacity(1 << 16, f),
            buf: vec![0; record],
            index: 0,
            count,
        })
    }
    /// Number of records in the file.
    pub fn len(&self) -> usize {
        self.count
    }
    /// Whether the file has no records.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// Reads at most the first `n` records (the trailing ones are left unread).
    pub fn limit(&mut self, n: usize) {
        self.count = self.count.min(n);
    }
    /// The next record and its index, or None at the end.
    pub fn next_record(&mut self) -> Result<Option<(usize, &[u8])>> {
        if self.index >= self.count {
            return Ok(None);
        }
        self.inner
            .read_exact(&mut self.buf)
            .map_err(|e| DataError::io(&self.path, e))?;
        self.index += 1;
        Ok(Some((self.index - 1, &self.buf)))
    }
}

/// Streams a `.time` file: int64 ns, strictly increasing.
pub struct TimeReader {
    raw: RawReader,
    order: crate::error::MonotonicCheck,
}

impl TimeReader {
    /// Opens a `.time` file.
    pub fn open(path: &Path) -> Result<TimeReader> {
        Ok(TimeReader {
            raw: RawReader::open(path, 8)?,
            order: Default::default(),
        })
    }
    /// Number of timestamps.
    pub fn len(&self) -> usize {
        self.raw.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.raw.is_empty()
    }
    /// Reads at most the first `n` timestamps.
    pub fn limit(&mut self, n: usize) {
        self.raw.limit(n);
    }
    /// The next timestamp, validated.
    pub fn next_time(&mut self) -> Result<Option<i64>> {
        let path = self.raw.path.clone();
        match self.raw.next_record()? {
            None => Ok(None),
            Some((i, b)) => {
                let t = i64::from_le_bytes(b.try_into().unwrap());
                self.order
                    .check(t)
                    .map_err(|m| DataError::record(&path, i, m.to_string()))?;
                Ok(Some(t))
            }
        }
    }
    /// Reads all timestamps (for small streams: frames, events).
    pub fn read_all(path: &Path) -> Result<Vec<i64>> {
        let mut r = TimeReader::open(path)?;
        let mut v = Vec::with_capacity(r.len());
        while let Some(t) = r.next_time()? {
            v.push(t);
        }
        Ok(v)
    }
}

/// How many records a data file and its timestamps may differ by and still be read (see
/// [`paired_length`]).
///
/// One: every `worn` file of the real multi-part recording in `shared/data/gaze` (the 200 Hz one
/// and each part) holds exactly one record more than its timestamps, as the device wrote it,
/// while a larger difference means the files do not belong together (a part or a stream from
/// another recording, a file cut far from its end) and stays an error.
pub const TRAILING_RECORDS_TOLERATED: usize = 1;

/// The number of records to read from a data file of `data_n` records paired with `time_n`
/// timestamps, and the warning to record when they differ.
///
/// Pupil Labs' own loader (pl-neon-recording 2.1.6) pairs the first `min(time_n, data_n)` records
/// of every stream whatever the difference; gazenav does the same, with a warning naming both
/// files and both counts, when they differ by at most [`TRAILING_RECORDS_TOLERATED`], and refuses
/// a larger mismatch naming the same.
pub fn paired_length(
    data: &Path,
    data_n: usize,
    time: &Path,
    time_n: usize,
) -> Result<(usize, Option<String>)> {
    if data_n == time_n {
        return Ok((data_n, None));
    }
    let what = format!(
        "{data_n} records but {} holds {time_n} timestamps",
        time.display()
    );
    if data_n.abs_diff(time_n) > TRAILING_RECORDS_TOLERATED {
        return Err(DataError::file(data, format!("{what} (length mismatch)")));
    }
    let n = data_n.min(time_n);
    Ok((
        n,
        Some(format!(
            "{}: {what}; the first {n} of each are paired, the unpaired trailing one is dropped (as Pupil Labs' loader does)",
            data.display()
        )),
    ))
}
