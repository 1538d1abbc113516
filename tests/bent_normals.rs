//! `--bent-normals` end to end: a floor beside a long wall, baked in its own
//! UVs (u along +x, v down the texture along −y), so that every texel's world
//! position is known. The object-space map is checked against quadrature of
//! ∫ V ω (n·ω) dω at texels across the floor (within 1.5°, unit length), and
//! the tangent-space map against it: with these UVs MikkTSpace's frame is
//! (+x, +y, +z), so the two maps must agree (glTF's +Y up the texture).

mod common;

use std::path::Path;

use glam::{DVec3, Vec3};

const SIZE: usize = 32;

/// Two meshes, floor and wall, each with its own UVs.
fn write_scene(path: &Path) {
    write_scene_with_floor_uvs(path, vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);
}

/// The scene with the floor's corners (0, −0.5), (0.95, −0.5), (0.95, 0.5), (0, 0.5) at `floor_uvs`.
fn write_scene_with_floor_uvs(path: &Path, floor_uvs: Vec<[f32; 2]>) {
    let quad = [0, 1, 2, 0, 2, 3];
    common::write_gltf_with_uvs(
        path,
        &[
            // Floor: x 0..0.95, y −0.5..0.5, z = 0, facing +z; uv = (x / 0.95, 0.5 − y).
            common::UvMeshSpec {
                name: "floor",
                positions: vec![
                    [0.0, -0.5, 0.0],
                    [0.95, -0.5, 0.0],
                    [0.95, 0.5, 0.0],
                    [0.0, 0.5, 0.0],
                ],
                uvs: floor_uvs,
                indices: quad.to_vec(),
            },
            // Wall: the plane x = 1, |y| ≤ 20, 0 ≤ z ≤ 2, facing −x.
            common::UvMeshSpec {
                name: "wall",
                positions: vec![
                    [1.0, -20.0, 0.0],
                    [1.0, -20.0, 2.0],
                    [1.0, 20.0, 2.0],
                    [1.0, 20.0, 0.0],
                ],
                uvs: vec![[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
                indices: quad.to_vec(),
            },
        ],
    );
}

fn read_rgb_exr(path: &Path) -> Vec<Vec3> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![Vec3::ZERO; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<Vec3>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = Vec3::new(r, g, b)
        },
    )
    .unwrap();
    img.layer_data.channel_data.pixels.1
}

fn read_mask(path: &Path) -> Vec<bool> {
    let m = image::open(path).unwrap().to_luma8();
    m.pixels().map(|p| p.0[0] > 0).collect()
}

/// The normalised ∫ V ω (n·ω) dω over the hemisphere of +z at `p`, V = 0
/// where the ray meets the wall, by midpoint quadrature in (θ, φ).
fn quadrature(p: DVec3) -> DVec3 {
    let (nt, np) = (400, 800);
    let mut sum = DVec3::ZERO;
    for i in 0..nt {
        let theta = (i as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
        for j in 0..np {
            let phi = (j as f64 + 0.5) / np as f64 * std::f64::consts::TAU;
            let w = DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            let blocked = w.x > 0.0 && {
                let hit = p + (1.0 - p.x) / w.x * w;
                hit.z <= 2.0 && hit.y.abs() <= 20.0
            };
            if !blocked {
                sum += w * theta.cos() * theta.sin();
            }
        }
    }
    sum.normalize()
}

fn bake(scene: &Path, out: &Path, space: &str) -> (Vec<Vec3>, Vec<bool>) {
    let o = common::bake_cpu(
        scene,
        out,
        &[
            "--size",
            &SIZE.to_string(),
            "--texcoord",
            "0",
            "--occluders",
            "scene",
            "--max-distance",
            "inf",
            "--bent-normals",
            "--bent-space",
            space,
            "--no-glb",
        ],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let s = common::stderr(&o);
    assert!(
        s.contains(&format!("bent normals ({space} space): 2 maps")),
        "{s}"
    );
    assert!(out.join("floor.bent.png").is_file());
    (
        read_rgb_exr(&out.join("floor.bent.exr")),
        read_mask(&out.join("floor.coverage.png")),
    )
}

#[test]
fn floor_beside_a_wall_matches_quadrature_in_both_frames() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("floor-wall.gltf");
    write_scene(&scene);
    let (object, covered) = bake(&scene, &dir.path().join("object"), "object");
    let (tangent, _) = bake(&scene, &dir.path().join("tangent"), "tangent");
    let mut checked = 0;
    let mut worst = 0.0f64;
    for j in (2..SIZE).step_by(7) {
        for i in (1..SIZE).step_by(5) {
            let k = j * SIZE + i;
            if !covered[k] {
                continue;
            }
            let (u, v) = (
                (i as f64 + 0.5) / SIZE as f64,
                (j as f64 + 0.5) / SIZE as f64,
            );
            let p = DVec3::new(0.95 * u, 0.5 - v, 0.0);
            let exact = quadrature(p);
            let got = object[k];
            assert!((got.length() - 1.0).abs() < 1e-4, "not unit at {p}: {got}");
            let err = got
                .as_dvec3()
                .dot(exact)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            worst = worst.max(err);
            assert!(
                err < 1.5,
                "texel {i},{j} at {p}: {got} vs {exact} ({err:.2}°)"
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "{checked} texels checked");
    eprintln!("{checked} texels, worst {worst:.3}°");
    // The tangent frame of these UVs is the world's: the maps agree everywhere.
    let differ = (0..SIZE * SIZE)
        .filter(|&k| covered[k] && (tangent[k] - object[k]).length() > 1e-4)
        .count();
    assert_eq!(differ, 0, "texels where the tangent-space map differs");
    // Away from the wall the floor leans away from it (−x), near it more so.
    let near = object[(SIZE / 2) * SIZE + SIZE - 2];
    let far = object[(SIZE / 2) * SIZE + 1];
    assert!(near.x < far.x && far.x < 0.0, "near {near}, far {far}");
}

/// The floor with its UVs turned and mirrored (u along +y, v along +x):
/// MikkTSpace's tangent is then +y and its bitangent (up the texture, −v)
/// −x, so the tangent-space vector of world (x, y, z) is (y, −x, z).
#[test]
fn turned_uvs_turn_the_tangent_frame() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("turned.gltf");
    write_scene_with_floor_uvs(&scene, vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]);
    let (object, covered) = bake(&scene, &dir.path().join("object"), "object");
    let (tangent, _) = bake(&scene, &dir.path().join("tangent"), "tangent");
    let mut bent = 0;
    for k in (0..SIZE * SIZE).filter(|&k| covered[k]) {
        let o = object[k];
        let expected = Vec3::new(o.y, -o.x, o.z);
        assert!(
            (tangent[k] - expected).length() < 1e-4,
            "texel {k}: tangent {} vs {expected} (object {o})",
            tangent[k]
        );
        bent += (o.x.abs() > 0.05) as usize;
    }
    assert!(bent > SIZE * SIZE / 4, "{bent} texels lean");
}
