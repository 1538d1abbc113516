//! One bake of the [`OcclusionPass`], the per-bake half (rerun's `DrawData`):
//! its targets and uniforms, its plan cut into batches, the encoding of each
//! batch and of the resolve into the caller's encoder, and the readback.
//!
//! Occluders go to the GPU in chunks that fit one storage binding (and the
//! pass's chunk limit, for tests) and end on group boundaries; pairs are
//! sorted by group, so each chunk's pairs are one contiguous range, cut into
//! batches of about [`FRAGMENTS_PER_SUBMIT`] fragments. The caller decides
//! where to submit ([`OcclusionPass::run`] submits and waits per batch).

use aobake_shaders::gpu::{
    attachment_2d, bind_group, clear_or_load, color_attachment, texture_2d, TextureReadback,
    SAMPLED_TARGET,
};
use glam::Vec3;

use super::context::GpuError;
use aobake_shaders::Falloff;

use super::occlusion_pass::{OcclusionInputs, OcclusionPass, TexelSums};

/// Fragment invocations per batch (instances × texels × mask bits): 2^25.
/// On lavapipe (2 cores, with other work beside it) the slowest such batch
/// measured 15 s (dragon-23k, 512², hard cut; docs/robustness.md), about
/// 0.1 s on a GPU with 130 times two AVX2 cores' lanes × clock: well under
/// the 2 s desktop watchdogs allow.
const FRAGMENTS_PER_SUBMIT: u64 = 1 << 25;

/// Accumulators of the occlusion pass: the sum and the largest term.
pub(super) const ACCUM_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// The resolved (sum, max) pair per texel.
pub(super) const RESOLVED_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
/// Coverage mask of the occlusion pass: 1 on covered texels.
pub(super) const COVERAGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Stencil8;

/// keep in sync with TileGrid in bake_occlusion.wgsl
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TileGrid {
    tile: u32,
    tiles_per_row: u32,
    size: u32,
    pad: u32,
}

/// One batch of a bake: pairs `start..end` of the plan, drawn with the
/// occluders `c0..c1` bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OcclusionBatch {
    c0: usize,
    c1: usize,
    start: usize,
    end: usize,
    /// Occluders done once this batch has run (for progress).
    pub done: u64,
}

/// The device state of one bake: targets, uniforms, batches, readback buffer.
#[derive(Debug)]
pub struct OcclusionBake<'a> {
    inputs: &'a OcclusionInputs<'a>,
    batches: Vec<OcclusionBatch>,
    /// Batches encoded so far.
    encoded: usize,
    pos_view: wgpu::TextureView,
    nrm_view: wgpu::TextureView,
    accum_view: wgpu::TextureView,
    max_view: wgpu::TextureView,
    stencil_view: wgpu::TextureView,
    resolved: wgpu::Texture,
    params: wgpu::Buffer,
    grid: wgpu::Buffer,
    /// The occluder chunk bound last, by its first occluder, and its bind group.
    bound: Option<(usize, wgpu::BindGroup)>,
    readback: TextureReadback,
}

impl<'a> OcclusionBake<'a> {
    /// The bake's batches, in encoding order (at least one).
    pub fn batches(&self) -> &[OcclusionBatch] {
        &self.batches
    }

    /// After the resolve was submitted: waits and reads the per-texel sums back.
    pub fn read_back(&self, device: &wgpu::Device) -> Result<TexelSums, GpuError> {
        let packed: Vec<f32> = bytemuck::pod_collect_to_vec(&self.readback.read(device)?);
        Ok(TexelSums {
            sum: packed.iter().step_by(2).copied().collect(),
            max: packed.iter().skip(1).step_by(2).copied().collect(),
            useful_pairs: None,
            evaluated_pairs: None,
        })
    }

    /// Group 0 over the occluders `tris`.
    fn bind0(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        tris: &[[Vec3; 3]],
    ) -> wgpu::BindGroup {
        let mut data: Vec<[f32; 4]> = Vec::with_capacity(tris.len() * 3 + 3);
        for t in tris {
            for p in t {
                data.push([p.x, p.y, p.z, 0.0]);
            }
        }
        data.resize(data.len().max(3), [0.0; 4]);
        let tri_buf = aobake_shaders::gpu::buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("OcclusionPass::occluders"),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::STORAGE,
            },
        );
        bind_group(
            device,
            "OcclusionPass::bind0",
            layout,
            &[
                wgpu::BindingResource::TextureView(&self.pos_view),
                wgpu::BindingResource::TextureView(&self.nrm_view),
                tri_buf.as_entire_binding(),
                self.params.as_entire_binding(),
                self.grid.as_entire_binding(),
            ],
        )
    }
}

impl OcclusionPass {
    /// Creates one bake's targets, uniforms and batches; nothing is recorded yet.
    pub fn prepare<'a>(
        &self,
        device: &wgpu::Device,
        inputs: &'a OcclusionInputs<'a>,
    ) -> OcclusionBake<'a> {
        let (w, h) = (
            inputs.gbuffer.position.width(),
            inputs.gbuffer.position.height(),
        );
        let limit = device.limits().max_storage_buffer_binding_size;
        let chunk = ((limit / 48) as usize)
            .min(self.chunk_triangles.unwrap_or(usize::MAX))
            .max(1);
        let target = |label, format| texture_2d(device, label, (w, h), format, SAMPLED_TARGET);
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let accum = target("OcclusionPass::accum", ACCUM_FORMAT);
        let accum_max = target("OcclusionPass::accum_max", ACCUM_FORMAT);
        let resolved = target("OcclusionPass::resolved", RESOLVED_FORMAT);
        let stencil = attachment_2d(device, "OcclusionPass::coverage", (w, h), COVERAGE_FORMAT);
        let uniform = |label, bytes: &[u8]| {
            aobake_shaders::gpu::buffer_init(
                device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytes,
                    usage: wgpu::BufferUsages::UNIFORM,
                },
            )
        };
        let plan = inputs.plan;
        let grid = TileGrid {
            tile: plan.tile,
            tiles_per_row: plan.tiles_per_row,
            size: w,
            pad: 0,
        };
        OcclusionBake {
            inputs,
            batches: batches(inputs, chunk),
            encoded: 0,
            pos_view: view(&inputs.gbuffer.position),
            nrm_view: view(&inputs.gbuffer.normal),
            accum_view: view(&accum),
            max_view: view(&accum_max),
            stencil_view: view(&stencil),
            readback: TextureReadback::new(device, &resolved, 8),
            resolved,
            params: uniform("OcclusionPass::params", bytemuck::bytes_of(&inputs.params)),
            grid: uniform("OcclusionPass::grid", bytemuck::bytes_of(&grid)),
            bound: None,
        }
    }

    /// Records batch `k` of `bake` into `encoder` (the first batch also
    /// records the coverage prepass and clears the accumulators); batches are
    /// encoded in order. Returns the occluders done once it has run.
    pub fn encode_batch(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        bake: &mut OcclusionBake,
        k: usize,
    ) -> u64 {
        assert_eq!(k, bake.encoded, "occlusion batches are encoded in order");
        let b = bake.batches[k];
        if bake.bound.as_ref().map(|(c0, _)| *c0) != Some(b.c0) {
            let bind = bake.bind0(device, &self.group0, &bake.inputs.occluders[b.c0..b.c1]);
            bake.bound = Some((b.c0, bind));
        }
        let bind = &bake.bound.as_ref().expect("bound above").1;
        // This batch's pairs, with occluder indices relative to the chunk.
        let rebased: Vec<[u32; 3]> = bake.inputs.plan.pairs[b.start..b.end]
            .iter()
            .map(|p| [p[0] - b.c0 as u32, p[1], p[2]])
            .collect();
        let rebased = if rebased.is_empty() {
            vec![[0, 0, 0]]
        } else {
            rebased
        };
        let pair_buf = aobake_shaders::gpu::buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("OcclusionPass::pairs"),
                contents: bytemuck::cast_slice(&rebased),
                usage: wgpu::BufferUsages::VERTEX,
            },
        );
        let first = k == 0;
        encoder.push_debug_group("OcclusionPass");
        if first {
            let mut pass = begin(
                encoder,
                &[],
                true,
                Some(&bake.stencil_view),
                "OcclusionPass::coverage",
            );
            pass.set_pipeline(&self.coverage);
            pass.set_bind_group(0, bind, &[]);
            pass.set_stencil_reference(1);
            pass.draw(0..3, 0..1);
        }
        {
            let mut pass = begin(
                encoder,
                &[&bake.accum_view, &bake.max_view],
                first,
                Some(&bake.stencil_view),
                "OcclusionPass::pass",
            );
            if b.end > b.start {
                pass.set_pipeline(match bake.inputs.falloff {
                    Falloff::Linear => &self.occlusion,
                    Falloff::HardCut => &self.occlusion_hardcut,
                });
                pass.set_stencil_reference(1);
                pass.set_bind_group(0, bind, &[]);
                pass.set_vertex_buffer(0, pair_buf.slice(..));
                pass.draw(0..6, 0..(b.end - b.start) as u32);
            }
        }
        encoder.pop_debug_group();
        bake.encoded += 1;
        b.done
    }

    /// Records the resolve of the batches encoded so far (−1 marks uncovered
    /// texels) and the copy of its result into the bake's readback buffer.
    pub fn encode_resolve(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        bake: &mut OcclusionBake,
    ) {
        if bake.bound.is_none() {
            let bind = bake.bind0(device, &self.group0, &[]);
            bake.bound = Some((usize::MAX, bind));
        }
        let bind0 = &bake.bound.as_ref().expect("bound above").1;
        let bind1 = bind_group(
            device,
            "OcclusionPass::resolve_bind1",
            &self.group1,
            &[
                wgpu::BindingResource::TextureView(&bake.accum_view),
                wgpu::BindingResource::TextureView(&bake.max_view),
            ],
        );
        let resolved_view = bake.resolved.create_view(&Default::default());
        {
            let mut pass = begin(
                encoder,
                &[&resolved_view],
                true,
                None,
                "OcclusionPass::resolve",
            );
            pass.set_pipeline(&self.resolve);
            pass.set_bind_group(0, bind0, &[]);
            pass.set_bind_group(1, &bind1, &[]);
            pass.draw(0..3, 0..1);
        }
        bake.readback.encode(encoder, &bake.resolved);
    }
}

/// The plan's batches: per chunk of occluders (chunks without pairs are
/// skipped, but the last one is kept when no batch came before, so that the
/// coverage prepass always runs), batches of about [`FRAGMENTS_PER_SUBMIT`]
/// fragments: a triple's tile quad is drawn once per occluder of its mask.
fn batches(inputs: &OcclusionInputs, chunk: usize) -> Vec<OcclusionBatch> {
    let plan = inputs.plan;
    // Tile quads (of one occluder each) per submission.
    let per_submit = (FRAGMENTS_PER_SUBMIT / (plan.tile as u64 * plan.tile as u64)).max(1);
    let total = inputs.occluders.len() as u64;
    let bounds = chunk_bounds(&plan.groups, chunk);
    let chunks = bounds.len() - 1;
    let mut out = Vec::new();
    for c in 0..chunks {
        let (c0, c1) = (bounds[c] as usize, bounds[c + 1] as usize);
        let lo = plan.pairs.partition_point(|p| (p[0] as usize) < c0);
        let hi = plan.pairs.partition_point(|p| (p[0] as usize) < c1);
        if lo == hi && !(out.is_empty() && c + 1 == chunks) {
            continue;
        }
        let mut start = lo;
        loop {
            // Each triple draws its tile once per occluder in its mask.
            let mut end = start;
            let mut work = 0u64;
            while end < hi && (end == start || work < per_submit) {
                work += plan.pairs[end][2].count_ones() as u64;
                end += 1;
            }
            let done = if end == plan.pairs.len() {
                total
            } else {
                plan.pairs[end][0] as u64
            };
            out.push(OcclusionBatch {
                c0,
                c1,
                start,
                end,
                done,
            });
            start = end;
            if start >= hi {
                break;
            }
        }
    }
    out
}

/// Occluder ranges of at most `chunk` triangles that start and end on group
/// boundaries (a group is never split; one longer than `chunk` is a chunk of
/// its own), as ascending boundaries from 0 to the occluder count; at least one
/// chunk even without occluders.
fn chunk_bounds(groups: &[u32], chunk: usize) -> Vec<u32> {
    let end = *groups.last().unwrap_or(&0);
    let mut out = vec![0u32];
    for g in groups.windows(2) {
        let start = *out.last().unwrap();
        if g[0] > start && (g[1] - start) as usize > chunk {
            out.push(g[0]);
        }
    }
    if end > *out.last().unwrap() || out.len() == 1 {
        out.push(end);
    }
    out
}

/// A render pass over `views` (cleared to 0 when `clear`, else loaded) and,
/// when given, the coverage stencil (cleared to 0 when there are no colour
/// views, the coverage prepass; else loaded and kept read-only).
fn begin<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    views: &[&wgpu::TextureView],
    clear: bool,
    stencil: Option<&wgpu::TextureView>,
    label: &'static str,
) -> wgpu::RenderPass<'e> {
    let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = views
        .iter()
        .map(|view| color_attachment(view, clear_or_load(clear)))
        .collect();
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &attachments,
        depth_stencil_attachment: stencil.map(|view| wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: None,
            stencil_ops: Some(wgpu::Operations {
                load: if views.is_empty() {
                    wgpu::LoadOp::Clear(0)
                } else {
                    wgpu::LoadOp::Load
                },
                store: wgpu::StoreOp::Store,
            }),
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

#[cfg(test)]
mod tests {
    use super::chunk_bounds;

    #[test]
    fn chunks_end_on_group_boundaries() {
        assert_eq!(chunk_bounds(&[0], 10), vec![0, 0]);
        assert_eq!(chunk_bounds(&[0, 2, 4, 5], 10), vec![0, 5]);
        assert_eq!(chunk_bounds(&[0, 2, 4, 5], 3), vec![0, 2, 5]);
        assert_eq!(chunk_bounds(&[0, 2, 4, 5], 4), vec![0, 4, 5]);
        // A group longer than the limit is a chunk of its own.
        assert_eq!(chunk_bounds(&[0, 1, 9, 10], 3), vec![0, 1, 9, 10]);
    }
}
