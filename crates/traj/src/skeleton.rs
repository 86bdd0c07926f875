//! The skeleton branch of Lee's (2021/22) fusion: a small skeleton-sequence graph convolutional network
//! over the 17 COCO keypoints whose class-score vector is mapped into Social-LSTM's initial hidden
//! state (see [`crate::social`]).
//!
//! Seed 001 used CTR-GCN (pre-trained for NTU action classes). This is the same shape of model,
//! ST-GCN style and much smaller, since it trains with the predictor rather than on NTU:
//! per block, a **spatial graph convolution** `X ← Â X` over the joints with the normalised
//! adjacency `Â = D^{-1/2}(A + I)D^{-1/2}` of the COCO skeleton followed by a 1×1 channel mix,
//! ReLU, then a **temporal convolution** (kernel `temporal_kernel` frames, per joint), ReLU.
//! Global average pooling over frames and joints and a linear layer give `classes` scores (the
//! logits, not a softmax: a softmax would turn "no skeleton" into a uniform, non-zero vector).
//!
//! No layer has a bias, so an all-zero input — how a pedestrian without a detected skeleton is
//! encoded — gives an all-zero score vector, and the fusion adds nothing for them.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

/// Number of COCO keypoints.
pub const COCO_JOINTS: usize = 17;

/// The COCO-17 skeleton's bones (0-based keypoint indices: 0 nose, 1–2 eyes, 3–4 ears,
/// 5–6 shoulders, 7–8 elbows, 9–10 wrists, 11–12 hips, 13–14 knees, 15–16 ankles), as in
/// `pycocotools`' `skeleton` list.
pub const COCO_BONES: [(usize, usize); 19] = [
    (15, 13),
    (13, 11),
    (16, 14),
    (14, 12),
    (11, 12),
    (5, 11),
    (6, 12),
    (5, 6),
    (5, 7),
    (6, 8),
    (7, 9),
    (8, 10),
    (1, 2),
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
    (3, 5),
    (4, 6),
];

/// `Â = D^{-1/2}(A + I)D^{-1/2}` of the COCO skeleton, row-major `[17, 17]`.
pub fn coco_adjacency() -> Vec<f32> {
    let v = COCO_JOINTS;
    let mut a = vec![0f32; v * v];
    for i in 0..v {
        a[i * v + i] = 1.0;
    }
    for &(i, j) in &COCO_BONES {
        a[i * v + j] = 1.0;
        a[j * v + i] = 1.0;
    }
    let deg: Vec<f32> = (0..v).map(|i| a[i * v..(i + 1) * v].iter().sum()).collect();
    for i in 0..v {
        for j in 0..v {
            a[i * v + j] /= (deg[i] * deg[j]).sqrt();
        }
    }
    a
}

/// Sizes of a [`SkeletonGcn`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkeletonGcnConfig {
    /// Frames per skeleton sequence (Lee 2021/22: 15).
    pub frames: usize,
    /// Channels per joint in the input (x, y, confidence = 3).
    pub in_channels: usize,
    /// Output channels of each block.
    pub channels: Vec<usize>,
    /// Temporal kernel in frames (odd).
    pub temporal_kernel: usize,
    /// Length of the class-score vector (Lee 2021/22: NTU's 60 actions).
    pub classes: usize,
}

impl Default for SkeletonGcnConfig {
    fn default() -> Self {
        SkeletonGcnConfig {
            frames: 15,
            in_channels: 3,
            channels: vec![32, 64],
            temporal_kernel: 5,
            classes: 60,
        }
    }
}

impl SkeletonGcnConfig {
    /// Builds the network on `device`.
    pub fn init(&self, device: &Device) -> SkeletonGcn {
        let mut blocks = Vec::new();
        let mut c_in = self.in_channels;
        let p = self.temporal_kernel / 2;
        for &c_out in &self.channels {
            blocks.push(GcnBlock {
                spatial: Conv2dConfig::new([c_in, c_out], [1, 1])
                    .with_bias(false)
                    .init(device),
                temporal: Conv2dConfig::new([c_out, c_out], [self.temporal_kernel, 1])
                    .with_padding(PaddingConfig2d::Explicit(p, 0, p, 0))
                    .with_bias(false)
                    .init(device),
            });
            c_in = c_out;
        }
        SkeletonGcn {
            blocks,
            head: LinearConfig::new(c_in, self.classes)
                .with_bias(false)
                .init(device),
            frames: self.frames,
            in_channels: self.in_channels,
        }
    }
}

/// One spatial-graph + temporal convolution block.
#[derive(Module, Debug)]
pub struct GcnBlock {
    /// 1×1 channel mix after the graph aggregation (`W` in `Â X W`).
    pub spatial: Conv2d,
    /// Temporal convolution over frames, per joint.
    pub temporal: Conv2d,
}

/// The skeleton-sequence GCN (see the module documentation).
#[derive(Module, Debug)]
pub struct SkeletonGcn {
    /// The blocks.
    pub blocks: Vec<GcnBlock>,
    /// Pooled features → class scores.
    pub head: Linear,
    /// Frames per sequence.
    pub frames: usize,
    /// Input channels per joint.
    pub in_channels: usize,
}

impl SkeletonGcn {
    /// Class scores `[n, classes]` of skeleton sequences `x` `[n, C, T, 17]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let device = x.device();
        let v = COCO_JOINTS;
        let a = Tensor::<2>::from_data(TensorData::new(coco_adjacency(), [v, v]), &device);
        let mut x = x;
        for b in &self.blocks {
            let [n, c, t, _] = x.dims();
            // X Â over the joint axis (Â is symmetric, so left or right makes no difference).
            let agg = x
                .reshape([n * c * t, v])
                .matmul(a.clone())
                .reshape([n, c, t, v]);
            let y = relu(b.spatial.forward(agg));
            x = relu(b.temporal.forward(y));
        }
        let [n, c, t, _] = x.dims();
        let pooled = x.reshape([n, c, t * v]).mean_dim(2).reshape([n, c]);
        self.head.forward(pooled)
    }

    /// The input tensor `[n, C, T, 17]` from per-agent sequences laid out `[T, 17, C]` row-major
    /// (as pose estimators write them); `None` is an all-zero sequence.
    pub fn input_tensor<'a>(
        &self,
        seqs: impl Iterator<Item = Option<&'a [f32]>>,
        device: &Device,
    ) -> Tensor<4> {
        let (t, v, c) = (self.frames, COCO_JOINTS, self.in_channels);
        let per = t * v * c;
        let mut data = Vec::new();
        let mut n = 0;
        for s in seqs {
            match s {
                Some(s) => {
                    assert_eq!(s.len(), per, "skeleton sequence must be [{t}, {v}, {c}]");
                    data.extend_from_slice(s);
                }
                None => data.extend(std::iter::repeat_n(0f32, per)),
            }
            n += 1;
        }
        Tensor::<4>::from_data(TensorData::new(data, [n, t, v, c]), device).permute([0, 3, 1, 2])
    }
}
