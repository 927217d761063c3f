//! Computed vertex normals (`scene::normals`): analytic shapes, creases, the opt-outs.
use glam::Vec3;
use irrgrad::scene::normals::{self, NormalMode, NormalOptions};
use irrgrad::scene::{pbrt, Geometry, TriangleMesh};
use std::path::Path;

/// A unit UV sphere with shared vertices (poles and the seam welded), wound outward.
fn sphere(rings: u32, segments: u32) -> TriangleMesh {
    let mut positions = vec![Vec3::Z];
    for j in 1..rings {
        let theta = std::f32::consts::PI * j as f32 / rings as f32;
        for i in 0..segments {
            let phi = std::f32::consts::TAU * i as f32 / segments as f32;
            positions.push(Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
        }
    }
    positions.push(-Vec3::Z);
    let south = positions.len() as u32 - 1;
    let v = |j: u32, i: u32| 1 + (j - 1) * segments + i % segments;
    let mut indices = Vec::new();
    for i in 0..segments {
        indices.push([0, v(1, i), v(1, i + 1)]);
        indices.push([south, v(rings - 1, i + 1), v(rings - 1, i)]);
    }
    for j in 1..rings - 1 {
        for i in 0..segments {
            indices.push([v(j, i), v(j + 1, i), v(j + 1, i + 1)]);
            indices.push([v(j, i), v(j + 1, i + 1), v(j, i + 1)]);
        }
    }
    TriangleMesh { positions, indices, normals: None, flip_orientation: false, ..Default::default() }
}

/// The unit cube [0,1]³ with 8 shared vertices and 12 outward triangles.
fn cube() -> TriangleMesh {
    let positions = (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let indices = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    TriangleMesh { positions, indices, normals: None, flip_orientation: false, ..Default::default() }
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn the_cube_is_wound_outward() {
    let m = cube();
    for t in &m.indices {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let centre = (a + b + c) / 3.0 - Vec3::splat(0.5);
        assert!((b - a).cross(c - a).dot(centre) > 0.0, "{t:?}");
    }
}

#[test]
fn a_sphere_gets_radial_normals() {
    let mut m = sphere(24, 48);
    assert!(normals::complete(&mut m, &NormalOptions::default()));
    let ns = m.normals.as_ref().unwrap();
    assert_eq!(ns.len(), m.positions.len(), "a smooth sphere splits no vertex");
    let worst = m.positions.iter().zip(ns).map(|(p, n)| angle_deg(*p, *n)).fold(0.0f32, f32::max);
    // Each vertex's ring of faces is symmetric about the radial direction up to the latitude
    // spacing: the angle-weighted normal is radial to within a small fraction of a degree.
    assert!(worst < 0.3, "worst normal {worst}° from radial");
    // Face normals are 3.75°–7.5° apart here, so these are not face normals.
    let faces = m.indices.iter().map(|t| {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        (b - a).cross(c - a)
    });
    assert!(faces.zip(&m.indices).any(|(f, t)| angle_deg(f, ns[t[0] as usize]) > 1.0));
}

#[test]
fn reversed_orientation_gives_inward_normals() {
    let mut m = sphere(12, 24);
    m.flip_orientation = true;
    assert!(normals::complete(&mut m, &NormalOptions::default()));
    let ns = m.normals.unwrap();
    assert!(m.positions.iter().zip(&ns).all(|(p, n)| p.dot(*n) < -0.99));
}

#[test]
fn the_cube_keeps_its_face_normals_at_a_60_degree_crease() {
    let mut m = cube();
    let before = m.clone();
    assert!(!normals::complete(&mut m, &NormalOptions::default()));
    assert_eq!(m, before, "a flat mesh is left untouched (no normals, no split vertices)");
    assert!(normals::smooth(&before, 89.0).is_none());
}

#[test]
fn angle_weighting_makes_cube_corners_diagonal() {
    // Above 90° nothing is a crease: every corner meets three faces, one of which is split
    // into two triangles there. Angle weights give each face 90° whatever its triangulation,
    // so the normal is the diagonal; plain averaging would lean towards the split face.
    let mut m = cube();
    assert!(normals::complete(&mut m, &NormalOptions { crease_degrees: 100.0, ..Default::default() }));
    let ns = m.normals.unwrap();
    assert_eq!(ns.len(), 8);
    for (p, n) in m.positions.iter().zip(&ns) {
        let diagonal = *p - Vec3::splat(0.5);
        assert!(angle_deg(diagonal, *n) < 0.05, "{p}: {n}");
    }
}

#[test]
fn a_crease_splits_the_ridge_of_a_roof() {
    // Two quads meeting along x = 0 at a 40° bend.
    let s = (20f32).to_radians();
    let positions = vec![
        Vec3::new(-1.0, -s.tan(), 0.0),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, -s.tan(), 0.0),
        Vec3::new(-1.0, -s.tan(), 1.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, -s.tan(), 1.0),
    ];
    let indices = vec![[0, 3, 4], [0, 4, 1], [1, 4, 5], [1, 5, 2]];
    let roof = TriangleMesh { positions, indices, normals: None, flip_orientation: false, ..Default::default() };
    // Smooth across the ridge at 60°: ridge normals are the bisector (+y).
    let mut m = roof.clone();
    assert!(normals::complete(&mut m, &NormalOptions::default()));
    let ns = m.normals.unwrap();
    assert_eq!(ns.len(), 6);
    assert!(angle_deg(ns[1], Vec3::Y) < 0.05 && angle_deg(ns[4], Vec3::Y) < 0.05, "{:?}", ns);
    // A 30° crease keeps the 40° ridge: the mesh stays flat-shaded.
    let mut m = roof.clone();
    assert!(!normals::complete(&mut m, &NormalOptions { crease_degrees: 30.0, ..Default::default() }));
    assert!(m.normals.is_none());
    // Face mode never computes.
    let mut m = roof;
    assert!(!normals::complete(&mut m, &NormalOptions { mode: NormalMode::Face, ..Default::default() }));
}

#[test]
fn a_crease_splits_vertices_where_smooth_and_sharp_meet() {
    // A cylinder side (smooth) with a cap (sharp at 90°): the rim vertices split in two.
    let n = 32;
    let mut positions = Vec::new();
    for i in 0..n {
        let phi = std::f32::consts::TAU * i as f32 / n as f32;
        positions.push(Vec3::new(phi.cos(), phi.sin(), 0.0));
        positions.push(Vec3::new(phi.cos(), phi.sin(), 1.0));
    }
    positions.push(Vec3::new(0.0, 0.0, 1.0));
    let centre = 2 * n;
    let mut indices = Vec::new();
    for i in 0..n {
        let (a, b, c, d) = (2 * i, 2 * i + 1, (2 * i + 2) % (2 * n), (2 * i + 3) % (2 * n));
        indices.push([a, c, d]);
        indices.push([a, d, b]);
        indices.push([b, d, centre]);
    }
    let mesh = TriangleMesh { positions, indices, normals: None, flip_orientation: false, ..Default::default() };
    let mut m = mesh.clone();
    assert!(normals::complete(&mut m, &NormalOptions::default()));
    let ns = m.normals.as_ref().unwrap();
    assert_eq!(m.positions.len(), mesh.positions.len() + n as usize, "each top rim vertex splits once");
    for t in &m.indices {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        for &v in t {
            let (p, nv) = (m.positions[v as usize], ns[v as usize]);
            if face.z > 0.99 {
                assert!(angle_deg(nv, Vec3::Z) < 0.05, "cap corner {p}: {nv}");
            } else {
                assert!(angle_deg(nv, Vec3::new(p.x, p.y, 0.0)) < 0.1, "side corner {p}: {nv}");
            }
        }
    }
}

fn parse(text: &str) -> irrgrad::scene::SceneDescription {
    pbrt::parse_str(text, Path::new("test.pbrt")).unwrap_or_else(|e| panic!("{e}"))
}

fn first_mesh(s: &irrgrad::scene::SceneDescription) -> &TriangleMesh {
    match &s.shapes[0].geometry {
        Geometry::Triangles(m) => m,
        g => panic!("{g:?}"),
    }
}

/// A two-triangle pbrt mesh bent about 48° along its shared edge.
const BENT: &str = r#"WorldBegin LightSource "point"
Shape "trianglemesh" "point P" [0 0 0  1 0 0  0 1 0  1 1 0.8] "integer indices" [0 1 2  2 1 3]"#;

#[test]
fn pbrt_meshes_get_normals_unless_told_not_to() {
    let s = parse(BENT);
    assert!(first_mesh(&s).normals.is_some());
    assert_eq!(s.computed_normals, 1);
    let s = parse(&format!("{BENT} \"bool facenormals\" [true]"));
    assert!(first_mesh(&s).normals.is_none());
    assert_eq!(s.computed_normals, 0);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // The two faces meet at about 48°; a 40° crease keeps the edge.
    let s = parse(&format!("{BENT} \"float creaseangle\" [40]"));
    assert!(first_mesh(&s).normals.is_none());
    let s = parse(&format!("{BENT} \"float creaseangle\" [55]"));
    assert!(first_mesh(&s).normals.is_some());
    let e = pbrt::parse_str(&format!("{BENT} \"float creaseangle\" [200]"), Path::new("test.pbrt")).unwrap_err();
    assert!(e.to_string().contains("test.pbrt:2") && e.to_string().contains("creaseangle"), "{e}");
}

#[test]
fn scene_options_and_the_command_line_are_honoured() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bent.pbrt");
    std::fs::write(&path, BENT).unwrap();
    let face = NormalOptions { mode: NormalMode::Face, ..Default::default() };
    let s = irrgrad::scene::load_with(&path, &face).unwrap();
    assert!(first_mesh(&s).normals.is_none());
    // A shape's own "facenormals" false overrides the command line's face mode.
    std::fs::write(&path, format!("{BENT} \"bool facenormals\" [false]")).unwrap();
    assert!(first_mesh(&irrgrad::scene::load_with(&path, &face).unwrap()).normals.is_some());
    std::fs::write(&path, BENT).unwrap();
    let info = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_irrgrad"))
            .arg("info")
            .arg(&path)
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    assert!(info(&[]).contains("normals:      1 meshes given computed normals (smooth, crease 60°)"), "{}", info(&[]));
    assert!(info(&["--normals", "face"]).contains("normals:      0 meshes"));
    assert!(info(&["--crease-angle", "40"]).contains("normals:      0 meshes"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_irrgrad"))
        .args(["info", "--crease-angle", "-5"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(!out.status.success());
}
