//! Saccades and post-saccadic oscillations by adaptive velocity thresholds, after REMoDNaV
//! (Dar, Wagner & Hanke 2019, "REMoDNaV: robust eye-movement classification for dynamic
//! stimulation", Behav. Res. Methods 53:399–414; version 1.1.2), which builds on Nyström &
//! Holmqvist (2010).
//!
//! On a regularly sampled trace (degrees, NaN = missing):
//! 1. preprocessing: spike filter, NaN runs longer than 20 ms dilated by 10 ms, Savitzky–Golay
//!    smoothing (19 ms, order 2), speeds between consecutive samples (> 1000 °/s replaced by the
//!    previous speed) and from 50 ms median-filtered positions;
//! 2. thresholds: Nyström & Holmqvist's iteration from 300 °/s: the speeds below the threshold
//!    give median m and MAD-scale s, the new peak threshold is m + 2·5·s, until it moves < 1 °/s;
//!    the onset threshold is m + 5·s;
//! 3. major saccades: peaks of the median-filtered speed above the global peak threshold, longest
//!    first, each with thresholds re-estimated in a 1 s context window; onset = first local
//!    minimum below the onset threshold going back, offset likewise forward; ≥ 10 ms, no missing
//!    data, ≥ 40 ms from other saccades; up to 2 per second of data;
//! 4. PSO: within 40 ms after a saccade, speed above the peak (high-velocity PSO) or the onset
//!    threshold (low-velocity PSO), ended at the next local minimum below the onset threshold,
//!    kept if its amplitude is below the saccade's;
//! 5. each inter-saccadic interval is split at missing data; a piece long enough for another
//!    saccade is searched again with thresholds of its own (recursively); what remains is
//!    classified as fixation or pursuit ([`super::pursuit`]).

use super::filters::{dilated_nan_mask, median_filter, savgol2, spike_filter};
use super::pursuit::{fix_or_pursuit, PursuitParams};

/// What a sample of the trace was classified as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Class {
    /// Fixation.
    Fixation,
    /// Smooth pursuit.
    Pursuit,
    /// Saccade.
    Saccade,
    /// Post-saccadic oscillation.
    Pso,
}

/// Settings of the adaptive detector; [`Default`] gives REMoDNaV 1.1.2's published defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RemodnavParams {
    /// Noise factor of the saccade thresholds (peak: median + 2 × factor × MAD-scale).
    pub noise_factor: f64,
    /// Start of the threshold iteration, deg/s.
    pub start_velocity_dps: f64,
    /// Shortest gap between two saccades, s.
    pub min_intersaccade_s: f64,
    /// Shortest saccade, s.
    pub min_saccade_s: f64,
    /// Largest number of major saccades per second of data in the first pass.
    pub max_initial_saccade_hz: f64,
    /// Context window for a major saccade's thresholds, s.
    pub context_s: f64,
    /// Longest PSO, s.
    pub max_pso_s: f64,
    /// Runs of missing data longer than this (s) are dilated.
    pub min_blink_s: f64,
    /// Dilation of missing data, s.
    pub dilate_nan_s: f64,
    /// Median filter length for the major-saccade speed, s.
    pub median_filter_s: f64,
    /// Savitzky–Golay window, s.
    pub savgol_s: f64,
    /// Speeds above this are artefacts, deg/s.
    pub max_velocity_dps: f64,
    /// Floor of the onset threshold (the peak threshold's is twice it), deg/s; REMoDNaV has none.
    /// Active only on (nearly) noise-free data, such as synthetic tests: on the Andersson et al.
    /// recordings every threshold is far above it.
    pub min_threshold_dps: f64,
    /// Fixation / pursuit separation.
    pub pursuit: PursuitParams,
}

impl Default for RemodnavParams {
    fn default() -> Self {
        RemodnavParams {
            noise_factor: 5.0,
            start_velocity_dps: 300.0,
            min_intersaccade_s: 0.04,
            min_saccade_s: 0.01,
            max_initial_saccade_hz: 2.0,
            context_s: 1.0,
            max_pso_s: 0.04,
            min_blink_s: 0.02,
            dilate_nan_s: 0.01,
            median_filter_s: 0.05,
            savgol_s: 0.019,
            max_velocity_dps: 1000.0,
            min_threshold_dps: 5.0,
            pursuit: PursuitParams::default(),
        }
    }
}

/// One detected event, sample indices [start, end).
#[derive(Debug, Clone, Copy)]
pub(super) struct Ev {
    pub(super) class: Class,
    pub(super) start: usize,
    pub(super) end: usize,
}

/// Samples (from settings in seconds) at rate `sr`, truncated as REMoDNaV does.
fn n(s: f64, sr: f64) -> usize {
    (s * sr) as usize
}

/// Speeds between consecutive samples, deg/s; the first is 0 (REMoDNaV has no entry for it).
pub(super) fn speeds(x: &[f64], y: &[f64], sr: f64) -> Vec<f64> {
    let mut v = vec![0.0; x.len()];
    for i in 1..x.len() {
        v[i] = (x[i] - x[i - 1]).hypot(y[i] - y[i - 1]) * sr;
    }
    v
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_unstable_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    }
}

/// Runs above `thr`: (start, end) where end is the first sample below it (NaN neither starts
/// nor ends a run), a run still open at the end closes at the last sample.
pub(super) fn find_peaks(v: &[f64], thr: f64) -> Vec<(usize, usize)> {
    let mut out = vec![];
    let mut on: Option<usize> = None;
    for (i, &x) in v.iter().enumerate() {
        match on {
            None if x > thr => on = Some(i),
            Some(s) if x < thr => {
                out.push((s, i));
                on = None;
            }
            _ => {}
        }
    }
    if let Some(s) = on {
        out.push((s, v.len() - 1));
    }
    out
}

/// Going back from `i`: the first sample at or below `thr` that is a local minimum. REMoDNaV
/// also walks back over equal speeds (`<=`); the strict comparison, symmetric to the offset
/// search, differs only on exact ties — noise-free data, where the walk would otherwise run to
/// the start of the recording.
pub(super) fn onset(v: &[f64], mut i: usize, thr: f64) -> usize {
    while i > 0 && (v[i] > thr || v[i] < v[i - 1]) {
        i -= 1;
    }
    i
}

/// Going forward from `i`: the first sample at or below `thr` that is a local minimum.
pub(super) fn offset(v: &[f64], mut i: usize, thr: f64) -> usize {
    while i + 1 < v.len() && (v[i] > thr || v[i] > v[i + 1]) {
        i += 1;
    }
    i
}

/// The preprocessed trace.
struct Trace {
    sr: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Positions before the Savitzky–Golay smoothing (spike-filtered, missing data dilated).
    rx: Vec<f64>,
    ry: Vec<f64>,
    vel: Vec<f64>,
    med_vel: Vec<f64>,
}

/// The detector on one trace.
struct Run<'a> {
    p: &'a RemodnavParams,
    t: Trace,
    events: Vec<Ev>,
}

/// Classifies a regularly sampled trace at `sr` Hz (degrees; NaN = missing). Samples no event
/// covers are left unclassified (missing data, intervals too short for a fixation).
pub(super) fn classify(x: &[f64], y: &[f64], sr: f64, p: &RemodnavParams) -> Vec<Ev> {
    let t = preprocess(x, y, sr, p);
    let mut run = Run {
        p,
        t,
        events: vec![],
    };
    run.all();
    run.events
}

fn preprocess(x: &[f64], y: &[f64], sr: f64, p: &RemodnavParams) -> Trace {
    // Window lengths never exceed the data: a hostile or mis-stamped file (samples 5 ns apart
    // claim 200 MHz) would otherwise ask for windows of millions of samples per sample.
    let len = x.len();
    let n = |s: f64, sr: f64| n(s, sr).min(len);
    let (mut x, mut y) = (x.to_vec(), y.to_vec());
    spike_filter(&mut x);
    spike_filter(&mut y);
    let dil = n(p.dilate_nan_s, sr);
    if dil > 0 {
        let mask = dilated_nan_mask(&x, dil, n(p.min_blink_s, sr));
        for (i, m) in mask.iter().enumerate() {
            if *m {
                x[i] = f64::NAN;
                y[i] = f64::NAN;
            }
        }
    }
    let w = n(p.savgol_s, sr);
    // REMoDNaV rejects even windows; at rates where 19 ms is an even sample count the next odd
    // one is used (e.g. 200 Hz: 3 samples).
    let w = if !w.is_multiple_of(2) {
        w
    } else if w == 0 {
        1
    } else if w < len {
        w + 1
    } else {
        w - 1
    };
    let (rx, ry) = (x, y);
    let (x, y) = (savgol2(&rx, w), savgol2(&ry, w));
    let mut vel = speeds(&x, &y, sr);
    for i in 1..vel.len() {
        if vel[i] > p.max_velocity_dps {
            vel[i] = vel[i - 1];
        }
    }
    let mlen = n(p.median_filter_s, sr);
    let (mx, my) = (median_filter(&x, mlen), median_filter(&y, mlen));
    let mut med_vel = speeds(&mx, &my, sr);
    // Speeds bordering missing data are not trusted.
    let mask = dilated_nan_mask(&med_vel, dil, 0);
    for (m, bad) in med_vel.iter_mut().zip(mask) {
        if bad {
            *m = f64::NAN;
        }
    }
    Trace {
        sr,
        x,
        y,
        rx,
        ry,
        vel,
        med_vel,
    }
}

/// Nyström–Holmqvist adaptive thresholds of `vels`: (peak, onset), deg/s.
pub(super) fn thresholds(vels: &[f64], p: &RemodnavParams) -> (f64, f64) {
    let mut cur = p.start_velocity_dps;
    let mut onset_thr = cur;
    let mut buf = Vec::with_capacity(vels.len());
    for _ in 0..30 {
        buf.clear();
        buf.extend(vels.iter().copied().filter(|v| *v < cur));
        if buf.is_empty() {
            break;
        }
        let med = median(&mut buf);
        for v in &mut buf {
            *v = (*v - med).abs();
        }
        // MAD scaled to a normal σ (statsmodels' `mad`).
        let scale = median(&mut buf) / 0.674_489_750_196_081_7;
        let next = med + 2.0 * p.noise_factor * scale;
        onset_thr = med + p.noise_factor * scale;
        if next <= 0.0 {
            // Noise-free data (MAD 0): only the floor below remains.
            cur = 0.0;
            break;
        }
        let dif = (next - cur).abs();
        cur = next;
        if dif <= 1.0 {
            break;
        }
    }
    (
        cur.max(2.0 * p.min_threshold_dps),
        onset_thr.max(p.min_threshold_dps),
    )
}

impl Run<'_> {
    fn amp(&self, s: usize, e: usize) -> f64 {
        let ok: Vec<usize> = (s..e).filter(|i| !self.t.vel[*i].is_nan()).collect();
        match (ok.first(), ok.last()) {
            (Some(&a), Some(&b)) => (self.t.x[a] - self.t.x[b]).hypot(self.t.y[a] - self.t.y[b]),
            _ => 0.0,
        }
    }

    fn all(&mut self) {
        let len = self.t.vel.len();
        let (peak, _) = thresholds(&self.t.med_vel, self.p);
        let cands = find_peaks(&self.t.med_vel, peak);
        let ctx = n(self.p.context_s, self.t.sr).min(self.t.x.len());
        let sacs = self.detect_saccades(cands, 0, len, Some(ctx));
        self.events.extend(sacs.iter().copied());
        let mut sorted = sacs;
        sorted.sort_by_key(|e| e.start);
        self.isps(0, len, &sorted);
    }

    /// Saccades (each followed by its PSO, if any) among `cands` in [start, end); thresholds from
    /// a context window around each candidate, or from [start, end) when `ctx` is None.
    fn detect_saccades(
        &self,
        cands: Vec<(usize, usize)>,
        start: usize,
        end: usize,
        ctx: Option<usize>,
    ) -> Vec<Ev> {
        let p = self.p;
        let sr = self.t.sr;
        let vel = &self.t.vel;
        let len = vel.len();
        let (min_sac, isd, max_pso) = (
            n(p.min_saccade_s, sr),
            n(p.min_intersaccade_s, sr),
            n(p.max_pso_s, sr),
        );
        let seg_thr = ctx.is_none().then(|| thresholds(&vel[start..end], p));
        let mut cands: Vec<(usize, usize, f64)> = cands
            .into_iter()
            .map(|(s, e)| {
                let sum = vel[s..(e + 1).min(len)]
                    .iter()
                    .filter(|v| !v.is_nan())
                    .sum();
                (s, e, sum)
            })
            .collect();
        // Longest and fastest first (a stable sort keeps equal sums in time order).
        cands.sort_by(|a, b| b.2.total_cmp(&a.2));
        let mut status = vec![false; len];
        let mut out = vec![];
        let mut nsac = 0usize;
        for (s0, e0, _) in cands {
            let (peak, on) = match (seg_thr, ctx) {
                (Some(t), _) => t,
                (None, Some(c)) => {
                    let ws = start.max(s0.saturating_sub(c / 2));
                    let we = end.min(e0 + c - (s0 - ws));
                    thresholds(&vel[ws..we], p)
                }
                (None, None) => unreachable!("thresholds come from the segment or a context"),
            };
            let s = onset(vel, s0, on);
            let e = offset(vel, e0, on);
            if e < s + min_sac
                || self.t.x[s..e].iter().any(|v| v.is_nan())
                || status[s.saturating_sub(isd)..(e + isd).min(len)]
                    .iter()
                    .any(|b| *b)
            {
                continue;
            }
            out.push(Ev {
                class: Class::Saccade,
                start: s,
                end: e,
            });
            nsac += 1;
            status[s..e].iter_mut().for_each(|b| *b = true);
            let win = &vel[e..(e + max_pso).min(len)];
            if let Some(pe) = pso_end(win, on, peak) {
                if self.amp(e, e + pe) < self.amp(s, e) {
                    out.push(Ev {
                        class: Class::Pso,
                        start: e,
                        end: e + pe,
                    });
                    status[e..e + pe].iter_mut().for_each(|b| *b = true);
                }
            }
            if p.max_initial_saccade_hz > 0.0
                && nsac as f64 / len as f64 > p.max_initial_saccade_hz / sr
            {
                break;
            }
        }
        out
    }

    /// Classifies the intervals between the saccades (with their PSOs) `sacs`, sorted by start,
    /// within [start, end).
    fn isps(&mut self, start: usize, end: usize, sacs: &[Ev]) {
        let mut from = start;
        for e in sacs {
            match e.class {
                Class::Saccade => {
                    if e.start > from {
                        self.isp(from, e.start);
                    }
                    from = e.end;
                }
                Class::Pso if e.start == from => from = e.end,
                _ => {}
            }
        }
        if from < end {
            self.isp(from, end);
        }
    }

    /// One inter-saccadic interval: its pieces without missing data.
    fn isp(&mut self, start: usize, end: usize) {
        let mut s = None;
        for i in start..=end {
            let nan = i == end || self.t.x[i].is_nan();
            match (s, nan) {
                (None, false) => s = Some(i),
                (Some(a), true) => {
                    self.piece(a, i);
                    s = None;
                }
                _ => {}
            }
        }
    }

    fn piece(&mut self, start: usize, end: usize) {
        let p = self.p;
        let sr = self.t.sr;
        let (min_sac, isd, max_pso) = (
            n(p.min_saccade_s, sr),
            n(p.min_intersaccade_s, sr),
            n(p.max_pso_s, sr),
        );
        if end - start > 2 * isd + min_sac + max_pso {
            let (peak, _) = thresholds(&self.t.vel[start..end], p);
            let cands: Vec<(usize, usize)> = find_peaks(&self.t.vel[start..end], peak)
                .into_iter()
                .map(|(a, b)| (a + start, b + start))
                .collect();
            let found = self.detect_saccades(cands, start, end, None);
            let mut kept = vec![];
            let mut kill_pso = false;
            for e in found {
                if kill_pso {
                    kill_pso = false;
                    if e.class == Class::Pso {
                        continue;
                    }
                }
                if e.start < start + isd || end < e.end + isd {
                    kill_pso = true;
                    continue;
                }
                kept.push(e);
            }
            if !kept.is_empty() {
                self.events.extend(kept.iter().copied());
                kept.sort_by_key(|e| e.start);
                self.isps(start, end, &kept);
                return;
            }
        }
        let evs = fix_or_pursuit(
            &self.t.x[start..end],
            &self.t.y[start..end],
            (&self.t.rx[start..end], &self.t.ry[start..end]),
            sr,
            &p.pursuit,
        );
        self.events.extend(evs.into_iter().map(|e| Ev {
            class: e.class,
            start: start + e.start,
            end: start + e.end,
        }));
    }
}

/// End (index into `win`) of a PSO in the speeds `win` right after a saccade, if any.
fn pso_end(win: &[f64], on: f64, peak: f64) -> Option<usize> {
    let mut peaks = find_peaks(win, peak);
    if peaks.is_empty() {
        peaks = find_peaks(win, on);
    }
    let last = peaks.last()?;
    let end = offset(win, last.1, on);
    if win[..end].iter().any(|v| v.is_nan()) {
        return None;
    }
    Some(end)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three samples 5 ns apart (a mis-stamped file: "200 MHz") finish at once instead of
    /// asking for windows of millions of samples.
    #[test]
    fn absurd_rates_do_not_blow_up_the_windows() {
        let t0 = std::time::Instant::now();
        let x = [1.0, f64::NAN, f64::NAN];
        let ev = classify(&x, &x, 2e8, &RemodnavParams::default());
        assert!(t0.elapsed().as_secs_f64() < 5.0, "{ev:?}");
    }

    #[test]
    fn thresholds_follow_the_noise() {
        // Speeds: noise 10–30 °/s plus a few saccade samples at 400 °/s.
        let mut v: Vec<f64> = (0..1000).map(|i| 10.0 + (i % 21) as f64).collect();
        for x in v.iter_mut().step_by(100) {
            *x = 400.0;
        }
        let (peak, on) = thresholds(&v, &RemodnavParams::default());
        // median 20, MAD 5 → scale 7.41: peak 94.1, onset 57.1.
        assert!(
            (peak - (20.0 + 10.0 * 5.0 / 0.6744897501960817)).abs() < 1.0,
            "{peak}"
        );
        assert!(
            (on - (20.0 + 5.0 * 5.0 / 0.6744897501960817)).abs() < 1.0,
            "{on}"
        );
    }

    #[test]
    fn onset_and_offset_stop_at_local_minima_below_threshold() {
        let v = [5.0, 3.0, 4.0, 50.0, 200.0, 60.0, 2.0, 1.0, 3.0];
        // Back from the peak: below the threshold and no lower sample before it.
        assert_eq!(onset(&v, 4, 10.0), 2);
        assert_eq!(offset(&v, 4, 10.0), 7);
        assert_eq!(find_peaks(&v, 10.0), vec![(3, 6)]);
    }
}
