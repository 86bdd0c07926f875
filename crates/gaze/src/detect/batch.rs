//! The adaptive (REMoDNaV) detector on a whole recording held in memory: samples → a regularly
//! sampled trace in degrees (optionally gaze-in-world with the head's rotation added) →
//! [`super::remodnav::classify`] → one label per input sample.

use super::label::{Label, Labelled};
use super::larsson::LarssonParams;
use super::ms;
use super::params::{Method, Params};
use super::remodnav::{classify, Class};
use crate::angles::Projection;
use crate::imu::HeadRotation;
use crate::samples::Sample;

/// Sampling interval of a stream: the median of its positive time steps (5 ms if none).
fn median_dt_ns(samples: &[Sample]) -> i64 {
    let mut d: Vec<i64> = samples
        .windows(2)
        .map(|w| w[1].t_ns - w[0].t_ns)
        .filter(|d| *d > 0)
        .collect();
    if d.is_empty() {
        return super::params::DEFAULT_SAMPLE_INTERVAL_NS;
    }
    let m = d.len() / 2;
    *d.select_nth_unstable(m).1
}

/// The trace the classifier sees: x, y in degrees, NaN = missing; `of[k]` is the input sample of
/// trace sample k (None for the NaN inserted into a gap in time).
struct Trace {
    x: Vec<f64>,
    y: Vec<f64>,
    of: Vec<Option<usize>>,
}

/// Builds the trace. Consecutive valid samples add their angular displacement (horizontal scaled
/// by cos elevation) plus, with `head`, the head's rotation over the interval seen at the gaze
/// direction — the gaze-in-world displacement. A gap of more than 1.5 sampling intervals gets one
/// NaN so that no speed is computed across it.
fn trace(samples: &[Sample], proj: &Projection, dt_ns: i64, head: Option<&HeadRotation>) -> Trace {
    let mut t = Trace {
        x: Vec::with_capacity(samples.len()),
        y: Vec::with_capacity(samples.len()),
        of: Vec::with_capacity(samples.len()),
    };
    let mut prev: Option<(i64, crate::Angles)> = None;
    let mut last_t: Option<i64> = None;
    for (i, s) in samples.iter().enumerate() {
        if let Some(lt) = last_t {
            if (s.t_ns - lt) * 2 > dt_ns * 3 {
                t.x.push(f64::NAN);
                t.y.push(f64::NAN);
                t.of.push(None);
                prev = None;
            }
        }
        last_t = Some(s.t_ns);
        let valid = s.point.filter(|_| s.worn && !s.blink);
        let (x, y) = match valid {
            None => {
                prev = None;
                (f64::NAN, f64::NAN)
            }
            Some((px, py)) => {
                let a = proj.angles(px, py);
                let xy = match (prev, t.x.last(), t.y.last()) {
                    (Some((tp, pa)), Some(&lx), Some(&ly)) => {
                        let metric = (0.5 * (a.v + pa.v)).to_radians().cos();
                        let mut dx = (a.h - pa.h) * if a.metric == 1.0 { 1.0 } else { metric };
                        let mut dy = a.v - pa.v;
                        if let Some(h) = head {
                            let (hx, hy) = h.gaze_shift_deg(&a, tp, s.t_ns);
                            dx += hx;
                            dy += hy;
                        }
                        (lx + dx, ly + dy)
                    }
                    _ => (a.h * a.metric, a.v),
                };
                prev = Some((s.t_ns, a));
                xy
            }
        };
        t.x.push(x);
        t.y.push(y);
        t.of.push(Some(i));
    }
    t
}

/// Labels every sample of `samples` with the adaptive detector, in order.
pub(super) fn label_batch(
    samples: &[Sample],
    proj: &Projection,
    params: &Params,
    head: Option<&HeadRotation>,
    out: &mut dyn FnMut(Labelled),
) {
    let dt = median_dt_ns(samples);
    let sr = 1e9 / dt as f64;
    let tr = trace(samples, proj, dt, head);
    let mut rp = params.remodnav;
    if params.method == Method::RemodnavLarsson && rp.pursuit.larsson.is_none() {
        rp.pursuit.larsson = Some(LarssonParams::default());
    }
    let events = classify(&tr.x, &tr.y, sr, &rp);
    // Label and event number of each input sample (0 = none).
    let mut lab: Vec<(Label, u64)> = vec![(Label::Other, 0); samples.len()];
    for (k, e) in events.iter().enumerate() {
        let l = match e.class {
            Class::Fixation => Label::Fixation,
            Class::Pursuit => Label::Pursuit,
            Class::Saccade => Label::Saccade,
            Class::Pso => Label::Pso,
        };
        for i in tr.of[e.start..e.end].iter().flatten() {
            if samples[*i].point.is_some() {
                lab[*i] = (l, k as u64 + 1);
            }
        }
    }
    exclusions(samples, params, &mut lab);
    let mut run = 0u64;
    let mut prev: Option<(Label, u64)> = None;
    for (s, l) in samples.iter().zip(lab) {
        if prev != Some(l) {
            run += 1;
        }
        prev = Some(l);
        out(Labelled {
            t_ns: s.t_ns,
            label: l.0,
            px: s.point,
            run,
        });
    }
}

/// Blink-flagged samples and missing runs of blink length are blinks, not-worn samples `other`
/// (the rules of the streaming detectors, docs/gaze.md "Exclusions"). Event numbers keep
/// consecutive blinks of one run together.
fn exclusions(samples: &[Sample], params: &Params, lab: &mut [(Label, u64)]) {
    let base = u64::MAX / 2;
    let mut i = 0;
    while i < samples.len() {
        let s = &samples[i];
        if s.blink || !s.worn {
            let l = if s.blink { Label::Blink } else { Label::Other };
            let j = (i..samples.len())
                .find(|&j| {
                    let q = &samples[j];
                    (q.blink, q.worn) != (s.blink, s.worn)
                })
                .unwrap_or(samples.len());
            lab[i..j].iter_mut().for_each(|x| *x = (l, base + i as u64));
            i = j;
        } else if s.point.is_none() {
            let j = (i..samples.len())
                .find(|&j| samples[j].point.is_some() || samples[j].blink || !samples[j].worn)
                .unwrap_or(samples.len());
            let end = samples
                .get(j)
                .map_or_else(|| samples[j - 1].t_ns + median_dt_ns(samples), |q| q.t_ns);
            let d = ms(end - s.t_ns);
            let (lo, hi) = params.blink_missing_ms;
            let l = if d >= lo && d <= hi {
                Label::Blink
            } else {
                Label::Other
            };
            lab[i..j].iter_mut().for_each(|x| *x = (l, base + i as u64));
            i = j;
        } else {
            i += 1;
        }
    }
}
