//! End to end: a tiny synthetic dataset written with `RecordingWriter`, analysed into a report.

use gazenav_data::{
    Camera, FrameInstances, FrameStamp, GazeSample, Instance, Meta, Position, RecordingWriter, Rle,
    Scenario,
};
use gazenav_gaze::report::{analyze, AnalyzeOptions};
use std::path::Path;

const W: u32 = 160;
const H: u32 = 120;

/// 4 s of walking along +x at `speed`; gaze alternates 300 ms on a pedestrian box, 80 ms saccade,
/// 300 ms off it; one pedestrian 2 m ahead, 0.5 m to the left, walking +x and drifting left.
fn write_recording(ds: &Path, id: &str, scenario: Scenario, speed: f64) {
    let cam = Camera::pinhole_fov(W, H, 90.0, 73.74);
    let mut w = RecordingWriter::create(ds, Meta::new(id, scenario, cam, 0)).unwrap();
    let dur_ns = 4_000_000_000i64;
    let mut t = 0;
    while t <= dur_ns {
        let s = t as f64 * 1e-9;
        // Turn slightly right after 2 s so the heading change is non-zero.
        let y = if s > 2.0 {
            -0.2 * (s - 2.0).powi(2)
        } else {
            0.0
        };
        w.position(&Position {
            t_ns: t,
            x_m: speed * s,
            y_m: y,
        })
        .unwrap();
        t += 20_000_000;
    }
    let mut mask = vec![false; (W * H) as usize];
    for y in 40..80 {
        for x in 60..100 {
            mask[(y * W + x) as usize] = true;
        }
    }
    let rle = Rle::encode(&mask, W, H).to_json();
    let mut i = 0u32;
    let mut t = 0;
    while t <= dur_ns {
        w.frame(FrameStamp { index: i, t_ns: t }).unwrap();
        let s = t as f64 * 1e-9;
        let inst = Instance {
            track_id: Some(1),
            bbox: [60.0, 40.0, 40.0, 40.0],
            mask: rle.clone(),
            ground: Some([speed * s + 2.0, 0.5]),
            velocity: Some([1.0, 0.3]),
        };
        w.instances(&FrameInstances {
            frame: i,
            t_ns: t,
            instances: vec![inst],
        })
        .unwrap();
        i += 1;
        t += 33_333_333;
    }
    let (on, off) = ((80.0, 60.0), (20.0, 100.0));
    let mut t = 0;
    while t <= dur_ns {
        // 80 ms saccades: the 72 px (40°) shift then peaks near 500 °/s, on the main sequence;
        // a 30 ms one (1350 °/s) would exceed the adaptive detector's 1000 °/s artefact limit.
        let phase = (t / 1_000_000) % 760;
        let p = match phase {
            0..300 => on,
            300..380 => {
                let a = (phase - 300) as f64 / 80.0;
                (on.0 + a * (off.0 - on.0), on.1 + a * (off.1 - on.1))
            }
            380..680 => off,
            _ => {
                let a = (phase - 680) as f64 / 80.0;
                (off.0 + a * (on.0 - off.0), off.1 + a * (on.1 - off.1))
            }
        };
        w.gaze(&GazeSample {
            t_ns: t,
            point: Some(p),
            worn: true,
            fixation_id: None,
            saccade_id: None,
            blink_id: None,
        })
        .unwrap();
        t += 5_000_000;
    }
    w.finish().unwrap();
}

#[test]
fn analyze_writes_table1_coupling_and_plots() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    write_recording(&ds, "f1", Scenario::Following, 1.2);
    write_recording(&ds, "o1", Scenario::Overtaking, 1.6);
    write_recording(&ds, "c1", Scenario::Crossing, 1.0);
    // GAZENAV_TEST_REPORT=DIR keeps the report for inspection.
    let out = std::env::var_os("GAZENAV_TEST_REPORT")
        .map_or_else(|| d.path().join("report"), std::path::PathBuf::from);
    let r = analyze(&ds, &out, &AnalyzeOptions::default()).unwrap();
    assert_eq!(r.detected, 3);
    let names: Vec<&str> = r.rows.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["following", "overtaking", "crossing", "total"]);
    let f = &r.rows[0];
    assert!((f.time_min - 4.0 / 60.0).abs() < 1e-3, "{f:?}");
    assert!(
        (f.speed_mean - 1.2).abs() < 0.05 && f.distance_m > 4.7 && f.distance_m < 5.0,
        "{f:?}"
    );
    assert_eq!(f.people_mean, 1.0);
    // Half the fixations are on the pedestrian; 2 saccades per 760 ms cycle ≈ 2.6 Hz.
    assert!((f.on_people_pct - 50.0).abs() < 15.0, "{f:?}");
    assert!((f.saccade_hz - 2.0 / 0.76).abs() < 0.6, "{f:?}");
    assert!(f.dispersion_px > 0.0 && f.dispersion_px < 40.0, "{f:?}");
    let total = &r.rows[3];
    assert!((total.time_min - 0.2).abs() < 1e-3);
    assert!(r.coupling_points >= 6, "{r:?}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table1.json")).unwrap()).unwrap();
    let sc = json["scenarios"].as_array().unwrap();
    assert_eq!(sc.len(), 4);
    for k in [
        "name",
        "time_min",
        "distance_m",
        "speed_mean",
        "speed_std",
        "people_mean",
        "dispersion_px",
        "saccade_hz",
        "on_people_pct",
    ] {
        assert!(sc[0].get(k).is_some(), "{k}");
    }
    let csv = std::fs::read_to_string(out.join("coupling.csv")).unwrap();
    assert!(
        csv.lines().nth(1).unwrap().contains(",near,same,left,"),
        "{csv}"
    );
    for s in ["following", "overtaking", "crossing"] {
        assert!(
            out.join(format!("violin_{s}.png")).exists()
                && out.join(format!("violin_{s}.svg")).exists()
        );
    }
    assert!(std::fs::read_to_string(out.join("table1.md"))
        .unwrap()
        .contains("| Following |"));
    // The event table agrees with Table 1's saccade rate; the camera default (I-VT) makes no
    // PSO or pursuit; fixations last about their 300 ms (± the differentiator's window).
    let e = &r.event_rows[0];
    assert_eq!(e.name, "following");
    assert_eq!(e.kinds[1].kind, "saccade");
    assert!((e.kinds[1].rate_hz - f.saccade_hz).abs() < 1e-12, "{e:?}");
    assert_eq!((e.kinds[2].count, e.kinds[3].count), (0, 0), "{e:?}");
    assert!((e.kinds[0].median_ms - 300.0).abs() < 40.0, "{e:?}");
    assert!(out.join("event_stats.csv").exists() && out.join("event_stats.json").exists());
}

#[test]
fn event_statistics_count_every_kind_including_pso_and_pursuit() {
    use gazenav_data::{EventKind, EyeEvent};
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    write_recording(&ds, "p1", Scenario::Following, 1.2);
    let rec = gazenav_data::open_dataset(&ds).unwrap().remove(0);
    let ms = 1_000_000i64;
    let ev = |kind, id, a: i64, b: i64| EyeEvent {
        kind,
        id,
        start_ns: a * ms,
        end_ns: b * ms,
        point: None,
    };
    let events = [
        ev(EventKind::Fixation, 1, 0, 300),
        ev(EventKind::Saccade, 1, 300, 340),
        ev(EventKind::Pso, 1, 340, 360),
        ev(EventKind::Fixation, 2, 360, 560),
        ev(EventKind::Pursuit, 1, 600, 1000),
        ev(EventKind::Pursuit, 2, 1000, 1600),
        ev(EventKind::Blink, 1, 2000, 2150),
    ];
    gazenav_gaze::output::write_events(&rec, &events).unwrap();
    let out = d.path().join("report");
    let r = analyze(&ds, &out, &AnalyzeOptions::default()).unwrap();
    assert_eq!(r.detected, 0, "the stored events are used");
    let k = &r.event_rows[0].kinds;
    let names: Vec<&str> = k.iter().map(|k| k.kind.as_str()).collect();
    assert_eq!(names, ["fixation", "saccade", "pso", "pursuit", "blink"]);
    let counts: Vec<usize> = k.iter().map(|k| k.count).collect();
    assert_eq!(counts, [2, 1, 1, 2, 1]);
    assert!((k[0].mean_ms - 250.0).abs() < 1e-9 && (k[0].median_ms - 250.0).abs() < 1e-9);
    assert!((k[3].mean_ms - 500.0).abs() < 1e-9, "{k:?}");
    // 4 s of gaze: the pursuits cover 1 s = 25 %, at 0.5 Hz.
    assert!((k[3].time_pct - 25.0).abs() < 1e-9 && (k[3].rate_hz - 0.5).abs() < 1e-9);
    let md = std::fs::read_to_string(out.join("event_stats.md")).unwrap();
    assert!(
        md.contains("| following | pursuit | 2 | 0.50 | 500 | 500 | 25.0 |"),
        "{md}"
    );
}

#[test]
fn events_written_into_a_recording_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    write_recording(&ds, "f1", Scenario::Following, 1.2);
    let rec = gazenav_data::open_dataset(&ds).unwrap().remove(0);
    let s = gazenav_gaze::output::detect_recording(&rec, Default::default()).unwrap();
    gazenav_gaze::output::write_events(&rec, &s.events).unwrap();
    let back = rec.events().unwrap();
    assert_eq!(back.len(), s.events.len());
    assert!(back.len() > 10);
    assert_eq!(back[0].start_ns, s.events[0].start_ns);
    assert!(!std::fs::read_dir(&rec.dir).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains(".tmp")));
}
