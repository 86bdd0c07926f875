//! The gaze network (Pix2Pix, `gazenav_models::pix2pix`) trained on (crop, gaze map) tuples
//! through the engine, and its maps: estimated maps for the policies and Table I's KL and CC
//! against the recorded maps, beside the centre-blob reference.
//!
//! One batch is two optimiser steps as Pix2Pix's reference `optimize_parameters`: the
//! discriminator on (x, y) vs (x, G(x) detached), then the generator through the updated D.
//! The generator's forward is recomputed for its step (its dropout draws new masks there; the
//! reference reuses the D step's fake): one extra forward, no change to the objective.

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Gradients, Tensor};
use gazenav_engine::{Loss, Task};
use gazenav_models::pix2pix::{
    discriminator_loss, generator_loss, PatchDiscriminator, Pix2PixConfig, UnetGenerator, L1_LAMBDA,
};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::set::{TupleSet, CROP_H, CROP_PX, CROP_W};

/// The paper's gaze-network batch size.
pub const PAPER_BATCH: usize = 16;

/// Generator and discriminator, trained together.
#[derive(Module, Debug)]
pub struct GazeNet {
    /// U-Net generator.
    pub g: UnetGenerator,
    /// Conditional PatchGAN discriminator.
    pub d: PatchDiscriminator,
}

impl GazeNet {
    /// Both networks of `cfg`, generator first, from the device RNG.
    pub fn init(cfg: &Pix2PixConfig, device: &Device) -> Self {
        GazeNet {
            g: cfg.init_generator(device),
            d: cfg.init_discriminator(device),
        }
    }
}

fn resize(x: Tensor<4>, size: [usize; 2]) -> Tensor<4> {
    let [_, _, h, w] = x.dims();
    if [h, w] == size {
        return x;
    }
    interpolate(
        x,
        InterpolateOptions::new(InterpolateMode::Bilinear)
            .with_align_corners(false)
            .with_output_size(size),
    )
}

/// Crops of tuples `idx` as the generator's input: RGB in [−1, 1] (Pix2Pix's scaling), resized
/// to the preset's input.
pub fn gaze_net_input(
    set: &TupleSet,
    idx: &[usize],
    size: [usize; 2],
    device: &Device,
) -> Tensor<4> {
    let b = idx.len();
    let mut v = vec![0f32; b * 3 * CROP_PX];
    for (k, &i) in idx.iter().enumerate() {
        let img = set.image(i);
        for c in 0..3 {
            for p in 0..CROP_PX {
                v[(k * 3 + c) * CROP_PX + p] = img[3 * p + c] as f32 / 127.5 - 1.0;
            }
        }
    }
    resize(
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([b, 3, CROP_H, CROP_W]),
        size,
    )
}

/// Recorded maps of tuples `idx` at `size`, in [0, 1].
pub fn real_maps(set: &TupleSet, idx: &[usize], size: [usize; 2], device: &Device) -> Tensor<4> {
    let mut v = Vec::with_capacity(idx.len() * CROP_PX);
    for &i in idx {
        v.extend(set.real_map(i).iter().map(|&m| m as f32 / 255.0));
    }
    resize(
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([idx.len(), 1, CROP_H, CROP_W]),
        size,
    )
}

/// A batch: inputs and targets (2G − 1, the Tanh range).
pub struct GanBatch {
    /// Generator input.
    pub x: Tensor<4>,
    /// Target map in [−1, 1].
    pub y: Tensor<4>,
}

/// Pix2Pix training on the gaze-network tuples.
pub struct GazeNetTask<'a> {
    /// The tuples.
    pub set: &'a TupleSet,
    /// Training tuples (the balanced subset).
    pub train: Vec<usize>,
    /// Shapes.
    pub cfg: Pix2PixConfig,
    /// Tuples per batch (the paper: 16).
    pub batch_size: usize,
}

impl Task for GazeNetTask<'_> {
    type Model = GazeNet;
    type Plan = Vec<usize>;
    type Batch = GanBatch;

    fn plan(&self, stream_seed: u64) -> Vec<Vec<usize>> {
        let mut idx = self.train.clone();
        idx.shuffle(&mut ChaCha8Rng::seed_from_u64(stream_seed));
        idx.chunks(self.batch_size.max(1))
            .map(<[usize]>::to_vec)
            .collect()
    }

    fn batch(&self, plan: &Vec<usize>, device: &Device) -> GanBatch {
        GanBatch {
            x: gaze_net_input(self.set, plan, self.cfg.input, device),
            y: real_maps(self.set, plan, self.cfg.input, device)
                .mul_scalar(2.0)
                .sub_scalar(1.0),
        }
    }

    fn loss(&self, model: &GazeNet, batch: &GanBatch) -> Loss {
        self.step_loss(model, batch, 1)
    }

    fn steps_per_batch(&self) -> usize {
        2
    }

    fn step_loss(&self, model: &GazeNet, batch: &GanBatch, k: usize) -> Loss {
        let fake = model.g.forward(batch.x.clone());
        if k == 0 {
            let real = model.d.forward(batch.x.clone(), batch.y.clone());
            let fake = model.d.forward(batch.x.clone(), fake.detach());
            let l = discriminator_loss(real, fake);
            Loss {
                total: l.clone(),
                terms: vec![("d", l)],
            }
        } else {
            let logits = model.d.forward(batch.x.clone(), fake.clone());
            let (total, adv, l1) = generator_loss(logits, fake, batch.y.clone(), L1_LAMBDA);
            Loss {
                total,
                terms: vec![("g_gan", adv), ("g_l1", l1)],
            }
        }
    }

    fn step_gradients(&self, model: &GazeNet, grads: Gradients, k: usize) -> GradientsParams {
        if k == 0 {
            GradientsParams::from_grads(grads, &model.d)
        } else {
            GradientsParams::from_grads(grads, &model.g)
        }
    }
}

/// Estimated maps of tuples `idx` at crop resolution (66×200), peak-normalised to 255 like the
/// recorded ones, from the generator at test time (no dropout: the network is on an inference
/// device). Runs in chunks of `chunk`.
pub fn estimate_maps(
    g: &UnetGenerator,
    cfg: &Pix2PixConfig,
    set: &TupleSet,
    idx: &[usize],
    chunk: usize,
    device: &Device,
) -> Vec<Vec<u8>> {
    let mut out = Vec::with_capacity(idx.len());
    for c in idx.chunks(chunk.max(1)) {
        let y = g.forward(gaze_net_input(set, c, cfg.input, device));
        let y = resize(
            y.add_scalar(1.0).div_scalar(2.0).clamp(0.0, 1.0),
            [CROP_H, CROP_W],
        );
        let v = y.into_data().try_to_vec::<f32>().expect("f32");
        for m in v.chunks(CROP_PX) {
            let max = m.iter().cloned().fold(0f32, f32::max);
            let scale = if max > 0.0 { 255.0 / max } else { 0.0 };
            out.push(m.iter().map(|&x| (x * scale).round() as u8).collect());
        }
    }
    out
}

/// Generator output in [0, 1] at the preset's resolution, flattened per tuple (Table I scores
/// maps at the network's resolution).
pub fn predicted_maps(
    g: &UnetGenerator,
    cfg: &Pix2PixConfig,
    set: &TupleSet,
    idx: &[usize],
    chunk: usize,
    device: &Device,
) -> Vec<Vec<f64>> {
    let px = cfg.input[0] * cfg.input[1];
    let mut out = Vec::with_capacity(idx.len());
    for c in idx.chunks(chunk.max(1)) {
        let y = g.forward(gaze_net_input(set, c, cfg.input, device));
        let v = y
            .add_scalar(1.0)
            .div_scalar(2.0)
            .clamp(0.0, 1.0)
            .into_data();
        for m in v.try_to_vec::<f32>().expect("f32").chunks(px) {
            out.push(m.iter().map(|&x| x as f64).collect());
        }
    }
    out
}
