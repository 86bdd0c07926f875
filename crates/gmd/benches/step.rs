//! Training-step speed of the gaze-modulated-dropout networks in Burn (flex, CPU), to compare
//! with the PyTorch twin `bench/gmd_twin.py --time` (same networks, batches, losses):
//!
//! - `gmd_train_step/pilotnet/{no_gaze,gaze_dropout}`: PilotNet, batch 128 at 66×200, MSE,
//!   Adam; gaze dropout with a random map at dp 0.7 after conv1 and conv2;
//! - `gmd_train_step/pix2pix/tiny`: batch 16 at 32×96, one discriminator step then one
//!   generator step (BCE + 100·L1), Adam 2e-4 / β1 0.5 (`paper`, 256×256, with
//!   `GAZENAV_BENCH_PAPER=1`).

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Distribution, Tensor};
use criterion::{criterion_group, Criterion, SamplingMode};
use gazenav_models::gmd::{kp_from_map, Keep};
use gazenav_models::pilotnet::PilotNetConfig;
use gazenav_models::pix2pix::{discriminator_loss, generator_loss, Pix2PixConfig, L1_LAMBDA};
use std::time::Duration;

fn pilotnet(c: &mut Criterion) {
    let dev = Device::flex().autodiff();
    dev.seed(0);
    let mut g = c.benchmark_group("gmd_train_step/pilotnet");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .measurement_time(Duration::from_secs(10));
    let x = Tensor::<4>::random([128, 3, 66, 200], Distribution::Normal(0.0, 1.0), &dev);
    let y = Tensor::<2>::random([128, 1], Distribution::Normal(0.0, 1.0), &dev);
    let map = Tensor::<4>::random([128, 1, 66, 200], Distribution::Uniform(0.0, 1.0), &dev);
    for (name, keep) in [
        ("no_gaze", Keep::All),
        ("gaze_dropout", Keep::Map(kp_from_map(map, 0.7))),
    ] {
        let mut net = Some(PilotNetConfig::rgb().init(&dev));
        let mut opt = AdamWConfig::new().with_weight_decay(0.0).init();
        g.bench_function(name, |b| {
            b.iter(|| {
                let n = net.take().unwrap();
                let loss = (n.forward(x.clone(), &keep) - y.clone()).square().mean();
                let grads = GradientsParams::from_grads(loss.backward(), &n);
                net = Some(opt.step(1e-4, n, grads));
            });
        });
    }
}

fn pix2pix(c: &mut Criterion) {
    let dev = Device::flex().autodiff();
    dev.seed(0);
    let mut g = c.benchmark_group("gmd_train_step/pix2pix");
    g.sample_size(10).sampling_mode(SamplingMode::Flat);
    let mut presets = vec![Pix2PixConfig::tiny()];
    if std::env::var_os("GAZENAV_BENCH_PAPER").is_some() {
        presets.push(Pix2PixConfig::paper());
    }
    for cfg in presets {
        g.measurement_time(Duration::from_secs(if cfg.name == "paper" {
            60
        } else {
            10
        }));
        let [h, w] = cfg.input;
        let x = Tensor::<4>::random([16, 3, h, w], Distribution::Uniform(-1.0, 1.0), &dev);
        let t = Tensor::<4>::random([16, 1, h, w], Distribution::Uniform(-1.0, 1.0), &dev);
        let mut gen = Some(cfg.init_generator(&dev));
        let mut dis = Some(cfg.init_discriminator(&dev));
        let adam = AdamWConfig::new().with_weight_decay(0.0).with_beta_1(0.5);
        let (mut og, mut od) = (adam.init(), adam.init());
        g.bench_function(cfg.name.clone(), |b| {
            b.iter(|| {
                let (gn, dn) = (gen.take().unwrap(), dis.take().unwrap());
                let fake = gn.forward(x.clone());
                let ld = discriminator_loss(
                    dn.forward(x.clone(), t.clone()),
                    dn.forward(x.clone(), fake.clone().detach()),
                );
                let gd = GradientsParams::from_grads(ld.backward(), &dn);
                let dn = od.step(2e-4, dn, gd);
                let (lg, _, _) = generator_loss(
                    dn.forward(x.clone(), fake.clone()),
                    fake,
                    t.clone(),
                    L1_LAMBDA,
                );
                let gg = GradientsParams::from_grads(lg.backward(), &gn);
                gen = Some(og.step(2e-4, gn, gg));
                dis = Some(dn);
            });
        });
    }
}

criterion_group!(benches, pilotnet, pix2pix);
// The `gazenav` binary's allocator settings, applied before the groups run.
gazenav_alloc::criterion_main!(benches);
