//! Tuples from simulated environment recordings: each frame's 66×200 crop (rows r0 … r0+65 of
//! the 200×150 frame, no resampling), its ground-truth gaze map (a 2.6° Gaussian at each gaze
//! point of the 10-frame window centred on the frame, through the cropped camera:
//! `gazenav_gaze::gtmap`), and the expert's steering label and mode (`actions.csv`,
//! `gazenav_sim::labels`).

use std::path::Path;

use gazenav_data::Recording;
use gazenav_gaze::gtmap::{gaze_points, gt_maps, to_u8, GtMapConfig};
use gazenav_sim::environments::{EnvRecording, Split as RecSplit};
use gazenav_sim::labels::{frame_labels, recording_steer_scale};
use thiserror::Error;

use crate::set::{Split, TupleMeta, TupleSet, CROP_H, CROP_PX, CROP_W};

/// Why tuples could not be built.
#[derive(Debug, Error)]
pub enum BuildError {
    /// A recording could not be read.
    #[error(transparent)]
    Data(#[from] gazenav_data::DataError),
    /// A recording does not fit the study.
    #[error("{path}: {why}")]
    Recording {
        /// The recording folder.
        path: String,
        /// What is wrong.
        why: String,
    },
}

impl From<RecSplit> for Split {
    fn from(s: RecSplit) -> Split {
        match s {
            RecSplit::Train => Split::Train,
            RecSplit::Validation => Split::Validation,
            RecSplit::SeenTest => Split::Seen,
            RecSplit::UnseenTest => Split::Unseen,
        }
    }
}

/// How tuples are cut from recordings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildConfig {
    /// Ground-truth maps (crop rows, σ, window).
    pub gt: GtMapConfig,
    /// Every `stride`-th frame becomes a tuple (1: all; consecutive 15 fps frames are nearly
    /// the same image).
    pub stride: usize,
}

impl Default for BuildConfig {
    fn default() -> Self {
        BuildConfig {
            gt: GtMapConfig::default(),
            stride: 1,
        }
    }
}

/// The tuples of one recording (its index in the study, and its plan entry).
pub fn recording_tuples(
    dir: &Path,
    index: u32,
    plan: &EnvRecording,
    cfg: &BuildConfig,
) -> Result<TupleSet, BuildError> {
    let rec = Recording::open(dir)?;
    let bad = |why: String| BuildError::Recording {
        path: dir.display().to_string(),
        why,
    };
    let cam = &rec.meta.camera;
    if cam.width as usize != CROP_W || cfg.gt.rows as usize != CROP_H {
        return Err(bad(format!(
            "frames are {}×{}; the study crops {CROP_W}-wide frames to {CROP_H} rows",
            cam.width, cam.height
        )));
    }
    if cfg.gt.r0 + cfg.gt.rows > cam.height {
        return Err(bad(format!(
            "crop rows {}..{} beyond the frame",
            cfg.gt.r0,
            cfg.gt.r0 + cfg.gt.rows
        )));
    }
    let theta = recording_steer_scale(&rec)
        .ok_or_else(|| bad("no simulator config in meta.json: no steering scale".into()))?;
    let frames = rec.frames()?;
    let actions = rec.actions()?;
    if actions.is_empty() {
        return Err(bad(
            "no actions.csv: the study needs the expert's commands".into()
        ));
    }
    let labels = frame_labels(&frames, &actions, theta);
    let frame_t: Vec<i64> = frames.iter().map(|f| f.t_ns).collect();
    let maps = gt_maps(cam, &frame_t, &gaze_points(&rec.gaze()?), cfg.gt);
    let mut out = TupleSet::default();
    let r0 = cfg.gt.r0 as usize;
    for (i, f) in frames.iter().enumerate().step_by(cfg.stride.max(1)) {
        let Some(label) = labels[i] else { continue };
        let img = rec.frame_image(f.index)?;
        let crop: Vec<u8> = img.as_raw()[r0 * CROP_W * 3..(r0 + CROP_H) * CROP_W * 3].to_vec();
        let map = to_u8(&maps[i]);
        // The map's peak: where the window's gaze concentrates (None for an empty map).
        let peak = map
            .iter()
            .enumerate()
            .max_by_key(|(k, &v)| (v, std::cmp::Reverse(*k)))
            .filter(|(_, &v)| v > 0)
            .map(|(k, _)| ((k % CROP_W) as f32, (k / CROP_W) as f32));
        debug_assert_eq!(map.len(), CROP_PX);
        out.push(
            &crop,
            &map,
            TupleMeta {
                steering: label.steer as f32,
                mode: label.mode,
                env: plan.env.index as u8,
                recording: index,
                frame: f.index,
                split: plan.split.into(),
                gaze_xy: peak,
            },
        );
    }
    Ok(out)
}

/// The tuples of every recording of a study, in plan order (`dirs[i]` holds `plan[i]`), built
/// on `threads` threads (the result does not depend on the number).
pub fn build_set(
    dirs: &[std::path::PathBuf],
    plan: &[EnvRecording],
    cfg: &BuildConfig,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<TupleSet, BuildError> {
    assert_eq!(dirs.len(), plan.len());
    let n = dirs.len();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut parts: Vec<Option<Result<TupleSet, BuildError>>> = (0..n).map(|_| None).collect();
    let slots = std::sync::Mutex::new(&mut parts);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= n {
                    break;
                }
                let r = recording_tuples(&dirs[i], i as u32, &plan[i], cfg);
                slots.lock().expect("no panics while holding")[i] = Some(r);
                progress(
                    done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1,
                    n,
                );
            });
        }
    });
    let mut set = TupleSet::default();
    for p in parts {
        let part = p.expect("every recording built")?;
        set.images.extend(part.images);
        set.real_maps.extend(part.real_maps);
        set.meta.extend(part.meta);
    }
    Ok(set)
}
