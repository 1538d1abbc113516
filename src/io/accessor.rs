//! Accessor decoding: any component type, normalised or not, strided,
//! sparse or not, into `f32` vectors or `u32` indices, every read checked.
//!
//! Why not the `gltf` crate's readers: they read attributes as `f32` only
//! (so `KHR_mesh_quantization`'s `BYTE`/`SHORT` positions and texture
//! coordinates, which shipped assets use, come out as garbage or not at
//! all) and index slices directly, which panics on a hostile file. Here a
//! file that lies about its sizes is an error naming the accessor.

use gltf::accessor::{DataType, Dimensions};

/// The most elements an accessor without a buffer view (zeros plus sparse
/// values) may declare: 2^24 (16.7 M vertices), beyond any mesh that stores
/// its geometry that way. Its count is all the file says, so a few bytes
/// must not make the loader zero gigabytes (the `load_gltf` fuzz target
/// slowed to tens of inputs a second on such counts).
const MAX_VIEWLESS: usize = 1 << 24;

/// What the loader reads an accessor as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Usage {
    /// A vertex attribute (POSITION, TEXCOORD_n): floats, or integers of 8
    /// or 16 bits, normalised or not (`KHR_mesh_quantization`).
    Attribute,
    /// Triangle indices: unsigned integers, never normalised.
    Indices,
}

/// The accessor's `N`-component elements as `f32`, with sparse substitution.
pub(crate) fn read_vectors<const N: usize>(
    acc: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> Result<Vec<[f32; N]>, String> {
    if acc.dimensions().multiplicity() != N {
        return Err(format!(
            "accessor {} is {}, not {}",
            acc.index(),
            dims_name(acc.dimensions()),
            dims_name(vec_dims(N))
        ));
    }
    let raw = read_raw(acc, buffers, Usage::Attribute)?;
    let scale = normaliser(acc.data_type(), acc.normalized());
    Ok(raw
        .chunks_exact(N)
        .map(|c| std::array::from_fn(|k| scale(c[k])))
        .collect())
}

/// The accessor's scalar elements as indices.
pub(crate) fn read_indices(
    acc: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> Result<Vec<u32>, String> {
    if acc.dimensions() != Dimensions::Scalar {
        return Err(format!(
            "index accessor {} is {}, not SCALAR",
            acc.index(),
            dims_name(acc.dimensions())
        ));
    }
    let raw = read_raw(acc, buffers, Usage::Indices)?;
    Ok(raw.into_iter().map(|v| v as u32).collect())
}

fn vec_dims(n: usize) -> Dimensions {
    match n {
        1 => Dimensions::Scalar,
        2 => Dimensions::Vec2,
        3 => Dimensions::Vec3,
        _ => Dimensions::Vec4,
    }
}

fn dims_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// Raw component value to `f32`: glTF's normalised-integer rules
/// (signed: `max(c / (2^(b-1) - 1), -1)`, unsigned: `c / (2^b - 1)`).
fn normaliser(t: DataType, normalized: bool) -> impl Fn(f64) -> f32 {
    let divisor = match (t, normalized) {
        (DataType::I8, true) => 127.0,
        (DataType::U8, true) => 255.0,
        (DataType::I16, true) => 32767.0,
        (DataType::U16, true) => 65535.0,
        _ => 1.0,
    };
    let signed_norm = normalized && matches!(t, DataType::I8 | DataType::I16);
    move |c: f64| {
        if signed_norm {
            (c / divisor).max(-1.0) as f32
        } else {
            (c / divisor) as f32
        }
    }
}

fn read_component(bytes: &[u8], t: DataType) -> f64 {
    match t {
        DataType::I8 => bytes[0] as i8 as f64,
        DataType::U8 => bytes[0] as f64,
        DataType::I16 => i16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        DataType::U16 => u16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
    }
}

/// The bytes of `view` inside its buffer.
fn view_bytes<'b>(
    view: &gltf::buffer::View,
    buffers: &'b [gltf::buffer::Data],
) -> Result<&'b [u8], String> {
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer view {} names a missing buffer", view.index()))?;
    view.offset()
        .checked_add(view.length())
        .and_then(|end| buffer.get(view.offset()..end))
        .ok_or_else(|| {
            format!(
                "buffer view {} runs past the end of buffer {} ({} bytes)",
                view.index(),
                view.buffer().index(),
                buffer.len()
            )
        })
}

/// `count` elements of `elem` bytes, `stride` apart from `offset` in `bytes`,
/// as `count × per_elem` component values.
#[allow(clippy::too_many_arguments, reason = "one strided read, spelled out")]
fn read_strided(
    what: &dyn Fn() -> String,
    bytes: &[u8],
    offset: usize,
    count: usize,
    stride: usize,
    per_elem: usize,
    t: DataType,
    out: &mut Vec<f64>,
) -> Result<(), String> {
    let size = component_size(t);
    let elem = per_elem * size;
    if count == 0 {
        return Ok(());
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(elem));
    match end {
        Some(end) if end <= bytes.len() => {}
        _ => {
            return Err(format!(
                "{} needs {count} elements of {elem} bytes but its buffer view has {}",
                what(),
                bytes.len()
            ))
        }
    }
    out.reserve(count * per_elem);
    for i in 0..count {
        let at = offset + i * stride;
        for k in 0..per_elem {
            out.push(read_component(&bytes[at + k * size..], t));
        }
    }
    Ok(())
}

/// Every component value of `acc`, sparse values substituted.
fn read_raw(
    acc: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
    usage: Usage,
) -> Result<Vec<f64>, String> {
    let t = acc.data_type();
    let allowed = match usage {
        Usage::Attribute => t != DataType::U32,
        Usage::Indices => matches!(t, DataType::U8 | DataType::U16 | DataType::U32),
    };
    if !allowed || (usage == Usage::Indices && acc.normalized()) {
        return Err(format!(
            "accessor {} has component type {t:?}{}, which {} cannot use",
            acc.index(),
            if acc.normalized() {
                " (normalized)"
            } else {
                ""
            },
            match usage {
                Usage::Attribute => "a vertex attribute",
                Usage::Indices => "an index buffer",
            }
        ));
    }
    let n = acc.dimensions().multiplicity();
    let count = acc.count();
    let elem = n * component_size(t);
    let mut out = Vec::new();
    match acc.view() {
        Some(view) => {
            let stride = view.stride().unwrap_or(elem);
            if stride < elem {
                return Err(format!(
                    "accessor {}: byteStride {stride} of buffer view {} is shorter than its {elem}-byte elements",
                    acc.index(),
                    view.index()
                ));
            }
            let bytes = view_bytes(&view, buffers)?;
            let what = || format!("accessor {}", acc.index());
            read_strided(&what, bytes, acc.offset(), count, stride, n, t, &mut out)?;
        }
        None => {
            // Zeros and sparse values only: the count is all the file says,
            // so a few bytes must not ask for gigabytes.
            if count > MAX_VIEWLESS {
                return Err(format!(
                    "accessor {} declares {count} elements without a buffer view (at most {MAX_VIEWLESS})",
                    acc.index()
                ));
            }
            out.resize(count * n, 0.0);
        }
    }
    if let Some(sparse) = acc.sparse() {
        let k = sparse.count();
        let (idx, val) = (sparse.indices(), sparse.values());
        let idx_type = match idx.index_type() {
            gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let mut indices = Vec::new();
        let size = component_size(idx_type);
        let what = || format!("sparse indices of accessor {}", acc.index());
        let bytes = view_bytes(&idx.view(), buffers)?;
        read_strided(
            &what,
            bytes,
            idx.offset(),
            k,
            size,
            1,
            idx_type,
            &mut indices,
        )?;
        let mut values = Vec::new();
        let what = || format!("sparse values of accessor {}", acc.index());
        let bytes = view_bytes(&val.view(), buffers)?;
        read_strided(&what, bytes, val.offset(), k, elem, n, t, &mut values)?;
        for (i, &at) in indices.iter().enumerate() {
            let at = at as usize;
            if at >= count {
                return Err(format!(
                    "sparse index {at} of accessor {} is out of range for {count} elements",
                    acc.index()
                ));
            }
            out[at * n..(at + 1) * n].copy_from_slice(&values[i * n..(i + 1) * n]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_signed_normalised_values_are_clamped_to_minus_one() {
        let f = normaliser(DataType::F32, false);
        assert_eq!(f(-7.5), -7.5);
        let i = normaliser(DataType::I16, false);
        assert_eq!(i(-32768.0), -32768.0);
        let n = normaliser(DataType::I16, true);
        assert_eq!(n(-32768.0), -1.0);
        assert_eq!(n(32767.0), 1.0);
        let b = normaliser(DataType::I8, true);
        assert_eq!(b(-128.0), -1.0);
        assert_eq!(normaliser(DataType::U8, true)(255.0), 1.0);
        assert_eq!(normaliser(DataType::U16, true)(0.0), 0.0);
    }
}
