//! Simulation speed: seconds of recording (23 pedestrians in view on average, 160×120 frames at
//! 30 Hz, 200 Hz gaze, everything written to disk) per second of wall time on one core.

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gazenav_data::Scenario;
use gazenav_sim::participant::Participant;
use gazenav_sim::scene::Scene;
use gazenav_sim::{simulate_recording, SimConfig};

const SIM_S: f64 = 5.0;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    // Throughput in "elements" = simulated milliseconds, so criterion's elem/s / 1000 is the
    // real-time factor.
    g.throughput(Throughput::Elements((SIM_S * 1000.0) as u64));
    for scenario in [Scenario::Following, Scenario::Crossing] {
        let cfg = SimConfig::new(
            scenario,
            Scene::street(10.0, 1),
            Participant::generate(0, 1),
            SIM_S,
            3,
        );
        let dir = tempfile::tempdir().unwrap();
        g.bench_function(format!("{}_5s_160x120", scenario.name()), |b| {
            b.iter(|| simulate_recording(dir.path(), "bench", &cfg, &mut |_| {}).unwrap());
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
