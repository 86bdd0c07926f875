//! Evaluation of a run on its held-out recordings, in two modes:
//!
//! - **teacher-forced** (as the paper): the Gaze Predictor's history is the *recorded* gaze at
//!   t−T … t−1;
//! - **deployment** (what a robot has, no human gaze at test time): the history is the
//!   predictor's *own* predictions ĝ at t−T … t−1, rolled out step by step through each recording
//!   (steps before the first prediction have no gaze, an empty heatmap).
//!
//! In both modes ĝ_t goes through Semantic Saliency Matching (τ of the run) to give `M_t` and the
//! salient ids; the planner sees the masks from *predicted* gaze. Saliency F1 compares the
//! predicted salient ids with those from recorded gaze; gaze MAE is in pixels of the recording's
//! camera. ViNT uses neither (its gaze and saliency fields are absent) and is the same in both
//! modes.

use crate::batch::{build, Sources, Window};
use crate::dataset::{load, match_saliency, Data};
use crate::metrics::{ade, cos_sim, fde, frechet_from_origin, gaze_mae, SaliencyF1, P2};
use crate::run::{inference_device, load_module, windows, ModelKind, RunDir};
use crate::tasks::{gaze_input, planner_input};
use burn::module::Module;
use burn::tensor::{Device, Tensor};
use gazenav_data::Scenario;
use gazenav_models::{GazePredictor, ModelPreset, MotionPlanner, Vint};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Evaluation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EvalMode {
    /// Recorded gaze history.
    TeacherForced,
    /// The predictor's own past predictions as gaze history.
    Deployment,
}

impl std::str::FromStr for EvalMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "teacher_forced" | "teacher-forced" => Ok(EvalMode::TeacherForced),
            "deployment" => Ok(EvalMode::Deployment),
            _ => Err(format!("unknown mode {s:?} (teacher_forced, deployment)")),
        }
    }
}

/// Which saliency masks the planner gets at evaluation — [`MaskSource::Predicted`] is the
/// method; the other two are diagnostics (does saliency reach the planner? how much do the
/// predictor's errors cost?).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaskSource {
    /// SSM with predicted gaze ĝ (Gaze2Nav as deployed).
    #[default]
    Predicted,
    /// SSM with recorded gaze (an oracle predictor).
    Recorded,
    /// All-zero masks (saliency removed).
    Empty,
}

impl std::str::FromStr for MaskSource {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "predicted" => Ok(MaskSource::Predicted),
            "recorded" => Ok(MaskSource::Recorded),
            "empty" => Ok(MaskSource::Empty),
            _ => Err(format!("unknown mask source {s:?} (predicted, recorded, empty)")),
        }
    }
}

/// Metrics of one evaluation (the `gazenav eval --json` object).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    /// `gaze2nav` or `vint`.
    pub model: String,
    /// The mode.
    pub mode: EvalMode,
    /// Mean ADE, m.
    pub ade: f64,
    /// Mean FDE, m.
    pub fde: f64,
    /// Mean discrete Fréchet distance (origin prepended), m.
    pub frechet: f64,
    /// Mean displacement cosine similarity.
    pub cos_sim: f64,
    /// Mean ADE per scenario (null where the test split has none).
    pub ade_by_scenario: BTreeMap<String, Option<f64>>,
    /// Gaze MAE (L1), px of the recording camera (null for ViNT).
    pub gaze_mae_px: Option<f64>,
    /// Gaze MAE (L1), normalised units (null for ViNT).
    pub gaze_mae_norm: Option<f64>,
    /// Micro-averaged saliency F1 (null for ViNT).
    pub saliency_f1: Option<f64>,
    /// Evaluated samples.
    pub samples: usize,
}

const EVAL_BATCH: usize = 64;

fn to_p2(t: Tensor<3>) -> Vec<Vec<P2>> {
    let [b, k, _] = t.dims();
    let v = t.into_data().convert::<f32>().try_to_vec::<f32>().map_err(|e| format!("{e:?}")).expect("f32 tensor");
    (0..b).map(|i| (0..k).map(|j| [v[(i * k + j) * 2] as f64, v[(i * k + j) * 2 + 1] as f64]).collect()).collect()
}

/// Evaluates the run in `run` on the held-out recordings of `data` in `mode`.
pub fn evaluate(run: &Path, data: &Path, mode: EvalMode) -> anyhow::Result<EvalResult> {
    evaluate_with(run, data, mode, MaskSource::Predicted)
}

/// [`evaluate`] with the planner's masks from `masks` (diagnostics; Gaze2Nav only).
pub fn evaluate_with(run: &Path, data: &Path, mode: EvalMode, mask_source: MaskSource) -> anyhow::Result<EvalResult> {
    let run = RunDir::open(run)?;
    let cfg = &run.config;
    let p = cfg.model_preset()?;
    let test = run.split()?.test;
    let d = load(data, p.input, p.past, p.future, cfg.tau, Some(&test))?;
    let dev = inference_device(cfg)?;
    let wins = windows(&d, &test);
    anyhow::ensure!(!wins.is_empty(), "no test samples in {}", data.display());
    let (preds, gaze_mae_px, gaze_mae_norm, saliency_f1) = match cfg.model {
        ModelKind::Vint => {
            let m = load_module(&run, "vint", Vint::new(&p, &dev))?.valid();
            let preds = plan_all(&d, &wins, &p, &dev, None, |b| m.forward(&b.frames))?;
            (preds, None, None, None)
        }
        ModelKind::Gaze2nav => {
            let g = load_module(&run, "gaze", GazePredictor::new(&p, &dev))?.valid();
            let m = load_module(&run, "planner", MotionPlanner::new(&p, &dev))?.valid();
            let ghat = predict_gaze(&d, &g, mode, &dev);
            let (mut pg, mut tg, mut f1) = (vec![], vec![], SaliencyF1::default());
            let mut masks = vec![];
            let mut px = (0.0, 0usize);
            for (r, rec) in d.recs.iter().enumerate() {
                let (mk, ids) = match_saliency(rec, &ghat[r], d.input, cfg.tau)?;
                for (s, id) in ids.iter().enumerate() {
                    f1.add(id, &rec.salient[s]);
                    if let (Some(a), Some(b)) = (ghat[r][s], rec.gaze_norm(s)) {
                        pg.push(a);
                        tg.push(b);
                        let one = gaze_mae(&[a], &[b], rec.camera.0 as f64, rec.camera.1 as f64);
                        px = (px.0 + one.px, px.1 + 1);
                    }
                }
                masks.push(match mask_source {
                    MaskSource::Predicted => mk,
                    MaskSource::Recorded => rec.masks.clone(),
                    MaskSource::Empty => rec.masks.iter().map(|m| vec![0.0; m.len()]).collect(),
                });
            }
            let (mae_px, mae_n) = if pg.is_empty() { (None, None) } else { (Some(px.0 / px.1 as f64), Some(gaze_mae(&pg, &tg, 1.0, 1.0).norm)) };
            let preds = plan_all(&d, &wins, &p, &dev, Some(&masks), |b| m.forward(&planner_input(b)).waypoints)?;
            (preds, mae_px, mae_n, Some(f1.f1()))
        }
    };
    let n = wins.len() as f64;
    let (mut a, mut f, mut fr, mut c) = (0.0, 0.0, 0.0, 0.0);
    let mut by: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for (w, pr) in wins.iter().zip(&preds) {
        let truth: &[P2] = w.future.as_deref().expect("sample windows");
        let e = ade(pr, truth);
        a += e;
        f += fde(pr, truth);
        fr += frechet_from_origin(pr, truth);
        c += cos_sim(pr, truth);
        let s = by.entry(d.recs[w.rec].scenario.name().to_string()).or_default();
        s.0 += e;
        s.1 += 1;
    }
    let mut ade_by_scenario: BTreeMap<String, Option<f64>> = Scenario::GAZENAV.iter().map(|s| (s.name().to_string(), None)).collect();
    for (k, (sum, cnt)) in by {
        ade_by_scenario.insert(k, Some(sum / cnt as f64));
    }
    Ok(EvalResult { model: cfg.model.name().into(), mode, ade: a / n, fde: f / n, frechet: fr / n, cos_sim: c / n, ade_by_scenario, gaze_mae_px, gaze_mae_norm, saliency_f1, samples: wins.len() })
}

/// Waypoints of every window, in batches; `masks[r][s]` are the planner's masks.
fn plan_all(d: &Data, wins: &[Window], p: &ModelPreset, dev: &Device, masks: Option<&Vec<Vec<Vec<f32>>>>, f: impl Fn(&crate::batch::Batch) -> Tensor<3>) -> anyhow::Result<Vec<Vec<P2>>> {
    let no_gaze = |_: usize, _: usize| None;
    let mask = |r: usize, s: usize| -> &[f32] { masks.map_or(d.recs[r].masks[s].as_slice(), |m| m[r][s].as_slice()) };
    let src = Sources { gaze: &no_gaze, mask: &mask };
    let needs = crate::batch::Needs { masks: masks.is_some(), heatmaps: false };
    let mut out = vec![];
    for c in wins.chunks(EVAL_BATCH) {
        out.extend(to_p2(f(&build(d, c, needs, &src, p.future, dev))));
    }
    Ok(out)
}

/// ĝ per recording and step (None where the predictor cannot run).
fn predict_gaze(d: &Data, g: &GazePredictor, mode: EvalMode, dev: &Device) -> Vec<Vec<Option<[f64; 2]>>> {
    let mut pred: Vec<Vec<Option<[f64; 2]>>> = d.recs.iter().map(|r| vec![None; r.steps.len()]).collect();
    let gw: Vec<Vec<usize>> = d.recs.iter().map(|r| r.gaze_windows(d.past)).collect();
    let needs = crate::batch::Needs { masks: false, heatmaps: true };
    let empty: &[f32] = &[];
    let no_mask = |_: usize, _: usize| empty;
    let run = |wins: &[Window], pred: &Vec<Vec<Option<[f64; 2]>>>| -> Vec<[f64; 2]> {
        let recorded = |r: usize, s: usize| d.recs[r].gaze_norm(s);
        let own = |r: usize, s: usize| pred[r][s];
        let b = match mode {
            EvalMode::TeacherForced => build(d, wins, needs, &Sources { gaze: &recorded, mask: &no_mask }, 0, dev),
            EvalMode::Deployment => build(d, wins, needs, &Sources { gaze: &own, mask: &no_mask }, 0, dev),
        };
        let v = g.forward(&gaze_input(&b)).gaze.into_data().convert::<f32>().try_to_vec::<f32>().map_err(|e| format!("{e:?}")).expect("f32 tensor");
        v.chunks(2).map(|c| [c[0] as f64, c[1] as f64]).collect()
    };
    match mode {
        EvalMode::TeacherForced => {
            let all: Vec<Window> = gw.iter().enumerate().flat_map(|(r, ss)| ss.iter().map(move |&s| Window { rec: r, step: s, future: None })).collect();
            for c in all.chunks(EVAL_BATCH) {
                let out = run(c, &pred);
                for (w, o) in c.iter().zip(out) {
                    pred[w.rec][w.step] = Some(o);
                }
            }
        }
        EvalMode::Deployment => {
            // Lock-step over step indices, one window per recording: step s needs ĝ at s−T … s−1.
            let max = d.recs.iter().map(|r| r.steps.len()).max().unwrap_or(0);
            for s in 0..max {
                let c: Vec<Window> = gw.iter().enumerate().filter(|(_, ss)| ss.binary_search(&s).is_ok()).map(|(r, _)| Window { rec: r, step: s, future: None }).collect();
                if c.is_empty() {
                    continue;
                }
                let out = run(&c, &pred);
                for (w, o) in c.iter().zip(out) {
                    pred[w.rec][w.step] = Some(o);
                }
            }
        }
    }
    pred
}

/// ADE of the **mean training future** on a run's held-out recordings: the constant guess that
/// ignores every input. A planner that does not beat it has learned nothing from its frames
/// (the speed of the walker dominates the waypoints: most of this guess's error is forward).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanFutureReference {
    /// The k mean training waypoints (forward, left), m.
    pub waypoints: Vec<P2>,
    /// Its ADE on the held-out samples, m.
    pub ade: f64,
    /// Its ADE per scenario (null where the test split has none).
    pub ade_by_scenario: BTreeMap<String, Option<f64>>,
    /// Held-out samples.
    pub samples: usize,
}

/// [`MeanFutureReference`] of the run in `run` on `data` (samples are cut exactly as for
/// training; no frame is decoded).
pub fn mean_future_reference(run: &Path, data: &Path) -> anyhow::Result<MeanFutureReference> {
    use gazenav_data::samples::{cut_samples, SampleConfig};
    use gazenav_data::sync::{synchronise, SyncConfig};
    let run = RunDir::open(run)?;
    let p = run.config.model_preset()?;
    let split = run.split()?;
    let sc = SampleConfig { past: p.past, future: p.future, stride: 1, require_gaze: false };
    let (mut train, mut test) = (vec![], vec![]);
    for rec in gazenav_data::open_dataset(data)? {
        let id = &rec.meta.id;
        let side = if split.train.contains(id) { &mut train } else if split.test.contains(id) { &mut test } else { continue };
        side.extend(cut_samples(id, rec.meta.scenario, &synchronise(&rec, &SyncConfig::default())?, &sc));
    }
    anyhow::ensure!(!train.is_empty() && !test.is_empty(), "no training or no test samples in {}", data.display());
    let mut mean = vec![[0.0; 2]; p.future];
    for s in &train {
        for (m, f) in mean.iter_mut().zip(&s.future) {
            m[0] += f[0] / train.len() as f64;
            m[1] += f[1] / train.len() as f64;
        }
    }
    let total = test.iter().map(|s| ade(&mean, &s.future)).sum::<f64>() / test.len() as f64;
    let by = crate::metrics::ade_by_scenario(test.iter().map(|s| (s.scenario, mean.as_slice(), s.future.as_slice())));
    let ade_by_scenario = Scenario::GAZENAV.iter().map(|sc| (sc.name().to_string(), by.get(sc.name()).copied())).collect();
    Ok(MeanFutureReference { ade: total, waypoints: mean, ade_by_scenario, samples: test.len() })
}
