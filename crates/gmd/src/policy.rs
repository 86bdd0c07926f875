//! The steering policy: one PilotNet per command branch (the paper's Fig. 2: "The command
//! switches the input to the steering angle between the networks"), and its training task for
//! the project's engine.

use burn::module::Module;
use burn::tensor::{Device, Tensor};
use gazenav_engine::{Loss, Task};
use gazenav_models::gmd::{DropoutPass, Keep};
use gazenav_models::pilotnet::PilotNet;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::set::{Normalisation, TupleSet};
use crate::variant::Variant;

/// PilotNet's batch size in the paper.
pub const PAPER_BATCH: usize = 128;

/// One PilotNet per branch; branch `m` steers when the expert's mode is `m`.
#[derive(Module, Debug)]
pub struct BranchedPilot {
    /// The branch networks (index = mode).
    pub nets: Vec<PilotNet>,
}

impl BranchedPilot {
    /// `branches` PilotNets of `variant`'s shape, drawn one after the other from the device RNG.
    pub fn init(variant: &Variant, branches: usize, device: &Device) -> Self {
        let cfg = variant.net_config();
        BranchedPilot {
            nets: (0..branches.max(1)).map(|_| cfg.init(device)).collect(),
        }
    }

    /// The branch serving `mode` (modes beyond the last branch use the last).
    pub fn branch(&self, mode: u8) -> &PilotNet {
        &self.nets[(mode as usize).min(self.nets.len() - 1)]
    }
}

/// Groups tuple indices by branch, keeping order.
pub fn by_branch(set: &TupleSet, idx: &[usize], branches: usize) -> Vec<Vec<usize>> {
    let mut out = vec![vec![]; branches.max(1)];
    for &i in idx {
        let b = (set.meta[i].mode as usize).min(branches.max(1) - 1);
        out[b].push(i);
    }
    out
}

/// Steering predictions for tuples `idx`, in order, with the given dropout pass (test time:
/// [`DropoutPass::Expectation`]; MC dropout: [`DropoutPass::Sample`]). Runs in chunks of
/// `chunk` tuples.
#[allow(clippy::too_many_arguments)]
pub fn predict(
    model: &BranchedPilot,
    variant: &Variant,
    set: &TupleSet,
    idx: &[usize],
    norm: &Normalisation,
    pass: DropoutPass,
    chunk: usize,
    device: &Device,
) -> Vec<f32> {
    let mut out = vec![0f32; idx.len()];
    let pos: std::collections::HashMap<usize, usize> =
        idx.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    for (b, members) in by_branch(set, idx, model.nets.len()).iter().enumerate() {
        for c in members.chunks(chunk.max(1)) {
            let (x, keep) = variant.inputs(set, c, norm, device);
            let y = model.nets[b].forward_pass(x, &keep, pass).steering;
            for (&i, v) in c
                .iter()
                .zip(y.into_data().try_to_vec::<f32>().expect("f32"))
            {
                out[pos[&i]] = v;
            }
        }
    }
    out
}

/// One branch's part of a batch.
pub struct BranchBatch {
    /// Inputs `[b, C, 66, 200]`.
    pub x: Tensor<4>,
    /// Dropout.
    pub keep: Keep,
    /// Labels `[b, 1]`.
    pub y: Tensor<2>,
}

/// The policy's training loss on the steering error e = ŝ − s (per tuple, averaged over the
/// batch). The TNNLS paper names none; PilotNet trains by MSE, but Table II scores MAE, whose
/// optimal constant is the labels' median, not their mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PilotLoss {
    /// e² (PilotNet's; the study's default).
    #[default]
    Mse,
    /// |e|: the metric itself.
    L1,
    /// Huber's loss: e²/2 for |e| ≤ δ, δ(|e| − δ/2) beyond (as `torch.nn.HuberLoss`), δ in
    /// steering units.
    Huber {
        /// Where the quadratic part ends, steering units.
        delta: f64,
    },
}

impl PilotLoss {
    /// The name used in run labels and on the command line (`mse`, `l1`, `huber0.1`).
    pub fn name(&self) -> String {
        match self {
            PilotLoss::Mse => "mse".into(),
            PilotLoss::L1 => "l1".into(),
            PilotLoss::Huber { delta } => format!("huber{delta}"),
        }
    }

    /// The loss of each element of `e`, summed.
    pub fn sum(&self, e: Tensor<2>) -> Tensor<1> {
        match *self {
            PilotLoss::Mse => e.square().sum(),
            PilotLoss::L1 => e.abs().sum(),
            PilotLoss::Huber { delta } => {
                // With q = min(|e|, δ): q²/2 + δ(|e| − q) is e²/2 inside and δ(|e| − δ/2)
                // outside, one expression without masks.
                let a = e.abs();
                let q = a.clone().clamp_max(delta);
                q.clone().square().mul_scalar(0.5) + (a - q).mul_scalar(delta)
            }
            .sum(),
        }
    }
}

impl std::str::FromStr for PilotLoss {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "mse" => Ok(PilotLoss::Mse),
            "l1" => Ok(PilotLoss::L1),
            _ => match s.strip_prefix("huber").map(str::parse::<f64>) {
                Some(Ok(delta)) if delta > 0.0 => Ok(PilotLoss::Huber { delta }),
                _ => Err(format!(
                    "unknown loss {s:?} (mse, l1, huberD with D > 0, e.g. huber0.1)"
                )),
            },
        }
    }
}

/// Trains a [`BranchedPilot`] on the steering labels by [`PilotLoss`] (MSE by default:
/// PilotNet's loss; the TNNLS paper does not name one).
pub struct PilotTask<'a> {
    /// The tuples.
    pub set: &'a TupleSet,
    /// Training tuple indices.
    pub train: Vec<usize>,
    /// Validation tuple indices (MAE after each epoch; the dp and lr searches read it).
    pub val: Vec<usize>,
    /// The policy.
    pub variant: Variant,
    /// Input normalisation (training statistics).
    pub norm: Normalisation,
    /// Tuples per batch (the paper: 128).
    pub batch_size: usize,
    /// Branches of the model.
    pub branches: usize,
    /// Degrees per unit of steering, for the validation MAE.
    pub deg_per_unit: f64,
    /// The training loss.
    pub loss: PilotLoss,
}

impl Task for PilotTask<'_> {
    type Model = BranchedPilot;
    type Plan = Vec<usize>;
    type Batch = Vec<Option<BranchBatch>>;

    fn plan(&self, stream_seed: u64) -> Vec<Vec<usize>> {
        let mut idx = self.train.clone();
        idx.shuffle(&mut ChaCha8Rng::seed_from_u64(stream_seed));
        idx.chunks(self.batch_size.max(1))
            .map(<[usize]>::to_vec)
            .collect()
    }

    fn batch(&self, plan: &Vec<usize>, device: &Device) -> Self::Batch {
        by_branch(self.set, plan, self.branches)
            .into_iter()
            .map(|members| {
                if members.is_empty() {
                    return None;
                }
                let (x, keep) = self.variant.inputs(self.set, &members, &self.norm, device);
                let y: Vec<f32> = members.iter().map(|&i| self.set.meta[i].steering).collect();
                let y = Tensor::<1>::from_floats(y.as_slice(), device).reshape([members.len(), 1]);
                Some(BranchBatch { x, keep, y })
            })
            .collect()
    }

    fn loss(&self, model: &BranchedPilot, batch: &Self::Batch) -> Loss {
        // Σ over branches of the per-tuple losses, over the whole batch: the batch's mean loss.
        let n: usize = batch.iter().flatten().map(|b| b.y.dims()[0]).sum();
        let mut sse: Option<Tensor<1>> = None;
        for (net, part) in model.nets.iter().zip(batch) {
            let Some(part) = part else { continue };
            let e = self
                .loss
                .sum(net.forward(part.x.clone(), &part.keep) - part.y.clone());
            sse = Some(match sse {
                Some(s) => s + e,
                None => e,
            });
        }
        let total = sse.expect("a batch has tuples").div_scalar(n as f64);
        Loss {
            total,
            terms: vec![],
        }
    }

    fn validate(&self, model: &BranchedPilot) -> std::collections::BTreeMap<String, f64> {
        let mut m = std::collections::BTreeMap::new();
        if self.val.is_empty() {
            return m;
        }
        let inner = model.valid();
        let dev = inner.nets[0].fc4.weight.val().device();
        let pred = predict(
            &inner,
            &self.variant,
            self.set,
            &self.val,
            &self.norm,
            DropoutPass::Expectation,
            256,
            &dev,
        );
        m.insert(
            "mae_deg".into(),
            mae_deg(self.set, &self.val, &pred, self.deg_per_unit),
        );
        m
    }
}

/// Mean absolute steering error in degrees (predictions clamped to [−1, 1], as when acting).
pub fn mae_deg(set: &TupleSet, idx: &[usize], pred: &[f32], deg_per_unit: f64) -> f64 {
    let sum: f64 = idx
        .iter()
        .zip(pred)
        .map(|(&i, &p)| (p.clamp(-1.0, 1.0) - set.meta[i].steering).abs() as f64)
        .sum();
    sum / idx.len().max(1) as f64 * deg_per_unit
}
