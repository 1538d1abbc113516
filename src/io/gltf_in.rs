//! glTF reading below the load stage: accessor checks against their
//! buffers, primitive assembly (strips and fans to lists), triangle repair and
//! file-safe names.
//!
//! Why apart from the load stage: this is the byte-level half that the
//! `gltf` crate leaves to us (its readers panic on accessors that run past
//! their buffers); the stage itself ([`crate::stages::load`]) only decides
//! what a scene is made of.

use std::collections::HashSet;

use glam::{Mat4, Vec3};
use gltf::mesh::Mode;

use crate::io::accessor::{read_indices, read_vectors};
use crate::scene::{LoadWarnings, Primitive};

pub(crate) fn describe_import_error(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Io(io) => format!("a referenced file cannot be read: {io}"),
        other => other.to_string(),
    }
}

/// A file-safe name, unique within the scene.
pub(crate) fn unique_name(used: &mut HashSet<String>, name: Option<&str>, index: usize) -> String {
    let base: String = match name {
        Some(n) if !n.trim().is_empty() => n
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect(),
        _ => format!("mesh{index}"),
    };
    let mut candidate = base.clone();
    let mut k = 1;
    while !used.insert(candidate.to_lowercase()) {
        candidate = format!("{base}_{k}");
        k += 1;
    }
    candidate
}

/// Checks that every buffer view lies inside its buffer and every accessor
/// (dense part and sparse indices/values) inside its views, so the `gltf`
/// readers (which index slices directly) cannot panic.
pub(crate) fn check_accessors(
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Result<(), String> {
    for view in doc.views() {
        let buf_len = buffers[view.buffer().index()].len();
        let view_end = view.offset() + view.length();
        if view_end > buf_len {
            return Err(format!(
                "buffer view {} ends at byte {view_end} but buffer {} has {buf_len} bytes",
                view.index(),
                view.buffer().index()
            ));
        }
    }
    // `count` elements of `elem` bytes, `stride` apart, from `offset` in `view`.
    let fits = |what: String,
                view: gltf::buffer::View,
                offset: usize,
                count: usize,
                elem: usize,
                stride: usize| {
        if count == 0 {
            return Ok(());
        }
        let end = offset + stride * (count - 1) + elem;
        if end > view.length() {
            return Err(format!(
                "{what} needs {end} bytes but buffer view {} has {}",
                view.index(),
                view.length()
            ));
        }
        Ok(())
    };
    for acc in doc.accessors() {
        let elem = acc.size();
        if let Some(view) = acc.view() {
            let stride = view.stride().unwrap_or(elem);
            fits(
                format!("accessor {}", acc.index()),
                view,
                acc.offset(),
                acc.count(),
                elem,
                stride,
            )?;
        }
        if let Some(sparse) = acc.sparse() {
            let (idx, val) = (sparse.indices(), sparse.values());
            let idx_size = match idx.index_type() {
                gltf::accessor::sparse::IndexType::U8 => 1,
                gltf::accessor::sparse::IndexType::U16 => 2,
                gltf::accessor::sparse::IndexType::U32 => 4,
            };
            let n = sparse.count();
            fits(
                format!("sparse indices of accessor {}", acc.index()),
                idx.view(),
                idx.offset(),
                n,
                idx_size,
                idx_size,
            )?;
            fits(
                format!("sparse values of accessor {}", acc.index()),
                val.view(),
                val.offset(),
                n,
                elem,
                elem,
            )?;
        }
    }
    Ok(())
}

pub(crate) fn load_primitive(
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    world: Mat4,
    warnings: &mut LoadWarnings,
) -> Result<Option<Primitive>, String> {
    let mode = prim.mode();
    if matches!(
        mode,
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
    ) {
        warnings.skipped_line_point_primitives += 1;
        return Ok(None);
    }
    let accessor = |semantic: gltf::Semantic| prim.get(&semantic);
    let positions: Vec<Vec3> = match accessor(gltf::Semantic::Positions) {
        Some(acc) => read_vectors::<3>(&acc, buffers)?
            .into_iter()
            .map(|p| world.transform_point3(Vec3::from(p)))
            .collect(),
        None => return Err("it has no POSITION attribute".into()),
    };
    let n = positions.len();
    let indices: Vec<u32> = match prim.indices() {
        Some(acc) => read_indices(&acc, buffers)?,
        None => (0..n as u32).collect(),
    };
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {bad} is out of range for {n} vertices"));
    }
    let raw = assemble_triangles(&indices, mode);
    let mut texcoords = Vec::new();
    for set in 0..8u32 {
        if let Some(acc) = accessor(gltf::Semantic::TexCoords(set)) {
            let uv =
                read_vectors::<2>(&acc, buffers).map_err(|e| format!("TEXCOORD_{set}: {e}"))?;
            if uv.len() != n {
                return Err(format!(
                    "TEXCOORD_{set} has {} entries for {n} vertices",
                    uv.len()
                ));
            }
            texcoords.resize(set as usize + 1, None);
            texcoords[set as usize] = Some(uv);
        }
    }
    // Normals as the bent-normal frames need them: to the world frame by
    // the inverse transpose; unusable ones (zero, NaN) fall back to the face normal there.
    let normals = match accessor(gltf::Semantic::Normals) {
        Some(acc) => {
            let raw = read_vectors::<3>(&acc, buffers).map_err(|e| format!("NORMAL: {e}"))?;
            if raw.len() != n {
                return Err(format!("NORMAL has {} entries for {n} vertices", raw.len()));
            }
            let to_world = glam::Mat3::from_mat4(world).inverse().transpose();
            Some(
                raw.into_iter()
                    .map(|v| (to_world * Vec3::from(v)).normalize_or_zero())
                    .collect(),
            )
        }
        None => None,
    };
    // Tangents (xyz, handedness w) as the bent-normal frames need them: xyz
    // to the world frame like any surface direction, w flipped by a mirroring
    // transform. glTF ignores tangents without normals.
    let tangents = match (accessor(gltf::Semantic::Tangents), &normals) {
        (Some(acc), Some(_)) => {
            let raw = read_vectors::<4>(&acc, buffers).map_err(|e| format!("TANGENT: {e}"))?;
            if raw.len() != n {
                return Err(format!(
                    "TANGENT has {} entries for {n} vertices",
                    raw.len()
                ));
            }
            let linear = glam::Mat3::from_mat4(world);
            let flip = if linear.determinant() < 0.0 {
                -1.0
            } else {
                1.0
            };
            Some(
                raw.into_iter()
                    .map(|t| {
                        let xyz = (linear * Vec3::new(t[0], t[1], t[2])).normalize_or_zero();
                        let w = if t[3] < 0.0 { -flip } else { flip };
                        xyz.extend(w)
                    })
                    .collect(),
            )
        }
        _ => None,
    };
    let triangles = filter_triangles(&positions, raw, warnings);
    Ok(Some(Primitive {
        index: prim.index(),
        positions,
        normals,
        tangents,
        texcoords,
        triangles,
    }))
}

/// Turns an index stream of any triangle mode into a triangle list.
pub fn assemble_triangles(indices: &[u32], mode: Mode) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
        Mode::TriangleStrip => (2..indices.len())
            .map(|i| {
                // Every other triangle flips to keep the winding consistent.
                if i % 2 == 0 {
                    [indices[i - 2], indices[i - 1], indices[i]]
                } else {
                    [indices[i - 1], indices[i - 2], indices[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..indices.len())
            .map(|i| [indices[0], indices[i - 1], indices[i]])
            .collect(),
        _ => Vec::new(),
    }
}

/// Drops triangles with non-finite positions or (relatively) zero area.
pub(crate) fn filter_triangles(
    positions: &[Vec3],
    raw: Vec<[u32; 3]>,
    warnings: &mut LoadWarnings,
) -> Vec<[u32; 3]> {
    raw.into_iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                warnings.non_finite_triangles += 1;
                return false;
            }
            let cross = (b - a).cross(c - a).length();
            let scale = (b - a)
                .length_squared()
                .max((c - a).length_squared())
                .max((c - b).length_squared());
            // Area relative to the longest edge squared: slivers thinner than
            // ~1e-7 of their length have no usable normal in f32.
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || !(cross > 1e-7 * scale) {
                warnings.degenerate_triangles += 1;
                return false;
            }
            true
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_become_lists() {
        let idx = [0, 1, 2, 3, 4];
        assert_eq!(
            assemble_triangles(&idx, Mode::TriangleStrip),
            vec![[0, 1, 2], [2, 1, 3], [2, 3, 4]]
        );
        assert_eq!(
            assemble_triangles(&idx, Mode::TriangleFan),
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]
        );
        assert_eq!(
            assemble_triangles(&idx[..4], Mode::Triangles),
            vec![[0, 1, 2]]
        );
    }

    #[test]
    fn degenerate_and_nan_triangles_are_dropped_and_counted() {
        let p = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::new(f32::NAN, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
        ];
        let mut w = LoadWarnings::default();
        let kept = filter_triangles(&p, vec![[0, 1, 2], [0, 1, 3], [0, 1, 4], [0, 0, 2]], &mut w);
        assert_eq!(kept, vec![[0, 1, 2]]);
        assert_eq!(w.non_finite_triangles, 1);
        assert_eq!(w.degenerate_triangles, 2);
    }

    #[test]
    fn names_are_unique_and_file_safe() {
        let mut used = HashSet::new();
        assert_eq!(unique_name(&mut used, Some("a/b c"), 0), "a_b_c");
        assert_eq!(unique_name(&mut used, Some("a/b c"), 1), "a_b_c_1");
        assert_eq!(unique_name(&mut used, None, 7), "mesh7");
    }
}
