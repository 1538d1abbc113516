//! Per-frame statistics: fragment-shader invocations of the volume passes
//! (pipeline-statistics query) and GPU frame time (timestamps).
//!
//! Why: the thesis's claim for stencil culling is fewer AOV fragments; the
//! tests and the flythrough benchmark measure exactly that.

use crate::RuntimeError;

/// Most volume passes one frame records statistics for (one per stencil group).
pub(crate) const MAX_STAT_PASSES: u32 = 64;

/// What one frame measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Fragment-shader invocations of all volume passes, when the device has
    /// `PIPELINE_STATISTICS_QUERY`. Note: lavapipe (llvmpipe) counts every
    /// rasterised fragment here, before its depth and stencil tests, so on it
    /// this number does not show the stencil culling; see `volume_samples_passed`.
    pub volume_fragments: Option<u64>,
    /// Samples of all volume passes that passed the depth and stencil tests
    /// (occlusion queries, core WebGPU): the fragments that are shaded and
    /// blended when the tests run early (forced with `SHADER_EARLY_DEPTH_TEST`).
    pub volume_samples_passed: u64,
    /// GPU time from the start of the G-buffer pass to the end of the
    /// composite, milliseconds, when the device has `TIMESTAMP_QUERY`.
    pub gpu_time_ms: Option<f64>,
}

/// Query sets and buffers, created when `collect_stats` is on.
#[derive(Debug)]
pub(crate) struct StatsQueries {
    pub statistics: Option<wgpu::QuerySet>,
    pub timestamps: Option<wgpu::QuerySet>,
    pub occlusion: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Volume passes recorded in the last frame.
    pub used: u32,
}

const OCCLUSION_OFFSET: u64 = MAX_STAT_PASSES as u64 * 8;
const TIMESTAMP_OFFSET: u64 = 2 * MAX_STAT_PASSES as u64 * 8;

impl StatsQueries {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let f = device.features();
        let statistics = f
            .contains(wgpu::Features::PIPELINE_STATISTICS_QUERY)
            .then(|| {
                device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("StatsQueries::statistics"),
                    ty: wgpu::QueryType::PipelineStatistics(
                        wgpu::PipelineStatisticsTypes::FRAGMENT_SHADER_INVOCATIONS,
                    ),
                    count: MAX_STAT_PASSES,
                })
            });
        let timestamps = f.contains(wgpu::Features::TIMESTAMP_QUERY).then(|| {
            device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("StatsQueries::timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            })
        });
        let occlusion = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("StatsQueries::occlusion"),
            ty: wgpu::QueryType::Occlusion,
            count: MAX_STAT_PASSES,
        });
        let size = TIMESTAMP_OFFSET + 16;
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("StatsQueries::resolve"),
            size,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = aobake_shaders::gpu::staging_buffer(device, "StatsQueries::readback", size);
        StatsQueries {
            statistics,
            timestamps,
            occlusion,
            resolve,
            readback,
            used: 0,
        }
    }

    /// Resolves the queries of this frame into the readback buffer.
    pub(crate) fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if let (Some(set), true) = (&self.statistics, self.used > 0) {
            encoder.resolve_query_set(set, 0..self.used, &self.resolve, 0);
        }
        if self.used > 0 {
            encoder.resolve_query_set(
                &self.occlusion,
                0..self.used,
                &self.resolve,
                OCCLUSION_OFFSET,
            );
        }
        if let Some(set) = &self.timestamps {
            encoder.resolve_query_set(set, 0..2, &self.resolve, TIMESTAMP_OFFSET);
        }
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, TIMESTAMP_OFFSET + 16);
    }

    /// Maps the readback buffer (the frame must have been submitted).
    pub(crate) fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<FrameStats, RuntimeError> {
        let bytes = aobake_shaders::gpu::read_buffer(device, &self.readback).map_err(|e| {
            RuntimeError::Gpu {
                pass: "stats",
                reason: e.reason,
            }
        })?;
        let words: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        let stats = FrameStats {
            volume_fragments: self
                .statistics
                .as_ref()
                .map(|_| words[..self.used as usize].iter().sum()),
            volume_samples_passed: {
                let o = OCCLUSION_OFFSET as usize / 8;
                words[o..o + self.used as usize].iter().sum()
            },
            gpu_time_ms: self.timestamps.as_ref().map(|_| {
                let t = TIMESTAMP_OFFSET as usize / 8;
                words[t + 1].wrapping_sub(words[t]) as f64
                    * queue.get_timestamp_period() as f64
                    * 1e-6
            }),
        };
        Ok(stats)
    }
}
