//! Ground-truth gaze maps for imitation learning with gaze (Liu et al. 2020, gaze-modulated
//! dropout; `shared/designs/gaze-modulated-dropout.md` §3.4).
//!
//! The network sees a crop of each frame: rows `r0 .. r0 + rows` at full width (66 of 150 rows at
//! 200×150, PilotNet's 66×200, no resampling). The crop's camera is the frame's camera with the
//! principal point moved up by `r0` ([`cropped_camera`]), so every crop pixel keeps its ray. A
//! frame's map is a circularly symmetric Gaussian of σ = 2.6° of visual angle (the paper's) at
//! each gaze point of the window of 10 frames centred on it
//! ([`window_points_centred`]), optionally after binning the 200 Hz samples to 60 Hz (the
//! paper's Tobii X60; [`bin_gaze`]), summed and scaled to a maximum of 1. Points outside the
//! crop still count: their tails reach into it. A window without points (a blink over all of
//! it) holds the previous frame's map ([`GtMapper`]).

use crate::angles::Projection;
use crate::saliency::{window_points_centred, Map, RayGrid};
use gazenav_data::{Camera, GazeSample};

/// Settings of the ground-truth maps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtMapConfig {
    /// First row of the crop in the frame.
    pub r0: u32,
    /// Rows of the crop.
    pub rows: u32,
    /// σ of each gaze point's Gaussian, degrees of visual angle.
    pub sigma_deg: f64,
    /// Frames in the centred window.
    pub window_frames: usize,
    /// Rate the gaze samples are binned to first (mean per bin), Hz; None keeps every sample.
    pub bin_hz: Option<f64>,
}

impl Default for GtMapConfig {
    /// The design's: rows 45–110 of a 150-row frame (the horizon at ≈ row 60 for a 9° pitch,
    /// feet at 3 m at ≈ row 107), σ = 2.6°, 10 frames, 60 Hz.
    fn default() -> Self {
        GtMapConfig {
            r0: 45,
            rows: 66,
            sigma_deg: 2.6,
            window_frames: 10,
            bin_hz: Some(60.0),
        }
    }
}

/// The camera of rows `r0 .. r0 + rows` of `cam`'s image (full width): the same intrinsics and
/// distortion with `cy − r0`. Crop pixel `(x, y)` sees the ray of frame pixel `(x, y + r0)`.
pub fn cropped_camera(cam: &Camera, r0: u32, rows: u32) -> Camera {
    Camera {
        height: rows,
        cy: cam.cy - r0 as f64,
        ..cam.clone()
    }
}

/// The gaze points of a recording's samples, `(t_ns, (x, y))`, in order of time (samples without
/// a point left out).
pub fn gaze_points(samples: &[GazeSample]) -> Vec<(i64, (f64, f64))> {
    samples
        .iter()
        .filter_map(|s| s.point.map(|p| (s.t_ns, p)))
        .collect()
}

/// Bins gaze points (in order of time) to `hz`: one point per bin of `1/hz` s on the source
/// clock (`t_ns` div `round(1e9/hz)`) that holds any, the mean position and mean time of its
/// points.
pub fn bin_gaze(points: &[(i64, (f64, f64))], hz: f64) -> Vec<(i64, (f64, f64))> {
    let period = (1e9 / hz).round().max(1.0) as i64;
    let mut out = Vec::new();
    let mut i = 0;
    while i < points.len() {
        let k = points[i].0.div_euclid(period);
        let j = i + points[i..].partition_point(|p| p.0.div_euclid(period) == k);
        let n = (j - i) as f64;
        let (mut t, mut x, mut y) = (0i128, 0.0, 0.0);
        for p in &points[i..j] {
            t += p.0 as i128;
            x += p.1 .0;
            y += p.1 .1;
        }
        out.push(((t / (j - i) as i128) as i64, (x / n, y / n)));
        i = j;
    }
    out
}

/// Share of gaze points inside the crop (rows `r0 .. r0 + rows`, columns `0 .. width`); None
/// without points. The design's target is ≥ 90 %.
pub fn crop_share(points: &[(i64, (f64, f64))], r0: u32, rows: u32, width: u32) -> Option<f64> {
    if points.is_empty() {
        return None;
    }
    let (y0, y1) = (r0 as f64, (r0 + rows) as f64);
    let inside = points
        .iter()
        .filter(|(_, (x, y))| *y >= y0 && *y < y1 && *x >= 0.0 && *x < width as f64)
        .count();
    Some(inside as f64 / points.len() as f64)
}

/// Makes the ground-truth maps of one recording's frames, in order, holding the last map over
/// windows without gaze.
#[derive(Debug, Clone)]
pub struct GtMapper {
    cfg: GtMapConfig,
    proj: Projection,
    grid: RayGrid,
    prev: Option<Map>,
}

impl GtMapper {
    /// A mapper for frames of camera `cam` (at the frames' resolution).
    pub fn new(cam: &Camera, cfg: GtMapConfig) -> GtMapper {
        let crop = cropped_camera(cam, cfg.r0, cfg.rows);
        let proj = Projection::Camera(crop);
        let grid = RayGrid::new(&proj, cam.width as usize, cfg.rows as usize);
        GtMapper {
            cfg,
            proj,
            grid,
            prev: None,
        }
    }

    /// The map (crop width × `rows`, maximum 1) of gaze `points` given in frame pixels; with no
    /// points, the previous map (a zero map before the first).
    pub fn map(&mut self, points: &[(f64, f64)]) -> Map {
        if points.is_empty() {
            return self
                .prev
                .clone()
                .unwrap_or_else(|| Map::zeros(self.proj_width(), self.cfg.rows as usize));
        }
        let r0 = self.cfg.r0 as f64;
        let crop: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x, y - r0)).collect();
        let m = self.grid.gaze_map(&self.proj, &crop, self.cfg.sigma_deg);
        self.prev = Some(m.clone());
        m
    }

    fn proj_width(&self) -> usize {
        match &self.proj {
            Projection::Camera(c) => c.width as usize,
            Projection::DegPerPx(_) => 0,
        }
    }
}

/// The ground-truth map of every frame (`frame_t`: frame times) from gaze `points` (frame pixels,
/// in order of time; binned first when the config says so).
pub fn gt_maps(
    cam: &Camera,
    frame_t: &[i64],
    points: &[(i64, (f64, f64))],
    cfg: GtMapConfig,
) -> Vec<Map> {
    let binned;
    let pts = match cfg.bin_hz {
        Some(hz) => {
            binned = bin_gaze(points, hz);
            &binned[..]
        }
        None => points,
    };
    let mut mapper = GtMapper::new(cam, cfg);
    (0..frame_t.len())
        .map(|i| mapper.map(&window_points_centred(frame_t, pts, i, cfg.window_frames)))
        .collect()
}

/// A map as bytes, `round(255 · v)` of values in [0, 1] (the cached form: 13 KB per 66×200 map).
pub fn to_u8(m: &Map) -> Vec<u8> {
    m.data
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distorted() -> Camera {
        let mut c = Camera::pinhole_fov(200, 150, 103.0, 77.0);
        c.dist = vec![-0.1, 0.02, 0.001, -0.002, 0.0];
        c.cx += 1.3;
        c.cy -= 2.1;
        c
    }

    #[test]
    fn cropped_camera_is_a_row_shift() {
        let cam = distorted();
        let crop = cropped_camera(&cam, 45, 66);
        assert_eq!((crop.width, crop.height), (200, 66));
        assert_eq!((crop.fx, crop.fy, crop.cx), (cam.fx, cam.fy, cam.cx));
        assert_eq!(crop.dist, cam.dist);
        for (x, y) in [(0.5, 0.5), (100.0, 20.0), (199.5, 65.5), (37.25, 50.75)] {
            let (a, b) = (crop.pixel_to_ray(x, y), cam.pixel_to_ray(x, y + 45.0));
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-12, "{x},{y}: {a:?} vs {b:?}");
            }
        }
        // The crop's map is the frame's map, rows 45 … 110 (peak inside the crop).
        let cfg = GtMapConfig {
            bin_hz: None,
            ..Default::default()
        };
        let pts = [(80.3, 70.6), (120.0, 95.2)];
        let m = GtMapper::new(&cam, cfg).map(&pts);
        let proj = Projection::Camera(cam.clone());
        let full = RayGrid::new(&proj, 200, 150).gaze_map(&proj, &pts, 2.6);
        assert_eq!((m.width, m.height), (200, 66));
        for y in 0..66 {
            for x in 0..200 {
                let (a, b) = (m.data[y * 200 + x], full.data[(y + 45) * 200 + x]);
                assert!((a - b).abs() < 1e-12, "{x},{y}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn empty_windows_hold_the_previous_map() {
        let cam = Camera::pinhole_fov(200, 150, 103.0, 77.0);
        let mut g = GtMapper::new(&cam, GtMapConfig::default());
        let z = g.map(&[]);
        assert_eq!((z.width, z.height), (200, 66));
        assert!(z.data.iter().all(|v| *v == 0.0));
        let a = g.map(&[(100.0, 80.0)]);
        assert_eq!(a.data.iter().cloned().fold(0.0, f64::max), 1.0);
        assert_eq!(g.map(&[]), a);
        let b = g.map(&[(30.0, 60.0)]);
        assert_ne!(a, b);
        assert_eq!(g.map(&[]), b);
    }

    #[test]
    fn binning_averages_within_each_bin() {
        // 200 Hz for 50 ms: 10 samples → 60 Hz bins of 16,666,667 ns: 0–16.7, 16.7–33.3,
        // 33.3–50 ms hold samples 0–3, 4–6, 7–9.
        let pts: Vec<(i64, (f64, f64))> = (0..10)
            .map(|k| (k * 5_000_000, (k as f64, 2.0 * k as f64)))
            .collect();
        let b = bin_gaze(&pts, 60.0);
        assert_eq!(b.len(), 3);
        assert_eq!(b[0], (7_500_000, (1.5, 3.0)));
        assert_eq!(b[1], (25_000_000, (5.0, 10.0)));
        assert_eq!(b[2], (40_000_000, (8.0, 16.0)));
        assert!(bin_gaze(&[], 60.0).is_empty());
    }

    #[test]
    fn crop_share_counts_rows_and_columns() {
        let p = |x, y| (0i64, (x, y));
        let pts = [
            p(10.0, 45.0),
            p(10.0, 110.9),
            p(10.0, 111.0),
            p(-1.0, 60.0),
            p(199.9, 44.9),
        ];
        assert_eq!(crop_share(&pts, 45, 66, 200), Some(0.4));
        assert_eq!(crop_share(&[], 45, 66, 200), None);
    }

    #[test]
    fn gt_maps_follow_the_centred_window() {
        let cam = Camera::pinhole_fov(200, 150, 103.0, 77.0);
        // 20 frames at 15 fps; gaze only during frames 0–2 (left) and 12–13 (right).
        let ft: Vec<i64> = (0..20).map(|i| i * 66_666_667).collect();
        let mut pts = Vec::new();
        for k in 0..300i64 {
            let t = k * 5_000_000;
            let f = t / 66_666_667;
            if f <= 2 {
                pts.push((t, (40.5, 80.5)));
            } else if (12..=13).contains(&f) {
                pts.push((t, (160.5, 80.5)));
            }
        }
        let maps = gt_maps(&cam, &ft, &pts, GtMapConfig::default());
        assert_eq!(maps.len(), 20);
        let argmax = |m: &Map| {
            let i = (0..m.data.len())
                .max_by(|&a, &b| m.data[a].total_cmp(&m.data[b]))
                .unwrap();
            (i % m.width, i / m.width)
        };
        // Frame 7's window is frames 2 … 11: the left points (frame 2) only.
        assert_eq!(argmax(&maps[7]).0, 40);
        // Frame 8's is frames 3 … 12: the right points.
        assert_eq!(argmax(&maps[8]).0, 160);
        // Frame 19's window (14 … 19) is empty: frame 18's map (13 … 19: frame 13) is held.
        assert_eq!(maps[19], maps[18]);
        assert_eq!(argmax(&maps[18]).0, 160);
        assert_eq!(to_u8(&maps[8]).len(), 200 * 66);
        assert_eq!(to_u8(&maps[8]).iter().max(), Some(&255));
    }
}
