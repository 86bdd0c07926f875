//! Epistemic uncertainty by Monte-Carlo dropout (Liu et al. 2020, §IV-D, after Gal &
//! Ghahramani 2016): N forward passes of one input with different dropout masks, Eq. (2)
//! ȳ = (1/N) Σ fₙ(x) and Eq. (3) σ²(y) = (1/N) Σ (fₙ(x) − ȳ)² (population variance).
//! Also the check of §IV-C that scaling features by KP approximates the mean over masks (the
//! paper: 0.08° MAE apart with 50 masks).

use burn::tensor::Device;
use gazenav_models::gmd::DropoutPass;
use serde::{Deserialize, Serialize};

use crate::policy::{mae_deg, predict, BranchedPilot};
use crate::set::{Normalisation, TupleSet};
use crate::variant::Variant;

/// MC-dropout statistics over a set of tuples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct McDropout {
    /// Masked passes per tuple.
    pub passes: usize,
    /// Mean over tuples of σ²(y), squared degrees.
    pub variance_deg2: f64,
    /// MAE of the MC mean ȳ, degrees.
    pub mae_mc_deg: f64,
    /// MAE of the KP-scaled (test-time) prediction, degrees.
    pub mae_kp_deg: f64,
    /// Mean |ȳ − y_KP| over tuples, degrees (the paper's "0.08°" compares the two MAEs; this is
    /// the stricter per-tuple figure).
    pub mean_abs_gap_deg: f64,
}

/// Runs `passes` sampled-mask passes (the device RNG must be seeded by the caller) and one
/// KP-scaled pass over tuples `idx`. Units: `deg_per_unit` degrees per steering unit.
#[allow(clippy::too_many_arguments)]
pub fn mc_dropout(
    model: &BranchedPilot,
    variant: &Variant,
    set: &TupleSet,
    idx: &[usize],
    norm: &Normalisation,
    passes: usize,
    deg_per_unit: f64,
    device: &Device,
) -> McDropout {
    let n = idx.len();
    let mut sum = vec![0f64; n];
    let mut sq = vec![0f64; n];
    for _ in 0..passes {
        let p = predict(
            model,
            variant,
            set,
            idx,
            norm,
            DropoutPass::Sample,
            256,
            device,
        );
        for k in 0..n {
            sum[k] += p[k] as f64;
            sq[k] += (p[k] as f64).powi(2);
        }
    }
    let kp = predict(
        model,
        variant,
        set,
        idx,
        norm,
        DropoutPass::Expectation,
        256,
        device,
    );
    let np = passes.max(1) as f64;
    let mean: Vec<f32> = sum.iter().map(|s| (s / np) as f32).collect();
    let var: f64 = (0..n)
        .map(|k| (sq[k] / np - (sum[k] / np).powi(2)).max(0.0))
        .sum::<f64>()
        / n.max(1) as f64;
    let gap: f64 = mean
        .iter()
        .zip(&kp)
        .map(|(a, b)| (a - b).abs() as f64)
        .sum::<f64>()
        / n.max(1) as f64;
    McDropout {
        passes,
        variance_deg2: var * deg_per_unit * deg_per_unit,
        mae_mc_deg: mae_deg(set, idx, &mean, deg_per_unit),
        mae_kp_deg: mae_deg(set, idx, &kp, deg_per_unit),
        mean_abs_gap_deg: gap * deg_per_unit,
    }
}
