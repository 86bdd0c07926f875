//! I-VT throughput on the samples of `bench/ivt_pymovements.py` (same formula): 200 000 samples
//! at 1000 Hz, 0.05 deg/px, fixed 30 deg/s (as pymovements) and the adaptive default.

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gazenav_gaze::{detect, estimate_noise, Method, Params, Projection, Sample, Threshold};

const N: usize = 200_000;

fn signal() -> Vec<Sample> {
    (0..N)
        .map(|i| {
            let k = i / 250;
            let x = 300.0 * (k % 3) as f64 + 2.0 * (i as f64 * 1.3).sin();
            let y = 200.0 * (k % 2) as f64 + 2.0 * (i as f64 * 1.7).cos();
            Sample::new(i as i64 * 1_000_000, Some((x, y)))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let s = signal();
    let proj = Projection::DegPerPx(0.05);
    let mut g = c.benchmark_group("ivt");
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(20);
    // The I-VT explicitly: `Method::Auto` resolves to the REMoDNaV-style detector for a
    // constant degrees per pixel (examples/speed.rs times that one).
    let fixed = Params {
        method: Method::Ivt,
        threshold: Threshold::Fixed(30.0),
        ..Params::default()
    };
    let n = detect(
        s.iter().map(|x| Ok::<_, ()>(*x)),
        proj.clone(),
        fixed.clone(),
        None,
        |_| {},
    )
    .unwrap();
    eprintln!(
        "fixed 30 deg/s: {} fixations",
        n.iter()
            .filter(|e| e.kind == gazenav_data::EventKind::Fixation)
            .count()
    );
    g.bench_function("fixed_30dps", |b| {
        b.iter(|| {
            detect(
                s.iter().map(|x| Ok::<_, ()>(*x)),
                proj.clone(),
                fixed.clone(),
                None,
                |l| {
                    black_box(l);
                },
            )
        });
    });
    let adaptive = Params {
        method: Method::Ivt,
        ..Params::default()
    };
    g.bench_function("adaptive_two_pass", |b| {
        b.iter(|| {
            let noise =
                estimate_noise(s.iter().map(|x| Ok::<_, ()>(*x)), &proj, &adaptive).unwrap();
            detect(
                s.iter().map(|x| Ok::<_, ()>(*x)),
                proj.clone(),
                adaptive.clone(),
                noise,
                |l| {
                    black_box(l);
                },
            )
        });
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
