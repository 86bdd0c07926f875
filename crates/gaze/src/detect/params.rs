//! Detector settings: the algorithm, I-VT's velocity criterion and the GazeNav defaults.

use super::remodnav::RemodnavParams;
use gazenav_data::UnknownName;

/// Interval assumed between two samples until the stream has shown its own: 5 ms, the 200 Hz of
/// Pupil Labs Neon (and of the simulator's eye).
pub const DEFAULT_SAMPLE_INTERVAL_NS: i64 = 5_000_000;

/// Detection algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The default: [`Method::Remodnav`] for screen-based data (a constant degrees per pixel),
    /// [`Method::Ivt`] for a head-worn scene camera, where REMoDNaV's 2 °/s pursuit threshold
    /// turns the noisy, head-moved gaze into pursuit (docs/gaze.md, measured on the Neon demo).
    Auto,
    /// Adaptive velocity thresholds with PSO and smooth pursuit, after REMoDNaV (the whole
    /// recording is held in memory).
    Remodnav,
    /// [`Method::Remodnav`] with each fixation / pursuit segment relabelled by the spatial
    /// criteria of Larsson et al. (2015) ([`super::LarssonParams`], the paper's thresholds unless
    /// `remodnav.pursuit.larsson` holds others).
    RemodnavLarsson,
    /// Velocity threshold, streaming.
    Ivt,
    /// Dispersion threshold.
    Idt,
}

impl std::str::FromStr for Method {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(Method::Auto),
            "remodnav" | "adaptive" => Ok(Method::Remodnav),
            "remodnav-larsson" | "larsson" => Ok(Method::RemodnavLarsson),
            "ivt" | "i-vt" => Ok(Method::Ivt),
            "idt" | "i-dt" => Ok(Method::Idt),
            _ => Err(UnknownName::new(
                "method",
                s,
                "auto, remodnav, remodnav-larsson, ivt, idt",
            )),
        }
    }
}

impl Method {
    /// The method that runs on data seen through `proj` ([`Method::Auto`] resolved).
    pub fn resolve(self, proj: &crate::angles::Projection) -> Method {
        match (self, proj) {
            (Method::Auto, crate::angles::Projection::DegPerPx(_)) => Method::Remodnav,
            (Method::Auto, crate::angles::Projection::Camera(_)) => Method::Ivt,
            (m, _) => m,
        }
    }
}

/// I-VT's velocity criterion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// Samples faster than this many deg/s are saccade candidates.
    Fixed(f64),
    /// Engbert–Kliegl: λ times the median-based σ of each velocity component, never below
    /// `floor_dps` (which keeps noise-free synthetic data from turning every change into a saccade).
    Adaptive {
        /// How many noise standard deviations a velocity component must exceed (Engbert &
        /// Kliegl's λ; 6 after Engbert & Mergenthaler 2006).
        lambda: f64,
        /// Lowest threshold per component, deg/s.
        floor_dps: f64,
    },
}

/// Detector settings; [`Default`] gives the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Which detector runs: adaptive (REMoDNaV), I-VT (velocity) or I-DT (dispersion).
    pub method: Method,
    /// Settings of the adaptive detector (REMoDNaV's defaults).
    pub remodnav: RemodnavParams,
    /// I-VT velocity criterion.
    pub threshold: Threshold,
    /// I-DT: largest (max h − min h) + (max v − min v) of a fixation, degrees.
    pub dispersion_threshold_deg: f64,
    /// Shortest fixation, ms.
    pub min_fixation_ms: f64,
    /// Shortest saccade, ms.
    pub min_saccade_ms: f64,
    /// Smallest saccade amplitude, degrees.
    pub min_saccade_amplitude_deg: f64,
    /// Half window of the Savitzky–Golay differentiator, ms.
    pub half_window_ms: f64,
    /// Two valid samples further apart than this (ms) belong to different segments.
    pub max_gap_ms: f64,
    /// A run of missing samples lasting within this range (ms) is labelled a blink.
    pub blink_missing_ms: (f64, f64),
}

impl Default for Params {
    fn default() -> Self {
        Params {
            method: Method::Auto,
            remodnav: RemodnavParams::default(),
            threshold: Threshold::Adaptive {
                lambda: 6.0,
                floor_dps: 5.0,
            },
            dispersion_threshold_deg: 1.0,
            min_fixation_ms: 70.0,
            min_saccade_ms: 10.0,
            min_saccade_amplitude_deg: 1.0,
            half_window_ms: 10.0,
            max_gap_ms: 50.0,
            blink_missing_ms: (50.0, 500.0),
        }
    }
}
