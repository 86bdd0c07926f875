//! gazenav closed-loop stage: trained and classical policies walk the simulated crowd.
//!
//! A drive run walks `episodes` episodes of one scenario with one policy; episode `i` uses seed
//! `seed + i`. The street scenarios ([`street`]: following, overtaking, crossing) run in the
//! simulator's world — the same crowd, renderer and physics as the recordings — with the
//! scripted human-like walker as the expert; the CrowdNav circle crossing ([`circle`]) is the
//! anchor to published baselines. Metrics follow the established benchmarks ([`metrics`]),
//! summarised as mean ± 95 % CI over episodes ([`summary`]). Each finished episode is written
//! atomically to `OUT/episodes/POLICY/SCENARIO/SEED.json` (metrics and a 10 Hz log), so a killed
//! run resumes where it stopped. [`steering`] is the steering-only closed loop of the
//! gaze-modulated-dropout study (Table III). See `docs/drive.md`.

pub mod circle;
pub mod circle_pp;
pub mod episode;
pub mod log;
pub mod metrics;
pub mod plot;
pub mod policy;
pub mod steering;
pub mod street;
pub mod summary;

use circle::CircleSpec;
use circle_pp::{CollisionCheck, PpSettings};
use episode::{evaluate, EpisodeMetrics};
use gazenav_data::Scenario;
use gazenav_sim::geom::V2;
use policy::Policy;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use street::StreetSpec;

/// Errors of a drive run.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// Writing or reading an episode file failed.
    #[error(transparent)]
    Data(#[from] gazenav_data::DataError),
    /// The policy failed (a model error), in episode `seed`.
    #[error("policy {policy}, episode seed {seed}: {message}")]
    Policy {
        /// Policy name.
        policy: String,
        /// Episode seed.
        seed: u64,
        /// What went wrong.
        message: String,
    },
    /// The request cannot be run.
    #[error("{0}")]
    Invalid(String),
}

/// A closed-loop scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveScenario {
    /// One of the GazeNav scenarios in the simulator's streets.
    Street(StreetSpec),
    /// CrowdNav's circle crossing.
    Circle(CircleSpec),
}

impl DriveScenario {
    /// The scenario called `name` (`following`, `overtaking`, `crossing`, `circle-crossing`, or
    /// CrowdNav++'s setting `circle-crossing-pp`: randomised humans, its per-step collision check;
    /// `-swept` appended: gazenav's swept check on the same dynamics; `circle-crossing-pp-norand`
    /// and `-norand-swept`: the shipped baselines' unrandomised humans), with `humans` humans in circle crossing, an invisible ego or not in the streets, and the
    /// frame size learned policies were trained at.
    pub fn parse(
        name: &str,
        humans: usize,
        invisible: bool,
        frame: (u32, u32),
    ) -> Result<Self, DriveError> {
        let street = |scenario| {
            DriveScenario::Street(StreetSpec {
                scenario,
                invisible,
                width: frame.0,
                height: frame.1,
                crowd_scale: 1.0,
            })
        };
        Ok(match name {
            "following" => street(Scenario::Following),
            "overtaking" => street(Scenario::Overtaking),
            "crossing" => street(Scenario::Crossing),
            "circle-crossing" => DriveScenario::Circle(CircleSpec::crowdnav(humans)),
            pp if pp.starts_with("circle-crossing-pp") => {
                let mut spec = CircleSpec::crowdnav_pp(humans);
                let settings = match pp {
                    "circle-crossing-pp" => PpSettings::randomised(),
                    "circle-crossing-pp-swept" => PpSettings {
                        check: CollisionCheck::Swept,
                        ..PpSettings::randomised()
                    },
                    "circle-crossing-pp-norand" => PpSettings::fixed(),
                    "circle-crossing-pp-norand-swept" => PpSettings {
                        check: CollisionCheck::Swept,
                        ..PpSettings::fixed()
                    },
                    other => {
                        return Err(DriveError::Invalid(format!(
                            "unknown scenario {other:?}: expected circle-crossing-pp, \
                             circle-crossing-pp-swept, circle-crossing-pp-norand or \
                             circle-crossing-pp-norand-swept"
                        )))
                    }
                };
                spec.pp = Some(settings);
                DriveScenario::Circle(spec)
            }
            other => {
                return Err(DriveError::Invalid(format!(
                    "unknown scenario {other:?}: expected following, overtaking, crossing, \
                     circle-crossing or circle-crossing-pp[-norand][-swept]"
                )))
            }
        })
    }

    /// Name in tables and file paths (`circle-crossing-20` for 20 humans,
    /// `circle-crossing-pp-20` / `circle-crossing-pp-norand-swept-20` for CrowdNav++'s setting;
    /// `-invisible` appended for a street scenario with an invisible ego).
    pub fn name(&self) -> String {
        match self {
            DriveScenario::Street(s) => {
                let base = match s.scenario {
                    Scenario::Overtaking => "overtaking",
                    Scenario::Crossing => "crossing",
                    _ => "following",
                };
                if s.invisible {
                    format!("{base}-invisible")
                } else {
                    base.into()
                }
            }
            DriveScenario::Circle(c) => match c.pp {
                None => format!("circle-crossing-{}", c.humans),
                Some(pp) => format!(
                    "circle-crossing-pp{}{}-{}",
                    if pp.randomise { "" } else { "-norand" },
                    if pp.check == CollisionCheck::Swept {
                        "-swept"
                    } else {
                        ""
                    },
                    c.humans
                ),
            },
        }
    }
}

/// Who drives the ego.
pub enum Driver {
    /// The scripted human-like walker of the scenario (street scenarios only).
    Expert,
    /// A policy.
    Policy(Box<dyn Policy>),
}

impl Driver {
    /// Name in tables.
    pub fn name(&self) -> String {
        match self {
            Driver::Expert => "expert".into(),
            Driver::Policy(p) => p.name(),
        }
    }
}

/// One finished episode as written to disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// The episode's metrics.
    pub metrics: EpisodeMetrics,
    /// Its log.
    pub log: log::EpisodeLog,
    /// Wall time the episode took to simulate (the policy's own walk, without the expert's
    /// reference walk), s.
    #[serde(default)]
    pub wall_s: f64,
}

/// Where episode `seed` of `policy` in `scenario` is written under `out`.
pub fn episode_path(out: &Path, policy: &str, scenario: &str, seed: u64) -> PathBuf {
    out.join("episodes")
        .join(policy)
        .join(scenario)
        .join(format!("{seed:06}.json"))
}

/// The expert's reference of a street episode, cached under `out/references/` (the expert is
/// deterministic, so every policy of a run folder shares one walk per seed).
fn reference(
    spec: &StreetSpec,
    seed: u64,
    out: Option<&Path>,
    name: &str,
) -> Result<street::Reference, DriveError> {
    let path = out.map(|o| reference_path(o, name, seed));
    if let Some(r) = path.as_deref().and_then(|p| std::fs::read(p).ok()) {
        if let Ok(r) = serde_json::from_slice::<street::Reference>(&r) {
            return Ok(r);
        }
    }
    let (_, r) = street::run_expert(spec, seed);
    if let Some(p) = &path {
        save(p, &r)?;
    }
    Ok(r)
}

fn reference_path(out: &Path, scenario: &str, seed: u64) -> PathBuf {
    out.join("references")
        .join(scenario)
        .join(format!("{seed:06}.json"))
}

fn save<T: Serialize>(p: &Path, value: &T) -> Result<(), DriveError> {
    write_bytes(p, &serde_json::to_vec(value).expect("serialisable"))
}

/// Writes `bytes` to `p` atomically, creating its folder.
fn write_bytes(p: &Path, bytes: &[u8]) -> Result<(), DriveError> {
    if let Some(dir) = p.parent() {
        std::fs::create_dir_all(dir).map_err(|e| gazenav_data::DataError::io(dir, e))?;
    }
    gazenav_data::atomic::write_atomic(p, bytes)?;
    Ok(())
}

fn read_record(path: &Path) -> Option<EpisodeRecord> {
    let bytes = std::fs::read(path).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// Runs (or resumes) `episodes` episodes of `scenario` with `driver` from seed `seed`, writing
/// each under `out` (if given) and calling `progress(done, total)` after each. The first `record`
/// street episodes are also written as recordings under `out/recordings/`
/// (`POLICY-SCENARIO-SEED`), for `gazenav overlay` and `gazenav export mcap`. Returns the
/// summary and every episode's record, in order of seed.
///
/// # Errors
/// If the expert is asked to walk the circle crossing, a policy fails, or a file cannot be
/// written.
pub fn drive(
    driver: &mut Driver,
    scenario: &DriveScenario,
    episodes: usize,
    seed: u64,
    out: Option<&Path>,
    record: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(summary::DriveSummary, Vec<EpisodeRecord>), DriveError> {
    let policy_name = driver.name();
    let scenario_name = scenario.name();
    if matches!(
        (&*driver, scenario),
        (Driver::Expert, DriveScenario::Circle(_))
    ) {
        return Err(DriveError::Invalid(
            "the expert (the scripted GazeNav walker) walks the street scenarios only".into(),
        ));
    }
    let mut records = Vec::with_capacity(episodes);
    for i in 0..episodes {
        let s = seed + i as u64;
        let path = out.map(|o| episode_path(o, &policy_name, &scenario_name, s));
        if let Some(r) = path.as_deref().and_then(read_record) {
            records.push(r);
            progress(i + 1, episodes);
            continue;
        }
        let wall: f64;
        let rec_dir: Option<(PathBuf, String)> = out.filter(|_| i < record).map(|o| {
            (
                o.join("recordings"),
                format!("{policy_name}-{scenario_name}-{s:06}"),
            )
        });
        if let Some((dir, _)) = &rec_dir {
            std::fs::create_dir_all(dir).map_err(|e| gazenav_data::DataError::io(dir, e))?;
        }
        let (ep, expert): (episode::Episode, Option<Vec<V2>>) = match (scenario, &mut *driver) {
            (DriveScenario::Street(spec), Driver::Expert) => {
                let t0 = std::time::Instant::now();
                let (ep, reference) = match &rec_dir {
                    Some((dir, id)) => {
                        street::run_expert_recorded(spec, s, street::RecordTo { dataset: dir, id })
                            .map_err(DriveError::Invalid)?
                    }
                    None => street::run_expert(spec, s),
                };
                wall = t0.elapsed().as_secs_f64();
                if let Some(o) = out {
                    save(&reference_path(o, &scenario_name, s), &reference)?;
                }
                (ep, Some(reference.path))
            }
            (DriveScenario::Street(spec), Driver::Policy(p)) => {
                let reference = reference(spec, s, out, &scenario_name)?;
                let t0 = std::time::Instant::now();
                let to = rec_dir
                    .as_ref()
                    .map(|(dir, id)| street::RecordTo { dataset: dir, id });
                let ep = street::run_policy(spec, s, p.as_mut(), &reference, to).map_err(|m| {
                    DriveError::Policy {
                        policy: policy_name.clone(),
                        seed: s,
                        message: m,
                    }
                })?;
                wall = t0.elapsed().as_secs_f64();
                (ep, Some(reference.path))
            }
            (DriveScenario::Circle(spec), Driver::Policy(p)) => {
                let t0 = std::time::Instant::now();
                let ep = circle::run_circle(spec, s, p.as_mut());
                wall = t0.elapsed().as_secs_f64();
                let reference = circle::episode_reference(spec, &ep);
                (ep, Some(reference))
            }
            (DriveScenario::Circle(_), Driver::Expert) => unreachable!("refused above"),
        };
        let metrics = evaluate(&ep, expert.as_deref());
        let record = EpisodeRecord {
            metrics,
            log: log::episode_log(&ep, &policy_name, &scenario_name, expert.as_deref()),
            wall_s: wall,
        };
        // Serialised once: written, and parsed back for the summary, which is so made from the
        // records as a resumed run reads them (serde_json's float parsing is not always exact to
        // the last bit), so a resumed run's summary equals an uninterrupted one's.
        let json = serde_json::to_vec(&record).expect("serialisable");
        if let Some(p) = &path {
            write_bytes(p, &json)?;
        }
        let record: EpisodeRecord =
            serde_json::from_slice(&json).expect("a record just serialised parses");
        records.push(record);
        progress(i + 1, episodes);
    }
    // Episodes per second over every episode with a measured wall time (resumed ones too).
    let timed: Vec<f64> = records
        .iter()
        .map(|r| r.wall_s)
        .filter(|&w| w > 0.0)
        .collect();
    let rate = (!timed.is_empty()).then(|| timed.len() as f64 / timed.iter().sum::<f64>());
    let m: Vec<EpisodeMetrics> = records.iter().map(|r| r.metrics).collect();
    Ok((
        summary::summarise(&policy_name, &scenario_name, &m, rate),
        records,
    ))
}
