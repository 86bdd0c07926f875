//! Pedestrian instances from COCO-style JSON with RLE masks, as Detectron2, MMDetection and
//! YOLO-seg exporters write: either a dataset (`images` + `annotations`) or a results list
//! (`[{image_id, segmentation, bbox, score, ...}]` with an `images` list given separately).
//! Instances are matched to scene frames by index or by timestamp.

use crate::error::{DataError, Result};
use crate::format::RecordingWriter;
use crate::rle::{Rle, RleJson};
use crate::types::{FrameInstances, FrameStamp, Instance};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// How COCO images are matched to frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameMatch {
    /// By frame index: the image's `frame_index` / `frame_id` field, else the number in its
    /// `file_name`, else its `id`.
    Index,
    /// By timestamp: the image's `timestamp_ns` field, matched to the nearest frame.
    Timestamp,
}

impl std::str::FromStr for FrameMatch {
    type Err = crate::error::UnknownName;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s {
            "index" => Ok(FrameMatch::Index),
            "timestamp" => Ok(FrameMatch::Timestamp),
            _ => Err(crate::error::UnknownName::new(
                "frame match",
                s,
                "index, timestamp",
            )),
        }
    }
}

/// A COCO file to attach.
#[derive(Debug, Clone)]
pub struct CocoImport {
    /// The JSON file.
    pub path: PathBuf,
    /// How images map to frames.
    pub matching: FrameMatch,
    /// Annotations with a lower `score` are dropped.
    pub min_score: f64,
    /// Only this category id is kept (COCO person = 1), if set.
    pub category: Option<i64>,
}

impl CocoImport {
    /// Defaults: match by index, keep every score, persons only.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        CocoImport {
            path: path.into(),
            matching: FrameMatch::Index,
            min_score: 0.0,
            category: Some(1),
        }
    }

    fn digits(name: &str) -> Option<i64> {
        let stem = name.rsplit('/').next()?.split('.').next()?;
        let d: String = stem
            .chars()
            .rev()
            .take_while(char::is_ascii_digit)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        d.parse().ok()
    }

    /// Parses the file into instances per frame index.
    pub fn read(&self, frames: &[FrameStamp]) -> Result<BTreeMap<u32, Vec<Instance>>> {
        let p = &self.path;
        let text = std::fs::read_to_string(p).map_err(|e| DataError::io(p, e))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| DataError::line(p, e.line(), e.to_string()))?;
        let (images, anns) = match &v {
            serde_json::Value::Object(o) => (
                o.get("images")
                    .and_then(|x| x.as_array())
                    .cloned()
                    .unwrap_or_default(),
                o.get("annotations")
                    .and_then(|x| x.as_array())
                    .cloned()
                    .ok_or_else(|| DataError::file(p, "no \"annotations\" list"))?,
            ),
            serde_json::Value::Array(a) => (vec![], a.clone()),
            _ => {
                return Err(DataError::file(
                    p,
                    "expected a COCO object or a results list",
                ))
            }
        };
        // image id → frame index
        let mut image_frame: BTreeMap<i64, u32> = BTreeMap::new();
        for (k, img) in images.iter().enumerate() {
            let id = img
                .get("id")
                .and_then(serde_json::Value::as_i64)
                .ok_or_else(|| DataError::file(p, format!("images[{k}]: no integer \"id\"")))?;
            let frame = match self.matching {
                FrameMatch::Index => img
                    .get("frame_index")
                    .or_else(|| img.get("frame_id"))
                    .and_then(serde_json::Value::as_i64)
                    .or_else(|| {
                        img.get("file_name")
                            .and_then(|x| x.as_str())
                            .and_then(Self::digits)
                    })
                    .unwrap_or(id),
                FrameMatch::Timestamp => {
                    let t = img
                        .get("timestamp_ns")
                        .and_then(serde_json::Value::as_i64)
                        .ok_or_else(|| DataError::file(p, format!("images[{k}]: no integer \"timestamp_ns\" to match by timestamp")))?;
                    nearest_frame(frames, t)
                        .ok_or_else(|| DataError::file(p, "recording has no frames"))?
                        as i64
                }
            };
            if frame < 0 || frame as usize >= frames.len().max(1) && !frames.is_empty() {
                return Err(DataError::file(
                    p,
                    format!(
                        "images[{k}] (id {id}) maps to frame {frame}, recording has {} frames",
                        frames.len()
                    ),
                ));
            }
            image_frame.insert(id, frame as u32);
        }
        let mut out: BTreeMap<u32, Vec<Instance>> = BTreeMap::new();
        for (k, a) in anns.iter().enumerate() {
            let ctx = |m: String| DataError::file(p, format!("annotations[{k}]: {m}"));
            if let (Some(cat), Some(c)) = (
                self.category,
                a.get("category_id").and_then(serde_json::Value::as_i64),
            ) {
                if c != cat {
                    continue;
                }
            }
            if a.get("score")
                .and_then(serde_json::Value::as_f64)
                .unwrap_or(1.0)
                < self.min_score
            {
                continue;
            }
            let image_id = a
                .get("image_id")
                .and_then(serde_json::Value::as_i64)
                .ok_or_else(|| ctx("no integer image_id".into()))?;
            let frame = if images.is_empty() {
                image_id as u32
            } else {
                *image_frame
                    .get(&image_id)
                    .ok_or_else(|| ctx(format!("image_id {image_id} not in images")))?
            };
            let seg = a
                .get("segmentation")
                .ok_or_else(|| ctx("no segmentation".into()))?;
            let rle_json: RleJson = serde_json::from_value(seg.clone()).map_err(|_| {
                ctx("segmentation is not RLE ({size, counts}); polygons are not supported".into())
            })?;
            let rle = Rle::from_json(&rle_json).map_err(|m| ctx(format!("segmentation: {m}")))?;
            let bbox = match a
                .get("bbox")
                .and_then(|b| serde_json::from_value::<[f64; 4]>(b.clone()).ok())
            {
                Some(b) => b,
                None => rle.bbox().unwrap_or([0.0; 4]),
            };
            let track_id = a
                .get("track_id")
                .or_else(|| a.get("instance_id"))
                .or_else(|| a.get("attributes").and_then(|x| x.get("track_id")))
                .and_then(serde_json::Value::as_u64)
                .map(|x| x as u32);
            out.entry(frame).or_default().push(Instance {
                track_id,
                bbox,
                mask: rle.to_json(),
                ground: None,
                velocity: None,
            });
        }
        Ok(out)
    }

    /// Streams the instances into a recording whose frame timestamps are `frames`.
    pub fn import_into(&self, w: &mut RecordingWriter, frames: &[FrameStamp]) -> Result<usize> {
        let per_frame = self.read(frames)?;
        let mut n = 0;
        for (frame, instances) in per_frame {
            let t_ns = frames.get(frame as usize).map(|f| f.t_ns).ok_or_else(|| {
                DataError::file(&self.path, format!("frame {frame} beyond the recording"))
            })?;
            n += instances.len();
            w.instances(&FrameInstances {
                frame,
                t_ns,
                instances,
            })?;
        }
        Ok(n)
    }
}

/// Moved to [`crate::time::nearest_frame`] (the synchronisation uses it too); kept here so that
/// existing paths keep working.
pub use crate::time::nearest_frame;

/// Attaches COCO instances to an existing recording, replacing its `instances.jsonl`
/// atomically ([`crate::write_atomic_with`]). Returns the number of instances.
pub fn attach_to_recording(rec: &crate::format::Recording, coco: &CocoImport) -> Result<usize> {
    let frames = rec.frames()?;
    let per_frame = coco.read(&frames)?;
    let final_path = rec.path(crate::format::files::INSTANCES);
    // Every frame is checked before anything is written, so a bad file leaves the old one.
    let lines = per_frame
        .into_iter()
        .map(|(frame, instances)| {
            let t_ns = frames.get(frame as usize).map(|f| f.t_ns).ok_or_else(|| {
                DataError::file(&coco.path, format!("frame {frame} beyond the recording"))
            })?;
            Ok(FrameInstances {
                frame,
                t_ns,
                instances,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let n = lines.iter().map(|l| l.instances.len()).sum();
    crate::atomic::write_atomic_with(&final_path, |w| {
        for l in &lines {
            let line = serde_json::to_string(l).expect("serialisable");
            writeln!(w, "{line}")?;
        }
        Ok(())
    })?;
    Ok(n)
}
