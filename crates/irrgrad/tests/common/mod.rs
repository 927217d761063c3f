//! Scene-building helpers shared by the integration tests.
#![allow(dead_code)]
pub mod images;

use glam::{Mat4, Vec3};
use irrgrad::embree::Device;
use irrgrad::integrator::RenderOutput;
use irrgrad::scene::{
    AreaEmission, CameraDesc, FilmDesc, Geometry, LightDesc, Material, SceneDescription, Shape, TriangleMesh,
};
use irrgrad::world::World;

/// A quad with corners a, b, c, d (in order), outward normal (b − a) × (c − a).
pub fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> TriangleMesh {
    TriangleMesh { positions: vec![a, b, c, d], indices: vec![[0, 1, 2], [0, 2, 3]], ..Default::default() }
}

/// The parallelogram with corner `p0` and edges `e1`, `e2`: corners p0, p0 + e1, p0 + e1 + e2,
/// p0 + e2, outward normal e1 × e2 (unlike [`quad`], which takes the four corners).
pub fn parallelogram(p0: Vec3, e1: Vec3, e2: Vec3) -> TriangleMesh {
    TriangleMesh {
        positions: vec![p0, p0 + e1, p0 + e1 + e2, p0 + e2],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    }
}

/// A shape from a mesh with material index `material`.
pub fn shape(mesh: TriangleMesh, material: usize, emission: Option<AreaEmission>) -> Shape {
    Shape { geometry: Geometry::Triangles(mesh), material, emission, alpha: None }
}

/// A camera at `eye` looking at `target` (pbrt's LookAt, so camera space is left-handed).
pub fn camera(eye: Vec3, target: Vec3, up: Vec3, fov_degrees: f32) -> CameraDesc {
    CameraDesc {
        world_from_camera: irrgrad_math::transform::look_at(eye, target, up).inverse(),
        fov_degrees,
        ..Default::default()
    }
}

/// A scene description with the given materials (reflectances), shapes and lights.
pub fn scene(
    camera: CameraDesc,
    size: (u32, u32),
    albedos: &[Vec3],
    shapes: Vec<Shape>,
    lights: Vec<LightDesc>,
) -> SceneDescription {
    SceneDescription {
        camera,
        film: FilmDesc { width: size.0, height: size.1, ..Default::default() },
        materials: albedos.iter().map(|&r| Material::matte(r)).collect(),
        shapes,
        lights,
        ..Default::default()
    }
}

/// Builds the world at the scene's film size.
pub fn world(desc: &SceneDescription) -> World {
    let device = Device::new("").expect("Embree device");
    World::build(&device, desc, desc.film.width, desc.film.height).expect("world")
}

/// A large floor at y = 0 (normal +y), half-size `s`.
pub fn floor(s: f32) -> TriangleMesh {
    quad(Vec3::new(-s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, -s))
}

/// The write-up scene built in code (same numbers as scenes/writeup.pbrt), at `size`.
pub fn writeup_scene(size: (u32, u32)) -> SceneDescription {
    let mirror = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
    let cam = irrgrad_math::transform::look_at(Vec3::new(0.0, 1.0, 3.88), Vec3::new(0.0, 1.0, 0.0), Vec3::Y);
    let camera = CameraDesc { world_from_camera: (mirror * cam).inverse(), fov_degrees: 39.3, ..Default::default() };
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let walls = vec![
        quad(v(-1., 0., -1.), v(1., 0., -1.), v(1., 0., 1.), v(-1., 0., 1.)),
        quad(v(-1., 2., -1.), v(1., 2., -1.), v(1., 2., 1.), v(-1., 2., 1.)),
        quad(v(-1., 0., -1.), v(1., 0., -1.), v(1., 2., -1.), v(-1., 2., -1.)),
        quad(v(-1., 0., -1.), v(-1., 0., 1.), v(-1., 2., 1.), v(-1., 2., -1.)),
        quad(v(1., 0., -1.), v(1., 0., 1.), v(1., 2., 1.), v(1., 2., -1.)),
        quad(v(-0.25, 1.3, -0.25), v(0.25, 1.3, -0.25), v(0.25, 1.3, 0.25), v(-0.25, 1.3, 0.25)),
    ];
    let mut shapes: Vec<Shape> = walls.into_iter().map(|m| shape(m, 0, None)).collect();
    shapes.push(Shape {
        geometry: Geometry::Sphere { center: v(0.0, 0.4, 0.0), radius: 0.4, flip_orientation: false },
        material: 1,
        emission: None,
        alpha: None,
    });
    let spot = LightDesc::Spot {
        position: v(0.0, 1.95, 0.0),
        direction: -Vec3::Y,
        intensity: Vec3::splat(20.0),
        cos_total: 45f32.to_radians().cos(),
        cos_falloff_start: 44f32.to_radians().cos(),
        falloff: irrgrad::scene::SpotFalloff::Quartic,
    };
    scene(camera, size, &[Vec3::splat(0.75), Vec3::splat(0.5)], shapes, vec![spot])
}

/// The repository root: the workspace's folder, with `scenes/`, `fuzz/` and `target/`
/// (`../shared/scenes` is beside it). Each crate is `crates/NAME` below it.
pub fn repo_root() -> std::path::PathBuf {
    let crate_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    crate_dir.ancestors().nth(2).expect("the crate is crates/NAME of the repository").to_path_buf()
}

/// A file or folder of the repository, `path` relative to its root (e.g. `scenes/writeup.pbrt`).
pub fn repo_path(path: &str) -> std::path::PathBuf {
    repo_root().join(path)
}

/// The path of `scenes/writeup.pbrt`.
pub const WRITEUP_PBRT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/writeup.pbrt");

/// `scenes/writeup.pbrt` loaded from the file (its film size is whatever `World::build` is
/// given); [`writeup_scene`] is the same scene built in code at a chosen size.
pub fn load_writeup() -> SceneDescription {
    irrgrad::scene::load(&repo_path("scenes/writeup.pbrt")).expect("scenes/writeup.pbrt")
}

/// The indirect-light buffer (ρ/π·E at the first hit) of a render made with AOVs on; panics
/// when the film has no `indirect` layer.
pub fn indirect_of(out: &RenderOutput) -> Vec<Vec3> {
    out.film.rgb_layer("indirect").expect("the film has no indirect layer (render with aov: true)").to_vec()
}

/// An ascii PLY with extra properties and an extra element the loader must skip.
pub fn ascii_ply(verts: &[[f32; 3]], faces: &[&[u32]]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment test\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face {}\nproperty list uchar int vertex_indices\nproperty float quality\nelement extra 1\nproperty list uchar float stuff\nend_header\n",
        verts.len(),
        faces.len()
    );
    for v in verts {
        s += &format!("{} {} {} 255\n", v[0], v[1], v[2]);
    }
    for f in faces {
        s += &format!("{} {} 0.5\n", f.len(), f.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" "));
    }
    s + "2 1.5 2.5\n"
}

/// ../shared/scenes, or `None` (with a note) where it is absent.
pub fn shared_scenes() -> Option<std::path::PathBuf> {
    let p = repo_path("../shared/scenes");
    if p.is_dir() {
        Some(p)
    } else {
        // Straight to the terminal: the harness captures eprintln! of passing tests.
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "skipped: a real-scene test ({} is absent)", p.display());
        None
    }
}

/// Checks that `part`, a render of `tile`, holds the pixels of `full`, the whole image of
/// width `width`, byte for byte.
pub fn assert_tile_matches(part: &[Vec3], full: &[Vec3], tile: irrgrad::tile::PixelBounds, width: u32) {
    for y in tile.y0..tile.y1 {
        for x in tile.x0..tile.x1 {
            let i = ((y - tile.y0) * tile.width() + x - tile.x0) as usize;
            assert_eq!(part[i], full[(y * width + x) as usize], "pixel ({x}, {y})");
        }
    }
}

/// A pbrt scene: the camera 3 units in front of a quad [−1, 1]² at z = 0 (uv over it) of
/// `material`, with the alpha parameter `mask` (a float texture "cells" is defined: a 4×4
/// checkerboard of 1 and 0), before a two-sided emitter of radiance 1 at z = −1; `film` is the
/// header's film line (and anything else before `WorldBegin`); `instanced` puts the quad in
/// an object placed 0.5 nearer the camera.
pub fn masked_quad_scene(film: &str, material: &str, mask: &str, instanced: bool) -> String {
    let quad = format!(
        r#"Shape "trianglemesh" "point P" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] "integer indices" [0 1 2 0 2 3] "float uv" [0 0 1 0 1 1 0 1] {mask}"#
    );
    let quad = if instanced {
        format!("ObjectBegin \"leaf\"\n{quad}\nObjectEnd\nAttributeBegin Translate 0 0 0.5 ObjectInstance \"leaf\" AttributeEnd")
    } else {
        quad
    };
    format!(
        r#"LookAt 0 0 3  0 0 0  0 1 0
Camera "perspective" "float fov" [30]
{film}
WorldBegin
Texture "cells" "float" "checkerboard" "float uscale" [4] "float vscale" [4] "float tex1" [1] "float tex2" [0]
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [1 1 1] "bool twosided" true
  Shape "trianglemesh" "point P" [-10 -10 -1  10 -10 -1  10 10 -1  -10 10 -1] "integer indices" [0 1 2 0 2 3]
AttributeEnd
{material}
{quad}
"#
    )
}
