//! Synchronisation: every stream of a recording resampled onto one clock of fixed rate
//! (default 5 Hz, as Gaze2Nav). Gaps are flagged per step, never filled.
//!
//! Per step k at `t_k = t_0 + k / rate`:
//! - **frame**: the nearest frame in time; flagged as a gap if it is further than one median
//!   frame interval away (a dropped frame or the video ended), or if that frame has no image
//!   (`meta.json` `imageless_frames`, [`synchronise`] only);
//! - **gaze**: the mean of the valid samples (point present, worn, not in a blink) in the step's
//!   window `[t_k − Δ/2, t_k + Δ/2)`, Δ = 1 / rate; a gap (with its reason) if there are none;
//! - **position**: linear interpolation between the two bracketing position samples, a gap if
//!   they are more than `max_position_gap_ns` apart or `t_k` is outside the log;
//! - **heading**: direction of the smoothed path, `atan2` of the central difference
//!   `p(t_k + w/2) − p(t_k − w/2)` over a window `w` (default 1 s) — the derivative of the path
//!   averaged over the window; while the walker moves less than `min_heading_disp_m` over the
//!   window the previous heading is held (heading is undefined when standing).

use crate::error::Result;
use crate::format::Recording;
use crate::types::{FrameStamp, GazeSample, Position};

/// Parameters of the synchronisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyncConfig {
    /// Output rate, Hz.
    pub rate_hz: f64,
    /// Position samples further apart than this are a dropout, ns.
    pub max_position_gap_ns: i64,
    /// Window of the heading's central difference, s.
    pub heading_window_s: f64,
    /// Minimum displacement over the heading window for a new heading, m.
    pub min_heading_disp_m: f64,
}

impl Default for SyncConfig {
    fn default() -> Self {
        SyncConfig {
            rate_hz: 5.0,
            max_position_gap_ns: 250_000_000,
            heading_window_s: 1.0,
            min_heading_disp_m: 0.1,
        }
    }
}

/// Why a step has no gaze point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GazeGap {
    /// A blink covers the window.
    Blink,
    /// The glasses were not worn.
    NotWorn,
    /// No sample, or samples without a point.
    Missing,
}

/// One synchronised step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Step time, ns.
    pub t_ns: i64,
    /// Nearest frame index, None if it is a gap.
    pub frame: Option<u32>,
    /// Mean valid gaze point in the step window, px.
    pub gaze: Option<(f64, f64)>,
    /// Why `gaze` is None.
    pub gaze_gap: Option<GazeGap>,
    /// Interpolated walker position, m.
    pub position: Option<(f64, f64)>,
    /// Heading of the smoothed path, radians (world frame, counter-clockwise from +x).
    pub heading: Option<f64>,
}

impl Step {
    /// Frame and position present (what a training sample needs at every step it uses).
    pub fn has_frame_and_position(&self) -> bool {
        self.frame.is_some() && self.position.is_some() && self.heading.is_some()
    }
}

/// Synchronises a recording's streams.
pub fn synchronise(rec: &Recording, cfg: &SyncConfig) -> Result<Vec<Step>> {
    let frames = rec.frames()?;
    let gaze = rec.gaze()?;
    let positions = rec.positions()?;
    check_span(rec, &frames, &positions, cfg)?;
    let mut steps = synchronise_streams(&frames, &gaze, &positions, cfg);
    // A frame without an image (a Neon part whose video is missing) keeps its time span in the
    // steps but is a frame gap: nothing downstream may try to decode it.
    for s in &mut steps {
        if s.frame.is_some_and(|i| rec.meta.is_imageless(i)) {
            s.frame = None;
        }
    }
    Ok(steps)
}

/// The longest span [`synchronise`] resamples: a day, where a GazeNav recording is a walk of
/// minutes and a Neon recording a few hours at most. The steps are held in memory (about 100 B
/// each), so without a bound a recording whose timestamps jump by days (AFL++ found one, two
/// frames 13 days apart) made it allocate 575 MB from a file of 9 KB.
pub const MAX_SPAN_NS: i64 = 24 * 3600 * 1_000_000_000;

/// Refuses a recording whose frames and positions overlap for longer than [`MAX_SPAN_NS`].
fn check_span(
    rec: &Recording,
    frames: &[FrameStamp],
    positions: &[Position],
    cfg: &SyncConfig,
) -> Result<()> {
    let first = |a: Option<i64>, b: Option<i64>| a.into_iter().chain(b).max();
    let last = |a: Option<i64>, b: Option<i64>| a.into_iter().chain(b).min();
    let t0 = first(
        frames.first().map(|f| f.t_ns),
        positions.first().map(|p| p.t_ns),
    );
    let t1 = last(
        frames.last().map(|f| f.t_ns),
        positions.last().map(|p| p.t_ns),
    );
    if let (Some(t0), Some(t1)) = (t0, t1) {
        let span = i128::from(t1) - i128::from(t0);
        if span > i128::from(MAX_SPAN_NS) {
            return Err(crate::error::DataError::file(
                rec.path(crate::format::files::FRAMES),
                format!(
                    "frames (and positions) span {:.1} h, more than the {} h gazenav synchronises at {} Hz",
                    span as f64 / 3.6e12,
                    MAX_SPAN_NS / 3_600_000_000_000,
                    cfg.rate_hz
                ),
            ));
        }
    }
    Ok(())
}

/// Synchronises streams already in memory (sorted by time).
pub fn synchronise_streams(
    frames: &[FrameStamp],
    gaze: &[GazeSample],
    positions: &[Position],
    cfg: &SyncConfig,
) -> Vec<Step> {
    let step_ns = (1e9 / cfg.rate_hz).round() as i64;
    let starts = [
        frames.first().map(|f| f.t_ns),
        positions.first().map(|p| p.t_ns),
    ];
    let ends = [
        frames.last().map(|f| f.t_ns),
        positions.last().map(|p| p.t_ns),
    ];
    let (Some(t0), Some(t1)) = (
        starts.iter().flatten().max().copied(),
        ends.iter().flatten().min().copied(),
    ) else {
        return vec![];
    };
    if t1 < t0 {
        return vec![];
    }
    let frame_dt =
        crate::summary::median_interval(&frames.iter().map(|f| f.t_ns).collect::<Vec<_>>());
    let n = ((t1 - t0) / step_ns) as usize + 1;
    let mut steps = Vec::with_capacity(n);
    let mut gi = 0usize;
    for k in 0..n {
        let t = t0 + k as i64 * step_ns;
        // Frame.
        let frame = crate::time::nearest_frame(frames, t).and_then(|i| {
            let f = frames[i];
            ((f.t_ns - t).abs() as f64 <= frame_dt.max(1.0)).then_some(f.index)
        });
        // Gaze: samples in [t − Δ/2, t + Δ/2).
        let (lo, hi) = (t - step_ns / 2, t + step_ns / 2);
        while gi < gaze.len() && gaze[gi].t_ns < lo {
            gi += 1;
        }
        let (mut sx, mut sy, mut m) = (0.0, 0.0, 0usize);
        let (mut any_blink, mut any_unworn) = (false, false);
        let mut j = gi;
        while j < gaze.len() && gaze[j].t_ns < hi {
            let g = &gaze[j];
            any_blink |= g.blink_id.is_some();
            any_unworn |= !g.worn;
            if let Some((x, y)) = g.valid_point() {
                sx += x;
                sy += y;
                m += 1;
            }
            j += 1;
        }
        let (gaze_pt, gap) = if m > 0 {
            (Some((sx / m as f64, sy / m as f64)), None)
        } else if any_blink {
            (None, Some(GazeGap::Blink))
        } else if any_unworn {
            (None, Some(GazeGap::NotWorn))
        } else {
            (None, Some(GazeGap::Missing))
        };
        steps.push(Step {
            t_ns: t,
            frame,
            gaze: gaze_pt,
            gaze_gap: gap,
            position: interpolate(positions, t, cfg.max_position_gap_ns),
            heading: None,
        });
    }
    // Heading from the central difference over the window, on the step grid.
    let half = ((cfg.heading_window_s * cfg.rate_hz) / 2.0)
        .round()
        .max(1.0) as usize;
    let mut last: Option<f64> = None;
    for k in 0..steps.len() {
        let (a, b) = (k.saturating_sub(half), (k + half).min(steps.len() - 1));
        let h = match (steps[a].position, steps[b].position, steps[k].position) {
            (Some(pa), Some(pb), Some(_)) => {
                let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
                if (dx * dx + dy * dy).sqrt() >= cfg.min_heading_disp_m {
                    Some(dy.atan2(dx))
                } else {
                    last
                }
            }
            _ => None,
        };
        if h.is_some() {
            last = h;
        }
        steps[k].heading = h;
    }
    // Steps at the start before the walker first moved take its first heading.
    if let Some(first) = steps.iter().position(|s| s.heading.is_some()) {
        let h = steps[first].heading;
        for s in steps[..first].iter_mut().filter(|s| s.position.is_some()) {
            s.heading = h;
        }
    }
    steps
}

/// Linear interpolation of the walker position at `t`, None across a dropout.
pub fn interpolate(p: &[Position], t: i64, max_gap_ns: i64) -> Option<(f64, f64)> {
    let i = p.partition_point(|q| q.t_ns < t);
    if i < p.len() && p[i].t_ns == t {
        return Some((p[i].x_m, p[i].y_m));
    }
    if i == 0 || i == p.len() {
        return None;
    }
    let (a, b) = (p[i - 1], p[i]);
    if b.t_ns - a.t_ns > max_gap_ns {
        return None;
    }
    let u = (t - a.t_ns) as f64 / (b.t_ns - a.t_ns) as f64;
    Some((a.x_m + u * (b.x_m - a.x_m), a.y_m + u * (b.y_m - a.y_m)))
}
