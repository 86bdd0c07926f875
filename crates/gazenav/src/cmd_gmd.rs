//! `gazenav gmd`: the gaze-modulated-dropout study (Liu et al. 2020) on the simulated walker,
//! `gazenav_gmd` (docs/gmd.md).

use clap::{Args, Subcommand};
use gazenav_engine::{Bar, EpochLog, Progress};
use gazenav_gmd::{run_study, Study, StudyConfig, StudyProgress};
use std::path::PathBuf;

/// `gazenav gmd` subcommands.
#[derive(Debug, Clone, Subcommand)]
pub enum GmdCommand {
    /// Simulate the environments dataset, train the gaze network and every Table II policy over
    /// the seeds, and write Tables I, II and IV (`OUT/results.json`); resumable.
    Study(StudyArgs),
    /// Fig. 7's panels from a finished study: unseen crops with their gaze map and each run's
    /// Grad-CAM on conv2 (`OUT/gradcam.png`).
    Gradcam(GradcamArgs),
}

/// Arguments of `gazenav gmd gradcam`.
#[derive(Debug, Clone, Args)]
pub struct GradcamArgs {
    /// The study folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Runs to show (labels under `OUT/runs`, seed 0).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "no_gaze,gaze_dropout-estimated,centre_dropout"
    )]
    pub runs: Vec<String>,
    /// Tuples (rows).
    #[arg(long, default_value_t = 4)]
    pub n: usize,
}

/// Arguments of `gazenav gmd study`.
#[derive(Debug, Clone, Args)]
pub struct StudyArgs {
    /// Output folder (data, tuples, gaze network, runs, `results.json`).
    #[arg(long)]
    pub out: PathBuf,
    /// Size: `tiny` (about a minute) or `study` (the documented study).
    #[arg(long, default_value = "study")]
    pub preset: String,
    /// Scenario (`overtaking`, `crossing`).
    #[arg(long)]
    pub scenario: Option<String>,
    /// Run seeds (comma-separated; default: the preset's).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<u64>>,
    /// Policy epochs (default: the preset's).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Skip the figure runs (Fig. 5's dp grid, Fig. 6's fractions, Table IV's matched uniform
    /// dropout), e.g. in a second process that trains other seeds.
    #[arg(long)]
    pub no_figures: bool,
    /// Print `results.json` instead of the tables.
    #[arg(long)]
    pub json: bool,
}

/// Runs `gazenav gmd …`.
pub fn run(c: GmdCommand) -> anyhow::Result<()> {
    match c {
        GmdCommand::Study(a) => study(a),
        GmdCommand::Gradcam(a) => {
            let cfg: StudyConfig = gazenav_gmd::store::read_json(&a.out.join("study.json"))?;
            let p = gazenav_gmd::study::gradcam_figure(&cfg, &a.out, &a.runs, a.n)?;
            println!("{}", p.display());
            Ok(())
        }
    }
}

/// The engine's bars, and a line per stage.
struct Stages(Bar);

impl Progress for Stages {
    fn epoch_start(&mut self, label: &str, epoch: usize, epochs: usize, batches: usize) {
        self.0.epoch_start(label, epoch, epochs, batches);
    }
    fn batch(&mut self, loss: f64, terms: &[(&str, f64)]) {
        self.0.batch(loss, terms);
    }
    fn epoch_end(&mut self, label: &str, log: &EpochLog) {
        self.0.epoch_end(label, log);
    }
}

impl StudyProgress for Stages {
    fn stage(&mut self, what: &str) {
        eprintln!("gmd: {what}");
    }
}

fn study(a: StudyArgs) -> anyhow::Result<()> {
    let mut cfg = StudyConfig::by_name(&a.preset)
        .ok_or_else(|| anyhow::anyhow!("unknown preset {:?} (tiny, study)", a.preset))?;
    if let Some(s) = a.scenario {
        cfg.scenario = s;
    }
    if let Some(s) = a.seeds {
        cfg.seeds = s;
    }
    if let Some(e) = a.epochs {
        cfg.epochs = e;
    }
    if a.no_figures {
        cfg.dp_grid.clear();
        cfg.fractions.clear();
        cfg.matched_uniform = false;
    }
    let s = run_study(&cfg, &a.out, &mut Stages(Bar::default()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s.results_json())?);
    } else {
        print_tables(&s);
    }
    Ok(())
}

fn print_tables(s: &Study) {
    println!(
        "tuples {:?}; θ_max {:.1}°; centre blob σ {:.1} px",
        s.tuples, s.deg_per_unit, s.centre_sigma_px
    );
    println!("\nTable I (gaze maps vs recorded, at the gaze network's resolution)\n");
    println!("| split | n | KL Pix2Pix | KL centre | CC Pix2Pix | CC centre |\n|---|---:|---:|---:|---:|---:|");
    for t in &s.table1 {
        println!(
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} |",
            t.split, t.n, t.kl_pix2pix, t.kl_centre, t.cc_pix2pix, t.cc_centre
        );
    }
    println!("\nTable II (MAE, degrees; mean ± sd over seeds, then per seed)\n");
    println!("| model | gaze | split | MAE ° | per seed |\n|---|---|---|---:|---|");
    for (v, split, per) in s.table2() {
        let vals: Vec<f64> = per.iter().map(|p| p.1).collect();
        let n = vals.len() as f64;
        let m = vals.iter().sum::<f64>() / n;
        let sd = if vals.len() > 1 {
            (vals.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        let seeds: Vec<String> = per.iter().map(|(k, v)| format!("{k}: {v:.3}")).collect();
        println!(
            "| {} | {} | {split} | {m:.3} ± {sd:.3} | {} |",
            v.kind.name(),
            v.gaze.name(),
            seeds.join(", ")
        );
    }
    for (name, m) in &s.references {
        let parts: Vec<String> = m.iter().map(|(k, v)| format!("{k} {v:.3}")).collect();
        println!("| {name} | – | – | {} | |", parts.join(", "));
    }
}
