//! Seed inputs for every target, cut from the shared real data (`../shared/data`) at run time,
//! so no copy of it enters the repository: the first records or lines of each stream, a few KB
//! per seed. Formats the shared data has no file of (positions CSV, COCO JSON) get small
//! hand-made seeds in the layout the docs describe.

use crate::scratch;
use crate::targets::{NEON_CLOUD_FILES, NEON_NATIVE_FILES, RECORDING_FILES};
use std::path::Path;

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("seed source {}: {e}", p.display()))
}

/// The first `n` records of `size` bytes of a binary stream.
fn records(p: &Path, size: usize, from: usize, n: usize) -> Vec<u8> {
    let b = read(p);
    b[(from * size).min(b.len())..((from + n) * size).min(b.len())].to_vec()
}

/// The first `n` lines of a text file (header included).
fn lines(p: &Path, n: usize) -> Vec<u8> {
    let text = String::from_utf8_lossy(&read(p)).into_owned();
    let mut out: String = text.lines().take(n).collect::<Vec<_>>().join("\n");
    out.push('\n');
    out.into_bytes()
}

/// Seeds for a target, from the shared `data` folder; each is one input.
pub fn for_target(name: &str, data: &Path) -> Vec<Vec<u8>> {
    match name {
        "neon_native" => neon_native(data),
        "neon_cloud_csv" => vec![neon_cloud(data)],
        "positions_csv" => vec![
            b"t_ns,x_m,y_m\n1000,0.5,1.25\n2000,0.6,1.3\n3000,0.7,1.35\n".to_vec(),
            b"timestamp,x,y,z\n0,1,2,0\n100,1.1,2.1,0\n".to_vec(),
        ],
        "coco_rle" => coco(),
        "coco_keypoints" => keypoints(),
        "mot" => vec![
            lines(&data.join("mot15/TUD-Campus/det/det.txt"), 20),
            lines(&data.join("mot15/TUD-Campus/gt/gt.txt"), 20),
            lines(&data.join("mot15/TUD-Campus/py_motmetrics_hyp/test.txt"), 20),
        ],
        "ethucy" => vec![lines(&data.join("ethucy/eth/test/biwi_eth.txt"), 80)],
        "gaze_samples" => vec![
            scratch::join(&[
                lines(&data.join("gaze/neon_demo_recording_csv/gaze.csv"), 40),
                read(&data.join("gaze/neon_demo_recording_csv/scene_camera.json")),
            ]),
            scratch::join(&[
                b"t_ns,x_px,y_px,worn,blink\n0,10.5,20.25,1,\n5000000,11,21,1,0\n10000000,,,0,1\n"
                    .to_vec(),
                br#"{"fx":888.4,"fy":888.3,"cx":805.1,"cy":618.6,"width":1600,"height":1200,"dist":[]}"#
                    .to_vec(),
            ]),
        ],
        "recording" => vec![recording(data)],
        other => panic!("no seeds for target {other:?}"),
    }
}

/// The demo recording (data format 2.5, with `.dtype` files, fixations, blinks, IMU) and the
/// multi-part one (2.3: no `.dtype`, no events, a worn record too many), a few records each.
fn neon_native(data: &Path) -> Vec<Vec<u8>> {
    let demo = data.join("gaze/neon_demo_recording");
    let multi = data.join("gaze/neon_multipart_recording");
    let scene = "Neon Scene Camera v1 ps1.time";
    let one = |dir: &Path, name: &str| -> Vec<u8> {
        let p = dir.join(name);
        match name {
            "info.json" | "calibration.bin" | "gaze.dtype" | "fixations.dtype" | "imu.dtype" => {
                if p.exists() {
                    read(&p)
                } else {
                    vec![]
                }
            }
            "gaze_200hz.raw" | "gaze_200hz.time" => records(&p, 8, 0, 40),
            "worn_200hz.raw" => records(&p, 1, 0, if dir == multi { 41 } else { 40 }),
            "Neon Scene Camera v1 ps1.time" => records(&p, 8, 0, 6),
            "Neon Scene Camera v1 ps2.time" => {
                if p.exists() {
                    records(&p, 8, 0, 6)
                } else {
                    records(&dir.join(scene), 8, 6, 6)
                }
            }
            "fixations ps1.raw" | "fixations ps1.time" | "blinks ps1.raw" | "blinks ps1.time"
            | "imu ps1.raw"
                if !p.exists() =>
            {
                vec![]
            }
            "fixations ps1.raw" => records(&p, 60, 0, 4),
            "fixations ps1.time" => records(&p, 8, 0, 4),
            "blinks ps1.raw" => read(&p),
            "blinks ps1.time" => read(&p),
            "imu ps1.raw" => records(&p, 48, 0, 4),
            "gaze ps1.raw" | "gaze ps1.time" => records(&p, 8, 0, 20),
            "worn ps1.raw" => records(&p, 1, 0, 20),
            "gaze ps2.raw" | "gaze ps2.time" => {
                let p = if p.exists() {
                    p
                } else {
                    dir.join(name.replace("ps2", "ps1"))
                };
                records(&p, 8, 20, 20)
            }
            other => panic!("no seed rule for {other}"),
        }
    };
    [&demo, &multi]
        .iter()
        .map(|dir| {
            scratch::join(
                &NEON_NATIVE_FILES
                    .iter()
                    .map(|n| one(dir, n))
                    .collect::<Vec<_>>(),
            )
        })
        .collect()
}

fn neon_cloud(data: &Path) -> Vec<u8> {
    let d = data.join("gaze/neon_demo_recording_csv");
    let parts: Vec<Vec<u8>> = NEON_CLOUD_FILES
        .iter()
        .map(|n| match *n {
            "scene_camera.json" => read(&d.join(n)),
            "info.json" => read(&data.join("gaze/neon_demo_recording/info.json")),
            "gaze.csv" => lines(&d.join(n), 40),
            "imu.csv" => lines(&d.join(n), 12),
            "world_timestamps.csv" => lines(&d.join(n), 8),
            other => lines(&d.join(other), 4),
        })
        .collect();
    scratch::join(&parts)
}

fn coco() -> Vec<Vec<u8>> {
    let (w, h) = (16u32, 12u32);
    let mask: Vec<bool> = (0..w * h).map(|i| (i % w) > 3 && (i / w) < 7).collect();
    let rle = gazenav_data::Rle::encode(&mask, w, h);
    let counts = rle.to_string_counts();
    let dataset = serde_json::json!({
        "images": [{"id": 7, "file_name": "frame_000012.jpg", "width": w, "height": h, "timestamp_ns": 400_000_000}],
        "annotations": [
            {"id": 1, "image_id": 7, "category_id": 1, "track_id": 4, "score": 0.9,
             "bbox": [4, 0, 12, 7], "segmentation": {"size": [h, w], "counts": counts}},
            {"id": 2, "image_id": 7, "category_id": 1,
             "segmentation": {"size": [h, w], "counts": rle.counts}}]
    });
    let results = serde_json::json!([
        {"image_id": 3, "category_id": 1, "score": 0.5, "segmentation": {"size": [h, w], "counts": counts}}
    ]);
    vec![
        dataset.to_string().into_bytes(),
        results.to_string().into_bytes(),
    ]
}

/// Person keypoints in the two layouts pose estimators write: a results list with a PoseTrack
/// `track_id` (as gazenav's simulator writes `keypoints.json`) and a dataset dict whose images
/// name their frames, one annotation without keypoints among them.
fn keypoints() -> Vec<Vec<u8>> {
    let kp: Vec<f64> = (0..17)
        .flat_map(|j| {
            [
                40.0 + j as f64,
                20.0 + 3.0 * j as f64,
                [2.0, 1.0, 0.0][j % 3],
            ]
        })
        .collect();
    let results = serde_json::json!([
        {"image_id": 3, "category_id": 1, "keypoints": kp, "score": 0.87, "bbox": [30, 10, 40, 60], "track_id": 5},
        {"image_id": 4, "category_id": 1, "keypoints": kp, "score": 0.42}
    ]);
    let dataset = serde_json::json!({
        "images": [{"id": 11, "file_name": "scene_000012.png", "frame_index": 12}],
        "annotations": [
            {"id": 1, "image_id": 11, "category_id": 1, "keypoints": kp, "num_keypoints": 12, "bbox": [30, 10, 40, 60]},
            {"id": 2, "image_id": 11, "category_id": 1, "bbox": [0, 0, 4, 4]}]
    });
    vec![
        results.to_string().into_bytes(),
        dataset.to_string().into_bytes(),
    ]
}

/// The demo recording imported into the GazeNav format, each stream cut to its first lines, with
/// hand-made positions and one frame of instances (the demo has neither).
fn recording(data: &Path) -> Vec<u8> {
    let tmp = std::env::temp_dir().join(format!("gazenav-fuzz-seed-{}", std::process::id()));
    let dir = gazenav_data::import::import_neon(
        &data.join("gaze/neon_demo_recording"),
        &tmp,
        &gazenav_data::import::ImportOptions::default(),
    )
    .expect("the demo recording imports");
    let frames = String::from_utf8(read(&dir.join("frames.csv"))).expect("utf-8");
    let t = |i: usize| -> i64 {
        frames
            .lines()
            .nth(i + 1)
            .expect("frame")
            .split(',')
            .nth(1)
            .expect("t")
            .parse()
            .expect("t")
    };
    let (w, h) = (1600u32, 1200u32);
    let rle = gazenav_data::Rle::encode(
        &(0..w * h)
            .map(|i| (i % w) < 40 && (i / w) < 80)
            .collect::<Vec<_>>(),
        w,
        h,
    );
    let instances = serde_json::json!({"frame": 2, "t_ns": t(2), "instances": [
        {"track_id": 1, "bbox": [0, 0, 40, 80], "mask": rle.to_json(), "ground": [1.0, 2.0]}]});
    let parts: Vec<Vec<u8>> = RECORDING_FILES
        .iter()
        .map(|n| match *n {
            "meta.json" => read(&dir.join(n)),
            "frames.csv" => lines(&dir.join(n), 20),
            "gaze.csv" => lines(&dir.join(n), 120),
            "events.csv" => lines(&dir.join(n), 6),
            "positions.csv" => format!(
                "t_ns,x_m,y_m\n{},0.0,0.0\n{},0.1,0.0\n{},0.2,0.05\n",
                t(0),
                t(8),
                t(18)
            )
            .into_bytes(),
            "instances.jsonl" => format!("{instances}\n").into_bytes(),
            _ => vec![],
        })
        .collect();
    let _ = std::fs::remove_dir_all(&tmp);
    scratch::join(&parts)
}
