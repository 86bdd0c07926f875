//! torchvision ↔ gazenav parameter names for [`EfficientNet`] and [`MobileNetV2`], and
//! `.safetensors` load/save under
//! torchvision's names, so ImageNet weights exported from
//! `torchvision.models.efficientnet_b0(weights="IMAGENET1K_V1").state_dict()` load directly
//! (see `bench/efficientnet_export.py` and `docs/models.md`).
//!
//! The map is module-level: a torchvision module prefix (`features.2.0.block.1.0`) becomes a
//! gazenav one (`stages.1.0.depthwise.conv`); the tensor names inside follow PyTorch ↔ Burn
//! conventions, handled by burn-store's adapters: BatchNorm `weight`/`bias` ↔ `gamma`/`beta`
//! (running statistics keep their names), Linear weights transposed (`[out, in]` ↔ `[in, out]`),
//! conv weights identical (`[out, in/groups, kh, kw]` in both). torchvision's
//! `num_batches_tracked` counters have no Burn counterpart and are ignored on load.

use crate::efficientnet::{EfficientNet, EfficientNetConfig};
use crate::mobilenet::{MobileNetV2, MobileNetV2Config};
use burn::module::Module;
use burn::store::{
    ApplyResult, BurnToPyTorchAdapter, KeyRemapper, ModuleSnapshot, PyTorchToBurnAdapter,
    SafetensorsStore,
};
use std::path::Path;

/// Errors of the torchvision weight I/O.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The safetensors file could not be read or written.
    #[error("safetensors: {0}")]
    Store(String),
    /// Some model tensors were not in the file, or had the wrong shape.
    #[error("weights do not fit the model: {0}")]
    Mismatch(String),
}

/// The module-level name map for a network built from `cfg`, as `(torchvision, gazenav)` prefix
/// pairs in network order. For B0:
///
/// | torchvision | gazenav |
/// |---|---|
/// | `features.0.0` / `features.0.1` | `stem.conv` / `stem.bn` |
/// | `features.1.0.block.0.{0,1}` (no expansion) | `stages.0.0.depthwise.{conv,bn}` |
/// | `features.1.0.block.1.fc{1,2}` | `stages.0.0.se.fc{1,2}` |
/// | `features.1.0.block.2.{0,1}` | `stages.0.0.project.{conv,bn}` |
/// | `features.S.B.block.0.{0,1}` (S ≥ 2) | `stages.{S−1}.B.expand.{conv,bn}` |
/// | `features.S.B.block.1.{0,1}` | `stages.{S−1}.B.depthwise.{conv,bn}` |
/// | `features.S.B.block.2.fc{1,2}` | `stages.{S−1}.B.se.fc{1,2}` |
/// | `features.S.B.block.3.{0,1}` | `stages.{S−1}.B.project.{conv,bn}` |
/// | `features.8.0` / `features.8.1` | `head.conv` / `head.bn` |
/// | `classifier.1` | `classifier` |
pub fn name_map(cfg: &EfficientNetConfig) -> Vec<(String, String)> {
    let mut map = vec![
        ("features.0.0".to_string(), "stem.conv".to_string()),
        ("features.0.1".to_string(), "stem.bn".to_string()),
    ];
    for (s, stage) in cfg.stages.iter().enumerate() {
        for b in 0..stage.repeats {
            let c_in = if b == 0 {
                stage.in_channels
            } else {
                stage.out_channels
            };
            let tv = format!("features.{}.{b}.block", s + 1);
            let gz = format!("stages.{s}.{b}");
            // torchvision only adds the expansion conv when expanded width ≠ input width, and
            // the Sequential indices of the later layers shift down by one without it.
            let mut i = 0;
            if c_in * stage.expand_ratio != c_in {
                map.push((format!("{tv}.0.0"), format!("{gz}.expand.conv")));
                map.push((format!("{tv}.0.1"), format!("{gz}.expand.bn")));
                i = 1;
            }
            map.push((format!("{tv}.{i}.0"), format!("{gz}.depthwise.conv")));
            map.push((format!("{tv}.{i}.1"), format!("{gz}.depthwise.bn")));
            map.push((format!("{tv}.{}.fc1", i + 1), format!("{gz}.se.fc1")));
            map.push((format!("{tv}.{}.fc2", i + 1), format!("{gz}.se.fc2")));
            map.push((format!("{tv}.{}.0", i + 2), format!("{gz}.project.conv")));
            map.push((format!("{tv}.{}.1", i + 2), format!("{gz}.project.bn")));
        }
    }
    let h = cfg.stages.len() + 1;
    map.push((format!("features.{h}.0"), "head.conv".to_string()));
    map.push((format!("features.{h}.1"), "head.bn".to_string()));
    if cfg.num_classes.is_some() {
        map.push(("classifier.1".to_string(), "classifier".to_string()));
    }
    map
}

/// Anchored prefix patterns `^from\.` → `to.`; anchoring plus the trailing dot keeps
/// `features.1.` from matching `features.10.`, and since no output starts with an input prefix
/// (torchvision names start `features`/`classifier.1`, gazenav ones `stem`/`stages`/`head`/
/// `classifier.` + a parameter name) KeyRemapper's sequential application cannot chain two rules.
fn remapper(pairs: impl Iterator<Item = (String, String)>) -> KeyRemapper {
    let patterns: Vec<(String, String)> = pairs
        .map(|(from, to)| (format!("^{}\\.", regex_escape(&from)), format!("{to}.")))
        .collect();
    KeyRemapper::from_patterns(patterns).expect("escaped literal prefixes are valid regexes")
}

fn regex_escape(s: &str) -> String {
    s.replace('.', "\\.")
}

/// Loads torchvision-named weights from a `.safetensors` file into `model` (built from `cfg`).
/// Every tensor of the model must be present with the right shape; extra tensors in the file
/// (`num_batches_tracked`, a classifier the model lacks) are reported in
/// [`ApplyResult::unused`].
pub fn load_torchvision(
    model: &mut EfficientNet,
    cfg: &EfficientNetConfig,
    path: &Path,
) -> Result<ApplyResult, WeightsError> {
    load_mapped(model, name_map(cfg), path)
}

/// [`load_torchvision`] for a [`MobileNetV2`] (torchvision's `mobilenet_v2` names,
/// [`mobilenet_name_map`]).
pub fn load_torchvision_mobilenet(
    model: &mut MobileNetV2,
    cfg: &MobileNetV2Config,
    path: &Path,
) -> Result<ApplyResult, WeightsError> {
    load_mapped(model, mobilenet_name_map(cfg), path)
}

/// [`save_torchvision`] for a [`MobileNetV2`].
pub fn save_torchvision_mobilenet(
    model: &MobileNetV2,
    cfg: &MobileNetV2Config,
    path: &Path,
) -> Result<(), WeightsError> {
    save_mapped(model, mobilenet_name_map(cfg), path)
}

/// The module-level name map of a [`MobileNetV2`] built from `cfg`, `(torchvision, gazenav)`:
///
/// | torchvision | gazenav |
/// |---|---|
/// | `features.0.{0,1}` | `stem.{conv,bn}` |
/// | `features.{i+1}.conv.0.{0,1}` (`t ≠ 1`) | `blocks.i.expand.{conv,bn}` |
/// | `features.{i+1}.conv.1.{0,1}` (`conv.0.*` when `t = 1`) | `blocks.i.depthwise.{conv,bn}` |
/// | `features.{i+1}.conv.2` / `conv.3` (`conv.1` / `conv.2` when `t = 1`) | `blocks.i.project.conv` / `.bn` |
/// | `features.{n+1}.{0,1}` | `head.{conv,bn}` |
/// | `classifier.1` | `classifier` |
pub fn mobilenet_name_map(cfg: &MobileNetV2Config) -> Vec<(String, String)> {
    let mut map = vec![
        ("features.0.0".to_string(), "stem.conv".to_string()),
        ("features.0.1".to_string(), "stem.bn".to_string()),
    ];
    let mut i = 0;
    for s in &cfg.settings {
        for _ in 0..s.repeats {
            let (tv, gz) = (format!("features.{}.conv", i + 1), format!("blocks.{i}"));
            // torchvision's Sequential indices shift down by one without the expansion.
            let mut j = 0;
            if s.expand_ratio != 1 {
                map.push((format!("{tv}.0.0"), format!("{gz}.expand.conv")));
                map.push((format!("{tv}.0.1"), format!("{gz}.expand.bn")));
                j = 1;
            }
            map.push((format!("{tv}.{j}.0"), format!("{gz}.depthwise.conv")));
            map.push((format!("{tv}.{j}.1"), format!("{gz}.depthwise.bn")));
            map.push((format!("{tv}.{}", j + 1), format!("{gz}.project.conv")));
            map.push((format!("{tv}.{}", j + 2), format!("{gz}.project.bn")));
            i += 1;
        }
    }
    map.push((format!("features.{}.0", i + 1), "head.conv".to_string()));
    map.push((format!("features.{}.1", i + 1), "head.bn".to_string()));
    if cfg.num_classes.is_some() {
        map.push(("classifier.1".to_string(), "classifier".to_string()));
    }
    map
}

fn load_mapped<M: Module>(
    model: &mut M,
    map: Vec<(String, String)>,
    path: &Path,
) -> Result<ApplyResult, WeightsError> {
    let mut store = SafetensorsStore::from_file(path)
        .with_from_adapter(PyTorchToBurnAdapter)
        .remap(remapper(map.into_iter()));
    let result = model
        .load_from(&mut store)
        .map_err(|e| WeightsError::Store(e.to_string()))?;
    if !result.errors.is_empty() || !result.missing.is_empty() {
        return Err(WeightsError::Mismatch(format!(
            "{} missing (e.g. {:?}), errors: {:?}",
            result.missing.len(),
            result.missing.first(),
            result.errors.iter().take(3).collect::<Vec<_>>()
        )));
    }
    Ok(result)
}

/// Writes `model`'s weights and BatchNorm statistics under torchvision's names (no
/// `num_batches_tracked`), loadable by `model.load_state_dict(..., strict=False)` in PyTorch and
/// by [`load_torchvision`].
pub fn save_torchvision(
    model: &EfficientNet,
    cfg: &EfficientNetConfig,
    path: &Path,
) -> Result<(), WeightsError> {
    save_mapped(model, name_map(cfg), path)
}

fn save_mapped<M: Module>(
    model: &M,
    map: Vec<(String, String)>,
    path: &Path,
) -> Result<(), WeightsError> {
    let mut store = SafetensorsStore::from_file(path)
        .with_to_adapter(BurnToPyTorchAdapter)
        .remap(remapper(map.into_iter().map(|(tv, gz)| (gz, tv))))
        .overwrite(true);
    model
        .save_into(&mut store)
        .map_err(|e| WeightsError::Store(e.to_string()))
}

/// `(name, shape)` of every tensor in a safetensors file, sorted by name.
pub fn safetensors_shapes(path: &Path) -> Result<Vec<(String, Vec<usize>)>, WeightsError> {
    let mut store = SafetensorsStore::from_file(path);
    use burn::store::ModuleStore;
    let all = store
        .get_all_tensors()
        .map_err(|e| WeightsError::Store(e.to_string()))?;
    Ok(all
        .iter()
        .map(|(k, t)| (k.clone(), t.shape.to_vec()))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::{Module, ModuleMapper, Param};
    use burn::tensor::{Device, Distribution, Tensor};

    /// Adds noise to every float tensor (BN γ/β and running stats included), so a swapped or
    /// dropped tensor cannot survive the round trip unnoticed.
    struct Perturb;
    impl ModuleMapper for Perturb {
        fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
            param.map(|t| {
                let n = t.random_like(Distribution::Uniform(0.1, 0.9));
                t + n
            })
        }
    }

    fn flat(m: &EfficientNet) -> Vec<Vec<u8>> {
        m.collect(None, None, false)
            .into_iter()
            .map(|t| t.to_bytes().unwrap().to_vec())
            .collect()
    }

    #[test]
    fn map_is_complete_for_b0() {
        let cfg = EfficientNetConfig::b0();
        let map = name_map(&cfg);
        // 1 stem + 16 blocks + head + classifier modules: 2 + (15·8 + 6) + 2 + 1.
        assert_eq!(map.len(), 2 + 15 * 8 + 6 + 2 + 1);
        assert_eq!(
            map[2],
            (
                "features.1.0.block.0.0".into(),
                "stages.0.0.depthwise.conv".into()
            )
        );
        assert!(map.contains(&(
            "features.2.0.block.0.0".into(),
            "stages.1.0.expand.conv".into()
        )));
        assert!(map.contains(&(
            "features.6.3.block.2.fc2".into(),
            "stages.5.3.se.fc2".into()
        )));
        assert!(map.contains(&("features.8.1".into(), "head.bn".into())));
    }

    /// Export a perturbed random small model under torchvision names, load it into a fresh one,
    /// and compare every tensor bit for bit.
    #[test]
    fn round_trip_small() {
        let dev = Device::flex();
        let cfg = EfficientNetConfig::small().with_num_classes(Some(5));
        let a = cfg.init(&dev).map(&mut Perturb);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("small.safetensors");
        save_torchvision(&a, &cfg, &path).unwrap();

        let names: Vec<String> = safetensors_shapes(&path)
            .unwrap()
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        assert!(
            names.contains(&"features.0.1.weight".to_string()),
            "{names:?}"
        );
        assert!(names.contains(&"features.2.0.block.1.0.weight".to_string()));
        assert!(names.contains(&"classifier.1.weight".to_string()));
        assert!(
            names
                .iter()
                .all(|n| n.starts_with("features.") || n.starts_with("classifier.1.")),
            "{names:?}"
        );

        let mut b = cfg.init(&dev);
        let r = load_torchvision(&mut b, &cfg, &path).unwrap();
        assert!(r.unused.is_empty(), "{:?}", r.unused);
        assert_eq!(flat(&a), flat(&b));
    }

    /// The B0 export has exactly torchvision's state-dict names and shapes (less the
    /// `num_batches_tracked` counters), listed in `tests/data/torchvision_efficientnet_b0.txt`
    /// by `bench/efficientnet_export.py --keys`.
    #[test]
    fn b0_export_matches_torchvision_names_and_shapes() {
        let dev = Device::flex();
        let cfg = EfficientNetConfig::b0();
        let m = cfg.init(&dev);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b0.safetensors");
        save_torchvision(&m, &cfg, &path).unwrap();
        let mut got: Vec<String> = safetensors_shapes(&path)
            .unwrap()
            .into_iter()
            .map(|(n, s)| {
                format!(
                    "{n} {}",
                    s.iter()
                        .map(std::string::ToString::to_string)
                        .collect::<Vec<_>>()
                        .join(",")
                )
            })
            .collect();
        got.sort();
        let mut want: Vec<String> = include_str!("../tests/data/torchvision_efficientnet_b0.txt")
            .lines()
            .filter(|l| !l.is_empty() && !l.contains("num_batches_tracked"))
            .map(String::from)
            .collect();
        want.sort();
        assert_eq!(got, want);
        let mut back = cfg.init(&dev);
        load_torchvision(&mut back, &cfg, &path).unwrap();
    }

    /// The MobileNetV2 export has exactly torchvision's `mobilenet_v2` state-dict names and
    /// shapes, listed in `tests/data/torchvision_mobilenet_v2.txt` by `bench/gnm_twin.py --keys`,
    /// and loads back.
    #[test]
    fn mobilenet_export_matches_torchvision_names_and_shapes() {
        let dev = Device::flex();
        let cfg = MobileNetV2Config::v2();
        let m = cfg.init(&dev).map(&mut Perturb);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mv2.safetensors");
        save_torchvision_mobilenet(&m, &cfg, &path).unwrap();
        let mut got: Vec<String> = safetensors_shapes(&path)
            .unwrap()
            .into_iter()
            .map(|(n, s)| {
                let d: Vec<String> = s.iter().map(std::string::ToString::to_string).collect();
                format!("{n} {}", d.join(","))
            })
            .collect();
        got.sort();
        let mut want: Vec<String> = include_str!("../tests/data/torchvision_mobilenet_v2.txt")
            .lines()
            .filter(|l| !l.is_empty() && !l.contains("num_batches_tracked"))
            .map(String::from)
            .collect();
        want.sort();
        assert_eq!(got, want);
        let mut back = cfg.init(&dev);
        let r = load_torchvision_mobilenet(&mut back, &cfg, &path).unwrap();
        assert!(r.unused.is_empty(), "{:?}", r.unused);
        let flat = |m: &MobileNetV2| -> Vec<Vec<u8>> {
            m.collect(None, None, false)
                .into_iter()
                .map(|t| t.to_bytes().unwrap().to_vec())
                .collect()
        };
        assert_eq!(flat(&m), flat(&back));
    }
}
