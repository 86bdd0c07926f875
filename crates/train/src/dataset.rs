//! A dataset held in memory for training and evaluation: per recording, the 5 Hz steps, every
//! step's frame resized to the model input (decoded once, cached as normalised `f32`), recorded
//! gaze, tracked instances (and each one's pixels at the model input), and the Semantic-Saliency
//! output of the **recorded** gaze (mask at the model input, salient ids) — the planner's
//! training input and the reference of saliency F1.
//!
//! # The planner's masks over the context
//! [`ContextMasks::PerStep`] (the default): each context frame s shows its own `M_s`.
//! [`ContextMasks::CurrentSet`] (the authors' loader, Polluxiaga/CRUEL `datasets.py::ActDataset`):
//! the salient set of step t is drawn into **every** context frame — context frame s shows the
//! masks, in frame s, of the pedestrians salient at t (frame t itself shows `M_t`).
//!
//! Why per step by default: with the authors' 15 px window and 2.8 s memory the salient set
//! changes in most steps, so under `CurrentSet` almost every (sample, context frame) is a mask of
//! its own — several times more distinct masks per batch — and a planner step is several times
//! slower (`--example mask_batch_cost`; the figures are in docs/train.md, "Protocols and
//! settings").

use crate::error::{Result, TrainError};
use crate::preprocess::{
    foveate, heatmap, heatmap_sigma, instance_pixels, people_mask, resize_mask, set_mask, to_input,
    InstancePixels,
};
use crate::saliency::{SaliencyMatcher, SaliencyParams};
use gazenav_data::samples::{cut_samples, Sample, SampleConfig};
use gazenav_data::sync::{synchronise, Step, SyncConfig};
use gazenav_data::{open_dataset, FrameInstances, Recording, Scenario};
use std::collections::{BTreeSet, HashMap};
use std::path::Path;

/// Which salient set the planner's mask of each context frame shows (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContextMasks {
    /// Each frame's own `M_s` (the default; see the module docs for why).
    #[default]
    PerStep,
    /// Frame t's salient set in every context frame (the authors').
    CurrentSet,
}

/// How a dataset is cut and matched when loaded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadConfig {
    /// Model input `[H, W]`.
    pub input: [usize; 2],
    /// Context, waypoints and their spacings.
    pub samples: SampleConfig,
    /// Semantic Saliency Matching of the recorded gaze.
    pub saliency: SaliencyParams,
    /// Which salient set the context frames' masks show.
    pub context_masks: ContextMasks,
    /// Whether to keep each step's recorded-gaze heatmap ([`RecData::gaze_maps`]; the "w/o
    /// Semantic" planner's stream).
    pub gaze_maps: bool,
}

impl LoadConfig {
    /// The defaults (paper spacing, the authors' saliency settings) at `input` with T = `past`,
    /// k = `future`.
    pub fn new(input: [usize; 2], past: usize, future: usize) -> Self {
        LoadConfig {
            input,
            samples: SampleConfig {
                past,
                future,
                ..SampleConfig::default()
            },
            saliency: SaliencyParams::default(),
            context_masks: ContextMasks::default(),
            gaze_maps: false,
        }
    }
}

/// One recording, in memory.
#[derive(Debug, Clone)]
pub struct RecData {
    /// Recording id.
    pub id: String,
    /// Its scenario.
    pub scenario: Scenario,
    /// Camera frame size (width, height), px.
    pub camera: (u32, u32),
    /// The 5 Hz steps.
    pub steps: Vec<Step>,
    /// Per step: the frame at the model input, `3·H·W` normalised RGB (None: no frame).
    pub frames: Vec<Option<Vec<f32>>>,
    /// Per step: instances of its frame (empty when none).
    pub instances: Vec<FrameInstances>,
    /// Per step: `M_t` from recorded gaze at the model input, `H·W` of 0/1.
    pub masks: Vec<Vec<f32>>,
    /// Per step: salient ids from recorded gaze.
    pub salient: Vec<BTreeSet<u32>>,
    /// Per step: the union of the tracked pedestrians' masks at the model input, `H·W` of 0/1
    /// (the Gaze Predictor's pedestrian input, and the "w/o Gaze" control's mask).
    pub people: Vec<Vec<f32>>,
    /// Per step: every instance's pixels at the model input.
    pub instance_pixels: Vec<Vec<InstancePixels>>,
    /// Per step: the track ids visible.
    pub visible: Vec<BTreeSet<u32>>,
    /// Training/evaluation samples (T past frames, k future waypoints).
    pub samples: Vec<Sample>,
    /// Per step: the recorded-gaze heatmap at the model input (empty unless
    /// [`LoadConfig::gaze_maps`]).
    pub gaze_maps: Vec<Vec<f32>>,
    /// Model-input pixels per degree of visual angle at the image centre (camera `fx` scaled to
    /// the input width).
    pub px_per_deg: f64,
}

impl RecData {
    /// Recorded gaze at step `s`, normalised to `[0, 1]²`.
    pub fn gaze_norm(&self, s: usize) -> Option<[f64; 2]> {
        let (w, h) = self.camera;
        self.steps[s]
            .gaze
            .map(|(x, y)| [x / w as f64, y / h as f64])
    }

    /// Steps `s` whose context frames `s − T·c … s` all exist (where the Gaze Predictor can run).
    pub fn gaze_windows(&self, past: usize, spacing: usize) -> Vec<usize> {
        let span = past * spacing.max(1);
        (span..self.steps.len())
            .filter(|&s| context_steps(s, past, spacing).all(|j| self.frames[j].is_some()))
            .collect()
    }

    /// The mask, in frame `s`, of the pedestrians in `set` (model input, 0/1).
    pub fn set_mask(&self, s: usize, set: &BTreeSet<u32>, len: usize) -> Vec<f32> {
        set_mask(&self.instance_pixels[s], set, len)
    }
}

/// The context steps of a sample at `t`: t − T·c, …, t − c, t (oldest first).
pub fn context_steps(t: usize, past: usize, spacing: usize) -> impl Iterator<Item = usize> {
    let c = spacing.max(1);
    (0..=past).map(move |j| t - (past - j) * c)
}

/// The loaded dataset.
#[derive(Debug, Clone)]
pub struct Data {
    /// Recordings, sorted by id.
    pub recs: Vec<RecData>,
    /// Model input `[H, W]`.
    pub input: [usize; 2],
    /// Past context frames per sample (the paper's T = 5; T + 1 frames with the current one).
    pub past: usize,
    /// How it was loaded.
    pub config: LoadConfig,
}

impl Data {
    /// Foveates every frame in place around the gaze point `gaze(recording, step)` (normalised;
    /// σ's in degrees, converted with each recording's [`RecData::px_per_deg`]). Where the gaze
    /// is missing (a blink, a dropout) the last gaze point of the recording holds, and before the
    /// first one the image centre.
    pub fn foveate(
        &mut self,
        gaze: &dyn Fn(usize, usize) -> Option<[f64; 2]>,
        fovea_deg: f64,
        blur_deg: f64,
    ) {
        let input = self.input;
        for (r, rec) in self.recs.iter_mut().enumerate() {
            let (f, b) = (fovea_deg * rec.px_per_deg, blur_deg * rec.px_per_deg);
            let mut last = [0.5, 0.5];
            for (s, frame) in rec.frames.iter_mut().enumerate() {
                if let Some(g) = gaze(r, s) {
                    last = g;
                }
                if let Some(img) = frame.as_mut() {
                    *img = foveate(img, input, last, f, b);
                }
            }
        }
    }

    /// Recording index by id.
    pub fn index_of(&self) -> HashMap<String, usize> {
        self.recs
            .iter()
            .enumerate()
            .map(|(i, r)| (r.id.clone(), i))
            .collect()
    }

    /// Heatmap σ at the model input (10 px at 160 px width, scaled).
    pub fn sigma(&self) -> f64 {
        heatmap_sigma(self.input)
    }

    /// The context steps of a window at `t` ([`context_steps`] with this dataset's spacing).
    pub fn context(&self, t: usize) -> impl Iterator<Item = usize> {
        context_steps(t, self.past, self.config.samples.context_spacing)
    }
}

/// Loads every recording of `dir` (or only those in `only`) as `cfg` says.
pub fn load(dir: &Path, cfg: &LoadConfig, only: Option<&[String]>) -> Result<Data> {
    let mut recs = vec![];
    for rec in open_dataset(dir)? {
        if only.is_some_and(|o| !o.contains(&rec.meta.id)) {
            continue;
        }
        recs.push(load_recording(&rec, cfg)?);
    }
    if recs.is_empty() {
        return Err(TrainError::Empty {
            what: "recordings",
            path: dir.to_path_buf(),
        });
    }
    Ok(Data {
        recs,
        input: cfg.input,
        past: cfg.samples.past,
        config: *cfg,
    })
}

fn load_recording(rec: &Recording, cfg: &LoadConfig) -> Result<RecData> {
    let input = cfg.input;
    let steps = synchronise(rec, &SyncConfig::default())?;
    let cam = (rec.meta.camera.width, rec.meta.camera.height);
    let by_frame: HashMap<u32, FrameInstances> =
        rec.instances()?.into_iter().map(|f| (f.frame, f)).collect();
    let mut frames = Vec::with_capacity(steps.len());
    let mut instances = Vec::with_capacity(steps.len());
    for s in &steps {
        frames.push(match s.frame {
            Some(i) => Some(to_input(&rec.frame_image(i)?, input)),
            None => None,
        });
        let fi = s.frame.and_then(|i| by_frame.get(&i).cloned());
        instances.push(fi.unwrap_or(FrameInstances {
            frame: s.frame.unwrap_or(0),
            t_ns: s.t_ns,
            instances: vec![],
        }));
    }
    let mut data = RecData {
        id: rec.meta.id.clone(),
        scenario: rec.meta.scenario,
        camera: cam,
        steps,
        frames,
        instances,
        masks: vec![],
        salient: vec![],
        people: vec![],
        instance_pixels: vec![],
        visible: vec![],
        samples: vec![],
        gaze_maps: vec![],
        px_per_deg: rec.meta.camera.fx * 1f64.to_radians().tan() * input[1] as f64
            / rec.meta.camera.width as f64,
    };
    data.people = data
        .instances
        .iter()
        .enumerate()
        .map(|(s, fi)| {
            people_mask(fi, cam, input).map_err(|source| TrainError::Mask {
                recording: data.id.clone(),
                step: s,
                source,
            })
        })
        .collect::<Result<_>>()?;
    data.instance_pixels = data
        .instances
        .iter()
        .enumerate()
        .map(|(s, fi)| {
            instance_pixels(fi, cam, input).map_err(|source| TrainError::Mask {
                recording: data.id.clone(),
                step: s,
                source,
            })
        })
        .collect::<Result<_>>()?;
    data.visible = data
        .instances
        .iter()
        .map(|fi| fi.instances.iter().filter_map(|i| i.track_id).collect())
        .collect();
    let gaze: Vec<Option<[f64; 2]>> = (0..data.steps.len()).map(|s| data.gaze_norm(s)).collect();
    let (masks, salient) = match_saliency(&data, &gaze, input, cfg.saliency)?;
    data.masks = masks;
    data.salient = salient;
    data.samples = cut_samples(&data.id, data.scenario, &data.steps, &cfg.samples);
    if cfg.gaze_maps {
        let sigma = heatmap_sigma(input);
        data.gaze_maps = gaze.iter().map(|g| heatmap(*g, input, sigma)).collect();
    }
    Ok(data)
}

/// Per step of a recording: `M_t` at the model input and the salient ids.
pub type SaliencySteps = (Vec<Vec<f32>>, Vec<BTreeSet<u32>>);

/// Semantic Saliency Matching over a recording's steps with gaze `gaze[s]` (normalised): per step
/// `M_t` resized to the model input (nearest) and the salient ids.
pub fn match_saliency(
    rec: &RecData,
    gaze: &[Option<[f64; 2]>],
    input: [usize; 2],
    params: SaliencyParams,
) -> Result<SaliencySteps> {
    let (w, h) = rec.camera;
    let mut m = SaliencyMatcher::new(params, w, h);
    let (mut masks, mut ids) = (vec![], vec![]);
    for (s, fi) in rec.instances.iter().enumerate() {
        let sal = m
            .step(s as u64, fi, gaze[s])
            .map_err(|source| TrainError::Mask {
                recording: rec.id.clone(),
                step: s,
                source,
            })?;
        masks.push(resize_mask(&sal.mask, w as usize, h as usize, input));
        ids.push(sal.ids);
    }
    Ok((masks, ids))
}
