//! Statistics of a recording computed from its files alone (as for a real recording): walker
//! speed, pedestrians in view, fixations on people, saccade rate, and whether gaze leads the
//! walker's turns (GazeNav Fig. 4c). Used by the tests and `docs/sim.md`.

use crate::error::{Result, SimError};
use gazenav_data::time::{nearest_frame_by, Tie};
use gazenav_data::{EventKind, FrameStamp, Recording, Rle};

/// Table-1-style statistics of one recording.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RecordingStats {
    /// Duration covered by the gaze samples, s.
    pub duration_s: f64,
    /// Mean walking speed from positions resampled at 5 Hz, m/s.
    pub mean_speed: f64,
    /// Mean number of pedestrian instances per frame.
    pub mean_instances: f64,
    /// Number of fixations.
    pub fixations: usize,
    /// Share of fixations whose mean point lies on a pedestrian mask of the frame nearest the
    /// fixation's midpoint.
    pub on_people: f64,
    /// Saccades per second.
    pub saccade_hz: f64,
    /// Blinks per second.
    pub blink_hz: f64,
}

/// Gaze-leads-motion agreement (GazeNav Fig. 4c) of one or more recordings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GazeLead {
    /// Fixations on a laterally moving pedestrian that entered the comparison.
    pub n: usize,
    /// Share where the walker's heading change over the next 1 s has the sign opposite to the
    /// fixated pedestrian's lateral motion.
    pub gaze_agreement: f64,
    /// Share where it has the sign of the heading change over the past 1 s (the walker's own
    /// path as the guess).
    pub past_path_agreement: f64,
}

struct Track {
    t0: i64,
    dt: i64,
    xy: Vec<(f64, f64)>,
}

impl Track {
    fn at(&self, t_ns: i64) -> Option<(f64, f64)> {
        let i = (t_ns - self.t0) / self.dt;
        (i >= 0).then(|| self.xy.get(i as usize).copied()).flatten()
    }
    /// Walking direction at `t`: direction of the displacement over ±0.2 s.
    fn heading(&self, t_ns: i64) -> Option<f64> {
        let a = self.at(t_ns - 200_000_000)?;
        let b = self.at(t_ns + 200_000_000)?;
        ((b.0 - a.0).hypot(b.1 - a.1) > 0.05).then(|| (b.1 - a.1).atan2(b.0 - a.0))
    }
}

fn track(rec: &Recording) -> Result<Track> {
    let pos = rec.positions()?;
    if pos.len() <= 2 {
        return Err(SimError::NoPositions {
            id: rec.meta.id.clone(),
        });
    }
    Ok(Track {
        t0: pos[0].t_ns,
        dt: pos[1].t_ns - pos[0].t_ns,
        xy: pos.iter().map(|p| (p.x_m, p.y_m)).collect(),
    })
}

/// The frame nearest to an event's midpoint (a tie goes to the later frame, as these statistics
/// have always counted); None for a recording without frames.
fn event_frame(frames: &[FrameStamp], start_ns: i64, end_ns: i64) -> Option<usize> {
    nearest_frame_by(frames, (start_ns + end_ns) / 2, Tie::Later)
}

fn wrap(a: f64) -> f64 {
    let mut a = a % std::f64::consts::TAU;
    if a > std::f64::consts::PI {
        a -= std::f64::consts::TAU;
    } else if a < -std::f64::consts::PI {
        a += std::f64::consts::TAU;
    }
    a
}

/// A frame's instances decoded for point queries: (track id, mask, velocity).
/// One instance of a frame: track id, mask, image-plane velocity.
type MaskEntry = (Option<u32>, Rle, Option<[f64; 2]>);
type FrameMasks = Vec<MaskEntry>;

fn load_masks(rec: &Recording, frames: &[FrameStamp]) -> Result<Vec<FrameMasks>> {
    let mut out: Vec<FrameMasks> = vec![Vec::new(); frames.len()];
    rec.for_each_instances(|fi| {
        if let Some(slot) = out.get_mut(fi.frame as usize) {
            *slot = fi
                .instances
                .iter()
                .filter_map(|i| {
                    Rle::from_json(&i.mask)
                        .ok()
                        .map(|r| (i.track_id, r, i.velocity))
                })
                .collect();
        }
    })?;
    Ok(out)
}

fn hit(masks: &FrameMasks, p: (f64, f64)) -> Option<&MaskEntry> {
    if p.0 < 0.0 || p.1 < 0.0 {
        return None;
    }
    masks.iter().find(|m| m.1.contains(p.0 as u32, p.1 as u32))
}

/// Computes [`RecordingStats`] from a recording's files.
pub fn recording_stats(rec: &Recording) -> Result<RecordingStats> {
    let tr = track(rec)?;
    let frames = rec.frames()?;
    let masks = load_masks(rec, &frames)?;
    let events = rec.events()?;
    let duration_s = (tr.xy.len() as f64) * tr.dt as f64 * 1e-9;
    let step = (200_000_000 / tr.dt).max(1) as usize;
    let mut dist = 0.0;
    let mut k = 0;
    while k + step < tr.xy.len() {
        let (a, b) = (tr.xy[k], tr.xy[k + step]);
        dist += (b.0 - a.0).hypot(b.1 - a.1);
        k += step;
    }
    let mean_speed = dist / (k as f64 * tr.dt as f64 * 1e-9).max(1e-9);
    let mean_instances =
        masks.iter().map(std::vec::Vec::len).sum::<usize>() as f64 / frames.len().max(1) as f64;
    let fix: Vec<_> = events
        .iter()
        .filter(|e| e.kind == EventKind::Fixation && e.point.is_some())
        .collect();
    let on = fix
        .iter()
        .filter(|e| {
            event_frame(&frames, e.start_ns, e.end_ns)
                .is_some_and(|f| hit(&masks[f], e.point.expect("filtered")).is_some())
        })
        .count();
    let count = |k: EventKind| events.iter().filter(|e| e.kind == k).count() as f64;
    Ok(RecordingStats {
        duration_s,
        mean_speed,
        mean_instances,
        fixations: fix.len(),
        on_people: on as f64 / fix.len().max(1) as f64,
        saccade_hz: count(EventKind::Saccade) / duration_s,
        blink_hz: count(EventKind::Blink) / duration_s,
    })
}

/// Gaze-leads-motion agreement over recordings (GazeNav Fig. 4c): for every fixation on a
/// pedestrian moving sideways (≥ 0.3 m/s across the walker's direction at fixation onset), is
/// the walker's heading change over the next second opposite to that motion? Heading changes
/// under 2° carry no sign, and over 60° are turns round at the end of a crossing; both are left
/// out (for the gaze and the past-path guess alike).
pub fn gaze_leads_heading(recs: &[Recording]) -> Result<GazeLead> {
    let (mut n, mut agree, mut past) = (0usize, 0usize, 0usize);
    for rec in recs {
        let tr = track(rec)?;
        let frames = rec.frames()?;
        let masks = load_masks(rec, &frames)?;
        for e in rec
            .events()?
            .iter()
            .filter(|e| e.kind == EventKind::Fixation)
        {
            let Some(p) = e.point else { continue };
            let Some(f) = event_frame(&frames, e.start_ns, e.end_ns) else {
                continue;
            };
            let Some((_, _, Some(vel))) = hit(&masks[f], p) else {
                continue;
            };
            let t0 = e.start_ns;
            let (Some(h_prev), Some(h0), Some(h1)) = (
                tr.heading(t0 - 1_000_000_000),
                tr.heading(t0),
                tr.heading(t0 + 1_000_000_000),
            ) else {
                continue;
            };
            let left = (-(h0.sin()), h0.cos());
            let v_lat = vel[0] * left.0 + vel[1] * left.1;
            if v_lat.abs() < 0.3 {
                continue;
            }
            let future = wrap(h1 - h0);
            // No turn carries no sign; more than 60° in a second is turning round, not veering.
            if future.abs() < 2f64.to_radians() || future.abs() > 60f64.to_radians() {
                continue;
            }
            n += 1;
            if future.signum() == -v_lat.signum() {
                agree += 1;
            }
            if future.signum() == wrap(h0 - h_prev).signum() {
                past += 1;
            }
        }
    }
    Ok(GazeLead {
        n,
        gaze_agreement: agree as f64 / n.max(1) as f64,
        past_path_agreement: past as f64 / n.max(1) as f64,
    })
}
