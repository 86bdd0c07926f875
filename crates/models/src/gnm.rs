//! GNM (Shah et al., "GNM: A General Navigation Model to Drive Any Robot", ICRA 2023), as the
//! Gaze2Nav authors use it (Polluxiaga/CRUEL `gnm_model`, read in
//! `../shared/designs/gaze2nav-authors-code.md` §2.2): **early fusion** — the T+1 context frames
//! stacked along channels (oldest first, `3·(T+1)` channels) into one MobileNetV2, global average
//! pooling, then an MLP `1280 → 512 → 256 → 32 → 2k` (ReLU between layers) whose outputs are
//! per-step displacements, cumulatively summed into k waypoints. No goal image (as the authors;
//! visualnav-transformer's GNM stacks a goal as well).
//!
//! **CGL head** ([`Gnm::with_attention`]): a 1×1 convolution from the last feature map to one
//! channel, softmax over its `h·w` cells, is the spatial attention that coverage-based gaze loss
//! compares with the pooled recorded-gaze map (the authors' `gaze_conv` has one output channel
//! per frame; gazenav compares with the current frame's gaze only, as for ViNT). The head only
//! feeds the loss: the waypoints do not depend on it.

use crate::mobilenet::{pool, MobileNetV2, MobileNetV2Config};
use crate::preset::ModelPreset;
use crate::tokens::{waypoints_from_deltas, FrameBatch, Mlp};
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::tensor::activation::softmax;
use burn::tensor::{Device, Tensor};

/// The GNM baseline.
#[derive(Module, Debug)]
pub struct Gnm {
    /// MobileNetV2 over `3·(T+1)` stacked channels.
    pub encoder: MobileNetV2,
    /// MLP `head_channels → … → 2k`.
    pub head: Mlp,
    /// 1×1 conv `head_channels → 1`: the spatial attention CGL aligns (absent without CGL).
    pub attention: Option<Conv2d>,
    /// Waypoints predicted (the paper's k = 2).
    pub future: usize,
}

/// Outputs of [`Gnm::forward`].
#[derive(Debug, Clone)]
pub struct GnmOutput {
    /// Waypoints `[B, k, 2]`.
    pub waypoints: Tensor<3>,
    /// Spatial attention over the last map's cells `[B, h·w]` (rows sum to 1), with the head.
    pub attention: Option<Tensor<2>>,
}

impl Gnm {
    /// GNM for preset `p` (its [`ModelPreset::gnm_encoder`] and [`ModelPreset::gnm_mlp`]).
    pub fn new(p: &ModelPreset, device: &Device) -> Self {
        Self::build(p, false, device)
    }

    /// GNM with the CGL attention head.
    pub fn with_attention(p: &ModelPreset, device: &Device) -> Self {
        Self::build(p, true, device)
    }

    fn build(p: &ModelPreset, attention: bool, device: &Device) -> Self {
        let cfg: MobileNetV2Config = p.gnm_encoder.clone().with_in_channels(3 * (p.past + 1));
        let mut widths = vec![cfg.head_channels];
        widths.extend_from_slice(&p.gnm_mlp);
        widths.push(2 * p.future);
        Gnm {
            encoder: cfg.init(device),
            head: Mlp::new(&widths, device),
            attention: attention
                .then(|| Conv2dConfig::new([cfg.head_channels, 1], [1, 1]).init(device)),
            future: p.future,
        }
    }

    /// The context frames stacked along channels: `[B, 3·(T+1), H, W]`, oldest first.
    pub fn stack(frames: &FrameBatch) -> Tensor<4> {
        let [_, c, h, w] = frames.images.dims();
        frames
            .images
            .clone()
            .select(0, frames.index.clone())
            .reshape([frames.batch, frames.steps * c, h, w])
    }

    /// Waypoints (and, with the head, the spatial attention).
    pub fn forward(&self, frames: &FrameBatch) -> GnmOutput {
        let map = self.encoder.forward_features(Self::stack(frames));
        let attention = self.attention.as_ref().map(|a| {
            let s = a.forward(map.clone());
            let [b, _, h, w] = s.dims();
            softmax(s.reshape([b, h * w]), 1)
        });
        GnmOutput {
            waypoints: waypoints_from_deltas(self.head.forward(pool(map)), self.future),
            attention,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::efficientnet::trainable_params;
    use burn::tensor::TensorData;

    /// Trainable parameters against the PyTorch twin (`bench/gnm_twin.py --params`, committed
    /// as `tests/data/gnm_twin_params.json`), and the paper count by hand.
    #[test]
    fn parameter_counts_equal_the_pytorch_twin() {
        let twin: serde_json::Value =
            serde_json::from_str(include_str!("../tests/data/gnm_twin_params.json")).unwrap();
        let dev = Device::flex();
        let (tiny, paper) = (ModelPreset::tiny(), ModelPreset::paper());
        let n = |k: &str| twin[k].as_u64().unwrap() as usize;
        assert_eq!(trainable_params(&Gnm::new(&tiny, &dev)), n("gnm_tiny"));
        assert_eq!(
            trainable_params(&Gnm::with_attention(&tiny, &dev)),
            n("gnm_tiny_cgl")
        );
        assert_eq!(trainable_params(&Gnm::new(&paper, &dev)), n("gnm_paper"));
        assert_eq!(
            trainable_params(&Gnm::with_attention(&paper, &dev)),
            n("gnm_paper_cgl")
        );
        // By hand: MobileNetV2 features with an 18-channel stem (3,504,872 − classifier −
        // 27·32 + 162·32) plus the MLP 1280·512+512 + 512·256+256 + 256·32+32 + 32·4+4.
        let features = 3_504_872 - (1280 * 1000 + 1000) + (18 - 3) * 9 * 32;
        let mlp = 1280 * 512 + 512 + 512 * 256 + 256 + 256 * 32 + 32 + 32 * 4 + 4;
        assert_eq!(n("gnm_paper"), features + mlp);
        assert_eq!(n("mobilenet_v2"), 3_504_872);
    }

    #[test]
    fn stacking_is_oldest_first_along_channels() {
        let dev = Device::flex();
        // Two distinct 1-pixel "images" with values 1 and 2; one sample using [0, 1, 1].
        let img = Tensor::<4>::from_data(
            TensorData::new(vec![1f32, 1.0, 1.0, 2.0, 2.0, 2.0], [2, 3, 1, 1]),
            &dev,
        );
        let fb = FrameBatch::new(img, vec![0, 1, 1], 1, 3);
        let v = Gnm::stack(&fb).into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(v, vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]);
    }

    #[test]
    fn tiny_attention_is_a_distribution_over_cells() {
        let dev = Device::flex();
        let p = ModelPreset::tiny();
        let m = Gnm::with_attention(&p, &dev);
        let img = Tensor::<4>::random(
            [6, 3, 64, 85],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &dev,
        );
        let fb = FrameBatch::new(img, vec![0, 1, 2, 3, 4, 5, 5, 4, 3, 2, 1, 0], 2, 6);
        let out = m.forward(&fb);
        assert_eq!(out.waypoints.dims(), [2, 2, 2]);
        let a = out.attention.unwrap();
        assert_eq!(a.dims(), [2, 24]);
        let sums = a.sum_dim(1).into_data().try_to_vec::<f32>().unwrap();
        assert!(sums.iter().all(|s| (s - 1.0).abs() < 1e-5), "{sums:?}");
    }
}
