//! Steering labels from the expert's commands (`actions.csv`), for imitation learning.
//!
//! The label of a control step is `s = wrap(cmd_heading − heading) / θ_max`. Every scripted
//! behaviour steers with [`turn_towards`](crate::behaviour::steer::turn_towards) from the actual
//! heading over [`LEAD_S`], so a command never points more than `θ_max = rate · LEAD_S` from the
//! heading: 18° for Following (60°/s), 21° for Overtaking (70°/s) and 45° for Crossing (the faster
//! of its reaction and return rates, 150°/s by default). So `|s| ≤ 1` by construction; the clamp
//! only removes rounding. A frame's label is that of the last control step at or before it
//! ([`gazenav_data::actions::action_at`]).

use crate::behaviour::steer::LEAD_S;
use crate::behaviour::{following, overtaking};
use crate::config::{BehaviourParams, SimConfig};
use crate::geom::wrap_angle;
use gazenav_data::actions::action_at;
use gazenav_data::{Action, FrameStamp, Recording};

/// θ_max of a behaviour, radians: the largest angle its command can point from the heading
/// (its fastest turn rate times [`LEAD_S`]).
pub fn steer_scale_rad(b: &BehaviourParams) -> f64 {
    let rate_deg_s = match b {
        BehaviourParams::Following(_) => following::TURN_RATE_DEG_S,
        BehaviourParams::Overtaking(_) => overtaking::TURN_RATE_DEG_S,
        BehaviourParams::Crossing(p) => p.react_rate_deg_s.max(p.return_rate_deg_s),
    };
    rate_deg_s.to_radians() * LEAD_S
}

/// θ_max of a simulated recording (from its `meta.json` `source.config`); None for a recording
/// that does not come from the simulator.
pub fn recording_steer_scale(rec: &Recording) -> Option<f64> {
    let cfg: SimConfig = serde_json::from_value(rec.meta.source.get("config")?.clone()).ok()?;
    Some(steer_scale_rad(&cfg.behaviour))
}

/// The steering label of one command, `wrap(cmd_heading − heading) / θ_max` clamped to
/// [−1, 1] (`theta_max_rad` from [`steer_scale_rad`]).
pub fn steering_label(a: &Action, theta_max_rad: f64) -> f64 {
    (wrap_angle(a.cmd_heading_rad - a.heading_rad) / theta_max_rad).clamp(-1.0, 1.0)
}

/// The expert's label of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameLabel {
    /// Steering in [−1, 1] ([`steering_label`]).
    pub steer: f64,
    /// Commanded speed, m/s (the shadow speed of a steering-only policy).
    pub speed_mps: f64,
    /// Controller mode (`Controller::mode`).
    pub mode: u8,
    /// Time of the control step the label comes from, ns.
    pub action_t_ns: i64,
}

/// The label of every frame: from the last action at or before the frame's time; None for
/// frames before the first action (or all frames when `actions` is empty).
pub fn frame_labels(
    frames: &[FrameStamp],
    actions: &[Action],
    theta_max_rad: f64,
) -> Vec<Option<FrameLabel>> {
    frames
        .iter()
        .map(|f| {
            action_at(actions, f.t_ns).map(|a| FrameLabel {
                steer: steering_label(a, theta_max_rad),
                speed_mps: a.cmd_speed_mps,
                mode: a.mode,
                action_t_ns: a.t_ns,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviour::crossing::CrossingParams;
    use std::f64::consts::PI;

    fn act(t_ns: i64, heading: f64, cmd: f64) -> Action {
        Action {
            t_ns,
            heading_rad: heading,
            cmd_heading_rad: cmd,
            cmd_speed_mps: 1.0,
            mode: (t_ns % 2) as u8,
        }
    }

    #[test]
    fn steer_scales_are_rate_times_lead() {
        let deg = |b| steer_scale_rad(&b).to_degrees();
        let f = BehaviourParams::Following(Default::default());
        let o = BehaviourParams::Overtaking(Default::default());
        let c = BehaviourParams::Crossing(CrossingParams::default());
        assert!((deg(f) - 18.0).abs() < 1e-9);
        assert!((deg(o) - 21.0).abs() < 1e-9);
        assert!((deg(c) - 45.0).abs() < 1e-9);
        let slow = BehaviourParams::Crossing(CrossingParams {
            react_rate_deg_s: 50.0,
            return_rate_deg_s: 100.0,
            ..Default::default()
        });
        assert!((deg(slow) - 30.0).abs() < 1e-9);
    }

    #[test]
    fn steering_label_wraps_scales_and_clamps() {
        let th = 20f64.to_radians();
        let s = |h: f64, c: f64| steering_label(&act(0, h, c), th);
        assert!((s(0.0, 10f64.to_radians()) - 0.5).abs() < 1e-12);
        assert!((s(0.3, 0.3 - 20f64.to_radians()) + 1.0).abs() < 1e-12);
        // Across ±π: 179° → −179° is a 2° left turn.
        assert!((s(179f64.to_radians(), -179f64.to_radians()) - 0.1).abs() < 1e-9);
        assert_eq!(s(0.0, PI / 2.0), 1.0);
        assert_eq!(s(0.0, -PI / 2.0), -1.0);
    }

    #[test]
    fn frame_labels_take_the_last_action_at_or_before_the_frame() {
        let th = 0.5;
        let actions = [act(10, 0.0, 0.1), act(30, 0.0, -0.2), act(50, 0.0, 0.4)];
        let frames: Vec<FrameStamp> = [5, 10, 29, 30, 49, 90]
            .iter()
            .enumerate()
            .map(|(i, &t_ns)| FrameStamp {
                index: i as u32,
                t_ns,
            })
            .collect();
        let l = frame_labels(&frames, &actions, th);
        assert_eq!(l[0], None);
        let t: Vec<i64> = l[1..].iter().map(|x| x.unwrap().action_t_ns).collect();
        assert_eq!(t, [10, 10, 30, 30, 50]);
        assert!((l[3].unwrap().steer + 0.4).abs() < 1e-12);
        assert_eq!(l[3].unwrap().mode, 0);
        assert!(frame_labels(&frames, &[], th).iter().all(Option::is_none));
    }
}
