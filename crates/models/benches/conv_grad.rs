//! The vendored flex convolution gradients (issue 14, `docs/upstream.md`) against Burn's generic
//! implementation, on PilotNet's five convolutions at batch 128 (the gaze-modulated-dropout
//! policy, 66×200 input; 5×5 stride 2 then 3×3 stride 1, no padding), and the forward pass for
//! scale:
//!
//! - `conv_grad/weight/{fast,generic}/LAYER`: `conv2d_weight_backward`;
//! - `conv_grad/input/{fast,generic}/LAYER`: `conv2d_x_backward` (flex keeps the generic input
//!   gradient for dense convolutions, so the two should match);
//! - `conv_grad/forward/LAYER`: `conv2d`.
//!
//! - `conv_grad/pix2pix/{forward,weight,input}/LAYER`: the same three for Pix2Pix tiny's
//!   convolutions at batch 16 (4×4 stride 2, padding 1; `eN` the encoder and discriminator's
//!   down-sampling layers, `dN` the decoder's transposed convolutions, whose forward, weight and
//!   input gradients are `conv_transpose2d`, `conv_transpose2d_weight_backward` and
//!   `conv_transpose2d_x_backward`).
//!
//! - `conv_grad/efficientnet/{plane,rows}/LAYER`: the depthwise weight and input gradients
//!   together on EfficientNet-B0's depthwise layers as the paper preset runs them (104 frames
//!   of 64×85; `kK_sS_C_HxW` names kernel, stride, channels and input map), by flex's plane
//!   kernels (what `conv2d_*_backward` choose) and by the row kernels they replaced;
//! - `random/bernoulli/{flex,burn_std}`: a dropout mask of 2²⁰ elements, flex's `float_random`
//!   against burn-std's `TensorData::random` (the same values, `crates/models/tests/kernels.rs`).
//!
//! `cargo bench --workspace --bench conv_grad`.

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use burn_backend::ops::{ConvOptions, ModuleOps};
use burn_backend::TensorData;
use burn_flex::ops::conv_backward::{
    conv2d_weight_backward_generic, conv2d_x_backward_generic, depthwise_grads_row_kernel,
};
use burn_flex::{Flex, FlexTensor};
use criterion::{criterion_group, Criterion, SamplingMode};
use std::time::Duration;

/// Deterministic values in [-1, 1).
fn tensor(shape: &[usize]) -> FlexTensor {
    let n: usize = shape.iter().product();
    let v: Vec<f32> = (0..n)
        .map(|i| ((i * 7919 % 1000) as f32) / 500.0 - 1.0)
        .collect();
    FlexTensor::from_data(TensorData::new(v, shape.to_vec()))
}

/// PilotNet's convolutions: (c_in, h, w, c_out, kernel, stride).
const PILOTNET: [(usize, usize, usize, usize, usize, usize); 5] = [
    (3, 66, 200, 24, 5, 2),
    (24, 31, 98, 36, 5, 2),
    (36, 14, 47, 48, 5, 2),
    (48, 5, 22, 64, 3, 1),
    (64, 3, 20, 64, 3, 1),
];

fn conv_grad(c: &mut Criterion) {
    let mut g = c.benchmark_group("conv_grad");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .measurement_time(Duration::from_secs(3));
    for (i, (ci, h, w, co, k, s)) in PILOTNET.into_iter().enumerate() {
        let name = format!("conv{}", i + 1);
        let (oh, ow) = ((h - k) / s + 1, (w - k) / s + 1);
        let x = tensor(&[128, ci, h, w]);
        let wt = tensor(&[co, ci, k, k]);
        let dy = tensor(&[128, co, oh, ow]);
        let o = ConvOptions::new([s, s], [0, 0], [1, 1], 1);
        g.bench_function(format!("weight/fast/{name}"), |b| {
            b.iter(|| Flex::conv2d_weight_backward(x.clone(), wt.clone(), dy.clone(), o.clone()));
        });
        g.bench_function(format!("weight/generic/{name}"), |b| {
            b.iter(|| conv2d_weight_backward_generic(x.clone(), wt.clone(), dy.clone(), o.clone()));
        });
        g.bench_function(format!("input/fast/{name}"), |b| {
            b.iter(|| Flex::conv2d_x_backward(x.clone(), wt.clone(), dy.clone(), o.clone()));
        });
        g.bench_function(format!("input/generic/{name}"), |b| {
            b.iter(|| conv2d_x_backward_generic(x.clone(), wt.clone(), dy.clone(), o.clone()));
        });
        g.bench_function(format!("forward/{name}"), |b| {
            b.iter(|| Flex::conv2d(x.clone(), wt.clone(), None, o.clone()));
        });
    }
    g.finish();
}

/// Pix2Pix tiny's down-sampling convolutions (c_in, h, w, c_out) and transposed up-sampling
/// ones (c_in, h, w, c_out) at 32×96, all 4×4 stride 2 padding 1.
const PIX2PIX_DOWN: [(usize, usize, usize, usize); 4] = [
    (3, 32, 96, 32),
    (32, 16, 48, 64),
    (64, 8, 24, 128),
    (128, 4, 12, 256),
];
const PIX2PIX_UP: [(usize, usize, usize, usize); 4] = [
    (256, 2, 6, 128),
    (256, 4, 12, 64),
    (128, 8, 24, 32),
    (64, 16, 48, 1),
];

fn pix2pix(c: &mut Criterion) {
    use burn_backend::ops::ConvTransposeOptions;
    let mut g = c.benchmark_group("conv_grad/pix2pix");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .measurement_time(Duration::from_secs(2));
    let o = ConvOptions::new([2, 2], [1, 1], [1, 1], 1);
    for (i, (ci, h, w, co)) in PIX2PIX_DOWN.into_iter().enumerate() {
        let name = format!("e{}", i + 1);
        let x = tensor(&[16, ci, h, w]);
        let wt = tensor(&[co, ci, 4, 4]);
        let dy = tensor(&[16, co, h / 2, w / 2]);
        g.bench_function(format!("forward/{name}"), |b| {
            b.iter(|| Flex::conv2d(x.clone(), wt.clone(), None, o.clone()));
        });
        g.bench_function(format!("weight/{name}"), |b| {
            b.iter(|| Flex::conv2d_weight_backward(x.clone(), wt.clone(), dy.clone(), o.clone()));
        });
        g.bench_function(format!("input/{name}"), |b| {
            b.iter(|| Flex::conv2d_x_backward(x.clone(), wt.clone(), dy.clone(), o.clone()));
        });
    }
    let t = ConvTransposeOptions::new([2, 2], [1, 1], [0, 0], [1, 1], 1);
    for (i, (ci, h, w, co)) in PIX2PIX_UP.into_iter().enumerate() {
        let name = format!("d{}", i + 1);
        let x = tensor(&[16, ci, h, w]);
        let wt = tensor(&[ci, co, 4, 4]);
        let dy = tensor(&[16, co, h * 2, w * 2]);
        g.bench_function(format!("forward/{name}"), |b| {
            b.iter(|| Flex::conv_transpose2d(x.clone(), wt.clone(), None, t.clone()));
        });
        g.bench_function(format!("weight/{name}"), |b| {
            b.iter(|| {
                Flex::conv_transpose2d_weight_backward(x.clone(), wt.clone(), dy.clone(), t.clone())
            });
        });
        g.bench_function(format!("input/{name}"), |b| {
            b.iter(|| Flex::conv_transpose2d_x_backward(wt.clone(), dy.clone(), t.clone()));
        });
    }
    g.finish();
}

/// EfficientNet-B0's depthwise layers at the paper preset's 64×85 input: (kernel, stride,
/// channels, input height, input width), "same" padding.
const B0_DEPTHWISE: [(usize, usize, usize, usize, usize); 7] = [
    (3, 1, 32, 32, 43),
    (3, 2, 96, 32, 43),
    (3, 1, 144, 16, 22),
    (5, 2, 144, 16, 22),
    (5, 1, 240, 8, 11),
    (3, 1, 480, 4, 6),
    (5, 1, 1152, 2, 3),
];

fn efficientnet(c: &mut Criterion) {
    let mut g = c.benchmark_group("conv_grad/efficientnet");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .measurement_time(Duration::from_secs(2));
    for (k, s, ch, h, w) in B0_DEPTHWISE {
        let name = format!("k{k}_s{s}_{ch}_{h}x{w}");
        let o = ConvOptions::new([s, s], [k / 2, k / 2], [1, 1], ch);
        let (oh, ow) = ((h + 2 * (k / 2) - k) / s + 1, (w + 2 * (k / 2) - k) / s + 1);
        let x = tensor(&[104, ch, h, w]);
        let wt = tensor(&[ch, 1, k, k]);
        let dy = tensor(&[104, ch, oh, ow]);
        g.bench_function(format!("plane/{name}"), |b| {
            b.iter(|| {
                (
                    Flex::conv2d_weight_backward(x.clone(), wt.clone(), dy.clone(), o.clone()),
                    Flex::conv2d_x_backward(x.clone(), wt.clone(), dy.clone(), o.clone()),
                )
            });
        });
        g.bench_function(format!("rows/{name}"), |b| {
            b.iter(|| depthwise_grads_row_kernel(x.clone(), wt.clone(), dy.clone(), o.clone()));
        });
    }
    g.finish();
}

fn random(c: &mut Criterion) {
    use burn_backend::ops::FloatTensorOps;
    use burn_backend::{Backend, Distribution, FloatDType};
    use burn_std::rand::{SeedableRng, StdRng};
    let mut g = c.benchmark_group("random/bernoulli");
    g.sample_size(20);
    let n = 1 << 20;
    let dev = Default::default();
    Flex::seed(&dev, 7);
    g.bench_function("flex", |b| {
        b.iter(|| {
            Flex::float_random(
                [n].into(),
                Distribution::Bernoulli(0.9),
                &dev,
                FloatDType::F32,
            )
        });
    });
    let mut rng = StdRng::seed_from_u64(7);
    g.bench_function("burn_std", |b| {
        b.iter(|| TensorData::random::<f32, _, _>([n], Distribution::Bernoulli(0.9), &mut rng));
    });
    g.finish();
}

criterion_group!(benches, conv_grad, pix2pix, efficientnet, random);
// The `gazenav` binary's allocator settings, applied before the groups run.
gazenav_alloc::criterion_main!(benches);
