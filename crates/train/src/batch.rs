//! Batches: windows of T+1 steps → the models' tensors. Each distinct (recording, step) of a
//! batch is put on the device once ([`FrameBatch`]); samples index into it.

use crate::dataset::{heatmap, Data};
use burn::tensor::{Device, Tensor, TensorData};
use gazenav_models::FrameBatch;
use std::collections::HashMap;

/// A window: recording index, current step t (frames t−T … t), and the k future waypoints when
/// it is a training/evaluation sample.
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
    /// `M_s` at the model input for (recording, step).
    pub mask: &'a dyn Fn(usize, usize) -> &'m [f32],
}

/// What a model needs from a batch.
#[derive(Debug, Clone, Copy, Default)]
pub struct Needs {
    /// Saliency masks (planner).
    pub masks: bool,
    /// Gaze-history heatmaps and pedestrian masks (gaze predictor).
    pub heatmaps: bool,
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
    /// Future waypoints `[B, k, 2]` (zeros for windows without).
    pub waypoints: Tensor<3>,
}

/// Builds the batch of `windows`.
pub fn build(data: &Data, windows: &[Window], needs: Needs, src: &Sources<'_, '_>, future: usize, device: &Device) -> Batch {
    let [h, w] = data.input;
    let (b, steps, past) = (windows.len(), data.past + 1, data.past);
    let mut slot: HashMap<(usize, usize), usize> = HashMap::new();
    let mut order = vec![];
    let mut index = Vec::with_capacity(b * steps);
    for win in windows {
        for s in win.step - past..=win.step {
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
        img.extend_from_slice(data.recs[r].frames[s].as_deref().expect("window steps have frames"));
    }
    let images = Tensor::<4>::from_data(TensorData::new(img, [u, 3, h, w]), device);
    let frames = FrameBatch::new(images, index.clone(), b, steps);
    let masks = needs.masks.then(|| {
        let mut m = Vec::with_capacity(u * h * w);
        for &(r, s) in &order {
            m.extend_from_slice((src.mask)(r, s));
        }
        FrameBatch::new(Tensor::<4>::from_data(TensorData::new(m, [u, 1, h, w]), device), index.clone(), b, steps)
    });
    let heatmaps = needs.heatmaps.then(|| {
        let sigma = data.sigma();
        let mut v = Vec::with_capacity(b * past * h * w);
        for win in windows {
            for s in win.step - past..win.step {
                v.extend(heatmap((src.gaze)(win.rec, s), data.input, sigma));
            }
        }
        Tensor::<4>::from_data(TensorData::new(v, [b, past, h, w]), device)
    });
    let people = needs.heatmaps.then(|| {
        let v: Vec<f32> = windows.iter().flat_map(|win| data.recs[win.rec].people[win.step].iter().copied()).collect();
        Tensor::<4>::from_data(TensorData::new(v, [b, 1, h, w]), device)
    });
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
        waypoints: Tensor::<3>::from_data(TensorData::new(wp, [b, future, 2]), device),
    }
}
