//! The study's files: JSON results and the tuple cache, each written atomically (a killed
//! study leaves either the old file or the new one, never half of one).
//!
//! A tuple cache is a folder with `images.bin` (N × 66×200×3 bytes), `maps.bin` (N × 66×200)
//! and `meta.json` (the N [`TupleMeta`]s), written in that order: `meta.json` marks a complete
//! cache, and its count is checked against the byte files when read.

use std::path::Path;

use gazenav_data::{write_atomic, DataError};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::set::{TupleMeta, TupleSet, CROP_PX};

/// Reads a JSON file.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, DataError> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| DataError::file(path, format!("not valid JSON here: {e}")))
}

/// Writes a JSON file atomically (pretty, with a final newline).
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), DataError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| DataError::io(dir, e))?;
    }
    let mut bytes =
        serde_json::to_vec_pretty(value).map_err(|e| DataError::file(path, e.to_string()))?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// Writes a tuple cache into `dir`.
pub fn write_set(dir: &Path, set: &TupleSet) -> Result<(), DataError> {
    std::fs::create_dir_all(dir).map_err(|e| DataError::io(dir, e))?;
    write_atomic(&dir.join("images.bin"), &set.images)?;
    write_atomic(&dir.join("maps.bin"), &set.real_maps)?;
    write_json(&dir.join("meta.json"), &set.meta)
}

/// Reads the tuple cache in `dir`; None if there is none (or only a partial one, which a killed
/// run leaves before writing `meta.json`).
pub fn read_set(dir: &Path) -> Result<Option<TupleSet>, DataError> {
    let meta_path = dir.join("meta.json");
    if !meta_path.exists() {
        return Ok(None);
    }
    let meta: Vec<TupleMeta> = read_json(&meta_path)?;
    let images = std::fs::read(dir.join("images.bin"))
        .map_err(|e| DataError::io(dir.join("images.bin"), e))?;
    let real_maps =
        std::fs::read(dir.join("maps.bin")).map_err(|e| DataError::io(dir.join("maps.bin"), e))?;
    let n = meta.len();
    if images.len() != 3 * CROP_PX * n || real_maps.len() != CROP_PX * n {
        return Err(DataError::file(
            dir,
            format!(
                "tuple cache sizes do not match meta.json's {n} tuples (images {} B, maps {} B); delete the folder to rebuild it",
                images.len(),
                real_maps.len()
            ),
        ));
    }
    Ok(Some(TupleSet {
        images,
        real_maps,
        est_maps: None,
        meta,
    }))
}

/// Writes estimated maps (one 66×200 map per tuple, in order).
pub fn write_est_maps(path: &Path, maps: &[Vec<u8>]) -> Result<(), DataError> {
    write_atomic(path, &maps.concat())
}

/// Reads estimated maps for `n` tuples.
pub fn read_est_maps(path: &Path, n: usize) -> Result<Vec<u8>, DataError> {
    let b = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    if b.len() != n * CROP_PX {
        return Err(DataError::file(
            path,
            format!(
                "{} B of estimated maps for {n} tuples (want {})",
                b.len(),
                n * CROP_PX
            ),
        ));
    }
    Ok(b)
}
