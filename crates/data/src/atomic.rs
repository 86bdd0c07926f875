//! Atomic file and folder writes: the one implementation every gazenav crate uses.
//!
//! A file is written under a unique temporary name in its own folder (so the final rename never
//! crosses a file system), flushed to disk (`fsync`), then renamed over the destination; on any
//! error the temporary file is removed and the destination is left as it was. A reader therefore
//! sees either the old content or the whole new one, never a prefix — also after a kill or a
//! power cut. The temporary file is `tempfile`'s `NamedTempFile` (unique name, removed on drop).

use crate::error::{DataError, Result};
use std::io::Write;
use std::path::Path;

/// The folder a path lives in (`.` for a bare file name).
fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Writes `bytes` to `path` atomically (see the module documentation).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// A temporary file beside `path` (same folder, so the final rename stays on one file system),
/// named after it, removed when dropped.
fn temp_beside(path: &Path) -> Result<tempfile::NamedTempFile> {
    let dir = parent_of(path);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| cannot_write(path, dir, e))
}

/// The error for a destination whose folder cannot take a new file: it names the destination
/// (what the user asked to write) and says what is wrong with its folder, in one line.
fn cannot_write(path: &Path, dir: &Path, e: std::io::Error) -> DataError {
    let why = if dir.is_file() {
        format!("{} is a file, not a folder", dir.display())
    } else if !dir.exists() {
        format!("folder {} does not exist", dir.display())
    } else {
        format!("cannot create a file in {}: {}", dir.display(), e.kind())
    };
    DataError::file(path, format!("cannot write: {why}"))
}

/// Writes `path` atomically with `fill`, which receives a buffered writer on the temporary file.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let tmp = temp_beside(path)?;
    let res = (|| {
        let mut w = std::io::BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush()?;
        drop(w);
        tmp.as_file().sync_all()
    })();
    res.map_err(|e| DataError::io(path, e))?;
    tmp.persist(path)
        .map_err(|e| DataError::io(path, e.error))?;
    sync_dir(parent_of(path));
    Ok(())
}

/// Writes `path` atomically with `fill`, which receives the path of a fresh temporary file in the
/// same folder — for writers that want a path rather than a stream (e.g. a weights store). The
/// file is flushed to disk before the rename; on error it is removed.
pub fn write_atomic_to_path<F, E>(path: &Path, fill: F) -> std::result::Result<(), E>
where
    F: FnOnce(&Path) -> std::result::Result<(), E>,
    E: From<DataError>,
{
    let tmp = temp_beside(path)?.into_temp_path();
    fill(&tmp)?;
    std::fs::File::open(&tmp)
        .and_then(|f| f.sync_all())
        .map_err(|e| DataError::io(path, e))?;
    tmp.persist(path)
        .map_err(|e| DataError::io(path, e.error))?;
    sync_dir(parent_of(path));
    Ok(())
}

/// Fills a new folder and moves it to `dest` atomically: `fill` receives a fresh temporary folder
/// beside `dest`; when it succeeds, an existing `dest` is replaced (it is first renamed aside and
/// removed after the new one is in place, so `dest` is missing only between two renames). On error
/// the temporary folder is removed and `dest` is untouched.
pub fn write_dir_atomic<F, E>(dest: &Path, fill: F) -> std::result::Result<(), E>
where
    F: FnOnce(&Path) -> std::result::Result<(), E>,
    E: From<DataError>,
{
    let dir = parent_of(dest);
    std::fs::create_dir_all(dir).map_err(|e| DataError::io(dir, e))?;
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempdir_in(dir)
        .map_err(|e| DataError::io(dir, e))?;
    fill(tmp.path())?;
    let old = dir.join(format!(".{name}.old-{}", std::process::id()));
    let had_old = dest.exists();
    if had_old && !dest.is_dir() {
        // Renaming a file aside would hand the user's file to the clean-up below.
        return Err(
            DataError::file(dest, "exists and is a file, not a folder: not replacing it").into(),
        );
    }
    if had_old {
        std::fs::rename(dest, &old).map_err(|e| DataError::io(dest, e))?;
    }
    let kept = tmp.keep();
    if let Err(e) = std::fs::rename(&kept, dest) {
        let _ = std::fs::remove_dir_all(&kept);
        if had_old {
            let _ = std::fs::rename(&old, dest);
        }
        return Err(DataError::io(dest, e).into());
    }
    if had_old {
        let _ = std::fs::remove_dir_all(&old);
    }
    sync_dir(dir);
    Ok(())
}

/// Removes what killed writers left in `dir`: the temporary files and folders of
/// [`write_atomic`] and [`write_dir_atomic`] (`.NAME.XXXXXX.tmp`) and the set-aside old copies
/// of [`write_dir_atomic`] (`.NAME.old-PID`) whose process is gone. Only for a folder one job
/// owns (a run folder, its checkpoints), at that job's start: a temporary name carries no
/// process id, so a live writer's temporary would be removed too. Returns how many entries
/// were removed.
pub fn sweep_temporaries(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if !name.starts_with('.') {
            continue;
        }
        let temp = name.ends_with(".tmp");
        let dead_old = name
            .rsplit_once(".old-")
            .and_then(|(_, pid)| pid.parse::<u32>().ok())
            .is_some_and(|pid| {
                Path::new("/proc/self").exists()
                    && !Path::new("/proc").join(pid.to_string()).exists()
            });
        if temp || dead_old {
            let p = e.path();
            let gone = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            removed += usize::from(gone.is_ok());
        }
    }
    removed
}

/// Flushes a folder's entries (the renames) to disk where the platform allows it; a failure only
/// weakens durability after a power cut, never atomicity, so it is ignored.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(f) = std::fs::File::open(dir) {
        let _ = f.sync_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_content_and_leaves_no_temporary_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.json");
        write_atomic(&p, b"old").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_failing_writer_keeps_the_old_file_and_cleans_up() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.json");
        write_atomic(&p, b"old").unwrap();
        let e = write_atomic_with(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("a.json"), "{e}");
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn path_writers_replace_whole_or_not_at_all() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("model.bpk");
        write_atomic_to_path::<_, DataError>(&p, |t| {
            std::fs::write(t, b"v1").map_err(|e| DataError::io(t, e))
        })
        .unwrap();
        let r = write_atomic_to_path::<_, DataError>(&p, |t| {
            std::fs::write(t, b"half").map_err(|e| DataError::io(t, e))?;
            Err(DataError::io(t, std::io::Error::other("killed")))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"v1");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn folders_are_replaced_whole_or_not_at_all() {
        let d = tempfile::tempdir().unwrap();
        let dest = d.path().join("ckpt");
        write_dir_atomic::<_, DataError>(&dest, |t| {
            std::fs::write(t.join("x"), b"1").map_err(|e| DataError::io(t, e))
        })
        .unwrap();
        let r = write_dir_atomic::<_, DataError>(&dest, |t| {
            std::fs::write(t.join("x"), b"2").map_err(|e| DataError::io(t, e))?;
            Err(DataError::io(t, std::io::Error::other("killed")))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(dest.join("x")).unwrap(), b"1");
        write_dir_atomic::<_, DataError>(&dest, |t| {
            std::fs::write(t.join("y"), b"3").map_err(|e| DataError::io(t, e))
        })
        .unwrap();
        assert!(!dest.join("x").exists() && dest.join("y").exists());
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
