//! Axes of Neon's IMU relative to its scene camera, shared by the importers' consumers (gaze
//! analysis) and the simulator, which writes an IMU stream in Neon's convention.
//!
//! Neon's IMU axes are x right, y forward, z up; the scene camera's are x right, y down, z
//! forward. The camera is rotated from the IMU by −102° about x: 90° plus the camera's 12°
//! downward tilt (Pupil Labs, "IMU transformations", `transform_scene_to_imu`).

/// Rotation of Neon's scene camera relative to its IMU about the x axis, degrees.
pub const NEON_SCENE_TO_IMU_DEG: f64 = -102.0;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_round_trip_and_camera_forward_is_tilted_down_from_imu_forward() {
        let c = [0.3, -1.2, 2.0];
        let back = neon_imu_to_camera(camera_to_neon_imu(c));
        assert!((0..3).all(|k| (back[k] - c[k]).abs() < 1e-12));
        let f = camera_to_neon_imu([0.0, 0.0, 1.0]);
        assert!((f[1] - 12f64.to_radians().cos()).abs() < 1e-12, "{f:?}");
        assert!((f[2] + 12f64.to_radians().sin()).abs() < 1e-12, "{f:?}");
        // The camera's down axis is mostly the IMU's −z (down).
        let d = camera_to_neon_imu([0.0, 1.0, 0.0]);
        assert!(d[2] < -0.97, "{d:?}");
    }
}
