//! Angular velocity by a streaming Savitzky–Golay differentiator.
//!
//! At every sample a quadratic is fitted by least squares to the azimuth and elevation of the
//! samples within ±`half_window` of it, on their actual timestamps, and differentiated at the
//! sample. On uniformly sampled data this is exactly the Savitzky–Golay first-derivative filter
//! (order 2); on irregular or dropped samples it stays a least-squares derivative instead of
//! silently assuming a rate. The window always includes the immediate neighbours, so low-rate
//! trackers still get a central difference. The velocity components are (ḣ·cos v, v̇), whose
//! norm is the speed on the sphere.

use crate::angles::Angles;
use std::collections::VecDeque;

/// A sample entering the differentiator: time, pixel position and direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Timestamp, ns.
    pub t_ns: i64,
    /// Gaze pixel.
    pub px: (f64, f64),
    /// Gaze direction.
    pub ang: Angles,
}

/// Angular velocity of one sample, deg/s: horizontal (scaled by cos elevation) and vertical.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Velocity {
    /// Horizontal component, deg/s.
    pub h: f64,
    /// Vertical component, deg/s.
    pub v: f64,
}

impl Velocity {
    /// Speed, deg/s (NaN when the sample had no neighbour).
    pub fn speed(&self) -> f64 {
        self.h.hypot(self.v)
    }
}

/// Streaming differentiator: push the samples of one contiguous segment, then call
/// [`end_segment`](Self::end_segment). Each sample is emitted once with its speed (deg/s) as soon
/// as the window after it is complete; memory is bounded by the window.
#[derive(Debug, Clone)]
pub struct Differentiator {
    half_ns: i64,
    buf: VecDeque<Point>,
    centre: usize,
    /// Window offsets (ns from the centre) of the cached weights: on regularly sampled data every
    /// window has the same offsets, so the fit reduces to a fixed convolution.
    offsets: Vec<i64>,
    weights: Vec<f64>,
}

impl Differentiator {
    /// A differentiator with half window `half_window_ms` (window = 2 × half). Samples up to 10 %
    /// beyond the half window still count, so timestamp jitter (Neon: 4.9–5.1 ms at 200 Hz) does
    /// not drop the outermost samples of a nominal window.
    pub fn new(half_window_ms: f64) -> Self {
        Differentiator {
            half_ns: (half_window_ms * 1.1e6).round() as i64,
            buf: VecDeque::new(),
            centre: 0,
            offsets: vec![],
            weights: vec![],
        }
    }

    /// Adds the next sample of the current segment.
    pub fn push(&mut self, p: Point, out: &mut impl FnMut(Point, Velocity)) {
        self.buf.push_back(p);
        let last = p.t_ns;
        while self.centre + 1 < self.buf.len() && last > self.buf[self.centre].t_ns + self.half_ns {
            self.emit(out);
        }
    }

    /// Ends the segment (gap, missing sample or end of data): emits the remaining samples with
    /// one-sided windows.
    pub fn end_segment(&mut self, out: &mut impl FnMut(Point, Velocity)) {
        while self.centre < self.buf.len() {
            self.emit(out);
        }
        self.buf.clear();
        self.centre = 0;
    }

    fn emit(&mut self, out: &mut impl FnMut(Point, Velocity)) {
        let c = self.centre;
        // One contiguous slice (O(1) unless the ring wrapped): indexing a VecDeque in the
        // window scans below costs more than the fit itself.
        let buf: &[Point] = self.buf.make_contiguous();
        let tc = buf[c].t_ns;
        let mut lo = c;
        while lo > 0 && (lo == c || tc - buf[lo - 1].t_ns <= self.half_ns) {
            lo -= 1;
        }
        let mut hi = c;
        while hi + 1 < buf.len() && (hi == c || buf[hi + 1].t_ns - tc <= self.half_ns) {
            hi += 1;
        }
        let p = buf[c];
        let speed = fit(&mut self.offsets, &mut self.weights, &buf[lo..=hi], c - lo);
        out(p, speed);
        self.centre += 1;
        // Drop samples that can no longer be inside a future window; the left neighbour of the
        // next centre always stays.
        let next_t = self
            .buf
            .get(self.centre)
            .map_or_else(|| self.buf[self.buf.len() - 1].t_ns, |p| p.t_ns);
        while self.centre >= 2 && next_t - self.buf[0].t_ns > self.half_ns {
            self.buf.pop_front();
            self.centre -= 1;
        }
    }
}

/// Least-squares slope at window sample `c` of a quadratic (a line for two samples) through
/// `win`, as fixed weights on the samples: slope = Σ wᵢ (yᵢ − y_c). The weights are cached by
/// window offsets.
fn fit(offsets: &mut Vec<i64>, weights: &mut Vec<f64>, win: &[Point], c: usize) -> Velocity {
    let n = win.len();
    if n < 2 {
        return Velocity {
            h: f64::NAN,
            v: f64::NAN,
        };
    }
    let tc = win[c].t_ns;
    let same = offsets.len() == n
        && win
            .iter()
            .zip(offsets.iter())
            .all(|(p, o)| p.t_ns - tc == *o);
    if !same {
        offsets.clear();
        offsets.extend(win.iter().map(|p| p.t_ns - tc));
        *weights = slope_weights(offsets);
    }
    let pc = win[c].ang;
    let (mut dh, mut dv) = (0.0, 0.0);
    for (p, w) in win.iter().zip(weights.iter()) {
        dh += w * (p.ang.h - pc.h);
        dv += w * (p.ang.v - pc.v);
    }
    Velocity {
        h: dh * pc.metric,
        v: dv,
    }
}

/// Weights of the least-squares slope at offset 0 (Savitzky–Golay derivative weights for
/// regular offsets): from the normal equations of y = a + b t (+ c t²) solved by Cramer's rule.
fn slope_weights(offsets_ns: &[i64]) -> Vec<f64> {
    let t: Vec<f64> = offsets_ns.iter().map(|o| *o as f64 * 1e-9).collect();
    let s0 = t.len() as f64;
    let (s1, s2, s3, s4) = t.iter().fold((0.0, 0.0, 0.0, 0.0), |(a, b, c, d), x| {
        (a + x, b + x * x, c + x * x * x, d + x * x * x * x)
    });
    if t.len() == 2 {
        let den = s0 * s2 - s1 * s1;
        return t.iter().map(|x| (s0 * x - s1) / den).collect();
    }
    let det = s0 * (s2 * s4 - s3 * s3) - s1 * (s1 * s4 - s3 * s2) + s2 * (s1 * s3 - s2 * s2);
    t.iter()
        .map(|x| {
            (s0 * (x * s4 - s3 * x * x) - (s1 * s4 - s3 * s2) + s2 * (s1 * x * x - x * s2)) / det
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(t_ms: f64, h: f64) -> Point {
        Point {
            t_ns: (t_ms * 1e6) as i64,
            px: (0.0, 0.0),
            ang: Angles {
                h,
                v: 0.0,
                metric: 1.0,
            },
        }
    }

    #[test]
    fn quadratic_is_differentiated_exactly_and_every_sample_once() {
        // h(t) = 3 t² + 20 t (deg, s): derivative 6 t + 20 deg/s.
        let mut d = Differentiator::new(10.0);
        let mut got = vec![];
        for i in 0..50 {
            let t = i as f64 * 5.0;
            let ts = t / 1000.0;
            d.push(pt(t, 3.0 * ts * ts + 20.0 * ts), &mut |p, s| {
                got.push((p.t_ns, s.speed()));
            });
        }
        d.end_segment(&mut |p, s| got.push((p.t_ns, s.speed())));
        assert_eq!(got.len(), 50);
        for (i, (t, s)) in got.iter().enumerate() {
            assert_eq!(*t, (i as f64 * 5e6) as i64);
            let expect = 6.0 * (*t as f64 * 1e-9) + 20.0;
            assert!((s - expect).abs() < 1e-6, "{i}: {s} vs {expect}");
        }
    }

    #[test]
    fn single_sample_segment_has_no_speed() {
        let mut d = Differentiator::new(10.0);
        let mut got = vec![];
        d.push(pt(0.0, 1.0), &mut |_, s| got.push(s.speed()));
        d.end_segment(&mut |_, s| got.push(s.speed()));
        assert!(got.len() == 1 && got[0].is_nan());
    }
}
