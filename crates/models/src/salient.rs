//! SalientMaskPred (the paper's Table 2/4 row): a model that scores each tracked pedestrian as
//! salient **directly from the frames and its mask sequence**, with no gaze — the route that
//! replaces Gaze Predictor + Semantic Saliency Matching. After the authors' "winner selector"
//! (`WinnerSelectorPlus`, Polluxiaga/CRUEL `gaze_models.py`, read in
//! `../shared/designs/gaze2nav-authors-code.md` §2.3):
//!
//! - frames t−T … t → the shared [`FrameTokenizer`] (one global token per frame) + sinusoidal
//!   positions → a Transformer → mean over the T+1 tokens: `v ∈ ℝᵈ` per sample;
//! - the person's T+1 binary masks (empty where it is not visible) → the heatmap CNN
//!   ([`GazeCnn`], one token per mask) + positions → a second Transformer → mean: `m ∈ ℝᵈ`;
//! - `[v; m]` → LayerNorm → MLP `2d → d → 1`: the salient logit.
//!
//! Trained with BCE-with-logits and the authors' `pos_weight = 3` on the recorded-gaze salient
//! sets ([`crate::losses::salient_loss`]); a person is predicted salient when σ(logit) > 0.4, the
//! authors' threshold ([`SALIENT_THRESHOLD`]). Differences from the authors: their RGB path keeps
//! all 120 patch tokens (gazenav: the per-frame global tokens, as its ViNT), and their
//! `1phaseplus` adds a KL to the planner's attention (not here: the row then differs from
//! Gaze2Nav only by how the salient set is obtained).

use crate::attention::Encoder;
use crate::preset::ModelPreset;
use crate::tokens::{sinusoidal, FrameBatch, FrameTokenizer, GazeCnn, Mlp};
use burn::module::Module;
use burn::nn::{LayerNorm, LayerNormConfig};
use burn::tensor::{Device, Int, Tensor};

/// σ(logit) above which a person counts as salient (the authors' 0.4).
pub const SALIENT_THRESHOLD: f64 = 0.4;

/// The inputs of a batch: its samples' frames, and every scored person's mask sequence with the
/// sample it belongs to.
#[derive(Debug, Clone)]
pub struct SalientInput {
    /// Frames t−T … t of the B samples.
    pub frames: FrameBatch,
    /// Per person `[P, T+1, H, W]`: its binary mask at each context step.
    pub person_masks: Tensor<4>,
    /// `[P]`: the sample (0 … B−1) each person belongs to.
    pub owner: Tensor<1, Int>,
}

/// The salient-pedestrian scorer.
#[derive(Module, Debug)]
pub struct SalientMaskPredictor {
    /// Frame encoder.
    pub frames: FrameTokenizer,
    /// Mask-sequence encoder (one token per mask).
    pub masks: GazeCnn,
    /// Transformer over the frame tokens.
    pub visual: Encoder,
    /// Transformer over a person's mask tokens.
    pub person: Encoder,
    /// LayerNorm of `[v; m]`.
    pub norm: LayerNorm,
    /// MLP `2d → d → 1`.
    pub head: Mlp,
}

impl SalientMaskPredictor {
    /// Builds the scorer for preset `p`.
    pub fn new(p: &ModelPreset, device: &Device) -> Self {
        let d = p.d();
        SalientMaskPredictor {
            frames: FrameTokenizer::new(p, 3, device),
            masks: GazeCnn::new(p, device),
            visual: p.transformer.init(device),
            person: p.transformer.init(device),
            norm: LayerNormConfig::new(2 * d).init(device),
            head: Mlp::new(&[2 * d, d, 1], device),
        }
    }

    /// Salient logits `[P]`.
    pub fn forward(&self, x: &SalientInput) -> Tensor<1> {
        let dev = x.frames.images.device();
        let (g, _) = self.frames.forward(&x.frames, false);
        let [_, s, d] = g.dims();
        let pos = sinusoidal(s, d, &dev).unsqueeze::<3>();
        let v = self
            .visual
            .forward(g + pos.clone())
            .hidden
            .mean_dim(1)
            .reshape([x.frames.batch, d]);
        let m = self.masks.forward(x.person_masks.clone());
        let p = m.dims()[0];
        let m = self
            .person
            .forward(m + pos)
            .hidden
            .mean_dim(1)
            .reshape([p, d]);
        let v = v.select(0, x.owner.clone());
        let h = self.norm.forward(Tensor::cat(vec![v, m], 1));
        self.head.forward(h).reshape([p])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn one_logit_per_person() {
        let dev = Device::flex();
        let p = ModelPreset::tiny();
        let m = SalientMaskPredictor::new(&p, &dev);
        let img = Tensor::<4>::random([7, 3, 64, 85], Distribution::Normal(0.0, 1.0), &dev);
        let frames = FrameBatch::new(img, vec![0, 1, 2, 3, 4, 5, 1, 2, 3, 4, 5, 6], 2, 6);
        let x = SalientInput {
            frames,
            person_masks: Tensor::<4>::random([3, 6, 64, 85], Distribution::Bernoulli(0.1), &dev),
            owner: Tensor::<1, Int>::from_ints([0, 1, 1], &dev),
        };
        assert_eq!(m.forward(&x).dims(), [3]);
    }
}
