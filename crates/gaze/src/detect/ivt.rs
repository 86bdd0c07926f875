//! I-VT run stage: velocity threshold, with the Engbert–Kliegl elliptic criterion.

use super::label::{Label, Sink};
use super::ms;
use super::noise::Noise;
use super::params::{Params, Threshold};
use crate::velocity::{Point, Velocity};

/// The resolved velocity criterion: per-component thresholds (deg/s) of an ellipse.
#[derive(Debug, Clone, Copy)]
pub(super) struct Criterion {
    /// Horizontal semi-axis, deg/s.
    h: f64,
    /// Vertical semi-axis, deg/s.
    v: f64,
}

impl Criterion {
    /// Default fixed threshold when an adaptive one has no data to be estimated from.
    const FALLBACK_DPS: f64 = 30.0;

    /// The criterion of `t`; an adaptive threshold needs `noise` (else the fallback is used).
    pub(super) fn new(t: Threshold, noise: Option<Noise>) -> Self {
        match (t, noise) {
            (Threshold::Fixed(x), _) => Criterion { h: x, v: x },
            (Threshold::Adaptive { lambda, floor_dps }, Some(n))
                if n.sigma_h.is_finite() && n.sigma_v.is_finite() =>
            {
                Criterion {
                    h: (lambda * n.sigma_h).max(floor_dps),
                    v: (lambda * n.sigma_v).max(floor_dps),
                }
            }
            (Threshold::Adaptive { .. }, _) => Criterion {
                h: Self::FALLBACK_DPS,
                v: Self::FALLBACK_DPS,
            },
        }
    }

    /// Whether a velocity is above the criterion (NaN: no, an isolated sample is not a saccade).
    fn fast(&self, v: Velocity) -> bool {
        let (a, b) = (v.h / self.h, v.v / self.v);
        a * a + b * b > 1.0
    }
}

/// I-VT run stage: slow samples collect into a stable run, fast ones into a candidate saccade.
#[derive(Debug)]
pub(super) struct Ivt {
    crit: Criterion,
    /// The stable run in progress (a fixation if it lasts long enough).
    pending: Vec<Point>,
    /// The fast run in progress (a saccade if it lasts and moves far enough).
    fast: Vec<Point>,
}

impl Ivt {
    /// An empty stage with criterion `crit`.
    pub(super) fn new(crit: Criterion) -> Self {
        Ivt {
            crit,
            pending: vec![],
            fast: vec![],
        }
    }

    /// Adds the next sample and its velocity.
    pub(super) fn push(&mut self, p: &Params, pt: Point, vel: Velocity, sink: &mut Sink) {
        if self.crit.fast(vel) {
            self.fast.push(pt);
        } else {
            if !self.fast.is_empty() {
                self.close_fast(p, pt.t_ns, Some(pt), sink);
            }
            self.pending.push(pt);
        }
    }

    /// A fast run ends: a saccade if long and large enough, otherwise noise that stays part of the
    /// surrounding stable run.
    fn close_fast(&mut self, p: &Params, end: i64, next: Option<Point>, sink: &mut Sink) {
        let first = self.fast[0];
        let from = self.pending.last().copied().unwrap_or(first);
        let to = next.unwrap_or(*self.fast.last().unwrap());
        let amp = from.ang.distance(&to.ang);
        if ms(end - first.t_ns) >= p.min_saccade_ms && amp >= p.min_saccade_amplitude_deg {
            self.close_pending(p, first.t_ns, sink);
            sink.run(self.fast.drain(..), Label::Saccade);
        } else {
            self.pending.append(&mut self.fast);
        }
    }

    /// The stable run ends at `end`: a fixation if long enough, else `other`.
    fn close_pending(&mut self, p: &Params, end: i64, sink: &mut Sink) {
        if let Some(first) = self.pending.first() {
            let label = if ms(end - first.t_ns) >= p.min_fixation_ms {
                Label::Fixation
            } else {
                Label::Other
            };
            sink.run(self.pending.drain(..), label);
        }
    }

    /// The segment ends at `end`: labels everything held.
    pub(super) fn end_segment(&mut self, p: &Params, end: i64, sink: &mut Sink) {
        if !self.fast.is_empty() {
            self.close_fast(p, end, None, sink);
        }
        self.close_pending(p, end, sink);
    }
}
