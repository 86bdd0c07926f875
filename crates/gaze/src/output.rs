//! Writing labels and events: every file is written atomically (`gazenav_data`'s atomic writer:
//! a temporary file in the same folder, flushed and renamed into place), so an interrupted run
//! never leaves a half-written file.

use crate::angles::Projection;
use crate::detect::{
    detect_file, estimate_noise_with, Detector, EventBuilder, Label, Method, Noise, Params,
    Threshold,
};
use crate::headmotion::SceneFlow;
use crate::imu::HeadRotation;
use crate::samples::Sample;
use gazenav_data::{DataError, EventKind, EyeEvent, Recording, Result};
use std::io::Write;
use std::path::Path;

/// Header of a recording's `events.csv` (docs/format.md).
pub const EVENTS_HEADER: &str = "kind,id,start_ns,end_ns,x_px,y_px";

/// Writes `path` atomically: `fill` writes into a temporary file beside it, which is flushed to
/// disk and renamed over `path` ([`gazenav_data::write_atomic_with`], which this forwards to).
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    gazenav_data::write_atomic_with(path, fill)
}

/// What a detection run found.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Samples labelled.
    pub samples: usize,
    /// Samples per label: fixation, saccade, blink, other, pursuit, PSO.
    pub per_label: [usize; 6],
    /// The fixations, saccades and blinks found, in order of start.
    pub events: Vec<EyeEvent>,
    /// Velocity noise behind an adaptive threshold.
    pub noise: Option<Noise>,
    /// Whether the velocities were made gaze-in-world with the head's rotation from an IMU.
    pub imu: bool,
}

impl Summary {
    /// Events of one kind.
    pub fn count(&self, k: EventKind) -> usize {
        self.events.iter().filter(|e| e.kind == k).count()
    }
}

fn slot(l: Label) -> usize {
    match l {
        Label::Fixation => 0,
        Label::Saccade => 1,
        Label::Blink => 2,
        Label::Other => 3,
        Label::Pursuit => 4,
        Label::Pso => 5,
    }
}

/// `gazenav events SAMPLES.csv --out LABELS.csv`: streams the samples (twice for an adaptive
/// threshold) and writes `t_ns,label`, one row per input sample.
pub fn label_file(samples: &Path, out: &Path, proj: Projection, params: Params) -> Result<Summary> {
    let mut result: Option<Result<(Vec<EyeEvent>, Option<Noise>)>> = None;
    let mut per_label = [0usize; 6];
    let mut n = 0;
    let written = write_atomic(out, |w| {
        writeln!(w, "t_ns,label")?;
        let mut err: Option<std::io::Error> = None;
        let r = detect_file(samples, proj, params, |l| {
            n += 1;
            per_label[slot(l.label)] += 1;
            if err.is_none() {
                if let Err(e) = writeln!(w, "{},{}", l.t_ns, l.label.name()) {
                    err = Some(e);
                }
            }
        });
        // A refused input aborts the write, so the earlier labels file (if any) stays as it was
        // instead of being replaced by a header-only one.
        let refused = r.is_err();
        result = Some(r);
        if refused {
            return Err(std::io::Error::other("samples refused"));
        }
        err.map_or(Ok(()), Err)
    });
    // The refusal's own error names the samples file and line; the write's is only its echo.
    if let Some(Err(e)) = result {
        return Err(e);
    }
    written?;
    let (events, noise) = result.expect("detection ran")?;
    Ok(Summary {
        samples: n,
        per_label,
        events,
        noise,
        imu: false,
    })
}

/// The head's rotation from a recording's IMU stream, if it has one that covers at least half of
/// the gaze samples' time span (an IMU on another clock, or a stub, is not used).
pub fn recording_head(rec: &Recording, gaze: &[Sample]) -> Result<Option<HeadRotation>> {
    let imu = rec.imu()?;
    let (Some(first), Some(last)) = (gaze.first(), gaze.last()) else {
        return Ok(None);
    };
    Ok(HeadRotation::from_neon_imu(&imu).filter(|h| h.coverage(first.t_ns, last.t_ns) >= 0.5))
}

/// Detects the events of a recording's gaze through its camera; when the recording has an IMU
/// stream, on gaze-in-world velocities ([`recording_head`], [`crate::imu`]).
pub fn detect_recording(rec: &Recording, params: Params) -> Result<Summary> {
    detect_recording_flow(rec, params, None)
}

/// [`detect_recording`], with I-VT velocities compensated for head motion by `flow`
/// ([`SceneFlow::from_recording`]) instead of the IMU when `flow` is given.
pub fn detect_recording_flow(
    rec: &Recording,
    params: Params,
    flow: Option<SceneFlow>,
) -> Result<Summary> {
    let use_imu = flow.is_none();
    detect_recording_with(rec, params, flow, use_imu)
}

/// Detects a recording's events, compensating head motion with the scene `flow` (if given) or,
/// with `use_imu`, the head's rotation from the recording's IMU (if it has one). Both at once
/// would remove the head's rotation twice, so `flow` takes precedence.
pub fn detect_recording_with(
    rec: &Recording,
    params: Params,
    flow: Option<SceneFlow>,
    use_imu: bool,
) -> Result<Summary> {
    let samples: Vec<Sample> = rec.gaze()?.iter().map(Sample::from_gaze).collect();
    let head = if use_imu && flow.is_none() {
        recording_head(rec, &samples)?
    } else {
        None
    };
    let proj = Projection::Camera(rec.meta.camera.clone());
    let ok = || samples.iter().map(|s| Ok::<_, DataError>(*s));
    let noise = match params.threshold {
        Threshold::Adaptive { .. } if params.method.resolve(&proj) == Method::Ivt => {
            estimate_noise_with(ok(), &proj, &params, flow.as_ref(), head.as_ref())?
        }
        _ => None,
    };
    let mut per_label = [0usize; 6];
    let imu = head.is_some();
    let mut det = Detector::new(params, proj, noise);
    if let Some(f) = flow {
        det = det.with_flow(f);
    }
    if let Some(h) = head {
        det = det.with_head(h);
    }
    let mut eb = EventBuilder::default();
    for s in ok() {
        det.push(&s?, &mut |l| {
            per_label[slot(l.label)] += 1;
            eb.push(&l);
        });
    }
    det.finish(&mut |l| {
        per_label[slot(l.label)] += 1;
        eb.push(&l);
    });
    let events = eb.finish();
    Ok(Summary {
        samples: samples.len(),
        per_label,
        events,
        noise,
        imu,
    })
}

/// Replaces a recording's `events.csv` (atomically) with `events`. The id columns of `gaze.csv`
/// are left as they were: they keep pointing at the events the recording was imported with.
pub fn write_events(rec: &Recording, events: &[EyeEvent]) -> Result<()> {
    let path = rec.path(gazenav_data::format::files::EVENTS);
    write_atomic(&path, |w| {
        writeln!(w, "{EVENTS_HEADER}")?;
        for e in events {
            let (x, y) = e.point.map_or((String::new(), String::new()), |(x, y)| {
                (format!("{x:.4}"), format!("{y:.4}"))
            });
            writeln!(
                w,
                "{},{},{},{},{x},{y}",
                e.kind.name(),
                e.id,
                e.start_ns,
                e.end_ns
            )?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_writes_name_the_file_and_leave_nothing_behind() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("labels.csv");
        write_atomic(&p, |w| w.write_all(b"old")).unwrap();
        let e = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("labels.csv") && e.contains("disk full"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
        let missing = d.path().join("no-such-folder").join("labels.csv");
        let e = write_atomic(&missing, |w| w.write_all(b"x"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no-such-folder"), "{e}");
    }
}
