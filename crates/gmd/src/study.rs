//! The study, end to end and resumable: simulate the environments dataset, cut tuples, train
//! the gaze network (Table I), train every policy of Table II over several seeds, MC-dropout
//! uncertainty (Table IV), and write `results.json` in the format.
//!
//! Every stage leaves its result in the output folder, written atomically, and is skipped when
//! its result is there: a killed study run again continues where it stopped (training resumes
//! from the engine's last epoch checkpoint). `study.json` records the configuration; a run with
//! a different one in the same folder is refused.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::module::Module;
use burn::tensor::Device;
use gazenav_data::{Recording, Scenario};
use gazenav_engine::{
    best_model, fit, init_seed, load_model, Checkpoints, FitConfig, Progress, Schedule,
};
use gazenav_gaze::saliency::{cc, kl_div};
use gazenav_models::pix2pix::Pix2PixConfig;
use gazenav_sim::environments::{plan_environments, planned, EnvironmentsSpec};
use serde::{Deserialize, Serialize};

use crate::build::{build_set, BuildConfig};
use crate::gaze_net::{estimate_maps, predicted_maps, real_maps, GazeNet, GazeNetTask};
use crate::policy::{mae_deg, predict, BranchedPilot, PilotLoss, PilotTask};
use crate::set::{Split, TupleSet, CROP_H, CROP_W};
use crate::store;
use crate::uncertainty::{mc_dropout, McDropout};
use crate::variant::{GazeSource, ModelKind, Variant, PAPER_DP_UNIFORM};

/// Errors of the study.
pub type Result<T> = std::result::Result<T, StudyError>;

/// Why the study stopped.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Reading or writing data.
    #[error(transparent)]
    Data(#[from] gazenav_data::DataError),
    /// Simulating.
    #[error(transparent)]
    Sim(#[from] gazenav_sim::SimError),
    /// Building tuples.
    #[error(transparent)]
    Build(#[from] crate::build::BuildError),
    /// Training.
    #[error(transparent)]
    Engine(#[from] gazenav_engine::EngineError),
    /// A configuration that cannot run.
    #[error("{0}")]
    Invalid(String),
}

fn one() -> f64 {
    1.0
}

/// The run seed of the figure runs (dp grid, data efficiency, matched uniform dropout).
pub const FIGURE_SEED: u64 = 0;

/// Uniform dropout whose mean drop probability equals gaze dropout's at dp 0.7 (the paper's
/// Table IV "unified the average drop probability": 0.66 there): 0.7 · (1 − mean Ĝ), Ĝ the
/// min–max-normalised training maps.
pub fn matched_uniform_dp(set: &TupleSet, train: &[usize]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for &i in train {
        let m = set.real_map(i);
        let (lo, hi) = m
            .iter()
            .fold((255u8, 0u8), |(a, b), &v| (a.min(v), b.max(v)));
        if hi > lo {
            let span = (hi - lo) as f64;
            sum += m.iter().map(|&v| (v - lo) as f64 / span).sum::<f64>() / m.len() as f64;
            n += 1;
        }
    }
    0.7 * (1.0 - sum / n.max(1) as f64)
}

/// Everything that fixes a study's numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyConfig {
    /// Preset name this configuration came from.
    pub preset: String,
    /// Scenario (`overtaking` or `crossing`).
    pub scenario: String,
    /// Simulated participants.
    pub participants: usize,
    /// Trials per participant and environment.
    pub trials: usize,
    /// Trials trained on (the rest of the training environments' trials are the seen test).
    pub train_trials: usize,
    /// Seconds per recording.
    pub seconds: f64,
    /// Dataset seed.
    pub data_seed: u64,
    /// Every `stride`-th frame is a tuple.
    pub stride: usize,
    /// Gaze-network preset (`tiny`, `paper`).
    pub gaze_net: String,
    /// Gaze-network epochs.
    pub gaze_epochs: usize,
    /// Size of the balanced gaze-network training subset.
    pub gaze_tuples: usize,
    /// Policy epochs.
    pub epochs: usize,
    /// Policy learning rate (Adam).
    pub lr: f64,
    /// Policy batch (the paper: 128).
    pub batch: usize,
    /// Command branches (2: following / passing, as the paper's two networks).
    pub branches: usize,
    /// Run seeds of Table II (paired: every policy sees the same seeds). Not part of the
    /// study's identity: a folder holds the runs of every seed asked for so far.
    pub seeds: Vec<u64>,
    /// MC-dropout passes (Table IV).
    pub mc_passes: usize,
    /// Test tuples per split for Table IV and Table I (evenly spaced).
    pub eval_tuples: usize,
    /// Threads for tuple building.
    pub threads: usize,
    /// Fig. 5's dp grid (uniform and estimated-gaze dropout; not part of the identity).
    #[serde(default)]
    pub dp_grid: Vec<f64>,
    /// Fig. 6's training fractions (uniform and real-gaze dropout, at a fixed number of
    /// optimiser steps; not part of the identity).
    #[serde(default)]
    pub fractions: Vec<f64>,
    /// Train Table IV's uniform dropout at the matched mean drop probability (not part of the
    /// identity).
    #[serde(default)]
    pub matched_uniform: bool,
}

impl StudyConfig {
    /// The study's size on two CPU cores: 4 participants × 4 trials × 36 s per environment
    /// (80 recordings), every 2nd frame, Pix2Pix tiny, 3 seeds.
    pub fn study() -> Self {
        StudyConfig {
            preset: "study".into(),
            scenario: "overtaking".into(),
            participants: 4,
            trials: 4,
            train_trials: 2,
            seconds: 36.0,
            data_seed: 1,
            stride: 2,
            gaze_net: "tiny".into(),
            gaze_epochs: 10,
            gaze_tuples: 1800,
            epochs: 5,
            lr: 3e-4,
            batch: 128,
            branches: 2,
            seeds: vec![0, 1, 2],
            mc_passes: 50,
            eval_tuples: 300,
            threads: 2,
            dp_grid: vec![0.1, 0.4, 0.7],
            fractions: vec![0.25],
            matched_uniform: true,
        }
    }

    /// A run that finishes in about a minute (tests, CI): 2 participants × 3 trials × 4 s.
    pub fn tiny() -> Self {
        StudyConfig {
            preset: "tiny".into(),
            participants: 2,
            trials: 3,
            seconds: 4.0,
            stride: 3,
            gaze_epochs: 1,
            gaze_tuples: 32,
            epochs: 1,
            batch: 16,
            seeds: vec![0],
            mc_passes: 5,
            eval_tuples: 20,
            dp_grid: vec![0.3],
            fractions: vec![0.5],
            ..Self::study()
        }
    }

    /// The preset called `name` (`tiny`, `study`).
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "tiny" => Some(Self::tiny()),
            "study" => Some(Self::study()),
            _ => None,
        }
    }

    fn scenario(&self) -> Result<Scenario> {
        Scenario::GAZENAV
            .into_iter()
            .find(|s| s.name() == self.scenario)
            .ok_or_else(|| StudyError::Invalid(format!("unknown scenario {:?}", self.scenario)))
    }

    fn env_spec(&self) -> Result<EnvironmentsSpec> {
        Ok(EnvironmentsSpec {
            participants: self.participants,
            trials: self.trials,
            train_trials: self.train_trials,
            seconds: self.seconds,
            ..EnvironmentsSpec::study(self.scenario()?, self.data_seed)
        })
    }
}

/// The policies of Table II, in table order.
pub fn table2_variants(centre_sigma_px: f64) -> Vec<Variant> {
    use GazeSource::*;
    use ModelKind::*;
    [
        (NoGaze, None),
        (UniformDropout, None),
        (GazeInput, Real),
        (GazeInput, Estimated),
        (GazeDropout, Real),
        (GazeDropout, Estimated),
        (CentreDropout, None),
    ]
    .into_iter()
    .map(|(k, g)| Variant::paper(k, g, centre_sigma_px))
    .collect()
}

/// One trained policy's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The policy.
    pub variant: Variant,
    /// Run seed.
    pub seed: u64,
    /// MAE in degrees by split (`seen`, `unseen`, `validation`).
    pub mae_deg: BTreeMap<String, f64>,
    /// MC dropout by split (policies with dropout).
    pub mc: BTreeMap<String, McDropout>,
    /// Training wall time, s.
    pub train_s: f64,
    /// Share of the training tuples used (Fig. 6), 1 otherwise.
    #[serde(default = "one")]
    pub train_fraction: f64,
    /// Epochs trained.
    #[serde(default)]
    pub epochs: usize,
    /// Mean share of the Grad-CAM mass (conv2) on pedestrians, by split (Fig. 7's numeric
    /// companion), with the share of crop area they cover for reference.
    #[serde(default)]
    pub cam: BTreeMap<String, CamShare>,
    /// How it was trained beyond the study's configuration (absent: the study's own recipe,
    /// MSE for the configured epochs, last epoch kept).
    #[serde(default)]
    pub recipe: Option<Recipe>,
    /// MAE split by what the expert did, by split: tuples where it held its heading
    /// (|label| < [`QUIET_DEG`]) and where it turned — where a policy's error comes from.
    #[serde(default)]
    pub mae_by_label: BTreeMap<String, ErrorBreakdown>,
}

/// Steering below this (degrees) counts as holding the heading in [`ErrorBreakdown`].
pub const QUIET_DEG: f64 = 1.0;

/// A split's MAE on the tuples where the expert held its heading and where it turned, beside
/// zero steering's on the same tuples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorBreakdown {
    /// Tuples with |label| < [`QUIET_DEG`].
    pub n_quiet: usize,
    /// The policy's MAE on them, degrees.
    pub quiet_deg: f64,
    /// Tuples with |label| ≥ [`QUIET_DEG`].
    pub n_turn: usize,
    /// The policy's MAE on them, degrees.
    pub turn_deg: f64,
    /// Zero steering's MAE on them (the mean |label|), degrees.
    pub turn_zero_deg: f64,
    /// Mean |prediction| on the quiet tuples, degrees (what the policy adds where the expert
    /// goes straight).
    pub quiet_pred_deg: f64,
}

impl ErrorBreakdown {
    /// The MAE over all the tuples, degrees (quiet and turning ones weighted by their counts).
    pub fn mae(&self) -> f64 {
        (self.quiet_deg * self.n_quiet as f64 + self.turn_deg * self.n_turn as f64)
            / (self.n_quiet + self.n_turn).max(1) as f64
    }

    fn of(set: &TupleSet, idx: &[usize], pred: &[f32], deg: f64) -> Self {
        let (mut nq, mut q, mut qp, mut nt, mut t, mut tz) = (0, 0.0, 0.0, 0, 0.0, 0.0);
        for (&i, &p) in idx.iter().zip(pred) {
            let y = set.meta[i].steering as f64 * deg;
            let p = p.clamp(-1.0, 1.0) as f64 * deg;
            if y.abs() < QUIET_DEG {
                nq += 1;
                q += (p - y).abs();
                qp += p.abs();
            } else {
                nt += 1;
                t += (p - y).abs();
                tz += y.abs();
            }
        }
        let per = |s: f64, n: usize| s / n.max(1) as f64;
        ErrorBreakdown {
            n_quiet: nq,
            quiet_deg: per(q, nq),
            n_turn: nt,
            turn_deg: per(t, nt),
            turn_zero_deg: per(tz, nt),
            quiet_pred_deg: per(qp, nq),
        }
    }
}

/// How one policy is trained: the loss, the epochs (before a training fraction's scaling), and
/// whether the epoch with the lowest validation MAE is kept instead of the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    /// Training loss.
    pub loss: PilotLoss,
    /// Epochs at the full training set.
    pub epochs: usize,
    /// Keep the epoch with the lowest validation MAE (chosen on validation, never on a test
    /// split).
    pub best_on_validation: bool,
}

impl Recipe {
    /// The study's own: MSE for the configured epochs, the last epoch kept.
    pub fn study(cfg: &StudyConfig) -> Self {
        Recipe {
            loss: PilotLoss::Mse,
            epochs: cfg.epochs,
            best_on_validation: false,
        }
    }

    /// The run-label suffix of a recipe other than the study's (`-l1-e20-best`).
    pub fn tag(&self) -> String {
        format!(
            "-{}-e{}{}",
            self.loss.name(),
            self.epochs,
            if self.best_on_validation { "-best" } else { "" }
        )
    }
}

/// Where a policy's Grad-CAM mass lies, over a split's evaluation tuples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CamShare {
    /// Tuples with a non-zero CAM and at least one pedestrian.
    pub n: usize,
    /// Mean share of CAM mass on pedestrian pixels.
    pub on_pedestrians: f64,
    /// Mean share of the crop that pedestrians cover (what a uniform CAM would score).
    pub pedestrian_area: f64,
}

/// Table I's figures for one split: KL and CC of the estimated maps and of the centre blob
/// against the recorded maps, at the gaze network's resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapScores {
    /// Split name.
    pub split: String,
    /// Tuples scored.
    pub n: usize,
    /// Mean KL, Pix2Pix.
    pub kl_pix2pix: f64,
    /// Mean CC, Pix2Pix.
    pub cc_pix2pix: f64,
    /// Mean KL, centre blob.
    pub kl_centre: f64,
    /// Mean CC, centre blob.
    pub cc_centre: f64,
}

/// Progress lines of the study's stages.
pub trait StudyProgress: Progress {
    /// A stage started or advanced.
    fn stage(&mut self, what: &str);
}

fn spaced(idx: &[usize], n: usize) -> Vec<usize> {
    if idx.len() <= n {
        return idx.to_vec();
    }
    (0..n).map(|k| idx[k * idx.len() / n]).collect()
}

/// σ of the centre blob, crop pixels: the isotropic Gaussian about the crop centre fitted to the
/// training tuples' gaze peaks, √(mean r² / 2). Taken from the data, never from a test score
/// (the paper grid-searched it on validation; that costs a training per σ).
pub fn centre_sigma(set: &TupleSet, train: &[usize]) -> f64 {
    let (cx, cy) = ((CROP_W as f64 - 1.0) / 2.0, (CROP_H as f64 - 1.0) / 2.0);
    let r2: Vec<f64> = train
        .iter()
        .filter_map(|&i| set.meta[i].gaze_xy)
        .map(|(x, y)| (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2))
        .collect();
    if r2.is_empty() {
        return CROP_H as f64 / 4.0;
    }
    (r2.iter().sum::<f64>() / r2.len() as f64 / 2.0).sqrt()
}

/// A gaze-network training subset balanced over where people look (the paper balances its set,
/// "as the eye gaze was located at the center of the visual scene most of the time", without
/// saying how): the crop is cut into a 3×3 grid, tuples are binned by their map's peak, and
/// bins are drawn from in turn (a bin that runs out stops contributing) up to `n` tuples.
/// Deterministic: within a bin tuples are taken evenly spaced.
pub fn balanced_subset(set: &TupleSet, train: &[usize], n: usize) -> Vec<usize> {
    let mut bins: Vec<Vec<usize>> = vec![vec![]; 9];
    for &i in train {
        if let Some((x, y)) = set.meta[i].gaze_xy {
            let bx = ((x as usize * 3) / CROP_W).min(2);
            let by = ((y as usize * 3) / CROP_H).min(2);
            bins[by * 3 + bx].push(i);
        }
    }
    // Equal shares, the remainder going to bins with tuples left.
    let mut take = vec![0usize; 9];
    let mut left = n.min(bins.iter().map(Vec::len).sum());
    while left > 0 {
        let open: Vec<usize> = (0..9).filter(|&b| take[b] < bins[b].len()).collect();
        let share = (left / open.len()).max(1);
        for b in open {
            let t = share.min(bins[b].len() - take[b]).min(left);
            take[b] += t;
            left -= t;
            if left == 0 {
                break;
            }
        }
    }
    let mut out: Vec<usize> = bins
        .iter()
        .zip(&take)
        .flat_map(|(bin, &t)| spaced(bin, t))
        .collect();
    out.sort_unstable();
    out
}

/// What the study has cost so far, summed over every invocation that did work
/// (`OUT/cost.json`, updated after each stage): a study resumed over several sittings still
/// reports its whole wall time and the largest resident set any of its processes reached.
/// Stages found complete at the start of an invocation add nothing.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    /// Wall time by stage (`simulate`, `tuples`, `gaze_net`, `policies`), s.
    pub stages_s: BTreeMap<String, f64>,
    /// Invocations of `run_study` on this folder.
    pub invocations: usize,
    /// Peak resident set of any invocation, MB (Linux `VmHWM`; 0 where unknown).
    pub peak_rss_mb: f64,
}

impl Cost {
    fn path(out: &Path) -> PathBuf {
        out.join("cost.json")
    }

    /// The ledger of `out` (empty for a study begun before it existed).
    pub fn read(out: &Path) -> Result<Self> {
        let p = Self::path(out);
        Ok(if p.exists() {
            store::read_json(&p)?
        } else {
            Cost::default()
        })
    }

    /// Adds `secs` to `stage` and the process's peak resident set, and writes the ledger.
    fn add(out: &Path, stage: &str, secs: f64) -> Result<()> {
        let mut c = Self::read(out)?;
        *c.stages_s.entry(stage.to_string()).or_default() += secs;
        c.peak_rss_mb = c.peak_rss_mb.max(peak_rss_mb());
        store::write_json(&Self::path(out), &c)?;
        Ok(())
    }

    /// The study's wall time: every stage but `probe` (`gazenav gmd probe`'s extra runs), s.
    pub fn study_s(&self) -> f64 {
        self.stages_s
            .iter()
            .filter(|(k, _)| k.as_str() != "probe")
            .map(|(_, v)| v)
            .sum()
    }
}

/// This process's peak resident set, MB (`VmHWM` of `/proc/self/status`); 0 off Linux.
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// What every policy run of a study shares: its recordings, tuples (with the estimated maps),
/// training indices, θ_max, the centre blob's σ, Table I and the input normalisation.
struct Prepared {
    dirs: Vec<PathBuf>,
    set: TupleSet,
    train: Vec<usize>,
    deg: f64,
    sigma_c: f64,
    table1: Vec<MapScores>,
    norm: crate::set::Normalisation,
}

impl Prepared {
    /// What a policy run reads from the prepared study.
    fn ctx<'a>(&'a self, cfg: &'a StudyConfig, out: &'a Path) -> Ctx<'a> {
        Ctx {
            cfg,
            set: &self.set,
            val: self.set.indices(Split::Validation),
            norm: self.norm,
            deg: self.deg,
            dirs: &self.dirs,
            out,
        }
    }
}

/// Stages 1–3 of the study (data, tuples, gaze network), each skipped when its result is in
/// `out`.
fn prepare(cfg: &StudyConfig, out: &Path, progress: &mut dyn StudyProgress) -> Result<Prepared> {
    // 1. Data.
    let plan = plan_environments(&cfg.env_spec()?);
    progress.stage(&format!("simulating {} recordings", plan.len()));
    let missing = plan
        .iter()
        .any(|p| !out.join("data").join(&p.planned.id).exists());
    let t = Instant::now();
    let dirs: Vec<PathBuf> =
        gazenav_sim::preset::simulate_dataset(&out.join("data"), &planned(&plan), &mut |_, _| {})?;
    if missing {
        Cost::add(out, "simulate", t.elapsed().as_secs_f64())?;
    }
    // 2. Tuples.
    let tuples = out.join("tuples");
    let mut set = match store::read_set(&tuples)? {
        Some(s) => s,
        None => {
            progress.stage("cutting tuples and ground-truth maps");
            let b = BuildConfig {
                stride: cfg.stride,
                ..BuildConfig::default()
            };
            let t = Instant::now();
            let s = build_set(&dirs, &plan, &b, cfg.threads, &|_, _| {})?;
            store::write_set(&tuples, &s)?;
            Cost::add(out, "tuples", t.elapsed().as_secs_f64())?;
            s
        }
    };
    let train = set.indices(Split::Train);
    if train.is_empty() {
        return Err(StudyError::Invalid(
            "the study has no training tuples".into(),
        ));
    }
    let deg = theta_max_deg(&dirs[0])?;
    let sigma_c = centre_sigma(&set, &train);
    // 3. Gaze network.
    let pcfg = Pix2PixConfig::by_name(&cfg.gaze_net)
        .ok_or_else(|| StudyError::Invalid(format!("unknown gaze network {:?}", cfg.gaze_net)))?;
    let gdir = out.join("gaze_net");
    let est_path = tuples.join("est_maps.bin");
    let table1_path = gdir.join("table1.json");
    if !est_path.exists() || !table1_path.exists() {
        let t = Instant::now();
        let dev = Device::flex().autodiff();
        let subset = balanced_subset(&set, &train, cfg.gaze_tuples);
        progress.stage(&format!("gaze network on {} balanced tuples", subset.len()));
        let task = GazeNetTask {
            set: &set,
            train: subset,
            cfg: pcfg.clone(),
            batch_size: crate::gaze_net::PAPER_BATCH,
        };
        let fc = FitConfig {
            schedule: Schedule::LinearDecay {
                constant_epochs: cfg.gaze_epochs / 2,
            },
            weight_decay: 0.0,
            clip: f64::INFINITY,
            beta1: 0.5,
            seed: cfg.data_seed,
            ..FitConfig::new(cfg.gaze_epochs, 2e-4)
        };
        init_seed(&dev, cfg.data_seed, 0);
        let m = GazeNet::init(&pcfg, &dev);
        let (m, _) = fit(
            &task,
            m,
            &fc,
            0,
            "pix2pix",
            &gdir.join("ckpt"),
            true,
            &dev,
            progress,
        )?;
        let g = m.g.valid();
        let inner = Device::flex();
        progress.stage("estimating gaze maps");
        let all: Vec<usize> = (0..set.len()).collect();
        let maps = estimate_maps(&g, &pcfg, &set, &all, 64, &inner);
        let t1: Vec<MapScores> = [Split::Seen, Split::Unseen]
            .into_iter()
            .map(|s| {
                let idx = spaced(&set.indices(s), cfg.eval_tuples);
                map_scores(&g, &pcfg, &set, &idx, sigma_c, s, &inner)
            })
            .collect();
        store::write_json(&table1_path, &t1)?;
        store::write_est_maps(&est_path, &maps)?;
        Cost::add(out, "gaze_net", t.elapsed().as_secs_f64())?;
    }
    set.est_maps = Some(store::read_est_maps(&est_path, set.len())?);
    let table1: Vec<MapScores> = store::read_json(&table1_path)?;
    // 4. Policies.
    let norm = set.channel_stats(&train);
    // What a deployed policy needs besides its weights (`crate::live`).
    store::write_json(&out.join("norm.json"), &norm)?;
    Ok(Prepared {
        dirs,
        set,
        train,
        deg,
        sigma_c,
        table1,
        norm,
    })
}

/// Runs (or continues) the study in `out`.
pub fn run_study(cfg: &StudyConfig, out: &Path, progress: &mut dyn StudyProgress) -> Result<Study> {
    std::fs::create_dir_all(out).map_err(|e| gazenav_data::DataError::io(out, e))?;
    let cfg_path = out.join("study.json");
    if cfg_path.exists() {
        let saved: StudyConfig = store::read_json(&cfg_path)?;
        // The seeds are not part of a study's identity: runs of other seeds (e.g. one process
        // per seed) add to the same folder, and `results.json` reports the seeds asked for.
        let identity = |c: &StudyConfig| StudyConfig {
            seeds: vec![],
            dp_grid: vec![],
            fractions: vec![],
            matched_uniform: false,
            ..c.clone()
        };
        let same = identity(&saved) == identity(cfg);
        if !same {
            return Err(StudyError::Invalid(format!(
                "{} holds a study with another configuration (preset {:?}); use another --out",
                out.display(),
                saved.preset
            )));
        }
    } else {
        store::write_json(&cfg_path, cfg)?;
    }
    let t_start = Instant::now();
    let mut ledger = Cost::read(out)?;
    ledger.invocations += 1;
    store::write_json(&Cost::path(out), &ledger)?;
    let p = prepare(cfg, out, progress)?;
    let (set, train, sigma_c, deg) = (&p.set, &p.train[..], p.sigma_c, p.deg);
    let ctx = p.ctx(cfg, out);
    let recipe = Recipe::study(cfg);
    let mut runs = vec![];
    for &seed in &cfg.seeds {
        for v in table2_variants(sigma_c) {
            runs.push(ctx.policy(v, seed, train, 1.0, "", &recipe, progress)?);
        }
    }
    // 5. Figures 5 and 6 and Table IV's matched uniform dropout (seed FIGURE_SEED).
    let mut figures = vec![];
    let base = |k, g| Variant::paper(k, g, sigma_c);
    for &dp in &cfg.dp_grid {
        for mut v in [
            base(ModelKind::UniformDropout, GazeSource::None),
            base(ModelKind::GazeDropout, GazeSource::Estimated),
        ] {
            // The paper's own dp is Table II's run of the figure seed.
            if (v.dp - dp).abs() > 1e-9 {
                v.dp = dp;
                figures.push((v, 1.0, format!("-dp{dp}")));
            }
        }
    }
    for &f in &cfg.fractions {
        for v in [
            base(ModelKind::UniformDropout, GazeSource::None),
            base(ModelKind::GazeDropout, GazeSource::Real),
        ] {
            figures.push((v, f, format!("-frac{f}")));
        }
    }
    if cfg.matched_uniform {
        let mut v = base(ModelKind::UniformDropout, GazeSource::None);
        v.dp = matched_uniform_dp(set, train);
        figures.push((v, 1.0, "-matched".to_string()));
    }
    let mut extra = vec![];
    for (v, f, tag) in figures {
        extra.push(ctx.policy(v, FIGURE_SEED, train, f, &tag, &recipe, progress)?);
    }
    let references = references(set, train, deg);
    let study = Study {
        config: cfg.clone(),
        deg_per_unit: deg,
        centre_sigma_px: sigma_c,
        tuples: split_counts(set),
        table1: p.table1.clone(),
        runs,
        figures: extra,
        table3: match out.join("table3.json") {
            p if p.exists() => store::read_json(&p)?,
            _ => serde_json::json!([]),
        },
        references,
        wall_s: t_start.elapsed().as_secs_f64(),
        // Not in `results.json`: a resumed invocation must write the same results.
        cost: {
            Cost::add(out, "policies", 0.0)?;
            Cost::read(out)?
        },
    };
    store::write_json(&out.join("results.json"), &study.results_json())?;
    Ok(study)
}

/// What [`run_probe`] measured: the runs and, as their reference, zero steering's errors by
/// split (`train`, `validation`, `seen`, `unseen`).
#[derive(Debug, Clone, Serialize)]
pub struct Probe {
    /// One result per (seed, policy), seeds outermost.
    pub runs: Vec<RunResult>,
    /// Zero steering's [`ErrorBreakdown`] by split name.
    pub zero_steering: BTreeMap<String, ErrorBreakdown>,
}

/// The training probe (`gazenav gmd probe`): trains the Table II policies named `labels` (e.g.
/// `no_gaze`, `gaze_dropout-real`) of the study in `out` by `recipe` for each seed, into
/// `runs/LABEL{recipe.tag()}/seed-S` (resumable like the study's runs), on the study's own data,
/// gaze maps and normalisation. It asks why a policy does not beat zero steering: whether the
/// loss, the training budget or the inputs are what limits it.
pub fn run_probe(
    out: &Path,
    labels: &[String],
    seeds: &[u64],
    recipe: &Recipe,
    progress: &mut dyn StudyProgress,
) -> Result<Probe> {
    let cfg_path = out.join("study.json");
    if !cfg_path.exists() {
        return Err(StudyError::Invalid(format!(
            "{} holds no study (no study.json); run `gazenav gmd study --out` first",
            out.display()
        )));
    }
    let cfg: StudyConfig = store::read_json(&cfg_path)?;
    let p = prepare(&cfg, out, progress)?;
    let variants = table2_variants(p.sigma_c);
    let chosen: Vec<Variant> = labels
        .iter()
        .map(|l| {
            variants
                .iter()
                .find(|v| v.label() == *l)
                .copied()
                .ok_or_else(|| {
                    let known: Vec<String> = variants.iter().map(Variant::label).collect();
                    StudyError::Invalid(format!(
                        "unknown policy {l:?} (one of {})",
                        known.join(", ")
                    ))
                })
        })
        .collect::<Result<_>>()?;
    let ctx = p.ctx(&cfg, out);
    let mut runs = vec![];
    for &seed in seeds {
        for v in &chosen {
            runs.push(ctx.policy(*v, seed, &p.train, 1.0, &recipe.tag(), recipe, progress)?);
        }
    }
    Ok(Probe {
        zero_steering: zero_breakdown(&p, &cfg),
        runs,
    })
}

/// The training tuples a run's `train` error is measured on: as many as the validation split
/// holds (at least `eval_tuples`), evenly spaced — whether the policy fits what it was trained
/// on at all, at the cost of one validation pass.
fn fitted_tuples(train: &[usize], n_validation: usize, cfg: &StudyConfig) -> Vec<usize> {
    spaced(train, n_validation.max(cfg.eval_tuples))
}

/// Zero steering's MAE split like [`ErrorBreakdown`], by split, on the tuples each run is
/// measured on (the probe's reference).
fn zero_breakdown(p: &Prepared, cfg: &StudyConfig) -> BTreeMap<String, ErrorBreakdown> {
    let set = &p.set;
    let n_validation = set.indices(Split::Validation).len();
    [Split::Train, Split::Validation, Split::Seen, Split::Unseen]
        .into_iter()
        .map(|s| {
            let idx = match s {
                Split::Train => fitted_tuples(&p.train, n_validation, cfg),
                _ => set.indices(s),
            };
            let zero = vec![0.0f32; idx.len()];
            let b = ErrorBreakdown::of(set, &idx, &zero, p.deg);
            (s.name().to_string(), b)
        })
        .collect()
}

/// Grad-CAM mass on pedestrians over tuples `idx` (masks from each recording's instances).
#[allow(clippy::too_many_arguments)]
fn cam_share(
    model: &BranchedPilot,
    v: &Variant,
    set: &TupleSet,
    idx: &[usize],
    norm: &crate::set::Normalisation,
    dirs: &[PathBuf],
    _stride: usize,
    dev: &Device,
) -> Result<CamShare> {
    let cams = crate::gradcam::policy_cams(model, v, set, idx, norm, dev);
    let r0 = gazenav_gaze::gtmap::GtMapConfig::default().r0 as usize;
    let mut by_rec: BTreeMap<u32, BTreeMap<u32, Vec<bool>>> = BTreeMap::new();
    for &i in idx {
        by_rec
            .entry(set.meta[i].recording)
            .or_default()
            .insert(set.meta[i].frame, vec![]);
    }
    for (rec, frames) in by_rec.iter_mut() {
        let r = Recording::open(&dirs[*rec as usize])?;
        r.for_each_instances(|f| {
            if let Some(m) = frames.get_mut(&f.frame) {
                let mut crop = vec![false; CROP_H * CROP_W];
                for inst in &f.instances {
                    let Ok(rle) = gazenav_data::Rle::from_json(&inst.mask) else {
                        continue;
                    };
                    if rle.width as usize != CROP_W {
                        continue;
                    }
                    for (k, on) in rle.decode().into_iter().enumerate() {
                        let (y, x) = (k / CROP_W, k % CROP_W);
                        if on && (r0..r0 + CROP_H).contains(&y) {
                            crop[(y - r0) * CROP_W + x] = true;
                        }
                    }
                }
                *m = crop;
            }
        })?;
    }
    let (mut n, mut on, mut area) = (0usize, 0.0, 0.0);
    for (k, &i) in idx.iter().enumerate() {
        let mask = &by_rec[&set.meta[i].recording][&set.meta[i].frame];
        if mask.is_empty() || !mask.iter().any(|&b| b) {
            continue;
        }
        if let Some(share) = crate::gradcam::mass_on(&cams[k], 14, 47, mask, CROP_H, CROP_W) {
            n += 1;
            on += share;
            area += mask.iter().filter(|&&b| b).count() as f64 / mask.len() as f64;
        }
    }
    let d = n.max(1) as f64;
    Ok(CamShare {
        n,
        on_pedestrians: on / d,
        pedestrian_area: area / d,
    })
}

/// What training a policy needs besides its variant.
struct Ctx<'a> {
    cfg: &'a StudyConfig,
    set: &'a TupleSet,
    val: Vec<usize>,
    norm: crate::set::Normalisation,
    deg: f64,
    dirs: &'a [PathBuf],
    out: &'a Path,
}

impl Ctx<'_> {
    /// Trains (or reads back) one policy: `fraction` of the training tuples (evenly spaced) for
    /// `recipe.epochs / fraction` epochs (a fixed number of optimiser steps), then MAE by split
    /// (and on evenly spaced training tuples), MC dropout and Grad-CAM. The run folder is
    /// `runs/LABEL{tag}/seed-S`.
    #[allow(clippy::too_many_arguments)]
    fn policy(
        &self,
        v: Variant,
        seed: u64,
        train: &[usize],
        fraction: f64,
        tag: &str,
        recipe: &Recipe,
        progress: &mut dyn StudyProgress,
    ) -> Result<RunResult> {
        let (cfg, set, norm, deg) = (self.cfg, self.set, self.norm, self.deg);
        let label = format!("{}{tag}", v.label());
        let dir = self
            .out
            .join("runs")
            .join(&label)
            .join(format!("seed-{seed}"));
        let rp = dir.join("result.json");
        if rp.exists() {
            return Ok(store::read_json(&rp)?);
        }
        progress.stage(&format!("{label} seed {seed}"));
        let t0 = Instant::now();
        let n = ((train.len() as f64 * fraction).round() as usize).clamp(1, train.len());
        let epochs = ((recipe.epochs as f64 / fraction).round() as usize).max(1);
        let task = PilotTask {
            set,
            train: spaced(train, n),
            val: self.val.clone(),
            variant: v,
            norm,
            batch_size: cfg.batch,
            branches: cfg.branches,
            deg_per_unit: deg,
            loss: recipe.loss,
        };
        let fc = FitConfig {
            schedule: Schedule::Constant,
            weight_decay: 0.0,
            clip: f64::INFINITY,
            seed,
            checkpoints: Checkpoints {
                best_by: recipe.best_on_validation.then(|| "mae_deg".to_string()),
                ..Checkpoints::default()
            },
            ..FitConfig::new(epochs, cfg.lr)
        };
        let dev = Device::flex().autodiff();
        init_seed(&dev, seed, 0);
        let m = BranchedPilot::init(&v, cfg.branches, &dev);
        let (m, _) = fit(
            &task,
            m,
            &fc,
            0,
            &label,
            &dir.join("ckpt"),
            true,
            &dev,
            progress,
        )?;
        let m = match best_model(&dir.join("ckpt")).filter(|_| recipe.best_on_validation) {
            Some(p) => load_model(m, &p)?,
            None => m,
        };
        let mut cam = BTreeMap::new();
        for s in [Split::Seen, Split::Unseen] {
            let idx = spaced(&set.indices(s), cfg.eval_tuples);
            let share = cam_share(&m, &v, set, &idx, &norm, self.dirs, cfg.stride, &dev)?;
            cam.insert(s.name().to_string(), share);
        }
        let m = m.valid();
        let inner = Device::flex();
        let mut mae = BTreeMap::new();
        let mut mc = BTreeMap::new();
        let mut by_label = BTreeMap::new();
        let fitted = fitted_tuples(train, self.val.len(), cfg);
        let pass = gazenav_models::DropoutPass::Expectation;
        let p = predict(&m, &v, set, &fitted, &norm, pass, 256, &inner);
        mae.insert("train".to_string(), mae_deg(set, &fitted, &p, deg));
        by_label.insert(
            "train".to_string(),
            ErrorBreakdown::of(set, &fitted, &p, deg),
        );
        for s in [Split::Validation, Split::Seen, Split::Unseen] {
            let idx = set.indices(s);
            if idx.is_empty() {
                continue;
            }
            let p = predict(&m, &v, set, &idx, &norm, pass, 256, &inner);
            mae.insert(s.name().to_string(), mae_deg(set, &idx, &p, deg));
            by_label.insert(s.name().to_string(), ErrorBreakdown::of(set, &idx, &p, deg));
            let has_dropout = !matches!(v.kind, ModelKind::NoGaze | ModelKind::GazeInput);
            if has_dropout && s != Split::Validation {
                inner.seed(seed ^ 0x5EED);
                let e = spaced(&idx, cfg.eval_tuples);
                let r = mc_dropout(&m, &v, set, &e, &norm, cfg.mc_passes, deg, &inner);
                mc.insert(s.name().to_string(), r);
            }
        }
        let r = RunResult {
            variant: v,
            seed,
            mae_deg: mae,
            mc,
            train_s: t0.elapsed().as_secs_f64(),
            train_fraction: fraction,
            epochs,
            cam,
            recipe: (*recipe != Recipe::study(cfg)).then(|| recipe.clone()),
            mae_by_label: by_label,
        };
        store::write_json(&rp, &r)?;
        let stage = if r.recipe.is_some() {
            "probe"
        } else {
            "policies"
        };
        Cost::add(self.out, stage, r.train_s)?;
        // Read back: serde_json's float parsing is not an exact round trip, and a resumed
        // study reads every result from its file.
        Ok(store::read_json(&rp)?)
    }
}

fn theta_max_deg(dir: &Path) -> Result<f64> {
    let rec = Recording::open(dir)?;
    gazenav_sim::labels::recording_steer_scale(&rec)
        .map(f64::to_degrees)
        .ok_or_else(|| StudyError::Invalid(format!("{}: no steering scale", dir.display())))
}

fn split_counts(set: &TupleSet) -> BTreeMap<String, usize> {
    let mut m = BTreeMap::new();
    for t in &set.meta {
        *m.entry(t.split.name().to_string()).or_insert(0) += 1;
    }
    m
}

/// Zero steering and the training mean as references (MAE in degrees by split).
fn references(
    set: &TupleSet,
    train: &[usize],
    deg: f64,
) -> BTreeMap<String, BTreeMap<String, f64>> {
    let mean = train
        .iter()
        .map(|&i| set.meta[i].steering as f64)
        .sum::<f64>()
        / train.len() as f64;
    let mut out = BTreeMap::new();
    for (name, value) in [("zero_steering", 0.0), ("training_mean", mean)] {
        let mut m = BTreeMap::new();
        for s in [Split::Seen, Split::Unseen] {
            let idx = set.indices(s);
            let p = vec![value as f32; idx.len()];
            m.insert(s.name().to_string(), mae_deg(set, &idx, &p, deg));
        }
        out.insert(name.to_string(), m);
    }
    out
}

fn map_scores(
    g: &gazenav_models::pix2pix::UnetGenerator,
    pcfg: &Pix2PixConfig,
    set: &TupleSet,
    idx: &[usize],
    sigma_c: f64,
    split: Split,
    dev: &Device,
) -> MapScores {
    let pred = predicted_maps(g, pcfg, set, idx, 64, dev);
    let [h, w] = pcfg.input;
    let gt = real_maps(set, idx, pcfg.input, dev)
        .into_data()
        .try_to_vec::<f32>()
        .expect("f32");
    // The centre blob at the network's resolution (σ scaled with the rows).
    let blob = gazenav_models::gmd::centre_blob(h, w, sigma_c * h as f64 / CROP_H as f64, dev)
        .into_data()
        .try_to_vec::<f32>()
        .expect("f32");
    let blob: Vec<f64> = blob.iter().map(|&v| v as f64).collect();
    let (mut kp, mut cp, mut kc, mut cc_c, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
    for (k, p) in pred.iter().enumerate() {
        let t: Vec<f64> = gt[k * h * w..(k + 1) * h * w]
            .iter()
            .map(|&v| v as f64)
            .collect();
        let (c1, c2) = (cc(p, &t), cc(&blob, &t));
        if !(c1.is_finite() && c2.is_finite()) {
            continue; // an empty (blink-only) target map has no location
        }
        kp += kl_div(p, &t);
        cp += c1;
        kc += kl_div(&blob, &t);
        cc_c += c2;
        n += 1;
    }
    let d = n.max(1) as f64;
    MapScores {
        split: split.name().into(),
        n,
        kl_pix2pix: kp / d,
        cc_pix2pix: cp / d,
        kl_centre: kc / d,
        cc_centre: cc_c / d,
    }
}

/// A finished (or partly finished) study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Study {
    /// Its configuration.
    pub config: StudyConfig,
    /// Degrees per steering unit (θ_max).
    pub deg_per_unit: f64,
    /// σ of the centre blob, crop pixels.
    pub centre_sigma_px: f64,
    /// Tuples per split.
    pub tuples: BTreeMap<String, usize>,
    /// Table I.
    pub table1: Vec<MapScores>,
    /// Every trained policy of Table II.
    pub runs: Vec<RunResult>,
    /// The figure runs (dp grid, training fractions, matched uniform dropout), seed
    /// [`FIGURE_SEED`].
    pub figures: Vec<RunResult>,
    /// Table III rows (`OUT/table3.json`, written by `gazenav gmd closed-loop`), if run.
    #[serde(default)]
    pub table3: serde_json::Value,
    /// Zero-steering and training-mean MAE.
    pub references: BTreeMap<String, BTreeMap<String, f64>>,
    /// Wall time of this invocation, s.
    pub wall_s: f64,
    /// What the whole study has cost, over every invocation (`OUT/cost.json`).
    #[serde(default)]
    pub cost: Cost,
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = gazenav_data::MeanSd::of(v);
    (m.mean, m.sd)
}

/// One Table II row: the policy, the split, and (seed, MAE in degrees) in seed order.
pub type Table2Row = (Variant, String, Vec<(u64, f64)>);

impl Study {
    /// Table II rows.
    pub fn table2(&self) -> Vec<Table2Row> {
        let mut rows = vec![];
        for v in table2_variants(self.centre_sigma_px) {
            for s in ["seen", "unseen"] {
                let per: Vec<(u64, f64)> = self
                    .runs
                    .iter()
                    .filter(|r| r.variant.label() == v.label())
                    .filter_map(|r| r.mae_deg.get(s).map(|&m| (r.seed, m)))
                    .collect();
                if !per.is_empty() {
                    rows.push((v, s.to_string(), per));
                }
            }
        }
        rows
    }

    /// `results.json` in the format (`table1`, `table2`, `table4`; `table3` empty until
    /// the closed loop runs), plus the study's context.
    pub fn results_json(&self) -> serde_json::Value {
        use serde_json::json;
        let mut t1 = vec![];
        for s in &self.table1 {
            t1.push(json!({"model": "pix2pix", "split": s.split, "kl": s.kl_pix2pix, "cc": s.cc_pix2pix, "n": s.n}));
            t1.push(json!({"model": "centre_blob", "split": s.split, "kl": s.kl_centre, "cc": s.cc_centre, "n": s.n}));
        }
        let t2: Vec<_> = self
            .table2()
            .into_iter()
            .map(|(v, split, per)| {
                let vals: Vec<f64> = per.iter().map(|p| p.1).collect();
                let (m, sd) = mean_sd(&vals);
                json!({"model": v.kind.name(), "gaze": v.gaze.name(), "split": split,
                       "mae_deg": {"mean": m, "sd": sd},
                       "seeds": per.iter().map(|p| json!({"seed": p.0, "mae_deg": p.1})).collect::<Vec<_>>()})
            })
            .collect();
        let mut t4 = vec![];
        for v in table2_variants(self.centre_sigma_px) {
            for s in ["seen", "unseen"] {
                let per: Vec<&McDropout> = self
                    .runs
                    .iter()
                    .filter(|r| r.variant.label() == v.label())
                    .filter_map(|r| r.mc.get(s))
                    .collect();
                if per.is_empty() {
                    continue;
                }
                let var: Vec<f64> = per.iter().map(|m| m.variance_deg2).collect();
                let gap: Vec<f64> = per
                    .iter()
                    .map(|m| (m.mae_mc_deg - m.mae_kp_deg).abs())
                    .collect();
                t4.push(
                    json!({"model": v.kind.name(), "gaze": v.gaze.name(), "dp": v.dp, "split": s,
                               "uncertainty": mean_sd(&var).0, "uncertainty_unit": "deg^2",
                               "passes": per[0].passes,
                               "kp_vs_mc_mae_gap_deg": mean_sd(&gap).0, "seeds": per.len()}),
                );
            }
        }
        let mut cams = vec![];
        for v in table2_variants(self.centre_sigma_px) {
            for s in ["seen", "unseen"] {
                let per: Vec<&CamShare> = self
                    .runs
                    .iter()
                    .filter(|r| r.variant.label() == v.label())
                    .filter_map(|r| r.cam.get(s))
                    .collect();
                if per.is_empty() {
                    continue;
                }
                let on: Vec<f64> = per.iter().map(|c| c.on_pedestrians).collect();
                let area: Vec<f64> = per.iter().map(|c| c.pedestrian_area).collect();
                cams.push(json!({"model": v.kind.name(), "gaze": v.gaze.name(), "split": s,
                                 "cam_on_pedestrians": mean_sd(&on), "pedestrian_area": mean_sd(&area).0,
                                 "tuples": per[0].n, "seeds": per.len()}));
            }
        }
        // Figure runs: Fig. 5 (dp grid), Fig. 6 (fractions), Table IV's matched uniform.
        let (mut fig5, mut fig6) = (vec![], vec![]);
        let grid_base = self.runs.iter().filter(|r| {
            r.seed == FIGURE_SEED
                && !self.config.dp_grid.is_empty()
                && matches!(
                    (r.variant.kind, r.variant.gaze),
                    (ModelKind::UniformDropout, _)
                        | (ModelKind::GazeDropout, GazeSource::Estimated)
                )
        });
        for r in grid_base.chain(&self.figures) {
            let v = &r.variant;
            let row = json!({"model": v.kind.name(), "gaze": v.gaze.name(), "dp": v.dp,
                             "fraction": r.train_fraction, "epochs": r.epochs, "seed": r.seed,
                             "mae_deg": r.mae_deg});
            if r.train_fraction < 1.0 {
                fig6.push(row);
            } else if v.kind == ModelKind::UniformDropout
                && (v.dp - PAPER_DP_UNIFORM).abs() > 1e-9
                && !self.config.dp_grid.iter().any(|d| (d - v.dp).abs() < 1e-9)
            {
                for (s, m) in &r.mc {
                    t4.push(
                        json!({"model": v.kind.name(), "gaze": v.gaze.name(), "dp": v.dp,
                                   "split": s, "uncertainty": m.variance_deg2,
                                   "uncertainty_unit": "deg^2", "passes": m.passes,
                                   "kp_vs_mc_mae_gap_deg": (m.mae_mc_deg - m.mae_kp_deg).abs(),
                                   "seeds": 1, "matched_mean_drop": true}),
                    );
                }
            } else {
                fig5.push(row);
            }
        }
        json!({
            "protocol": "gazenav simulator, environments study (docs/gmd.md)",
            "gradcam": cams,
            "fig5": fig5,
            "fig6": fig6,
            "config": self.config,
            "deg_per_unit": self.deg_per_unit,
            "centre_sigma_px": self.centre_sigma_px,
            "tuples": self.tuples,
            "references": self.references,
            "table1": t1,
            "table2": t2,
            "table3": self.table3,
            "table4": t4,
        })
    }
}

/// Fig. 7's panels: for `n` unseen tuples (evenly spaced among those with pedestrians), the
/// crop with its recorded gaze map (green), then each run's Grad-CAM (red), one row per tuple.
/// `labels` name runs of seed [`FIGURE_SEED`] (e.g. `no_gaze`, `gaze_dropout-estimated`).
/// Writes `OUT/gradcam.png` and returns its path.
pub fn gradcam_figure(
    cfg: &StudyConfig,
    out: &Path,
    labels: &[String],
    n: usize,
) -> Result<PathBuf> {
    let tuples = out.join("tuples");
    let mut set = store::read_set(&tuples)?.ok_or_else(|| {
        StudyError::Invalid(format!("{}: no tuples; run the study first", out.display()))
    })?;
    set.est_maps = Some(store::read_est_maps(
        &tuples.join("est_maps.bin"),
        set.len(),
    )?);
    let train = set.indices(Split::Train);
    let norm = set.channel_stats(&train);
    let unseen: Vec<usize> = set
        .indices(Split::Unseen)
        .into_iter()
        .filter(|&i| set.meta[i].gaze_xy.is_some())
        .collect();
    let idx = spaced(&unseen, n);
    let dev = Device::flex().autodiff();
    let mut columns = vec![];
    for label in labels {
        let dir = out
            .join("runs")
            .join(label)
            .join(format!("seed-{FIGURE_SEED}"));
        let r: RunResult = store::read_json(&dir.join("result.json"))?;
        let (ck, _) = gazenav_engine::checkpoint::latest_checkpoint(&dir.join("ckpt"), 0)?
            .ok_or_else(|| StudyError::Invalid(format!("{}: no checkpoint", dir.display())))?;
        let m = BranchedPilot::init(&r.variant, cfg.branches, &dev);
        let m = gazenav_engine::load_model(m, &ck.join("model.bpk"))?;
        columns.push(crate::gradcam::policy_cams(
            &m, &r.variant, &set, &idx, &norm, &dev,
        ));
    }
    let (cw, ch) = (CROP_W as u32, CROP_H as u32);
    let mut img = image::RgbImage::new(cw * (1 + labels.len() as u32), ch * idx.len() as u32);
    for (row, &i) in idx.iter().enumerate() {
        let crop = set.image(i);
        let gaze: Vec<f32> = set.real_map(i).iter().map(|&v| v as f32 / 255.0).collect();
        let mut cells = vec![(gaze, [0u8, 255, 0])];
        for col in &columns {
            cells.push((upsample_cam(&col[row], 14, 47), [255, 0, 0]));
        }
        for (c, (heat, tint)) in cells.iter().enumerate() {
            for y in 0..ch {
                for x in 0..cw {
                    let p = (y * cw + x) as usize;
                    let a = 0.6 * heat[p].clamp(0.0, 1.0);
                    let px = [0, 1, 2].map(|k| {
                        ((1.0 - a) * crop[3 * p + k] as f32 + a * tint[k] as f32).round() as u8
                    });
                    img.put_pixel(c as u32 * cw + x, row as u32 * ch + y, image::Rgb(px));
                }
            }
        }
    }
    let path = out.join("gradcam.png");
    let mut bytes = std::io::Cursor::new(vec![]);
    img.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| gazenav_data::DataError::file(&path, e.to_string()))?;
    gazenav_data::write_atomic(&path, bytes.get_ref())?;
    Ok(path)
}

/// A CAM `h × w` upsampled to the crop (nearest cell) and scaled to a maximum of 1.
fn upsample_cam(cam: &[f32], h: usize, w: usize) -> Vec<f32> {
    let max = cam.iter().cloned().fold(0f32, f32::max);
    let s = if max > 0.0 { 1.0 / max } else { 0.0 };
    (0..CROP_H * CROP_W)
        .map(|p| {
            let (y, x) = (p / CROP_W, p % CROP_W);
            cam[(y * h / CROP_H) * w + x * w / CROP_W] * s
        })
        .collect()
}
