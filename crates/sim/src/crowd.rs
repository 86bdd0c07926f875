//! The crowd: pedestrians with their looks and goals, kept at a target density in a window that
//! travels with the ego-walker. Pedestrians enter at the window's boundaries (or at a building
//! front, for cross traffic in the plaza) and leave when they walk out of it, so a scene can run
//! for minutes while the simulated population stays bounded.

use crate::geom::V2;
use crate::orca::{obstacle_agents, orca_velocities, OrcaAgent, OrcaParams};
use crate::scene::{Obstacle, Scene};
use crate::sfm::{boundary_force, driving_force, pair_force, SfmParams};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// What a pedestrian looks like to the renderer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Appearance {
    /// Body height, metres.
    pub height: f64,
    /// Shoulder width, metres.
    pub shoulder: f64,
    /// Shirt / jacket colour (linear RGB).
    pub top: [f32; 3],
    /// Trousers / skirt colour.
    pub bottom: [f32; 3],
    /// Skin tone.
    pub skin: [f32; 3],
    /// Hair colour.
    pub hair: [f32; 3],
    /// Phase of the gait cycle at t = 0, radians.
    pub gait_phase: f64,
}

/// One simulated pedestrian.
#[derive(Debug, Clone, PartialEq)]
pub struct Pedestrian {
    /// Persistent id, also the track id of its instances.
    pub id: u32,
    /// Position on the ground, metres.
    pub pos: V2,
    /// Velocity, m/s.
    pub vel: V2,
    /// Desired walking speed, m/s.
    pub desired_speed: f64,
    /// Desired walking direction (unit).
    pub dir: V2,
    /// Body radius for contacts, metres.
    pub radius: f64,
    /// How it is drawn: body size, colours and gait phase.
    pub look: Appearance,
    /// Which flow it belongs to.
    pub flow: usize,
}

/// A stream of pedestrians walking one way.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Flow {
    /// Walking direction (unit; along ±x, or ±y for cross traffic).
    pub dir: [f64; 2],
    /// Share of the crowd density.
    pub share: f64,
}

/// How many pedestrians walk where, how fast, and which model moves them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrowdConfig {
    /// Pedestrians per square metre of free space in the window.
    pub density: f64,
    /// The flows and their shares.
    pub flows: Vec<Flow>,
    /// Mean desired speed, m/s (Weidmann 1993 / Helbing et al. 2000: 1.34).
    pub speed_mean: f64,
    /// Standard deviation of desired speeds, m/s (0.26).
    pub speed_sd: f64,
    /// Window extent ahead of the ego, metres, along its mean walking direction.
    pub ahead_m: f64,
    /// Window extent behind the ego, metres.
    pub behind_m: f64,
    /// Social Force Model parameters (also the ego-walker's body forces under either model).
    pub sfm: SfmParams,
    /// Which model moves the pedestrians.
    #[serde(default)]
    pub model: CrowdModel,
}

/// The model that moves the pedestrians.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum CrowdModel {
    /// The Social Force Model ([`crate::sfm`]), the default.
    #[default]
    Sfm,
    /// ORCA ([`crate::orca`]).
    Orca(OrcaParams),
}

impl CrowdModel {
    /// `sfm` or `orca` (with the default ORCA parameters).
    pub fn by_name(name: &str) -> Option<CrowdModel> {
        match name {
            "sfm" => Some(CrowdModel::Sfm),
            "orca" => Some(CrowdModel::Orca(OrcaParams::default())),
            _ => None,
        }
    }
}

/// The pedestrians and what is needed to keep their number steady.
pub struct Crowd {
    /// Pedestrians, in order of id.
    pub peds: Vec<Pedestrian>,
    /// Density, flows and motion model it is kept to.
    pub cfg: CrowdConfig,
    next_id: u32,
    rng: ChaCha8Rng,
    order: Vec<usize>,
}

/// The ego-walker as the crowd sees it (pedestrians avoid it like anyone else).
#[derive(Debug, Clone, Copy)]
pub struct EgoBody {
    /// Position on the ground, metres.
    pub pos: V2,
    /// Velocity, m/s.
    pub vel: V2,
    /// Body radius for contacts, metres.
    pub radius: f64,
}

fn color(rng: &mut ChaCha8Rng, palette: &[[f32; 3]]) -> [f32; 3] {
    let c = palette[rng.random_range(0..palette.len())];
    let j = rng.random_range(0.8f32..1.15);
    [
        (c[0] * j).min(1.0),
        (c[1] * j).min(1.0),
        (c[2] * j).min(1.0),
    ]
}

impl Appearance {
    /// A random adult: heights N(1.71, 0.09) m, varied clothing.
    pub fn random(rng: &mut ChaCha8Rng) -> Appearance {
        let tops = [
            [0.15, 0.15, 0.17],
            [0.85, 0.85, 0.82],
            [0.65, 0.12, 0.12],
            [0.12, 0.25, 0.55],
            [0.20, 0.45, 0.25],
            [0.85, 0.65, 0.15],
            [0.45, 0.30, 0.55],
            [0.55, 0.55, 0.58],
            [0.90, 0.45, 0.55],
            [0.35, 0.25, 0.18],
        ];
        let bottoms = [
            [0.10, 0.12, 0.20],
            [0.18, 0.18, 0.18],
            [0.30, 0.35, 0.50],
            [0.55, 0.48, 0.35],
            [0.35, 0.30, 0.25],
        ];
        let skins = [
            [0.95, 0.80, 0.68],
            [0.85, 0.65, 0.50],
            [0.65, 0.45, 0.32],
            [0.42, 0.28, 0.20],
        ];
        let hairs = [
            [0.08, 0.06, 0.05],
            [0.30, 0.20, 0.12],
            [0.75, 0.62, 0.40],
            [0.60, 0.60, 0.60],
        ];
        let h = Normal::new(1.71f64, 0.09)
            .expect("valid")
            .sample(rng)
            .clamp(1.45, 2.0);
        Appearance {
            height: h,
            shoulder: rng.random_range(0.40..0.52) * h / 1.71,
            top: color(rng, &tops),
            bottom: color(rng, &bottoms),
            skin: color(rng, &skins),
            hair: color(rng, &hairs),
            gait_phase: rng.random_range(0.0..std::f64::consts::TAU),
        }
    }
}

impl Crowd {
    /// An empty crowd; call [`Crowd::populate`] to fill the window.
    pub fn new(cfg: CrowdConfig, rng: ChaCha8Rng) -> Crowd {
        Crowd {
            peds: Vec::new(),
            cfg,
            next_id: 1,
            rng,
            order: Vec::new(),
        }
    }

    fn desired_speed(&mut self) -> f64 {
        let n = Normal::new(self.cfg.speed_mean, self.cfg.speed_sd).expect("valid");
        n.sample(&mut self.rng).clamp(0.6, 2.1)
    }

    fn spawn(&mut self, flow: usize, pos: V2) {
        let dir = V2::new(self.cfg.flows[flow].dir[0], self.cfg.flows[flow].dir[1]).unit();
        let v0 = self.desired_speed();
        let look = Appearance::random(&mut self.rng);
        let id = self.next_id;
        self.next_id += 1;
        self.peds.push(Pedestrian {
            id,
            pos,
            vel: dir * v0,
            desired_speed: v0,
            dir,
            radius: 0.2 + 0.06 * look.shoulder / 0.46,
            look,
            flow,
        });
    }

    fn free(&self, p: V2, ego: &EgoBody, obstacles: &[Obstacle]) -> bool {
        self.peds.iter().all(|q| (q.pos - p).norm2() > 0.7 * 0.7)
            && (ego.pos - p).norm2() > 1.5 * 1.5
            && obstacles
                .iter()
                .all(|o| (o.pos - p).norm() > o.radius + 0.4)
    }

    /// The window's x range around the ego (`heading_x` = +1 or −1 for the ego's mean walking
    /// direction along the street, 0 when it crosses).
    pub fn window(&self, ego_x: f64, heading_x: f64) -> (f64, f64) {
        if heading_x > 0.0 {
            (ego_x - self.cfg.behind_m, ego_x + self.cfg.ahead_m)
        } else if heading_x < 0.0 {
            (ego_x - self.cfg.ahead_m, ego_x + self.cfg.behind_m)
        } else {
            let half = 0.5 * (self.cfg.ahead_m + self.cfg.behind_m);
            (ego_x - half, ego_x + half)
        }
    }

    fn target_count(&self, scene: &Scene, flow: usize, x0: f64, x1: f64) -> usize {
        let area = (x1 - x0) * 2.0 * (scene.half_width - 0.3);
        (self.cfg.density * area * self.cfg.flows[flow].share).round() as usize
    }

    /// Fills the window with pedestrians at the target density, spread uniformly.
    pub fn populate(&mut self, scene: &Scene, ego: &EgoBody, heading_x: f64) {
        let (x0, x1) = self.window(ego.pos.x, heading_x);
        let obstacles = scene.obstacles_in(x0 - 1.0, x1 + 1.0);
        for flow in 0..self.cfg.flows.len() {
            let n = self.target_count(scene, flow, x0, x1);
            let mut placed = 0;
            for _ in 0..n * 20 {
                if placed == n {
                    break;
                }
                let hw = scene.half_width - 0.4;
                let p = V2::new(
                    self.rng.random_range(x0..x1),
                    self.rng.random_range(-hw..hw),
                );
                if self.free(p, ego, &obstacles) {
                    self.spawn(flow, p);
                    placed += 1;
                }
            }
        }
    }

    /// Removes pedestrians that left the window and lets new ones in at its boundaries where a
    /// flow is below its target count (at most one per flow and step, where the entry is free).
    pub fn turnover(&mut self, scene: &Scene, ego: &EgoBody, heading_x: f64, window_speed: f64) {
        let (x0, x1) = self.window(ego.pos.x, heading_x);
        let hw = scene.half_width;
        self.peds.retain(|p| {
            let dir = p.dir;
            let out_x = p.pos.x < x0 - 1.0 || p.pos.x > x1 + 1.0;
            // Cross traffic leaves through the building front it walks towards (a doorway).
            let out_y = dir.y.abs() > 0.5 && p.pos.y * dir.y > hw - 0.6;
            !(out_x || out_y)
        });
        let obstacles = scene.obstacles_in(x0 - 1.0, x1 + 1.0);
        for flow in 0..self.cfg.flows.len() {
            let have = self.peds.iter().filter(|p| p.flow == flow).count();
            if have >= self.target_count(scene, flow, x0, x1) {
                continue;
            }
            let dir = self.cfg.flows[flow].dir;
            let y_range = hw - 0.4;
            let p = if dir[1].abs() > 0.5 {
                V2::new(self.rng.random_range(x0..x1), -dir[1].signum() * (hw - 0.7))
            } else {
                // Walkers faster than the window enter at its back, slower ones at its front.
                let along = dir[0] * self.cfg.speed_mean;
                let x = if along > window_speed {
                    x0 - 0.5
                } else {
                    x1 + 0.5
                };
                V2::new(x, self.rng.random_range(-y_range..y_range))
            };
            if self.free(p, ego, &obstacles) {
                self.spawn(flow, p);
            }
        }
    }

    /// Advances every pedestrian by `dt` seconds with the configured model, with the ego as one
    /// more walker to avoid. Neighbours are found by sorting on x, so a step costs
    /// O(n log n + n·k).
    pub fn step(&mut self, scene: &Scene, ego: &EgoBody, dt: f64) {
        let n = self.peds.len();
        self.order.clear();
        self.order.extend(0..n);
        let peds = &self.peds;
        self.order.sort_by(|&a, &b| {
            peds[a]
                .pos
                .x
                .total_cmp(&peds[b].pos.x)
                .then(peds[a].id.cmp(&peds[b].id))
        });
        match self.cfg.model {
            CrowdModel::Sfm => self.step_sfm(scene, ego, dt),
            CrowdModel::Orca(o) => self.step_orca(&o, scene, ego, dt),
        }
    }

    /// ORCA: new velocities from the current state, then positions moved by them.
    fn step_orca(&mut self, o: &OrcaParams, scene: &Scene, ego: &EgoBody, dt: f64) {
        let peds = &self.peds;
        if peds.is_empty() {
            return;
        }
        let agents: Vec<OrcaAgent> = peds
            .iter()
            .map(|q| OrcaAgent {
                pos: q.pos,
                vel: q.vel,
                radius: q.radius,
            })
            .collect();
        let mut pref = Vec::with_capacity(peds.len());
        for q in peds {
            let a = self.rng.random_range(0.0..std::f64::consts::TAU);
            let r = self.rng.random_range(0.0..o.perturbation.max(1e-12));
            pref.push((
                q.dir * q.desired_speed + V2::from_angle(a) * r,
                o.max_speed_factor * q.desired_speed,
            ));
        }
        let (xmin, xmax) = peds.iter().fold((f64::MAX, f64::MIN), |(l, h), q| {
            (l.min(q.pos.x), h.max(q.pos.x))
        });
        let obstacles = scene.obstacles_in(xmin - o.neighbour_dist, xmax + o.neighbour_dist);
        let mut others: Vec<OrcaAgent> = vec![OrcaAgent {
            pos: ego.pos,
            vel: ego.vel,
            radius: ego.radius,
        }];
        others.extend(obstacle_agents(&obstacles));
        let vel = orca_velocities(
            o,
            &agents,
            &pref,
            &self.order,
            &others,
            scene,
            xmin,
            xmax,
            dt,
        );
        for (ped, v) in self.peds.iter_mut().zip(vel) {
            ped.vel = v;
            ped.pos += v * dt;
        }
    }

    /// The Social Force Model, semi-implicit Euler.
    fn step_sfm(&mut self, scene: &Scene, ego: &EgoBody, dt: f64) {
        let p = self.cfg.sfm;
        let n = self.peds.len();
        let peds = &self.peds;
        let mut acc = vec![V2::ZERO; n];
        for (oi, &i) in self.order.iter().enumerate() {
            for &j in &self.order[oi + 1..] {
                let (a, b) = (&peds[i], &peds[j]);
                if b.pos.x - a.pos.x > p.cutoff {
                    break;
                }
                if (b.pos.y - a.pos.y).abs() > p.cutoff {
                    continue;
                }
                acc[i] += pair_force(&p, a.pos, a.vel, a.radius, b.pos, b.vel, b.radius);
                acc[j] += pair_force(&p, b.pos, b.vel, b.radius, a.pos, a.vel, a.radius);
            }
        }
        let (xmin, xmax) = peds.iter().fold((f64::MAX, f64::MIN), |(l, h), q| {
            (l.min(q.pos.x), h.max(q.pos.x))
        });
        let obstacles = if n > 0 {
            scene.obstacles_in(xmin - 2.0, xmax + 2.0)
        } else {
            vec![]
        };
        let noise = Normal::new(0.0, p.noise).expect("valid");
        for (i, ped) in self.peds.iter_mut().enumerate() {
            let mut a = acc[i] + driving_force(&p, ped.vel, ped.dir * ped.desired_speed);
            a += pair_force(
                &p, ped.pos, ped.vel, ped.radius, ego.pos, ego.vel, ego.radius,
            );
            let (d, nrm) = scene.nearest_wall(ped.pos);
            a += boundary_force(&p, d, nrm, ped.radius);
            a += obstacle_forces(&p, &obstacles, ped.pos, ped.radius);
            a += V2::new(noise.sample(&mut self.rng), noise.sample(&mut self.rng));
            ped.vel = (ped.vel + a * dt).clamp_norm(p.max_speed_factor * ped.desired_speed);
            ped.pos += ped.vel * dt;
        }
    }
}

/// Sum of the boundary forces of the obstacles near `pos`.
pub fn obstacle_forces(p: &SfmParams, obstacles: &[Obstacle], pos: V2, radius: f64) -> V2 {
    let mut a = V2::ZERO;
    for o in obstacles {
        let diff = pos - o.pos;
        let dc = diff.norm();
        if dc < 3.0 && dc > 1e-9 {
            a += boundary_force(p, dc - o.radius, diff * (1.0 / dc), radius);
        }
    }
    a
}
