//! ViNT baseline (Shah et al., robodhruv/visualnav-transformer `vint.py`), adapted to this task.
//!
//! As ViNT: each of the T+1 frames (context T = 5 and the current one) → EfficientNet → global
//! average pool → linear compression to a d-token (`compress_obs_enc`); fixed sinusoidal
//! positions; a pre-norm Transformer encoder (GELU; paper preset d = 512, 4 layers, 4 heads,
//! feed-forward 2048); the output tokens flattened → MLP 256 → 128 → 64 → 32 → k·2; the outputs
//! are per-step displacements, cumulatively summed into waypoints.
//!
//! Adaptations: **no goal image** (ViNT's goal encoder and goal token are dropped, so the
//! sequence has T+1 tokens, not T+2); **no distance head** and no angle (cos, sin) outputs — it
//! predicts only the k future (x, y) waypoints in the walker's frame; the per-frame encoder and
//! the trainer are the ones Gaze2Nav uses ([`FrameTokenizer`]), and the output scale is metres
//! (no normalisation by the robot's metric waypoint spacing).

use crate::attention::Encoder;
use crate::preset::ModelPreset;
use crate::tokens::{sinusoidal, waypoints_from_deltas, FrameBatch, FrameTokenizer, Mlp};
use burn::module::Module;
use burn::tensor::{Device, Tensor};

/// The ViNT baseline.
#[derive(Module, Debug)]
pub struct Vint {
    /// Per-frame encoder (its patch projection is unused).
    pub frames: FrameTokenizer,
    /// The Transformer.
    pub encoder: Encoder,
    /// MLP decoder `(T+1)·d → 256 → 128 → 64 → 32 → 2k`.
    pub head: Mlp,
    /// Waypoints predicted (the paper's k = 2).
    pub future: usize,
}

impl Vint {
    /// Builds ViNT for `p` on `device`.
    pub fn new(p: &ModelPreset, device: &Device) -> Self {
        let d = p.d();
        Vint {
            frames: FrameTokenizer::new(p, 3, device),
            encoder: p.transformer.init(device),
            head: Mlp::new(&[(p.past + 1) * d, 256, 128, 64, 32, 2 * p.future], device),
            future: p.future,
        }
    }

    /// Waypoints `[B, k, 2]`.
    pub fn forward(&self, frames: &FrameBatch) -> Tensor<3> {
        let (g, _) = self.frames.forward(frames, false);
        let [b, s, d] = g.dims();
        let x = g + sinusoidal(s, d, &frames.images.device()).unsqueeze::<3>();
        let h = self.encoder.forward(x).hidden.reshape([b, s * d]);
        waypoints_from_deltas(self.head.forward(h), self.future)
    }
}
