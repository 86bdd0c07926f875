//! `gazenav demo`: the README's main job, on built-in simulated data.
//!
//! Every stage end to end: simulate the default dataset, inspect it, analyse where the simulated
//! walkers look (Table 1, Fig. 4), reproduce the perception stage's protocol checks on the shared
//! real data (ETH/UCY constant-velocity baseline, SORT on MOT15 TUD-Campus) when `../shared/data`
//! is present, then train the tiny Gaze2Nav and ViNT on the simulated recordings at the paper's
//! 1.2 s horizon, evaluate both on the held-out recordings — Gaze2Nav in gazenav's deployment
//! protocol (predicted gaze and masks), in the paper protocol (recorded-gaze masks, teacher-forced
//! gaze) and teacher-forced with predicted masks — print a Table 2-style comparison and write
//! `DIR/results.json` (`{"models": [{"name", "mode", "masks", "horizon_s", "ade", "fde",
//! "frechet", "cos_sim", "ade_by_scenario", "gaze_mae_px", "saliency_f1", "samples",
//! "paper_units"}, …], "reference": {"mean_future", "previous_gaze", "image_centre",
//! "nearest_pedestrian"}}`, the model-free guesses on the same samples) and `DIR/report.md`.
//! ViNT trains in a second `gazenav train --config` process beside Gaze2Nav (one core each).
//!
//! A killed demo resumes: the simulator is deterministic, and training continues from the runs'
//! checkpoints (`DIR/runs/{vint,gaze2nav}`) when their settings are unchanged.

use anyhow::Context;
use clap::Args;
use gazenav_data::write_atomic;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

/// Arguments of `gazenav demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Output folder (dataset, analysis, report).
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Seed of the simulated dataset.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Folder holding the shared real data (`data/ethucy`, `data/mot15`); default: found beside
    /// the repository or the current folder.
    #[arg(long)]
    pub shared: Option<PathBuf>,
    /// Training epochs of ViNT; Gaze2Nav trains each of its planner phases for half of them (the
    /// planner sees as many epochs as ViNT, in one schedule on ViNT's batches) and its gaze
    /// predictor for the same number.
    #[arg(long, default_value_t = DEFAULT_EPOCHS)]
    pub epochs: usize,
    /// Cap on batches per epoch (quick runs); default: every batch.
    #[arg(long)]
    pub max_batches: Option<usize>,
    /// Skip training and evaluating the models (the data and analysis stages only).
    #[arg(long)]
    pub no_train: bool,
}

/// Default ViNT epochs of the demo, chosen so the whole demo stays within 15 minutes on 2 CPU
/// cores (docs/train.md has the timings).
pub const DEFAULT_EPOCHS: usize = 4;

/// The shared folder (the one holding `data/`): `--shared`, else the parent of
/// `$GAZENAV_SHARED_DATA` (which names the `data` folder itself, as for the tests), else the first
/// `shared/` with a `data/` beside the current folder or one of its ancestors. Nothing of the
/// build machine is baked into the binary.
fn find_shared(given: &Option<PathBuf>) -> Option<PathBuf> {
    if let Some(p) = given {
        return Some(p.clone());
    }
    if let Some(data) = std::env::var_os("GAZENAV_SHARED_DATA") {
        return PathBuf::from(data).parent().map(Path::to_path_buf);
    }
    let cwd = std::env::current_dir().ok()?;
    cwd.ancestors()
        .map(|a| a.join("shared"))
        .find(|p| p.join("data").is_dir())
}

/// Runs the demo.
pub fn run(a: DemoArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let dataset = a.out.join("dataset");
    let mut report = String::from("# gazenav demo\n\n");

    // 1. Simulated dataset.
    eprintln!(
        "[1/5] simulating the default dataset (seed {}) into {}",
        a.seed,
        dataset.display()
    );
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed} (eta {eta}) {msg}")
            .expect("template"),
    );
    let recs = gazenav_sim::preset_default(&dataset, a.seed, &mut |done, total| {
        if total > 0.0 {
            bar.set_position((1000.0 * done / total) as u64);
        }
    })?;
    bar.finish_and_clear();
    report += &format!(
        "Simulated dataset: {} recordings in `{}` (seed {}).\n\n",
        recs.len(),
        dataset.display(),
        a.seed
    );

    // 2. Inspect.
    eprintln!("[2/5] inspecting");
    let mut rows = vec![];
    for r in gazenav_data::open_dataset(&dataset)? {
        rows.push(gazenav_data::summary::summarize(&r)?);
    }
    let inspect = serde_json::json!({ "recordings": rows });
    write_json(&a.out.join("inspect.json"), &inspect)?;
    let minutes: f64 = rows.iter().map(|r| r.duration_s).sum::<f64>() / 60.0;
    report += &format!(
        "Inspect: {:.1} min in total, {} frames, {} gaze samples (`inspect.json`).\n\n",
        minutes,
        rows.iter().map(|r| r.frames).sum::<usize>(),
        rows.iter().map(|r| r.gaze_samples).sum::<usize>()
    );

    // 3. Gaze analysis.
    eprintln!("[3/5] gaze analysis (Table 1, Fig. 4)");
    let analysis = a.out.join("analysis");
    let r = gazenav_gaze::report::analyze(
        &dataset,
        &analysis,
        &gazenav_gaze::report::AnalyzeOptions::default(),
    )?;
    let table = gazenav_gaze::table1::markdown(&r.rows);
    println!("Table 1 (simulated GazeNav)\n{table}");
    report += &format!("## Table 1 (simulated)\n\n{table}\n{} gaze–motion coupling points; violin plots in `analysis/`.\n\n", r.coupling_points);

    // 4. Perception protocol checks on real data.
    eprintln!("[4/5] perception checks on shared real data");
    match find_shared(&a.shared) {
        Some(shared) => {
            let eth = shared.join("data/ethucy");
            if eth.exists() {
                let cv = gazenav_traj::eval_baseline(&eth, gazenav_traj::Baseline::Cv, "all")?;
                println!(
                    "ETH/UCY constant velocity: mean ADE {:.3} m, FDE {:.3} m",
                    cv.mean.ade, cv.mean.fde
                );
                write_json(&a.out.join("traj_cv.json"), &serde_json::to_value(&cv)?)?;
                report += &format!("ETH/UCY constant velocity (8 → 12, leave-one-scene-out): mean ADE {:.3} m, FDE {:.3} m (`traj_cv.json`).\n\n", cv.mean.ade, cv.mean.fde);
            }
            let campus = shared.join("data/mot15/TUD-Campus");
            if campus.exists() {
                let hyp = a.out.join("TUD-Campus.sort.txt");
                gazenav_perception::track_file(
                    campus.join("det/det.txt"),
                    &hyp,
                    gazenav_perception::SortConfig::default(),
                )?;
                let s =
                    gazenav_perception::metrics::evaluate_files(campus.join("gt/gt.txt"), &hyp)?;
                let j = serde_json::to_value(gazenav_perception::metrics::TrackEvalJson::from(&s))?;
                println!("SORT on MOT15 TUD-Campus: {j}");
                write_json(&a.out.join("track_tud_campus.json"), &j)?;
                report += &format!("SORT on MOT15 TUD-Campus: `{j}`.\n\n");
            }
        }
        None => {
            eprintln!("../shared/data not found: skipping the real-data checks (use --shared)");
            report += "Real-data checks skipped: ../shared/data not found.\n\n";
        }
    }
    if a.no_train {
        report += "Training and evaluation skipped (`--no-train`).\n";
    } else {
        eprintln!("[5/5] training and evaluating tiny ViNT and Gaze2Nav");
        report += &train_and_compare(&a, &dataset)?;
    }
    write_atomic(&a.out.join("report.md"), report.as_bytes())?;
    eprintln!("report: {}", a.out.join("report.md").display());
    Ok(())
}

/// Trains ViNT and Gaze2Nav (tiny preset, seed = the demo's seed), evaluates both on the
/// held-out recordings and writes `results.json`; returns the report's section.
fn train_and_compare(a: &DemoArgs, dataset: &Path) -> anyhow::Result<String> {
    use gazenav_train::eval::{evaluate_with, MaskSource};
    use gazenav_train::{EvalMode, ModelKind, TrainConfig};
    let runs = a.out.join("runs");
    let config = |model: ModelKind| {
        let mut cfg = TrainConfig::new(model, dataset, runs.join(model.name()));
        cfg.seed = a.seed;
        cfg.max_batches = a.max_batches;
        // Same planner compute for both: ViNT `epochs`; Gaze2Nav two planner phases of half,
        // which together follow ViNT's schedule and batches (a paired comparison).
        cfg.epochs = match model {
            ModelKind::Vint | ModelKind::VintPooled | ModelKind::Gnm => a.epochs,
            ModelKind::Gaze2nav | ModelKind::SalientMaskPred => a.epochs.div_ceil(2),
        };
        let resume =
            gazenav_train::RunDir::open(&cfg.out).is_ok_and(|r| cfg.same_training(&r.config));
        (cfg, resume)
    };
    // ViNT trains in a second process while Gaze2Nav trains in this one: Burn's CPU backend keeps
    // a training at about one core, and its RNG is process-wide, so two trainings in one process
    // would not be reproducible. The child is `gazenav train` with the same settings.
    let (vint, vint_resume) = config(ModelKind::Vint);
    std::fs::create_dir_all(&runs).with_context(|| format!("creating {}", runs.display()))?;
    let log_path = runs.join("vint.log");
    let log = std::fs::File::create(&log_path)
        .with_context(|| format!("creating {}", log_path.display()))?;
    // The child reads the whole configuration from a file, so no setting falls back to a
    // command-line default there.
    let vint_cfg = runs.join("vint.config.json");
    write_atomic(&vint_cfg, &serde_json::to_vec_pretty(&vint)?)?;
    let mut cmd = crate::child_command()?;
    cmd.arg("train").arg("--config").arg(&vint_cfg);
    if vint_resume {
        cmd.arg("--resume");
    }
    cmd.stdout(log.try_clone()?).stderr(log);
    let t0 = std::time::Instant::now();
    let child = ChildGuard(Some(
        cmd.spawn().context("starting the ViNT training process")?,
    ));
    eprintln!(
        "ViNT trains in a second process (log: {}); Gaze2Nav trains here",
        log_path.display()
    );
    let (g2n, g2n_resume) = config(ModelKind::Gaze2nav);
    gazenav_train::train(&g2n, g2n_resume, &mut gazenav_engine::Bar::default())?;
    let g2n_secs = t0.elapsed().as_secs_f64();
    let status = child.wait()?;
    if !status.success() {
        let text = std::fs::read_to_string(&log_path).unwrap_or_default();
        let tail: Vec<&str> = text
            .lines()
            .rev()
            .take(5)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        anyhow::bail!(
            "ViNT training failed ({status}); last lines of {}:\n{}",
            log_path.display(),
            tail.join("\n")
        );
    }
    // ViNT's own training time is the sum of its logged epochs (it usually ends first).
    let vint_secs: f64 = gazenav_train::RunDir::open(&vint.out)?
        .log()
        .iter()
        .map(|e| e.secs)
        .sum();
    eprintln!("trained: ViNT {vint_secs:.0} s of epochs, Gaze2Nav {g2n_secs:.0} s, side by side; evaluating");
    let secs = [("vint", vint_secs), ("gaze2nav", g2n_secs)];
    // ViNT; Gaze2Nav in gazenav's deployment protocol, in the paper protocol (recorded-gaze
    // masks, teacher-forced gaze), and teacher-forced with predicted masks.
    let mut rows: Vec<gazenav_train::EvalResult> = vec![gazenav_train::evaluate(
        &vint.out,
        dataset,
        EvalMode::Deployment,
    )?];
    for (mode, masks) in [
        (EvalMode::Deployment, MaskSource::Predicted),
        (EvalMode::TeacherForced, MaskSource::Recorded),
        (EvalMode::TeacherForced, MaskSource::Predicted),
    ] {
        rows.push(evaluate_with(&g2n.out, dataset, mode, masks)?);
    }
    let models: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "name": r.model, "mode": r.mode, "masks": r.masks, "horizon_s": r.horizon_s, "ade": r.ade, "fde": r.fde,
                "frechet": r.frechet, "cos_sim": r.cos_sim, "ade_by_scenario": r.ade_by_scenario, "gaze_mae_px": r.gaze_mae_px,
                "saliency_f1": r.saliency_f1, "samples": r.samples, "paper_units": r.paper_units,
            })
        })
        .collect();
    // The model-free guesses on the same samples: the constant mean future (what "learned
    // nothing" scores) and the gaze references of Table 4.
    let reference = gazenav_train::mean_future_reference(&vint.out, dataset)?;
    let gref = gazenav_train::gaze_references(&g2n.out, dataset)?;
    write_json(
        &a.out.join("results.json"),
        &serde_json::json!({ "models": models, "reference": { "mean_future": reference, "previous_gaze": gref.previous_gaze, "image_centre": gref.image_centre, "nearest_pedestrian": gref.nearest_pedestrian } }),
    )?;
    let mut table = comparison_table(&rows);
    let by = |k: &str| {
        reference
            .ade_by_scenario
            .get(k)
            .copied()
            .flatten()
            .map_or("—".to_string(), |x| format!("{x:.4}"))
    };
    table += &format!(
        "| mean training future (reference) | — | — | {:.4} | | | | {} / {} / {} | | |\n",
        reference.ade,
        by("following"),
        by("overtaking"),
        by("crossing")
    );
    for (name, r) in [
        ("previous recorded gaze", &gref.previous_gaze),
        ("image centre", &gref.image_centre),
        ("pedestrian nearest the centre", &gref.nearest_pedestrian),
    ] {
        table += &format!(
            "| {name} (gaze reference) | — | — | | | | | | {:.1} | {:.3} |\n",
            r.gaze_mae_px, r.saliency_f1
        );
    }
    let horizon = rows.first().map_or(0.0, |r| r.horizon_s);
    println!("Table 2 (simulated GazeNav, held-out recordings, horizon {horizon:.1} s)\n{table}");
    let g = |mode: EvalMode, masks: &str| {
        rows.iter()
            .find(|r| r.model == "gaze2nav" && r.mode == mode && r.masks == masks)
            .map(|r| r.ade)
    };
    let v = rows.iter().find(|r| r.model == "vint").map(|r| r.ade);
    let mut s = format!("## Table 2 (simulated, tiny preset, held-out recordings, horizon {horizon:.1} s)\n\n{table}\n");
    if let (Some(gd), Some(v)) = (g(EvalMode::Deployment, "predicted"), v) {
        s += &format!(
            "Gaze2Nav (deployment protocol) ADE {gd:.4} m vs ViNT {v:.4} m: {:+.1} %.\n",
            100.0 * (gd - v) / v
        );
    }
    if let (Some(gp), Some(v)) = (g(EvalMode::TeacherForced, "recorded"), v) {
        s += &format!("Gaze2Nav (paper protocol, recorded-gaze masks) ADE {gp:.4} m vs ViNT {v:.4} m: {:+.1} %.\n", 100.0 * (gp - v) / v);
    }
    s += &format!("Training (side by side, one process each): {} (tiny preset, seed {}); runs in `runs/`, metrics in `results.json`.\n", secs.iter().map(|(n, t)| format!("{n} {t:.0} s")).collect::<Vec<_>>().join(", "), a.seed);
    Ok(s)
}

/// A Markdown table of evaluation rows (Table 2 of the paper, plus the gaze columns).
fn comparison_table(rows: &[gazenav_train::EvalResult]) -> String {
    let f = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |x| format!("{x:.d$}"));
    let mut t = String::from("| model | mode | masks | ADE m | FDE m | Fréchet m | cos | ADE follow / overtake / cross | gaze MAE px | saliency F1 |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let by = |k: &str| f(r.ade_by_scenario.get(k).copied().flatten(), 4);
        let mode = if r.model == "gaze2nav" {
            serde_json::to_value(r.mode)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default()
        } else {
            "—".to_string()
        };
        t += &format!(
            "| {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} / {} / {} | {} | {} |\n",
            r.model,
            mode,
            r.masks,
            r.ade,
            r.fde,
            r.frechet,
            r.cos_sim,
            by("following"),
            by("overtaking"),
            by("crossing"),
            f(r.gaze_mae_px, 1),
            f(r.saliency_f1, 3)
        );
    }
    t
}

/// Writes JSON atomically, so a killed demo never leaves half a file.
fn write_json(path: &Path, v: &serde_json::Value) -> anyhow::Result<()> {
    Ok(write_atomic(
        path,
        (serde_json::to_string_pretty(v)? + "\n").as_bytes(),
    )?)
}

/// Kills the child process when dropped before [`ChildGuard::wait`] (an error in this process
/// must not leave a training running in the background).
struct ChildGuard(Option<std::process::Child>);

impl ChildGuard {
    fn wait(mut self) -> anyhow::Result<std::process::ExitStatus> {
        Ok(self.0.take().expect("child not yet waited for").wait()?)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
