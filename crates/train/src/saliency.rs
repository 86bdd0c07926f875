//! Semantic Saliency Matching (Gaze2Nav, Yu et al. 2026, "Semantic Saliency Matching";
//! non-learned).
//!
//! A tracked pedestrian is salient at step `t` if
//! 1. *gaze hits it*: some pixel of its segmentation mask lies in the square hit window around
//!    the gaze point `ĝ_t`, or
//! 2. gaze hit it at some step in `[t − τ, t − 1]` and it is still visible at `t`.
//!
//! The output is the set of salient track ids and the binary map `M_t ∈ {0,1}^{H×W}`, the union
//! of the salient pedestrians' masks.
//!
//! The paper gives neither the window nor τ; the defaults ([`SaliencyParams::default`]) are the
//! authors' (Polluxiaga/CRUEL `generate_gt_salient_ids.py`): a **15×15 px square** (offsets
//! −7 … +7) around the integer fixation at their 160 px-wide frames — scaled here to the
//! matcher's width — and the union of hits over **the current and 13 previous steps** (τ = 13,
//! 2.8 s at 5 Hz: a hit stops counting 2.8 s after it), restricted to ids visible at `t`.
//!
//! Choices of gazenav's own:
//! - Memory counts *gaze hits* only, not saliency carried by memory itself: were "marked salient"
//!   recursive, anyone looked at once would stay salient for as long as they stay visible and τ
//!   would have no effect.
//! - Steps are the caller's 5 Hz sample indices, passed explicitly, so a gap in the input (a
//!   dropped frame) ages the memory by its real length.
//! - A gaze point inside several (overlapping) masks makes each of them salient; an untracked
//!   detection (`track_id = None`) hit by gaze enters `M_t` but has no id and no memory.
//! - No gaze (blink, lost track) is no hit; memory still applies.

use gazenav_data::{FrameInstances, Instance, Rle};
use std::collections::{BTreeMap, BTreeSet};

/// The authors' memory τ in 5 Hz steps: hits of the current and 13 previous steps count (2.8 s).
pub const PAPER_MEMORY_STEPS: u64 = 13;
/// The authors' hit window: a 15×15 px square at [`REFERENCE_WIDTH`].
pub const PAPER_HIT_WINDOW_PX: u32 = 15;
/// Frame width (px) at which the hit window is given: the authors' 160×128 frames.
pub const REFERENCE_WIDTH: u32 = 160;

/// Parameters of Semantic Saliency Matching.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SaliencyParams {
    /// Memory τ, steps: a hit at step s counts at s … s + τ.
    pub memory_steps: u64,
    /// Side of the square hit window in pixels at [`REFERENCE_WIDTH`] (odd; 1 = the exact pixel).
    pub hit_window_px: u32,
}

impl Default for SaliencyParams {
    /// The authors' values: τ = 13 steps, a 15 px window.
    fn default() -> Self {
        SaliencyParams {
            memory_steps: PAPER_MEMORY_STEPS,
            hit_window_px: PAPER_HIT_WINDOW_PX,
        }
    }
}

impl SaliencyParams {
    /// Half side of the hit window at a frame `width` px wide: `⌊side/2⌋` scaled from
    /// [`REFERENCE_WIDTH`] and rounded (7 at 160 px, 4 at 85 px).
    pub fn half_window(&self, width: u32) -> u32 {
        ((self.hit_window_px / 2) as f64 * width as f64 / REFERENCE_WIDTH as f64).round() as u32
    }

    /// How long a hit is remembered, seconds at `rate_hz` steps per second (2.8 s at 5 Hz).
    pub fn memory_s(&self, rate_hz: f64) -> f64 {
        (self.memory_steps + 1) as f64 / rate_hz
    }
}

/// Output of one matching step.
#[derive(Debug, Clone, PartialEq)]
pub struct Saliency {
    /// Salient track ids at `t`.
    pub ids: BTreeSet<u32>,
    /// `M_t`, row-major (`mask[y · width + x]`), `width × height` of the frame's masks.
    pub mask: Vec<bool>,
    /// Mask width, pixels.
    pub width: u32,
    /// Mask height, pixels.
    pub height: u32,
}

/// Stateful matcher: feed it the steps of one recording in order.
#[derive(Debug, Clone)]
pub struct SaliencyMatcher {
    /// Memory and hit window.
    pub params: SaliencyParams,
    /// Half side of the hit window at the masks' width, px.
    half: u32,
    /// Width and height of `M_t` (the frames' mask size).
    size: (u32, u32),
    /// Last step at which gaze hit each track id.
    last_hit: BTreeMap<u32, u64>,
}

impl SaliencyMatcher {
    /// A matcher for masks of `width × height` pixels.
    pub fn new(params: SaliencyParams, width: u32, height: u32) -> Self {
        SaliencyMatcher {
            params,
            half: params.half_window(width),
            size: (width, height),
            last_hit: BTreeMap::new(),
        }
    }

    /// Forgets all memory (start of a new recording).
    pub fn reset(&mut self) {
        self.last_hit.clear();
    }

    /// One step: `t` is the step index (non-decreasing), `frame` the tracked instances visible at
    /// `t`, `gaze` the gaze point normalised to `[0, 1]²` (`ĝ_t`; pixel = `⌊g · size⌋`), if any.
    ///
    /// # Errors
    /// If an instance mask is malformed or not of the matcher's size.
    pub fn step(
        &mut self,
        t: u64,
        frame: &FrameInstances,
        gaze: Option<[f64; 2]>,
    ) -> Result<Saliency, MaskError> {
        let (w, h) = self.size;
        let px = gaze.map(|g| {
            let x = ((g[0] * w as f64).floor().max(0.0) as u32).min(w.saturating_sub(1));
            let y = ((g[1] * h as f64).floor().max(0.0) as u32).min(h.saturating_sub(1));
            (x, y)
        });
        let mut ids = BTreeSet::new();
        let mut mask = vec![false; w as usize * h as usize];
        let inside = gaze.is_some_and(|g| (0.0..1.0).contains(&g[0]) && (0.0..1.0).contains(&g[1]));
        let r = self.half as i64;
        for inst in &frame.instances {
            let rle = instance_mask(inst, self.size)?;
            // Rule 1 only for gaze inside the image (a clamped off-image point is no hit).
            let hit = inside
                && px.is_some_and(|(x, y)| {
                    rle.any_in_rect(x as i64 - r, y as i64 - r, x as i64 + r, y as i64 + r)
                });
            let remembered = inst
                .track_id
                .and_then(|id| self.last_hit.get(&id))
                .is_some_and(|&s| s < t && t - s <= self.params.memory_steps);
            if hit {
                if let Some(id) = inst.track_id {
                    self.last_hit.insert(id, t);
                }
            }
            if hit || remembered {
                if let Some(id) = inst.track_id {
                    ids.insert(id);
                }
                union_into(&mut mask, &rle);
            }
        }
        // Hits older than τ can never count again.
        let tau = self.params.memory_steps;
        self.last_hit.retain(|_, s| t - (*s).min(t) <= tau);
        Ok(Saliency {
            ids,
            mask,
            width: w,
            height: h,
        })
    }
}

/// Why an instance mask cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaskError {
    /// The RLE does not decode.
    #[error(transparent)]
    Rle(#[from] gazenav_data::rle::RleError),
    /// The mask is not of the camera's size.
    #[error("mask is {width}×{height}, expected the camera's {camera_width}×{camera_height}")]
    Size {
        /// Mask width, px.
        width: u32,
        /// Mask height, px.
        height: u32,
        /// Camera width, px.
        camera_width: u32,
        /// Camera height, px.
        camera_height: u32,
    },
}

/// An instance's mask, checked to be of the camera size `(width, height)`.
pub(crate) fn instance_mask(inst: &Instance, (w, h): (u32, u32)) -> Result<Rle, MaskError> {
    let rle = Rle::from_json(&inst.mask)?;
    if (rle.width, rle.height) != (w, h) {
        return Err(MaskError::Size {
            width: rle.width,
            height: rle.height,
            camera_width: w,
            camera_height: h,
        });
    }
    Ok(rle)
}

/// ORs `rle` into the same-size row-major `mask`.
pub(crate) fn union_into(mask: &mut [bool], rle: &Rle) {
    for (m, v) in mask.iter_mut().zip(rle.decode()) {
        *m |= v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: u32 = 8;
    const H: u32 = 6;

    /// A rectangular mask `[x0, x1) × [y0, y1)`.
    fn rect(id: Option<u32>, x0: u32, x1: u32, y0: u32, y1: u32) -> Instance {
        let mut m = vec![false; (W * H) as usize];
        for y in y0..y1 {
            for x in x0..x1 {
                m[(y * W + x) as usize] = true;
            }
        }
        Instance {
            track_id: id,
            bbox: [x0 as f64, y0 as f64, (x1 - x0) as f64, (y1 - y0) as f64],
            mask: Rle::encode(&m, W, H).to_json(),
            ground: None,
            velocity: None,
        }
    }

    fn frame(instances: Vec<Instance>) -> FrameInstances {
        FrameInstances {
            frame: 0,
            t_ns: 0,
            instances,
        }
    }

    /// Normalised gaze at the centre of pixel (x, y).
    fn at(x: u32, y: u32) -> Option<[f64; 2]> {
        Some([(x as f64 + 0.5) / W as f64, (y as f64 + 0.5) / H as f64])
    }

    /// The exact-pixel test with memory `tau` (the unit tests' small masks).
    fn exact(tau: u64) -> SaliencyParams {
        SaliencyParams {
            memory_steps: tau,
            hit_window_px: 1,
        }
    }

    fn ids(s: &Saliency) -> Vec<u32> {
        s.ids.iter().copied().collect()
    }

    #[test]
    fn hit_marks_the_pedestrian_and_its_mask() {
        let mut m = SaliencyMatcher::new(exact(5), W, H);
        let f = frame(vec![rect(Some(1), 0, 2, 0, 3), rect(Some(2), 5, 8, 2, 6)]);
        let s = m.step(0, &f, at(6, 3)).unwrap();
        assert_eq!(ids(&s), vec![2]);
        assert_eq!(s.mask.iter().filter(|&&v| v).count(), 3 * 4);
        assert!(s.mask[(3 * W + 6) as usize] && !s.mask[0]);
    }

    #[test]
    fn miss_marks_nothing() {
        let mut m = SaliencyMatcher::new(exact(5), W, H);
        let f = frame(vec![rect(Some(1), 0, 2, 0, 3)]);
        let s = m.step(0, &f, at(4, 4)).unwrap();
        assert!(s.ids.is_empty() && s.mask.iter().all(|&v| !v));
        let s = m.step(1, &f, None).unwrap();
        assert!(s.ids.is_empty());
        // Off-image gaze is no hit even though it clamps onto the mask's corner pixel.
        let s = m.step(2, &f, Some([-0.3, -0.1])).unwrap();
        assert!(s.ids.is_empty());
    }

    #[test]
    fn memory_within_tau_then_expiry() {
        let mut m = SaliencyMatcher::new(exact(2), W, H);
        let f = frame(vec![rect(Some(7), 0, 2, 0, 3)]);
        assert_eq!(ids(&m.step(10, &f, at(1, 1)).unwrap()), vec![7]); // hit
        assert_eq!(ids(&m.step(11, &f, at(5, 5)).unwrap()), vec![7]); // t − 1 ∈ window
        assert_eq!(ids(&m.step(12, &f, None).unwrap()), vec![7]); // t − τ ∈ window
        let s = m.step(13, &f, at(5, 5)).unwrap(); // last hit t − 3 > τ: expired
        assert!(s.ids.is_empty() && s.mask.iter().all(|&v| !v));
        // Memory counts hits only: a new hit restarts the window from there.
        assert_eq!(ids(&m.step(14, &f, at(0, 0)).unwrap()), vec![7]);
        assert_eq!(ids(&m.step(16, &f, None).unwrap()), vec![7]);
        assert!(m.step(17, &f, None).unwrap().ids.is_empty());
    }

    #[test]
    fn leaving_the_view_drops_a_remembered_pedestrian() {
        let mut m = SaliencyMatcher::new(exact(5), W, H);
        let a = rect(Some(3), 0, 2, 0, 3);
        let b = rect(Some(4), 5, 8, 2, 6);
        m.step(0, &frame(vec![a.clone(), b.clone()]), at(0, 0))
            .unwrap();
        // 3 is out of view at step 1: not salient, and its mask cannot be in M_t.
        let s = m.step(1, &frame(vec![b.clone()]), None).unwrap();
        assert!(s.ids.is_empty() && s.mask.iter().all(|&v| !v));
        // Back in view within τ of the hit: salient again by memory.
        let s = m.step(2, &frame(vec![a, b]), None).unwrap();
        assert_eq!(ids(&s), vec![3]);
    }

    #[test]
    fn union_of_hit_and_remembered_masks() {
        let mut m = SaliencyMatcher::new(exact(5), W, H);
        let f = frame(vec![
            rect(Some(1), 0, 2, 0, 3),
            rect(Some(2), 5, 8, 2, 6),
            rect(None, 3, 4, 0, 1),
        ]);
        m.step(0, &f, at(0, 0)).unwrap();
        let s = m.step(1, &f, at(3, 0)).unwrap(); // 1 by memory, untracked by a hit
        assert_eq!(ids(&s), vec![1]);
        assert_eq!(s.mask.iter().filter(|&&v| v).count(), 2 * 3 + 1);
        let s = m.step(2, &f, at(7, 5)).unwrap();
        assert_eq!(ids(&s), vec![1, 2]);
        assert_eq!(s.mask.iter().filter(|&&v| v).count(), 2 * 3 + 3 * 4);
    }

    #[test]
    fn wrong_mask_size_is_an_error() {
        let mut m = SaliencyMatcher::new(exact(5), W + 1, H);
        assert!(m
            .step(0, &frame(vec![rect(Some(1), 0, 2, 0, 3)]), at(0, 0))
            .is_err());
    }

    /// A pedestrian mask `[x0, x1) × [y0, y1)` in a frame of `w × h`.
    fn rect_in(w: u32, h: u32, id: u32, x0: u32, x1: u32, y0: u32, y1: u32) -> Instance {
        let mut m = vec![false; (w * h) as usize];
        for y in y0..y1 {
            for x in x0..x1 {
                m[(y * w + x) as usize] = true;
            }
        }
        Instance {
            track_id: Some(id),
            bbox: [x0 as f64, y0 as f64, (x1 - x0) as f64, (y1 - y0) as f64],
            mask: Rle::encode(&m, w, h).to_json(),
            ground: None,
            velocity: None,
        }
    }

    #[test]
    fn paper_window_at_160x128() {
        // The authors' frames: a mask covering x ∈ [100, 110), y ∈ [40, 90). A fixation 5 px
        // left of its edge (x = 94.5) is a hit (window ±7 px); one 15 px left (x = 84.5) is not.
        let (w, h) = (160, 128);
        let p = SaliencyParams::default();
        assert_eq!(p.half_window(w), 7);
        assert_eq!(p.half_window(85), 4);
        let f = frame(vec![rect_in(w, h, 1, 100, 110, 40, 90)]);
        let g = |x: f64, y: f64| Some([x / w as f64, y / h as f64]);
        let mut m = SaliencyMatcher::new(p, w, h);
        assert_eq!(
            ids(&m.step(0, &f, g(94.5, 60.5)).unwrap()),
            vec![1],
            "5 px away is a hit"
        );
        let mut m = SaliencyMatcher::new(p, w, h);
        assert!(
            m.step(0, &f, g(84.5, 60.5)).unwrap().ids.is_empty(),
            "15 px away is no hit"
        );
        // Diagonal: 5 px left and 5 px above the corner (100, 40) is inside the square window.
        let mut m = SaliencyMatcher::new(p, w, h);
        assert_eq!(ids(&m.step(0, &f, g(95.5, 35.5)).unwrap()), vec![1]);
        // The exact-pixel test (window 1) misses the 5 px fixation.
        let mut m = SaliencyMatcher::new(exact(13), w, h);
        assert!(m.step(0, &f, g(94.5, 60.5)).unwrap().ids.is_empty());
    }

    #[test]
    fn paper_memory_expires_after_2_8_s() {
        let (w, h) = (160, 128);
        let p = SaliencyParams::default();
        assert!((p.memory_s(5.0) - 2.8).abs() < 1e-12);
        let f = frame(vec![rect_in(w, h, 4, 10, 30, 10, 60)]);
        let mut m = SaliencyMatcher::new(p, w, h);
        let away = Some([0.9, 0.9]);
        assert_eq!(
            ids(&m.step(0, &f, Some([20.5 / 160.0, 30.5 / 128.0])).unwrap()),
            vec![4]
        ); // hit at 0 s
        for t in 1..=13 {
            assert_eq!(
                ids(&m.step(t, &f, away).unwrap()),
                vec![4],
                "step {t} ({} s) still remembered",
                t as f64 * 0.2
            );
        }
        assert!(
            m.step(14, &f, away).unwrap().ids.is_empty(),
            "2.8 s after the hit it is gone"
        );
    }
}
