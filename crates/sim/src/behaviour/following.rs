//! Following: walk behind a chosen pedestrian at ≈ 1.2 m/s, keeping a comfortable gap, slowing
//! when it slows and swerving from oncoming people in the way.
//!
//! The leader is chosen from what is visible (someone ahead walking the same way at a leisurely
//! pace); its gap and speed are known only from fixations on it (delayed percepts), so the walker
//! adjusts its speed after looking at the leader, and swerves only after looking at an oncoming
//! pedestrian. A pedestrian met nearly head-on leaves both sides open: the side is a **latent
//! choice** drawn from the participant's preference for the right (≈ 70 %, Xiao et al. 2019):
//! the walker first fixates the path on that side and steps aside a lead of 0.8–1.0 s later
//! (Patla & Vickers 2003; [`crate::intent`]), unless the meeting is too close to wait.
//! Otherwise it steps away from the pedestrian at once.

use super::percept::Percepts;
use super::steer::{lane_heading, turn_towards};
use crate::ego::{Command, Controller, Interest, Observation, PedObs, Role};
use crate::geom::V2;
use crate::intent::{Intent, IntentKind, IntentModel, IntentParams, IntentState, LookRequest};
use rand::SeedableRng;

/// Settings of the following behaviour.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FollowingParams {
    /// Preferred walking speed (and the leader speed looked for), m/s.
    pub speed: f64,
    /// Gap kept behind the leader, metres.
    pub gap_m: f64,
    /// Gain from gap error to speed, 1/s.
    pub gap_gain: f64,
    /// Sideways offset of a swerve, metres.
    pub swerve_m: f64,
    /// How long a swerve is held, s.
    pub swerve_s: f64,
    /// Reaction latency, s.
    pub latency_s: f64,
}

impl Default for FollowingParams {
    fn default() -> Self {
        FollowingParams {
            speed: 1.2,
            gap_m: 2.0,
            gap_gain: 0.6,
            swerve_m: 0.9,
            swerve_s: 1.6,
            latency_s: 0.3,
        }
    }
}

/// Fastest turn of the following walker (lane keeping and swerves), °/s.
pub const TURN_RATE_DEG_S: f64 = 60.0;

/// The following controller.
pub struct Following {
    /// Settings.
    pub params: FollowingParams,
    percepts: Percepts,
    dir: V2,
    leader: Option<u32>,
    leader_seen_t: f64,
    lane_y: Option<f64>,
    swerve: Option<(f64, f64)>,
    last_t: f64,
    interests: Vec<Interest>,
    intent: IntentModel,
    /// Probability of stepping to the right when both sides are open.
    right_p: f64,
}

/// A meeting sooner than this cannot wait for an anticipatory look and its lead: the walker
/// steps aside at once, s.
const TOO_CLOSE_S: f64 = 1.6;

impl Following {
    /// A walker following people along `dir_x` (±1 along the street).
    pub fn new(params: FollowingParams, dir_x: f64) -> Following {
        Following {
            percepts: Percepts::new(params.latency_s),
            params,
            dir: V2::new(dir_x.signum(), 0.0),
            leader: None,
            leader_seen_t: 0.0,
            lane_y: None,
            swerve: None,
            last_t: 0.0,
            interests: Vec::new(),
            intent: IntentModel::new(
                IntentParams::default(),
                Default::default(),
                rand_chacha::ChaCha8Rng::seed_from_u64(0),
            ),
            right_p: 0.7,
        }
    }

    /// The same walker with a latent-intent model and a participant's preference for the right.
    pub fn with_intent(mut self, intent: IntentModel, right_p: f64) -> Following {
        self.intent = intent;
        self.right_p = right_p;
        self
    }
}

impl Controller for Following {
    fn command(&mut self, obs: &Observation) -> Command {
        let p = self.params;
        self.last_t = obs.t;
        let ego = obs.ego;
        let g = self.dir;
        self.percepts.update(obs);
        let local = |q: V2| V2::new((q - ego.pos).dot(g), (q - ego.pos).dot(g.left()));
        // Keep or drop the leader.
        if let Some(id) = self.leader {
            match obs.ped(id) {
                Some(v) => {
                    self.leader_seen_t = obs.t;
                    let l = local(v.pos);
                    if l.x < 0.5 || l.x > 15.0 {
                        self.leader = None;
                    }
                }
                None if obs.t - self.leader_seen_t > 1.5 => self.leader = None,
                None => {}
            }
        }
        if self.leader.is_none() {
            let best = obs
                .visible
                .iter()
                .filter(|v| {
                    let l = local(v.pos);
                    let along_v = v.vel.dot(g);
                    l.x > 1.5
                        && l.x < 8.0
                        && l.y.abs() < 2.0
                        && along_v > p.speed - 0.3
                        && along_v < p.speed + 0.3
                })
                // A leisurely pace like one's own matters more than being the nearest.
                .min_by(|a, b| {
                    let cost = |v: &PedObs| {
                        let l = local(v.pos);
                        (v.vel.dot(g) - p.speed).abs() * 4.0 + 0.15 * l.x + 0.3 * l.y.abs()
                    };
                    cost(a).total_cmp(&cost(b))
                });
            if let Some(b) = best {
                self.leader = Some(b.id);
                self.leader_seen_t = obs.t;
            }
        }
        // Oncoming people in the way, once looked at.
        for id in self.percepts.take_fresh() {
            if Some(id) == self.leader {
                continue;
            }
            let Some(pc) = self.percepts.get(id) else {
                continue;
            };
            let l = local(pc.pos_at(obs.t));
            let closing = ego.vel.dot(g) - pc.vel.dot(g);
            if pc.vel.dot(g) < -0.3 && l.x > 1.0 && l.x < 8.0 {
                let t_meet = l.x / closing.max(0.5);
                let lat_meet = l.y + pc.vel.dot(g.left()) * t_meet;
                if lat_meet.abs() < 1.0 && !self.intent.pending() {
                    // Pass on the side away from it; nearly head-on, either side will do and
                    // the walker's preference decides.
                    let away = if lat_meet > 0.0 { -1.0 } else { 1.0 };
                    let forced =
                        (lat_meet.abs() >= self.intent.params.open_meeting_m).then_some(away);
                    let i = self.intent.decide(
                        obs.t,
                        IntentKind::SwerveSide,
                        forced,
                        1.0 - self.right_p,
                    );
                    if i.state == IntentState::Executing || t_meet < TOO_CLOSE_S {
                        // Forced by the scene, or too close to wait: step aside at once.
                        self.intent.force_start(obs.t);
                        self.swerve = Some((i.choice * p.swerve_m, obs.t + p.swerve_s));
                    }
                }
            }
        }
        if self.intent.pending() {
            let Intent {
                look_side, choice, ..
            } = *self.intent.current().expect("pending");
            // The anticipatory look: the path 3 m ahead where the walker will step to.
            let q = ego.pos + g * 3.0 + g.left() * (look_side * p.swerve_m);
            self.intent.set_look_point([q.x, q.y, 0.0]);
            if self.intent.update(obs.t, &obs.gaze) {
                self.swerve = Some((choice * p.swerve_m, obs.t + p.swerve_s));
            }
        }
        let mut speed = p.speed;
        let ego_lat = ego.pos.dot(g.left());
        let mut lane = *self.lane_y.get_or_insert(ego_lat);
        if let Some(pc) = self.leader.and_then(|id| self.percepts.get(id)) {
            let now = pc.pos_at(obs.t);
            let gap = local(now).x;
            speed = (pc.vel.dot(g) + p.gap_gain * (gap - p.gap_m)).clamp(0.0, p.speed + 0.25);
            lane = now.dot(g.left());
            self.lane_y = Some(lane);
        }
        let mut offset = 0.0;
        if let Some((off, until)) = self.swerve {
            if obs.t < until {
                offset = off;
                speed *= 0.85;
            } else {
                self.swerve = None;
            }
        }
        let hw = obs.scene.half_width - 0.6;
        let lat_target = (lane + offset).clamp(-hw, hw);
        let target = lane_heading(g, ego_lat, lat_target, 2.5, 0.6);
        let heading = turn_towards(
            ego.heading,
            target,
            TURN_RATE_DEG_S.to_radians(),
            super::steer::LEAD_S,
        );
        self.interests.clear();
        if let Some(id) = self.leader {
            self.interests.push(Interest {
                ped: id,
                weight: 5.0,
                role: Role::Leader,
            });
        }
        for v in obs.visible {
            let l = local(v.pos);
            if Some(v.id) != self.leader
                && v.vel.dot(g) < -0.3
                && l.x > 1.0
                && l.x < 9.0
                && l.y.abs() < 2.0
            {
                self.interests.push(Interest {
                    ped: v.id,
                    weight: 2.5 * (-l.x / 6.0).exp(),
                    role: Role::Oncoming,
                });
            }
        }
        Command::Velocity(V2::from_angle(heading) * speed)
    }

    fn interests(&self) -> Vec<Interest> {
        self.interests.clone()
    }

    fn look_request(&self) -> Option<LookRequest> {
        self.intent.look_request()
    }

    fn intent(&self) -> Option<Intent> {
        self.intent.current().copied()
    }

    /// 1 while swerving from an oncoming pedestrian.
    fn mode(&self) -> u8 {
        self.swerve.is_some() as u8
    }
}
