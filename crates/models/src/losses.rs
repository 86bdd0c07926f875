//! The paper's two losses (Yu, Lyu et al., AAAI-26, "Gaze Predictor" and "Motion Planner").
//!
//! - Gaze Predictor: `L = (1−α)·‖ĝ_t − g_t‖₂ + α·KL(A_act ‖ A_gaze)`;
//! - Motion Planner: `L = (1−β)·MSE(l̂, l) + β·KL(A_gaze ‖ A_act)`;
//! - and the CGL baseline's target ([`pooled_gaze_target`]).
//!
//! The first KL argument is the target, taken from the other (frozen) module and detached by the
//! caller. When α (β) is 0 the KL term is not computed at all, so no partner is needed.

use crate::attention::{kl_divergence, KL_EPS};
use burn::tensor::Tensor;

/// Keeps `√·` differentiable at a perfect prediction (d√x/dx = ∞ at 0 would give NaN).
const L2_EPS: f64 = 1e-12;

/// A loss and its parts (for the progress bar and logs).
#[derive(Debug, Clone)]
pub struct LossParts {
    /// The total loss `[1]`, to back-propagate.
    pub total: Tensor<1>,
    /// The task term (L2 distance or MSE) `[1]`.
    pub task: Tensor<1>,
    /// The attention-alignment KL term `[1]`, when its weight is non-zero.
    pub kl: Option<Tensor<1>>,
}

/// Gaze Predictor loss. `g_hat, g: [B, 2]` in `[0, 1]²`; `valid: [B]` is 1 where the recorded
/// gaze `g_t` exists (blinks give 0 and are left out of the mean); `a_act` (target, detached) and
/// `a_gaze`: `[B, h·w]`, needed only when `alpha > 0`.
pub fn gaze_loss(
    g_hat: Tensor<2>,
    g: Tensor<2>,
    valid: Tensor<1>,
    attn: Option<(Tensor<2>, Tensor<2>)>,
    alpha: f64,
) -> LossParts {
    let dist = (g_hat - g)
        .powi_scalar(2)
        .sum_dim(1)
        .add_scalar(L2_EPS)
        .sqrt()
        .flatten::<1>(0, 1);
    let n = valid.clone().sum().clamp_min(1.0);
    let task = (dist * valid).sum() / n;
    combine(task, attn, alpha)
}

/// Motion Planner loss. `pred, truth: [B, k, 2]` waypoints (m); `a_gaze` (target, detached) and
/// `a_act`: `[B, h·w]`, needed only when `beta > 0`. MSE is the mean over all `2k·B` values, as
/// PyTorch's `F.mse_loss`.
pub fn planner_loss(
    pred: Tensor<3>,
    truth: Tensor<3>,
    attn: Option<(Tensor<2>, Tensor<2>)>,
    beta: f64,
) -> LossParts {
    let task = (pred - truth).powi_scalar(2).mean();
    combine(task, attn, beta)
}

/// CGL's target (Saran et al. 2021, coverage-based gaze loss): the recorded-gaze heatmap of
/// the current frame `[B, 1, H, W]` **sum-pooled** to the model's attention grid `[h, w]` and
/// normalised to sum 1 per row → `[B, h·w]`, row-major as the attention. A row whose map is all
/// zero (no gaze: a blink) stays zero, and `KL(0 ‖ A) = 0`: it adds nothing to the loss.
///
/// CGL itself is `(1−w)·MSE + w·KL(G ‖ A)` — [`planner_loss`] with `(G, A)` as its pair and
/// `w` as its weight. The direction `KL(G ‖ A)` is what makes it a *coverage* loss: attention
/// missing where gaze is costs `G·ln(G/A)`, attention where there is no gaze costs nothing.
/// The authors' code instead compares `softmax(pool(G))` (nearly uniform, since `G ≤ 1`) with
/// `softmax` of attention column sums (docs/models.md).
pub fn pooled_gaze_target(gaze_map: Tensor<4>, grid: [usize; 2]) -> Tensor<2> {
    let b = gaze_map.dims()[0];
    let g = crate::tokens::grid_pool(gaze_map, grid, false).reshape([b, grid[0] * grid[1]]);
    let s = g.clone().sum_dim(1).clamp_min(1e-12);
    g / s
}

/// SalientMaskPred's loss: binary cross-entropy with logits and a positive-class weight (the
/// authors' `BCEWithLogitsLoss(pos_weight = 3)`), averaged over the persons:
/// `−mean[w·y·ln σ(z) + (1 − y)·ln(1 − σ(z))]`, computed as `w·y·softplus(−z) + (1−y)·softplus(z)`
/// (stable for large |z|). `logits, labels: [P]`, labels 0/1.
pub fn salient_loss(logits: Tensor<1>, labels: Tensor<1>, pos_weight: f64) -> LossParts {
    let softplus = |x: Tensor<1>| {
        // softplus(x) = max(x, 0) + ln(1 + e^(−|x|)).
        x.clone().clamp_min(0.0) + x.abs().neg().exp().add_scalar(1.0).log()
    };
    let pos = softplus(logits.clone().neg()) * labels.clone().mul_scalar(pos_weight);
    let neg = softplus(logits) * labels.neg().add_scalar(1.0);
    let task = (pos + neg).mean();
    LossParts {
        total: task.clone(),
        task,
        kl: None,
    }
}

/// `(1−w)·task + w·KL(target ‖ map)`.
fn combine(task: Tensor<1>, attn: Option<(Tensor<2>, Tensor<2>)>, w: f64) -> LossParts {
    match attn {
        Some((target, map)) if w > 0.0 => {
            let kl = kl_divergence(target, map, KL_EPS);
            LossParts {
                total: task.clone().mul_scalar(1.0 - w) + kl.clone().mul_scalar(w),
                task,
                kl: Some(kl),
            }
        }
        _ => LossParts {
            total: task.clone().mul_scalar(1.0 - w),
            task,
            kl: None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    fn v(t: Tensor<1>) -> f32 {
        t.into_data().try_to_vec::<f32>().unwrap()[0]
    }

    /// Distances 0.5 (3-4-5 scaled) and 0 (masked out by `valid = 0`): mean over valid = 0.5;
    /// α = 0.25 with KL([½,½] ‖ [¼,¾]) = 0.143841: 0.75·0.5 + 0.25·0.143841 = 0.410960.
    #[test]
    fn gaze_loss_by_hand() {
        let dev = Device::flex();
        let g_hat = Tensor::<2>::from_floats([[0.3, 0.4], [0.9, 0.9]], &dev);
        let g = Tensor::<2>::from_floats([[0.0, 0.0], [0.1, 0.1]], &dev);
        let valid = Tensor::<1>::from_floats([1.0, 0.0], &dev);
        let l = gaze_loss(g_hat.clone(), g.clone(), valid.clone(), None, 0.0);
        assert!((v(l.total) - 0.5).abs() < 1e-6);
        let p = Tensor::<2>::from_floats([[0.5, 0.5], [0.5, 0.5]], &dev);
        let q = Tensor::<2>::from_floats([[0.25, 0.75], [0.25, 0.75]], &dev);
        let got = v(gaze_loss(g_hat, g, valid, Some((p, q)), 0.25).total);
        assert!((got - 0.410960).abs() < 1e-5, "{got}");
    }

    /// Errors (1, 0, 0, 2) → MSE 5/4; β = 0.5 with KL = ln 2: 0.625 + 0.346574.
    #[test]
    fn planner_loss_by_hand() {
        let dev = Device::flex();
        let pred = Tensor::<3>::from_floats([[[1.0, 0.0], [0.0, 2.0]]], &dev);
        let truth = Tensor::<3>::zeros([1, 2, 2], &dev);
        assert!(
            (v(planner_loss(pred.clone(), truth.clone(), None, 0.0).total) - 1.25).abs() < 1e-6
        );
        let p = Tensor::<2>::from_floats([[1.0, 0.0]], &dev);
        let q = Tensor::<2>::from_floats([[0.5, 0.5]], &dev);
        let l = planner_loss(pred, truth, Some((p, q)), 0.5);
        assert!((v(l.total) - (0.625 + 0.5 * std::f32::consts::LN_2)).abs() < 1e-5);
    }

    /// A perfect gaze prediction has a finite gradient (the ε under the square root).
    #[test]
    fn gaze_loss_gradient_finite_at_zero_error() {
        let dev = Device::flex().autodiff();
        let g_hat = Tensor::<2>::from_floats([[0.5, 0.5]], &dev).require_grad();
        let g = Tensor::<2>::from_floats([[0.5, 0.5]], &dev);
        let l = gaze_loss(g_hat.clone(), g, Tensor::<1>::ones([1], &dev), None, 0.0);
        let grads = l.total.backward();
        let gr = g_hat
            .grad(&grads)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert!(gr.iter().all(|x| x.is_finite()), "{gr:?}");
    }

    /// CGL is zero when the attention equals the pooled gaze map, positive otherwise, and the
    /// pooling sums each cell: a 4×4 map with mass in its top-left 2×2 block pools to [1, 0, 0, 0].
    #[test]
    fn cgl_is_zero_when_attention_equals_the_gaze_map() {
        let dev = Device::flex();
        let mut m = vec![0f32; 16];
        m[0] = 0.5;
        m[1] = 0.25;
        m[4] = 0.25;
        let map = Tensor::<4>::from_data(burn::tensor::TensorData::new(m, [1, 1, 4, 4]), &dev);
        let g = pooled_gaze_target(map, [2, 2]);
        let gv = g.clone().into_data().try_to_vec::<f32>().unwrap();
        assert!((gv[0] - 1.0).abs() < 1e-6 && gv[1..].iter().all(|x| x.abs() < 1e-6));
        let pred = Tensor::<3>::zeros([1, 2, 2], &dev);
        let truth = Tensor::<3>::zeros([1, 2, 2], &dev);
        let same = planner_loss(
            pred.clone(),
            truth.clone(),
            Some((g.clone(), g.clone())),
            0.5,
        );
        assert!(v(same.kl.unwrap()).abs() < 1e-6);
        let other = Tensor::<2>::from_floats([[0.25, 0.25, 0.25, 0.25]], &dev);
        let diff = planner_loss(pred, truth, Some((g, other)), 0.5);
        // KL([1,0,0,0] ‖ uniform) = ln 4, weighted by 0.5.
        assert!((v(diff.total) - 0.5 * 4f32.ln()).abs() < 1e-4);
        // No gaze (an all-zero map) adds nothing.
        let none = pooled_gaze_target(Tensor::<4>::zeros([1, 1, 4, 4], &dev), [2, 2]);
        let l = planner_loss(
            Tensor::<3>::zeros([1, 2, 2], &dev),
            Tensor::<3>::zeros([1, 2, 2], &dev),
            Some((none, Tensor::<2>::from_floats([[0.7, 0.1, 0.1, 0.1]], &dev))),
            0.5,
        );
        assert!(v(l.kl.unwrap()).abs() < 1e-6);
    }

    /// BCE with pos_weight by hand: z = 0 gives ln 2 per term; a positive weighs 3×.
    #[test]
    fn salient_loss_by_hand() {
        let dev = Device::flex();
        let l = salient_loss(
            Tensor::<1>::from_floats([0.0, 0.0], &dev),
            Tensor::<1>::from_floats([1.0, 0.0], &dev),
            3.0,
        );
        assert!((v(l.total) - 2.0 * std::f32::consts::LN_2).abs() < 1e-6);
        // z = 2 for a negative: softplus(2) = 2.126928.
        let l = salient_loss(
            Tensor::<1>::from_floats([2.0], &dev),
            Tensor::<1>::from_floats([0.0], &dev),
            3.0,
        );
        assert!((v(l.total) - 2.126928).abs() < 1e-5);
    }
}
