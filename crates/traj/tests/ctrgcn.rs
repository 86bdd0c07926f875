//! CTR-GCN (the skeleton branch): parameter shapes and counts against the PyTorch twin
//! (`bench/ctrgcn_twin.py --params`), the COCO graph, and CTR-GC on hand-computed cases.

use std::collections::BTreeMap;

use burn::module::Param;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::tensor::{Device, Tensor, TensorData};
use gazenav_traj::skeleton::{
    coco_inward, coco_partitions, hop_distances, parameter_shapes, trainable_params, CtrGcn,
    CtrGcnConfig, Ctrgc, COCO_JOINTS,
};

fn dev() -> Device {
    Device::flex()
}

fn twin() -> serde_json::Value {
    serde_json::from_str(include_str!("data/ctrgcn_twin_params.json")).unwrap()
}

fn vec_of<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

/// The twin's (PyTorch) name of a Burn parameter path, for `dilations` temporal branches.
fn torch_name(path: &str, dilations: usize) -> String {
    let mut p = path.to_string();
    if let Some(rest) = p.strip_prefix("layers.") {
        let (k, rest) = rest.split_once('.').unwrap();
        p = format!("l{}.{rest}", k.parse::<usize>().unwrap() + 1);
    }
    let rules: Vec<(String, String)> = vec![
        (".gcn1.pa".into(), ".gcn1.PA".into()),
        (".down.conv.".into(), ".down.0.".into()),
        (".down.bn.".into(), ".down.1.".into()),
        (".temporal.".into(), ".3.".into()),
        (
            ".pool_branch.pool_bn.".into(),
            format!(".branches.{dilations}.4."),
        ),
        (
            ".pool_branch.conv.".into(),
            format!(".branches.{dilations}.0."),
        ),
        (
            ".pool_branch.bn.".into(),
            format!(".branches.{dilations}.1."),
        ),
        (
            ".point_branch.conv.".into(),
            format!(".branches.{}.0.", dilations + 1),
        ),
        (
            ".point_branch.bn.".into(),
            format!(".branches.{}.1.", dilations + 1),
        ),
    ];
    for (a, b) in rules {
        p = p.replace(&a, &b);
    }
    // Dilated branches: `branches.b.conv.` / `branches.b.bn.` are the Sequential's 0 and 1.
    let parts: Vec<&str> = p.split('.').collect();
    let mut out: Vec<String> = Vec::new();
    for (i, s) in parts.iter().enumerate() {
        let in_branch = i >= 2 && parts[i - 2] == "branches";
        out.push(match (*s, in_branch) {
            ("conv", true) => "0".into(),
            ("bn", true) => "1".into(),
            ("gamma", _) => "weight".into(),
            ("beta", _) => "bias".into(),
            (s, _) => s.into(),
        });
    }
    out.join(".")
}

fn check_against_twin(name: &str, cfg: &CtrGcnConfig) {
    let t = &twin()[name];
    let d = dev();
    let model: CtrGcn = cfg.init(&d);
    let mut burn_shapes = BTreeMap::new();
    let mut layers: BTreeMap<String, u64> = BTreeMap::new();
    for (path, mut shape) in parameter_shapes(&model) {
        let tn = torch_name(&path, cfg.dilations.len());
        if tn == "fc.weight" {
            shape.reverse(); // Burn's Linear weight is [in, out], PyTorch's [out, in].
        }
        let top = tn.split('.').next().unwrap().to_string();
        *layers.entry(top).or_default() += shape.iter().product::<usize>() as u64;
        assert!(
            burn_shapes.insert(tn.clone(), shape).is_none(),
            "{tn} twice"
        );
    }
    let torch_shapes: BTreeMap<String, Vec<usize>> =
        serde_json::from_value(t["shapes"].clone()).unwrap();
    assert_eq!(burn_shapes, torch_shapes, "{name}: per-parameter shapes");
    let torch_layers: BTreeMap<String, u64> = serde_json::from_value(t["layers"].clone()).unwrap();
    assert_eq!(layers, torch_layers, "{name}: per-layer counts");
    assert_eq!(
        trainable_params(&model) as u64,
        t["total"].as_u64().unwrap()
    );
    let x = Tensor::<4>::zeros([2, 3, 15, COCO_JOINTS], &d);
    let out: Vec<usize> = serde_json::from_value(t["output"].clone()).unwrap();
    assert_eq!(model.forward(x).dims().to_vec(), out);
}

/// Same parameters, shapes and per-layer counts as the twin for the paper network (1,436,394)
/// and the tiny one (4,148).
#[test]
fn parameter_shapes_and_counts_equal_the_pytorch_twin() {
    check_against_twin("tiny", &CtrGcnConfig::tiny());
    check_against_twin("paper", &CtrGcnConfig::paper());
    assert_eq!(twin()["paper"]["total"], 1_436_394);
}

#[test]
fn coco_graph_is_centred_on_the_nose_and_matches_the_twin() {
    let d = hop_distances(0);
    assert_eq!(d, [0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 4, 4, 5, 5, 6, 6]);
    let inward = coco_inward();
    // 16 bones between levels, plus the three same-level bones both ways.
    assert_eq!(inward.len(), 16 + 2 * 3);
    for (a, b) in [(1, 2), (5, 6), (11, 12)] {
        assert!(inward.contains(&(a, b)) && inward.contains(&(b, a)));
    }
    assert!(inward.contains(&(15, 13)) && !inward.contains(&(13, 15)));
    let a = coco_partitions();
    let v = COCO_JOINTS;
    let twin_graph: Vec<Vec<Vec<f32>>> = serde_json::from_value(twin()["graph"].clone()).unwrap();
    for k in 0..3 {
        for i in 0..v {
            for j in 0..v {
                assert!((a[(k * v + i) * v + j] - twin_graph[k][i][j]).abs() < 1e-6);
            }
        }
    }
    // Every column of the inward and outward subsets sums to 1 (normalize_digraph), except the
    // nose's inward column (nothing is nearer the centre) and the ankles'/wrists' outward ones.
    let col = |k: usize, j: usize| (0..v).map(|i| a[(k * v + i) * v + j]).sum::<f32>();
    for j in 0..v {
        let s_in = col(1, j);
        assert!(if j == 0 {
            s_in == 0.0
        } else {
            (s_in - 1.0).abs() < 1e-6
        });
        let s_out = col(2, j);
        let leaf = [9, 10, 15, 16].contains(&j);
        assert!(if leaf {
            s_out == 0.0
        } else {
            (s_out - 1.0).abs() < 1e-6
        });
    }
    // Left ankle (15) feeds only the left knee (13), with weight 1; the nose gathers both eyes'
    // halves (each eye links inward to the nose and to the other eye).
    assert_eq!(a[(v + 13) * v + 15], 1.0);
    assert_eq!(a[(v) * v + 1], 0.5);
}

fn conv1x1(w: &[f32], b: &[f32], c_in: usize, c_out: usize, d: &Device) -> Conv2d {
    let mut c = Conv2dConfig::new([c_in, c_out], [1, 1]).init(d);
    c.weight = Param::from_tensor(Tensor::from_data(
        TensorData::new(w.to_vec(), [c_out, c_in, 1, 1]),
        d,
    ));
    c.bias = Some(Param::from_tensor(Tensor::from_data(
        TensorData::new(b.to_vec(), [c_out]),
        d,
    )));
    c
}

/// With α = 0 (and ξ's weights zero) a CTR-GC is the plain graph convolution
/// `Z_{c,t,u} = Σ_v A_{u,v} T(X)_{c,t,v}`. Worked by hand: one input channel, x = [[1, 2, 3],
/// [4, 5, 6]] (T = 2, V = 3), T(X) = (x, 0.5 − x), A = [[0, 1, 0], [0.5, 0, 0.5], [0, 0, 2]]:
/// channel 0, t = 0: (2, 0.5·1 + 0.5·3, 2·3) = (2, 2, 6); t = 1: (5, 5, 12);
/// channel 1 (f = −0.5, −1.5, −2.5 and −3.5, −4.5, −5.5): (−1.5, −1.5, −5), (−4.5, −4.5, −11).
#[test]
fn ctrgc_without_refinement_is_graph_convolution() {
    let d = dev();
    let g = Ctrgc {
        conv1: conv1x1(&[0.7], &[0.1], 1, 1, &d),
        conv2: conv1x1(&[-0.3], &[0.2], 1, 1, &d),
        conv3: conv1x1(&[1.0, -1.0], &[0.0, 0.5], 1, 2, &d),
        conv4: conv1x1(&[0.0, 0.0], &[0.0, 0.0], 1, 2, &d),
    };
    let x = Tensor::<4>::from_data(
        TensorData::new(vec![1f32, 2.0, 3.0, 4.0, 5.0, 6.0], [1, 1, 2, 3]),
        &d,
    );
    let a = Tensor::<2>::from_data(
        TensorData::new(vec![0f32, 1.0, 0.0, 0.5, 0.0, 0.5, 0.0, 0.0, 2.0], [3, 3]),
        &d,
    );
    let alpha = Tensor::<1>::zeros([1], &d);
    let z = g.forward(x, a, alpha);
    assert_eq!(z.dims(), [1, 2, 2, 3]);
    let want = [
        2f32, 2.0, 6.0, 5.0, 5.0, 12.0, -1.5, -1.5, -5.0, -4.5, -4.5, -11.0,
    ];
    for (a, b) in vec_of(z).iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
}

/// The whole CTR-GC with refinement (α = 0.5) against the paper's equations written as explicit
/// sums in f64: `R = A + α ξ(tanh(φ(x̄)_u − ψ(x̄)_v))` ([`Ctrgc::topology`]) and
/// `Z = Σ_v R_{c,u,v} T(X)_{c,t,v}` ([`Ctrgc::forward`], which computes it split along `R`).
#[test]
fn ctrgc_refinement_matches_explicit_sums() {
    let d = dev();
    let (ci, r, co, t, v) = (2usize, 2usize, 3usize, 3usize, 4usize);
    let val = |k: usize, s: f32| ((k * 37 + 11) % 17) as f32 / 17.0 * s - s / 2.0;
    let w1: Vec<f32> = (0..r * ci).map(|k| val(k, 2.0)).collect();
    let b1: Vec<f32> = (0..r).map(|k| val(k + 5, 0.4)).collect();
    let w2: Vec<f32> = (0..r * ci).map(|k| val(k + 9, 2.0)).collect();
    let b2: Vec<f32> = (0..r).map(|k| val(k + 13, 0.4)).collect();
    let w3: Vec<f32> = (0..co * ci).map(|k| val(k + 3, 1.5)).collect();
    let b3: Vec<f32> = (0..co).map(|k| val(k + 7, 0.6)).collect();
    let w4: Vec<f32> = (0..co * r).map(|k| val(k + 2, 1.8)).collect();
    let b4: Vec<f32> = (0..co).map(|k| val(k + 1, 0.3)).collect();
    let x: Vec<f32> = (0..ci * t * v).map(|k| val(k * 3 + 1, 3.0)).collect();
    let a: Vec<f32> = (0..v * v).map(|k| val(k + 4, 1.0)).collect();
    let alpha = 0.5f64;
    let g = Ctrgc {
        conv1: conv1x1(&w1, &b1, ci, r, &d),
        conv2: conv1x1(&w2, &b2, ci, r, &d),
        conv3: conv1x1(&w3, &b3, ci, co, &d),
        conv4: conv1x1(&w4, &b4, r, co, &d),
    };
    let args = || {
        (
            Tensor::<4>::from_data(TensorData::new(x.clone(), [1, ci, t, v]), &d),
            Tensor::<2>::from_data(TensorData::new(a.clone(), [v, v]), &d),
            Tensor::<1>::from_data(TensorData::new(vec![alpha as f32], [1]), &d),
        )
    };
    let (xt, at, al) = args();
    let z = vec_of(g.forward(xt, at, al));
    let (xt, at, al) = args();
    let topo = vec_of(g.topology(xt, at, al));
    let f = |s: &[f32], i: usize| s[i] as f64;
    let xi = |c: usize, tt: usize, j: usize| f(&x, (c * t + tt) * v + j);
    let xbar = |c: usize, j: usize| (0..t).map(|tt| xi(c, tt, j)).sum::<f64>() / t as f64;
    let phi = |k: usize, j: usize| {
        f(&b1, k)
            + (0..ci)
                .map(|c| f(&w1, k * ci + c) * xbar(c, j))
                .sum::<f64>()
    };
    let psi = |k: usize, j: usize| {
        f(&b2, k)
            + (0..ci)
                .map(|c| f(&w2, k * ci + c) * xbar(c, j))
                .sum::<f64>()
    };
    for o in 0..co {
        for tt in 0..t {
            for u in 0..v {
                let mut want = 0.0;
                for j in 0..v {
                    let q = f(&b4, o)
                        + (0..r)
                            .map(|k| f(&w4, o * r + k) * (phi(k, u) - psi(k, j)).tanh())
                            .sum::<f64>();
                    let rr = f(&a, u * v + j) + alpha * q;
                    let got_r = topo[(o * v + u) * v + j] as f64;
                    assert!(
                        (got_r - rr).abs() < 1e-5,
                        "R[{o}, {u}, {j}]: {got_r} vs {rr}"
                    );
                    let feat = f(&b3, o)
                        + (0..ci)
                            .map(|c| f(&w3, o * ci + c) * xi(c, tt, j))
                            .sum::<f64>();
                    want += rr * feat;
                }
                let got = z[(o * t + tt) * v + u] as f64;
                assert!(
                    (got - want).abs() < 1e-5,
                    "o {o} t {tt} u {u}: {got} vs {want}"
                );
            }
        }
    }
}

/// A backward pass reaches every parameter except two kinds whose gradient is zero by algebra:
/// at initialisation φ, ψ and ξ (`conv1`, `conv2`, `conv4`), because the refinement enters as
/// `α·Q` with α = 0 — exactly 0 until α moves, as in the original — while α itself (∂/∂α = Q)
/// and PA get gradients; and the bias of every convolution that feeds a training-mode BatchNorm
/// (`….conv.bias`: the temporal branches, `down`, the residual), because BatchNorm subtracts the
/// batch mean of each channel, so a per-channel constant cannot change the loss. Those biases'
/// gradients are rounding residue (exactly 0 on one CPU, ~1e-9 on another, as CI showed), so
/// they are held to a bound against their own convolution's weight gradient, not to "nonzero".
#[test]
fn every_parameter_gets_a_gradient() {
    use burn::module::{Module, ModuleVisitor};
    let ad = dev().autodiff();
    ad.seed(3);
    let model = CtrGcnConfig::tiny().init(&ad);
    let x: Vec<f32> = (0..4 * 15 * 17 * 3)
        .map(|k| ((k * 7919 % 101) as f32 / 50.0) - 1.0)
        .collect();
    let x = Tensor::<4>::from_data(TensorData::new(x, [4, 15, 17, 3]), &ad).permute([0, 3, 1, 2]);
    let loss = model.forward(x).powi_scalar(2).mean();
    let grads = loss.backward();
    struct Check<'a> {
        grads: &'a burn::tensor::Gradients,
        path: Vec<String>,
        largest: Vec<(String, f32)>,
        seen: usize,
    }
    impl ModuleVisitor for Check<'_> {
        fn enter_module(&mut self, name: &str, _: &str) {
            self.path.push(name.into());
        }
        fn exit_module(&mut self, _: &str, _: &str) {
            self.path.pop();
        }
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            let last = self.path.last().map(String::as_str).unwrap_or("");
            if last == "running_mean" || last == "running_var" {
                return;
            }
            self.seen += 1;
            let largest = p
                .val()
                .grad(self.grads)
                .map(|g| vec_of(g).iter().fold(0.0f32, |m, v| m.max(v.abs())))
                .unwrap_or(0.0);
            self.largest.push((self.path.join("."), largest));
        }
    }
    let mut c = Check {
        grads: &grads,
        path: Vec::new(),
        largest: Vec::new(),
        seen: 0,
    };
    model.visit(&mut c);
    assert_eq!(c.seen, parameter_shapes(&model).len());
    let refinement = |p: &String| {
        p.contains(".convs.")
            && (p.contains(".conv1.") || p.contains(".conv2.") || p.contains(".conv4."))
    };
    let expected = parameter_shapes(&model)
        .into_iter()
        .map(|(p, _)| p)
        .filter(refinement)
        .collect::<Vec<_>>();
    // 2 units × 3 subsets × 3 convs × (weight, bias).
    assert_eq!(expected.len(), 2 * 3 * 3 * 2);
    let largest: std::collections::HashMap<&str, f32> =
        c.largest.iter().map(|(p, g)| (p.as_str(), *g)).collect();
    let mut missing = Vec::new();
    let mut bn_fed = 0;
    for (p, g) in &c.largest {
        assert!(g.is_finite(), "{p}: gradient not finite");
        if let Some(conv) = p.strip_suffix(".conv.bias") {
            // Zero by algebra; the residue must be far below the weight's own gradient.
            let w = largest[format!("{conv}.conv.weight").as_str()];
            assert!(w > 0.0, "{conv}.conv.weight has no gradient");
            assert!(*g <= 1e-4 * w, "{p}: |grad| {g:e} vs its weight's {w:e}");
            bn_fed += 1;
        } else if *g == 0.0 {
            missing.push(p.clone());
        }
    }
    // Per unit: 2 dilated branches × 2 convs, the pool and point branches, and `down` or the
    // residual where the unit changes channels or stride.
    assert!(bn_fed >= 2 * 6, "only {bn_fed} BatchNorm-fed biases");
    assert_eq!(missing, expected, "parameters without a gradient");
}

/// Loads the twin's tensors (by [`torch_name`]) into a Burn module.
struct LoadTwin<'a> {
    path: Vec<String>,
    tensors: &'a BTreeMap<String, Vec<f32>>,
    dilations: usize,
    loaded: usize,
}

impl burn::module::ModuleMapper for LoadTwin<'_> {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name.into());
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let name = torch_name(&self.path.join("."), self.dilations);
        let v = self
            .tensors
            .get(&name)
            .unwrap_or_else(|| panic!("{name} not in the twin"));
        self.loaded += 1;
        param.map(|t| {
            let shape = t.shape().to_vec();
            let mut data = v.clone();
            if name == "fc.weight" {
                // PyTorch [out, in] → Burn [in, out].
                let (i, o) = (shape[0], shape[1]);
                data = (0..i * o).map(|k| v[(k % o) * i + k / o]).collect();
            }
            assert_eq!(data.len(), shape.iter().product::<usize>(), "{name}");
            Tensor::from_data(TensorData::new(data, shape), &t.device())
        })
    }
}

/// The same weights give the same class scores in Burn as in the PyTorch twin
/// (`bench/ctrgcn_twin.py --reference`: tiny network, α = 0.7, random BatchNorm affine and
/// running statistics), with running statistics (inference) and with batch statistics (training).
#[test]
fn forward_equals_the_pytorch_twin_with_the_same_weights() {
    use burn::module::Module;
    let r: serde_json::Value =
        serde_json::from_str(include_str!("data/ctrgcn_twin_reference.json")).unwrap();
    let tensors: BTreeMap<String, Vec<f32>> = serde_json::from_value(r["tensors"].clone()).unwrap();
    let input: Vec<f32> = serde_json::from_value(r["input"].clone()).unwrap();
    let shape: [usize; 4] = serde_json::from_value(r["input_shape"].clone()).unwrap();
    let cfg = CtrGcnConfig::tiny();
    for (mode, device) in [("eval", dev()), ("train", dev().autodiff())] {
        let mut load = LoadTwin {
            path: Vec::new(),
            tensors: &tensors,
            dilations: cfg.dilations.len(),
            loaded: 0,
        };
        let model = cfg.init(&device).map(&mut load);
        assert_eq!(load.loaded, tensors.len(), "every twin tensor is used once");
        let x = Tensor::<4>::from_data(TensorData::new(input.clone(), shape), &device);
        let got = vec_of(model.forward(x));
        let want: Vec<f32> = serde_json::from_value(r[mode].clone()).unwrap();
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() <= 1e-4 * w.abs().max(1.0),
                "{mode}: {g} vs {w}\n{got:?}\n{want:?}"
            );
        }
    }
}
