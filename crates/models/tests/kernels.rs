//! The CPU kernels gazenav carries in its vendored burn-flex (issue 14, `docs/upstream.md`),
//! each against Burn's generic implementation and an independent f64 loop:
//!
//! - depthwise convolution weight and input gradients (direct kernels), the pointwise (1×1)
//!   weight gradient (batched GEMM) and dense (one-group) weight and input gradients (im2col +
//!   GEMM), against burn-backend's generic `conv2d_weight_backward` /
//!   `conv2d_x_backward` (reproduced in `burn_flex::ops::conv_backward` as the fallback) on
//!   shapes with stride 2, padding (symmetric and asymmetric), dilation, a channel multiplier,
//!   batch > 1 and odd sizes; the largest difference is asserted (values stated at each test);
//! - the direct forward plane kernels (depthwise and small-channel convolutions) against an f64
//!   loop, finite and with an infinite weight meeting the padding;
//! - the transposed-convolution weight gradient (the dense kernel on the adjoint convolution);
//! - fused training-mode batch norm (forward and backward) against burn-backend's default
//!   composition of tensor operations and an f64 loop;
//! - vectorised exp and sigmoid (and the sigmoid backward), against f64 references on
//!   contiguous, transposed and sliced tensors, below and above the parallel threshold;
//! - the depthwise plane kernels (undilated) against the row kernels they replaced;
//! - `float_random` against burn-std's `TensorData::random` (the same values from the same seed);
//! - element-wise unary, binary (broadcast, strided, closure) and scalar ops split over rayon,
//!   bit for bit against serial loops;
//! - determinism: every kernel gives bit-identical results on a 1-thread and a 2-thread rayon
//!   pool.

mod common;
use common::max_abs_diff;

use burn_backend::ops::{ActivationOps, ConvOptions, FloatTensorOps, ModuleOps};
use burn_backend::Slice;
use burn_backend::TensorData;
use burn_flex::ops::conv_backward::{conv2d_weight_backward_generic, conv2d_x_backward_generic};
use burn_flex::{Flex, FlexTensor};

/// Deterministic values in [-1, 1) (a 64-bit LCG), so the test needs no RNG state.
fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        })
        .collect()
}

fn tensor(shape: &[usize], seed: u64) -> FlexTensor {
    let n = shape.iter().product();
    FlexTensor::from_data(TensorData::new(values(n, seed), shape.to_vec()))
}

fn vec_of(t: FlexTensor) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().unwrap()
}

fn shape_of(t: &FlexTensor) -> Vec<usize> {
    t.layout().shape().to_vec()
}

/// One convolution: input `[b, c_in, h, w]`, weight `[c_out, c_in / groups, k_h, k_w]`.
struct Case {
    x: [usize; 4],
    c_out: usize,
    k: [usize; 2],
    stride: [usize; 2],
    padding: [(usize, usize); 2],
    dilation: [usize; 2],
    groups: usize,
}

impl Case {
    fn options(&self) -> ConvOptions<2> {
        ConvOptions::new_with_padding(self.stride, self.padding, self.dilation, self.groups)
    }
    fn out_size(&self) -> [usize; 2] {
        let o = |i: usize| {
            let span = self.dilation[i] * (self.k[i] - 1) + 1;
            (self.x[2 + i] + self.padding[i].0 + self.padding[i].1 - span) / self.stride[i] + 1
        };
        [o(0), o(1)]
    }
    /// Input, weight and output gradient.
    fn tensors(&self, seed: u64) -> (FlexTensor, FlexTensor, FlexTensor) {
        let [oh, ow] = self.out_size();
        let x = tensor(&self.x, seed);
        let w = tensor(
            &[self.c_out, self.x[1] / self.groups, self.k[0], self.k[1]],
            seed + 1,
        );
        let dy = tensor(&[self.x[0], self.c_out, oh, ow], seed + 2);
        (x, w, dy)
    }
}

/// Straightforward f64 weight and input gradients of a grouped convolution, for reference.
fn naive_grads(case: &Case, x: &[f32], w: &[f32], dy: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let [b_n, c_in, h, wd] = case.x;
    let [oh_n, ow_n] = case.out_size();
    let (c_out, g) = (case.c_out, case.groups);
    let (cpg, opg) = (c_in / g, c_out / g);
    let [kh_n, kw_n] = case.k;
    let mut dw = vec![0.0f64; c_out * cpg * kh_n * kw_n];
    let mut dx = vec![0.0f64; x.len()];
    for b in 0..b_n {
        for co in 0..c_out {
            let grp = co / opg;
            for oh in 0..oh_n {
                for ow in 0..ow_n {
                    let gy = dy[((b * c_out + co) * oh_n + oh) * ow_n + ow] as f64;
                    for cl in 0..cpg {
                        let ci = grp * cpg + cl;
                        for kh in 0..kh_n {
                            let ih = (oh * case.stride[0] + kh * case.dilation[0]) as isize
                                - case.padding[0].0 as isize;
                            if ih < 0 || ih >= h as isize {
                                continue;
                            }
                            for kw in 0..kw_n {
                                let iw = (ow * case.stride[1] + kw * case.dilation[1]) as isize
                                    - case.padding[1].0 as isize;
                                if iw < 0 || iw >= wd as isize {
                                    continue;
                                }
                                let xi = ((b * c_in + ci) * h + ih as usize) * wd + iw as usize;
                                let wi = ((co * cpg + cl) * kh_n + kh) * kw_n + kw;
                                dw[wi] += gy * x[xi] as f64;
                                dx[xi] += gy * w[wi] as f64;
                            }
                        }
                    }
                }
            }
        }
    }
    let f = |v: Vec<f64>| v.into_iter().map(|x| x as f32).collect();
    (f(dw), f(dx))
}

/// Fast (the backend's `conv2d_*_backward`) vs Burn's generic vs the f64 loop; returns the
/// largest differences (fast vs generic, fast vs f64) for the weight and input gradients.
fn check(case: &Case, seed: u64) -> [f32; 4] {
    let (x, w, dy) = case.tensors(seed);
    let opts = case.options();
    let dw_fast = Flex::conv2d_weight_backward(x.clone(), w.clone(), dy.clone(), opts.clone());
    let dw_gen = conv2d_weight_backward_generic(x.clone(), w.clone(), dy.clone(), opts.clone());
    let dx_fast = Flex::conv2d_x_backward(x.clone(), w.clone(), dy.clone(), opts.clone());
    let dx_gen = conv2d_x_backward_generic(x.clone(), w.clone(), dy.clone(), opts);
    assert_eq!(shape_of(&dw_fast), shape_of(&w));
    assert_eq!(shape_of(&dw_gen), shape_of(&w));
    assert_eq!(shape_of(&dx_fast), shape_of(&x));
    assert_eq!(shape_of(&dx_gen), shape_of(&x));
    let (dw_ref, dx_ref) = naive_grads(case, &vec_of(x), &vec_of(w), &vec_of(dy));
    let (dw_fast, dw_gen) = (vec_of(dw_fast), vec_of(dw_gen));
    let (dx_fast, dx_gen) = (vec_of(dx_fast), vec_of(dx_gen));
    // The generic path itself must agree with the f64 loop (it is the reference).
    assert!(max_abs_diff(&dw_gen, &dw_ref) < 1e-3);
    assert!(max_abs_diff(&dx_gen, &dx_ref) < 1e-3);
    [
        max_abs_diff(&dw_fast, &dw_gen),
        max_abs_diff(&dw_fast, &dw_ref),
        max_abs_diff(&dx_fast, &dx_gen),
        max_abs_diff(&dx_fast, &dx_ref),
    ]
}

/// [`check`] on every case (seeds `seed0 + i`), printing each; the largest of each of the four
/// differences over the cases.
fn worst_over(kind: &str, cases: &[Case], seed0: u64) -> [f32; 4] {
    let mut worst = [0.0f32; 4];
    for (i, case) in cases.iter().enumerate() {
        let d = check(case, seed0 + i as u64);
        println!(
            "{kind} case {i}: dW vs generic {:.2e}, vs f64 {:.2e}; dX vs generic {:.2e}, vs f64 {:.2e}",
            d[0], d[1], d[2], d[3]
        );
        for (w, v) in worst.iter_mut().zip(d) {
            *w = w.max(v);
        }
    }
    println!("{kind} worst: {worst:?}");
    worst
}

fn sym(p: usize) -> [(usize, usize); 2] {
    [(p, p), (p, p)]
}

/// Depthwise cases: EfficientNet's 3×3 and 5×5 with stride 1 and 2 and "same" padding, an
/// unpadded odd map, dilation 2 with a channel multiplier of 2, TF-style asymmetric padding,
/// and two large enough for the parallel path (the second a late-stage 4×6 map, whose input
/// gradient stacks the samples' planes per channel).
fn depthwise_cases() -> Vec<Case> {
    let dw = |x: [usize; 4], m: usize, k: usize, s: usize, padding, d: usize| Case {
        x,
        c_out: x[1] * m,
        k: [k, k],
        stride: [s, s],
        padding,
        dilation: [d, d],
        groups: x[1],
    };
    vec![
        dw([2, 8, 9, 11], 1, 3, 1, sym(1), 1),
        dw([3, 6, 10, 13], 1, 5, 2, sym(2), 1),
        dw([1, 5, 7, 7], 1, 3, 2, sym(0), 1),
        dw([2, 4, 8, 9], 2, 3, 1, sym(2), 2),
        dw([2, 3, 8, 8], 1, 3, 2, [(0, 1), (1, 0)], 1),
        dw([4, 32, 17, 23], 1, 5, 1, sym(2), 1),
        dw([5, 24, 16, 21], 1, 3, 2, sym(1), 1),
        dw([16, 64, 4, 6], 1, 5, 1, sym(2), 1),
    ]
}

/// The plane kernels (every undilated depthwise case) against the row kernels they replaced
/// (kept for dilation): the input gradient bit-identical (each element receives the same terms
/// in the same order, plus `w · 0` from positions no output reads), the weight gradient within
/// 1e-5 (measured 5.7e-6 on the 4·17·23-product case 5, 1e-6 relative: the planes' dots sum
/// stacked samples in f32 over 32 lanes, the rows' each row in f32 and the rows in f64).
#[test]
fn depthwise_plane_kernels_match_row_kernels() {
    use burn_flex::ops::conv_backward::depthwise_grads_row_kernel;
    for (i, case) in depthwise_cases().iter().enumerate() {
        let (x, w, dy) = case.tensors(300 + i as u64);
        let o = case.options();
        let dw = vec_of(Flex::conv2d_weight_backward(
            x.clone(),
            w.clone(),
            dy.clone(),
            o.clone(),
        ));
        let dx = vec_of(Flex::conv2d_x_backward(
            x.clone(),
            w.clone(),
            dy.clone(),
            o.clone(),
        ));
        let (dw_rows, dx_rows) = depthwise_grads_row_kernel(x, w, dy, o).expect("depthwise");
        let (dw_rows, dx_rows) = (vec_of(dw_rows), vec_of(dx_rows));
        let d = max_abs_diff(&dw, &dw_rows);
        println!("depthwise case {i}: dW plane vs rows {d:.2e}");
        assert!(d < 1e-5, "case {i}: {d}");
        assert_eq!(dx, dx_rows, "case {i}");
    }
}

/// Pointwise cases: odd batch (uneven batch chunks), a 1×1 map, and one large enough for
/// the parallel path.
fn pointwise_cases() -> Vec<Case> {
    let pw = |x: [usize; 4], c_out: usize| Case {
        x,
        c_out,
        k: [1, 1],
        stride: [1, 1],
        padding: sym(0),
        dilation: [1, 1],
        groups: 1,
    };
    vec![
        pw([2, 8, 5, 7], 12),
        pw([9, 16, 6, 6], 24),
        pw([1, 3, 1, 1], 2),
        pw([64, 32, 4, 5], 48),
        pw([13, 40, 3, 7], 11),
    ]
}

/// Largest differences over all depthwise cases (measured): weight gradient vs generic 7.2e-5
/// and vs the f64 loop 5.7e-6 — the generic path sums each tap's 4·17·23 products in f32, the
/// new kernel stacked planes of at most 8,192 products over 32 f32 lanes and those in f64, so
/// it is the closer of the two; input gradient vs generic 7.2e-7
/// (bit-identical except with the channel multiplier, where the taps are summed in another
/// order) and vs f64 1.4e-6. Asserted against the f64 loop (the true oracle; the new kernels
/// use no GEMM, so their rounding does not depend on the CPU): < 1e-5; against the generic
/// path, whose own f32 error (6.9e-5 here) depends on the CPU's GEMM blocking: < 5e-4.
#[test]
fn depthwise_gradients_match_generic() {
    let worst = worst_over("depthwise", &depthwise_cases(), 100);
    assert!(worst[0] < 5e-4 && worst[2] < 5e-4, "{worst:?}");
    assert!(worst[1] < 1e-5 && worst[3] < 1e-5, "{worst:?}");
}

/// Largest differences over all pointwise cases (measured): weight gradient vs generic 1.2e-5
/// and vs the f64 loop 1.1e-5 (f32 GEMMs over up to 64·4·5 = 1280 products each; asserted
/// < 5e-5). The input gradient of a 1×1 convolution keeps the generic path (already a GEMM):
/// asserted identical to it.
#[test]
fn pointwise_weight_gradient_matches_generic() {
    let worst = worst_over("pointwise", &pointwise_cases(), 200);
    assert_eq!(
        worst[2], 0.0,
        "1×1 input gradient should be the generic path"
    );
    assert!(worst.iter().all(|&d| d < 5e-5), "{worst:?}");
}

/// Dense (one-group) cases: PilotNet's 5×5 stride-2 and 3×3 layers, the EfficientNet stem
/// (3×3 stride 2, padded), dilation 2, TF-style asymmetric padding, strided and padded 1×1
/// (which the pointwise kernel does not take), an odd batch (uneven batch chunks), a map whose
/// last input rows no output reads, and one large enough for the parallel path.
fn dense_cases() -> Vec<Case> {
    let dn = |x: [usize; 4], c_out: usize, k: usize, s: usize, padding, d: usize| Case {
        x,
        c_out,
        k: [k, k],
        stride: [s, s],
        padding,
        dilation: [d, d],
        groups: 1,
    };
    vec![
        dn([3, 3, 20, 33], 8, 5, 2, sym(0), 1),
        dn([2, 6, 9, 12], 10, 3, 1, sym(1), 1),
        dn([2, 3, 16, 16], 8, 3, 2, sym(1), 1),
        dn([2, 4, 11, 10], 5, 3, 1, sym(2), 2),
        dn([2, 3, 8, 9], 4, 3, 2, [(0, 1), (1, 0)], 1),
        dn([2, 4, 7, 8], 6, 1, 2, sym(0), 1),
        dn([2, 4, 7, 8], 6, 1, 1, sym(1), 1),
        dn([9, 5, 10, 10], 7, 4, 3, sym(0), 1),
        dn([16, 24, 14, 47], 36, 5, 2, sym(0), 1),
    ]
}

/// Largest differences over all dense cases (measured): weight gradient vs generic 4.6e-5 and
/// vs the f64 loop 1.9e-5 (the last case sums 16·5·22 products per entry in f32); the input
/// gradient is the generic path (identical) and 4.8e-6 from f64. Asserted < 2e-4: the generic
/// path's GEMM blocking (and so its f32 summation order) depends on the CPU's SIMD width, and
/// gradient entries here reach ~40, so 4.6e-5 is ~1e-6 relative; the bound leaves that room.
#[test]
fn dense_gradients_match_generic() {
    let worst = worst_over("dense", &dense_cases(), 400);
    assert!(worst.iter().all(|&d| d < 2e-4), "{worst:?}");
}

/// Straightforward f64 forward convolution with bias, every tap included (a padded position
/// contributes `0 · w`, so a non-finite weight makes NaN there, as IEEE arithmetic says).
fn naive_forward(case: &Case, x: &[f32], w: &[f32], bias: &[f32]) -> Vec<f32> {
    let [b_n, c_in, h, wd] = case.x;
    let [oh_n, ow_n] = case.out_size();
    let (c_out, g) = (case.c_out, case.groups);
    let (cpg, opg) = (c_in / g, c_out / g);
    let [kh_n, kw_n] = case.k;
    let mut y = Vec::with_capacity(b_n * c_out * oh_n * ow_n);
    for b in 0..b_n {
        for (co, &b0) in bias.iter().enumerate() {
            let grp = co / opg;
            for oh in 0..oh_n {
                for ow in 0..ow_n {
                    let mut acc = b0 as f64;
                    for cl in 0..cpg {
                        let ci = grp * cpg + cl;
                        for kh in 0..kh_n {
                            let ih = (oh * case.stride[0] + kh * case.dilation[0]) as isize
                                - case.padding[0].0 as isize;
                            for kw in 0..kw_n {
                                let iw = (ow * case.stride[1] + kw * case.dilation[1]) as isize
                                    - case.padding[1].0 as isize;
                                let inside =
                                    ih >= 0 && ih < h as isize && iw >= 0 && iw < wd as isize;
                                let xv = if inside {
                                    x[((b * c_in + ci) * h + ih as usize) * wd + iw as usize]
                                } else {
                                    0.0
                                };
                                let wi = ((co * cpg + cl) * kh_n + kh) * kw_n + kw;
                                acc += xv as f64 * w[wi] as f64;
                            }
                        }
                    }
                    y.push(acc as f32);
                }
            }
        }
    }
    y
}

/// Forward cases of flex's direct plane kernels: depthwise (the cases above with one output
/// channel per input channel, stride 1, 2 and 3, "same", unpadded and asymmetric padding, and
/// dilation 2, which keeps the row kernel) and small-channel one-group convolutions (≤ 4 input,
/// ≤ 16 output channels: EfficientNet's 3→16 stem at batch 1 and at batch 9 — one task per
/// output plane and one per sample — a 5×5 stride 3 and a 1-channel map).
fn direct_forward_cases() -> Vec<Case> {
    let mut cases: Vec<Case> = depthwise_cases()
        .into_iter()
        .filter(|c| c.c_out == c.x[1])
        .collect();
    let conv = |x: [usize; 4], c_out: usize, k: usize, s: usize, padding, d: usize, groups| Case {
        x,
        c_out,
        k: [k, k],
        stride: [s, s],
        padding,
        dilation: [d, d],
        groups,
    };
    cases.extend([
        conv([2, 5, 13, 11], 5, 3, 3, sym(1), 1, 5),
        conv([2, 6, 9, 10], 6, 3, 1, sym(2), 2, 6),
        conv([1, 3, 64, 85], 16, 3, 2, sym(1), 1, 1),
        conv([9, 3, 21, 30], 16, 3, 2, sym(1), 1, 1),
        conv([3, 2, 17, 19], 4, 5, 3, sym(2), 1, 1),
        conv([2, 1, 12, 9], 3, 3, 1, [(1, 0), (0, 1)], 1, 1),
    ]);
    cases
}

/// The backend's forward convolution (with bias) and the f64 loop, flattened.
fn forward_pair(case: &Case, seed: u64, poison: Option<usize>) -> (Vec<f32>, Vec<f32>) {
    let (x, w, _) = case.tensors(seed);
    let mut wv = vec_of(w);
    if let Some(i) = poison {
        wv[i] = f32::INFINITY;
    }
    let w = FlexTensor::from_data(TensorData::new(
        wv.clone(),
        vec![case.c_out, case.x[1] / case.groups, case.k[0], case.k[1]],
    ));
    let bias = values(case.c_out, seed + 3);
    let b = FlexTensor::from_data(TensorData::new(bias.clone(), vec![case.c_out]));
    let xv = vec_of(x.clone());
    let got = vec_of(Flex::conv2d(x, w, Some(b), case.options()));
    (got, naive_forward(case, &xv, &wv, &bias))
}

/// Largest difference of the direct forward kernels from the f64 loop (measured: 2.6e-6, the
/// 5×5 two-channel case — 50 products of values in [−1, 1) plus a bias, each product rounded to
/// f32 and added in f32, sums up to ~10 where an f32 ulp is ~1e-6): asserted < 1e-5. The same kernels with an infinite weight: every output the
/// f64 loop makes NaN (padding's 0 · ∞ included) or ±∞ is the same.
#[test]
fn direct_forward_matches_f64() {
    let mut worst = 0.0f32;
    for (i, case) in direct_forward_cases().iter().enumerate() {
        let (got, want) = forward_pair(case, 500 + i as u64, None);
        assert_eq!(got.len(), want.len(), "case {i}");
        let d = max_abs_diff(&got, &want);
        eprintln!("forward case {i}: max |diff| vs f64 {d:.2e}");
        worst = worst.max(d);
        // A weight at the kernel's corner: it meets the padding of every border output.
        let (got, want) = forward_pair(case, 500 + i as u64, Some(0));
        for (j, (g, r)) in got.iter().zip(&want).enumerate() {
            if !r.is_finite() {
                assert!(
                    g.is_nan() == r.is_nan() && (r.is_nan() || g == r),
                    "case {i} output {j}: {g} vs {r}"
                );
            }
        }
    }
    assert!(worst < 1e-5, "{worst:e}");
}

/// Batch-norm shapes: EfficientNet-like `[b, c, h, w]` (one large enough for both parallel
/// passes), a `[b, c]` feature batch, a `[b, c, l]` sequence and a 1×1 map.
const BATCH_NORM_SHAPES: [&[usize]; 5] = [
    &[4, 8, 5, 7],
    &[16, 24, 16, 22],
    &[32, 12],
    &[2, 6, 9],
    &[3, 16, 1, 1],
];

/// Training-mode batch norm in f64: output, mean, biased variance, then the input, γ and β
/// gradients for the output gradient `dy`.
#[allow(clippy::type_complexity)]
fn naive_batch_norm(
    shape: &[usize],
    x: &[f32],
    gamma: &[f32],
    beta: &[f32],
    dy: &[f32],
    eps: f64,
) -> [Vec<f32>; 6] {
    let (b_n, c_n) = (shape[0], shape[1]);
    let s_n: usize = shape[2..].iter().product();
    let m = (b_n * s_n) as f64;
    let at = |b: usize, c: usize, s: usize| (b * c_n + c) * s_n + s;
    let (mut y, mut dx) = (vec![0.0f32; x.len()], vec![0.0f32; x.len()]);
    let (mut mean, mut var, mut dg, mut db) = (vec![], vec![], vec![], vec![]);
    for c in 0..c_n {
        let idx: Vec<usize> = (0..b_n)
            .flat_map(|b| (0..s_n).map(move |s| at(b, c, s)))
            .collect();
        let mu = idx.iter().map(|&i| x[i] as f64).sum::<f64>() / m;
        let v = idx.iter().map(|&i| (x[i] as f64 - mu).powi(2)).sum::<f64>() / m;
        let r = 1.0 / (v + eps).sqrt();
        let xh = |i: usize| (x[i] as f64 - mu) * r;
        let sdy = idx.iter().map(|&i| dy[i] as f64).sum::<f64>();
        let sdyx = idx.iter().map(|&i| dy[i] as f64 * xh(i)).sum::<f64>();
        for &i in &idx {
            y[i] = (xh(i) * gamma[c] as f64 + beta[c] as f64) as f32;
            dx[i] = (gamma[c] as f64 * r * (dy[i] as f64 - sdy / m - xh(i) * sdyx / m)) as f32;
        }
        mean.push(mu as f32);
        var.push(v as f32);
        dg.push(sdyx as f32);
        db.push(sdy as f32);
    }
    [y, mean, var, dx, dg, db]
}

/// The six batch-norm results of the fused kernels and of the default composition of tensor
/// operations, for one shape (input offset by 3 so the centring matters).
fn batch_norm_results(shape: &[usize], seed: u64) -> [[Vec<f32>; 6]; 3] {
    use burn_flex::ops::batch_norm::{
        batch_norm_train, batch_norm_train_backward, batch_norm_train_backward_generic,
        batch_norm_train_generic,
    };
    let n: usize = shape.iter().product();
    let c = shape[1];
    let xv: Vec<f32> = values(n, seed).iter().map(|v| 3.0 + 2.0 * v).collect();
    let gv: Vec<f32> = values(c, seed + 1).iter().map(|v| 1.0 + 0.5 * v).collect();
    let bv = values(c, seed + 2);
    let dyv = values(n, seed + 3);
    let t = |v: &[f32], s: &[usize]| FlexTensor::from_data(TensorData::new(v.to_vec(), s.to_vec()));
    let eps = 1e-3;
    let run = |fwd: fn(FlexTensor, FlexTensor, FlexTensor, f64) -> _,
               bwd: fn(_, _, _, _, f64, _) -> _| {
        let f: burn_backend::ops::BatchNormTrain<Flex> =
            fwd(t(&xv, shape), t(&gv, &[c]), t(&bv, &[c]), eps);
        let (mean, var) = (vec_of(f.mean.clone()), vec_of(f.variance.clone()));
        let b: burn_backend::ops::BatchNormTrainBackward<Flex> = bwd(
            t(&xv, shape),
            t(&gv, &[c]),
            f.mean,
            f.variance,
            eps,
            t(&dyv, shape),
        );
        [
            vec_of(f.output),
            mean,
            var,
            vec_of(b.x_grad),
            vec_of(b.gamma_grad),
            vec_of(b.beta_grad),
        ]
    };
    [
        run(batch_norm_train, batch_norm_train_backward),
        run(batch_norm_train_generic, batch_norm_train_backward_generic),
        naive_batch_norm(shape, &xv, &gv, &bv, &dyv, eps),
    ]
}

/// Fused batch norm (forward and backward) against the default composition and an f64 loop.
/// Largest differences over the shapes (measured): vs f64 output 7.2e-7, mean and variance
/// 2.4e-7, input gradient 1.1e-6, γ and β gradients 1.5e-5 and 1.0e-5 (sums of up to 16·352
/// terms of size ~1, so ~1e-7 relative); vs the default composition ≤ 1.1e-6 element-wise and
/// 2.3e-5 for γ and β (its f32 reductions). Asserted vs f64: < 1e-5 for the element-wise
/// results and the statistics, < 1e-4 for the parameter gradients; vs the default: < 1e-3.
#[test]
fn fused_batch_norm_matches_generic_and_f64() {
    let mut worst_f64 = [0.0f32; 6];
    let mut worst_gen = [0.0f32; 6];
    for (i, shape) in BATCH_NORM_SHAPES.iter().enumerate() {
        let [fused, generic, exact] = batch_norm_results(shape, 700 + i as u64);
        for k in 0..6 {
            worst_f64[k] = worst_f64[k].max(max_abs_diff(&fused[k], &exact[k]));
            worst_gen[k] = worst_gen[k].max(max_abs_diff(&fused[k], &generic[k]));
        }
    }
    eprintln!("batch norm vs f64 {worst_f64:?}, vs generic {worst_gen:?}");
    assert!(worst_f64[..4].iter().all(|&d| d < 1e-5), "{worst_f64:?}");
    assert!(worst_f64[4..].iter().all(|&d| d < 1e-4), "{worst_f64:?}");
    assert!(worst_gen.iter().all(|&d| d < 1e-3), "{worst_gen:?}");
}

/// A transposed convolution: input `[b, c_in, h, w]`, weight `[c_in, c_out / groups, k, k]`,
/// stride, padding, output padding, dilation, groups.
type TransposedCase = ([usize; 4], usize, usize, usize, usize, usize, usize, usize);

/// Pix2Pix's decoder (4×4 stride 2, padding 1) at batch 3 and at its 1-channel output, output
/// padding 1, dilation 2, a 3×3 "same" and a 1×1, and a grouped one (generic path).
const TRANSPOSED_CASES: [TransposedCase; 6] = [
    ([3, 16, 4, 12], 8, 4, 2, 1, 0, 1, 1),
    ([2, 8, 8, 24], 1, 4, 2, 1, 0, 1, 1),
    ([2, 6, 5, 7], 4, 3, 2, 1, 1, 1, 1),
    ([2, 5, 6, 6], 3, 3, 1, 2, 0, 2, 1),
    ([4, 7, 5, 9], 5, 1, 1, 0, 0, 1, 1),
    ([2, 4, 6, 6], 6, 3, 2, 1, 0, 1, 2),
];

/// The weight gradient of one transposed convolution: flex's, the generic path's and an f64 loop.
fn transposed_weight_grads(case: &TransposedCase, seed: u64) -> [Vec<f32>; 3] {
    use burn_backend::ops::ConvTransposeOptions;
    use burn_flex::ops::conv_backward::conv_transpose2d_weight_backward_generic;
    let &(xs, c_out, k, s, p, op, d, g) = case;
    let opts = ConvTransposeOptions::new([s, s], [p, p], [op, op], [d, d], g);
    let x = tensor(&xs, seed);
    let w = tensor(&[xs[1], c_out / g, k, k], seed + 1);
    let y = Flex::conv_transpose2d(x.clone(), w.clone(), None, opts.clone());
    let ys = shape_of(&y);
    let dy = tensor(&ys, seed + 2);
    let fast = vec_of(Flex::conv_transpose2d_weight_backward(
        x.clone(),
        w.clone(),
        dy.clone(),
        opts.clone(),
    ));
    let generic = vec_of(conv_transpose2d_weight_backward_generic(
        x.clone(),
        w,
        dy.clone(),
        opts,
    ));
    let (xv, dyv) = (vec_of(x), vec_of(dy));
    let (cig, cog) = (xs[1] / g, c_out / g);
    let mut dw = vec![0.0f64; xs[1] * cog * k * k];
    for b in 0..xs[0] {
        for ci in 0..xs[1] {
            for co_l in 0..cog {
                let co = ci / cig * cog + co_l;
                for i in 0..xs[2] {
                    for j in 0..xs[3] {
                        let xval = xv[((b * xs[1] + ci) * xs[2] + i) * xs[3] + j] as f64;
                        for kh in 0..k {
                            let oh = (i * s + kh * d) as isize - p as isize;
                            if oh < 0 || oh >= ys[2] as isize {
                                continue;
                            }
                            for kw in 0..k {
                                let ow = (j * s + kw * d) as isize - p as isize;
                                if ow < 0 || ow >= ys[3] as isize {
                                    continue;
                                }
                                let gy = dyv
                                    [((b * c_out + co) * ys[2] + oh as usize) * ys[3] + ow as usize]
                                    as f64;
                                dw[((ci * cog + co_l) * k + kh) * k + kw] += xval * gy;
                            }
                        }
                    }
                }
            }
        }
    }
    [fast, generic, dw.into_iter().map(|v| v as f32).collect()]
}

/// Transposed-convolution weight gradient (the dense kernel on the adjoint convolution)
/// against the generic path and an f64 loop. Measured: vs generic ≤ 8.1e-6 (its own f32 sums),
/// vs f64 ≤ 1.9e-6 (sums of up to 2·8·24 products); the grouped case is the generic path
/// (identical).
/// Asserted < 1e-4 (the generic path's GEMM blocking depends on the CPU).
#[test]
fn transposed_weight_gradient_matches_generic() {
    let (mut vs_generic, mut vs_f64) = (0.0f32, 0.0f32);
    for (i, case) in TRANSPOSED_CASES.iter().enumerate() {
        let [fast, generic, exact] = transposed_weight_grads(case, 900 + i as u64);
        let (dg, de) = (max_abs_diff(&fast, &generic), max_abs_diff(&fast, &exact));
        eprintln!("transposed case {i}: vs generic {dg:.2e}, vs f64 {de:.2e}");
        if case.7 > 1 {
            assert_eq!(dg, 0.0, "grouped case {i} should be the generic path");
        }
        vs_generic = vs_generic.max(dg);
        vs_f64 = vs_f64.max(de);
    }
    assert!(
        vs_generic < 1e-4 && vs_f64 < 1e-4,
        "{vs_generic:e} {vs_f64:e}"
    );
}

/// Shapes without a fast path (grouped with 2 channels per group) take the generic path:
/// results identical to it.
#[test]
fn other_convolutions_fall_back_to_generic() {
    let cases = [Case {
        x: [2, 4, 7, 8],
        c_out: 6,
        k: [3, 3],
        stride: [1, 1],
        padding: sym(1),
        dilation: [1, 1],
        groups: 2,
    }];
    for (i, case) in cases.iter().enumerate() {
        let d = check(case, 300 + i as u64);
        assert_eq!((d[0], d[2]), (0.0, 0.0), "case {i}");
    }
}

/// Bitwise equality of every new kernel on a 1-thread and a 2-thread pool (shapes above the
/// parallel thresholds).
#[test]
fn kernels_do_not_depend_on_thread_count() {
    let run = || {
        let mut out = Vec::new();
        for case in [
            &depthwise_cases()[5],
            &depthwise_cases()[7],
            &pointwise_cases()[3],
            &dense_cases()[8],
        ] {
            let (x, w, dy) = case.tensors(7);
            let o = case.options();
            out.push(vec_of(Flex::conv2d_weight_backward(
                x.clone(),
                w.clone(),
                dy.clone(),
                o.clone(),
            )));
            out.push(vec_of(Flex::conv2d_x_backward(x, w, dy, o)));
        }
        for case in &direct_forward_cases()[5..] {
            out.push(forward_pair(case, 11, None).0);
        }
        out.extend(batch_norm_results(BATCH_NORM_SHAPES[1], 13)[0].clone());
        let t = tensor(&[300_000], 9);
        out.push(vec_of(Flex::float_exp(t.clone())));
        out.push(vec_of(Flex::sigmoid(t)));
        out.extend(elementwise_cases().into_iter().map(|(_, got, _)| got));
        out
    };
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let one = pool(1).install(run);
    let two = pool(2).install(run);
    for (a, b) in one.iter().zip(&two) {
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

/// Largest error of `got[i]` against `f(input[i])` evaluated in f64, relative to the
/// reference when `relative`. Not inlined: rustc 1.95's LLVM crashed (SIGSEGV in
/// `SelectionDAG::getNode`) compiling this comparison loop inlined into the test with f32 `exp`.
#[inline(never)]
fn max_err(input: &[f32], got: &[f32], f: fn(f64) -> f64, relative: bool) -> f64 {
    input
        .iter()
        .zip(got)
        .map(|(&x, &g)| {
            let want = f(x as f64);
            let err = (g as f64 - want).abs();
            if relative {
                err / want.abs().max(1e-300)
            } else {
                err
            }
        })
        .fold(0.0, f64::max)
}

/// exp and sigmoid: contiguous (in place), shared (allocating), transposed (storage order)
/// and sliced (offset view) inputs, small and above the parallel threshold, against f64:
/// largest relative error of exp 8.1e-8 (asserted < 4e-7, about 3 ulp), absolute error of
/// sigmoid 8.9e-8 (asserted < 2e-7) (measured).
#[test]
fn exp_and_sigmoid_match_scalar_reference() {
    for &n in &[1000usize, 300_000] {
        let rows = 100;
        let t = FlexTensor::from_data(TensorData::new(
            values(n, n as u64)
                .iter()
                .map(|v| v * 30.0)
                .collect::<Vec<_>>(),
            vec![rows, n / rows],
        ));
        let variants: Vec<FlexTensor> = vec![
            t.clone(),
            Flex::float_swap_dims(t.clone(), 0, 1),
            Flex::float_slice(
                t.clone(),
                &[Slice::from(3..rows - 5), Slice::from(1..n / rows)],
            ),
        ];
        for v in variants {
            let input = vec_of(v.clone());
            let exp = vec_of(Flex::float_exp(v.clone()));
            let sig = vec_of(Flex::sigmoid(v.clone()));
            let worst = (
                max_err(&input, &exp, f64::exp, true),
                max_err(&input, &sig, |x| 1.0 / (1.0 + (-x).exp()), false),
            );
            println!(
                "n {n}: exp max relative error {:.2e}, sigmoid max error {:.2e}",
                worst.0, worst.1
            );
            assert!(worst.0 < 4e-7 && worst.1 < 2e-7, "n {n}: {worst:?}");
            // The unique, contiguous case ran in place: the same values.
            let mut consumed = vec_of(Flex::float_exp(FlexTensor::from_data(TensorData::new(
                input.clone(),
                vec![input.len()],
            ))));
            consumed.truncate(exp.len());
            assert_eq!(consumed, exp);
        }
    }
}

/// The sigmoid backward `g·s·(1 − s)`, in place and parallel, equals the formula.
#[test]
fn sigmoid_backward_matches_formula() {
    for &n in &[777usize, 200_000] {
        let s: Vec<f32> = values(n, 1).iter().map(|v| 0.5 + 0.5 * v).collect();
        let g = values(n, 2);
        let out = vec_of(Flex::sigmoid_backward(
            FlexTensor::from_data(TensorData::new(s.clone(), vec![n])),
            FlexTensor::from_data(TensorData::new(g.clone(), vec![n])),
        ));
        let want: Vec<f32> = s.iter().zip(&g).map(|(&s, &g)| g * s * (1.0 - s)).collect();
        assert_eq!(out, want);
    }
}

/// The largest distance in ulp between `burn_flex::ops::vexp::exp_f32` and libm's `expf` over
/// 2²¹ + 1 points evenly spread on [−104, 89], for normal results (subnormal ones, below
/// 1.2e-38, are compared absolutely). Not inlined, like [`max_err`].
#[inline(never)]
fn exp_ulp_scan() -> (u32, f32) {
    let n = 1u32 << 21;
    let (mut worst_ulp, mut worst_sub) = (0u32, 0.0f32);
    for i in 0..=n {
        let x = -104.0f32 + 193.0 * (i as f32 / n as f32);
        let (got, want) = (burn_flex::ops::vexp::exp_f32(x), x.exp());
        if want >= f32::MIN_POSITIVE {
            worst_ulp = worst_ulp.max(got.to_bits().abs_diff(want.to_bits()));
        } else {
            worst_sub = worst_sub.max((got - want).abs());
        }
    }
    (worst_ulp, worst_sub)
}

/// The vectorised exp stays within 2 ulp of libm's `expf` (measured: 1 ulp; subnormal
/// results within 1e-45 absolutely).
#[test]
fn vectorised_exp_is_within_2_ulp_of_libm() {
    let (ulp, sub) = exp_ulp_scan();
    println!("exp_f32 vs expf: {ulp} ulp, subnormal |diff| {sub:e}");
    assert!(ulp <= 2 && sub <= 1e-44, "{ulp} ulp, {sub:e}");
}

/// Flex's `float_random` (its bulk Bernoulli masks and once-built samplers) draws exactly what
/// burn-std's `TensorData::random` draws from the same seed, and leaves the generator where
/// burn-std's loop leaves it: every length around the 2,048-word fill block, after a
/// three-element draw so the 64-bit words straddle ChaCha's blocks unevenly, then a further draw
/// to compare the generator states. Dropout masks, weight initialisation and every seeded
/// training run therefore draw the same numbers as with the unpatched flex.
#[test]
fn random_draws_match_burn_std() {
    use burn_backend::{Backend, Distribution, FloatDType};
    use burn_std::rand::{SeedableRng, StdRng};
    let dev = Default::default();
    let draw = |n: usize, d: Distribution, dtype: FloatDType| {
        let t = Flex::float_random([n].into(), d, &dev, dtype);
        t.into_data()
    };
    let distributions = [
        Distribution::Bernoulli(0.9),
        Distribution::Bernoulli(0.0),
        Distribution::Bernoulli(1.0),
        Distribution::Default,
        Distribution::Uniform(-2.0, 3.0),
        Distribution::Normal(1.0, 0.5),
    ];
    for (i, d) in distributions.into_iter().enumerate() {
        for n in [1usize, 7, 2047, 2048, 2051, 6149] {
            for dtype in [FloatDType::F32, FloatDType::F64] {
                let seed = 1000 + i as u64;
                Flex::seed(&dev, seed);
                let fast = [
                    draw(3, Distribution::Default, dtype),
                    draw(n, d, dtype),
                    draw(5, Distribution::Default, dtype),
                ];
                let mut rng = StdRng::seed_from_u64(seed);
                let reference = |n: usize, d: Distribution, rng: &mut StdRng| match dtype {
                    FloatDType::F64 => TensorData::random::<f64, _, _>([n], d, rng),
                    _ => TensorData::random::<f32, _, _>([n], d, rng),
                };
                let slow = [
                    reference(3, Distribution::Default, &mut rng),
                    reference(n, d, &mut rng),
                    reference(5, Distribution::Default, &mut rng),
                ];
                for (a, b) in fast.iter().zip(&slow) {
                    assert_eq!(a.as_bytes(), b.as_bytes(), "{d:?}, n = {n}, {dtype:?}");
                }
            }
        }
    }
}

/// Element-wise results of the ops whose loops flex now splits over rayon from 64 Ki elements
/// (`docs/upstream.md`, entry 12): every case is large enough to take the parallel path, and
/// each is compared bit for bit with the same arithmetic done serially here (or, for GELU, by
/// flex itself on pieces too small to be split). Cases: a dense operand times a per-channel
/// broadcast (the zip nest in place, many runs), the same with the dense operand shared (the
/// allocating nest), a transposed operand (general strides), one long run against a broadcast
/// scalar, a closure op on contiguous operands (GELU backward), scalar ops in place and
/// allocating, and GELU forward.
fn elementwise_cases() -> Vec<(&'static str, Vec<f32>, Vec<f32>)> {
    // A fresh (uniquely owned) tensor, so flex may write into it; `.clone()` of one kept alive
    // is a shared operand, which sends flex to its allocating paths.
    let t = |v: &[f32], shape: &[usize]| {
        FlexTensor::from_data(TensorData::new(v.to_vec(), shape.to_vec()))
    };
    let mut cases = Vec::new();
    let (b, c, hw) = (8usize, 96usize, 32 * 43);
    let x = values(b * c * hw, 21);
    let s = values(c, 22);
    let (xs, ss) = ([b, c, 32, 43], [1, c, 1, 1]);
    let want: Vec<f32> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| v * s[(i / hw) % c])
        .collect();
    cases.push((
        "mul, per-channel broadcast, in place",
        vec_of(Flex::float_mul(t(&x, &xs), t(&s, &ss))),
        want.clone(),
    ));
    let shared = t(&x, &xs);
    let got = vec_of(Flex::float_mul(shared.clone(), t(&s, &ss)));
    drop(shared);
    cases.push(("mul, per-channel broadcast, allocating", got, want));

    let (m, n) = (600usize, 700usize);
    let a = values(m * n, 23);
    let bt = values(m * n, 24);
    let at = Flex::float_swap_dims(t(&a, &[m, n]), 0, 1); // [n, m], strides (1, n)
    let want: Vec<f32> = (0..n * m)
        .map(|i| {
            let (r, col) = (i / m, i % m);
            a[col * n + r] - bt[i]
        })
        .collect();
    let shared = t(&bt, &[n, m]);
    let got = vec_of(Flex::float_sub(at, shared.clone()));
    drop(shared);
    cases.push(("sub, transposed lhs, allocating", got, want));

    let long = values(300_000, 25);
    let ls = [300_000usize];
    let want: Vec<f32> = long.iter().map(|&v| v / 0.75).collect();
    cases.push((
        "div, broadcast scalar rhs over one run, in place",
        vec_of(Flex::float_div(t(&long, &ls), t(&[0.75], &[1]))),
        want,
    ));
    let want: Vec<f32> = long.iter().map(|&v| 0.75 / v).collect();
    let shared = t(&long, &ls);
    let got = vec_of(Flex::float_div(t(&[0.75], &[1]), shared.clone()));
    drop(shared);
    cases.push((
        "div, broadcast scalar lhs over one run, allocating",
        got,
        want,
    ));
    let one_and_half = || burn_backend::Scalar::Float(1.5);
    let want: Vec<f32> = long.iter().map(|&v| v * 1.5).collect();
    let shared = t(&long, &ls);
    let got = vec_of(Flex::float_mul_scalar(shared.clone(), one_and_half()));
    drop(shared);
    cases.push(("mul_scalar, allocating", got, want.clone()));
    cases.push((
        "mul_scalar, in place",
        vec_of(Flex::float_mul_scalar(t(&long, &ls), one_and_half())),
        want,
    ));

    // GELU: flex on 1,000-element pieces (below the split) is the serial reference.
    let g = values(300_000, 26);
    let pieces = |f: &dyn Fn(FlexTensor, FlexTensor) -> FlexTensor| -> Vec<f32> {
        long.chunks(1000)
            .zip(g.chunks(1000))
            .flat_map(|(x, g)| vec_of(f(t(x, &[x.len()]), t(g, &[g.len()]))))
            .collect()
    };
    cases.push((
        "gelu",
        vec_of(Flex::gelu(t(&long, &ls))),
        pieces(&|x, _| Flex::gelu(x)),
    ));
    cases.push((
        "gelu_backward",
        vec_of(Flex::gelu_backward(t(&long, &ls), t(&g, &ls))),
        pieces(&|x, g| Flex::gelu_backward(x, g)),
    ));
    cases
}

#[test]
fn parallel_elementwise_ops_match_serial_loops() {
    for (name, got, want) in elementwise_cases() {
        assert_eq!(got.len(), want.len(), "{name}: length");
        let differ = got
            .iter()
            .zip(&want)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(
            differ, 0,
            "{name}: {differ} elements differ from the serial loop"
        );
    }
}
