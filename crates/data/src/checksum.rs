//! SHA-256 checksums of the files a job writes (weights, checkpoints), in `sha256sum`'s format.
//!
//! A folder's `SHA256SUMS` lists `<64 hex digits>  <file name>` per line, so
//! `sha256sum -c SHA256SUMS` checks it by hand too. Writers record a file's sum after the file
//! is complete ([`record_sum`], or [`write_sums`] for a folder filled at once); readers call
//! [`verify_sum`] / [`verify_sums`] before trusting a file. A file the list does not name (e.g.
//! written before gazenav kept checksums) is not checked; a listed file that is missing, shorter
//! or different is an error that names it and says what differs.

use crate::error::{DataError, Result};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// Name of the checksum list in a folder.
pub const SUMS_FILE: &str = "SHA256SUMS";

/// SHA-256 of a file, lower-case hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let mut f = std::fs::File::open(path).map_err(|e| DataError::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| DataError::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<String>())
}

/// The sums listed in `dir/SHA256SUMS` (empty when there is no list).
pub fn read_sums(dir: &Path) -> Result<BTreeMap<String, String>> {
    let p = dir.join(SUMS_FILE);
    let text = match std::fs::read_to_string(&p) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => return Err(DataError::io(&p, e)),
    };
    let mut out = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let parsed = line.split_once("  ").filter(|(h, n)| {
            h.len() == 64 && h.bytes().all(|b| b.is_ascii_hexdigit()) && !n.is_empty()
        });
        let Some((hash, name)) = parsed else {
            return Err(DataError::line(
                &p,
                i + 1,
                "expected `<64 hex digits>  <file name>` (sha256sum's format)",
            ));
        };
        out.insert(name.to_string(), hash.to_ascii_lowercase());
    }
    Ok(out)
}

fn write_list(dir: &Path, sums: &BTreeMap<String, String>) -> Result<()> {
    let text: String = sums.iter().map(|(n, h)| format!("{h}  {n}\n")).collect();
    crate::write_atomic(&dir.join(SUMS_FILE), text.as_bytes())
}

/// Writes `dir/SHA256SUMS` for `files` (names inside `dir`), replacing any earlier list.
pub fn write_sums(dir: &Path, files: &[&str]) -> Result<()> {
    let mut sums = BTreeMap::new();
    for f in files {
        sums.insert((*f).to_string(), sha256_file(&dir.join(f))?);
    }
    write_list(dir, &sums)
}

/// Adds (or updates) `path`'s sum in the list of its folder. One writer per folder at a time:
/// the list is read, changed and replaced atomically.
pub fn record_sum(path: &Path) -> Result<()> {
    let (dir, name) = split(path)?;
    let mut sums = read_sums(dir)?;
    sums.insert(name, sha256_file(path)?);
    write_list(dir, &sums)
}

fn split(path: &Path) -> Result<(&Path, String)> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .ok_or_else(|| DataError::file(path, "not a file path"))?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Ok((dir, name))
}

fn check(path: &Path, want: &str) -> Result<()> {
    if !path.exists() {
        return Err(DataError::file(
            path,
            format!("missing, but {SUMS_FILE} lists it"),
        ));
    }
    let got = sha256_file(path)?;
    if got != want {
        let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        return Err(DataError::file(
            path,
            format!(
                "checksum mismatch ({len} bytes, SHA-256 {}… where {SUMS_FILE} says {}…): \
                 the file is truncated or corrupted",
                &got[..12],
                &want[..12]
            ),
        ));
    }
    Ok(())
}

/// Checks `path` against its folder's list; a file the list does not name passes.
pub fn verify_sum(path: &Path) -> Result<()> {
    let (dir, name) = split(path)?;
    match read_sums(dir)?.get(&name) {
        Some(want) => check(path, want),
        None => Ok(()),
    }
}

/// Checks every file `dir/SHA256SUMS` lists; returns how many were checked (0 without a list).
pub fn verify_sums(dir: &Path) -> Result<usize> {
    let sums = read_sums(dir)?;
    for (name, want) in &sums {
        check(&dir.join(name), want)?;
    }
    Ok(sums.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SHA-256 test vector of "abc" (FIPS 180-2, appendix B.1), in a file.
    #[test]
    fn sha256_of_abc_is_the_published_vector() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("abc");
        std::fs::write(&p, b"abc").unwrap();
        assert_eq!(
            sha256_file(&p).unwrap(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn truncation_and_corruption_are_detected_and_named() {
        let d = tempfile::tempdir().unwrap();
        let (a, b) = (d.path().join("a.bin"), d.path().join("b.bin"));
        std::fs::write(&a, vec![7u8; 1000]).unwrap();
        std::fs::write(&b, b"weights").unwrap();
        write_sums(d.path(), &["a.bin"]).unwrap();
        record_sum(&b).unwrap();
        assert_eq!(verify_sums(d.path()).unwrap(), 2);
        let list = std::fs::read_to_string(d.path().join(SUMS_FILE)).unwrap();
        assert_eq!(list.lines().count(), 2, "{list}");
        std::fs::write(&a, vec![7u8; 999]).unwrap();
        let e = verify_sum(&a).unwrap_err().to_string();
        assert!(
            e.contains("a.bin") && e.contains("999 bytes") && e.contains("truncated"),
            "{e}"
        );
        std::fs::write(&b, b"weightz").unwrap();
        assert!(verify_sum(&b).is_err());
        std::fs::remove_file(&b).unwrap();
        let e = verify_sums(d.path()).unwrap_err().to_string();
        assert!(e.contains("a.bin") || e.contains("b.bin"), "{e}");
        // An unlisted file passes: older folders have no list.
        let c = d.path().join("c.bin");
        std::fs::write(&c, b"x").unwrap();
        verify_sum(&c).unwrap();
    }

    #[test]
    fn a_malformed_list_names_its_line() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join(SUMS_FILE), "zz  a\n").unwrap();
        let e = read_sums(d.path()).unwrap_err().to_string();
        assert!(e.contains("SHA256SUMS") && e.contains('1'), "{e}");
    }
}
