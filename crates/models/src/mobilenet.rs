//! MobileNetV2 (Sandler et al. 2018) built as torchvision's `mobilenet_v2` (torchvision 0.29,
//! `torchvision/models/mobilenetv2.py`), with a configurable number of input channels — GNM
//! stacks its context frames along channels (early fusion) — and a small variant for CPU presets.
//!
//! What "as torchvision" covers:
//! - stem: 3×3 conv, stride 2, 32 channels, no bias → BatchNorm → ReLU6 (`features.0`);
//! - inverted residual blocks (`features.1` … `features.17`) from the setting table
//!   `t, c, n, s` = `1,16,1,1 · 6,24,2,2 · 6,32,3,2 · 6,64,4,2 · 6,96,3,1 · 6,160,3,2 ·
//!   6,320,1,1`: a 1×1 expansion to `t · c_in` (conv, BN, ReLU6; only when `t ≠ 1`), a 3×3
//!   depthwise conv (BN, ReLU6) carrying the stride, a **linear** 1×1 projection (conv, BN) and
//!   the residual when stride is 1 and widths match;
//! - head: 1×1 conv 320 → 1280, BN, ReLU6 (`features.18`); global average pool; dropout 0.2;
//!   Linear 1280 → 1000 (`classifier.1`);
//! - BatchNorm: PyTorch's defaults (eps 1e-5, momentum 0.1);
//! - initialisation: convs Kaiming-normal (fan-out), BN γ = 1 / β = 0, Linear N(0, 0.01) with
//!   zero bias, as `MobileNetV2.__init__`.
//!
//! Width multiplier 1.0 only: every width of the table is already a multiple of 8, so
//! torchvision's `_make_divisible` leaves them as written.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{
    BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Initializer, Linear, LinearConfig,
    PaddingConfig2d,
};
use burn::tensor::{Device, Tensor};

/// One row `t, c, n, s` of MobileNetV2's inverted-residual setting table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InvertedResidualSetting {
    /// Expansion ratio `t`.
    pub expand_ratio: usize,
    /// Output channels `c`.
    pub channels: usize,
    /// Repeats `n`.
    pub repeats: usize,
    /// Stride `s` of the first block of the row.
    pub stride: usize,
}

const fn row(t: usize, c: usize, n: usize, s: usize) -> InvertedResidualSetting {
    InvertedResidualSetting {
        expand_ratio: t,
        channels: c,
        repeats: n,
        stride: s,
    }
}

/// Architecture of a [`MobileNetV2`].
#[derive(Debug, Clone, PartialEq)]
pub struct MobileNetV2Config {
    /// Input channels (3 for an image; GNM: 3 × context frames).
    pub in_channels: usize,
    /// Output channels of the stride-2 stem.
    pub stem_channels: usize,
    /// The setting table, in order.
    pub settings: Vec<InvertedResidualSetting>,
    /// Output channels of the final 1×1 conv (`last_channel`, 1280).
    pub head_channels: usize,
    /// Classifier classes; `None` builds the feature extractor only.
    pub num_classes: Option<usize>,
    /// Dropout before the classifier.
    pub dropout: f64,
    /// BatchNorm epsilon.
    pub bn_eps: f64,
    /// BatchNorm momentum (PyTorch convention).
    pub bn_momentum: f64,
}

impl MobileNetV2Config {
    /// torchvision's `mobilenet_v2()` (width 1.0) with its 1000-class classifier.
    pub fn v2() -> Self {
        MobileNetV2Config {
            in_channels: 3,
            stem_channels: 32,
            settings: vec![
                row(1, 16, 1, 1),
                row(6, 24, 2, 2),
                row(6, 32, 3, 2),
                row(6, 64, 4, 2),
                row(6, 96, 3, 1),
                row(6, 160, 3, 2),
                row(6, 320, 1, 1),
            ],
            head_channels: 1280,
            num_classes: Some(1000),
            dropout: 0.2,
            bn_eps: 1e-5,
            bn_momentum: 0.1,
        }
    }

    /// A small variant of the same design for CPU presets: 16-channel stem, rows
    /// `1,16,1,1 · 4,24,1,2 · 4,32,2,2 · 4,64,1,2`, head 1×1 conv to 128, no classifier.
    /// Overall stride 16 (one factor of 2 less than V2), so a 64×85 input keeps a 4×6 map —
    /// the grid of the tiny EfficientNet's patch tokens.
    pub fn small() -> Self {
        MobileNetV2Config {
            in_channels: 3,
            stem_channels: 16,
            settings: vec![
                row(1, 16, 1, 1),
                row(4, 24, 1, 2),
                row(4, 32, 2, 2),
                row(4, 64, 1, 2),
            ],
            head_channels: 128,
            num_classes: None,
            dropout: 0.0,
            bn_eps: 1e-5,
            bn_momentum: 0.1,
        }
    }

    /// The same network with `n` input channels.
    pub fn with_in_channels(mut self, n: usize) -> Self {
        self.in_channels = n;
        self
    }

    /// The same network without (or with another) classifier.
    pub fn with_num_classes(mut self, num_classes: Option<usize>) -> Self {
        self.num_classes = num_classes;
        self
    }

    /// Total number of inverted-residual blocks (V2: 17).
    pub fn total_blocks(&self) -> usize {
        self.settings.iter().map(|s| s.repeats).sum()
    }

    /// Spatial size `[h, w]` of the head's map for an input of `[height, width]` pixels (each
    /// stride-2 conv with padding 1 maps `n` to `⌈n/2⌉`).
    pub fn grid(&self, height: usize, width: usize) -> [usize; 2] {
        let mut hw = [height.div_ceil(2), width.div_ceil(2)];
        for s in &self.settings {
            if s.stride == 2 {
                hw = [hw[0].div_ceil(2), hw[1].div_ceil(2)];
            }
        }
        hw
    }

    /// Builds the network on `device` with torchvision's initialisation.
    pub fn init(&self, device: &Device) -> MobileNetV2 {
        let bn = |c: usize| {
            BatchNormConfig::new(c)
                .with_epsilon(self.bn_eps)
                .with_momentum(self.bn_momentum)
        };
        let stem = ConvBnRelu6::new(
            self.in_channels,
            self.stem_channels,
            3,
            2,
            1,
            true,
            bn,
            device,
        );
        let mut blocks = Vec::with_capacity(self.total_blocks());
        let mut c_in = self.stem_channels;
        for s in &self.settings {
            for r in 0..s.repeats {
                let stride = if r == 0 { s.stride } else { 1 };
                blocks.push(InvertedResidual::new(
                    c_in,
                    s.channels,
                    s.expand_ratio,
                    stride,
                    &bn,
                    device,
                ));
                c_in = s.channels;
            }
        }
        let head = ConvBnRelu6::new(c_in, self.head_channels, 1, 1, 1, true, bn, device);
        let classifier = self.num_classes.map(|n| {
            // torchvision: nn.init.normal_(m.weight, 0, 0.01); nn.init.zeros_(m.bias).
            let mut l = LinearConfig::new(self.head_channels, n)
                .with_initializer(Initializer::Normal {
                    mean: 0.0,
                    std: 0.01,
                })
                .init(device);
            l.bias = l.bias.map(|_| Initializer::Zeros.init([n], device));
            l
        });
        MobileNetV2 {
            stem,
            blocks,
            head,
            dropout: DropoutConfig::new(self.dropout).init(),
            classifier,
        }
    }
}

/// Conv (no bias) → BatchNorm → optional ReLU6: torchvision's `Conv2dNormActivation` with
/// `activation_layer=nn.ReLU6`, and (without the activation) the block's linear projection.
#[derive(Module, Debug)]
pub struct ConvBnRelu6 {
    /// The convolution.
    pub conv: Conv2d,
    /// The BatchNorm.
    pub bn: BatchNorm,
    /// Whether ReLU6 follows (false for the linear bottleneck projection).
    pub act: bool,
}

impl ConvBnRelu6 {
    #[allow(clippy::too_many_arguments)]
    fn new(
        c_in: usize,
        c_out: usize,
        k: usize,
        stride: usize,
        groups: usize,
        act: bool,
        bn: impl Fn(usize) -> BatchNormConfig,
        device: &Device,
    ) -> Self {
        let p = (k - 1) / 2;
        let conv = Conv2dConfig::new([c_in, c_out], [k, k])
            .with_stride([stride, stride])
            .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
            .with_groups(groups)
            .with_bias(false)
            // torchvision: nn.init.kaiming_normal_(w, mode="fan_out").
            .with_initializer(Initializer::KaimingNormal {
                gain: 2f64.sqrt(),
                fan_out_only: true,
            })
            .init(device);
        ConvBnRelu6 {
            conv,
            bn: bn(c_out).init(device),
            act,
        }
    }

    /// `[B, c_in, H, W] → [B, c_out, H', W']`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = self.bn.forward(self.conv.forward(x));
        if self.act {
            y.clamp(0.0, 6.0)
        } else {
            y
        }
    }
}

/// The inverted residual block with a linear bottleneck (torchvision's `InvertedResidual`).
#[derive(Module, Debug)]
pub struct InvertedResidual {
    /// 1×1 expansion to `t · c_in`; absent when `t = 1`.
    pub expand: Option<ConvBnRelu6>,
    /// 3×3 depthwise conv with the block's stride.
    pub depthwise: ConvBnRelu6,
    /// Linear 1×1 projection (no activation).
    pub project: ConvBnRelu6,
    /// Whether the block adds its input back (stride 1 and equal widths).
    pub residual: bool,
}

impl InvertedResidual {
    fn new(
        c_in: usize,
        c_out: usize,
        expand_ratio: usize,
        stride: usize,
        bn: &dyn Fn(usize) -> BatchNormConfig,
        device: &Device,
    ) -> Self {
        let hidden = c_in * expand_ratio;
        // torchvision: `if expand_ratio != 1` (not "if the width changes", as EfficientNet).
        let expand =
            (expand_ratio != 1).then(|| ConvBnRelu6::new(c_in, hidden, 1, 1, 1, true, bn, device));
        InvertedResidual {
            expand,
            depthwise: ConvBnRelu6::new(hidden, hidden, 3, stride, hidden, true, bn, device),
            project: ConvBnRelu6::new(hidden, c_out, 1, 1, 1, false, bn, device),
            residual: stride == 1 && c_in == c_out,
        }
    }

    /// `[B, c_in, H, W] → [B, c_out, H/stride, W/stride]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let mut y = match &self.expand {
            Some(e) => e.forward(x.clone()),
            None => x.clone(),
        };
        y = self.project.forward(self.depthwise.forward(y));
        if self.residual {
            y + x
        } else {
            y
        }
    }
}

/// MobileNetV2: stem, inverted residual blocks, head conv, and an optional classifier.
#[derive(Module, Debug)]
pub struct MobileNetV2 {
    /// 3×3 stride-2 stem (`features.0`).
    pub stem: ConvBnRelu6,
    /// The blocks (`features.1` … `features.17` for V2), flat as torchvision's.
    pub blocks: Vec<InvertedResidual>,
    /// 1×1 head conv (`features.18` for V2).
    pub head: ConvBnRelu6,
    /// Dropout before the classifier (`classifier.0`).
    pub dropout: Dropout,
    /// Linear classifier (`classifier.1`), if built.
    pub classifier: Option<Linear>,
}

impl MobileNetV2 {
    /// torchvision's `features(x)`: `[B, C_in, H, W] → [B, head_channels, h, w]`.
    pub fn forward_features(&self, x: Tensor<4>) -> Tensor<4> {
        let mut y = self.stem.forward(x);
        for b in &self.blocks {
            y = b.forward(y);
        }
        self.head.forward(y)
    }

    /// Features, then global average pooling: `[B, C_in, H, W] → [B, head_channels]`.
    pub fn forward_pooled(&self, x: Tensor<4>) -> Tensor<2> {
        pool(self.forward_features(x))
    }

    /// The full torchvision forward: logits `[B, classes]`.
    ///
    /// # Panics
    /// If the network was built without a classifier.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let classifier = self
            .classifier
            .as_ref()
            .expect("MobileNetV2 built without a classifier");
        classifier.forward(self.dropout.forward(self.forward_pooled(x)))
    }
}

/// Global average pooling `[B, C, h, w] → [B, C]`.
pub fn pool(x: Tensor<4>) -> Tensor<2> {
    x.mean_dim(3).mean_dim(2).flatten(1, 3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::efficientnet::trainable_params;

    /// torchvision's published size of `mobilenet_v2` (`MobileNet_V2_Weights.IMAGENET1K_V1.meta
    /// ["num_params"]`): 3,504,872.
    #[test]
    fn v2_has_torchvision_parameter_count() {
        let dev = Device::flex();
        let m = MobileNetV2Config::v2().init(&dev);
        assert_eq!(m.blocks.len(), 17);
        assert_eq!(trainable_params(&m), 3_504_872);
        let features = MobileNetV2Config::v2().with_num_classes(None).init(&dev);
        assert_eq!(
            trainable_params(&features),
            3_504_872 - (1280 * 1000 + 1000)
        );
    }

    #[test]
    fn grids_and_shapes() {
        assert_eq!(MobileNetV2Config::v2().grid(64, 85), [2, 3]);
        assert_eq!(MobileNetV2Config::v2().grid(224, 224), [7, 7]);
        assert_eq!(MobileNetV2Config::small().grid(64, 85), [4, 6]);
        let dev = Device::flex();
        let net = MobileNetV2Config::small().with_in_channels(18).init(&dev);
        let x = Tensor::<4>::zeros([2, 18, 64, 85], &dev);
        assert_eq!(net.forward_features(x.clone()).dims(), [2, 128, 4, 6]);
        assert_eq!(net.forward_pooled(x).dims(), [2, 128]);
        // Residual only where stride 1 and widths match (third row's second block).
        let r: Vec<bool> = net.blocks.iter().map(|b| b.residual).collect();
        assert_eq!(r, vec![true, false, false, true, false]);
    }
}
