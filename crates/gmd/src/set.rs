//! The study's tuples (image, gaze map, action) held as bytes: a 66×200 RGB crop is 39.6 KB
//! and its gaze map 13.2 KB, so tens of thousands fit in memory where normalised f32 crops
//! (158 KB each) would not. Tensors are built per batch.

use serde::{Deserialize, Serialize};

/// Crop height (PilotNet's input).
pub const CROP_H: usize = 66;
/// Crop width.
pub const CROP_W: usize = 200;
/// Pixels of one crop.
pub const CROP_PX: usize = CROP_H * CROP_W;

/// Which part of the study a tuple belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Training environments, training trials.
    Train,
    /// Held out of the training trials for grid searches (dp, lr), never the test set.
    Validation,
    /// Training environments, other trials ("seen").
    Seen,
    /// Held-out environments ("unseen").
    Unseen,
}

impl Split {
    /// The name used in tables and JSON (`seen`, `unseen`, …).
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::Seen => "seen",
            Split::Unseen => "unseen",
        }
    }
}

/// One tuple's metadata.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TupleMeta {
    /// Steering label s ∈ [−1, 1].
    pub steering: f32,
    /// The expert's mode (the paper's command switch: 0 following, 1 passing).
    pub mode: u8,
    /// Environment index.
    pub env: u8,
    /// Recording index within the study.
    pub recording: u32,
    /// Frame index within the recording.
    pub frame: u32,
    /// Split.
    pub split: Split,
    /// Mean gaze point of the window in crop pixels (x, y), if any sample fell in the crop.
    pub gaze_xy: Option<(f32, f32)>,
}

/// Tuples in one place: images `[N, 66, 200, 3]` u8, real gaze maps `[N, 66, 200]` u8 (peak
/// 255), and optionally maps estimated by the gaze network, same layout.
#[derive(Debug, Clone, Default)]
pub struct TupleSet {
    /// RGB crops, row-major, interleaved.
    pub images: Vec<u8>,
    /// Ground-truth gaze maps (max-normalised, ×255).
    pub real_maps: Vec<u8>,
    /// Estimated gaze maps (Pix2Pix), when computed.
    pub est_maps: Option<Vec<u8>>,
    /// Per-tuple metadata.
    pub meta: Vec<TupleMeta>,
}

impl TupleSet {
    /// Number of tuples.
    pub fn len(&self) -> usize {
        self.meta.len()
    }

    /// True without tuples.
    pub fn is_empty(&self) -> bool {
        self.meta.is_empty()
    }

    /// Appends a tuple (`image` 66×200×3, `map` 66×200).
    pub fn push(&mut self, image: &[u8], map: &[u8], meta: TupleMeta) {
        assert_eq!(image.len(), 3 * CROP_PX, "crop must be 66×200×3");
        assert_eq!(map.len(), CROP_PX, "gaze map must be 66×200");
        self.images.extend_from_slice(image);
        self.real_maps.extend_from_slice(map);
        self.meta.push(meta);
    }

    /// Tuple `i`'s image bytes.
    pub fn image(&self, i: usize) -> &[u8] {
        &self.images[3 * CROP_PX * i..3 * CROP_PX * (i + 1)]
    }

    /// Tuple `i`'s real gaze map.
    pub fn real_map(&self, i: usize) -> &[u8] {
        &self.real_maps[CROP_PX * i..CROP_PX * (i + 1)]
    }

    /// Tuple `i`'s estimated gaze map, if estimated maps exist.
    pub fn est_map(&self, i: usize) -> Option<&[u8]> {
        self.est_maps
            .as_ref()
            .map(|m| &m[CROP_PX * i..CROP_PX * (i + 1)])
    }

    /// Indices of the tuples of `split`.
    pub fn indices(&self, split: Split) -> Vec<usize> {
        (0..self.len())
            .filter(|&i| self.meta[i].split == split)
            .collect()
    }

    /// Per-channel mean and standard deviation of the RGB values (in [0, 1]) over `indices`:
    /// the input normalisation, taken from the training tuples only.
    pub fn channel_stats(&self, indices: &[usize]) -> Normalisation {
        let mut sum = [0f64; 3];
        let mut sq = [0f64; 3];
        let mut gray = (0f64, 0f64);
        for &i in indices {
            for px in self.image(i).chunks_exact(3) {
                for c in 0..3 {
                    let v = px[c] as f64 / 255.0;
                    sum[c] += v;
                    sq[c] += v * v;
                }
                let g = luma(px) as f64;
                gray.0 += g;
                gray.1 += g * g;
            }
        }
        let n = (indices.len() * CROP_PX).max(1) as f64;
        let stat = |s: f64, q: f64| {
            let m = s / n;
            (m as f32, ((q / n - m * m).max(1e-12)).sqrt() as f32)
        };
        let rgb = [0, 1, 2].map(|c| stat(sum[c], sq[c]));
        Normalisation {
            mean: rgb.map(|s| s.0),
            std: rgb.map(|s| s.1),
            gray: stat(gray.0, gray.1),
        }
    }
}

/// ITU-R BT.601 luma of an RGB pixel, in [0, 1] (the gaze-as-input variant's grayscale).
pub fn luma(px: &[u8]) -> f32 {
    (0.299 * px[0] as f32 + 0.587 * px[1] as f32 + 0.114 * px[2] as f32) / 255.0
}

/// Input normalisation: per-channel statistics of the training crops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// RGB means (values in [0, 1]).
    pub mean: [f32; 3],
    /// RGB standard deviations.
    pub std: [f32; 3],
    /// Grayscale (mean, std), for the gaze-as-input variant's two channels.
    pub gray: (f32, f32),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(split: Split) -> TupleMeta {
        TupleMeta {
            steering: 0.0,
            mode: 0,
            env: 0,
            recording: 0,
            frame: 0,
            split,
            gaze_xy: None,
        }
    }

    #[test]
    fn stats_of_two_constant_crops() {
        let mut s = TupleSet::default();
        s.push(
            &vec![0u8; 3 * CROP_PX],
            &vec![0u8; CROP_PX],
            meta(Split::Train),
        );
        s.push(
            &vec![255u8; 3 * CROP_PX],
            &vec![0u8; CROP_PX],
            meta(Split::Seen),
        );
        assert_eq!(s.indices(Split::Seen), vec![1]);
        let n = s.channel_stats(&[0, 1]);
        for c in 0..3 {
            assert!((n.mean[c] - 0.5).abs() < 1e-6 && (n.std[c] - 0.5).abs() < 1e-6);
        }
        assert!((n.gray.0 - 0.5).abs() < 1e-4);
    }
}
