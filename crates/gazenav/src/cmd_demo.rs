//! `gazenav demo`: the README's main job, on built-in simulated data.
//!
//! Today it runs every stage that exists end to end — simulate the default dataset, inspect it,
//! analyse where the simulated walkers look (Table 1, Fig. 4) — and reproduces the protocol
//! checks of the perception stage on the shared real data (ETH/UCY constant-velocity baseline,
//! SORT on MOT15 TUD-Campus) when `../shared/data` is present. Training and comparing Gaze2Nav
//! with ViNT, the demo's final form, arrives with the Gaze2Nav models.

use anyhow::Context;
use clap::Args;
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
}

fn find_shared(given: &Option<PathBuf>) -> Option<PathBuf> {
    if let Some(p) = given {
        return Some(p.clone());
    }
    let mut bases = vec![std::env::current_dir().ok()?];
    bases.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."));
    bases.into_iter().map(|b| b.join("../shared")).find(|p| p.join("data").exists())
}

/// Runs the demo.
pub fn run(a: DemoArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let dataset = a.out.join("dataset");
    let mut report = String::from("# gazenav demo\n\n");

    // 1. Simulated dataset.
    eprintln!("[1/4] simulating the default dataset (seed {}) into {}", a.seed, dataset.display());
    let bar = ProgressBar::new(1000);
    bar.set_style(ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed} (eta {eta}) {msg}").expect("template"));
    let recs = gazenav_sim::preset_default(&dataset, a.seed, &mut |done, total| {
        if total > 0.0 {
            bar.set_position((1000.0 * done / total) as u64);
        }
    })?;
    bar.finish_and_clear();
    report += &format!("Simulated dataset: {} recordings in `{}` (seed {}).\n\n", recs.len(), dataset.display(), a.seed);

    // 2. Inspect.
    eprintln!("[2/4] inspecting");
    let mut rows = vec![];
    for r in gazenav_data::open_dataset(&dataset)? {
        rows.push(gazenav_data::summary::summarize(&r)?);
    }
    let inspect = serde_json::json!({ "recordings": rows });
    write_json(&a.out.join("inspect.json"), &inspect)?;
    let minutes: f64 = rows.iter().map(|r| r.duration_s).sum::<f64>() / 60.0;
    report += &format!("Inspect: {:.1} min in total, {} frames, {} gaze samples (`inspect.json`).\n\n", minutes, rows.iter().map(|r| r.frames).sum::<usize>(), rows.iter().map(|r| r.gaze_samples).sum::<usize>());

    // 3. Gaze analysis.
    eprintln!("[3/4] gaze analysis (Table 1, Fig. 4)");
    let analysis = a.out.join("analysis");
    let r = gazenav_gaze::report::analyze(&dataset, &analysis, &gazenav_gaze::report::AnalyzeOptions::default())?;
    let table = gazenav_gaze::table1::markdown(&r.rows);
    println!("Table 1 (simulated GazeNav)\n{table}");
    report += &format!("## Table 1 (simulated)\n\n{table}\n{} gaze–motion coupling points; violin plots in `analysis/`.\n\n", r.coupling_points);

    // 4. Perception protocol checks on real data.
    eprintln!("[4/4] perception checks on shared real data");
    match find_shared(&a.shared) {
        Some(shared) => {
            let eth = shared.join("data/ethucy");
            if eth.exists() {
                let cv = gazenav_traj::eval_baseline(&eth, gazenav_traj::Baseline::Cv, "all")?;
                println!("ETH/UCY constant velocity: mean ADE {:.3} m, FDE {:.3} m", cv.mean.ade, cv.mean.fde);
                write_json(&a.out.join("traj_cv.json"), &serde_json::to_value(&cv)?)?;
                report += &format!("ETH/UCY constant velocity (8 → 12, leave-one-scene-out): mean ADE {:.3} m, FDE {:.3} m (`traj_cv.json`).\n\n", cv.mean.ade, cv.mean.fde);
            }
            let campus = shared.join("data/mot15/TUD-Campus");
            if campus.exists() {
                let hyp = a.out.join("TUD-Campus.sort.txt");
                gazenav_perception::track_file(campus.join("det/det.txt"), &hyp, gazenav_perception::SortConfig::default())?;
                let s = gazenav_perception::metrics::evaluate_files(campus.join("gt/gt.txt"), &hyp)?;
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
    report += "Not yet in the demo: training Gaze2Nav and ViNT and comparing them (Table 2); see the README's status.\n";
    atomic_write(&a.out.join("report.md"), report.as_bytes())?;
    eprintln!("report: {}", a.out.join("report.md").display());
    Ok(())
}

fn write_json(path: &Path, v: &serde_json::Value) -> anyhow::Result<()> {
    atomic_write(path, (serde_json::to_string_pretty(v)? + "\n").as_bytes())
}

/// Writes beside the target, then renames, so a killed demo never leaves half a file.
fn atomic_write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}
