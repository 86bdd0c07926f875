//! Agreement of detected events with hand-coded labels: labelled sample files, sample-level
//! Cohen's κ per label (one label against all others), event-level F1.
//!
//! **Labelled CSV.** A header naming a time column (`t_ns`, or `t_us` in µs), `x_px`, `y_px`
//! and `label`; further columns are ignored. Labels are Andersson et al.'s (2017) codes (1
//! fixation, 2 saccade, 3 PSO, 4 smooth pursuit, 5 blink, 6 undefined) or the names gazenav
//! writes (`fixation`, `saccade`, `pso`, `pursuit`, `blink`, `other`). `x_px = y_px = 0`, an empty
//! cell or NaN is a missing sample (Andersson's files mark lost tracking with zeros). Files whose
//! time column is NaN (Andersson's `dots` files) get `index × --interval`.
//!
//! **Event-level F1** (Hooge et al. 2018, "Is human classification by experienced untrained
//! observers a gold standard in fixation detection?", Behav. Res. Methods 50:1864–1881): events
//! are maximal runs of one label. Each reference event is matched to the earliest-starting
//! detected event of the same label that overlaps it in time and is not matched yet; matched
//! pairs are hits, unmatched reference events misses, unmatched detected events false alarms;
//! F1 = 2·hits / (2·hits + misses + false alarms).

use crate::angles::Projection;
use crate::detect::{label_samples_head, Label, Params};
use crate::samples::Sample;
use crate::stats::cohen_kappa;
use gazenav_data::{DataError, GazeSample, Recording, Result};
use std::path::Path;

/// The labels compared, in table order.
pub const CLASSES: [Label; 4] = [Label::Fixation, Label::Saccade, Label::Pso, Label::Pursuit];

/// A hand-coded recording: its samples and one reference label per sample.
#[derive(Debug, Clone)]
pub struct Labelled {
    /// Samples in time order (missing ones without a point).
    pub samples: Vec<Sample>,
    /// Reference label of each sample (undefined → [`Label::Other`]).
    pub labels: Vec<Label>,
}

/// A label code or name of a labelled CSV.
fn parse_label(s: &str) -> Option<Label> {
    Some(match s.trim() {
        "1" | "fixation" => Label::Fixation,
        "2" | "saccade" => Label::Saccade,
        "3" | "pso" => Label::Pso,
        "4" | "pursuit" => Label::Pursuit,
        "5" | "blink" => Label::Blink,
        "6" | "0" | "other" => Label::Other,
        _ => return None,
    })
}

/// Reads a labelled CSV; `interval_ns` stands in for a time column of NaN.
pub fn read_labelled(path: &Path, interval_ns: i64) -> Result<Labelled> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    let mut lines = text.lines().enumerate();
    let (_, header) = lines
        .next()
        .ok_or_else(|| DataError::file(path, "empty file (expected a header)"))?;
    let names: Vec<String> = header
        .trim_start_matches('\u{feff}')
        .split(',')
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let col = |n: &str| names.iter().position(|c| c == n);
    let (tcol, scale) = match (col("t_ns"), col("t_us")) {
        (Some(i), _) => (i, 1.0),
        (None, Some(i)) => (i, 1e3),
        _ => return Err(DataError::line(path, 1, "no t_ns or t_us column")),
    };
    let need = |n: &str| {
        col(n).ok_or_else(|| DataError::line(path, 1, format!("header has no {n} column")))
    };
    let (xc, yc, lc) = (need("x_px")?, need("y_px")?, need("label")?);
    let mut out = Labelled {
        samples: vec![],
        labels: vec![],
    };
    for (i, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let n = i + 1;
        let p: Vec<&str> = l.split(',').collect();
        let get = |c: usize, what: &str| {
            p.get(c)
                .map(|s| s.trim())
                .ok_or_else(|| DataError::line(path, n, format!("no field {what}")))
        };
        let num = |c: usize, what: &str| -> Result<f64> {
            let s = get(c, what)?;
            if s.is_empty() {
                return Ok(f64::NAN);
            }
            s.parse::<f64>()
                .map_err(|_| DataError::line(path, n, format!("field {what}: cannot parse {s:?}")))
        };
        let t = num(tcol, "time")?;
        let t_ns = if t.is_finite() {
            (t * scale).round() as i64
        } else {
            out.samples.len() as i64 * interval_ns
        };
        if let Some(prev) = out.samples.last() {
            if t_ns <= prev.t_ns {
                return Err(DataError::line(
                    path,
                    n,
                    format!(
                        "time {t_ns} ns does not increase (previous {} ns)",
                        prev.t_ns
                    ),
                ));
            }
        }
        let (x, y) = (num(xc, "x_px")?, num(yc, "y_px")?);
        let point = (x.is_finite() && y.is_finite() && !(x == 0.0 && y == 0.0)).then_some((x, y));
        let ls = get(lc, "label")?;
        let label = parse_label(ls).ok_or_else(|| {
            DataError::line(path, n, format!("field label: unknown label {ls:?}"))
        })?;
        out.samples.push(Sample::new(t_ns, point));
        out.labels.push(label);
    }
    Ok(out)
}

/// Cohen's κ of `class` against all other labels.
pub fn kappa(detected: &[Label], reference: &[Label], class: Label) -> f64 {
    let a: Vec<bool> = detected.iter().map(|l| *l == class).collect();
    let b: Vec<bool> = reference.iter().map(|l| *l == class).collect();
    cohen_kappa(&a, &b)
}

/// Maximal runs of `class`: [start, end) sample indices.
fn runs(labels: &[Label], class: Label) -> Vec<(usize, usize)> {
    let mut out = vec![];
    let mut i = 0;
    while i < labels.len() {
        if labels[i] != class {
            i += 1;
            continue;
        }
        let s = i;
        while i < labels.len() && labels[i] == class {
            i += 1;
        }
        out.push((s, i));
    }
    out
}

/// Event hits, misses and false alarms of `class` (module docs for the matching rule).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EventCounts {
    /// Matched reference events.
    pub hits: usize,
    /// Unmatched reference events.
    pub misses: usize,
    /// Unmatched detected events.
    pub false_alarms: usize,
}

impl EventCounts {
    /// F1 = 2·hits / (2·hits + misses + false alarms); NaN without any event.
    pub fn f1(&self) -> f64 {
        let d = 2 * self.hits + self.misses + self.false_alarms;
        if d == 0 {
            f64::NAN
        } else {
            2.0 * self.hits as f64 / d as f64
        }
    }

    /// Sum of two counts (for pooling).
    pub fn plus(self, o: EventCounts) -> EventCounts {
        EventCounts {
            hits: self.hits + o.hits,
            misses: self.misses + o.misses,
            false_alarms: self.false_alarms + o.false_alarms,
        }
    }
}

/// Matches the events of `class` (earliest overlapping, one to one).
pub fn event_counts(detected: &[Label], reference: &[Label], class: Label) -> EventCounts {
    let (d, r) = (runs(detected, class), runs(reference, class));
    let mut used = vec![false; d.len()];
    let mut hits = 0;
    let mut j0 = 0;
    for &(rs, re) in &r {
        // Detected events that end before this reference event starts can match no later one.
        while j0 < d.len() && d[j0].1 <= rs {
            j0 += 1;
        }
        let m = (j0..d.len())
            .take_while(|&j| d[j].0 < re)
            .find(|&j| !used[j] && d[j].1 > rs);
        if let Some(j) = m {
            used[j] = true;
            hits += 1;
        }
    }
    EventCounts {
        hits,
        misses: r.len() - hits,
        false_alarms: d.len() - hits,
    }
}

/// Stimulus type of an Andersson et al. file from its name: `img`, `video` or `dots`
/// (`trial` files), else `other`.
pub fn stimulus(name: &str) -> &'static str {
    if name.contains("_img_") {
        "img"
    } else if name.contains("_video_") {
        "video"
    } else if name.contains("_trial") {
        "dots"
    } else {
        "other"
    }
}

/// Reference labels of a recording's samples from the event ids of its `gaze.csv`: the
/// simulator's true events, or the events a recording was imported with (Neon's). A sample with
/// a fixation id is `fixation`, a saccade id `saccade`, a blink id `blink`, none `other`.
pub fn recording_reference(gaze: &[GazeSample]) -> Vec<Label> {
    gaze.iter()
        .map(|g| {
            if g.fixation_id.is_some() {
                Label::Fixation
            } else if g.saccade_id.is_some() {
                Label::Saccade
            } else if g.blink_id.is_some() {
                Label::Blink
            } else {
                Label::Other
            }
        })
        .collect()
}

/// A recording's detected labels (one per gaze sample) and its reference labels
/// ([`recording_reference`]).
#[derive(Debug, Clone)]
pub struct RecordingLabels {
    /// Detected labels.
    pub detected: Vec<Label>,
    /// Reference labels.
    pub reference: Vec<Label>,
    /// Whether the detection used the recording's IMU (gaze in world).
    pub imu: bool,
}

/// Labels a recording's gaze through its camera with `params`, with the head's rotation from
/// its IMU when `use_imu` and the recording has one ([`crate::output::recording_head`]), beside
/// its reference labels.
pub fn recording_labels(rec: &Recording, params: Params, use_imu: bool) -> Result<RecordingLabels> {
    let gaze = rec.gaze()?;
    let samples: Vec<Sample> = gaze.iter().map(Sample::from_gaze).collect();
    let head = if use_imu {
        crate::output::recording_head(rec, &samples)?
    } else {
        None
    };
    let imu = head.is_some();
    let (detected, _) = label_samples_head(
        &samples,
        Projection::Camera(rec.meta.camera.clone()),
        params,
        head,
    );
    Ok(RecordingLabels {
        detected,
        reference: recording_reference(&gaze),
        imu,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use Label::*;

    #[test]
    fn event_matching_is_earliest_overlap_one_to_one() {
        let r = [
            Fixation, Fixation, Saccade, Fixation, Fixation, Fixation, Other,
        ];
        // Two detected fixations overlap the second reference one: one hit, one false alarm;
        // the first reference fixation is missed.
        let d = [Other, Other, Saccade, Fixation, Saccade, Fixation, Fixation];
        let c = event_counts(&d, &r, Fixation);
        assert_eq!(
            c,
            EventCounts {
                hits: 1,
                misses: 1,
                false_alarms: 1
            }
        );
        assert!((c.f1() - 0.5).abs() < 1e-12);
        assert_eq!(event_counts(&r, &r, Saccade).f1(), 1.0);
    }

    #[test]
    fn reads_andersson_codes_and_zero_as_missing() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.csv");
        std::fs::write(
            &p,
            "t_us,pupil_diam_h,pupil_diam_v,x_px,y_px,label\nNaN,1,1,10,20,1\nNaN,1,1,0,0,5\nNaN,1,1,11,21,2\n",
        )
        .unwrap();
        let l = read_labelled(&p, 2_000_000).unwrap();
        assert_eq!(l.labels, vec![Fixation, Blink, Saccade]);
        assert_eq!(l.samples[1].point, None);
        assert_eq!(l.samples[2].t_ns, 4_000_000);
        std::fs::write(&p, "t_us,x_px,y_px,label\n0,1,1,9\n").unwrap();
        let e = read_labelled(&p, 2_000_000).unwrap_err().to_string();
        assert!(
            e.contains("a.csv") && e.contains('2') && e.contains("label"),
            "{e}"
        );
    }
}
