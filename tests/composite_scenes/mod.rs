//! The synthetic scenes of `runtime_composite.rs` (boxes on a floor, a
//! staircase), written as GLB files into the test's temporary directory.
//! A module of their own to keep that test file under 600 lines.

use std::path::{Path, PathBuf};

use crate::common::{quad, write_glb, MeshSpec};
use glam::Vec3;

pub(crate) fn tmp_dir() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("runtime_composite");
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(crate) fn boxes_scene() -> PathBuf {
    let path = tmp_dir().join("boxes.glb");
    let mut meshes = Vec::new();
    let (mut p, mut i) = (Vec::new(), Vec::new());
    let r = 3.0;
    quad(
        &mut p,
        &mut i,
        Vec3::new(-r, 0.0, -r),
        Vec3::new(-r, 0.0, r),
        Vec3::new(r, 0.0, r),
        Vec3::new(r, 0.0, -r),
    );
    meshes.push(MeshSpec {
        name: "floor",
        positions: p,
        indices: i,
    });
    // Compound objects (two boxes in one mesh) bake the occlusion between
    // their parts into the map; separate objects occlude each other live.
    let groups: [(&'static str, &[(Vec3, Vec3)]); 3] = [
        (
            "group_a",
            &[
                (Vec3::new(-1.2, 0.0, -0.4), Vec3::new(-0.4, 0.8, 0.4)),
                (Vec3::new(-0.6, 0.0, 0.55), Vec3::new(-0.2, 0.3, 0.95)),
            ],
        ),
        (
            "box_b",
            &[(Vec3::new(-0.3, 0.0, -0.5), Vec3::new(0.3, 1.4, 0.1))],
        ),
        (
            "stack_c",
            &[
                (Vec3::new(0.5, 0.0, -0.2), Vec3::new(1.1, 0.5, 0.6)),
                (Vec3::new(0.55, 0.5, -0.15), Vec3::new(0.85, 0.9, 0.15)),
            ],
        ),
    ];
    for (name, boxes) in groups {
        let (mut p, mut i) = (Vec::new(), Vec::new());
        for &(lo, hi) in boxes {
            let (bp, bi) = crate::common::boxed(lo, hi, false);
            let base = p.len() as u32;
            p.extend(bp);
            i.extend(bi.iter().map(|k| k + base));
        }
        meshes.push(MeshSpec {
            name,
            positions: p,
            indices: i,
        });
    }
    write_glb(&path, &meshes);
    path
}

pub(crate) fn stairs_scene() -> PathBuf {
    let path = tmp_dir().join("stairs.glb");
    let (n, d, h, w) = (8, 0.3f32, 0.18f32, 1.2f32);
    let (mut p, mut i) = (Vec::new(), Vec::new());
    let v = Vec3::new;
    let (z0, z1) = (-w / 2.0, w / 2.0);
    for k in 0..n {
        let (x0, x1, y0, y1) = (
            k as f32 * d,
            (k + 1) as f32 * d,
            k as f32 * h,
            (k + 1) as f32 * h,
        );
        quad(
            &mut p,
            &mut i,
            v(x0, y1, z0),
            v(x0, y1, z1),
            v(x1, y1, z1),
            v(x1, y1, z0),
        ); // tread, +y
        quad(
            &mut p,
            &mut i,
            v(x0, y0, z0),
            v(x0, y0, z1),
            v(x0, y1, z1),
            v(x0, y1, z0),
        ); // riser, -x
        quad(
            &mut p,
            &mut i,
            v(x0, 0.0, z1),
            v(x1, 0.0, z1),
            v(x1, y1, z1),
            v(x0, y1, z1),
        ); // side, +z
        quad(
            &mut p,
            &mut i,
            v(x0, 0.0, z0),
            v(x0, y1, z0),
            v(x1, y1, z0),
            v(x1, 0.0, z0),
        ); // side, -z
    }
    let (xe, ye) = (n as f32 * d, n as f32 * h);
    quad(
        &mut p,
        &mut i,
        v(xe, 0.0, z0),
        v(xe, ye, z0),
        v(xe, ye, z1),
        v(xe, 0.0, z1),
    ); // back, +x
    quad(
        &mut p,
        &mut i,
        v(0.0, 0.0, z0),
        v(xe, 0.0, z0),
        v(xe, 0.0, z1),
        v(0.0, 0.0, z1),
    ); // bottom, -y
    let mut meshes = vec![MeshSpec {
        name: "stairs",
        positions: p,
        indices: i,
    }];
    let (mut p, mut i) = (Vec::new(), Vec::new());
    quad(
        &mut p,
        &mut i,
        v(-1.5, 0.0, -1.5),
        v(-1.5, 0.0, 1.5),
        v(3.5, 0.0, 1.5),
        v(3.5, 0.0, -1.5),
    );
    meshes.push(MeshSpec {
        name: "ground",
        positions: p,
        indices: i,
    });
    // A wall along the stairs' -z side, facing +z.
    let (mut p, mut i) = (Vec::new(), Vec::new());
    quad(
        &mut p,
        &mut i,
        v(-0.5, 0.0, z0 - 0.15),
        v(3.0, 0.0, z0 - 0.15),
        v(3.0, 2.0, z0 - 0.15),
        v(-0.5, 2.0, z0 - 0.15),
    );
    meshes.push(MeshSpec {
        name: "wall",
        positions: p,
        indices: i,
    });
    write_glb(&path, &meshes);
    path
}
