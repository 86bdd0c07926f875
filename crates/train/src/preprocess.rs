//! What training, evaluation and the deployed pipeline do alike to a camera frame, a gaze point
//! and instance masks before a model sees them: resize to the model input, ImageNet
//! normalisation, gaze heatmaps, and instance masks at the model input. One implementation, so
//! that a deployed model sees exactly what it was trained on.

use crate::saliency::MaskError;
use gazenav_data::FrameInstances;
use std::collections::BTreeSet;

/// ImageNet normalisation (what torchvision's EfficientNet weights expect).
const MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet standard deviations.
const STD: [f32; 3] = [0.229, 0.224, 0.225];

/// Gaze2Nav's heatmap σ: 10 px at the authors' 160×128 model input
/// (Polluxiaga/CRUEL `training_utils.py::render_fixations_to_gaze_maps`), 6 % of the width.
pub const SIGMA_PX_AT_160: f64 = 10.0;

/// Heatmap σ at a model input `[H, W]`: [`SIGMA_PX_AT_160`] scaled by the width (5.3 px at 85).
pub fn heatmap_sigma(input: [usize; 2]) -> f64 {
    SIGMA_PX_AT_160 * input[1] as f64 / 160.0
}

/// One tracked instance at the model input: its track id and the indices of its pixels
/// (row-major, nearest-neighbour resize of its mask).
pub type InstancePixels = (Option<u32>, Vec<u32>);

/// The union of the `instances` (pixels at the model input) whose track id is in `set`, as a
/// `len`-pixel 0/1 mask.
pub fn set_mask(instances: &[InstancePixels], set: &BTreeSet<u32>, len: usize) -> Vec<f32> {
    let mut out = vec![0f32; len];
    for (id, px) in instances {
        if id.is_some_and(|i| set.contains(&i)) {
            for &p in px {
                out[p as usize] = 1.0;
            }
        }
    }
    out
}

/// Every instance's track id and pixels at the model input.
pub fn instance_pixels(
    fi: &FrameInstances,
    camera: (u32, u32),
    input: [usize; 2],
) -> Result<Vec<InstancePixels>, MaskError> {
    let (w, h) = camera;
    fi.instances
        .iter()
        .map(|inst| {
            let m = resize_mask(
                &crate::saliency::instance_mask(inst, camera)?.decode(),
                w as usize,
                h as usize,
                input,
            );
            Ok((
                inst.track_id,
                m.iter()
                    .enumerate()
                    .filter(|(_, &v)| v > 0.0)
                    .map(|(i, _)| i as u32)
                    .collect(),
            ))
        })
        .collect()
}

/// The union of a frame's instance masks (camera `(width, height)`), resized to the model input.
///
/// # Errors
/// If a mask is malformed or not of the camera size.
pub fn people_mask(
    fi: &FrameInstances,
    camera: (u32, u32),
    input: [usize; 2],
) -> Result<Vec<f32>, MaskError> {
    let (w, h) = camera;
    let mut union = vec![false; w as usize * h as usize];
    for inst in &fi.instances {
        crate::saliency::union_into(&mut union, &crate::saliency::instance_mask(inst, camera)?);
    }
    Ok(resize_mask(&union, w as usize, h as usize, input))
}

/// Nearest-neighbour resize of a binary mask to `[H, W]` (training masks and the deployed
/// pipeline's alike).
pub fn resize_mask(mask: &[bool], w: usize, h: usize, input: [usize; 2]) -> Vec<f32> {
    let [oh, ow] = input;
    let mut out = vec![0f32; oh * ow];
    if !mask.iter().any(|&b| b) {
        return out;
    }
    for y in 0..oh {
        let sy = ((y as f64 + 0.5) * h as f64 / oh as f64) as usize;
        for x in 0..ow {
            let sx = ((x as f64 + 0.5) * w as f64 / ow as f64) as usize;
            out[y * ow + x] = mask[sy.min(h - 1) * w + sx.min(w - 1)] as u8 as f32;
        }
    }
    out
}

/// Resizes (bilinear) to `[H, W]` and normalises: `3·H·W`, channel-major.
pub fn to_input(img: &image::RgbImage, input: [usize; 2]) -> Vec<f32> {
    let [h, w] = input;
    let r = image::imageops::resize(
        img,
        w as u32,
        h as u32,
        image::imageops::FilterType::Triangle,
    );
    let mut out = vec![0f32; 3 * h * w];
    for (x, y, p) in r.enumerate_pixels() {
        for c in 0..3 {
            out[c * h * w + y as usize * w + x as usize] = (p[c] as f32 / 255.0 - MEAN[c]) / STD[c];
        }
    }
    out
}

/// A gaze heatmap at the model input for a normalised gaze point (zeros when None).
pub fn heatmap(g: Option<[f64; 2]>, input: [usize; 2], sigma: f64) -> Vec<f32> {
    let [h, w] = input;
    match g {
        None => vec![0f32; h * w],
        Some(g) => {
            gazenav_gaze::saliency::heatmap(&[(g[0] * w as f64, g[1] * h as f64)], w, h, sigma)
                .data
                .iter()
                .map(|&v| v as f32)
                .collect()
        }
    }
}
