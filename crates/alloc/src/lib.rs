//! The global allocator of the `gazenav` binary and the benches (issue 14, docs/models.md).
//!
//! A training step allocates and frees the same large tensors every step. glibc's malloc hands
//! buffers above its mmap threshold back to the OS and page-faults them in again (the kernel
//! zeroes each page: `clear_page_erms` was about a tenth of a step in `perf`); mimalloc keeps
//! freed memory for reuse, but by default *purges* freed pages 1 s after they are freed
//! (`purge_delay`), so a paper-preset step (2–3 s on 2 cores) faults many of them in again
//! (`clear_page_erms` was 15 % of a paper ViNT step). [`init`] raises the delay to [`PURGE_DELAY_MS`].
//!
//! Linking this crate makes mimalloc the process's allocator; call [`init`] first thing in
//! `main` to apply the purge delay. Benches use [`criterion_main!`](crate::criterion_main)
//! instead of criterion's, which does the same before running the groups.

use std::sync::Once;

/// `mi_option_purge_delay`: index 15 of `mi_option_e` in mimalloc's `include/mimalloc.h` (v2 and
/// v3 alike). libmimalloc-sys 0.1.49 exports no constant for it; the test pins the index by the
/// option's documented default.
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// mimalloc v3's own default purge delay (`options.c`), in milliseconds.
pub const MIMALLOC_DEFAULT_PURGE_DELAY_MS: i64 = 1000;

/// mimalloc for every allocation of a binary that links this crate.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc's purge delay set by [`init`], in milliseconds: freed pages stay mapped this long
/// before they are returned to the OS. Chosen by measurement (docs/models.md, "Issue 14, step
/// 4"): each purge returns whatever is free at that moment, mid-step included, so page faults
/// fall with the delay — over a paper ViNT bench run 542 k at 1 s, ≈ 150 k at 10 s, 2–29 k at
/// 60 s, 1.6 k when never purging — and at 60 s a step is as fast as never purging, while an
/// idle process still gives its memory back after a minute.
pub const PURGE_DELAY_MS: i64 = 60_000;

/// The environment variable by which a user overrides the delay (mimalloc's own name); when it
/// is set, [`init`] leaves mimalloc's setting alone.
pub const PURGE_DELAY_ENV: &str = "MIMALLOC_PURGE_DELAY";

/// What [`init`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PurgeDelay {
    /// The delay was set to [`PURGE_DELAY_MS`].
    Set(i64),
    /// `MIMALLOC_PURGE_DELAY` was set; mimalloc read it at start-up and it stands.
    FromEnvironment,
}

/// Apply gazenav's allocator settings. Idempotent; cheap after the first call.
pub fn init() -> PurgeDelay {
    static ONCE: Once = Once::new();
    if std::env::var_os(PURGE_DELAY_ENV).is_some() {
        return PurgeDelay::FromEnvironment;
    }
    ONCE.call_once(|| {
        // SAFETY: `mi_option_set` writes one entry of mimalloc's static option table (a plain
        // `long`), valid for the whole process; `mi_option_purge_delay` is an in-range option
        // index and any value is accepted (negative: never purge). mimalloc reads the option
        // each time it schedules a purge, so setting it after start-up takes effect from then on.
        #[allow(unsafe_code)]
        unsafe {
            libmimalloc_sys::mi_option_set(
                MI_OPTION_PURGE_DELAY,
                PURGE_DELAY_MS as std::os::raw::c_long,
            );
        }
    });
    PurgeDelay::Set(PURGE_DELAY_MS)
}

/// criterion's `criterion_main!` with [`init`] first, so a bench times what a `gazenav` training
/// run does. The caller depends on criterion; this crate does not (the path resolves where the
/// macro is used).
#[macro_export]
macro_rules! criterion_main {
    ($($group:path),+ $(,)?) => {
        fn main() {
            $crate::init();
            $($group();)+
            ::criterion::Criterion::default()
                .configure_from_args()
                .final_summary();
        }
    };
}

/// mimalloc's current purge delay in milliseconds (what [`init`] set, the environment's, or
/// [`MIMALLOC_DEFAULT_PURGE_DELAY_MS`]).
pub fn purge_delay_ms() -> i64 {
    // SAFETY: `mi_option_get` reads one entry of mimalloc's static option table; the index is
    // in range. It has no other effect than initialising that entry from the environment.
    #[allow(unsafe_code)]
    let v = unsafe { libmimalloc_sys::mi_option_get(MI_OPTION_PURGE_DELAY) };
    // `c_long` is `i64` here but `i32` on Windows: the conversion is only useless on this target.
    #[allow(clippy::useless_conversion)]
    i64::from(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn init_sets_the_purge_delay_unless_the_environment_does() {
        let env = std::env::var_os(PURGE_DELAY_ENV).is_some();
        if !env {
            // Before `init`: mimalloc's own default, which pins the option index.
            assert_eq!(purge_delay_ms(), MIMALLOC_DEFAULT_PURGE_DELAY_MS);
        }
        match init() {
            PurgeDelay::Set(ms) => assert_eq!(purge_delay_ms(), ms),
            PurgeDelay::FromEnvironment => {
                let env: i64 = std::env::var(PURGE_DELAY_ENV)
                    .expect("set")
                    .trim()
                    .parse()
                    .expect("MIMALLOC_PURGE_DELAY is a number");
                assert_eq!(purge_delay_ms(), env);
            }
        }
        // Idempotent, and allocation still works after it.
        let _ = init();
        let v = vec![1u8; 64 << 20];
        assert_eq!(v.iter().map(|&b| u64::from(b)).sum::<u64>(), 64 << 20);
    }
}
