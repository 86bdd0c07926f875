//! Everything the analyses need from one recording, loaded once.

use crate::angles::Projection;
use crate::detect::{label_samples_head, Params};
use crate::samples::Sample;
use gazenav_data::{
    EventKind, EyeEvent, FrameAgents, FrameInstances, FrameStamp, GazeSample, Position, Recording,
    Result, Rle,
};

/// A recording's streams, with eye events (stored, or detected when none are stored).
pub struct RecordingView {
    /// The recording.
    pub rec: Recording,
    /// Gaze samples.
    pub gaze: Vec<GazeSample>,
    /// Eye events.
    pub events: Vec<EyeEvent>,
    /// Whether the events were detected here (the recording stored none).
    pub events_detected: bool,
    /// Walker positions.
    pub positions: Vec<Position>,
    /// Frame timestamps.
    pub frames: Vec<FrameStamp>,
    /// Instances, one entry per frame that has a line in `instances.jsonl`, in time order.
    pub instances: Vec<FrameInstances>,
    /// Simulator ground truth (empty for real data).
    pub agents: Vec<FrameAgents>,
}

impl RecordingView {
    /// Loads a recording; events come from `events.csv` unless it holds no fixation or saccade
    /// (or `redetect`), in which case they are detected from the gaze with `params` through the
    /// recording's camera, gaze-in-world when the recording has an IMU
    /// ([`crate::output::recording_head`]).
    pub fn load(rec: Recording, params: &Params, redetect: bool) -> Result<Self> {
        Self::load_with(rec, params, redetect, true)
    }

    /// [`Self::load`]; detection uses the recording's IMU only with `use_imu`.
    pub fn load_with(
        rec: Recording,
        params: &Params,
        redetect: bool,
        use_imu: bool,
    ) -> Result<Self> {
        let gaze = rec.gaze()?;
        let stored = rec.events()?;
        let usable = stored.iter().any(|e| e.kind != EventKind::Blink);
        let (events, events_detected) = if usable && !redetect {
            (stored, false)
        } else {
            let samples: Vec<Sample> = gaze.iter().map(Sample::from_gaze).collect();
            let head = if use_imu {
                crate::output::recording_head(&rec, &samples)?
            } else {
                None
            };
            (
                label_samples_head(
                    &samples,
                    Projection::Camera(rec.meta.camera.clone()),
                    params.clone(),
                    head,
                )
                .1,
                true,
            )
        };
        Ok(RecordingView {
            positions: rec.positions()?,
            frames: rec.frames()?,
            instances: rec.instances()?,
            agents: rec.agents()?,
            gaze,
            events,
            events_detected,
            rec,
        })
    }

    /// The instances of the frame nearest in time to `t_ns` (None if that frame has none or the
    /// recording has no instances).
    pub fn instances_near(&self, t_ns: i64) -> Option<&FrameInstances> {
        if self.instances.is_empty() {
            return None;
        }
        let t = if self.frames.is_empty() {
            self.instances.iter().map(|f| f.t_ns).collect::<Vec<_>>()
        } else {
            self.frames.iter().map(|f| f.t_ns).collect()
        };
        let i = t.partition_point(|x| *x < t_ns);
        let best = [i.saturating_sub(1), i.min(t.len() - 1)]
            .into_iter()
            .min_by_key(|j| (t[*j] - t_ns).abs())?;
        let tb = t[best];
        self.instances
            .binary_search_by_key(&tb, |f| f.t_ns)
            .ok()
            .map(|k| &self.instances[k])
    }

    /// Index of the instance whose mask contains pixel `(x, y)` of the scene image (scaled to the
    /// mask's resolution), in the frame nearest to `t_ns`.
    pub fn instance_at(&self, t_ns: i64, x: f64, y: f64) -> Option<(&FrameInstances, usize)> {
        let fi = self.instances_near(t_ns)?;
        let cam = &self.rec.meta.camera;
        for (k, inst) in fi.instances.iter().enumerate() {
            let Ok(rle) = Rle::from_json(&inst.mask) else {
                continue;
            };
            let mx = x * rle.width as f64 / cam.width as f64;
            let my = y * rle.height as f64 / cam.height as f64;
            if mx >= 0.0
                && my >= 0.0
                && mx < rle.width as f64
                && my < rle.height as f64
                && rle.contains(mx as u32, my as u32)
            {
                return Some((fi, k));
            }
        }
        None
    }

    /// A fixation's point: the stored mean, or the mean of its valid gaze samples.
    pub fn fixation_point(&self, e: &EyeEvent) -> Option<(f64, f64)> {
        if let Some(p) = e.point {
            return Some(p);
        }
        let lo = self.gaze.partition_point(|g| g.t_ns < e.start_ns);
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for g in self.gaze[lo..].iter().take_while(|g| g.t_ns < e.end_ns) {
            if let Some((x, y)) = g.valid_point() {
                sx += x;
                sy += y;
                n += 1.0;
            }
        }
        (n > 0.0).then(|| (sx / n, sy / n))
    }

    /// Walker position at `t_ns`, linearly interpolated (None outside the positions' span).
    pub fn position_at(&self, t_ns: i64) -> Option<[f64; 2]> {
        let p = &self.positions;
        if p.is_empty() || t_ns < p[0].t_ns || t_ns > p[p.len() - 1].t_ns {
            return None;
        }
        let i = p.partition_point(|q| q.t_ns < t_ns);
        if p[i].t_ns == t_ns || i == 0 {
            return Some([p[i].x_m, p[i].y_m]);
        }
        let (a, b) = (&p[i - 1], &p[i]);
        let w = (t_ns - a.t_ns) as f64 / (b.t_ns - a.t_ns) as f64;
        Some([a.x_m + w * (b.x_m - a.x_m), a.y_m + w * (b.y_m - a.y_m)])
    }

    /// Walker velocity at `t_ns` by a central difference over ± `half_ns`, m/s.
    pub fn velocity_at(&self, t_ns: i64, half_ns: i64) -> Option<[f64; 2]> {
        let a = self.position_at(t_ns - half_ns)?;
        let b = self.position_at(t_ns + half_ns)?;
        let dt = 2.0 * half_ns as f64 * 1e-9;
        Some([(b[0] - a[0]) / dt, (b[1] - a[1]) / dt])
    }
}
