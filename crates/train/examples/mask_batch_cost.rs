//! What drawing frame t's salient set into the context frames costs the planner: distinct mask
//! images per training batch and the time of one planner step, per `ContextMasks` mode.
//! `cargo run --release -p gazenav-train --example mask_batch_cost -- DATASET`

use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::Device;
use gazenav_models::{ModelPreset, MotionPlanner};
use gazenav_train::batch::Window;
use gazenav_train::dataset::{load, ContextMasks, LoadConfig};
use gazenav_train::tasks::PlannerTask;
use gazenav_train::trainer::WindowTask;
use gazenav_train::PlannerMasks;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .expect("usage: mask_batch_cost DATASET");
    let p = ModelPreset::tiny();
    let dev = Device::flex().autodiff();
    for mode in [ContextMasks::PerStep, ContextMasks::CurrentSet] {
        let mut cfg = LoadConfig::new(p.input, p.past, p.future);
        cfg.context_masks = mode;
        let d = load(Path::new(&dir), &cfg, None)?;
        let task = PlannerTask {
            beta: 0.0,
            partner: None,
            future: p.future,
            masks: Some(PlannerMasks::Recorded),
            cgl: 0.0,
            grid: p.grid(),
        };
        // Batches as the trainer makes them: 8 runs of 8 consecutive samples.
        let mut batches = vec![];
        for (r, rec) in d.recs.iter().enumerate().take(8) {
            let s: Vec<Window> = rec
                .samples
                .iter()
                .skip(40)
                .take(8)
                .map(|s| Window {
                    rec: r,
                    step: s.step,
                    future: Some(s.future.clone()),
                })
                .collect();
            batches.extend(s);
        }
        let b = task.batch(&d, &batches, &dev);
        let (frames, masks) = (
            b.frames.images.dims()[0],
            b.masks.as_ref().unwrap().images.dims()[0],
        );
        dev.seed(0);
        let m = MotionPlanner::new(&p, &dev);
        let mut opt = AdamWConfig::new().init();
        let mut m = m;
        let mut times = vec![];
        for _ in 0..3 {
            let t0 = std::time::Instant::now();
            let loss = task.loss(&m, &b).total;
            let g = GradientsParams::from_grads(loss.backward(), &m);
            m = opt.step(1e-3, m, g);
            times.push(t0.elapsed().as_secs_f64());
        }
        println!("{mode:?}: {} windows, {frames} distinct frames, {masks} distinct masks; step {:.2} / {:.2} / {:.2} s", batches.len(), times[0], times[1], times[2]);
    }
    // How different the two are: per context frame s < t, the pixel IoU of M_s and of the mask
    // of S_t drawn in frame s (both empty counts as equal), and how often S_t ≠ S_{t−1}.
    let d = load(
        Path::new(&dir),
        &LoadConfig::new(p.input, p.past, p.future),
        None,
    )?;
    let len = p.input[0] * p.input[1];
    let (mut iou, mut n, mut changed, mut steps) = (0.0, 0usize, 0usize, 0usize);
    for rec in &d.recs {
        for s in &rec.samples {
            let t = s.step;
            for c in t - p.past..t {
                let a = &rec.masks[c];
                let b = rec.set_mask(c, &rec.salient[t], len);
                let inter = a
                    .iter()
                    .zip(&b)
                    .filter(|(x, y)| **x > 0.0 && **y > 0.0)
                    .count();
                let uni = a
                    .iter()
                    .zip(&b)
                    .filter(|(x, y)| **x > 0.0 || **y > 0.0)
                    .count();
                iou += if uni == 0 {
                    1.0
                } else {
                    inter as f64 / uni as f64
                };
                n += 1;
            }
            changed += usize::from(rec.salient[t] != rec.salient[t - 1]);
            steps += 1;
        }
    }
    println!("context masks: mean IoU(M_s, S_t in s) {:.3} over {n} frames; S_t differs from S_(t-1) in {:.1} % of steps", iou / n as f64, 100.0 * changed as f64 / steps as f64);
    Ok(())
}
