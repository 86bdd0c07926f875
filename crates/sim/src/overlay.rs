//! Drawing a frame with its instance masks and the gaze point, for documentation and checks.

use crate::error::Result;
use gazenav_data::{Recording, Rle};
use image::{Rgb, RgbImage};

/// A distinct colour per track id.
fn track_color(id: u32) -> [f32; 3] {
    let h = (id as f32 * 0.618_034).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    match h as u32 {
        0 => [1.0, x, 0.0],
        1 => [x, 1.0, 0.0],
        2 => [0.0, 1.0, x],
        3 => [0.0, x, 1.0],
        4 => [x, 0.0, 1.0],
        _ => [1.0, 0.0, x],
    }
}

/// Frame `index` of `rec`, enlarged `scale` times, with every instance mask tinted by its
/// track id and the gaze sample nearest the frame time drawn as a red ring with a white centre.
pub fn overlay_frame(rec: &Recording, index: u32, scale: u32) -> Result<RgbImage> {
    let img = rec.frame_image(index)?;
    let frames = rec.frames()?;
    let t = frames
        .iter()
        .find(|f| f.index == index)
        .map(|f| f.t_ns)
        .unwrap_or(0);
    let mut masks = Vec::new();
    rec.for_each_instances(|fi| {
        if fi.frame == index {
            masks = fi
                .instances
                .iter()
                .filter_map(|i| {
                    Some((
                        i.track_id.unwrap_or(0),
                        Rle::from_json(&i.mask).ok()?.decode(),
                    ))
                })
                .collect();
        }
    })?;
    let gaze = rec
        .gaze()?
        .into_iter()
        .min_by_key(|g| (g.t_ns - t).abs())
        .and_then(|g| g.valid_point());
    let (w, h) = img.dimensions();
    let mut out = RgbImage::new(w * scale, h * scale);
    for y in 0..h * scale {
        for x in 0..w * scale {
            let (sx, sy) = (x / scale, y / scale);
            let p = img.get_pixel(sx, sy).0;
            let mut c = [
                p[0] as f32 / 255.0,
                p[1] as f32 / 255.0,
                p[2] as f32 / 255.0,
            ];
            for (id, m) in &masks {
                if m[(sy * w + sx) as usize] {
                    let k = track_color(*id);
                    c = [
                        0.5 * c[0] + 0.5 * k[0],
                        0.5 * c[1] + 0.5 * k[1],
                        0.5 * c[2] + 0.5 * k[2],
                    ];
                }
            }
            out.put_pixel(
                x,
                y,
                Rgb([
                    (c[0] * 255.0) as u8,
                    (c[1] * 255.0) as u8,
                    (c[2] * 255.0) as u8,
                ]),
            );
        }
    }
    if let Some((gx, gy)) = gaze {
        let (cx, cy) = (gx * scale as f64, gy * scale as f64);
        let r = 2.5 * scale as f64;
        for y in 0..h * scale {
            for x in 0..w * scale {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                if (d - r).abs() < 0.35 * scale as f64 {
                    out.put_pixel(x, y, Rgb([255, 20, 20]));
                } else if d < 0.5 * scale as f64 {
                    out.put_pixel(x, y, Rgb([255, 255, 255]));
                }
            }
        }
    }
    Ok(out)
}
