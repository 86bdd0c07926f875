//! A trained policy of a study, deployed: from a rendered 200×150 frame to a steering command,
//! with its gaze map estimated live by the study's gaze network (the paper's closed loop runs
//! the gaze network in real time; no recorded gaze exists at deployment).

use std::path::Path;

use burn::module::Module;
use burn::tensor::Device;
use gazenav_models::gmd::DropoutPass;
use gazenav_models::pix2pix::{Pix2PixConfig, UnetGenerator};

use crate::gaze_net::{estimate_maps, GazeNet};
use crate::policy::{predict, BranchedPilot};
use crate::set::{Normalisation, Split, TupleMeta, TupleSet, CROP_H, CROP_PX, CROP_W};
use crate::store;
use crate::study::{Result, RunResult, StudyConfig, StudyError};
use crate::variant::{GazeSource, Variant};

/// A study's policy ready to steer.
pub struct LiveSteering {
    /// The policy's definition.
    pub variant: Variant,
    model: BranchedPilot,
    norm: Normalisation,
    gaze: Option<(UnetGenerator, Pix2PixConfig)>,
    r0: usize,
    device: Device,
}

impl LiveSteering {
    /// Loads run `label` (e.g. `gaze_dropout-estimated`) of seed `seed` from study folder `out`,
    /// and the gaze network when the policy reads estimated gaze. Policies trained on recorded
    /// gaze cannot be deployed (no eye tracker in the loop): an error says so.
    pub fn load(out: &Path, label: &str, seed: u64) -> Result<Self> {
        let cfg: StudyConfig = store::read_json(&out.join("study.json"))?;
        let norm: Normalisation = store::read_json(&out.join("norm.json"))?;
        let dir = out.join("runs").join(label).join(format!("seed-{seed}"));
        let r: RunResult = store::read_json(&dir.join("result.json"))?;
        if r.variant.gaze == GazeSource::Real {
            return Err(StudyError::Invalid(format!(
                "{label} reads recorded gaze, which a deployed policy does not have; use its estimated-gaze twin"
            )));
        }
        let device = Device::flex();
        let model = load_latest(
            &dir.join("ckpt"),
            BranchedPilot::init(&r.variant, cfg.branches, &device),
        )?;
        let gaze = if r.variant.gaze == GazeSource::Estimated {
            let pcfg = Pix2PixConfig::by_name(&cfg.gaze_net).ok_or_else(|| {
                StudyError::Invalid(format!("unknown gaze network {:?}", cfg.gaze_net))
            })?;
            let g = load_latest(
                &out.join("gaze_net").join("ckpt"),
                GazeNet::init(&pcfg, &device),
            )?;
            Some((g.g, pcfg))
        } else {
            None
        };
        Ok(LiveSteering {
            variant: r.variant,
            model,
            norm,
            gaze,
            r0: gazenav_gaze::gtmap::GtMapConfig::default().r0 as usize,
            device,
        })
    }

    /// Steering in [−1, 1] for a rendered frame (200 wide, RGB) in command branch `mode`.
    pub fn steer(&self, frame: &image::RgbImage, mode: u8) -> Result<f32> {
        if frame.width() as usize != CROP_W || frame.height() as usize <= self.r0 + CROP_H {
            return Err(StudyError::Invalid(format!(
                "frame {}×{}: the policy takes 200-wide frames of at least {} rows",
                frame.width(),
                frame.height(),
                self.r0 + CROP_H + 1
            )));
        }
        let crop = &frame.as_raw()[self.r0 * CROP_W * 3..(self.r0 + CROP_H) * CROP_W * 3];
        let mut set = TupleSet::default();
        let meta = TupleMeta {
            steering: 0.0,
            mode,
            env: 0,
            recording: 0,
            frame: 0,
            split: Split::Unseen,
            gaze_xy: None,
        };
        set.push(crop, &vec![0u8; CROP_PX], meta);
        if let Some((g, pcfg)) = &self.gaze {
            set.est_maps = Some(estimate_maps(g, pcfg, &set, &[0], 1, &self.device).concat());
        }
        let s = predict(
            &self.model,
            &self.variant,
            &set,
            &[0],
            &self.norm,
            DropoutPass::Expectation,
            1,
            &self.device,
        );
        Ok(s[0].clamp(-1.0, 1.0))
    }
}

fn load_latest<M: Module>(ckpt: &Path, m: M) -> Result<M> {
    let (ck, _) = gazenav_engine::checkpoint::latest_checkpoint(ckpt, 0)?
        .ok_or_else(|| StudyError::Invalid(format!("{}: no checkpoint", ckpt.display())))?;
    Ok(gazenav_engine::load_model(m, &ck.join("model.bpk"))?)
}
