//! The policies compared in Table II (Liu et al. 2020, §IV-B) and how each turns a tuple into
//! network input and dropout keep probabilities.

use burn::tensor::{Device, Tensor};
use gazenav_models::gmd::{centre_blob, kp_from_map, DropoutScaling, Keep};
use gazenav_models::pilotnet::PilotNetConfig;
use serde::{Deserialize, Serialize};

use crate::set::{luma, Normalisation, TupleSet, CROP_H, CROP_PX, CROP_W};

/// The paper's dp for uniform dropout, chosen by its search (§III-C.3).
pub const PAPER_DP_UNIFORM: f64 = 0.1;
/// The paper's dp for gaze-modulated (and centre-blob) dropout.
pub const PAPER_DP_GAZE: f64 = 0.7;

/// A policy of Table II.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// PilotNet on RGB, no dropout.
    NoGaze,
    /// PilotNet with uniform dropout after conv1 and conv2.
    UniformDropout,
    /// Gaze as an additional input: grayscale and grayscale × gaze map stacked (2 channels).
    GazeInput,
    /// Gaze-modulated dropout (Eq. 1) after conv1 and conv2.
    GazeDropout,
    /// Dropout modulated by a single Gaussian at the image centre (the control).
    CentreDropout,
}

impl ModelKind {
    /// Every kind, in table order.
    pub const ALL: [ModelKind; 5] = [
        ModelKind::NoGaze,
        ModelKind::UniformDropout,
        ModelKind::GazeInput,
        ModelKind::GazeDropout,
        ModelKind::CentreDropout,
    ];

    /// The name in tables and `results.json`.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::NoGaze => "no_gaze",
            ModelKind::UniformDropout => "uniform_dropout",
            ModelKind::GazeInput => "gaze_input",
            ModelKind::GazeDropout => "gaze_dropout",
            ModelKind::CentreDropout => "centre_dropout",
        }
    }

    /// The kind called `name`.
    pub fn by_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// True for the kinds that read a gaze map.
    pub fn uses_gaze(self) -> bool {
        matches!(self, ModelKind::GazeInput | ModelKind::GazeDropout)
    }
}

/// Where a policy's gaze maps come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum GazeSource {
    /// No gaze.
    None,
    /// The recorded gaze (ground-truth maps).
    Real,
    /// Maps estimated by the Pix2Pix gaze network.
    Estimated,
}

impl GazeSource {
    /// The name in `results.json` (`none`, `real`, `estimated`).
    pub fn name(self) -> &'static str {
        match self {
            GazeSource::None => "none",
            GazeSource::Real => "real",
            GazeSource::Estimated => "estimated",
        }
    }
}

/// One trained policy's definition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Which policy.
    pub kind: ModelKind,
    /// Its gaze maps (`None` for the kinds without gaze).
    pub gaze: GazeSource,
    /// Largest drop probability (ignored by `no_gaze` and `gaze_input`).
    pub dp: f64,
    /// Standard (the paper's) or inverted dropout.
    pub scaling: DropoutScaling,
    /// σ of the centre blob, crop pixels (centre dropout).
    pub centre_sigma_px: f64,
}

impl Variant {
    /// `kind` with the paper's dp, standard dropout, and the centre blob's σ.
    pub fn paper(kind: ModelKind, gaze: GazeSource, centre_sigma_px: f64) -> Self {
        let dp = match kind {
            ModelKind::NoGaze | ModelKind::GazeInput => 0.0,
            ModelKind::UniformDropout => PAPER_DP_UNIFORM,
            ModelKind::GazeDropout | ModelKind::CentreDropout => PAPER_DP_GAZE,
        };
        let gaze = if kind.uses_gaze() {
            gaze
        } else {
            GazeSource::None
        };
        Variant {
            kind,
            gaze,
            dp,
            scaling: DropoutScaling::Standard,
            centre_sigma_px,
        }
    }

    /// A short label, e.g. `gaze_dropout-estimated`.
    pub fn label(&self) -> String {
        match self.gaze {
            GazeSource::None => self.kind.name().to_string(),
            g => format!("{}-{}", self.kind.name(), g.name()),
        }
    }

    /// The PilotNet shape this variant trains.
    pub fn net_config(&self) -> PilotNetConfig {
        let base = match self.kind {
            ModelKind::GazeInput => PilotNetConfig::gaze_input(),
            _ => PilotNetConfig::rgb(),
        };
        PilotNetConfig {
            scaling: self.scaling,
            ..base
        }
    }

    /// Network input `[B, C, 66, 200]` and dropout of tuples `idx`.
    pub fn inputs(
        &self,
        set: &TupleSet,
        idx: &[usize],
        norm: &Normalisation,
        device: &Device,
    ) -> (Tensor<4>, Keep) {
        let b = idx.len();
        let map_of = |i: usize| -> &[u8] {
            match self.gaze {
                GazeSource::Estimated => set
                    .est_map(i)
                    .expect("estimated maps are computed before a policy uses them"),
                _ => set.real_map(i),
            }
        };
        let x = match self.kind {
            ModelKind::GazeInput => {
                let (m, s) = norm.gray;
                let mut v = vec![0f32; b * 2 * CROP_PX];
                for (k, &i) in idx.iter().enumerate() {
                    let (img, map) = (set.image(i), map_of(i));
                    let base = k * 2 * CROP_PX;
                    for p in 0..CROP_PX {
                        let g = luma(&img[3 * p..3 * p + 3]);
                        v[base + p] = (g - m) / s;
                        v[base + CROP_PX + p] = (g * map[p] as f32 / 255.0 - m) / s;
                    }
                }
                Tensor::<1>::from_floats(v.as_slice(), device).reshape([b, 2, CROP_H, CROP_W])
            }
            _ => rgb_tensor(set, idx, norm, device),
        };
        let keep = match self.kind {
            ModelKind::NoGaze | ModelKind::GazeInput => Keep::All,
            ModelKind::UniformDropout => Keep::Uniform(self.dp),
            ModelKind::GazeDropout => {
                let mut v = Vec::with_capacity(b * CROP_PX);
                for &i in idx {
                    v.extend(map_of(i).iter().map(|&m| m as f32 / 255.0));
                }
                let g =
                    Tensor::<1>::from_floats(v.as_slice(), device).reshape([b, 1, CROP_H, CROP_W]);
                Keep::Map(kp_from_map(g, self.dp))
            }
            ModelKind::CentreDropout => {
                let blob = centre_blob(CROP_H, CROP_W, self.centre_sigma_px, device);
                Keep::Map(kp_from_map(blob, self.dp).repeat_dim(0, b))
            }
        };
        (x, keep)
    }
}

/// Normalised RGB crops `[B, 3, 66, 200]` (channel-first).
pub fn rgb_tensor(
    set: &TupleSet,
    idx: &[usize],
    norm: &Normalisation,
    device: &Device,
) -> Tensor<4> {
    let b = idx.len();
    let mut v = vec![0f32; b * 3 * CROP_PX];
    for (k, &i) in idx.iter().enumerate() {
        let img = set.image(i);
        for c in 0..3 {
            let base = (k * 3 + c) * CROP_PX;
            let (m, s) = (norm.mean[c], norm.std[c]);
            for p in 0..CROP_PX {
                v[base + p] = (img[3 * p + c] as f32 / 255.0 - m) / s;
            }
        }
    }
    Tensor::<1>::from_floats(v.as_slice(), device).reshape([b, 3, CROP_H, CROP_W])
}
