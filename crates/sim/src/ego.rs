//! The ego-walker and the seam between the world and whatever drives it.
//!
//! Each control step the world hands a [`Controller`] an [`Observation`] — the ego's own state,
//! the pedestrians its camera sees in the latest frame, and where its gaze rests — and gets back a
//! [`Command`]. The scripted behaviours of the three GazeNav scenarios (`crate::behaviour`) are
//! controllers; so will be a trained policy in closed-loop tests. The world, not the controller,
//! moves the ego: it relaxes towards the commanded velocity like any Social Force walker and is
//! pushed by walls, obstacles and bodies, so no controller can walk through people.

pub use crate::gaze_obs::GazeObs;
use crate::geom::{wrap_angle, V2};
use crate::intent::{Intent, LookRequest};
use crate::scene::Scene;

/// The ego-walker's physical state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoState {
    /// Position on the ground, metres.
    pub pos: V2,
    /// Velocity, m/s.
    pub vel: V2,
    /// Walking direction (low-pass filtered direction of motion), radians from +x.
    pub heading: f64,
}

impl EgoState {
    /// Unit vector of the walking direction.
    pub fn forward(&self) -> V2 {
        V2::from_angle(self.heading)
    }
    /// `p` in the walker's frame: (ahead, left) metres.
    pub fn to_local(&self, p: V2) -> V2 {
        let f = self.forward();
        let d = p - self.pos;
        V2::new(d.dot(f), d.dot(f.left()))
    }
}

/// A pedestrian visible in the ego camera's latest frame ("peripheral vision": ground truth of
/// everyone with at least a few visible pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PedObs {
    /// Track id.
    pub id: u32,
    /// Position, metres.
    pub pos: V2,
    /// Velocity, m/s.
    pub vel: V2,
    /// Visible pixels in the frame.
    pub pixels: u32,
}

/// Everything a controller may use at one control step.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Simulation time, s.
    pub t: f64,
    /// The ego's state.
    pub ego: EgoState,
    /// Pedestrians visible in the latest frame, in order of id.
    pub visible: &'a [PedObs],
    /// Gaze state.
    pub gaze: GazeObs,
    /// The place (walls at `|y| = half_width`).
    pub scene: &'a Scene,
}

impl Observation<'_> {
    /// The visible pedestrian with this id.
    pub fn ped(&self, id: u32) -> Option<&PedObs> {
        self.visible.iter().find(|p| p.id == id)
    }
}

/// What the controller asks the ego-walker to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Walk with this velocity (m/s, world frame).
    Velocity(V2),
    /// Walk towards this point at this speed.
    Waypoint {
        /// Target point, metres.
        target: V2,
        /// Speed, m/s.
        speed: f64,
    },
}

/// Why a controller wants to look at a pedestrian (kept with each fixation target for analysis).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The pedestrian being followed.
    Leader,
    /// Someone walking towards the ego in its path.
    Oncoming,
    /// The slower pedestrian to pass.
    PassTarget,
    /// A pedestrian beside the gap to pass through.
    GapNeighbour,
    /// A pedestrian whose path crosses the ego's.
    CrossingThreat,
}

/// A pedestrian the current decision depends on, with how strongly it draws the gaze.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interest {
    /// Track id.
    pub ped: u32,
    /// Relative weight for the next fixation choice.
    pub weight: f64,
    /// Why the decision depends on this pedestrian.
    pub role: Role,
}

/// Drives the ego-walker: a scripted behaviour or a learned policy.
pub trait Controller {
    /// The command for this control step.
    fn command(&mut self, obs: &Observation) -> Command;
    /// The pedestrians the current decision depends on; the gaze model draws its next fixation
    /// mostly from these. A policy without an opinion returns nothing and the gaze model scans.
    fn interests(&self) -> Vec<Interest> {
        Vec::new()
    }
    /// A point the eye should fixate next (the anticipatory fixation of a decided manoeuvre).
    fn look_request(&self) -> Option<LookRequest> {
        None
    }
    /// The current latent intent, recorded every control step (`intent.csv`).
    fn intent(&self) -> Option<Intent> {
        None
    }
    /// The controller's mode after its latest command, recorded every control step
    /// (`actions.csv`): 0 by default; the scripted behaviours return 1 while their manoeuvre is
    /// under way (Overtaking passing, Crossing holding a committed veer, Following swerving).
    fn mode(&self) -> u8 {
        0
    }
}

/// Physical constants of the ego-walker.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EgoParams {
    /// Relaxation time towards the commanded velocity, s.
    pub tau: f64,
    /// Body radius, metres.
    pub radius: f64,
    /// Weight of the social (non-contact) forces on the ego: 1 like any pedestrian, 0 for a
    /// controller that must avoid people itself.
    pub social_weight: f64,
    /// Time constant of the walking-direction filter, s.
    pub heading_tau: f64,
    /// Fastest the ego can walk, m/s.
    pub max_speed: f64,
    /// Weight of the (non-contact) repulsion of building fronts and obstacles on the ego, with
    /// their contact force at `max(w, 0.3)`. None (the default): the whole wall and obstacle
    /// force at `max(social_weight, 0.3)`, which also steers a controller away from walls; 0 for
    /// a controller that must keep off walls itself (the steering-only closed loop).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_weight: Option<f64>,
}

impl Default for EgoParams {
    fn default() -> Self {
        EgoParams {
            tau: 0.5,
            radius: 0.25,
            social_weight: 0.35,
            heading_tau: 0.15,
            max_speed: 2.2,
            wall_weight: None,
        }
    }
}

/// Desired velocity of a command at the ego's position.
pub fn command_velocity(cmd: Command, ego: &EgoState) -> V2 {
    match cmd {
        Command::Velocity(v) => v,
        Command::Waypoint { target, speed } => (target - ego.pos).unit() * speed,
    }
}

/// Advances the ego's heading filter after its velocity changed.
pub fn update_heading(ego: &mut EgoState, tau: f64, dt: f64) {
    if ego.vel.norm() > 0.1 {
        let target = ego.vel.angle();
        ego.heading =
            wrap_angle(ego.heading + wrap_angle(target - ego.heading) * (dt / tau).min(1.0));
    }
}
