//! The compute device, chosen at run time by name (`--device flex|cuda[:N]|wgpu`).

use burn::tensor::Device;

/// A device a command can run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceChoice {
    /// Burn's pure-Rust CPU backend (always built).
    Flex,
    /// An NVIDIA GPU by index (feature `cuda`).
    Cuda(usize),
    /// The default WebGPU adapter (feature `wgpu`).
    Wgpu,
}

/// Why a device could not be chosen or made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DeviceError {
    /// The name is none of `flex`, `cuda[:N]`, `wgpu`.
    #[error("unknown device {0:?} (flex, cuda[:N], wgpu)")]
    Unknown(String),
    /// The device exists but this build lacks the cargo feature of its backend.
    #[error("this gazenav was built without the `{0}` feature")]
    NotBuilt(&'static str),
}

impl std::str::FromStr for DeviceChoice {
    type Err = DeviceError;
    fn from_str(s: &str) -> Result<Self, DeviceError> {
        match s {
            "flex" | "cpu" => Ok(DeviceChoice::Flex),
            "wgpu" => Ok(DeviceChoice::Wgpu),
            "cuda" => Ok(DeviceChoice::Cuda(0)),
            _ => match s.strip_prefix("cuda:").and_then(|i| i.parse().ok()) {
                Some(i) => Ok(DeviceChoice::Cuda(i)),
                None => Err(DeviceError::Unknown(s.to_string())),
            },
        }
    }
}

impl DeviceChoice {
    /// The Burn device, or an error naming the cargo feature this build lacks.
    pub fn device(self) -> Result<Device, DeviceError> {
        match self {
            DeviceChoice::Flex => Ok(Device::flex()),
            #[cfg(feature = "cuda")]
            DeviceChoice::Cuda(i) => Ok(Device::cuda(i)),
            #[cfg(not(feature = "cuda"))]
            DeviceChoice::Cuda(_) => Err(DeviceError::NotBuilt("cuda")),
            #[cfg(feature = "wgpu")]
            DeviceChoice::Wgpu => Ok(Device::wgpu(Default::default())),
            #[cfg(not(feature = "wgpu"))]
            DeviceChoice::Wgpu => Err(DeviceError::NotBuilt("wgpu")),
        }
    }

    /// The same device with automatic differentiation, for training.
    pub fn training_device(self) -> Result<Device, DeviceError> {
        self.device().map(burn::tensor::Device::autodiff)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Tensor;

    #[test]
    fn parses_names() {
        assert_eq!("flex".parse::<DeviceChoice>(), Ok(DeviceChoice::Flex));
        assert_eq!("cuda:1".parse::<DeviceChoice>(), Ok(DeviceChoice::Cuda(1)));
        let e = "tpu".parse::<DeviceChoice>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown device \"tpu\" (flex, cuda[:N], wgpu)"
        );
    }

    #[cfg(not(feature = "cuda"))]
    #[test]
    fn a_missing_backend_names_its_feature() {
        let e = DeviceChoice::Cuda(0).device().unwrap_err();
        assert_eq!(e, DeviceError::NotBuilt("cuda"));
        assert!(e.to_string().contains("`cuda` feature"), "{e}");
    }

    /// d/dx Σ x² = 2x on the training device: the autodiff backend is wired in.
    #[test]
    fn flex_autodiff_gradient() {
        let dev = DeviceChoice::Flex.training_device().unwrap();
        let x = Tensor::<1>::from_floats([1.0, -2.0, 3.0], &dev).require_grad();
        let y = (x.clone() * x.clone()).sum();
        let grads = y.backward();
        let g = x
            .grad(&grads)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(g, vec![2.0, -4.0, 6.0]);
    }
}
