//! Importers: Pupil Labs Neon (native folder and Cloud CSV export), position logs, COCO instance
//! masks. Each streams its inputs into a [`RecordingWriter`], so an import holds no more than the
//! frame index and the (small) event lists in memory and never leaves a partial recording.

pub mod coco;
pub mod columns;
pub mod common;
pub mod neon_csv;
pub mod neon_native;
pub mod positions;
pub mod raw;

use crate::error::{DataError, Result};
use crate::format::RecordingWriter;
use crate::types::{FrameStamp, Scenario, VideoRef};
use std::path::{Path, PathBuf};

/// Options common to every recording import.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// Recording id (default: the source's id or folder name).
    pub id: Option<String>,
    /// Scenario label.
    pub scenario: Scenario,
    /// Scene label.
    pub scene: Option<String>,
    /// Walker positions to attach.
    pub positions: Option<positions::PositionsCsv>,
    /// Pedestrian instances to attach.
    pub instances: Option<coco::CocoImport>,
    /// Which Neon gaze stream a native import reads.
    pub gaze_stream: GazeStream,
}

/// Neon native recordings hold two gaze streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GazeStream {
    /// `gaze_200hz.*` (re-computed at 200 Hz after the recording, as Pupil Cloud does) when
    /// present, else the real-time stream. pl-neon-recording prefers it too.
    #[default]
    Prefer200Hz,
    /// `gaze ps*.*`, the real-time stream computed on the phone during the recording.
    Realtime,
}

impl std::str::FromStr for GazeStream {
    type Err = crate::error::UnknownName;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s {
            "200hz" => Ok(GazeStream::Prefer200Hz),
            "realtime" => Ok(GazeStream::Realtime),
            _ => Err(crate::error::UnknownName::new(
                "gaze stream",
                s,
                "200hz, realtime",
            )),
        }
    }
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            id: None,
            scenario: Scenario::Other,
            scene: None,
            positions: None,
            instances: None,
            gaze_stream: GazeStream::default(),
        }
    }
}

/// Which Neon layout a folder holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NeonLayout {
    /// On-device native recording.
    Native,
    /// Pupil Cloud "Timeseries Data (+ Scene Video)" export.
    CloudCsv,
}

/// Detects the Neon layout of a folder.
pub fn detect_neon(dir: &Path) -> Result<NeonLayout> {
    if !dir.exists() {
        return Err(DataError::file(dir, "does not exist"));
    }
    if !dir.is_dir() {
        return Err(DataError::file(
            dir,
            "is a file, not a folder (give the Neon recording folder or Cloud export folder)",
        ));
    }
    if neon_native::is_native(dir) {
        Ok(NeonLayout::Native)
    } else if dir.join("gaze.csv").exists() {
        Ok(NeonLayout::CloudCsv)
    } else {
        Err(DataError::file(dir, "neither a Neon native recording (info.json + gaze ps*.raw) nor a Cloud CSV export (gaze.csv)"))
    }
}

/// Imports a Neon recording of either layout into `dataset`.
pub fn import_neon(dir: &Path, dataset: &Path, opts: &ImportOptions) -> Result<PathBuf> {
    match detect_neon(dir)? {
        NeonLayout::Native => neon_native::import(dir, dataset, opts),
        NeonLayout::CloudCsv => neon_csv::import(dir, dataset, opts),
    }
}

pub(crate) fn folder_name(dir: &Path) -> String {
    dir.canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().to_string()))
        .unwrap_or_else(|| "recording".into())
        .replace(' ', "_")
}

/// Copies the scene video into the recording and checks its frame count when ffprobe is present.
pub(crate) fn attach_video(w: &mut RecordingWriter, video: &Path, timestamps: u32) -> Result<()> {
    let dest = w.work_dir().join("scene.mp4");
    std::fs::copy(video, &dest).map_err(|e| DataError::io(video, e))?;
    w.meta_mut().video = Some(VideoRef::Mp4 {
        file: "scene.mp4".into(),
    });
    match crate::video::count_packets(video) {
        Ok(n) if n != timestamps => w.warn(format!(
            "{}: {n} video frames but {timestamps} frame timestamps",
            video.display()
        )),
        Ok(_) => {}
        Err(e) => w.warn(format!("frame count not checked: {e}")),
    }
    Ok(())
}

/// Attaches positions and instances, then moves the recording into place.
pub(crate) fn finish(
    mut w: RecordingWriter,
    frames: &[FrameStamp],
    opts: &ImportOptions,
) -> Result<PathBuf> {
    if let Some(p) = &opts.positions {
        let n = p.import_into(&mut w)?;
        if n == 0 {
            w.warn(format!("{}: no positions", p.path.display()));
        }
    } else {
        w.warn("no walker positions given (--positions): positions.csv absent");
    }
    if let Some(c) = &opts.instances {
        c.import_into(&mut w, frames)?;
    }
    w.finish()
}
