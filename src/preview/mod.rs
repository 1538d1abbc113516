//! `aobake preview`: renders a baked glTF offscreen with its occlusion maps
//! applied, to one PNG or a turntable contact sheet.
//!
//! Why offscreen first: artists check bakes in review tools and CI artefacts as
//! often as in a viewer, and an offscreen render works on lavapipe, so the
//! same code is tested in CI with golden images. This module holds the CPU
//! side (loading the baked glTF, cameras, the contact sheet, no wgpu types);
//! [`render`] is the GPU pass.

pub mod render;
#[cfg(feature = "viewer")]
pub mod window;

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

pub use render::{GpuScene, PreviewPass};

/// What the preview shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PreviewView {
    /// Accessibility as grey (white = open).
    #[default]
    Ao,
    /// Base colour × (ambient × accessibility + one directional light).
    Lit,
    /// The bake UV coordinates as colour, with a checker.
    Uv,
    /// Random colours per cell of a grid in bake UV space: chart seams and texel density.
    Charts,
    /// The lit view with the occlusion map ignored (to compare).
    LitNoAo,
    /// The bent-normal map (`--bent-normals`) as its colours (0.5 + 0.5·v);
    /// flat (0.5, 0.5, 1) where a primitive has none.
    Bent,
}

impl PreviewView {
    /// The mode number of `preview.wgsl`.
    pub fn mode(self) -> u32 {
        match self {
            PreviewView::Ao => 0,
            PreviewView::Lit => 1,
            PreviewView::Uv => 2,
            PreviewView::Charts => 3,
            PreviewView::LitNoAo => 4,
            PreviewView::Bent => 5,
        }
    }
}

/// Preview options.
#[derive(Clone, Debug)]
pub struct PreviewOptions {
    /// Width and height of one view, pixels. Default 800 × 600.
    pub size: (u32, u32),
    /// What to show. Default AO.
    pub view: PreviewView,
    /// Views around the model (turntable), laid out as a contact sheet. Default 1.
    pub turntable: u32,
}

impl Default for PreviewOptions {
    fn default() -> Self {
        PreviewOptions {
            size: (800, 600),
            view: PreviewView::Ao,
            turntable: 1,
        }
    }
}

/// Why a preview failed. Messages end with the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    /// The glTF could not be read.
    #[error("cannot load gltf ({reason}): {path}")]
    Load {
        /// What went wrong.
        reason: String,
        /// The file.
        path: PathBuf,
    },
    /// Nothing to draw.
    #[error("no triangles to preview in the default scene: {0}")]
    Empty(PathBuf),
    /// The GPU failed.
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    /// The image could not be written.
    #[error("cannot write the preview ({reason}): {path}")]
    Write {
        /// What went wrong.
        reason: String,
        /// The file.
        path: PathBuf,
    },
}

/// One vertex of the preview: world position, world normal, bake UV.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PreviewVertex {
    /// World position.
    pub position: [f32; 3],
    /// Unit world normal.
    pub normal: [f32; 3],
    /// UV of the occlusion texture's set (zero without one).
    pub uv: [f32; 2],
}

/// Accessibility map of a primitive: R channel, 8 bits, row 0 = top (uv v = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct AoImage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// One byte per texel.
    pub texels: Vec<u8>,
}

/// One drawable primitive.
#[derive(Clone, Debug)]
pub struct PreviewMesh {
    /// World-space vertices.
    pub vertices: Vec<PreviewVertex>,
    /// Triangle list.
    pub indices: Vec<u32>,
    /// Material base colour factor (linear RGBA).
    pub base_color: [f32; 4],
    /// The occlusion map, if the material has one.
    pub ao: Option<AoImage>,
    /// `occlusionTexture.strength` (1 when absent).
    pub strength: f32,
    /// The bent-normal map its material links (`extras.aobake`), RGBA8,
    /// when it uses the occlusion texture's UV set.
    pub bent: Option<RgbaImage>,
}

/// An RGBA8 image, row 0 = top.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbaImage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Four bytes per texel.
    pub texels: Vec<u8>,
}

/// A baked glTF ready to draw.
#[derive(Clone, Debug)]
pub struct PreviewScene {
    /// Primitives.
    pub meshes: Vec<PreviewMesh>,
    /// World bounds (min, max).
    pub bounds: (Vec3, Vec3),
}

/// Loads the default scene of a glTF/GLB with node transforms applied.
pub fn load(path: &Path) -> Result<PreviewScene, PreviewError> {
    let fail = |reason: String| PreviewError::Load {
        reason,
        path: path.to_path_buf(),
    };
    let (doc, buffers, images) = gltf::import(path).map_err(|e| fail(e.to_string()))?;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| fail("no scene".into()))?;
    let mut meshes = Vec::new();
    let mut stack: Vec<(gltf::Node, Mat4, u32)> =
        scene.nodes().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > 64 {
            return Err(fail("node hierarchy deeper than 64 (a cycle?)".into()));
        }
        let m = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                if let Some(pm) = primitive(&doc, &prim, &buffers, &images, m) {
                    meshes.push(pm);
                }
            }
        }
        stack.extend(node.children().map(|c| (c, m, depth + 1)));
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for v in meshes.iter().flat_map(|m| &m.vertices) {
        lo = lo.min(Vec3::from(v.position));
        hi = hi.max(Vec3::from(v.position));
    }
    if meshes.is_empty() || !(lo.is_finite() && hi.is_finite()) {
        return Err(PreviewError::Empty(path.to_path_buf()));
    }
    Ok(PreviewScene {
        meshes,
        bounds: (lo, hi),
    })
}

fn primitive(
    doc: &gltf::Document,
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    images: &[gltf::image::Data],
    m: Mat4,
) -> Option<PreviewMesh> {
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()?
        .map(|p| m.transform_point3(Vec3::from(p)))
        .collect();
    let n = positions.len();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    let indices: Vec<u32> = indices
        .chunks_exact(3)
        .filter(|t| t.iter().all(|&i| (i as usize) < n))
        .flatten()
        .copied()
        .collect();
    let normal_m = m.inverse().transpose();
    let mut normals: Vec<Vec3> = match reader.read_normals() {
        Some(ns) => ns
            .map(|v| {
                normal_m
                    .transform_vector3(Vec3::from(v))
                    .normalize_or_zero()
            })
            .collect(),
        None => vec![Vec3::ZERO; n],
    };
    if normals.len() != n || normals.iter().all(|v| *v == Vec3::ZERO) {
        // Missing normals: area-weighted vertex normals.
        normals = vec![Vec3::ZERO; n];
        for t in indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| positions[i as usize]);
            let f = (b - a).cross(c - a);
            for &i in t {
                normals[i as usize] += f;
            }
        }
        normals.iter_mut().for_each(|v| *v = v.normalize_or_zero());
    }
    let material = prim.material();
    let occ = material.occlusion_texture();
    let (uvs, ao, strength) = match &occ {
        Some(o) => {
            let uvs: Vec<[f32; 2]> = reader
                .read_tex_coords(o.tex_coord())
                .map(|t| t.into_f32().collect())
                .unwrap_or_default();
            let img = images
                .get(o.texture().source().index())
                .and_then(red_channel);
            (uvs, img, o.strength())
        }
        None => (Vec::new(), None, 1.0),
    };
    let ao = if uvs.len() == n { ao } else { None };
    let bent = bent_image(doc, &material, images).and_then(|(img, set)| {
        (ao.is_some() && occ.as_ref().is_some_and(|o| o.tex_coord() == set)).then_some(img)
    });
    let vertices = (0..n)
        .map(|i| PreviewVertex {
            position: positions[i].to_array(),
            normal: normals[i].to_array(),
            uv: if ao.is_some() { uvs[i] } else { [0.0; 2] },
        })
        .collect();
    Some(PreviewMesh {
        vertices,
        indices,
        base_color: material.pbr_metallic_roughness().base_color_factor(),
        ao,
        strength,
        bent,
    })
}

/// The bent-normal map a material links from its extras, with its UV set.
fn bent_image(
    doc: &gltf::Document,
    material: &gltf::Material,
    images: &[gltf::image::Data],
) -> Option<(RgbaImage, u32)> {
    let extras: serde_json::Value = serde_json::from_str(material.extras().as_ref()?.get()).ok()?;
    let (texture, set) = crate::io::glb_out::bent_texture(Some(&extras))?;
    let doc_texture = doc.textures().nth(texture)?;
    let img = images.get(doc_texture.source().index())?;
    let stride = match img.format {
        gltf::image::Format::R8G8B8 => 3,
        gltf::image::Format::R8G8B8A8 => 4,
        _ => return None,
    };
    let texels: Vec<u8> = img
        .pixels
        .chunks_exact(stride)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    (texels.len() == (img.width * img.height * 4) as usize).then_some((
        RgbaImage {
            width: img.width,
            height: img.height,
            texels,
        },
        set,
    ))
}

/// The R channel of a decoded glTF image as 8 bits.
fn red_channel(img: &gltf::image::Data) -> Option<AoImage> {
    use gltf::image::Format;
    let (stride, wide) = match img.format {
        Format::R8 => (1, false),
        Format::R8G8 => (2, false),
        Format::R8G8B8 => (3, false),
        Format::R8G8B8A8 => (4, false),
        Format::R16 => (2, true),
        Format::R16G16 => (4, true),
        Format::R16G16B16 => (6, true),
        Format::R16G16B16A16 => (8, true),
        _ => return None,
    };
    let texels = img
        .pixels
        .chunks_exact(stride)
        .map(|p| {
            if wide {
                (u16::from_le_bytes([p[0], p[1]]) >> 8) as u8
            } else {
                p[0]
            }
        })
        .collect::<Vec<u8>>();
    (texels.len() == (img.width * img.height) as usize).then_some(AoImage {
        width: img.width,
        height: img.height,
        texels,
    })
}

/// View-projection of turntable view `k` of `count` around the bounds
/// (azimuth from 45°, elevation 25°, vertical field of view 40°).
pub fn camera(bounds: (Vec3, Vec3), k: u32, count: u32, aspect: f32) -> Mat4 {
    let centre = (bounds.0 + bounds.1) * 0.5;
    let radius = ((bounds.1 - bounds.0).length() * 0.5).max(1e-6);
    let az = std::f32::consts::FRAC_PI_4 + std::f32::consts::TAU * k as f32 / count.max(1) as f32;
    let el = 25f32.to_radians();
    let fov = 40f32.to_radians();
    let distance = radius / (fov * 0.5).sin() * 1.05;
    let dir = Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos());
    let eye = centre + dir * distance;
    let view = Mat4::look_at_rh(eye, centre, Vec3::Y);
    let proj = Mat4::perspective_rh(fov, aspect, distance * 0.01, distance + radius * 2.0);
    proj * view
}

/// Lays `views` (RGBA8, each `w × h`) out in a grid of ⌈√n⌉ columns; returns (image, width, height).
pub fn contact_sheet(views: &[Vec<u8>], w: u32, h: u32) -> (Vec<u8>, u32, u32) {
    let n = views.len().max(1) as u32;
    let cols = (n as f32).sqrt().ceil() as u32;
    let rows = n.div_ceil(cols);
    let (sw, sh) = (cols * w, rows * h);
    let mut out = vec![0u8; (sw * sh * 4) as usize];
    for px in out.chunks_exact_mut(4) {
        px.copy_from_slice(&[30, 30, 30, 255]);
    }
    for (k, v) in views.iter().enumerate() {
        let (cx, cy) = (k as u32 % cols, k as u32 / cols);
        for y in 0..h {
            let src = &v[(y * w * 4) as usize..((y + 1) * w * 4) as usize];
            let dst = (((cy * h + y) * sw + cx * w) * 4) as usize;
            out[dst..dst + src.len()].copy_from_slice(src);
        }
    }
    (out, sw, sh)
}

/// Renders `input` with `options` and writes a PNG to `output` (atomically).
pub fn preview_to_png(
    ctx: &crate::gpu::GpuContext,
    input: &Path,
    output: &Path,
    options: &PreviewOptions,
) -> Result<(u32, u32), PreviewError> {
    let scene = load(input)?;
    let pass = PreviewPass::new(&ctx.device);
    let gpu = pass.upload(&ctx.device, &ctx.queue, &scene);
    let (w, h) = options.size;
    let n = options.turntable.max(1);
    let mut views = Vec::with_capacity(n as usize);
    for k in 0..n {
        let vp = camera(scene.bounds, k, n, w as f32 / h as f32);
        views.push(pass.render(&ctx.device, &ctx.queue, &gpu, vp, options.view, (w, h))?);
    }
    let (img, sw, sh) = contact_sheet(&views, w, h);
    let mut png = Vec::new();
    let enc = image::codecs::png::PngEncoder::new(&mut png);
    image::ImageEncoder::write_image(enc, &img, sw, sh, image::ExtendedColorType::Rgba8).map_err(
        |e| PreviewError::Write {
            reason: e.to_string(),
            path: output.to_path_buf(),
        },
    )?;
    crate::io::maps::write_atomic(output, |f| f.write_all(&png)).map_err(|e| {
        PreviewError::Write {
            reason: e.to_string(),
            path: output.to_path_buf(),
        }
    })?;
    Ok((sw, sh))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_sheet_places_views_in_a_grid() {
        let a = vec![10u8; 2 * 2 * 4];
        let b = vec![20u8; 2 * 2 * 4];
        let c = vec![30u8; 2 * 2 * 4];
        let (img, w, h) = contact_sheet(&[a, b, c], 2, 2);
        assert_eq!((w, h), (4, 4)); // 2 columns, 2 rows
        let px = |x: u32, y: u32| img[((y * w + x) * 4) as usize];
        assert_eq!((px(0, 0), px(3, 1), px(1, 3)), (10, 20, 30));
        assert_eq!(px(3, 3), 30, "the empty cell is background");
    }

    #[test]
    fn camera_sees_the_whole_bounds() {
        let b = (Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 1.0, 2.0));
        for k in 0..8 {
            let vp = camera(b, k, 8, 4.0 / 3.0);
            for i in 0..8 {
                let c = Vec3::new(
                    if i & 1 == 0 { b.0.x } else { b.1.x },
                    if i & 2 == 0 { b.0.y } else { b.1.y },
                    if i & 4 == 0 { b.0.z } else { b.1.z },
                );
                let p = vp.project_point3(c);
                assert!(
                    p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..=1.0).contains(&p.z),
                    "{k} {c} -> {p}"
                );
            }
        }
    }
}
