//! Gaze-modulated dropout (Liu, Chen, Liu & Shi, TNNLS 2020, Eq. 1): the keep probability of
//! every activation of a feature map follows where the person looked.
//!
//! KP = (1 − dp) + dp · (G − G_min) / (1 − G_min), with G the gaze map scaled to [G_min, 1] and
//! dp the largest drop probability: KP = 1 at the gaze peak and 1 − dp where nobody looked.
//! Uniform dropout is KP ≡ 1 − dp. The paper uses **standard** (not inverted) dropout: in
//! training a Bernoulli(KP) mask multiplies the features with no 1/KP rescaling, and at test time
//! the features are multiplied by KP (the expectation of the mask, following Srivastava et al.
//! 2014). Inverted dropout (mask / KP in training, identity at test) is kept as the paper's
//! ablation (§IV-C: "≈ 3° vs up to 6°").

use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Distribution, Tensor};

/// Below this spread (max − min) a gaze map is flat: it carries no location.
pub const FLAT_MAP_EPS: f64 = 1e-6;

/// What modulates a layer's dropout.
// One value per forward pass, never stored in bulk: boxing the map would only add an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Keep {
    /// No dropout: every activation kept.
    All,
    /// Uniform dropout with drop probability `dp` (KP ≡ 1 − dp).
    Uniform(f64),
    /// A keep-probability map `[B, 1, H, W]` at input resolution (from [`kp_from_map`]), scaled
    /// to each feature map's size.
    Map(Tensor<4>),
}

/// How dropout acts in a forward pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropoutPass {
    /// Draw a Bernoulli(KP) mask per activation (training, and MC-dropout passes).
    Sample,
    /// Use the mask's expectation (test time).
    Expectation,
}

/// Standard (the paper's) or inverted dropout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DropoutScaling {
    /// Training: `x · mask`; test: `x · KP`.
    #[default]
    Standard,
    /// Training: `x · mask / KP`; test: `x` (the common implementation, the paper's ablation).
    Inverted,
}

/// Eq. (1): the keep probability of a gaze map `g` `[B, 1, H, W]` (any non-negative scale;
/// each sample is min–max normalised, which is the paper's (G − G_min)/(1 − G_min) after scaling
/// G to [G_min, 1]). KP ∈ [1 − dp, 1], 1 at each sample's peak, 1 − dp at its minimum. A flat
/// sample (spread < [`FLAT_MAP_EPS`]) carries no location and becomes uniform, KP ≡ 1 − dp —
/// never KP ≡ 1, which would change the activation scale that standard dropout expects at test.
pub fn kp_from_map(g: Tensor<4>, dp: f64) -> Tensor<4> {
    let [b, c, h, w] = g.dims();
    let flat = g.reshape([b, c * h * w]);
    let min = flat.clone().min_dim(1);
    let max = flat.clone().max_dim(1);
    let spread = max - min.clone();
    // Flat samples: spread → ∞ makes Ĝ = 0 without a branch.
    let is_flat = spread.clone().lower_elem(FLAT_MAP_EPS);
    let spread = spread.mask_fill(is_flat, f64::INFINITY);
    let g_hat = (flat - min).div(spread);
    g_hat
        .mul_scalar(dp)
        .add_scalar(1.0 - dp)
        .reshape([b, c, h, w])
}

/// Scales a keep-probability map to a feature map's `[h, w]` (bilinear, half-pixel centres).
pub fn resize_kp(kp: Tensor<4>, size: [usize; 2]) -> Tensor<4> {
    let [_, _, h, w] = kp.dims();
    if [h, w] == size {
        return kp;
    }
    interpolate(
        kp,
        InterpolateOptions::new(InterpolateMode::Bilinear)
            .with_align_corners(false)
            .with_output_size(size),
    )
}

/// Applies `keep` to features `x` `[B, C, h, w]`. Masks are drawn from the device's RNG (seeded
/// per epoch by the training engine), independently per channel and location; a map KP is
/// shared by the channels.
pub fn modulate(
    x: Tensor<4>,
    keep: &Keep,
    pass: DropoutPass,
    scaling: DropoutScaling,
) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let kp = match keep {
        Keep::All => return x,
        Keep::Uniform(dp) if *dp == 0.0 => return x,
        Keep::Uniform(dp) => Tensor::<4>::full([b, 1, h, w], 1.0 - dp, &x.device()),
        Keep::Map(kp) => resize_kp(kp.clone(), [h, w]),
    }
    .expand([b, c, h, w]);
    match (pass, scaling) {
        (DropoutPass::Sample, s) => {
            let u = Tensor::<4>::random([b, c, h, w], Distribution::Uniform(0.0, 1.0), &x.device());
            let mask = u.lower(kp.clone()).float();
            match s {
                DropoutScaling::Standard => x * mask,
                DropoutScaling::Inverted => x * mask / kp,
            }
        }
        (DropoutPass::Expectation, DropoutScaling::Standard) => x * kp,
        (DropoutPass::Expectation, DropoutScaling::Inverted) => x,
    }
}

/// A single circular Gaussian at the image centre, `[1, 1, h, w]`, peak 1 (the paper's
/// centre-blob baseline, for both the dropout variant and Table I's reference map). `sigma_px`
/// is in pixels of this map.
pub fn centre_blob(h: usize, w: usize, sigma_px: f64, device: &burn::tensor::Device) -> Tensor<4> {
    let (cy, cx) = ((h as f64 - 1.0) / 2.0, (w as f64 - 1.0) / 2.0);
    let mut v = Vec::with_capacity(h * w);
    for y in 0..h {
        for x in 0..w {
            let d2 = (y as f64 - cy).powi(2) + (x as f64 - cx).powi(2);
            v.push((-d2 / (2.0 * sigma_px * sigma_px)).exp() as f32);
        }
    }
    Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, 1, h, w])
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    fn dev() -> Device {
        Device::flex()
    }

    fn vals(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn kp_by_hand_spans_one_minus_dp_to_one() {
        // G = [0.2, 0.4, 0.6, 1.0]: Ĝ = [0, 0.25, 0.5, 1]; dp 0.7: KP = 0.3 + 0.7 Ĝ.
        let g = Tensor::<1>::from_floats([0.2, 0.4, 0.6, 1.0], &dev()).reshape([1, 1, 2, 2]);
        let kp = vals(kp_from_map(g, 0.7));
        let want = [0.3, 0.475, 0.65, 1.0];
        for (k, w) in kp.iter().zip(want) {
            assert!((k - w).abs() < 1e-6, "{kp:?}");
        }
        // Any scale of G gives the same KP (Eq. 1 scales G to [G_min, 1] first).
        let g2 = Tensor::<1>::from_floats([2.0, 4.0, 6.0, 10.0], &dev()).reshape([1, 1, 2, 2]);
        for (a, b) in vals(kp_from_map(g2, 0.7)).iter().zip(&kp) {
            assert!((a - b).abs() < 1e-6);
        }
    }

    #[test]
    fn a_flat_map_is_uniform_dropout_not_no_dropout() {
        let g = Tensor::<4>::full([2, 1, 3, 4], 0.5, &dev());
        for k in vals(kp_from_map(g, 0.4)) {
            assert!((k - 0.6).abs() < 1e-6);
        }
    }

    #[test]
    fn sampled_training_masks_average_to_kp() {
        let d = dev();
        d.seed(7);
        let g = Tensor::<1>::from_floats([0.0, 0.3, 0.7, 1.0], &d).reshape([1, 1, 2, 2]);
        let kp = kp_from_map(g, 0.7);
        let n = 4000;
        let x = Tensor::<4>::ones([n, 1, 2, 2], &d);
        let keep = Keep::Map(kp.clone().repeat_dim(0, n));
        let masks = modulate(x, &keep, DropoutPass::Sample, DropoutScaling::Standard);
        // Standard dropout: values are exactly 0 or 1 (no rescaling).
        let m = vals(masks.clone());
        assert!(m.iter().all(|&v| v == 0.0 || v == 1.0));
        let mean = vals(masks.mean_dim(0));
        for (a, k) in mean.iter().zip(vals(kp)) {
            assert!((a - k).abs() < 0.02, "mean {a} vs KP {k}");
        }
    }

    /// Through a linear read-out, the average over sampled masks converges to the KP-scaled
    /// output (standard dropout's test-time rule is exact for linear layers).
    #[test]
    fn mask_average_of_a_linear_probe_converges_to_kp_scaling() {
        let d = dev();
        d.seed(5);
        let x = Tensor::<4>::random([1, 2, 3, 4], Distribution::Normal(1.0, 1.0), &d);
        let w = Tensor::<4>::random([1, 2, 3, 4], Distribution::Normal(0.0, 1.0), &d);
        let g = Tensor::<4>::random([1, 1, 3, 4], Distribution::Uniform(0.0, 1.0), &d);
        let keep = Keep::Map(kp_from_map(g, 0.7));
        let probe = |t: Tensor<4>| (t * w.clone()).sum().into_scalar::<f64>();
        let n = 2000;
        let mc: f64 = (0..n)
            .map(|_| {
                probe(modulate(
                    x.clone(),
                    &keep,
                    DropoutPass::Sample,
                    DropoutScaling::Standard,
                ))
            })
            .sum::<f64>()
            / n as f64;
        let kp = probe(modulate(
            x.clone(),
            &keep,
            DropoutPass::Expectation,
            DropoutScaling::Standard,
        ));
        let scale = (x.clone() * w.clone()).abs().sum().into_scalar::<f64>();
        assert!((mc - kp).abs() / scale < 2e-2, "MC {mc} vs KP {kp}");
    }

    #[test]
    fn test_time_output_is_features_times_kp() {
        let d = dev();
        let x = Tensor::<4>::random([2, 3, 4, 5], Distribution::Normal(0.0, 1.0), &d);
        let g = Tensor::<4>::random([2, 1, 4, 5], Distribution::Uniform(0.0, 1.0), &d);
        let kp = kp_from_map(g, 0.5);
        let y = modulate(
            x.clone(),
            &Keep::Map(kp.clone()),
            DropoutPass::Expectation,
            DropoutScaling::Standard,
        );
        let want = x.clone() * kp.clone().expand([2, 3, 4, 5]);
        y.into_data()
            .assert_approx_eq::<f32>(&want.into_data(), Default::default());
        // Inverted dropout is the identity at test.
        let y = modulate(
            x.clone(),
            &Keep::Map(kp),
            DropoutPass::Expectation,
            DropoutScaling::Inverted,
        );
        y.into_data().assert_eq(&x.into_data(), true);
        // Uniform: x · (1 − dp).
        let y = modulate(
            Tensor::<4>::ones([1, 1, 1, 1], &d),
            &Keep::Uniform(0.1),
            DropoutPass::Expectation,
            DropoutScaling::Standard,
        );
        y.into_data()
            .assert_approx_eq::<f32>(&TensorData::from([[[[0.9f32]]]]), Default::default());
    }

    #[test]
    fn kp_is_scaled_to_the_feature_map() {
        let d = dev();
        let kp = Tensor::<4>::full([1, 1, 66, 200], 0.8, &d);
        let r = resize_kp(kp, [31, 98]);
        assert_eq!(r.dims(), [1, 1, 31, 98]);
        assert!(vals(r).iter().all(|v| (v - 0.8).abs() < 1e-6));
    }

    #[test]
    fn the_centre_blob_peaks_at_the_centre() {
        let b = vals(centre_blob(5, 7, 1.0, &dev()));
        let (i, max) = b
            .iter()
            .enumerate()
            .fold((0, 0.0f32), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
        assert_eq!(i, 2 * 7 + 3);
        assert!((max - 1.0).abs() < 1e-6);
    }
}
