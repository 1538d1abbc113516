//! Maps of unit vectors (bent normals): an RGB float32 EXR holding the
//! vectors as they are, and an RGB PNG encoded as normal maps are,
//! 0.5 + 0.5·v per channel, linear.
//!
//! Why apart from [`super::maps`]: those are single-channel accessibility
//! maps with their own clamping rules; these hold signed components, and
//! the PNG's encoding is the one every normal-map reader expects.

use std::path::Path;

use glam::Vec3;

use super::maps::{png_bytes, write_atomic, write_exr_with, MapWriteError};

/// Writes `values` (`width × height`, row 0 = top) as an RGB float32 EXR,
/// lossless, atomically.
pub fn write_vector_exr(
    path: &Path,
    values: &[Vec3],
    width: usize,
    height: usize,
) -> Result<(), MapWriteError> {
    use exr::prelude::*;

    check(values.len(), width, height)?;
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let v = values[pos.y() * width + pos.x()];
        (v.x, v.y, v.z)
    });
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    write_exr_with(path, |buf| {
        Image::from_layer(layer).write().to_buffered(buf)
    })
}

/// The 8-bit RGB PNG of `values`: round(255 · (0.5 + 0.5·c)) per component,
/// clamped to [−1, 1] first.
pub fn encode_vector_png(
    values: &[Vec3],
    width: usize,
    height: usize,
) -> Result<Vec<u8>, MapWriteError> {
    check(values.len(), width, height)?;
    let samples: Vec<u8> = values
        .iter()
        .flat_map(|v| v.to_array())
        .map(|c| {
            let c = if c.is_nan() { 0.0 } else { c.clamp(-1.0, 1.0) };
            (255.0 * (0.5 + 0.5 * c)).round() as u8
        })
        .collect();
    png_bytes(
        &samples,
        width as u32,
        height as u32,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|source| MapWriteError::EncodePng { source })
}

/// [`encode_vector_png`] written atomically to `path`.
pub fn write_vector_png(
    path: &Path,
    values: &[Vec3],
    width: usize,
    height: usize,
) -> Result<(), MapWriteError> {
    let bytes = encode_vector_png(values, width, height)?;
    write_atomic(path, |out| out.write_all(&bytes)).map_err(|source| MapWriteError::WritePng {
        path: path.to_path_buf(),
        source,
    })
}

fn check(len: usize, width: usize, height: usize) -> Result<(), MapWriteError> {
    if width.checked_mul(height) != Some(len) || u32::try_from(width.max(height)).is_err() {
        return Err(MapWriteError::InvalidSize { width, height, len });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exr_holds_the_vectors_and_the_png_their_normal_map_code() {
        let dir = tempfile::tempdir().unwrap();
        let v = vec![
            Vec3::Z,
            Vec3::new(0.6, 0.0, 0.8),
            Vec3::new(0.0, -0.6, 0.8),
            -Vec3::X,
        ];
        let exr_path = dir.path().join("b.exr");
        write_vector_exr(&exr_path, &v, 2, 2).unwrap();
        let img = exr::prelude::read_first_rgba_layer_from_file(
            &exr_path,
            |res, _| vec![[0.0f32; 3]; res.width() * res.height()],
            |px: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * 2 + pos.x()] = [r, g, b]
            },
        )
        .unwrap();
        let back: Vec<Vec3> = img
            .layer_data
            .channel_data
            .pixels
            .iter()
            .map(|&p| Vec3::from(p))
            .collect();
        assert_eq!(back, v);
        let png = image::load_from_memory(&encode_vector_png(&v, 2, 2).unwrap())
            .unwrap()
            .to_rgb8();
        assert_eq!(png.get_pixel(0, 0).0, [128, 128, 255]);
        assert_eq!(png.get_pixel(1, 0).0, [204, 128, 230]);
        assert_eq!(png.get_pixel(1, 1).0, [0, 128, 128]);
    }
}
