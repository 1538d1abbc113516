//! Baked outputs pass the Khronos glTF-Validator with zero errors, for GLB and
//! .gltf inputs and the options that change the document (--vertex-ao,
//! --texcoord, scene occluders, one map per mesh instance, --bent-normals, --high). Needs `node` and the validator installed in
//! scripts/gltf-validator (`npm ci --prefix scripts/gltf-validator`, as
//! `.ci/run` does); without them the test is reported as ignored.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn shared(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets")
        .join(rel)
}

fn bake(input: &Path, out: &Path, extra: &[&str]) -> PathBuf {
    let mut args = vec![
        "bake".to_string(),
        input.display().to_string(),
        "-o".into(),
        out.display().to_string(),
        "--backend".into(),
        "cpu".into(),
        "--size".into(),
        "64".into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let o = Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args(&args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}: {}",
        input.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    let stem = input.file_stem().unwrap().to_str().unwrap();
    let ext = input.extension().unwrap().to_str().unwrap();
    out.join(format!("{stem}.baked.{ext}"))
}

#[test]
#[cfg_attr(
    not(gltf_validator),
    ignore = "glTF-Validator not installed in scripts/gltf-validator"
)]
fn baked_outputs_pass_the_khronos_validator() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let outputs = [
        bake(&shared("duck/Duck.glb"), &d("duck"), &["--vertex-ao"]),
        bake(&shared("box-textured/BoxTextured.glb"), &d("box"), &[]),
        bake(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cornell-box/cornell-box.glb"),
            &d("cornell"),
            &["--occluders", "scene", "--vertex-ao"],
        ),
        bake(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/lantern/lantern.glb"),
            &d("lantern"),
            &[],
        ),
        bake(
            &shared("uv2-box-texcoords/original/boxTexcoords.gltf"),
            &d("gltf"),
            &[],
        ),
        bake(
            &shared("uv2-box-texcoords/original/boxTexcoords.gltf"),
            &d("gltf-set1"),
            &["--texcoord", "1", "--vertex-ao"],
        ),
        bake(
            &shared("sample-room/sample-room.glb"),
            &d("room"),
            &["--vertex-ao"],
        ),
        // The bent-normal map, linked from the materials' extras, of a
        // high-to-low bake (the duck from itself: the glTF written is the low one).
        bake(
            &shared("duck/Duck.glb"),
            &d("duck-bent"),
            &[
                "--bent-normals",
                "--bent-rays",
                "16",
                "--high",
                shared("duck/Duck.glb").to_str().unwrap(),
            ],
        ),
        // --instances split (the default with scene occluders): a mesh entry,
        // materials, maps and `_AO` accessors per extra instance.
        bake(
            &common::write_instanced_scene(dir.path()),
            &d("instances"),
            &["--occluders", "scene", "--vertex-ao"],
        ),
    ];
    // .gltf in, .gltf + .bin out.
    assert!(
        outputs[4].extension().unwrap() == "gltf" && d("gltf/boxTexcoords.baked.bin").is_file()
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/gltf-validator/validate.js");
    let o = Command::new("node")
        .arg(script)
        .args(&outputs)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    let mut checked = 0;
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let (errors, warnings) = (
            v["errors"].as_u64().unwrap(),
            v["warnings"].as_u64().unwrap(),
        );
        println!("{}: {errors} errors, {warnings} warnings", v["file"]);
        assert_eq!(errors, 0, "{}", serde_json::to_string_pretty(&v).unwrap());
        checked += 1;
    }
    assert_eq!(
        checked,
        outputs.len(),
        "validator output: {text}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success());
}

/// `--vertex-ao` writes one `_AO` value in [0, 1] per vertex of every baked primitive.
#[test]
fn vertex_ao_is_one_value_per_vertex_in_unit_range() {
    let dir = tempfile::tempdir().unwrap();
    let glb = bake(&shared("duck/Duck.glb"), dir.path(), &["--vertex-ao"]);
    let (doc, buffers, _) = gltf::import(&glb).unwrap();
    let mut prims = 0;
    for mesh in doc.meshes() {
        for p in mesh.primitives() {
            let pos = p.get(&gltf::Semantic::Positions).unwrap();
            let ao = p
                .attributes()
                .find(|(s, _)| matches!(s, gltf::Semantic::Extras(n) if n == "AO"))
                .map(|(_, a)| a)
                .expect("_AO attribute");
            assert_eq!(ao.count(), pos.count());
            let view = ao.view().unwrap();
            let data = &buffers[view.buffer().index()].0;
            let start = view.offset() + ao.offset();
            let values: Vec<f32> = data[start..start + 4 * ao.count()]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            assert!(
                values.iter().all(|v| (0.0..=1.0).contains(v)),
                "values outside [0,1]"
            );
            let mean = values.iter().sum::<f32>() / values.len() as f32;
            // The duck occludes itself somewhere, and is mostly open.
            assert!(values.iter().any(|&v| v < 0.9) && mean > 0.5, "mean {mean}");
            prims += 1;
        }
    }
    assert!(prims > 0);
}
