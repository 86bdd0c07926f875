//! gazenav models stage: Burn modules and losses. Models take a [`burn::tensor::Device`] chosen
//! at run time ([`device::DeviceChoice`]), so a GPU backend is a build feature and a command-line
//! flag, never a change to model code.
//!
//! - [`efficientnet`]: EfficientNet-B0 as torchvision's, a small CPU variant, patch tokens;
//! - [`torchvision`]: the torchvision → gazenav parameter-name map and `.safetensors` I/O;
//! - [`attention`]: a pre-norm Transformer encoder that keeps attention weights, the attention
//!   map `A_t` compared by the alignment losses, and the KL divergence between two maps;
//! - [`preset`]: the `tiny` and `paper` shapes; [`tokens`]: the shared per-frame tokeniser,
//!   gaze-heatmap CNN, sinusoidal positions and MLP head;
//! - [`gaze_predictor`], [`planner`], [`vint`]: the Gaze Predictor, the Motion Planner and the
//!   ViNT baseline; [`losses`]: the paper's two losses and coverage-based gaze loss;
//! - [`mobilenet`], [`gnm`]: MobileNetV2 as torchvision's, and the GNM baseline on it;
//! - [`salient`]: SalientMaskPred, the per-pedestrian salient scorer;
//! - [`pilotnet`], [`gmd`], [`pix2pix`]: the gaze-modulated-dropout paper's PilotNet policy, its
//!   keep-probability dropout (Eq. 1) and the Pix2Pix gaze network.

#![warn(missing_docs)]

pub mod attention;
pub mod device;
pub mod efficientnet;
pub mod gaze_predictor;
pub mod gmd;
pub mod gnm;
pub mod losses;
pub mod mobilenet;
pub mod pilotnet;
pub mod pix2pix;
pub mod planner;
pub mod preset;
pub mod salient;
pub mod tokens;
pub mod torchvision;
pub mod vint;

pub use attention::{attention_map, kl_divergence, Encoder, EncoderConfig, EncoderOutput, KL_EPS};
pub use device::DeviceChoice;
pub use efficientnet::{
    patch_tokens, trainable_params, EfficientNet, EfficientNetConfig, EfficientNetFeatures,
};
pub use gaze_predictor::{GazeInput, GazeOutput, GazePredictor};
pub use gmd::{kp_from_map, DropoutPass, DropoutScaling, Keep};
pub use gnm::{Gnm, GnmOutput};
pub use mobilenet::{MobileNetV2, MobileNetV2Config};
pub use pilotnet::{PilotNet, PilotNetConfig, PilotNetOutput};
pub use pix2pix::{PatchDiscriminator, Pix2PixConfig, UnetGenerator};
pub use planner::{MaskTokens, MotionPlanner, PlannerInput, PlannerOutput};
pub use preset::ModelPreset;
pub use salient::{SalientInput, SalientMaskPredictor, SALIENT_THRESHOLD};
pub use tokens::FrameBatch;
pub use vint::Vint;
