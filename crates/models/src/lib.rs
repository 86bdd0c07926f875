//! gazenav models stage: Burn modules and losses. Models take a [`burn::tensor::Device`] chosen
//! at run time ([`device::DeviceChoice`]), so a GPU backend is a build feature and a command-line
//! flag, never a change to model code.

pub mod device;

pub use device::DeviceChoice;
