//! Model presets: `tiny` (CPU, trains in minutes) and `paper` (EfficientNet-B0, d = 512, as ViNT).

use crate::attention::EncoderConfig;
use crate::efficientnet::EfficientNetConfig;
use crate::mobilenet::MobileNetV2Config;

/// Everything that fixes the shapes of the Gaze Predictor, the Motion Planner and ViNT.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelPreset {
    /// Preset name (`tiny` or `paper`).
    pub name: String,
    /// Per-frame image encoder (frames, and saliency masks for the planner).
    pub encoder: EfficientNetConfig,
    /// Index of the encoder stage whose map is cut into the current frame's patch tokens.
    pub patch_stage: usize,
    /// Transformer shape (token width `d`, heads, feed-forward, layers, dropout).
    pub transformer: EncoderConfig,
    /// Model input `[height, width]`, pixels.
    pub input: [usize; 2],
    /// T: past frames before the current one.
    pub past: usize,
    /// k: future waypoints.
    pub future: usize,
    /// Channels of the three stride-2 convolutions of the gaze-heatmap CNN.
    pub gaze_cnn: [usize; 3],
    /// GNM's MobileNetV2 (its input channels are set from `past`; see [`crate::gnm`]).
    pub gnm_encoder: MobileNetV2Config,
    /// GNM's hidden MLP widths between the pooled features and the `2k` outputs.
    pub gnm_mlp: Vec<usize>,
}

impl ModelPreset {
    /// `tiny`: [`EfficientNetConfig::small`] (patch tokens from its last stage, 64 channels,
    /// 4×6 grid at 64×85), d = 64, 2 layers, 4 heads, feed-forward 128; input 64×85; GNM on
    /// [`MobileNetV2Config::small`] with MLP 128 → 128 → 64 → 32 → 2k.
    pub fn tiny() -> Self {
        ModelPreset {
            name: "tiny".into(),
            encoder: EfficientNetConfig::small(),
            patch_stage: 3,
            transformer: EncoderConfig {
                d_model: 64,
                n_heads: 4,
                d_ff: 128,
                n_layers: 2,
                dropout: 0.1,
            },
            input: [64, 85],
            past: 5,
            future: 2,
            gaze_cnn: [8, 16, 16],
            gnm_encoder: MobileNetV2Config::small(),
            gnm_mlp: vec![128, 64, 32],
        }
    }

    /// `paper`: EfficientNet-B0 without classifier (patch tokens from stage index 4 =
    /// torchvision `features.5`, 112 channels, 4×6 at 64×85), ViNT's transformer (d = 512,
    /// 4 layers, 4 heads, feed-forward 2048, dropout 0.1), ViNT's input 85×64 (W×H); GNM on
    /// torchvision's MobileNetV2 features with the authors' MLP 1280 → 512 → 256 → 32 → 2k.
    pub fn paper() -> Self {
        ModelPreset {
            name: "paper".into(),
            encoder: EfficientNetConfig::b0().with_num_classes(None),
            patch_stage: 4,
            transformer: EncoderConfig::vint(),
            input: [64, 85],
            past: 5,
            future: 2,
            gaze_cnn: [32, 64, 64],
            gnm_encoder: MobileNetV2Config::v2().with_num_classes(None),
            gnm_mlp: vec![512, 256, 32],
        }
    }

    /// The preset called `name`.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "tiny" => Some(Self::tiny()),
            "paper" => Some(Self::paper()),
            _ => None,
        }
    }

    /// Token width d.
    pub fn d(&self) -> usize {
        self.transformer.d_model
    }

    /// Patch grid `[h, w]` of the current frame.
    pub fn grid(&self) -> [usize; 2] {
        self.encoder
            .stage_grid(self.patch_stage, self.input[0], self.input[1])
    }

    /// Number of patch tokens `h·w`.
    pub fn patches(&self) -> usize {
        let [h, w] = self.grid();
        h * w
    }

    /// GNM's last feature-map grid `[h, w]` (its CGL attention's cells).
    pub fn gnm_grid(&self) -> [usize; 2] {
        self.gnm_encoder.grid(self.input[0], self.input[1])
    }

    /// Channels of the patch-token stage.
    pub fn patch_channels(&self) -> usize {
        self.encoder.stages[self.patch_stage].out_channels
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_presets_give_a_4x6_grid() {
        assert_eq!(ModelPreset::tiny().grid(), [4, 6]);
        assert_eq!(ModelPreset::paper().grid(), [4, 6]);
        assert_eq!(ModelPreset::paper().patch_channels(), 112);
    }
}
