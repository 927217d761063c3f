//! Mesh loaders: PLY (ascii, binary little/big endian, tristrips, truncation) and OBJ round
//! trips written to a temp dir, and the real meshes in ../shared/scenes.
use glam::Vec3;
use irrgrad::scene::{self, ply, SceneError};
use std::time::Instant;

mod common;
use common::{ascii_ply, shared_scenes as shared};

const QUAD: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];

fn ply_header(format: &str, double: bool, faces: usize) -> Vec<u8> {
    let t = if double { "double" } else { "float" };
    format!(
        "ply\nformat {format} 1.0\nelement vertex 4\nproperty {t} x\nproperty {t} y\nproperty {t} z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty short flags\nelement face {faces}\nproperty uchar junk\nproperty list uint8 uint16 vertex_index\nelement extra 2\nproperty int a\nproperty list uchar int b\nend_header\n"
    )
    .into_bytes()
}

/// A binary PLY of the unit quad (one 4-gon face + one triangle), with unknown properties and
/// elements in the way.
fn binary_ply(big: bool, double: bool) -> Vec<u8> {
    let mut b = ply_header(if big { "binary_big_endian" } else { "binary_little_endian" }, double, 2);
    macro_rules! put {
        ($v:expr) => {
            if big {
                b.extend_from_slice(&$v.to_be_bytes())
            } else {
                b.extend_from_slice(&$v.to_le_bytes())
            }
        };
    }
    for v in QUAD {
        for c in v {
            if double {
                put!(c as f64)
            } else {
                put!(c)
            }
        }
        for c in [0f32, 0.0, 1.0] {
            put!(c);
        }
        put!(7i16);
    }
    b.push(9);
    b.push(4);
    for i in [0u16, 1, 2, 3] {
        put!(i);
    }
    b.push(9);
    b.push(3);
    for i in [3u16, 2, 1] {
        put!(i);
    }
    for _ in 0..2 {
        put!(1i32);
        b.push(1);
        put!(5i32);
    }
    b
}

#[test]
fn ply_ascii_and_binary_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let expect = vec![[0, 1, 2], [0, 2, 3], [3, 2, 1]];
    for (name, bytes) in [
        ("le.ply", binary_ply(false, false)),
        ("be.ply", binary_ply(true, false)),
        ("le64.ply", binary_ply(false, true)),
        ("be64.ply", binary_ply(true, true)),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        let m = ply::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(m.positions, QUAD.map(Vec3::from).to_vec(), "{name}");
        assert_eq!(m.indices, expect, "{name}");
        assert_eq!(m.normals, Some(vec![Vec3::Z; 4]), "{name}");
        // Truncated: every prefix that cuts the body must fail with the path in the message.
        let cut = dir.path().join(format!("cut-{name}"));
        std::fs::write(&cut, &bytes[..bytes.len() - 6]).unwrap();
        match ply::load(&cut) {
            Err(SceneError::Mesh { path, message }) => {
                assert!(path.contains("cut-") && message.contains("truncated"), "{message}")
            }
            r => panic!("{name}: truncated file accepted: {r:?}"),
        }
    }
    let path = dir.path().join("a.ply");
    std::fs::write(&path, ascii_ply(&QUAD, &[&[0, 1, 2, 3], &[3, 2, 1]])).unwrap();
    let m = ply::load(&path).unwrap();
    assert_eq!((m.positions.len(), m.indices.clone(), m.normals.is_none()), (4, expect, true));
    std::fs::write(&path, ascii_ply(&QUAD, &[&[0, 1, 4]])).unwrap();
    let e = ply::load(&path).unwrap_err().to_string();
    assert!(e.contains("a.ply") && e.contains("out of range"), "{e}");
    let text = ascii_ply(&QUAD, &[&[0, 1, 2, 3]]);
    std::fs::write(&path, &text[..text.len() - 12]).unwrap();
    let e = ply::load(&path).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
}

#[test]
fn ply_tristrips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("strip.ply");
    let mut text = String::from("ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n");
    for i in 0..6 {
        text += &format!("{} {} 0\n", i / 2, i % 2);
    }
    // Strip 0 1 2 3, restart, strip 2 3 4 5 ending in a repeated vertex (degenerate, dropped).
    text += "10 0 1 2 3 -1 2 3 4 5 5\n";
    std::fs::write(&path, text).unwrap();
    let m = ply::load(&path).unwrap();
    assert_eq!(m.indices, vec![[0, 1, 2], [2, 1, 3], [2, 3, 4], [4, 3, 5]]);
}

#[test]
fn obj_loads_triangulated() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("q.obj");
    std::fs::write(&path, "mtllib nothere.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\no second\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 5 6 7\n").unwrap();
    let m = irrgrad::scene::obj::load(&path).unwrap();
    assert_eq!(m.positions.len(), 7);
    assert_eq!(m.indices.len(), 3);
    assert!(m.indices.iter().flatten().all(|&i| (i as usize) < m.positions.len()));
    assert_eq!(m.positions[m.indices[2][0] as usize], Vec3::new(0.0, 0.0, 1.0));
    assert!(irrgrad::scene::obj::load(&dir.path().join("missing.obj")).is_err());
}

#[test]
fn shared_meshes() {
    let Some(dir) = shared() else { return };
    for (file, tris) in [
        ("stanford-bunny/bunny.ply", 69_451),
        ("stanford-bunny/stanford-bunny.obj", 69_451),
        ("utah-teapot/teapot.ply", 2_256),
        ("utah-teapot/teapot.obj", 6_320),
        ("spot/spot.obj", 5_856),
        ("stanford-dragon/dragon_vrip.ply.gz", 871_414),
    ] {
        let t = Instant::now();
        let s = scene::load(&dir.join(file)).unwrap_or_else(|e| panic!("{e}"));
        eprintln!("{file}: {} triangles in {:.3} s", s.triangle_count(), t.elapsed().as_secs_f64());
        assert_eq!(s.triangle_count(), tris, "{file}");
    }
}
