//! The vertex-array half of the baked output: an unwrapped primitive gets new
//! vertex arrays (seams split vertices), so every attribute and morph target
//! is read back through its accessor (strided, normalized, sparse) and
//! written again in the new vertex order, next to the new TEXCOORD set.
//!
//! Why a file of its own: accessor decoding is the one part of the GLB writer
//! that is about binary layouts rather than the document's JSON.

use super::*;

impl Doc<'_> {
    /// Rebuilds a primitive's vertex arrays by `xref`, adds TEXCOORD_k and a triangle list.
    pub(super) fn unwrap_primitive(
        &mut self,
        m: usize,
        p: usize,
        xref: &[u32],
        uvs: &[[f32; 2]],
        indices: &[u32],
        k: u32,
    ) -> Result<(), GlbError> {
        let at = format!("meshes[{m}].primitives[{p}]");
        let n = xref.len();
        if n == 0 || n != uvs.len() || indices.is_empty() || !indices.len().is_multiple_of(3) {
            let (nu, ni) = (uvs.len(), indices.len());
            return Err(self.bake(format!(
                "{at}: {n} xref, {nu} uvs and {ni} indices do not make a triangle list"
            )));
        }
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
            return Err(self.bake(format!("{at}: index {bad} is out of range ({n} vertices)")));
        }
        let prim = self.prim(m, p)?;
        if prim
            .get("extensions")
            .and_then(|e| e.get("KHR_draco_mesh_compression"))
            .is_some()
        {
            return Err(self.bake(format!("{at} is Draco-compressed and cannot be rewritten")));
        }
        // attributes, then each morph target: (name, accessor) maps to rebuild
        let mut maps = vec![(
            format!("{at}.attributes"),
            prim.get("attributes").cloned().unwrap_or(json!({})),
        )];
        match prim.get("targets") {
            None => {}
            Some(Value::Array(t)) => maps.extend(
                t.iter()
                    .enumerate()
                    .map(|(i, t)| (format!("{at}.targets[{i}]"), t.clone())),
            ),
            Some(_) => return Err(self.invalid(format!("{at}.targets is not an array"))),
        }
        let mut done = HashMap::new(); // (old accessor, is POSITION) -> gathered one
        let mut rebuilt: Vec<Obj> = Vec::new(); // attributes, then the targets
        for (where_, map) in maps {
            let map = map
                .as_object()
                .ok_or_else(|| self.invalid(format!("{where_} is not an object")))?;
            let mut new = Obj::new();
            for (name, acc) in map {
                let at = format!("{where_}.{name}");
                let a = acc
                    .as_u64()
                    .ok_or_else(|| self.invalid(format!("{at} is not an accessor index")))?;
                let key = (a, name == "POSITION");
                let g = match done.get(&key) {
                    Some(&g) => g,
                    None => self.gather(a as usize, xref, key.1, &at)?,
                };
                done.insert(key, g);
                new.insert(name.clone(), json!(g));
            }
            rebuilt.push(new);
        }
        let uv_bytes: Vec<u8> = uvs.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.add_view(&uv_bytes, Some(ARRAY_BUFFER), None)?;
        let uv = self.push(
            "accessors",
            json!({"bufferView": view, "componentType": 5126, "count": n, "type": "VEC2"}),
        );
        // Sets must be contiguous: a primitive lacking a lower set gets the bake UVs there too.
        for j in 0..=k {
            rebuilt[0]
                .entry(format!("TEXCOORD_{j}"))
                .or_insert(json!(uv));
        }
        let idx_bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.add_view(&idx_bytes, Some(ELEMENT_ARRAY_BUFFER), None)?;
        let idx = json!({"bufferView": view, "componentType": 5125, "count": indices.len(), "type": "SCALAR"});
        let idx = self.push("accessors", idx);
        let prim = self.prim_mut(m, p)?;
        let targets: Vec<Value> = rebuilt.drain(1..).map(Value::Object).collect();
        prim.insert("attributes".into(), Value::Object(rebuilt.swap_remove(0)));
        if prim.contains_key("targets") {
            prim.insert("targets".into(), Value::Array(targets));
        }
        prim.insert("indices".into(), json!(idx));
        prim.insert("mode".into(), json!(4));
        Ok(())
    }

    /// New accessor, in its own bufferView, with the elements of accessor `a` picked by `xref`
    /// (honours byteOffset, byteStride and sparse; no bufferView means zeros).
    pub(super) fn gather(
        &mut self,
        a: usize,
        xref: &[u32],
        position: bool,
        at: &str,
    ) -> Result<usize, GlbError> {
        let acc = self
            .obj("accessors", a)
            .map_err(|_| self.invalid(format!("{at}: accessors[{a}] does not exist")))?;
        let aat = format!("accessors[{a}]");
        let ctype = self.req(acc, "componentType", &aat)?;
        let csize = match ctype {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            5125 | 5126 => 4,
            _ => return Err(self.invalid(format!("{aat}: bad componentType {ctype}"))),
        };
        let ty = acc.get("type").and_then(Value::as_str).unwrap_or_default();
        let comps = match ty {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" | "MAT2" => 4,
            "MAT3" => 9,
            "MAT4" => 16,
            _ => return Err(self.invalid(format!("{aat}: bad type {ty:?}"))),
        };
        let elem: usize = match (ty, csize) {
            ("MAT2", 1) => 8, // matrix columns are padded to 4 bytes
            ("MAT3", 1) => 12,
            ("MAT3", 2) => 24,
            _ => comps * csize,
        };
        let count = self.req(acc, "count", &aat)?;
        if let Some(bad) = xref.iter().find(|&&x| x as usize >= count) {
            return Err(self.bake(format!(
                "{at}: xref vertex {bad} is out of range ({count} vertices)"
            )));
        }
        let stride = elem.next_multiple_of(4); // vertex attribute elements are 4-byte aligned
        let mut out = vec![0u8; xref.len() * stride];
        if let Some(bv) = self.uint(acc, "bufferView", &aat)? {
            let (view, vstride) = self.view(bv, &aat)?;
            let (vstride, off) = (
                vstride.unwrap_or(elem),
                self.uint(acc, "byteOffset", &aat)?.unwrap_or(0),
            );
            let end = (count > 0).then(|| {
                vstride
                    .checked_mul(count - 1)?
                    .checked_add(off)?
                    .checked_add(elem)
            });
            if end.is_some_and(|e| e.is_none_or(|e| e > view.len())) {
                return Err(self.invalid(format!("{aat} runs past the end of bufferViews[{bv}]")));
            }
            for (dst, &x) in out.chunks_exact_mut(stride).zip(xref) {
                dst[..elem].copy_from_slice(&view[off + x as usize * vstride..][..elem]);
            }
        }
        if let Some(sparse) = acc.get("sparse") {
            let sat = format!("{aat}.sparse");
            let part = |key: &str| sparse.get(key).and_then(Value::as_object);
            let (Some(sp), Some(ind), Some(val)) =
                (sparse.as_object(), part("indices"), part("values"))
            else {
                return Err(self.invalid(format!("{sat} needs indices and values")));
            };
            let n = self.req(sp, "count", &sat)?;
            let ictype = self.req(ind, "componentType", &sat)?;
            let isize = match ictype {
                5121 => 1,
                5123 => 2,
                5125 => 4,
                _ => return Err(self.invalid(format!("{sat}.indices: bad componentType {ictype}"))),
            };
            let (ib, vb) = (
                self.sparse_part(ind, n, isize, &sat)?,
                self.sparse_part(val, n, elem, &sat)?,
            );
            let mut subst = HashMap::new(); // element index -> its value in `vb`
            for (j, i) in ib
                .chunks_exact(isize)
                .map(|b| component(ictype as u32, b) as usize)
                .enumerate()
            {
                if i >= count {
                    return Err(self.invalid(format!("{sat}: index {i} >= count {count}")));
                }
                subst.insert(i, &vb[j * elem..][..elem]);
            }
            for (dst, x) in out.chunks_exact_mut(stride).zip(xref) {
                if let Some(v) = subst.get(&(*x as usize)) {
                    dst[..elem].copy_from_slice(v);
                }
            }
        }
        let mut new = acc.clone();
        let bounds = (position || new.contains_key("min") || new.contains_key("max"))
            && !ty.starts_with("MAT");
        for key in ["sparse", "byteOffset", "min", "max"] {
            new.shift_remove(key);
        }
        if bounds {
            let (mut lo, mut hi) = (vec![f64::INFINITY; comps], vec![f64::NEG_INFINITY; comps]);
            for e in out.chunks_exact(stride) {
                for c in 0..comps {
                    let v = component(ctype as u32, &e[c * csize..]);
                    (lo[c], hi[c]) = (lo[c].min(v), hi[c].max(v));
                }
            }
            let num = |v: f64| {
                if ctype == 5126 {
                    json!(v)
                } else {
                    json!(v as i64)
                }
            };
            new.insert("min".into(), lo.into_iter().map(num).collect());
            new.insert("max".into(), hi.into_iter().map(num).collect());
        }
        let view = self.add_view(&out, Some(ARRAY_BUFFER), (stride != elem).then_some(stride))?;
        new.insert("bufferView".into(), json!(view));
        new.insert("count".into(), json!(xref.len()));
        Ok(self.push("accessors", Value::Object(new)))
    }

    /// The `n * each` bytes of a sparse `indices` or `values` part.
    pub(super) fn sparse_part(
        &self,
        o: &Obj,
        n: usize,
        each: usize,
        sat: &str,
    ) -> Result<&[u8], GlbError> {
        let (view, _) = self.view(self.req(o, "bufferView", sat)?, sat)?;
        let off = self.uint(o, "byteOffset", sat)?.unwrap_or(0);
        let bytes = n
            .checked_mul(each)
            .and_then(|len| view.get(off..)?.get(..len));
        bytes.ok_or_else(|| self.invalid(format!("{sat} runs past the end of its bufferView")))
    }

    /// The bytes of bufferView `bv` (in the merged BIN) and its byteStride.
    pub(super) fn view(&self, bv: usize, at: &str) -> Result<(&[u8], Option<usize>), GlbError> {
        let missing = |_| self.invalid(format!("{at}: bufferViews[{bv}] does not exist"));
        let v = self.obj("bufferViews", bv).map_err(missing)?;
        let vat = format!("bufferViews[{bv}]");
        if v.get("extensions")
            .and_then(|e| e.get("EXT_meshopt_compression"))
            .is_some()
        {
            return Err(self.bake(format!(
                "{at}: {vat} is meshopt-compressed and cannot be rewritten"
            )));
        }
        let off = self.uint(v, "byteOffset", &vat)?.unwrap_or(0);
        let end = off.checked_add(self.req(v, "byteLength", &vat)?);
        let bytes = end.and_then(|end| self.bin.get(off..end));
        let bytes = bytes.ok_or_else(|| self.invalid(format!("{vat} is out of range")))?;
        Ok((bytes, self.uint(v, "byteStride", &vat)?))
    }

    /// Appends `data` to the BIN (8-byte aligned) as a new bufferView.
    pub(super) fn add_view(
        &mut self,
        data: &[u8],
        target: Option<u32>,
        stride: Option<usize>,
    ) -> Result<usize, GlbError> {
        align(&mut self.bin, 8);
        if self.bin.len() + data.len() > MAX_GLB {
            return Err(self.invalid("the output would exceed the 4 GiB GLB limit"));
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": data.len()});
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(data);
        Ok(self.push("bufferViews", v))
    }
}
