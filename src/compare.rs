//! Numeric comparison of two accessibility maps (`aobake compare`).
//!
//! "How close is the analytic bake to a ray-traced one?" has to be answered
//! with numbers, not by squinting at two textures. This module reads two maps
//! of the same size (EXR or PNG), optionally restricted to the texels a
//! coverage mask marks as covered (gutters and unused texels would otherwise
//! dilute or dominate the result), and reduces the per-texel difference
//! `A - B` to [`MapStats`]: RMSE, mean signed error, 99th percentile and
//! maximum of the absolute error. It also writes a false-colour difference
//! image ([`write_diff_png`]) that shows *where* the maps differ, and the
//! coverage masks themselves ([`write_mask_png`]) that the baker saves next
//! to its maps.
//!
//! All buffers are row-major, `width x height`, row 0 = top of the image, as
//! in [`crate::io::maps`]. Statistics are accumulated in `f64`; the PNGs are
//! written atomically through [`write_atomic`].

use std::fmt;
use std::io::{self, BufReader};
use std::path::{Path, PathBuf};

use crate::io::maps::{read_exr, write_atomic, MapWriteError};

/// Errors of reading, comparing or writing maps. Messages are lowercase and
/// end with the file concerned, where there is one.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// Reading an EXR map failed (the message, from
    /// [`crate::io::maps::read_exr`], ends with the file).
    #[error(transparent)]
    Exr(#[from] MapWriteError),
    /// Opening or decoding a PNG map or mask failed.
    #[error("cannot read png map: {}", .path.display())]
    ReadPng {
        /// The file that was read.
        path: PathBuf,
        /// The decoder's (or the I/O) error.
        #[source]
        source: image::ImageError,
    },
    /// The file name ends neither in `.exr` nor in `.png` (any case).
    #[error("unsupported map format (expected .exr or .png): {}", .path.display())]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
    },
    /// Two maps (or a map and its mask) differ in size; see
    /// [`check_same_size`].
    #[error(
        "maps differ in size ({}x{} vs {}x{}): {}, {}",
        .a_size.0, .a_size.1, .b_size.0, .b_size.1, .a.display(), .b.display()
    )]
    SizeMismatch {
        /// `(width, height)` of the first map.
        a_size: (usize, usize),
        /// `(width, height)` of the second map.
        b_size: (usize, usize),
        /// The first map.
        a: PathBuf,
        /// The second map.
        b: PathBuf,
    },
    /// In-memory buffers do not have matching lengths, or do not fill a
    /// non-empty `width x height` image (PNG dimensions must fit `u32`).
    /// Checked before any file is touched.
    #[error("map buffers do not match ({detail})")]
    Buffers {
        /// The lengths and sizes involved, e.g. `a: 4, b: 3 values`.
        detail: String,
    },
    /// The mask covers no texel (or the maps are empty): there is nothing to
    /// compare.
    #[error("no covered texels to compare")]
    NothingCovered,
    /// A covered texel holds NaN or an infinity in either map: its error is
    /// meaningless, and such a value is a bug in whatever wrote the map.
    #[error("map value is not finite at texel {texel} (a = {a}, b = {b})")]
    NonFinite {
        /// Row-major index of the texel (`y * width + x`).
        texel: usize,
        /// The value in the first map.
        a: f32,
        /// The value in the second map.
        b: f32,
    },
    /// The PNG encoder failed (before any file was touched).
    #[error("cannot encode png: {}", .path.display())]
    EncodePng {
        /// The file that was to be written.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: image::ImageError,
    },
    /// Writing a PNG failed; the target is left as it was and no temporary
    /// file remains.
    #[error("cannot write png: {}", .path.display())]
    WritePng {
        /// The file that was to be written.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
}

/// Statistics of A - B over the masked texels.
///
/// Every field is computed in `f64` from the `f32` texel values; the
/// difference of two `f32` values is exact in `f64` for values of similar
/// magnitude, so e.g. a constant offset of `0.125` is reported exactly.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MapStats {
    /// Number of texels compared (the covered texels).
    pub texels: usize,
    /// Root mean square of `A - B`.
    pub rmse: f64,
    /// Mean of `A - B`: negative when A is darker (more occluded) than B on
    /// average.
    pub mean_signed: f64,
    /// 99th percentile of `|A - B|` by the nearest-rank method: the absolute
    /// errors sorted ascending, the one at 0-based index `ceil(0.99 n) - 1`
    /// (always one of the observed errors, never interpolated; for `n < 100`
    /// it is the maximum).
    pub p99_abs: f64,
    /// Maximum of `|A - B|`.
    pub max_abs: f64,
}

/// Smallest scale [`MapStats::diff_scale`] returns and [`write_diff_png`]
/// uses, so that identical maps do not divide by zero.
pub const MIN_DIFF_SCALE: f32 = 1e-6;

impl MapStats {
    /// The default saturation scale of [`write_diff_png`]:
    /// `max(max_abs, MIN_DIFF_SCALE)`, so the largest error gets the fully
    /// saturated colour.
    pub fn diff_scale(&self) -> f32 {
        (self.max_abs as f32).max(MIN_DIFF_SCALE)
    }
}

/// Formats a statistic: fixed 6 decimals, or scientific notation for
/// non-zero values too small to show that way.
fn format_value(v: f64, signed: bool) -> String {
    match (v != 0.0 && v.abs() < 1e-4, signed) {
        (true, true) => format!("{v:+.3e}"),
        (true, false) => format!("{v:.3e}"),
        (false, true) => format!("{v:+.6}"),
        (false, false) => format!("{v:.6}"),
    }
}

impl fmt::Display for MapStats {
    /// One line per statistic, labels left-aligned and values right-aligned
    /// in one column; lines are separated by `\n`, with no trailing newline:
    ///
    /// ```text
    /// texels compared       262144
    /// rmse                0.012346
    /// mean signed (A-B)  -0.001234
    /// p99 |A-B|           0.045678
    /// max |A-B|           0.123456
    /// ```
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let lines = [
            ("texels compared", self.texels.to_string()),
            ("rmse", format_value(self.rmse, false)),
            ("mean signed (A-B)", format_value(self.mean_signed, true)),
            ("p99 |A-B|", format_value(self.p99_abs, false)),
            ("max |A-B|", format_value(self.max_abs, false)),
        ];
        let width = lines.iter().map(|(_, v)| v.len()).max().unwrap_or(0);
        for (i, (label, value)) in lines.iter().enumerate() {
            if i > 0 {
                f.write_str("\n")?;
            }
            write!(f, "{label:<17} {value:>width$}")?;
        }
        Ok(())
    }
}

/// Reads a map: .exr (single channel, via read_exr) or .png (8- or 16-bit grey, or the R channel of RGB/RGBA, normalised to `[0, 1]`).
///
/// The format follows the file extension (`.exr` or `.png`, any case).
/// PNG samples are divided by 255 or 65535; grey-with-alpha PNGs use the
/// grey channel, palette PNGs the R channel of their expanded colours, and
/// the alpha channel is ignored. Returns `(values, width, height)`,
/// row-major, row 0 = top.
pub fn read_map(path: &Path) -> Result<(Vec<f32>, usize, usize), CompareError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr") => Ok(read_exr(path)?),
        Some("png") => read_png(path),
        _ => Err(CompareError::UnsupportedFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Reads a coverage mask PNG: texel is covered iff its value > 0.5 (grey or R channel).
///
/// The file is read as by [`read_map`] (so an EXR mask works too), then
/// thresholded: in an 8-bit PNG, 128..=255 is covered and 0..=127 is not;
/// NaN is not covered. [`write_mask_png`] writes masks this reads back
/// exactly.
pub fn read_mask(path: &Path) -> Result<(Vec<bool>, usize, usize), CompareError> {
    let (values, width, height) = read_map(path)?;
    Ok((values.into_iter().map(|v| v > 0.5).collect(), width, height))
}

/// Decodes a PNG into normalised values of its first channel.
fn read_png(path: &Path) -> Result<(Vec<f32>, usize, usize), CompareError> {
    use image::DynamicImage as D;

    let read_error = |source| CompareError::ReadPng {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(|e| read_error(image::ImageError::IoError(e)))?;
    let image = image::ImageReader::with_format(BufReader::new(file), image::ImageFormat::Png)
        .decode()
        .map_err(read_error)?;
    let (width, height) = (image.width() as usize, image.height() as usize);
    let first_u8 = |raw: &[u8], stride: usize| -> Vec<f32> {
        raw.iter()
            .step_by(stride)
            .map(|&v| f32::from(v) / 255.0)
            .collect()
    };
    let first_u16 = |raw: &[u16], stride: usize| -> Vec<f32> {
        raw.iter()
            .step_by(stride)
            .map(|&v| f32::from(v) / 65535.0)
            .collect()
    };
    let values = match &image {
        D::ImageLuma8(i) => first_u8(i.as_raw(), 1),
        D::ImageLumaA8(i) => first_u8(i.as_raw(), 2),
        D::ImageRgb8(i) => first_u8(i.as_raw(), 3),
        D::ImageRgba8(i) => first_u8(i.as_raw(), 4),
        D::ImageLuma16(i) => first_u16(i.as_raw(), 1),
        D::ImageLumaA16(i) => first_u16(i.as_raw(), 2),
        D::ImageRgb16(i) => first_u16(i.as_raw(), 3),
        D::ImageRgba16(i) => first_u16(i.as_raw(), 4),
        // The PNG decoder produces none of the others; convert just in case.
        other => other
            .to_rgba32f()
            .as_raw()
            .iter()
            .step_by(4)
            .copied()
            .collect(),
    };
    Ok((values, width, height))
}

/// Checks that two maps read from `a` and `b` have the same `(width,
/// height)`; the error names both files, e.g. `maps differ in size
/// (1024x1024 vs 512x512): a.exr, b.exr`. Use it between the two maps, and
/// between a map and its mask, before [`compare`].
pub fn check_same_size(
    a: &Path,
    a_size: (usize, usize),
    b: &Path,
    b_size: (usize, usize),
) -> Result<(), CompareError> {
    if a_size != b_size {
        return Err(CompareError::SizeMismatch {
            a_size,
            b_size,
            a: a.to_path_buf(),
            b: b.to_path_buf(),
        });
    }
    Ok(())
}

/// Checks that the buffers have equal lengths and, given `size`, that they
/// fill a non-empty `width x height` image whose dimensions fit `u32`.
/// Returns the dimensions as `u32` (0 when `size` is `None`).
fn check_buffers(
    a: usize,
    b: usize,
    mask: Option<usize>,
    size: Option<(usize, usize)>,
) -> Result<(u32, u32), CompareError> {
    let mut detail = format!("a: {a}, b: {b}");
    if let Some(m) = mask {
        detail += &format!(", mask: {m}");
    }
    detail += " values";
    let mut ok = a == b && mask.is_none_or(|m| m == a);
    let mut dims = (0, 0);
    if let Some((width, height)) = size {
        detail += &format!(" for {width}x{height} texels");
        match (u32::try_from(width), u32::try_from(height)) {
            (Ok(w), Ok(h)) if w > 0 && h > 0 && width.checked_mul(height) == Some(a) => {
                dims = (w, h);
            }
            _ => ok = false,
        }
    }
    if ok {
        Ok(dims)
    } else {
        Err(CompareError::Buffers { detail })
    }
}

/// Stats over texels where mask is true (all texels if None). Errors if nothing is covered.
///
/// `a`, `b` and `mask` must have the same length
/// ([`CompareError::Buffers`]); a covered texel that is not finite in either
/// map is [`CompareError::NonFinite`] (uncovered texels may hold anything).
/// Sums are plain `f64` sums; the p99 uses an `O(n)` selection, not a full
/// sort, with the same result.
pub fn compare(a: &[f32], b: &[f32], mask: Option<&[bool]>) -> Result<MapStats, CompareError> {
    check_buffers(a.len(), b.len(), mask.map(<[bool]>::len), None)?;
    let mut abs = Vec::new();
    let (mut sum, mut sum_sq, mut max_abs) = (0.0f64, 0.0f64, 0.0f64);
    for (texel, (&x, &y)) in a.iter().zip(b).enumerate() {
        if mask.is_some_and(|m| !m[texel]) {
            continue;
        }
        if !x.is_finite() || !y.is_finite() {
            return Err(CompareError::NonFinite { texel, a: x, b: y });
        }
        let d = f64::from(x) - f64::from(y);
        sum += d;
        sum_sq += d * d;
        max_abs = max_abs.max(d.abs());
        abs.push(d.abs());
    }
    let texels = abs.len();
    if texels == 0 {
        return Err(CompareError::NothingCovered);
    }
    // Nearest rank: index ceil(99 n / 100) - 1, in integers (0.99 is not
    // exact in binary), in u64 so that 99 n cannot overflow.
    let rank = (99 * texels as u64).div_ceil(100) as usize - 1;
    let (_, &mut p99_abs, _) = abs.select_nth_unstable_by(rank, f64::total_cmp);
    let n = texels as f64;
    Ok(MapStats {
        texels,
        rmse: (sum_sq / n).sqrt(),
        mean_signed: sum / n,
        p99_abs,
        max_abs,
    })
}

/// Colour of equal texels in the difference image.
const WHITE: [u8; 3] = [255, 255, 255];
/// Colour of `A - B <= -scale` (ColorBrewer RdBu's blue end, `#2166ac`).
const BLUE: [u8; 3] = [0x21, 0x66, 0xac];
/// Colour of `A - B >= +scale` (ColorBrewer RdBu's red end, `#b2182b`).
const RED: [u8; 3] = [0xb2, 0x18, 0x2b];
/// Colour of uncovered texels.
const GREY: [u8; 3] = [128, 128, 128];
/// Colour of covered texels whose difference is NaN.
const BLACK: [u8; 3] = [0, 0, 0];

/// The diverging colour of `t = (A - B) / scale`.
fn diff_colour(t: f64) -> [u8; 3] {
    if t.is_nan() {
        return BLACK;
    }
    let t = t.clamp(-1.0, 1.0);
    let end = if t < 0.0 { BLUE } else { RED };
    let mut colour = WHITE;
    for (c, e) in colour.iter_mut().zip(end) {
        let (c0, e) = (f64::from(*c), f64::from(e));
        *c = (c0 + (e - c0) * t.abs()).round() as u8;
    }
    colour
}

/// False-colour difference image (RGB8 PNG) of A - B: diverging map, blue = A darker (A < B), red = A brighter, white = equal, saturating at +-scale (choose scale = max(max_abs, 1e-6) or a given value); uncovered texels mid grey. Written atomically.
///
/// The colour is a linear blend in sRGB bytes from white (`A == B`) to
/// ColorBrewer RdBu's ends, `#2166ac` (blue, `A - B <= -scale`) and
/// `#b2182b` (red, `A - B >= scale`); uncovered texels are `#808080`, and a
/// covered texel whose difference is NaN is black. A `scale` below
/// [`MIN_DIFF_SCALE`] (or NaN) is raised to it; [`MapStats::diff_scale`]
/// gives the usual choice. The buffers must fill `width x height`
/// ([`CompareError::Buffers`], checked before any file is touched); row 0 is
/// the top of the image.
pub fn write_diff_png(
    path: &Path,
    a: &[f32],
    b: &[f32],
    mask: Option<&[bool]>,
    width: usize,
    height: usize,
    scale: f32,
) -> Result<(), CompareError> {
    let (w, h) = check_buffers(
        a.len(),
        b.len(),
        mask.map(<[bool]>::len),
        Some((width, height)),
    )?;
    let scale = f64::from(scale.max(MIN_DIFF_SCALE));
    let mut rgb = Vec::with_capacity(a.len() * 3);
    for (texel, (&x, &y)) in a.iter().zip(b).enumerate() {
        let colour = if mask.is_some_and(|m| !m[texel]) {
            GREY
        } else {
            diff_colour((f64::from(x) - f64::from(y)) / scale)
        };
        rgb.extend_from_slice(&colour);
    }
    write_png_atomic(path, &rgb, w, h, image::ExtendedColorType::Rgb8)
}

/// Writes a coverage mask PNG (L8, 255 covered / 0 not), atomically: the baker calls this to write `<name>.coverage.png`.
///
/// `mask` must fill a non-empty `width x height` image
/// ([`CompareError::Buffers`]); row 0 is the top. [`read_mask`] reads it back
/// exactly.
pub fn write_mask_png(
    path: &Path,
    mask: &[bool],
    width: usize,
    height: usize,
) -> Result<(), CompareError> {
    let (w, h) = check_buffers(mask.len(), mask.len(), None, Some((width, height)))?;
    let grey: Vec<u8> = mask.iter().map(|&c| if c { 255 } else { 0 }).collect();
    write_png_atomic(path, &grey, w, h, image::ExtendedColorType::L8)
}

/// Encodes `texels` as a PNG in memory, then writes it through
/// [`write_atomic`].
fn write_png_atomic(
    path: &Path,
    texels: &[u8],
    width: u32,
    height: u32,
    colour: image::ExtendedColorType,
) -> Result<(), CompareError> {
    let bytes = crate::io::maps::png_bytes(texels, width, height, colour).map_err(|source| {
        CompareError::EncodePng {
            path: path.to_path_buf(),
            source,
        }
    })?;
    write_atomic(path, |out| out.write_all(&bytes)).map_err(|source| CompareError::WritePng {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
#[path = "compare_tests.rs"]
mod tests;
