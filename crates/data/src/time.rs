//! Lookups on a recording's clock shared by the importers, the synchronisation and the
//! statistics of other crates (so none of them has to call into another's module).

use crate::types::FrameStamp;

/// Which of two frames [`nearest_frame_by`] picks when a time lies exactly halfway between them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tie {
    /// The earlier frame (what [`nearest_frame`] does).
    Earlier,
    /// The later frame.
    Later,
}

/// Index of the frame nearest in time to `t` (`frames` sorted by time); a tie goes to the earlier
/// frame, a time outside the frames to the first or last one. None if there are no frames.
pub fn nearest_frame(frames: &[FrameStamp], t: i64) -> Option<usize> {
    nearest_frame_by(frames, t, Tie::Earlier)
}

/// [`nearest_frame`] with the choice made on a tie given by `tie`.
pub fn nearest_frame_by(frames: &[FrameStamp], t: i64, tie: Tie) -> Option<usize> {
    if frames.is_empty() {
        return None;
    }
    let i = frames.partition_point(|f| f.t_ns < t);
    if i == 0 {
        return Some(0);
    }
    if i == frames.len() {
        return Some(frames.len() - 1);
    }
    let (before, after) = (t - frames[i - 1].t_ns, frames[i].t_ns - t);
    Some(match tie {
        Tie::Earlier if after < before => i,
        Tie::Earlier => i - 1,
        Tie::Later if before < after => i - 1,
        Tie::Later => i,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(ts: &[i64]) -> Vec<FrameStamp> {
        ts.iter()
            .enumerate()
            .map(|(i, &t_ns)| FrameStamp {
                index: i as u32,
                t_ns,
            })
            .collect()
    }

    #[test]
    fn nearest_with_ties_and_ends() {
        let f = frames(&[10, 20, 40]);
        assert_eq!(nearest_frame(&[], 5), None);
        for (t, earlier, later) in [
            (0, 0, 0),
            (10, 0, 0),
            (14, 0, 0),
            (15, 0, 1),
            (16, 1, 1),
            (20, 1, 1),
            (30, 1, 2),
            (31, 2, 2),
            (40, 2, 2),
            (99, 2, 2),
        ] {
            assert_eq!(nearest_frame(&f, t), Some(earlier), "t = {t}");
            assert_eq!(nearest_frame_by(&f, t, Tie::Later), Some(later), "t = {t}");
        }
    }
}
