//! The fuzz targets: one per parser family a user can feed gazenav.
//!
//! A target lays the input out as the files its parser reads and runs the parser as the command
//! line would. Multi-file targets cut the input at [`scratch::SEPARATOR`]: part `i` becomes file
//! `files[i]`, and an empty part leaves that file absent, so the fuzzer also explores missing
//! files. A target returns the parser's error message, if any, so that the smoke run can check
//! that every refusal names a file under the scratch folder.

use crate::scratch::{self, Scratch};
use gazenav_data::import::{coco, neon_csv, neon_native, positions, GazeStream, ImportOptions};
use gazenav_data::{summary, sync, FrameStamp, Recording};

/// What a target run ended with: `Ok` or the parser's error message.
pub type Outcome = Result<(), String>;

/// A fuzz target.
pub struct Target {
    /// Name (AFL binary, corpus folder, `docs/fuzzing.md`).
    pub name: &'static str,
    /// File names of a multi-file input, in order; empty for a one-file target.
    pub files: &'static [&'static str],
    /// Runs the parser on one input.
    pub run: fn(&mut Scratch, &[u8]) -> Outcome,
}

/// Every target.
pub const TARGETS: &[Target] = &[
    Target {
        name: "neon_native",
        files: NEON_NATIVE_FILES,
        run: neon_native,
    },
    Target {
        name: "neon_cloud_csv",
        files: NEON_CLOUD_FILES,
        run: neon_cloud_csv,
    },
    Target {
        name: "positions_csv",
        files: &[],
        run: positions_csv,
    },
    Target {
        name: "coco_rle",
        files: &[],
        run: coco_rle,
    },
    Target {
        name: "coco_keypoints",
        files: &[],
        run: coco_keypoints,
    },
    Target {
        name: "mot",
        files: &[],
        run: mot,
    },
    Target {
        name: "ethucy",
        files: &[],
        run: ethucy,
    },
    Target {
        name: "gaze_samples",
        files: GAZE_SAMPLE_FILES,
        run: gaze_samples,
    },
    Target {
        name: "recording",
        files: RECORDING_FILES,
        run: recording,
    },
];

/// The target called `name`.
pub fn by_name(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

/// Files of a Neon native recording the importer reads (`.dtype`, `.raw`, `.time`,
/// `calibration.bin`, `info.json`), the real-time stream in two parts.
pub const NEON_NATIVE_FILES: &[&str] = &[
    "info.json",
    "calibration.bin",
    "gaze_200hz.raw",
    "gaze_200hz.time",
    "worn_200hz.raw",
    "Neon Scene Camera v1 ps1.time",
    "Neon Scene Camera v1 ps2.time",
    "fixations ps1.raw",
    "fixations ps1.time",
    "blinks ps1.raw",
    "blinks ps1.time",
    "imu ps1.raw",
    "gaze.dtype",
    "fixations.dtype",
    "imu.dtype",
    "gaze ps1.raw",
    "gaze ps1.time",
    "worn ps1.raw",
    "gaze ps2.raw",
    "gaze ps2.time",
];

/// Files of a Pupil Cloud "Timeseries Data" export.
pub const NEON_CLOUD_FILES: &[&str] = &[
    "scene_camera.json",
    "info.json",
    "gaze.csv",
    "fixations.csv",
    "saccades.csv",
    "blinks.csv",
    "world_timestamps.csv",
    "imu.csv",
];

/// A gaze-sample CSV (`gazenav events --samples`) and its camera file.
pub const GAZE_SAMPLE_FILES: &[&str] = &["samples.csv", "camera.json"];

/// Files of a recording in the GazeNav format (`docs/format.md`), as `inspect`, `events`,
/// `track` and `train` read them.
pub const RECORDING_FILES: &[&str] = &[
    "meta.json",
    "frames.csv",
    "gaze.csv",
    "positions.csv",
    "events.csv",
    "instances.jsonl",
    "agents.jsonl",
];

fn named<'a>(names: &[&'a str], data: &'a [u8]) -> Vec<(&'a str, &'a [u8])> {
    let parts = scratch::split(data);
    names
        .iter()
        .zip(parts.into_iter().chain(std::iter::repeat(&b""[..])))
        .map(|(n, c)| (if c.is_empty() { "" } else { *n }, c))
        .collect()
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// `gazenav import neon` on a native folder, with both gaze streams.
pub fn neon_native(s: &mut Scratch, data: &[u8]) -> Outcome {
    let dir = s.folder(&named(NEON_NATIVE_FILES, data));
    let out = s.out();
    let mut first = Ok(());
    for stream in [GazeStream::Prefer200Hz, GazeStream::Realtime] {
        let opts = ImportOptions {
            gaze_stream: stream,
            ..Default::default()
        };
        let r = neon_native::import(&dir, &out, &opts)
            .map(drop)
            .map_err(err);
        if first.is_ok() {
            first = r;
        }
    }
    first
}

/// `gazenav import neon` on a Cloud CSV export.
pub fn neon_cloud_csv(s: &mut Scratch, data: &[u8]) -> Outcome {
    let dir = s.folder(&named(NEON_CLOUD_FILES, data));
    neon_csv::import(&dir, &s.out(), &ImportOptions::default())
        .map(drop)
        .map_err(err)
}

/// `--positions` CSV, read in nanoseconds and in seconds.
pub fn positions_csv(s: &mut Scratch, data: &[u8]) -> Outcome {
    let p = s.file("positions.csv", data);
    let mut cfg = positions::PositionsCsv::new(&p);
    let ns = cfg.for_each(|_| Ok(())).map(drop).map_err(err);
    cfg.unit = positions::TimeUnit::S;
    cfg.clock_offset_ns = i64::MAX / 2;
    let _ = cfg.for_each(|_| Ok(()));
    ns
}

/// `gazenav import coco` (COCO dataset or results JSON with RLE masks), matched by index and by
/// timestamp to 300 frames at 30 Hz; every accepted mask is decoded, as consumers do.
pub fn coco_rle(s: &mut Scratch, data: &[u8]) -> Outcome {
    let p = s.file("instances.json", data);
    let frames: Vec<FrameStamp> = (0..300)
        .map(|i| FrameStamp {
            index: i,
            t_ns: i64::from(i) * 33_333_333,
        })
        .collect();
    let mut first = Ok(());
    for m in [coco::FrameMatch::Index, coco::FrameMatch::Timestamp] {
        let mut c = coco::CocoImport::new(&p);
        c.matching = m;
        c.category = None;
        match c.read(&frames) {
            Ok(per_frame) => {
                for inst in per_frame.values().flatten() {
                    let rle = gazenav_data::Rle::from_json(&inst.mask).map_err(|e| {
                        format!("{}: re-reading an accepted mask: {e}", p.display())
                    })?;
                    std::hint::black_box(rle.decode());
                }
            }
            Err(e) if first.is_ok() => first = Err(err(e)),
            Err(_) => {}
        }
    }
    first
}

/// COCO-17 person keypoints: a recording's `keypoints.json` as `Recording::keypoints` reads it,
/// and `gazenav import coco`'s keypoint path matched by index and by timestamp to 300 frames at
/// 30 Hz; every accepted pose is written back as a results entry, as the recording writer does.
pub fn coco_keypoints(s: &mut Scratch, data: &[u8]) -> Outcome {
    let p = s.file("keypoints.json", data);
    let own = gazenav_data::keypoints::read_keypoints_file(&p).map_err(err);
    if let Ok(Some(poses)) = &own {
        for pose in poses {
            std::hint::black_box(pose.to_result_json());
        }
    }
    let frames: Vec<FrameStamp> = (0..300)
        .map(|i| FrameStamp {
            index: i,
            t_ns: i64::from(i) * 33_333_333,
        })
        .collect();
    for m in [coco::FrameMatch::Index, coco::FrameMatch::Timestamp] {
        let mut c = coco::CocoImport::new(&p);
        c.matching = m;
        if let Ok(per_frame) = c.read_keypoints(&frames) {
            for pose in per_frame.values().flatten() {
                std::hint::black_box(pose.count_above(0.2));
            }
        }
    }
    own.map(drop)
}

/// MOTChallenge detections, ground truth and tracker results.
pub fn mot(s: &mut Scratch, data: &[u8]) -> Outcome {
    use gazenav_perception::mot;
    let p = s.file("det.txt", data);
    let det = mot::read_detections(&p).map(drop).map_err(err);
    if let Ok(rows) = mot::read_ground_truth(&p) {
        std::hint::black_box(mot::group_by_frame(&rows));
    }
    if let Ok(rows) = mot::read_results(&p) {
        std::hint::black_box(mot::format_results(&rows));
    }
    det
}

/// An ETH/UCY trajectory file, cut into Social-GAN windows.
pub fn ethucy(s: &mut Scratch, data: &[u8]) -> Outcome {
    use crate::ethucy;
    let p = s.file("biwi_eth.txt", data);
    let rows = ethucy::read_file(&p).map_err(err)?;
    std::hint::black_box(ethucy::sgan_windows(
        &rows,
        &ethucy::WindowConfig::default(),
    ));
    Ok(())
}

/// A gaze-sample CSV (`t_ns,x_px,y_px[,worn,blink]`) and a camera file.
pub fn gaze_samples(s: &mut Scratch, data: &[u8]) -> Outcome {
    let files = named(GAZE_SAMPLE_FILES, data);
    let dir = s.folder(&files);
    // The reader stops at its first error, as `gazenav events` does.
    let samples = match gazenav_gaze::SampleReader::open(dir.join(GAZE_SAMPLE_FILES[0])) {
        Ok(mut r) => r.find_map(Result::err).map_or(Ok(()), |e| Err(err(e))),
        Err(e) => Err(err(e)),
    };
    let _ = gazenav_gaze::read_camera(dir.join(GAZE_SAMPLE_FILES[1]));
    samples
}

/// A GazeNav recording: `inspect`'s summary, synchronisation, training samples, instances.
pub fn recording(s: &mut Scratch, data: &[u8]) -> Outcome {
    let dir = s.folder(&named(RECORDING_FILES, data));
    let rec = Recording::open(&dir).map_err(err)?;
    summary::summarize(&rec).map_err(err)?;
    let steps = sync::synchronise(&rec, &sync::SyncConfig::default()).map_err(err)?;
    let cfg = gazenav_data::samples::SampleConfig::default();
    std::hint::black_box(gazenav_data::samples::cut_samples(
        &rec.meta.id,
        rec.meta.scenario,
        &steps,
        &cfg,
    ));
    for fi in rec.instances().map_err(err)? {
        for inst in fi.instances {
            let rle = gazenav_data::Rle::from_json(&inst.mask).map_err(err)?;
            std::hint::black_box(rle.decode());
        }
    }
    rec.agents().map_err(err)?;
    rec.events().map_err(err)?;
    Ok(())
}
