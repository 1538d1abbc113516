//! [`Runtime::render`]: the per-frame encoding (thesis §3.1.1, spec §7).

use super::*;

impl Runtime {
    /// Records one frame into `encoder`: G-buffer (full, and low when the AOV
    /// runs at reduced resolution) → per stencil group: stencil re-fill (groups
    /// after the first) and the group's volumes → composite into `targets`.
    /// Submit the encoder afterwards; with `collect_stats`, then call
    /// [`Runtime::read_stats`].
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        camera: &Camera,
        targets: &Targets,
    ) -> Result<(), RuntimeError> {
        let (w, h) = (targets.width, targets.height);
        if w == 0 || h == 0 {
            return Err(RuntimeError::Config(format!("target size {w}x{h}")));
        }
        let div = self.options.resolution.divisor();
        let (lw, lh) = (w.div_ceil(div), h.div_ceil(div));
        let rebuild = match &self.scene.levels {
            Some((full, low)) => {
                full.width != w
                    || full.height != h
                    || low.as_ref().map(|l| (l.width, l.height)) != (div > 1).then_some((lw, lh))
            }
            None => true,
        };
        if rebuild {
            let full = GBufferLevel::new(device, w, h, self.passes.accum_format, true);
            let low = (div > 1)
                .then(|| GBufferLevel::new(device, lw, lh, self.passes.accum_format, false));
            self.scene.levels = Some((full, low));
        }

        // Uniforms.
        let (fs, ls) = (size4(w, h), size4(lw, lh));
        queue.write_buffer(
            &self.scene.frame_full,
            0,
            bytemuck::bytes_of(&self.frame_uniform(camera, fs, fs, ls)),
        );
        queue.write_buffer(
            &self.scene.frame_low,
            0,
            bytemuck::bytes_of(&self.frame_uniform(camera, ls, fs, ls)),
        );
        if self.scene.instance_buffer.size()
            < INSTANCE_STRIDE * self.scene.instances.len().max(1) as u64
        {
            let (b, g) = scene::instance_buffer(
                device,
                &self.passes.layouts,
                self.scene.instances.len().next_power_of_two(),
            );
            self.scene.instance_buffer = b;
            self.scene.instance_bind_group = g;
        }
        let composite_mode = self.options.mode == Mode::Composite;
        let (slots, groups) = self.stencil_slots();
        let mut scales = Vec::with_capacity(self.scene.instances.len());
        for (k, inst) in self.scene.instances.iter().enumerate() {
            let m = inst.transform;
            let sampled = composite_mode && inst.map.is_some() && !self.options.debug_overdraw;
            let u = InstanceUniform {
                model: m.to_cols_array(),
                normal_matrix: m.inverse().transpose().to_cols_array(),
                info: [
                    sampled as u32,
                    self.scene.meshes[inst.mesh.0].triangles,
                    slots[k].id.0 as u32,
                    0,
                ],
                scale: [uniform_scale(&m).unwrap_or(0.0), 0.0, 0.0, 0.0],
            };
            queue.write_buffer(
                &self.scene.instance_buffer,
                k as u64 * INSTANCE_STRIDE,
                bytemuck::bytes_of(&u),
            );
            scales.push(uniform_scale(&m));
        }
        let precomputed = self.options.volume_source == VolumeSource::Precomputed;
        if precomputed {
            for (k, inst) in self.scene.instances.clone().iter().enumerate() {
                if let Some(s) = scales[k] {
                    self.ensure_volumes(device, inst.mesh.0, s);
                }
            }
        }

        let (full, low) = self.scene.levels.as_ref().expect("levels built above");
        let frame_bg = |buffer: &wgpu::Buffer| {
            bind_group(
                device,
                "Runtime::frame_bind_group",
                &self.passes.layouts.frame,
                &[buffer.as_entire_binding()],
            )
        };
        let volume_bg = |buffer: &wgpu::Buffer, level: &GBufferLevel| {
            bind_group(
                device,
                "Runtime::volume_frame_bind_group",
                &self.passes.layouts.volume_frame,
                &[
                    buffer.as_entire_binding(),
                    wgpu::BindingResource::TextureView(&level.position),
                    wgpu::BindingResource::TextureView(&level.normal),
                ],
            )
        };
        let gbuffer_draw = |k: usize, stencil: u32| {
            let inst = &self.scene.instances[k];
            GBufferDraw {
                instance_offset: (k as u64 * INSTANCE_STRIDE) as u32,
                mesh: &self.scene.meshes[inst.mesh.0].bind_group,
                map: inst.map.map_or(&self.scene.white_map.bind_group, |m| {
                    &self.scene.maps[m.0].bind_group
                }),
                stencil,
                triangles: self.scene.meshes[inst.mesh.0].triangles,
            }
        };
        // The G-buffer writes group 0's ids; later groups are re-filled.
        let first: Vec<GBufferDraw> = (0..self.scene.instances.len())
            .map(|k| {
                let s = slots[k];
                gbuffer_draw(k, if s.group == 0 { s.id.0 as u32 } else { 0 })
            })
            .collect();
        let timestamps = self
            .passes
            .stats
            .as_ref()
            .and_then(|s| s.timestamps.as_ref());
        let frame_full = frame_bg(&self.scene.frame_full);
        self.passes.gbuffer.encode(
            encoder,
            full,
            true,
            &frame_full,
            &self.scene.instance_bind_group,
            &first,
            timestamps.map(|q| wgpu::RenderPassTimestampWrites {
                query_set: q,
                beginning_of_pass_write_index: Some(0),
                end_of_pass_write_index: None,
            }),
        );
        let (vol_level, vol_frame_buffer) = match low {
            Some(l) => (l, &self.scene.frame_low),
            None => (full, &self.scene.frame_full),
        };
        let frame_vol = frame_bg(vol_frame_buffer);
        if let Some(l) = low {
            self.passes.gbuffer.encode(
                encoder,
                l,
                false,
                &frame_vol,
                &self.scene.instance_bind_group,
                &first,
                None,
            );
        }
        let volume_frame = volume_bg(vol_frame_buffer, vol_level);
        let volume_draw = |k: usize, cull_id: Option<u32>| {
            let inst = &self.scene.instances[k];
            let mesh = &self.scene.meshes[inst.mesh.0];
            let geometry = match (precomputed, scales[k]) {
                (true, Some(s)) => VolumeGeometry::Precomputed {
                    vertices: &mesh.volumes[&s.to_bits()],
                    indices: &mesh.volume_indices,
                },
                _ => VolumeGeometry::Pulled,
            };
            VolumeDraw {
                instance_offset: (k as u64 * INSTANCE_STRIDE) as u32,
                mesh: &mesh.bind_group,
                geometry,
                cull_id,
                triangles: mesh.triangles,
            }
        };
        let stats = self.passes.stats.as_ref();
        let mut passes = 0u32;
        for g in 0..groups {
            if g > 0 {
                let refill: Vec<GBufferDraw> = (0..self.scene.instances.len())
                    .rev()
                    .map(|k| {
                        let s = slots[k];
                        gbuffer_draw(k, if s.group == g { s.id.0 as u32 } else { 0 })
                    })
                    .collect();
                self.passes.gbuffer.encode_refill(
                    encoder,
                    vol_level,
                    &frame_vol,
                    &self.scene.instance_bind_group,
                    &refill,
                );
            }
            let draws: Vec<VolumeDraw> = (0..self.scene.instances.len())
                .filter_map(|k| {
                    let s = slots[k];
                    if s.id.0 == 0 {
                        // Dynamic (or live reference): compare Always, drawn once.
                        (g == 0).then(|| volume_draw(k, None))
                    } else {
                        (s.group == g).then(|| volume_draw(k, Some(s.id.0 as u32)))
                    }
                })
                .collect();
            let statistics = stats
                .filter(|_| passes < MAX_STAT_PASSES)
                .map(|s| (s.statistics.as_ref(), &s.occlusion, passes));
            self.passes.volume.encode(
                encoder,
                vol_level,
                g == 0 && low.is_some(),
                self.options.debug_overdraw,
                &volume_frame,
                &self.scene.instance_bind_group,
                &draws,
                statistics,
            );
            passes += 1;
        }
        let low_or_full = low.as_ref().unwrap_or(full);
        let composite_bg = CompositePass::bind_group(
            device,
            &self.passes.layouts,
            &self.scene.frame_full,
            full,
            low_or_full,
        );
        self.passes.composite.encode(
            encoder,
            &composite_bg,
            targets.ao,
            targets.color,
            timestamps.map(|q| wgpu::RenderPassTimestampWrites {
                query_set: q,
                beginning_of_pass_write_index: None,
                end_of_pass_write_index: Some(1),
            }),
        );
        if let Some(s) = &mut self.passes.stats {
            s.used = passes.min(MAX_STAT_PASSES);
            s.resolve(encoder);
        }
        Ok(())
    }
}
