//! Adapter and device selection.
//!
//! The baker needs `FLOAT32_BLENDABLE` (additive blending into R32Float, spec
//! §5.5). Adapter choice is `aobake_shaders::gpu`'s, shared with the runtime:
//! it honours `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` (wgpu's env helpers);
//! otherwise the baker prefers a hardware adapter and tests prefer the CPU
//! one (lavapipe) for deterministic results.

/// Errors creating the GPU context or running a pass.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all.
    #[error("no gpu adapter found (install a vulkan driver; without a gpu: apt-get install mesa-vulkan-drivers), or bake on the cpu backend")]
    NoAdapter,
    /// The adapter lacks a feature the bake needs.
    #[error("gpu adapter {adapter:?} lacks {feature}; bake on the cpu backend")]
    MissingFeature {
        /// Adapter name.
        adapter: String,
        /// The feature.
        feature: &'static str,
    },
    /// Device creation failed.
    #[error("cannot create gpu device on {adapter:?}: {reason}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// The wgpu message.
        reason: String,
    },
    /// A pass failed on the device (validation, out of memory, lost device).
    #[error("gpu pass {pass} failed: {reason}")]
    Pass {
        /// The pass label.
        pass: &'static str,
        /// The wgpu message.
        reason: String,
    },
    /// A texture or buffer readback failed.
    #[error(transparent)]
    Readback(#[from] aobake_shaders::gpu::ReadbackError),
    /// The bake does not fit the device limits.
    #[error("{what} exceeds the gpu limit of {limit}; bake on the cpu backend or a smaller map")]
    Limit {
        /// What is too big.
        what: String,
        /// The limit.
        limit: u64,
    },
}

pub use aobake_shaders::gpu::AdapterPreference;

/// A device and queue with the adapter they came from.
#[derive(Debug)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What adapter it runs on.
    pub adapter_info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Picks an adapter and creates a device with the features the bake needs
    /// (`aobake_shaders::gpu::request_device`, the one device setup of the workspace).
    pub fn new(preference: AdapterPreference) -> Result<Self, GpuError> {
        use aobake_shaders::gpu::{request_headless_device, DeviceError, DeviceRequest};
        let mut request = DeviceRequest::new("aobake::device", preference);
        request.required_features = wgpu::Features::FLOAT32_BLENDABLE;
        let gpu = request_headless_device(&request).map_err(|e| match e {
            DeviceError::NoAdapter => GpuError::NoAdapter,
            DeviceError::MissingFeatures { adapter, .. } => GpuError::MissingFeature {
                adapter,
                feature: "FLOAT32_BLENDABLE (additive blending into R32Float)",
            },
            DeviceError::Device { adapter, reason } => GpuError::Device { adapter, reason },
        })?;
        Ok(GpuContext {
            device: gpu.device,
            queue: gpu.queue,
            adapter_info: gpu.adapter_info,
        })
    }

    /// "name (backend, device type)" for logs and reports.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.adapter_info.name, self.adapter_info.backend, self.adapter_info.device_type
        )
    }
}

/// Waits for the queue and turns a captured validation/OOM error into `GpuError::Pass`.
pub(crate) fn finish_scope(
    device: &wgpu::Device,
    scope: wgpu::ErrorScopeGuard,
    pass: &'static str,
) -> Result<(), GpuError> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Pass {
            pass,
            reason: e.to_string(),
        })?;
    match pollster::block_on(scope.pop()) {
        None => Ok(()),
        Some(e) => Err(GpuError::Pass {
            pass,
            reason: e.to_string(),
        }),
    }
}
