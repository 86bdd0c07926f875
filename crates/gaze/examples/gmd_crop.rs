//! Share of the simulated gaze inside the gaze-modulated-dropout crop (rows `r0 .. r0 + 66` of
//! 200×150 frames; the design's target is ≥ 90 %), and the cost of the ground-truth maps.
//!
//! ```text
//! cargo run --release -p gazenav-gaze --example gmd_crop -- [SECONDS] [PARTICIPANTS] [R0]
//! ```
//!
//! Simulates one trial per participant in each of the five environments of Overtaking and
//! Crossing (`gazenav_sim::environments`, seed 1) into a temporary folder and prints, per
//! scenario and split, the share of gaze samples inside the crop, the share above and below it,
//! and the time per ground-truth map (`gazenav_gaze::gtmap`).

use gazenav_data::{open_dataset, Scenario};
use gazenav_gaze::gtmap::{gaze_points, gt_maps, GtMapConfig};
use gazenav_sim::environments::{plan_environments, planned, EnvironmentsSpec};
use gazenav_sim::preset::simulate_dataset;
use std::collections::BTreeMap;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let secs: f64 = args.first().map_or(Ok(12.0), |s| s.parse())?;
    let participants: usize = args.get(1).map_or(Ok(4), |s| s.parse())?;
    let cfg = GtMapConfig {
        r0: args.get(2).map_or(Ok(45), |s| s.parse())?,
        ..Default::default()
    };
    let dir = tempfile::tempdir()?;
    for scenario in [Scenario::Overtaking, Scenario::Crossing] {
        let spec = EnvironmentsSpec {
            participants,
            trials: 1,
            train_trials: 1,
            seconds: secs,
            ..EnvironmentsSpec::study(scenario, 1)
        };
        let plan = plan_environments(&spec);
        let out = dir.path().join(scenario.name());
        simulate_dataset(&out, &planned(&plan), &mut |_, _| {})?;
        let recs = open_dataset(&out)?;
        // (inside, above, below, total) per environment kind.
        let mut tally: BTreeMap<&str, [usize; 4]> = BTreeMap::new();
        let (mut maps, mut map_s) = (0usize, 0.0);
        for (rec, p) in recs.iter().zip(&plan) {
            assert_eq!(rec.meta.id, p.planned.id);
            let pts = gaze_points(&rec.gaze()?);
            let (y0, y1) = (cfg.r0 as f64, (cfg.r0 + cfg.rows) as f64);
            let t = tally
                .entry(if p.env.seen { "E1-E2" } else { "E3-E5" })
                .or_default();
            for (_, (x, y)) in &pts {
                let inside_x = *x >= 0.0 && *x < rec.meta.camera.width as f64;
                t[0] += (inside_x && *y >= y0 && *y < y1) as usize;
                t[1] += (*y < y0) as usize;
                t[2] += (*y >= y1) as usize;
                t[3] += 1;
            }
            let ft: Vec<i64> = rec.frames()?.iter().map(|f| f.t_ns).collect();
            let t0 = std::time::Instant::now();
            maps += gt_maps(&rec.meta.camera, &ft, &pts, cfg).len();
            map_s += t0.elapsed().as_secs_f64();
        }
        for (k, [i, a, b, n]) in &tally {
            let pc = |v: &usize| 100.0 * *v as f64 / *n as f64;
            println!(
                "{} {k}: {n} samples, inside rows {}..{}: {:.1} % (above {:.1} %, below {:.1} %)",
                scenario.name(),
                cfg.r0,
                cfg.r0 + cfg.rows,
                pc(i),
                pc(a),
                pc(b)
            );
        }
        println!(
            "{}: {maps} ground-truth maps, {:.2} ms each",
            scenario.name(),
            1e3 * map_s / maps as f64
        );
    }
    Ok(())
}
