//! The [`Runtime`]: meshes, maps and instances in, one composited frame out.
//!
//! A runtime is its passes (`passes.rs`: pipelines and layouts, built once,
//! rerun's `Renderer`) and its scene (`scene.rs`: per-scene buffers, maps and
//! frame state, rerun's `DrawData`); this file is the public face over both.
//!
//! Per frame (thesis §3.1.1): G-buffer with stencil ids → inter-object volumes
//! (per stencil group of 255, spec §7.3) → composite. See the crate docs.

use aobake_shaders::gpu::bind_group;
use aobake_shaders::AoParams;
use glam::{Mat4, Vec3};

use crate::composite_pass::CompositePass;
use crate::gbuffer_pass::{GBufferDraw, GBufferLevel};
use crate::gpu_types::{size4, FrameUniform, InstanceUniform, INSTANCE_STRIDE};
use crate::maps::{self, MapData};
use crate::object_id::{self, StencilSlot};
use crate::options::{Camera, Mode, RuntimeOptions, Targets, VolumeSource};
use crate::passes::Passes;
use crate::scene::{self, Scene};
use crate::stats::{FrameStats, MAX_STAT_PASSES};
use crate::volume_pass::{VolumeDraw, VolumeGeometry};
use crate::volumes::{self, EXTENSION_CAP};
use crate::RuntimeError;

#[path = "frame.rs"]
mod frame;

/// One mesh as the engine has it. Front faces are counter-clockwise
/// (the baker's and glTF's convention: n_P = (p1 − p0) × (p2 − p0) points out).
#[derive(Clone, Copy, Debug)]
pub struct MeshData<'a> {
    /// Object-space positions.
    pub positions: &'a [[f32; 3]],
    /// Object-space shading normals per vertex, for the preview's directional
    /// light only (AO uses the geometric face normal, as the baker). May be empty.
    pub normals: &'a [[f32; 3]],
    /// Bake UVs per vertex (the baker's TEXCOORD set, v = 0 top). May be empty
    /// for meshes that never get a map.
    pub uvs: &'a [[f32; 2]],
    /// Triangle list.
    pub indices: &'a [u32],
}

/// A mesh added with [`Runtime::add_mesh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MeshHandle(usize);

/// A map added with [`Runtime::add_map`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MapHandle(usize);

/// An instance added with [`Runtime::add_instance`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct InstanceHandle(usize);

/// One placed object. Its stencil id is assigned by the runtime each frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    /// Which mesh.
    pub mesh: MeshHandle,
    /// Object → world. Precomputed volumes need a uniform scale; other
    /// instances are drawn with vertex pulling.
    pub transform: Mat4,
    /// Its baked self-occlusion map. `None`: a dynamic object, stencil id 0,
    /// all of its occlusion (self included) computed live.
    pub map: Option<MapHandle>,
}

/// The compositor. Build once per device; add meshes, maps and instances;
/// call [`Runtime::render`] every frame.
pub struct Runtime {
    options: RuntimeOptions,
    params: AoParams,
    /// Pipelines and layouts, built once (rerun's `Renderer`).
    passes: Passes,
    /// Meshes, maps, instances and per-frame buffers (rerun's `DrawData`).
    scene: Scene,
}

impl std::fmt::Debug for Runtime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runtime")
            .field("options", &self.options)
            .field("meshes", &self.scene.meshes.len())
            .field("maps", &self.scene.maps.len())
            .field("instances", &self.scene.instances.len())
            .finish()
    }
}

/// The device features the runtime uses when present (request them when
/// creating the device): `FLOAT32_BLENDABLE` (f32 accumulator, else R16Float),
/// `DEPTH_CLIP_CONTROL` (unclipped volume depth), `PIPELINE_STATISTICS_QUERY`
/// and `TIMESTAMP_QUERY` (statistics), `SHADER_EARLY_DEPTH_TEST` (forces the
/// stencil id test before the volume fragment shader; without it the driver
/// decides, and the culling saves blending but maybe not shading).
pub fn optional_features() -> wgpu::Features {
    wgpu::Features::FLOAT32_BLENDABLE
        | wgpu::Features::SHADER_EARLY_DEPTH_TEST
        | wgpu::Features::DEPTH_CLIP_CONTROL
        | wgpu::Features::PIPELINE_STATISTICS_QUERY
        | wgpu::Features::TIMESTAMP_QUERY
}

/// The uniform scale of `m`, or `None` when its axes differ by more than 1e-4.
pub fn uniform_scale(m: &Mat4) -> Option<f32> {
    let s = [m.x_axis, m.y_axis, m.z_axis].map(|a| a.truncate().length());
    let (lo, hi) = (s[0].min(s[1]).min(s[2]), s[0].max(s[1]).max(s[2]));
    (lo > 0.0 && hi / lo - 1.0 < 1e-4).then(|| (s[0] * s[1] * s[2]).cbrt())
}

impl Runtime {
    /// Builds the pipelines. The device may have any of [`optional_features`].
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        options: &RuntimeOptions,
    ) -> Result<Self, RuntimeError> {
        if !(options.max_distance.is_finite() && options.max_distance > 0.0) {
            return Err(RuntimeError::Config(format!(
                "max_distance must be a positive finite length, got {}",
                options.max_distance
            )));
        }
        let passes = Passes::new(device, options);
        let scene = Scene::new(device, queue, &passes)?;
        Ok(Runtime {
            params: AoParams::for_scene(options.epsilon_size, Some(options.max_distance)),
            options: options.clone(),
            passes,
            scene,
        })
    }

    /// The options this runtime was built with.
    pub fn options(&self) -> &RuntimeOptions {
        &self.options
    }

    /// Changes the options that need no new pipelines: mode, resolution,
    /// volume source, overdraw view, lighting, δ and epsilon size. (Changing
    /// δ or the epsilon size rebuilds precomputed volumes lazily.)
    pub fn set_options(&mut self, options: &RuntimeOptions) -> Result<(), RuntimeError> {
        if options.color_format != self.options.color_format
            || options.collect_stats != self.options.collect_stats
        {
            return Err(RuntimeError::Config(
                "color_format and collect_stats are fixed at Runtime::new".into(),
            ));
        }
        if options.max_distance != self.options.max_distance
            || options.epsilon_size != self.options.epsilon_size
        {
            for m in &mut self.scene.meshes {
                m.volumes.clear();
            }
        }
        self.params = AoParams::for_scene(options.epsilon_size, Some(options.max_distance));
        self.options = options.clone();
        Ok(())
    }

    /// Whether volume depth is unclipped (`DEPTH_CLIP_CONTROL`), so finite far
    /// planes are safe.
    pub fn unclipped_depth(&self) -> bool {
        self.passes.volume.unclipped_depth
    }

    /// Uploads a mesh. With [`VolumeSource::Precomputed`] its object-space
    /// volumes are built here (thesis §3.8) for unit scale, and lazily for
    /// other uniform scales.
    pub fn add_mesh(
        &mut self,
        device: &wgpu::Device,
        mesh: &MeshData,
    ) -> Result<MeshHandle, RuntimeError> {
        let nv = mesh.positions.len();
        if !mesh.indices.len().is_multiple_of(3) {
            return Err(RuntimeError::Mesh(format!(
                "index count {} is not a multiple of 3",
                mesh.indices.len()
            )));
        }
        if let Some(&bad) = mesh.indices.iter().find(|&&i| i as usize >= nv) {
            return Err(RuntimeError::Mesh(format!(
                "index {bad} out of range for {nv} vertices"
            )));
        }
        for (what, len) in [("normals", mesh.normals.len()), ("uvs", mesh.uvs.len())] {
            if len != 0 && len != nv {
                return Err(RuntimeError::Mesh(format!(
                    "{len} {what} for {nv} vertices"
                )));
            }
        }
        self.scene.upload_mesh(device, &self.passes.layouts, mesh);
        let handle = MeshHandle(self.scene.meshes.len() - 1);
        if self.options.volume_source == VolumeSource::Precomputed {
            self.ensure_volumes(device, handle.0, 1.0);
        }
        Ok(handle)
    }

    /// Replaces a mesh's positions (a deforming mesh). Vertex pulling follows
    /// at once; precomputed volumes are rebuilt on the CPU at the next frame.
    pub fn update_positions(
        &mut self,
        queue: &wgpu::Queue,
        mesh: MeshHandle,
        positions: &[[f32; 3]],
    ) -> Result<(), RuntimeError> {
        let m = &mut self.scene.meshes[mesh.0];
        if positions.len() != m.positions.len() {
            return Err(RuntimeError::Mesh(format!(
                "{} positions for a mesh of {} vertices",
                positions.len(),
                m.positions.len()
            )));
        }
        let pos4: Vec<[f32; 4]> = positions.iter().map(|p| [p[0], p[1], p[2], 1.0]).collect();
        queue.write_buffer(&m.position_buffer, 0, bytemuck::cast_slice(&pos4));
        m.positions = positions.to_vec();
        m.volumes.clear();
        Ok(())
    }

    fn ensure_volumes(&mut self, device: &wgpu::Device, mesh: usize, scale: f32) {
        let key = scale.to_bits();
        let (delta, offset) = (
            self.options.max_distance / scale,
            self.params.offset / scale,
        );
        let m = &mut self.scene.meshes[mesh];
        if m.volumes.contains_key(&key) {
            return;
        }
        let mut vertices = volumes::mesh_volumes(&m.positions, &m.indices, delta, offset);
        if vertices.is_empty() {
            vertices.push(volumes::VolumeVertex {
                position: [0.0; 3],
                triangle: 0,
            });
        }
        let buffer = aobake_shaders::gpu::buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("Runtime::precomputed_volumes"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            },
        );
        m.volumes.insert(key, buffer);
    }

    /// Uploads a baked accessibility map. Warns when the map's recorded δ
    /// differs from `max_distance` (self- and inter-object occlusion would
    /// then not match, spec pitfall 14).
    pub fn add_map(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        map: &MapData,
    ) -> Result<MapHandle, RuntimeError> {
        if let Some(d) = map.max_distance {
            let want = self.options.max_distance;
            if (d - want).abs() > 1e-4 * want.max(d) {
                log::warn!(
                    "map baked with max distance {d} but the runtime uses {want}: self- and inter-object occlusion will not match"
                );
            }
        }
        self.scene.maps.push(maps::upload(
            device,
            queue,
            &self.passes.layouts.map,
            &self.passes.sampler,
            map,
            self.options.map_mip_levels,
        )?);
        Ok(MapHandle(self.scene.maps.len() - 1))
    }

    /// Places an instance.
    pub fn add_instance(&mut self, instance: Instance) -> InstanceHandle {
        self.scene.instances.push(instance);
        InstanceHandle(self.scene.instances.len() - 1)
    }

    /// Moves an instance.
    pub fn set_transform(&mut self, instance: InstanceHandle, transform: Mat4) {
        self.scene.instances[instance.0].transform = transform;
    }

    /// The stencil slots of the instances this frame, and the group count.
    pub fn stencil_slots(&self) -> (Vec<StencilSlot>, usize) {
        let composite = self.options.mode == Mode::Composite;
        object_id::assign(
            self.scene
                .instances
                .iter()
                .map(|i| composite && i.map.is_some()),
        )
    }

    /// The full-resolution G-buffer position texture of the last frame
    /// (Rgba32Float: world xyz, w = view depth, 0 on background), for tests.
    pub fn gbuffer_position(&self) -> Option<&wgpu::Texture> {
        self.scene.levels.as_ref().map(|l| &l.0.position_texture)
    }

    /// The full-resolution G-buffer normal texture (Rgba16Float) of the last frame.
    pub fn gbuffer_normal(&self) -> Option<&wgpu::Texture> {
        self.scene.levels.as_ref().map(|l| &l.0.normal_texture)
    }

    /// Reads the statistics of the last submitted frame (needs `collect_stats`).
    pub fn read_stats(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<FrameStats, RuntimeError> {
        match &self.passes.stats {
            Some(s) => s.read(device, queue),
            None => Err(RuntimeError::Config("collect_stats is off".into())),
        }
    }

    fn frame_uniform(
        &self,
        camera: &Camera,
        viewport: [f32; 4],
        full: [f32; 4],
        low: [f32; 4],
    ) -> FrameUniform {
        let l = &self.options.lighting;
        let v4 = |v: [f32; 3]| [v[0], v[1], v[2], 0.0];
        FrameUniform {
            view_proj: (camera.proj * camera.view).to_cols_array(),
            camera_pos: camera.position().extend(1.0).to_array(),
            camera_forward: camera.forward().extend(0.0).to_array(),
            viewport,
            full_size: full,
            low_size: low,
            light_dir: l
                .light_direction
                .normalize_or(Vec3::Y)
                .extend(0.0)
                .to_array(),
            light_color: v4(l.light_color),
            ambient: v4(l.ambient),
            albedo: v4(l.albedo),
            background: v4(l.background),
            params: self.params,
            max_distance: self.options.max_distance,
            extension_cap: EXTENSION_CAP,
            low_scale: self.options.resolution.divisor(),
            flags: self.options.debug_overdraw as u32,
        }
    }
}
