//! The real three-part Neon recording (`../shared/data/gaze/neon_multipart_recording`, README
//! section 3): read as Pupil Labs' loader (pl-neon-recording 2.1.6) reads it, with every
//! tolerated quirk reported as a warning.

use gazenav_data::import::{import_neon, GazeStream, ImportOptions};
use gazenav_data::{summary::summarize, sync, Recording};
use std::path::PathBuf;

fn multipart() -> PathBuf {
    gazenav_testkit::shared_data!("gaze/neon_multipart_recording")
}

fn import(opts: &ImportOptions) -> (tempfile::TempDir, Recording) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = import_neon(&multipart(), &tmp.path().join("ds"), opts).unwrap();
    let rec = Recording::open(dir).unwrap();
    (tmp, rec)
}

fn warning<'a>(rec: &'a Recording, needles: &[&str]) -> &'a str {
    rec.meta
        .warnings
        .iter()
        .find(|w| needles.iter().all(|n| w.contains(n)))
        .unwrap_or_else(|| panic!("no warning with {needles:?} in {:#?}", rec.meta.warnings))
}

#[test]
fn multipart_imports_like_the_vendor_loader() {
    let (_tmp, rec) = import(&ImportOptions::default());
    let s = summarize(&rec).unwrap();
    // pl-neon-recording 2.1.6: 2659 gaze (= worn) samples, no fixations, no blinks.
    assert_eq!(s.gaze_samples, 2659);
    assert_eq!((s.fixations, s.saccades, s.blinks), (0, 0, 0));
    // Frame timestamps of all three parts (144 + 318 + 350); only part 1 has its video.
    assert_eq!(s.frames, 144 + 318 + 350);
    assert_eq!(s.imageless_frames, 318 + 350);
    assert_eq!(rec.meta.imageless_frames, vec![[144, 461], [462, 811]]);
    assert!(rec.meta.video.is_some(), "part 1's video is attached");
    assert!(!rec.meta.is_imageless(143) && rec.meta.is_imageless(144));
    // Gaze spans the three parts: two pauses (> 0.5 s) between them.
    let t: Vec<i64> = rec.gaze().unwrap().iter().map(|g| g.t_ns).collect();
    assert_eq!(
        t.windows(2).filter(|w| w[1] - w[0] > 500_000_000).count(),
        2
    );
    assert!((s.gaze_hz - 200.0).abs() < 0.01, "{}", s.gaze_hz);

    warning(&rec, &["worn_200hz.raw", "2660 records", "2659 timestamps"]);
    warning(&rec, &["part 2", "ps2.mp4", "absent", "318 frames"]);
    warning(&rec, &["part 3", "ps3.mp4", "absent", "350 frames"]);
    warning(&rec, &["no fixations"]);
    warning(&rec, &["no blinks"]);
    warning(&rec, &["IMU absent", "extimu"]);
    assert_eq!(s.warnings, rec.meta.warnings, "inspect shows the warnings");
}

#[test]
fn multipart_realtime_stream_reads_every_part() {
    let opts = ImportOptions {
        gaze_stream: GazeStream::Realtime,
        ..Default::default()
    };
    let (_tmp, rec) = import(&opts);
    // gaze ps1..3: 639 + 847 + 1173 samples; each worn part holds one record more.
    assert_eq!(rec.gaze().unwrap().len(), 639 + 847 + 1173);
    for (part, n) in [(1, 639), (2, 847), (3, 1173)] {
        warning(
            &rec,
            &[
                &format!("worn ps{part}.raw"),
                &format!("{} records", n + 1),
                &format!("{n} timestamps"),
            ],
        );
    }
}

/// Imageless frames are frame gaps in the synchronised steps, and refused by `frame_image` with
/// a message, so no consumer decodes past the end of part 1's video.
#[test]
fn imageless_frames_are_gaps() {
    let (_tmp, rec) = import(&ImportOptions::default());
    let steps = sync::synchronise(&rec, &sync::SyncConfig::default()).unwrap();
    let frames = rec.frames().unwrap();
    let part1_end = frames[143].t_ns;
    let part2_start = frames[144].t_ns;
    assert!(steps.iter().any(|s| s.frame.is_some()));
    for s in &steps {
        if s.t_ns > part1_end + 40_000_000 {
            assert_eq!(s.frame, None, "step at {} ns", s.t_ns);
        }
    }
    assert!(steps.iter().any(|s| s.t_ns > part2_start));
    let e = rec.frame_image(200).unwrap_err().to_string();
    assert!(
        e.contains("meta.json") && e.contains("frame 200") && e.contains("no image"),
        "{e}"
    );
}
