//! The paper's evaluation metrics ("Metrics" in seed 000's Experiments section).
//!
//! Trajectories are the `k` future waypoints `l̂_{t+1..t+k}` / `l_{t+1..t+k}` in the walker's
//! frame at `t`, in metres, so the current position is the origin `l_t = (0, 0)`.

use gazenav_data::Scenario;
use std::collections::{BTreeMap, BTreeSet};

/// A 2-D point or vector, metres (or pixels for gaze).
pub type P2 = [f64; 2];

fn dist(a: P2, b: P2) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Average Displacement Error: `(1/k) Σᵢ ‖l̂_{t+i} − l_{t+i}‖₂`.
///
/// # Panics
/// If the lengths differ or are zero.
pub fn ade(pred: &[P2], truth: &[P2]) -> f64 {
    assert!(!pred.is_empty() && pred.len() == truth.len(), "ADE needs equal, non-empty trajectories");
    pred.iter().zip(truth).map(|(&p, &t)| dist(p, t)).sum::<f64>() / pred.len() as f64
}

/// Final Displacement Error: `‖l̂_{t+k} − l_{t+k}‖₂`.
///
/// # Panics
/// If the lengths differ or are zero.
pub fn fde(pred: &[P2], truth: &[P2]) -> f64 {
    assert!(!pred.is_empty() && pred.len() == truth.len(), "FDE needs equal, non-empty trajectories");
    dist(pred[pred.len() - 1], truth[truth.len() - 1])
}

/// Discrete Fréchet distance between two polylines (Eiter & Mannila 1994), by dynamic
/// programming over `c[i][j] = max(d(pᵢ, qⱼ), min(c[i−1][j], c[i−1][j−1], c[i][j−1]))`.
///
/// The evaluation passes the waypoints with the shared origin `l_t = (0, 0)` prepended
/// ([`frechet_from_origin`]), so the shape of the first step counts too.
///
/// # Panics
/// If either polyline is empty.
pub fn frechet(p: &[P2], q: &[P2]) -> f64 {
    assert!(!p.is_empty() && !q.is_empty(), "Fréchet distance needs non-empty polylines");
    let m = q.len();
    let mut prev = vec![0.0f64; m];
    let mut cur = vec![0.0f64; m];
    for (i, &pi) in p.iter().enumerate() {
        for (j, &qj) in q.iter().enumerate() {
            let d = dist(pi, qj);
            cur[j] = match (i, j) {
                (0, 0) => d,
                (0, _) => cur[j - 1].max(d),
                (_, 0) => prev[0].max(d),
                _ => prev[j].min(prev[j - 1]).min(cur[j - 1]).max(d),
            };
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[m - 1]
}

/// [`frechet`] of the two trajectories with the origin `l_t = (0, 0)` prepended to both.
pub fn frechet_from_origin(pred: &[P2], truth: &[P2]) -> f64 {
    let with_origin = |t: &[P2]| std::iter::once([0.0, 0.0]).chain(t.iter().copied()).collect::<Vec<_>>();
    frechet(&with_origin(pred), &with_origin(truth))
}

/// Cosine similarity of predicted and true displacement vectors, averaged over the `k` steps:
/// `(1/k) Σᵢ cos∠(l̂_{t+i} − l̂_{t+i−1}, l_{t+i} − l_{t+i−1})` with `l̂_t = l_t = (0, 0)`.
///
/// A zero-length vector has no direction: a step where both are zero counts 1 (both agree
/// on standing still), one where only one is zero counts 0.
///
/// # Panics
/// If the lengths differ or are zero.
pub fn cos_sim(pred: &[P2], truth: &[P2]) -> f64 {
    assert!(!pred.is_empty() && pred.len() == truth.len(), "cosine similarity needs equal, non-empty trajectories");
    const TINY: f64 = 1e-12;
    let (mut pp, mut tp) = ([0.0, 0.0], [0.0, 0.0]);
    let mut sum = 0.0;
    for (&p, &t) in pred.iter().zip(truth) {
        let a = [p[0] - pp[0], p[1] - pp[1]];
        let b = [t[0] - tp[0], t[1] - tp[1]];
        let (na, nb) = (dist(a, [0.0, 0.0]), dist(b, [0.0, 0.0]));
        sum += match (na > TINY, nb > TINY) {
            (true, true) => (a[0] * b[0] + a[1] * b[1]) / (na * nb),
            (false, false) => 1.0,
            _ => 0.0,
        };
        pp = p;
        tp = t;
    }
    sum / pred.len() as f64
}

/// Mean ADE per scenario (Table 3) over `(scenario, prediction, truth)` samples; scenarios with
/// no sample are absent.
pub fn ade_by_scenario<'a>(samples: impl IntoIterator<Item = (Scenario, &'a [P2], &'a [P2])>) -> BTreeMap<String, f64> {
    let mut acc: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for (s, p, t) in samples {
        let e = acc.entry(s.name().to_string()).or_default();
        e.0 += ade(p, t);
        e.1 += 1;
    }
    acc.into_iter().map(|(k, (sum, n))| (k, sum / n as f64)).collect()
}

/// Gaze MAE in two units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeMae {
    /// Mean L1 distance in pixels of the recording's camera.
    pub px: f64,
    /// Mean L1 distance in normalised image coordinates (`[0, 1]²`).
    pub norm: f64,
}

/// Gaze prediction MAE: the mean L1 distance `|x̂ − x| + |ŷ − y|` between predicted and recorded
/// gaze, both given normalised to `[0, 1]²` (as `ĝ_t`); pixels use the recording camera's
/// `width × height` (x scaled by width, y by height — Neon's scene camera is 1600×1200).
/// L1 *distance* (the sum over the two axes), not the per-axis mean, which would be half as
/// large.
///
/// # Panics
/// If the lengths differ or are zero.
pub fn gaze_mae(pred: &[P2], truth: &[P2], width: f64, height: f64) -> GazeMae {
    assert!(!pred.is_empty() && pred.len() == truth.len(), "gaze MAE needs equal, non-empty inputs");
    let n = pred.len() as f64;
    let (mut px, mut norm) = (0.0, 0.0);
    for (&p, &t) in pred.iter().zip(truth) {
        let (dx, dy) = ((p[0] - t[0]).abs(), (p[1] - t[1]).abs());
        norm += dx + dy;
        px += dx * width + dy * height;
    }
    GazeMae { px: px / n, norm: norm / n }
}

/// Micro-averaged saliency F1 (Table 4): per frame, the predicted salient ids (from predicted
/// gaze) against those from recorded gaze; true positives, false positives and false negatives
/// are summed over all frames before `F1 = 2TP / (2TP + FP + FN)`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SaliencyF1 {
    /// Ids salient in both.
    pub tp: u64,
    /// Ids salient only in the prediction.
    pub fp: u64,
    /// Ids salient only from recorded gaze.
    pub fn_: u64,
}

impl SaliencyF1 {
    /// Adds one frame.
    pub fn add(&mut self, predicted: &BTreeSet<u32>, recorded: &BTreeSet<u32>) {
        let tp = predicted.intersection(recorded).count() as u64;
        self.tp += tp;
        self.fp += predicted.len() as u64 - tp;
        self.fn_ += recorded.len() as u64 - tp;
    }

    /// `2TP / (2TP + FP + FN)`; 1.0 when no frame had any salient id on either side (nothing to
    /// get wrong), so the value is always finite.
    pub fn f1(&self) -> f64 {
        let d = 2 * self.tp + self.fp + self.fn_;
        if d == 0 { 1.0 } else { 2.0 * self.tp as f64 / d as f64 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }

    #[test]
    fn ade_fde_hand_computed() {
        // Errors per step: 1 (3-4-5 scaled by 1/5) and 5 → ADE 3, FDE 5.
        let pred = [[0.6, 0.8], [3.0, 4.0]];
        let truth = [[0.0, 0.0], [0.0, 0.0]];
        close(ade(&pred, &truth), 3.0);
        close(fde(&pred, &truth), 5.0);
        close(ade(&truth, &truth), 0.0);
    }

    #[test]
    fn frechet_hand_computed() {
        // Two parallel segments 1 apart: distance 1.
        close(frechet(&[[0.0, 0.0], [1.0, 0.0]], &[[0.0, 1.0], [1.0, 1.0]]), 1.0);
        // One point against a polyline: the farthest vertex.
        close(frechet(&[[0.0, 0.0]], &[[1.0, 0.0], [0.0, 3.0]]), 3.0);
        // The classic case where Fréchet > Hausdorff: p goes right, q goes right then back.
        // p = (0,0),(2,0); q = (0,0),(2,0),(0,0): q's last point must pair with p's last → 2.
        close(frechet(&[[0.0, 0.0], [2.0, 0.0]], &[[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]]), 2.0);
        // Monotone coupling: p = 0,1,2 on x; q = 0,2 on x → (1,0) pairs with 0 or 2: 1.
        close(frechet(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], &[[0.0, 0.0], [2.0, 0.0]]), 1.0);
        // From the origin: identical trajectories → 0.
        close(frechet_from_origin(&[[1.0, 1.0], [2.0, 2.0]], &[[1.0, 1.0], [2.0, 2.0]]), 0.0);
    }

    #[test]
    fn cos_sim_hand_computed() {
        // Steps: pred (1,0) then (0,1); truth (1,0) then (1,0) → cos 1 and 0 → 0.5.
        close(cos_sim(&[[1.0, 0.0], [1.0, 1.0]], &[[2.0, 0.0], [3.0, 0.0]]), 0.5);
        // Opposite directions → −1; 45° → √2/2.
        close(cos_sim(&[[-1.0, 0.0]], &[[1.0, 0.0]]), -1.0);
        close(cos_sim(&[[1.0, 1.0]], &[[0.0, 5.0]]), std::f64::consts::FRAC_1_SQRT_2);
        // Standing still: both zero → 1, one zero → 0.
        close(cos_sim(&[[0.0, 0.0]], &[[0.0, 0.0]]), 1.0);
        close(cos_sim(&[[0.0, 0.0]], &[[1.0, 0.0]]), 0.0);
    }

    #[test]
    fn ade_per_scenario() {
        let (a, b, z) = ([[1.0, 0.0]], [[3.0, 0.0]], [[0.0, 0.0]]);
        let m = ade_by_scenario([
            (Scenario::Following, &a[..], &z[..]),
            (Scenario::Following, &b[..], &z[..]),
            (Scenario::Crossing, &b[..], &z[..]),
        ]);
        close(m["following"], 2.0);
        close(m["crossing"], 3.0);
        assert!(!m.contains_key("overtaking"));
    }

    #[test]
    fn gaze_mae_hand_computed() {
        // |0.1| + |0.05| → 0.15 normalised, 0.1·1600 + 0.05·1200 = 220 px; second sample exact.
        let m = gaze_mae(&[[0.6, 0.45], [0.5, 0.5]], &[[0.5, 0.5], [0.5, 0.5]], 1600.0, 1200.0);
        close(m.norm, 0.075);
        close(m.px, 110.0);
    }

    #[test]
    fn saliency_f1_micro() {
        let s = |v: &[u32]| v.iter().copied().collect::<BTreeSet<u32>>();
        let mut f = SaliencyF1::default();
        assert_eq!(f.f1(), 1.0);
        f.add(&s(&[1, 2]), &s(&[2, 3])); // tp 1, fp 1, fn 1
        f.add(&s(&[4]), &s(&[4])); // tp 1
        f.add(&s(&[]), &s(&[5])); // fn 1
        assert_eq!(f, SaliencyF1 { tp: 2, fp: 1, fn_: 2 });
        close(f.f1(), 4.0 / 7.0);
    }
}
