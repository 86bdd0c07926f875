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

pub use gazenav_data::imu::{camera_to_neon_imu, neon_imu_to_camera, NEON_SCENE_TO_IMU_DEG};

/// The head's angular velocity over time, in the scene camera's axes.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadRotation {
    /// Timestamps, ns, increasing.
    t_ns: Vec<i64>,
    /// Angular velocity at each timestamp, deg/s, camera axes (x right, y down, z forward).
    omega: Vec<[f64; 3]>,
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

    /// First and last timestamp of the stream, ns.
    pub fn span(&self) -> (i64, i64) {
        (
            self.t_ns[0],
            *self.t_ns.last().expect("at least two samples"),
        )
    }

    /// Share of the interval `[t0, t1]` that the stream's span covers (0 when they do not
    /// overlap, e.g. an IMU on another clock).
    pub fn coverage(&self, t0: i64, t1: i64) -> f64 {
        let (a, b) = self.span();
        if t1 <= t0 {
            return if (a..=b).contains(&t0) { 1.0 } else { 0.0 };
        }
        let overlap = (t1.min(b) - t0.max(a)).max(0);
        overlap as f64 / (t1 - t0) as f64
    }

    /// Velocity (deg/s) that the head's rotation at time `t` gives gaze direction `a` in the
    /// world, in the components of [`crate::velocity::Velocity`]: horizontal (along the azimuth,
    /// = ḣ·cos v) and vertical.
    pub fn gaze_velocity_dps(&self, a: &Angles, t: i64) -> (f64, f64) {
        let w = self.at(t);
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
        (dot(c, eh), dot(c, ev))
    }

    /// How far the head's rotation between `t0` and `t1` moves gaze direction `a` in the world,
    /// degrees: (horizontal, scaled like the eye's own displacement; vertical).
    pub fn gaze_shift_deg(&self, a: &Angles, t0: i64, t1: i64) -> (f64, f64) {
        let dt = (t1 - t0) as f64 * 1e-9;
        let (h, v) = self.gaze_velocity_dps(a, t0 + (t1 - t0) / 2);
        (h * dt, v * dt)
    }

    /// Gaze-in-world velocity of a sample: its eye-in-head velocity plus the head's rotation at
    /// its direction ([`Self::gaze_velocity_dps`]).
    pub fn compensate(
        &self,
        pt: &crate::velocity::Point,
        vel: crate::velocity::Velocity,
    ) -> crate::velocity::Velocity {
        let (h, v) = self.gaze_velocity_dps(&pt.ang, pt.t_ns);
        crate::velocity::Velocity {
            h: vel.h + h,
            v: vel.v + v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
