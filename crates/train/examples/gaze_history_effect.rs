//! Does the trained Gaze Predictor use its gaze history? Prints ĝ for a few held-out windows with
//! the recorded history and with an empty history.
//! `cargo run --release -p gazenav-train --example gaze_history_effect -- RUN DATASET`

use burn::tensor::Device;
use gazenav_models::{GazePredictor, ModelPreset};
use gazenav_train::batch::{build, Needs, Sources, Window};
use gazenav_train::rundir::load_module;
use gazenav_train::tasks::gaze_input;
use gazenav_train::RunDir;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let run = RunDir::open(Path::new(&a[1]))?;
    let p = ModelPreset::tiny();
    let dev = Device::flex();
    let test = run.split()?.test;
    let d = gazenav_train::dataset::load(
        Path::new(&a[2]),
        &gazenav_train::dataset::LoadConfig::new(p.input, p.past, p.future),
        Some(&test[..1]),
    )?;
    let g = load_module(&run, "gaze", GazePredictor::new(&p, &dev))?;
    let wins: Vec<Window> = (0..8)
        .map(|i| Window {
            rec: 0,
            step: 20 + 10 * i,
            future: None,
        })
        .collect();
    let rec = |r: usize, s: usize| d.recs[r].gaze_norm(s);
    let none = |_: usize, _: usize| None;
    for (name, src) in [
        (
            "recorded",
            &rec as &dyn Fn(usize, usize) -> Option<[f64; 2]>,
        ),
        ("empty", &none),
    ] {
        let b = build(
            &d,
            &wins,
            Needs {
                masks: false,
                heatmaps: true,
                gaze_map: false,
                persons: false,
            },
            &Sources::gaze_only(src),
            0,
            &dev,
        );
        let v = g
            .forward(&gaze_input(&b))
            .gaze
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .unwrap();
        println!(
            "{name:9} ĝ {:?}",
            v.chunks(2)
                .map(|c| format!("({:.6},{:.6})", c[0], c[1]))
                .collect::<Vec<_>>()
        );
    }
    println!(
        "truth     g {:?}",
        wins.iter()
            .map(|w| d.recs[0]
                .gaze_norm(w.step)
                .map(|g| format!("({:.3},{:.3})", g[0], g[1])))
            .collect::<Vec<_>>()
    );
    Ok(())
}
