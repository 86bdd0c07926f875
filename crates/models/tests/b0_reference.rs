//! EfficientNet-B0 against a committed reference computed with the released burn-flex 0.22.1
//! (before issue 14's kernels): the eval-mode features and logits, and a training-mode
//! backward pass (BatchNorm batch statistics, stochastic depth) — the input gradient and, for
//! every parameter, its gradient's sum, L2 norm and eight sampled entries.
//!
//! Why: the torchvision parity test (`tests/parity.rs`) needs PyTorch fixtures that CI cannot
//! make. Burn 0.22.1's B0 matched torchvision to 3.9e-7 (docs/models.md); this test pins the
//! vendored kernels (vectorised exp/sigmoid, direct depthwise and 1×1 convolution gradients) to
//! that same Burn output, forward *and* backward, so parity carries over.
//!
//! The reference `tests/data/b0_reference.json` was written by this test with
//! `GAZENAV_WRITE_B0_REFERENCE=1` on the unpatched burn-flex 0.22.1 (commit 62437fd).
//!
//! Measured with the kernels (difference / the tensor's L2 norm, floored at 1e-4 of the largest
//! parameter-gradient norm): eval features 5e-10, logits 6e-11, input gradient 1.8e-6; parameter
//! gradients at most 7.7e-4, in the squeeze-excitation reduce convolutions (`[20, 480, 1, 1]`),
//! whose gradient is a sum of only 4 (batch) products of signals that went back through a dozen
//! training-mode BatchNorms. That is the backward pass's own f32 conditioning, not a kernel
//! error: scaling the *input* by (1 + 1e-7) and rerunning moves those same gradients by up to
//! 5.4e-4 on the same measure. Asserted: < 2e-3.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Distribution, Tensor};
use gazenav_models::EfficientNetConfig;
use std::path::PathBuf;

/// Every `step`-th value of `t` (at most `max`), and its sum and L2 norm.
fn summary<const D: usize>(t: Tensor<D>, max: usize) -> Vec<f64> {
    let v: Vec<f32> = t.into_data().try_to_vec::<f32>().unwrap();
    let sum: f64 = v.iter().map(|&x| x as f64).sum();
    let l2: f64 = v.iter().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt();
    let step = v.len().div_ceil(max).max(1);
    let mut out = vec![sum, l2];
    out.extend(v.iter().step_by(step).map(|&x| x as f64));
    out
}

/// All the numbers the test compares, each list with a name.
fn compute() -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    let cfg = EfficientNetConfig::b0();

    // Eval mode: plain flex device, running BatchNorm statistics.
    let dev = Device::flex();
    dev.seed(14);
    let net = cfg.init(&dev);
    let x = Tensor::<4>::random([2, 3, 64, 85], Distribution::Normal(0.0, 1.0), &dev);
    out.push((
        "features".into(),
        summary(net.forward_head(x.clone()), 1024),
    ));
    out.push(("logits".into(), summary(net.forward(x), 500)));

    // Training mode: autodiff device; the loss weighs the head map with fixed random weights so
    // every channel and position gets a different gradient.
    let dev = Device::flex().autodiff();
    dev.seed(15);
    let net = cfg.init(&dev);
    let x =
        Tensor::<4>::random([4, 3, 64, 85], Distribution::Normal(0.0, 1.0), &dev).require_grad();
    let f = net.forward_head(x.clone());
    let w = Tensor::<4>::random(f.dims(), Distribution::Normal(0.0, 1.0), &dev);
    let loss = (f * w).sum();
    let grads = loss.backward();
    let dx = x.grad(&grads).expect("input gradient");
    out.push(("input_grad".into(), summary(dx, 1024)));
    let params = GradientsParams::from_grads(grads, &net);
    struct Collect<'a> {
        grads: &'a GradientsParams,
        out: &'a mut Vec<(String, Vec<f64>)>,
    }
    impl ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.get::<D>(param.id) {
                let i = self.out.len();
                self.out
                    .push((format!("param{i}_{:?}", g.dims()), summary(g, 8)));
            }
        }
    }
    net.visit(&mut Collect {
        grads: &params,
        out: &mut out,
    });
    out
}

#[test]
fn b0_matches_pre_kernel_burn_forward_and_backward() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/b0_reference.json");
    let got = compute();
    if std::env::var_os("GAZENAV_WRITE_B0_REFERENCE").is_some() {
        let json: Vec<serde_json::Value> = got
            .iter()
            .map(|(n, v)| serde_json::json!({ "name": n, "values": v }))
            .collect();
        std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
        return;
    }
    let text = std::fs::read_to_string(&path).expect("tests/data/b0_reference.json");
    let want: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(got.len(), want.len(), "number of compared tensors");
    // Each list is compared relative to its tensor's L2 norm, floored at 1e-4 of the largest
    // parameter-gradient norm: some gradients are zero by construction (the shift of a
    // BatchNorm whose output only feeds another convolution + BatchNorm in training mode is
    // normalised away), so their values are pure f32 rounding noise, ~1e-7 of the others.
    let wants: Vec<(String, Vec<f64>)> = want
        .iter()
        .map(|w| {
            let values = w["values"].as_array().unwrap();
            let values = values.iter().map(|v| v.as_f64().unwrap()).collect();
            (w["name"].as_str().unwrap().to_string(), values)
        })
        .collect();
    let floor = 1e-4
        * wants
            .iter()
            .filter(|(n, _)| n.starts_with("param"))
            .map(|(_, v)| v[1].abs())
            .fold(0.0, f64::max);
    let mut worst = (0.0f64, String::new());
    for ((name, g), (wname, w)) in got.iter().zip(&wants) {
        assert_eq!(name, wname);
        assert_eq!(g.len(), w.len(), "{name}");
        let scale = w[1].abs().max(floor);
        let rel = g
            .iter()
            .zip(w)
            .map(|(a, b)| (a - b).abs() / scale)
            .fold(0.0, f64::max);
        if rel > worst.0 {
            worst = (rel, name.clone());
        }
        if !name.starts_with("param") || rel > 1e-4 {
            println!("{name}: {rel:.3e} of scale {scale:.3e}");
        }
    }
    println!(
        "largest difference relative to scale: {:.3e} ({})",
        worst.0, worst.1
    );
    assert!(
        worst.0 < 2e-3,
        "{} differs by {:.3e} of its scale",
        worst.1,
        worst.0
    );
}
