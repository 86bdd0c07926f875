//! Head rotation from an IMU, for gaze-in-world velocities on head-free (walking) recordings.
//!
//! A head-worn tracker measures the eye in the head (scene-camera) frame. When the head turns by
//! an angular velocity ω (expressed in the camera frame), the gaze direction u moves in the
//! world at du/dt + ω × u: gaze-in-world velocity = eye-in-head velocity + the head's rotation
//! seen at the gaze direction. While the eye holds a world point and the head turns
//! (vestibulo-ocular reflex) the two cancel, so the compensated trace shows a fixation rather than
//! a pursuit or a string of saccades.
//!
//! Neon's gyroscope reports deg/s in the IMU's axes (x right, y forward, z up); the scene camera
//! (x right, y down, z forward) is rotated from them by −102° about x (90° plus the camera's 12°
//! downward tilt; Pupil Labs, "IMU transformations", `transform_scene_to_imu`).

use crate::angles::Angles;
use gazenav_data::{DataError, ImuSample, Result};
use std::path::Path;

/// Reads an IMU CSV: Neon's Cloud export (`timestamp [ns]`, `gyro x [deg/s]`, …) or a
/// recording's `imu.csv` (`t_ns,gyro_x_dps,…`); only time and gyroscope are used (the other
/// fields are zero). Errors name the file and line.
pub fn read_imu_csv(path: &Path) -> Result<Vec<ImuSample>> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(|c| c.trim().to_ascii_lowercase())
        .collect();
    let find = |names: &[&str]| {
        header
            .iter()
            .position(|c| names.contains(&c.as_str()))
            .ok_or_else(|| DataError::line(path, 1, format!("no {} column", names[0])))
    };
    let cols = [
        find(&["t_ns", "timestamp [ns]"])?,
        find(&["gyro_x_dps", "gyro x [deg/s]"])?,
        find(&["gyro_y_dps", "gyro y [deg/s]"])?,
        find(&["gyro_z_dps", "gyro z [deg/s]"])?,
    ];
    let mut out = vec![];
    for (i, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let n = i + 2;
        let p: Vec<&str> = l.split(',').collect();
        let get = |c: usize| -> Result<f64> {
            let s = p.get(c).map(|s| s.trim()).unwrap_or("");
            s.parse::<f64>().map_err(|_| {
                DataError::line(path, n, format!("field {}: cannot parse {s:?}", header[c]))
            })
        };
        let t: i64 = {
            let s = p.get(cols[0]).map(|s| s.trim()).unwrap_or("");
            s.parse().map_err(|_| {
                DataError::line(
                    path,
                    n,
                    format!("field {}: cannot parse {s:?}", header[cols[0]]),
                )
            })?
        };
        out.push(ImuSample {
            t_ns: t,
            gyro_dps: [
                get(cols[1])? as f32,
                get(cols[2])? as f32,
                get(cols[3])? as f32,
            ],
            acc_g: [0.0; 3],
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
        });
    }
    Ok(out)
}

/// Rotation of Neon's scene camera relative to its IMU about the x axis, degrees.
pub const NEON_SCENE_TO_IMU_DEG: f64 = -102.0;

/// The head's angular velocity over time, in the scene camera's axes.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadRotation {
    /// Timestamps, ns, increasing.
    t_ns: Vec<i64>,
    /// Angular velocity at each timestamp, deg/s, camera axes (x right, y down, z forward).
    omega: Vec<[f64; 3]>,
}

/// Neon IMU axes → scene camera axes (the inverse of Pupil Labs' scene → IMU rotation).
pub fn neon_imu_to_camera(g: [f64; 3]) -> [f64; 3] {
    let th = NEON_SCENE_TO_IMU_DEG.to_radians();
    let (c, s) = (th.cos(), th.sin());
    // imu = Rx(θ) · cam, so cam = Rx(θ)ᵀ · imu.
    [g[0], c * g[1] + s * g[2], -s * g[1] + c * g[2]]
}

/// Scene camera axes → Neon IMU axes.
pub fn camera_to_neon_imu(c: [f64; 3]) -> [f64; 3] {
    let th = NEON_SCENE_TO_IMU_DEG.to_radians();
    let (co, s) = (th.cos(), th.sin());
    [c[0], co * c[1] - s * c[2], s * c[1] + co * c[2]]
}

impl HeadRotation {
    /// From Neon IMU samples (gyroscope in the IMU's axes). None if there are fewer than two.
    pub fn from_neon_imu(imu: &[ImuSample]) -> Option<HeadRotation> {
        if imu.len() < 2 {
            return None;
        }
        let mut t_ns = Vec::with_capacity(imu.len());
        let mut omega = Vec::with_capacity(imu.len());
        for s in imu {
            if t_ns.last().is_some_and(|t| *t >= s.t_ns) {
                continue;
            }
            let g = s.gyro_dps.map(f64::from);
            t_ns.push(s.t_ns);
            omega.push(neon_imu_to_camera(g));
        }
        Some(HeadRotation { t_ns, omega })
    }

    /// Angular velocity (deg/s, camera axes) at `t`: linear interpolation, held constant beyond
    /// the first and last sample.
    pub fn at(&self, t: i64) -> [f64; 3] {
        let i = self.t_ns.partition_point(|x| *x <= t);
        if i == 0 {
            return self.omega[0];
        }
        if i == self.t_ns.len() {
            return self.omega[i - 1];
        }
        let (t0, t1) = (self.t_ns[i - 1], self.t_ns[i]);
        let w = (t - t0) as f64 / (t1 - t0) as f64;
        let (a, b) = (self.omega[i - 1], self.omega[i]);
        [0, 1, 2].map(|k| a[k] + w * (b[k] - a[k]))
    }

    /// How far the head's rotation between `t0` and `t1` moves gaze direction `a` in the world,
    /// degrees: (horizontal, scaled like the eye's own displacement; vertical).
    pub fn gaze_shift_deg(&self, a: &Angles, t0: i64, t1: i64) -> (f64, f64) {
        let w = self.at(t0 + (t1 - t0) / 2);
        let dt = (t1 - t0) as f64 * 1e-9;
        let (h, v) = (a.h.to_radians(), a.v.to_radians());
        let u = [v.cos() * h.sin(), v.sin(), v.cos() * h.cos()];
        // ω × u, deg/s on the unit sphere.
        let c = [
            w[1] * u[2] - w[2] * u[1],
            w[2] * u[0] - w[0] * u[2],
            w[0] * u[1] - w[1] * u[0],
        ];
        let eh = [h.cos(), 0.0, -h.sin()];
        let ev = [-v.sin() * h.sin(), v.cos(), -v.sin() * h.cos()];
        let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
        (dot(c, eh) * dt, dot(c, ev) * dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_round_trip_and_forward_is_tilted_down() {
        let c = [0.3, -1.2, 2.0];
        let back = neon_imu_to_camera(camera_to_neon_imu(c));
        assert!((0..3).all(|k| (back[k] - c[k]).abs() < 1e-12));
        // The camera's forward axis is the IMU's forward (y) tilted 12° down (−z).
        let f = camera_to_neon_imu([0.0, 0.0, 1.0]);
        assert!((f[1] - 12f64.to_radians().cos()).abs() < 1e-12, "{f:?}");
        assert!((f[2] + 12f64.to_radians().sin()).abs() < 1e-12, "{f:?}");
    }

    #[test]
    fn a_head_turn_cancels_the_eyes_counter_rotation() {
        // The head yaws right at 30 °/s about the camera's down axis; a world point straight
        // ahead moves left in the camera at 30 °/s: the compensated shift is its opposite.
        let imu: Vec<ImuSample> = [0i64, 10_000_000, 20_000_000]
            .iter()
            .map(|&t| ImuSample {
                t_ns: t,
                gyro_dps: camera_to_neon_imu([0.0, 30.0, 0.0]).map(|v| v as f32),
                acc_g: [0.0; 3],
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            })
            .collect();
        let head = HeadRotation::from_neon_imu(&imu).unwrap();
        let a = Angles {
            h: 0.0,
            v: 0.0,
            metric: 1.0,
        };
        let (dx, dy) = head.gaze_shift_deg(&a, 0, 10_000_000);
        assert!((dx - 0.3).abs() < 1e-5 && dy.abs() < 1e-6, "{dx} {dy}");
    }
}
