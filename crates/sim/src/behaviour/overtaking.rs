//! Overtaking: walk fast (≈ 1.6 m/s) in a same-direction crowd, passing slower pedestrians.
//!
//! Candidates are noticed in peripheral view; the decision to pass — and on which side — is made
//! when the candidate has been looked at (its percept arrives), using the gap neighbours' states.
//! When only one side has room, that side is taken at once; when both have room, the side is a
//! **latent choice** drawn from the participant's side preference (passing on the left is the
//! mirror of keeping right: Xiao et al. 2019): the walker first fixates the chosen gap and pulls
//! out a lead of 0.8–1.0 s later (Patla & Vickers 2003; [`crate::intent`]). Without a free gap
//! it slows behind the slower pedestrian until one opens.

use super::percept::Percepts;
use super::steer::{lane_heading, turn_towards};
use crate::ego::{Command, Controller, Interest, Observation, PedObs, Role};
use crate::geom::V2;
use crate::intent::{Intent, IntentKind, IntentModel, IntentParams, IntentState, LookRequest};
use rand::SeedableRng;

/// Settings of the overtaking behaviour.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OvertakingParams {
    /// Desired speed, m/s.
    pub speed: f64,
    /// Sideways distance at which a pedestrian is passed, metres.
    pub pass_offset_m: f64,
    /// Pedestrians slower than the desired speed by this much are worth passing, m/s.
    pub slower_by: f64,
    /// Smallest free space needed at the passing point, metres.
    pub min_gap_m: f64,
    /// Reaction latency, s.
    pub latency_s: f64,
    /// Free space needed on both sides for the side to be a free (latent) choice rather than
    /// the one with room, metres.
    #[serde(default = "default_open_gap")]
    pub open_gap_m: f64,
}

fn default_open_gap() -> f64 {
    1.0
}

impl Default for OvertakingParams {
    fn default() -> Self {
        OvertakingParams {
            speed: 1.72,
            pass_offset_m: 0.9,
            slower_by: 0.2,
            min_gap_m: 0.8,
            latency_s: 0.3,
            open_gap_m: default_open_gap(),
        }
    }
}

/// Fastest turn of the overtaking walker (lane changes and keeping), °/s.
pub const TURN_RATE_DEG_S: f64 = 70.0;

/// The overtaking controller.
pub struct Overtaking {
    /// Settings.
    pub params: OvertakingParams,
    percepts: Percepts,
    dir: V2,
    candidate: Option<u32>,
    passing: Option<(u32, f64)>,
    lane_y: Option<f64>,
    last_t: f64,
    interests: Vec<Interest>,
    intent: IntentModel,
    /// Probability of passing on the left when both sides are free.
    left_p: f64,
    /// The candidate a pass is decided on, waiting for its anticipatory look and lead.
    planned: Option<u32>,
}

impl Overtaking {
    /// A walker overtaking along `dir_x` (±1).
    pub fn new(params: OvertakingParams, dir_x: f64) -> Overtaking {
        Overtaking {
            percepts: Percepts::new(params.latency_s),
            params,
            dir: V2::new(dir_x.signum(), 0.0),
            candidate: None,
            passing: None,
            lane_y: None,
            last_t: 0.0,
            interests: Vec::new(),
            intent: IntentModel::new(
                IntentParams::default(),
                Default::default(),
                rand_chacha::ChaCha8Rng::seed_from_u64(0),
            ),
            left_p: 0.7,
            planned: None,
        }
    }

    /// The same walker with a latent-intent model and a participant's preference for the right
    /// (`right_p`; it passes on the left with that probability when both sides are free).
    pub fn with_intent(mut self, intent: IntentModel, right_p: f64) -> Overtaking {
        self.intent = intent;
        self.left_p = right_p;
        self
    }

    /// The passing point beside `target` on `side` (+1 left): where the walker will step.
    fn gap_point(&self, target: V2, side: f64) -> V2 {
        target + self.dir.left() * (side * self.params.pass_offset_m) + self.dir * 0.5
    }

    /// Free space around the passing point beside `target` on `side` (+1 left), over the next second.
    fn free_space(&self, obs: &Observation, target: V2, side: f64) -> (f64, Option<u32>) {
        let g = self.dir;
        let gap = self.gap_point(target, side);
        let wall = obs.scene.half_width - (gap.dot(g.left())).abs() - 0.3;
        let mut best = (wall.max(0.0), None);
        for v in obs.visible {
            let d = (v.pos + v.vel * 1.0 - gap - g * (self.params.speed * 1.0)).norm();
            if d < best.0 && (v.pos - target).norm() > 0.05 {
                best = (d, Some(v.id));
            }
        }
        best
    }
}

impl Controller for Overtaking {
    fn command(&mut self, obs: &Observation) -> Command {
        let p = self.params;
        self.last_t = obs.t;
        let ego = obs.ego;
        let g = self.dir;
        self.percepts.update(obs);
        let local = |q: V2| V2::new((q - ego.pos).dot(g), (q - ego.pos).dot(g.left()));
        let ego_lat = ego.pos.dot(g.left());
        let lane = *self.lane_y.get_or_insert(ego_lat);
        let in_lane = |v: &PedObs| {
            let l = local(v.pos);
            l.x > 1.0
                && l.x < 10.0
                && (v.pos.dot(g.left()) - lane).abs() < 0.9
                && v.vel.dot(g) < p.speed - p.slower_by
        };
        // The slower pedestrian ahead in the lane (peripheral), nearest first.
        self.candidate = obs
            .visible
            .iter()
            .filter(|v| in_lane(v))
            .min_by(|a, b| local(a.pos).x.total_cmp(&local(b.pos).x))
            .map(|v| v.id);
        let fresh = self.percepts.take_fresh();
        // A planned pass is given up when its pedestrian is out of sight or already beside the
        // walker, or the look did not come in time.
        if let Some(c) = self.planned {
            let ahead = obs.ped(c).is_some_and(|v| local(v.pos).x > 0.3);
            if !ahead || !self.intent.pending() {
                self.intent.cancel();
                self.planned = None;
            }
        }
        if let Some(c) = self.candidate {
            if self.passing.is_none() && self.planned.is_none() && fresh.contains(&c) {
                if let Some(pc) = self.percepts.get(c) {
                    let now = pc.pos_at(obs.t);
                    let (l, _) = self.free_space(obs, now, 1.0);
                    let (r, _) = self.free_space(obs, now, -1.0);
                    if l.max(r) > p.min_gap_m {
                        // Room on both sides: the side is the walker's own (latent) choice.
                        let forced =
                            (l.min(r) <= p.open_gap_m).then_some(if l > r { 1.0 } else { -1.0 });
                        let i =
                            self.intent
                                .decide(obs.t, IntentKind::PassSide, forced, self.left_p);
                        if i.state == IntentState::Executing {
                            // No choice to make: pull out at once, as the gap allows.
                            self.passing = Some((c, i.choice));
                            self.lane_y = Some(now.dot(g.left()) + i.choice * p.pass_offset_m);
                        } else {
                            self.planned = Some(c);
                        }
                    }
                }
            }
        }
        if let Some(c) = self.planned {
            let Intent {
                look_side, choice, ..
            } = *self.intent.current().expect("planned");
            if let Some(v) = obs.ped(c) {
                let q = self.gap_point(v.pos, look_side);
                self.intent.set_look_point([q.x, q.y, 0.0]);
            }
            if self.intent.update(obs.t, &obs.gaze) {
                // The lead after the look at the gap has passed: pull out.
                if let Some(pc) = self.percepts.get(c) {
                    self.passing = Some((c, choice));
                    self.lane_y = Some(pc.pos_at(obs.t).dot(g.left()) + choice * p.pass_offset_m);
                }
                self.planned = None;
            }
        }
        if let Some((id, _)) = self.passing {
            let done = match obs.ped(id) {
                Some(v) => local(v.pos).x < -0.8,
                None => true,
            };
            if done {
                self.passing = None;
            }
        }
        // Speed: blocked behind the candidate unless passing it.
        let mut speed = p.speed;
        if self.passing.is_none() {
            if let Some(pc) = self.candidate.and_then(|c| self.percepts.get(c)) {
                let gap = local(pc.pos_at(obs.t)).x;
                speed = (pc.vel.dot(g) + 0.8 * (gap - 1.4)).clamp(0.3, p.speed);
            }
        }
        let hw = obs.scene.half_width - 0.6;
        let lane = self.lane_y.unwrap_or(ego_lat).clamp(-hw, hw);
        self.lane_y = Some(lane);
        let target = lane_heading(g, ego_lat, lane, 2.0, 0.6);
        let heading = turn_towards(
            ego.heading,
            target,
            TURN_RATE_DEG_S.to_radians(),
            super::steer::LEAD_S,
        );
        self.interests.clear();
        let focus = self.passing.map(|x| x.0).or(self.candidate);
        if let Some(id) = focus {
            self.interests.push(Interest {
                ped: id,
                weight: 4.0,
                role: Role::PassTarget,
            });
            if let Some(v) = obs.ped(id) {
                for side in [1.0, -1.0] {
                    if let (_, Some(n)) = self.free_space(obs, v.pos, side) {
                        self.interests.push(Interest {
                            ped: n,
                            weight: 1.5,
                            role: Role::GapNeighbour,
                        });
                    }
                }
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

    /// 1 while passing a slower pedestrian.
    fn mode(&self) -> u8 {
        self.passing.is_some() as u8
    }
}
