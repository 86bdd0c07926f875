//! The Motion Planner (Yu, Lyu et al., AAAI-26, "Motion Planner"), ViNT-based.
//!
//! Two [`FrameTokenizer`]s — frames and Semantic-Saliency masks `M_{t−T} … M_t` — each giving one
//! global token per step plus the current step's patch tokens; a learned **modality embedding**
//! (one d-vector per modality) and fixed sinusoidal positions (per modality) are added; the
//! tokens are concatenated after a learned readout token:
//! `[readout, frames: T+1 global + h·w patches, masks: T+1 global + h·w patches]`;
//! one Transformer; ViNT's MLP decoder on the readout's output **and the T+1 frame tokens'
//! outputs, flattened** (ViNT's own decoder input, so the planner keeps what ViNT reads the
//! walker's speed from) gives k displacements, summed into k waypoints (x forward, y left,
//! metres, in the walker's frame at t). With the readout alone the planner was 22 % worse than
//! ViNT in Overtaking, the fastest scenario, whatever its masks (docs/train.md).
//!
//! `A_act` is the readout's last-layer attention over the current **frame's** patch tokens — the
//! same keys and grid as the Gaze Predictor's `A_gaze` (see [`crate::attention`]). The mask's
//! current patches are kept as tokens so the planner sees *where* the salient people are, not only
//! a pooled summary.
//!
//! **Saliency tag (ours).** The share of each current patch cell that `M_t` covers, times a
//! learned d-vector, is added to that cell's **frame** patch token (as a modality or position
//! embedding is added): the planner's readout can then tell the salient people's frame features
//! from the rest directly, instead of matching mask tokens to frame tokens by position. Why: with
//! the mask tokens alone, the planner gained nothing even from masks of recorded gaze
//! (docs/train.md).
//!
//! **Without the mask stream** ([`MotionPlanner::without_masks`]) the same network is gazenav's
//! **ViNT** baseline: `[readout, frames: T+1 global + h·w patches]`, the same Transformer and
//! decoder, no saliency tag. So Gaze2Nav − ViNT measures the saliency stream and nothing else, as
//! in the authors' code, where ViNT and the planner (`persontoken`) share their token layout and
//! the planner only adds mask tokens (Polluxiaga/CRUEL `action_models.py`). The frame encoder is
//! used first in both, so seeded alike they start from the same frame-encoder weights.

use crate::attention::{attention_map, Encoder};
use crate::gaze_predictor::{learned_normal, learned_token, readout_and_patches};
use crate::preset::ModelPreset;
use crate::tokens::{coverage, sinusoidal, waypoints_from_deltas, FrameBatch, FrameTokenizer, Mlp};
use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor};

/// Inputs of one batch.
#[derive(Debug, Clone)]
pub struct PlannerInput {
    /// Frames t−T … t.
    pub frames: FrameBatch,
    /// Saliency masks of the context frames (`[U, 1, H, W]`, 0/1, with their own index); None
    /// for the planner without a mask stream (ViNT).
    pub masks: Option<FrameBatch>,
}

/// The mask stream's tokens: global `[B, T+1, d]`, the current mask's patches `[B, h·w, d]`,
/// and the current mask's [`MotionPlanner::coverage`] `[B, h·w]`.
#[derive(Debug, Clone)]
pub struct MaskTokens {
    /// One global token per context mask.
    pub global: Tensor<3>,
    /// The current mask's patch tokens.
    pub patches: Tensor<3>,
    /// Share of each current patch cell that `M_t` covers.
    pub coverage: Tensor<2>,
}

/// Outputs of one batch.
#[derive(Debug, Clone)]
pub struct PlannerOutput {
    /// Waypoints `[B, k, 2]`.
    pub waypoints: Tensor<3>,
    /// `A_act`, `[B, h·w]`.
    pub attention: Tensor<2>,
}

/// The Motion Planner.
#[derive(Module, Debug)]
pub struct MotionPlanner {
    /// Frame encoder.
    pub frames: FrameTokenizer,
    /// Saliency-mask encoder (None: ViNT, no mask stream).
    pub masks: Option<FrameTokenizer>,
    /// Modality embeddings `[2, d]` (row 0 frames, row 1 masks; `[1, d]` without masks).
    pub modality: Param<Tensor<2>>,
    /// Learned readout token `[1, 1, d]`.
    pub readout: Param<Tensor<3>>,
    /// Saliency tag `[1, 1, d]`, added to frame patch tokens in proportion to `M_t`'s coverage
    /// (None without masks).
    pub saliency_tag: Option<Param<Tensor<3>>>,
    /// Patch grid `[h, w]` of the current frame.
    pub grid: [usize; 2],
    /// The Transformer.
    pub encoder: Encoder,
    /// ViNT's MLP decoder widths `(T+2)·d → 256 → 128 → 64 → 32 → 2k` (readout, then the T+1
    /// frame tokens).
    pub head: Mlp,
    /// Waypoints predicted (the paper's k = 2).
    pub future: usize,
}

impl MotionPlanner {
    /// Builds the planner for `p` on `device`.
    pub fn new(p: &ModelPreset, device: &Device) -> Self {
        Self::build(p, true, device)
    }

    /// The planner without its mask stream: gazenav's ViNT (see the module docs).
    pub fn without_masks(p: &ModelPreset, device: &Device) -> Self {
        Self::build(p, false, device)
    }

    fn build(p: &ModelPreset, with_masks: bool, device: &Device) -> Self {
        let d = p.d();
        MotionPlanner {
            frames: FrameTokenizer::new(p, 3, device),
            masks: with_masks.then(|| FrameTokenizer::new(p, 1, device)),
            modality: learned_normal([if with_masks { 2 } else { 1 }, d], device),
            readout: learned_token(d, device),
            saliency_tag: with_masks.then(|| learned_token(d, device)),
            grid: p.grid(),
            encoder: p.transformer.init(device),
            head: Mlp::new(&[(p.past + 2) * d, 256, 128, 64, 32, 2 * p.future], device),
            future: p.future,
        }
    }

    /// Whether it has a mask stream (Gaze2Nav's planner) or not (ViNT).
    pub fn has_masks(&self) -> bool {
        self.masks.is_some()
    }

    /// Waypoints and `A_act` for a batch.
    ///
    /// # Panics
    /// If the planner has a mask stream and the input no masks.
    pub fn forward(&self, x: &PlannerInput) -> PlannerOutput {
        let f = self.frames.tokens(&x.frames);
        let mask = self.masks.as_ref().map(|enc| {
            let masks = x
                .masks
                .as_ref()
                .expect("the planner's mask stream needs masks");
            let m = enc.tokens(masks);
            let current = masks.images.clone().select(0, masks.current());
            MaskTokens {
                global: m.global,
                patches: m.patches,
                coverage: self.coverage(current),
            }
        });
        self.from_tokens(f.global, f.patches, mask)
    }

    /// Share of each patch cell that the masks `[B, 1, H, W]` cover → `[B, h·w]`.
    pub fn coverage(&self, masks: Tensor<4>) -> Tensor<2> {
        coverage(masks, self.grid)
    }

    /// The forward pass after the encoders: frame global tokens `[B, T+1, d]`, the current
    /// frame's patch tokens `[B, h·w, d]` and, with a mask stream, the masks' tokens (the deployed
    /// pipeline caches the tokens per frame).
    ///
    /// # Panics
    /// If `mask` is given to a planner without a mask stream or missing for one with it.
    pub fn from_tokens(
        &self,
        frame_global: Tensor<3>,
        frame_patches: Tensor<3>,
        mask: Option<MaskTokens>,
    ) -> PlannerOutput {
        assert_eq!(
            mask.is_some(),
            self.has_masks(),
            "mask tokens must match the planner's mask stream"
        );
        let [b, steps, d] = frame_global.dims();
        let n = frame_patches.dims()[1];
        let dev = frame_global.device();
        let pos = sinusoidal(steps + n, d, &dev).unsqueeze::<3>();
        let emb = self.modality.val();
        let e0 = emb.clone().slice([0..1, 0..d]).unsqueeze::<3>();
        let mut seq = vec![self.readout.val().expand([b, 1, d])];
        match (mask, &self.saliency_tag) {
            (Some(m), Some(tag)) => {
                let e1 = emb.slice([1..2, 0..d]).unsqueeze::<3>();
                let tagged = frame_patches + m.coverage.unsqueeze_dim::<3>(2) * tag.val();
                seq.push(Tensor::cat(vec![frame_global, tagged], 1) + pos.clone() + e0);
                seq.push(Tensor::cat(vec![m.global, m.patches], 1) + pos + e1);
            }
            _ => seq.push(Tensor::cat(vec![frame_global, frame_patches], 1) + pos + e0),
        }
        let seq = Tensor::cat(seq, 1);
        let out = self.encoder.forward(seq);
        let (r, patches) = readout_and_patches(steps, n);
        let attention = attention_map(out.attention, r, patches);
        // Readout and the frames' global tokens (sequence positions 0 … T+1), flattened as ViNT.
        let h = out
            .hidden
            .slice([0..b, 0..1 + steps, 0..d])
            .reshape([b, (1 + steps) * d]);
        PlannerOutput {
            waypoints: waypoints_from_deltas(self.head.forward(h), self.future),
            attention,
        }
    }
}
