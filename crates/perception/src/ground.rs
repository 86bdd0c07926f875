//! Ground-plane localisation from one calibrated camera (Lee 2022's perspective transform).
//!
//! A pedestrian's foot point in the image (the bottom centre of its box, or its ankles) is
//! undistorted into a ray and intersected with a flat ground plane, given the camera's height
//! above the ground and its pitch (roll assumed 0). The result is in the **ego ground frame**:
//! origin on the ground below the camera, X forward along the camera's heading, Y to the left,
//! Z up (right-handed), metres. Lee (2022) notes that this "must assume planar ground and fixed
//! external parameters (especially height and pitch)"; `docs/perception.md` measures how much a
//! pitch error costs.
//!
//! Camera axes are OpenCV's (x right, y down, z forward), as `gazenav_data::Camera` uses.

use crate::bbox::BBox;
use gazenav_data::Camera;
use nalgebra::{Matrix3, Vector3};

/// COCO-17 keypoint index of the left ankle.
pub const COCO_LEFT_ANKLE: usize = 15;
/// COCO-17 keypoint index of the right ankle.
pub const COCO_RIGHT_ANKLE: usize = 16;

/// Why a foot point could not be placed on the ground.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GroundError {
    /// The ray is at or above the horizon: it never meets the ground ahead.
    #[error("ray at or above the horizon (depression {depression_deg:.3}°)")]
    AboveHorizon {
        /// Angle of the ray below the horizontal, degrees (≤ 0 here).
        depression_deg: f64,
    },
    /// The ray meets the ground farther than the configured range, where a pixel of error is
    /// metres of error.
    #[error("ground point {range_m:.1} m away, beyond the {max_m:.1} m limit")]
    TooFar {
        /// Range of the intersection, metres.
        range_m: f64,
        /// The configured limit, metres.
        max_m: f64,
    },
    /// No usable foot keypoint (both ankles missing or below the confidence threshold).
    #[error("no visible ankle keypoint")]
    NoFoot,
    /// The camera has no height or pitch in its metadata.
    #[error("camera height and pitch are not known")]
    NoExtrinsics,
}

/// A camera mounted at a known height and pitch above a flat ground plane.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundCamera {
    /// Intrinsics and distortion.
    pub cam: Camera,
    /// Height of the optical centre above the ground, metres.
    pub height_m: f64,
    /// Pitch, radians, positive looking down.
    pub pitch_rad: f64,
    /// Intersections farther than this are refused ([`GroundError::TooFar`]). Default 60 m,
    /// about the distance at which one pixel of a 160×120 Neon-like image spans several metres.
    pub max_range_m: f64,
    /// Rotation camera → ego ground frame (columns: camera x, y, z in ego coordinates).
    rot: Matrix3<f64>,
}

impl GroundCamera {
    /// A camera at `height_m` with pitch `pitch_deg` (down positive) and roll 0.
    pub fn new(cam: Camera, height_m: f64, pitch_deg: f64) -> GroundCamera {
        let p = pitch_deg.to_radians();
        let (s, c) = p.sin_cos();
        // Ego frame X forward, Y left, Z up. Camera z (forward) is pitched down by p; camera x
        // (right) is −Y; camera y (down) completes the right-handed triad: y = z × x.
        let fwd = Vector3::new(c, 0.0, -s);
        let right = Vector3::new(0.0, -1.0, 0.0);
        let down = fwd.cross(&right);
        let rot = Matrix3::from_columns(&[right, down, fwd]);
        GroundCamera {
            cam,
            height_m,
            pitch_rad: p,
            max_range_m: 60.0,
            rot,
        }
    }

    /// From a recording's camera metadata (`height_m`, `pitch_deg`).
    pub fn from_camera(cam: &Camera) -> Result<GroundCamera, GroundError> {
        match (cam.height_m, cam.pitch_deg) {
            (Some(h), Some(p)) => Ok(GroundCamera::new(cam.clone(), h, p)),
            _ => Err(GroundError::NoExtrinsics),
        }
    }

    /// Camera-frame direction → ego-frame direction.
    pub fn cam_to_ego(&self, d: [f64; 3]) -> [f64; 3] {
        let v = self.rot * Vector3::new(d[0], d[1], d[2]);
        [v.x, v.y, v.z]
    }

    /// Unit ray of a (distorted) pixel in the ego frame.
    pub fn pixel_ray_ego(&self, u: f64, v: f64) -> [f64; 3] {
        self.cam_to_ego(self.cam.pixel_to_ray(u, v))
    }

    /// Intersects an ego-frame ray from the optical centre with the ground.
    pub fn ray_to_ground(&self, d: [f64; 3]) -> Result<[f64; 2], GroundError> {
        let horiz = (d[0] * d[0] + d[1] * d[1]).sqrt();
        // A ray must point downwards to meet the ground; exactly horizontal meets it at infinity.
        if d[2] >= 0.0 {
            return Err(GroundError::AboveHorizon {
                depression_deg: -(d[2].atan2(horiz)).to_degrees(),
            });
        }
        let t = self.height_m / -d[2];
        let p = [t * d[0], t * d[1]];
        let range = (p[0] * p[0] + p[1] * p[1]).sqrt();
        if range > self.max_range_m {
            return Err(GroundError::TooFar {
                range_m: range,
                max_m: self.max_range_m,
            });
        }
        Ok(p)
    }

    /// Pixel (distorted image) → ground point in the ego frame.
    pub fn pixel_to_ground(&self, u: f64, v: f64) -> Result<[f64; 2], GroundError> {
        self.ray_to_ground(self.pixel_ray_ego(u, v))
    }

    /// Ground point in the ego frame → pixel in the distorted image (None behind the camera).
    pub fn ground_to_pixel(&self, p: [f64; 2]) -> Option<(f64, f64)> {
        self.ego_to_pixel([p[0], p[1], 0.0])
    }

    /// Ego-frame 3-D point (Z up from the ground) → pixel in the distorted image.
    pub fn ego_to_pixel(&self, p: [f64; 3]) -> Option<(f64, f64)> {
        let d = Vector3::new(p[0], p[1], p[2] - self.height_m);
        let c = self.rot.transpose() * d;
        self.cam.project([c.x, c.y, c.z])
    }

    /// The foot point of a box: its bottom centre, `(x + w/2, y + h)` in COCO `[x, y, w, h]`
    /// pixel-edge coordinates (the bottom edge of the lowest mask row, where the feet touch).
    pub fn foot_of_box(bbox: [f64; 4]) -> (f64, f64) {
        (bbox[0] + bbox[2] / 2.0, bbox[1] + bbox[3])
    }

    /// Ground point of a detection box (bottom centre, see [`GroundCamera::foot_of_box`]).
    pub fn localise_box(&self, bbox: &BBox) -> Result<[f64; 2], GroundError> {
        let (u, v) = ((bbox.x1 + bbox.x2) / 2.0, bbox.y2);
        self.pixel_to_ground(u, v)
    }

    /// Ground point of a COCO-17 skeleton (`[x, y, confidence]` per keypoint): the mean of the
    /// ankles with confidence above `min_conf` — the ankle is about 8 cm above the sole, which
    /// at 5 m and 1.6 m camera height is ≈ 0.25 m of range (documented, not corrected).
    pub fn localise_skeleton(
        &self,
        kp: &[[f64; 3]; 17],
        min_conf: f64,
    ) -> Result<[f64; 2], GroundError> {
        let ankles: Vec<&[f64; 3]> = [&kp[COCO_LEFT_ANKLE], &kp[COCO_RIGHT_ANKLE]]
            .into_iter()
            .filter(|k| k[2] > min_conf)
            .collect();
        if ankles.is_empty() {
            return Err(GroundError::NoFoot);
        }
        let n = ankles.len() as f64;
        let u = ankles.iter().map(|k| k[0]).sum::<f64>() / n;
        let v = ankles.iter().map(|k| k[1]).sum::<f64>() / n;
        self.pixel_to_ground(u, v)
    }

    /// The 3×3 homography from **undistorted** pixels `(u, v, 1)` to ego ground points
    /// `(X, Y, 1)` (up to scale). It is the same perspective transform as
    /// [`GroundCamera::pixel_to_ground`] for a distortion-free camera; for a distorted one, apply
    /// it to pixels undistorted with `Camera::undistort_pixel` and re-projected with K. It is
    /// valid only for pixels below the horizon (third output coordinate > 0).
    pub fn homography(&self) -> Matrix3<f64> {
        let c = &self.cam;
        let kinv = Matrix3::new(
            1.0 / c.fx,
            0.0,
            -c.cx / c.fx,
            0.0,
            1.0 / c.fy,
            -c.cy / c.fy,
            0.0,
            0.0,
            1.0,
        );
        // Ray d = R·K⁻¹·p; the ground point is h·(d_X, d_Y)/(−d_Z), i.e. rows X, Y and −Z/h.
        let mut m = self.rot * kinv;
        for j in 0..3 {
            m[(2, j)] = -m[(2, j)] / self.height_m;
        }
        m
    }

    /// Applies [`GroundCamera::homography`] to an undistorted pixel.
    pub fn apply_homography(h: &Matrix3<f64>, u: f64, v: f64) -> Option<[f64; 2]> {
        let q = h * Vector3::new(u, v, 1.0);
        if q.z <= 0.0 {
            return None;
        }
        Some([q.x / q.z, q.y / q.z])
    }

    /// Image row of the horizon at column `cx` (undistorted pinhole approximation): rays above it
    /// never reach the ground.
    pub fn horizon_row(&self) -> f64 {
        self.cam.cy - self.cam.fy * self.pitch_rad.tan()
    }
}

/// Range error of ground-plane localisation for a point at ground distance `range_m` straight
/// ahead when the pitch used is off by `pitch_err_deg` (positive: assumed pitch too far down):
/// the ray's depression `atan(h/D)` is read as `atan(h/D) + δ`, giving `h / tan(atan(h/D) + δ)`.
/// Returns the estimated range minus the true one, metres (`NaN` once the ray reads as above
/// the horizon).
pub fn pitch_error_sensitivity(height_m: f64, range_m: f64, pitch_err_deg: f64) -> f64 {
    let a = (height_m / range_m).atan() + pitch_err_deg.to_radians();
    if a <= 0.0 {
        return f64::NAN;
    }
    height_m / a.tan() - range_m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn neon_small() -> Camera {
        let mut c = Camera::pinhole_fov(1600, 1200, 103.0, 77.0).scaled(160, 120);
        c.dist = vec![
            -0.130192, 0.108496, 0.0000766, -0.000199, 0.0000354, 0.169733, 0.052193, 0.024934,
        ];
        c
    }

    #[test]
    fn known_ground_points_are_recovered_exactly() {
        for cam in [Camera::pinhole_fov(160, 120, 103.0, 77.0), neon_small()] {
            let g = GroundCamera::new(cam, 1.6, 12.0);
            for &p in &[
                [2.0, 0.0],
                [5.0, 1.0],
                [10.0, -3.0],
                [25.0, 4.0],
                [3.0, -2.5],
            ] {
                let (u, v) = g.ground_to_pixel(p).unwrap();
                let q = g.pixel_to_ground(u, v).unwrap();
                assert!(
                    (q[0] - p[0]).abs() < 1e-6 && (q[1] - p[1]).abs() < 1e-6,
                    "{p:?} -> ({u},{v}) -> {q:?}"
                );
            }
        }
    }

    #[test]
    fn homography_equals_ray_intersection_for_undistorted_pixels() {
        let cam = neon_small();
        let g = GroundCamera::new(cam.clone(), 1.55, 15.0);
        let h = g.homography();
        for &(u, v) in &[(80.0, 100.0), (30.0, 110.0), (150.0, 80.0), (80.0, 62.0)] {
            let (x, y) = cam.undistort_pixel(u, v);
            let (uu, vu) = (cam.fx * x + cam.cx, cam.fy * y + cam.cy);
            let a = GroundCamera::apply_homography(&h, uu, vu)
                .unwrap_or_else(|| panic!("{u},{v} -> {uu},{vu}"));
            let b = g.pixel_to_ground(u, v).unwrap();
            assert!(
                (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                "{a:?} vs {b:?}"
            );
        }
        // Above the horizon the homography's scale turns negative.
        assert!(GroundCamera::apply_homography(&h, 80.0, 0.0).is_none());
    }

    #[test]
    fn rays_above_the_horizon_and_too_far_are_refused() {
        let g = GroundCamera::new(Camera::pinhole_fov(160, 120, 103.0, 77.0), 1.6, 5.0);
        let hz = g.horizon_row();
        assert!(matches!(
            g.pixel_to_ground(80.0, hz - 1.0),
            Err(GroundError::AboveHorizon { .. })
        ));
        assert!(matches!(
            g.pixel_to_ground(80.0, hz + 0.05),
            Err(GroundError::TooFar { .. })
        ));
        assert!(g.pixel_to_ground(80.0, hz + 10.0).is_ok());
    }

    #[test]
    fn box_foot_and_ankles() {
        let g = GroundCamera::new(Camera::pinhole_fov(160, 120, 103.0, 77.0), 1.6, 10.0);
        let (u, v) = g.ground_to_pixel([6.0, 0.5]).unwrap();
        let b = BBox::from_ltwh(u - 5.0, v - 30.0, 10.0, 30.0);
        let p = g.localise_box(&b).unwrap();
        assert!((p[0] - 6.0).abs() < 1e-6 && (p[1] - 0.5).abs() < 1e-6);
        assert_eq!(
            GroundCamera::foot_of_box([u - 5.0, v - 30.0, 10.0, 30.0]),
            (u, v)
        );
        let mut kp = [[0.0; 3]; 17];
        kp[COCO_LEFT_ANKLE] = [u - 1.0, v, 0.9];
        kp[COCO_RIGHT_ANKLE] = [u + 1.0, v, 0.9];
        let q = g.localise_skeleton(&kp, 0.3).unwrap();
        assert!((q[0] - 6.0).abs() < 1e-3 && (q[1] - 0.5).abs() < 1e-2);
        kp[COCO_LEFT_ANKLE][2] = 0.0;
        kp[COCO_RIGHT_ANKLE][2] = 0.1;
        assert_eq!(g.localise_skeleton(&kp, 0.3), Err(GroundError::NoFoot));
    }

    #[test]
    fn pitch_error_sensitivity_matches_a_perturbed_camera() {
        // The closed form equals localising with a camera whose pitch is 1° off.
        let cam = Camera::pinhole_fov(1600, 1200, 103.0, 77.0);
        let truth = GroundCamera::new(cam.clone(), 1.6, 10.0);
        let wrong = GroundCamera::new(cam, 1.6, 11.0);
        for d in [5.0, 10.0] {
            let (u, v) = truth.ground_to_pixel([d, 0.0]).unwrap();
            let est = wrong.pixel_to_ground(u, v).unwrap()[0];
            let f = pitch_error_sensitivity(1.6, d, 1.0);
            assert!((est - d - f).abs() < 1e-9, "{d}: {est} vs {f}");
        }
        // Figures quoted in docs/perception.md.
        assert!(
            (pitch_error_sensitivity(1.6, 5.0, 1.0) + 0.2851).abs() < 1e-3,
            "{}",
            pitch_error_sensitivity(1.6, 5.0, 1.0)
        );
        assert!(
            (pitch_error_sensitivity(1.6, 10.0, 1.0) + 1.0088).abs() < 1e-3,
            "{}",
            pitch_error_sensitivity(1.6, 10.0, 1.0)
        );
    }
}
