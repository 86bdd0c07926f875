//! Gaussian kernel density estimate for violin outlines.

/// Median (mean of the middle two for even counts); None when empty.
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    })
}

/// Silverman's rule-of-thumb bandwidth 0.9 · min(σ, IQR / 1.34) · n^(−1/5), with a small positive
/// fallback for constant data.
pub fn silverman(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let i = p * (s.len() - 1) as f64;
        let (a, b) = (i.floor() as usize, i.ceil() as usize);
        s[a] + (s[b] - s[a]) * (i - a as f64)
    };
    let iqr = q(0.75) - q(0.25);
    let spread = if iqr > 0.0 { sd.min(iqr / 1.34) } else { sd };
    let h = 0.9 * spread * n.powf(-0.2);
    if h > 0.0 {
        h
    } else {
        (m.abs() * 0.05).max(1e-3)
    }
}

/// Density of the Gaussian KDE at `x`.
pub fn density(v: &[f64], h: f64, x: f64) -> f64 {
    let c = 1.0 / (v.len() as f64 * h * (2.0 * std::f64::consts::PI).sqrt());
    v.iter()
        .map(|xi| (-0.5 * ((x - xi) / h).powi(2)).exp())
        .sum::<f64>()
        * c
}

/// Closed violin outline `(dx, y)`: the density over [min − h, max + h] at `steps` points, scaled
/// so the widest point is `half_width`, right side up then left side down. None when empty.
pub fn violin_outline(v: &[f64], half_width: f64, steps: usize) -> Option<Vec<(f64, f64)>> {
    if v.is_empty() {
        return None;
    }
    let h = silverman(v);
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    let (lo, hi) = (lo - h, hi + h);
    let ys: Vec<f64> = (0..steps)
        .map(|i| lo + (hi - lo) * i as f64 / (steps - 1) as f64)
        .collect();
    let d: Vec<f64> = ys.iter().map(|y| density(v, h, *y)).collect();
    let max = d.iter().cloned().fold(0.0, f64::max);
    let w: Vec<f64> = d.iter().map(|x| half_width * x / max).collect();
    let mut out: Vec<(f64, f64)> = ys.iter().zip(&w).map(|(y, w)| (*w, *y)).collect();
    out.extend(ys.iter().zip(&w).rev().map(|(y, w)| (-*w, *y)));
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn density_integrates_to_one_and_outline_is_symmetric() {
        let v = [0.0, 1.0, 1.5, 4.0];
        let h = silverman(&v);
        let integral: f64 = (-4000..8000)
            .map(|i| density(&v, h, i as f64 * 0.001) * 0.001)
            .sum();
        assert!((integral - 1.0).abs() < 1e-3, "{integral}");
        let o = violin_outline(&v, 0.4, 32).unwrap();
        assert_eq!(o.len(), 64);
        assert!((o.iter().map(|p| p.0).fold(0.0, f64::max) - 0.4).abs() < 1e-12);
        assert_eq!(o[0].0, -o[63].0);
        assert_eq!(median(&[3.0, 1.0, 2.0, 10.0]), Some(2.5));
    }
}
