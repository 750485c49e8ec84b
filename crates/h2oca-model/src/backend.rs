//! The compute device by name: the CPU (burn's flex backend, always built) or a GPU backend
//! built in with the `cuda` or `wgpu` cargo feature.

use burn::backend::flex::{FlexTensor, Layout};
use burn::backend::{DType, DispatchDevice};
use burn::prelude::Device;
use burn::tensor::{Bytes, Shape};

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
pub fn device(name: &str) -> Result<Device, String> {
    match name {
        "cpu" => Ok(Device::flex()),
        #[cfg(feature = "cuda")]
        "cuda" => Ok(Device::cuda(0)),
        #[cfg(feature = "wgpu")]
        "wgpu" => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        other => Err(format!(
            "unknown device `{other}`: this build has {} (the GPU backends are the cargo \
             features `cuda` and `wgpu`)",
            names().join(", ")
        )),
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

/// Whether `device` is the CPU backend (autodiff or not), where the kernels of this crate's
/// backend extensions run.
pub(crate) fn is_cpu(device: &Device) -> bool {
    matches!(
        device.as_dispatch().clone().inner(),
        DispatchDevice::Flex(_)
    )
}

/// A contiguous f32 tensor of the CPU backend holding `values`.
pub(crate) fn cpu_tensor(values: Vec<f32>, shape: Shape) -> FlexTensor {
    FlexTensor::new(
        Bytes::from_elems(values),
        Layout::contiguous(shape),
        DType::F32,
    )
}
