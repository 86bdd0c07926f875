//! Training on a small simulated dataset (tiny preset, small batches): the loss goes down,
//! `--resume` after an interruption reaches the same final weights as an uninterrupted run, and
//! both evaluation modes give finite metrics.

use burn::tensor::Device;
use gazenav_data::Scenario;
use gazenav_engine::{weights, EpochLog, Progress, Quiet};
use gazenav_models::{GazePredictor, ModelPreset, MotionPlanner};
use gazenav_sim::{plan, simulate_dataset, DatasetSpec};
use gazenav_train::rundir::load_module;
use gazenav_train::RunDir;
use gazenav_train::{evaluate, mean_future_reference, train, EvalMode, ModelKind, TrainConfig};
use std::path::Path;

/// Two 8-s following recordings at 160×120: one to train on (≈ 33 samples), one held out.
fn dataset(dir: &Path) {
    let spec = DatasetSpec {
        scenarios: vec![Scenario::Following],
        minutes_per_scenario: 16.0 / 60.0,
        chunk_s: 8.0,
        participants: 2,
        width: 160,
        height: 120,
        seed: 3,
    };
    simulate_dataset(dir, &plan(&spec), &mut |_, _| {}).unwrap();
}

fn config(model: ModelKind, data: &Path, out: &Path, epochs: usize) -> TrainConfig {
    let mut c = TrainConfig::new(model, data, out);
    c.epochs = epochs;
    c.batch_size = 16;
    c.max_batches = Some(2);
    c.lr = 1e-3;
    c.seed = 5;
    c
}

fn log(out: &Path) -> Vec<EpochLog> {
    serde_json::from_slice(&std::fs::read(out.join("log.json")).unwrap()).unwrap()
}

/// Losses of a log without the wall times.
fn losses(l: &[EpochLog]) -> Vec<(usize, usize, f64, f64, f64)> {
    l.iter()
        .map(|e| {
            let term = |k: &str| e.terms.get(k).copied().unwrap_or(0.0);
            (e.phase, e.epoch, e.loss, term("task"), term("kl"))
        })
        .collect()
}

/// Burn seeds its CPU RNG process-wide: tests that train must not run concurrently, or each
/// consumes the other's random numbers (dropout, stochastic depth).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Stops (as a kill would) after `n` epochs in all.
struct StopAfter(usize);

impl Progress for StopAfter {
    fn epoch_start(&mut self, _: &str, _: usize, _: usize, _: usize) {}
    fn batch(&mut self, _: f64, _: &[(&str, f64)]) {}
    fn epoch_end(&mut self, _: &str, _: &EpochLog) {
        self.0 = self.0.saturating_sub(1);
    }
    fn stop(&mut self) -> bool {
        self.0 == 0
    }
}

#[test]
fn tiny_training_lowers_the_loss() {
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    dataset(&data);
    let out = tmp.path().join("vint");
    let mut c = config(ModelKind::Vint, &data, &out, 6);
    c.max_batches = Some(1);
    train(&c, false, &mut Quiet).unwrap();
    let l = log(&out);
    assert_eq!(l.len(), 6);
    assert!(
        l[5].loss < l[0].loss,
        "loss did not go down: {:?}",
        losses(&l)
    );
}

#[test]
fn resume_equals_uninterrupted_and_eval_is_finite() {
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    dataset(&data);
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    train(
        &config(ModelKind::Gaze2nav, &data, &a, 2),
        false,
        &mut Quiet,
    )
    .unwrap();
    // Killed after the gaze predictor's first epoch (phase 1 of 3), then resumed.
    let cb = config(ModelKind::Gaze2nav, &data, &b, 2);
    assert!(train(&cb, false, &mut StopAfter(3)).is_err());
    assert!(!b.join("model/gaze.bpk").exists());
    train(&cb, true, &mut Quiet).unwrap();
    let (ra, rb) = (RunDir::open(&a).unwrap(), RunDir::open(&b).unwrap());
    let (p, dev) = (ModelPreset::tiny(), Device::flex());
    let diff = |x: Vec<f32>, y: Vec<f32>| {
        x.iter()
            .zip(&y)
            .map(|(u, v)| (u - v).abs())
            .fold(0f32, f32::max)
    };
    let g = diff(
        weights(&load_module(&ra, "gaze", GazePredictor::new(&p, &dev)).unwrap()),
        weights(&load_module(&rb, "gaze", GazePredictor::new(&p, &dev)).unwrap()),
    );
    let p0 = diff(
        weights(&load_module(&ra, "planner_beta0", MotionPlanner::new(&p, &dev)).unwrap()),
        weights(&load_module(&rb, "planner_beta0", MotionPlanner::new(&p, &dev)).unwrap()),
    );
    let p2 = diff(
        weights(&load_module(&ra, "planner", MotionPlanner::new(&p, &dev)).unwrap()),
        weights(&load_module(&rb, "planner", MotionPlanner::new(&p, &dev)).unwrap()),
    );
    assert!(g == 0.0 && p0 == 0.0 && p2 == 0.0, "max |Δw| between the resumed and the uninterrupted run: gaze {g}, planner_beta0 {p0}, planner {p2}");
    assert_eq!(losses(&log(&a)), losses(&log(&b)));
    for mode in [EvalMode::TeacherForced, EvalMode::Deployment] {
        let r = evaluate(&a, &data, mode).unwrap();
        assert!(
            r.ade.is_finite()
                && r.fde.is_finite()
                && r.frechet.is_finite()
                && r.cos_sim.is_finite()
        );
        assert!(r.gaze_mae_px.unwrap().is_finite() && r.saliency_f1.unwrap().is_finite());
        assert_eq!(r.mode, mode);
        // The constant mean-future guess is scored on the very same held-out samples.
        let m = mean_future_reference(&a, &data).unwrap();
        assert_eq!(m.samples, r.samples);
        assert!(m.ade.is_finite() && m.ade > 0.0 && m.waypoints.len() == 2);
        // Walking forward: the mean future is ahead, the second waypoint further than the first.
        assert!(
            m.waypoints[0][0] > 0.0 && m.waypoints[1][0] > m.waypoints[0][0],
            "{:?}",
            m.waypoints
        );
    }
}

/// Gaze2Nav's two planner phases are one optimisation: phase 2 starts from the planner and the
/// AdamW moments that phase 0 saved. A step after reloading both from their files must equal the
/// step the uninterrupted optimiser takes (parameter ids and moments survive Burnpack), and must
/// differ from a step with a fresh optimiser (else this test could not fail).
#[test]
fn optimiser_state_carries_across_phases_through_files() {
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
    use burn::tensor::{Distribution, Tensor};
    use gazenav_engine::{load_model, save_model};
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let tmp = tempfile::tempdir().unwrap();
    let dev = Device::flex().autodiff();
    dev.seed(11);
    let x = Tensor::<2>::random([8, 3], Distribution::Normal(0.0, 1.0), &dev);
    let step = |o: &mut ModuleOptimizer, m: Linear| {
        let l = m.forward(x.clone()).powi_scalar(2).mean();
        let g = GradientsParams::from_grads(l.backward(), &m);
        o.step(1e-2, m, g)
    };
    let mut o = AdamWConfig::new().init();
    // As `fit` does for a fresh optimiser: the ids a saved file gives back (see
    // `canonical_ids_survive_a_save_and_load`).
    let mut m = gazenav_engine::canonical_param_ids(LinearConfig::new(3, 2).init(&dev));
    for _ in 0..3 {
        m = step(&mut o, m);
    }
    save_model(&m, &tmp.path().join("m.bpk")).unwrap();
    o.save(tmp.path().join("o.bpk")).unwrap();
    let uninterrupted = weights(&step(&mut o, m.clone()));
    let reloaded = load_model(
        LinearConfig::new(3, 2).init(&dev),
        &tmp.path().join("m.bpk"),
    )
    .unwrap();
    let mut o2 = AdamWConfig::new()
        .init()
        .load(tmp.path().join("o.bpk"))
        .unwrap();
    assert_eq!(weights(&step(&mut o2, reloaded.clone())), uninterrupted);
    let fresh = weights(&step(&mut AdamWConfig::new().init(), reloaded));
    assert_ne!(fresh, uninterrupted);
}

/// Optimiser state is keyed by parameter id, and a phase that continues another's optimiser
/// loads its model from the saved file: so for every model, the canonical ids `fit` gives in
/// memory (hashes of the module path) must be exactly the ids a saved and reloaded copy carries
/// (`save_model` writes hashes of the Burnpack names). A mismatch would silently drop the Adam
/// moments between Gaze2Nav's planner phases.
#[test]
fn canonical_ids_survive_a_save_and_load() {
    use gazenav_engine::{canonical_param_ids, load_model, param_ids, save_model};
    use gazenav_models::{Gnm, SalientMaskPredictor, Vint};
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let (p, dev) = (ModelPreset::tiny(), Device::flex().autodiff());
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("m.bpk");
    macro_rules! check {
        ($t:ident) => {{
            let m = canonical_param_ids($t::new(&p, &dev));
            save_model(&m, &path).unwrap();
            let back = load_model($t::new(&p, &dev), &path).unwrap();
            let (a, b) = (param_ids(&m), param_ids(&back));
            assert!(a.len() > 10, "{}: {} parameters", stringify!($t), a.len());
            assert_eq!(a, b, "{}: ids after save and load", stringify!($t));
            let mut u = a.clone();
            u.sort_unstable();
            u.dedup();
            assert_eq!(u.len(), a.len(), "{}: ids collide", stringify!($t));
        }};
    }
    check!(MotionPlanner);
    check!(GazePredictor);
    check!(Vint);
    check!(Gnm);
    check!(SalientMaskPredictor);
}

/// The paired comparison: seeded alike, ViNT's and the Motion Planner's frame encoders
/// (EfficientNet and global projection) get the same initial weights — Burn initialises
/// parameters lazily, on the first forward pass, and both models run their frame encoder first.
#[test]
fn vint_and_planner_frame_encoders_start_equal() {
    use burn::tensor::{Distribution, Tensor};
    use gazenav_engine::stream_seed;
    use gazenav_models::{FrameBatch, PlannerInput, Vint};
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let (p, dev) = (ModelPreset::tiny(), Device::flex().autodiff());
    let steps = p.past + 1;
    let [h, w] = p.input;
    let images = |c: usize, seed: u64| {
        dev.seed(seed);
        FrameBatch::new(
            Tensor::<4>::random([steps, c, h, w], Distribution::Normal(0.0, 1.0), &dev),
            (0..steps).collect(),
            1,
            steps,
        )
    };
    let (frames, masks) = (images(3, 1), images(1, 2));
    dev.seed(stream_seed(4, 0, 1));
    let v = Vint::new(&p, &dev);
    let _ = v.forward(&frames);
    dev.seed(stream_seed(4, 0, 1));
    let m = MotionPlanner::new(&p, &dev);
    let _ = m.forward(&PlannerInput {
        frames: frames.clone(),
        masks: Some(masks),
    });
    dev.seed(stream_seed(4, 0, 1));
    let s = MotionPlanner::without_masks(&p, &dev);
    let _ = s.forward(&PlannerInput {
        frames: frames.clone(),
        masks: None,
    });
    assert_eq!(weights(&v.frames.net), weights(&m.frames.net));
    assert_eq!(weights(&v.frames.global), weights(&m.frames.global));
    // The shared-token ViNT starts from the planner's frame encoder and patch projection too.
    assert_eq!(weights(&s.frames), weights(&m.frames));
    // …and the rest differs (the comparison is not of one model with itself).
    assert_ne!(weights(&v.encoder), weights(&m.encoder));
}

/// `--planner-masks shuffled` (the "saliency without information" ablation) reaches the
/// planner's batches: the same run with recorded-gaze masks ends with different planner weights, and the
/// setting is saved with the run.
#[test]
fn planner_mask_ablation_changes_what_the_planner_sees() {
    use gazenav_train::PlannerMasks;
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    dataset(&data);
    let (a, b) = (tmp.path().join("recorded"), tmp.path().join("shuffled"));
    let mut ca = config(ModelKind::Gaze2nav, &data, &a, 1);
    ca.max_batches = Some(1);
    let mut cb = ca.clone();
    cb.out = b.clone();
    cb.planner_masks = PlannerMasks::Shuffled;
    train(&ca, false, &mut Quiet).unwrap();
    train(&cb, false, &mut Quiet).unwrap();
    let (ra, rb) = (RunDir::open(&a).unwrap(), RunDir::open(&b).unwrap());
    assert_eq!(rb.config.planner_masks, PlannerMasks::Shuffled);
    let (p, dev) = (ModelPreset::tiny(), Device::flex());
    let w = |r: &RunDir| {
        weights(&load_module(r, "planner_beta0", MotionPlanner::new(&p, &dev)).unwrap())
    };
    assert_ne!(w(&ra), w(&rb));
    assert_eq!(
        "shuffled".parse::<PlannerMasks>(),
        Ok(PlannerMasks::Shuffled)
    );
    assert!("none".parse::<PlannerMasks>().is_err());
}

/// On a real network (small EfficientNet, training mode: BN batch statistics, stochastic
/// depth) clipping brings the global norm to the bound: re-measuring the clipped gradients
/// gives `max_norm`.
#[test]
fn engine_clipping_bounds_an_efficientnet_gradient() {
    use burn::optim::GradientsParams;
    use burn::tensor::{Distribution, Tensor};
    use gazenav_engine::clip_grad_norm;
    use gazenav_models::EfficientNetConfig;
    let _g = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let dev = Device::flex().autodiff();
    let net = EfficientNetConfig::small()
        .with_num_classes(Some(3))
        .init(&dev);
    let x = Tensor::<4>::random([2, 3, 32, 32], Distribution::Normal(0.0, 1.0), &dev);
    let loss = net.forward(x).square().mean();
    let grads = GradientsParams::from_grads(loss.backward(), &net);
    let (grads, norm) = clip_grad_norm(&net, grads, 1e-3);
    assert!(norm.is_finite() && norm > 1e-3, "{norm}");
    let (_, after) = clip_grad_norm(&net, grads, 1e9);
    assert!((after - 1e-3).abs() < 1e-6, "{after}");
}
