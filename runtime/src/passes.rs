//! The device half of the [`crate::Runtime`] (rerun's `Renderer`): bind
//! group layouts, the three passes' pipelines, the map sampler and the
//! statistics queries, built once per device and options; nothing in it
//! depends on the scene.

use crate::composite_pass::CompositePass;
use crate::gbuffer_pass::GBufferPass;
use crate::layouts::Layouts;
use crate::options::RuntimeOptions;
use crate::stats::StatsQueries;
use crate::volume_pass::VolumePass;

/// Pipelines and layouts of one [`crate::Runtime`].
#[derive(Debug)]
pub(crate) struct Passes {
    pub layouts: Layouts,
    /// R32Float with `FLOAT32_BLENDABLE`, else R16Float.
    pub accum_format: wgpu::TextureFormat,
    pub gbuffer: GBufferPass,
    pub volume: VolumePass,
    pub composite: CompositePass,
    /// Samples the baked maps (trilinear, clamped).
    pub sampler: wgpu::Sampler,
    /// With `collect_stats`.
    pub stats: Option<StatsQueries>,
}

impl Passes {
    /// Builds the layouts and pipelines for `device` (any of
    /// [`crate::optional_features`]) and the fixed options.
    pub(crate) fn new(device: &wgpu::Device, options: &RuntimeOptions) -> Self {
        let layouts = Layouts::new(device);
        let accum_format = if device
            .features()
            .contains(wgpu::Features::FLOAT32_BLENDABLE)
        {
            wgpu::TextureFormat::R32Float
        } else {
            wgpu::TextureFormat::R16Float
        };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("Runtime::map_sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        Passes {
            gbuffer: GBufferPass::new(device, &layouts, accum_format),
            volume: VolumePass::new(device, &layouts, accum_format, options.falloff),
            composite: CompositePass::new(device, &layouts, options.color_format),
            stats: options.collect_stats.then(|| StatsQueries::new(device)),
            layouts,
            accum_format,
            sampler,
        }
    }
}
