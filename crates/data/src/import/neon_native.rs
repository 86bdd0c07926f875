//! Importer for a Pupil Labs Neon native recording folder (as written by the Companion app).
//!
//! Streams read: `gaze_200hz.raw/.time` (preferred: the 200 Hz re-computed gaze) or the parts
//! `gaze ps*.raw/.time`; `worn_200hz.raw` / `worn ps*.raw` (uint8, 255 = worn) paired with the gaze
//! timestamps; `fixations ps*.raw` (fixations, event_type 1, and saccades, event_type 0, in one
//! file); `blinks ps*.raw`; `imu ps*.raw`; `calibration.bin` (scene K and distortion);
//! `Neon Scene Camera v1 ps*.time` (+ `.mp4`); `info.json`. Record layouts come from the `.dtype`
//! files where present, else Neon's documented defaults.

use super::common::*;
use super::raw::*;
use super::ImportOptions;
use crate::camera::Camera;
use crate::error::{DataError, Result};
use crate::format::RecordingWriter;
use crate::types::*;
use std::path::{Path, PathBuf};

/// Neon's scene camera image size (not stored in the recording).
pub const NEON_SCENE_SIZE: (u32, u32) = (1600, 1200);
const SCENE_STEM: &str = "Neon Scene Camera v1";

/// Whether `dir` looks like a Neon native recording.
pub fn is_native(dir: &Path) -> bool {
    dir.join("info.json").exists()
        && (dir.join("gaze_200hz.raw").exists() || !parts(dir, "gaze", "raw").is_empty())
}

/// The `STEM psN.EXT` parts of a stream, sorted by N.
pub fn parts(dir: &Path, stem: &str, ext: &str) -> Vec<PathBuf> {
    numbered_parts(dir, stem, ext)
        .into_iter()
        .map(|(_, p)| p)
        .collect()
}

/// The `STEM psN.EXT` parts of a stream with their N, sorted by N.
pub fn numbered_parts(dir: &Path, stem: &str, ext: &str) -> Vec<(u32, PathBuf)> {
    let prefix = format!("{stem} ps");
    let mut v: Vec<(u32, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            let rest = name
                .strip_prefix(&prefix)?
                .strip_suffix(&format!(".{ext}"))?;
            Some((rest.parse().ok()?, e.path()))
        })
        .collect();
    v.sort();
    v
}

fn with_ext(p: &Path, ext: &str) -> PathBuf {
    p.with_extension(ext)
}

/// `info.json` fields the importer uses.
#[derive(Debug, Clone)]
pub struct NeonInfo {
    /// Recording UUID.
    pub recording_id: String,
    /// Wearer UUID.
    pub wearer_id: String,
    /// Start, ns since the Unix epoch.
    pub start_time: i64,
    /// Duration, ns.
    pub duration: i64,
    /// Companion app version.
    pub app_version: String,
    /// Per-wearer gaze offset, px.
    pub gaze_offset: (f64, f64),
    /// The whole file, kept as provenance.
    pub raw: serde_json::Value,
}

/// Reads Neon's `info.json` (native or Cloud export).
pub fn read_info(path: &Path) -> Result<NeonInfo> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DataError::unreadable(path, "Neon recording info", e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| DataError::line(path, e.line(), e.to_string()))?;
    let s = |k: &str| {
        v.get(k)
            .and_then(|x| x.as_str())
            .unwrap_or_default()
            .to_string()
    };
    let start_time = v
        .get("start_time")
        .and_then(serde_json::Value::as_i64)
        .ok_or_else(|| DataError::file(path, "field start_time missing or not an integer"))?;
    let offset = match v.get("gaze_offset") {
        Some(serde_json::Value::Array(a)) if a.len() == 2 => {
            (a[0].as_f64().unwrap_or(0.0), a[1].as_f64().unwrap_or(0.0))
        }
        None | Some(serde_json::Value::Null) => (0.0, 0.0),
        Some(other) => {
            return Err(DataError::file(
                path,
                format!("field gaze_offset: expected [x, y], got {other}"),
            ))
        }
    };
    Ok(NeonInfo {
        recording_id: s("recording_id"),
        wearer_id: s("wearer_id"),
        start_time,
        duration: v
            .get("duration")
            .and_then(serde_json::Value::as_i64)
            .unwrap_or(0),
        app_version: s("app_version"),
        gaze_offset: offset,
        raw: v,
    })
}

/// Reads the scene camera from Neon's `calibration.bin` (version 1: u8 version, 6-byte serial,
/// then float64 scene K 3×3 row-major and 8 distortion coefficients, ...).
pub fn read_calibration(path: &Path) -> Result<Camera> {
    let b = std::fs::read(path)
        .map_err(|e| DataError::unreadable(path, "scene camera calibration", e))?;
    let need = 1 + 6 + 17 * 8;
    if b.len() < need {
        return Err(DataError::file(
            path,
            format!(
                "{} B, too short for a calibration (need ≥ {need} B)",
                b.len()
            ),
        ));
    }
    if b[0] != 1 {
        log::warn!(
            "{}: calibration version {} (only version 1 is known); reading it as version 1",
            path.display(),
            b[0]
        );
    }
    let f = |i: usize| f64::from_le_bytes(b[7 + 8 * i..15 + 8 * i].try_into().unwrap());
    let k: Vec<f64> = (0..9).map(f).collect();
    let dist: Vec<f64> = (9..17).map(f).collect();
    if k.iter().chain(&dist).any(|v| !v.is_finite()) || k[0] <= 0.0 || k[4] <= 0.0 {
        return Err(DataError::file(
            path,
            format!("invalid scene intrinsics {k:?}"),
        ));
    }
    let (w, h) = NEON_SCENE_SIZE;
    Ok(Camera {
        width: w,
        height: h,
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
        dist,
        height_m: None,
        pitch_deg: None,
    })
}

fn default_fixation_layout() -> Layout {
    use Scalar::*;
    Layout::new(&[
        ("event_type", I32),
        ("start_timestamp_ns", I64),
        ("end_timestamp_ns", I64),
        ("start_gaze_x", F32),
        ("start_gaze_y", F32),
        ("end_gaze_x", F32),
        ("end_gaze_y", F32),
        ("mean_gaze_x", F32),
        ("mean_gaze_y", F32),
        ("amplitude_pixels", F32),
        ("amplitude_angle_deg", F32),
        ("mean_velocity", F32),
        ("max_velocity", F32),
    ])
}

/// Reads `fixations ps*.raw`: (fixations, saccades), each numbered from 1 in order of start;
/// fixation means get `offset` added. What is tolerated (a trailing record without its
/// timestamp) is added to `warnings`.
pub fn read_fixations(
    dir: &Path,
    offset: (f64, f64),
    warnings: &mut Vec<String>,
) -> Result<(Vec<EyeEvent>, Vec<EyeEvent>)> {
    let layout = Layout::load_or(
        &dir.join("fixations.dtype"),
        default_fixation_layout(),
        &[
            "event_type",
            "start_timestamp_ns",
            "end_timestamp_ns",
            "mean_gaze_x",
            "mean_gaze_y",
        ],
    )?;
    let (mut fix, mut sac) = (vec![], vec![]);
    for raw_path in parts(dir, "fixations", "raw") {
        let mut r = RawReader::open(&raw_path, layout.size())?;
        let time_path = with_ext(&raw_path, "time");
        if time_path.exists() {
            let (n, warn) =
                paired_length(&raw_path, r.len(), &time_path, record_count(&time_path, 8)?)?;
            r.limit(n);
            warnings.extend(warn);
        }
        while let Some((i, rec)) = r.next_record()? {
            let kind = layout.get_i64(rec, "event_type");
            let (s, e) = (
                layout.get_i64(rec, "start_timestamp_ns"),
                layout.get_i64(rec, "end_timestamp_ns"),
            );
            if e < s {
                return Err(DataError::record(
                    &raw_path,
                    i,
                    format!("end {e} ns before start {s} ns"),
                ));
            }
            let (mx, my) = (
                layout.get_f64(rec, "mean_gaze_x"),
                layout.get_f64(rec, "mean_gaze_y"),
            );
            match kind {
                1 => {
                    if !mx.is_finite() || !my.is_finite() {
                        return Err(DataError::record(
                            &raw_path,
                            i,
                            format!("fixation mean is not finite ({mx}, {my})"),
                        ));
                    }
                    fix.push(EyeEvent {
                        kind: EventKind::Fixation,
                        id: 0,
                        start_ns: s,
                        end_ns: e,
                        point: Some((mx + offset.0, my + offset.1)),
                    });
                }
                0 => sac.push(EyeEvent {
                    kind: EventKind::Saccade,
                    id: 0,
                    start_ns: s,
                    end_ns: e,
                    point: None,
                }),
                other => {
                    return Err(DataError::record(
                        &raw_path,
                        i,
                        format!("event_type {other}, expected 1 (fixation) or 0 (saccade)"),
                    ))
                }
            }
        }
    }
    Ok((
        number_events(fix, EventKind::Fixation),
        number_events(sac, EventKind::Saccade),
    ))
}

/// Reads `blinks ps*.raw`, numbered from 1; what is tolerated is added to `warnings`.
pub fn read_blinks(dir: &Path, warnings: &mut Vec<String>) -> Result<Vec<EyeEvent>> {
    use Scalar::*;
    let layout = Layout::load_or(
        &dir.join("blinks.dtype"),
        Layout::new(&[
            ("event_type", I32),
            ("start_timestamp_ns", I64),
            ("end_timestamp_ns", I64),
        ]),
        &["start_timestamp_ns", "end_timestamp_ns"],
    )?;
    let mut out = vec![];
    for raw_path in parts(dir, "blinks", "raw") {
        let mut r = RawReader::open(&raw_path, layout.size())?;
        let time_path = with_ext(&raw_path, "time");
        if time_path.exists() {
            let (n, warn) =
                paired_length(&raw_path, r.len(), &time_path, record_count(&time_path, 8)?)?;
            r.limit(n);
            warnings.extend(warn);
        }
        while let Some((i, rec)) = r.next_record()? {
            let (s, e) = (
                layout.get_i64(rec, "start_timestamp_ns"),
                layout.get_i64(rec, "end_timestamp_ns"),
            );
            if e < s {
                return Err(DataError::record(
                    &raw_path,
                    i,
                    format!("end {e} ns before start {s} ns"),
                ));
            }
            out.push(EyeEvent {
                kind: EventKind::Blink,
                id: 0,
                start_ns: s,
                end_ns: e,
                point: None,
            });
        }
    }
    Ok(number_events(out, EventKind::Blink))
}

/// The gaze stream to read: `(raw, time, worn)` files per part.
fn gaze_sources(
    dir: &Path,
    stream: super::GazeStream,
) -> Result<Vec<(PathBuf, PathBuf, Option<PathBuf>)>> {
    let g200 = dir.join("gaze_200hz.raw");
    if g200.exists() && stream == super::GazeStream::Prefer200Hz {
        let worn = dir.join("worn_200hz.raw");
        return Ok(vec![(
            g200,
            dir.join("gaze_200hz.time"),
            worn.exists().then_some(worn),
        )]);
    }
    let ps = parts(dir, "gaze", "raw");
    if ps.is_empty() {
        return Err(DataError::missing(
            dir.join("gaze ps1.raw"),
            "gaze samples (gaze_200hz.raw or gaze ps*.raw)",
        ));
    }
    Ok(ps
        .into_iter()
        .map(|raw| {
            let name = raw
                .file_name()
                .unwrap()
                .to_string_lossy()
                .replace("gaze ", "worn ");
            let worn = raw.with_file_name(name);
            let time = with_ext(&raw, "time");
            (raw, time, worn.exists().then_some(worn))
        })
        .collect())
}

/// Streams the gaze samples into the writer; returns the number written.
fn import_gaze(
    dir: &Path,
    stream: super::GazeStream,
    cam: &Camera,
    fix: &[EyeEvent],
    sac: &[EyeEvent],
    blinks: &[EyeEvent],
    w: &mut RecordingWriter,
) -> Result<usize> {
    use Scalar::*;
    let layout = Layout::load_or(
        &dir.join("gaze.dtype"),
        Layout::new(&[("x", F32), ("y", F32)]),
        &["x", "y"],
    )?;
    let (mut fi, mut si, mut bi) = (
        EventIds::new(fix),
        EventIds::new(sac),
        EventIds::new(blinks),
    );
    let mut n = 0;
    let mut order = crate::error::MonotonicCheck::default();
    for (raw_path, time_path, worn_path) in gaze_sources(dir, stream)? {
        if !time_path.exists() {
            return Err(DataError::missing(&time_path, "gaze timestamps"));
        }
        let mut raw = RawReader::open(&raw_path, layout.size())?;
        let mut time = TimeReader::open(&time_path)?;
        let (mut n_part, warn) = paired_length(&raw_path, raw.len(), &time_path, time.len())?;
        warn.into_iter().for_each(|m| w.warn(m));
        let mut worn = match &worn_path {
            Some(p) => {
                let r = RawReader::open(p, 1)?;
                let (n, warn) = paired_length(p, r.len(), &time_path, time.len())?;
                warn.into_iter().for_each(|m| w.warn(m));
                n_part = n_part.min(n);
                Some(r)
            }
            None => {
                w.warn(format!(
                    "{}: no worn stream; all samples taken as worn",
                    raw_path.display()
                ));
                None
            }
        };
        raw.limit(n_part);
        time.limit(n_part);
        while let Some((i, rec)) = raw.next_record()? {
            let t = time.next_time()?.expect("limited to the paired length");
            order
                .check(t)
                .map_err(|m| DataError::record(&time_path, i, format!("{m} (across parts)")))?;
            let (x, y) = (layout.get_f64(rec, "x"), layout.get_f64(rec, "y"));
            if let Some(msg) = gaze_point_problem(x, y, cam) {
                return Err(DataError::record(&raw_path, i, msg));
            }
            let is_worn = match worn.as_mut() {
                Some(r) => r.next_record()?.expect("limited to the paired length").1[0] != 0,
                None => true,
            };
            w.gaze(&GazeSample {
                t_ns: t,
                point: Some((x, y)),
                worn: is_worn,
                fixation_id: fi.at(t),
                saccade_id: si.at(t),
                blink_id: bi.at(t),
            })?;
            n += 1;
        }
    }
    Ok(n)
}

fn import_imu(dir: &Path, w: &mut RecordingWriter) -> Result<usize> {
    use Scalar::*;
    let default = Layout::new(&[
        ("timestamp_ns", I64),
        ("gyro_x", F32),
        ("gyro_y", F32),
        ("gyro_z", F32),
        ("accel_x", F32),
        ("accel_y", F32),
        ("accel_z", F32),
        ("quaternion_w", F32),
        ("quaternion_x", F32),
        ("quaternion_y", F32),
        ("quaternion_z", F32),
    ]);
    let names = [
        "timestamp_ns",
        "gyro_x",
        "gyro_y",
        "gyro_z",
        "accel_x",
        "accel_y",
        "accel_z",
        "quaternion_w",
        "quaternion_x",
        "quaternion_y",
        "quaternion_z",
    ];
    let layout = Layout::load_or(&dir.join("imu.dtype"), default, &names)?;
    let mut n = 0;
    let imu_parts = parts(dir, "imu", "raw");
    if imu_parts.is_empty() {
        let ext = if parts(dir, "extimu", "raw").is_empty() {
            ""
        } else {
            " (extimu ps*.raw, Neon's protobuf IMU, is not read)"
        };
        w.warn(format!("no imu ps*.raw: IMU absent{ext}"));
    }
    for raw_path in imu_parts {
        let mut r = RawReader::open(&raw_path, layout.size())?;
        let mut order = crate::error::MonotonicCheck::default();
        while let Some((i, rec)) = r.next_record()? {
            let t = layout.get_i64(rec, "timestamp_ns");
            order
                .check(t)
                .map_err(|m| DataError::record(&raw_path, i, m.to_string()))?;
            let g = |k| layout.get_f64(rec, k) as f32;
            w.imu(&ImuSample {
                t_ns: t,
                gyro_dps: [g("gyro_x"), g("gyro_y"), g("gyro_z")],
                acc_g: [g("accel_x"), g("accel_y"), g("accel_z")],
                quat_wxyz: [
                    g("quaternion_w"),
                    g("quaternion_x"),
                    g("quaternion_y"),
                    g("quaternion_z"),
                ],
            })?;
            n += 1;
        }
    }
    Ok(n)
}

/// Writes the scene frame timestamps of every part, in part order, and attaches the scene video
/// of the first part; marks the frames of every other part, and of a first part without video,
/// as imageless (`meta.json` `imageless_frames`) with a warning naming the part. Returns the
/// frames.
///
/// Only one video is attached because a GazeNav recording holds one scene video whose frame `i`
/// is frame index `i`: the first part's video starts at index 0, a later part's would not.
fn import_frames(dir: &Path, w: &mut RecordingWriter) -> Result<Vec<FrameStamp>> {
    let frame_parts = numbered_parts(dir, SCENE_STEM, "time");
    if frame_parts.is_empty() {
        return Err(DataError::missing(
            dir.join(format!("{SCENE_STEM} ps1.time")),
            "scene frame timestamps",
        ));
    }
    let mut frames = Vec::new();
    for (k, (part, tp)) in frame_parts.iter().enumerate() {
        let first = frames.len() as u32;
        for t in TimeReader::read_all(tp)? {
            let f = FrameStamp {
                index: frames.len() as u32,
                t_ns: t,
            };
            w.frame(f)?;
            frames.push(f);
        }
        let count = frames.len() as u32 - first;
        let video = tp.with_extension("mp4");
        let has_video = video.exists();
        if k == 0 && has_video {
            super::attach_video(w, &video, count)?;
            continue;
        }
        if count == 0 {
            continue;
        }
        let range = format!("its {count} frames (index {first}–{})", first + count - 1);
        w.warn(if has_video {
            format!(
                "scene video part {part} ({}) is not attached (one scene video per recording, the first part's): {range} have no image",
                video.display()
            )
        } else {
            format!(
                "scene video part {part} ({}) is absent while its .time exists: {range} have no image",
                video.display()
            )
        });
        w.meta_mut()
            .imageless_frames
            .push([first, first + count - 1]);
    }
    Ok(frames)
}

/// Imports a native Neon recording into `dataset`; returns the recording's folder.
///
/// What a real device writes is tolerated as Pupil Labs' loader does, each with a warning in
/// `meta.json` (and the log): a stream one record longer or shorter than its timestamps,
/// absent fixation, blink, IMU or worn streams, scene video parts missing. What is broken stays
/// an error: larger length mismatches, truncated records, timestamps that repeat or go back,
/// non-finite values (docs/format.md, *Importing Neon native recordings*).
pub fn import(dir: &Path, dataset: &Path, opts: &ImportOptions) -> Result<PathBuf> {
    let info = read_info(&dir.join("info.json"))?;
    let cam = read_calibration(&dir.join("calibration.bin"))?;
    let apply_offset = fixation_means_lack_offset(&info.app_version);
    let offset = if apply_offset {
        info.gaze_offset
    } else {
        (0.0, 0.0)
    };
    let mut warnings = Vec::new();
    if parts(dir, "fixations", "raw").is_empty() {
        warnings.push("no fixations ps*.raw: no fixation or saccade events".to_string());
    }
    if parts(dir, "blinks", "raw").is_empty() {
        warnings.push("no blinks ps*.raw: no blink events".to_string());
    }
    let (fix, sac) = read_fixations(dir, offset, &mut warnings)?;
    let blinks = read_blinks(dir, &mut warnings)?;

    let id = opts.id.clone().unwrap_or_else(|| {
        if info.recording_id.is_empty() {
            super::folder_name(dir)
        } else {
            info.recording_id.clone()
        }
    });
    let mut meta = Meta::new(id, opts.scenario, cam.clone(), info.start_time);
    meta.participant = info.wearer_id.clone();
    meta.scene = opts.scene.clone().unwrap_or_default();
    meta.source = serde_json::json!({
        "kind": "neon-native",
        "path": dir.display().to_string(),
        "app_version": info.app_version,
        "gaze_offset": [info.gaze_offset.0, info.gaze_offset.1],
        "fixation_offset_applied": apply_offset,
        "info": info.raw,
    });
    let mut w = RecordingWriter::create(dataset, meta)?;
    for m in warnings {
        w.warn(m);
    }
    let frames = import_frames(dir, &mut w)?;
    import_gaze(dir, opts.gaze_stream, &cam, &fix, &sac, &blinks, &mut w)?;
    write_events(&mut w, &fix, &sac, &blinks)?;
    import_imu(dir, &mut w)?;
    super::finish(w, &frames, opts)
}
