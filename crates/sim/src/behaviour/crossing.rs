//! Crossing: walk across a perpendicular flow at ≈ 1.0 m/s, passing behind moving pedestrians.
//!
//! When a pedestrian whose path could cut the walker's is *perceived* (fixated, then processed
//! after the reaction latency), it becomes the next one to pass behind: the walker slows and aims
//! at a point behind it — which turns it opposite to that pedestrian's lateral motion, as
//! GazeNav's participants did (Fig. 4c). A steering decision is held for about a stride; one
//! seen meanwhile waits its turn and draws the eye again (the walker checks the one it is about
//! to act on), while the one being passed no longer does. Once the pedestrian has crossed the
//! walker's line, the walker turns back towards the far side. At a building front it turns round
//! and crosses again; which way it turns (left or right about) is a **latent choice** the scene
//! leaves open. About 1.3 s before it gets there the walker decides, fixates the pavement on the
//! side it will turn to, and starts the turn a lead of ≈ 1 s after that fixation (Grasso et al.
//! 1998; [`crate::intent`]).

use super::percept::Percepts;
use super::steer::turn_towards;
use crate::ego::{Command, Controller, Interest, Observation, Role};
use crate::geom::{wrap_angle, V2};
use crate::intent::{Intent, IntentKind, IntentModel, IntentParams, IntentState, LookRequest};
use rand::SeedableRng;

/// Settings of the crossing behaviour.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CrossingParams {
    /// Crossing speed, m/s.
    pub speed: f64,
    /// Speed factor while passing behind someone.
    pub yield_factor: f64,
    /// Clearance behind a crossing pedestrian, metres.
    pub clearance_m: f64,
    /// Largest veer from the crossing direction, degrees.
    pub max_veer_deg: f64,
    /// Fastest turn when reacting, °/s.
    pub react_rate_deg_s: f64,
    /// Turn rate when heading back to the crossing direction, °/s.
    pub return_rate_deg_s: f64,
    /// Smallest veer when passing behind someone, degrees.
    pub min_veer_deg: f64,
    /// Largest single veer step when passing behind someone, degrees.
    pub max_step_deg: f64,
    /// How long a steering decision (a veer) is held before the next one or heading back, s.
    pub hold_s: f64,
    /// Reaction latency from fixation to action, s.
    pub latency_s: f64,
    /// Attention weight of the pedestrian the walker will pass behind next (seen, not yet
    /// acted on), against 1–9 for the other crossing pedestrians.
    #[serde(default = "default_pending_weight")]
    pub pending_weight: f64,
}

fn default_pending_weight() -> f64 {
    12.0
}

impl Default for CrossingParams {
    fn default() -> Self {
        CrossingParams {
            speed: 1.16,
            yield_factor: 0.85,
            clearance_m: 1.1,
            max_veer_deg: 60.0,
            react_rate_deg_s: 150.0,
            return_rate_deg_s: 60.0,
            min_veer_deg: 20.0,
            max_step_deg: 35.0,
            hold_s: 0.9,
            latency_s: 0.3,
            pending_weight: default_pending_weight(),
        }
    }
}

/// The crossing controller.
pub struct Crossing {
    /// Settings.
    pub params: CrossingParams,
    percepts: Percepts,
    /// +1 crossing towards +y, −1 towards −y.
    goal_sign: f64,
    pending: Option<u32>,
    passing: Option<u32>,
    last_reaction: Option<(f64, u32)>,
    veer: f64,
    committed_until: f64,
    last_t: f64,
    interests: Vec<Interest>,
    intent: IntentModel,
    /// The turn round has been decided for the crossing towards this side.
    turn_decided: Option<f64>,
    /// Direction of the turn round in progress (+1 left), if one is.
    turn_side: Option<f64>,
}

/// Margin from the building front at which the walker turns round, metres.
const TURN_MARGIN_M: f64 = 1.6;
/// How far past the turning line the walker goes at most while its turn waits for the lead
/// (0.65 m from the building front).
const TURN_OVERSHOOT_M: f64 = 0.95;

impl Crossing {
    /// A walker about to cross towards `goal_sign` (±1 along y).
    pub fn new(params: CrossingParams, goal_sign: f64) -> Crossing {
        Crossing {
            percepts: Percepts::new(params.latency_s),
            params,
            goal_sign,
            pending: None,
            passing: None,
            last_reaction: None,
            veer: 0.0,
            committed_until: 0.0,
            last_t: 0.0,
            interests: Vec::new(),
            intent: IntentModel::new(
                IntentParams::default(),
                Default::default(),
                rand_chacha::ChaCha8Rng::seed_from_u64(0),
            ),
            turn_decided: None,
            turn_side: None,
        }
    }

    /// The same walker with a latent-intent model.
    pub fn with_intent(mut self, intent: IntentModel) -> Crossing {
        self.intent = intent;
        self
    }

    /// Decides the turn round ahead, aims the anticipatory look at the pavement on its side,
    /// and returns whether to turn round now.
    fn turn_round(&mut self, obs: &Observation) -> bool {
        let ego = obs.ego;
        let goal = V2::new(0.0, self.goal_sign);
        // Distance left to the turning line.
        let d = obs.scene.half_width - TURN_MARGIN_M - ego.pos.y * self.goal_sign;
        let ip = self.intent.params;
        if self.turn_decided != Some(self.goal_sign)
            && d < self.params.speed * (ip.turn_lead_s + ip.turn_lead_spread_s + 0.6)
        {
            self.intent
                .decide(obs.t, IntentKind::TurnSide, None, ip.turn_left_p);
            self.turn_decided = Some(self.goal_sign);
        }
        let Some(i) = self.intent.current().copied().filter(|i| {
            i.kind == IntentKind::TurnSide && self.turn_decided == Some(self.goal_sign)
        }) else {
            return d < 0.0;
        };
        if self.intent.pending() {
            // The pavement 3 m to that side, a metre short of the building front.
            let q = ego.pos + goal * 1.0 + goal.left() * (3.0 * i.look_side);
            self.intent.set_look_point([q.x, q.y, 0.0]);
        }
        let go = self.intent.update(obs.t, &obs.gaze);
        if go {
            return true;
        }
        if self.intent.pending() && d < -TURN_OVERSHOOT_M {
            // The building front cannot wait for the lead.
            self.intent.force_start(obs.t);
            return true;
        }
        // No anticipatory look came in time: turn at the line, still the chosen way.
        let i = self.intent.current().copied().expect("decided");
        i.state == IntentState::Cancelled && d < 0.0
    }

    /// The latest reaction, (time s, pedestrian passed behind), for analysis.
    pub fn last_reaction(&self) -> Option<(f64, u32)> {
        self.last_reaction
    }

    /// Lateral position of `p` at the time the walker reaches its depth, relative to the
    /// crossing line through the walker (positive: left).
    fn conflict(&self, rel: V2, vel: V2, goal: V2) -> (f64, f64, f64, f64) {
        let along = rel.dot(goal);
        let lat = rel.dot(goal.left());
        let v_lat = vel.dot(goal.left());
        let t_arrive = along.max(0.0) / self.params.speed;
        (along, lat, lat + v_lat * t_arrive, v_lat)
    }
}

/// Whether a pedestrian (ahead `along`, beside `lat`, moving sideways at `v_lat`) is about to cut
/// the walker's path: it moves across, is still coming towards the path (or on it) and will be
/// near it when the walker gets there.
fn threat(along: f64, lat: f64, lat_arrive: f64, v_lat: f64) -> bool {
    let approaching = lat * v_lat < 0.0 || lat.abs() < 1.0;
    let soon = lat.abs() / v_lat.abs().max(1e-6) < 8.0;
    along > 0.3
        && along < 12.0
        && v_lat.abs() > 0.25
        && approaching
        && soon
        && lat_arrive.abs() < 5.0
}

impl Controller for Crossing {
    fn command(&mut self, obs: &Observation) -> Command {
        let p = self.params;
        self.last_t = obs.t;
        let ego = obs.ego;
        self.percepts.update(obs);
        if self.turn_round(obs) {
            self.turn_side = self
                .intent
                .current()
                .filter(|i| i.kind == IntentKind::TurnSide)
                .map(|i| i.choice);
            self.goal_sign = -self.goal_sign;
            self.pending = None;
            self.passing = None;
        }
        let goal = V2::new(0.0, self.goal_sign);
        let heading = ego.heading;
        // Further off than any veer: turning round at a building front.
        let turning = wrap_angle(heading - goal.angle()).abs() > p.max_veer_deg.to_radians() + 0.3;
        // Decisions on what has just been seen: the latest pedestrian looked at whose path cuts
        // the walker's is the next one to pass behind.
        for id in self.percepts.take_fresh() {
            let Some(pc) = self.percepts.get(id) else {
                continue;
            };
            let (along, lat, lat_arrive, v_lat) =
                self.conflict(pc.pos_at(obs.t) - ego.pos, pc.vel, goal);
            if !turning && threat(along, lat, lat_arrive, v_lat) {
                self.pending = Some(id);
            }
        }
        let max = p.max_veer_deg.to_radians();
        // A steering decision is held for about a stride (`hold_s`) before the next one is taken:
        // a pedestrian seen meanwhile waits its turn. So each veer follows one look, and what is
        // fixated decides the next move rather than being overridden by the next glance.
        if obs.t >= self.committed_until {
            if let Some(id) = self.pending.take() {
                match self.percepts.get(id) {
                    Some(pc)
                        if (pc.pos_at(obs.t) - ego.pos).dot(goal) > 0.2
                            && (pc.pos_at(obs.t) - ego.pos).dot(goal.left())
                                * pc.vel.dot(goal.left()).signum()
                                < 1.0 =>
                    {
                        // Aim behind it: at least a minimum veer away from its motion, more if
                        // the point behind it needs more; never turning towards its motion.
                        let now = pc.pos_at(obs.t);
                        let behind = now - pc.vel.unit() * p.clearance_m;
                        let away = -pc.vel.dot(goal.left()).signum();
                        let needed = wrap_angle((behind - ego.pos).angle() - heading) * away;
                        let step =
                            needed.clamp(p.min_veer_deg.to_radians(), p.max_step_deg.to_radians());
                        let dev = wrap_angle(heading - goal.angle()) + away * step;
                        self.veer = dev.clamp(-max, max);
                        self.committed_until = obs.t + p.hold_s;
                        self.last_reaction = Some((obs.t, id));
                        self.passing = Some(id);
                    }
                    _ => {}
                }
            }
        }
        // The veer is kept until the pedestrian being passed behind has crossed the walker's line
        // (by the clearance): turning back earlier would cut across its path.
        if obs.t >= self.committed_until {
            if let Some(pc) = self.passing.and_then(|id| self.percepts.get(id)) {
                let rel = pc.pos_at(obs.t) - ego.pos;
                let v_lat = pc.vel.dot(goal.left());
                if rel.dot(goal) > 0.0 && rel.dot(goal.left()) * v_lat.signum() < p.clearance_m {
                    // Extended one control step at a time (50 Hz) while it is still in the way.
                    self.committed_until = obs.t + 0.02;
                } else {
                    self.passing = None;
                }
            } else {
                self.passing = None;
            }
        }
        let mut speed = p.speed;
        // Past the turning line, waiting for the turn's lead: slow down at the building front.
        if self.intent.pending()
            && self.turn_decided == Some(self.goal_sign)
            && obs.scene.half_width - TURN_MARGIN_M < ego.pos.y * self.goal_sign
        {
            speed *= 0.5;
        }
        let mut target = goal.angle();
        let mut rate = p.return_rate_deg_s;
        if obs.t < self.committed_until {
            target = goal.angle() + self.veer;
            speed *= p.yield_factor;
            rate = p.react_rate_deg_s;
        }
        // Turning round at a building front is a fast, deliberate turn, the chosen way round.
        if turning {
            rate = rate.max(p.react_rate_deg_s);
            if let Some(side) = self.turn_side {
                let rest = wrap_angle(target - heading);
                if rest * side < 0.0 {
                    target = heading + side * 1.0;
                }
            }
        } else {
            self.turn_side = None;
        }
        let heading = turn_towards(heading, target, rate.to_radians(), super::steer::LEAD_S);
        // What the decision depends on: pedestrians ahead whose paths cut the walker's.
        self.interests.clear();
        for v in obs.visible {
            let (along, lat, lat_arrive, v_lat) = self.conflict(v.pos - ego.pos, v.vel, goal);
            if Some(v.id) == self.passing {
                // Decided on: the eye moves on to the next.
                continue;
            }
            if Some(v.id) == self.pending {
                // The next one to pass behind is checked again before acting on it.
                self.interests.push(Interest {
                    ped: v.id,
                    weight: p.pending_weight,
                    role: Role::CrossingThreat,
                });
            } else if threat(along, lat, lat_arrive, v_lat) {
                // The most urgent crossing draws the eye most: weight by the time to reach it.
                let w = 1.0 + 8.0 * (-along / p.speed / 1.5).exp();
                self.interests.push(Interest {
                    ped: v.id,
                    weight: w,
                    role: Role::CrossingThreat,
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

    /// 1 while a veer is committed (passing behind someone).
    fn mode(&self) -> u8 {
        (self.last_t < self.committed_until) as u8
    }
}
