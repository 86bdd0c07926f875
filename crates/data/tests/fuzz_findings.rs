//! What AFL++ found in the data crate's parsers (docs/fuzzing.md), each on its minimised input
//! from `crates/fuzz/regressions/`: a clean, named refusal now, where there was a panic or an
//! allocation of hundreds of MB.

use gazenav_data::import::positions::{PositionsCsv, TimeUnit};
use gazenav_data::{sync, Recording};

/// A timestamp of 3e33 ns saturated to i64::MAX and the clock offset then overflowed the sum.
#[test]
fn positions_timestamp_plus_offset_does_not_overflow() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("positions.csv");
    std::fs::write(
        &p,
        include_bytes!("../../fuzz/regressions/positions_csv/timestamp-plus-offset-overflow.csv"),
    )
    .unwrap();
    let e = PositionsCsv::new(&p)
        .for_each(|_| Ok(()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("positions.csv") && e.contains("line 4") && e.contains("cannot parse timestamp"),
        "{e}"
    );
    let mut cfg = PositionsCsv::new(&p);
    cfg.unit = TimeUnit::S;
    let e = cfg.for_each(|_| Ok(())).unwrap_err().to_string();
    assert!(e.contains("line 2") || e.contains("line 4"), "{e}");
    // In range but with an offset that overflows.
    std::fs::write(&p, "t_ns,x_m,y_m\n9223372036854775000,0,0\n").unwrap();
    let mut cfg = PositionsCsv::new(&p);
    cfg.clock_offset_ns = 1_000_000;
    let e = cfg.for_each(|_| Ok(())).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("clock offset"), "{e}");
}

/// Two frames 11.5 days apart (with positions over the same days) made synchronise hold 5
/// million steps: 575 MB and seconds of work from a 9 KB recording.
#[test]
fn synchronising_a_span_of_days_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let input = include_bytes!("../../fuzz/regressions/recording/slow-sync-days-apart.bin");
    let names = [
        "meta.json",
        "frames.csv",
        "gaze.csv",
        "positions.csv",
        "events.csv",
        "instances.jsonl",
        "agents.jsonl",
    ];
    let sep: &[u8] = b"\n=FZ=\n";
    let mut rest: &[u8] = input;
    for n in names {
        let (part, next) = match rest.windows(sep.len()).position(|w| w == sep) {
            Some(i) => (&rest[..i], &rest[i + sep.len()..]),
            None => (rest, &b""[..]),
        };
        if !part.is_empty() {
            std::fs::write(tmp.path().join(n), part).unwrap();
        }
        rest = next;
    }
    let rec = Recording::open(tmp.path()).unwrap();
    let e = sync::synchronise(&rec, &sync::SyncConfig::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("frames.csv") && e.contains("more than the 24 h"),
        "{e}"
    );
}
