//! Speed of gazenav's detectors on samples held in memory, for the table beside pymovements and
//! REMoDNaV (`bench/speed_compare.py` times those on the same samples; `bench/speed.sh` runs
//! both in one session).
//!
//! ```text
//! cargo run --release -p gazenav-gaze --example speed -- [ANDERSSON_DIR]
//! ```
//!
//! Sample sets: `synthetic` (200 000 samples at 1000 Hz, 0.05 °/px, the formula of
//! `bench/ivt_pymovements.py` and `benches/events.rs`) and, given a folder, the Andersson et al.
//! (2017) files (500 Hz, 0.030923 °/px, all files; reading is not timed). Each detector's time
//! is the best of 5 runs over the whole set: labels and events of every sample.

use gazenav_gaze::eval::read_labelled;
use gazenav_gaze::{label_samples, Method, Params, Projection, Sample, Threshold};
use std::time::Instant;

fn synthetic() -> Vec<Sample> {
    (0..200_000usize)
        .map(|i| {
            let k = i / 250;
            let x = 300.0 * (k % 3) as f64 + 2.0 * (i as f64 * 1.3).sin();
            let y = 200.0 * (k % 2) as f64 + 2.0 * (i as f64 * 1.7).cos();
            Sample::new(i as i64 * 1_000_000, Some((x, y)))
        })
        .collect()
}

fn time(set: &[Vec<Sample>], deg_per_px: f64, p: &Params) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        for s in set {
            let (l, e) = label_samples(s, Projection::DegPerPx(deg_per_px), p.clone());
            std::hint::black_box((l, e));
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    best
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut sets: Vec<(&str, Vec<Vec<Sample>>, f64)> = vec![("synthetic", vec![synthetic()], 0.05)];
    if let Some(dir) = std::env::args().nth(1) {
        let mut files: Vec<_> = std::fs::read_dir(&dir)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        files.sort();
        let mut v = vec![];
        for f in &files {
            v.push(read_labelled(f, 2_000_000)?.samples);
        }
        sets.push(("andersson", v, 0.030923));
    }
    let ivt = |t| Params {
        method: Method::Ivt,
        threshold: t,
        ..Params::default()
    };
    let detectors = [
        ("gazenav I-VT fixed 30 °/s", ivt(Threshold::Fixed(30.0))),
        (
            "gazenav I-VT adaptive (camera default)",
            ivt(Params::default().threshold),
        ),
        (
            "gazenav REMoDNaV-style (--deg-per-px default)",
            Params {
                method: Method::Remodnav,
                ..Params::default()
            },
        ),
        (
            "gazenav I-DT 1°",
            Params {
                method: Method::Idt,
                ..Params::default()
            },
        ),
    ];
    for (name, set, dpp) in &sets {
        let n: usize = set.iter().map(Vec::len).sum();
        for (d, p) in &detectors {
            let t = time(set, *dpp, p);
            println!(
                "{name}\t{d}\t{n} samples\t{:.1} ms\t{:.2} M samples/s",
                t * 1e3,
                n as f64 / t * 1e-6
            );
        }
    }
    Ok(())
}
