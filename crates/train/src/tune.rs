//! The α/β grid search the paper mentions ("α and β is tuned using a grid search"), on a
//! **validation split carved from the training recordings** of a split seed — never the test
//! recordings (`gazenav tune`).
//!
//! How: the split seed's training recordings are linked into `OUT/validation-data/` (symbolic
//! links, nothing copied), and every grid point is a Gaze2Nav run on that folder, whose own
//! held-out fraction is the validation set. Points share what does not depend on them, through
//! the runs' resume: phase 0 (the planner with β = 0) is the same for every point and is trained
//! once; phase 1 (the Gaze Predictor) depends on α only and is trained once per α; only phase 2
//! runs per (α, β). Each finished point is a small JSON file (`OUT/points/`), so a killed search
//! resumes; `OUT/tune.json` holds every point and the chosen one (lowest validation ADE in
//! gazenav's deployment protocol, the headline — the paper-protocol ADE is reported beside it).

use crate::config::{ModelKind, Split, TrainConfig};
use crate::error::{Result, TrainError};
use crate::eval::{evaluate_with, EvalMode, MaskSource};
use crate::rundir::RunDir;
use gazenav_data::samples::split_by_recording_stratified;
use gazenav_data::write_atomic;
use gazenav_engine::Progress;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One evaluated grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// α of the Gaze Predictor's loss.
    pub alpha: f64,
    /// β of the Motion Planner's loss.
    pub beta: f64,
    /// Validation ADE, deployment protocol (predicted gaze and masks), m.
    pub val_ade_deployment: f64,
    /// Validation ADE, paper protocol (recorded-gaze masks), m.
    pub val_ade_paper: f64,
    /// Validation gaze MAE (deployment), camera px.
    pub val_gaze_mae_px: Option<f64>,
}

/// The result of a search (`OUT/tune.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneResult {
    /// The split seed whose training recordings were searched on.
    pub split_seed: u64,
    /// Recordings the grid points trained on.
    pub train: Vec<String>,
    /// Validation recordings (a subset of the split seed's training recordings).
    pub validation: Vec<String>,
    /// Every point, in grid order.
    pub points: Vec<GridPoint>,
    /// The chosen point (lowest `val_ade_deployment`).
    pub chosen: GridPoint,
}

/// Links the training recordings of `base`'s split (seed and test fraction of `base`) into
/// `dir`, a dataset folder holding only them; returns their ids.
pub fn training_view(base: &TrainConfig, dir: &Path) -> Result<Vec<String>> {
    let recs = gazenav_data::open_dataset(&base.data)?;
    let ids: Vec<(String, String)> = recs
        .iter()
        .map(|r| (r.meta.id.clone(), r.meta.scenario.name().to_string()))
        .collect();
    let (train, _test) = split_by_recording_stratified(&ids, base.test_fraction, base.seed);
    std::fs::create_dir_all(dir).map_err(|e| TrainError::file(dir, e))?;
    for r in &recs {
        if !train.contains(&r.meta.id) {
            continue;
        }
        let link = dir.join(&r.meta.id);
        if link.exists() {
            continue;
        }
        let target = std::fs::canonicalize(&r.dir).map_err(|e| TrainError::file(&r.dir, e))?;
        symlink_dir(&target, &link).map_err(|e| TrainError::file(&link, e))?;
    }
    Ok(train)
}

#[cfg(unix)]
fn symlink_dir(target: &Path, link: &Path) -> std::io::Result<()> {
    std::os::unix::fs::symlink(target, link)
}

#[cfg(not(unix))]
fn symlink_dir(target: &Path, link: &Path) -> std::io::Result<()> {
    std::os::windows::fs::symlink_dir(target, link)
}

fn point_path(out: &Path, alpha: f64, beta: f64) -> PathBuf {
    out.join("points").join(format!("a{alpha}_b{beta}.json"))
}

/// Copies `model/<name>.bpk` files (and the log) from a finished run into a new run folder, so
/// the new run's resume skips the phases they finish.
fn seed_run(from: &Path, to: &Path, files: &[&str]) -> Result<()> {
    let model = to.join("model");
    std::fs::create_dir_all(&model).map_err(|e| TrainError::file(&model, e))?;
    for f in files {
        let src = from.join("model").join(f);
        let dst = model.join(f);
        if !dst.exists() {
            std::fs::copy(&src, &dst).map_err(|e| TrainError::file(&src, e))?;
        }
    }
    let log = from.join("log.json");
    if log.exists() && !to.join("log.json").exists() {
        std::fs::copy(&log, to.join("log.json")).map_err(|e| TrainError::file(&log, e))?;
    }
    Ok(())
}

/// Runs the grid `alphas × betas` for Gaze2Nav as configured in `base` (its data, split seed,
/// preset, epochs …) into `out`, resuming finished points.
pub fn grid_search(
    base: &TrainConfig,
    alphas: &[f64],
    betas: &[f64],
    out: &Path,
    progress: &mut dyn Progress,
) -> Result<TuneResult> {
    if base.model != ModelKind::Gaze2nav || alphas.is_empty() || betas.is_empty() {
        return Err(TrainError::Invalid(
            "the α/β search needs a gaze2nav configuration and at least one α and one β".into(),
        ));
    }
    let view = out.join("validation-data");
    let train_ids = training_view(base, &view)?;
    std::fs::create_dir_all(out.join("points")).map_err(|e| TrainError::file(out, e))?;
    let run_of = |a: f64, b: f64| out.join("runs").join(format!("a{a}_b{b}"));
    let mut points = vec![];
    let mut first: Option<PathBuf> = None;
    for &a in alphas {
        let mut same_alpha: Option<PathBuf> = None;
        for &b in betas {
            let dir = run_of(a, b);
            let pp = point_path(out, a, b);
            if pp.exists() {
                let bytes = std::fs::read(&pp).map_err(|e| TrainError::file(&pp, e))?;
                points.push(serde_json::from_slice(&bytes).map_err(|e| TrainError::file(&pp, e))?);
                first.get_or_insert(dir.clone());
                same_alpha.get_or_insert(dir);
                continue;
            }
            let mut cfg = base.clone();
            cfg.data = view.clone();
            cfg.out = dir.clone();
            cfg.alpha = a;
            cfg.beta = b;
            // Phase 0 from the first point, phase 1 from the first point with this α.
            if let Some(f) = &first {
                seed_run(f, &dir, &["planner_beta0.bpk", "planner_beta0.optim.bpk"])?;
            }
            if let Some(s) = &same_alpha {
                seed_run(s, &dir, &["gaze.bpk"])?;
            }
            std::fs::create_dir_all(&dir).map_err(|e| TrainError::file(&dir, e))?;
            write_atomic(
                &dir.join("config.json"),
                &serde_json::to_vec_pretty(&cfg).expect("plain data serialises"),
            )?;
            log::info!("α = {a}, β = {b}: training into {}", dir.display());
            crate::run::train(&cfg, true, progress)?;
            let dep = evaluate_with(&dir, &view, EvalMode::Deployment, MaskSource::Predicted)?;
            let pap = evaluate_with(&dir, &view, EvalMode::TeacherForced, MaskSource::Recorded)?;
            let p = GridPoint {
                alpha: a,
                beta: b,
                val_ade_deployment: dep.ade,
                val_ade_paper: pap.ade,
                val_gaze_mae_px: dep.gaze_mae_px,
            };
            write_atomic(
                &pp,
                &serde_json::to_vec_pretty(&p).expect("plain data serialises"),
            )?;
            points.push(p);
            first.get_or_insert(dir.clone());
            same_alpha.get_or_insert(dir);
        }
    }
    let split: Split = RunDir::open(first.as_ref().expect("at least one point"))?.split()?;
    let chosen = points
        .iter()
        .min_by(|x, y| x.val_ade_deployment.total_cmp(&y.val_ade_deployment))
        .expect("at least one point")
        .clone();
    let result = TuneResult {
        split_seed: base.seed,
        train: split.train,
        validation: split.test,
        points,
        chosen,
    };
    if let Some(v) = result.validation.iter().find(|v| !train_ids.contains(v)) {
        return Err(TrainError::Invalid(format!(
            "validation recording {v} is not a training recording of split seed {}",
            base.seed
        )));
    }
    write_atomic(
        &out.join("tune.json"),
        &serde_json::to_vec_pretty(&result).expect("plain data serialises"),
    )?;
    Ok(result)
}
