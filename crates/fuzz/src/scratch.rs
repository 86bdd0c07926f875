//! Laying fuzz bytes out as files: one file, or a folder of named files cut from one input.

use std::path::{Path, PathBuf};

/// Separates the files of a multi-file input. Printable, so that AFL's text-aware mutations and
/// hand-written regression inputs keep it, and unlikely in real recordings.
pub const SEPARATOR: &[u8] = b"\n=FZ=\n";

/// Cuts `data` at every [`SEPARATOR`]: part `i` is the content of file `i`.
pub fn split(data: &[u8]) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut rest = data;
    while let Some(i) = rest.windows(SEPARATOR.len()).position(|w| w == SEPARATOR) {
        out.push(&rest[..i]);
        rest = &rest[i + SEPARATOR.len()..];
    }
    out.push(rest);
    out
}

/// Joins file contents into one multi-file input (the inverse of [`split`]).
pub fn join(parts: &[Vec<u8>]) -> Vec<u8> {
    parts.join(SEPARATOR)
}

/// A per-process scratch folder under the system temporary folder, emptied before each input
/// (AFL runs many inputs in one process) and removed on drop.
pub struct Scratch {
    root: PathBuf,
    runs: u64,
}

impl Scratch {
    /// A scratch folder named after `target` and the process id.
    pub fn new(target: &str) -> Scratch {
        let root = std::env::temp_dir().join(format!(
            "gazenav-fuzz-{target}-{}-{}",
            std::process::id(),
            SCRATCHES.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        Scratch { root, runs: 0 }
    }

    /// A fresh, empty folder for the next input.
    pub fn fresh(&mut self) -> PathBuf {
        let _ = std::fs::remove_dir_all(&self.root);
        self.runs += 1;
        let dir = self.root.join("in");
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    }

    /// An output folder beside the input folder (not created).
    pub fn out(&self) -> PathBuf {
        self.root.join("out")
    }

    /// Writes `files` (name, content) into a fresh folder; an empty name is skipped (a file the
    /// input leaves absent). Returns the folder.
    pub fn folder(&mut self, files: &[(&str, &[u8])]) -> PathBuf {
        let dir = self.fresh();
        for (name, content) in files {
            if !name.is_empty() {
                std::fs::write(dir.join(name), content).expect("scratch file");
            }
        }
        dir
    }

    /// Writes one file `name` into a fresh folder and returns its path.
    pub fn file(&mut self, name: &str, content: &[u8]) -> PathBuf {
        let dir = self.fresh();
        let p = dir.join(name);
        std::fs::write(&p, content).expect("scratch file");
        p
    }

    /// Its root (for checking that error messages name the input's files).
    pub fn root(&self) -> &Path {
        &self.root
    }
}

static SCRATCHES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_inverts_join() {
        let parts = vec![b"a".to_vec(), vec![], b"x\ny".to_vec()];
        let joined = join(&parts);
        assert_eq!(split(&joined), vec![&b"a"[..], &b""[..], &b"x\ny"[..]]);
        assert_eq!(split(b"plain"), vec![&b"plain"[..]]);
    }
}
