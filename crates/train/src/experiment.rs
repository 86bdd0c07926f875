//! Paired experiments over split seeds: which runs a row trains, which evaluations it reports,
//! and the summary tables with paired statistics (`gazenav experiment`).
//!
//! A **row** is one trained configuration ([`RowSpec`]): ViNT, Gaze2Nav, or a Gaze2Nav control
//! whose planner trains on other masks. Every row is trained once per split seed; within a seed
//! all rows share the split, the batch order and the initial frame encoder (see [`crate::run`]),
//! so differences between rows are paired. A row reports one or more **entries** (evaluation
//! mode × planner masks): Gaze2Nav is reported in the paper protocol (recorded-gaze masks,
//! teacher-forced gaze) and in gazenav's deployment protocol (predicted gaze and masks).
//!
//! Statistics, per entry against a baseline entry (ViNT, and the paper-protocol Gaze2Nav):
//! - per seed, the relative ADE difference and its sign;
//! - an exact two-sided **sign-flip permutation test** on the per-seed differences (all 2ⁿ sign
//!   patterns; with 5 seeds the smallest possible p is 2/32 = 0.0625);
//! - over test samples pooled across seeds, the mean paired per-sample ADE difference with a
//!   percentile **bootstrap** 95 % CI (samples resampled within each seed) and a Monte-Carlo
//!   sign-flip p-value. Samples of one recording are correlated, so this CI is narrower than
//!   the truth; the per-seed test is the conservative one.

use crate::config::{GazeMethod, ModelKind, PlannerMasks, TrainConfig};
use crate::eval::{EvalMode, EvalResult, MaskSource};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One trained configuration of an experiment: a model kind and the settings that make it the
/// paper's row of that name (each differs from Gaze2Nav, or from its baseline, only where its
/// name says; see [`RowSpec::apply`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RowSpec {
    /// Row name (one of [`ROW_NAMES`]).
    pub name: &'static str,
    /// Model trained.
    pub model: ModelKind,
    /// Masks the planner trains on.
    pub planner_masks: PlannerMasks,
    /// How a baseline uses recorded gaze.
    pub gaze_method: GazeMethod,
    /// α, when the row fixes it (w/o MotionReg: 0).
    pub alpha: Option<f64>,
    /// β, when the row fixes it (w/o GazeReg: 0).
    pub beta: Option<f64>,
    /// Evaluations reported: (mode, planner masks — for foveated rows, the gaze the frames are
    /// foveated around).
    pub evals: Vec<(EvalMode, MaskSource)>,
}

/// The rows `gazenav experiment` knows: the paper's Tables 2–4 (GNM, GNM+CGL, GNM+Foveated, ViNT,
/// ViNT+CGL, ViNT+Foveated, Gaze2Nav and the ablations) and gazenav's controls.
pub const ROW_NAMES: [&str; 14] = [
    "gnm",
    "gnm_cgl",
    "gnm_foveated",
    "vint",
    "vint_cgl",
    "vint_foveated",
    "gaze2nav",
    "wo_gaze",
    "wo_semantic",
    "wo_gazereg",
    "wo_motionreg",
    "salient_mask_pred",
    "gaze2nav_shuffled",
    "vint_pooled",
];

/// The row called `name`.
pub fn row_spec(name: &str) -> Option<RowSpec> {
    let (tf, dep) = (EvalMode::TeacherForced, EvalMode::Deployment);
    let no_gaze = vec![(dep, MaskSource::Predicted)];
    let both = vec![(tf, MaskSource::Recorded), (dep, MaskSource::Predicted)];
    let row = |name, model, gaze_method, evals: &Vec<(EvalMode, MaskSource)>| RowSpec {
        name,
        model,
        planner_masks: PlannerMasks::Recorded,
        gaze_method,
        alpha: None,
        beta: None,
        evals: evals.clone(),
    };
    use GazeMethod::{Cgl, Foveated, None as NoGaze};
    use ModelKind::{Gaze2nav, Gnm, SalientMaskPred, Vint, VintPooled};
    Some(match name {
        "gnm" => row("gnm", Gnm, NoGaze, &no_gaze),
        "gnm_cgl" => row("gnm_cgl", Gnm, Cgl, &no_gaze),
        "gnm_foveated" => row("gnm_foveated", Gnm, Foveated, &both),
        "vint" => row("vint", Vint, NoGaze, &no_gaze),
        "vint_cgl" => row("vint_cgl", Vint, Cgl, &no_gaze),
        "vint_foveated" => row("vint_foveated", Vint, Foveated, &both),
        "vint_pooled" => row("vint_pooled", VintPooled, NoGaze, &no_gaze),
        "gaze2nav" => row("gaze2nav", Gaze2nav, NoGaze, &both),
        "wo_semantic" => RowSpec {
            planner_masks: PlannerMasks::GazeHeatmap,
            ..row("wo_semantic", Gaze2nav, NoGaze, &both)
        },
        "wo_gazereg" => RowSpec {
            beta: Some(0.0),
            ..row("wo_gazereg", Gaze2nav, NoGaze, &both)
        },
        "wo_motionreg" => RowSpec {
            alpha: Some(0.0),
            ..row("wo_motionreg", Gaze2nav, NoGaze, &both)
        },
        // No gaze at test time: one entry, its own predicted sets.
        "salient_mask_pred" => RowSpec {
            beta: Some(0.0),
            ..row("salient_mask_pred", SalientMaskPred, NoGaze, &no_gaze)
        },
        "gaze2nav_shuffled" => RowSpec {
            planner_masks: PlannerMasks::Shuffled,
            ..row(
                "gaze2nav_shuffled",
                Gaze2nav,
                NoGaze,
                &vec![(tf, MaskSource::Shuffled)],
            )
        },
        // Every tracked pedestrian's mask: no gaze at all, so one entry serves both protocols.
        "wo_gaze" => RowSpec {
            planner_masks: PlannerMasks::AllPedestrians,
            ..row(
                "wo_gaze",
                Gaze2nav,
                NoGaze,
                &vec![(tf, MaskSource::AllPedestrians)],
            )
        },
        _ => return None,
    })
}

impl RowSpec {
    /// Sets this row's model and settings on `cfg` (leaving every other setting as given).
    /// `epochs` is ViNT's budget: Gaze2Nav-family rows train each phase for half of it (so the
    /// planner's two halves add up to ViNT's), and a foveated row's Gaze Predictor as many as
    /// Gaze2Nav's.
    pub fn apply(&self, cfg: &mut TrainConfig, epochs: usize) {
        cfg.model = self.model;
        cfg.planner_masks = self.planner_masks;
        cfg.gaze_method = self.gaze_method;
        if let Some(a) = self.alpha {
            cfg.alpha = a;
        }
        if let Some(b) = self.beta {
            cfg.beta = b;
        }
        cfg.epochs = if self.model.has_planner_phases() {
            epochs.div_ceil(2)
        } else {
            epochs
        };
        cfg.gaze_epochs = (self.gaze_method == GazeMethod::Foveated).then(|| epochs.div_ceil(2));
    }

    /// Whether the row uses gaze at test time (Gaze2Nav's family and the foveated baselines).
    pub fn gaze_at_test(&self) -> bool {
        self.model == ModelKind::Gaze2nav || self.gaze_method == GazeMethod::Foveated
    }

    /// The protocol of one of its entries: `none` (no gaze at test: ViNT, GNM, the CGL
    /// baselines, whose gaze is a training signal only), `deployment` (predicted gaze), `paper`
    /// (recorded-gaze or control masks, teacher-forced gaze), `teacher_forced_predicted`.
    pub fn protocol(&self, mode: EvalMode, masks: MaskSource) -> &'static str {
        match (self.gaze_at_test(), mode, masks) {
            (false, _, _) => "none",
            (_, EvalMode::Deployment, MaskSource::Predicted) => "deployment",
            (_, EvalMode::TeacherForced, MaskSource::Predicted) => "teacher_forced_predicted",
            _ => "paper",
        }
    }
}

/// One evaluated (row, seed, entry): a small JSON file of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Row name.
    pub row: String,
    /// Split seed.
    pub seed: u64,
    /// Protocol ([`protocol`]).
    pub protocol: String,
    /// The evaluation.
    pub result: EvalResult,
    /// Per-sample ADE in evaluation order (for paired sample statistics).
    pub sample_ade: Vec<f64>,
    /// Training wall time of the run, s (sum of its logged epochs).
    pub train_s: f64,
}

impl Cell {
    /// `row/protocol`: the key of an entry of the tables.
    pub fn entry(&self) -> String {
        format!("{}/{}", self.row, self.protocol)
    }
}

/// Mean and sample standard deviation (one definition for every table: `gazenav-data`'s).
pub use gazenav_data::MeanSd;

/// Exact two-sided sign-flip permutation p-value of the mean of paired differences `d`: the
/// share of the 2ⁿ sign patterns whose |mean| is at least the observed one (n ≤ 20).
pub fn sign_flip_exact(d: &[f64]) -> f64 {
    assert!(
        d.len() <= 20,
        "exact sign-flip test enumerates 2^n patterns"
    );
    let obs = d.iter().sum::<f64>().abs();
    let n = d.len();
    let mut hits = 0u64;
    for mask in 0u64..(1 << n) {
        let s: f64 = d
            .iter()
            .enumerate()
            .map(|(i, x)| if mask >> i & 1 == 1 { -x } else { *x })
            .sum();
        if s.abs() >= obs - 1e-12 * obs.max(1.0) {
            hits += 1;
        }
    }
    hits as f64 / (1u64 << n) as f64
}

/// Paired per-sample statistics over seeds: mean difference, bootstrap 95 % CI, sign-flip p.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleStats {
    /// Mean per-sample ADE difference (entry − baseline), m.
    pub mean_diff: f64,
    /// 2.5 % bootstrap percentile, m.
    pub ci_low: f64,
    /// 97.5 % bootstrap percentile, m.
    pub ci_high: f64,
    /// Monte-Carlo two-sided sign-flip p (10,000 draws).
    pub p: f64,
    /// Paired samples.
    pub samples: usize,
}

/// [`SampleStats`] of per-seed paired differences `per_seed` (each a seed's per-sample
/// differences), with a fixed RNG seed so the tables are reproducible.
pub fn sample_stats(per_seed: &[Vec<f64>]) -> SampleStats {
    let all: Vec<f64> = per_seed.iter().flatten().copied().collect();
    let n = all.len();
    let mean = all.iter().sum::<f64>() / n as f64;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed);
    let mut boots: Vec<f64> = (0..2000)
        .map(|_| {
            let mut s = 0.0;
            for d in per_seed {
                for _ in 0..d.len() {
                    s += d[rng.random_range(0..d.len())];
                }
            }
            s / n as f64
        })
        .collect();
    boots.sort_by(f64::total_cmp);
    let obs = mean.abs();
    let draws = 10_000;
    let mut hits = 0;
    for _ in 0..draws {
        let s: f64 = all
            .iter()
            .map(|x| if rng.random::<bool>() { -x } else { *x })
            .sum::<f64>()
            / n as f64;
        if s.abs() >= obs {
            hits += 1;
        }
    }
    SampleStats {
        mean_diff: mean,
        ci_low: boots[50],
        ci_high: boots[1949],
        p: (hits + 1) as f64 / (draws + 1) as f64,
        samples: n,
    }
}

/// An entry against a baseline entry, paired by seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// The baseline entry (`row/protocol`).
    pub baseline: String,
    /// Seeds both have.
    pub seeds: Vec<u64>,
    /// Per seed: 100 · (entry − baseline) / baseline ADE.
    pub delta_pct_per_seed: Vec<f64>,
    /// Mean entry ADE vs mean baseline ADE over those seeds, %.
    pub delta_pct: f64,
    /// Seeds where the entry's ADE is lower.
    pub lower_in: usize,
    /// Exact sign-flip p over the per-seed ADE differences.
    pub p: f64,
    /// Pooled per-sample statistics.
    pub samples: SampleStats,
}

/// One row of the summary tables (`tables.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    /// Row name.
    pub name: String,
    /// Protocol.
    pub protocol: String,
    /// Evaluation mode.
    pub mode: EvalMode,
    /// Planner masks at evaluation.
    pub masks: String,
    /// Horizon, s.
    pub horizon_s: f64,
    /// Seeds evaluated.
    pub seeds: Vec<u64>,
    /// ADE per seed (in `seeds` order), m.
    pub ade_per_seed: Vec<f64>,
    /// ADE, m.
    pub ade: MeanSd,
    /// FDE, m.
    pub fde: MeanSd,
    /// Fréchet (origin prepended), m.
    pub frechet: MeanSd,
    /// Step cosine.
    pub cos_sim: MeanSd,
    /// ADE per scenario.
    pub ade_by_scenario: BTreeMap<String, MeanSd>,
    /// Gaze MAE, camera px (Gaze2Nav rows).
    pub gaze_mae_px: Option<MeanSd>,
    /// Micro saliency F1 (Gaze2Nav rows).
    pub saliency_f1: Option<MeanSd>,
    /// The authors' definitions, mean ± sd over seeds.
    pub paper_units: BTreeMap<String, MeanSd>,
    /// Against ViNT (absent for ViNT itself or without ViNT cells).
    pub vs_vint: Option<Paired>,
    /// Against Gaze2Nav in the paper protocol.
    pub vs_gaze2nav: Option<Paired>,
    /// Mean training time per run, s.
    pub train_s: f64,
}

/// The summary of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tables {
    /// One row per entry.
    pub rows: Vec<TableRow>,
    /// The model-free references over the same seeds.
    pub references: References,
}

/// The model-free references of one split seed (a small JSON file of an experiment).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedReferences {
    /// Split seed.
    pub seed: u64,
    /// The constant mean training future.
    pub mean_future: crate::eval::MeanFutureReference,
    /// The gaze references.
    pub gaze: crate::eval::GazeReferences,
}

/// Model-free references, mean ± sd over seeds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct References {
    /// Seeds.
    pub seeds: Vec<u64>,
    /// ADE of the mean training future, m.
    pub mean_future_ade: Option<MeanSd>,
    /// Gaze MAE (camera px) of each gaze reference, and its micro saliency F1.
    pub gaze: BTreeMap<String, ReferenceRow>,
}

/// One gaze reference over seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceRow {
    /// Gaze MAE, camera px.
    pub gaze_mae_px: MeanSd,
    /// Micro saliency F1.
    pub saliency_f1: MeanSd,
    /// Per-axis gaze MAE at 160×128 (the authors' definition).
    pub paper_gaze_mae_px: MeanSd,
}

/// [`References`] of the seeds' references.
pub fn summarise_references(r: &[SeedReferences]) -> References {
    if r.is_empty() {
        return References::default();
    }
    let ms = |f: &dyn Fn(&SeedReferences) -> f64| MeanSd::of(&r.iter().map(f).collect::<Vec<_>>());
    let mut gaze = BTreeMap::new();
    type Pick = fn(&crate::eval::GazeReferences) -> &crate::eval::GazeReference;
    let picks: [(&str, Pick); 3] = [
        ("previous_gaze", |g| &g.previous_gaze),
        ("image_centre", |g| &g.image_centre),
        ("nearest_pedestrian", |g| &g.nearest_pedestrian),
    ];
    for (name, pick) in picks {
        gaze.insert(
            name.to_string(),
            ReferenceRow {
                gaze_mae_px: ms(&|s| pick(&s.gaze).gaze_mae_px),
                saliency_f1: ms(&|s| pick(&s.gaze).saliency_f1),
                paper_gaze_mae_px: ms(&|s| pick(&s.gaze).paper_units.gaze_mae_px),
            },
        );
    }
    References {
        seeds: r.iter().map(|s| s.seed).collect(),
        mean_future_ade: Some(ms(&|s| s.mean_future.ade)),
        gaze,
    }
}

fn paired(cells: &[&Cell], base: &[&Cell], baseline: &str) -> Option<Paired> {
    let by_seed: BTreeMap<u64, &Cell> = base.iter().map(|c| (c.seed, *c)).collect();
    let pairs: Vec<(&Cell, &Cell)> = cells
        .iter()
        .filter_map(|c| by_seed.get(&c.seed).map(|b| (*c, *b)))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let d: Vec<f64> = pairs
        .iter()
        .map(|(c, b)| c.result.ade - b.result.ade)
        .collect();
    let per_seed: Vec<Vec<f64>> = pairs
        .iter()
        .map(|(c, b)| {
            assert_eq!(
                c.sample_ade.len(),
                b.sample_ade.len(),
                "paired cells of seed {} have different test samples",
                c.seed
            );
            c.sample_ade
                .iter()
                .zip(&b.sample_ade)
                .map(|(x, y)| x - y)
                .collect()
        })
        .collect();
    let (mc, mb) = (
        pairs.iter().map(|(c, _)| c.result.ade).sum::<f64>(),
        pairs.iter().map(|(_, b)| b.result.ade).sum::<f64>(),
    );
    Some(Paired {
        baseline: baseline.to_string(),
        seeds: pairs.iter().map(|(c, _)| c.seed).collect(),
        delta_pct_per_seed: pairs
            .iter()
            .map(|(c, b)| 100.0 * (c.result.ade - b.result.ade) / b.result.ade)
            .collect(),
        delta_pct: 100.0 * (mc - mb) / mb,
        lower_in: d.iter().filter(|x| **x < 0.0).count(),
        p: sign_flip_exact(&d),
        samples: sample_stats(&per_seed),
    })
}

/// Summarises evaluated cells into [`Tables`] (entries in first-seen order).
pub fn summarise(cells: &[Cell]) -> Tables {
    let mut order: Vec<String> = vec![];
    let mut groups: BTreeMap<String, Vec<&Cell>> = BTreeMap::new();
    for c in cells {
        let e = c.entry();
        if !groups.contains_key(&e) {
            order.push(e.clone());
        }
        groups.entry(e).or_default().push(c);
    }
    for g in groups.values_mut() {
        g.sort_by_key(|c| c.seed);
    }
    let vint = groups.get("vint/none").cloned();
    let g2n = groups.get("gaze2nav/paper").cloned();
    let rows = order
        .iter()
        .map(|e| {
            let g = &groups[e];
            let first = &g[0].result;
            let col = |f: &dyn Fn(&EvalResult) -> f64| {
                MeanSd::of(&g.iter().map(|c| f(&c.result)).collect::<Vec<_>>())
            };
            let opt = |f: &dyn Fn(&EvalResult) -> Option<f64>| {
                let v: Vec<f64> = g.iter().filter_map(|c| f(&c.result)).collect();
                (!v.is_empty()).then(|| MeanSd::of(&v))
            };
            let mut by = BTreeMap::new();
            for k in first.ade_by_scenario.keys() {
                let v: Vec<f64> = g
                    .iter()
                    .filter_map(|c| c.result.ade_by_scenario.get(k).copied().flatten())
                    .collect();
                if !v.is_empty() {
                    by.insert(k.clone(), MeanSd::of(&v));
                }
            }
            let mut pu = BTreeMap::new();
            pu.insert("ade_mse".to_string(), col(&|r| r.paper_units.ade_mse));
            pu.insert("fde".to_string(), col(&|r| r.paper_units.fde));
            pu.insert("frechet".to_string(), col(&|r| r.paper_units.frechet));
            pu.insert("cos_sim".to_string(), col(&|r| r.paper_units.cos_sim));
            if let Some(m) = opt(&|r| r.paper_units.gaze_mae_px) {
                pu.insert("gaze_mae_px".to_string(), m);
            }
            if let Some(m) = opt(&|r| r.paper_units.saliency_f1) {
                pu.insert("saliency_f1".to_string(), m);
            }
            TableRow {
                name: g[0].row.clone(),
                protocol: g[0].protocol.clone(),
                mode: first.mode,
                masks: first.masks.clone(),
                horizon_s: first.horizon_s,
                seeds: g.iter().map(|c| c.seed).collect(),
                ade_per_seed: g.iter().map(|c| c.result.ade).collect(),
                ade: col(&|r| r.ade),
                fde: col(&|r| r.fde),
                frechet: col(&|r| r.frechet),
                cos_sim: col(&|r| r.cos_sim),
                ade_by_scenario: by,
                gaze_mae_px: opt(&|r| r.gaze_mae_px),
                saliency_f1: opt(&|r| r.saliency_f1),
                paper_units: pu,
                vs_vint: vint
                    .as_ref()
                    .filter(|_| e != "vint/none")
                    .and_then(|b| paired(g, b, "vint/none")),
                vs_gaze2nav: g2n
                    .as_ref()
                    .filter(|_| e != "gaze2nav/paper")
                    .and_then(|b| paired(g, b, "gaze2nav/paper")),
                train_s: g.iter().map(|c| c.train_s).sum::<f64>() / g.len() as f64,
            }
        })
        .collect();
    Tables {
        rows,
        references: References::default(),
    }
}

/// A Markdown rendering of [`Tables`]: the comparison table (gazenav units), the paper-unit
/// table and the per-seed ADE.
pub fn markdown(t: &Tables) -> String {
    let ms = |m: &MeanSd, d: usize| format!("{:.d$} ± {:.d$}", m.mean, m.sd);
    let opt = |m: &Option<MeanSd>, d: usize| m.as_ref().map_or("—".to_string(), |m| ms(m, d));
    let vs = |p: &Option<Paired>| {
        p.as_ref().map_or("—".to_string(), |p| {
            let signs: String = p
                .delta_pct_per_seed
                .iter()
                .map(|d| if *d < 0.0 { '−' } else { '+' })
                .collect();
            format!(
                "{:+.1} % ({signs}, p = {:.3}; samples {:+.4} m [{:+.4}, {:+.4}])",
                p.delta_pct, p.p, p.samples.mean_diff, p.samples.ci_low, p.samples.ci_high
            )
        })
    };
    let mut s = String::from("| row | protocol | masks | seeds | ADE m | FDE m | Fréchet m | cos | ADE follow / overtake / cross | gaze MAE px | F1 | vs ViNT (signs per seed) | vs Gaze2Nav paper |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &t.rows {
        let by = |k: &str| {
            r.ade_by_scenario
                .get(k)
                .map_or("—".to_string(), |m| format!("{:.4}", m.mean))
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} / {} / {} | {} | {} | {} | {} |\n",
            r.name,
            r.protocol,
            r.masks,
            r.seeds.len(),
            ms(&r.ade, 4),
            ms(&r.fde, 4),
            ms(&r.frechet, 4),
            ms(&r.cos_sim, 4),
            by("following"),
            by("overtaking"),
            by("crossing"),
            opt(&r.gaze_mae_px, 1),
            opt(&r.saliency_f1, 3),
            vs(&r.vs_vint),
            vs(&r.vs_gaze2nav)
        );
    }
    s += "\nIn the authors' metric definitions (`paper_units`):\n\n| row | protocol | \"ADE\" (MSE) m² | FDE m | Fréchet (no origin) m | cos (cumulative) | gaze MAE px @160×128 | set F1 |\n|---|---|---|---|---|---|---|---|\n";
    for r in &t.rows {
        let p = |k: &str, d: usize| r.paper_units.get(k).map_or("—".to_string(), |m| ms(m, d));
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.name,
            r.protocol,
            p("ade_mse", 5),
            p("fde", 4),
            p("frechet", 4),
            p("cos_sim", 4),
            p("gaze_mae_px", 1),
            p("saliency_f1", 3)
        );
    }
    if let Some(m) = &t.references.mean_future_ade {
        s += &format!("\nReferences over seeds {:?}: mean training future ADE {}.\n\n| gaze reference | gaze MAE px | saliency F1 | gaze MAE px @160×128 (paper) |\n|---|---|---|---|\n", t.references.seeds, ms(m, 4));
        for (k, r) in &t.references.gaze {
            s += &format!(
                "| {k} | {} | {} | {} |\n",
                ms(&r.gaze_mae_px, 1),
                ms(&r.saliency_f1, 3),
                ms(&r.paper_gaze_mae_px, 1)
            );
        }
    }
    s += "\nADE per seed (m):\n\n| row | protocol | per seed |\n|---|---|---|\n";
    for r in &t.rows {
        let v: Vec<String> = r
            .seeds
            .iter()
            .zip(&r.ade_per_seed)
            .map(|(s, a)| format!("{s}: {a:.4}"))
            .collect();
        s += &format!("| {} | {} | {} |\n", r.name, r.protocol, v.join(", "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_flip_by_hand() {
        // All five differences negative: only the all-negative and all-positive patterns reach
        // |sum| = 15 → 2/32.
        assert!((sign_flip_exact(&[-1.0, -2.0, -3.0, -4.0, -5.0]) - 2.0 / 32.0).abs() < 1e-12);
        // Zero effect: every pattern reaches 0.
        assert_eq!(sign_flip_exact(&[0.0, 0.0]), 1.0);
        // d = (1, −1, 3): observed |3|; patterns with |sum| ≥ 3: (1,−1,3)=3, (−1,1,3)=3,
        // (1,1,3)=5, (−1,−1,3)=1 ✗ and their negatives → 6/8.
        assert!((sign_flip_exact(&[1.0, -1.0, 3.0]) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn sample_stats_see_a_shift() {
        let shifted: Vec<Vec<f64>> = (0..3)
            .map(|s| {
                (0..200)
                    .map(|i| -0.01 + 0.001 * (((i * 7 + s) % 11) as f64 - 5.0))
                    .collect()
            })
            .collect();
        let st = sample_stats(&shifted);
        assert!(
            (st.mean_diff + 0.01).abs() < 1e-3 && st.ci_high < 0.0 && st.p < 0.01,
            "{st:?}"
        );
        let null: Vec<Vec<f64>> = vec![(0..400)
            .map(|i| if i % 2 == 0 { 0.01 } else { -0.01 })
            .collect()];
        let st = sample_stats(&null);
        assert!(st.ci_low < 0.0 && st.ci_high > 0.0 && st.p > 0.5, "{st:?}");
        assert_eq!(st.samples, 400);
    }

    #[test]
    fn rows_are_named_and_paired() {
        for n in ROW_NAMES {
            assert_eq!(row_spec(n).unwrap().name, n);
        }
        assert!(row_spec("nope").is_none());
        let g = row_spec("gaze2nav").unwrap();
        assert_eq!(g.protocol(g.evals[0].0, g.evals[0].1), "paper");
        assert_eq!(g.protocol(g.evals[1].0, g.evals[1].1), "deployment");
        let c = row_spec("vint_cgl").unwrap();
        assert_eq!(c.protocol(c.evals[0].0, c.evals[0].1), "none");
        let f = row_spec("gnm_foveated").unwrap();
        assert_eq!(f.protocol(f.evals[1].0, f.evals[1].1), "deployment");
        assert_eq!(
            row_spec("wo_gaze").unwrap().planner_masks,
            PlannerMasks::AllPedestrians
        );
    }

    /// The fields of a row's run config that differ from `base`'s (as JSON keys).
    fn changed(row: &str, base: &str) -> Vec<String> {
        let cfg = |name: &str| {
            let mut c = TrainConfig::new(ModelKind::Vint, "d", "o");
            row_spec(name).unwrap().apply(&mut c, 4);
            serde_json::to_value(c).unwrap()
        };
        let (a, b) = (cfg(row), cfg(base));
        let (a, b) = (a.as_object().unwrap(), b.as_object().unwrap());
        let mut k: Vec<String> = a.keys().filter(|k| a[*k] != b[*k]).cloned().collect();
        k.sort();
        k
    }

    /// Each ablation and gaze-integration row differs from its reference only where its name
    /// says.
    #[test]
    fn each_row_differs_only_where_its_name_says() {
        assert_eq!(changed("wo_gaze", "gaze2nav"), ["planner_masks"]);
        assert_eq!(changed("wo_semantic", "gaze2nav"), ["planner_masks"]);
        assert_eq!(changed("wo_gazereg", "gaze2nav"), ["beta"]);
        assert_eq!(changed("wo_motionreg", "gaze2nav"), ["alpha"]);
        assert_eq!(changed("gaze2nav_shuffled", "gaze2nav"), ["planner_masks"]);
        assert_eq!(changed("vint_cgl", "vint"), ["gaze_method"]);
        assert_eq!(changed("gnm_cgl", "gnm"), ["gaze_method"]);
        // Foveated also trains its own Gaze Predictor, on Gaze2Nav's predictor budget.
        assert_eq!(
            changed("vint_foveated", "vint"),
            ["gaze_epochs", "gaze_method"]
        );
        assert_eq!(changed("gnm", "vint"), ["model"]);
        // SalientMaskPred: another salient-set route, and no A_gaze for β.
        assert_eq!(changed("salient_mask_pred", "gaze2nav"), ["beta", "model"]);
        assert_eq!(changed("salient_mask_pred", "wo_gazereg"), ["model"]);
    }
}
