//! Environments: datasets whose recordings share fixed scenes, for generalisation studies
//! (gaze-modulated dropout, `shared/designs/gaze-modulated-dropout.md` §3.2).
//!
//! [`crate::preset::plan`] derives every recording's scene from its own seed, so no two
//! recordings share facades and "seen" would not exist. Here an **environment** is a scene name
//! with a fixed scene seed and a fixed lighting seed (sun, tint, haze: [`SimConfig::lighting_seed`]),
//! like a TORCS track; each of its recordings is one trial of one simulated participant, with its
//! own crowd and gaze (its own recording seed). Five environments per scenario: E1–E2 are the
//! training environments, E3–E5 unseen. The split, per recording:
//!
//! * **train**: E1–E2, trials 1 ..= `train_trials`, except
//! * **validation**: the last participant's last training trial in E1 and E2 (only with two or
//!   more participants, so the fit keeps at least one);
//! * **seen test**: E1–E2, the remaining trials;
//! * **unseen test**: E3–E5, every trial.
//!
//! The study's size is 4 participants × 4 trials × 36 s at 200×150 and 15 fps
//! ([`EnvironmentsSpec::study`]); every size is a field, so a tiny version runs in tests.

use crate::config::SimConfig;
use crate::geom::hash01;
use crate::participant::Participant;
use crate::preset::PlannedRecording;
use crate::scene::Scene;
use gazenav_data::Scenario;

/// One environment of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Environment {
    /// Number, 1-based (E1 … E5).
    pub index: usize,
    /// Scene name, valid for [`Scene::by_name`].
    pub scene: &'static str,
    /// Whether its recordings are trained on (E1–E2), or only tested on (unseen).
    pub seen: bool,
}

const fn env(index: usize, scene: &'static str, seen: bool) -> Environment {
    Environment { index, scene, seen }
}

/// Overtaking (the primary scenario): trained on two streets, tested on two wider streets and
/// the plaza (trees and cross traffic: the strong shift).
const OVERTAKING: [Environment; 5] = [
    env(1, "street-10m", true),
    env(2, "street-8m", true),
    env(3, "street-12m", false),
    env(4, "street-14m", false),
    env(5, "plaza", false),
];

/// Crossing: the wide places, where a crossing meets traffic.
const CROSSING: [Environment; 5] = [
    env(1, "street-15m", true),
    env(2, "street-12m", true),
    env(3, "street-14m", false),
    env(4, "street-13m", false),
    env(5, "plaza", false),
];

/// The environments of a scenario: Overtaking and Crossing have five; other scenarios none
/// (Following is nearly pure lane keeping when only steering is learnt).
pub fn environments(scenario: Scenario) -> &'static [Environment] {
    match scenario {
        Scenario::Overtaking => &OVERTAKING,
        Scenario::Crossing => &CROSSING,
        _ => &[],
    }
}

/// The part of the study a recording belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Split {
    /// Fitted on.
    Train,
    /// Held out from the training environments and trials, for grid searches.
    Validation,
    /// Training environments, later trials.
    SeenTest,
    /// Environments never trained on.
    UnseenTest,
}

impl Split {
    /// Name (`train`, `validation`, `seen-test`, `unseen-test`).
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::SeenTest => "seen-test",
            Split::UnseenTest => "unseen-test",
        }
    }
}

/// How to build an environments dataset of one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvironmentsSpec {
    /// The scenario (one with [`environments`]).
    pub scenario: Scenario,
    /// Simulated participants (the same ones in every environment).
    pub participants: usize,
    /// Trials per participant and environment.
    pub trials: usize,
    /// Trials 1 ..= this of the training environments are trained on; the rest are the seen
    /// test.
    pub train_trials: usize,
    /// Length of one recording, s.
    pub seconds: f64,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frame rate, Hz.
    pub fps: f64,
    /// Seed of the whole dataset: scene, lighting and recording seeds derive from it.
    pub seed: u64,
}

impl EnvironmentsSpec {
    /// The study's size: 4 participants × 4 trials (2 trained on) × 36 s at 200×150 and 15 fps,
    /// 80 recordings (48 min).
    pub fn study(scenario: Scenario, seed: u64) -> EnvironmentsSpec {
        EnvironmentsSpec {
            scenario,
            participants: 4,
            trials: 4,
            train_trials: 2,
            seconds: 36.0,
            width: 200,
            height: 150,
            fps: 15.0,
            seed,
        }
    }
}

/// One planned recording of an environments dataset.
#[derive(Debug, Clone)]
pub struct EnvRecording {
    /// Its id and configuration (for [`crate::preset::simulate_dataset`]).
    pub planned: PlannedRecording,
    /// Its environment.
    pub env: Environment,
    /// Participant number, 1-based.
    pub participant: usize,
    /// Trial number, 1-based.
    pub trial: usize,
    /// Where it belongs.
    pub split: Split,
}

/// A 53-bit seed from the dataset seed, a key and a salt.
fn derive(seed: u64, key: i64, salt: u64) -> u64 {
    (hash01(seed, key, salt) * (1u64 << 53) as f64) as u64
}

/// Seeds of environment `env` of a scenario: (scene seed, lighting seed).
fn env_seeds(spec: &EnvironmentsSpec, env: &Environment) -> (u64, u64) {
    let key = scenario_key(spec.scenario) * 100 + env.index as i64;
    (derive(spec.seed, key, 91), derive(spec.seed, key, 92))
}

fn scenario_key(s: Scenario) -> i64 {
    Scenario::GAZENAV
        .iter()
        .position(|&x| x == s)
        .map_or(9, |i| i as i64 + 1)
}

/// The split of trial `trial` of participant `participant` (both 1-based) in `env`.
pub fn split_of(
    spec: &EnvironmentsSpec,
    env: &Environment,
    participant: usize,
    trial: usize,
) -> Split {
    if !env.seen {
        Split::UnseenTest
    } else if trial > spec.train_trials {
        Split::SeenTest
    } else if spec.participants >= 2
        && participant == spec.participants
        && trial == spec.train_trials
    {
        Split::Validation
    } else {
        Split::Train
    }
}

/// The recordings of an environments dataset, in order of environment, participant and trial
/// (empty for a scenario without [`environments`]). Ids are
/// `SCENARIO-eK-SCENE-PARTICIPANT-tN`, e.g. `overtaking-e1-street-10m-sim-p01-t1`.
pub fn plan_environments(spec: &EnvironmentsSpec) -> Vec<EnvRecording> {
    let mut out = Vec::new();
    for env in environments(spec.scenario) {
        let (scene_seed, lighting_seed) = env_seeds(spec, env);
        for p in 1..=spec.participants {
            let participant = Participant::generate(p - 1, spec.seed);
            for trial in 1..=spec.trials {
                let key = ((scenario_key(spec.scenario) * 100 + env.index as i64) * 1000
                    + p as i64)
                    * 1000
                    + trial as i64;
                let scene = Scene::by_name(env.scene, scene_seed).expect("known scene");
                let mut config = SimConfig::new(
                    spec.scenario,
                    scene,
                    participant.clone(),
                    spec.seconds,
                    derive(spec.seed, key, 93),
                );
                config.width = spec.width;
                config.height = spec.height;
                config.fps = spec.fps;
                config.lighting_seed = Some(lighting_seed);
                let id = format!(
                    "{}-e{}-{}-{}-t{trial}",
                    spec.scenario.name(),
                    env.index,
                    env.scene,
                    participant.id
                );
                out.push(EnvRecording {
                    planned: PlannedRecording { id, config },
                    env: *env,
                    participant: p,
                    trial,
                    split: split_of(spec, env, p, trial),
                });
            }
        }
    }
    out
}

/// The planned recordings alone, for [`crate::preset::simulate_dataset`].
pub fn planned(recs: &[EnvRecording]) -> Vec<PlannedRecording> {
    recs.iter().map(|r| r.planned.clone()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{BTreeMap, BTreeSet};

    #[test]
    fn environment_scenes_are_valid_and_as_designed() {
        for s in [Scenario::Overtaking, Scenario::Crossing] {
            let envs = environments(s);
            assert_eq!(envs.len(), 5);
            for (i, e) in envs.iter().enumerate() {
                assert_eq!(e.index, i + 1);
                assert!(Scene::by_name(e.scene, 1).is_some(), "{}", e.scene);
                assert_eq!(e.seen, i < 2);
            }
        }
        let names = |s| environments(s).iter().map(|e| e.scene).collect::<Vec<_>>();
        assert_eq!(
            names(Scenario::Overtaking),
            [
                "street-10m",
                "street-8m",
                "street-12m",
                "street-14m",
                "plaza"
            ]
        );
        assert_eq!(
            names(Scenario::Crossing),
            [
                "street-15m",
                "street-12m",
                "street-14m",
                "street-13m",
                "plaza"
            ]
        );
        assert!(environments(Scenario::Following).is_empty());
    }

    #[test]
    fn study_plan_has_the_designed_split() {
        let plan = plan_environments(&EnvironmentsSpec::study(Scenario::Overtaking, 5));
        assert_eq!(plan.len(), 80);
        let mut n: BTreeMap<Split, usize> = BTreeMap::new();
        for r in &plan {
            *n.entry(r.split).or_default() += 1;
        }
        assert_eq!(n[&Split::Train], 14);
        assert_eq!(n[&Split::Validation], 2);
        assert_eq!(n[&Split::SeenTest], 16);
        assert_eq!(n[&Split::UnseenTest], 48);
        for r in plan.iter().filter(|r| r.split == Split::Validation) {
            assert_eq!((r.participant, r.trial), (4, 2));
            assert!(r.env.seen);
        }
        for r in &plan {
            let c = &r.planned.config;
            assert_eq!(
                (c.width, c.height, c.fps, c.duration_s),
                (200, 150, 15.0, 36.0)
            );
            assert_eq!(c.scene.name, r.env.scene);
            assert_eq!(r.split == Split::SeenTest, r.env.seen && r.trial > 2);
        }
        let ids: BTreeSet<_> = plan.iter().map(|r| r.planned.id.clone()).collect();
        assert_eq!(ids.len(), 80);
        assert!(ids.contains("overtaking-e1-street-10m-sim-p01-t1"));
    }

    #[test]
    fn an_environment_fixes_scene_and_lighting_and_trials_differ() {
        let spec = EnvironmentsSpec {
            participants: 2,
            trials: 3,
            ..EnvironmentsSpec::study(Scenario::Crossing, 9)
        };
        let plan = plan_environments(&spec);
        let mut by_env: BTreeMap<usize, Vec<&SimConfig>> = BTreeMap::new();
        for r in &plan {
            by_env
                .entry(r.env.index)
                .or_default()
                .push(&r.planned.config);
        }
        let mut scene_seeds = BTreeSet::new();
        for cfgs in by_env.values() {
            assert!(cfgs.iter().all(|c| c.scene == cfgs[0].scene));
            assert!(cfgs
                .iter()
                .all(|c| c.lighting_seed == cfgs[0].lighting_seed));
            assert!(cfgs[0].lighting_seed.is_some());
            scene_seeds.insert(cfgs[0].scene.seed);
        }
        assert_eq!(scene_seeds.len(), 5, "environments differ");
        let seeds: BTreeSet<u64> = plan.iter().map(|r| r.planned.config.seed).collect();
        assert_eq!(seeds.len(), plan.len(), "every recording has its own seed");
        // The same participants in every environment.
        let p: BTreeSet<_> = plan
            .iter()
            .map(|r| r.planned.config.participant.id.clone())
            .collect();
        assert_eq!(p.len(), 2);
        // Another dataset seed moves every seed.
        let other = plan_environments(&EnvironmentsSpec { seed: 10, ..spec });
        assert_ne!(
            other[0].planned.config.scene.seed,
            plan[0].planned.config.scene.seed
        );
        assert_ne!(other[0].planned.config.seed, plan[0].planned.config.seed);
    }

    #[test]
    fn one_participant_has_no_validation_set() {
        let spec = EnvironmentsSpec {
            participants: 1,
            trials: 2,
            train_trials: 1,
            ..EnvironmentsSpec::study(Scenario::Overtaking, 1)
        };
        let plan = plan_environments(&spec);
        assert_eq!(plan.len(), 10);
        assert!(plan.iter().all(|r| r.split != Split::Validation));
        assert_eq!(plan.iter().filter(|r| r.split == Split::Train).count(), 2);
    }
}
