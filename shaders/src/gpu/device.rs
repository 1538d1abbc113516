//! Adapter and device selection, written once for the baker, its viewer, the
//! runtime's tests and examples.
//!
//! Adapter choice honours `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` (wgpu's env
//! helpers); among the adapters left, those with every required feature come
//! first, then the [`AdapterPreference`] order. The device gets the adapter's
//! own limits, the required features and whichever optional ones it has.

/// Why no device could be created.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// No adapter at all (after the `WGPU_ADAPTER_NAME` filter and, when
    /// given, the compatible-surface filter).
    #[error("no gpu adapter found")]
    NoAdapter,
    /// The best adapter lacks required features.
    #[error("gpu adapter {adapter:?} lacks {missing:?}")]
    MissingFeatures {
        /// Adapter name.
        adapter: String,
        /// The required features it lacks.
        missing: wgpu::Features,
    },
    /// `request_device` failed.
    #[error("cannot create gpu device on {adapter:?}: {reason}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// The wgpu message.
        reason: String,
    },
}

/// Which kind of adapter to try first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterPreference {
    /// Discrete, then integrated, then anything else (the baker's CLI default).
    HardwareFirst,
    /// The CPU adapter (lavapipe) first: deterministic tests.
    CpuFirst,
}

impl AdapterPreference {
    /// Rank of a device type under this preference (lower first).
    fn rank(self, t: wgpu::DeviceType) -> u8 {
        use wgpu::DeviceType::*;
        match (self, t) {
            (AdapterPreference::CpuFirst, Cpu) => 0,
            (AdapterPreference::HardwareFirst, DiscreteGpu) => 0,
            (AdapterPreference::HardwareFirst, IntegratedGpu) => 1,
            (_, VirtualGpu) => 2,
            (AdapterPreference::CpuFirst, _) => 1,
            (AdapterPreference::HardwareFirst, Cpu) => 3,
            _ => 4,
        }
    }
}

/// What device to create.
#[derive(Clone, Copy, Debug)]
pub struct DeviceRequest<'a> {
    /// The device's label.
    pub label: &'a str,
    /// Which adapter kind first.
    pub preference: AdapterPreference,
    /// Features the device must have ([`DeviceError::MissingFeatures`] otherwise).
    pub required_features: wgpu::Features,
    /// Features requested when the adapter has them.
    pub optional_features: wgpu::Features,
    /// Only adapters that can present to this surface (a window).
    pub compatible_surface: Option<&'a wgpu::Surface<'a>>,
}

impl<'a> DeviceRequest<'a> {
    /// A headless request: no required or optional features, no surface.
    pub fn new(label: &'a str, preference: AdapterPreference) -> Self {
        DeviceRequest {
            label,
            preference,
            required_features: wgpu::Features::empty(),
            optional_features: wgpu::Features::empty(),
            compatible_surface: None,
        }
    }

    /// Also requests `features` where the adapter has them.
    pub fn optional(self, features: wgpu::Features) -> Self {
        DeviceRequest {
            optional_features: features,
            ..self
        }
    }
}

/// A device and queue with the adapter they came from.
#[derive(Debug)]
pub struct GpuDevice {
    /// The adapter (a window needs it for the surface's capabilities).
    pub adapter: wgpu::Adapter,
    /// What adapter it is.
    pub adapter_info: wgpu::AdapterInfo,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

/// `WGPU_BACKEND`, or Vulkan, Metal and DX12: probing GL through EGL is slow
/// and noisy on headless machines; `WGPU_BACKEND=gl` still selects it.
pub fn backends_from_env() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY)
}

/// An instance without a display handle (offscreen work), on [`backends_from_env`].
pub fn headless_instance() -> wgpu::Instance {
    wgpu::Instance::new({
        let mut d = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        d.backends = backends_from_env();
        d
    })
}

/// [`request_device`] on a [`headless_instance`]: offscreen work, tests, tools.
pub fn request_headless_device(request: &DeviceRequest) -> Result<GpuDevice, DeviceError> {
    request_device(&headless_instance(), request)
}

/// [`request_device_async`], blocking.
pub fn request_device(
    instance: &wgpu::Instance,
    request: &DeviceRequest,
) -> Result<GpuDevice, DeviceError> {
    pollster::block_on(request_device_async(instance, request))
}

/// Picks an adapter of `instance` for `request` and creates its device.
pub async fn request_device_async(
    instance: &wgpu::Instance,
    request: &DeviceRequest<'_>,
) -> Result<GpuDevice, DeviceError> {
    let mut adapters = instance.enumerate_adapters(backends_from_env()).await;
    if let Ok(name) = std::env::var("WGPU_ADAPTER_NAME") {
        let name = name.to_lowercase();
        adapters.retain(|a| a.get_info().name.to_lowercase().contains(&name));
    }
    if let Some(surface) = request.compatible_surface {
        adapters.retain(|a| a.is_surface_supported(surface));
    }
    let required = request.required_features;
    adapters.sort_by_key(|a| {
        let has = a.features().contains(required);
        (!has, request.preference.rank(a.get_info().device_type))
    });
    let adapter = adapters.into_iter().next().ok_or(DeviceError::NoAdapter)?;
    let info = adapter.get_info();
    if !adapter.features().contains(required) {
        return Err(DeviceError::MissingFeatures {
            adapter: info.name,
            missing: required - adapter.features(),
        });
    }
    let (device, queue) = adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some(request.label),
            required_features: required | (adapter.features() & request.optional_features),
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        })
        .await
        .map_err(|e| DeviceError::Device {
            adapter: info.name.clone(),
            reason: e.to_string(),
        })?;
    Ok(GpuDevice {
        adapter,
        adapter_info: info,
        device,
        queue,
    })
}
