//! The paper's evaluation metrics ("Metrics" in the Experiments section of Yu, Lyu et al., AAAI-26).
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
    assert!(
        !pred.is_empty() && pred.len() == truth.len(),
        "ADE needs equal, non-empty trajectories"
    );
    pred.iter()
        .zip(truth)
        .map(|(&p, &t)| dist(p, t))
        .sum::<f64>()
        / pred.len() as f64
}

/// Final Displacement Error: `‖l̂_{t+k} − l_{t+k}‖₂`.
///
/// # Panics
/// If the lengths differ or are zero.
pub fn fde(pred: &[P2], truth: &[P2]) -> f64 {
    assert!(
        !pred.is_empty() && pred.len() == truth.len(),
        "FDE needs equal, non-empty trajectories"
    );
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
    assert!(
        !p.is_empty() && !q.is_empty(),
        "Fréchet distance needs non-empty polylines"
    );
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
    let with_origin = |t: &[P2]| {
        std::iter::once([0.0, 0.0])
            .chain(t.iter().copied())
            .collect::<Vec<_>>()
    };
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
    assert!(
        !pred.is_empty() && pred.len() == truth.len(),
        "cosine similarity needs equal, non-empty trajectories"
    );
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
pub fn ade_by_scenario<'a>(
    samples: impl IntoIterator<Item = (Scenario, &'a [P2], &'a [P2])>,
) -> BTreeMap<String, f64> {
    let mut acc: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for (s, p, t) in samples {
        let e = acc.entry(s.name().to_string()).or_default();
        e.0 += ade(p, t);
        e.1 += 1;
    }
    acc.into_iter()
        .map(|(k, (sum, n))| (k, sum / n as f64))
        .collect()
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
    assert!(
        !pred.is_empty() && pred.len() == truth.len(),
        "gaze MAE needs equal, non-empty inputs"
    );
    let n = pred.len() as f64;
    let (mut px, mut norm) = (0.0, 0.0);
    for (&p, &t) in pred.iter().zip(truth) {
        let (dx, dy) = ((p[0] - t[0]).abs(), (p[1] - t[1]).abs());
        norm += dx + dy;
        px += dx * width + dy * height;
    }
    GazeMae {
        px: px / n,
        norm: norm / n,
    }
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
        if d == 0 {
            1.0
        } else {
            2.0 * self.tp as f64 / d as f64
        }
    }
}

/// The authors' code's metric definitions (Polluxiaga/CRUEL `training_utils.py`,
/// `evaluate_salient_ids.py`; `../shared/designs/gaze2nav-authors-code.md` §4), so a number can
/// be set beside the paper's tables. Each differs from gazenav's own metric of the same name.
pub mod paper {
    use super::{dist, frechet, P2};
    use std::collections::BTreeSet;

    /// The paper's "ADE": `F.mse_loss` over the k waypoints' 2 coordinates — the mean squared
    /// coordinate error, m² (not a displacement: with k = 2 it can fall below FDE/2).
    pub fn ade_mse(pred: &[P2], truth: &[P2]) -> f64 {
        assert!(
            !pred.is_empty() && pred.len() == truth.len(),
            "MSE needs equal, non-empty trajectories"
        );
        pred.iter()
            .zip(truth)
            .map(|(p, t)| (p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2))
            .sum::<f64>()
            / (2 * pred.len()) as f64
    }

    /// Fréchet distance on the k waypoints alone, without the origin (with k = 2 it is
    /// `max(e₁, e₂)`).
    pub fn frechet_no_origin(pred: &[P2], truth: &[P2]) -> f64 {
        frechet(pred, truth)
    }

    /// Cosine similarity of the **cumulative** position vectors (from the origin), averaged over
    /// the k waypoints (`F.cosine_similarity(pred, label, dim=-1)`: PyTorch's ε = 1e-8 clamps
    /// each norm, so a zero vector gives 0).
    pub fn cos_sim_cumulative(pred: &[P2], truth: &[P2]) -> f64 {
        assert!(
            !pred.is_empty() && pred.len() == truth.len(),
            "cosine similarity needs equal, non-empty trajectories"
        );
        const EPS: f64 = 1e-8;
        pred.iter()
            .zip(truth)
            .map(|(&p, &t)| {
                let (np, nt) = (dist(p, [0.0, 0.0]).max(EPS), dist(t, [0.0, 0.0]).max(EPS));
                (p[0] * t[0] + p[1] * t[1]) / (np * nt)
            })
            .sum::<f64>()
            / pred.len() as f64
    }

    /// The authors' model input, px (W, H): gaze MAE is measured at this size.
    pub const GAZE_FRAME: (f64, f64) = (160.0, 128.0);

    /// Gaze MAE as `F.l1_loss` on pixel coordinates at 160×128: the **per-axis mean**
    /// `(|dx| + |dy|) / 2`, from normalised points.
    pub fn gaze_mae_px(pred: &[P2], truth: &[P2]) -> f64 {
        assert!(
            !pred.is_empty() && pred.len() == truth.len(),
            "gaze MAE needs equal, non-empty inputs"
        );
        let (w, h) = GAZE_FRAME;
        pred.iter()
            .zip(truth)
            .map(|(p, t)| ((p[0] - t[0]).abs() * w + (p[1] - t[1]).abs() * h) / 2.0)
            .sum::<f64>()
            / pred.len() as f64
    }

    /// The authors' set-level saliency F1 (`evaluate_salient_ids.py::compare_and_evaluate`): per
    /// trajectory, the set of ids **ever** salient in the prediction and in the reference; then
    /// the union of those integer ids **across trajectories** (ids of different trajectories
    /// collide, as the authors' per-trajectory tracker restarts them), and one F1 of the two
    /// unions. Much more lenient than a per-frame F1.
    #[derive(Debug, Clone, Default, PartialEq, Eq)]
    pub struct SetF1 {
        predicted: BTreeSet<u32>,
        reference: BTreeSet<u32>,
    }

    impl SetF1 {
        /// Adds one trajectory's ever-salient sets.
        pub fn add_trajectory(&mut self, predicted: &BTreeSet<u32>, reference: &BTreeSet<u32>) {
            self.predicted.extend(predicted);
            self.reference.extend(reference);
        }

        /// `2|P ∩ R| / (|P| + |R|)`; 1.0 when both are empty.
        pub fn f1(&self) -> f64 {
            let d = self.predicted.len() + self.reference.len();
            if d == 0 {
                1.0
            } else {
                2.0 * self.predicted.intersection(&self.reference).count() as f64 / d as f64
            }
        }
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
        close(
            frechet(&[[0.0, 0.0], [1.0, 0.0]], &[[0.0, 1.0], [1.0, 1.0]]),
            1.0,
        );
        // One point against a polyline: the farthest vertex.
        close(frechet(&[[0.0, 0.0]], &[[1.0, 0.0], [0.0, 3.0]]), 3.0);
        // The classic case where Fréchet > Hausdorff: p goes right, q goes right then back.
        // p = (0,0),(2,0); q = (0,0),(2,0),(0,0): q's last point must pair with p's last → 2.
        close(
            frechet(
                &[[0.0, 0.0], [2.0, 0.0]],
                &[[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]],
            ),
            2.0,
        );
        // Monotone coupling: p = 0,1,2 on x; q = 0,2 on x → (1,0) pairs with 0 or 2: 1.
        close(
            frechet(
                &[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
                &[[0.0, 0.0], [2.0, 0.0]],
            ),
            1.0,
        );
        // From the origin: identical trajectories → 0.
        close(
            frechet_from_origin(&[[1.0, 1.0], [2.0, 2.0]], &[[1.0, 1.0], [2.0, 2.0]]),
            0.0,
        );
    }

    #[test]
    fn cos_sim_hand_computed() {
        // Steps: pred (1,0) then (0,1); truth (1,0) then (1,0) → cos 1 and 0 → 0.5.
        close(
            cos_sim(&[[1.0, 0.0], [1.0, 1.0]], &[[2.0, 0.0], [3.0, 0.0]]),
            0.5,
        );
        // Opposite directions → −1; 45° → √2/2.
        close(cos_sim(&[[-1.0, 0.0]], &[[1.0, 0.0]]), -1.0);
        close(
            cos_sim(&[[1.0, 1.0]], &[[0.0, 5.0]]),
            std::f64::consts::FRAC_1_SQRT_2,
        );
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
        let m = gaze_mae(
            &[[0.6, 0.45], [0.5, 0.5]],
            &[[0.5, 0.5], [0.5, 0.5]],
            1600.0,
            1200.0,
        );
        close(m.norm, 0.075);
        close(m.px, 110.0);
    }

    #[test]
    fn paper_units_hand_computed() {
        use super::paper::*;
        // Errors (0.6, 0.8) and (3, 4): squared coordinates 0.36 + 0.64 + 9 + 16 = 26 over 4 → 6.5.
        let pred = [[0.6, 0.8], [3.0, 4.0]];
        let truth = [[0.0, 0.0], [0.0, 0.0]];
        close(ade_mse(&pred, &truth), 6.5);
        // Without the origin, two 2-point curves: max(e₁, e₂) = 5; with it 5 as well here, but
        // a first-step error larger than the rest shows the difference:
        close(frechet_no_origin(&pred, &truth), 5.0);
        let (p, t) = ([[1.0, 0.0], [2.0, 0.0]], [[1.0, 1.0], [2.0, 0.0]]);
        close(frechet_no_origin(&p, &t), 1.0);
        // Cumulative vectors (1,0)·(1,1) → √½; (2,0)·(2,0) → 1; step cosine differs (second
        // steps (1,0) vs (1,−1) → √½ too, first √½): cumulative 0.8536, steps 0.7071.
        close(
            cos_sim_cumulative(&p, &t),
            (std::f64::consts::FRAC_1_SQRT_2 + 1.0) / 2.0,
        );
        close(cos_sim(&p, &t), std::f64::consts::FRAC_1_SQRT_2);
        // Gaze: dx 0.1 of 160 = 16 px, dy 0.05 of 128 = 6.4 px → (16 + 6.4)/2 = 11.2.
        close(gaze_mae_px(&[[0.6, 0.45]], &[[0.5, 0.5]]), 11.2);
        // Set F1: trajectory A predicted {1,2} vs reference {2}; B predicted {3} vs {1}. Unions
        // P = {1,2,3}, R = {1,2} → 2·2/5 (id 1 of B "matches" A's: the authors' collision).
        let s = |v: &[u32]| v.iter().copied().collect::<BTreeSet<u32>>();
        let mut f = SetF1::default();
        assert_eq!(f.f1(), 1.0);
        f.add_trajectory(&s(&[1, 2]), &s(&[2]));
        f.add_trajectory(&s(&[3]), &s(&[1]));
        close(f.f1(), 0.8);
    }

    #[test]
    fn saliency_f1_micro() {
        let s = |v: &[u32]| v.iter().copied().collect::<BTreeSet<u32>>();
        let mut f = SaliencyF1::default();
        assert_eq!(f.f1(), 1.0);
        f.add(&s(&[1, 2]), &s(&[2, 3])); // tp 1, fp 1, fn 1
        f.add(&s(&[4]), &s(&[4])); // tp 1
        f.add(&s(&[]), &s(&[5])); // fn 1
        assert_eq!(
            f,
            SaliencyF1 {
                tp: 2,
                fp: 1,
                fn_: 2
            }
        );
        close(f.f1(), 4.0 / 7.0);
    }
}
