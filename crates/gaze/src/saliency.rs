//! Gaze heatmaps, sliding-window gaze maps and saliency metrics.
//!
//! Maps are row-major `f64` slices of `width × height`. The metrics follow the MIT saliency
//! benchmark's MATLAB code (Bylinskii et al.): normalisations, `eps = 2.2204e-16` and the sample
//! standard deviation (n − 1) as MATLAB's `std`. AUC-Judd omits the benchmark's optional random
//! jitter (1e-7) so scores are deterministic; ties are counted with `>=` as there.

use crate::angles::Projection;

/// MATLAB's `eps`, as used by the benchmark.
pub const EPS: f64 = 2.2204e-16;

/// A map of `width × height` values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Values, `data[y * width + x]`.
    pub data: Vec<f64>,
}

impl Map {
    /// A zero map.
    pub fn zeros(width: usize, height: usize) -> Self {
        Map {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    /// Scales to a maximum of 1 (a zero map stays zero).
    pub fn normalise_max(mut self) -> Self {
        let m = self.data.iter().cloned().fold(0.0, f64::max);
        if m > 0.0 {
            self.data.iter_mut().for_each(|v| *v /= m);
        }
        self
    }
}

/// Gaze heatmap as Gaze2Nav: a 2-D Gaussian of `sigma_px` at every point (pixel coordinates of
/// this map's resolution, pixel centres at +0.5), summed and scaled to a maximum of 1. Each
/// Gaussian is evaluated within 4σ, beyond which it is below 3.4e-4 of its peak.
pub fn heatmap(points: &[(f64, f64)], width: usize, height: usize, sigma_px: f64) -> Map {
    let mut m = Map::zeros(width, height);
    let r = (4.0 * sigma_px).ceil();
    let k = -0.5 / (sigma_px * sigma_px);
    for &(px, py) in points {
        let (x0, x1) = (
            ((px - r).floor().max(0.0)) as usize,
            ((px + r).ceil().min(width as f64)) as usize,
        );
        let (y0, y1) = (
            ((py - r).floor().max(0.0)) as usize,
            ((py + r).ceil().min(height as f64)) as usize,
        );
        for y in y0..y1 {
            let dy = y as f64 + 0.5 - py;
            for x in x0..x1 {
                let dx = x as f64 + 0.5 - px;
                m.data[y * width + x] += (k * (dx * dx + dy * dy)).exp();
            }
        }
    }
    m.normalise_max()
}

/// Unit direction of every pixel centre of a map, for Gaussians in degrees of visual angle.
#[derive(Debug, Clone)]
pub struct RayGrid {
    width: usize,
    height: usize,
    rays: Vec<[f64; 3]>,
}

fn unit(h: f64, v: f64) -> [f64; 3] {
    let (h, v) = (h.to_radians(), v.to_radians());
    [v.cos() * h.sin(), v.sin(), v.cos() * h.cos()]
}

impl RayGrid {
    /// Directions of the pixel centres of a `width × height` map through `proj` (a camera already
    /// scaled to this resolution, or degrees per map pixel).
    pub fn new(proj: &Projection, width: usize, height: usize) -> Self {
        let mut rays = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let a = proj.angles(x as f64 + 0.5, y as f64 + 0.5);
                rays.push(if a.metric == 1.0 {
                    [a.h.to_radians(), a.v.to_radians(), 1.0]
                } else {
                    unit(a.h, a.v)
                });
            }
        }
        RayGrid {
            width,
            height,
            rays,
        }
    }

    /// Ground-truth gaze map (Liu et al. 2020): a circularly symmetric Gaussian of `sigma_deg`
    /// degrees of visual angle at every gaze point (pixels of this grid), summed and scaled to a
    /// maximum of 1. The angle is exact on the sphere, so the blob widens in pixels towards a distorted edge.
    pub fn gaze_map(&self, proj: &Projection, points: &[(f64, f64)], sigma_deg: f64) -> Map {
        let mut m = Map::zeros(self.width, self.height);
        let k = -0.5 / (sigma_deg * sigma_deg);
        for &(px, py) in points {
            let a = proj.angles(px, py);
            if a.metric == 1.0 {
                let (h, v) = (a.h.to_radians(), a.v.to_radians());
                for (o, r) in m.data.iter_mut().zip(&self.rays) {
                    let d = (r[0] - h).hypot(r[1] - v).to_degrees();
                    *o += (k * d * d).exp();
                }
            } else {
                let g = unit(a.h, a.v);
                for (o, r) in m.data.iter_mut().zip(&self.rays) {
                    let dot = (r[0] * g[0] + r[1] * g[1] + r[2] * g[2]).clamp(-1.0, 1.0);
                    let d = dot.acos().to_degrees();
                    *o += (k * d * d).exp();
                }
            }
        }
        m.normalise_max()
    }
}

/// Gaze points of the sliding window of `n_frames` frames ending at frame `i` (Liu et al. 2020
/// use 10): every point whose time lies in `(t[i − n], t[i]]`, or from the first frame.
pub fn window_points(
    frame_t: &[i64],
    gaze: &[(i64, (f64, f64))],
    i: usize,
    n_frames: usize,
) -> Vec<(f64, f64)> {
    let end = frame_t[i];
    let start = if i >= n_frames {
        frame_t[i - n_frames]
    } else {
        i64::MIN
    };
    let lo = gaze.partition_point(|g| g.0 <= start);
    let hi = gaze.partition_point(|g| g.0 <= end);
    gaze[lo..hi].iter().map(|g| g.1).collect()
}

/// Gaze points of the sliding window of `n_frames` frames **centred** on frame `i`, as Liu et
/// al. (2020) describe it ("10 frames centered on the current frame"): frames `i − n/2 …
/// i + n − n/2 − 1` (for 10: `i − 5 … i + 4`), each frame owning the time from its own
/// timestamp to the next one's, so every point with a time in `[t[i − n/2], t[i + n − n/2])`.
/// The window is clipped at the ends of the recording (from the first point before frame 0,
/// to the last point after the last frame). [`window_points`] is the window ending at `i`.
pub fn window_points_centred(
    frame_t: &[i64],
    gaze: &[(i64, (f64, f64))],
    i: usize,
    n_frames: usize,
) -> Vec<(f64, f64)> {
    let (before, after) = (n_frames / 2, n_frames - n_frames / 2);
    let start = i.checked_sub(before).map_or(i64::MIN, |k| frame_t[k]);
    let end = frame_t.get(i + after).copied().unwrap_or(i64::MAX);
    let lo = gaze.partition_point(|g| g.0 < start);
    let hi = gaze.partition_point(|g| g.0 < end);
    gaze[lo..hi].iter().map(|g| g.1).collect()
}

fn sum(v: &[f64]) -> f64 {
    v.iter().sum()
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = sum(v) / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

fn to_unit_sum(v: &[f64]) -> Vec<f64> {
    let s = sum(v);
    if v.iter().any(|x| *x != 0.0) {
        v.iter().map(|x| x / s).collect()
    } else {
        v.to_vec()
    }
}

fn to_range(v: &[f64]) -> Vec<f64> {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    if hi > lo {
        v.iter().map(|x| (x - lo) / (hi - lo)).collect()
    } else {
        v.iter().map(|_| 0.0).collect()
    }
}

/// KL divergence of the ground truth from the prediction, both scaled to sum 1:
/// Σ g · ln(eps + g / (p + eps)). 0 = identical; lower is better.
pub fn kl_div(pred: &[f64], gt: &[f64]) -> f64 {
    assert_eq!(pred.len(), gt.len());
    let (p, g) = (to_unit_sum(pred), to_unit_sum(gt));
    p.iter()
        .zip(&g)
        .map(|(p, g)| g * (EPS + g / (p + EPS)).ln())
        .sum()
}

/// Pearson's linear correlation coefficient between two maps (MATLAB `corr2` of the
/// standardised maps). NaN if either map is constant.
pub fn cc(pred: &[f64], gt: &[f64]) -> f64 {
    assert_eq!(pred.len(), gt.len());
    let (ma, _) = mean_std(pred);
    let (mb, _) = mean_std(gt);
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (a, b) in pred.iter().zip(gt) {
        let (a, b) = (a - ma, b - mb);
        ab += a * b;
        aa += a * a;
        bb += b * b;
    }
    ab / (aa * bb).sqrt()
}

/// Normalised scanpath saliency: mean of the standardised prediction (mean 0, sample std 1) at
/// the fixated pixels.
pub fn nss(pred: &[f64], fixations: &[bool]) -> f64 {
    assert_eq!(pred.len(), fixations.len());
    let (m, s) = mean_std(pred);
    let (tot, n) = pred
        .iter()
        .zip(fixations)
        .filter(|(_, f)| **f)
        .fold((0.0, 0usize), |(t, n), (p, _)| (t + (p - m) / s, n + 1));
    tot / n as f64
}

/// Similarity (histogram intersection) of two maps, each scaled to [0, 1] and then to sum 1.
pub fn sim(pred: &[f64], gt: &[f64]) -> f64 {
    assert_eq!(pred.len(), gt.len());
    let (p, g) = (to_unit_sum(&to_range(pred)), to_unit_sum(&to_range(gt)));
    p.iter().zip(&g).map(|(a, b)| a.min(*b)).sum()
}

/// AUC-Judd: the ROC area of the prediction (scaled to [0, 1]) separating fixated pixels from
/// all pixels, thresholds at the fixated values. NaN without fixations.
pub fn auc_judd(pred: &[f64], fixations: &[bool]) -> f64 {
    assert_eq!(pred.len(), fixations.len());
    let s = to_range(pred);
    let mut th: Vec<f64> = s
        .iter()
        .zip(fixations)
        .filter(|(_, f)| **f)
        .map(|(v, _)| *v)
        .collect();
    let nf = th.len();
    if nf == 0 {
        return f64::NAN;
    }
    th.sort_by(|a, b| b.total_cmp(a));
    let np = s.len();
    let mut sorted = s.clone();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let (mut tp, mut fp) = (vec![0.0], vec![0.0]);
    for (i, t) in th.iter().enumerate() {
        let above = sorted.partition_point(|v| v >= t);
        tp.push((i + 1) as f64 / nf as f64);
        fp.push((above - (i + 1)) as f64 / (np - nf) as f64);
    }
    tp.push(1.0);
    fp.push(1.0);
    (1..tp.len())
        .map(|i| (fp[i] - fp[i - 1]) * (tp[i] + tp[i - 1]) / 2.0)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kl_hand_computed() {
        // p = [0.5, 0.5], g = [0.25, 0.75]: 0.25 ln 0.5 + 0.75 ln 1.5.
        let k = kl_div(&[1.0, 1.0], &[1.0, 3.0]);
        assert!(
            (k - (0.25 * 0.5f64.ln() + 0.75 * 1.5f64.ln())).abs() < 1e-12,
            "{k}"
        );
        assert!(kl_div(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).abs() < 1e-12);
    }

    #[test]
    fn cc_hand_computed() {
        assert!((cc(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]) - 1.0).abs() < 1e-12);
        assert!((cc(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        // a = [1,0,0,1] (centred ±0.5), b = [1,1,0,0]: Σab = 0 → 0.
        assert!(cc(&[1.0, 0.0, 0.0, 1.0], &[1.0, 1.0, 0.0, 0.0]).abs() < 1e-12);
    }

    #[test]
    fn nss_hand_computed() {
        // [0, 0, 0, 4]: mean 1, sample std √(12/3) = 2; fixation at 4 → (4 − 1)/2 = 1.5.
        assert!((nss(&[0.0, 0.0, 0.0, 4.0], &[false, false, false, true]) - 1.5).abs() < 1e-12);
        // Two fixations at 0 and 4: (−0.5 + 1.5)/2 = 0.5.
        assert!((nss(&[0.0, 0.0, 0.0, 4.0], &[true, false, false, true]) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn sim_hand_computed() {
        // [0, 1] and [1, 0]: disjoint → 0; identical → 1.
        assert!(sim(&[0.0, 1.0], &[1.0, 0.0]).abs() < 1e-12);
        assert!((sim(&[0.0, 2.0, 1.0], &[0.0, 4.0, 2.0]) - 1.0).abs() < 1e-12);
        // [0, 1, 1] → [0, .5, .5]; [0, 1, 0.5] → [0, 2/3, 1/3]: Σ min = 0.5 + 1/3.
        assert!((sim(&[0.0, 1.0, 1.0], &[0.0, 1.0, 0.5]) - (0.5 + 1.0 / 3.0)).abs() < 1e-12);
    }

    #[test]
    fn auc_judd_hand_computed() {
        // Saliency [0.9, 0.1, 0.5, 0.3], fixation at pixel 2 (0.5 → scaled 0.5):
        // one threshold: 2 pixels ≥ it → tp 1, fp (2 − 1)/3; AUC = 1 − 1/3 · 1/2 … by trapezoid:
        // (0,0) → (1/3, 1) → (1, 1): 1/3 · 1/2 + 2/3 · 1 = 5/6.
        let a = auc_judd(&[0.9, 0.1, 0.5, 0.3], &[false, false, true, false]);
        assert!((a - 5.0 / 6.0).abs() < 1e-12, "{a}");
        // A perfect map: the fixation is the maximum → AUC 1.
        assert!((auc_judd(&[0.0, 1.0, 0.2], &[false, true, false]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn heatmap_peaks_at_the_point_with_sigma() {
        let m = heatmap(&[(10.5, 20.5)], 64, 48, 10.0);
        assert_eq!(m.data[20 * 64 + 10], 1.0);
        let v = m.data[20 * 64 + 20]; // 10 px = 1 σ away
        assert!((v - (-0.5f64).exp()).abs() < 1e-12, "{v}");
    }

    #[test]
    fn gaze_map_sigma_is_in_degrees() {
        let proj = Projection::DegPerPx(0.5);
        let grid = RayGrid::new(&proj, 40, 30);
        let m = grid.gaze_map(&proj, &[(20.5, 15.5)], 2.6);
        // 2.6° = 5.2 px: the pixel 5 px to the right is exp(−(2.5/2.6)²/2).
        let v = m.data[15 * 40 + 25];
        assert!(
            (v - (-0.5 * (2.5f64 / 2.6).powi(2)).exp()).abs() < 1e-9,
            "{v}"
        );
        let f = [0i64, 10, 20, 30];
        let g = [(5, (1.0, 1.0)), (15, (2.0, 2.0)), (25, (3.0, 3.0))];
        assert_eq!(window_points(&f, &g, 3, 2), vec![(2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(window_points(&f, &g, 1, 10), vec![(1.0, 1.0)]);

        // Through a camera: the pixel k px right of the principal point is atan(k / fx) away,
        // whatever the resolution; the value there is exp(−(θ/σ)²/2) with θ in degrees. (Odd
        // sizes put a pixel centre on the principal point.)
        for (w, h) in [(201u32, 151u32), (401, 301)] {
            let cam = gazenav_data::Camera::pinhole_fov(w, h, 103.0, 77.0);
            let proj = Projection::Camera(cam.clone());
            let grid = RayGrid::new(&proj, w as usize, h as usize);
            let (cx, cy) = (w as usize / 2, h as usize / 2);
            let m = grid.gaze_map(&proj, &[(cx as f64 + 0.5, cy as f64 + 0.5)], 2.6);
            assert!((m.data[cy * w as usize + cx] - 1.0).abs() < 1e-12);
            for k in [2usize, 4, 7] {
                let theta = (k as f64 / cam.fx).atan().to_degrees();
                let want = (-0.5 * (theta / 2.6).powi(2)).exp();
                let v = m.data[cy * w as usize + cx + k];
                assert!((v - want).abs() < 1e-9, "{w}: {k} px: {v} vs {want}");
            }
        }
    }

    #[test]
    fn centred_window_picks_frames_i_minus_5_to_i_plus_4() {
        // 30 frames 10 ns apart; three points per frame, at its start and inside it, tagged
        // with the frame.
        let f: Vec<i64> = (0..30).map(|j| j * 10).collect();
        let g: Vec<(i64, (f64, f64))> = (0..30)
            .flat_map(|j| [0, 3, 9].map(|d| (j * 10 + d, (j as f64, d as f64))))
            .collect();
        let frames = |pts: Vec<(f64, f64)>| {
            let mut v: Vec<i64> = pts.iter().map(|p| p.0 as i64).collect();
            v.dedup();
            v
        };
        let w = window_points_centred(&f, &g, 12, 10);
        assert_eq!(w.len(), 30, "10 whole frames");
        assert_eq!(frames(w), (7..=16).collect::<Vec<_>>());
        // Clipped at the ends.
        assert_eq!(
            frames(window_points_centred(&f, &g, 2, 10)),
            (0..=6).collect::<Vec<_>>()
        );
        assert_eq!(
            frames(window_points_centred(&f, &g, 27, 10)),
            (22..=29).collect::<Vec<_>>()
        );
        // The ending window of the same frame is another one: times (t[2], t[12]].
        assert_eq!(
            frames(window_points(&f, &g, 12, 10)),
            (2..=12).collect::<Vec<_>>()
        );
    }
}
