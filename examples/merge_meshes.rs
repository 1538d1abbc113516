//! Merges every mesh instance of a glTF's default scene into one mesh with
//! one primitive (world positions, the file's own vertex sharing kept), for
//! the dense single-mesh benchmark cases: a scene of many small meshes baked
//! as one object is what a lightmapper sees in a level.
//!
//!     cargo run --release --example merge_meshes -- IN.glb [IN2.glb ...] OUT.glb
//!
//! Several inputs are placed side by side along +x (each shifted past the
//! previous one's bounds), so a large test mesh can be made of shared models.

use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let Some((output, inputs)) = args.split_last().filter(|(_, i)| !i.is_empty()) else {
        anyhow::bail!("usage: merge_meshes IN.glb [IN2.glb ...] OUT.glb");
    };
    let (mut positions, mut indices): (Vec<[f32; 3]>, Vec<u32>) = (Vec::new(), Vec::new());
    let (mut meshes, mut next_x) = (0, f32::NEG_INFINITY);
    for input in inputs {
        let scene = aobake::stages::load::load(input)?;
        meshes += scene.objects.len();
        // Side by side: this model's min x just past the previous one's max x.
        let shift = if next_x.is_finite() {
            next_x - scene.bounds.min.x + 0.1 * scene.bounds.diagonal()
        } else {
            0.0
        };
        for object in &scene.objects {
            for k in 0..object.instances.len() {
                let rel = object.instance_from_first(k);
                for p in &object.primitives {
                    let base = positions.len() as u32;
                    positions.extend(p.positions.iter().map(|&q| {
                        let w = rel.transform_point3(q);
                        [w.x + shift, w.y, w.z]
                    }));
                    indices.extend(p.triangles.iter().flatten().map(|&i| base + i));
                }
            }
        }
        next_x = scene.bounds.max.x + shift;
    }
    let input = &inputs[0];
    let mut bin: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let pos_len = bin.len();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in &positions {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let name = input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("merged");
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": "aobake examples/merge_meshes"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": format!("{name}-merged"), "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos_len, "target": 34962},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": bin.len() - pos_len, "target": 34963}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": indices.len(), "type": "SCALAR"}
        ]
    });
    let mut json = serde_json::to_vec(&json)?;
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    std::fs::write(output, out)?;
    eprintln!(
        "{}: {} triangles, {} vertices from {} meshes",
        output.display(),
        indices.len() / 3,
        positions.len(),
        meshes
    );
    Ok(())
}
