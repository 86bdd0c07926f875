//! The complete configuration of one simulated recording. It is written verbatim into
//! `meta.json` (`source.config`), so a recording can be regenerated from its metadata.

use crate::behaviour::crossing::CrossingParams;
use crate::behaviour::following::FollowingParams;
use crate::behaviour::overtaking::OvertakingParams;
use crate::crowd::{CrowdConfig, CrowdModel, Flow};
use crate::ego::EgoParams;
use crate::gaze::GazeParams;
use crate::head::HeadParams;
use crate::intent::{GazeWorld, IntentParams};
use crate::participant::Participant;
use crate::scene::{Scene, SceneKind};
use crate::sfm::SfmParams;
use gazenav_data::Scenario;
use serde::{Deserialize, Serialize};

/// Settings of the scripted behaviour of the recording's scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "behaviour", rename_all = "lowercase")]
pub enum BehaviourParams {
    /// Following a leader.
    Following(FollowingParams),
    /// Overtaking slower pedestrians.
    Overtaking(OvertakingParams),
    /// Crossing a perpendicular flow.
    Crossing(CrossingParams),
}

/// Everything that determines one recording (together with the seed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// The GazeNav scenario the ego-walker acts out.
    pub scenario: Scenario,
    /// The place: street or plaza, its width, walls and obstacles.
    pub scene: Scene,
    /// The simulated participant.
    pub participant: Participant,
    /// Length, s.
    pub duration_s: f64,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frame rate, Hz (frames fall on the 200 Hz gaze clock's nearest tick).
    pub fps: f64,
    /// Social Force Model integration rate, Hz.
    pub physics_hz: f64,
    /// Controller rate, Hz.
    pub control_hz: f64,
    /// Fewest visible pixels for a pedestrian to be written as an instance (and seen by the ego).
    pub min_instance_px: u32,
    /// Density, flows and motion model of the pedestrians.
    pub crowd: CrowdConfig,
    /// Gaze model.
    pub gaze: GazeParams,
    /// Head and camera.
    pub head: HeadParams,
    /// Ego-walker physics.
    pub ego: EgoParams,
    /// Scripted behaviour.
    pub behaviour: BehaviourParams,
    /// Latent choices and anticipatory gaze (absent in recordings made before them: defaults).
    #[serde(default)]
    pub intent: IntentParams,
    /// Whether the gaze reveals the latent choices (`default`) or not (`control`).
    #[serde(default)]
    pub gaze_world: GazeWorld,
    /// Seed of every random draw of the recording.
    pub seed: u64,
    /// Seed of the lighting (sun, tint, haze) when it is to stay fixed across recordings, as
    /// an environment of `crate::environments` does; None (the default, and every recording
    /// made before the field) draws it from `seed`. Not written when None, so older
    /// configurations and their `meta.json` stay byte for byte the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lighting_seed: Option<u64>,
}

/// Gaze sampling rate, Hz (Neon's).
pub const GAZE_HZ: u32 = 200;

impl SimConfig {
    /// The default configuration of a scenario in a scene for a participant: flows, density and
    /// gaze timing chosen to match GazeNav's Table 1 (speeds 1.2 / 1.6 / 1.0 m/s, ≈ 28 / 24 / 12
    /// pedestrians in view, 1.8 / 1.9 / 2.2 saccades per second).
    pub fn new(
        scenario: Scenario,
        scene: Scene,
        participant: Participant,
        duration_s: f64,
        seed: u64,
    ) -> SimConfig {
        let plaza = scene.kind == SceneKind::Plaza;
        let (flows, density, fixation_mean) = match scenario {
            Scenario::Crossing => (vec![flow(1.0, 0.0, 0.5), flow(-1.0, 0.0, 0.5)], 0.16, 0.40),
            Scenario::Overtaking => (vec![flow(1.0, 0.0, 0.85), flow(-1.0, 0.0, 0.15)], 0.2, 0.47),
            _ => (vec![flow(1.0, 0.0, 0.6), flow(-1.0, 0.0, 0.4)], 0.22, 0.5),
        };
        let mut flows = flows;
        if plaza && scenario != Scenario::Crossing {
            // Campus cross traffic between the buildings.
            for f in &mut flows {
                f.share *= 0.85;
            }
            flows.push(flow(0.0, 1.0, 0.075));
            flows.push(flow(0.0, -1.0, 0.075));
        }
        let density = if plaza { density * 0.6 } else { density };
        let crowd = CrowdConfig {
            density,
            flows,
            speed_mean: 1.34,
            speed_sd: 0.26,
            ahead_m: if scenario == Scenario::Crossing {
                30.0
            } else {
                40.0
            },
            behind_m: if scenario == Scenario::Crossing {
                30.0
            } else {
                12.0
            },
            sfm: SfmParams::default(),
            model: CrowdModel::Sfm,
        };
        // Crossing walkers watch the crossing traffic; followers and overtakers also glance at
        // the crowd around them (GazeNav: 98.6 % vs 88–95 % of fixations on people).
        // The anticipatory fixations of latent choices (`intent`) are looks at the path too,
        // one per choice (≈ 1–3 % of fixations); the free path share is what is left of the
        // scenario's share of looks that are not at people.
        let (crowd_weight, path_share, scan_share) = match scenario {
            Scenario::Crossing => (0.03, 0.0, 0.005),
            Scenario::Overtaking => (0.7, 0.02, 0.02),
            _ => (0.6, 0.02, 0.02),
        };
        let gaze = GazeParams {
            crowd_weight,
            path_share,
            scan_share,
            fixation_mean_s: fixation_mean * participant.fixation_scale,
            blink_rate_hz: participant.blink_rate_hz,
            drift_deg: participant.drift_deg,
            // The crossing walker checks the pedestrian it is about to pass behind again.
            refixation: if scenario == Scenario::Crossing {
                1.0
            } else {
                0.0
            },
            ..GazeParams::default()
        };
        let head = HeadParams {
            height_m: 1.6,
            pitch_deg: participant.pitch_deg,
            gain: participant.head_gain,
            tau: 0.25,
            yaw_tau: 1.0,
            max_turn_deg: 45.0,
            bob_m: 0.022,
            sway_deg: 1.0,
        };
        let lat = participant.reaction_latency_s;
        let s = participant.speed_factor;
        let behaviour = match scenario {
            Scenario::Crossing => BehaviourParams::Crossing(CrossingParams {
                latency_s: lat,
                speed: CrossingParams::default().speed * s,
                ..Default::default()
            }),
            Scenario::Overtaking => BehaviourParams::Overtaking(OvertakingParams {
                latency_s: lat,
                speed: OvertakingParams::default().speed * s,
                ..Default::default()
            }),
            _ => BehaviourParams::Following(FollowingParams {
                latency_s: lat,
                speed: FollowingParams::default().speed * s,
                gap_m: participant.follow_gap_m,
                ..Default::default()
            }),
        };
        SimConfig {
            scenario,
            scene,
            participant,
            duration_s,
            width: 160,
            height: 120,
            fps: 30.0,
            physics_hz: 100.0,
            control_hz: 50.0,
            min_instance_px: 6,
            crowd,
            gaze,
            head,
            // An attentive walker steers faster than the crowd's τ = 0.5 s.
            // In Crossing the walker's own pass-behind rule is its way of avoiding people; the
            // social force would push it to pass in front of them instead.
            ego: EgoParams {
                tau: 0.3,
                social_weight: if scenario == Scenario::Crossing {
                    0.0
                } else {
                    0.35
                },
                ..EgoParams::default()
            },
            behaviour,
            intent: IntentParams::default(),
            gaze_world: GazeWorld::Default,
            seed,
            lighting_seed: None,
        }
    }
}

fn flow(x: f64, y: f64, share: f64) -> Flow {
    Flow { dir: [x, y], share }
}
