//! Agreement with a dataset's own per-sample events (the simulator's true events in
//! `gaze.csv`), with and without head compensation from each recording's IMU.
//!
//! ```text
//! cargo run --release -p gazenav-gaze --example sim_kappa -- DATASET [--method auto|ivt|remodnav|idt]
//!     [--pursuit-as-fixation]
//! ```
//!
//! Prints per recording and pooled over all samples Cohen's κ of fixation and of saccade (each
//! against all other labels), eye in head (no IMU) and gaze in world (IMU). The simulator's
//! "fixation" is foveating a target, moving or not; `--pursuit-as-fixation` scores detected
//! pursuit as fixation accordingly.

use gazenav_data::open_dataset;
use gazenav_gaze::eval::{kappa, recording_labels};
use gazenav_gaze::{Label, Method, Params};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut dir = None;
    let mut method = Method::Auto;
    let mut merge = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--pursuit-as-fixation" => merge = true,
            "--method" => method = args.next().ok_or("--method needs a value")?.parse()?,
            _ if a.starts_with("--") => return Err(format!("unknown option {a}").into()),
            _ => dir = Some(std::path::PathBuf::from(a)),
        }
    }
    let dir = dir.ok_or("usage: sim_kappa DATASET [--method M]")?;
    let params = Params {
        method,
        ..Params::default()
    };
    let mut pooled: [(Vec<Label>, Vec<Label>); 2] = Default::default();
    println!(
        "| recording | κ fixation, no IMU | κ fixation, IMU | κ saccade, no IMU | κ saccade, IMU |"
    );
    println!("|---|---:|---:|---:|---:|");
    let mut sums = [0.0f64; 4];
    let mut n = 0;
    for rec in open_dataset(&dir)? {
        let mut k = [0.0; 4];
        for (j, use_imu) in [false, true].into_iter().enumerate() {
            let mut l = recording_labels(&rec, params.clone(), use_imu)?;
            if merge {
                for d in &mut l.detected {
                    if *d == Label::Pursuit {
                        *d = Label::Fixation;
                    }
                }
            }
            if use_imu && !l.imu {
                return Err(format!("{}: no IMU stream", rec.meta.id).into());
            }
            k[j] = kappa(&l.detected, &l.reference, Label::Fixation);
            k[2 + j] = kappa(&l.detected, &l.reference, Label::Saccade);
            pooled[j].0.extend(l.detected);
            pooled[j].1.extend(l.reference);
        }
        println!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} |",
            rec.meta.id, k[0], k[1], k[2], k[3]
        );
        for i in 0..4 {
            sums[i] += k[i];
        }
        n += 1;
    }
    let m = |i: usize| sums[i] / n as f64;
    println!(
        "| mean of {n} | {:.3} | {:.3} | {:.3} | {:.3} |",
        m(0),
        m(1),
        m(2),
        m(3)
    );
    let p = |j: usize, c: Label| kappa(&pooled[j].0, &pooled[j].1, c);
    println!(
        "| pooled | {:.3} | {:.3} | {:.3} | {:.3} |",
        p(0, Label::Fixation),
        p(1, Label::Fixation),
        p(0, Label::Saccade),
        p(1, Label::Saccade)
    );
    Ok(())
}
