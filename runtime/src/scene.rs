//! The per-scene half of the [`crate::Runtime`] (rerun's `DrawData`): what
//! the engine added (meshes, maps, instances) as device buffers, and the
//! per-frame uniforms and G-buffer levels, rebuilt or rewritten as the scene
//! and the targets change. The pipelines they are drawn with are
//! [`crate::passes::Passes`], built once.

use std::collections::HashMap;

use aobake_shaders::gpu::bind_group;

use crate::gbuffer_pass::GBufferLevel;
use crate::gpu_types::{FrameUniform, InstanceUniform, INSTANCE_STRIDE};
use crate::layouts::Layouts;
use crate::maps::{self, GpuMap, MapData};
use crate::passes::Passes;
use crate::renderer::{Instance, MeshData};
use crate::volumes;
use crate::RuntimeError;

/// One uploaded mesh.
pub(crate) struct GpuMesh {
    pub triangles: u32,
    pub positions: Vec<[f32; 3]>,
    pub indices: Vec<u32>,
    pub position_buffer: wgpu::Buffer,
    pub bind_group: wgpu::BindGroup,
    pub volume_indices: wgpu::Buffer,
    /// Precomputed object-space prisms per uniform scale (f32 bits).
    pub volumes: HashMap<u32, wgpu::Buffer>,
}

/// The scene state of one [`crate::Runtime`].
pub(crate) struct Scene {
    /// The map of instances without one (accessibility 1).
    pub white_map: GpuMap,
    pub meshes: Vec<GpuMesh>,
    pub maps: Vec<GpuMap>,
    pub instances: Vec<Instance>,
    /// One [`InstanceUniform`] per instance, [`INSTANCE_STRIDE`] apart.
    pub instance_buffer: wgpu::Buffer,
    pub instance_bind_group: wgpu::BindGroup,
    /// The frame uniform of the full-resolution level.
    pub frame_full: wgpu::Buffer,
    /// The frame uniform of the reduced-resolution AOV level.
    pub frame_low: wgpu::Buffer,
    /// The G-buffer levels of the last frame: full, and low when the AOV runs
    /// at reduced resolution.
    pub levels: Option<(GBufferLevel, Option<GBufferLevel>)>,
}

/// A storage buffer of `bytes` (16 zero bytes when empty).
fn storage_buffer(device: &wgpu::Device, label: &'static str, bytes: &[u8]) -> wgpu::Buffer {
    // Storage bindings must not be empty.
    let zeros = [0u8; 16];
    aobake_shaders::gpu::buffer_init(
        device,
        &wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: if bytes.is_empty() { &zeros } else { bytes },
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        },
    )
}

/// The instance uniforms of `count` instances and their dynamic-offset bind group.
pub(crate) fn instance_buffer(
    device: &wgpu::Device,
    layouts: &Layouts,
    count: usize,
) -> (wgpu::Buffer, wgpu::BindGroup) {
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("Runtime::instances"),
        size: INSTANCE_STRIDE * count.max(1) as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let one = wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer: &buffer,
        offset: 0,
        size: wgpu::BufferSize::new(size_of::<InstanceUniform>() as u64),
    });
    let bind_group = bind_group(
        device,
        "Runtime::instance_bind_group",
        &layouts.instance,
        &[one],
    );
    (buffer, bind_group)
}

impl Scene {
    /// An empty scene for `passes`.
    pub(crate) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        passes: &Passes,
    ) -> Result<Self, RuntimeError> {
        let uniform = |label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size_of::<FrameUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let (instance_buffer, instance_bind_group) = instance_buffer(device, &passes.layouts, 1);
        let white_map = maps::upload(
            device,
            queue,
            &passes.layouts.map,
            &passes.sampler,
            &MapData {
                texels: &[1.0],
                width: 1,
                height: 1,
                max_distance: None,
            },
            1,
        )?;
        Ok(Scene {
            white_map,
            meshes: Vec::new(),
            maps: Vec::new(),
            instances: Vec::new(),
            instance_buffer,
            instance_bind_group,
            frame_full: uniform("Runtime::frame_full"),
            frame_low: uniform("Runtime::frame_low"),
            levels: None,
        })
    }

    /// Uploads a validated mesh (its volumes are built by the caller).
    pub(crate) fn upload_mesh(
        &mut self,
        device: &wgpu::Device,
        layouts: &Layouts,
        mesh: &MeshData,
    ) {
        let nv = mesh.positions.len();
        let pos4: Vec<[f32; 4]> = mesh
            .positions
            .iter()
            .map(|p| [p[0], p[1], p[2], 1.0])
            .collect();
        let nrm4: Vec<[f32; 4]> = if mesh.normals.is_empty() {
            vec![[0.0; 4]; nv]
        } else {
            mesh.normals
                .iter()
                .map(|n| [n[0], n[1], n[2], 1.0])
                .collect()
        };
        let uvs: Vec<[f32; 2]> = if mesh.uvs.is_empty() {
            vec![[0.0; 2]; nv]
        } else {
            mesh.uvs.to_vec()
        };
        let position_buffer = storage_buffer(
            device,
            "Runtime::mesh_positions",
            bytemuck::cast_slice(&pos4),
        );
        let index_buffer = storage_buffer(
            device,
            "Runtime::mesh_indices",
            bytemuck::cast_slice(mesh.indices),
        );
        let uv_buffer = storage_buffer(device, "Runtime::mesh_uvs", bytemuck::cast_slice(&uvs));
        let normal_buffer =
            storage_buffer(device, "Runtime::mesh_normals", bytemuck::cast_slice(&nrm4));
        let bind_group = bind_group(
            device,
            "Runtime::mesh_bind_group",
            &layouts.mesh,
            &[
                position_buffer.as_entire_binding(),
                index_buffer.as_entire_binding(),
                uv_buffer.as_entire_binding(),
                normal_buffer.as_entire_binding(),
            ],
        );
        let triangles = (mesh.indices.len() / 3) as u32;
        let volume_indices = aobake_shaders::gpu::buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("Runtime::volume_indices"),
                contents: bytemuck::cast_slice(&volumes::volume_indices(triangles.max(1) as usize)),
                usage: wgpu::BufferUsages::INDEX,
            },
        );
        self.meshes.push(GpuMesh {
            triangles,
            positions: mesh.positions.to_vec(),
            indices: mesh.indices.to_vec(),
            position_buffer,
            bind_group,
            volume_indices,
            volumes: HashMap::new(),
        });
    }
}
