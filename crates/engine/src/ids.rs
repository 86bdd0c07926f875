//! Parameter ids that depend on the model, not on the process.
//!
//! Burn gives every new parameter a random [`ParamId`] (from the operating system's RNG, in
//! `cubecl_environment::rand`); Burnpack files store it and optimiser state is keyed by it. Two
//! runs with the same seed therefore trained the same numbers but wrote different weight files,
//! and a resumed run's files differed from an uninterrupted one's in those ids alone.
//! [`canonical_param_ids`] replaces each id by [`path_id`] of the parameter's module path, so the
//! same model always carries the same ids. [`crate::fit`] applies it to a model whose optimiser
//! starts fresh; a model that continues another phase's optimiser state keeps the ids that state
//! is keyed by (they came from a file, so they are canonical too). BatchNorm's running
//! statistics are `RunningState` buffers whose id a mapper cannot change, so
//! [`crate::save_model`] also rewrites every tensor's id in the saved file to [`path_id`] of its
//! name: weight files are then byte-identical across runs, thread counts and resumes.

use burn::module::{Module, ModuleMapper, Param, ParamId};
use burn::tensor::{Bool, Int, Tensor};

/// The id of the parameter (or buffer) at module path `path` (`encoder.layers.0.attn.key.weight`,
/// the name Burnpack files give it): FNV-1a 64-bit of the path. Written out (a dozen lines)
/// rather than taken from a hashing crate because the ids must never change with a dependency's
/// version: they are in every saved file.
pub fn path_id(path: &str) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    path.bytes()
        .fold(OFFSET, |h, b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

struct Canonical {
    path: Vec<String>,
}

impl ModuleMapper for Canonical {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(&mut self, mut param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.id = ParamId::from(path_id(&self.path.join(".")));
        param
    }

    fn map_int<const D: usize>(
        &mut self,
        mut param: Param<Tensor<D, Int>>,
    ) -> Param<Tensor<D, Int>> {
        param.id = ParamId::from(path_id(&self.path.join(".")));
        param
    }

    fn map_bool<const D: usize>(
        &mut self,
        mut param: Param<Tensor<D, Bool>>,
    ) -> Param<Tensor<D, Bool>> {
        param.id = ParamId::from(path_id(&self.path.join(".")));
        param
    }
}

/// `m` with every parameter's id replaced by a hash of its module path (see the module
/// documentation). Values, devices and gradient flags are unchanged.
pub fn canonical_param_ids<M: Module>(m: M) -> M {
    m.map(&mut Canonical { path: vec![] })
}

/// The ids of `m`'s trainable parameters (those that require gradients: what optimiser state is
/// keyed by; BatchNorm's running statistics are left out) in visiting order.
pub fn param_ids<M: Module>(m: &M) -> Vec<u64> {
    struct Ids(Vec<u64>);
    impl burn::module::ModuleVisitor for Ids {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            if p.val().is_require_grad() {
                self.0.push(p.id.val());
            }
        }
    }
    let mut v = Ids(vec![]);
    m.visit(&mut v);
    v.0
}
