//! Errors that name the file, the record or line, and what is wrong.

use std::path::{Path, PathBuf};

/// Every failure of the data stage. Each variant carries the path it concerns, so a message read
/// by a user always says which file to look at.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The operating system refused a read or write.
    #[error("{path}: {source}")]
    Io {
        /// File or folder concerned.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A mandatory file is absent.
    #[error("{path}: missing mandatory file ({what})")]
    Missing {
        /// Path that was expected.
        path: PathBuf,
        /// What the file should have held.
        what: String,
    },
    /// A binary record (0-based index) is invalid.
    #[error("{path}: record {record}: {msg}")]
    Record {
        /// File concerned.
        path: PathBuf,
        /// 0-based record index.
        record: usize,
        /// What is wrong.
        msg: String,
    },
    /// A text line (1-based, counting the header) is invalid.
    #[error("{path}: line {line}: {msg}")]
    Line {
        /// File concerned.
        path: PathBuf,
        /// 1-based line number as an editor shows it.
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// The file as a whole is invalid (wrong size, bad JSON structure, missing column...).
    #[error("{path}: {msg}")]
    File {
        /// File concerned.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
}

/// Result alias of the data stage.
pub type Result<T> = std::result::Result<T, DataError>;

impl DataError {
    /// Wraps an I/O error with its path.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        DataError::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
    /// A problem with a whole file.
    pub fn file(path: impl AsRef<Path>, msg: impl Into<String>) -> Self {
        DataError::File {
            path: path.as_ref().to_path_buf(),
            msg: msg.into(),
        }
    }
    /// A problem with one text line (1-based).
    pub fn line(path: impl AsRef<Path>, line: usize, msg: impl Into<String>) -> Self {
        DataError::Line {
            path: path.as_ref().to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    /// A problem with one binary record (0-based).
    pub fn record(path: impl AsRef<Path>, record: usize, msg: impl Into<String>) -> Self {
        DataError::Record {
            path: path.as_ref().to_path_buf(),
            record,
            msg: msg.into(),
        }
    }
    /// The error for a mandatory file that could not be read: [`DataError::Missing`] (saying
    /// what it should hold) when it does not exist, else [`DataError::Io`].
    pub fn unreadable(path: impl AsRef<Path>, what: &str, e: std::io::Error) -> Self {
        if e.kind() == std::io::ErrorKind::NotFound {
            DataError::missing(path, what)
        } else {
            DataError::io(path, e)
        }
    }
    /// A mandatory file is absent.
    pub fn missing(path: impl AsRef<Path>, what: impl Into<String>) -> Self {
        DataError::Missing {
            path: path.as_ref().to_path_buf(),
            what: what.into(),
        }
    }
}

/// A name (command-line value, file field) that is none of the accepted ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} {name:?} ({expected})")]
pub struct UnknownName {
    /// What the name should have named, e.g. `scenario` or `time unit`.
    pub what: &'static str,
    /// The name as given.
    pub name: String,
    /// The accepted names, comma-separated, for the message.
    pub expected: &'static str,
}

impl UnknownName {
    /// `name` is not a valid `what`; `expected` lists the valid ones.
    pub fn new(what: &'static str, name: &str, expected: &'static str) -> Self {
        UnknownName {
            what,
            name: name.to_string(),
            expected,
        }
    }
}

/// A timestamp that does not come strictly after the one before it ([`MonotonicCheck`]). The
/// caller wraps it with the file and line or record ([`DataError::line`], [`DataError::record`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum OrderError {
    /// The same timestamp twice in a row.
    #[error("duplicated timestamp {t_ns} ns")]
    Duplicate {
        /// The repeated timestamp, ns.
        t_ns: i64,
    },
    /// A timestamp earlier than the one before it.
    #[error("non-monotonic timestamp {t_ns} ns after {prev_ns} ns")]
    Backwards {
        /// The offending timestamp, ns.
        t_ns: i64,
        /// The timestamp before it, ns.
        prev_ns: i64,
    },
}

/// Checks that timestamps are strictly increasing, one at a time, so streams can be validated
/// while they are read.
#[derive(Debug, Default, Clone)]
pub struct MonotonicCheck {
    last: Option<i64>,
}

impl MonotonicCheck {
    /// Accepts `t` if it comes strictly after the previous timestamp; otherwise says how it
    /// breaks the order (and keeps the previous timestamp as the reference).
    pub fn check(&mut self, t: i64) -> std::result::Result<(), OrderError> {
        if let Some(prev) = self.last {
            if t == prev {
                return Err(OrderError::Duplicate { t_ns: t });
            }
            if t < prev {
                return Err(OrderError::Backwards {
                    t_ns: t,
                    prev_ns: prev,
                });
            }
        }
        self.last = Some(t);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_errors_say_which_timestamps() {
        let mut c = MonotonicCheck::default();
        c.check(10).unwrap();
        assert_eq!(
            c.check(10).unwrap_err().to_string(),
            "duplicated timestamp 10 ns"
        );
        assert_eq!(
            c.check(5).unwrap_err().to_string(),
            "non-monotonic timestamp 5 ns after 10 ns"
        );
        c.check(11).unwrap();
        let e = DataError::line("g.csv", 4, c.check(3).unwrap_err().to_string());
        assert_eq!(
            e.to_string(),
            "g.csv: line 4: non-monotonic timestamp 3 ns after 11 ns"
        );
    }

    #[test]
    fn unknown_names_list_the_valid_ones() {
        let e = UnknownName::new("time unit", "h", "ns, us, ms, s");
        assert_eq!(e.to_string(), "unknown time unit \"h\" (ns, us, ms, s)");
    }
}
