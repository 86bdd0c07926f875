//! COCO run-length encoded masks, bit-compatible with pycocotools' `maskUtils.encode`.
//!
//! Written by hand because no maintained Rust crate implements the COCO compressed-string
//! encoding (`rleToString` / `rleFrString` in pycocotools' `maskApi.c`); this is a direct port.

use serde::{Deserialize, Serialize};

/// A binary mask in COCO RLE: `size = [height, width]`, `counts` alternate runs of 0s and 1s in
/// column-major (Fortran) order, starting with 0s.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rle {
    /// Image height.
    pub height: u32,
    /// Image width.
    pub width: u32,
    /// Run lengths, starting with a run of zeros (possibly empty).
    pub counts: Vec<u32>,
}

/// Why an RLE does not decode (the caller adds the file and the annotation).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RleError {
    /// The compressed string ends inside a run length.
    #[error("truncated RLE string")]
    Truncated,
    /// A character outside pycocotools' alphabet (`'0'` to `'o'`).
    #[error("invalid RLE character {0:?}")]
    Character(char),
    /// A decoded run length below zero or above `u32::MAX`.
    #[error("invalid run length {0}")]
    RunLength(i64),
    /// A run length of more than [`MAX_RUN_CHARS`] characters (pycocotools reads it into a C
    /// `long` with a shift past its width, which is undefined there and overflowed here).
    #[error("RLE run length longer than {MAX_RUN_CHARS} characters")]
    Overlong,
    /// A mask larger than [`MAX_PIXELS`]: decoding it would allocate that many bytes.
    #[error("mask size {height}x{width} is larger than {MAX_PIXELS} pixels")]
    TooLarge {
        /// Mask height from `size`.
        height: u32,
        /// Mask width from `size`.
        width: u32,
    },
    /// The runs do not add up to the mask's `height × width` pixels.
    #[error("RLE covers {covered} pixels, size {height}x{width} needs {}", u64::from(*.height) * u64::from(*.width))]
    Size {
        /// Pixels the runs cover.
        covered: u64,
        /// Mask height from `size`.
        height: u32,
        /// Mask width from `size`.
        width: u32,
    },
}

/// The most characters one run length may take: 12 × 5 bits hold any delta of two `u32` counts
/// (34 bits with the sign) with room to spare, and keep the shift below 64 bits.
pub const MAX_RUN_CHARS: usize = 12;

/// The largest mask accepted, `height × width` pixels (an 8192 × 8192 image; Neon's scene camera
/// is 1600 × 1200). A few bytes of RLE can claim any size, and [`Rle::decode`] allocates one byte
/// per pixel, so without a bound a hostile `size` made a parser allocate gigabytes.
pub const MAX_PIXELS: u64 = 1 << 26;

fn check_size(height: u32, width: u32) -> Result<(), RleError> {
    if u64::from(height) * u64::from(width) > MAX_PIXELS {
        return Err(RleError::TooLarge { height, width });
    }
    Ok(())
}

/// The JSON form written to files: compressed string counts, as pycocotools.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RleJson {
    /// `[height, width]`.
    pub size: [u32; 2],
    /// Compressed counts string (or, on input, a plain list: see [`RleCounts`]).
    pub counts: RleCounts,
}

/// COCO writes compressed strings; uncompressed `iscrowd` annotations carry plain lists.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum RleCounts {
    /// pycocotools' compressed string.
    Compressed(String),
    /// Plain run lengths.
    Plain(Vec<u32>),
}

impl Rle {
    /// Encodes a row-major binary mask (`mask[y * width + x]`).
    pub fn encode(mask: &[bool], width: u32, height: u32) -> Rle {
        assert_eq!(mask.len(), (width * height) as usize, "mask size");
        let mut counts = Vec::new();
        let mut current = false;
        let mut run = 0u32;
        for x in 0..width as usize {
            for y in 0..height as usize {
                let v = mask[y * width as usize + x];
                if v != current {
                    counts.push(run);
                    run = 0;
                    current = v;
                }
                run += 1;
            }
        }
        counts.push(run);
        Rle {
            height,
            width,
            counts,
        }
    }

    /// Decodes to a row-major binary mask.
    pub fn decode(&self) -> Vec<bool> {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut out = vec![false; w * h];
        let mut pos = 0usize;
        let mut value = false;
        for &c in &self.counts {
            for _ in 0..c {
                if pos >= w * h {
                    break;
                }
                let (x, y) = (pos / h, pos % h);
                out[y * w + x] = value;
                pos += 1;
            }
            value = !value;
        }
        out
    }

    /// Number of foreground pixels.
    pub fn area(&self) -> u64 {
        self.counts
            .iter()
            .skip(1)
            .step_by(2)
            .map(|&c| c as u64)
            .sum()
    }

    /// Whether pixel (x, y) is foreground, without decoding the whole mask.
    pub fn contains(&self, x: u32, y: u32) -> bool {
        if x >= self.width || y >= self.height {
            return false;
        }
        let target = x as u64 * self.height as u64 + y as u64;
        let mut pos = 0u64;
        for (i, &c) in self.counts.iter().enumerate() {
            pos += c as u64;
            if target < pos {
                return i % 2 == 1;
            }
        }
        false
    }

    /// Whether any foreground pixel lies in the inclusive rectangle `[x0, x1] × [y0, y1]`
    /// (clipped to the image), without decoding: per column of the rectangle, its row segment is
    /// tested against the foreground runs (column-major, so a run covers consecutive rows).
    pub fn any_in_rect(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> bool {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x0, y0, x1, y1) = (x0.max(0), y0.max(0), x1.min(w - 1), y1.min(h - 1));
        if x0 > x1 || y0 > y1 {
            return false;
        }
        let mut pos = 0i64;
        for (i, &c) in self.counts.iter().enumerate() {
            let (start, end) = (pos, pos + c as i64); // [start, end)
            pos = end;
            if i % 2 == 0 || c == 0 || end <= x0 * h {
                continue;
            }
            if start > x1 * h + y1 {
                break;
            }
            let first_col = (start / h).max(x0);
            let last_col = ((end - 1) / h).min(x1);
            for col in first_col..=last_col {
                let (a, b) = (col * h + y0, col * h + y1);
                if start <= b && end > a {
                    return true;
                }
            }
        }
        false
    }

    /// Bounding box `[x, y, w, h]` of the foreground (COCO convention), or None if empty.
    pub fn bbox(&self) -> Option<[f64; 4]> {
        let h = self.height as u64;
        let (mut x0, mut y0, mut x1, mut y1) = (u64::MAX, u64::MAX, 0u64, 0u64);
        let mut pos = 0u64;
        for (i, &c) in self.counts.iter().enumerate() {
            let c = c as u64;
            if i % 2 == 1 && c > 0 {
                let (start, end) = (pos, pos + c - 1);
                let (xs, xe) = (start / h, end / h);
                x0 = x0.min(xs);
                x1 = x1.max(xe);
                if xs == xe {
                    y0 = y0.min(start % h);
                    y1 = y1.max(end % h);
                } else {
                    y0 = 0;
                    y1 = h - 1;
                }
            }
            pos += c;
        }
        (x0 != u64::MAX).then(|| {
            [
                x0 as f64,
                y0 as f64,
                (x1 - x0 + 1) as f64,
                (y1 - y0 + 1) as f64,
            ]
        })
    }

    /// pycocotools' compressed string (LEB128-like, 5 bits per char, delta-coded after the
    /// third count).
    pub fn to_string_counts(&self) -> String {
        let mut s = Vec::new();
        for (i, &c) in self.counts.iter().enumerate() {
            let mut x = c as i64;
            if i > 2 {
                x -= self.counts[i - 2] as i64;
            }
            loop {
                let mut ch = (x & 0x1f) as u8;
                x >>= 5;
                let more = if ch & 0x10 != 0 { x != -1 } else { x != 0 };
                if more {
                    ch |= 0x20;
                }
                s.push(ch + 48);
                if !more {
                    break;
                }
            }
        }
        String::from_utf8(s).expect("ascii")
    }

    /// Parses pycocotools' compressed string.
    pub fn from_string_counts(s: &str, height: u32, width: u32) -> Result<Rle, RleError> {
        check_size(height, width)?;
        let bytes = s.as_bytes();
        let mut counts: Vec<u32> = Vec::new();
        let mut p = 0;
        while p < bytes.len() {
            let mut x: i64 = 0;
            let mut k = 0;
            let mut more = true;
            while more {
                if p >= bytes.len() {
                    return Err(RleError::Truncated);
                }
                if k == MAX_RUN_CHARS {
                    return Err(RleError::Overlong);
                }
                let c = bytes[p] as i64 - 48;
                if !(0..64).contains(&c) {
                    return Err(RleError::Character(bytes[p] as char));
                }
                x |= (c & 0x1f) << (5 * k);
                more = c & 0x20 != 0;
                p += 1;
                k += 1;
                if !more && (c & 0x10) != 0 {
                    x |= -1i64 << (5 * k);
                }
            }
            let i = counts.len();
            if i > 2 {
                x += counts[i - 2] as i64;
            }
            if x < 0 || x > u32::MAX as i64 {
                return Err(RleError::RunLength(x));
            }
            counts.push(x as u32);
        }
        let total: u64 = counts.iter().map(|&c| c as u64).sum();
        if total != height as u64 * width as u64 {
            return Err(RleError::Size {
                covered: total,
                height,
                width,
            });
        }
        Ok(Rle {
            height,
            width,
            counts,
        })
    }

    /// JSON form with compressed counts.
    pub fn to_json(&self) -> RleJson {
        RleJson {
            size: [self.height, self.width],
            counts: RleCounts::Compressed(self.to_string_counts()),
        }
    }

    /// From either JSON form.
    pub fn from_json(j: &RleJson) -> Result<Rle, RleError> {
        let [h, w] = j.size;
        match &j.counts {
            RleCounts::Compressed(s) => Rle::from_string_counts(s, h, w),
            RleCounts::Plain(c) => {
                check_size(h, w)?;
                let total: u64 = c.iter().map(|&c| c as u64).sum();
                if total != h as u64 * w as u64 {
                    return Err(RleError::Size {
                        covered: total,
                        height: h,
                        width: w,
                    });
                }
                Ok(Rle {
                    height: h,
                    width: w,
                    counts: c.clone(),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// AFL++'s crash (crates/fuzz/regressions/coco_rle): 13 continuation characters shifted a
    /// 5-bit group past bit 64 ("attempt to shift left with overflow").
    #[test]
    fn overlong_run_is_an_error() {
        assert_eq!(
            Rle::from_string_counts("`[[[[[[[[[[[[0", 0, 0),
            Err(RleError::Overlong)
        );
        // Twelve characters are still read (and then fail as a run length beyond u32, not
        // in the shift).
        assert!(matches!(
            Rle::from_string_counts("[[[[[[[[[[[0", 0, 0),
            Err(RleError::RunLength(_))
        ));
    }

    /// A few bytes may claim any mask size; decoding allocates one byte per pixel.
    #[test]
    fn masks_larger_than_max_pixels_are_refused() {
        let huge = RleJson {
            size: [65535, 65535],
            counts: RleCounts::Plain(vec![65535 * 65535]),
        };
        assert!(matches!(
            Rle::from_json(&huge),
            Err(RleError::TooLarge {
                height: 65535,
                width: 65535
            })
        ));
        assert!(matches!(
            Rle::from_string_counts("0", 65535, 65535),
            Err(RleError::TooLarge { .. })
        ));
        let ok = Rle::from_json(&RleJson {
            size: [8192, 8192],
            counts: RleCounts::Plain(vec![1 << 26]),
        })
        .unwrap();
        assert_eq!(ok.area(), 0);
    }

    #[test]
    fn round_trip_and_known_pycocotools_string() {
        // 3×4 mask (h=3, w=4) with a 2×2 block at x=1..2, y=0..1.
        let (w, h) = (4u32, 3u32);
        let mut m = vec![false; 12];
        for y in 0..2 {
            for x in 1..3 {
                m[y * 4 + x] = true;
            }
        }
        let rle = Rle::encode(&m, w, h);
        // Column-major: col0 = 000, col1 = 110, col2 = 110, col3 = 000 → runs 3,2,1,2,4.
        assert_eq!(rle.counts, vec![3, 2, 1, 2, 4]);
        // By hand: 3→'3', 2→'2', 1→'1', 2−2=0→'0', 4−1=3→'3'; pycocotools.mask.encode of the
        // same mask gives b'32103' (checked with pycocotools 2.0).
        assert_eq!(rle.to_string_counts(), "32103");
        let back = Rle::from_string_counts("32103", h, w).unwrap();
        assert_eq!(back, rle);
        assert_eq!(back.decode(), m);
        assert_eq!(rle.area(), 4);
        assert_eq!(rle.bbox(), Some([1.0, 0.0, 2.0, 2.0]));
        assert!(rle.contains(1, 1) && !rle.contains(1, 2) && !rle.contains(0, 0));
    }

    /// A disk of radius 4 at (9, 5) plus a 2×3 block at the top-left of a 16×12 image; the
    /// string, area and box are pycocotools 2.0's output for the same mask.
    #[test]
    fn matches_pycocotools_on_a_disk() {
        let (w, h) = (16u32, 12u32);
        let mut m = vec![false; (w * h) as usize];
        for y in 0..h as i32 {
            for x in 0..w as i32 {
                m[(y * w as i32 + x) as usize] =
                    (x - 9).pow(2) + (y - 5).pow(2) <= 16 || (y < 3 && x < 2);
            }
        }
        let rle = Rle::encode(&m, w, h);
        assert_eq!(rle.to_string_counts(), "0390Y1NgN4M2O0O20N101N3Le0");
        assert_eq!(rle.area(), 55);
        assert_eq!(rle.bbox(), Some([0.0, 0.0, 14.0, 10.0]));
        assert_eq!(
            Rle::from_string_counts("0390Y1NgN4M2O0O20N101N3Le0", h, w)
                .unwrap()
                .decode(),
            m
        );
    }

    #[test]
    fn large_counts_and_negative_deltas_round_trip() {
        let rle = Rle {
            height: 480,
            width: 640,
            counts: vec![100_000, 5000, 20, 60, 202_120],
        };
        let s = rle.to_string_counts();
        assert_eq!(Rle::from_string_counts(&s, 480, 640).unwrap(), rle);
        assert_eq!(
            Rle::from_string_counts(&s, 480, 641)
                .unwrap_err()
                .to_string(),
            "RLE covers 307200 pixels, size 480x641 needs 307680"
        );
    }

    #[test]
    fn malformed_strings_say_what_is_wrong() {
        assert_eq!(
            Rle::from_string_counts("3\u{7f}", 1, 3),
            Err(RleError::Character('\u{7f}'))
        );
        // '`' (48 + 48) has the continuation bit set and nothing follows.
        assert_eq!(Rle::from_string_counts("`", 1, 1), Err(RleError::Truncated));
        let plain = RleJson {
            size: [2, 2],
            counts: RleCounts::Plain(vec![1, 2]),
        };
        assert_eq!(
            Rle::from_json(&plain).unwrap_err().to_string(),
            "RLE covers 3 pixels, size 2x2 needs 4"
        );
    }
}

#[cfg(test)]
mod rect_tests {
    use super::*;

    #[test]
    fn any_in_rect_matches_a_pixel_scan() {
        let (w, h) = (13u32, 9u32);
        let mut m = vec![false; (w * h) as usize];
        for (x, y) in [(2, 3), (3, 3), (10, 0), (12, 8), (6, 5), (6, 6)] {
            m[y * w as usize + x] = true;
        }
        let rle = Rle::encode(&m, w, h);
        for x0 in -2..14i64 {
            for y0 in -2..10i64 {
                for (dx, dy) in [(0, 0), (1, 2), (3, 1), (4, 4)] {
                    let (x1, y1) = (x0 + dx, y0 + dy);
                    let scan = (x0..=x1).any(|x| {
                        (y0..=y1).any(|y| x >= 0 && y >= 0 && rle.contains(x as u32, y as u32))
                    });
                    assert_eq!(
                        rle.any_in_rect(x0, y0, x1, y1),
                        scan,
                        "{x0},{y0} → {x1},{y1}"
                    );
                }
            }
        }
    }
}
