//! Summary statistics over seeds and runs, shared by every crate that reports a table (one
//! definition, so "± sd" means the same thing in every table).

use serde::{Deserialize, Serialize};

/// Mean and sample standard deviation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanSd {
    /// Arithmetic mean over the values.
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 for one value).
    pub sd: f64,
}

impl MeanSd {
    /// Of `v` (NaN mean when empty).
    pub fn of(v: &[f64]) -> MeanSd {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = if v.len() > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        MeanSd { mean, sd }
    }
}

#[cfg(test)]
mod tests {
    use super::MeanSd;

    #[test]
    fn sample_sd_by_hand() {
        let m = MeanSd::of(&[1.0, 2.0, 3.0, 6.0]);
        assert_eq!(m.mean, 3.0);
        // Σ(x − 3)² = 4 + 1 + 0 + 9 = 14, over n − 1 = 3.
        assert!((m.sd - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(MeanSd::of(&[2.5]), MeanSd { mean: 2.5, sd: 0.0 });
        assert!(MeanSd::of(&[]).mean.is_nan());
    }
}
