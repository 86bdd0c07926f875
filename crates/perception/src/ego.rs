//! Ego-motion of the camera between frames and its integration into poses in a fixed world
//! frame (Lee 2022's two ways: (a) sparse optical flow, (b) odometry — see [`crate::odometry`]).
//!
//! From a [`GridFlow`], following Lee's (2022) split:
//! - the **horizontal** component is the camera's rotation, read in image coordinates: every
//!   measured vector's two ends are turned into rays in the levelled ego frame and the change of
//!   their azimuth is taken; a yaw rotation changes every azimuth by the same angle whatever the
//!   depth, while forward motion moves points on the left and right apart symmetrically, so the
//!   **median** azimuth change is the yaw increment;
//! - the **vertical** component is forward motion, read in world coordinates: vectors whose ends
//!   both lie on the ground within `max_ground_range_m` are localised on the ground plane at
//!   both frames, and the displacement that maps the next ground point, rotated back by the yaw
//!   increment, onto the previous one is the camera's translation (median per axis).

use crate::flow::GridFlow;
use crate::ground::GroundCamera;

/// A camera pose on the ground plane: position (metres) and yaw (radians, counter-clockwise
/// from world +x), in a fixed world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose2 {
    /// World x, metres.
    pub x: f64,
    /// World y, metres.
    pub y: f64,
    /// Heading of the camera's forward axis, radians.
    pub yaw: f64,
}

impl Pose2 {
    /// Ego-frame ground point (X forward, Y left) → world.
    pub fn to_world(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }

    /// World point → ego frame.
    pub fn to_ego(&self, w: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (w[0] - self.x, w[1] - self.y);
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// The pose after moving by `m`, expressed in this pose's ego frame.
    pub fn compose(&self, m: &EgoMotion) -> Pose2 {
        let p = self.to_world([m.forward_m, m.left_m]);
        Pose2 {
            x: p[0],
            y: p[1],
            yaw: self.yaw + m.yaw_rad,
        }
    }
}

/// Camera motion from one frame to the next, in the first frame's ego frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EgoMotion {
    /// Forward translation, metres.
    pub forward_m: f64,
    /// Translation to the left, metres.
    pub left_m: f64,
    /// Yaw increment, radians (positive: turning left).
    pub yaw_rad: f64,
    /// Vectors used for the rotation.
    pub n_rotation: usize,
    /// Vectors used for the translation.
    pub n_translation: usize,
}

/// Settings for turning grid flow into ego-motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoConfig {
    /// Only ground points closer than this give translation (beyond, one pixel is decimetres).
    pub max_ground_range_m: f64,
    /// Use interpolated cells too (default false: only measured vectors).
    pub use_filled: bool,
}

impl Default for EgoConfig {
    fn default() -> Self {
        EgoConfig {
            max_ground_range_m: 12.0,
            use_filled: false,
        }
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Ego-motion from grid flow (see the module documentation). `None` when no vector is usable;
/// a frame pair with rotation but no ground vectors gets zero translation.
pub fn ego_motion_from_flow(
    flow: &GridFlow,
    gc: &GroundCamera,
    cfg: &EgoConfig,
) -> Option<EgoMotion> {
    let vecs: Vec<((f64, f64), (f64, f64))> = if cfg.use_filled {
        flow.cells
            .iter()
            .filter_map(|c| c.d.map(|d| (c.p, d)))
            .collect()
    } else {
        flow.measured_vectors()
    };
    let mut dyaw = Vec::new();
    // Flow points have pixel centres at integers; the camera model's pixel (u, v) has its
    // origin at the top-left corner of the top-left pixel, so centres are at +0.5.
    let vecs: Vec<((f64, f64), (f64, f64))> = vecs
        .into_iter()
        .map(|(p, d)| ((p.0 + 0.5, p.1 + 0.5), d))
        .collect();
    for &(p, d) in &vecs {
        let a = gc.pixel_ray_ego(p.0, p.1);
        let b = gc.pixel_ray_ego(p.0 + d.0, p.1 + d.1);
        let az = |r: [f64; 3]| r[1].atan2(r[0]);
        let mut da = az(a) - az(b);
        da = (da + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        dyaw.push(da);
    }
    let yaw_median = median(dyaw)?;
    let mut pairs = Vec::new();
    for &(p, d) in &vecs {
        let (Ok(a), Ok(b)) = (
            gc.pixel_to_ground(p.0, p.1),
            gc.pixel_to_ground(p.0 + d.0, p.1 + d.1),
        ) else {
            continue;
        };
        let r = |q: [f64; 2]| (q[0] * q[0] + q[1] * q[1]).sqrt();
        if r(a) <= cfg.max_ground_range_m && r(b) <= cfg.max_ground_range_m {
            pairs.push((a, b));
        }
    }
    // With ground vectors, rotation and translation are fitted together (rigid 2-D fit of the
    // next ground points onto the previous ones): the median azimuth change alone is biased by
    // the parallax of forward motion whenever the cells are not left/right symmetric (measured
    // on the synthetic walk of tests/world_tracks.rs: 0.2° instead of 0.33° per frame, and a
    // 27 % shorter path). Without ground vectors the azimuth median is the rotation.
    let (yaw, t) = match rigid_fit(&pairs) {
        Some(f) => f,
        None => (yaw_median, [0.0, 0.0]),
    };
    Some(EgoMotion {
        forward_m: t[0],
        left_m: t[1],
        yaw_rad: yaw,
        n_rotation: vecs.len(),
        n_translation: pairs.len(),
    })
}

/// Least-squares rigid 2-D fit `a ≈ R(θ)·b + T` (Kabsch), refitted once without pairs whose
/// residual exceeds three times the median residual. `None` with fewer than 3 pairs.
fn rigid_fit(pairs: &[([f64; 2], [f64; 2])]) -> Option<(f64, [f64; 2])> {
    fn fit(p: &[&([f64; 2], [f64; 2])]) -> (f64, [f64; 2]) {
        let n = p.len() as f64;
        let ma = [
            p.iter().map(|q| q.0[0]).sum::<f64>() / n,
            p.iter().map(|q| q.0[1]).sum::<f64>() / n,
        ];
        let mb = [
            p.iter().map(|q| q.1[0]).sum::<f64>() / n,
            p.iter().map(|q| q.1[1]).sum::<f64>() / n,
        ];
        let (mut sc, mut ss) = (0.0, 0.0);
        for (a, b) in p.iter().map(|q| (q.0, q.1)) {
            let (ax, ay, bx, by) = (a[0] - ma[0], a[1] - ma[1], b[0] - mb[0], b[1] - mb[1]);
            sc += bx * ax + by * ay;
            ss += bx * ay - by * ax;
        }
        let th = ss.atan2(sc);
        let (s, c) = th.sin_cos();
        (
            th,
            [
                ma[0] - (c * mb[0] - s * mb[1]),
                ma[1] - (s * mb[0] + c * mb[1]),
            ],
        )
    }
    if pairs.len() < 3 {
        return None;
    }
    let all: Vec<&([f64; 2], [f64; 2])> = pairs.iter().collect();
    let (th, t) = fit(&all);
    let (s, c) = th.sin_cos();
    let res: Vec<f64> = pairs
        .iter()
        .map(|(a, b)| {
            (a[0] - (c * b[0] - s * b[1]) - t[0]).hypot(a[1] - (s * b[0] + c * b[1]) - t[1])
        })
        .collect();
    let m = median(res.clone()).unwrap_or(0.0);
    let kept: Vec<&([f64; 2], [f64; 2])> = pairs
        .iter()
        .zip(&res)
        .filter(|(_, &r)| r <= 3.0 * m + 1e-9)
        .map(|(p, _)| p)
        .collect();
    Some(if kept.len() >= 3 { fit(&kept) } else { (th, t) })
}

/// Integrates frame-to-frame motions from `start`: pose `k + 1` is pose `k` moved by
/// `motions[k]` (a missing motion counts as none). Returns `motions.len() + 1` poses.
pub fn integrate(start: Pose2, motions: &[Option<EgoMotion>]) -> Vec<Pose2> {
    let mut out = Vec::with_capacity(motions.len() + 1);
    let mut p = start;
    out.push(p);
    for m in motions {
        if let Some(m) = m {
            p = p.compose(m);
        }
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::image::FImage;
    use crate::flow::GridConfig;
    use gazenav_data::Camera;

    /// Renders the ground (a smooth texture in world metres) and, above the horizon, a far
    /// cylinder-like wall textured by azimuth, for a camera at `pose`.
    fn render(gc: &GroundCamera, pose: Pose2) -> FImage {
        let (w, h) = (gc.cam.width as usize, gc.cam.height as usize);
        FImage::from_fn(w, h, |x, y| {
            let d = gc.pixel_ray_ego(x + 0.5, y + 0.5);
            if d[2] < -1e-3 {
                let t = gc.height_m / -d[2];
                let p = pose.to_world([t * d[0], t * d[1]]);
                128.0
                    + 50.0 * (3.1 * p[0]).sin() * (2.3 * p[1]).cos()
                    + 40.0 * (1.7 * p[0] + 2.9 * p[1]).sin()
            } else {
                let az = d[1].atan2(d[0]) + pose.yaw;
                let el = d[2];
                128.0 + 60.0 * (9.0 * az).sin() + 40.0 * (23.0 * az + 7.0 * el).cos()
            }
        })
    }

    fn camera() -> GroundCamera {
        GroundCamera::new(Camera::pinhole_fov(160, 120, 103.0, 77.0), 1.6, 15.0)
    }

    #[test]
    fn rotating_camera_gives_its_yaw_rate() {
        let gc = camera();
        // 30 fps, turning left at 30 °/s: 1° per frame.
        let a = Pose2 {
            x: 0.0,
            y: 0.0,
            yaw: 0.3,
        };
        let b = Pose2 {
            yaw: 0.3 + 1f64.to_radians(),
            ..a
        };
        let mut cfg = GridConfig::default();
        cfg.lk.win = 9;
        let g = crate::flow::GridFlow::compute(&render(&gc, a), &render(&gc, b), &[], &cfg);
        let m = ego_motion_from_flow(&g, &gc, &EgoConfig::default()).unwrap();
        let rate = m.yaw_rad.to_degrees() * 30.0;
        assert!(
            (rate - 30.0).abs() < 1.5,
            "yaw rate {rate:.2} °/s from {} vectors",
            m.n_rotation
        );
        assert!(m.forward_m.abs() < 0.02 && m.left_m.abs() < 0.02, "{m:?}");
    }

    #[test]
    fn walking_forward_gives_the_step() {
        let gc = camera();
        let a = Pose2 {
            x: 1.0,
            y: 2.0,
            yaw: 0.0,
        };
        let b = Pose2 { x: 1.05, ..a }; // 1.5 m/s at 30 fps
        let mut cfg = GridConfig::default();
        cfg.lk.win = 9;
        let g = crate::flow::GridFlow::compute(&render(&gc, a), &render(&gc, b), &[], &cfg);
        let m = ego_motion_from_flow(&g, &gc, &EgoConfig::default()).unwrap();
        assert!((m.forward_m - 0.05).abs() < 0.01, "{m:?}");
        assert!(m.yaw_rad.abs() < 0.2f64.to_radians(), "{m:?}");
    }

    #[test]
    fn poses_compose_and_invert() {
        let p = Pose2 {
            x: 1.0,
            y: -2.0,
            yaw: 0.7,
        };
        let w = p.to_world([3.0, 1.5]);
        let e = p.to_ego(w);
        assert!((e[0] - 3.0).abs() < 1e-12 && (e[1] - 1.5).abs() < 1e-12);
        let q = integrate(
            p,
            &[
                Some(EgoMotion {
                    forward_m: 1.0,
                    yaw_rad: std::f64::consts::FRAC_PI_2,
                    ..Default::default()
                }),
                None,
            ],
        );
        assert_eq!(q.len(), 3);
        assert!(
            (q[2].x - (1.0 + 0.7f64.cos())).abs() < 1e-12
                && (q[2].yaw - (0.7 + std::f64::consts::FRAC_PI_2)).abs() < 1e-12
        );
    }
}
