//! `gazenav traj pipeline`: the trajectory paper's ablation on a dataset of egocentric
//! recordings — constant velocity, Social-LSTM, + the walker as an agent, + skeletons (two
//! fusions, two optimiser set-ups) — each on ground-truth and on perceived tracks
//! ([`crate::pipeline`]), over several seeds, paired (same windows, same seeds).
//!
//! Split: the recordings in id order, every fifth from the fourth on validation, every fifth from
//! the fifth test, the rest training (a dataset of 5 recordings per scenario puts one of each
//! scenario in validation and test). Each (row, tracks, seed) run is a folder under `OUT/runs/`
//! with its checkpoints and a `result.json` written last, atomically: a killed run resumes, a
//! finished one is not trained again.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::bench::ade_fde;
use crate::ethucy::Window;
use crate::pipeline::{
    mean_acceleration, scene_tracks, windows, with_true_future, FrameSkeleton, PipelineConfig,
    PipelineError, Rate, SceneTracks, TrackSource,
};
use crate::predict::{ConstantVelocity, Linear};
use crate::skeleton::CtrGcnConfig;
use crate::social::{SkeletonBranchConfig, SkeletonFusion, SocialLstmConfig};
use crate::train::{
    evaluate_model, load_model, train_windows, Optimisers, Progress, RunConfig, TrainConfig,
    TrainError,
};

/// A row of the ablation table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Row {
    /// Constant velocity from the last two observed positions (no training).
    Cv,
    /// A least-squares line through all observed positions (no training): what smoothing alone
    /// gives on jittery tracks.
    Linear,
    /// Social-LSTM over the pedestrians (AdamW).
    SocialLstm,
    /// + the walker's own path as an agent (AdamW).
    Walker,
    /// + the walker, with Lee's Adagrad alone (the control of [`Row::SkeletonTwoOptimisers`]).
    WalkerAdagrad,
    /// + the walker + skeleton scores added to the initial hidden state, one AdamW.
    SkeletonH0,
    /// + the walker + skeleton scores appended to every step's input, one AdamW.
    SkeletonInput,
    /// + the walker + skeleton scores in h₀, Lee's two optimisers (Adagrad + SGD-Nesterov).
    SkeletonH0TwoOptimisers,
}

impl Row {
    /// Every row, in table order.
    pub const ALL: [Row; 8] = [
        Row::Cv,
        Row::Linear,
        Row::SocialLstm,
        Row::Walker,
        Row::WalkerAdagrad,
        Row::SkeletonH0,
        Row::SkeletonInput,
        Row::SkeletonH0TwoOptimisers,
    ];

    /// The JSON / command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Row::Cv => "cv",
            Row::Linear => "linear",
            Row::SocialLstm => "social_lstm",
            Row::Walker => "walker",
            Row::WalkerAdagrad => "walker_adagrad",
            Row::SkeletonH0 => "skeleton_h0",
            Row::SkeletonInput => "skeleton_input",
            Row::SkeletonH0TwoOptimisers => "skeleton_h0_two_optimisers",
        }
    }

    /// The row called `s`.
    pub fn parse(s: &str) -> Option<Row> {
        Row::ALL.into_iter().find(|r| r.name() == s)
    }

    fn walker(&self) -> bool {
        !matches!(self, Row::Cv | Row::Linear | Row::SocialLstm)
    }

    fn optimisers(&self) -> Optimisers {
        match self {
            Row::WalkerAdagrad => Optimisers::Adagrad,
            Row::SkeletonH0TwoOptimisers => Optimisers::LeeTwo,
            _ => Optimisers::AdamW,
        }
    }

    /// The network of this row from the plain one.
    fn net(&self, base: &SocialLstmConfig, gcn: &CtrGcnConfig) -> SocialLstmConfig {
        let branch = |fusion| {
            Some(SkeletonBranchConfig {
                gcn: gcn.clone(),
                fusion,
            })
        };
        let mut net = base.clone();
        net.skeleton = match self {
            Row::SkeletonH0 | Row::SkeletonH0TwoOptimisers => branch(SkeletonFusion::InitialHidden),
            // The scores themselves appended (Lee's "scores appended to the input").
            Row::SkeletonInput => branch(SkeletonFusion::InputAppend { dim: None }),
            _ => None,
        };
        net
    }
}

/// Settings of a pipeline ablation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AblationConfig {
    /// Window rate and lengths.
    pub rate: Rate,
    /// Model seeds (each row is trained once per seed, on the same windows).
    pub seeds: Vec<u64>,
    /// Rows, in table order.
    pub rows: Vec<Row>,
    /// Track sources.
    pub sources: Vec<TrackSource>,
    /// Social-LSTM sizes (the skeleton branch is set per row).
    pub net: SocialLstmConfig,
    /// The skeleton network of the skeleton rows.
    pub skeleton: CtrGcnConfig,
    /// Training settings (the seed and optimisers are set per run).
    pub train: TrainConfig,
    /// Test windows scored (evenly spaced; all when fewer).
    pub test_windows: usize,
}

impl AblationConfig {
    /// Every row on both track sources over seeds 0–2 at the paper's rate, with `train`.
    pub fn new(train: TrainConfig) -> Self {
        AblationConfig {
            rate: Rate::PAPER,
            seeds: vec![0, 1, 2],
            rows: Row::ALL.to_vec(),
            sources: vec![TrackSource::Truth, TrackSource::Perceived],
            net: SocialLstmConfig::default(),
            skeleton: CtrGcnConfig::paper(),
            train,
            test_windows: 2000,
        }
    }
}

/// Mean and standard deviation over seeds (`gazenav-data`'s, as every table's).
pub use gazenav_data::MeanSd;

/// One run's test result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    /// Model seed.
    pub seed: u64,
    /// ADE, m.
    pub ade: f64,
    /// FDE, m.
    pub fde: f64,
    /// Best validation ADE of the training (none for constant velocity).
    pub val_ade: Option<f64>,
    /// Training epochs run.
    pub epochs: usize,
    /// Training seconds.
    pub train_s: f64,
}

/// A row of the table on one track source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    /// Row name ([`Row::name`]).
    pub name: String,
    /// `truth` or `perceived`.
    pub tracks: TrackSource,
    /// ADE over seeds, m.
    pub ade: MeanSd,
    /// FDE over seeds, m.
    pub fde: MeanSd,
    /// Per seed.
    pub seeds: Vec<SeedResult>,
}

/// Track statistics of one source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceStats {
    /// `truth` or `perceived`.
    pub tracks: TrackSource,
    /// Mean acceleration magnitude at 30 Hz, m/s² (second difference of consecutive frames).
    pub jitter_30hz_m_s2: f64,
    /// The same at 2.5 Hz (every 12th frame, ETH/UCY's rate).
    pub jitter_2_5hz_m_s2: f64,
    /// Median distance of a perceived point to its instance's ground truth, m (0 for truth).
    pub median_localisation_error_m: f64,
    /// Tracks (identities) over the dataset.
    pub tracks_n: usize,
    /// Windows per split: train, validation, test.
    pub windows: [usize; 3],
    /// Pedestrian trajectories in the test windows.
    pub test_trajectories: usize,
    /// Share of test trajectories with a skeleton.
    pub skeleton_share: f64,
}

/// What `OUT/pipeline.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AblationResult {
    /// The dataset folder.
    pub dataset: String,
    /// Window rate and lengths.
    pub rate: Rate,
    /// How ADE/FDE are computed.
    pub metric: String,
    /// Per track source.
    pub sources: Vec<SourceStats>,
    /// The table.
    pub rows: Vec<TableRow>,
}

/// Why an ablation failed.
#[derive(Debug, thiserror::Error)]
pub enum AblationError {
    /// Making tracks or windows.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// Training or loading a model.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// Reading the dataset or writing a result.
    #[error(transparent)]
    Data(#[from] gazenav_data::DataError),
    /// Something else about a file of the run.
    #[error("{}: {msg}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
}

/// Windows of one source, per split.
struct Splits {
    train: Vec<Window>,
    val: Vec<Window>,
    test: Vec<Window>,
    stats: SourceStats,
}

fn splits(scenes: &[SceneTracks], source: TrackSource, rate: &Rate, test_windows: usize) -> Splits {
    let (mut train, mut val, mut test) = (vec![], vec![], vec![]);
    let (mut acc30, mut n30, mut accr, mut nr) = (0.0, 0, 0.0, 0);
    let mut errs = vec![];
    let mut tracks_n = 0;
    for (i, s) in scenes.iter().enumerate() {
        let ws = windows(s, rate);
        match i % 5 {
            3 => val.extend(ws),
            // Forecasts are scored against where the pedestrians really went.
            4 => test.extend(ws.iter().filter_map(|w| with_true_future(w, s))),
            _ => train.extend(ws),
        }
        let (a, n) = mean_acceleration(s, &Rate::PAPER);
        if n > 0 {
            acc30 += a * n as f64;
            n30 += n;
        }
        let (a, n) = mean_acceleration(s, &Rate::ETH_UCY);
        if n > 0 {
            accr += a * n as f64;
            nr += n;
        }
        errs.extend_from_slice(&s.localisation_errors_m);
        tracks_n += s.tracks.len();
    }
    let test = crate::train::spaced(&test, test_windows);
    errs.sort_by(f64::total_cmp);
    let trajectories: usize = test.iter().map(Window::len).sum();
    let with_skeleton: usize = test
        .iter()
        .map(|w| w.skeletons.iter().filter(|s| s.is_some()).count())
        .sum();
    let stats = SourceStats {
        tracks: source,
        jitter_30hz_m_s2: acc30 / n30.max(1) as f64,
        jitter_2_5hz_m_s2: accr / nr.max(1) as f64,
        median_localisation_error_m: errs.get(errs.len() / 2).copied().unwrap_or(0.0),
        tracks_n,
        windows: [train.len(), val.len(), test.len()],
        test_trajectories: trajectories,
        skeleton_share: with_skeleton as f64 / trajectories.max(1) as f64,
    };
    Splits {
        train,
        val,
        test,
        stats,
    }
}

/// The same windows without the ego agent (rows without the walker).
fn without_walker(ws: &[Window]) -> Vec<Window> {
    ws.iter()
        .map(|w| Window {
            ego: None,
            ..w.clone()
        })
        .collect()
}

/// A baseline's forecast: observed positions and the number of steps → predicted positions.
type Extrapolate = fn(&[[f64; 2]], usize) -> Vec<[f64; 2]>;

/// A baseline's ADE/FDE on `test`.
fn baseline_result(test: &[Window], pred_len: usize, extrapolate: Extrapolate) -> (f64, f64) {
    let (mut ade, mut fde, mut n) = (0.0, 0.0, 0);
    for w in test {
        for p in 0..w.len() {
            let (a, f) = ade_fde(&extrapolate(w.obs(p), pred_len), w.future(p));
            ade += a;
            fde += f;
            n += 1;
        }
    }
    (ade / n.max(1) as f64, fde / n.max(1) as f64)
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<(), AblationError> {
    let bytes = serde_json::to_vec_pretty(v).map_err(|e| AblationError::File {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    gazenav_data::write_atomic(path, &bytes)?;
    Ok(())
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, AblationError> {
    let bytes = std::fs::read(path).map_err(|e| AblationError::File {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    serde_json::from_slice(&bytes).map_err(|e| AblationError::File {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })
}

/// Runs (or resumes) the ablation of `cfg` on the recordings of `data` into `out`;
/// `skeletons_of` gives each recording's 2-D skeletons. Writes `out/pipeline.json` and returns
/// its contents. `log` receives one line per stage; `progress` the training progress sink.
#[allow(clippy::too_many_arguments)]
pub fn run_ablation(
    data: &Path,
    out: &Path,
    cfg: &AblationConfig,
    pipeline: &PipelineConfig,
    skeletons_of: &dyn Fn(&gazenav_data::Recording) -> Result<Vec<FrameSkeleton>, AblationError>,
    device: &Device,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&str) -> Box<dyn Progress>,
) -> Result<AblationResult, AblationError> {
    let mut recs = gazenav_data::open_dataset(data)?;
    recs.sort_by(|a, b| a.meta.id.cmp(&b.meta.id));
    let mut skeletons = vec![];
    for r in &recs {
        skeletons.push(skeletons_of(r)?);
    }
    std::fs::create_dir_all(out).map_err(|e| AblationError::File {
        path: out.to_path_buf(),
        msg: e.to_string(),
    })?;
    let mut rows = vec![];
    let mut sources = vec![];
    for &source in &cfg.sources {
        log(&format!(
            "traj pipeline: {} tracks of {} recordings",
            source.name(),
            recs.len()
        ));
        let scenes = recs
            .iter()
            .zip(&skeletons)
            .map(|(r, s)| scene_tracks(r, source, s, pipeline))
            .collect::<Result<Vec<_>, _>>()?;
        let sp = splits(&scenes, source, &cfg.rate, cfg.test_windows);
        log(&format!(
            "  {} windows train / {} validation / {} test; jitter {:.2} m/s² at 30 Hz",
            sp.stats.windows[0],
            sp.stats.windows[1],
            sp.stats.windows[2],
            sp.stats.jitter_30hz_m_s2
        ));
        for &row in &cfg.rows {
            let mut seeds = vec![];
            for &seed in &cfg.seeds {
                let dir =
                    out.join("runs")
                        .join(format!("{}-{}-seed{seed}", row.name(), source.name()));
                let done = dir.join("result.json");
                if done.exists() {
                    seeds.push(read_json::<SeedResult>(&done)?);
                    continue;
                }
                log(&format!(
                    "  {} on {} tracks, seed {seed}",
                    row.name(),
                    source.name()
                ));
                let baseline = match row {
                    Row::Cv => Some(ConstantVelocity::extrapolate as Extrapolate),
                    Row::Linear => Some(Linear::extrapolate as Extrapolate),
                    _ => None,
                };
                let r = if let Some(extrapolate) = baseline {
                    let (ade, fde) = baseline_result(&sp.test, cfg.rate.pred_len, extrapolate);
                    SeedResult {
                        seed,
                        ade,
                        fde,
                        val_ade: None,
                        epochs: 0,
                        train_s: 0.0,
                    }
                } else {
                    run_one(row, seed, &sp, cfg, &dir, device, progress)?
                };
                std::fs::create_dir_all(&dir).map_err(|e| AblationError::File {
                    path: dir.clone(),
                    msg: e.to_string(),
                })?;
                write_json(&done, &r)?;
                seeds.push(r);
            }
            let ades: Vec<f64> = seeds.iter().map(|s| s.ade).collect();
            let fdes: Vec<f64> = seeds.iter().map(|s| s.fde).collect();
            rows.push(TableRow {
                name: row.name().into(),
                tracks: source,
                ade: MeanSd::of(&ades),
                fde: MeanSd::of(&fdes),
                seeds,
            });
        }
        sources.push(sp.stats);
    }
    let res = AblationResult {
        dataset: data.display().to_string(),
        rate: cfg.rate,
        metric: "ADE: mean over test trajectories of the mean Euclidean distance (m) over the \
                 predicted steps; FDE: at the last step; deterministic forecasts (Gaussian means \
                 fed back); observed from the tracks of the row's source, scored against the \
                 ground-truth positions of the same pedestrians (perceived: of the instances \
                 behind the track)"
            .into(),
        sources,
        rows,
    };
    write_json(&out.join("pipeline.json"), &res)?;
    Ok(res)
}

/// Trains and tests one learned row.
fn run_one(
    row: Row,
    seed: u64,
    sp: &Splits,
    cfg: &AblationConfig,
    dir: &Path,
    device: &Device,
    progress: &mut dyn FnMut(&str) -> Box<dyn Progress>,
) -> Result<SeedResult, AblationError> {
    let (train, val, test) = if row.walker() {
        (sp.train.clone(), sp.val.clone(), sp.test.clone())
    } else {
        (
            without_walker(&sp.train),
            without_walker(&sp.val),
            without_walker(&sp.test),
        )
    };
    let net = row.net(&cfg.net, &cfg.skeleton);
    let run = RunConfig {
        model: format!("social-lstm/{}", row.name()),
        fold: row.name().into(),
        net: net.clone(),
        train: TrainConfig {
            seed,
            optimisers: row.optimisers(),
            ..cfg.train.clone()
        },
    };
    let t0 = std::time::Instant::now();
    let mut p = progress(row.name());
    let st = train_windows(&train, &val, dir, &run, true, device, p.as_mut())?;
    let train_s = t0.elapsed().as_secs_f64();
    let model = load_model(&net, &dir.join("best.bpk"), device)?;
    let (det, _) = evaluate_model(
        &model,
        &net,
        &test,
        1,
        seed,
        cfg.train.batch_agents * 2,
        device,
        row.name(),
    );
    Ok(SeedResult {
        seed,
        ade: det.ade,
        fde: det.fde,
        val_ade: st.best.map(|b| b.0),
        epochs: st.epoch,
        train_s,
    })
}

/// The table as markdown: one line per row and track source, ADE/FDE mean ± sd (m) and the
/// per-seed ADEs.
pub fn render_markdown(r: &AblationResult) -> String {
    let mut s = String::from(
        "| row | tracks | ADE (m) | FDE (m) | ADE per seed |\n|---|---|---|---|---|\n",
    );
    for row in &r.rows {
        let per: Vec<String> = row.seeds.iter().map(|x| format!("{:.3}", x.ade)).collect();
        s.push_str(&format!(
            "| {} | {} | {:.3} ± {:.3} | {:.3} ± {:.3} | {} |\n",
            row.name,
            row.tracks.name(),
            row.ade.mean,
            row.ade.sd,
            row.fde.mean,
            row.fde.sd,
            per.join(", ")
        ));
    }
    s
}
