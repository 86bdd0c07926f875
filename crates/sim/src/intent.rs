//! Latent intent: choices the visible scene leaves open, and the anticipatory fixation that
//! reveals each one before the body does.
//!
//! Every scripted behaviour meets decisions that the scene does not determine — which side to
//! pass a slower pedestrian on when both sides are free (Overtaking), which side to step to for
//! a pedestrian coming head-on (Following), which way to turn round at the far side of the street
//! (Crossing). Such a choice is drawn from the participant's side preference, held as an
//! [`Intent`], and carried out in three steps, as walkers do:
//!
//! 1. **decided** — the choice is made (when the situation is perceived);
//! 2. **looked at** — the eye's next target is a point of the future path on the chosen side
//!    (the chosen gap, the path after the turn): "look where you are going" (Hollands, Patla &
//!    Vickers 2002), gaze first, then head, then body (Bernardin et al. 2012);
//! 3. **executed** — the steering starts a lead time after that fixation's onset: ≈ 1 s before
//!    a turn (Grasso et al. 1998), 0.8–1.0 s before stepping into a chosen place (Patla &
//!    Vickers 2003). The lead is drawn per decision, so the start time varies.
//!
//! In the **control world** ([`GazeWorld::Control`]) everything is the same — the decision, its
//! timing, the anticipatory fixation and its duration — except that the side the fixation is
//! aimed at is drawn independently of the choice, from the same distribution. The gaze stream
//! keeps its statistics and loses its information about the intent.
//!
//! Every control step the current intent is recorded (`intent.csv`, see `docs/format.md`), so
//! the ground truth of each latent choice is in the recording.

use crate::gaze_obs::GazeObs;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Whether the gaze reveals the walker's latent choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GazeWorld {
    /// The anticipatory fixation looks at the side the walker has chosen.
    #[default]
    Default,
    /// The anticipatory fixation's side is drawn independently of the choice (same
    /// distribution): gaze statistics are kept, its coupling to the intent is removed.
    Control,
}

impl GazeWorld {
    /// `default` or `control`.
    pub fn name(self) -> &'static str {
        match self {
            GazeWorld::Default => "default",
            GazeWorld::Control => "control",
        }
    }

    /// Parses `default` or `control`.
    pub fn by_name(s: &str) -> Option<GazeWorld> {
        match s {
            "default" => Some(GazeWorld::Default),
            "control" => Some(GazeWorld::Control),
            _ => None,
        }
    }
}

/// Settings of latent choices and anticipatory gaze (values and sources in `docs/sim.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IntentParams {
    /// Shortest lead from the anticipatory fixation's onset to stepping into a chosen gap, s.
    /// Patla & Vickers (2003): footfall targets are fixated about two steps, 800–1000 ms, before
    /// the foot lands on them.
    pub gap_lead_min_s: f64,
    /// Longest such lead, s (Patla & Vickers 2003).
    pub gap_lead_max_s: f64,
    /// Mean lead from the anticipatory fixation to the start of a turn, s. Grasso et al. (1998):
    /// head and gaze deviate towards the future walking direction about 1 s before the turn.
    pub turn_lead_s: f64,
    /// Spread of the turn lead (uniform, ± this), s: "about 1 s" is all Grasso et al. give, so
    /// the spread is kept well inside it.
    pub turn_lead_spread_s: f64,
    /// An anticipatory fixation not made within this time after the decision cancels the plan
    /// (the behaviour decides again on its next percept), s.
    pub look_timeout_s: f64,
    /// Following: a pedestrian met within this lateral distance leaves both sides open, metres
    /// (beyond it the walker steps away from it, as before).
    pub open_meeting_m: f64,
    /// Crossing: probability of turning round to the left at the far side (no published side
    /// preference for turning round: symmetric).
    pub turn_left_p: f64,
}

impl Default for IntentParams {
    fn default() -> Self {
        IntentParams {
            gap_lead_min_s: 0.8,
            gap_lead_max_s: 1.0,
            turn_lead_s: 1.0,
            turn_lead_spread_s: 0.1,
            look_timeout_s: 1.5,
            open_meeting_m: 0.5,
            turn_left_p: 0.5,
        }
    }
}

/// Which kind of choice an intent is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntentKind {
    /// Overtaking: the side to pass the slower pedestrian on.
    PassSide,
    /// Following: the side to step to for an oncoming pedestrian.
    SwerveSide,
    /// Crossing: the direction of the turn round at the far side.
    TurnSide,
}

impl IntentKind {
    /// Name in `intent.csv`.
    pub fn name(self) -> &'static str {
        match self {
            IntentKind::PassSide => "pass_side",
            IntentKind::SwerveSide => "swerve_side",
            IntentKind::TurnSide => "turn_side",
        }
    }
}

/// Where an intent is in its course.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntentState {
    /// Decided; the anticipatory fixation has not started yet.
    Planned,
    /// The anticipatory fixation has started; steering waits for the lead.
    Looking,
    /// Steering on the chosen side has started.
    Executing,
    /// Given up (no anticipatory fixation in time, or the situation went away).
    Cancelled,
}

impl IntentState {
    /// Name in `intent.csv`.
    pub fn name(self) -> &'static str {
        match self {
            IntentState::Planned => "planned",
            IntentState::Looking => "looking",
            IntentState::Executing => "executing",
            IntentState::Cancelled => "cancelled",
        }
    }
}

/// One latent (or scene-forced) choice and its course.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intent {
    /// Number of the decision in the recording, from 1.
    pub episode: u32,
    /// What is chosen.
    pub kind: IntentKind,
    /// The choice: +1 left, −1 right (of the walking direction).
    pub choice: f64,
    /// Whether both options were open (the choice was drawn from the preference) rather than
    /// forced by the scene.
    pub latent: bool,
    /// The side the anticipatory fixation is aimed at: the choice in the default world, an
    /// independent draw in the control world.
    pub look_side: f64,
    /// When it was decided, s.
    pub decided_t: f64,
    /// Onset of the anticipatory fixation, s.
    pub look_t: Option<f64>,
    /// Planned (then actual) start of the steering, s.
    pub onset_t: Option<f64>,
    /// Lead from the anticipatory fixation to the steering, s.
    pub lead_s: f64,
    /// Where it is in its course.
    pub state: IntentState,
    /// The steering was started before the lead had passed (the situation could not wait).
    pub early: bool,
}

/// A point the eye should look at next (the anticipatory fixation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookRequest {
    /// Episode of the intent it serves (each is served once).
    pub id: u32,
    /// World point, metres (ground points have z = 0).
    pub point: [f64; 3],
}

/// The latent-intent state of a scripted behaviour: draws choices, leads and (in the control
/// world) the anticipatory fixation's side, and follows each intent through its course.
pub struct IntentModel {
    /// Lead times and the other settings of latent choices.
    pub params: IntentParams,
    /// Default or control world.
    pub world: GazeWorld,
    rng: ChaCha8Rng,
    current: Option<Intent>,
    look_point: Option<[f64; 3]>,
    episodes: u32,
}

impl IntentModel {
    /// A model drawing from `rng` (its own stream, so that intents do not shift other draws).
    pub fn new(params: IntentParams, world: GazeWorld, rng: ChaCha8Rng) -> IntentModel {
        IntentModel {
            params,
            world,
            rng,
            current: None,
            look_point: None,
            episodes: 0,
        }
    }

    /// The latest intent (kept after it is executed or cancelled, until the next decision).
    pub fn current(&self) -> Option<&Intent> {
        self.current.as_ref()
    }

    /// Whether an intent is decided but its steering has not started.
    pub fn pending(&self) -> bool {
        self.current
            .is_some_and(|i| matches!(i.state, IntentState::Planned | IntentState::Looking))
    }

    /// Decides: `forced` is the only open side (±1) if the scene leaves one (then the intent is
    /// executed at once), else the side is drawn with probability `p_left` of left and waits for
    /// its anticipatory look. `lead` is drawn for the kind of manoeuvre.
    /// Every draw is made whatever the world and whether forced or not, so the default and the
    /// control world consume the same random numbers.
    pub fn decide(&mut self, t: f64, kind: IntentKind, forced: Option<f64>, p_left: f64) -> Intent {
        let p = self.params;
        let drawn = if self.rng.random_bool(p_left.clamp(0.0, 1.0)) {
            1.0
        } else {
            -1.0
        };
        let decoy = if self.rng.random_bool(p_left.clamp(0.0, 1.0)) {
            1.0
        } else {
            -1.0
        };
        let u: f64 = self.rng.random_range(0.0..1.0);
        let lead_s = match kind {
            IntentKind::TurnSide => p.turn_lead_s + (2.0 * u - 1.0) * p.turn_lead_spread_s,
            _ => p.gap_lead_min_s + u * (p.gap_lead_max_s - p.gap_lead_min_s),
        };
        let choice = forced.unwrap_or(drawn);
        let look_side = match self.world {
            GazeWorld::Default => choice,
            GazeWorld::Control => decoy,
        };
        self.episodes += 1;
        // A choice the scene forces needs no deliberation: it is carried out at once, without
        // an anticipatory look (recorded all the same).
        let (state, onset_t) = if forced.is_some() {
            (IntentState::Executing, Some(t))
        } else {
            (IntentState::Planned, None)
        };
        let i = Intent {
            episode: self.episodes,
            kind,
            choice,
            latent: forced.is_none(),
            look_side,
            decided_t: t,
            look_t: None,
            onset_t,
            lead_s,
            state,
            early: false,
        };
        self.current = Some(i);
        self.look_point = None;
        i
    }

    /// Sets the point the anticipatory fixation should land on (the behaviour recomputes it
    /// every step for the intent's `look_side`, as the gap moves).
    pub fn set_look_point(&mut self, p: [f64; 3]) {
        self.look_point = Some(p);
    }

    /// The anticipatory fixation wanted now, if any.
    pub fn look_request(&self) -> Option<LookRequest> {
        let i = self.current?;
        (i.state == IntentState::Planned).then_some(())?;
        Some(LookRequest {
            id: i.episode,
            point: self.look_point?,
        })
    }

    /// Advances the intent at time `t` given the gaze state; returns true on the step the
    /// steering is to start (a lead after the anticipatory fixation's onset).
    pub fn update(&mut self, t: f64, gaze: &GazeObs) -> bool {
        let p = self.params;
        let Some(i) = self.current.as_mut() else {
            return false;
        };
        if i.state == IntentState::Planned {
            if gaze.look == Some(i.episode) {
                i.look_t = Some(gaze.onset_s);
                i.onset_t = Some(gaze.onset_s + i.lead_s);
                i.state = IntentState::Looking;
            } else if t - i.decided_t > p.look_timeout_s {
                i.state = IntentState::Cancelled;
            }
        }
        if i.state == IntentState::Looking && i.onset_t.is_some_and(|o| t >= o) {
            i.state = IntentState::Executing;
            return true;
        }
        false
    }

    /// Starts the steering now although the lead has not passed (the situation cannot wait:
    /// a building front, a pedestrian too close). The intent records the actual onset.
    pub fn force_start(&mut self, t: f64) {
        if let Some(i) = self.current.as_mut() {
            if matches!(i.state, IntentState::Planned | IntentState::Looking) {
                i.onset_t = Some(t);
                i.state = IntentState::Executing;
                i.early = i.latent;
            }
        }
    }

    /// Gives up the pending intent (the situation went away).
    pub fn cancel(&mut self) {
        if let Some(i) = self.current.as_mut() {
            if matches!(i.state, IntentState::Planned | IntentState::Looking) {
                i.state = IntentState::Cancelled;
            }
        }
    }
}

/// Header of `intent.csv`.
pub const INTENT_HEADER: &str =
    "t_ns,episode,kind,choice,latent,look_side,decided_ns,look_ns,onset_ns,lead_ms,state,early";

/// One `intent.csv` row (the state at a control step; an empty intent before the first
/// decision).
pub fn intent_row(t_ns: i64, i: Option<&Intent>) -> String {
    let ns = |t: Option<f64>| {
        t.map(|t| ((t * 1e9).round() as i64).to_string())
            .unwrap_or_default()
    };
    match i {
        None => format!("{t_ns},0,none,0,0,0,,,,,none,0"),
        Some(i) => format!(
            "{t_ns},{},{},{},{},{},{},{},{},{},{},{}",
            i.episode,
            i.kind.name(),
            i.choice as i32,
            i.latent as u8,
            i.look_side as i32,
            ns(Some(i.decided_t)),
            ns(i.look_t),
            ns(i.onset_t),
            (i.lead_s * 1000.0).round() as i64,
            i.state.name(),
            i.early as u8
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn model(world: GazeWorld) -> IntentModel {
        IntentModel::new(IntentParams::default(), world, ChaCha8Rng::seed_from_u64(3))
    }

    #[test]
    fn steering_starts_a_lead_after_the_look() {
        let mut m = model(GazeWorld::Default);
        let i = m.decide(10.0, IntentKind::PassSide, None, 0.7);
        assert!(
            (0.8..=1.0).contains(&i.lead_s)
                && i.state == IntentState::Planned
                && i.look_side == i.choice
        );
        m.set_look_point([1.0, 2.0, 0.0]);
        assert_eq!(m.look_request().map(|r| r.id), Some(i.episode));
        // The look begins at 10.3 s; the control steps come every 20 ms.
        let mut start = None;
        for k in 0..150 {
            let t = 10.0 + 0.02 * k as f64;
            let look = (t >= 10.3).then_some(i.episode);
            if m.update(
                t,
                &GazeObs {
                    look,
                    onset_s: 10.3,
                    ..Default::default()
                },
            ) {
                start = Some(t);
            }
        }
        let start = start.expect("started");
        assert!(start - 10.3 >= i.lead_s - 1e-9 && start - 10.3 < i.lead_s + 0.02 + 1e-9);
        assert!(m.look_request().is_none() && m.current().unwrap().state == IntentState::Executing);
    }

    #[test]
    fn forced_choices_run_at_once_and_unanswered_looks_time_out() {
        let mut m = model(GazeWorld::Default);
        let i = m.decide(1.0, IntentKind::SwerveSide, Some(-1.0), 0.3);
        assert_eq!(
            (i.choice, i.latent, i.state, i.onset_t),
            (-1.0, false, IntentState::Executing, Some(1.0))
        );
        m.decide(2.0, IntentKind::SwerveSide, None, 0.3);
        assert!(!m.update(3.6, &GazeObs::default()));
        assert_eq!(m.current().unwrap().state, IntentState::Cancelled);
    }

    #[test]
    fn control_world_looks_are_independent_of_the_choice() {
        for (world, lo, hi) in [
            (GazeWorld::Default, 1.0, 1.0),
            (GazeWorld::Control, 0.52, 0.64),
        ] {
            let mut m = model(world);
            let (mut agree, mut left) = (0, 0);
            for k in 0..4000 {
                let i = m.decide(k as f64, IntentKind::PassSide, None, 0.7);
                agree += (i.look_side == i.choice) as usize;
                left += (i.look_side > 0.0) as usize;
            }
            // Independent draws at p = 0.7 agree with probability 0.7² + 0.3² = 0.58; the looks'
            // side keeps its distribution (70 % left) in both worlds.
            let a = agree as f64 / 4000.0;
            assert!((lo..=hi).contains(&a), "{world:?}: {a}");
            assert!((left as f64 / 4000.0 - 0.7).abs() < 0.03, "{world:?}");
        }
    }
}
