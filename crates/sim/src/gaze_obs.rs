//! The gaze state handed to the walker each control step. It has its own module because both the
//! controller seam ([`crate::ego`]) and the latent-intent model ([`crate::intent`]) read it, while
//! `ego` uses `intent`'s types: with it here, the modules depend on each other one way only.

/// Where the gaze is at a control step: what the walker's controller and the intent model see
/// of the eye.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GazeObs {
    /// The pedestrian being fixated, if any.
    pub fixated: Option<u32>,
    /// When the current fixation started, s.
    pub onset_s: f64,
    /// Current gaze point in pixels, if not blinking.
    pub point_px: Option<(f64, f64)>,
    /// The anticipatory fixation being made now: the id of the [`crate::intent::LookRequest`] it
    /// serves.
    pub look: Option<u32>,
}
