//! Datasets: several recordings per scenario over several scenes and participants, one
//! recording per (scenario, scene, participant) chunk so that a split by recording is possible.

use crate::config::SimConfig;
use crate::geom::hash01;
use crate::intent::GazeWorld;
use crate::participant::Participant;
use crate::record::simulate_recording;
use crate::scene::Scene;
use gazenav_data::Scenario;
use std::path::{Path, PathBuf};

/// One planned recording.
#[derive(Debug, Clone)]
pub struct PlannedRecording {
    /// Recording id (folder name).
    pub id: String,
    /// Its configuration.
    pub config: SimConfig,
}

/// How to build a dataset.
#[derive(Debug, Clone)]
pub struct DatasetSpec {
    /// Scenarios to simulate.
    pub scenarios: Vec<Scenario>,
    /// Simulated minutes per scenario.
    pub minutes_per_scenario: f64,
    /// Length of one recording, s (the last one of a scenario may be shorter).
    pub chunk_s: f64,
    /// Number of simulated participants (cycled over the recordings).
    pub participants: usize,
    /// Frame width of every recording, pixels.
    pub width: u32,
    /// Frame height of every recording, pixels.
    pub height: u32,
    /// Seed of the whole dataset; each recording's seed is derived from it.
    pub seed: u64,
}

/// Scenes used for each scenario, cycled over its recordings: streets 6–15 m wide and the plaza.
/// Crossing uses the wide places, where a crossing takes long enough to meet traffic.
pub fn scenes_for(s: Scenario) -> &'static [&'static str] {
    match s {
        Scenario::Crossing => &["street-15m", "plaza", "street-12m"],
        Scenario::Overtaking => &["street-10m", "street-12m", "street-8m", "plaza"],
        _ => &[
            "street-10m",
            "street-8m",
            "plaza",
            "street-12m",
            "street-6m",
        ],
    }
}

/// The recordings of a dataset, in a fixed order.
pub fn plan(spec: &DatasetSpec) -> Vec<PlannedRecording> {
    let mut out = Vec::new();
    for (si, &scenario) in spec.scenarios.iter().enumerate() {
        let total = spec.minutes_per_scenario * 60.0;
        let n = (total / spec.chunk_s).ceil().max(1.0) as usize;
        let scenes = scenes_for(scenario);
        for k in 0..n {
            let dur = (total - k as f64 * spec.chunk_s).min(spec.chunk_s);
            if dur < 1.0 {
                break;
            }
            let seed = (hash01(spec.seed, (si * 1000 + k) as i64, 77) * (1u64 << 53) as f64) as u64;
            let scene_name = scenes[k % scenes.len()];
            let scene = Scene::by_name(scene_name, seed ^ 0xABCD).expect("known scene");
            let participant = Participant::generate((k + si) % spec.participants.max(1), spec.seed);
            let mut config = SimConfig::new(scenario, scene, participant, dur, seed);
            config.width = spec.width;
            config.height = spec.height;
            let id = format!(
                "{}-{}-{}-{:02}",
                scenario.name(),
                scene_name,
                config.participant.id,
                k + 1
            );
            out.push(PlannedRecording { id, config });
        }
    }
    out
}

/// The recordings of a dataset in gaze world `world`: the same plan as [`plan`] (same seeds,
/// scenes, participants), every configuration set to `world`. With the same spec, the default
/// and the control world differ only where the anticipatory fixations look.
pub fn plan_in(spec: &DatasetSpec, world: GazeWorld) -> Vec<PlannedRecording> {
    let mut p = plan(spec);
    for r in &mut p {
        r.config.gaze_world = world;
    }
    p
}

/// Simulates every planned recording into `out`. `progress(done_s, total_s)` reports simulated
/// seconds.
pub fn simulate_dataset(
    out: &Path,
    plan: &[PlannedRecording],
    progress: &mut dyn FnMut(f64, f64),
) -> crate::Result<Vec<PathBuf>> {
    let total: f64 = plan.iter().map(|p| p.config.duration_s).sum();
    let mut done = 0.0;
    let mut dirs = Vec::new();
    for p in plan {
        if let Some(dir) = already_simulated(out, p) {
            done += p.config.duration_s;
            progress(done, total);
            dirs.push(dir);
            continue;
        }
        dirs.push(simulate_recording(out, &p.id, &p.config, &mut |dt| {
            done += dt;
            progress(done, total);
        })?);
    }
    Ok(dirs)
}

/// The folder of `p` when `out` already holds it, simulated from the same configuration by the
/// same simulator version (its `meta.json` `source` equal to what this run would write): a
/// killed `simulate` then resumes where it stopped, and since the simulator is deterministic the
/// result is the same recording it would write again. A recording's folder only appears once
/// complete (`RecordingWriter::finish`), so an existing one is whole.
fn already_simulated(out: &Path, p: &PlannedRecording) -> Option<PathBuf> {
    let dir = out.join(&p.id);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("meta.json")).ok()?).ok()?;
    // Compared as parsed values: serde_json's float parsing is not an exact round trip, so the
    // stored text, parsed and written again, can differ in the last digit from a fresh
    // serialisation; the fresh text parsed the same way gives the same value as the stored one.
    let fresh = serde_json::to_string(&crate::record::source_json(&p.config)).ok()?;
    let fresh: serde_json::Value = serde_json::from_str(&fresh).ok()?;
    (meta["source"] == fresh).then_some(dir)
}

/// The named default preset: 3 minutes per scenario in 36 s recordings (5 per scenario, 15 in
/// all), over 3–5 scenes and 4 participants, at 160×120 and 30 Hz.
pub fn default_spec(seed: u64) -> DatasetSpec {
    DatasetSpec {
        scenarios: Scenario::GAZENAV.to_vec(),
        minutes_per_scenario: 3.0,
        chunk_s: 36.0,
        participants: 4,
        width: 160,
        height: 120,
        seed,
    }
}

/// Generates the default dataset (see [`default_spec`]) into `out_dir`; `progress(done_s,
/// total_s)` reports simulated seconds. Returns the recording folders.
pub fn preset_default(
    out_dir: &Path,
    seed: u64,
    progress: &mut dyn FnMut(f64, f64),
) -> crate::Result<Vec<PathBuf>> {
    simulate_dataset(out_dir, &plan(&default_spec(seed)), progress)
}

/// Generates the default dataset (see [`default_spec`]) in gaze world `world` into `out_dir`.
pub fn preset_default_in(
    out_dir: &Path,
    seed: u64,
    world: GazeWorld,
    progress: &mut dyn FnMut(f64, f64),
) -> crate::Result<Vec<PathBuf>> {
    simulate_dataset(out_dir, &plan_in(&default_spec(seed), world), progress)
}

/// Preset by name (only `default` so far).
pub fn preset_spec(name: &str, seed: u64) -> Option<DatasetSpec> {
    (name == "default").then(|| default_spec(seed))
}
