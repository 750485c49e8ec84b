//! The compute device by name: the CPU (burn's flex backend, always built) or a GPU backend
//! built in with the `cuda` or `wgpu` cargo feature.

use burn::prelude::Device;
use thiserror::Error;

/// A device name this build does not have.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "unknown device `{name}`: this build has {} (the GPU backends are the cargo features \
     `cuda` and `wgpu`)",
    .available.join(", ")
)]
pub struct UnknownDevice {
    pub name: String,
    /// The names this build accepts ([`names`]).
    pub available: Vec<&'static str>,
}

/// The device names this build accepts.
pub fn names() -> Vec<&'static str> {
    let mut names = vec!["cpu"];
    if cfg!(feature = "cuda") {
        names.push("cuda");
    }
    if cfg!(feature = "wgpu") {
        names.push("wgpu");
    }
    names
}

/// The device called `name` (`cpu`, `cuda`, `wgpu`).
pub fn device(name: &str) -> Result<Device, UnknownDevice> {
    match name {
        "cpu" => Ok(Device::flex()),
        #[cfg(feature = "cuda")]
        "cuda" => Ok(Device::cuda(0)),
        #[cfg(feature = "wgpu")]
        "wgpu" => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        other => Err(UnknownDevice {
            name: other.to_string(),
            available: names(),
        }),
    }
}

/// A description of the backend behind `name`, with the CPU's matrix kernels.
pub fn describe(name: &str) -> String {
    match name {
        "cpu" => {
            let kernels = if cfg!(target_arch = "x86_64") {
                if std::arch::is_x86_feature_detected!("avx512f") {
                    "avx512f"
                } else if std::arch::is_x86_feature_detected!("fma") {
                    "avx2+fma"
                } else {
                    "scalar"
                }
            } else {
                "native"
            };
            format!("flex (CPU, {kernels} matrix kernels)")
        }
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_device_is_named_with_the_ones_built() {
        let e = device("tpu").unwrap_err();
        assert_eq!(e.name, "tpu");
        assert_eq!(
            e.to_string(),
            format!(
                "unknown device `tpu`: this build has {} (the GPU backends are the cargo \
                 features `cuda` and `wgpu`)",
                names().join(", ")
            )
        );
    }
}
