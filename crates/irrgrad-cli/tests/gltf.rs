//! glTF 2.0 loading: the committed scene (scenes/gltf/, written by its make_scene.py), `.glb`
//! against `.gltf`, node transforms and instancing on small documents built here, cameras and
//! `--camera`, `--environment`, renders against analytic values and against the scene's pbrt
//! twin, and hostile files through the binary (one-line errors, no output, no panic).
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use glam::{Mat4, Vec3};
use irrgrad::bsdf::Bsdf;
use irrgrad::scene::gltf::{self, ParseOptions};
use irrgrad::scene::{Geometry, LightDesc, SceneDescription, SpotFalloff, TriangleMesh};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scenes() -> PathBuf {
    common::repo_path("scenes/gltf")
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

/// A glTF document under construction: binary data as a base64 data URI (one file).
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Doc {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.views.push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// A VEC3 float accessor (with min/max, as POSITION needs).
    fn vec3(&mut self, v: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for p in v {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let (lo, hi) = if v.is_empty() { ([0.0; 3], [0.0; 3]) } else { (lo, hi) };
        self.accessors.push(json!({"bufferView": view, "componentType": 5126, "count": v.len(), "type": "VEC3",
                                   "min": lo, "max": hi}));
        self.accessors.len() - 1
    }

    fn indices(&mut self, i: &[u16]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(json!({"bufferView": view, "componentType": 5123, "count": i.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }

    /// The whole document: `rest` (nodes, meshes, scenes, ...) plus asset, buffer, views, accessors.
    fn finish(self, mut rest: Value) -> Value {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        let o = rest.as_object_mut().unwrap();
        o.insert("asset".into(), json!({"version": "2.0"}));
        o.insert("buffers".into(), json!([{"byteLength": self.bin.len(), "uri": uri}]));
        o.insert("bufferViews".into(), Value::Array(self.views));
        o.insert("accessors".into(), Value::Array(self.accessors));
        rest
    }
}

fn base64(data: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn parse(doc: &Value) -> SceneDescription {
    let bytes = serde_json::to_vec(doc).unwrap();
    gltf::parse(&bytes, Path::new("test.gltf"), &ParseOptions::default()).unwrap()
}

fn parse_err(doc: &Value) -> String {
    let bytes = serde_json::to_vec(doc).unwrap();
    gltf::parse(&bytes, Path::new("test.gltf"), &ParseOptions::default()).unwrap_err().to_string()
}

fn mesh_of(s: &irrgrad::scene::Shape) -> &TriangleMesh {
    match &s.geometry {
        Geometry::Triangles(m) => m,
        Geometry::Sphere { .. } => panic!("a sphere"),
    }
}

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// A one-triangle mesh placed by `nodes`, scene roots `roots`.
fn triangle_doc(nodes: Value, roots: Value) -> Value {
    let mut d = Doc::default();
    let p = d.vec3(&TRIANGLE);
    d.finish(json!({
        "scene": 0, "scenes": [{"nodes": roots}], "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}}]}],
    }))
}

// ---------------------------------------------------------------- the committed scene

#[test]
fn committed_scene_counts_materials_lights_and_cameras() {
    let desc = irrgrad::scene::load(&scenes().join("scene.gltf")).unwrap();
    assert!(desc.warnings.is_empty(), "{:?}", desc.warnings);
    assert_eq!(desc.shapes.len(), 4, "floor, two spheres, the lamp panel baked");
    assert_eq!((desc.objects.len(), desc.instances.len()), (1, 2), "one box mesh, two nodes");
    assert_eq!(desc.triangle_count(), 2 + 2 * 528 + 2 * 12 + 2);
    assert_eq!(desc.materials.len(), 5);
    assert_eq!((desc.lights.len(), desc.area_light_count()), (3, 1));
    assert_eq!(desc.inputs.len(), 3, "scene.gltf, scene.bin, checker.png: {:?}", desc.inputs);

    let by_kind = |k: &str| desc.materials.iter().filter(|m| m.kind == k).count();
    assert_eq!((by_kind("gltf-diffuse"), by_kind("gltf-metal"), by_kind("gltf-dielectric")), (2, 1, 2));
    let gold = desc.materials.iter().find(|m| m.kind == "gltf-metal").unwrap();
    let r = Vec3::new(0.9999, 0.78, 0.34);
    let k = 2.0 * r.powf(0.5) / (Vec3::ONE - r).powf(0.5);
    match gold.bsdf {
        Bsdf::Conductor { eta, k: got, alpha } => {
            assert_eq!(eta, Vec3::ONE);
            assert!(close(got, k, 1e-3), "{got} vs {k}");
            assert!((alpha.x - 0.09).abs() < 1e-6, "alpha = roughness²: {alpha}");
        }
        b => panic!("gold is {b:?}"),
    }
    let red = desc.materials.iter().find(|m| m.reflectance == Vec3::new(0.8, 0.08, 0.06)).unwrap();
    assert_eq!(red.bsdf, Bsdf::Plastic { specular: Vec3::ONE, alpha: glam::Vec2::splat(0.25), eta: 1.5 });
    let floor = &desc.materials[desc.shapes[0].material];
    assert!(floor.reflectance.varies() && floor.bsdf == Bsdf::Diffuse, "the textured floor: {floor:?}");

    let lamp = desc.shapes.iter().find_map(|s| s.emission).unwrap();
    assert!(close(lamp.radiance, Vec3::new(12.0, 10.8, 9.0), 1e-5) && !lamp.two_sided);
    match &desc.lights[..] {
        [LightDesc::Point { position, intensity }, LightDesc::Spot { position: sp, direction, intensity: si, cos_total, cos_falloff_start, falloff }, LightDesc::Distant { direction: sun, irradiance }] =>
        {
            assert!(close(*position, Vec3::new(2.5, 3.0, 2.0), 1e-6));
            assert!(close(*intensity, Vec3::new(25.0, 21.25, 17.5), 1e-5), "candela as they are: {intensity}");
            assert!(close(*sp, Vec3::new(-2.5, 3.5, 2.0), 1e-6));
            let aim = (Vec3::new(-0.5, 0.0, 0.0) - *sp).normalize();
            assert!(close(*direction, aim, 1e-5), "the spot shines along its node's -Z: {direction} vs {aim}");
            assert!(close(*si, Vec3::new(42.0, 48.0, 60.0), 1e-4));
            assert!((cos_total - 0.45f32.cos()).abs() < 1e-6 && (cos_falloff_start - 0.25f32.cos()).abs() < 1e-6);
            assert_eq!(*falloff, SpotFalloff::Squared);
            assert!(close(*sun, Vec3::new(-0.3, -1.0, -0.5).normalize(), 1e-5));
            assert!(close(*irradiance, Vec3::new(1.5, 1.5, 1.425), 1e-5));
        }
        other => panic!("lights {other:?}"),
    }

    let names: Vec<&str> = desc.cameras.iter().map(|c| c.names[0].as_str()).collect();
    assert_eq!(names, ["Main", "Top"]);
    assert_eq!(desc.cameras[0].names, ["Main", "Main camera node"]);
    assert_eq!(desc.camera, desc.cameras[0].camera, "the first camera renders by default");
    assert_eq!((desc.film.width, desc.film.height), (640, 480), "aspectRatio 4/3");
    assert_eq!(desc.cameras[1].film_size, Some((640, 640)));
    assert!((desc.camera.fov_degrees - 0.7f32.to_degrees()).abs() < 1e-4);
    assert_eq!(desc.camera.fov_axis, irrgrad::scene::FovAxis::Y, "yfov spans the height at any resolution");
    assert_eq!((desc.camera.near_clip, desc.camera.far_clip), (0.05, 100.0), "znear, zfar");
    let m = desc.camera.world_from_camera;
    let eye = Vec3::new(0.0, 2.2, 6.5);
    assert!(close(m.transform_point3(Vec3::ZERO), eye, 1e-5));
    assert!(close(m.transform_vector3(Vec3::Z), (Vec3::new(0.0, 0.6, 0.0) - eye).normalize(), 1e-5));
    assert!(m.transform_vector3(Vec3::X).x > 0.999, "image right is world +X for a camera looking down -Z");
    let top = desc.cameras[1].camera.world_from_camera;
    assert!(close(top.transform_vector3(Vec3::Z), -Vec3::Y, 1e-6), "Top looks down");
}

#[test]
fn glb_and_gltf_load_identically() {
    let a = irrgrad::scene::load(&scenes().join("scene.gltf")).unwrap();
    let b = irrgrad::scene::load(&scenes().join("scene.glb")).unwrap();
    assert_eq!(a.shapes, b.shapes);
    assert_eq!(a.objects, b.objects);
    assert_eq!(a.instances, b.instances);
    assert_eq!(a.materials, b.materials, "the embedded PNG decodes to the same texels");
    assert_eq!(a.lights, b.lights);
    assert_eq!(a.cameras, b.cameras);
    assert_eq!((a.camera, a.film), (b.camera, b.film));
    assert_eq!(b.inputs, [scenes().join("scene.glb")], "a GLB reads nothing else");
}

// ---------------------------------------------------------------- nodes and instancing

#[test]
fn node_transforms_compose_parent_to_child() {
    // translate (10, 0, 0) ∘ rotate 90° about Z ∘ scale 2: (x, y) → (10 − 2y, 2x).
    let q = [0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2, std::f32::consts::FRAC_1_SQRT_2];
    let doc = triangle_doc(
        json!([
            {"translation": [10.0, 0.0, 0.0], "children": [1]},
            {"rotation": q, "children": [2]},
            {"scale": [2.0, 2.0, 2.0], "mesh": 0},
        ]),
        json!([0]),
    );
    let desc = parse(&doc);
    let m = mesh_of(&desc.shapes[0]);
    let want = [Vec3::new(10.0, 0.0, 0.0), Vec3::new(10.0, 2.0, 0.0), Vec3::new(8.0, 0.0, 0.0)];
    for (got, want) in m.positions.iter().zip(want) {
        assert!(close(*got, want, 1e-5), "{got} vs {want}");
    }
    assert!(!m.flip_orientation);

    // The same through a column-major `matrix`, and a mirroring scale flips the winding.
    let mat = Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)) * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
    let doc = triangle_doc(json!([{"matrix": mat.to_cols_array(), "mesh": 0}]), json!([0]));
    let desc = parse(&doc);
    let m = mesh_of(&desc.shapes[0]);
    assert!(close(m.positions[1], Vec3::new(-1.0, 0.0, -3.0), 1e-6));
    assert!(m.flip_orientation, "a negative determinant makes clockwise faces the front (glTF 2.0 spec §3.7.4)");
}

#[test]
fn a_mesh_placed_by_several_nodes_is_instanced() {
    let doc = triangle_doc(
        json!([
            {"mesh": 0, "translation": [1.0, 0.0, 0.0]},
            {"mesh": 0, "translation": [2.0, 0.0, 0.0]},
            {"children": [3], "translation": [0.0, 5.0, 0.0]},
            {"mesh": 0, "scale": [3.0, 3.0, 3.0]},
        ]),
        json!([0, 1, 2]),
    );
    let desc = parse(&doc);
    assert!(desc.shapes.is_empty());
    assert_eq!(desc.objects.len(), 1);
    assert_eq!(mesh_of(&desc.objects[0].shapes[0]).positions, TRIANGLE.map(Vec3::from).to_vec(), "object space");
    let offsets: Vec<Vec3> = desc.instances.iter().map(|i| i.world_from_object.transform_point3(Vec3::ZERO)).collect();
    assert_eq!(offsets, [Vec3::X, Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 5.0, 0.0)]);
    assert_eq!(desc.instances[2].world_from_object.transform_vector3(Vec3::X), Vec3::new(3.0, 0.0, 0.0));
    assert_eq!(desc.triangle_count(), 3);
}

#[test]
fn strips_fans_and_unindexed_primitives() {
    let mut d = Doc::default();
    let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let p = d.vec3(&quad);
    let fan = d.indices(&[0, 1, 3, 2]);
    let doc = d.finish(json!({
        "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": p}, "mode": 5},
            {"attributes": {"POSITION": p}, "indices": fan, "mode": 6},
            {"attributes": {"POSITION": p}, "mode": 1},
        ]}],
    }));
    let desc = parse(&doc);
    assert_eq!(desc.shapes.len(), 2, "lines skipped");
    // Strip: (0 1 2), (1 3 2): both counter-clockwise seen from +z.
    for s in &desc.shapes {
        let m = mesh_of(s);
        assert_eq!(m.indices.len(), 2);
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).z > 0.0, "{t:?} keeps the front face");
        }
    }
    assert!(desc.warnings.iter().any(|w| w.contains("mode Lines skipped")), "{:?}", desc.warnings);
}

/// The readers' fast paths (dense floats, dense indices read straight into triangles) and their
/// general ones (strided views, sparse substitutions, normalized integers) give the same
/// vertices; a primitive using part of a shared accessor keeps its vertices in index order.
#[test]
fn interleaved_sparse_and_shared_vertex_data_read_alike() {
    let mut d = Doc::default();
    // Five vertices interleaved in one view (stride 32): position, normal, uv.
    let verts: [([f32; 3], [f32; 3], [f32; 2]); 5] = [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0]),
        ([1.0, 0.0, 0.0], [0.0, 0.0, 2.0], [1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0]),
        ([1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0]),
        ([2.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, 0.25]),
    ];
    let interleaved: Vec<u8> = verts
        .iter()
        .flat_map(|(p, n, t)| p.iter().chain(n).chain(t).flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>())
        .collect();
    let view = d.view(&interleaved);
    d.views[view]["byteStride"] = json!(32);
    let at = |offset: usize, ty: &str| json!({"bufferView": view, "byteOffset": offset, "componentType": 5126, "count": 5, "type": ty});
    let mut pos = at(0, "VEC3");
    pos["min"] = json!([0.0, 0.0, 0.0]);
    pos["max"] = json!([2.0, 1.0, 0.0]);
    d.accessors.extend([pos, at(12, "VEC3"), at(24, "VEC2")]);
    let (p, n, t) = (0, 1, 2);
    // Indices as u8 (two triangles and a stray index), u16 and u32.
    let u8_view = d.view(&[3, 1, 2, 4, 3, 2, 0]);
    d.accessors.push(json!({"bufferView": u8_view, "componentType": 5121, "count": 7, "type": "SCALAR"}));
    let u32_bytes: Vec<u8> = [0u32, 1, 2].iter().flat_map(|i| i.to_le_bytes()).collect();
    let u32_view = d.view(&u32_bytes);
    d.accessors.push(json!({"bufferView": u32_view, "componentType": 5125, "count": 3, "type": "SCALAR"}));
    let u16_index = d.indices(&[0, 1, 2]);
    // The positions again, tightly packed, with vertex 1 replaced by a sparse value.
    let dense = d.vec3(&verts.map(|v| v.0));
    let sparse_index = d.view(&[1, 0, 0, 0]);
    let sparse_value = d.view(&[5.0f32, 6.0, 7.0].iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
    let mut sparse = d.accessors[dense].clone();
    sparse["max"] = json!([5.0, 6.0, 7.0]);
    sparse["sparse"] = json!({"count": 1, "indices": {"bufferView": sparse_index, "componentType": 5125},
                              "values": {"bufferView": sparse_value}});
    d.accessors.push(sparse);
    let sparse = d.accessors.len() - 1;
    // Normalized u16 uvs (general path): 65535 = 1.
    let uv16: Vec<u8> =
        [0u16, 0, 65535, 0, 0, 65535, 65535, 65535, 32768, 0].iter().flat_map(|x| x.to_le_bytes()).collect();
    let uv16_view = d.view(&uv16);
    d.accessors
        .push(json!({"bufferView": uv16_view, "componentType": 5123, "normalized": true, "count": 5, "type": "VEC2"}));
    let uv16 = d.accessors.len() - 1;
    let doc = d.finish(json!({
        "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": p, "NORMAL": n, "TEXCOORD_0": t}, "indices": 3},
            {"attributes": {"POSITION": dense}, "indices": 4},
            {"attributes": {"POSITION": sparse, "TEXCOORD_0": uv16}, "indices": u16_index},
        ]}],
    }));
    let desc = parse(&doc);
    assert_eq!(desc.shapes.len(), 3);
    let first = mesh_of(&desc.shapes[0]);
    // Vertices 1..=4 are used, kept in index order and renumbered from 0.
    assert_eq!(first.positions, verts[1..].iter().map(|v| Vec3::from(v.0)).collect::<Vec<_>>());
    assert_eq!(first.indices, [[2, 0, 1], [3, 2, 1]]);
    assert_eq!(first.normals.as_ref().unwrap()[0], Vec3::Z, "normals renormalised");
    let uvs: Vec<glam::Vec2> = verts[1..].iter().map(|v| glam::Vec2::new(v.2[0], 1.0 - v.2[1])).collect();
    assert_eq!(first.uvs.as_ref().unwrap(), &uvs, "(u, 1 - v) from a strided view");
    assert!(desc.warnings.iter().any(|w| w.contains("7 vertices is not a multiple of 3; the last 1 ignored")));
    let second = mesh_of(&desc.shapes[1]);
    assert_eq!(second.positions, verts[..3].iter().map(|v| Vec3::from(v.0)).collect::<Vec<_>>());
    assert_eq!(second.indices, [[0, 1, 2]]);
    let third = mesh_of(&desc.shapes[2]);
    assert_eq!(third.positions, [Vec3::ZERO, Vec3::new(5.0, 6.0, 7.0), Vec3::Y], "the sparse value replaces vertex 1");
    assert_eq!(third.uvs.as_ref().unwrap(), &[glam::Vec2::new(0.0, 1.0), glam::Vec2::new(1.0, 1.0), glam::Vec2::ZERO]);
    // An out-of-range index is refused, in a triangle and in the stray element.
    let e = parse_err(&with_index(&doc, 4, 9));
    assert!(e.contains("index 9 at element 4 is out of range: POSITION has 5 vertices"), "{e}");
    let e = parse_err(&with_index(&doc, 6, 9));
    assert!(e.contains("index 9 at element 6 is out of range: POSITION has 5 vertices"), "{e}");
}

/// `doc` with byte `element` of its u8 index view (`bufferViews[1]`) set to `value`.
fn with_index(doc: &Value, element: usize, value: u8) -> Value {
    let mut doc = doc.clone();
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let mut bin = unbase64(uri.split_once(',').unwrap().1);
    let offset = doc["bufferViews"][1]["byteOffset"].as_u64().unwrap() as usize;
    bin[offset + element] = value;
    doc["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", base64(&bin)));
    doc
}

fn unbase64(s: &str) -> Vec<u8> {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let (mut out, mut acc, mut bits) = (Vec::new(), 0u32, 0);
    for c in s.bytes().filter(|&c| c != b'=') {
        acc = acc << 6 | A.iter().position(|&a| a == c).unwrap() as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    out
}

// ---------------------------------------------------------------- the binary

fn irrgrad(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_irrgrad")).args(args).output().unwrap()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p.display().to_string()
}

fn read_exr(path: &Path) -> Vec<Vec3> {
    irrgrad::film::Film::read_exr(path).unwrap().pixels
}

fn mean(px: &[Vec3]) -> Vec3 {
    px.iter().copied().sum::<Vec3>() / px.len() as f32
}

fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

#[test]
fn camera_flag_selects_by_name_or_index_and_lists_the_names() {
    let scene = scenes().join("scene.gltf");
    let scene = scene.to_str().unwrap();
    let out = irrgrad(&["info", scene, "--camera", "Top"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("cameras:      2 (0 \"Main\", 1 \"Top\"); rendering 1"));
    let out = irrgrad(&["info", scene, "--camera", "1"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("rendering 1"));

    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("out.exr");
    let out = irrgrad(&["render", scene, "--camera", "Side", "-o", exr.to_str().unwrap(), "--quiet"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !exr.exists());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--camera \"Side\": no such camera; its cameras are 0 \"Main\", 1 \"Top\""), "{err}");
    // A pbrt scene has one camera, 0.
    let pbrt = common::repo_path("scenes/cornell-box.pbrt");
    let out = irrgrad(&["info", pbrt.to_str().unwrap(), "--camera", "0"]);
    assert!(out.status.success());
    let out = irrgrad(&["info", pbrt.to_str().unwrap(), "--camera", "Main"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("the scene has one camera, 0"));
}

/// Two glowing quads 5 m in front of a camera at the origin: red to the left (−X), green
/// above (+Y). glTF cameras look down −Z with +Y up and +X to the right.
#[test]
fn gltf_cameras_look_down_minus_z_with_y_up() {
    let mut d = Doc::default();
    let sq = |x: f32, y: f32| [[x, y, -5.0], [x + 1.0, y, -5.0], [x + 1.0, y + 1.0, -5.0], [x, y + 1.0, -5.0]];
    let left = d.vec3(&sq(-1.5, -0.5));
    let up = d.vec3(&sq(-0.5, 0.5));
    let quad = d.indices(&[0, 1, 2, 0, 2, 3]);
    let glow = |c: [f32; 3]| json!({"emissiveFactor": c, "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}});
    let doc = d.finish(json!({
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [{"camera": 0}, {"mesh": 0}, {"mesh": 1}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.6, "aspectRatio": 1.0, "znear": 0.1}}],
        "materials": [glow([1.0, 0.0, 0.0]), glow([0.0, 1.0, 0.0])],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": left}, "indices": quad, "material": 0}]},
            {"primitives": [{"attributes": {"POSITION": up}, "indices": quad, "material": 1}]},
        ],
    }));
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "view.gltf", &serde_json::to_vec(&doc).unwrap());
    let exr = dir.path().join("view.exr");
    let out =
        irrgrad(&["render", &scene, "-o", exr.to_str().unwrap(), "--resolution", "32x32", "--spp", "1", "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let px = read_exr(&exr);
    let at = |x: usize, y: usize| px[y * 32 + x];
    // Red spans x ∈ [−1.5, −0.5] at z = −5: left of centre; green y ∈ [0.5, 1.5]: above.
    assert!(close(at(7, 16), Vec3::X, 1e-4), "red on the left: {}", at(7, 16));
    assert!(close(at(16, 7), Vec3::Y, 1e-4), "green at the top: {}", at(16, 7));
    assert_eq!(at(24, 16), Vec3::ZERO);
    assert_eq!(at(16, 24), Vec3::ZERO);
}

/// A white Lambertian floor (base colour 0.8, metallic 0, KHR_materials_specular 0), 40 m wide,
/// and a camera 1 m above it looking straight down with a narrow field, lit by `lights` at
/// `light_nodes`.
fn floor_doc(lights: Value, light_nodes: Value) -> Value {
    let mut d = Doc::default();
    let s = 20.0;
    let p = d.vec3(&[[-s, 0.0, s], [s, 0.0, s], [s, 0.0, -s], [-s, 0.0, -s]]);
    let i = d.indices(&[0, 1, 2, 0, 2, 3]);
    let down = [-std::f32::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2];
    let mut nodes = vec![json!({"mesh": 0}), json!({"camera": 0, "translation": [0.0, 1.0, 0.0], "rotation": down})];
    nodes.extend(light_nodes.as_array().unwrap().iter().cloned());
    let roots: Vec<usize> = (0..nodes.len()).collect();
    let mut doc = json!({
        "scenes": [{"nodes": roots}], "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.05, "znear": 0.01}}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0},
                       "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": 0}]}],
        "extensionsUsed": ["KHR_materials_specular", "KHR_lights_punctual"],
    });
    if lights.as_array().is_some_and(|l| !l.is_empty()) {
        doc["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
    }
    d.finish(doc)
}

fn render_mean(dir: &Path, name: &str, doc: &Value, extra: &[&str]) -> Vec3 {
    let scene = write(dir, name, &serde_json::to_vec(doc).unwrap());
    let exr = dir.join(format!("{name}.exr"));
    let mut args = vec!["render", &scene, "-o", exr.to_str().unwrap(), "--resolution", "16x16", "--quiet"];
    args.extend_from_slice(extra);
    let out = irrgrad(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    mean(&read_exr(&exr))
}

/// KHR_lights_punctual intensities are taken as irrgrad's numbers: a directional light of E lux
/// straight down on a Lambertian floor of albedo ρ shows radiance ρE/π; a point light of I cd
/// at height h gives E = I/h² below it.
#[test]
fn punctual_light_units_match_the_analytic_radiance() {
    let dir = tempfile::tempdir().unwrap();
    let down = [-std::f32::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2];
    let sun = floor_doc(
        json!([{"type": "directional", "intensity": 2.0}]),
        json!([{"rotation": down, "extensions": {"KHR_lights_punctual": {"light": 0}}}]),
    );
    let got = render_mean(dir.path(), "sun.gltf", &sun, &["--spp", "4"]);
    let want = 0.8 * 2.0 / std::f32::consts::PI;
    assert!(close(got, Vec3::splat(want), 2e-4 * want + 1e-6), "directional: {got} vs {want}");

    let point = floor_doc(
        json!([{"type": "point", "intensity": 10.0, "color": [1.0, 0.5, 0.25]}]),
        json!([{"translation": [0.0, 2.0, 0.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}]),
    );
    let got = render_mean(dir.path(), "point.gltf", &point, &["--spp", "4"]);
    let want = Vec3::new(1.0, 0.5, 0.25) * 0.8 * (10.0 / 4.0) / std::f32::consts::PI;
    assert!(close(got, want, 2e-3 * want.x), "point: {got} vs {want}");
}

/// An emissive surface seen directly shows emissiveFactor × emissiveStrength.
#[test]
fn emissive_strength_is_the_radiance_seen() {
    let mut d = Doc::default();
    let p = d.vec3(&[[-5.0, -5.0, -2.0], [5.0, -5.0, -2.0], [5.0, 5.0, -2.0], [-5.0, 5.0, -2.0]]);
    let i = d.indices(&[0, 1, 2, 0, 2, 3]);
    let doc = d.finish(json!({
        "scenes": [{"nodes": [0, 1]}], "nodes": [{"mesh": 0}, {"camera": 0}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.01}}],
        "materials": [{"emissiveFactor": [1.0, 0.5, 0.25],
                       "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}},
                       "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": 0}]}],
        "extensionsUsed": ["KHR_materials_emissive_strength"],
    }));
    let dir = tempfile::tempdir().unwrap();
    let got = render_mean(dir.path(), "glow.gltf", &doc, &["--spp", "1"]);
    assert!(close(got, Vec3::new(4.0, 2.0, 1.0), 1e-5), "{got}");
}

#[test]
fn environment_flag_lights_a_scene_without_lights() {
    let dir = tempfile::tempdir().unwrap();
    let doc = floor_doc(json!([]), json!([]));
    let scene = write(dir.path(), "bare.gltf", &serde_json::to_vec(&doc).unwrap());
    let exr = dir.path().join("bare.exr");
    let out = irrgrad(&["render", &scene, "-o", exr.to_str().unwrap(), "--resolution", "8x8", "--quiet"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !exr.exists());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("the scene has no lights (no KHR_lights_punctual light, no emissive material)")
            && err.contains("add --environment 1,1,1 for a uniform sky"),
        "{err}"
    );
    // Under a uniform sky of radiance L a lone Lambertian plane shows ρL.
    let got = render_mean(dir.path(), "bare.gltf", &doc, &["--environment", "1,1,1", "--spp", "64"]);
    assert!(close(got, Vec3::splat(0.8), 0.01), "{got}");
    // The flag applies to every format: a pbrt scene without lights.
    let pbrt = write(
        dir.path(),
        "dark.pbrt",
        b"LookAt 0 0 -5  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\nShape \"sphere\"\nWorldEnd\n",
    );
    let out = irrgrad(&["render", &pbrt, "-o", exr.to_str().unwrap(), "--resolution", "8x8", "--quiet"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("(no LightSource, no AreaLightSource)"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("add --environment 1,1,1"));
    let out = irrgrad(&[
        "render",
        &pbrt,
        "-o",
        exr.to_str().unwrap(),
        "--resolution",
        "8x8",
        "--quiet",
        "--environment",
        "0.5",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = irrgrad(&["info", &scene, "--environment", "-1,0,0"]);
    assert!(!out.status.success());
}

/// Without a camera the view frames the scene's bounds (docs/gltf-format.md §Cameras).
#[test]
fn a_scene_without_cameras_gets_a_framing_view() {
    let doc = triangle_doc(json!([{"mesh": 0, "translation": [10.0, 0.0, 0.0]}]), json!([0]));
    let desc = parse(&doc);
    assert!(desc.cameras.is_empty());
    let m = desc.camera.world_from_camera;
    let centre = Vec3::new(10.5, 0.5, 0.0);
    let eye = m.transform_point3(Vec3::ZERO);
    assert!(close(m.transform_vector3(Vec3::Z).normalize(), (centre - eye).normalize(), 1e-5));
    assert!(eye.z > 0.0 && eye.y > centre.y);
}

/// The diffuse variant against its pbrt twin (make_scene.py writes both): the same image.
#[test]
fn diffuse_variant_renders_like_its_pbrt_twin() {
    let dir = tempfile::tempdir().unwrap();
    let mut means = Vec::new();
    for name in ["diffuse.gltf", "diffuse.pbrt"] {
        let exr = dir.path().join(format!("{name}.exr"));
        let scene = scenes().join(name);
        let args =
            ["render", scene.to_str().unwrap(), "-o", exr.to_str().unwrap(), "--resolution", "96x72", "--spp", "16"];
        let out = irrgrad(&[&args[..], &["--quiet"]].concat());
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        means.push(luminance(mean(&read_exr(&exr))));
    }
    let (g, p) = (means[0], means[1]);
    eprintln!("mean luminance: glTF {g:.5}, pbrt {p:.5}, ratio {:.5}", g / p);
    assert!(p > 0.05, "the pbrt twin is lit: {p}");
    assert!((g / p - 1.0).abs() < 0.01, "glTF {g} vs pbrt {p}");
}

// ---------------------------------------------------------------- hostile files

/// Writes `files`, renders the first one, and checks for a one-line error containing every
/// needle, a non-zero exit, no output file and no panic.
fn refuses(files: &[(&str, Vec<u8>)], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        write(dir.path(), name, bytes);
    }
    let scene = dir.path().join(files[0].0);
    let exr = dir.path().join("out.exr");
    let out =
        irrgrad(&["render", scene.to_str().unwrap(), "-o", exr.to_str().unwrap(), "--resolution", "8x8", "--spp", "1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{}: accepted: {err}", files[0].0);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    assert!(!exr.exists(), "an output was written");
    for n in needles {
        assert!(err.contains(n), "{n:?} missing from: {err}");
    }
}

fn json_bytes(doc: &Value) -> Vec<u8> {
    serde_json::to_vec_pretty(doc).unwrap()
}

/// A valid lit one-triangle document to break in one place.
fn lit_triangle() -> Value {
    let mut doc = triangle_doc(json!([{"mesh": 0}]), json!([0]));
    doc["materials"] = json!([{"emissiveFactor": [1.0, 1.0, 1.0]}]);
    doc["meshes"][0]["primitives"][0]["material"] = json!(0);
    doc
}

#[test]
fn hostile_glb_files() {
    let glb = std::fs::read(scenes().join("scene.glb")).unwrap();
    let n = glb.len();
    refuses(
        &[("cut.glb", glb[..1000].to_vec())],
        &["cut.glb: byte 1000: truncated: the GLB header declares", &format!("{n}")],
    );
    refuses(&[("tiny.glb", b"glTF\x02\0\0".to_vec())], &["tiny.glb: byte 7: truncated GLB header"]);
    let mut v1 = glb.clone();
    v1[4] = 1;
    refuses(&[("v1.glb", v1)], &["v1.glb: byte 4: GLB container version 1"]);
    // A JSON chunk longer than the file.
    let mut long = glb.clone();
    long[12..16].copy_from_slice(&(n as u32).to_le_bytes());
    refuses(&[("long.glb", long)], &["long.glb: byte 12: a chunk of", "runs past the end of the file"]);
    // Broken JSON inside the chunk: the error names the byte in the file.
    let mut bad = glb.clone();
    let brace = 20 + glb[20..].iter().position(|&b| b == b'"').unwrap();
    bad[brace] = b'!';
    refuses(&[("json.glb", bad)], &[&format!("json.glb: byte {brace}: JSON chunk line 1 column")]);
    // A valid GLB with an unusable accessor: the error names the byte of the value in the file.
    let mut doc = lit_triangle();
    doc["accessors"][0]["count"] = json!(99);
    let mut json = json_bytes(&doc);
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut file = b"glTF\x02\0\0\0".to_vec();
    file.extend((20 + json.len() as u32).to_le_bytes());
    file.extend((json.len() as u32).to_le_bytes());
    file.extend(b"JSON");
    file.extend(&json);
    let e = gltf::parse(&file, Path::new("count.glb"), &ParseOptions::default()).unwrap_err().to_string();
    let byte: usize = e
        .strip_prefix("count.glb: byte ")
        .and_then(|r| r.split(':').next())
        .and_then(|b| b.parse().ok())
        .unwrap_or_else(|| panic!("{e}"));
    assert!(e.contains("meshes[0].primitives[0].attributes.POSITION (accessors[0]): 99 elements"), "{e}");
    assert_eq!(file[byte], b'0', "byte {byte} is the POSITION accessor's index: {e}");
    assert!(String::from_utf8_lossy(&file[byte - 12..byte]).contains("\"POSITION\": "), "{e}");
    refuses(&[("count.glb", file)], &[&format!("count.glb: byte {byte}: meshes[0]")]);
}

#[test]
fn hostile_gltf_json() {
    let text = b"{\n  \"asset\": {\"version\": \"2.0\"},\n  \"nodes\": [ {\"mesh\": 0,} ]\n}\n".to_vec();
    refuses(&[("bad.gltf", text)], &["bad.gltf:3:"]);
    refuses(
        &[("cut.gltf", b"{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [".to_vec())],
        &["cut.gltf:1:", "truncated"],
    );
    let mut v = lit_triangle();
    v["asset"]["version"] = json!("1.0");
    refuses(&[("v1.gltf", json_bytes(&v))], &["asset.version: glTF version \"1.0\""]);
    let mut ext = lit_triangle();
    ext["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    ext["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    refuses(
        &[("draco.gltf", json_bytes(&ext))],
        &["extensionsRequired[0]", "a required extension irrgrad does not support"],
    );
}

#[test]
fn hostile_buffers_and_accessors() {
    // An accessor reaching past its buffer view.
    let mut doc = lit_triangle();
    doc["accessors"][0]["count"] = json!(4);
    refuses(
        &[("count.gltf", json_bytes(&doc))],
        &["meshes[0].primitives[0].attributes.POSITION (accessors[0])", "need 48 bytes"],
    );
    // A buffer view reaching past its buffer.
    let mut doc = lit_triangle();
    doc["bufferViews"][0]["byteOffset"] = json!(40);
    refuses(&[("view.gltf", json_bytes(&doc))], &["bufferViews[0]: bytes 40..76 lie outside buffers[0] (36 bytes)"]);
    // A buffer shorter than its byteLength.
    let mut doc = lit_triangle();
    doc["buffers"][0]["byteLength"] = json!(400);
    refuses(&[("short.gltf", json_bytes(&doc))], &["buffers[0]: its data URI holds 36 bytes; byteLength says 400"]);
    // A missing .bin.
    let mut doc = lit_triangle();
    doc["buffers"][0]["uri"] = json!("missing.bin");
    refuses(&[("nobin.gltf", json_bytes(&doc))], &["nobin.gltf:31:5: buffers[0]: \"missing.bin\":", "No such file"]);
    // A .bin beside the file that is too short.
    let mut doc = lit_triangle();
    doc["buffers"][0]["uri"] = json!("short.bin");
    refuses(
        &[("bin.gltf", json_bytes(&doc)), ("short.bin", vec![0; 10])],
        &["\"short.bin\" holds 10 bytes; byteLength says 36"],
    );
    // A POSITION accessor index out of range (the gltf crate's own validation would panic).
    let mut doc = lit_triangle();
    doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(7);
    refuses(
        &[("pos.gltf", json_bytes(&doc))],
        &["meshes[0].primitives[0].attributes.POSITION: accessor 7 does not exist"],
    );
    // Another index out of range, through the gltf crate's validation (a JSON path).
    let mut doc = lit_triangle();
    doc["meshes"][0]["primitives"][0]["material"] = json!(9);
    refuses(
        &[("mat.gltf", json_bytes(&doc))],
        &["meshes[0].primitives[0].material: refers to an object that does not exist"],
    );
    // A sparse accessor without data claiming a huge count.
    let mut doc = lit_triangle();
    doc["accessors"][0] = json!({"componentType": 5126, "count": 4_000_000_000u64, "type": "VEC3", "min": [0, 0, 0],
        "max": [1, 1, 1], "sparse": {"count": 1, "indices": {"bufferView": 0, "componentType": 5125},
        "values": {"bufferView": 0}}});
    refuses(&[("zeros.gltf", json_bytes(&doc))], &["elements without a bufferView: more than"]);
}

#[test]
fn hostile_vertex_data() {
    // A NaN position.
    let mut d = Doc::default();
    let p = d.vec3(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let mut doc = d.finish(json!({"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "material": 0}]}]}));
    doc["materials"] = json!([{"emissiveFactor": [1.0, 1.0, 1.0]}]);
    doc["accessors"][0]["min"] = json!([0, 0, 0]);
    doc["accessors"][0]["max"] = json!([1, 1, 0]);
    refuses(&[("nan.gltf", json_bytes(&doc))], &["attributes.POSITION (accessors[0]): vertex 1 is not finite (NaN"]);
    // An index out of range.
    let mut d = Doc::default();
    let p = d.vec3(&TRIANGLE);
    let i = d.indices(&[0, 1, 7]);
    let mut doc = d.finish(json!({"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": 0}]}]}));
    doc["materials"] = json!([{"emissiveFactor": [1.0, 1.0, 1.0]}]);
    refuses(
        &[("index.gltf", json_bytes(&doc))],
        &[
            "meshes[0].primitives[0].indices (accessors[1])",
            "index 7 at element 2 is out of range: POSITION has 3 vertices",
        ],
    );
    // A node that is its own grandparent, and a node with two parents.
    let mut doc = lit_triangle();
    doc["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
    refuses(&[("cycle.gltf", json_bytes(&doc))], &["nodes[0] is a root but also a child of nodes[1]"]);
    let mut doc = lit_triangle();
    doc["nodes"] = json!([{"mesh": 0, "children": [2]}, {"children": [2]}, {}]);
    doc["scenes"] = json!([{"nodes": [0, 1]}]);
    refuses(&[("parents.gltf", json_bytes(&doc))], &["nodes[1].children[0]: nodes[2] already has the parent nodes[0]"]);
    // A camera with a zero field of view.
    let mut doc = lit_triangle();
    doc["nodes"] = json!([{"mesh": 0}, {"camera": 0}]);
    doc["scenes"] = json!([{"nodes": [0, 1]}]);
    doc["cameras"] = json!([{"type": "perspective", "perspective": {"yfov": 0.0, "znear": 0.1}}]);
    refuses(&[("fov.gltf", json_bytes(&doc))], &["cameras[0].perspective.yfov: 0 must lie in (0, π) radians"]);
}

/// The seed corpora of the `gltf` and `glb` fuzz targets hold scenes that load (so the fuzzers
/// start from inputs that reach the scene building, not only the parsers).
#[test]
fn fuzz_seeds_are_mostly_valid_scenes() {
    for (target, f) in
        [("gltf", irrgrad_cli::fuzzing::gltf as irrgrad_cli::fuzzing::Target), ("glb", irrgrad_cli::fuzzing::glb)]
    {
        let dir = common::repo_path("fuzz/corpus").join(target);
        let mut results = Vec::new();
        for e in std::fs::read_dir(&dir).unwrap() {
            let data = std::fs::read(e.unwrap().path()).unwrap();
            results.push(f(&data));
        }
        let ok = results.iter().filter(|r| r.is_ok()).count();
        assert!(ok >= 8, "{target}: {ok} of {} seeds load: {results:?}", results.len());
    }
}

/// The error `parse` gives for `doc` written as pretty JSON, without its ":LINE:COLUMN", and
/// the text of the line it names from that column on.
fn located_err(doc: &Value) -> (String, String) {
    let text = String::from_utf8(json_bytes(doc)).unwrap();
    let e = gltf::parse(text.as_bytes(), Path::new("test.gltf"), &ParseOptions::default()).unwrap_err().to_string();
    let rest = e.strip_prefix("test.gltf:").unwrap_or_else(|| panic!("{e}"));
    let mut parts = rest.splitn(3, ':');
    let (Some(Ok(line)), Some(Ok(column)), Some(cause)) =
        (parts.next().map(str::parse::<usize>), parts.next().map(str::parse::<usize>), parts.next())
    else {
        panic!("no line and column: {e}");
    };
    let at = text.lines().nth(line - 1).unwrap()[column - 1..].to_string();
    (format!("test.gltf:{cause}"), at)
}

/// Nonsense values are errors at their JSON path and at the line and column of the value (the
/// loader's own checks, past the gltf crate's validation).
#[test]
fn nonsense_values_are_errors_at_their_json_path() {
    let with = |f: &dyn Fn(&mut Value)| {
        let mut doc = lit_triangle();
        f(&mut doc);
        located_err(&doc)
    };
    let (e, at) = with(&|d| d["materials"][0]["extensions"] = json!({"KHR_materials_ior": {"ior": 0.5}}));
    assert_eq!(e, "test.gltf: materials[0].extensions.KHR_materials_ior.ior: 0.5 must be at least 1");
    assert_eq!(at, "0.5");
    let (e, at) = with(&|d| d["materials"][0]["emissiveFactor"] = json!([-1.0, 0.0, 0.0]));
    assert_eq!(e, "test.gltf: materials[0].emissiveFactor: (-1, 0, 0) must lie in [0, 1]");
    assert_eq!(at, "[");
    let (e, at) = with(&|d| {
        d["nodes"] = json!([{"mesh": 0}, {"camera": 0}]);
        d["scenes"] = json!([{"nodes": [0, 1]}]);
        d["cameras"] = json!([{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 2.0, "zfar": 1.0}}]);
    });
    assert_eq!(e, "test.gltf: cameras[0].perspective.zfar: 1 must exceed znear = 2");
    assert_eq!(at, "1.0,");
    let (e, _) = with(&|d| d["nodes"][0]["rotation"] = json!([0.0, 0.0, 0.0, 0.0]));
    assert_eq!(e, "test.gltf: nodes[0].rotation: a zero quaternion is not a rotation");
    let e = parse_err(&{
        let mut d = lit_triangle();
        d["nodes"][0]["scale"] = json!([1e39, 1.0, 1.0]);
        d
    });
    assert!(e.contains("nodes[0]") && e.contains("non-finite"), "{e}");
    let spot = |inner: f32, outer: f32| {
        move |d: &mut Value| {
            d["extensions"] = json!({"KHR_lights_punctual": {"lights": [
                {"type": "spot", "intensity": -1.0, "spot": {"innerConeAngle": inner, "outerConeAngle": outer}}]}});
            d["nodes"] = json!([{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}}}]);
            d["scenes"] = json!([{"nodes": [0, 1]}]);
        }
    };
    let (e, at) = with(&spot(0.1, 0.5));
    assert_eq!(e, "test.gltf: extensions.KHR_lights_punctual.lights[0].intensity: -1 must be non-negative");
    assert_eq!(at, "-1.0,");
    let (e, _) = with(&|d| {
        spot(0.6, 0.5)(d);
        d["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"] = json!(1.0);
    });
    assert!(e.contains("lights[0].spot.innerConeAngle: 0.6 must lie in [0, outerConeAngle = 0.5]"), "{e}");
    // Warnings, not errors: alpha modes, normal textures, unknown extensions.
    let mut doc = lit_triangle();
    doc["materials"][0]["alphaMode"] = json!("BLEND");
    doc["extensionsUsed"] = json!(["KHR_texture_transform"]);
    let w = parse(&doc).warnings.join("\n");
    assert!(w.contains("alphaMode BLEND rendered opaque") && w.contains("KHR_texture_transform not supported"), "{w}");
}
