//! The head-mounted scene camera: its pose follows the walking direction, turns partly towards
//! what the eyes look at, and bobs with the gait.

use crate::ego::EgoState;
use crate::geom::{wrap_angle, V2};

/// A camera pose in the world: position (metres, z up) and orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Optical centre, world metres.
    pub pos: [f64; 3],
    /// Right axis (camera x).
    pub right: [f64; 3],
    /// Down axis (camera y).
    pub down: [f64; 3],
    /// Forward axis (camera z).
    pub fwd: [f64; 3],
    /// Yaw, radians from +x.
    pub yaw: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl CameraPose {
    /// A pose from position, yaw (radians from +x, counter-clockwise) and pitch (radians, down positive).
    pub fn new(pos: [f64; 3], yaw: f64, pitch: f64) -> CameraPose {
        let (cy, sy, cp, sp) = (yaw.cos(), yaw.sin(), pitch.cos(), pitch.sin());
        let fwd = [cy * cp, sy * cp, -sp];
        let right = [sy, -cy, 0.0];
        // down = fwd × right, so that (right, down, fwd) is right-handed.
        let down = [
            fwd[1] * right[2] - fwd[2] * right[1],
            fwd[2] * right[0] - fwd[0] * right[2],
            fwd[0] * right[1] - fwd[1] * right[0],
        ];
        CameraPose {
            pos,
            right,
            down,
            fwd,
            yaw,
        }
    }

    /// World point → camera coordinates (x right, y down, z forward).
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let d = [p[0] - self.pos[0], p[1] - self.pos[1], p[2] - self.pos[2]];
        [dot(d, self.right), dot(d, self.down), dot(d, self.fwd)]
    }

    /// Camera-frame direction → world direction.
    pub fn to_world_dir(&self, c: [f64; 3]) -> [f64; 3] {
        let mut o = [0.0; 3];
        for (k, v) in o.iter_mut().enumerate() {
            *v = self.right[k] * c[0] + self.down[k] * c[1] + self.fwd[k] * c[2];
        }
        o
    }
}

/// Head and gait parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeadParams {
    /// Eye/camera height while standing, metres.
    pub height_m: f64,
    /// Camera pitch, degrees down.
    pub pitch_deg: f64,
    /// Share of the gaze eccentricity the head turns through.
    pub gain: f64,
    /// Time constant of head turns, s.
    pub tau: f64,
    /// Time constant with which the head's reference direction follows the walking direction, s.
    pub yaw_tau: f64,
    /// Largest head turn relative to the walking direction, degrees.
    pub max_turn_deg: f64,
    /// Vertical bob amplitude, metres (≈ 2–3 cm in walking).
    pub bob_m: f64,
    /// Yaw sway at the stride frequency, degrees.
    pub sway_deg: f64,
}

/// The head's state: turn relative to the walking direction and gait phase.
#[derive(Debug, Clone)]
pub struct Head {
    /// Camera height and pitch, head-turn dynamics and gait bob and sway.
    pub params: HeadParams,
    /// Head yaw relative to the walking direction, radians.
    pub turn: f64,
    /// Step phase, radians (one step per 2π).
    pub step_phase: f64,
    /// The head's reference direction: the walking direction, low-pass filtered because the
    /// head is stabilised in yaw while the body steers (τ = `yaw_tau`), radians.
    pub base_yaw: Option<f64>,
}

impl Head {
    /// A head looking straight ahead.
    pub fn new(params: HeadParams) -> Head {
        Head {
            params,
            turn: 0.0,
            step_phase: 0.0,
            base_yaw: None,
        }
    }

    /// Advances by `dt`: turns towards the gaze target at world azimuth `gaze_yaw` (if any) and
    /// steps the gait at the cadence of the current speed.
    pub fn update(&mut self, ego: &EgoState, gaze_yaw: Option<f64>, dt: f64) {
        let p = self.params;
        let base = self.base_yaw.get_or_insert(ego.heading);
        *base = wrap_angle(*base + wrap_angle(ego.heading - *base) * (dt / p.yaw_tau).min(1.0));
        let base = *base;
        let target = match gaze_yaw {
            // Small gaze shifts are made by the eyes alone; the head takes its share of the
            // eccentricity beyond about 15° (Freedman 2008, eye–head coordination).
            Some(a) => {
                let e = wrap_angle(a - base);
                (p.gain * e.signum() * (e.abs() - 15f64.to_radians()).max(0.0))
                    .clamp(-p.max_turn_deg.to_radians(), p.max_turn_deg.to_radians())
            }
            None => 0.0,
        };
        self.turn += (target - self.turn) * (dt / p.tau).min(1.0);
        let speed = ego.vel.norm();
        // Step frequency grows with speed: ≈ 1.8 Hz at 1.2 m/s, 2.1 Hz at 1.6 m/s.
        let f_step = if speed > 0.2 { 0.9 + 0.75 * speed } else { 0.0 };
        self.step_phase += std::f64::consts::TAU * f_step * dt;
    }

    /// The camera pose for the ego's position now.
    pub fn pose(&self, ego_pos: V2, ego: &EgoState) -> CameraPose {
        let p = self.params;
        let bob = p.bob_m * self.step_phase.cos();
        let sway = p.sway_deg.to_radians() * (0.5 * self.step_phase).sin();
        let pitch = p.pitch_deg.to_radians() + 0.006 * (self.step_phase + 0.6).cos();
        let base = self.base_yaw.unwrap_or(ego.heading);
        CameraPose::new(
            [ego_pos.x, ego_pos.y, p.height_m + bob],
            base + self.turn + sway,
            pitch,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_axes_are_right_handed_and_look_ahead() {
        let c = CameraPose::new([0.0, 0.0, 1.6], 0.0, 0.0);
        let p = c.to_camera([5.0, 1.0, 1.6]);
        assert!(
            p[2] > 4.9 && p[0] < 0.0,
            "a point to the left (+y) is at negative camera x: {p:?}"
        );
        let q = c.to_camera([5.0, 0.0, 0.0]);
        assert!(q[1] > 0.0, "the ground is below: {q:?}");
    }
}
