//! Writers (and an EXR reader) for baked accessibility maps.
//!
//! The bake ends in a CPU buffer of `f32` accessibility values (1.0 = fully
//! open, 0.0 = fully occluded). This module turns such a buffer into files: a
//! lossless float EXR for further processing and comparison, and a linear
//! greyscale PNG (8 or 16 bit) for engines and for embedding in the baked GLB.
//! Every file is written atomically through [`write_atomic`]: the bytes go to
//! a temporary file next to the target, which is renamed over the target only
//! once complete, so a failure never leaves a partial or temporary file
//! behind and never damages an existing file.
//!
//! All buffers are row-major, `width x height`, row 0 = top of the image (the
//! first row of the EXR data window and of the PNG).

use std::ffi::OsString;
use std::io::{self, Cursor, Write};
use std::path::{Path, PathBuf};

use crate::map::AoMap;

pub use super::exr_read::{decode_exr, read_exr};

/// Bit depth of a greyscale PNG map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PngDepth {
    /// 8 bits per texel (`L8`): value `round(v * 255)`. The default.
    #[default]
    Eight,
    /// 16 bits per texel (`L16`): value `round(v * 65535)`.
    Sixteen,
}

/// Errors of writing or reading a map file.
#[derive(Debug, thiserror::Error)]
pub enum MapWriteError {
    /// The buffer does not hold `width * height` values, or a dimension is 0
    /// or too large for the file format (PNG: `u32`). Checked before any
    /// file is touched.
    #[error("invalid map size {width}x{height} for {len} values")]
    InvalidSize {
        /// Map width in texels.
        width: usize,
        /// Map height in texels.
        height: usize,
        /// Number of values in the buffer.
        len: usize,
    },
    /// The EXR encoder failed (before any file was touched).
    #[error("cannot encode exr map: {path}")]
    EncodeExr {
        /// The file that was to be written.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: exr::error::Error,
    },
    /// Writing the EXR file failed; the target is left as it was.
    #[error("cannot write exr map: {path}")]
    WriteExr {
        /// The file that was to be written.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// The PNG encoder failed.
    #[error("cannot encode png map")]
    EncodePng {
        /// The encoder's error.
        #[source]
        source: image::ImageError,
    },
    /// Writing the PNG file failed; the target is left as it was.
    #[error("cannot write png map: {path}")]
    WritePng {
        /// The file that was to be written.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// Opening or decoding an EXR file failed.
    #[error("cannot read exr map: {path}")]
    ReadExr {
        /// The file that was read.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: exr::error::Error,
    },
    /// The EXR header declares a layer larger than any map.
    #[error("exr map declares {width}x{height} texels, more than any map holds: {path}")]
    ExrTooLarge {
        /// Declared width, texels.
        width: usize,
        /// Declared height, texels.
        height: usize,
        /// The file that was read.
        path: PathBuf,
    },
    /// The EXR file is readable but is not a single-channel float map.
    #[error("exr map is not a single float channel ({found}): {path}")]
    NotSingleChannel {
        /// What the file holds instead, e.g. `channels B, G, R`.
        found: String,
        /// The file that was read.
        path: PathBuf,
    },
}

/// Checks that `len` values make a non-empty `width x height` map.
fn check_size(len: usize, width: usize, height: usize) -> Result<(), MapWriteError> {
    if width == 0 || height == 0 || width.checked_mul(height) != Some(len) {
        return Err(MapWriteError::InvalidSize { width, height, len });
    }
    Ok(())
}

impl AoMap {
    /// [`write_exr`] of this map.
    pub fn write_exr(&self, path: &Path) -> Result<(), MapWriteError> {
        write_exr(path, &self.texels, self.size.edge(), self.size.edge())
    }

    /// [`write_png`] of this map.
    pub fn write_png(&self, path: &Path, depth: PngDepth) -> Result<(), MapWriteError> {
        write_png(
            path,
            &self.texels,
            self.size.edge(),
            self.size.edge(),
            depth,
        )
    }

    /// [`encode_png`] of this map (embedded in the baked glTF).
    pub fn encode_png(&self, depth: PngDepth) -> Result<Vec<u8>, MapWriteError> {
        encode_png(&self.texels, self.size.edge(), self.size.edge(), depth)
    }

    /// The coverage mask as an L8 PNG (255 covered, 0 not), for `aobake compare --mask`.
    pub fn write_coverage_png(&self, path: &Path) -> Result<(), MapWriteError> {
        let grey: Vec<u8> = self
            .covered
            .iter()
            .map(|&c| if c { 255 } else { 0 })
            .collect();
        let n = self.size.get();
        let bytes = png_bytes(&grey, n, n, image::ExtendedColorType::L8)
            .map_err(|source| MapWriteError::EncodePng { source })?;
        write_atomic(path, |out| out.write_all(&bytes)).map_err(|source| MapWriteError::WritePng {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Single-channel float32 EXR (channel "Y", ZIP compression in blocks of 16
/// scan lines, lossless), `width x height`, row 0 = top of the image.
///
/// Written atomically through [`write_atomic`]: the file is encoded in
/// memory, then written to a temporary file beside `path` and renamed over
/// it.
pub fn write_exr(
    path: &Path,
    values: &[f32],
    width: usize,
    height: usize,
) -> Result<(), MapWriteError> {
    use exr::prelude::*;

    check_size(values.len(), width, height)?;
    let channels = SpecificChannels::build()
        .with_channel("Y")
        .with_pixel_fn(|pos: Vec2<usize>| (values[pos.y() * width + pos.x()],));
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

/// Encodes an EXR in memory with `encode` (which writes into the buffer it
/// is given), then writes it to `path` atomically: the one tail of every EXR
/// aobake writes (maps and bent normals).
pub(crate) fn write_exr_with(
    path: &Path,
    encode: impl FnOnce(Cursor<&mut Vec<u8>>) -> Result<(), exr::error::Error>,
) -> Result<(), MapWriteError> {
    let mut bytes = Vec::new();
    encode(Cursor::new(&mut bytes)).map_err(|source| MapWriteError::EncodeExr {
        path: path.to_path_buf(),
        source,
    })?;
    write_atomic(path, |out| out.write_all(&bytes)).map_err(|source| MapWriteError::WriteExr {
        path: path.to_path_buf(),
        source,
    })
}

/// Linear greyscale PNG (L8 or L16): value `round(clamp(v, 0, 1) * 255)` or
/// `* 65535`, stored as is (no sRGB transfer, as glTF expects of an
/// occlusion texture). NaN must never reach here: it trips a
/// `debug_assert!` and is written as 0 in release builds.
///
/// Written atomically through [`write_atomic`]; see [`encode_png`] for the
/// encoding.
pub fn write_png(
    path: &Path,
    values: &[f32],
    width: usize,
    height: usize,
    depth: PngDepth,
) -> Result<(), MapWriteError> {
    let bytes = encode_png(values, width, height, depth)?;
    write_atomic(path, |out| out.write_all(&bytes)).map_err(|source| MapWriteError::WritePng {
        path: path.to_path_buf(),
        source,
    })
}

/// Quantizes an accessibility value to `0..=max`.
#[inline]
fn quantize(v: f32, max: f64) -> u16 {
    debug_assert!(
        !v.is_nan(),
        "NaN accessibility value reached the png writer"
    );
    if v.is_nan() {
        return 0;
    }
    (f64::from(v).clamp(0.0, 1.0) * max).round() as u16
}

/// PNG bytes in memory (the same encoding as [`write_png`]): used to embed
/// maps in the baked GLB.
pub fn encode_png(
    values: &[f32],
    width: usize,
    height: usize,
    depth: PngDepth,
) -> Result<Vec<u8>, MapWriteError> {
    use image::ExtendedColorType;

    check_size(values.len(), width, height)?;
    let (Ok(w), Ok(h)) = (u32::try_from(width), u32::try_from(height)) else {
        return Err(MapWriteError::InvalidSize {
            width,
            height,
            len: values.len(),
        });
    };
    let (texels, color) = match depth {
        PngDepth::Eight => (
            values
                .iter()
                .map(|&v| quantize(v, 255.0) as u8)
                .collect::<Vec<u8>>(),
            ExtendedColorType::L8,
        ),
        // The encoder takes 16-bit samples in native byte order.
        PngDepth::Sixteen => (
            values
                .iter()
                .flat_map(|&v| quantize(v, 65535.0).to_ne_bytes())
                .collect::<Vec<u8>>(),
            ExtendedColorType::L16,
        ),
    };
    png_bytes(&texels, w, h, color).map_err(|source| MapWriteError::EncodePng { source })
}

/// PNG bytes of raw samples: the one encoder call behind every PNG aobake
/// writes (maps, coverage masks, `compare`'s difference images).
pub(crate) fn png_bytes(
    samples: &[u8],
    width: u32,
    height: u32,
    colour: image::ExtendedColorType,
) -> Result<Vec<u8>, image::ImageError> {
    use image::codecs::png::PngEncoder;
    use image::ImageEncoder;

    let mut bytes = Vec::new();
    PngEncoder::new(&mut bytes).write_image(samples, width, height, colour)?;
    Ok(bytes)
}

/// Reads back a single-channel EXR written by [`write_exr`] (used by tests
/// and the compare tool): `(values, width, height)`, row-major, row 0 = top.
///
/// Writes bytes atomically: a temporary file named `.<file>.<random>.tmp` is
/// created in the directory of `path` (via `tempfile`), `write` fills it, it
/// is flushed and synced to disk, then renamed over `path`. On any error the
/// temporary file is removed and `path` is untouched (a previous file there
/// stays as it was).
///
/// `path` must name a file; its directory must exist (it is not created).
/// On Unix the new file gets the usual `0o666` less the umask, like
/// `File::create`, and the directory is synced after the rename on a best
/// effort basis.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), io::Error> {
    let file_name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "path does not name a file"))?;
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let mut prefix = OsString::from(".");
    prefix.push(file_name);
    prefix.push(".");

    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    // From here on, dropping `temp` on an error path removes the file.
    let mut temp = builder.tempfile_in(dir)?;
    {
        let mut out = io::BufWriter::new(temp.as_file_mut());
        write(&mut out)?;
        out.flush()?;
    }
    temp.as_file().sync_all()?;
    temp.persist(path).map_err(|e| e.error)?;
    #[cfg(unix)]
    if let Ok(dir) = std::fs::File::open(dir) {
        // Makes the rename durable; failure here does not undo the write.
        let _ = dir.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0.123456789 as an `f32`: a value with all mantissa bits in use.
    const ODD: f32 = 0.123_456_79;

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn exr_round_trip_is_bit_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.ao.exr");
        let (w, h) = (37, 5);
        let mut values: Vec<f32> = (0..w * h).map(|i| (i as f32 * ODD).sin()).collect();
        values[0] = 0.0;
        values[1] = -0.0;
        values[2] = 1.0;
        values[3] = f32::MIN_POSITIVE / 2.0; // subnormal
        values[4] = ODD;
        write_exr(&path, &values, w, h).unwrap();
        assert_eq!(entries(dir.path()), ["x.ao.exr"]);
        let (back, bw, bh) = read_exr(&path).unwrap();
        assert_eq!((bw, bh), (w, h));
        let bits: Vec<u32> = values.iter().map(|v| v.to_bits()).collect();
        let back_bits: Vec<u32> = back.iter().map(|v| v.to_bits()).collect();
        assert_eq!(bits, back_bits);
    }

    #[test]
    fn exr_row_zero_is_top_and_channel_is_y() {
        use exr::prelude::*;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rows.exr");
        let (w, h) = (2, 3);
        let values = [0.0, 0.1, 1.0, 1.1, 2.0, 2.1];
        write_exr(&path, &values, w, h).unwrap();
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_file(&path)
            .unwrap();
        let layer = image.layer_data;
        assert_eq!(layer.channel_data.list.len(), 1);
        assert!(layer.channel_data.list[0].name == *"Y");
        assert_eq!(layer.encoding.compression, Compression::ZIP16);
        let samples = &layer.channel_data.list[0].sample_data;
        // Pixel (x = 1, y = 0) is in the top row.
        assert_eq!(samples.value_by_flat_index(1).to_f32(), 0.1);
        assert_eq!(samples.value_by_flat_index(4).to_f32(), 2.0);
    }

    #[test]
    fn png_8_bit_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.ao.png");
        let values = [0.0, 0.5, 1.0, -0.5, 2.0, 0.25];
        write_png(&path, &values, 3, 2, PngDepth::Eight).unwrap();
        assert_eq!(entries(dir.path()), ["x.ao.png"]);
        let img = image::open(&path).unwrap();
        assert_eq!(img.color(), image::ColorType::L8);
        let img = img.into_luma8();
        assert_eq!(img.dimensions(), (3, 2));
        assert_eq!(img.into_raw(), [0, 128, 255, 0, 255, 64]);
    }

    #[test]
    fn png_16_bit_round_trip_is_exact_to_one_step() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.ao.png");
        let (w, h) = (17, 9);
        let values: Vec<f32> = (0..w * h).map(|i| i as f32 / (w * h - 1) as f32).collect();
        write_png(&path, &values, w, h, PngDepth::Sixteen).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!(img.color(), image::ColorType::L16);
        let img = img.into_luma16();
        assert_eq!(img.dimensions(), (w as u32, h as u32));
        for (&v, &q) in values.iter().zip(img.as_raw()) {
            let back = f32::from(q) / 65535.0;
            assert!((back - v).abs() <= 0.5 / 65535.0 + 1e-7, "{v} -> {q}");
        }
        assert_eq!(img.as_raw()[0], 0);
        assert_eq!(*img.as_raw().last().unwrap(), 65535);
    }

    #[test]
    fn encode_png_matches_write_png() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.png");
        let values = [0.1, 0.9, 0.4, 0.6];
        for depth in [PngDepth::Eight, PngDepth::Sixteen] {
            write_png(&path, &values, 2, 2, depth).unwrap();
            let bytes = encode_png(&values, 2, 2, depth).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), bytes);
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        }
        assert_eq!(PngDepth::default(), PngDepth::Eight);
    }

    #[test]
    fn missing_directory_is_an_error_and_creates_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no").join("such");
        let exr_path = missing.join("x.ao.exr");
        let err = write_exr(&exr_path, &[0.5; 4], 2, 2).unwrap_err();
        assert!(matches!(err, MapWriteError::WriteExr { .. }), "{err:?}");
        assert_eq!(
            err.to_string(),
            format!("cannot write exr map: {}", exr_path.display())
        );
        let png_path = missing.join("x.ao.png");
        let err = write_png(&png_path, &[0.5; 4], 2, 2, PngDepth::Eight).unwrap_err();
        assert!(matches!(err, MapWriteError::WritePng { .. }), "{err:?}");
        assert!(err.to_string().ends_with(&*png_path.to_string_lossy()));
        assert!(!missing.exists());
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn invalid_size_is_rejected_before_touching_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.exr");
        for (len, w, h) in [(3, 2, 2), (0, 0, 0), (4, 4, 0)] {
            let values = vec![0.5; len];
            let err = write_exr(&path, &values, w, h).unwrap_err();
            assert!(matches!(err, MapWriteError::InvalidSize { .. }), "{err:?}");
            let err = write_png(&path, &values, w, h, PngDepth::Eight).unwrap_err();
            assert!(matches!(err, MapWriteError::InvalidSize { .. }), "{err:?}");
            assert!(encode_png(&values, w, h, PngDepth::Sixteen).is_err());
        }
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn failing_writer_leaves_directory_empty() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.ao.png");
        let err = write_atomic(&path, |out| {
            out.write_all(b"partial")?;
            Err(io::Error::other("simulated failure"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "simulated failure");
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn failing_writer_leaves_existing_target_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.ao.exr");
        std::fs::write(&path, b"previous contents").unwrap();
        let err = write_atomic(&path, |out| {
            out.write_all(&[0u8; 100_000])?;
            Err(io::Error::other("simulated failure"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"previous contents");
        assert_eq!(entries(dir.path()), ["x.ao.exr"]);
    }

    #[test]
    fn write_atomic_replaces_existing_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        std::fs::write(&path, b"old").unwrap();
        write_atomic(&path, |out| out.write_all(b"new contents")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new contents");
        assert_eq!(entries(dir.path()), ["out.bin"]);
    }

    #[test]
    fn read_exr_rejects_multi_channel_and_missing_files() {
        use exr::prelude::*;
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("missing.exr");
        let err = read_exr(&missing).unwrap_err();
        assert!(matches!(err, MapWriteError::ReadExr { .. }), "{err:?}");
        assert!(err.to_string().starts_with("cannot read exr map: "));

        let rgb = dir.path().join("rgb.exr");
        write_rgb_file(&rgb, 2, 2, |_, _| (0.1f32, 0.2f32, 0.3f32)).unwrap();
        let err = read_exr(&rgb).unwrap_err();
        assert!(
            matches!(err, MapWriteError::NotSingleChannel { .. }),
            "{err:?}"
        );
        assert!(err.to_string().ends_with(&*rgb.to_string_lossy()), "{err}");
    }
}
