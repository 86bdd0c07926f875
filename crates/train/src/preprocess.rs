//! What training, evaluation and the deployed pipeline do alike to a camera frame, a gaze point
//! and instance masks before a model sees them: resize to the model input, ImageNet
//! normalisation, gaze heatmaps, foveation, and instance masks at the model input. One implementation, so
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

/// Foveated input: σ of the sharp region around the gaze point, degrees. The paper gives no
/// parameters; 5° is about the radius of the fovea and parafovea, where acuity stays within a
/// factor of ~2 of its peak (Strasburger et al. 2011), so the weight has fallen to e^(−½) there.
pub const FOVEA_SIGMA_DEG: f64 = 5.0;

/// Foveated input: σ of the periphery's Gaussian blur, degrees (a choice: at the 1.1 px/° of
/// the 85-pixel model input it removes detail finer than about two pixels).
pub const PERIPHERY_BLUR_SIGMA_DEG: f64 = 2.0;

/// A foveated frame: `out(x) = w(x)·I(x) + (1 − w(x))·(G_σb ∗ I)(x)` with
/// `w(x) = exp(−‖x − g‖² / (2σ_f²))`, a Gaussian-weighted blend of the sharp frame and its
/// Gaussian blur around the gaze point `g` (normalised `[0, 1]²`), σ's in model-input pixels.
/// `frame` is `3·H·W` channel-major (normalised values: the blend and blur are linear, so they
/// commute with the per-channel normalisation). At `g` the output equals the input; far from it,
/// the blur.
pub fn foveate(
    frame: &[f32],
    input: [usize; 2],
    g: [f64; 2],
    fovea_px: f64,
    blur_px: f64,
) -> Vec<f32> {
    let [h, w] = input;
    let blurred = gaussian_blur(frame, input, blur_px);
    let (gx, gy) = (g[0] * w as f64, g[1] * h as f64);
    let mut out = blurred;
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x as f64 + 0.5 - gx, y as f64 + 0.5 - gy);
            let wt = (-(dx * dx + dy * dy) / (2.0 * fovea_px * fovea_px)).exp() as f32;
            for c in 0..3 {
                let i = c * h * w + y * w + x;
                out[i] = wt * frame[i] + (1.0 - wt) * out[i];
            }
        }
    }
    out
}

/// Separable Gaussian blur of a `C·H·W` channel-major image (border pixels replicated), kernel
/// radius ⌈3σ⌉. Written here rather than with `image::imageops::blur` because it works on the
/// normalised channel-major tensor layout directly, with no image round trip.
pub fn gaussian_blur(img: &[f32], input: [usize; 2], sigma: f64) -> Vec<f32> {
    let [h, w] = input;
    if sigma <= 0.0 {
        return img.to_vec();
    }
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
    let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
    let mut tmp = vec![0f32; img.len()];
    let mut out = vec![0f32; img.len()];
    for (plane, (t, o)) in img
        .chunks(h * w)
        .zip(tmp.chunks_mut(h * w).zip(out.chunks_mut(h * w)))
    {
        for y in 0..h {
            for x in 0..w {
                t[y * w + x] = k
                    .iter()
                    .enumerate()
                    .map(|(j, kv)| kv * plane[y * w + clamp(x as isize + j as isize - r, w)])
                    .sum();
            }
        }
        for y in 0..h {
            for x in 0..w {
                o[y * w + x] = k
                    .iter()
                    .enumerate()
                    .map(|(j, kv)| kv * t[clamp(y as isize + j as isize - r, h) * w + x])
                    .sum();
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3-channel image with a fine checkerboard (the detail foveation must keep or remove).
    fn checker(input: [usize; 2]) -> Vec<f32> {
        let [h, w] = input;
        (0..3 * h * w)
            .map(|i| {
                if ((i % w) + (i / w) % h) % 2 == 0 {
                    1.0
                } else {
                    -1.0
                }
            })
            .collect()
    }

    #[test]
    fn foveated_frame_is_sharp_at_the_fixation_and_blurred_far_from_it() {
        let input = [64, 85];
        let img = checker(input);
        // Gaze at the centre of pixel (20, 30): x = 20.5 / 85, y = 30.5 / 64.
        let g = [20.5 / 85.0, 30.5 / 64.0];
        let out = foveate(&img, input, g, 5.0, 2.0);
        let blur = gaussian_blur(&img, input, 2.0);
        let at = |v: &[f32], c: usize, y: usize, x: usize| v[c * 64 * 85 + y * 85 + x];
        for c in 0..3 {
            // At the fixation w = 1: the input exactly.
            assert_eq!(at(&out, c, 30, 20), at(&img, c, 30, 20));
            // 40 px away (8 σ_f) w < 1e-13: the blur, to f32 precision.
            assert!((at(&out, c, 30, 60) - at(&blur, c, 30, 60)).abs() < 1e-6);
        }
        // The blur removes the checkerboard (|value| ≪ 1 away from borders).
        assert!(
            at(&blur, 0, 30, 60).abs() < 0.01,
            "{}",
            at(&blur, 0, 30, 60)
        );
        // A constant image is left unchanged (weights sum to 1, border replicated).
        let flat = vec![0.7f32; 3 * 64 * 85];
        let f = foveate(&flat, input, [0.1, 0.9], 5.0, 2.0);
        assert!(f.iter().all(|v| (v - 0.7).abs() < 1e-5));
    }
}
