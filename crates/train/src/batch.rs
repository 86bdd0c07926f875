//! Batches: windows of T+1 context steps → the models' tensors. Each distinct (recording, step)
//! of a batch is put on the device once ([`FrameBatch`]); samples index into it. So is each
//! distinct planner mask (under [`ContextMasks::CurrentSet`] a context frame's mask depends on
//! the window's salient set; consecutive windows usually share it).

use crate::dataset::{ContextMasks, Data};
use crate::preprocess::heatmap;
use burn::tensor::{Device, Int, Tensor, TensorData};
use gazenav_models::FrameBatch;
use std::borrow::Cow;
use std::collections::{BTreeSet, HashMap};

/// A window: recording index, current step t (context frames t − T·c … t), and the k future
/// waypoints when it is a training/evaluation sample.
#[derive(Debug, Clone)]
pub struct Window {
    /// Index into [`Data::recs`].
    pub rec: usize,
    /// Current step t.
    pub step: usize,
    /// Future waypoints in the walker frame at t (m).
    pub future: Option<Vec<[f64; 2]>>,
}

/// Where the gaze history and the saliency masks come from (recorded, or the predictor's own).
pub struct Sources<'a, 'm> {
    /// Gaze (normalised) used for the history heatmaps at (recording, step).
    pub gaze: &'a dyn Fn(usize, usize) -> Option<[f64; 2]>,
    /// The salient set `S_t` and `M_t` at the model input for (recording, step).
    pub saliency: &'a dyn Fn(usize, usize) -> (&'m BTreeSet<u32>, &'m [f32]),
    /// The moment whose masks window (recording, t) shows: `t` itself, or another step (the
    /// shuffled control); its context is shifted alike.
    pub moment: &'a dyn Fn(usize, usize) -> usize,
}

impl<'a> Sources<'a, 'static> {
    /// Sources with no saliency (models that read no masks).
    pub fn gaze_only(gaze: &'a dyn Fn(usize, usize) -> Option<[f64; 2]>) -> Self {
        Sources {
            gaze,
            saliency: &no_saliency,
            moment: &same_moment,
        }
    }
}

fn no_saliency(_: usize, _: usize) -> (&'static BTreeSet<u32>, &'static [f32]) {
    static EMPTY: BTreeSet<u32> = BTreeSet::new();
    (&EMPTY, &[])
}

/// The identity [`Sources::moment`].
pub fn same_moment(_: usize, t: usize) -> usize {
    t
}

/// Which image a planner mask is: `M_t` of a step, or a context frame's mask of a salient set.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum MaskKey {
    Current(usize, usize),
    Context(usize, usize, Vec<u32>),
}

/// The planner mask of window (r, t)'s context step `s` (see [`ContextMasks`]).
fn planner_mask<'m>(
    data: &Data,
    src: &Sources<'_, 'm>,
    r: usize,
    s: usize,
    t: usize,
) -> (MaskKey, Cow<'m, [f32]>) {
    let len = data.input[0] * data.input[1];
    let steps = data.recs[r].steps.len();
    let t2 = (src.moment)(r, t);
    let s2 = (t2 + steps - (t - s) % steps) % steps;
    let current = |u: usize| {
        (
            MaskKey::Current(r, u),
            Cow::Borrowed((src.saliency)(r, u).1),
        )
    };
    if s2 == t2 || data.config.context_masks == ContextMasks::PerStep {
        return current(s2);
    }
    let set = (src.saliency)(r, t2).0;
    (
        MaskKey::Context(r, s2, set.iter().copied().collect()),
        Cow::Owned(data.recs[r].set_mask(s2, set, len)),
    )
}

/// What a model needs from a batch.
#[derive(Debug, Clone, Copy, Default)]
pub struct Needs {
    /// Saliency masks (planner).
    pub masks: bool,
    /// Gaze-history heatmaps and pedestrian masks (gaze predictor).
    pub heatmaps: bool,
    /// The current step's recorded-gaze heatmap (CGL's target).
    pub gaze_map: bool,
    /// Every pedestrian visible at t with its mask sequence and salient label (SalientMaskPred).
    pub persons: bool,
}

/// The pedestrians of a batch, one row per (sample, pedestrian visible at the sample's step t),
/// samples in order and ids ascending within a sample.
#[derive(Debug, Clone)]
pub struct PersonBatch {
    /// `[P, T+1, H, W]`: each person's binary mask at every context step (empty where absent).
    pub masks: Tensor<4>,
    /// `[P]`: the sample each person belongs to.
    pub owner: Tensor<1, Int>,
    /// `[P]`: 1 where the person is in the sample's salient set (from the batch's saliency
    /// source: recorded gaze in training).
    pub labels: Tensor<1>,
    /// Host copy of (sample, track id) per row.
    pub ids: Vec<(usize, u32)>,
}

/// One batch on the device.
#[derive(Debug, Clone)]
pub struct Batch {
    /// Frames t−T … t.
    pub frames: FrameBatch,
    /// Masks `M_{t−T} … M_t`, indexed like the frames.
    pub masks: Option<FrameBatch>,
    /// Heatmaps of the gaze history t−T … t−1, `[B, T, H, W]`.
    pub heatmaps: Option<Tensor<4>>,
    /// The current step's pedestrian masks `[B, 1, H, W]` (with the heatmaps).
    pub people: Option<Tensor<4>>,
    /// Recorded gaze g_t `[B, 2]` (0 where missing).
    pub gaze: Tensor<2>,
    /// 1 where g_t exists `[B]`.
    pub gaze_valid: Tensor<1>,
    /// The current step's recorded-gaze heatmap `[B, 1, H, W]` (zeros where gaze is missing),
    /// when [`Needs::gaze_map`].
    pub gaze_map: Option<Tensor<4>>,
    /// The pedestrians, when [`Needs::persons`] and at least one is visible.
    pub persons: Option<PersonBatch>,
    /// Future waypoints `[B, k, 2]` (zeros for windows without).
    pub waypoints: Tensor<3>,
}

/// Builds the batch of `windows`.
pub fn build(
    data: &Data,
    windows: &[Window],
    needs: Needs,
    src: &Sources<'_, '_>,
    future: usize,
    device: &Device,
) -> Batch {
    let [h, w] = data.input;
    let (b, steps, past) = (windows.len(), data.past + 1, data.past);
    let mut slot: HashMap<(usize, usize), usize> = HashMap::new();
    let mut order = vec![];
    let mut index = Vec::with_capacity(b * steps);
    for win in windows {
        for s in data.context(win.step) {
            let next = slot.len();
            let i = *slot.entry((win.rec, s)).or_insert_with(|| {
                order.push((win.rec, s));
                next
            });
            index.push(i);
        }
    }
    let u = order.len();
    let mut img = Vec::with_capacity(u * 3 * h * w);
    for &(r, s) in &order {
        img.extend_from_slice(
            data.recs[r].frames[s]
                .as_deref()
                .expect("window steps have frames"),
        );
    }
    let images = Tensor::<4>::from_data(TensorData::new(img, [u, 3, h, w]), device);
    let frames = FrameBatch::new(images, index.clone(), b, steps);
    let masks = needs.masks.then(|| {
        let mut mslot: HashMap<MaskKey, usize> = HashMap::new();
        let mut m = Vec::with_capacity(u * h * w);
        let mut mindex = Vec::with_capacity(b * steps);
        for win in windows {
            for s in data.context(win.step) {
                let (key, mask) = planner_mask(data, src, win.rec, s, win.step);
                let next = mslot.len();
                let i = *mslot.entry(key).or_insert_with(|| {
                    m.extend_from_slice(&mask);
                    next
                });
                mindex.push(i);
            }
        }
        let n = mslot.len();
        FrameBatch::new(
            Tensor::<4>::from_data(TensorData::new(m, [n, 1, h, w]), device),
            mindex,
            b,
            steps,
        )
    });
    let heatmaps = needs.heatmaps.then(|| {
        let sigma = data.sigma();
        let mut v = Vec::with_capacity(b * past * h * w);
        for win in windows {
            for s in data.context(win.step).take(past) {
                v.extend(heatmap((src.gaze)(win.rec, s), data.input, sigma));
            }
        }
        Tensor::<4>::from_data(TensorData::new(v, [b, past, h, w]), device)
    });
    let people = needs.heatmaps.then(|| {
        let v: Vec<f32> = windows
            .iter()
            .flat_map(|win| data.recs[win.rec].people[win.step].iter().copied())
            .collect();
        Tensor::<4>::from_data(TensorData::new(v, [b, 1, h, w]), device)
    });
    let gaze_map = needs.gaze_map.then(|| {
        let sigma = data.sigma();
        let v: Vec<f32> = windows
            .iter()
            .flat_map(|win| heatmap(data.recs[win.rec].gaze_norm(win.step), data.input, sigma))
            .collect();
        Tensor::<4>::from_data(TensorData::new(v, [b, 1, h, w]), device)
    });
    let persons = if needs.persons {
        person_batch(data, windows, src, device)
    } else {
        None
    };
    let (mut g, mut valid, mut wp) = (vec![], vec![], vec![]);
    for win in windows {
        match data.recs[win.rec].gaze_norm(win.step) {
            Some(p) => {
                g.extend([p[0] as f32, p[1] as f32]);
                valid.push(1f32);
            }
            None => {
                g.extend([0f32, 0.0]);
                valid.push(0.0);
            }
        }
        match &win.future {
            Some(f) => wp.extend(f.iter().flat_map(|p| [p[0] as f32, p[1] as f32])),
            None => wp.extend(std::iter::repeat_n(0f32, 2 * future)),
        }
    }
    Batch {
        frames,
        masks,
        heatmaps,
        people,
        gaze: Tensor::<2>::from_data(TensorData::new(g, [b, 2]), device),
        gaze_valid: Tensor::<1>::from_data(TensorData::new(valid, [b]), device),
        gaze_map,
        persons,
        waypoints: Tensor::<3>::from_data(TensorData::new(wp, [b, future, 2]), device),
    }
}

/// The pedestrians visible at each window's step t (None when there are none).
fn person_batch(
    data: &Data,
    windows: &[Window],
    src: &Sources<'_, '_>,
    device: &Device,
) -> Option<PersonBatch> {
    let [h, w] = data.input;
    let steps = data.past + 1;
    let (mut masks, mut owner, mut labels, mut ids) = (vec![], vec![], vec![], vec![]);
    for (i, win) in windows.iter().enumerate() {
        let rec = &data.recs[win.rec];
        let salient = (src.saliency)(win.rec, win.step).0;
        for &id in &rec.visible[win.step] {
            let one = BTreeSet::from([id]);
            for s in data.context(win.step) {
                masks.extend(rec.set_mask(s, &one, h * w));
            }
            owner.push(i as i64);
            labels.push(f32::from(u8::from(salient.contains(&id))));
            ids.push((i, id));
        }
    }
    let p = ids.len();
    (p > 0).then(|| PersonBatch {
        masks: Tensor::<4>::from_data(TensorData::new(masks, [p, steps, h, w]), device),
        owner: Tensor::<1, Int>::from_ints(owner.as_slice(), device),
        labels: Tensor::<1>::from_data(TensorData::new(labels, [p]), device),
        ids,
    })
}
