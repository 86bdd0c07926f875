//! Human-like gaze at 200 Hz in scene-camera pixels.
//!
//! The eye alternates fixations and saccades, with occasional blinks:
//! * **What** is fixated next: the path ahead and the surroundings take small fixed shares;
//!   otherwise a pedestrian, drawn by weight from those the controller's current decision
//!   depends on ([`Interest`]) and the other visible ones (weighted by apparent size).
//!   Pedestrians draw 88–98 % of fixations in GazeNav.
//! * **How long**: fixation durations are 80 ms plus a gamma-distributed remainder (shape 2.5),
//!   with a scenario-dependent mean that gives GazeNav's 1.8–2.2 saccades per second.
//! * **Saccades** follow the main sequence: peak velocity V = V_max (1 − e^(−A/C)) with
//!   V_max = 580 °/s and C = 7.8° (fits as in Baloh et al. 1975), and a minimum-jerk profile,
//!   whose peak velocity is 1.875 A/D, fixes the duration D = 1.875 A / V (≈ 45 ms for 10°).
//! * **During a fixation** the eye tracks its target (pursuit and VOR keep a walked-past
//!   pedestrian foveated) with fixational drift (an Ornstein–Uhlenbeck process, τ = 0.2 s) and
//!   measurement noise.
//! * **Anticipatory fixations**: when the walker has decided a manoeuvre, its next fixation
//!   lands on the future path on the side it is aimed at ([`crate::intent`]; Hollands, Patla &
//!   Vickers 2002; Grasso et al. 1998), with the ordinary duration draw.
//! * **Blinks** (≈ 0.15–0.35 Hz, 100–300 ms) happen between a fixation and the next saccade,
//!   as most blinks accompany gaze shifts; their samples carry no gaze point.

use crate::ego::{EgoState, Interest, PedObs, Role};
use crate::head::CameraPose;
use crate::intent::LookRequest;
use crate::scene::Scene;
use gazenav_data::{Camera, EventKind, EyeEvent, GazeSample};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma, Normal};
use serde::{Deserialize, Serialize};

/// Parameters of the gaze model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GazeParams {
    /// Mean fixation duration, s.
    pub fixation_mean_s: f64,
    /// Shortest fixation, s (GazeNav counts fixations from 70 ms).
    pub fixation_min_s: f64,
    /// Gamma shape of the fixation duration beyond the minimum.
    pub fixation_shape: f64,
    /// Saccade peak velocity asymptote, °/s.
    pub vmax_deg_s: f64,
    /// Main-sequence amplitude constant, degrees.
    pub c_deg: f64,
    /// Blinks per second.
    pub blink_rate_hz: f64,
    /// Fixational drift standard deviation, degrees.
    pub drift_deg: f64,
    /// White measurement noise, degrees.
    pub noise_deg: f64,
    /// Share of fixations on the path ahead (while pedestrians are in view).
    pub path_share: f64,
    /// Share of fixations scanning the surroundings (buildings, ground to the sides).
    pub scan_share: f64,
    /// Weight of an arbitrary visible pedestrian (times its apparent-size salience).
    pub crowd_weight: f64,
    /// Fewest visible pixels a pedestrian needs to be chosen as a target.
    pub min_target_px: u32,
    /// Multiplies the controller's interest in the pedestrian fixated last when choosing the
    /// next target: 0 always moves the eye to someone else, 1 lets a pedestrian the decision
    /// depends on be refixated as often as its weight says (walkers check the one they are
    /// about to act on again).
    #[serde(default)]
    pub refixation: f64,
}

impl Default for GazeParams {
    fn default() -> Self {
        GazeParams {
            fixation_mean_s: 0.45,
            fixation_min_s: 0.08,
            fixation_shape: 2.5,
            vmax_deg_s: 580.0,
            c_deg: 7.8,
            blink_rate_hz: 0.25,
            drift_deg: 0.12,
            noise_deg: 0.05,
            path_share: 0.06,
            scan_share: 0.04,
            crowd_weight: 1.0,
            min_target_px: 12,
            refixation: 0.0,
        }
    }
}

/// What the eye is aimed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GazeTarget {
    /// A point on a pedestrian's body at `frac` of its height.
    Ped {
        /// Track id.
        id: u32,
        /// Height fraction of the aim point (chest to face).
        frac: f64,
        /// Why it is looked at, if the controller asked.
        role: Option<Role>,
    },
    /// A fixed point in the world (path ahead or surroundings), metres.
    Point([f64; 3]),
}

/// What the gaze model needs from the world at one sample.
pub struct GazeContext<'a> {
    /// Time, s.
    pub t: f64,
    /// Current camera pose.
    pub pose: &'a CameraPose,
    /// Intrinsics of the scene camera (to project fixation targets).
    pub cam: &'a Camera,
    /// The ego-walker's state.
    pub ego: &'a EgoState,
    /// Pedestrians visible in the latest frame.
    pub visible: &'a [PedObs],
    /// The controller's interests.
    pub interests: &'a [Interest],
    /// The place (to find where a scanning fixation on the ground or a building front lands).
    pub scene: &'a Scene,
    /// World point on pedestrian `id` at height fraction `frac`, now (None if it left).
    pub ped_point: &'a dyn Fn(u32, f64) -> Option<[f64; 3]>,
    /// The anticipatory fixation the controller asks for, if any.
    pub look: Option<LookRequest>,
}

#[derive(Debug, Clone, Copy)]
enum Phase {
    Fixation {
        id: u32,
        start_ns: i64,
        end_ns: i64,
    },
    Saccade {
        id: u32,
        start_ns: i64,
        end_ns: i64,
        from: (f64, f64),
    },
    Blink {
        id: u32,
        start_ns: i64,
        end_ns: i64,
    },
}

/// The eye: its phase, target and noise state.
pub struct GazeModel {
    /// Fixation durations, saccade main sequence, blink rate, noise and target choice.
    pub params: GazeParams,
    rng: ChaCha8Rng,
    phase: Phase,
    target: GazeTarget,
    onset_s: f64,
    /// The last look request served, and the one the current target serves.
    served_look: u32,
    look_target: Option<u32>,
    last_px: (f64, f64),
    drift: (f64, f64),
    sum: (f64, f64, u32),
    counters: [u32; 3],
    events: Vec<EyeEvent>,
}

fn project(ctx: &GazeContext, p: [f64; 3]) -> Option<(f64, f64)> {
    let c = ctx.pose.to_camera(p);
    if c[2] < 0.3 {
        return None;
    }
    ctx.cam.project(c)
}

impl GazeModel {
    /// An eye starting with a fixation on the path ahead at time 0.
    pub fn new(params: GazeParams, rng: ChaCha8Rng, cam: &Camera) -> GazeModel {
        let dur = 0.3;
        GazeModel {
            params,
            rng,
            phase: Phase::Fixation {
                id: 1,
                start_ns: 0,
                end_ns: (dur * 1e9) as i64,
            },
            target: GazeTarget::Point([1e3, 0.0, 0.0]),
            onset_s: 0.0,
            served_look: 0,
            look_target: None,
            last_px: (cam.cx, cam.cy),
            drift: (0.0, 0.0),
            sum: (0.0, 0.0, 0),
            counters: [1, 0, 0],
            events: Vec::new(),
        }
    }

    /// The current target.
    pub fn target(&self) -> GazeTarget {
        self.target
    }

    /// The pedestrian fixated now (None during saccades, blinks and non-pedestrian fixations).
    pub fn fixated_ped(&self) -> Option<u32> {
        match (self.phase, self.target) {
            (Phase::Fixation { .. }, GazeTarget::Ped { id, .. }) => Some(id),
            _ => None,
        }
    }

    /// The look request the current fixation serves (None between fixations and for every
    /// other fixation).
    pub fn fixated_look(&self) -> Option<u32> {
        match self.phase {
            Phase::Fixation { .. } => self.look_target,
            _ => None,
        }
    }

    /// When the current fixation began, s.
    pub fn onset_s(&self) -> f64 {
        self.onset_s
    }

    /// Completed eye events since the last call, in order of start.
    pub fn drain_events(&mut self) -> Vec<EyeEvent> {
        std::mem::take(&mut self.events)
    }

    /// World position of the current target (for the head to turn towards).
    pub fn target_point(&self, ctx: &GazeContext) -> Option<[f64; 3]> {
        match self.target {
            GazeTarget::Ped { id, frac, .. } => (ctx.ped_point)(id, frac),
            GazeTarget::Point(p) => Some(p),
        }
    }

    fn fixation_duration(&mut self) -> f64 {
        let p = self.params;
        let rest = (p.fixation_mean_s - p.fixation_min_s).max(0.02);
        let g = Gamma::new(p.fixation_shape, rest / p.fixation_shape).expect("valid");
        p.fixation_min_s + g.sample(&mut self.rng)
    }

    /// Picks the next fixation target: mostly the pedestrians the decision depends on.
    fn choose_target(&mut self, ctx: &GazeContext) -> GazeTarget {
        let p = self.params;
        // A decided manoeuvre's anticipatory fixation comes first, once per request.
        self.look_target = None;
        if let Some(req) = ctx.look.filter(|r| r.id != self.served_look) {
            self.served_look = req.id;
            self.look_target = Some(req.id);
            return GazeTarget::Point(req.point);
        }
        let current = match self.target {
            GazeTarget::Ped { id, .. } => Some(id),
            _ => None,
        };
        // Pedestrians near the image border are about to leave the view and are not chosen.
        let margin = 0.08 * ctx.cam.width as f64;
        let mut cands: Vec<(f64, GazeTarget)> = Vec::new();
        for v in ctx.visible.iter().filter(|v| v.pixels >= p.min_target_px) {
            let interest: f64 = ctx
                .interests
                .iter()
                .filter(|i| i.ped == v.id)
                .map(|i| i.weight)
                .sum();
            let weight = if Some(v.id) == current {
                // Looked at last: only its interest, scaled, may bring the eye back.
                p.refixation * interest
            } else {
                interest + p.crowd_weight * v.pixels as f64 / (v.pixels as f64 + 80.0)
            };
            if weight <= 0.0 {
                continue;
            }
            let on_screen = (ctx.ped_point)(v.id, 0.7)
                .and_then(|q| project(ctx, q))
                .is_some_and(|(u, _)| u > margin && u < ctx.cam.width as f64 - margin);
            if !on_screen {
                continue;
            }
            let role = ctx
                .interests
                .iter()
                .filter(|i| i.ped == v.id)
                .map(|i| i.role)
                .next();
            cands.push((
                weight,
                GazeTarget::Ped {
                    id: v.id,
                    frac: 0.0,
                    role,
                },
            ));
        }
        if cands.is_empty() {
            // Everyone is near the border: look at them anyway rather than at nothing.
            for v in ctx
                .visible
                .iter()
                .filter(|v| v.pixels >= p.min_target_px && Some(v.id) != current)
            {
                let interest: f64 = ctx
                    .interests
                    .iter()
                    .filter(|i| i.ped == v.id)
                    .map(|i| i.weight)
                    .sum();
                let role = ctx
                    .interests
                    .iter()
                    .filter(|i| i.ped == v.id)
                    .map(|i| i.role)
                    .next();
                cands.push((
                    interest + p.crowd_weight.max(0.05),
                    GazeTarget::Ped {
                        id: v.id,
                        frac: 0.0,
                        role,
                    },
                ));
            }
        }
        // The path and the surroundings take fixed shares of the fixations; pedestrians share
        // the rest in proportion to their weights.
        let r: f64 = self.rng.random_range(0.0..1.0);
        let pick = if cands.is_empty() || r < p.path_share + p.scan_share {
            let path = cands.is_empty() && r < 0.6 || r < p.path_share;
            GazeTarget::Point(if path { [0.0; 3] } else { [1.0; 3] })
        } else {
            let total: f64 = cands.iter().map(|c| c.0).sum();
            let mut x = self.rng.random_range(0.0..total);
            let mut pick = cands[cands.len() - 1].1;
            for (w, c) in &cands {
                if x < *w {
                    pick = *c;
                    break;
                }
                x -= w;
            }
            pick
        };
        match pick {
            GazeTarget::Ped { id, role, .. } => GazeTarget::Ped {
                id,
                frac: self.rng.random_range(0.6..0.85),
                role,
            },
            GazeTarget::Point(k) if k[0] == 0.0 => {
                // The path ahead: a ground point 3–12 m along the walking direction.
                let d = self.rng.random_range(3.0..12.0);
                let side = Normal::new(0.0, 0.6).expect("valid").sample(&mut self.rng);
                let f = ctx.ego.forward();
                let q = ctx.ego.pos + f * d + f.left() * side;
                GazeTarget::Point([q.x, q.y, 0.0])
            }
            GazeTarget::Point(_) => {
                // The surroundings: whatever lies behind a random pixel of the view.
                let u = self.rng.random_range(0.1..0.9) * ctx.cam.width as f64;
                let v = self.rng.random_range(0.15..0.85) * ctx.cam.height as f64;
                let ray = ctx.cam.pixel_to_ray(u, v);
                let dir = ctx.pose.to_world_dir(ray);
                GazeTarget::Point(crate::render::scene_hit(ctx.scene, ctx.pose.pos, dir))
            }
        }
    }

    fn deg_to_px(ctx: &GazeContext) -> f64 {
        ctx.cam.fx * std::f64::consts::PI / 180.0
    }

    /// Advances to time `t_ns` (one 200 Hz step of `dt` s) and returns the gaze sample.
    pub fn tick(&mut self, t_ns: i64, dt: f64, ctx: &GazeContext) -> GazeSample {
        let p = self.params;
        // Phase transitions.
        loop {
            match self.phase {
                Phase::Fixation {
                    id,
                    start_ns,
                    end_ns,
                } => {
                    let lost = matches!(self.target, GazeTarget::Ped { id: pid, .. }
                        if !ctx.visible.iter().any(|v| v.id == pid))
                        && t_ns - start_ns > (p.fixation_min_s * 1e9) as i64;
                    if t_ns < end_ns && !lost {
                        break;
                    }
                    let end = t_ns.min(end_ns).max(start_ns + 1);
                    let point = (self.sum.2 > 0).then(|| {
                        (
                            self.sum.0 / self.sum.2 as f64,
                            self.sum.1 / self.sum.2 as f64,
                        )
                    });
                    self.events.push(EyeEvent {
                        kind: EventKind::Fixation,
                        id,
                        start_ns,
                        end_ns: end,
                        point,
                    });
                    self.sum = (0.0, 0.0, 0);
                    // Blinks accompany gaze shifts: the blink probability per fixation gives the rate.
                    let dur_s = (end - start_ns) as f64 * 1e-9;
                    if self
                        .rng
                        .random_bool((p.blink_rate_hz * (dur_s + 0.05)).clamp(0.0, 1.0))
                    {
                        let b = Normal::new(0.15f64, 0.04)
                            .expect("valid")
                            .sample(&mut self.rng)
                            .clamp(0.1, 0.3);
                        self.counters[2] += 1;
                        self.phase = Phase::Blink {
                            id: self.counters[2],
                            start_ns: t_ns,
                            end_ns: t_ns + (b * 1e9) as i64,
                        };
                    } else {
                        self.start_saccade(t_ns, ctx);
                    }
                }
                Phase::Blink {
                    id,
                    start_ns,
                    end_ns,
                } => {
                    if t_ns < end_ns {
                        break;
                    }
                    self.events.push(EyeEvent {
                        kind: EventKind::Blink,
                        id,
                        start_ns,
                        end_ns,
                        point: None,
                    });
                    self.start_saccade(t_ns, ctx);
                }
                Phase::Saccade {
                    id,
                    start_ns,
                    end_ns,
                    ..
                } => {
                    if t_ns < end_ns {
                        break;
                    }
                    self.events.push(EyeEvent {
                        kind: EventKind::Saccade,
                        id,
                        start_ns,
                        end_ns,
                        point: None,
                    });
                    self.counters[0] += 1;
                    let dur = self.fixation_duration();
                    self.phase = Phase::Fixation {
                        id: self.counters[0],
                        start_ns: t_ns,
                        end_ns: t_ns + (dur * 1e9) as i64,
                    };
                    self.onset_s = t_ns as f64 * 1e-9;
                }
            }
        }
        // Fixational drift (Ornstein–Uhlenbeck, τ = 0.2 s), degrees.
        let k = dt / 0.2;
        let n = Normal::new(0.0, p.drift_deg * (2.0 * k).sqrt()).expect("valid");
        self.drift.0 += -self.drift.0 * k + n.sample(&mut self.rng);
        self.drift.1 += -self.drift.1 * k + n.sample(&mut self.rng);
        let s = Self::deg_to_px(ctx);
        let target_px = self.target_point(ctx).and_then(|q| project(ctx, q));
        let mut sample = GazeSample {
            t_ns,
            point: None,
            worn: true,
            fixation_id: None,
            saccade_id: None,
            blink_id: None,
        };
        match self.phase {
            Phase::Fixation { id, .. } => {
                let base = target_px.unwrap_or(self.last_px);
                let w = Normal::new(0.0, p.noise_deg * s).expect("valid");
                let pt = (
                    base.0 + self.drift.0 * s + w.sample(&mut self.rng),
                    base.1 + self.drift.1 * s + w.sample(&mut self.rng),
                );
                self.last_px = base;
                self.sum = (self.sum.0 + pt.0, self.sum.1 + pt.1, self.sum.2 + 1);
                sample.point = Some(pt);
                sample.fixation_id = Some(id);
            }
            Phase::Saccade {
                id,
                start_ns,
                end_ns,
                from,
            } => {
                let to = target_px.unwrap_or(from);
                let x = (t_ns - start_ns) as f64 / (end_ns - start_ns) as f64;
                // Minimum-jerk position profile.
                let m = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
                let pt = (
                    from.0 + (to.0 - from.0) * m + self.drift.0 * s,
                    from.1 + (to.1 - from.1) * m + self.drift.1 * s,
                );
                self.last_px = pt;
                sample.point = Some(pt);
                sample.saccade_id = Some(id);
            }
            Phase::Blink { id, .. } => {
                sample.blink_id = Some(id);
            }
        }
        sample
    }

    fn start_saccade(&mut self, t_ns: i64, ctx: &GazeContext) {
        let p = self.params;
        let from = self.last_px;
        self.target = self.choose_target(ctx);
        let to = self
            .target_point(ctx)
            .and_then(|q| project(ctx, q))
            .unwrap_or((ctx.cam.cx, ctx.cam.cy));
        let amp = ctx.cam.angle_between_deg(from, to).max(0.5);
        let vpeak = p.vmax_deg_s * (1.0 - (-amp / p.c_deg).exp());
        let dur = (1.875 * amp / vpeak).max(0.015);
        self.counters[1] += 1;
        self.phase = Phase::Saccade {
            id: self.counters[1],
            start_ns: t_ns,
            end_ns: t_ns + (dur * 1e9).round() as i64,
            from,
        };
    }

    /// Closes the event in progress at the end of a recording.
    pub fn finish(&mut self, t_ns: i64) {
        match self.phase {
            Phase::Fixation { id, start_ns, .. } if self.sum.2 > 0 => {
                let point = Some((
                    self.sum.0 / self.sum.2 as f64,
                    self.sum.1 / self.sum.2 as f64,
                ));
                self.events.push(EyeEvent {
                    kind: EventKind::Fixation,
                    id,
                    start_ns,
                    end_ns: t_ns.max(start_ns),
                    point,
                });
            }
            Phase::Saccade { id, start_ns, .. } => {
                self.events.push(EyeEvent {
                    kind: EventKind::Saccade,
                    id,
                    start_ns,
                    end_ns: t_ns.max(start_ns),
                    point: None,
                });
            }
            Phase::Blink { id, start_ns, .. } => {
                self.events.push(EyeEvent {
                    kind: EventKind::Blink,
                    id,
                    start_ns,
                    end_ns: t_ns.max(start_ns),
                    point: None,
                });
            }
            _ => {}
        }
    }
}
