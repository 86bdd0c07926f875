//! How much saliency the recorded gaze gives: per recording, the share of steps with at least one
//! salient pedestrian and the mean area of `M_t` (share of the 64×85 input).
//! `cargo run --release -p gazenav-train --example saliency_stats -- DATASET`

fn main() -> anyhow::Result<()> {
    let dir = std::env::args().nth(1).expect("usage: saliency_stats DATASET");
    let d = gazenav_train::dataset::load(std::path::Path::new(&dir), [64, 85], 5, 2, gazenav_train::DEFAULT_TAU, None)?;
    for r in &d.recs {
        let n = r.steps.len() as f64;
        let with = r.salient.iter().filter(|s| !s.is_empty()).count() as f64;
        let area: f64 = r.masks.iter().map(|m| m.iter().map(|&v| v as f64).sum::<f64>() / m.len() as f64).sum::<f64>() / n;
        let gaze = (0..r.steps.len()).filter(|&s| r.gaze_norm(s).is_some()).count() as f64;
        let people: f64 = r.instances.iter().map(|f| f.instances.len() as f64).sum::<f64>() / n;
        println!("{:40} steps {:4}  gaze {:5.1}%  salient {:5.1}%  mask area {:5.2}%  people/frame {:.1}", r.id, n, 100.0 * gaze / n, 100.0 * with / n, 100.0 * area, people);
    }
    Ok(())
}
