//! Signal filters of the adaptive (REMoDNaV) detector, on regularly sampled traces where NaN
//! marks a missing sample: Stampe's spike filter, NaN dilation, Savitzky–Golay smoothing, a
//! running median and a zero-phase Butterworth low-pass.

/// Stampe (1993) heuristic spike filter, in place: a sample that reverses the direction of the
/// signal between its two neighbours is replaced by the neighbour closest in value (left to right,
/// on the already filtered left neighbour, as REMoDNaV does).
pub(super) fn spike_filter(x: &mut [f64]) {
    for i in 1..x.len().saturating_sub(1) {
        let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
        if (a < b && b > c) || (a > b && b < c) {
            x[i] = if (a - b).abs() < (c - b).abs() { a } else { c };
        }
    }
}

/// Mask of samples within `by` samples of a run of NaN longer than `ignore` samples.
pub(super) fn dilated_nan_mask(x: &[f64], by: usize, ignore: usize) -> Vec<bool> {
    let n = x.len();
    let mut mask = vec![false; n];
    let mut i = 0;
    while i < n {
        if !x[i].is_nan() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && x[i].is_nan() {
            i += 1;
        }
        if i - start > ignore {
            for m in &mut mask[start.saturating_sub(by)..(i + by).min(n)] {
                *m = true;
            }
        }
    }
    mask
}

/// Savitzky–Golay smoothing, polynomial order 2, odd window `w`: each output is the fitted
/// quadratic at its sample; the first and last w/2 samples take the fit of the first / last full
/// window (SciPy's `mode="interp"`). An output whose window holds a NaN is NaN.
pub(super) fn savgol2(x: &[f64], w: usize) -> Vec<f64> {
    let n = x.len();
    if w < 3 || n < w {
        return x.to_vec();
    }
    let h = w / 2;
    // Prefix counts of NaN, so that each window's test is O(1).
    let mut nan = vec![0usize; n + 1];
    for i in 0..n {
        nan[i + 1] = nan[i] + x[i].is_nan() as usize;
    }
    let mut out = vec![f64::NAN; n];
    for (i, o) in out.iter_mut().enumerate() {
        let lo = i.saturating_sub(h).min(n - w);
        if nan[lo + w] - nan[lo] > 0 {
            continue;
        }
        *o = quad_fit_at(&x[lo..lo + w], i - lo);
    }
    out
}

/// Value at index `at` of the least-squares quadratic through `y` (abscissa 0..n, centred).
fn quad_fit_at(y: &[f64], at: usize) -> f64 {
    let n = y.len() as f64;
    let c = (y.len() - 1) as f64 / 2.0;
    let (mut s2, mut s4) = (0.0, 0.0);
    let (mut sy, mut sty, mut stty) = (0.0, 0.0, 0.0);
    for (k, &v) in y.iter().enumerate() {
        let t = k as f64 - c;
        s2 += t * t;
        s4 += t * t * t * t;
        sy += v;
        sty += t * v;
        stty += t * t * v;
    }
    // Symmetric abscissae: odd moments vanish, so the normal equations decouple.
    let b = sty / s2;
    let det = n * s4 - s2 * s2;
    let a = (sy * s4 - s2 * stty) / det;
    let q = (n * stty - s2 * sy) / det;
    let t = at as f64 - c;
    a + b * t + q * t * t
}

/// Running median over `size` samples (window [i − size/2, i + (size − 1)/2], as SciPy's
/// `median_filter`, edges reflected), of the non-NaN values; NaN where the sample itself is NaN.
pub(super) fn median_filter(x: &[f64], size: usize) -> Vec<f64> {
    let n = x.len();
    if size < 2 || n == 0 {
        return x.to_vec();
    }
    let (before, after) = (size / 2, (size - 1) / 2);
    let reflect = |j: isize| -> usize {
        let n = n as isize;
        let mut j = j;
        loop {
            if j < 0 {
                j = -j - 1;
            } else if j >= n {
                j = 2 * n - j - 1;
            } else {
                return j as usize;
            }
        }
    };
    let mut buf = Vec::with_capacity(size);
    let mut out = vec![f64::NAN; n];
    for i in 0..n {
        if x[i].is_nan() {
            continue;
        }
        buf.clear();
        for j in (i as isize - before as isize)..=(i as isize + after as isize) {
            let v = x[reflect(j)];
            if !v.is_nan() {
                buf.push(v);
            }
        }
        let m = buf.len() / 2;
        buf.select_nth_unstable_by(m, f64::total_cmp);
        out[i] = if buf.len() % 2 == 1 {
            buf[m]
        } else {
            let lo = buf[..m].iter().copied().fold(f64::MIN, f64::max);
            (lo + buf[m]) / 2.0
        };
    }
    out
}

/// A digital Butterworth low-pass in transfer-function form (b, a), designed as SciPy's
/// `butter` does (analog prototype poles, pre-warped bilinear transform), unit gain at DC. The
/// transfer-function form (not second-order sections) is what REMoDNaV filters with, and
/// Gustafsson's initial states below are defined in its state coordinates.
#[derive(Debug, Clone)]
pub(super) struct Butterworth {
    /// Numerator, b[0..=order].
    b: Vec<f64>,
    /// Denominator, a[0] = 1.
    a: Vec<f64>,
}

/// Product of two polynomials in z⁻¹.
fn poly_mul(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; p.len() + q.len() - 1];
    for (i, x) in p.iter().enumerate() {
        for (j, y) in q.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

impl Butterworth {
    /// Order `order`, cut-off `fc` Hz at sampling rate `fs` Hz.
    pub(super) fn lowpass(order: usize, fc: f64, fs: f64) -> Self {
        let warped = 2.0 * fs * (std::f64::consts::PI * fc / fs).tan();
        let k2 = 2.0 * fs;
        let (mut b, mut a) = (vec![1.0], vec![1.0]);
        for k in 0..order / 2 {
            // Analog pole in the upper half plane, scaled to the warped cut-off; its conjugate
            // pair becomes one real quadratic factor. z = (k2 + s) / (k2 − s).
            let th = std::f64::consts::PI * (2 * k + order + 1) as f64 / (2 * order) as f64;
            let (pr, pi) = (warped * th.cos(), warped * th.sin());
            let (nr, ni) = (k2 + pr, pi);
            let (dr, di) = (k2 - pr, -pi);
            let d2 = dr * dr + di * di;
            let (zr, zi) = ((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2);
            a = poly_mul(&a, &[1.0, -2.0 * zr, zr * zr + zi * zi]);
            b = poly_mul(&b, &[1.0, 2.0, 1.0]);
        }
        if order % 2 == 1 {
            let z = (k2 - warped) / (k2 + warped);
            a = poly_mul(&a, &[1.0, -z]);
            b = poly_mul(&b, &[1.0, 1.0]);
        }
        let g = a.iter().sum::<f64>() / b.iter().sum::<f64>();
        b.iter_mut().for_each(|v| *v *= g);
        Butterworth { b, a }
    }

    /// Filter order (number of state variables).
    fn order(&self) -> usize {
        self.a.len() - 1
    }

    /// Filters `x` in place (transposed direct form II, as SciPy's `lfilter`) from initial state
    /// `zi` (empty = at rest).
    fn run(&self, x: &mut [f64], zi: &[f64]) {
        let n = self.order();
        let mut z: Vec<f64> = (0..n).map(|i| zi.get(i).copied().unwrap_or(0.0)).collect();
        for v in x.iter_mut() {
            let xi = *v;
            let y = self.b[0] * xi + z[0];
            for i in 0..n - 1 {
                z[i] = self.b[i + 1] * xi + z[i + 1] - self.a[i + 1] * y;
            }
            z[n - 1] = self.b[n] * xi - self.a[n] * y;
            *v = y;
        }
    }

    /// Forward pass from state `s0`, backward pass from `s1`.
    fn fb(&self, x: &[f64], s0: &[f64], s1: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        self.run(&mut y, s0);
        y.reverse();
        self.run(&mut y, s1);
        y.reverse();
        y
    }

    /// Backward pass from state `s1`, forward pass from `s0`.
    fn bf(&self, x: &[f64], s0: &[f64], s1: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        y.reverse();
        self.run(&mut y, s1);
        y.reverse();
        self.run(&mut y, s0);
        y
    }

    /// Zero-phase filtering (forward, then backward) with Gustafsson's (1996) initial
    /// conditions, as SciPy's `filtfilt(method="gust")` that REMoDNaV uses: the initial states of
    /// the two passes are chosen by least squares (minimum norm) so that filtering
    /// forward-backward and backward-forward agree, which removes the transients at both ends
    /// without padding.
    pub(super) fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        if n < 2 {
            return x.to_vec();
        }
        // Both outputs are affine in the initial states (s0, s1): fb − bf = d0 + M s.
        let m = self.order();
        let zero = vec![0.0; m];
        let diff = |s0: &[f64], s1: &[f64]| -> Vec<f64> {
            let (a, b) = (self.fb(x, s0, s1), self.bf(x, s0, s1));
            a.iter().zip(&b).map(|(p, q)| p - q).collect()
        };
        let d0 = diff(&zero, &zero);
        let cols: Vec<Vec<f64>> = (0..2 * m)
            .map(|k| {
                let mut s = vec![0.0; 2 * m];
                s[k] = 1.0;
                let d = diff(&s[..m], &s[m..]);
                d.iter().zip(&d0).map(|(a, b)| a - b).collect()
            })
            .collect();
        let s: Vec<f64> = min_norm_lstsq(&cols, &d0).iter().map(|v| -v).collect();
        self.fb(x, &s[..m], &s[m..])
    }
}

/// Minimum-norm least-squares solution c of Σ cⱼ colⱼ ≈ rhs by a one-sided Jacobi SVD, singular
/// values below ε · max(rows, cols) · the largest treated as zero (LAPACK `gelsd`'s default in
/// SciPy's `lstsq`). The columns are nearly collinear for a low cut-off, so which solution is
/// taken along the near-null directions matters for the output.
fn min_norm_lstsq(cols: &[Vec<f64>], rhs: &[f64]) -> Vec<f64> {
    let k = cols.len();
    let mut u: Vec<Vec<f64>> = cols.to_vec();
    let mut v = vec![vec![0.0; k]; k];
    for (i, r) in v.iter_mut().enumerate() {
        r[i] = 1.0;
    }
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    for _sweep in 0..60 {
        let mut off = 0.0f64;
        for p in 0..k {
            for q in p + 1..k {
                let (alpha, beta, gamma) =
                    (dot(&u[p], &u[p]), dot(&u[q], &u[q]), dot(&u[p], &u[q]));
                if gamma == 0.0 {
                    continue;
                }
                off = off.max(gamma.abs() / (alpha * beta).sqrt());
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let t = if zeta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for i in 0..u[p].len() {
                    let (a, b) = (u[p][i], u[q][i]);
                    u[p][i] = c * a - s * b;
                    u[q][i] = s * a + c * b;
                }
                for r in v.iter_mut() {
                    let (a, b) = (r[p], r[q]);
                    r[p] = c * a - s * b;
                    r[q] = s * a + c * b;
                }
            }
        }
        if off < 1e-15 {
            break;
        }
    }
    let sig: Vec<f64> = u.iter().map(|c| dot(c, c).sqrt()).collect();
    let smax = sig.iter().copied().fold(0.0, f64::max);
    let cut = f64::EPSILON * rhs.len().max(k) as f64 * smax;
    let mut out = vec![0.0; k];
    for j in 0..k {
        if sig[j] <= cut || sig[j] == 0.0 {
            continue;
        }
        // Component along the j-th singular direction: (uⱼ · rhs) / σⱼ², uⱼ unnormalised.
        let w = dot(&u[j], rhs) / (sig[j] * sig[j]);
        for (o, r) in out.iter_mut().zip(&v) {
            *o += r[j] * w;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spike_filter_removes_single_sample_spikes() {
        let mut x = vec![0.0, 0.0, 5.0, 0.0, 1.0, 2.0, 3.0];
        spike_filter(&mut x);
        assert_eq!(x, vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn savgol_keeps_quadratics_and_spreads_nan() {
        let x: Vec<f64> = (0..20)
            .map(|i| 0.5 * (i * i) as f64 - 3.0 * i as f64)
            .collect();
        let y = savgol2(&x, 9);
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-9);
        }
        let mut x = vec![1.0; 20];
        x[10] = f64::NAN;
        let y = savgol2(&x, 5);
        assert!(y[8..=12].iter().all(|v| v.is_nan()) && !y[7].is_nan() && !y[13].is_nan());
    }

    #[test]
    fn median_and_nan_mask() {
        let x = [1.0, 9.0, 2.0, f64::NAN, 3.0];
        let m = median_filter(&x, 3);
        assert_eq!(m[1], 2.0);
        assert!(m[3].is_nan());
        let mut y = vec![0.0; 10];
        y[5] = f64::NAN;
        assert!(!dilated_nan_mask(&y, 2, 1).iter().any(|m| *m));
        let mask = dilated_nan_mask(&y, 2, 0);
        assert_eq!(mask.iter().filter(|m| **m).count(), 5);
    }

    #[test]
    fn butterworth_matches_scipy() {
        // scipy.signal.butter(5, 4 / 250): the same poles give these section gains; check the
        // magnitude response instead: |H| = 1 at DC, 1/√2 at the cut-off, small far above.
        let f = Butterworth::lowpass(5, 4.0, 500.0);
        let mag = |hz: f64| {
            let w = 2.0 * std::f64::consts::PI * hz / 500.0;
            let eval = |p: &[f64]| {
                let (mut re, mut im) = (0.0, 0.0);
                for (k, c) in p.iter().enumerate() {
                    re += c * (k as f64 * w).cos();
                    im -= c * (k as f64 * w).sin();
                }
                re.hypot(im)
            };
            eval(&f.b) / eval(&f.a)
        };
        assert!((mag(0.0) - 1.0).abs() < 1e-9);
        assert!((mag(4.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        assert!(mag(40.0) < 1e-4);
        // Zero phase: a slow sine keeps its peak in place; a constant stays constant.
        let x: Vec<f64> = (0..1000)
            .map(|i| (2.0 * std::f64::consts::PI * 1.0 * i as f64 / 500.0).sin())
            .collect();
        let y = f.filtfilt(&x);
        let peak = |v: &[f64]| (200..400).max_by(|a, b| v[*a].total_cmp(&v[*b])).unwrap();
        assert_eq!(peak(&x), peak(&y));
        // The initial-state problem is ill-conditioned at this cut-off (SciPy itself returns
        // 3.0029 for a constant 3 of 50 samples): agreement to a few thousandths is all there is.
        let c = f.filtfilt(&[3.0; 50]);
        assert!(c.iter().all(|v| (v - 3.0).abs() < 0.02), "{c:?}");
        // SciPy 1.17.1: filtfilt(*butter(5, 4 / 250), x, method="gust") on this short signal.
        let x: Vec<f64> = (0..60)
            .map(|i| 0.01 * i as f64 + 0.5 * (i as f64 / 7.0).sin())
            .collect();
        let y = f.filtfilt(&x);
        for (i, want) in [
            (0, 0.347048101),
            (10, 0.348143891),
            (30, 0.362952313),
            (59, 0.397616027),
        ] {
            assert!((y[i] - want).abs() < 0.005, "{i}: {} vs {want}", y[i]);
        }
    }
}
