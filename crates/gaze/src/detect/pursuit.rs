//! Fixation or smooth pursuit, within an inter-saccadic interval without missing data, after
//! REMoDNaV (Dar, Wagner & Hanke 2019): the positions are low-pass filtered (Butterworth, order 5,
//! 4 Hz, zero phase) so that only the slow component remains; runs whose speed exceeds the
//! pursuit threshold (2 °/s), extended to the local minima around them and lasting ≥ 40 ms, are
//! pursuit, the rest fixation; pieces shorter than 40 ms are absorbed by their neighbours
//! (boundary in the middle of the gap). With [`PursuitParams::larsson`] set, each of these
//! segments is then relabelled by Larsson et al.'s (2015) spatial criteria ([`super::larsson`]).

use super::filters::Butterworth;
use super::larsson::{relabel, LarssonParams};
use super::remodnav::{find_peaks, offset, onset, speeds, Class, Ev};

/// Settings of the fixation / pursuit separation; [`Default`] gives REMoDNaV 1.1.2's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PursuitParams {
    /// Speed of the low-passed gaze above which it is pursuit, deg/s.
    pub velocity_dps: f64,
    /// Low-pass cut-off, Hz.
    pub lowpass_hz: f64,
    /// Shortest fixation, s.
    pub min_fixation_s: f64,
    /// Shortest pursuit, s.
    pub min_pursuit_s: f64,
    /// Relabel REMoDNaV's fixation / pursuit segments by Larsson et al.'s (2015) dispersion,
    /// consistency of direction, positional displacement and spatial range; None (REMoDNaV 1.1.2)
    /// by default, set by [`super::Method::RemodnavLarsson`].
    pub larsson: Option<LarssonParams>,
}

impl Default for PursuitParams {
    fn default() -> Self {
        PursuitParams {
            velocity_dps: 2.0,
            lowpass_hz: 4.0,
            min_fixation_s: 0.04,
            min_pursuit_s: 0.04,
            larsson: None,
        }
    }
}

/// Fixation and pursuit events of one interval (indices relative to it); none if it is shorter
/// than a fixation. `x`, `y`: the smoothed positions (REMoDNaV's low-pass filter runs on them);
/// `raw`: the same samples before smoothing, on which Larsson et al.'s criteria are computed.
pub(super) fn fix_or_pursuit(
    x: &[f64],
    y: &[f64],
    raw: (&[f64], &[f64]),
    sr: f64,
    p: &PursuitParams,
) -> Vec<Ev> {
    let len = x.len();
    let (min_fix, min_purs) = (
        (p.min_fixation_s * sr) as usize,
        (p.min_pursuit_s * sr) as usize,
    );
    if len < min_fix || len < 2 {
        return vec![];
    }
    let f = Butterworth::lowpass(5, p.lowpass_hz.min(0.45 * sr), sr);
    let (fx, fy) = (f.filtfilt(x), f.filtfilt(y));
    // Speed between samples i and i + 1 at index i (REMoDNaV's velocity vector has no first entry).
    let v: Vec<f64> = speeds(&fx, &fy, sr)[1..].to_vec();
    let mut peaks: Vec<(usize, usize, f64)> = find_peaks(&v, p.velocity_dps)
        .into_iter()
        .map(|(s, e)| (s, e, v[s..(e + 1).min(v.len())].iter().sum()))
        .collect();
    peaks.sort_by(|a, b| b.2.total_cmp(&a.2));
    let mut purs = vec![false; v.len()];
    for (s, e, _) in peaks {
        let (s, e) = (onset(&v, s, p.velocity_dps), offset(&v, e, p.velocity_dps));
        if e - s >= min_purs {
            purs[s..e].iter_mut().for_each(|b| *b = true);
        }
    }
    // Runs of equal class: [is pursuit, first, last].
    let mut runs: Vec<(bool, usize, usize)> = vec![];
    for (i, &b) in purs.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.0 == b => r.2 = i,
            _ => runs.push((b, i, i)),
        }
    }
    runs.retain(|r| r.2 - r.1 >= if r.0 { min_purs } else { min_fix });
    let mut merged: Vec<(bool, usize, usize)> = vec![];
    for i in 0..runs.len() {
        if i + 1 < runs.len() && runs[i].0 == runs[i + 1].0 {
            runs[i + 1].1 = runs[i].1;
            continue;
        }
        if i + 1 < runs.len() {
            let b = runs[i].2 + (runs[i + 1].1 - runs[i].2) / 2;
            runs[i].2 = b;
            runs[i + 1].1 = b;
        }
        merged.push(runs[i]);
    }
    if merged.is_empty() {
        merged.push((false, 0, len));
    } else {
        merged[0].1 = 0;
        let last = merged.len() - 1;
        merged[last].2 = len;
    }
    let mut evs: Vec<Ev> = merged
        .into_iter()
        .map(|(b, s, e)| Ev {
            class: if b { Class::Pursuit } else { Class::Fixation },
            start: s,
            end: e,
        })
        .collect();
    if let Some(lp) = &p.larsson {
        relabel(raw.0, raw.1, &mut evs, lp);
    }
    evs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slow_drift_is_fixation_and_a_ramp_is_pursuit() {
        let sr = 500.0;
        // 300 ms still, 400 ms at 10 °/s, 300 ms still.
        let x: Vec<f64> = (0..500)
            .map(|i| {
                let t = i as f64 / sr;
                10.0 * (t - 0.3).clamp(0.0, 0.4)
            })
            .collect();
        let y = vec![0.0; x.len()];
        let ev = fix_or_pursuit(&x, &y, (&x, &y), sr, &PursuitParams::default());
        let classes: Vec<Class> = ev.iter().map(|e| e.class).collect();
        assert_eq!(
            classes,
            vec![Class::Fixation, Class::Pursuit, Class::Fixation],
            "{ev:?}"
        );
        // The pursuit covers its 0.4 s within the 4 Hz low-pass filter's smear and the search for
        // the speed minima around it (≤ 80 ms each side).
        let p = ev[1];
        assert!((p.start as f64 - 150.0).abs() <= 40.0, "{p:?}");
        assert!((p.end as f64 - 350.0).abs() <= 40.0, "{p:?}");
        let still = fix_or_pursuit(&y, &y, (&y, &y), sr, &PursuitParams::default());
        assert_eq!(still.len(), 1);
        assert_eq!(
            (still[0].class, still[0].start, still[0].end),
            (Class::Fixation, 0, 500)
        );
    }
}
