//! The Gaze Predictor (seed 000, "Gaze Predictor"): where will the walker look at t?
//!
//! - Frames t−T … t → [`FrameTokenizer`] → one global token per frame and the current frame's
//!   h×w patch tokens; a learned readout token in front; fixed sinusoidal positions; the
//!   **visual** Transformer encoder. `A_gaze` is its readout's last-layer attention over the
//!   current frame's patch tokens ([`crate::attention::attention_map`]).
//! - Past gaze heatmaps t−T … t−1 (σ = 10 px at 1600×1200, scaled to the input; an empty map
//!   where gaze is missing) → [`GazeCnn`] → one token each; a second readout; the **gaze**
//!   Transformer encoder (one encoder per modality, as the paper).
//! - MLP on the two readouts → sigmoid → `ĝ_t ∈ [0, 1]²` (x right, y down, as image coordinates
//!   divided by the frame size).

use crate::attention::{attention_map, Encoder};
use crate::preset::ModelPreset;
use crate::tokens::{sinusoidal, FrameBatch, FrameTokenizer, GazeCnn, Mlp};
use burn::module::{Module, Param};
use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Distribution, Tensor};
use std::ops::Range;

/// Inputs of one batch.
#[derive(Debug, Clone)]
pub struct GazeInput {
    /// Frames t−T … t of every sample.
    pub frames: FrameBatch,
    /// Gaze heatmaps of steps t−T … t−1, `[B, T, H, W]`, maximum 1 (0 everywhere when missing).
    pub heatmaps: Tensor<4>,
}

/// Outputs of one batch.
#[derive(Debug, Clone)]
pub struct GazeOutput {
    /// `ĝ_t`, `[B, 2]`, normalised image coordinates.
    pub gaze: Tensor<2>,
    /// `A_gaze`, `[B, h·w]`, rows summing to 1.
    pub attention: Tensor<2>,
}

/// The Gaze Predictor.
#[derive(Module, Debug)]
pub struct GazePredictor {
    /// Frame encoder.
    pub frames: FrameTokenizer,
    /// Heatmap encoder.
    pub heatmaps: GazeCnn,
    /// Learned readout token of the visual encoder `[1, 1, d]`.
    pub readout_visual: Param<Tensor<3>>,
    /// Learned readout token of the gaze encoder `[1, 1, d]`.
    pub readout_gaze: Param<Tensor<3>>,
    /// Transformer over the frame tokens.
    pub visual: Encoder,
    /// Transformer over the gaze-history tokens.
    pub gaze: Encoder,
    /// MLP `2d → d → 2`.
    pub head: Mlp,
}

/// Query index of the readout and key range of the current frame's patches in a sequence laid
/// out `[readout, T+1 global tokens, h·w patches, …]` (Gaze Predictor and Motion Planner alike).
pub fn readout_and_patches(steps: usize, patches: usize) -> (usize, Range<usize>) {
    (0, 1 + steps..1 + steps + patches)
}

/// A learned token `[1, 1, d]`, N(0, 0.02) as ViT/BERT.
pub(crate) fn learned_token(d: usize, device: &Device) -> Param<Tensor<3>> {
    Param::from_tensor(Tensor::<3>::random([1, 1, d], Distribution::Normal(0.0, 0.02), device))
}

impl GazePredictor {
    /// Builds the predictor for `p` on `device`.
    pub fn new(p: &ModelPreset, device: &Device) -> Self {
        let d = p.d();
        GazePredictor {
            frames: FrameTokenizer::new(p, 3, device),
            heatmaps: GazeCnn::new(p, device),
            readout_visual: learned_token(d, device),
            readout_gaze: learned_token(d, device),
            visual: p.transformer.init(device),
            gaze: p.transformer.init(device),
            head: Mlp::new(&[2 * d, d, 2], device),
        }
    }

    /// `ĝ_t` and `A_gaze` for a batch.
    pub fn forward(&self, x: &GazeInput) -> GazeOutput {
        let t = self.frames.tokens(&x.frames);
        let [b, steps, d] = t.global.dims();
        let n = t.patches.dims()[1];
        let dev = t.global.device();
        let vis = Tensor::cat(vec![t.global, t.patches], 1) + sinusoidal(steps + n, d, &dev).unsqueeze::<3>();
        let vis = Tensor::cat(vec![self.readout_visual.val().expand([b, 1, d]), vis], 1);
        let vo = self.visual.forward(vis);
        let (r, patches) = readout_and_patches(steps, n);
        let attention = attention_map(vo.attention, r, patches);
        let g = self.heatmaps.forward(x.heatmaps.clone());
        let tg = g.dims()[1];
        let g = g + sinusoidal(tg, d, &dev).unsqueeze::<3>();
        let g = Tensor::cat(vec![self.readout_gaze.val().expand([b, 1, d]), g], 1);
        let go = self.gaze.forward(g);
        let rv = vo.hidden.slice([0..b, 0..1, 0..d]).reshape([b, d]);
        let rg = go.hidden.slice([0..b, 0..1, 0..d]).reshape([b, d]);
        let gaze = sigmoid(self.head.forward(Tensor::cat(vec![rv, rg], 1)));
        GazeOutput { gaze, attention }
    }
}
