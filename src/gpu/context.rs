//! Adapter and device selection.
//!
//! The baker needs `FLOAT32_BLENDABLE` (additive blending into R32Float, spec
//! §5.5). Adapter choice is `aobake_shaders::gpu`'s, shared with the runtime:
//! it honours `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` (wgpu's env helpers);
//! otherwise the baker prefers a hardware adapter and tests prefer the CPU
//! one (lavapipe) for deterministic results.
//!
//! A device can be lost mid-bake (a driver reset after a watchdog timeout,
//! a GPU removed, `Device::destroy`): the context records the loss from
//! wgpu's callback, and errors outside an error scope are logged and
//! recorded instead of panicking (wgpu's default), so that the evaluate
//! stage can turn either into a [`GpuError`] and the bake can fail cleanly
//! or fall back to the CPU.

use std::sync::{Arc, Mutex};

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
    /// The device was lost, or an error escaped every pass's error scope.
    #[error("the gpu device {adapter:?} was lost or failed ({reason})")]
    Lost {
        /// Adapter name.
        adapter: String,
        /// What wgpu said.
        reason: String,
    },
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
    /// Why the device stopped working, once it has (set from wgpu's callbacks).
    failure: Arc<Mutex<Option<String>>>,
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
        let failure: Arc<Mutex<Option<String>>> = Arc::default();
        let record = |failure: &Arc<Mutex<Option<String>>>, what: String| {
            if let Ok(mut f) = failure.lock() {
                f.get_or_insert(what);
            }
        };
        let lost = failure.clone();
        gpu.device.set_device_lost_callback(move |reason, message| {
            record(&lost, format!("device lost ({reason:?}): {message}"));
        });
        let uncaptured = failure.clone();
        gpu.device
            .on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                log::error!("gpu error outside a pass: {e}");
                record(&uncaptured, e.to_string());
            }));
        Ok(GpuContext {
            device: gpu.device,
            queue: gpu.queue,
            adapter_info: gpu.adapter_info,
            failure,
        })
    }

    /// Records that the device failed (a pass's error), so that
    /// [`GpuContext::check`] reports it from now on.
    pub fn mark_failed(&self, reason: String) {
        if let Ok(mut f) = self.failure.lock() {
            f.get_or_insert(reason);
        }
    }

    /// `Err` once the device is lost or an error escaped the passes' scopes.
    pub fn check(&self) -> Result<(), GpuError> {
        match self.failure.lock().ok().and_then(|f| f.clone()) {
            None => Ok(()),
            Some(reason) => Err(GpuError::Lost {
                adapter: self.adapter_info.name.clone(),
                reason,
            }),
        }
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
