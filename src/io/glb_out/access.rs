//! Bounds-checked access to the raw glTF JSON, and the byte-level helpers
//! (GLB chunks, data URIs, percent coding, image sniffing) of the baked output.

use serde_json::{json, Value};

use super::{Doc, GlbError, Obj, B64};
use base64::Engine as _;

impl Doc<'_> {
    // ---- JSON access, every index bounds-checked ----

    pub(super) fn count(&self, key: &str) -> Result<usize, GlbError> {
        match self.root.get(key) {
            None => Ok(0),
            Some(Value::Array(a)) => Ok(a.len()),
            Some(_) => Err(self.invalid(format!("{key} is not an array"))),
        }
    }
    pub(super) fn obj(&self, key: &str, i: usize) -> Result<&Obj, GlbError> {
        let v = self.root.get(key).and_then(|a| a.get(i));
        let v = v.ok_or_else(|| self.invalid(format!("{key}[{i}] does not exist")))?;
        v.as_object()
            .ok_or_else(|| self.invalid(format!("{key}[{i}] is not an object")))
    }
    pub(super) fn obj_mut(&mut self, key: &str, i: usize) -> Result<&mut Obj, GlbError> {
        let e = self.invalid(format!("{key}[{i}] is not an object"));
        self.root
            .get_mut(key)
            .and_then(|a| a.get_mut(i))
            .and_then(Value::as_object_mut)
            .ok_or(e)
    }
    pub(super) fn primitives(&self, m: usize) -> Result<&Vec<Value>, GlbError> {
        let prims = self
            .obj("meshes", m)?
            .get("primitives")
            .and_then(Value::as_array);
        prims.ok_or_else(|| self.invalid(format!("meshes[{m}].primitives is missing")))
    }
    pub(super) fn prim(&self, m: usize, p: usize) -> Result<&Obj, GlbError> {
        let e = || self.invalid(format!("meshes[{m}].primitives[{p}] is not an object"));
        self.primitives(m)?
            .get(p)
            .and_then(Value::as_object)
            .ok_or_else(e)
    }
    pub(super) fn prim_mut(&mut self, m: usize, p: usize) -> Result<&mut Obj, GlbError> {
        let e = self.invalid(format!("meshes[{m}].primitives[{p}] is not an object"));
        let prims = self
            .root
            .get_mut("meshes")
            .and_then(|a| a.get_mut(m)?.get_mut("primitives"));
        prims
            .and_then(|a| a.get_mut(p))
            .and_then(Value::as_object_mut)
            .ok_or(e)
    }
    /// Appends `v` to the array `key` (created if absent; read() checked it is an array) and returns its index.
    pub(super) fn push(&mut self, key: &str, v: Value) -> usize {
        match self.root.entry(key).or_insert_with(|| json!([])) {
            Value::Array(a) => {
                a.push(v);
                a.len() - 1
            }
            _ => unreachable!("read() rejects a non-array {key}"),
        }
    }
    pub(super) fn uint(&self, o: &Obj, key: &str, at: &str) -> Result<Option<usize>, GlbError> {
        let Some(v) = o.get(key) else { return Ok(None) };
        let n = v.as_u64().and_then(|n| usize::try_from(n).ok());
        n.map(Some)
            .ok_or_else(|| self.invalid(format!("{at}.{key} is not a non-negative integer")))
    }
    pub(super) fn req(&self, o: &Obj, key: &str, at: &str) -> Result<usize, GlbError> {
        self.uint(o, key, at)?
            .ok_or_else(|| self.invalid(format!("{at}.{key} is missing")))
    }
}

/// One component, little-endian, as f64 (integers exactly).
pub(super) fn component(ctype: u32, b: &[u8]) -> f64 {
    match ctype {
        5120 => b[0] as i8 as f64,
        5121 => b[0] as f64,
        5122 => i16::from_le_bytes([b[0], b[1]]) as f64,
        5123 => u16::from_le_bytes([b[0], b[1]]) as f64,
        5125 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        _ => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    }
}

pub(super) fn align(v: &mut Vec<u8>, to: usize) {
    v.resize(v.len().next_multiple_of(to), 0);
}

/// Splits a GLB into its JSON chunk and its first BIN chunk.
pub(super) fn parse_glb(b: &[u8]) -> Result<(&[u8], Option<Vec<u8>>), String> {
    let word = |at: usize| u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]) as usize;
    if b.len() < 12 {
        return Err(format!(
            "truncated GLB: {} bytes, the header alone is 12",
            b.len()
        ));
    }
    if word(4) != 2 {
        return Err(format!("unsupported GLB version {}", word(4)));
    }
    let len = word(8);
    if len > b.len() {
        return Err(format!(
            "truncated GLB: the header says {len} bytes, the file has {}",
            b.len()
        ));
    }
    let (mut at, mut json, mut bin) = (12, None, None);
    while at < len {
        if len - at < 8 {
            return Err(format!(
                "truncated GLB: incomplete chunk header at byte {at}"
            ));
        }
        let (clen, ctype, start) = (word(at), word(at + 4), at + 8);
        if clen > len - start {
            return Err(format!(
                "truncated GLB: the chunk at byte {at} claims {clen} bytes, {} are left",
                len - start
            ));
        }
        let chunk = &b[start..start + clen];
        match (json.is_none(), ctype) {
            (true, 0x4E4F_534A) => json = Some(chunk),
            (true, _) => return Err("the first GLB chunk is not JSON".into()),
            (false, 0x004E_4942) if bin.is_none() => bin = Some(chunk.to_vec()),
            _ => {} // unknown chunks are skipped, as the spec says
        }
        at = start + clen;
    }
    Ok((json.ok_or("the GLB has no JSON chunk")?, bin))
}

/// Percent-encodes a file name for a relative glTF `uri` (RFC 3986 unreserved kept).
pub(super) fn uri_encode(name: &str) -> String {
    let mut out = String::new();
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

pub(super) fn is_data_uri(uri: &str) -> bool {
    uri.get(..5)
        .is_some_and(|s| s.eq_ignore_ascii_case("data:"))
}

pub(super) fn decode_data_uri(uri: &str) -> Option<Vec<u8>> {
    let (head, data) = uri[5..].split_once(',')?;
    if head.ends_with(";base64") {
        B64.decode(
            data.bytes()
                .filter(|c| !c.is_ascii_whitespace())
                .collect::<Vec<u8>>(),
        )
        .ok()
    } else {
        percent_decode(data.as_bytes())
    }
}

pub(super) fn percent_decode(s: &[u8]) -> Option<Vec<u8>> {
    let (mut out, mut i) = (Vec::with_capacity(s.len()), 0);
    while i < s.len() {
        if s[i] == b'%' {
            let hex = s
                .get(i + 1..i + 3)
                .filter(|h| h.iter().all(u8::is_ascii_hexdigit))?;
            out.push(u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            i += 3;
        } else {
            out.push(s[i]);
            i += 1;
        }
    }
    Some(out)
}

pub(super) fn sniff_mime(d: &[u8]) -> Option<&'static str> {
    match d {
        [0x89, b'P', b'N', b'G', ..] => Some("image/png"),
        [0xFF, 0xD8, 0xFF, ..] => Some("image/jpeg"),
        [b'R', b'I', b'F', b'F', _, _, _, _, b'W', b'E', b'B', b'P', ..] => Some("image/webp"),
        [0xAB, b'K', b'T', b'X', b' ', b'2', b'0', 0xBB, ..] => Some("image/ktx2"),
        _ => None,
    }
}
