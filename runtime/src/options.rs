//! Options, camera and render targets of the runtime (style: option structs
//! with `Default`, each field documented with unit and default).

use aobake_shaders::Falloff;
use glam::{Mat4, Vec3};

/// Resolution of the inter-object AOV pass relative to the output (thesis §3.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Resolution {
    /// AOV at output resolution (the default).
    #[default]
    Full,
    /// AOV at ½ × ½, joint-bilateral upsampled.
    Half,
    /// AOV at ¼ × ¼, joint-bilateral upsampled.
    Quarter,
}

impl Resolution {
    /// The divisor of width and height: 1, 2 or 4.
    pub fn divisor(self) -> u32 {
        match self {
            Resolution::Full => 1,
            Resolution::Half => 2,
            Resolution::Quarter => 4,
        }
    }
}

/// Where the volume geometry comes from (spec §4.8). Both give the same image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VolumeSource {
    /// Prisms built once on the CPU in object space (thesis §3.8; rigid meshes,
    /// uniform scale). Instances with non-uniform scale fall back to pulling.
    #[default]
    Precomputed,
    /// Prisms rebuilt in the vertex shader from the current triangle every
    /// frame (deforming meshes; `draw(0..24, 0..triangles)`).
    VertexPulling,
}

/// What [`crate::Runtime::render`] computes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mode {
    /// Baked self-occlusion + stencil-culled inter-object volumes (the product).
    #[default]
    Composite,
    /// Full live AOV: every triangle's volume over every pixel, baked maps
    /// ignored, no stencil culling. The reference the composite is tested against.
    LiveReference,
}

/// The preview lighting: `albedo · (ambient · accessibility + light · max(n·l, 0))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// Ambient radiance, linear RGB. Default 0.8.
    pub ambient: [f32; 3],
    /// Direction towards the light, world space (normalised on use). Default (0.3, 1, 0.5).
    pub light_direction: Vec3,
    /// Light radiance, linear RGB. Default 0.35.
    pub light_color: [f32; 3],
    /// Surface albedo, linear RGB. Default 0.9.
    pub albedo: [f32; 3],
    /// Colour of background pixels, linear RGB. Default (0.1, 0.1, 0.12).
    pub background: [f32; 3],
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            ambient: [0.8; 3],
            light_direction: Vec3::new(0.3, 1.0, 0.5),
            light_color: [0.35; 3],
            albedo: [0.9; 3],
            background: [0.1, 0.1, 0.12],
        }
    }
}

/// Runtime settings. Fields are public; start from `Default`.
#[derive(Clone, Debug, PartialEq)]
pub struct RuntimeOptions {
    /// Falloff distance δ, world units. Must equal the bake's `--max-distance`
    /// (a map recorded with another δ is accepted with a warning). Default 1.0.
    pub max_distance: f32,
    /// The live inter-object term: McGuire's g_P (the default, as the baker's
    /// default), or the hard cut at δ, to match maps baked with `--falloff
    /// hard`.
    pub falloff: Falloff,
    /// Size the epsilons and the occluder offset scale with, world units
    /// (`AoParams::for_scene(epsilon_size, δ)`, as the baker does per object).
    /// Default 1.0.
    pub epsilon_size: f32,
    /// AOV pass resolution. Default full.
    pub resolution: Resolution,
    /// Volume geometry source. Default precomputed.
    pub volume_source: VolumeSource,
    /// Composite or live reference. Default composite.
    pub mode: Mode,
    /// Show overdraw (volume fragments per pixel, 64 = white) instead of
    /// shading; the AO target receives the raw count. Default false.
    pub debug_overdraw: bool,
    /// Preview lighting.
    pub lighting: Lighting,
    /// Format of the lit composite target. Default `Rgba8Unorm` (linear values).
    pub color_format: wgpu::TextureFormat,
    /// Mip levels built for each baked map (level 0 included). The baker's
    /// charts are 4 texels apart, so levels beyond 3 mix neighbouring charts
    /// (wrong occlusion along creases); fewer levels alias more when a map is
    /// strongly minified. Default 3.
    pub map_mip_levels: u32,
    /// Record fragment-shader invocations of the volume passes (needs
    /// `PIPELINE_STATISTICS_QUERY`) and GPU time (needs `TIMESTAMP_QUERY`),
    /// read back with [`crate::Runtime::read_stats`]. Default false.
    pub collect_stats: bool,
}

impl Default for RuntimeOptions {
    fn default() -> Self {
        RuntimeOptions {
            max_distance: 1.0,
            falloff: Falloff::Linear,
            epsilon_size: 1.0,
            resolution: Resolution::Full,
            volume_source: VolumeSource::Precomputed,
            mode: Mode::Composite,
            debug_overdraw: false,
            lighting: Lighting::default(),
            color_format: wgpu::TextureFormat::Rgba8Unorm,
            map_mip_levels: 3,
            collect_stats: false,
        }
    }
}

/// A camera: view and projection (wgpu depth range 0..1, standard Z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// World → view.
    pub view: Mat4,
    /// View → clip. An infinite far plane ([`Camera::look_at`]) keeps volume
    /// back faces from being clipped; with a finite one the runtime relies on
    /// `unclipped_depth` (`DEPTH_CLIP_CONTROL`) when the device has it.
    pub proj: Mat4,
}

impl Camera {
    /// Right-handed look-at camera with an infinite far plane.
    /// `fov_y` in radians, `near` in world units.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, fov_y: f32, aspect: f32, near: f32) -> Self {
        Camera {
            view: Mat4::look_at_rh(eye, target, up),
            proj: Mat4::perspective_infinite_rh(fov_y, aspect, near),
        }
    }

    /// Camera position, world space.
    pub fn position(&self) -> Vec3 {
        self.view.inverse().w_axis.truncate()
    }

    /// Unit view direction, world space.
    pub fn forward(&self) -> Vec3 {
        -self.view.inverse().z_axis.truncate().normalize()
    }
}

/// The caller's render targets, both `width × height`.
#[derive(Clone, Copy, Debug)]
pub struct Targets<'a> {
    /// Accessibility (1 = open), format [`crate::AO_FORMAT`].
    pub ao: &'a wgpu::TextureView,
    /// Lit composite, format `RuntimeOptions::color_format`.
    pub color: &'a wgpu::TextureView,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}
