//! Pix2Pix (Isola et al. 2017), the gaze network of the gaze-modulated-dropout paper (Liu et
//! al., TNNLS 2020, §III-B): a U-Net generator maps the driver-view image to a gaze map, a
//! conditional PatchGAN discriminator judges (image, map) pairs.
//!
//! Followed literally from Pix2Pix's appendix and its reference implementation
//! (`UnetGenerator`, `NLayerDiscriminator` with BatchNorm):
//! - every convolution is 4×4 with padding 1; encoder convolutions have stride 2 and LeakyReLU
//!   0.2 *before* them (pre-activation), decoder transposed convolutions stride 2 and ReLU before
//!   them; BatchNorm after every convolution except the outermost encoder conv and the innermost
//!   (bottleneck) conv; convolutions followed by BatchNorm have no bias;
//! - skip connections concatenate encoder level k−1 with the decoder output of level k;
//! - Dropout 0.5 after the BatchNorm of the `dropout_blocks` decoder levels next to the
//!   bottleneck (3 in U-Net-256: the "CD512" layers), Tanh on the output;
//! - the discriminator is C64 (no BN) – C128 – … with `layers` stride-2 convolutions, one more at
//!   stride 1, and a final 1-channel conv: with `layers = 5` it is the TNNLS paper's
//!   CB64-CB128-CB256-CB512-CB512-CB512 (Pix2Pix's 286×286 discriminator). It returns logits:
//!   the paper's Sigmoid sits inside the loss ([`bce_with_logits`]), as in the reference code;
//! - weights N(0, 0.02), BatchNorm γ N(1, 0.02), biases 0;
//! - objective: L_cGAN + λ·L1 with λ = 100, the D loss halved ([`discriminator_loss`],
//!   [`generator_loss`]).
//!
//! The TNNLS paper gives only the discriminator, the init, batch 16 and 200 epochs; everything
//! else is Pix2Pix's. Presets: `paper` is U-Net-256 at 256×256 (the 66×200 crop resized) with the
//! 6-layer discriminator; `tiny` (CPU) works at 32×96 with a 4-level U-Net of widths 32–256 and
//! a 3-layer discriminator, because the 6-layer one does not fit a 32×96 input (documented
//! deviation).

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Initializer, PaddingConfig2d};
use burn::tensor::activation::{leaky_relu, relu, tanh};
use burn::tensor::{Device, Tensor};

/// Pix2Pix's (and the TNNLS paper's) weight initialisation.
pub const INIT_STD: f64 = 0.02;
/// Pix2Pix's L1 weight λ.
pub const L1_LAMBDA: f64 = 100.0;
/// LeakyReLU slope of the encoder and the discriminator.
pub const LEAKY_SLOPE: f64 = 0.2;

/// Shapes of the gaze network.
#[derive(Debug, Clone, PartialEq)]
pub struct Pix2PixConfig {
    /// Preset name.
    pub name: String,
    /// Network input `[height, width]` (divisible by 2^levels).
    pub input: [usize; 2],
    /// Image channels (3, RGB).
    pub in_channels: usize,
    /// Map channels (1, the gaze map).
    pub out_channels: usize,
    /// Encoder widths, outermost first (the bottleneck last).
    pub gen_widths: Vec<usize>,
    /// Decoder levels with Dropout 0.5, counted from the bottleneck outwards.
    pub dropout_blocks: usize,
    /// Discriminator base width.
    pub disc_width: usize,
    /// Discriminator stride-2 convolutions.
    pub disc_layers: usize,
}

impl Pix2PixConfig {
    /// `tiny` (CPU): 32×96, U-Net widths 32-64-128-256, dropout on the level next to the
    /// bottleneck, discriminator C32-C64-C128-C256(s1)-1.
    pub fn tiny() -> Self {
        Pix2PixConfig {
            name: "tiny".into(),
            input: [32, 96],
            in_channels: 3,
            out_channels: 1,
            gen_widths: vec![32, 64, 128, 256],
            dropout_blocks: 1,
            disc_width: 32,
            disc_layers: 3,
        }
    }

    /// `paper`: U-Net-256 (C64-C128-C256-C512×5, three CD512) and the 6-layer discriminator.
    pub fn paper() -> Self {
        Pix2PixConfig {
            name: "paper".into(),
            input: [256, 256],
            in_channels: 3,
            out_channels: 1,
            gen_widths: vec![64, 128, 256, 512, 512, 512, 512, 512],
            dropout_blocks: 3,
            disc_width: 64,
            disc_layers: 5,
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

    /// The generator, N(0, 0.02) weights from the device's RNG.
    pub fn init_generator(&self, device: &Device) -> UnetGenerator {
        let w = &self.gen_widths;
        let n = w.len();
        assert!(n >= 2, "a U-Net needs at least two levels");
        let down = (0..n)
            .map(|k| {
                let c_in = if k == 0 { self.in_channels } else { w[k - 1] };
                let norm = k != 0 && k != n - 1;
                DownBlock {
                    conv: conv4(c_in, w[k], 2, !norm, device),
                    norm: norm.then(|| batch_norm(w[k], device)),
                }
            })
            .collect();
        let up = (0..n)
            .map(|k| {
                let c_in = if k == n - 1 { w[k] } else { 2 * w[k] };
                let c_out = if k == 0 { self.out_channels } else { w[k - 1] };
                let dropout = k + 1 < n && k + 1 + self.dropout_blocks >= n && k > 0;
                UpBlock {
                    conv: conv_t4(c_in, c_out, k == 0, device),
                    norm: (k != 0).then(|| batch_norm(c_out, device)),
                    dropout: dropout.then(|| DropoutConfig::new(0.5).init()),
                }
            })
            .collect();
        UnetGenerator { down, up }
    }

    /// The conditional discriminator (input: image and map concatenated).
    pub fn init_discriminator(&self, device: &Device) -> PatchDiscriminator {
        let c_in = self.in_channels + self.out_channels;
        let width = |n: usize| self.disc_width * (1usize << n.min(3));
        let mut layers = vec![DownBlock {
            conv: conv4(c_in, self.disc_width, 2, true, device),
            norm: None,
        }];
        for n in 1..=self.disc_layers {
            let stride = if n < self.disc_layers { 2 } else { 1 };
            layers.push(DownBlock {
                conv: conv4(width(n - 1), width(n), stride, false, device),
                norm: Some(batch_norm(width(n), device)),
            });
        }
        PatchDiscriminator {
            layers,
            out: conv4(width(self.disc_layers), 1, 1, true, device),
        }
    }
}

fn normal(std: f64, mean: f64) -> Initializer {
    Initializer::Normal { mean, std }
}

fn conv4(c_in: usize, c_out: usize, stride: usize, bias: bool, device: &Device) -> Conv2d {
    let mut c = Conv2dConfig::new([c_in, c_out], [4, 4])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
        .with_bias(bias)
        .with_initializer(normal(INIT_STD, 0.0))
        .init(device);
    c.bias = c.bias.map(|_| Initializer::Zeros.init([c_out], device));
    c
}

fn conv_t4(c_in: usize, c_out: usize, bias: bool, device: &Device) -> ConvTranspose2d {
    let mut c = ConvTranspose2dConfig::new([c_in, c_out], [4, 4])
        .with_stride([2, 2])
        .with_padding([1, 1])
        .with_bias(bias)
        .with_initializer(normal(INIT_STD, 0.0))
        .init(device);
    c.bias = c.bias.map(|_| Initializer::Zeros.init([c_out], device));
    c
}

fn batch_norm(c: usize, device: &Device) -> BatchNorm {
    let mut bn = BatchNormConfig::new(c).init(device);
    bn.gamma = normal(INIT_STD, 1.0).init([c], device);
    bn
}

/// A convolution with optional BatchNorm.
#[derive(Module, Debug)]
pub struct DownBlock {
    /// 4×4 convolution.
    pub conv: Conv2d,
    /// BatchNorm after it, if any.
    pub norm: Option<BatchNorm>,
}

impl DownBlock {
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let x = self.conv.forward(x);
        match &self.norm {
            Some(bn) => bn.forward(x),
            None => x,
        }
    }
}

/// A transposed convolution with optional BatchNorm and Dropout.
#[derive(Module, Debug)]
pub struct UpBlock {
    /// 4×4 transposed convolution, stride 2.
    pub conv: ConvTranspose2d,
    /// BatchNorm after it, if any.
    pub norm: Option<BatchNorm>,
    /// Dropout 0.5 after the norm, if any.
    pub dropout: Option<Dropout>,
}

impl UpBlock {
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let mut x = self.conv.forward(relu(x));
        if let Some(bn) = &self.norm {
            x = bn.forward(x);
        }
        match &self.dropout {
            Some(d) => d.forward(x),
            None => x,
        }
    }
}

/// The U-Net generator.
#[derive(Module, Debug)]
pub struct UnetGenerator {
    /// Encoder levels, outermost first.
    pub down: Vec<DownBlock>,
    /// Decoder levels, indexed like the encoder level they mirror (`up[0]` writes the output).
    pub up: Vec<UpBlock>,
}

impl UnetGenerator {
    /// The map in [−1, 1] (Tanh), `[B, out, H, W]`, of images `[B, in, H, W]` in [−1, 1].
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let n = self.down.len();
        // e[k]: encoder level k's output (before the next level's LeakyReLU).
        let mut e = vec![self.down[0].forward(x)];
        for k in 1..n {
            let h = leaky_relu(e[k - 1].clone(), LEAKY_SLOPE);
            e.push(self.down[k].forward(h));
        }
        // Level k's block returns [e[k−1], up_k(…)]: its input concatenated with its output.
        let mut out = self.up[n - 1].forward(e.pop().expect("bottleneck"));
        for k in (1..n - 1).rev() {
            out = self.up[k].forward(Tensor::cat(vec![e[k].clone(), out], 1));
        }
        let out = Tensor::cat(vec![e[0].clone(), out], 1);
        tanh(self.up[0].forward(out))
    }
}

/// The conditional PatchGAN discriminator.
#[derive(Module, Debug)]
pub struct PatchDiscriminator {
    /// C64 (no BN), then Conv-BN blocks; LeakyReLU 0.2 after each.
    pub layers: Vec<DownBlock>,
    /// The final 1-channel convolution (logits).
    pub out: Conv2d,
}

impl PatchDiscriminator {
    /// Patch logits `[B, 1, h, w]` of an image `[B, in, H, W]` and a map `[B, out, H, W]`.
    pub fn forward(&self, image: Tensor<4>, map: Tensor<4>) -> Tensor<4> {
        let mut x = Tensor::cat(vec![image, map], 1);
        for l in &self.layers {
            x = leaky_relu(l.forward(x), LEAKY_SLOPE);
        }
        self.out.forward(x)
    }
}

/// Mean binary cross-entropy of logits `z` against a constant target `y` ∈ {0, 1}, in the
/// stable form max(z, 0) − z·y + log(1 + e^−|z|) (PyTorch's `BCEWithLogitsLoss`).
pub fn bce_with_logits(z: Tensor<4>, y: f64) -> Tensor<1> {
    let stable = relu(z.clone()) - z.clone().mul_scalar(y) + z.abs().neg().exp().log1p();
    stable.mean()
}

/// The discriminator's loss, halved as in Pix2Pix: ½ [BCE(D(x, y), 1) + BCE(D(x, G(x)), 0)].
pub fn discriminator_loss(real_logits: Tensor<4>, fake_logits: Tensor<4>) -> Tensor<1> {
    (bce_with_logits(real_logits, 1.0) + bce_with_logits(fake_logits, 0.0)).mul_scalar(0.5)
}

/// The generator's loss: non-saturating BCE(D(x, G(x)), 1) + λ · mean |G(x) − y|; returns
/// (total, adversarial, L1).
pub fn generator_loss(
    fake_logits: Tensor<4>,
    fake: Tensor<4>,
    target: Tensor<4>,
    lambda: f64,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let adv = bce_with_logits(fake_logits, 1.0);
    let l1 = (fake - target).abs().mean();
    (adv.clone() + l1.clone().mul_scalar(lambda), adv, l1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn tiny_shapes() {
        let d = Device::flex();
        let cfg = Pix2PixConfig::tiny();
        let g = cfg.init_generator(&d);
        let dis = cfg.init_discriminator(&d);
        let x = Tensor::<4>::random([2, 3, 32, 96], Distribution::Uniform(-1.0, 1.0), &d);
        let y = g.forward(x.clone());
        assert_eq!(y.dims(), [2, 1, 32, 96]);
        let v = y.clone().into_data().try_to_vec::<f32>().unwrap();
        assert!(v.iter().all(|v| v.abs() <= 1.0));
        assert_eq!(dis.forward(x, y).dims(), [2, 1, 2, 10]);
    }

    /// Trainable parameters (BatchNorm statistics excluded, as PyTorch counts) and the patch
    /// grid equal the PyTorch twin's (`bench/gmd_twin.py --params`).
    #[test]
    fn parameter_counts_equal_the_twins() {
        let twin: serde_json::Value =
            serde_json::from_str(include_str!("../tests/data/gmd_twin_params.json")).unwrap();
        let d = Device::flex();
        for cfg in [Pix2PixConfig::tiny(), Pix2PixConfig::paper()] {
            let t = &twin[format!("pix2pix_{}", cfg.name)];
            let g = cfg.init_generator(&d);
            let dis = cfg.init_discriminator(&d);
            assert_eq!(
                crate::trainable_params(&g) as u64,
                t["generator"].as_u64().unwrap(),
                "{}",
                cfg.name
            );
            assert_eq!(
                crate::trainable_params(&dis) as u64,
                t["discriminator"].as_u64().unwrap(),
                "{}",
                cfg.name
            );
            if cfg.name == "tiny" {
                let [h, w] = cfg.input;
                let x = Tensor::<4>::zeros([2, 3, h, w], &d);
                let p = dis.forward(x.clone(), g.forward(x)).dims();
                assert_eq!(
                    [p[2] as u64, p[3] as u64],
                    [
                        t["patch"][0].as_u64().unwrap(),
                        t["patch"][1].as_u64().unwrap()
                    ]
                );
            }
        }
    }

    #[test]
    fn paper_discriminator_is_the_papers_cb_stack() {
        let d = Device::flex();
        let cfg = Pix2PixConfig::paper();
        let dis = cfg.init_discriminator(&d);
        let widths: Vec<usize> = dis.layers.iter().map(|l| l.conv.weight.dims()[0]).collect();
        assert_eq!(widths, [64, 128, 256, 512, 512, 512]);
        assert!(dis.layers[0].norm.is_none() && dis.layers[1..].iter().all(|l| l.norm.is_some()));
        let g = cfg.init_generator(&d);
        let drops: Vec<bool> = g.up.iter().map(|u| u.dropout.is_some()).collect();
        // up[k] mirrors encoder level k; the three levels next to the bottleneck have dropout.
        assert_eq!(drops, [false, false, false, false, true, true, true, false]);
    }

    fn scalar(t: Tensor<1>) -> f64 {
        t.into_data().try_to_vec::<f32>().unwrap()[0] as f64
    }

    #[test]
    fn bce_with_logits_by_hand() {
        let d = Device::flex();
        let z = Tensor::<1>::from_floats([0.0, 2.0], &d).reshape([1, 1, 1, 2]);
        // BCE(0, 1) = ln 2; BCE(2, 1) = ln(1 + e^−2).
        let want = ((2f64.ln()) + (1.0 + (-2f64).exp()).ln()) / 2.0;
        let got = scalar(bce_with_logits(z.clone(), 1.0));
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        // BCE(z, 0) = BCE(−z, 1).
        let got0 = scalar(bce_with_logits(z.clone(), 0.0));
        let got1 = scalar(bce_with_logits(z.neg(), 1.0));
        assert!((got0 - got1).abs() < 1e-6);
    }
}
