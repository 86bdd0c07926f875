//! How a run is trained: `train` (ViNT, or Gaze2Nav's alternating schedule) into a run folder
//! (what a run is: [`crate::config`]; where it lives: [`crate::rundir`]).
//!
//! # Gaze2Nav's schedule
//! The two modules are trained separately and regularise each other (phases, `epochs` each):
//! 0. the Motion Planner with β = 0 (no partner yet) → `model/planner_beta0.bpk`;
//! 1. the Gaze Predictor with α against the **frozen** phase-0 planner's `A_act`
//!    → `model/gaze.bpk`;
//! 2. the Motion Planner again, from the phase-0 weights **and AdamW state**, with β against the
//!    frozen phase-1 predictor's `A_gaze` → `model/planner.bpk` (with β = 0 it continues without
//!    a partner).
//!
//! Phases 0 and 2 are one optimisation of the planner: a single warm-up + cosine schedule over
//! their `2 · epochs` epochs, phase 2 taking its second half, with the optimiser's moments
//! carried across (`model/planner_beta0.optim.bpk`), and the batch order and dropout streams of
//! phase 0's epochs `1 … 2·epochs` — which are ViNT's. So the planner is optimised exactly as
//! ViNT is over the same number of epochs, on the same batches in the same order, and differs
//! from it only by its architecture, its inputs and β's term (a paired comparison). Why:
//! with a fresh optimiser and a second warm-up back to the peak rate, phase 2 sometimes undid
//! phase 0 (measured in docs/train.md).
//!
//! The planner trains on saliency masks from Semantic Saliency Matching with the **recorded**
//! gaze (teacher forcing: the best available saliency, and it decouples the planner from the
//! predictor's errors during training); evaluation feeds it masks from **predicted** gaze.
//!
//! # Run folder
//! `config.json`, `split.json` (train/test recording ids), `ckpt/` (the engine's checkpoints,
//! [`gazenav_engine::checkpoint`]),
//! `model/*.bpk`, `log.json` (per-epoch losses of every phase).

use crate::config::{GazeMethod, ModelKind, PlannerMasks, Split, TrainConfig};
use crate::dataset::load;
use crate::error::{Result, TrainError};
use crate::rundir::{device_of, read_log, windows, RunDir};
use crate::tasks::{GazeTask, GnmTask, PlannerTask, SalientTask, VintTask, SALIENT_POS_WEIGHT};
use crate::trainer::fit;
use burn::module::Module;
use burn::tensor::Device;
use gazenav_data::samples::split_by_recording_stratified;
use gazenav_data::write_atomic;
use gazenav_engine::{
    init_seed, load_model, save_model_atomic, EpochLog, FitConfig, Progress, ScheduleSpan,
};
use gazenav_models::{GazePredictor, Gnm, MotionPlanner, SalientMaskPredictor, Vint};
use std::path::{Path, PathBuf};

/// Seeds the device and builds a module (initialisation depends on seed and phase only).
fn init<M>(dev: &Device, seed: u64, phase: usize, f: impl FnOnce(&Device) -> M) -> M {
    init_seed(dev, seed, phase);
    f(dev)
}

/// Trains a run as configured (resuming when `resume`); returns the run folder.
pub fn train(cfg: &TrainConfig, resume: bool, progress: &mut dyn Progress) -> Result<RunDir> {
    let p = cfg.model_preset()?;
    check(cfg)?;
    let out = &cfg.out;
    let cfg_path = out.join("config.json");
    if resume && cfg_path.exists() {
        let saved = RunDir::open(out)?.config;
        if !cfg.same_training(&saved) {
            return Err(TrainError::Invalid(format!(
                "--resume with different settings than the saved run in {}",
                out.display()
            )));
        }
    } else {
        let _ = std::fs::remove_dir_all(out.join("ckpt"));
        let _ = std::fs::remove_dir_all(out.join("model"));
        let _ = std::fs::remove_file(out.join("log.json"));
    }
    std::fs::create_dir_all(out.join("model")).map_err(|e| TrainError::file(out, e))?;
    // Temporaries of a killed run (this run owns its folder).
    gazenav_data::sweep_temporaries(out);
    gazenav_data::sweep_temporaries(&out.join("model"));
    write_atomic(&cfg_path, &json(cfg))?;
    // Split by recording within each scenario, so the held-out set has every scenario.
    let recs: Vec<(String, String)> = gazenav_data::open_dataset(&cfg.data)?
        .iter()
        .map(|r| (r.meta.id.clone(), r.meta.scenario.name().to_string()))
        .collect();
    let (tr, te) = split_by_recording_stratified(&recs, cfg.test_fraction, cfg.seed);
    write_atomic(
        &out.join("split.json"),
        &json(&Split {
            train: tr.clone(),
            test: te,
        }),
    )?;
    log::info!(
        "loading {} training recordings from {}",
        tr.len(),
        cfg.data.display()
    );
    let mut data = load(&cfg.data, &cfg.load_config(&p), Some(&tr))?;
    let train_w = windows(&data, &tr);
    if train_w.is_empty() {
        return Err(TrainError::Empty {
            what: "training samples",
            path: cfg.data.clone(),
        });
    }
    let dev = device_of(&cfg.device)?.autodiff();
    let run = RunDir {
        path: out.clone(),
        config: cfg.clone(),
    };
    let ckpt = out.join("ckpt");
    let fc = cfg.fit_config();
    let bt = cfg.batching();
    match cfg.model {
        ModelKind::Vint | ModelKind::Gnm => {
            // Foveated: the run's own Gaze Predictor first, on the sharp frames (α = 0: no
            // planner partner), for deployment; then the frames are foveated around the
            // recorded gaze for the baseline's training.
            if cfg.gaze_method == GazeMethod::Foveated {
                train_gaze_alone(cfg, &run, &data, &train_w, resume, &dev, progress)?;
                let recorded: Vec<Vec<Option<[f64; 2]>>> = data
                    .recs
                    .iter()
                    .map(|r| (0..r.steps.len()).map(|s| r.gaze_norm(s)).collect())
                    .collect();
                data.foveate(
                    &|r, s| recorded[r][s],
                    cfg.fovea_sigma_deg,
                    cfg.blur_sigma_deg,
                );
            }
            let cgl = if cfg.gaze_method == GazeMethod::Cgl {
                cfg.cgl_weight
            } else {
                0.0
            };
            if cfg.model == ModelKind::Vint {
                // The planner without masks. With `epochs` = 2 × Gaze2Nav's it is optimised as
                // the planner's two halves together are (one schedule, the same batches and
                // streams).
                let task = PlannerTask {
                    beta: 0.0,
                    partner: None,
                    future: p.future,
                    masks: None,
                    cgl,
                    grid: p.grid(),
                };
                let m = init(&dev, cfg.seed, 0, |d| MotionPlanner::without_masks(&p, d));
                let (m, st) = fit(
                    &task, m, &data, &train_w, &fc, bt, 0, "vint", &ckpt, resume, &dev, progress,
                )?;
                save_model_atomic(&m, &run.model_path("vint"))?;
                append_log(out, &st.history)?;
            } else {
                let task = GnmTask {
                    future: p.future,
                    cgl,
                    grid: p.gnm_grid(),
                };
                let m = init(&dev, cfg.seed, 0, |d| {
                    if cgl > 0.0 {
                        Gnm::with_attention(&p, d)
                    } else {
                        Gnm::new(&p, d)
                    }
                });
                let (m, st) = fit(
                    &task, m, &data, &train_w, &fc, bt, 0, "gnm", &ckpt, resume, &dev, progress,
                )?;
                save_model_atomic(&m, &run.model_path("gnm"))?;
                append_log(out, &st.history)?;
            }
        }
        ModelKind::VintPooled => {
            let task = VintTask { future: p.future };
            let m = init(&dev, cfg.seed, 0, |d| Vint::new(&p, d));
            let (m, st) = fit(
                &task, m, &data, &train_w, &fc, bt, 0, "vint", &ckpt, resume, &dev, progress,
            )?;
            save_model_atomic(&m, &run.model_path("vint"))?;
            append_log(out, &st.history)?;
        }
        ModelKind::Gaze2nav | ModelKind::SalientMaskPred => {
            // Every phase reads its inputs back from the saved files, so an uninterrupted run and
            // a resumed one start each phase from identical modules (an in-memory clone would
            // share Burn's training flags with the frozen partner made from it).
            let fresh_planner = |path: &Path| load_model(MotionPlanner::new(&p, &dev), path);
            let masks = cfg.planner_masks;
            // Phase 0: planner, β = 0: the first half of the planner's schedule.
            let p0 = run.model_path("planner_beta0");
            let optim0 = out.join("model").join("planner_beta0.optim.bpk");
            let half = |start_epoch: usize,
                        load_optim: Option<PathBuf>,
                        save_optim: Option<PathBuf>| FitConfig {
                span: Some(ScheduleSpan {
                    total_epochs: 2 * cfg.epochs,
                    start_epoch,
                    streams_of_phase: 0,
                    load_optim,
                    save_optim,
                }),
                ..fc.clone()
            };
            if !(resume && p0.exists() && optim0.exists()) {
                let task = PlannerTask {
                    beta: 0.0,
                    partner: None,
                    future: p.future,
                    masks: Some(masks),
                    cgl: 0.0,
                    grid: p.grid(),
                };
                let m = init(&dev, cfg.seed, 0, |d| MotionPlanner::new(&p, d));
                let (m, st) = fit(
                    &task,
                    m,
                    &data,
                    &train_w,
                    &half(0, None, Some(optim0.clone())),
                    bt,
                    0,
                    "planner(β=0)",
                    &ckpt,
                    resume,
                    &dev,
                    progress,
                )?;
                save_model_atomic(&m, &p0)?;
                append_log(out, &st.history)?;
            }
            // Phase 1 of SalientMaskPred: the salient scorer, on the windows where someone is
            // visible (the others have nothing to score).
            let ps = run.model_path("salient");
            if cfg.model == ModelKind::SalientMaskPred && !(resume && ps.exists()) {
                let scored: Vec<crate::batch::Window> = train_w
                    .iter()
                    .filter(|w| !data.recs[w.rec].visible[w.step].is_empty())
                    .cloned()
                    .collect();
                let task = SalientTask {
                    pos_weight: SALIENT_POS_WEIGHT,
                    future: p.future,
                };
                let m = init(&dev, cfg.seed, 1, |d| SalientMaskPredictor::new(&p, d));
                let (m, st) = fit(
                    &task, m, &data, &scored, &fc, bt, 1, "salient", &ckpt, resume, &dev, progress,
                )?;
                save_model_atomic(&m, &ps)?;
                append_log(out, &st.history)?;
            }
            // Phase 1: gaze predictor, α against the frozen phase-0 planner.
            let pg = run.model_path("gaze");
            if cfg.model == ModelKind::Gaze2nav && !(resume && pg.exists()) {
                let task = GazeTask {
                    alpha: cfg.alpha,
                    partner: Some(fresh_planner(&p0)?.freeze()),
                    future: p.future,
                    masks,
                };
                let m = init(&dev, cfg.seed, 1, |d| GazePredictor::new(&p, d));
                let (m, st) = fit(
                    &task, m, &data, &train_w, &fc, bt, 1, "gaze", &ckpt, resume, &dev, progress,
                )?;
                save_model_atomic(&m, &pg)?;
                append_log(out, &st.history)?;
            }
            // Phase 2: the planner's second half, with β against the frozen predictor.
            let pp = run.model_path("planner");
            if !(resume && pp.exists()) {
                let planner0 = fresh_planner(&p0)?;
                let partner = if cfg.beta > 0.0 && cfg.model == ModelKind::Gaze2nav {
                    Some(load_model(GazePredictor::new(&p, &dev), &pg)?.freeze())
                } else {
                    None
                };
                let task = PlannerTask {
                    beta: cfg.beta,
                    partner,
                    future: p.future,
                    masks: Some(masks),
                    cgl: 0.0,
                    grid: p.grid(),
                };
                let label = if cfg.beta > 0.0 {
                    "planner(β)"
                } else {
                    "planner(β=0)"
                };
                let (m, st) = fit(
                    &task,
                    planner0,
                    &data,
                    &train_w,
                    &half(cfg.epochs, Some(optim0.clone()), None),
                    bt,
                    2,
                    label,
                    &ckpt,
                    resume,
                    &dev,
                    progress,
                )?;
                save_model_atomic(&m, &pp)?;
                append_log(out, &st.history)?;
            }
        }
    }
    Ok(run)
}

/// A foveated baseline's Gaze Predictor (phase 1, α = 0, `gaze_epochs` epochs): the same
/// initialisation, batches and streams as Gaze2Nav's predictor, without the planner partner.
fn train_gaze_alone(
    cfg: &TrainConfig,
    run: &RunDir,
    data: &crate::dataset::Data,
    train_w: &[crate::batch::Window],
    resume: bool,
    dev: &Device,
    progress: &mut dyn Progress,
) -> Result<()> {
    let p = cfg.model_preset()?;
    let pg = run.model_path("gaze");
    if resume && pg.exists() {
        return Ok(());
    }
    let task = GazeTask {
        alpha: 0.0,
        partner: None,
        future: p.future,
        masks: PlannerMasks::Recorded,
    };
    let fc = FitConfig {
        epochs: cfg.gaze_epochs.unwrap_or(cfg.epochs),
        ..cfg.fit_config()
    };
    let m = init(dev, cfg.seed, 1, |d| GazePredictor::new(&p, d));
    let (m, st) = fit(
        &task,
        m,
        data,
        train_w,
        &fc,
        cfg.batching(),
        1,
        "gaze",
        &run.path.join("ckpt"),
        resume,
        dev,
        progress,
    )?;
    save_model_atomic(&m, &pg)?;
    append_log(&run.path, &st.history)
}

/// Settings no model can train with, refused before anything is written.
fn check(cfg: &TrainConfig) -> Result<()> {
    let bad = |m: String| Err(TrainError::Invalid(m));
    if cfg.gaze_method != GazeMethod::None && !matches!(cfg.model, ModelKind::Vint | ModelKind::Gnm)
    {
        return bad(format!(
            "--gaze-method {} applies to the vint and gnm baselines, not {}",
            cfg.gaze_method.name(),
            cfg.model.name()
        ));
    }
    if cfg.planner_masks == PlannerMasks::GazeHeatmap
        && cfg.context_masks != crate::dataset::ContextMasks::PerStep
    {
        return bad("gaze-heatmap planner masks need per-step context masks".into());
    }
    if cfg.model == ModelKind::SalientMaskPred && cfg.beta != 0.0 {
        return bad("salient_mask_pred has no Gaze Predictor to align with: set beta to 0".into());
    }
    if !(0.0..=1.0).contains(&cfg.cgl_weight) || cfg.fovea_sigma_deg <= 0.0 {
        return bad("cgl_weight must be in [0, 1] and fovea_sigma_deg positive".into());
    }
    Ok(())
}

/// Adds a phase's epoch logs to `log.json` (replacing entries of the same phase and epoch).
fn append_log(out: &Path, log: &[EpochLog]) -> Result<()> {
    let mut all = read_log(out);
    all.retain(|l| !log.iter().any(|n| n.phase == l.phase && n.epoch == l.epoch));
    all.extend(log.iter().cloned());
    all.sort_by_key(|l| (l.phase, l.epoch));
    Ok(write_atomic(&out.join("log.json"), &json(&all))?)
}

/// Pretty JSON of a value that always serialises (plain data, string keys).
fn json<T: serde::Serialize>(v: &T) -> Vec<u8> {
    serde_json::to_vec_pretty(v).expect("plain data serialises")
}
