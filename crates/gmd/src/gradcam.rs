//! Grad-CAM (Selvaraju et al. 2017) on PilotNet's conv2 activation, the paper's Fig. 7 ("the
//! features after the second convolutional layer"), with a numeric companion: the share of the
//! map's mass on pedestrians.
//!
//! For a regression output the class score is the steering itself; its sign says left or
//! right, not evidence, so the score back-propagated is |s| (i.e. sign(s)·s). Channel weight
//! α_c = spatial mean of ∂|s|/∂A_c; CAM = ReLU(Σ_c α_c A_c).

use burn::tensor::{Device, Tensor};

use crate::policy::BranchedPilot;
use crate::set::{Normalisation, TupleSet};
use crate::variant::Variant;
use gazenav_models::gmd::DropoutPass;

/// Grad-CAM of activations `a` `[B, C, h, w]` (on an autodiff device) for the scalar scores
/// `head(a)` `[B, 1]`: `[B, h, w]`, non-negative, on the inner (non-autodiff) device.
pub fn grad_cam(a: Tensor<4>, head: impl Fn(Tensor<4>) -> Tensor<2>) -> Tensor<3> {
    let [b, c, h, w] = a.dims();
    let a = a.detach().require_grad();
    let s = head(a.clone());
    let score = (s.clone() * s.sign()).sum();
    let grads = score.backward();
    let g = a
        .grad(&grads)
        .expect("the activation takes part in the score");
    let inner_a = a.inner();
    let alpha = g.reshape([b, c, h * w]).mean_dim(2).reshape([b, c, 1, 1]);
    let cam = (inner_a * alpha.expand([b, c, h, w]))
        .sum_dim(1)
        .reshape([b, h, w]);
    burn::tensor::activation::relu(cam)
}

/// Grad-CAM maps (conv2 resolution, 14×47) of a policy on tuples `idx`, each tuple through its
/// branch, test-time dropout (KP scaling). `model` lives on the autodiff `device`.
pub fn policy_cams(
    model: &BranchedPilot,
    variant: &Variant,
    set: &TupleSet,
    idx: &[usize],
    norm: &Normalisation,
    device: &Device,
) -> Vec<Vec<f32>> {
    let mut out = Vec::with_capacity(idx.len());
    for &i in idx {
        let net = model.branch(set.meta[i].mode);
        let (x, keep) = variant.inputs(set, &[i], norm, device);
        let a2 = net.forward_pass(x, &keep, DropoutPass::Expectation).conv2;
        let cam = grad_cam(a2, |a| net.head_from_conv2(a));
        out.push(cam.into_data().try_to_vec::<f32>().expect("f32"));
    }
    out
}

/// Share of a CAM's mass (`h × w`) that falls on `mask` (a crop-resolution mask, `mh × mw`,
/// sampled at each CAM cell's centre). None for an all-zero CAM.
pub fn mass_on(
    cam: &[f32],
    h: usize,
    w: usize,
    mask: &[bool],
    mh: usize,
    mw: usize,
) -> Option<f64> {
    let total: f64 = cam.iter().map(|&v| v as f64).sum();
    if total <= 0.0 {
        return None;
    }
    let mut on = 0.0;
    for y in 0..h {
        for x in 0..w {
            let my = (((y as f64 + 0.5) * mh as f64 / h as f64) as usize).min(mh - 1);
            let mx = (((x as f64 + 0.5) * mw as f64 / w as f64) as usize).min(mw - 1);
            if mask[my * mw + mx] {
                on += cam[y * w + x] as f64;
            }
        }
    }
    Some(on / total)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Channel 0 is active only in the left half, channel 1 only in the right; the score reads
    /// channel 0 alone: the CAM is the left half.
    #[test]
    fn the_cam_of_a_score_that_reads_one_region_peaks_there() {
        let dev = Device::flex().autodiff();
        let (h, w) = (4, 6);
        let mut v = vec![0f32; 2 * h * w];
        for y in 0..h {
            for x in 0..w {
                if x < w / 2 {
                    v[y * w + x] = 1.0;
                } else {
                    v[h * w + y * w + x] = 1.0;
                }
            }
        }
        let a = Tensor::<1>::from_floats(v.as_slice(), &dev).reshape([1, 2, h, w]);
        // A negative score: |s| makes the evidence positive all the same.
        let head = |a: Tensor<4>| {
            a.slice([0..1, 0..1, 0..h, 0..w])
                .sum()
                .mul_scalar(-0.5)
                .reshape([1, 1])
        };
        let cam = grad_cam(a, head).into_data().try_to_vec::<f32>().unwrap();
        for y in 0..h {
            for x in 0..w {
                let c = cam[y * w + x];
                if x < w / 2 {
                    assert!((c - 0.5).abs() < 1e-6, "left {c}"); // α₀ = ∂|s|/∂A₀ = 0.5, A₀ = 1
                } else {
                    assert_eq!(c, 0.0);
                }
            }
        }
        let left: Vec<bool> = (0..h * w).map(|k| k % w < w / 2).collect();
        assert!((mass_on(&cam, h, w, &left, h, w).unwrap() - 1.0).abs() < 1e-9);
    }
}
