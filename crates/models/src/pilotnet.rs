//! PilotNet (Bojarski et al. 2016, Fig. 4), the imitation network of the gaze-modulated-dropout
//! paper (Liu et al., TNNLS 2020, §III-C): five convolutions and four fully connected layers,
//! ReLU, input 66×200, one steering output in [−1, 1].
//!
//! | layer | shape (3@66×200 in) |
//! |---|---|
//! | conv1 24@5×5 s2, ReLU, *gaze-modulated dropout* | 24@31×98 |
//! | conv2 36@5×5 s2, ReLU, *gaze-modulated dropout* | 36@14×47 |
//! | conv3 48@5×5 s2, ReLU | 48@5×22 |
//! | conv4 64@3×3 s1, ReLU | 64@3×20 |
//! | conv5 64@3×3 s1, ReLU | 64@1×18 → 1152 |
//! | fc1 1152→100, fc2 100→50, fc3 50→10 (ReLU), fc4 10→1 | 1 |
//!
//! Bojarski's figure lists a 1164-wide layer while its text says three FC layers; the TNNLS
//! paper says four FC layers, which 1152→100→50→10→1 is: 252,219 parameters with RGB input
//! (Bojarski: "250 thousand parameters"). The output is linear (clamped to [−1, 1] only when
//! acting), trained with MSE as PilotNet. Weights N(0, 0.02), biases 0, as the paper ("the same
//! way as the gaze network", i.e. Pix2Pix's init). Dropout sits on the post-ReLU activations of
//! conv1 and conv2, where the paper's layer search put it (Fig. 3). The network takes inputs
//! already normalised (the data pipeline owns the per-channel statistics).

use burn::module::{Flag, Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

use crate::gmd::{modulate, DropoutPass, DropoutScaling, Keep};

/// The paper's (and Pix2Pix's) weight initialisation, N(0, 0.02).
pub const INIT_STD: f64 = 0.02;

/// PilotNet's input, `[height, width]`.
pub const PILOTNET_INPUT: [usize; 2] = [66, 200];

/// Shapes of a PilotNet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PilotNetConfig {
    /// Input channels: 3 (RGB) for every variant except gaze-as-input, which stacks the
    /// grayscale frame and grayscale × gaze map (2).
    pub in_channels: usize,
    /// Standard (the paper's) or inverted dropout.
    pub scaling: DropoutScaling,
}

impl PilotNetConfig {
    /// RGB input, standard dropout.
    pub fn rgb() -> Self {
        PilotNetConfig {
            in_channels: 3,
            scaling: DropoutScaling::Standard,
        }
    }

    /// The gaze-as-input variant's two channels (gray, gray · G).
    pub fn gaze_input() -> Self {
        PilotNetConfig {
            in_channels: 2,
            ..Self::rgb()
        }
    }

    /// A PilotNet with N(0, 0.02) weights and zero biases, drawn from the device's RNG.
    pub fn init(&self, device: &Device) -> PilotNet {
        let normal = Initializer::Normal {
            mean: 0.0,
            std: INIT_STD,
        };
        let conv = |c_in: usize, c_out: usize, k: usize, s: usize| {
            let mut c = Conv2dConfig::new([c_in, c_out], [k, k])
                .with_stride([s, s])
                .with_initializer(normal.clone())
                .init(device);
            c.bias = c.bias.map(|_| Initializer::Zeros.init([c_out], device));
            c
        };
        let fc = |d_in: usize, d_out: usize| {
            let mut l = LinearConfig::new(d_in, d_out)
                .with_initializer(normal.clone())
                .init(device);
            l.bias = l.bias.map(|_| Initializer::Zeros.init([d_out], device));
            l
        };
        PilotNet {
            conv1: conv(self.in_channels, 24, 5, 2),
            conv2: conv(24, 36, 5, 2),
            conv3: conv(36, 48, 5, 2),
            conv4: conv(48, 64, 3, 1),
            conv5: conv(64, 64, 3, 1),
            fc1: fc(1152, 100),
            fc2: fc(100, 50),
            fc3: fc(50, 10),
            fc4: fc(10, 1),
            inverted: self.scaling == DropoutScaling::Inverted,
            training: Param::from_bool(true),
        }
    }
}

/// PilotNet with gaze-modulated dropout after conv1 and conv2.
#[derive(Module, Debug)]
pub struct PilotNet {
    /// 24@5×5, stride 2.
    pub conv1: Conv2d,
    /// 36@5×5, stride 2.
    pub conv2: Conv2d,
    /// 48@5×5, stride 2.
    pub conv3: Conv2d,
    /// 64@3×3.
    pub conv4: Conv2d,
    /// 64@3×3.
    pub conv5: Conv2d,
    /// 1152 → 100.
    pub fc1: Linear,
    /// 100 → 50.
    pub fc2: Linear,
    /// 50 → 10.
    pub fc3: Linear,
    /// 10 → 1 (linear output).
    pub fc4: Linear,
    /// Inverted instead of standard dropout (the ablation).
    pub inverted: bool,
    /// Training flag, as Burn's `Dropout`: masks are sampled only on an autodiff device with
    /// the flag set (a model loaded for inference computes the expectation).
    pub training: Param<Flag>,
}

/// The activations a forward pass exposes (Grad-CAM reads conv2's).
#[derive(Debug, Clone)]
pub struct PilotNetOutput {
    /// Steering, `[B, 1]`, unclamped.
    pub steering: Tensor<2>,
    /// conv2's activation after ReLU and dropout, `[B, 36, 14, 47]`.
    pub conv2: Tensor<4>,
}

impl PilotNet {
    fn scaling(&self) -> DropoutScaling {
        if self.inverted {
            DropoutScaling::Inverted
        } else {
            DropoutScaling::Standard
        }
    }

    /// The pass a plain [`PilotNet::forward`] uses: masks in training, expectation otherwise.
    pub fn default_pass(&self, x: &Tensor<4>) -> DropoutPass {
        if self.training.is_enabled() && x.device().is_autodiff() {
            DropoutPass::Sample
        } else {
            DropoutPass::Expectation
        }
    }

    /// Steering `[B, 1]` of normalised images `[B, C, 66, 200]`.
    pub fn forward(&self, x: Tensor<4>, keep: &Keep) -> Tensor<2> {
        let pass = self.default_pass(&x);
        self.forward_pass(x, keep, pass).steering
    }

    /// The forward pass with an explicit dropout pass (MC dropout samples masks at test time).
    pub fn forward_pass(&self, x: Tensor<4>, keep: &Keep, pass: DropoutPass) -> PilotNetOutput {
        let s = self.scaling();
        let x = modulate(relu(self.conv1.forward(x)), keep, pass, s);
        let a2 = modulate(relu(self.conv2.forward(x)), keep, pass, s);
        PilotNetOutput {
            steering: self.head_from_conv2(a2.clone()),
            conv2: a2,
        }
    }

    /// The network above conv2 (conv3 … fc4), from conv2's activation: Grad-CAM differentiates
    /// the steering with respect to that activation.
    pub fn head_from_conv2(&self, a2: Tensor<4>) -> Tensor<2> {
        let x = relu(self.conv3.forward(a2));
        let x = relu(self.conv4.forward(x));
        let x = relu(self.conv5.forward(x));
        let [b, c, h, w] = x.dims();
        let x = x.reshape([b, c * h * w]);
        let x = relu(self.fc1.forward(x));
        let x = relu(self.fc2.forward(x));
        let x = relu(self.fc3.forward(x));
        self.fc4.forward(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn shapes_and_parameter_counts_are_pilotnets() {
        let d = Device::flex();
        let net = PilotNetConfig::rgb().init(&d);
        assert_eq!(net.num_params(), 252_219);
        assert_eq!(PilotNetConfig::gaze_input().init(&d).num_params(), 251_619);
        // … and equal the PyTorch twin's (`bench/gmd_twin.py --params`).
        let twin: serde_json::Value =
            serde_json::from_str(include_str!("../tests/data/gmd_twin_params.json")).unwrap();
        assert_eq!(twin["pilotnet_rgb"], 252_219);
        assert_eq!(twin["pilotnet_gaze_input"], 251_619);
        let x = Tensor::<4>::random([2, 3, 66, 200], Distribution::Normal(0.0, 1.0), &d);
        let a1 = relu(net.conv1.forward(x.clone()));
        assert_eq!(a1.dims(), [2, 24, 31, 98]);
        let a2 = relu(net.conv2.forward(a1));
        assert_eq!(a2.dims(), [2, 36, 14, 47]);
        let a3 = net.conv3.forward(a2);
        assert_eq!(a3.dims(), [2, 48, 5, 22]);
        let a4 = net.conv4.forward(a3);
        assert_eq!(a4.dims(), [2, 64, 3, 20]);
        assert_eq!(net.conv5.forward(a4).dims(), [2, 64, 1, 18]);
        let y = net.forward(x, &Keep::Uniform(0.1));
        assert_eq!(y.dims(), [2, 1]);
        assert!(y
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
            .iter()
            .all(|v| v.is_finite()));
    }
}
