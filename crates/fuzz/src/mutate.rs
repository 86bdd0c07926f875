//! A small deterministic mutator for the CI smoke run: what AFL's havoc stage does first (bit
//! flips, interesting integers, byte runs, cuts, duplications, splices between files), driven by
//! a seeded ChaCha RNG so a failure reproduces from its seed and iteration.
//!
//! Written here rather than taken from a crate because the smoke run must work on the stable
//! toolchain without a fuzzing runtime (`libfuzzer-sys` needs nightly, `afl` needs AFL++
//! installed), and this is all it needs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Integers that break length, count and timestamp fields (as AFL's "interesting values").
const INTERESTING: &[i64] = &[
    0,
    1,
    -1,
    127,
    128,
    255,
    256,
    65535,
    65536,
    i32::MAX as i64,
    i32::MIN as i64,
    u32::MAX as i64,
    i64::MAX,
    i64::MIN,
];

/// Tokens that matter to the text formats (separators, numbers that are not finite, ...).
const TOKENS: &[&[u8]] = &[
    b",",
    b"\n",
    b"\t",
    b" ",
    b"nan",
    b"inf",
    b"-inf",
    b"1e308",
    b"-0",
    b"\"",
    b"{",
    b"}",
    b"[",
    b"]",
    b"null",
    b"4294967295",
    b"18446744073709551615",
    b"9223372036854775807",
    b"-9223372036854775808",
    b"\xef\xbb\xbf",
    b"\xff",
    crate::scratch::SEPARATOR,
];

/// A mutator seeded for one target.
pub struct Mutator {
    rng: ChaCha8Rng,
}

impl Mutator {
    /// A mutator whose sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Mutator {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// A mutation of `base` (1, 2 or 4 stacked edits: few, so that most mutants still get past
    /// the header checks); `other` is spliced from sometimes.
    pub fn mutate(&mut self, base: &[u8], other: &[u8]) -> Vec<u8> {
        let mut v = base.to_vec();
        let edits = 1 << self.rng.random_range(0..3);
        for _ in 0..edits {
            self.edit(&mut v, other);
        }
        v.truncate(1 << 16);
        v
    }

    fn pos(&mut self, v: &[u8]) -> usize {
        if v.is_empty() {
            0
        } else {
            self.rng.random_range(0..v.len())
        }
    }

    fn edit(&mut self, v: &mut Vec<u8>, other: &[u8]) {
        match self.rng.random_range(0..9) {
            0 if !v.is_empty() => {
                let i = self.pos(v);
                v[i] ^= 1 << self.rng.random_range(0..8);
            }
            1 if !v.is_empty() => {
                let i = self.pos(v);
                v[i] = self.rng.random();
            }
            2 => {
                // An interesting integer, little-endian, 1/2/4/8 bytes wide (binary fields).
                let x = INTERESTING[self.rng.random_range(0..INTERESTING.len())];
                let w = [1, 2, 4, 8][self.rng.random_range(0..4)];
                let i = self.pos(v);
                let b = x.to_le_bytes();
                for (k, byte) in b.iter().take(w).enumerate() {
                    if let Some(slot) = v.get_mut(i + k) {
                        *slot = *byte;
                    }
                }
            }
            3 => {
                let t = TOKENS[self.rng.random_range(0..TOKENS.len())];
                let i = self.pos(v);
                v.splice(i..i, t.iter().copied());
            }
            4 if !v.is_empty() => {
                // Delete a run.
                let i = self.pos(v);
                let n = self.rng.random_range(1..=(v.len() - i).min(64));
                v.drain(i..i + n);
            }
            5 if !v.is_empty() => {
                // Duplicate a run.
                let i = self.pos(v);
                let n = self.rng.random_range(1..=(v.len() - i).min(256));
                let run: Vec<u8> = v[i..i + n].to_vec();
                let j = self.pos(v);
                v.splice(j..j, run);
            }
            6 => {
                // Truncate (a file cut while writing).
                let i = self.pos(v);
                v.truncate(i);
            }
            7 if !other.is_empty() => {
                // Splice a piece of another seed in.
                let i = self.rng.random_range(0..other.len());
                let n = self.rng.random_range(1..=(other.len() - i).min(512));
                let j = self.pos(v);
                v.splice(j..j, other[i..i + n].iter().copied());
            }
            _ => {
                // An ASCII digit run (text numbers), replacing what is there.
                let i = self.pos(v);
                let n = self.rng.random_range(1..=20);
                let digits: Vec<u8> = (0..n)
                    .map(|_| b'0' + self.rng.random_range(0..10))
                    .collect();
                let end = (i + n).min(v.len());
                v.splice(i..end, digits);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_are_deterministic() {
        let a: Vec<_> = (0..20)
            .map(|_| ())
            .scan(Mutator::new(7), |m, _| Some(m.mutate(b"abc,123\n", b"x")))
            .collect();
        let b: Vec<_> = (0..20)
            .map(|_| ())
            .scan(Mutator::new(7), |m, _| Some(m.mutate(b"abc,123\n", b"x")))
            .collect();
        assert_eq!(a, b);
        assert!(a.iter().any(|m| m.as_slice() != b"abc,123\n"));
    }
}
