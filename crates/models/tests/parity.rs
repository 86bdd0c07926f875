//! Feature parity with torchvision's `efficientnet_b0` on one input, in eval mode. Needs the
//! fixtures written by `python bench/efficientnet_export.py --parity DIR` (PyTorch, not
//! committed):
//! `GAZENAV_TV_PARITY=DIR cargo test --release -p gazenav-models --test parity -- --ignored --nocapture`

mod common;
use common::max_abs_diff;

use burn::store::{ModuleStore, SafetensorsStore};
use burn::tensor::{Device, Tensor, TensorData};
use gazenav_models::torchvision::load_torchvision;
use gazenav_models::EfficientNetConfig;
use std::path::PathBuf;

fn read(path: &PathBuf, name: &str) -> (Vec<f32>, Vec<usize>) {
    let mut store = SafetensorsStore::from_file(path);
    let t = store
        .get_tensor(name)
        .unwrap()
        .unwrap_or_else(|| panic!("{name} not in {path:?}"));
    let shape = t.shape.to_vec();
    let bytes = t.to_bytes().unwrap();
    let v = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    (v, shape)
}

#[test]
#[ignore = "needs GAZENAV_TV_PARITY fixtures from bench/efficientnet_export.py"]
fn b0_matches_torchvision() {
    let dir = PathBuf::from(std::env::var("GAZENAV_TV_PARITY").expect("set GAZENAV_TV_PARITY"));
    let dev = Device::flex();
    let cfg = EfficientNetConfig::b0();
    let mut net = cfg.init(&dev);
    let r = load_torchvision(&mut net, &cfg, &dir.join("b0.safetensors")).unwrap();
    println!(
        "applied {} tensors, {} unused",
        r.applied.len(),
        r.unused.len()
    );
    assert_eq!(r.applied.len(), 311);
    assert!(
        r.unused.iter().all(|n| n.ends_with("num_batches_tracked")),
        "{:?}",
        r.unused
    );
    let (x, shape) = read(&dir.join("input.safetensors"), "x");
    let x = Tensor::<4>::from_data(TensorData::new(x, shape), &dev);
    let out = dir.join("output.safetensors");
    let (f_ref, f_shape) = read(&out, "features");
    let (l_ref, _) = read(&out, "logits");
    let f = net.forward_head(x.clone());
    assert_eq!(f.dims().to_vec(), f_shape);
    let f = f.into_data().try_to_vec::<f32>().unwrap();
    let l = net.forward(x).into_data().try_to_vec::<f32>().unwrap();
    let (df, dl) = (max_abs_diff(&f, &f_ref), max_abs_diff(&l, &l_ref));
    let scale = f_ref.iter().map(|v| v.abs()).fold(0.0, f32::max);
    println!("features max |diff| {df:.3e} (max |ref| {scale:.3}), logits max |diff| {dl:.3e}");
    assert!(
        df < 1e-3 * scale.max(1.0) && dl < 1e-3,
        "features {df}, logits {dl}"
    );
}
