//! Adapter and device selection.
//!
//! The baker needs `FLOAT32_BLENDABLE` (additive blending into R32Float, spec
//! §5.5). Adapter choice honours `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`
//! (wgpu's env helpers); otherwise the baker prefers a hardware adapter and
//! tests prefer the CPU one (lavapipe) for deterministic results.

/// Errors creating the GPU context or running a pass.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all.
    #[error("no gpu adapter found (install a vulkan driver; without a gpu: apt-get install mesa-vulkan-drivers), or use --backend cpu")]
    NoAdapter,
    /// The adapter lacks a feature the bake needs.
    #[error("gpu adapter {adapter:?} lacks {feature}; use --backend cpu")]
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
    /// The bake does not fit the device limits.
    #[error("{what} exceeds the gpu limit of {limit}; use --backend cpu or a smaller --size")]
    Limit {
        /// What is too big.
        what: String,
        /// The limit.
        limit: u64,
    },
}

/// Which kind of adapter to try first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterPreference {
    /// Discrete, then integrated, then anything else (the CLI default).
    HardwareFirst,
    /// The CPU adapter (lavapipe) first: deterministic tests.
    CpuFirst,
}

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
    /// Picks an adapter and creates a device with the features the bake needs.
    pub fn new(preference: AdapterPreference) -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async(preference))
    }

    async fn new_async(preference: AdapterPreference) -> Result<Self, GpuError> {
        let instance = wgpu::Instance::new({
            let mut d = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            d.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
            d
        });
        // Vulkan, Metal, DX12 by default: probing GL through EGL is slow and noisy on
        // headless machines; WGPU_BACKEND=gl still selects it.
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let mut adapters = instance.enumerate_adapters(backends).await;
        if let Ok(name) = std::env::var("WGPU_ADAPTER_NAME") {
            let name = name.to_lowercase();
            adapters.retain(|a| a.get_info().name.to_lowercase().contains(&name));
        }
        let rank = |t: wgpu::DeviceType| -> u8 {
            use wgpu::DeviceType::*;
            match (preference, t) {
                (AdapterPreference::CpuFirst, Cpu) => 0,
                (AdapterPreference::HardwareFirst, DiscreteGpu) => 0,
                (AdapterPreference::HardwareFirst, IntegratedGpu) => 1,
                (_, VirtualGpu) => 2,
                (AdapterPreference::CpuFirst, _) => 1,
                (AdapterPreference::HardwareFirst, Cpu) => 3,
                _ => 4,
            }
        };
        // Prefer adapters that can blend R32Float; among those, by rank.
        adapters.sort_by_key(|a| {
            let blend = a.features().contains(wgpu::Features::FLOAT32_BLENDABLE);
            (!blend, rank(a.get_info().device_type))
        });
        let adapter = adapters.into_iter().next().ok_or(GpuError::NoAdapter)?;
        let info = adapter.get_info();
        if !adapter
            .features()
            .contains(wgpu::Features::FLOAT32_BLENDABLE)
        {
            return Err(GpuError::MissingFeature {
                adapter: info.name,
                feature: "FLOAT32_BLENDABLE (additive blending into R32Float)",
            });
        }
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("aobake::device"),
                required_features: wgpu::Features::FLOAT32_BLENDABLE,
                required_limits: limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| GpuError::Device {
                adapter: info.name.clone(),
                reason: e.to_string(),
            })?;
        Ok(GpuContext {
            device,
            queue,
            adapter_info: info,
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
