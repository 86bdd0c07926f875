//! SORT throughput on TUD-Campus's public detections (71 frames, 321 detections).
//!
//! `cargo bench -p gazenav-perception --bench sort`; compare with
//! `python3 bench/sort_reference.py <same det.txt>` (sort.py's algorithm on filterpy + SciPy).
//! Only the tracker's per-frame `update` is timed, as sort.py's demo times it: the detections are
//! parsed and grouped by frame beforehand.

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use std::path::PathBuf;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gazenav_perception::mot::{group_by_frame, read_detections};
use gazenav_perception::{Detection, Sort, SortConfig};

fn det_path() -> PathBuf {
    gazenav_testkit::shared_data!("mot15/TUD-Campus/det/det.txt")
}

fn bench_sort(c: &mut Criterion) {
    let rows = read_detections(det_path()).unwrap();
    let frames: Vec<Vec<Detection>> = group_by_frame(&rows)
        .into_iter()
        .map(|f| {
            f.into_iter()
                .map(|r| Detection {
                    bbox: r.bbox(),
                    score: r.conf,
                })
                .collect()
        })
        .collect();
    let mut g = c.benchmark_group("sort");
    g.throughput(Throughput::Elements(frames.len() as u64));
    g.bench_function("tud_campus_sequence", |b| {
        b.iter(|| {
            let mut t = Sort::new(SortConfig::default());
            let mut n = 0usize;
            for f in &frames {
                n += t.update(black_box(f)).len();
            }
            black_box(n)
        });
    });
    g.finish();
}

criterion_group!(benches, bench_sort);
criterion_main!(benches);
