//! Segmenting a sample stream into runs of valid samples, shared by the detector and the noise
//! estimate so both differentiate exactly the same stretches of data.

use super::ms;
use crate::samples::Sample;

/// What one sample does to the segment in progress ([`Segmenter::step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Step {
    /// A valid sample (a gaze point, glasses worn, no blink) at gaze pixel `px`. `ended` is the
    /// time of the previous valid sample when the gap since it is longer than the largest gap a
    /// segment may hold, so that the segment ended there and this sample starts a new one.
    Valid {
        /// Gaze pixel.
        px: (f64, f64),
        /// End of the previous segment, if this sample starts a new one after a gap.
        ended: Option<i64>,
    },
    /// A sample without a usable gaze point (missing, blink, not worn). `ended` is the time of the
    /// segment's last valid sample, if a segment was open (this sample ends it).
    Excluded {
        /// Last valid sample of the segment this sample ends, if any.
        ended: Option<i64>,
    },
}

/// Splits a sample stream into segments: runs of valid samples with no gap between consecutive
/// ones longer than `max_gap_ms`.
#[derive(Debug, Clone)]
pub(super) struct Segmenter {
    max_gap_ms: f64,
    /// Time of the latest valid sample of the open segment.
    last: Option<i64>,
}

impl Segmenter {
    /// A segmenter for the given largest gap within a segment, ms.
    pub(super) fn new(max_gap_ms: f64) -> Self {
        Segmenter {
            max_gap_ms,
            last: None,
        }
    }

    /// Time of the latest valid sample of the open segment, if one is open.
    pub(super) fn last(&self) -> Option<i64> {
        self.last
    }

    /// Classifies the next sample and updates the open segment.
    pub(super) fn step(&mut self, s: &Sample) -> Step {
        match s.point.filter(|_| s.worn && !s.blink) {
            Some(px) => {
                let ended = self.last.filter(|&l| ms(s.t_ns - l) > self.max_gap_ms);
                self.last = Some(s.t_ns);
                Step::Valid { px, ended }
            }
            None => Step::Excluded {
                ended: self.last.take(),
            },
        }
    }

    /// Ends the stream: the time of the open segment's last valid sample, if one is open.
    pub(super) fn finish(&mut self) -> Option<i64> {
        self.last.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_and_excluded_samples_end_segments() {
        let mut seg = Segmenter::new(50.0);
        let at = |t_ms: i64| Sample::new(t_ms * 1_000_000, Some((1.0, 2.0)));
        let ended = |s: Step| match s {
            Step::Valid { ended, .. } | Step::Excluded { ended } => ended,
        };
        assert_eq!(ended(seg.step(&at(0))), None);
        assert_eq!(ended(seg.step(&at(50))), None, "50 ms is within the gap");
        assert_eq!(ended(seg.step(&at(101))), Some(50_000_000), "51 ms ends it");
        assert_eq!(seg.last(), Some(101_000_000));
        let mut blink = at(105);
        blink.blink = true;
        assert_eq!(
            seg.step(&blink),
            Step::Excluded {
                ended: Some(101_000_000)
            }
        );
        assert_eq!(seg.step(&blink), Step::Excluded { ended: None });
        assert!(matches!(
            seg.step(&at(110)),
            Step::Valid { ended: None, .. }
        ));
        assert_eq!(seg.finish(), Some(110_000_000));
        assert_eq!(seg.finish(), None);
    }
}
