//! Baked accessibility maps: raw texels → a mipmapped, filterable GPU texture.
//!
//! Why R16Float: it is filterable and blendable in core WebGPU (R32Float
//! filtering needs a feature), and its 2⁻¹¹ relative step is far below what the
//! composite tolerates. Mips are box-filtered on the CPU; the baker's maps are
//! push-pull padded, so gutters never pull in garbage (spec §6.8). The chain
//! stops at `RuntimeOptions::map_mip_levels` (default 3): the baker leaves
//! 4-texel gutters between charts, and coarser levels blend neighbouring
//! charts, which shows at concave creases (measured on the staircase test:
//! p99 error against the live reference 0.063 with the full chain, 0.0024
//! with level 0 only).
//! Conventions follow the baker: linear accessibility (1 = open), texel (i, j)
//! centred at uv ((i + ½)/W, (j + ½)/H), v = 0 the top row (glTF).

use aobake_shaders::gpu::bind_group;

use crate::RuntimeError;

/// One baked map as raw texels.
#[derive(Clone, Copy, Debug)]
pub struct MapData<'a> {
    /// Accessibility per texel, row 0 = top (v = 0), `width · height` values.
    pub texels: &'a [f32],
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// The δ (world units) the map was baked with, when known. The baker's
    /// EXR does not record it, so the caller passes it; a mismatch with
    /// `RuntimeOptions::max_distance` is accepted with a warning.
    pub max_distance: Option<f32>,
}

/// The GPU texture of one map.
#[derive(Debug)]
pub(crate) struct GpuMap {
    pub bind_group: wgpu::BindGroup,
}

/// Nearest-even f32 → IEEE binary16 bits (finite inputs; NaN maps to a NaN).
pub fn f32_to_f16(x: f32) -> u16 {
    let b = x.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32;
    let man = b & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = m >> shift;
        let rem = m & ((1 << shift) - 1);
        let mid = 1 << (shift - 1);
        let round = (rem > mid || (rem == mid && half & 1 == 1)) as u32;
        return sign | (half + round) as u16;
    }
    let half = ((e as u32) << 10) | (man >> 13);
    let rem = man & 0x1fff;
    let round = (rem > 0x1000 || (rem == 0x1000 && half & 1 == 1)) as u32;
    sign | (half + round) as u16
}

/// The mip chain of a map (level 0 first, at most `max_levels` levels), each
/// level a 2×2 box filter of the previous (odd edges clamp).
pub fn mip_chain(
    texels: &[f32],
    width: u32,
    height: u32,
    max_levels: u32,
) -> Vec<(Vec<f32>, u32, u32)> {
    let mut levels = vec![(texels.to_vec(), width, height)];
    while let Some((prev, w, h)) = levels.last() {
        if (*w == 1 && *h == 1) || levels.len() as u32 >= max_levels.max(1) {
            break;
        }
        let (nw, nh) = ((*w / 2).max(1), (*h / 2).max(1));
        let at = |x: u32, y: u32| prev[(y.min(*h - 1) * *w + x.min(*w - 1)) as usize];
        let mut next = Vec::with_capacity((nw * nh) as usize);
        for y in 0..nh {
            for x in 0..nw {
                let (x0, y0) = (2 * x, 2 * y);
                next.push(
                    0.25 * (at(x0, y0) + at(x0 + 1, y0) + at(x0, y0 + 1) + at(x0 + 1, y0 + 1)),
                );
            }
        }
        levels.push((next, nw, nh));
    }
    levels
}

/// Uploads a map; the bind group matches the G-buffer pass's map layout.
pub(crate) fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    sampler: &wgpu::Sampler,
    map: &MapData,
    mip_levels: u32,
) -> Result<GpuMap, RuntimeError> {
    let n = map.width as usize * map.height as usize;
    if map.width == 0 || map.height == 0 || map.texels.len() != n {
        return Err(RuntimeError::MapSize {
            width: map.width,
            height: map.height,
            len: map.texels.len(),
        });
    }
    let levels = mip_chain(map.texels, map.width, map.height, mip_levels);
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("Runtime::map"),
        size: wgpu::Extent3d {
            width: map.width,
            height: map.height,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R16Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (level, (values, w, h)) in levels.iter().enumerate() {
        let halfs: Vec<u16> = values.iter().map(|&v| f32_to_f16(v)).collect();
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&halfs),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(2 * w),
                rows_per_image: Some(*h),
            },
            wgpu::Extent3d {
                width: *w,
                height: *h,
                depth_or_array_layers: 1,
            },
        );
    }
    let view = texture.create_view(&Default::default());
    let resources = [
        wgpu::BindingResource::TextureView(&view),
        wgpu::BindingResource::Sampler(sampler),
    ];
    let bind_group = bind_group(device, "Runtime::map_bind_group", layout, &resources);
    Ok(GpuMap { bind_group })
}

/// Loading the PNG / EXR files the baker writes (feature `loaders`).
#[cfg(feature = "loaders")]
pub mod load {
    use std::path::Path;

    use crate::RuntimeError;

    /// A map read from a file: texels (row 0 = top), width, height.
    #[derive(Clone, Debug)]
    pub struct LoadedMap {
        /// Accessibility per texel.
        pub texels: Vec<f32>,
        /// Width, texels.
        pub width: u32,
        /// Height, texels.
        pub height: u32,
    }

    impl LoadedMap {
        /// As [`crate::MapData`] with the δ the map was baked with.
        pub fn as_map_data(&self, max_distance: Option<f32>) -> crate::MapData<'_> {
            crate::MapData {
                texels: &self.texels,
                width: self.width,
                height: self.height,
                max_distance,
            }
        }
    }

    /// Reads a baker PNG (L8 or L16, linear) or EXR (channel "Y"), by extension.
    pub fn load_map(path: &Path) -> Result<LoadedMap, RuntimeError> {
        let fail = |reason: String| RuntimeError::Load {
            path: path.to_path_buf(),
            reason,
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        if ext == "exr" {
            use exr::prelude::*;
            let image = read_first_flat_layer_from_file(path).map_err(|e| fail(e.to_string()))?;
            let size = image.layer_data.size;
            let channel = image
                .layer_data
                .channel_data
                .list
                .iter()
                .find(|c| c.name.to_string() == "Y")
                .ok_or_else(|| fail("no channel \"Y\"".into()))?;
            let texels = channel.sample_data.values_as_f32().collect();
            Ok(LoadedMap {
                texels,
                width: size.width() as u32,
                height: size.height() as u32,
            })
        } else {
            let img = image::open(path).map_err(|e| fail(e.to_string()))?;
            let luma = img.to_luma16();
            let (width, height) = luma.dimensions();
            let texels = luma.pixels().map(|p| p.0[0] as f32 / 65535.0).collect();
            Ok(LoadedMap {
                texels,
                width,
                height,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f16_to_f32(h: u16) -> f32 {
        let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
        let e = ((h >> 10) & 0x1f) as i32;
        let m = (h & 0x3ff) as f32;
        sign * if e == 0 {
            m * 2f32.powi(-24)
        } else {
            (1.0 + m / 1024.0) * 2f32.powi(e - 15)
        }
    }

    #[test]
    fn half_conversion_round_trips_within_half_an_ulp() {
        for &x in &[
            0.0f32, 1.0, 0.5, 0.999, 0.1234567, 1e-5, 3e-8, 65504.0, -0.75,
        ] {
            let y = f16_to_f32(f32_to_f16(x));
            let ulp = if x.abs() < 6.1e-5 {
                2f32.powi(-24)
            } else {
                x.abs() * 2f32.powi(-10)
            };
            assert!((x - y).abs() <= 0.5 * ulp + 1e-12, "{x} -> {y}");
        }
        assert_eq!(f32_to_f16(1.0), 0x3c00);
        assert_eq!(f32_to_f16(f32::INFINITY), 0x7c00);
    }

    #[test]
    fn mips_average_and_end_at_one_texel() {
        let t: Vec<f32> = (0..16).map(|i| i as f32).collect();
        let m = mip_chain(&t, 4, 4, 16);
        assert_eq!(m.len(), 3);
        assert_eq!(m[1].0, vec![2.5, 4.5, 10.5, 12.5]);
        assert_eq!(m[2].0, vec![7.5]);
        assert_eq!(mip_chain(&[1.0; 6], 3, 2, 16).last().unwrap().1, 1);
        assert_eq!(mip_chain(&t, 4, 4, 2).len(), 2);
    }
}

#[cfg(all(test, feature = "loaders"))]
mod loader_tests {
    use super::load::load_map;

    #[test]
    fn reads_baker_style_exr_and_png() {
        let dir =
            std::env::temp_dir().join(format!("aobake-runtime-loaders-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (w, h) = (5usize, 3usize);
        let values: Vec<f32> = (0..w * h).map(|k| k as f32 / (w * h) as f32).collect();
        // EXR as the baker writes it: one channel "Y", ZIP16 (SMALL_LOSSLESS).
        use exr::prelude::*;
        let channels = SpecificChannels::build()
            .with_channel("Y")
            .with_pixel_fn(|p: Vec2<usize>| (values[p.y() * w + p.x()],));
        let layer = Layer::new(
            (w, h),
            LayerAttributes::default(),
            Encoding::SMALL_LOSSLESS,
            channels,
        );
        let exr_path = dir.join("map.exr");
        Image::from_layer(layer).write().to_file(&exr_path).unwrap();
        let m = load_map(&exr_path).unwrap();
        assert_eq!((m.width, m.height), (5, 3));
        assert_eq!(m.texels, values, "row 0 = top, exact f32");
        // L16 PNG.
        let png_path = dir.join("map.png");
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(w as u32, h as u32, |x, y| {
            image::Luma([(values[y as usize * w + x as usize] * 65535.0).round() as u16])
        });
        img.save(&png_path).unwrap();
        let m = load_map(&png_path).unwrap();
        for (a, b) in m.texels.iter().zip(&values) {
            assert!((a - b).abs() < 1e-4);
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
