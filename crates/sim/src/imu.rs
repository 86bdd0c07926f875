//! The head-worn IMU: the scene camera's rotation as Neon's IMU reports it, written to the
//! recording's `imu.csv` in the same axes and units as an imported Neon recording.
//!
//! * **Gyroscope**: the camera's angular velocity between consecutive 200 Hz poses (exact
//!   axis–angle of the relative rotation over the 5 ms step), sampled at Neon's 110 Hz by linear
//!   interpolation between the step midpoints, rotated into Neon's IMU axes
//!   ([`gazenav_data::imu`]: x right, y forward, z up; the camera is the IMU rotated by −102°
//!   about x), plus a constant bias per axis (N(0, 0.5 °/s), drawn once per recording) and white
//!   noise (0.11 °/s: the 0.015 °/s/√Hz noise density of a 9-axis MEMS IMU of Neon's class, TDK
//!   ICM-20948 datasheet, over ≈ 55 Hz bandwidth).
//! * **Accelerometer**: gravity only (the specific force of a head at rest, +1 g up, in the IMU's
//!   axes); the gait's linear accelerations are not modelled.
//! * **Quaternion** (w, x, y, z): the IMU's orientation in the simulator's world frame (x, y on
//!   the ground, z up), IMU → world.
//!
//! The noise has its own random stream, so adding the IMU changes no other file of a recording.

use crate::head::CameraPose;
use gazenav_data::imu::{camera_to_neon_imu, neon_imu_to_camera};
use gazenav_data::ImuSample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// IMU sampling rate, Hz (Neon).
pub const IMU_HZ: f64 = 110.0;
/// White gyroscope noise, deg/s (standard deviation per sample and axis).
pub const GYRO_NOISE_DPS: f64 = 0.11;
/// Standard deviation of the constant gyroscope bias per axis, deg/s.
pub const GYRO_BIAS_DPS: f64 = 0.5;

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Angular velocity (deg/s, in the camera's axes: x right, y down, z forward; right-handed, so
/// positive y turns the view to the right) that takes pose `a` to pose `b` in `dt` seconds.
pub fn angular_velocity(a: &CameraPose, b: &CameraPose, dt: f64) -> [f64; 3] {
    // R = Aᵀ B: b's axes in a's camera coordinates (column j = b's axis j).
    let (ax, bx) = ([a.right, a.down, a.fwd], [b.right, b.down, b.fwd]);
    let r = |i: usize, j: usize| dot(ax[i], bx[j]);
    let tr = r(0, 0) + r(1, 1) + r(2, 2);
    let v = [r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1)];
    let s = 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let theta = s.atan2(0.5 * (tr - 1.0));
    let k = if s > 1e-12 { theta / (2.0 * s) } else { 0.5 };
    v.map(|x| (k * x / dt).to_degrees())
}

/// Quaternion (w, x, y, z) of a rotation matrix given by its columns.
fn quaternion(c: [[f64; 3]; 3]) -> [f64; 4] {
    let m = |i: usize, j: usize| c[j][i];
    let tr = m(0, 0) + m(1, 1) + m(2, 2);
    let q = if tr > 0.0 {
        let s = 2.0 * (tr + 1.0).sqrt();
        [
            0.25 * s,
            (m(2, 1) - m(1, 2)) / s,
            (m(0, 2) - m(2, 0)) / s,
            (m(1, 0) - m(0, 1)) / s,
        ]
    } else if m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2) {
        let s = 2.0 * (1.0 + m(0, 0) - m(1, 1) - m(2, 2)).sqrt();
        [
            (m(2, 1) - m(1, 2)) / s,
            0.25 * s,
            (m(0, 1) + m(1, 0)) / s,
            (m(0, 2) + m(2, 0)) / s,
        ]
    } else if m(1, 1) > m(2, 2) {
        let s = 2.0 * (1.0 + m(1, 1) - m(0, 0) - m(2, 2)).sqrt();
        [
            (m(0, 2) - m(2, 0)) / s,
            (m(0, 1) + m(1, 0)) / s,
            0.25 * s,
            (m(1, 2) + m(2, 1)) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + m(2, 2) - m(0, 0) - m(1, 1)).sqrt();
        [
            (m(1, 0) - m(0, 1)) / s,
            (m(0, 2) + m(2, 0)) / s,
            (m(1, 2) + m(2, 1)) / s,
            0.25 * s,
        ]
    };
    if q[0] < 0.0 {
        q.map(|x| -x)
    } else {
        q
    }
}

/// Turns the camera poses of consecutive gaze samples into Neon-style IMU samples.
pub struct ImuSynth {
    rng: ChaCha8Rng,
    noise: Normal<f64>,
    bias: [f64; 3],
    /// Time and pose of the previous gaze sample.
    prev: Option<(i64, CameraPose)>,
    /// Midpoint time and angular velocity (camera axes) of the previous pose step.
    last: Option<(i64, [f64; 3])>,
    /// Index of the next IMU sample (at k / [`IMU_HZ`] s).
    next: u64,
}

impl ImuSynth {
    /// An IMU whose bias and noise come from `seed` (one stream, independent of the simulation's).
    pub fn new(seed: u64) -> ImuSynth {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(6);
        let b = Normal::new(0.0, GYRO_BIAS_DPS).expect("valid");
        let bias = [b.sample(&mut rng), b.sample(&mut rng), b.sample(&mut rng)];
        ImuSynth {
            rng,
            noise: Normal::new(0.0, GYRO_NOISE_DPS).expect("valid"),
            bias,
            prev: None,
            last: None,
            next: 0,
        }
    }

    fn t_of(k: u64) -> i64 {
        (k as f64 * 1e9 / IMU_HZ).round() as i64
    }

    /// Adds the camera pose of the gaze sample at `t_ns` (times increasing) and appends the IMU
    /// samples that are now due to `out`.
    pub fn push(&mut self, t_ns: i64, pose: &CameraPose, out: &mut Vec<ImuSample>) {
        let Some((t0, p0)) = self.prev.replace((t_ns, *pose)) else {
            return;
        };
        if t_ns <= t0 {
            return;
        }
        let w = angular_velocity(&p0, pose, (t_ns - t0) as f64 * 1e-9);
        let mid = t0 + (t_ns - t0) / 2;
        let (lt, lw) = self.last.unwrap_or((i64::MIN, w));
        while Self::t_of(self.next) <= mid {
            let t = Self::t_of(self.next);
            let a = if lt == i64::MIN || mid == lt {
                1.0
            } else {
                ((t - lt) as f64 / (mid - lt) as f64).clamp(0.0, 1.0)
            };
            let cam = [0, 1, 2].map(|k| lw[k] + a * (w[k] - lw[k]));
            let g = camera_to_neon_imu(cam);
            let gyro = [0, 1, 2].map(|k| g[k] + self.bias[k] + self.noise.sample(&mut self.rng));
            // Specific force at rest: +1 g along the world's up axis, in camera then IMU axes.
            let up = [0.0, 0.0, 1.0];
            let acc =
                camera_to_neon_imu([dot(up, pose.right), dot(up, pose.down), dot(up, pose.fwd)]);
            // IMU → world: each IMU axis through the camera into the world.
            let cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
                .map(|e| pose.to_world_dir(neon_imu_to_camera(e)));
            let q = quaternion(cols);
            out.push(ImuSample {
                t_ns: t,
                gyro_dps: gyro.map(|x| x as f32),
                acc_g: acc.map(|x| x as f32),
                quat_wxyz: q.map(|x| x as f32),
            });
            self.next += 1;
        }
        self.last = Some((mid, w));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_right_turn_is_positive_about_the_camera_down_axis() {
        // Yaw decreasing (turning right, world z up) at 30 °/s, pitched 10° down.
        let dt: f64 = 0.005;
        let a = CameraPose::new([0.0; 3], 0.3, 10f64.to_radians());
        let b = CameraPose::new([0.0; 3], 0.3 - (30.0 * dt).to_radians(), 10f64.to_radians());
        let w = angular_velocity(&a, &b, dt);
        // About the world's down axis, seen in a camera pitched down by 10°: down cos 10°,
        // forward sin 10° (the camera's forward axis points partly down).
        let c = 10f64.to_radians();
        assert!((w[1] - 30.0 * c.cos()).abs() < 1e-3, "{w:?}");
        assert!((w[2] - 30.0 * c.sin()).abs() < 1e-3, "{w:?}");
        assert!(w[0].abs() < 1e-3, "{w:?}");
    }

    #[test]
    fn samples_come_at_110_hz_and_the_gyro_reads_the_turn_in_imu_axes() {
        let mut imu = ImuSynth::new(3);
        let mut out = vec![];
        // Yaw right at 20 °/s for 2 s, level camera, 200 Hz poses.
        for i in 0..400i64 {
            let t = i * 5_000_000;
            let yaw = -(20.0 * t as f64 * 1e-9).to_radians();
            imu.push(t, &CameraPose::new([0.0; 3], yaw, 0.0), &mut out);
        }
        let n = out.len();
        assert!((218..=220).contains(&n), "{n} samples in 1.995 s");
        assert!(out.windows(2).all(|w| w[1].t_ns > w[0].t_ns));
        // A level camera's down axis is the IMU's −z rotated by 12°: the turn reads mostly as
        // negative z (clockwise seen from above), within bias and noise.
        let mean = |k: usize| out.iter().map(|s| s.gyro_dps[k] as f64).sum::<f64>() / n as f64;
        let want = camera_to_neon_imu([0.0, 20.0, 0.0]);
        for (k, w) in want.iter().enumerate() {
            assert!((mean(k) - w).abs() < 2.0, "axis {k}: {} vs {w}", mean(k));
        }
        assert!(want[2] < -19.0);
        // At rest the accelerometer reads 1 g, and the quaternion is a unit quaternion.
        for s in &out {
            let a = s.acc_g.map(f64::from);
            assert!((dot(a, a).sqrt() - 1.0).abs() < 1e-5);
            let q = s.quat_wxyz.map(f64::from);
            assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn quaternion_of_a_quarter_turn_about_z() {
        let q = quaternion([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (q[0] - h).abs() < 1e-12 && (q[3] - h).abs() < 1e-12,
            "{q:?}"
        );
    }
}
