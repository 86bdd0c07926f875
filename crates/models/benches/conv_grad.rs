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
//! `cargo bench --workspace --bench conv_grad`.

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use burn_backend::ops::{ConvOptions, ModuleOps};
use burn_backend::TensorData;
use burn_flex::ops::conv_backward::{conv2d_weight_backward_generic, conv2d_x_backward_generic};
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

criterion_group!(benches, conv_grad, pix2pix);
// The `gazenav` binary's allocator settings, applied before the groups run.
gazenav_alloc::criterion_main!(benches);
