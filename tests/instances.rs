//! `--instances split|shared`: a mesh used by two nodes, one under a roof and
//! one in the open, baked with scene occluders. Split (the default there)
//! bakes one map per instance, and the baked glTF gives the second node its
//! own mesh entry (same accessors, own material and map); shared bakes one
//! map, as before, with its warning.

mod common;

use std::path::Path;

use common::{bake_cpu, stderr, write_instanced_scene as write_scene};
use serde_json::Value;

fn mean(exr: &Path) -> f64 {
    let (v, _, _) = aobake::io::maps::read_exr(exr).unwrap();
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
}

fn bake(input: &Path, out: &Path, extra: &[&str]) -> (Value, String) {
    let report = out.join("report.json");
    let mut args = vec![
        "--occluders",
        "scene",
        "--size",
        "64",
        "--report",
        report.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = bake_cpu(input, out, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
    (report, stderr(&o))
}

/// The report's objects as (name, nodes).
fn objects(report: &Value) -> Vec<(String, Vec<u64>)> {
    let objects = report["files"][0]["objects"].as_array().unwrap();
    objects
        .iter()
        .map(|o| {
            let nodes = o["instance"]["nodes"].as_array().unwrap();
            (
                o["name"].as_str().unwrap().to_string(),
                nodes.iter().map(|n| n.as_u64().unwrap()).collect(),
            )
        })
        .collect()
}

#[test]
fn split_bakes_each_instance_in_its_surroundings_and_shared_bakes_one() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_scene(dir.path());

    let split = dir.path().join("split");
    let (report, log) = bake(&input, &split, &[]);
    assert!(!log.contains("share the map"), "{log}");
    let objects = objects(&report);
    let names: Vec<&str> = objects.iter().map(|o| o.0.as_str()).collect();
    assert_eq!(names.len(), 3, "{objects:?}");
    assert!(names.contains(&"Floor") && names.contains(&"Floor.1") && names.contains(&"Roof"));
    let node_of = |name: &str| {
        let o = objects.iter().find(|o| o.0 == name).unwrap();
        assert_eq!(o.1.len(), 1, "{o:?}: one node per split map");
        o.1[0]
    };
    let (first, second) = (node_of("Floor"), node_of("Floor.1"));
    assert_eq!([first.min(second), first.max(second)], [0, 2]);
    let exr = |name: &str| split.join(format!("{name}.ao.exr"));
    for name in ["Floor", "Floor.1"] {
        for suffix in [".ao.exr", ".ao.png", ".coverage.png"] {
            assert!(
                split.join(format!("{name}{suffix}")).is_file(),
                "{name}{suffix}"
            );
        }
    }
    let name_of = |node: u64| if first == node { "Floor" } else { "Floor.1" };
    let (under_roof, open) = (mean(&exr(name_of(0))), mean(&exr(name_of(2))));
    println!("mean accessibility: under the roof {under_roof:.4}, in the open {open:.4}");
    assert!(
        open - under_roof > 0.05,
        "the instance under the roof ({under_roof:.3}) should be darker than the one in the open ({open:.3})"
    );

    // The baked glTF: the second instance's node has a mesh of its own that
    // shares the first's accessors, with its own material and map.
    let gltf: Value =
        serde_json::from_slice(&std::fs::read(split.join("scene.baked.gltf")).unwrap()).unwrap();
    let meshes = gltf["meshes"].as_array().unwrap();
    assert_eq!(meshes.len(), 3, "{:#}", gltf["meshes"]);
    let (m_first, m_second) = (
        gltf["nodes"][first as usize]["mesh"].as_u64().unwrap(),
        gltf["nodes"][second as usize]["mesh"].as_u64().unwrap(),
    );
    assert_eq!((m_first, m_second), (0, 2));
    let (p0, p2) = (&meshes[0]["primitives"][0], &meshes[2]["primitives"][0]);
    assert_eq!(p0["attributes"], p2["attributes"]);
    assert_eq!(p0["indices"], p2["indices"]);
    assert!(p0["attributes"].get("TEXCOORD_0").is_some(), "{p0}");
    let (mat0, mat2) = (
        p0["material"].as_u64().unwrap(),
        p2["material"].as_u64().unwrap(),
    );
    assert_ne!(mat0, mat2);
    let occ = |m: u64| gltf["materials"][m as usize]["occlusionTexture"].clone();
    let (o0, o2) = (occ(mat0), occ(mat2));
    assert_eq!(o0["texCoord"], o2["texCoord"]);
    let source =
        |o: &Value| gltf["textures"][o["index"].as_u64().unwrap() as usize]["source"].clone();
    assert_ne!(o0["index"], o2["index"]);
    assert_ne!(source(&o0), source(&o2));
    gltf::import(split.join("scene.baked.gltf")).unwrap();
    let accessors = gltf["accessors"].as_array().unwrap().len();

    // Shared: one map for the mesh, the first instance's, with the warning.
    let shared = dir.path().join("shared");
    let (report, log) = bake(&input, &shared, &["--instances", "shared"]);
    assert!(log.contains("share the map"), "{log}");
    let objects = self::objects(&report);
    assert_eq!(objects.len(), 2, "{objects:?}");
    let floor = objects.iter().find(|o| o.0 == "Floor").unwrap();
    assert_eq!(floor.1, vec![first, second]);
    assert!(!shared.join("Floor.1.ao.exr").exists());
    let (a, b) = (
        aobake::io::maps::read_exr(&exr("Floor")).unwrap().0,
        aobake::io::maps::read_exr(&shared.join("Floor.ao.exr"))
            .unwrap()
            .0,
    );
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    assert!(diff < 1e-6, "the first instance's map changed by {diff}");
    let gltf: Value =
        serde_json::from_slice(&std::fs::read(shared.join("scene.baked.gltf")).unwrap()).unwrap();
    assert_eq!(gltf["meshes"].as_array().unwrap().len(), 2);
    assert_eq!(gltf["nodes"][2]["mesh"], 0);
    // Nothing but the maps is added for the second instance.
    assert_eq!(gltf["accessors"].as_array().unwrap().len(), accessors);
}

/// With self occluders the default shares the map without a warning; an
/// explicit `split` still bakes one map per instance (same here: the
/// instances are not scaled).
#[test]
fn self_occluders_share_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_scene(dir.path());
    let out = dir.path().join("self");
    let o = bake_cpu(&input, &out, &["--size", "32"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("share the map"), "{}", stderr(&o));
    assert!(out.join("Floor.ao.exr").is_file());
    assert!(!out.join("Floor.1.ao.exr").exists());
    let o = bake_cpu(&input, &out, &["--size", "32", "--instances", "split"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!((mean(&out.join("Floor.ao.exr")) - mean(&out.join("Floor.1.ao.exr"))).abs() < 1e-4);
}
