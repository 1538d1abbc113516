//! Reading EXR maps back (`aobake compare`, tests): one float channel, of
//! the largest resolution of the first layer.
//!
//! Why apart from the writers: this reads files made elsewhere (Blender's
//! bakes, other tools), so it is the part of the map I/O that faces hostile
//! bytes, and the `exr` fuzz target feeds it.

use std::path::Path;

use super::maps::MapWriteError;

/// Reads the first layer at its largest resolution. That layer must hold
/// exactly one channel (any name) of `f32` samples, or of `f16` samples,
/// which are widened to `f32` losslessly; anything else is
/// [`MapWriteError::NotSingleChannel`].
pub fn read_exr(path: &Path) -> Result<(Vec<f32>, usize, usize), MapWriteError> {
    let bytes = std::fs::read(path).map_err(|e| MapWriteError::ReadExr {
        path: path.to_path_buf(),
        source: e.into(),
    })?;
    decode_exr(&bytes, path)
}

/// [`read_exr`] of a file's bytes already in memory (`path` names it in
/// errors). The header is read first, and a layer of more texels than the
/// largest map ([`crate::map::MapSize::MAX`] squared) is refused before its
/// samples are allocated: a few header bytes must not make the decoder ask
/// for gigabytes. The fuzz target `exr` calls this.
pub fn decode_exr(bytes: &[u8], path: &Path) -> Result<(Vec<f32>, usize, usize), MapWriteError> {
    use exr::prelude::*;

    let read_error = |source| MapWriteError::ReadExr {
        path: path.to_path_buf(),
        source,
    };
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(read_error)?;
    let max = crate::map::MapSize::MAX as usize;
    for header in &meta.headers {
        let (w, h) = (header.layer_size.width(), header.layer_size.height());
        if w.saturating_mul(h) > max * max {
            return Err(MapWriteError::ExrTooLarge {
                width: w,
                height: h,
                path: path.to_path_buf(),
            });
        }
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(read_error)?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let not_single = |found: String| MapWriteError::NotSingleChannel {
        found,
        path: path.to_path_buf(),
    };
    let mut channels = layer.channel_data.list;
    if channels.len() != 1 {
        let names: Vec<String> = channels.iter().map(|c| c.name.to_string()).collect();
        return Err(not_single(format!("channels {}", names.join(", "))));
    }
    let channel = channels.remove(0);
    let values = match channel.sample_data {
        FlatSamples::F32(v) => v,
        FlatSamples::F16(v) => v.into_iter().map(f16::to_f32).collect(),
        FlatSamples::U32(_) => {
            return Err(not_single(format!("u32 channel {}", channel.name)));
        }
    };
    if values.len() != width * height {
        return Err(not_single(format!(
            "{} samples for {width}x{height} texels",
            values.len()
        )));
    }
    Ok((values, width, height))
}
