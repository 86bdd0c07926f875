//! The Gaze Predictor (Yu, Lyu et al., AAAI-26, "Gaze Predictor"): where will the walker look at t?
//!
//! - Frames t−T … t → [`FrameTokenizer`] → one global token per frame and the current frame's
//!   h×w patch tokens; a learned readout token in front; fixed sinusoidal positions; the
//!   **visual** Transformer encoder. `A_gaze` is its readout's last-layer attention over the
//!   current frame's patch tokens ([`crate::attention::attention_map`]).
//! - Past gaze heatmaps t−T … t−1 (σ = 10 px at 1600×1200, scaled to the input; an empty map
//!   where gaze is missing) → [`GazeCnn`] → one token each; a second readout; the **gaze**
//!   Transformer encoder (one encoder per modality, as the paper).
//! - **Head (ours: integral regression over the patch grid).** The paper's MLP maps the readouts
//!   to ĝ directly. Here the MLP runs once per patch `i` of the current frame's `h×w` grid, on
//!   `[visual patch token hᵢ ; visual readout ; gaze readout ; history features of patch i]`, and
//!   gives a score `sᵢ` and an offset `oᵢ`; `ĝ_t = Σᵢ softmax(s)ᵢ · (cᵢ + ½ tanh(oᵢ) ⊙ size)` with
//!   `cᵢ` the patch's centre and `size` a patch's extent (x right, y down, normalised to `[0, 1]`).
//!   Why: with the paper's global regression head the tiny predictor ignored its gaze history and
//!   memorised the training recordings from the frames (docs/train.md, "Why the Gaze Predictor
//!   does not use its history"); scoring patches is translation-equivariant (Sun et al., 2018,
//!   *Integral Human Pose Regression*), so "look at the pedestrian here" transfers across scenes.
//! - **Pedestrian coverage per patch** (ours): the share of each cell covered by the tracked
//!   pedestrians' masks at t (the perception stage's output, which Semantic Saliency Matching uses
//!   anyway), one more number per patch for the head. Why: the paper's predictor starts from an
//!   ImageNet-trained EfficientNet that already knows people; the tiny preset's encoder is
//!   trained from scratch on minutes of video and, in the demo's budget, does not learn where
//!   people are — 90 % of the simulated fixations land on one.
//! - **History features per patch** ([`history_features`], ours, CoordConv-like): for each past
//!   heatmap j, its share of mass in patch i and that mass times the centroid's offset from the
//!   patch centre (in patch units) — `3T` numbers aligned with the patch they describe, so "look
//!   where you looked" is a linear function of the head's input rather than something the
//!   Transformer has to discover from a flattened single-pixel spot.
//! - **History candidate** (ours): besides the h×w patch candidates, the integral regression has
//!   one more: the centroid of the **most recent non-empty** past heatmap plus a learned offset
//!   (`½ tanh(o) ⊙ size`), scored by a second MLP on `[visual readout ; gaze readout]`, and
//!   excluded (score −10⁴) when the history is empty. Why: where the walker looked 0.2 s ago is
//!   the single best predictor of where it looks now (it is still fixating most of the time), but
//!   the patch candidates can only reach it through a learned inverse of `tanh` on the history
//!   features. With the candidate the predictor can say "as before" exactly, and learns when to
//!   move away from it to a patch (a saccade to a pedestrian).

use crate::attention::{attention_map, Encoder};
use crate::preset::ModelPreset;
use crate::tokens::{
    coverage, grid_cells, grid_pool, sinusoidal, FrameBatch, FrameTokenizer, GazeCnn, Mlp,
};
use burn::module::{Module, Param};
use burn::tensor::activation::{softmax, tanh};
use burn::tensor::{Device, Tensor};
use std::ops::Range;

/// Inputs of one batch.
#[derive(Debug, Clone)]
pub struct GazeInput {
    /// Frames t−T … t of every sample.
    pub frames: FrameBatch,
    /// Gaze heatmaps of steps t−T … t−1, `[B, T, H, W]`, maximum 1 (0 everywhere when missing).
    pub heatmaps: Tensor<4>,
    /// The current frame's tracked pedestrians, the union of their instance masks at the model
    /// input `[B, 1, H, W]` (0/1) — what Semantic Saliency Matching matches ĝ against, so a
    /// deployed robot has it too.
    pub people: Tensor<4>,
}

/// Outputs of one batch.
#[derive(Debug, Clone)]
pub struct GazeOutput {
    /// `ĝ_t`, `[B, 2]`, normalised image coordinates.
    pub gaze: Tensor<2>,
    /// `A_gaze`, `[B, h·w]`, rows summing to 1.
    pub attention: Tensor<2>,
}

/// The Gaze Predictor.
#[derive(Module, Debug)]
pub struct GazePredictor {
    /// Frame encoder.
    pub frames: FrameTokenizer,
    /// Heatmap encoder.
    pub heatmaps: GazeCnn,
    /// Learned readout token of the visual encoder `[1, 1, d]`.
    pub readout_visual: Param<Tensor<3>>,
    /// Learned readout token of the gaze encoder `[1, 1, d]`.
    pub readout_gaze: Param<Tensor<3>>,
    /// Transformer over the frame tokens.
    pub visual: Encoder,
    /// Transformer over the gaze-history tokens.
    pub gaze: Encoder,
    /// Per-patch MLP `3d + 3T + 1 → d → 3` (score, x offset, y offset).
    pub head: Mlp,
    /// History-candidate MLP `2d → d → 3` (score, x offset, y offset).
    pub history_head: Mlp,
    /// Patch grid `[h, w]` of the current frame.
    pub grid: [usize; 2],
}

/// Per-patch gaze-history features `[B, h·w, 3T]` from heatmaps `[B, T, H, W]` on a `grid`
/// `[h, w]` of equal cells (row-major, as the patch tokens): for step j (oldest first) the triple
/// `(mᵢⱼ, mᵢⱼ·dxᵢⱼ, mᵢⱼ·dyᵢⱼ)` — `mᵢⱼ` the share of heatmap j's mass in cell i, `dx, dy` its
/// centroid's offset from the cell centre in cell widths/heights. An empty heatmap gives zeros.
/// The products (not the offsets themselves) keep the features linear in the heatmap, with no
/// division by a near-empty cell's mass.
pub fn history_features(heatmaps: Tensor<4>, grid: [usize; 2]) -> Tensor<3> {
    let [b, t, h, w] = heatmaps.dims();
    let [gh, gw] = grid;
    let dev = heatmaps.device();
    let total = heatmaps.clone().sum_dim(3).sum_dim(2).clamp_min(1e-12); // [B, T, 1, 1]
    let p = heatmaps / total; // each map sums to 1 (or stays 0)
    let (_, ox) = grid_cells(w, gw);
    let (_, oy) = grid_cells(h, gh);
    let offx = Tensor::<1>::from_floats(ox.as_slice(), &dev).reshape([1, 1, 1, w]);
    let offy = Tensor::<1>::from_floats(oy.as_slice(), &dev).reshape([1, 1, h, 1]);
    // (m, m·dx, m·dy) per pixel, step-major `[B, T·3, H, W]`, pooled into cells in one pass.
    let per_pixel = Tensor::stack::<5>(vec![p.clone(), p.clone() * offx, p * offy], 2).reshape([
        b,
        t * 3,
        h,
        w,
    ]);
    grid_pool(per_pixel, grid, false)
        .reshape([b, t * 3, gh * gw])
        .swap_dims(1, 2)
}

/// The most recent gaze of a history: the centroid (normalised, x right, y down) of the newest
/// non-empty heatmap, and whether there is one.
#[derive(Debug, Clone)]
pub struct HistoryAnchor {
    /// Centroid `[B, 2]` (the image centre where there is none).
    pub point: Tensor<2>,
    /// 1 where some past heatmap is non-empty `[B]`.
    pub valid: Tensor<1>,
}

/// [`HistoryAnchor`] of heatmaps `[B, T, H, W]` (oldest first); the centroid is taken at pixel
/// centres, `((x + ½)/W, (y + ½)/H)`.
pub fn history_anchor(heatmaps: Tensor<4>) -> HistoryAnchor {
    let [b, t, h, w] = heatmaps.dims();
    let dev = heatmaps.device();
    let mass = heatmaps.clone().sum_dim(3).sum_dim(2).reshape([b, t]);
    let xs: Vec<f32> = (0..w).map(|x| (x as f32 + 0.5) / w as f32).collect();
    let ys: Vec<f32> = (0..h).map(|y| (y as f32 + 0.5) / h as f32).collect();
    let gx = Tensor::<1>::from_floats(xs.as_slice(), &dev).reshape([1, 1, 1, w]);
    let gy = Tensor::<1>::from_floats(ys.as_slice(), &dev).reshape([1, 1, h, 1]);
    let safe = mass.clone().clamp_min(1e-12);
    let cx = (heatmaps.clone() * gx)
        .sum_dim(3)
        .sum_dim(2)
        .reshape([b, t])
        / safe.clone();
    let cy = (heatmaps * gy).sum_dim(3).sum_dim(2).reshape([b, t]) / safe;
    let present = mass.greater_elem(1e-6); // [B, T]
    let mut point = Tensor::<2>::full([b, 2], 0.5, &dev);
    let mut valid = Tensor::<1>::zeros([b], &dev);
    for j in 0..t {
        let here = present.clone().slice([0..b, j..j + 1]); // [B, 1]
        let c = Tensor::cat(
            vec![
                cx.clone().slice([0..b, j..j + 1]),
                cy.clone().slice([0..b, j..j + 1]),
            ],
            1,
        );
        point = point.mask_where(here.clone().expand([b, 2]), c);
        valid = valid.mask_where(here.reshape([b]), Tensor::<1>::ones([b], &dev));
    }
    HistoryAnchor { point, valid }
}

/// Normalised centres `[h·w, 2]` (x, y) of a `grid`'s cells, row-major.
fn cell_centres(grid: [usize; 2], device: &Device) -> Tensor<2> {
    let [gh, gw] = grid;
    let v: Vec<f32> = (0..gh)
        .flat_map(|r| {
            (0..gw).flat_map(move |c| [(c as f32 + 0.5) / gw as f32, (r as f32 + 0.5) / gh as f32])
        })
        .collect();
    Tensor::<1>::from_floats(v.as_slice(), device).reshape([gh * gw, 2])
}

/// Query index of the readout and key range of the current frame's patches in a sequence laid
/// out `[readout, T+1 global tokens, h·w patches, …]` (Gaze Predictor and Motion Planner alike).
pub fn readout_and_patches(steps: usize, patches: usize) -> (usize, Range<usize>) {
    (0, 1 + steps..1 + steps + patches)
}

/// A learned token `[1, 1, d]`, N(0, 0.02) as ViT/BERT.
pub(crate) fn learned_token(d: usize, device: &Device) -> Param<Tensor<3>> {
    learned_normal([1, 1, d], device)
}

/// A learned N(0, 0.02) parameter, initialised **lazily** on first use like every Burn layer's
/// (`Initializer`). Why: an eager draw at construction would shift the random stream of every
/// layer after it, so ViNT and the Motion Planner, seeded alike, would not start from the same
/// frame-encoder weights (the paired comparison, `docs/train.md`).
pub(crate) fn learned_normal<const D: usize>(
    shape: [usize; D],
    device: &Device,
) -> Param<Tensor<D>> {
    burn::nn::Initializer::Normal {
        mean: 0.0,
        std: 0.02,
    }
    .init(shape, device)
}

impl GazePredictor {
    /// Builds the predictor for `p` on `device`.
    pub fn new(p: &ModelPreset, device: &Device) -> Self {
        let d = p.d();
        GazePredictor {
            frames: FrameTokenizer::new(p, 3, device),
            heatmaps: GazeCnn::new(p, device),
            readout_visual: learned_token(d, device),
            readout_gaze: learned_token(d, device),
            visual: p.transformer.init(device),
            gaze: p.transformer.init(device),
            head: Mlp::new(&[3 * d + 3 * p.past + 1, d, 3], device),
            history_head: Mlp::new(&[2 * d, d, 3], device),
            grid: p.grid(),
        }
    }

    /// `ĝ_t` and `A_gaze` for a batch.
    pub fn forward(&self, x: &GazeInput) -> GazeOutput {
        let t = self.frames.tokens(&x.frames);
        let gaze_tokens = self.heatmaps.forward(x.heatmaps.clone());
        let history = history_features(x.heatmaps.clone(), self.grid);
        let anchor = history_anchor(x.heatmaps.clone());
        self.from_tokens(
            t.global,
            t.patches,
            gaze_tokens,
            history,
            anchor,
            self.coverage(x.people.clone()),
        )
    }

    /// Share of each patch cell that the masks `[B, 1, H, W]` cover → `[B, h·w]`.
    pub fn coverage(&self, masks: Tensor<4>) -> Tensor<2> {
        coverage(masks, self.grid)
    }

    /// The forward pass after the encoders: frame global tokens `[B, T+1, d]`, the current
    /// frame's patch tokens `[B, h·w, d]`, gaze-history tokens `[B, T, d]` ([`GazeCnn`]) and
    /// [`history_features`] `[B, h·w, 3T]` (the deployed pipeline caches these per frame), the
    /// [`history_anchor`], and the current pedestrians' [`Self::coverage`] `[B, h·w]`.
    pub fn from_tokens(
        &self,
        global: Tensor<3>,
        patches: Tensor<3>,
        gaze_tokens: Tensor<3>,
        history: Tensor<3>,
        anchor: HistoryAnchor,
        people: Tensor<2>,
    ) -> GazeOutput {
        let [b, steps, d] = global.dims();
        let n = patches.dims()[1];
        let dev = global.device();
        let vis =
            Tensor::cat(vec![global, patches], 1) + sinusoidal(steps + n, d, &dev).unsqueeze::<3>();
        let vis = Tensor::cat(vec![self.readout_visual.val().expand([b, 1, d]), vis], 1);
        let vo = self.visual.forward(vis);
        let (r, patch_range) = readout_and_patches(steps, n);
        let attention = attention_map(vo.attention, r, patch_range.clone());
        let tg = gaze_tokens.dims()[1];
        let g = gaze_tokens + sinusoidal(tg, d, &dev).unsqueeze::<3>();
        let g = Tensor::cat(vec![self.readout_gaze.val().expand([b, 1, d]), g], 1);
        let go = self.gaze.forward(g);
        let rv1 = vo
            .hidden
            .clone()
            .slice([0..b, r..r + 1, 0..d])
            .reshape([b, d]);
        let rg1 = go.hidden.slice([0..b, 0..1, 0..d]).reshape([b, d]);
        let hist = self
            .history_head
            .forward(Tensor::cat(vec![rv1.clone(), rg1.clone()], 1)); // [B, 3]
        let rv = rv1.unsqueeze_dim::<3>(1).expand([b, n, d]);
        let rg = rg1.unsqueeze_dim::<3>(1).expand([b, n, d]);
        let hp = vo.hidden.slice([0..b, patch_range, 0..d]);
        let f = history.dims()[2] + 1;
        let input = Tensor::cat(vec![hp, rv, rg, history, people.unsqueeze_dim::<3>(2)], 2)
            .reshape([b * n, 3 * d + f]);
        let out = self.head.forward(input).reshape([b, n, 3]);
        // n patch candidates and the history candidate (masked out where there is no history).
        let hist_score =
            hist.clone().slice([0..b, 0..1]) + (anchor.valid.reshape([b, 1]) - 1.0) * 1e4;
        let scores = Tensor::cat(
            vec![
                out.clone().slice([0..b, 0..n, 0..1]).reshape([b, n]),
                hist_score,
            ],
            1,
        );
        let score = softmax(scores, 1); // [B, n + 1]
        let [gh, gw] = self.grid;
        let size =
            Tensor::<1>::from_floats([1.0 / gw as f32, 1.0 / gh as f32], &dev).reshape([1, 1, 2]);
        let offset = tanh(out.slice([0..b, 0..n, 1..3])) * size.clone() * 0.5;
        let points = offset + cell_centres(self.grid, &dev).unsqueeze::<3>(); // [B, n, 2]
        let hist_point = anchor.point + tanh(hist.slice([0..b, 1..3])) * size.reshape([1, 2]) * 0.5;
        let points = Tensor::cat(vec![points, hist_point.unsqueeze_dim::<3>(1)], 1); // [B, n + 1, 2]
        let gaze = (points * score.unsqueeze_dim::<3>(2))
            .sum_dim(1)
            .reshape([b, 2])
            .clamp(0.0, 1.0);
        GazeOutput { gaze, attention }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    fn dev() -> Device {
        crate::device::DeviceChoice::Flex.device().unwrap()
    }

    #[test]
    fn history_features_locate_the_spot() {
        // One spot at pixel (x 70, y 10) of a 64×85 map on the 4×6 grid: cell (row 0, col 4),
        // whose centre is at x = 4.5·85/6 = 63.75 px, y = 8 px; offsets in cells:
        // dx = (70.5 − 63.75)/14.17 = 0.476, dy = (10.5 − 8)/16 = 0.156.
        let d = dev();
        let mut v = vec![0f32; 2 * 64 * 85];
        v[10 * 85 + 70] = 1.0; // step 0; step 1 empty
        let hm = Tensor::<1>::from_floats(v.as_slice(), &d).reshape([1, 2, 64, 85]);
        let f: Vec<f32> = history_features(hm, [4, 6])
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(f.len(), 24 * 6);
        let at = |cell: usize, k: usize| f[cell * 6 + k];
        assert!((at(4, 0) - 1.0).abs() < 1e-6);
        assert!((at(4, 1) - 0.476).abs() < 2e-3, "{}", at(4, 1));
        assert!((at(4, 2) - 0.156).abs() < 2e-3, "{}", at(4, 2));
        let rest: f32 = (0..24)
            .filter(|&c| c != 4)
            .map(|c| at(c, 0).abs())
            .sum::<f32>()
            + (0..24).map(|c| at(c, 3).abs()).sum::<f32>();
        assert_eq!(rest, 0.0);
    }

    #[test]
    fn history_anchor_is_the_newest_spot() {
        // Two maps of 4×8: step 0 a spot at pixel (1, 1), step 1 at (6, 2); a second sample has
        // only step 0, and a third none.
        let d = dev();
        let (h, w) = (4, 8);
        let mut v = vec![0f32; 3 * 2 * h * w];
        v[w + 1] = 1.0; // sample 0, step 0, (x 1, y 1)
        v[h * w + 2 * w + 6] = 1.0; // sample 0, step 1, (x 6, y 2)
        v[2 * h * w + 3 * w] = 1.0; // sample 1, step 0, (x 0, y 3)
        let a = history_anchor(Tensor::<1>::from_floats(v.as_slice(), &d).reshape([3, 2, h, w]));
        let p: Vec<f32> = a.point.into_data().try_to_vec::<f32>().unwrap();
        let ok: Vec<f32> = a.valid.into_data().try_to_vec::<f32>().unwrap();
        let near = |x: f32, y: f32| (x - y).abs() < 1e-6;
        assert!(near(p[0], 6.5 / 8.0) && near(p[1], 2.5 / 4.0), "{p:?}");
        assert!(near(p[2], 0.5 / 8.0) && near(p[3], 3.5 / 4.0), "{p:?}");
        assert!(near(p[4], 0.5) && near(p[5], 0.5), "{p:?}");
        assert_eq!(ok, vec![1.0, 1.0, 0.0]);
    }

    #[test]
    fn gaze_stays_in_the_image() {
        let d = dev();
        let p = ModelPreset::tiny();
        let g = GazePredictor::new(&p, &d);
        let n = p.patches();
        let out = g.from_tokens(
            Tensor::<3>::random([2, p.past + 1, p.d()], Distribution::Normal(0.0, 3.0), &d),
            Tensor::<3>::random([2, n, p.d()], Distribution::Normal(0.0, 3.0), &d),
            Tensor::<3>::random([2, p.past, p.d()], Distribution::Normal(0.0, 3.0), &d),
            Tensor::<3>::zeros([2, n, 3 * p.past], &d),
            HistoryAnchor {
                point: Tensor::<2>::from_floats([[0.99, 0.01], [0.5, 0.5]], &d),
                valid: Tensor::<1>::from_floats([1.0, 0.0], &d),
            },
            Tensor::<2>::ones([2, n], &d),
        );
        let v: Vec<f32> = out.gaze.into_data().try_to_vec::<f32>().unwrap();
        assert!(v.iter().all(|&x| (0.0..=1.0).contains(&x)), "{v:?}");
    }
}
