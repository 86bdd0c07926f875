//! Speed of Gaze2Nav in Burn (flex, CPU), to compare with the PyTorch twin
//! `bench/gaze2nav_twin.py` (same networks, batch, losses; `docs/models.md`, "Speed"):
//!
//! - `train_step/{tiny,paper}/{vint,planner_beta,gaze_alpha}`: one optimiser step — forward and
//!   loss (the KL attention term against a frozen partner for the planner with β = 0.5 and the
//!   gaze predictor with α = 0.5), backward, global-norm clipping 1.0, AdamW — on a synthetic
//!   batch of 64 samples in 8 runs of 8 consecutive samples (104 distinct frames), input 64×85,
//!   T = 5, k = 2;
//! - `control_step/{tiny,paper}/{cached,uncached}`: one deployed step (batch 1) of
//!   `gazenav_train::deploy::Pipeline`, gaze predictor → matching → planner, after the window is
//!   full, on steps whose saliency mask is non-empty;
//! - `ssm/synthetic`: Semantic Saliency Matching alone on the synthetic scene.
//!
//! `cargo bench -p gazenav-train --bench speed -- paper` runs a subset (criterion filter).
//! `GAZENAV_BENCH_PROFILE=1` first prints each training step's forward/backward/clip/optimiser
//! split (median of 3) and the parameter counts (compare with the twin's).

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use burn::module::Module;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Distribution, Tensor};
use criterion::{criterion_group, Criterion, SamplingMode};
use gazenav_engine::clip_grad_norm;
use gazenav_engine::scalar;
use gazenav_models::{
    trainable_params, FrameBatch, GazePredictor, ModelPreset, MotionPlanner, Vint,
};
use gazenav_train::batch::Batch;
use gazenav_train::dataset::ContextMasks;
use gazenav_train::deploy::{synthetic_instances, CacheMode, Pipeline};
use gazenav_train::tasks::{GazeTask, PlannerTask, VintTask};
use gazenav_train::trainer::WindowTask;
use gazenav_train::PlannerMasks;
use gazenav_train::{SaliencyMatcher, SaliencyParams};
use std::time::{Duration, Instant};

const BATCH: usize = 64;
const RUN_LEN: usize = 8;
const CAMERA: (u32, u32) = (160, 120);

/// 8 runs of 8 consecutive samples; run r uses frames r·13 … r·13 + 12.
fn synthetic_batch(p: &ModelPreset, dev: &Device) -> Batch {
    let [h, w] = p.input;
    let steps = p.past + 1;
    let per_run = RUN_LEN + p.past;
    let u = BATCH / RUN_LEN * per_run;
    let mut index = Vec::with_capacity(BATCH * steps);
    for r in 0..BATCH / RUN_LEN {
        for j in 0..RUN_LEN {
            index.extend((0..steps).map(|s| r * per_run + j + s));
        }
    }
    let frames = FrameBatch::new(
        Tensor::<4>::random([u, 3, h, w], Distribution::Normal(0.0, 1.0), dev),
        index.clone(),
        BATCH,
        steps,
    );
    let masks = Tensor::<4>::random([u, 1, h, w], Distribution::Uniform(0.0, 1.0), dev)
        .lower_elem(0.2)
        .float();
    Batch {
        frames,
        masks: Some(FrameBatch::new(masks, index, BATCH, steps)),
        heatmaps: Some(Tensor::<4>::random(
            [BATCH, p.past, h, w],
            Distribution::Uniform(0.0, 1.0),
            dev,
        )),
        people: Some(
            Tensor::<4>::random([BATCH, 1, h, w], Distribution::Uniform(0.0, 1.0), dev)
                .lower_elem(0.1)
                .float(),
        ),
        gaze: Tensor::<2>::random([BATCH, 2], Distribution::Uniform(0.0, 1.0), dev),
        gaze_valid: Tensor::<1>::ones([BATCH], dev),
        gaze_map: None,
        persons: None,
        waypoints: Tensor::<3>::random([BATCH, p.future, 2], Distribution::Normal(0.0, 1.0), dev),
    }
}

/// Split of one step (ms), each part with the CPU time all the process's threads spent in it.
#[derive(Default, Clone, Copy)]
struct Split {
    forward: f64,
    backward: f64,
    clip: f64,
    optim: f64,
    /// CPU ms per part (forward, backward, clip, optimiser); NaN where unavailable.
    cpu: [f64; 4],
}

/// CPU time (ms) of every live thread of this process: the sum of the first field of
/// `/proc/self/task/*/schedstat` (ns on CPU). Why not `getrusage`: that needs `unsafe` libc calls
/// and has 1–10 ms resolution; schedstat is exact to the ns and the rayon workers live as long as
/// the process. NaN off Linux.
fn process_cpu_ms() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return f64::NAN;
    };
    let mut ns = 0u64;
    for t in tasks.flatten() {
        if let Ok(s) = std::fs::read_to_string(t.path().join("schedstat")) {
            ns += s
                .split_whitespace()
                .next()
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or(0);
        }
    }
    ns as f64 / 1e6
}

/// A model under training with its optimiser, stepping on one batch as the engine's `fit` does.
struct Trainee<T: WindowTask> {
    task: T,
    model: Option<T::Model>,
    optim: burn::optim::ModuleOptimizer,
    batch: Batch,
}

impl<T: WindowTask> Trainee<T> {
    fn new(task: T, model: T::Model, batch: Batch) -> Self {
        // PyTorch's AdamW defaults, as the engine (ε 1e-8, weight decay 0.01).
        let optim = AdamWConfig::new()
            .with_epsilon(gazenav_engine::fit::ADAMW_EPSILON)
            .with_weight_decay(0.01)
            .init();
        Trainee {
            task,
            model: Some(model),
            optim,
            batch,
        }
    }

    fn step(&mut self) -> Split {
        self.step_measured(false)
    }

    /// One step; with `cpu`, the process's CPU time per part too (a few `/proc` reads per part,
    /// so the timed criterion loop does not ask for it).
    fn step_measured(&mut self, cpu: bool) -> Split {
        let cpu_now = || if cpu { process_cpu_ms() } else { f64::NAN };
        let model = self.model.take().expect("model");
        let (t0, c0) = (Instant::now(), cpu_now());
        let parts = self.task.loss(&model, &self.batch);
        let (l, _tk) = (scalar(&parts.total), scalar(&parts.task));
        assert!(l.is_finite());
        let (t1, c1) = (Instant::now(), cpu_now());
        let grads = GradientsParams::from_grads(parts.total.backward(), &model);
        let (t2, c2) = (Instant::now(), cpu_now());
        let (grads, _) = clip_grad_norm(&model, grads, 1.0);
        let (t3, c3) = (Instant::now(), cpu_now());
        self.model = Some(self.optim.step(1e-4, model, grads));
        let (t4, c4) = (Instant::now(), cpu_now());
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        Split {
            forward: ms(t0, t1),
            backward: ms(t1, t2),
            clip: ms(t2, t3),
            optim: ms(t3, t4),
            cpu: [c1 - c0, c2 - c1, c3 - c2, c4 - c3],
        }
    }
}

trait Stepper {
    fn step(&mut self) -> Split;
    fn step_measured(&mut self, cpu: bool) -> Split;
}
impl<T: WindowTask> Stepper for Trainee<T> {
    fn step(&mut self) -> Split {
        Trainee::step(self)
    }
    fn step_measured(&mut self, cpu: bool) -> Split {
        Trainee::step_measured(self, cpu)
    }
}

/// The three training setups of a preset (model name, stepper).
fn trainees(p: &ModelPreset) -> Vec<(&'static str, Box<dyn Stepper>)> {
    let dev = Device::flex().autodiff();
    dev.seed(0);
    let batch = synthetic_batch(p, &dev);
    let vint_pooled = Trainee::new(
        VintTask { future: p.future },
        Vint::new(p, &dev),
        batch.clone(),
    );
    let vint = Trainee::new(
        PlannerTask {
            beta: 0.0,
            partner: None,
            future: p.future,
            masks: None,
            cgl: 0.0,
            grid: p.grid(),
        },
        MotionPlanner::without_masks(p, &dev),
        batch.clone(),
    );
    let planner = Trainee::new(
        PlannerTask {
            beta: 0.5,
            partner: Some(GazePredictor::new(p, &dev).freeze()),
            future: p.future,
            masks: Some(PlannerMasks::Recorded),
            cgl: 0.0,
            grid: p.grid(),
        },
        MotionPlanner::new(p, &dev),
        batch.clone(),
    );
    let gaze = Trainee::new(
        GazeTask {
            alpha: 0.5,
            partner: Some(MotionPlanner::new(p, &dev).freeze()),
            future: p.future,
            masks: PlannerMasks::Recorded,
        },
        GazePredictor::new(p, &dev),
        batch,
    );
    vec![
        ("vint_pooled", Box::new(vint_pooled)),
        ("vint", Box::new(vint)),
        ("planner_beta", Box::new(planner)),
        ("gaze_alpha", Box::new(gaze)),
    ]
}

fn presets() -> Vec<ModelPreset> {
    vec![ModelPreset::tiny(), ModelPreset::paper()]
}

/// `GAZENAV_BENCH_PROFILE=1`: parameter counts and the split of each training step.
fn profile() {
    if std::env::var_os("GAZENAV_BENCH_PROFILE").is_none() {
        return;
    }
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for p in presets() {
        let dev = Device::flex();
        println!(
            "params {}: gaze_predictor {} motion_planner {} vint {} vint_pooled {}",
            p.name,
            trainable_params(&GazePredictor::new(&p, &dev)),
            trainable_params(&MotionPlanner::new(&p, &dev)),
            trainable_params(&MotionPlanner::without_masks(&p, &dev)),
            trainable_params(&Vint::new(&p, &dev))
        );
        for (name, mut t) in trainees(&p) {
            let id = format!("train_step/{}/{name}", p.name);
            if !filter.is_empty() && !filter.iter().any(|f| id.contains(f.as_str())) {
                continue;
            }
            t.step();
            let s: Vec<Split> = (0..3).map(|_| t.step_measured(true)).collect();
            let med = |f: fn(&Split) -> f64, s: &[Split]| {
                let mut v: Vec<f64> = s.iter().map(f).collect();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            // CPU utilisation (100 % = one core busy) over the three steps, per part and whole.
            let walls = |x: &Split| [x.forward, x.backward, x.clip, x.optim];
            let util = |i: Option<usize>| {
                let pick = |v: [f64; 4]| i.map_or(v.iter().sum(), |i| v[i]);
                let cpu: f64 = s.iter().map(|x| pick(x.cpu)).sum();
                let wall: f64 = s.iter().map(|x| pick(walls(x))).sum();
                100.0 * cpu / wall
            };
            println!(
                "profile {id}: forward {:.1} ms ({:.0} % CPU), backward {:.1} ms ({:.0} %), \
                 clip {:.1} ms ({:.0} %), optim {:.1} ms ({:.0} %); step {:.0} % CPU",
                med(|x| x.forward, &s),
                util(Some(0)),
                med(|x| x.backward, &s),
                util(Some(1)),
                med(|x| x.clip, &s),
                util(Some(2)),
                med(|x| x.optim, &s),
                util(Some(3)),
                util(None)
            );
        }
    }
}

fn train_step(c: &mut Criterion) {
    profile();
    for p in presets() {
        let mut g = c.benchmark_group(format!("train_step/{}", p.name));
        g.sample_size(10)
            .sampling_mode(SamplingMode::Flat)
            .warm_up_time(Duration::from_millis(100))
            .measurement_time(Duration::from_secs(if p.name == "paper" { 60 } else { 5 }));
        for (name, mut t) in trainees(&p) {
            g.bench_function(name, |b| {
                b.iter_custom(|iters| {
                    let t0 = Instant::now();
                    for _ in 0..iters {
                        t.step();
                    }
                    t0.elapsed()
                });
            });
        }
        g.finish();
    }
}

fn control_step(c: &mut Criterion) {
    for p in presets() {
        let dev = Device::flex();
        dev.seed(1);
        let gp = GazePredictor::new(&p, &dev);
        let mp = MotionPlanner::new(&p, &dev);
        let [h, w] = p.input;
        let frames: Vec<Vec<f32>> = (0..3)
            .map(|_| {
                Tensor::<4>::random([1, 3, h, w], Distribution::Normal(0.0, 1.0), &dev)
                    .into_data()
                    .convert::<f32>()
                    .try_to_vec::<f32>()
                    .expect("f32")
            })
            .collect();
        let mut g = c.benchmark_group(format!("control_step/{}", p.name));
        g.sample_size(10)
            .sampling_mode(SamplingMode::Flat)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(3));
        for (name, mode) in [
            ("cached", CacheMode::Cached),
            ("uncached", CacheMode::Uncached),
        ] {
            let mut pipe = Pipeline::new(
                &p,
                gp.clone(),
                mp.clone(),
                CAMERA,
                SaliencyParams::default(),
                ContextMasks::CurrentSet,
                mode,
                &dev,
            );
            let mut t = 0u64;
            let go = |pipe: &mut Pipeline, t: &mut u64| {
                let out = pipe
                    .step(&frames[(*t % 3) as usize], &synthetic_instances(*t, CAMERA))
                    .expect("step");
                *t += 1;
                out
            };
            for _ in 0..=p.past {
                go(&mut pipe, &mut t);
            }
            g.bench_function(name, |b| {
                b.iter_custom(|iters| {
                    let mut el = Duration::ZERO;
                    for _ in 0..iters {
                        // Steps with t mod 3 = 2 have an empty mask (constant tokens); time the
                        // others, where the new mask is encoded, as the twin does.
                        while t % 3 == 2 {
                            go(&mut pipe, &mut t);
                        }
                        let inst = synthetic_instances(t, CAMERA);
                        let frame = &frames[(t % 3) as usize];
                        let t0 = Instant::now();
                        let out = pipe.step(frame, &inst).expect("step");
                        el += t0.elapsed();
                        assert!(out.waypoints.is_some() && out.mask.iter().any(|&v| v > 0.0));
                        t += 1;
                    }
                    el
                });
            });
        }
        g.finish();
    }
    let mut m = SaliencyMatcher::new(SaliencyParams::default(), CAMERA.0, CAMERA.1);
    let inst = synthetic_instances(0, CAMERA);
    c.bench_function("ssm/synthetic", |b| {
        b.iter(|| m.step(0, &inst, Some([0.5, 0.5])).expect("ssm"));
    });
}

criterion_group!(benches, train_step, control_step);
// The `gazenav` binary's allocator settings, applied before the groups run.
gazenav_alloc::criterion_main!(benches);
