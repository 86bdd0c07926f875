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
    /// Table III: a study's policies steer the walker in the unseen environment E3 (speed and
    /// mode from the scripted walker in shadow), with and without the crowd; infractions,
    /// interventions, overtaking success and distance between infractions, beside the expert
    /// and zero steering (`OUT/table3.json`; episodes resumable).
    ClosedLoop(LoopArgs),
    /// Why a policy does (not) beat zero steering: retrain a study's Table II policies with
    /// another loss, more epochs, or the epoch chosen on validation, on the study's own data
    /// (`OUT/runs/LABEL-LOSS-eN[-best]/seed-S`; resumable), and print each run's MAE on the
    /// training tuples and every split, split into tuples where the expert held its heading and
    /// where it turned.
    Probe(ProbeArgs),
}

/// Arguments of `gazenav gmd probe`.
#[derive(Debug, Clone, Args)]
pub struct ProbeArgs {
    /// The study folder (`gazenav gmd study --out`).
    #[arg(long)]
    pub out: PathBuf,
    /// Policies (Table II labels, e.g. `no_gaze`, `gaze_dropout-real`; comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "no_gaze")]
    pub runs: Vec<String>,
    /// Training seeds (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub seeds: Vec<u64>,
    /// Training loss: `mse` (the study's), `l1`, or `huberD` (Huber with δ = D steering units).
    #[arg(long, default_value = "mse")]
    pub loss: gazenav_gmd::PilotLoss,
    /// Epochs (default: the study's).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Keep the epoch with the lowest validation MAE instead of the last.
    #[arg(long)]
    pub best: bool,
    /// Print the runs and zero steering's breakdown as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `gazenav gmd closed-loop`.
#[derive(Debug, Clone, Args)]
pub struct LoopArgs {
    /// The study folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Policies (labels under `OUT/runs`; estimated gaze only: no eye tracker in the loop).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "no_gaze,gaze_input-estimated,gaze_dropout-estimated"
    )]
    pub runs: Vec<String>,
    /// Training seed of the policies.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episodes per policy and setting (episode i uses seed i).
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Seconds per episode.
    #[arg(long, default_value_t = 30.0)]
    pub seconds: f64,
    /// Print the rows as JSON.
    #[arg(long)]
    pub json: bool,
}

/// A study's PilotNet as a closed-loop steering policy.
struct StudyPolicy {
    name: String,
    live: gazenav_gmd::live::LiveSteering,
}

impl gazenav_drive::steering::SteeringPolicy for StudyPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn steer(&mut self, input: &gazenav_drive::steering::SteerInput) -> Result<f64, String> {
        self.live
            .steer(input.image, input.mode)
            .map(f64::from)
            .map_err(|e| e.to_string())
    }
}

fn closed_loop(a: LoopArgs) -> anyhow::Result<()> {
    use gazenav_drive::steering::{
        run_closed_loop, table3_text, ExpertSteering, LoopSpec, SteeringPolicy, Table3Row,
        ZeroSteering,
    };
    let mut policies: Vec<Box<dyn SteeringPolicy>> =
        vec![Box::new(ExpertSteering), Box::new(ZeroSteering)];
    for label in &a.runs {
        let live = gazenav_gmd::live::LiveSteering::load(&a.out, label, a.seed)?;
        policies.push(Box::new(StudyPolicy {
            name: label.clone(),
            live,
        }));
    }
    let mut summaries = vec![];
    for crowd in [false, true] {
        let spec = LoopSpec::table3(crowd, a.seconds);
        for p in policies.iter_mut() {
            let name = p.name();
            let (s, _) = run_closed_loop(
                p.as_mut(),
                &spec,
                a.episodes,
                0,
                Some(&a.out),
                &mut |i, n| eprint!("\rgmd closed loop: {name} {} {i}/{n}   ", spec.setting()),
            )?;
            eprintln!();
            summaries.push(s);
        }
    }
    let rows: Vec<Table3Row> = summaries.iter().map(Table3Row::from).collect();
    gazenav_gmd::store::write_json(&a.out.join("table3.json"), &rows)?;
    // The study's results.json carries Table III once it exists.
    let results = a.out.join("results.json");
    if results.exists() {
        let mut r: serde_json::Value = gazenav_gmd::store::read_json(&results)?;
        r["table3"] = serde_json::to_value(&rows)?;
        gazenav_gmd::store::write_json(&results, &r)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!("{}", table3_text(&summaries));
    }
    Ok(())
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
        GmdCommand::ClosedLoop(a) => closed_loop(a),
        GmdCommand::Probe(a) => probe(a),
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

fn probe(a: ProbeArgs) -> anyhow::Result<()> {
    use gazenav_gmd::study::{run_probe, Recipe};
    let cfg: StudyConfig = gazenav_gmd::store::read_json(&a.out.join("study.json"))?;
    let recipe = Recipe {
        loss: a.loss,
        epochs: a.epochs.unwrap_or(cfg.epochs),
        best_on_validation: a.best,
    };
    let probe = run_probe(
        &a.out,
        &a.runs,
        &a.seeds,
        &recipe,
        &mut Stages(Bar::default()),
    )?;
    let (runs, zero) = (&probe.runs, &probe.zero_steering);
    if a.json {
        let v = serde_json::json!({"recipe": recipe, "zero_steering": zero, "runs": runs});
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "recipe: loss {}, {} epochs{}; quiet = expert |steering| < {}°",
        recipe.loss.name(),
        recipe.epochs,
        if recipe.best_on_validation {
            ", epoch chosen on validation"
        } else {
            ""
        },
        gazenav_gmd::study::QUIET_DEG
    );
    println!("\n| run | seed | split | MAE ° | quiet MAE ° (n) | |pred| on quiet ° | turn MAE ° (n) | zero on turns ° |");
    println!("|---|---:|---|---:|---:|---:|---:|---:|");
    for split in ["train", "validation", "seen", "unseen"] {
        if let Some(z) = zero.get(split) {
            println!(
                "| zero steering | – | {split} | {:.3} | {:.3} ({}) | 0 | {:.3} ({}) | {:.3} |",
                z.mae(),
                z.quiet_deg,
                z.n_quiet,
                z.turn_zero_deg,
                z.n_turn,
                z.turn_zero_deg
            );
        }
        for r in runs {
            let (Some(m), Some(b)) = (r.mae_deg.get(split), r.mae_by_label.get(split)) else {
                continue;
            };
            println!(
                "| {}{} | {} | {split} | {m:.3} | {:.3} ({}) | {:.3} | {:.3} ({}) | {:.3} |",
                r.variant.label(),
                recipe.tag(),
                r.seed,
                b.quiet_deg,
                b.n_quiet,
                b.quiet_pred_deg,
                b.turn_deg,
                b.n_turn,
                b.turn_zero_deg
            );
        }
    }
    Ok(())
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
    // The whole study's cost so far (OUT/cost.json), summed over every invocation.
    let stages: Vec<String> = s
        .cost
        .stages_s
        .iter()
        .map(|(k, v)| format!("{k} {v:.0} s"))
        .collect();
    println!(
        "\ncost so far: {:.0} s over {} invocation(s) ({}); peak resident set {:.0} MB",
        s.cost.study_s(),
        s.cost.invocations,
        stages.join(", "),
        s.cost.peak_rss_mb
    );
}
