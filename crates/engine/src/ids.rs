//! Parameter ids that depend on the model, not on the process.
//!
//! Burn gives every new parameter a random [`ParamId`] (from the operating system's RNG, in
//! `cubecl_environment::rand`); Burnpack files store it and optimiser state is keyed by it. Two
//! runs with the same seed therefore trained the same numbers but wrote different weight files,
//! and a resumed run's files differed from an uninterrupted one's in those ids alone.
//! [`canonical_param_ids`] replaces each id by a hash of the parameter's module path, so the
//! same model always carries the same ids and its files are byte-identical across runs, thread
//! counts and resumes. [`crate::fit`] applies it to a model whose optimiser starts fresh; a model
//! that continues another phase's optimiser state keeps the ids that state is keyed by.

use burn::module::{Module, ModuleMapper, Param, ParamId};
use burn::tensor::{Bool, Int, Tensor};

/// FNV-1a 64-bit of `parts` joined by `.`, with a kind byte so a float and an int parameter at
/// one path cannot collide. Written out (a dozen lines) rather than taken from a hashing crate
/// because the ids must never change with a dependency's version: they are in every saved file.
fn path_hash(kind: u8, parts: &[String]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h = OFFSET;
    let mut eat = |b: u8| {
        h ^= u64::from(b);
        h = h.wrapping_mul(PRIME);
    };
    eat(kind);
    for (i, p) in parts.iter().enumerate() {
        if i > 0 {
            eat(b'.');
        }
        p.bytes().for_each(&mut eat);
    }
    h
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
        param.id = ParamId::from(path_hash(b'f', &self.path));
        param
    }

    fn map_int<const D: usize>(
        &mut self,
        mut param: Param<Tensor<D, Int>>,
    ) -> Param<Tensor<D, Int>> {
        param.id = ParamId::from(path_hash(b'i', &self.path));
        param
    }

    fn map_bool<const D: usize>(
        &mut self,
        mut param: Param<Tensor<D, Bool>>,
    ) -> Param<Tensor<D, Bool>> {
        param.id = ParamId::from(path_hash(b'b', &self.path));
        param
    }
}

/// `m` with every parameter's id replaced by a hash of its module path (see the module
/// documentation). Values, devices and gradient flags are unchanged.
pub fn canonical_param_ids<M: Module>(m: M) -> M {
    m.map(&mut Canonical { path: vec![] })
}

/// The ids of `m`'s parameters in visiting order.
pub fn param_ids<M: Module>(m: &M) -> Vec<u64> {
    struct Ids(Vec<u64>);
    impl burn::module::ModuleVisitor for Ids {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            self.0.push(p.id.val());
        }
    }
    let mut v = Ids(vec![]);
    m.visit(&mut v);
    v.0
}
