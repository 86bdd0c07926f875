//! Detector settings: the algorithm, I-VT's velocity criterion and the GazeNav defaults.

use gazenav_data::UnknownName;

/// Interval assumed between two samples until the stream has shown its own: 5 ms, the 200 Hz of
/// Pupil Labs Neon (and of the simulator's eye).
pub const DEFAULT_SAMPLE_INTERVAL_NS: i64 = 5_000_000;

/// Detection algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Velocity threshold (default).
    Ivt,
    /// Dispersion threshold.
    Idt,
}

impl std::str::FromStr for Method {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "ivt" | "i-vt" => Ok(Method::Ivt),
            "idt" | "i-dt" => Ok(Method::Idt),
            _ => Err(UnknownName::new("method", s, "ivt, idt")),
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
    /// Which detector runs: I-VT (velocity) or I-DT (dispersion).
    pub method: Method,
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
            method: Method::Ivt,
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
