//! Steering-only closed loop (gaze-modulated dropout, Table III; issue 17 item 7).
//!
//! The paper's network steers a car at constant speed while the human chooses follow or
//! overtake and, after an infraction, brings the car back to the middle of the lane. Here a
//! [`SteeringPolicy`] steers the ego-walker: the scripted walker of the scenario runs **in
//! shadow** ([`PolicyController`]) — it sees the world as usual and decides the speed and the
//! manoeuvre (its mode, the branch switch) — and its heading command is replaced by the
//! policy's, `cmd_heading = heading + clamp(s, −1, 1)·θ_max` (the inverse of
//! [`gazenav_sim::labels::steering_label`]). The policy is queried once per rendered frame
//! (15 Hz in the study) and its `s` is held until the next frame; the world asks the controller
//! at its own control rate (50 Hz), each time from the heading at that moment.
//!
//! Rules (docs/drive.md, "Steering-only closed loop"):
//! - **Infractions**, checked after every physics step: ego body contact with a pedestrian
//!   (centre distance < both radii), an obstacle (< ego radius + obstacle radius) or a building
//!   front (< ego radius + 0.05 m); on a street, the walking direction more than 90° from the
//!   route direction for more than 1 s (leaving the walkway direction). One contact is one
//!   infraction: it is counted when it occurs at least [`DEBOUNCE_S`] after the last
//!   intervention, and every counted infraction is followed at once by an intervention, which
//!   ends the contact.
//! - **Intervention**: the walker is put back on its route — the line of its start lane along
//!   the street (the lane middle), or the crossing line — at the spot nearest its own progress
//!   along the route (0.25 m steps, up to 15 m either way) that is at least
//!   [`CLEARANCE_M`] (body gap) from every pedestrian, obstacle and building front, heading along
//!   the route (a crossing: towards the far side) at the shadow's speed.
//! - **Distance** is the ego's path length (Σ|Δp| per physics step; interventions' jumps not
//!   counted); distance per infraction = total distance / max(1, total infractions) over a
//!   setting, with a bootstrap interval over episodes ([`summarise_loop`]).
//! - **Forces**: [`loop_config`] turns the ego's social and wall repulsion off (only contact
//!   forces push it), so that the policy, not the simulator, keeps it off people and walls.
//! - **Overtaking** (the Overtaking scenario): an attempt starts when the shadow starts a pass
//!   (its mode switches to 1; the target is its pass target, a slower same-direction pedestrian
//!   ahead in its lane, by the controller's own `in_lane` rule). It succeeds when the ego is
//!   [`PASS_AHEAD_M`] ahead of the target along the route (the controller's done rule, from
//!   true positions) with no infraction since the start; it fails at an infraction, after
//!   [`ATTEMPT_TIMEOUT_S`], or when the target leaves the simulated window. Attempts still open
//!   when the episode ends are not counted (reported as `open_attempts`).

use crate::summary::Stat;
use crate::DriveError;
use gazenav_data::Scenario;
use gazenav_sim::config::GAZE_HZ;
use gazenav_sim::ego::{command_velocity, Command, Controller, Interest, Observation, Role};
use gazenav_sim::environments::{environments, plan_environments, EnvironmentsSpec};
use gazenav_sim::geom::{wrap_angle, V2};
use gazenav_sim::intent::{Intent, LookRequest};
use gazenav_sim::labels::steer_scale_rad;
use gazenav_sim::world::scripted_controller;
use gazenav_sim::{SimConfig, World};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// First row of the study's crop of the 200×150 frame.
pub const CROP_ROW0: u32 = 45;
/// Rows of the study's crop (66×200, PilotNet's input).
pub const CROP_ROWS: u32 = 66;
/// A new infraction counts only this long after the last intervention, s.
pub const DEBOUNCE_S: f64 = 1.0;
/// Smallest body gap of an intervention spot to pedestrians, obstacles and walls, m.
pub const CLEARANCE_M: f64 = 0.6;
/// Largest deviation of the walking direction from the route's before it may count, rad (90°).
pub const HEADING_LIMIT_RAD: f64 = std::f64::consts::FRAC_PI_2;
/// How long the walking direction must stay beyond [`HEADING_LIMIT_RAD`] to count, s.
pub const HEADING_HOLD_S: f64 = 1.0;
/// How far ahead of its target (along the route) the ego must get for a pass to succeed, m.
pub const PASS_AHEAD_M: f64 = 0.8;
/// A pass not finished this long after its start fails, s.
pub const ATTEMPT_TIMEOUT_S: f64 = 20.0;
/// Gap to a building front below which the ego touches it, m.
pub const WALL_CONTACT_M: f64 = 0.05;

/// The crop the study's policies see: rows [`CROP_ROW0`] .. + [`CROP_ROWS`] of `image`, full
/// width, RGB bytes row by row.
///
/// # Panics
/// If the image has fewer than `CROP_ROW0 + CROP_ROWS` rows.
pub fn study_crop(image: &image::RgbImage) -> Vec<u8> {
    let w = image.width() as usize * 3;
    let (r0, r1) = (CROP_ROW0 as usize, (CROP_ROW0 + CROP_ROWS) as usize);
    assert!(
        image.height() as usize >= r1,
        "the frame is too short to crop"
    );
    image.as_raw()[r0 * w..r1 * w].to_vec()
}

/// What a steering policy gets at one frame.
#[derive(Debug, Clone, Copy)]
pub struct SteerInput<'a> {
    /// The rendered RGB frame (200×150 in the study; crop with [`study_crop`]).
    pub image: &'a image::RgbImage,
    /// Frame index in the episode (0, 1, …).
    pub index: u64,
    /// Time of the frame since the episode's start, ns.
    pub t_ns: i64,
    /// The shadow expert's mode after its latest command (the branch switch: 1 while passing).
    pub mode: u8,
    /// The shadow expert's own steering label at its latest command (for the references:
    /// [`ExpertSteering`]; a learned policy must not use it).
    pub expert_steer: f64,
}

/// Steers the ego from frames: s ∈ [−1, 1], `cmd_heading = heading + s·θ_max`.
pub trait SteeringPolicy {
    /// Name in tables (`expert`, `zero`, `no-gaze`, …).
    fn name(&self) -> String;
    /// Steering for this frame (values outside [−1, 1] are clamped by the controller).
    ///
    /// # Errors
    /// If the policy cannot process the frame (a model error), with its message.
    fn steer(&mut self, input: &SteerInput) -> Result<f64, String>;
    /// Forgets the previous episode.
    fn reset(&mut self) {}
}

/// The upper bound: the shadow expert's own steering label, sampled at the frame and held like
/// any policy's (a perfect imitation of the labels `gazenav_sim::labels::frame_labels` gives).
#[derive(Debug, Clone, Copy, Default)]
pub struct ExpertSteering;

impl SteeringPolicy for ExpertSteering {
    fn name(&self) -> String {
        "expert".into()
    }
    fn steer(&mut self, input: &SteerInput) -> Result<f64, String> {
        Ok(input.expert_steer)
    }
}

/// The lower bound: always straight ahead (s ≡ 0).
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroSteering;

impl SteeringPolicy for ZeroSteering {
    fn name(&self) -> String {
        "zero".into()
    }
    fn steer(&mut self, _input: &SteerInput) -> Result<f64, String> {
        Ok(0.0)
    }
}

/// State shared between a [`PolicyController`] (inside the world) and the loop that feeds it.
#[derive(Debug, Clone, Default)]
pub struct SteerState {
    /// The policy's held steering, in [−1, 1].
    pub steer: f64,
    /// The shadow's steering label at its latest command.
    pub shadow_steer: f64,
    /// The shadow's commanded speed at its latest command, m/s.
    pub shadow_speed: f64,
    /// The shadow's mode after its latest command.
    pub mode: u8,
    /// Passes the shadow started since the loop last took them: (time s, target id).
    pub pass_starts: Vec<(f64, u32)>,
    /// Steer with the shadow's own label at every control step instead of the held steering
    /// (the scripted walker itself, at its control rate: a reference for the sample-and-hold).
    pub live: bool,
}

/// A handle on a [`PolicyController`]'s [`SteerState`].
pub type SteerHandle = Rc<RefCell<SteerState>>;

/// The scripted walker in shadow, its heading command replaced by the policy's held steering.
pub struct PolicyController {
    shadow: Box<dyn Controller>,
    theta_max: f64,
    state: SteerHandle,
}

impl PolicyController {
    /// The controller over `shadow`, whose θ_max is `theta_max_rad`, and its handle.
    pub fn new(shadow: Box<dyn Controller>, theta_max_rad: f64) -> (PolicyController, SteerHandle) {
        let state = SteerHandle::default();
        (
            PolicyController {
                shadow,
                theta_max: theta_max_rad,
                state: state.clone(),
            },
            state,
        )
    }

    /// The controller of a configuration: its scenario's scripted walker (walking along +x, or
    /// across) with the behaviour's θ_max.
    pub fn scripted(cfg: &SimConfig) -> (PolicyController, SteerHandle) {
        PolicyController::new(
            scripted_controller(cfg, 1.0),
            steer_scale_rad(&cfg.behaviour),
        )
    }
}

impl Controller for PolicyController {
    fn command(&mut self, obs: &Observation) -> Command {
        let c = self.shadow.command(obs);
        let v = command_velocity(c, &obs.ego);
        let speed = v.norm();
        let label = if speed > 0.0 {
            (wrap_angle(v.angle() - obs.ego.heading) / self.theta_max).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let mode = self.shadow.mode();
        let mut st = self.state.borrow_mut();
        if mode == 1 && st.mode == 0 {
            if let Some(i) = self
                .shadow
                .interests()
                .iter()
                .find(|i| i.role == Role::PassTarget)
            {
                st.pass_starts.push((obs.t, i.ped));
            }
        }
        st.shadow_steer = label;
        st.shadow_speed = speed;
        st.mode = mode;
        let s = if st.live {
            label
        } else if st.steer.is_finite() {
            st.steer.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        Command::Velocity(V2::from_angle(obs.ego.heading + s * self.theta_max) * speed)
    }
    fn interests(&self) -> Vec<Interest> {
        self.shadow.interests()
    }
    fn look_request(&self) -> Option<LookRequest> {
        self.shadow.look_request()
    }
    fn intent(&self) -> Option<Intent> {
        self.shadow.intent()
    }
    fn mode(&self) -> u8 {
        self.shadow.mode()
    }
}

/// The line the walker is brought back to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Route {
    /// A point on the line (the start).
    pub origin: V2,
    /// Unit direction of travel along it.
    pub dir: V2,
    /// Whether this is a crossing (walked both ways, wall to wall).
    pub crossing: bool,
}

impl Route {
    /// The route of an ego that starts at `start`: the crossing line (+y) or its lane along the
    /// street (+x).
    pub fn of(scenario: Scenario, start: V2) -> Route {
        let crossing = scenario == Scenario::Crossing;
        Route {
            origin: start,
            dir: if crossing {
                V2::new(0.0, 1.0)
            } else {
                V2::new(1.0, 0.0)
            },
            crossing,
        }
    }
    /// Progress of `p` along the route, m.
    pub fn progress(&self, p: V2) -> f64 {
        (p - self.origin).dot(self.dir)
    }
    /// The route's point at `progress`.
    pub fn point(&self, progress: f64) -> V2 {
        self.origin + self.dir * progress
    }
    /// The walking direction on the route at `p` (a crossing: towards the farther building
    /// front).
    pub fn heading_at(&self, p: V2) -> f64 {
        if self.crossing && p.y > 0.0 {
            (-self.dir).angle()
        } else {
            self.dir.angle()
        }
    }
}

/// What an infraction was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InfractionKind {
    /// Body contact with a pedestrian.
    Pedestrian,
    /// Contact with an obstacle (lamp post, bollard, tree).
    Obstacle,
    /// Contact with a building front.
    Wall,
    /// Walking more than 90° from the route direction for more than 1 s.
    Heading,
}

impl InfractionKind {
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            InfractionKind::Pedestrian => "pedestrian",
            InfractionKind::Obstacle => "obstacle",
            InfractionKind::Wall => "wall",
            InfractionKind::Heading => "heading",
        }
    }
}

/// One infraction and the intervention after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Infraction {
    /// Time, s.
    pub t_s: f64,
    /// What it was.
    pub kind: InfractionKind,
    /// The pedestrian touched.
    pub ped: Option<u32>,
    /// Pedestrian contacts: the ego's own speed towards the pedestrian, and the pedestrian's
    /// towards the ego, m/s (who walked into whom).
    #[serde(default)]
    pub approach_mps: Option<[f64; 2]>,
    /// The shadow's mode at the time (1: passing).
    #[serde(default)]
    pub mode: u8,
    /// Where the ego was, [x, y] m.
    pub pos: [f64; 2],
    /// Distance walked since the previous infraction (or the start), m.
    pub distance_m: f64,
    /// Where the intervention put the ego, [x, y] m.
    pub reset_to: [f64; 2],
    /// The spot's smallest body gap to pedestrians, obstacles and walls, m.
    pub reset_clearance_m: f64,
}

/// How a pass ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AttemptOutcome {
    /// The ego got ahead of its target without an infraction.
    Success,
    /// An infraction happened during the pass.
    Infraction,
    /// Not finished within [`ATTEMPT_TIMEOUT_S`].
    Timeout,
    /// The target left the simulated window.
    Lost,
}

/// One overtaking attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// The pedestrian passed.
    pub target: u32,
    /// Start, s.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
    /// How it ended.
    pub outcome: AttemptOutcome,
}

/// One closed-loop episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopEpisode {
    /// Policy name.
    pub model: String,
    /// Setting (`no-crowd`, `crowd`).
    pub setting: String,
    /// Episode seed.
    pub seed: u64,
    /// Simulated length, s.
    pub seconds: f64,
    /// Path length, m.
    pub distance_m: f64,
    /// Infractions, in order.
    pub infractions: Vec<Infraction>,
    /// Finished overtaking attempts, in order of end.
    pub attempts: Vec<Attempt>,
    /// Attempts still open at the end (not counted).
    pub open_attempts: usize,
    /// Wall time of the episode, s.
    pub wall_s: f64,
}

impl LoopEpisode {
    /// Distance per infraction, distance / max(1, infractions), m.
    pub fn distance_per_infraction(&self) -> f64 {
        self.distance_m / self.infractions.len().max(1) as f64
    }
    /// Infractions of one kind.
    pub fn count(&self, kind: InfractionKind) -> usize {
        self.infractions.iter().filter(|i| i.kind == kind).count()
    }
    /// Successful attempts.
    pub fn successes(&self) -> usize {
        self.attempts
            .iter()
            .filter(|a| a.outcome == AttemptOutcome::Success)
            .count()
    }
}

/// The smallest body gap of the ego at `p` to the pedestrians, obstacles and building fronts.
pub fn clearance(world: &World, p: V2) -> f64 {
    let r = world.cfg.ego.radius;
    let mut c = world.scene.nearest_wall(p).0 - r;
    for q in &world.crowd.peds {
        c = c.min((q.pos - p).norm() - r - q.radius);
    }
    for o in world.scene.obstacles_in(p.x - 3.0, p.x + 3.0) {
        c = c.min((o.pos - p).norm() - r - o.radius);
    }
    c
}

/// The intervention spot for an ego at `from`: the point of `route` nearest to `from`'s progress
/// (0.25 m steps, behind first at equal distance, up to 15 m either way) with a clearance of at
/// least [`CLEARANCE_M`]; failing that, the freest point searched. Returns the spot and its
/// clearance.
pub fn intervention_spot(world: &World, route: &Route, from: V2) -> (V2, f64) {
    let p0 = route.progress(from);
    let mut best = (route.point(p0), f64::NEG_INFINITY);
    for k in 0..=120 {
        let d = 0.25 * f64::from(k / 2 + k % 2);
        let p = if k % 2 == 1 { p0 - d } else { p0 + d };
        let q = route.point(p);
        let c = clearance(world, q);
        if c >= CLEARANCE_M {
            return (q, c);
        }
        if c > best.1 {
            best = (q, c);
        }
    }
    best
}

/// The first contact of the ego now, by kind (pedestrian, obstacle, wall).
fn contact(world: &World) -> Option<(InfractionKind, Option<u32>)> {
    let (p, r) = (world.ego.pos, world.cfg.ego.radius);
    if let Some(q) = world
        .crowd
        .peds
        .iter()
        .find(|q| (q.pos - p).norm() < r + q.radius)
    {
        return Some((InfractionKind::Pedestrian, Some(q.id)));
    }
    if world
        .scene
        .obstacles_in(p.x - 2.0, p.x + 2.0)
        .iter()
        .any(|o| (o.pos - p).norm() < r + o.radius)
    {
        return Some((InfractionKind::Obstacle, None));
    }
    if world.scene.nearest_wall(p).0 < r + WALL_CONTACT_M {
        return Some((InfractionKind::Wall, None));
    }
    None
}

/// A world whose ego is steered by a [`SteeringPolicy`] through a [`PolicyController`].
pub struct SteeredWorld {
    /// The world (public: tests script scenes into its crowd before [`SteeredWorld::run`]).
    pub world: World,
    /// The controller's shared state.
    pub handle: SteerHandle,
    /// The route interventions return to.
    pub route: Route,
}

impl SteeredWorld {
    /// The world of `cfg` with the scripted walker in shadow ([`loop_config`] turns the ego's
    /// social and wall repulsion off, so that the policy must keep off people and walls itself).
    pub fn new(cfg: SimConfig) -> SteeredWorld {
        let (controller, handle) = PolicyController::scripted(&cfg);
        let world = World::with_controller(cfg, Box::new(controller));
        let route = Route::of(world.cfg.scenario, world.ego.pos);
        SteeredWorld {
            world,
            handle,
            route,
        }
    }

    /// Turns the ego's start heading by `yaw` rad from the route direction (its speed kept).
    pub fn set_start_yaw(&mut self, yaw: f64) {
        let e = &mut self.world.ego;
        let h = self.route.heading_at(e.pos) + yaw;
        e.vel = V2::from_angle(h) * e.vel.norm();
        e.heading = h;
    }

    fn intervene(&mut self) -> (V2, f64) {
        let (spot, c) = intervention_spot(&self.world, &self.route, self.world.ego.pos);
        let h = self.route.heading_at(spot);
        let speed = self.handle.borrow().shadow_speed;
        let e = &mut self.world.ego;
        e.pos = spot;
        e.heading = h;
        e.vel = V2::from_angle(h) * speed;
        (spot, c)
    }

    /// Runs `seconds` of closed loop with `policy` (model `model`, setting `setting`, seed
    /// `seed` only label the result).
    ///
    /// # Errors
    /// If the policy fails on a frame, or returns a non-finite steering.
    pub fn run(
        mut self,
        policy: &mut dyn SteeringPolicy,
        seconds: f64,
        setting: &str,
        seed: u64,
    ) -> Result<LoopEpisode, String> {
        let t0 = std::time::Instant::now();
        policy.reset();
        let cfg = self.world.cfg.clone();
        let every = (f64::from(GAZE_HZ) / cfg.physics_hz).round().max(1.0) as u64;
        let ticks = (seconds * f64::from(GAZE_HZ)).round() as u64;
        let overtaking = cfg.scenario == Scenario::Overtaking;
        let street = cfg.scenario != Scenario::Crossing;
        let mut next_frame = 0u64;
        let mut last = self.world.ego.pos;
        let mut distance = 0.0;
        let mut since = 0.0;
        let mut last_intervention = f64::NEG_INFINITY;
        let mut off_since: Option<f64> = None;
        let mut infractions = Vec::new();
        let mut open: Vec<(u32, f64)> = Vec::new();
        let mut attempts = Vec::new();
        while self.world.tick() < ticks {
            let physics_now = self.world.tick().is_multiple_of(every);
            self.world.step_gaze();
            if self.world.tick() == self.world.frame_tick(next_frame) {
                let t_ns = self.world.t_ns();
                let (mode, expert_steer) = {
                    let st = self.handle.borrow();
                    (st.mode, st.shadow_steer)
                };
                let frame = self.world.render();
                let s = policy.steer(&SteerInput {
                    image: frame.image,
                    index: next_frame,
                    t_ns,
                    mode,
                    expert_steer,
                })?;
                if !s.is_finite() {
                    return Err(format!("frame {next_frame}: steering {s} is not finite"));
                }
                self.handle.borrow_mut().steer = s.clamp(-1.0, 1.0);
                next_frame += 1;
            }
            if physics_now {
                let t = self.world.t_ns() as f64 * 1e-9;
                let pos = self.world.ego.pos;
                let step = (pos - last).norm();
                distance += step;
                since += step;
                last = pos;
                // Overtaking attempts.
                if overtaking {
                    let starts = std::mem::take(&mut self.handle.borrow_mut().pass_starts);
                    for (ts, id) in starts {
                        if !open.iter().any(|a| a.0 == id) {
                            open.push((id, ts));
                        }
                    }
                    let peds = &self.world.crowd.peds;
                    let route = self.route;
                    open.retain(|&(id, ts)| {
                        let outcome = match peds.binary_search_by_key(&id, |q| q.id) {
                            Err(_) => Some(AttemptOutcome::Lost),
                            Ok(i) if (pos - peds[i].pos).dot(route.dir) > PASS_AHEAD_M => {
                                Some(AttemptOutcome::Success)
                            }
                            Ok(_) if t - ts > ATTEMPT_TIMEOUT_S => Some(AttemptOutcome::Timeout),
                            Ok(_) => None,
                        };
                        if let Some(outcome) = outcome {
                            attempts.push(Attempt {
                                target: id,
                                start_s: ts,
                                end_s: t,
                                outcome,
                            });
                        }
                        outcome.is_none()
                    });
                }
                // Infractions.
                let off = street
                    && wrap_angle(self.world.ego.heading - self.route.dir.angle()).abs()
                        > HEADING_LIMIT_RAD;
                off_since = if off { off_since.or(Some(t)) } else { None };
                let found = contact(&self.world).or_else(|| {
                    off_since
                        .filter(|&t1| t - t1 > HEADING_HOLD_S)
                        .map(|_| (InfractionKind::Heading, None))
                });
                if let Some((kind, ped)) = found.filter(|_| t - last_intervention >= DEBOUNCE_S) {
                    for (id, ts) in open.drain(..) {
                        attempts.push(Attempt {
                            target: id,
                            start_s: ts,
                            end_s: t,
                            outcome: AttemptOutcome::Infraction,
                        });
                    }
                    let approach = ped
                        .and_then(|id| self.world.crowd.peds.iter().find(|q| q.id == id))
                        .map(|q| {
                            let u = (q.pos - pos).unit();
                            [self.world.ego.vel.dot(u), -q.vel.dot(u)]
                        });
                    let (spot, c) = self.intervene();
                    infractions.push(Infraction {
                        t_s: t,
                        kind,
                        ped,
                        approach_mps: approach,
                        mode: self.handle.borrow().mode,
                        pos: [pos.x, pos.y],
                        distance_m: since,
                        reset_to: [spot.x, spot.y],
                        reset_clearance_m: c,
                    });
                    since = 0.0;
                    last = spot;
                    last_intervention = t;
                    off_since = None;
                }
            }
            self.world.advance();
        }
        Ok(LoopEpisode {
            model: policy.name(),
            setting: setting.into(),
            seed,
            seconds,
            distance_m: distance,
            infractions,
            attempts,
            open_attempts: open.len(),
            wall_s: t0.elapsed().as_secs_f64(),
        })
    }
}

/// A closed-loop setting: scenario, environment, crowd and episode length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSpec {
    /// The scenario (one with `gazenav_sim::environments`).
    pub scenario: Scenario,
    /// The environment, 1-based (E3: the unseen street of Overtaking).
    pub env: usize,
    /// With the scenario's crowd (the paper's "w/ cars") or an empty street ("w/o cars").
    pub crowd: bool,
    /// Episode length, s.
    pub seconds: f64,
    /// Seed of the environments dataset (the study's `data_seed`), which fixes the scene.
    pub dataset_seed: u64,
    /// The start heading is drawn uniformly within ± this from the route direction, degrees
    /// (a straight street is kept at s ≡ 0 from an aligned start; the random start of the paper
    /// is its analogue).
    pub start_yaw_deg: f64,
    /// Whether the crowd ignores the ego (CrowdNav's invisible robot): nobody steps aside, so a
    /// pass needs the policy's own steering.
    pub invisible: bool,
}

impl LoopSpec {
    /// Table III's setting: Overtaking in the unseen street E3, ± 10° start yaw, data seed 1.
    pub fn table3(crowd: bool, seconds: f64) -> LoopSpec {
        LoopSpec {
            scenario: Scenario::Overtaking,
            env: 3,
            crowd,
            seconds,
            dataset_seed: 1,
            start_yaw_deg: 10.0,
            invisible: false,
        }
    }
    /// Name of the setting: `no-crowd`, `crowd`, or `crowd-invisible` / `no-crowd-invisible`
    /// with an invisible ego.
    pub fn setting(&self) -> &'static str {
        match (self.crowd, self.invisible) {
            (true, false) => "crowd",
            (false, false) => "no-crowd",
            (true, true) => "crowd-invisible",
            (false, true) => "no-crowd-invisible",
        }
    }
}

fn mix(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15) ^ 0x636C_6F73_6564;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) >> 11
}

/// The simulator configuration of episode `seed`: the environment's scene and lighting (as in
/// the study's recordings, at 200×150 and 15 fps), participant `seed mod 4`, its own crowd and
/// start (a seed derived from `seed`), no crowd without [`LoopSpec::crowd`]. The ego feels no
/// social force and no repulsion from walls and obstacles (`social_weight = 0`,
/// `wall_weight = Some(0)`): only contact forces push it, as the policy must steer itself.
///
/// # Errors
/// If the scenario has no environment `spec.env`.
pub fn loop_config(spec: &LoopSpec, seed: u64) -> Result<SimConfig, DriveError> {
    let n = environments(spec.scenario).len();
    if spec.env == 0 || spec.env > n {
        return Err(DriveError::Invalid(format!(
            "{} has environments 1..={n}, not {}",
            spec.scenario.name(),
            spec.env
        )));
    }
    let plan = plan_environments(&EnvironmentsSpec {
        trials: 1,
        train_trials: 1,
        ..EnvironmentsSpec::study(spec.scenario, spec.dataset_seed)
    });
    let recs: Vec<_> = plan.iter().filter(|r| r.env.index == spec.env).collect();
    let mut cfg = recs[(seed % recs.len() as u64) as usize]
        .planned
        .config
        .clone();
    cfg.duration_s = spec.seconds;
    cfg.seed = mix(seed);
    if !spec.crowd {
        cfg.crowd.density = 0.0;
    }
    cfg.ego.social_weight = 0.0;
    cfg.ego.wall_weight = Some(0.0);
    Ok(cfg)
}

/// Runs one episode of `spec` from `seed` with `policy`.
///
/// # Errors
/// As [`loop_config`] and [`SteeredWorld::run`].
pub fn run_loop_episode(
    spec: &LoopSpec,
    seed: u64,
    policy: &mut dyn SteeringPolicy,
) -> Result<LoopEpisode, DriveError> {
    let cfg = loop_config(spec, seed)?;
    let yaw =
        (2.0 * gazenav_sim::geom::hash01(cfg.seed, 7, 71) - 1.0) * spec.start_yaw_deg.to_radians();
    let mut w = SteeredWorld::new(cfg);
    w.world.set_ego_invisible(spec.invisible);
    w.set_start_yaw(yaw);
    w.run(policy, spec.seconds, spec.setting(), seed)
        .map_err(|message| DriveError::Policy {
            policy: policy.name(),
            seed,
            message,
        })
}

/// Where episode `seed` of `model` in `setting` is written under `out`.
pub fn loop_episode_path(out: &Path, model: &str, setting: &str, seed: u64) -> PathBuf {
    out.join("closed-loop")
        .join(model)
        .join(setting)
        .join(format!("{seed:06}.json"))
}

/// Runs (or resumes) `episodes` episodes of `spec` with `policy` from seed `seed` (episode `i`:
/// `seed + i`), writing each atomically under `out` (if given) and calling `progress(done,
/// total)` after each; an episode whose file exists (with the same length) is read, not rerun.
/// Returns the summary and the episodes in order of seed.
///
/// # Errors
/// As [`run_loop_episode`], or if a file cannot be written.
pub fn run_closed_loop(
    policy: &mut dyn SteeringPolicy,
    spec: &LoopSpec,
    episodes: usize,
    seed: u64,
    out: Option<&Path>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(LoopSummary, Vec<LoopEpisode>), DriveError> {
    let model = policy.name();
    let mut eps = Vec::with_capacity(episodes);
    for i in 0..episodes {
        let s = seed + i as u64;
        let path = out.map(|o| loop_episode_path(o, &model, spec.setting(), s));
        let cached = path
            .as_deref()
            .and_then(|p| std::fs::read(p).ok())
            .and_then(|b| serde_json::from_slice::<LoopEpisode>(&b).ok())
            .filter(|e| e.seconds == spec.seconds);
        let ep = match cached {
            Some(e) => e,
            None => {
                let ep = run_loop_episode(spec, s, policy)?;
                // Parsed back, so a resumed run's summary equals an uninterrupted one's.
                let json = serde_json::to_vec(&ep).expect("serialisable");
                if let Some(p) = &path {
                    crate::write_bytes(p, &json)?;
                }
                serde_json::from_slice(&json).expect("an episode just serialised parses")
            }
        };
        eps.push(ep);
        progress(i + 1, episodes);
    }
    Ok((summarise_loop(&model, spec.setting(), &eps), eps))
}

/// Closed-loop results of one policy in one setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopSummary {
    /// Policy name.
    pub model: String,
    /// Setting (`no-crowd`, `crowd`).
    pub setting: String,
    /// Number of episodes.
    pub episodes: usize,
    /// Simulated time, s (all episodes).
    pub seconds: f64,
    /// Path length, m (all episodes).
    pub distance_m: f64,
    /// Infractions (all episodes).
    pub infractions: usize,
    /// Infractions by kind.
    pub infractions_by_type: BTreeMap<String, usize>,
    /// Distance between infractions: total distance / max(1, total infractions), m.
    pub distance_per_infraction_m: f64,
    /// 95 % bootstrap interval of `distance_per_infraction_m` over episodes (2000 resamples of
    /// the episodes, percentiles 2.5 and 97.5; None under two episodes), m.
    pub distance_per_infraction_ci95: Option<[f64; 2]>,
    /// Per episode distance / max(1, infractions): mean and Student-t 95 % CI over episodes, m
    /// (it cannot tell 0 from 1 infraction in an episode).
    pub episode_distance_per_infraction_m: Stat,
    /// Overtaking attempts (finished ones).
    pub attempts: usize,
    /// Successful attempts.
    pub successes: usize,
    /// Attempts open at the ends of episodes (not counted).
    pub open_attempts: usize,
    /// Attempt outcomes by kind.
    pub attempts_by_outcome: BTreeMap<String, usize>,
    /// successes / attempts (None without attempts).
    pub success_rate: Option<f64>,
    /// Half-width of the normal-approximation 95 % CI of the success rate.
    pub success_rate_ci95: Option<f64>,
    /// Simulated seconds per wall second (None if no episode was timed).
    pub real_time_factor: Option<f64>,
}

/// Resamples drawn by [`bootstrap_ratio_ci`].
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// The 95 % percentile bootstrap interval of total distance / max(1, total infractions) over
/// `episodes` (resampled with replacement, [`BOOTSTRAP_RESAMPLES`] times, from a fixed seed);
/// None under two episodes.
pub fn bootstrap_ratio_ci(episodes: &[LoopEpisode]) -> Option<[f64; 2]> {
    use rand::{Rng, SeedableRng};
    let n = episodes.len();
    if n < 2 {
        return None;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x7AB1E3);
    let mut r: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            let (mut d, mut k) = (0.0, 0usize);
            for _ in 0..n {
                let e = &episodes[rng.random_range(0..n)];
                d += e.distance_m;
                k += e.infractions.len();
            }
            d / k.max(1) as f64
        })
        .collect();
    r.sort_by(f64::total_cmp);
    let q = |p: f64| r[((p * (r.len() - 1) as f64).round() as usize).min(r.len() - 1)];
    Some([q(0.025), q(0.975)])
}

/// The summary of `episodes` of `model` in `setting`.
pub fn summarise_loop(model: &str, setting: &str, episodes: &[LoopEpisode]) -> LoopSummary {
    let mut by_type = BTreeMap::new();
    let mut by_outcome = BTreeMap::new();
    for e in episodes {
        for i in &e.infractions {
            *by_type.entry(i.kind.name().to_string()).or_insert(0) += 1;
        }
        for a in &e.attempts {
            let k = serde_json::to_value(a.outcome).expect("serialisable");
            *by_outcome
                .entry(k.as_str().unwrap_or("?").to_string())
                .or_insert(0) += 1;
        }
    }
    let distance: f64 = episodes.iter().map(|e| e.distance_m).sum();
    let infractions: usize = episodes.iter().map(|e| e.infractions.len()).sum();
    let attempts: usize = episodes.iter().map(|e| e.attempts.len()).sum();
    let successes: usize = episodes.iter().map(LoopEpisode::successes).sum();
    let rate = (attempts > 0).then(|| successes as f64 / attempts as f64);
    let seconds: f64 = episodes.iter().map(|e| e.seconds).sum();
    let wall: f64 = episodes.iter().map(|e| e.wall_s).sum();
    LoopSummary {
        model: model.into(),
        setting: setting.into(),
        episodes: episodes.len(),
        seconds,
        distance_m: distance,
        infractions,
        infractions_by_type: by_type,
        distance_per_infraction_m: distance / infractions.max(1) as f64,
        distance_per_infraction_ci95: bootstrap_ratio_ci(episodes),
        episode_distance_per_infraction_m: Stat::of(
            &episodes
                .iter()
                .map(LoopEpisode::distance_per_infraction)
                .collect::<Vec<_>>(),
        ),
        attempts,
        successes,
        open_attempts: episodes.iter().map(|e| e.open_attempts).sum(),
        attempts_by_outcome: by_outcome,
        success_rate: rate,
        success_rate_ci95: rate
            .filter(|_| attempts > 1)
            .map(|p| 1.96 * (p * (1.0 - p) / attempts as f64).sqrt()),
        real_time_factor: (wall > 0.0).then(|| seconds / wall),
    }
}

/// A row of `results.json`'s `table3`: `model`, `success_rate`, `distance_per_infraction_m`,
/// `episodes`, plus the setting and the detail.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table3Row {
    /// Policy name.
    pub model: String,
    /// Overtaking success rate (None without attempts, e.g. without a crowd).
    pub success_rate: Option<f64>,
    /// Distance between infractions, total distance / max(1, total infractions), m.
    pub distance_per_infraction_m: f64,
    /// Number of episodes.
    pub episodes: usize,
    /// Setting (`no-crowd`, `crowd`).
    pub setting: String,
    /// 95 % bootstrap interval of `distance_per_infraction_m`, m.
    pub distance_per_infraction_ci95: Option<[f64; 2]>,
    /// Mean over episodes of distance / max(1, infractions), m.
    pub episode_distance_per_infraction_m: Option<f64>,
    /// Half-width of its Student-t 95 % CI, m.
    pub episode_distance_per_infraction_ci95: Option<f64>,
    /// Half-width of the normal-approximation 95 % CI of the success rate.
    pub success_rate_ci95: Option<f64>,
    /// Infractions, all episodes.
    pub infractions: usize,
    /// Infractions by kind.
    pub infractions_by_type: BTreeMap<String, usize>,
    /// Overtaking attempts.
    pub attempts: usize,
    /// Successful attempts.
    pub successes: usize,
    /// Distance walked, m.
    pub distance_m: f64,
    /// Simulated time, s.
    pub seconds: f64,
}

impl From<&LoopSummary> for Table3Row {
    fn from(s: &LoopSummary) -> Table3Row {
        Table3Row {
            model: s.model.clone(),
            success_rate: s.success_rate,
            distance_per_infraction_m: s.distance_per_infraction_m,
            episodes: s.episodes,
            setting: s.setting.clone(),
            distance_per_infraction_ci95: s.distance_per_infraction_ci95,
            episode_distance_per_infraction_m: s.episode_distance_per_infraction_m.mean,
            episode_distance_per_infraction_ci95: s.episode_distance_per_infraction_m.ci95,
            success_rate_ci95: s.success_rate_ci95,
            infractions: s.infractions,
            infractions_by_type: s.infractions_by_type.clone(),
            attempts: s.attempts,
            successes: s.successes,
            distance_m: s.distance_m,
            seconds: s.seconds,
        }
    }
}

/// A plain-text table of summaries (one line each).
pub fn table3_text(rows: &[LoopSummary]) -> String {
    let mut s = format!(
        "{:<10} {:<18} {:>4} {:>9} {:>22} {:>6} {:>20} {:>12}\n",
        "model",
        "setting",
        "eps",
        "dist m",
        "m/infraction [95%]",
        "infr",
        "ped/obst/wall/head",
        "overtaken"
    );
    for r in rows {
        let k = |n: &str| r.infractions_by_type.get(n).copied().unwrap_or(0);
        let ot = match r.success_rate {
            Some(p) => format!("{}/{} {:.0}%", r.successes, r.attempts, 100.0 * p),
            None => "–".into(),
        };
        s += &format!(
            "{:<10} {:<18} {:>4} {:>9.1} {:>22} {:>6} {:>20} {:>12}\n",
            r.model,
            r.setting,
            r.episodes,
            r.distance_m,
            match r.distance_per_infraction_ci95 {
                Some([lo, hi]) => format!("{:.1} [{lo:.1}, {hi:.1}]", r.distance_per_infraction_m),
                None => format!("{:.1}", r.distance_per_infraction_m),
            },
            r.infractions,
            format!(
                "{}/{}/{}/{}",
                k("pedestrian"),
                k("obstacle"),
                k("wall"),
                k("heading")
            ),
            ot
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use gazenav_sim::ego::{EgoState, GazeObs};
    use gazenav_sim::scene::Scene;

    /// A shadow that always asks for (2, 0) m/s and starts a pass of pedestrian 7 at its
    /// second command.
    struct Fixed(u32);

    impl Controller for Fixed {
        fn command(&mut self, _obs: &Observation) -> Command {
            self.0 += 1;
            Command::Velocity(V2::new(2.0, 0.0))
        }
        fn mode(&self) -> u8 {
            u8::from(self.0 >= 2)
        }
        fn interests(&self) -> Vec<Interest> {
            vec![Interest {
                ped: 7,
                weight: 1.0,
                role: Role::PassTarget,
            }]
        }
    }

    #[test]
    fn the_policy_replaces_the_heading_and_keeps_the_shadow_speed() {
        let (mut c, h) = PolicyController::new(Box::new(Fixed(0)), 0.2);
        let scene = Scene::street(10.0, 1);
        let obs = |t| Observation {
            t,
            ego: EgoState {
                pos: V2::ZERO,
                vel: V2::new(1.0, 0.1),
                heading: 0.1,
            },
            visible: &[],
            gaze: GazeObs::default(),
            scene: &scene,
        };
        h.borrow_mut().steer = 0.5;
        let Command::Velocity(v) = c.command(&obs(0.0)) else {
            panic!("a velocity")
        };
        assert!((v.angle() - 0.2).abs() < 1e-12, "heading + s·θ_max");
        assert!((v.norm() - 2.0).abs() < 1e-12, "the shadow's speed");
        assert!((h.borrow().shadow_steer + 0.5).abs() < 1e-12);
        assert!(h.borrow().pass_starts.is_empty());
        // Out-of-range steering is clamped.
        h.borrow_mut().steer = 7.0;
        let Command::Velocity(v) = c.command(&obs(0.02)) else {
            panic!("a velocity")
        };
        assert!((v.angle() - 0.3).abs() < 1e-12);
        assert_eq!(h.borrow().pass_starts, vec![(0.02, 7)], "the mode switch");
        c.command(&obs(0.04));
        assert_eq!(h.borrow().pass_starts.len(), 1, "once per switch");
    }

    #[test]
    fn the_crop_is_the_studys_rows() {
        let img = image::RgbImage::from_fn(200, 150, |_, y| image::Rgb([y as u8, 0, 0]));
        let c = study_crop(&img);
        assert_eq!(c.len(), 66 * 200 * 3);
        assert_eq!((c[0], c[c.len() - 3]), (45, 110));
    }

    #[test]
    fn summaries_count_rates_and_distances() {
        let ep = |d: f64, n: usize, ok: usize, bad: usize| LoopEpisode {
            model: "m".into(),
            setting: "crowd".into(),
            seed: 0,
            seconds: 10.0,
            distance_m: d,
            infractions: (0..n)
                .map(|k| Infraction {
                    t_s: k as f64,
                    kind: if k % 2 == 0 {
                        InfractionKind::Wall
                    } else {
                        InfractionKind::Pedestrian
                    },
                    ped: None,
                    approach_mps: None,
                    mode: 0,
                    pos: [0.0; 2],
                    distance_m: 1.0,
                    reset_to: [0.0; 2],
                    reset_clearance_m: 1.0,
                })
                .collect(),
            attempts: (0..ok + bad)
                .map(|k| Attempt {
                    target: k as u32,
                    start_s: 0.0,
                    end_s: 1.0,
                    outcome: if k < ok {
                        AttemptOutcome::Success
                    } else {
                        AttemptOutcome::Infraction
                    },
                })
                .collect(),
            open_attempts: 1,
            wall_s: 0.0,
        };
        let s = summarise_loop("m", "crowd", &[ep(30.0, 0, 3, 1), ep(20.0, 2, 0, 0)]);
        assert_eq!(s.distance_per_infraction_m, 25.0, "50 m / 2");
        assert_eq!(
            s.episode_distance_per_infraction_m.mean,
            Some(20.0),
            "(30/1 + 20/2) / 2"
        );
        let [lo, hi] = s.distance_per_infraction_ci95.unwrap();
        assert!(
            lo <= 25.0 && 25.0 <= hi && lo >= 10.0 && hi <= 60.0,
            "{lo} {hi}"
        );
        assert_eq!(s.success_rate, Some(0.75));
        assert_eq!((s.attempts, s.successes, s.open_attempts), (4, 3, 2));
        assert_eq!(s.infractions_by_type["wall"], 1);
        assert_eq!(s.infractions_by_type["pedestrian"], 1);
        assert_eq!(s.attempts_by_outcome["infraction"], 1);
        let row = serde_json::to_value(Table3Row::from(&s)).unwrap();
        for k in [
            "model",
            "success_rate",
            "distance_per_infraction_m",
            "episodes",
        ] {
            assert!(row.get(k).is_some(), "{k}");
        }
        assert_eq!(row["episodes"], 2);
    }
}
