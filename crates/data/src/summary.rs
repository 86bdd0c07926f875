//! Per-recording summary for `gazenav inspect`: durations, rates, event counts, gaps.

use crate::error::Result;
use crate::format::Recording;
use crate::types::EventKind;
use serde::Serialize;

/// Gaps found in the streams of a recording.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Gaps {
    /// Gaze intervals longer than 2× the median sample interval.
    pub gaze: usize,
    /// Gaze samples without a point (missing) or taken while the glasses were not worn.
    pub gaze_invalid: usize,
    /// Frame intervals longer than 1.5× the median frame interval (dropped frames).
    pub frames: usize,
    /// Position intervals longer than 2× the median interval (tracker dropouts).
    pub positions: usize,
}

/// What `gazenav inspect` reports for one recording. Field names are a public interface.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Recording id.
    pub id: String,
    /// Scenario name as written in `meta.json` (`following`, `overtaking`, ...).
    pub scenario: String,
    /// Span of the frame (else gaze) timestamps, seconds.
    pub duration_s: f64,
    /// Number of scene frames (timestamps), with or without an image.
    pub frames: usize,
    /// Frames that have a timestamp but no image (`meta.json` `imageless_frames`).
    pub imageless_frames: usize,
    /// Mean frame rate, (frames − 1) / span: the median interval would mislead for clocks that
    /// alternate intervals (the simulator's frames fall on 5 ms ticks, 30 or 35 ms apart).
    pub fps: f64,
    /// Number of gaze samples.
    pub gaze_samples: usize,
    /// Gaze rate from the median sample interval.
    pub gaze_hz: f64,
    /// Number of fixation events.
    pub fixations: usize,
    /// Number of saccade events.
    pub saccades: usize,
    /// Number of blink events.
    pub blinks: usize,
    /// Number of walker position samples.
    pub positions: usize,
    /// Frames with pedestrian instances.
    pub instance_frames: usize,
    /// Gaps per stream.
    pub gaps: Gaps,
    /// Focal length x, px.
    pub fx: f64,
    /// Focal length y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
    /// Scene camera image width, px.
    pub width: u32,
    /// Scene camera image height, px.
    pub height: u32,
    /// What the importer noticed (`meta.json` `warnings`).
    pub warnings: Vec<String>,
}

/// Median of successive differences (0 for fewer than two values).
pub fn median_interval(t: &[i64]) -> f64 {
    let mut d: Vec<i64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_unstable();
    let n = d.len();
    if n % 2 == 1 {
        d[n / 2] as f64
    } else {
        (d[n / 2 - 1] + d[n / 2]) as f64 / 2.0
    }
}

fn count_gaps(t: &[i64], factor: f64) -> usize {
    let m = median_interval(t);
    t.windows(2)
        .filter(|w| (w[1] - w[0]) as f64 > factor * m)
        .count()
}

fn rate(t: &[i64]) -> f64 {
    let m = median_interval(t);
    if m > 0.0 {
        1e9 / m
    } else {
        0.0
    }
}

/// Summarises a recording, reading each stream once.
pub fn summarize(rec: &Recording) -> Result<Summary> {
    let frames: Vec<i64> = rec.frames()?.iter().map(|f| f.t_ns).collect();
    let mut gaze_t = Vec::new();
    let mut invalid = 0;
    rec.for_each_gaze(|g| {
        gaze_t.push(g.t_ns);
        if g.point.is_none() || !g.worn {
            invalid += 1;
        }
    })?;
    let events = rec.events()?;
    let count = |k: EventKind| events.iter().filter(|e| e.kind == k).count();
    let pos_t: Vec<i64> = rec.positions()?.iter().map(|p| p.t_ns).collect();
    let mut instance_frames = 0;
    rec.for_each_instances(|_| instance_frames += 1)?;
    let span = |t: &[i64]| {
        if t.len() > 1 {
            (t[t.len() - 1] - t[0]) as f64 / 1e9
        } else {
            0.0
        }
    };
    let c = &rec.meta.camera;
    Ok(Summary {
        id: rec.meta.id.clone(),
        scenario: rec.meta.scenario.name().into(),
        duration_s: if frames.len() > 1 {
            span(&frames)
        } else {
            span(&gaze_t)
        },
        frames: frames.len(),
        imageless_frames: rec.meta.imageless_count(),
        fps: if frames.len() > 1 {
            (frames.len() - 1) as f64 / span(&frames)
        } else {
            0.0
        },
        gaze_samples: gaze_t.len(),
        gaze_hz: rate(&gaze_t),
        fixations: count(EventKind::Fixation),
        saccades: count(EventKind::Saccade),
        blinks: count(EventKind::Blink),
        positions: pos_t.len(),
        instance_frames,
        gaps: Gaps {
            gaze: count_gaps(&gaze_t, 2.0),
            gaze_invalid: invalid,
            frames: count_gaps(&frames, 1.5),
            positions: count_gaps(&pos_t, 2.0),
        },
        fx: c.fx,
        fy: c.fy,
        cx: c.cx,
        cy: c.cy,
        width: c.width,
        height: c.height,
        warnings: rec.meta.warnings.clone(),
    })
}
