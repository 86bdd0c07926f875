//! Importer for a Pupil Cloud "Timeseries Data (+ Scene Video)" export of a Neon recording:
//! gaze.csv, fixations.csv, saccades.csv, blinks.csv, world_timestamps.csv, imu.csv,
//! scene_camera.json, info.json and the scene `.mp4`. Columns are found by header name.

use super::columns::ColumnCsv;
use super::common::*;
use super::neon_native::{read_info, NEON_SCENE_SIZE};
use super::ImportOptions;
use crate::camera::Camera;
use crate::error::{DataError, MonotonicCheck, Result};
use crate::format::RecordingWriter;
use crate::types::*;
use std::path::{Path, PathBuf};

/// Reads Neon's `scene_camera.json` (`camera_matrix` 3×3, `dist_coefs` 1×8).
pub fn read_scene_camera(path: &Path) -> Result<Camera> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DataError::unreadable(path, "scene camera intrinsics", e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| DataError::line(path, e.line(), e.to_string()))?;
    let k: Vec<Vec<f64>> = v
        .get("camera_matrix")
        .and_then(|m| serde_json::from_value(m.clone()).ok())
        .filter(|m: &Vec<Vec<f64>>| m.len() == 3 && m.iter().all(|r| r.len() == 3))
        .ok_or_else(|| DataError::file(path, "field camera_matrix missing or not a 3×3 matrix"))?;
    let dist: Vec<f64> = match v
        .get("dist_coefs")
        .or_else(|| v.get("distortion_coefficients"))
    {
        Some(d) => {
            let flat: Option<Vec<f64>> = serde_json::from_value::<Vec<Vec<f64>>>(d.clone())
                .map(|r| r.into_iter().flatten().collect())
                .or_else(|_| serde_json::from_value::<Vec<f64>>(d.clone()))
                .ok();
            flat.ok_or_else(|| DataError::file(path, "field dist_coefs is not a list of numbers"))?
        }
        None => vec![],
    };
    if k[0][0] <= 0.0 || k[1][1] <= 0.0 {
        return Err(DataError::file(
            path,
            "camera_matrix has non-positive focal lengths",
        ));
    }
    let (w, h) = NEON_SCENE_SIZE;
    Ok(Camera {
        width: w,
        height: h,
        fx: k[0][0],
        fy: k[1][1],
        cx: k[0][2],
        cy: k[1][2],
        dist,
        height_m: None,
        pitch_deg: None,
    })
}

/// Reads an events CSV (`{kind} id`, `start timestamp [ns]`, `end timestamp [ns]`, optional mean
/// point columns); a missing file is no events.
fn read_events(
    path: &Path,
    kind: EventKind,
    point_cols: Option<(&str, &str)>,
) -> Result<Vec<EyeEvent>> {
    if !path.exists() {
        log::warn!("{}: absent, no {} events", path.display(), kind.name());
        return Ok(vec![]);
    }
    let mut c = ColumnCsv::open(path)?;
    let s = c.require(&["start timestamp [ns]"])?;
    let e = c.require(&["end timestamp [ns]"])?;
    let pc = match point_cols {
        Some((x, y)) => Some((c.require(&[x])?, c.require(&[y])?)),
        None => None,
    };
    let mut out = vec![];
    while c.next_row()? {
        let (start_ns, end_ns) = (c.parse_ns(s)?, c.parse_ns(e)?);
        if end_ns < start_ns {
            return Err(c.error("end timestamp before start timestamp"));
        }
        let point = match pc {
            Some((xi, yi)) => Some((c.parse_finite(xi)?, c.parse_finite(yi)?)),
            None => None,
        };
        out.push(EyeEvent {
            kind,
            id: 0,
            start_ns,
            end_ns,
            point,
        });
    }
    Ok(number_events(out, kind))
}

fn import_imu(path: &Path, w: &mut RecordingWriter) -> Result<()> {
    if !path.exists() {
        return Ok(());
    }
    let mut c = ColumnCsv::open(path)?;
    let t = c.require(&["timestamp [ns]"])?;
    let cols: Vec<usize> = [
        "gyro x [deg/s]",
        "gyro y [deg/s]",
        "gyro z [deg/s]",
        "acceleration x [g]",
        "acceleration y [g]",
        "acceleration z [g]",
        "quaternion w",
        "quaternion x",
        "quaternion y",
        "quaternion z",
    ]
    .iter()
    .map(|n| c.require(&[n]))
    .collect::<Result<_>>()?;
    let mut order = MonotonicCheck::default();
    while c.next_row()? {
        let t_ns = c.parse_ns(t)?;
        order.check(t_ns).map_err(|m| c.error(m.to_string()))?;
        let v: Vec<f32> = cols
            .iter()
            .map(|&i| c.parse_finite(i).map(|v| v as f32))
            .collect::<Result<_>>()?;
        w.imu(&ImuSample {
            t_ns,
            gyro_dps: [v[0], v[1], v[2]],
            acc_g: [v[3], v[4], v[5]],
            quat_wxyz: [v[6], v[7], v[8], v[9]],
        })?;
    }
    Ok(())
}

fn parse_worn(c: &ColumnCsv, i: usize) -> Result<bool> {
    match c.text(i).to_ascii_lowercase().as_str() {
        "" | "1" | "1.0" | "true" | "255" => Ok(true),
        "0" | "0.0" | "false" => Ok(false),
        other => Err(c.error(format!("column \"worn\": expected 0/1, got {other:?}"))),
    }
}

/// Imports a Cloud CSV export into `dataset`; returns the recording's folder.
pub fn import(dir: &Path, dataset: &Path, opts: &ImportOptions) -> Result<PathBuf> {
    let cam = read_scene_camera(&dir.join("scene_camera.json"))?;
    let info_path = dir.join("info.json");
    let info = if info_path.exists() {
        Some(read_info(&info_path)?)
    } else {
        None
    };
    let apply_offset = info
        .as_ref()
        .is_some_and(|i| fixation_means_lack_offset(&i.app_version));
    // Cloud's "fixation x/y [px]" already include the wearer's gaze offset.
    let fix = read_events(
        &dir.join("fixations.csv"),
        EventKind::Fixation,
        Some(("fixation x [px]", "fixation y [px]")),
    )?;
    let sac = read_events(&dir.join("saccades.csv"), EventKind::Saccade, None)?;
    let blinks = read_events(&dir.join("blinks.csv"), EventKind::Blink, None)?;

    // Frame timestamps first: they are small and give the time origin when info.json is absent.
    let wt_path = dir.join("world_timestamps.csv");
    let mut frames = vec![];
    {
        let mut c = ColumnCsv::open(&wt_path)?;
        let t = c.require(&["timestamp [ns]"])?;
        let mut order = MonotonicCheck::default();
        while c.next_row()? {
            let t_ns = c.parse_ns(t)?;
            order.check(t_ns).map_err(|m| c.error(m.to_string()))?;
            frames.push(FrameStamp {
                index: frames.len() as u32,
                t_ns,
            });
        }
    }
    let origin = info
        .as_ref()
        .map(|i| i.start_time)
        .or(frames.first().map(|f| f.t_ns))
        .unwrap_or(0);
    let id = opts.id.clone().unwrap_or_else(|| match &info {
        Some(i) if !i.recording_id.is_empty() => i.recording_id.clone(),
        _ => super::folder_name(dir),
    });
    let mut meta = Meta::new(id, opts.scenario, cam.clone(), origin);
    meta.participant = info
        .as_ref()
        .map(|i| i.wearer_id.clone())
        .unwrap_or_default();
    meta.scene = opts.scene.clone().unwrap_or_default();
    meta.source = serde_json::json!({
        "kind": "neon-cloud-csv",
        "path": dir.display().to_string(),
        "app_version": info.as_ref().map(|i| i.app_version.clone()),
        "gaze_offset": info.as_ref().map(|i| [i.gaze_offset.0, i.gaze_offset.1]),
        "fixation_offset_applied": apply_offset,
        "info": info.as_ref().map(|i| i.raw.clone()),
    });
    let mut w = RecordingWriter::create(dataset, meta)?;
    if info.is_none() {
        w.warn("info.json absent: recording id from the folder name, time origin = first frame");
    }
    for f in &frames {
        w.frame(*f)?;
    }
    let mut mp4s: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| DataError::io(dir, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("mp4")))
        .collect();
    mp4s.sort();
    match mp4s.first() {
        Some(v) => super::attach_video(&mut w, v, frames.len() as u32)?,
        None => w.warn("scene video (.mp4) is absent: frame timestamps only"),
    }

    let gaze_path = dir.join("gaze.csv");
    let mut c = ColumnCsv::open(&gaze_path)?;
    let ti = c.require(&["timestamp [ns]"])?;
    let xi = c.require(&["gaze x [px]"])?;
    let yi = c.require(&["gaze y [px]"])?;
    let wi = c.find(&["worn"]);
    let (mut fi, mut si, mut bi) = (
        EventIds::new(&fix),
        EventIds::new(&sac),
        EventIds::new(&blinks),
    );
    let mut order = MonotonicCheck::default();
    while c.next_row()? {
        let t = c.parse_ns(ti)?;
        order.check(t).map_err(|m| c.error(m.to_string()))?;
        let x: Option<f64> = c.parse_opt(xi)?;
        let y: Option<f64> = c.parse_opt(yi)?;
        let point = match (x, y) {
            (Some(x), Some(y)) => {
                if let Some(msg) = gaze_point_problem(x, y, &cam) {
                    return Err(c.error(msg));
                }
                Some((x, y))
            }
            (None, None) => None,
            _ => return Err(c.error("only one of gaze x, gaze y is present")),
        };
        let worn = match wi {
            Some(i) => parse_worn(&c, i)?,
            None => true,
        };
        w.gaze(&GazeSample {
            t_ns: t,
            point,
            worn,
            fixation_id: fi.at(t),
            saccade_id: si.at(t),
            blink_id: bi.at(t),
        })?;
    }
    write_events(&mut w, &fix, &sac, &blinks)?;
    import_imu(&dir.join("imu.csv"), &mut w)?;
    super::finish(w, &frames, opts)
}
