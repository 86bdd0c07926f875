//! Odometry (Lee 2022's method (b), there from the car's OBD): the walker's speed and heading
//! are integrated into its pose in a fixed world frame, and every pedestrian's ego-frame ground
//! position is rotated by the heading and translated by the position at its frame.
//!
//! Here speed and heading come from the walker's position log (`positions.csv`, 200 Hz in the
//! simulator, UWB in a real set-up): both are central differences over `window_s`, which
//! averages out position noise. The camera's yaw is taken to be the walking heading: head turns
//! relative to the walking direction are not in a position log (they would come from the IMU),
//! so they show up as this method's error — see `docs/perception.md`.

use crate::ego::Pose2;
use gazenav_data::Position;

/// Odometry settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryConfig {
    /// Span of the central difference for speed and heading, seconds (0.25 s: a bit more than
    /// half a stride at walking cadence, so the gait's sway averages out).
    pub window_s: f64,
    /// Below this speed the heading is not updated (standing still has no direction), m/s.
    pub min_speed: f64,
}

impl Default for OdometryConfig {
    fn default() -> Self {
        OdometryConfig {
            window_s: 0.25,
            min_speed: 0.2,
        }
    }
}

/// One integrated odometry sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdoSample {
    /// Timestamp, ns.
    pub t_ns: i64,
    /// Integrated pose.
    pub pose: Pose2,
    /// Speed used for the step after this sample, m/s.
    pub speed: f64,
}

/// Speed (m/s) and heading (radians) at every sample of a position log.
pub fn speed_and_heading(pos: &[Position], cfg: &OdometryConfig) -> Vec<(f64, f64)> {
    let n = pos.len();
    let mut out = Vec::with_capacity(n);
    let half_ns = (cfg.window_s * 0.5e9) as i64;
    let (mut lo, mut hi) = (0usize, 0usize);
    let mut heading = 0.0;
    let mut have_heading = false;
    for i in 0..n {
        let t = pos[i].t_ns;
        while pos[lo].t_ns < t - half_ns {
            lo += 1;
        }
        while hi + 1 < n && pos[hi + 1].t_ns <= t + half_ns {
            hi += 1;
        }
        let (a, b) = (&pos[lo], &pos[hi.max(i)]);
        let dt = (b.t_ns - a.t_ns) as f64 * 1e-9;
        let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
        let speed = if dt > 0.0 {
            (dx * dx + dy * dy).sqrt() / dt
        } else {
            0.0
        };
        if (speed >= cfg.min_speed || !have_heading) && (dx != 0.0 || dy != 0.0) {
            heading = dy.atan2(dx);
            have_heading = true;
        }
        out.push((speed, heading));
    }
    out
}

/// Integrates speed × heading from the first position: `p(k+1) = p(k) + v(k)·Δt·(cos θ, sin θ)`,
/// with the midpoint heading of the step. Returns one sample per position.
pub fn integrate_positions(pos: &[Position], cfg: &OdometryConfig) -> Vec<OdoSample> {
    let sh = speed_and_heading(pos, cfg);
    let mut out = Vec::with_capacity(pos.len());
    let Some(first) = pos.first() else { return out };
    let mut p = Pose2 {
        x: first.x_m,
        y: first.y_m,
        yaw: sh[0].1,
    };
    for i in 0..pos.len() {
        p.yaw = sh[i].1;
        out.push(OdoSample {
            t_ns: pos[i].t_ns,
            pose: p,
            speed: sh[i].0,
        });
        if i + 1 < pos.len() {
            let dt = (pos[i + 1].t_ns - pos[i].t_ns) as f64 * 1e-9;
            let v = 0.5 * (sh[i].0 + sh[i + 1].0);
            let d = wrap(sh[i + 1].1 - sh[i].1);
            let th = sh[i].1 + 0.5 * d;
            p.x += v * dt * th.cos();
            p.y += v * dt * th.sin();
        }
    }
    out
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The pose at `t_ns`, linearly interpolated between samples (yaw along the shorter way);
/// `None` outside the log.
pub fn pose_at(track: &[OdoSample], t_ns: i64) -> Option<Pose2> {
    let (first, last) = (track.first()?, track.last()?);
    if t_ns < first.t_ns || t_ns > last.t_ns {
        return None;
    }
    let k = track.partition_point(|s| s.t_ns <= t_ns);
    if k >= track.len() {
        return Some(last.pose);
    }
    let (a, b) = (&track[k - 1], &track[k]);
    let f = (t_ns - a.t_ns) as f64 / (b.t_ns - a.t_ns) as f64;
    Some(Pose2 {
        x: a.pose.x + f * (b.pose.x - a.pose.x),
        y: a.pose.y + f * (b.pose.y - a.pose.y),
        yaw: a.pose.yaw + f * wrap(b.pose.yaw - a.pose.yaw),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A walk: 4 s straight along +x at 1.2 m/s, then a left quarter circle of radius 3 m,
    /// then 3 s along +y, sampled at 200 Hz.
    fn walk() -> Vec<(i64, [f64; 2], f64)> {
        let v = 1.2;
        let arc = std::f64::consts::FRAC_PI_2 * 3.0 / v;
        let total = 4.0 + arc + 3.0;
        (0..=(total * 200.0) as i64)
            .map(|k| {
                let t = k as f64 / 200.0;
                let (p, h) = if t <= 4.0 {
                    ([v * t, 0.0], 0.0)
                } else if t <= 4.0 + arc {
                    let a = v * (t - 4.0) / 3.0;
                    ([4.8 + 3.0 * a.sin(), 3.0 - 3.0 * a.cos()], a)
                } else {
                    (
                        [7.8, 3.0 + v * (t - 4.0 - arc)],
                        std::f64::consts::FRAC_PI_2,
                    )
                };
                (k * 5_000_000, p, h)
            })
            .collect()
    }

    #[test]
    fn constructed_walk_is_integrated_and_places_a_static_point() {
        let w = walk();
        let pos: Vec<Position> = w
            .iter()
            .map(|&(t, p, _)| Position {
                t_ns: t,
                x_m: p[0],
                y_m: p[1],
            })
            .collect();
        let track = integrate_positions(&pos, &OdometryConfig::default());
        let end = track.last().unwrap().pose;
        let truth = w.last().unwrap().1;
        // The central difference cuts the corners of the arc by a few millimetres.
        assert!(
            (end.x - truth[0]).hypot(end.y - truth[1]) < 0.03,
            "{end:?} vs {truth:?}"
        );
        for (s, &(_, p, h)) in track.iter().zip(&w).step_by(97) {
            assert!(
                (s.pose.x - p[0]).hypot(s.pose.y - p[1]) < 0.03,
                "{s:?} vs {p:?}"
            );
            assert!(wrap(s.pose.yaw - h).abs() < 0.05, "{s:?} heading {h}");
        }
        // A static world point seen from every pose (in the true ego frame) lands in one place.
        let landmark = [6.0, 6.0];
        for &(t, p, h) in w.iter().step_by(50) {
            let truth = Pose2 {
                x: p[0],
                y: p[1],
                yaw: h,
            };
            let local = truth.to_ego(landmark);
            let est = pose_at(&track, t).unwrap().to_world(local);
            assert!(
                (est[0] - landmark[0]).hypot(est[1] - landmark[1]) < 0.2,
                "t {t}: {est:?}"
            );
        }
        assert!(pose_at(&track, -1).is_none());
    }
}
