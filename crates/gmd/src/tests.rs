//! Training and evaluation on a constructed set: a bright square whose column sets the label.

use crate::policy::{predict, BranchedPilot, PilotLoss, PilotTask};
use crate::set::{Split, TupleMeta, TupleSet, CROP_H, CROP_PX, CROP_W};
use crate::uncertainty::mc_dropout;
use crate::variant::{GazeSource, ModelKind, Variant};
use burn::tensor::Device;
use gazenav_engine::{fit, init_seed, weights, FitConfig, Quiet, Schedule};
use gazenav_models::gmd::DropoutPass;

/// Burn seeds its CPU RNG process-wide: tests that initialise or train must not interleave.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// `n` tuples: a 12×12 white square on grey at column c, label (c − 94)/94, the gaze map a
/// Gaussian on the square; mode 1 for the right half.
fn square_set(n: usize) -> TupleSet {
    let mut s = TupleSet::default();
    for k in 0..n {
        let c = (k * 37) % (CROP_W - 12);
        let mut img = vec![90u8; 3 * CROP_PX];
        let mut map = vec![0u8; CROP_PX];
        for y in 0..CROP_H {
            for x in 0..CROP_W {
                let inside = (27..39).contains(&y) && (c..c + 12).contains(&x);
                if inside {
                    img[3 * (y * CROP_W + x)..3 * (y * CROP_W + x) + 3].fill(250);
                }
                let d2 = (y as f64 - 33.0).powi(2) + (x as f64 - c as f64 - 6.0).powi(2);
                map[y * CROP_W + x] = (255.0 * (-d2 / 50.0).exp()) as u8;
            }
        }
        let split = if k % 5 == 4 {
            Split::Validation
        } else {
            Split::Train
        };
        s.push(
            &img,
            &map,
            TupleMeta {
                steering: (c as f32 - 94.0) / 94.0,
                mode: (c > 94) as u8,
                env: 0,
                recording: 0,
                frame: k as u32,
                split,
                gaze_xy: Some((c as f32 + 6.0, 33.0)),
            },
        );
    }
    s
}

fn task<'a>(set: &'a TupleSet, variant: Variant, branches: usize) -> PilotTask<'a> {
    let train = set.indices(Split::Train);
    PilotTask {
        norm: set.channel_stats(&train),
        set,
        train,
        val: set.indices(Split::Validation),
        variant,
        batch_size: 16,
        branches,
        deg_per_unit: 21.0,
        loss: PilotLoss::Mse,
    }
}

fn cfg(epochs: usize) -> FitConfig {
    FitConfig {
        schedule: Schedule::Constant,
        weight_decay: 0.0,
        seed: 3,
        ..FitConfig::new(epochs, 1e-3)
    }
}

#[test]
fn a_policy_learns_and_resumes_exactly() {
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let set = square_set(80);
    let v = Variant::paper(ModelKind::GazeDropout, GazeSource::Real, 20.0);
    let t = task(&set, v, 2);
    let dev = Device::flex().autodiff();
    let d = tempfile::tempdir().unwrap();
    init_seed(&dev, 3, 0);
    let m = BranchedPilot::init(&v, 2, &dev);
    let (m, st) = fit(&t, m, &cfg(6), 0, "gmd", d.path(), false, &dev, &mut Quiet).unwrap();
    let first = st.history.first().unwrap().loss;
    let last = st.history.last().unwrap().loss;
    assert!(last < 0.8 * first, "training loss {first} → {last}");
    // Stopped after 3 epochs and resumed: the same weights.
    let d2 = tempfile::tempdir().unwrap();
    init_seed(&dev, 3, 0);
    let m2 = BranchedPilot::init(&v, 2, &dev);
    fit(
        &t,
        m2,
        &cfg(3),
        0,
        "gmd",
        d2.path(),
        false,
        &dev,
        &mut Quiet,
    )
    .unwrap();
    init_seed(&dev, 3, 0);
    let m3 = BranchedPilot::init(&v, 2, &dev);
    let (m3, _) = fit(&t, m3, &cfg(6), 0, "gmd", d2.path(), true, &dev, &mut Quiet).unwrap();
    assert_eq!(weights(&m), weights(&m3));
}

#[test]
fn mc_dropout_has_variance_only_with_dropout() {
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let set = square_set(24);
    let idx: Vec<usize> = (0..24).collect();
    let norm = set.channel_stats(&idx);
    let dev = Device::flex();
    dev.seed(11);
    for kind in [ModelKind::NoGaze, ModelKind::GazeDropout] {
        let v = Variant::paper(kind, GazeSource::Real, 20.0);
        let m = BranchedPilot::init(&v, 1, &dev);
        let r = mc_dropout(&m, &v, &set, &idx, &norm, 30, 21.0, &dev);
        if kind == ModelKind::NoGaze {
            assert_eq!(r.variance_deg2, 0.0);
            assert!(r.mean_abs_gap_deg < 1e-9);
        } else {
            assert!(r.variance_deg2 > 0.0);
        }
        // Deterministic at test time.
        let a = predict(&m, &v, &set, &idx, &norm, DropoutPass::Expectation, 7, &dev);
        let b = predict(
            &m,
            &v,
            &set,
            &idx,
            &norm,
            DropoutPass::Expectation,
            64,
            &dev,
        );
        assert_eq!(a, b);
    }
}

#[test]
fn every_variant_builds_inputs_of_its_shape() {
    let set = square_set(3);
    let idx = [0, 1, 2];
    let norm = set.channel_stats(&idx);
    let dev = Device::flex();
    for kind in ModelKind::ALL {
        let v = Variant::paper(kind, GazeSource::Real, 20.0);
        let (x, _) = v.inputs(&set, &idx, &norm, &dev);
        let c = if kind == ModelKind::GazeInput { 2 } else { 3 };
        assert_eq!(x.dims(), [3, c, CROP_H, CROP_W], "{}", kind.name());
        assert_eq!(ModelKind::by_name(kind.name()), Some(kind));
    }
}

#[test]
fn the_gaze_network_trains_two_optimisers_and_resumes_exactly() {
    use crate::gaze_net::{estimate_maps, GazeNet, GazeNetTask};
    use burn::module::Module;
    use gazenav_models::pix2pix::Pix2PixConfig;
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let set = square_set(8);
    let pc = Pix2PixConfig::tiny();
    let t = GazeNetTask {
        set: &set,
        train: (0..8).collect(),
        cfg: pc.clone(),
        batch_size: 4,
    };
    let dev = Device::flex().autodiff();
    let c = FitConfig {
        beta1: 0.5,
        clip: f64::INFINITY,
        ..cfg(2)
    };
    let d = tempfile::tempdir().unwrap();
    // Parameters initialise lazily, on first use inside `fit`: reading them before would
    // shift the random stream, so both runs below go straight from `init` to `fit`.
    init_seed(&dev, 3, 0);
    let (m, st) = fit(
        &t,
        GazeNet::init(&pc, &dev),
        &c,
        0,
        "pix2pix",
        d.path(),
        false,
        &dev,
        &mut Quiet,
    )
    .unwrap();
    let terms: Vec<&str> = st.history[0].terms.keys().map(String::as_str).collect();
    assert_eq!(terms, ["d", "g_gan", "g_l1"]);
    assert!(st.history.iter().all(|e| e.loss.is_finite()));
    // Stopped after one epoch and resumed: the same weights.
    let d2 = tempfile::tempdir().unwrap();
    init_seed(&dev, 3, 0);
    let (m1, _) = fit(
        &t,
        GazeNet::init(&pc, &dev),
        &FitConfig {
            epochs: 1,
            ..c.clone()
        },
        0,
        "p",
        d2.path(),
        false,
        &dev,
        &mut Quiet,
    )
    .unwrap();
    // The second epoch moved both networks (two optimiser steps per batch).
    assert_ne!(weights(&m1.g), weights(&m.g));
    assert_ne!(weights(&m1.d), weights(&m.d));
    init_seed(&dev, 3, 0);
    let (m2, _) = fit(
        &t,
        GazeNet::init(&pc, &dev),
        &c,
        0,
        "p",
        d2.path(),
        true,
        &dev,
        &mut Quiet,
    )
    .unwrap();
    assert_eq!(weights(&m.g), weights(&m2.g));
    assert_eq!(weights(&m.d), weights(&m2.d));
    let maps = estimate_maps(&m.g.valid(), &pc, &set, &[0, 1], 2, &Device::flex());
    assert_eq!(maps.len(), 2);
    assert_eq!(maps[0].len(), CROP_PX);
}

#[test]
fn the_losses_are_mse_l1_and_huber_by_hand() {
    let dev = Device::flex();
    let e = [-0.5f32, -0.05, 0.0, 0.02, 0.3];
    let t = || burn::tensor::Tensor::<1>::from_floats(e.as_slice(), &dev).reshape([5, 1]);
    let got = |l: PilotLoss| gazenav_engine::scalar(&l.sum(t()));
    let mse: f64 = e.iter().map(|&x| (x as f64).powi(2)).sum();
    let l1: f64 = e.iter().map(|&x| (x as f64).abs()).sum();
    // δ = 0.1: quadratic for −0.05, 0, 0.02; linear δ(|e| − δ/2) for −0.5 and 0.3.
    let huber = 0.5 * (0.05f64.powi(2) + 0.02f64.powi(2)) + 0.1 * (0.5 - 0.05) + 0.1 * (0.3 - 0.05);
    assert!((got(PilotLoss::Mse) - mse).abs() < 1e-6);
    assert!((got(PilotLoss::L1) - l1).abs() < 1e-6);
    assert!((got(PilotLoss::Huber { delta: 0.1 }) - huber).abs() < 1e-6);
    assert_eq!(
        "huber0.1".parse::<PilotLoss>(),
        Ok(PilotLoss::Huber { delta: 0.1 })
    );
    assert_eq!("l1".parse::<PilotLoss>(), Ok(PilotLoss::L1));
    assert!("huber0".parse::<PilotLoss>().is_err() && "mae".parse::<PilotLoss>().is_err());
}
