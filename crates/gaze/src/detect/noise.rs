//! Velocity noise of a recording, for I-VT's adaptive threshold (Engbert & Kliegl 2003).

use super::params::Params;
use super::segment::{Segmenter, Step};
use crate::angles::Projection;
use crate::headmotion::SceneFlow;
use crate::imu::HeadRotation;
use crate::samples::Sample;
use crate::velocity::{Differentiator, Point, Velocity};

/// Median-based standard deviation of the velocity components, deg/s (Engbert & Kliegl 2003:
/// σ = √(median(v²) − median(v)²)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Horizontal σ, deg/s.
    pub sigma_h: f64,
    /// Vertical σ, deg/s.
    pub sigma_v: f64,
}

/// Streams `samples` once to estimate the velocity noise (constant memory: log-spaced
/// histograms, 0.1 % resolution). None if there are no velocities.
pub fn estimate_noise<E>(
    samples: impl IntoIterator<Item = Result<Sample, E>>,
    proj: &Projection,
    params: &Params,
) -> Result<Option<Noise>, E> {
    estimate_noise_flow(samples, proj, params, None)
}

/// [`estimate_noise`] of head-motion-compensated velocities.
pub fn estimate_noise_flow<E>(
    samples: impl IntoIterator<Item = Result<Sample, E>>,
    proj: &Projection,
    params: &Params,
    flow: Option<&SceneFlow>,
) -> Result<Option<Noise>, E> {
    estimate_noise_with(samples, proj, params, flow, None)
}

/// [`estimate_noise`] of the velocities the detector thresholds: compensated by the scene flow
/// `flow` and/or made gaze-in-world with the head's rotation `head` (each when given).
pub fn estimate_noise_with<E>(
    samples: impl IntoIterator<Item = Result<Sample, E>>,
    proj: &Projection,
    params: &Params,
    flow: Option<&SceneFlow>,
    head: Option<&HeadRotation>,
) -> Result<Option<Noise>, E> {
    let mut d = Differentiator::new(params.half_window_ms);
    let (mut hh, mut ha, mut vh, mut va) = (
        LogHist::new(),
        LogHist::new(),
        LogHist::new(),
        LogHist::new(),
    );
    let mut seg = Segmenter::new(params.max_gap_ms);
    let mut add = |q: Point, v: Velocity| {
        let v = flow.map_or(v, |f| f.compensate(proj, &q, v));
        let v = head.map_or(v, |h| h.compensate(&q, v));
        if v.h.is_finite() && v.v.is_finite() {
            LogHist::add_signed_abs(&mut hh, &mut ha, v.h);
            LogHist::add_signed_abs(&mut vh, &mut va, v.v);
        }
    };
    for s in samples {
        let s = s?;
        match seg.step(&s) {
            Step::Valid { px, ended } => {
                if ended.is_some() {
                    d.end_segment(&mut add);
                }
                d.push(
                    Point {
                        t_ns: s.t_ns,
                        px,
                        ang: proj.angles(px.0, px.1),
                    },
                    &mut add,
                );
            }
            Step::Excluded { .. } => d.end_segment(&mut add),
        }
    }
    d.end_segment(&mut add);
    let sigma = |signed: &LogHist, abs: &LogHist| -> Option<f64> {
        let (m, a) = (signed.median()?, abs.median()?);
        Some((a * a - m * m).max(0.0).sqrt())
    };
    Ok(sigma(&hh, &ha)
        .zip(sigma(&vh, &va))
        .map(|(sigma_h, sigma_v)| Noise { sigma_h, sigma_v }))
}

/// Histogram on a signed log scale (bins of 0.1 % from 1e-3 to 1e6), for medians in constant
/// memory while streaming.
pub(super) struct LogHist {
    neg: Vec<u64>,
    pos: Vec<u64>,
    zero: u64,
    n: u64,
}

impl LogHist {
    const LO: f64 = 1e-3;
    const STEP: f64 = 1e-3;
    const BINS: usize = 20_800; // ln(1e9) / ln(1.001)

    /// An empty histogram.
    pub(super) fn new() -> Self {
        LogHist {
            neg: vec![0; Self::BINS],
            pos: vec![0; Self::BINS],
            zero: 0,
            n: 0,
        }
    }
    fn bin(x: f64) -> usize {
        (((x / Self::LO).ln() / Self::STEP.ln_1p()) as usize).min(Self::BINS - 1)
    }
    fn centre(b: usize) -> f64 {
        Self::LO * ((b as f64 + 0.5) * Self::STEP.ln_1p()).exp()
    }
    /// Counts one value.
    #[cfg(test)]
    pub(super) fn add(&mut self, x: f64) {
        self.n += 1;
        if x.abs() < Self::LO {
            self.zero += 1;
        } else if x > 0.0 {
            self.pos[Self::bin(x)] += 1;
        } else {
            self.neg[Self::bin(-x)] += 1;
        }
    }
    /// Counts `x` in `signed` and |x| in `abs`, computing the bin once (the same as
    /// `signed.add(x); abs.add(x.abs())`).
    pub(super) fn add_signed_abs(signed: &mut LogHist, abs: &mut LogHist, x: f64) {
        signed.n += 1;
        abs.n += 1;
        if x.abs() < Self::LO {
            signed.zero += 1;
            abs.zero += 1;
            return;
        }
        let b = Self::bin(x.abs());
        if x > 0.0 {
            signed.pos[b] += 1;
        } else {
            signed.neg[b] += 1;
        }
        abs.pos[b] += 1;
    }

    /// The median to the bin's resolution (values under 1e-3 in magnitude count as 0); None
    /// when empty.
    pub(super) fn median(&self) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        let half = self.n.div_ceil(2);
        let mut acc = 0;
        for b in (0..Self::BINS).rev() {
            acc += self.neg[b];
            if acc >= half {
                return Some(-Self::centre(b));
            }
        }
        acc += self.zero;
        if acc >= half {
            return Some(0.0);
        }
        for b in 0..Self::BINS {
            acc += self.pos[b];
            if acc >= half {
                return Some(Self::centre(b));
            }
        }
        Some(0.0)
    }
}
