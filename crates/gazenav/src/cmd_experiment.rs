//! `gazenav experiment`: train every requested row for every split seed, paired (same data,
//! split, batches and initial frame encoder within a seed), evaluate each row's entries, and
//! write `OUT/tables.json` and `OUT/tables.md` (`gazenav_train::experiment`).
//!
//! Layout of `OUT`: `dataset/` (when simulated here), `runs/<row>/seed<S>/` (run folders, with
//! `config.json` given to the training process and `train.log`),
//! `cells/<row>_seed<S>_<protocol>.json` (one finished evaluation each — a table can be
//! completed over several sittings), `tables.json`, `tables.md`, and the bar chart `ade.png` /
//! `ade.svg`. A killed experiment resumes: finished cells are kept, trainings continue from their
//! checkpoints. Trainings run as `gazenav train --config` child processes, `--jobs` at a time
//! (Burn's CPU backend keeps a training at about one core).

use anyhow::Context;
use clap::Args;
use gazenav_data::write_atomic;
use gazenav_train::eval::evaluate_with;
use gazenav_train::experiment::{
    markdown, row_spec, summarise, summarise_references, Cell, RowSpec, SeedReferences, ROW_NAMES,
};
use gazenav_train::{ModelKind, RunDir, TrainConfig};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Arguments of `gazenav experiment`.
#[derive(Debug, Clone, Args)]
pub struct ExperimentArgs {
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Dataset folder; default: the default simulated dataset, generated into `OUT/dataset`.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Seed of the simulated dataset (without `--data`).
    #[arg(long, default_value_t = 0)]
    pub data_seed: u64,
    /// Gaze world of the simulated dataset (without `--data`): `control` keeps the gaze
    /// statistics and removes their coupling to the walker's latent intent (docs/sim.md).
    #[arg(long, value_enum, default_value_t = crate::cmd_simulate::GazeWorldChoice::Default)]
    pub gaze_world: crate::cmd_simulate::GazeWorldChoice,
    /// Rows (comma-separated): gnm, gnm_cgl, gnm_foveated, vint, vint_cgl, vint_foveated,
    /// gaze2nav, wo_gaze, wo_semantic, wo_gazereg, wo_motionreg, gaze2nav_shuffled, vint_pooled.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "vint,gaze2nav,gaze2nav_shuffled,wo_gaze"
    )]
    pub rows: Vec<String>,
    /// Split seeds (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3,4")]
    pub seeds: Vec<u64>,
    /// ViNT's epochs; Gaze2Nav rows train each phase for half (as the demo).
    #[arg(long, default_value_t = 4)]
    pub epochs: usize,
    /// 5 Hz steps between waypoints (3: the paper's 1.2 s horizon; 1: 0.4 s; 5: 2.0 s).
    #[arg(long, default_value_t = gazenav_data::samples::PAPER_WAYPOINT_SPACING)]
    pub waypoint_spacing: usize,
    /// Model preset.
    #[arg(long, default_value = "tiny")]
    pub preset: String,
    /// Cap on batches per epoch (quick runs).
    #[arg(long)]
    pub max_batches: Option<usize>,
    /// Which salient set the planner's context masks show.
    #[arg(long, value_enum, default_value_t = crate::cmd_train::ContextMasksArg::PerStep)]
    pub context_masks: crate::cmd_train::ContextMasksArg,
    /// Trainings at a time.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// α and β from a `gazenav tune` result (`tune.json`) for the Gaze2Nav rows (rows that fix
    /// one, w/o MotionReg and w/o GazeReg, keep theirs); default α = β = 0.5.
    #[arg(long)]
    pub tuned: Option<PathBuf>,
}

/// One (row, seed) of the experiment.
struct Job {
    row: RowSpec,
    seed: u64,
    cfg: TrainConfig,
}

impl Job {
    fn cell_path(&self, out: &Path, protocol: &str) -> PathBuf {
        out.join("cells").join(format!(
            "{}_seed{}_{protocol}.json",
            self.row.name, self.seed
        ))
    }

    fn cells_done(&self, out: &Path) -> bool {
        self.row
            .evals
            .iter()
            .all(|&(mode, masks)| self.cell_path(out, self.row.protocol(mode, masks)).exists())
    }

    /// The run's final weights exist and were trained with this configuration.
    fn trained(&self) -> bool {
        RunDir::open(&self.cfg.out).is_ok_and(|r| {
            self.cfg.same_training(&r.config)
                && self.cfg.weights().iter().all(|w| r.model_path(w).exists())
        })
    }
}

/// Runs `gazenav experiment`.
pub fn run(a: ExperimentArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.jobs >= 1, "--jobs must be at least 1");
    std::fs::create_dir_all(a.out.join("cells"))
        .with_context(|| format!("creating {}", a.out.display()))?;
    let data = match &a.data {
        Some(d) => d.clone(),
        None => {
            let d = a.out.join("dataset");
            let world = match a.gaze_world {
                crate::cmd_simulate::GazeWorldChoice::Default => gazenav_sim::GazeWorld::Default,
                crate::cmd_simulate::GazeWorldChoice::Control => gazenav_sim::GazeWorld::Control,
            };
            eprintln!(
                "simulating the default dataset (seed {}, {world:?} gaze world) into {}",
                a.data_seed,
                d.display()
            );
            gazenav_sim::preset_default_in(&d, a.data_seed, world, &mut |_, _| {})?;
            d
        }
    };
    let tuned = match &a.tuned {
        Some(p) => Some(read_json::<gazenav_train::tune::TuneResult>(p)?.chosen),
        None => None,
    };
    // Seed-major order, so each seed's rows finish together (a partial experiment has whole
    // paired seeds).
    let mut jobs = vec![];
    for name in &a.rows {
        row_spec(name).ok_or_else(|| {
            anyhow::anyhow!("unknown row {name:?} (rows: {})", ROW_NAMES.join(", "))
        })?;
    }
    for &seed in &a.seeds {
        for name in &a.rows {
            let row = row_spec(name).expect("checked above");
            let mut cfg = TrainConfig::new(
                row.model,
                &data,
                a.out
                    .join("runs")
                    .join(row.name)
                    .join(format!("seed{seed}")),
            );
            cfg.preset = a.preset.clone();
            cfg.lr = gazenav_train::config::preset_lr(&cfg.preset);
            cfg.seed = seed;
            if let Some(t) = tuned.as_ref().filter(|_| row.model.has_planner_phases()) {
                (cfg.alpha, cfg.beta) = (t.alpha, t.beta);
            }
            cfg.max_batches = a.max_batches;
            cfg.waypoint_spacing = a.waypoint_spacing;
            cfg.context_masks = a.context_masks.value();
            // Same planner compute for every row (as the demo): ViNT `epochs`; Gaze2Nav two
            // planner halves of `epochs / 2` on ViNT's batches, and its predictor as many.
            row.apply(&mut cfg, a.epochs);
            jobs.push(Job {
                row: row.clone(),
                seed,
                cfg,
            });
        }
    }
    let total = jobs.len();
    let todo: Vec<Job> = jobs.into_iter().filter(|j| !j.cells_done(&a.out)).collect();
    eprintln!(
        "experiment: {} rows × {} seeds = {total} runs; {} left",
        a.rows.len(),
        a.seeds.len(),
        todo.len()
    );
    let t0 = Instant::now();
    let mut queue = todo.into_iter();
    let mut running: Vec<(Job, Child)> = vec![];
    let mut finished = total - queue.len();
    loop {
        while running.len() < a.jobs {
            let Some(job) = queue.next() else { break };
            if job.trained() {
                evaluate_job(&job, &data, &a.out)?;
                finished += 1;
                eprintln!(
                    "[{finished}/{total}] {} seed {}: evaluated (already trained)",
                    job.row.name, job.seed
                );
                continue;
            }
            let child = spawn_training(&job)?;
            eprintln!(
                "[{finished}/{total}] {} seed {}: training ({} epochs per phase) → {}",
                job.row.name,
                job.seed,
                job.cfg.epochs,
                job.cfg.out.display()
            );
            running.push((job, child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(500));
        let mut i = 0;
        while i < running.len() {
            match running[i].1.try_wait()? {
                None => i += 1,
                Some(status) => {
                    let (job, _) = running.remove(i);
                    if !status.success() {
                        anyhow::bail!(
                            "training {} seed {} failed ({status}); see {}",
                            job.row.name,
                            job.seed,
                            log_path(&job).display()
                        );
                    }
                    evaluate_job(&job, &data, &a.out)?;
                    finished += 1;
                    eprintln!("[{finished}/{total}] {} seed {}: trained and evaluated ({:.0} s since start)", job.row.name, job.seed, t0.elapsed().as_secs_f64());
                }
            }
        }
    }
    // Every cell of the requested rows and seeds (also those of earlier sittings).
    let mut cells = vec![];
    let mut references = vec![];
    for name in &a.rows {
        for &seed in &a.seeds {
            let row = row_spec(name).expect("checked above");
            for &(mode, masks) in &row.evals {
                let p = a.out.join("cells").join(format!(
                    "{name}_seed{seed}_{}.json",
                    row.protocol(mode, masks)
                ));
                cells.push(read_json::<Cell>(&p)?);
            }
        }
    }
    for &seed in &a.seeds {
        let p = reference_path(&a.out, seed);
        if p.exists() {
            references.push(read_json::<SeedReferences>(&p)?);
        }
    }
    let mut tables = summarise(&cells);
    tables.references = summarise_references(&references);
    write_atomic(
        &a.out.join("tables.json"),
        &serde_json::to_vec_pretty(&tables)?,
    )?;
    let md = markdown(&tables);
    write_atomic(&a.out.join("tables.md"), md.as_bytes())?;
    ade_chart(&tables, &a.out)?;
    println!("{md}");
    eprintln!(
        "tables: {} ({:.0} s)",
        a.out.join("tables.json").display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `OUT/ade.png` and `OUT/ade.svg`: one bar per entry (mean ADE over seeds, ± sd, a dot per
/// seed; `/p` paper protocol, `/d` deployment), coloured by family: baselines grey, CGL blue, foveated green, Gaze2Nav red, its
/// ablations and controls orange.
fn ade_chart(t: &gazenav_train::experiment::Tables, out: &Path) -> anyhow::Result<()> {
    let bars: Vec<gazenav_viz::Bar> = t
        .rows
        .iter()
        .map(|r| gazenav_viz::Bar {
            // Short labels (110 px per bar): `/p` paper protocol, `/d` deployment.
            label: match r.protocol.as_str() {
                "none" => r.name.clone(),
                "paper" => format!("{}/p", r.name),
                "deployment" => format!("{}/d", r.name),
                p => format!("{}/{p}", r.name),
            },
            values: r.ade_per_seed.clone(),
            color: match r.name.as_str() {
                n if n.ends_with("_cgl") => (40, 90, 200),
                n if n.ends_with("_foveated") => (40, 150, 70),
                "gaze2nav" => (200, 40, 40),
                "gnm" | "vint" | "vint_pooled" => (110, 110, 110),
                _ => (230, 140, 30),
            },
        })
        .collect();
    let horizon = t.rows.first().map_or(0.0, |r| r.horizon_s);
    gazenav_viz::bar_figure(
        &format!("ADE at {horizon:.1} s, mean ± sd over seeds (dots: seeds)"),
        "ADE (m)",
        &bars,
        &out.join("ade.png"),
        &out.join("ade.svg"),
    )
    .map_err(anyhow::Error::msg)
}

fn read_json<T: serde::de::DeserializeOwned>(p: &Path) -> anyhow::Result<T> {
    let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_slice(&bytes)
        .with_context(|| format!("{}: not an experiment file", p.display()))
}

fn reference_path(out: &Path, seed: u64) -> PathBuf {
    out.join("cells")
        .join(format!("references_seed{seed}.json"))
}

fn log_path(job: &Job) -> PathBuf {
    job.cfg.out.with_extension("log")
}

/// Starts `gazenav train --config` for the job (resuming a run of the same settings).
fn spawn_training(job: &Job) -> anyhow::Result<Child> {
    let dir = job.cfg.out.parent().expect("run folder has a parent");
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let cfg_path = job.cfg.out.with_extension("config.json");
    write_atomic(&cfg_path, &serde_json::to_vec_pretty(&job.cfg)?)?;
    let resume = RunDir::open(&job.cfg.out).is_ok_and(|r| job.cfg.same_training(&r.config));
    let log = std::fs::File::create(log_path(job))
        .with_context(|| format!("creating {}", log_path(job).display()))?;
    let mut cmd = crate::child_command()?;
    cmd.arg("train").arg("--config").arg(&cfg_path);
    if resume {
        cmd.arg("--resume");
    }
    cmd.stdout(log.try_clone()?).stderr(log);
    Ok(Child(Some(
        cmd.spawn().context("starting a training process")?,
    )))
}

/// Evaluates every entry of a trained job into its cell files.
fn evaluate_job(job: &Job, data: &Path, out: &Path) -> anyhow::Result<()> {
    let run = RunDir::open(&job.cfg.out)?;
    let train_s: f64 = run.log().iter().map(|e| e.secs).sum();
    for &(mode, masks) in &job.row.evals {
        let proto = job.row.protocol(mode, masks);
        let path = job.cell_path(out, proto);
        if path.exists() {
            continue;
        }
        let mut result = evaluate_with(&job.cfg.out, data, mode, masks)?;
        let sample_ade = std::mem::take(&mut result.sample_ade);
        let cell = Cell {
            row: job.row.name.to_string(),
            seed: job.seed,
            protocol: proto.to_string(),
            result,
            sample_ade,
            train_s,
        };
        write_atomic(&path, &serde_json::to_vec(&cell)?)?;
    }
    // The model-free references of this split, once per seed (from a Gaze2Nav run: its split
    // is every row's).
    let rp = reference_path(out, job.seed);
    if job.cfg.model == ModelKind::Gaze2nav && !rp.exists() {
        let gaze = gazenav_train::gaze_references(&job.cfg.out, data)?;
        let mean_future = gazenav_train::mean_future_reference(&job.cfg.out, data)?;
        write_atomic(
            &rp,
            &serde_json::to_vec_pretty(&SeedReferences {
                seed: job.seed,
                mean_future,
                gaze,
            })?,
        )?;
    }
    Ok(())
}

/// A training process, killed when dropped while still running (an error here must not leave
/// trainings running in the background).
struct Child(Option<std::process::Child>);

impl Child {
    fn try_wait(&mut self) -> anyhow::Result<Option<std::process::ExitStatus>> {
        Ok(self.0.as_mut().expect("running").try_wait()?)
    }
}

impl Drop for Child {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            if c.try_wait().ok().flatten().is_none() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}
