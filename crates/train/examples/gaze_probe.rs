//! Diagnostic: trains the Gaze Predictor alone (α = 0) on the training recordings of the run
//! split (seed 0, 80/20 by recording within each scenario) and compares its teacher-forced gaze MAE on the held-out
//! recordings with the image-centre and previous-step references. Optional input ablation:
//! `frames` (history heatmaps zeroed) or `history` (frames zeroed) — which input does the predictor
//! learn from, and does it generalise to unseen recordings?
//!
//! `cargo run --release -p gazenav-train --example gaze_probe -- DATASET OUT EPOCHS LR [both|frames|history]`

use burn::module::Module;
use burn::tensor::Device;
use gazenav_data::samples::split_by_recording_stratified;
use gazenav_engine::{Bar, FitConfig};
use gazenav_models::losses::LossParts;
use gazenav_models::{GazePredictor, ModelPreset};
use gazenav_train::batch::{build, Batch, Needs, Sources, Window};
use gazenav_train::dataset::Data;
use gazenav_train::metrics::gaze_mae;
use gazenav_train::tasks::{gaze_input, GazeTask};
use gazenav_train::trainer::{fit, Batching, WindowTask};
use gazenav_train::PlannerMasks;
use std::path::Path;

/// Which inputs the predictor sees.
#[derive(Clone, Copy, PartialEq)]
enum Inputs {
    Both,
    Frames,
    History,
}

/// The gaze task with one input zeroed.
struct Ablated(GazeTask, Inputs);

fn ablate(mut b: Batch, inputs: Inputs) -> Batch {
    match inputs {
        Inputs::Both => {}
        Inputs::Frames => b.heatmaps = b.heatmaps.map(|h| h.zeros_like()),
        // Every image replaced by the batch's first frame: uninformative, but not constant — an
        // all-zero input gives BatchNorm a zero variance and an infinite gradient.
        Inputs::History => {
            let [u, c, h, w] = b.frames.images.dims();
            b.frames.images = b
                .frames
                .images
                .clone()
                .slice([0..1, 0..c, 0..h, 0..w])
                .repeat_dim(0, u);
        }
    }
    b
}

impl WindowTask for Ablated {
    type Model = GazePredictor;
    fn needs(&self) -> Needs {
        self.0.needs()
    }
    fn loss(&self, m: &GazePredictor, b: &Batch) -> LossParts {
        self.0.loss(m, b)
    }
    fn batch(&self, data: &Data, w: &[Window], device: &Device) -> Batch {
        ablate(self.0.batch(data, w, device), self.1)
    }
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        a.len() >= 5,
        "usage: gaze_probe DATASET OUT EPOCHS LR [both|frames|history]"
    );
    let data_dir = Path::new(&a[1]);
    let out = Path::new(&a[2]);
    let epochs: usize = a[3].parse()?;
    let lr: f64 = a[4].parse()?;
    let inputs = match a.get(5).map(String::as_str) {
        None | Some("both") => Inputs::Both,
        Some("frames") => Inputs::Frames,
        Some("history") => Inputs::History,
        Some(o) => anyhow::bail!("unknown ablation {o:?} (both, frames, history)"),
    };
    let p = ModelPreset::tiny();
    let recs: Vec<(String, String)> = gazenav_data::open_dataset(data_dir)?
        .iter()
        .map(|r| (r.meta.id.clone(), r.meta.scenario.name().to_string()))
        .collect();
    let (tr, te) = split_by_recording_stratified(&recs, 0.2, 0);
    let d = gazenav_train::dataset::load(
        data_dir,
        &gazenav_train::dataset::LoadConfig::new(p.input, p.past, p.future),
        None,
    )?;
    let idx = d.index_of();
    // Windows where the predictor runs and the recorded gaze exists. The trainer's windows carry
    // a future; the gaze task ignores it.
    let wins = |ids: &[String], future: Option<Vec<[f64; 2]>>| -> Vec<Window> {
        let mut v = vec![];
        for id in ids {
            let r = idx[id];
            for s in d.recs[r].gaze_windows(p.past, 1) {
                if d.recs[r].gaze_norm(s).is_some() {
                    v.push(Window {
                        rec: r,
                        step: s,
                        future: future.clone(),
                    });
                }
            }
        }
        v
    };
    let (trw, tew) = (wins(&tr, Some(vec![[0.0, 0.0]; p.future])), wins(&te, None));
    let dev = Device::flex().autodiff();
    dev.seed(1);
    let m = GazePredictor::new(&p, &dev);
    if std::env::var("GAZE_PROBE_GRADS").is_ok() {
        // Gradient norm per sub-module on one training batch at initialisation: which branch does
        // the global-norm clip (1.0) scale down, and how far below AdamW's ε = 1e-8 does it land?
        let task = Ablated(
            GazeTask {
                alpha: 0.0,
                partner: None,
                future: p.future,
                masks: PlannerMasks::Recorded,
            },
            inputs,
        );
        let b = task.batch(&d, &trw[..64], &dev);
        let parts = task.loss(&m, &b);
        let g = burn::optim::GradientsParams::from_grads(parts.total.backward(), &m);
        let big = f64::INFINITY;
        let (g, total) = gazenav_engine::clip_grad_norm(&m, g, big);
        let (g, frames) = gazenav_engine::clip_grad_norm(&m.frames, g, big);
        let (g, heat) = gazenav_engine::clip_grad_norm(&m.heatmaps, g, big);
        let (g, vis) = gazenav_engine::clip_grad_norm(&m.visual, g, big);
        let (g, gz) = gazenav_engine::clip_grad_norm(&m.gaze, g, big);
        let (_, head) = gazenav_engine::clip_grad_norm(&m.head, g, big);
        println!("grad L2 norms at init: total {total:.3e}; frames {frames:.3e}, heatmap cnn {heat:.3e}, visual encoder {vis:.3e}, gaze encoder {gz:.3e}, head {head:.3e}");
        return Ok(());
    }
    if let Ok(ck) = std::env::var("GAZE_PROBE_LOAD") {
        // Evaluate a saved checkpoint on the training and held-out windows of the *unstratified*
        // seed-0 split it was trained on, with the recorded and with an empty gaze history.
        let ids: Vec<String> = recs.iter().map(|r| r.0.clone()).collect();
        let (tr0, te0) = gazenav_data::samples::split_by_recording(&ids, 0.2, 0);
        let cpu = Device::flex();
        let m = gazenav_engine::load_model(GazePredictor::new(&p, &cpu), Path::new(&ck))?;
        let (trw0, tew0) = (wins(&tr0, None), wins(&te0, None));
        let rec = |r: usize, s: usize| d.recs[r].gaze_norm(s);
        let none = |_: usize, _: usize| None;
        for (hist, src) in [
            (
                "recorded",
                &rec as &dyn Fn(usize, usize) -> Option<[f64; 2]>,
            ),
            ("empty", &none),
        ] {
            let mae = |w: &[Window]| -> anyhow::Result<f64> {
                Ok(mae_px(&d, w, &predict(&d, &m, w, src, Inputs::Both, &cpu)?))
            };
            println!(
                "history {hist}: MAE px training recordings {:.2}, held-out {:.2}",
                mae(&trw0)?,
                mae(&tew0)?
            );
        }
        return Ok(());
    }
    let fc = FitConfig::new(epochs, lr);
    let batching = Batching {
        batch_size: 64,
        run_len: 8,
    };
    let task = Ablated(
        GazeTask {
            alpha: 0.0,
            partner: None,
            future: p.future,
            masks: PlannerMasks::Recorded,
        },
        inputs,
    );
    let (m, st) = fit(
        &task,
        m,
        &d,
        &trw,
        &fc,
        batching,
        1,
        "gaze",
        &out.join("ckpt"),
        false,
        &dev,
        &mut Bar::default(),
    )?;
    let m = m.valid();
    let rec = |r: usize, s: usize| d.recs[r].gaze_norm(s);
    let model = predict(&d, &m, &tew, &rec, inputs, &Device::flex())?;
    let centre = vec![[0.5, 0.5]; tew.len()];
    let previous: Vec<[f64; 2]> = tew
        .iter()
        .map(|w| rec(w.rec, w.step - 1).unwrap_or([0.5, 0.5]))
        .collect();
    let last = st.history.last().map_or(f64::NAN, |l| l.terms["task"]);
    println!(
        "inputs {:?}: final training loss {last:.4}; held-out {} windows, MAE px: model {:.2}, centre {:.2}, previous step {:.2}",
        a.get(5).map_or("both", String::as_str),
        tew.len(),
        mae_px(&d, &tew, &model),
        mae_px(&d, &tew, &centre),
        mae_px(&d, &tew, &previous)
    );
    Ok(())
}

/// ĝ for every window, with the gaze history from `history` and the ablation applied.
fn predict(
    d: &Data,
    m: &GazePredictor,
    wins: &[Window],
    history: &dyn Fn(usize, usize) -> Option<[f64; 2]>,
    inputs: Inputs,
    dev: &Device,
) -> anyhow::Result<Vec<[f64; 2]>> {
    let mut out = Vec::with_capacity(wins.len());
    for c in wins.chunks(64) {
        let b = ablate(
            build(
                d,
                c,
                Needs {
                    masks: false,
                    heatmaps: true,
                    gaze_map: false,
                    persons: false,
                },
                &Sources::gaze_only(history),
                0,
                dev,
            ),
            inputs,
        );
        let v = m
            .forward(&gaze_input(&b))
            .gaze
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        out.extend(v.chunks(2).map(|g| [g[0] as f64, g[1] as f64]));
    }
    Ok(out)
}

/// Mean gaze MAE (L1, camera pixels of each window's recording) of `pred` against the recorded gaze.
fn mae_px(d: &Data, wins: &[Window], pred: &[[f64; 2]]) -> f64 {
    let sum: f64 = wins
        .iter()
        .zip(pred)
        .map(|(w, &g)| {
            let r = &d.recs[w.rec];
            gaze_mae(
                &[g],
                &[r.gaze_norm(w.step).expect("windows with gaze")],
                r.camera.0 as f64,
                r.camera.1 as f64,
            )
            .px
        })
        .sum();
    sum / wins.len() as f64
}
