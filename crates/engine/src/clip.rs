//! Gradient clipping by the **global** L2 norm, as PyTorch's `torch.nn.utils.clip_grad_norm_`
//! (the paper clips with max norm 1.0). Burn's `GradientClippingConfig::Norm` clips each
//! parameter tensor by its own norm, which changes the direction of the overall update; this
//! scales every gradient by the same factor instead.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

/// PyTorch's `clip_grad_norm_` guard against division by zero.
const EPS: f64 = 1e-6;

/// Scales all gradients of `module` in `grads` by `max_norm / (‖g‖ + 1e-6)` when the global norm
/// `‖g‖ = √(Σ_params Σ g²)` exceeds `max_norm`; leaves them unchanged otherwise (PyTorch
/// multiplies by the coefficient clamped to 1, the same thing). Returns the clipped gradients and
/// the norm before clipping (worth logging). Parameters without a gradient (frozen, or
/// BatchNorm running statistics) are skipped.
pub fn clip_grad_norm<M: Module>(
    module: &M,
    mut grads: GradientsParams,
    max_norm: f64,
) -> (GradientsParams, f64) {
    struct SumSq<'a> {
        grads: &'a GradientsParams,
        acc: Option<Tensor<1>>,
    }
    impl ModuleVisitor for SumSq<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.get::<D>(param.id) {
                // Accumulate on the device; one read-back at the end instead of one per tensor.
                let s = g.square().sum();
                self.acc = Some(match self.acc.take() {
                    Some(a) => a + s,
                    None => s,
                });
            }
        }
    }
    struct Scale<'a> {
        grads: &'a mut GradientsParams,
        coef: f64,
    }
    impl ModuleVisitor for Scale<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.remove::<D>(param.id) {
                self.grads.register(param.id, g.mul_scalar(self.coef));
            }
        }
    }

    let mut sum = SumSq {
        grads: &grads,
        acc: None,
    };
    module.visit(&mut sum);
    let norm = match sum.acc {
        Some(a) => (a.into_scalar::<f64>()).sqrt(),
        None => 0.0,
    };
    let coef = max_norm / (norm + EPS);
    if coef < 1.0 {
        module.visit(&mut Scale {
            grads: &mut grads,
            coef,
        });
    }
    (grads, norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    #[derive(Module, Debug)]
    struct Two {
        a: Param<Tensor<1>>,
        b: Param<Tensor<2>>,
    }

    /// Loss `3·a₀ + 4·b₀₀` gives gradients a = (3, 0), b = ((4)): global norm 5. With max norm 1
    /// both scale by 1/(5 + 1e-6): (0.6, 0) and 0.8 — per-tensor clipping would give (1, 0)
    /// and 1 instead.
    fn setup() -> (Two, GradientsParams) {
        let dev = Device::flex().autodiff();
        let m = Two {
            a: Param::from_tensor(Tensor::<1>::from_floats([1.0, 1.0], &dev)),
            b: Param::from_tensor(Tensor::<2>::from_floats([[1.0]], &dev)),
        };
        let ca = Tensor::<1>::from_floats([3.0, 0.0], &dev);
        let cb = Tensor::<2>::from_floats([[4.0]], &dev);
        let loss = (m.a.val() * ca).sum() + (m.b.val() * cb).sum();
        let grads = GradientsParams::from_grads(loss.backward(), &m);
        (m, grads)
    }

    fn vals<const D: usize>(g: &GradientsParams, id: burn::module::ParamId) -> Vec<f32> {
        g.get::<D>(id)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
    }

    #[test]
    fn clips_by_global_norm() {
        let (m, grads) = setup();
        let (g, norm) = clip_grad_norm(&m, grads, 1.0);
        assert!((norm - 5.0).abs() < 1e-6);
        let k = 1.0 / (5.0 + 1e-6);
        let a = vals::<1>(&g, m.a.id);
        let b = vals::<2>(&g, m.b.id);
        assert!((a[0] as f64 - 3.0 * k).abs() < 1e-6 && a[1] == 0.0, "{a:?}");
        assert!((b[0] as f64 - 4.0 * k).abs() < 1e-6, "{b:?}");
        // The clipped global norm is max_norm.
        let n = ((a[0] * a[0] + b[0] * b[0]) as f64).sqrt();
        assert!((n - 1.0).abs() < 1e-5);
    }

    #[test]
    fn leaves_small_gradients_alone() {
        let (m, grads) = setup();
        let (g, norm) = clip_grad_norm(&m, grads, 10.0);
        assert!((norm - 5.0).abs() < 1e-6);
        assert_eq!(vals::<1>(&g, m.a.id), vec![3.0, 0.0]);
        assert_eq!(vals::<2>(&g, m.b.id), vec![4.0]);
    }
}
