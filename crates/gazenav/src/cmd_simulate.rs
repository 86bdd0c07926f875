//! `gazenav simulate`: generate simulated GazeNav recordings (crowd, ego-walker, gaze, camera).
//! The work is done by `gazenav_sim`; this module parses arguments and shows progress.

use clap::{Args, ValueEnum};
use gazenav_data::Scenario;
use gazenav_sim::crowd::CrowdModel;
use gazenav_sim::intent::GazeWorld;
use gazenav_sim::orca::OrcaParams;
use gazenav_sim::preset::{plan, preset_spec, simulate_dataset, DatasetSpec};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Which scenarios to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScenarioChoice {
    /// Walking behind a chosen pedestrian (≈ 1.2 m/s).
    Following,
    /// Passing slower pedestrians (≈ 1.6 m/s).
    Overtaking,
    /// Crossing a perpendicular flow (≈ 1.0 m/s).
    Crossing,
    /// All three.
    All,
}

/// Which model moves the crowd.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CrowdChoice {
    /// Social Force Model (Helbing & Molnár 1995; Moussaïd et al. 2009).
    Sfm,
    /// ORCA, optimal reciprocal collision avoidance (van den Berg et al. 2011).
    Orca,
}

/// Whether the recorded gaze reveals the walker's latent choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GazeWorldChoice {
    /// Anticipatory fixations look at the side the walker has chosen.
    Default,
    /// Same gaze statistics, anticipatory fixations' side drawn independently of the choice.
    Control,
}

/// Arguments of `gazenav simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Scenario(s) to simulate.
    #[arg(long, value_enum, default_value_t = ScenarioChoice::All)]
    pub scenario: ScenarioChoice,
    /// Simulated minutes per scenario (split into recordings of `--chunk-s` seconds).
    #[arg(long, default_value_t = 2.0)]
    pub minutes: f64,
    /// Seed: the same seed and options give byte-identical files.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Dataset folder to write the recordings into (created if absent).
    #[arg(long)]
    pub out: PathBuf,
    /// Frame width in pixels.
    #[arg(long, default_value_t = 160)]
    pub width: u32,
    /// Frame height in pixels.
    #[arg(long, default_value_t = 120)]
    pub height: u32,
    /// Number of simulated participants, cycled over the recordings.
    #[arg(long, default_value_t = 4)]
    pub participants: usize,
    /// Length of one recording, seconds.
    #[arg(long, default_value_t = 36.0)]
    pub chunk_s: f64,
    /// A named dataset preset (`default`): overrides scenario, minutes, size and participants.
    #[arg(long)]
    pub preset: Option<String>,
    /// Crowd model (kept in each recording's `meta.json`).
    #[arg(long, value_enum, default_value_t = CrowdChoice::Sfm)]
    pub crowd: CrowdChoice,
    /// Gaze world (kept in each recording's `meta.json`): `control` removes the gaze's coupling
    /// to the walker's latent intent and keeps its statistics (`docs/sim.md`).
    #[arg(long, value_enum, default_value_t = GazeWorldChoice::Default)]
    pub gaze_world: GazeWorldChoice,
}

/// Runs `gazenav simulate`.
pub fn run(a: SimulateArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.minutes > 0.0 && a.chunk_s >= 1.0,
        "--minutes must be positive and --chunk-s at least 1"
    );
    anyhow::ensure!(
        a.width >= 16 && a.height >= 12,
        "frame size {}x{} is too small",
        a.width,
        a.height
    );
    let spec = match &a.preset {
        Some(name) => preset_spec(name, a.seed)
            .ok_or_else(|| anyhow::anyhow!("unknown preset {name:?} (known: default)"))?,
        None => DatasetSpec {
            scenarios: match a.scenario {
                ScenarioChoice::Following => vec![Scenario::Following],
                ScenarioChoice::Overtaking => vec![Scenario::Overtaking],
                ScenarioChoice::Crossing => vec![Scenario::Crossing],
                ScenarioChoice::All => Scenario::GAZENAV.to_vec(),
            },
            minutes_per_scenario: a.minutes,
            chunk_s: a.chunk_s,
            participants: a.participants.max(1),
            width: a.width,
            height: a.height,
            seed: a.seed,
        },
    };
    let mut recordings = plan(&spec);
    let model = match a.crowd {
        CrowdChoice::Sfm => CrowdModel::Sfm,
        CrowdChoice::Orca => CrowdModel::Orca(OrcaParams::default()),
    };
    let world = match a.gaze_world {
        GazeWorldChoice::Default => GazeWorld::Default,
        GazeWorldChoice::Control => GazeWorld::Control,
    };
    for r in &mut recordings {
        r.config.crowd.model = model;
        r.config.gaze_world = world;
    }
    let total: f64 = recordings.iter().map(|r| r.config.duration_s).sum();
    let bar = ProgressBar::new(total.ceil() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} simulating [{bar:40}] {pos}/{len} s simulated ({elapsed}, eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let dirs = simulate_dataset(&a.out, &recordings, &mut |done, _| {
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    let el = started.elapsed().as_secs_f64();
    println!(
        "wrote {} recordings ({:.0} s simulated in {:.1} s, {:.1}x real time) to {}",
        dirs.len(),
        total,
        el,
        total / el.max(1e-9),
        a.out.display()
    );
    Ok(())
}
