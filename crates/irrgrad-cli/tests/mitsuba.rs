//! Mitsuba 3 XML scenes: the shared Cornell boxes load as their files say and render as Mitsuba
//! 3 renders them (golden EXRs written by Mitsuba), and small scenes written here exercise the
//! parser, every shape, spectra, warnings and one-line errors.
//!
//! The golden images were rendered with Mitsuba 3.9.1 (`pip install mitsuba`), variant
//! `scalar_rgb`, from `../shared/scenes/cornell-box-mitsuba/`:
//!
//! ```sh
//! python3 -c "import mitsuba as mi; mi.set_variant('scalar_rgb'); \
//!   s = mi.load_file('cbox-rgb.xml', res=64, spp=1024); \
//!   mi.util.write_bitmap('tests/golden/mitsuba-cbox-rgb-64.exr', mi.render(s, spp=1024))"
//! ```
//!
//! and the same for `cbox.xml` into `mitsuba-cbox-64.exr`.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;

use irrgrad::scene::mitsuba::Define;
use irrgrad::scene::{self, FovAxis, Geometry, SceneDescription, SceneError};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

fn cbox_dir() -> Option<PathBuf> {
    let dir = common::shared_scenes()?.join("cornell-box-mitsuba");
    if dir.is_dir() {
        Some(dir)
    } else {
        let _ = writeln!(std::io::stderr(), "skipped: {} is absent", dir.display());
        None
    }
}

fn close(a: glam::Vec3, b: glam::Vec3, rel: f32) -> bool {
    (a - b).abs().max_element() <= rel * b.abs().max_element().max(1e-3)
}

fn define(name: &str, value: &str) -> Define {
    Define { name: name.into(), value: value.into() }
}

fn reflectance(desc: &SceneDescription, shape: usize) -> glam::Vec3 {
    desc.materials[desc.shapes[shape].material].reflectance.constant().expect("a constant reflectance")
}

#[test]
fn cornell_boxes_load_as_their_files_say() {
    let Some(dir) = cbox_dir() else { return };
    // Mitsuba's own conversion of cbox.xml's spectra (`mi.spectrum_list_to_srgb`, bounded with
    // D65 for reflectances, unbounded without for the emitter), and cbox-rgb.xml's values.
    let spectral = (
        "cbox.xml",
        glam::Vec3::new(20.7108, 10.8546, 2.77115),
        [[0.735013, 0.735625, 0.736264], [0.49132, 0.049228, 0.0509219], [0.0682821, 0.39776, 0.0862908]],
        128,
    );
    let rgb = (
        "cbox-rgb.xml",
        glam::Vec3::new(18.387, 10.9873, 2.75357),
        [[0.885809, 0.698859, 0.666422], [0.570068, 0.0430135, 0.0443706], [0.105421, 0.37798, 0.076425]],
        256,
    );
    for (file, radiance, [white, red, green], spp) in [spectral, rgb] {
        let desc = scene::load(&dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(desc.shapes.len(), 8, "{file}");
        assert_eq!(desc.triangle_count(), 38, "{file}: 36 box triangles and the luminaire's 2");
        assert_eq!((desc.area_light_count(), desc.lights.len()), (1, 0), "{file}");
        let light = desc.shapes[0].emission.expect("the luminaire emits");
        assert!(close(light.radiance, radiance, 0.005), "{file}: radiance {:?}", light.radiance);
        assert!(close(reflectance(&desc, 1), white.into(), 0.005), "{file}: floor {:?}", reflectance(&desc, 1));
        assert!(close(reflectance(&desc, 5), red.into(), 0.01), "{file}: red wall {:?}", reflectance(&desc, 5));
        assert!(close(reflectance(&desc, 4), green.into(), 0.01), "{file}: green wall {:?}", reflectance(&desc, 4));
        let cam = &desc.camera;
        assert!(close(
            cam.world_from_camera.transform_point3(glam::Vec3::ZERO),
            glam::Vec3::new(278.0, 273.0, -800.0),
            1e-6
        ));
        assert!(close(cam.world_from_camera.transform_vector3(glam::Vec3::Z), glam::Vec3::Z, 1e-6));
        // Image right is world −x: the red wall (x ≈ 550) is on the left, as in Mitsuba.
        assert!(close(cam.world_from_camera.transform_vector3(glam::Vec3::X), -glam::Vec3::X, 1e-6));
        assert_eq!(
            (cam.fov_degrees, cam.fov_axis, cam.near_clip, cam.far_clip),
            (39.3077, FovAxis::Smaller, 10.0, 2800.0)
        );
        assert_eq!((desc.film.width, desc.film.height, desc.pixel_samples), (256, 256, Some(spp)), "{file}");
        let created =
            irrgrad::integrator::create(irrgrad::integrator::IntegratorKind::Path, &desc.integrator, &[]).unwrap();
        assert_eq!(
            irrgrad::integrator::Integrator::bounces(&*created.integrator),
            4,
            "{file}: max_depth 6 = 4 bounces"
        );
        let defined =
            scene::load_defined(&dir.join(file), &Default::default(), &[define("res", "64"), define("max_depth", "2")])
                .unwrap();
        assert_eq!((defined.film.width, defined.film.height), (64, 64));
        let created =
            irrgrad::integrator::create(irrgrad::integrator::IntegratorKind::Path, &defined.integrator, &[]).unwrap();
        assert_eq!(irrgrad::integrator::Integrator::bounces(&*created.integrator), 0, "max_depth 2 = direct light");
    }
}

/// Renders `scene` at 256 spp (with `extra` flags) into `out` and checks it against Mitsuba's
/// `reference`: mean luminance within 2 %, MARE below `max_mare`, and not mirrored.
fn matches_mitsuba(scene: &Path, extra: &[&str], reference: &Path, out: &Path, max_mare: f64) {
    let name = scene.file_name().unwrap().to_string_lossy().to_string();
    let exr = out.join(format!("{name}.exr"));
    let status = Command::new(env!("CARGO_BIN_EXE_irrgrad"))
        .arg("render")
        .arg(scene)
        .args(extra)
        .args(["--spp", "256", "--quiet", "-o"])
        .arg(&exr)
        .status()
        .unwrap();
    assert!(status.success(), "{name}");
    let common::images::Comparison { ratio, mare, mirrored } = common::images::compare(&exr, reference);
    let _ =
        writeln!(std::io::stderr(), "{name}: mean luminance ratio {ratio:.4}, MARE {mare:.4} (mirrored {mirrored:.3})");
    assert!((ratio - 1.0).abs() < 0.02, "{name}: mean luminance ratio {ratio}");
    assert!(mare < max_mare, "{name}: MARE {mare} >= {max_mare}");
    assert!(mirrored > 5.0 * mare, "{name}: the image may be mirrored (MARE {mare}, mirrored {mirrored})");
}

#[test]
fn cornell_boxes_render_as_mitsuba_renders_them() {
    let Some(dir) = cbox_dir() else { return };
    let out = tempfile::tempdir().unwrap();
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    // Measured at 64², 256 spp: MARE 0.035 (cbox-rgb) and 0.050 (cbox.xml with its Gaussian
    // reconstruction filter; 0.110 when that was rendered as a box, which the bound refuses).
    for (file, reference, max_mare) in
        [("cbox-rgb.xml", "mitsuba-cbox-rgb-64.exr", 0.06), ("cbox.xml", "mitsuba-cbox-64.exr", 0.08)]
    {
        let scene = dir.join(file);
        matches_mitsuba(&scene, &["-D", "res=64"], &golden.join(reference), out.path(), max_mare);
    }
}

/// Small scenes in `tests/golden/mitsuba-features/` for the conventions the Cornell boxes do not
/// show: an environment map turned by `to_world`, a mirror, a bitmap texture (v = 0 at the top),
/// a checkerboard, point, spot and directional lights, a cube, a cylinder and a disk; `mask`s of
/// a checkerboard and a constant opacity before an emitter without a `<bsdf>` (black in
/// Mitsuba). Their golden images are Mitsuba 3.9.1's (`scalar_rgb`, 1024 spp, box filter):
/// `s = mi.load_file('env.xml', res=48, spp=1024)`, `mi.util.write_bitmap('mitsuba-env.exr', mi.render(s, spp=1024))`.
#[test]
fn feature_scenes_render_as_mitsuba_renders_them() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/mitsuba-features");
    let out = tempfile::tempdir().unwrap();
    // Measured at 256 spp: MARE 0.018 (env), 0.021 (lights) and 0.0049 (mask; a checkerboard
    // opacity read with its colours as Mitsuba's colour evaluation has them, or an emitter
    // that reflects the sky, reads about 25 and 340 times that).
    for (file, reference, max_mare) in [
        ("env.xml", "mitsuba-env.exr", 0.035),
        ("lights.xml", "mitsuba-lights.exr", 0.04),
        ("mask.xml", "mitsuba-mask.exr", 0.015),
    ] {
        matches_mitsuba(&dir.join(file), &[], &dir.join(reference), out.path(), max_mare);
    }
}

/// A camera and a constant sky, so that a snippet renders; `$w` is the film width.
const SENSOR: &str = r#"<sensor type="perspective"><float name="fov" value="45"/>
<transform name="to_world"><lookat origin="0, 0, -5" target="0, 0, 0" up="0, 1, 0"/></transform>
<film type="hdrfilm"><integer name="width" value="$w"/><integer name="height" value="8"/></film></sensor>
<emitter type="constant"><rgb name="radiance" value="1"/></emitter>"#;

/// Writes `body` into a scene (with [`SENSOR`] and `<default name="w" value="8"/>`) in `dir`.
fn scene_file(dir: &Path, body: &str) -> PathBuf {
    let text = format!("<scene version=\"3.0.0\">\n<default name=\"w\" value=\"8\"/>\n{SENSOR}\n{body}\n</scene>\n");
    let path = dir.join("scene.xml");
    std::fs::write(&path, text).unwrap();
    path
}

fn load(dir: &Path, body: &str) -> Result<SceneDescription, SceneError> {
    scene::load(&scene_file(dir, body))
}

const RECT: &str = r#"<shape type="rectangle"/>"#;

#[test]
fn defaults_substitution_and_defines() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene_file(
        dir.path(),
        r#"<default name="w" value="99"/><shape type="rectangle"><string name="x" value="\$w"/></shape>"#,
    );
    let desc = scene::load(&path).unwrap();
    assert_eq!(desc.film.width, 8, "the first <default> wins");
    assert!(desc.warnings.iter().any(|w| w.contains("\"x\" is not supported")), "{:?}", desc.warnings);
    let desc = scene::load_defined(&path, &Default::default(), &[define("w", "16")]).unwrap();
    assert_eq!(desc.film.width, 16, "-D wins over <default>");
    let desc = scene::load_defined(&path, &Default::default(), &[define("nothing", "1")]).unwrap();
    assert!(desc.warnings.iter().any(|w| w.contains("-D nothing")), "{:?}", desc.warnings);
    let e =
        load(dir.path(), r#"<shape type="sphere"><float name="radius" value="$r"/></shape>"#).unwrap_err().to_string();
    assert!(e.ends_with("scene.xml:7: undefined parameter $r (give it with -D r=VALUE or a <default>)"), "{e}");
}

#[test]
fn includes_and_references() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("parts")).unwrap();
    std::fs::write(
        dir.path().join("parts/materials.xml"),
        "<scene version=\"3.0.0\">\n<bsdf type=\"diffuse\" id=\"red\"><rgb name=\"reflectance\" value=\"0.8, 0.1, 0.1\"/></bsdf>\n</scene>",
    )
    .unwrap();
    // The shape refers to the material before the include that defines it (Mitsuba resolves
    // references after parsing).
    let body = r#"<shape type="rectangle"><ref id="red"/></shape>
<include filename="parts/materials.xml"/>
<shape type="cube"><ref name="bsdf" id="red"/></shape>"#;
    let desc = load(dir.path(), body).unwrap();
    assert_eq!(desc.shapes.len(), 2);
    assert_eq!(desc.shapes[0].material, desc.shapes[1].material, "one material per <bsdf>");
    assert_eq!(reflectance(&desc, 0), glam::Vec3::new(0.8, 0.1, 0.1));
    assert!(desc.inputs.iter().any(|p| p.ends_with("parts/materials.xml")), "{:?}", desc.inputs);
    let e = load(dir.path(), "<shape type=\"rectangle\">\n<ref id=\"blue\"/></shape>").unwrap_err().to_string();
    assert!(e.ends_with("scene.xml:8: <ref id=\"blue\">: no object has this id"), "{e}");
    let twice = "<bsdf type=\"diffuse\" id=\"a\"/>\n<bsdf type=\"diffuse\" id=\"a\"/>";
    let e = load(dir.path(), twice).unwrap_err().to_string();
    assert!(e.contains("scene.xml:8: the id \"a\" is used twice (first at"), "{e}");
}

fn positions(desc: &SceneDescription, shape: usize) -> Vec<glam::Vec3> {
    match &desc.shapes[shape].geometry {
        Geometry::Triangles(m) => m.positions.clone(),
        Geometry::Sphere { .. } => panic!("a sphere"),
    }
}

#[test]
fn transforms_apply_in_document_order() {
    let dir = tempfile::tempdir().unwrap();
    let body = r#"<shape type="rectangle"><transform name="to_world">
  <scale x="2"/><rotate y="1" angle="90"/><translate value="1, 2, 3"/></transform></shape>
<shape type="rectangle"><transform name="to_world">
  <matrix value="1 0 0 5  0 1 0 6  0 0 1 7  0 0 0 1"/><scale value="2"/></transform></shape>
<shape type="rectangle"><transform name="to_world"><lookat origin="1, 1, 1" target="1, 1, 2" up="0, 1, 0"/></transform></shape>"#;
    let desc = load(dir.path(), body).unwrap();
    let m = glam::DMat4::from_translation(glam::DVec3::new(1.0, 2.0, 3.0))
        * glam::DMat4::from_rotation_y(90f64.to_radians())
        * glam::DMat4::from_scale(glam::DVec3::new(2.0, 1.0, 1.0));
    let want = m.transform_point3(glam::DVec3::new(-1.0, -1.0, 0.0)).as_vec3();
    assert!(close(positions(&desc, 0)[0], want, 1e-5), "{:?} vs {want:?}", positions(&desc, 0)[0]);
    // Row-major matrix (a translation by 5, 6, 7), then a scale by 2: (−1, −1, 0) → (8, 10, 14).
    assert!(close(positions(&desc, 1)[0], glam::Vec3::new(8.0, 10.0, 14.0), 1e-6), "{:?}", positions(&desc, 1)[0]);
    // Mitsuba's lookat: x = up × dir = (0,1,0) × (0,0,1) = (1,0,0); (−1, −1, 0) → (0, 0, 1).
    assert!(close(positions(&desc, 2)[0], glam::Vec3::new(0.0, 0.0, 1.0), 1e-6), "{:?}", positions(&desc, 2)[0]);
}

/// One mesh for [`serialized`].
struct MeshData<'a> {
    positions: &'a [[f32; 3]],
    triangles: &'a [[u32; 3]],
}

/// A `.serialized` file (format version 4, single precision) of `meshes`, with its end-of-file
/// dictionary, as Mitsuba's `serialized` plugin documents it (Mitsuba 3.9.1 reads such a file
/// back with the same vertices and faces).
fn serialized(meshes: &[MeshData]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for MeshData { positions, triangles } in meshes {
        offsets.push(out.len() as u64);
        out.extend(0x041Cu16.to_le_bytes());
        out.extend(4u16.to_le_bytes());
        let mut raw = Vec::new();
        raw.extend(0x1000u32.to_le_bytes());
        raw.extend(b"mesh\0");
        raw.extend((positions.len() as u64).to_le_bytes());
        raw.extend((triangles.len() as u64).to_le_bytes());
        raw.extend(positions.iter().flatten().flat_map(|c| c.to_le_bytes()));
        raw.extend(triangles.iter().flatten().flat_map(|i| i.to_le_bytes()));
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(&raw).unwrap();
        out.extend(z.finish().unwrap());
    }
    out.extend(offsets.iter().flat_map(|o| o.to_le_bytes()));
    out.extend((meshes.len() as u32).to_le_bytes());
    out
}

#[test]
fn every_shape_type_loads() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0.25\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
        .unwrap();
    std::fs::write(
        dir.path().join("quad.ply"),
        common::ascii_ply(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]], &[&[0, 1, 2, 3]]),
    )
    .unwrap();
    let tri = MeshData { positions: &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], triangles: &[[0, 1, 2]] };
    let quad = MeshData {
        positions: &[[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 2.0, 1.0], [0.0, 2.0, 1.0]],
        triangles: &[[0, 1, 2], [0, 2, 3]],
    };
    std::fs::write(dir.path().join("two.serialized"), serialized(&[tri, quad])).unwrap();
    let body = r#"<shape type="obj"><string name="filename" value="tri.obj"/></shape>
<shape type="ply"><string name="filename" value="quad.ply"/></shape>
<shape type="serialized"><string name="filename" value="two.serialized"/><integer name="shape_index" value="1"/></shape>
<shape type="rectangle"/>
<shape type="cube"/>
<shape type="sphere"><point name="center" value="1, 2, 3"/><float name="radius" value="2"/></shape>
<shape type="disk"><boolean name="flip_normals" value="true"/></shape>
<shape type="cylinder"><float name="radius" value="0.5"/></shape>
<shape type="shapegroup" id="group"><shape type="cube"/><shape type="rectangle"/></shape>
<shape type="instance"><ref id="group"/></shape>
<shape type="instance"><ref id="group"/><transform name="to_world"><translate x="5"/></transform></shape>"#;
    let desc = load(dir.path(), body).unwrap();
    assert!(desc.warnings.is_empty(), "{:?}", desc.warnings);
    let tris: Vec<usize> = desc
        .shapes
        .iter()
        .map(|s| match &s.geometry {
            Geometry::Triangles(m) => m.indices.len(),
            Geometry::Sphere { .. } => 0,
        })
        .collect();
    assert_eq!(&tris[..6], &[1, 2, 2, 2, 12, 0], "obj, ply, serialized[1], rectangle, cube, sphere");
    assert!(tris[6] >= 64 && tris[7] >= 64, "tessellated disk and cylinder: {tris:?}");
    match desc.shapes[0].geometry {
        // Mitsuba flips OBJ texture coordinates.
        Geometry::Triangles(ref m) => assert_eq!(m.uvs.as_ref().unwrap()[0], glam::Vec2::new(0.0, 0.75)),
        _ => unreachable!(),
    }
    assert_eq!(positions(&desc, 2)[1], glam::Vec3::new(2.0, 0.0, 1.0), "the second serialized mesh");
    assert_eq!(
        desc.shapes[5].geometry,
        Geometry::Sphere { center: glam::Vec3::new(1.0, 2.0, 3.0), radius: 2.0, flip_orientation: false }
    );
    match &desc.shapes[6].geometry {
        Geometry::Triangles(m) => assert!(m.flip_orientation, "flip_normals"),
        _ => unreachable!(),
    }
    assert_eq!((desc.objects.len(), desc.instances.len()), (1, 2));
    assert_eq!(desc.objects[0].shapes.len(), 2);
    assert_eq!(desc.instances[1].world_from_object.transform_point3(glam::Vec3::ZERO), glam::Vec3::new(5.0, 0.0, 0.0));
    let e = load(dir.path(), "<shape type=\"serialized\">\n<string name=\"filename\" value=\"two.serialized\"/><integer name=\"shape_index\" value=\"2\"/></shape>").unwrap_err().to_string();
    assert!(e.contains("scene.xml:7: <shape type=\"serialized\">: \"two.serialized\": shape_index 2 is out of range: the file has 2 meshes"), "{e}");
}

#[test]
fn spectra_become_srgb() {
    let dir = tempfile::tempdir().unwrap();
    let body = r#"<shape type="rectangle"><bsdf type="diffuse"><spectrum name="reflectance" value="360:1, 830:1"/></bsdf></shape>
<shape type="rectangle"><emitter type="area"><spectrum name="radiance" type="blackbody"><float name="temperature" value="3000"/></spectrum></emitter></shape>
<shape type="rectangle"><emitter type="area"><spectrum name="radiance" value="1"/></emitter></shape>"#;
    let desc = load(dir.path(), body).unwrap();
    let white = reflectance(&desc, 0);
    assert!(close(white, glam::Vec3::ONE, 0.01), "a flat reflectance of 1 is white: {white}");
    let hot = desc.shapes[1].emission.unwrap().radiance;
    assert!(hot.x > hot.y && hot.y > hot.z && hot.z > 0.0, "3000 K is orange: {hot}");
    let flat = desc.shapes[2].emission.unwrap().radiance;
    let want = irrgrad::scene::spectrum::xyz_to_srgb(1.0, 1.0, 1.0);
    assert!(
        close(flat, want, 1e-6) && flat.x > flat.z,
        "a uniform emitter spectrum is Mitsuba's purple-ish white: {flat}"
    );
}

#[test]
fn a_diffuse_blended_with_a_real_index_conductor_is_plastic() {
    use irrgrad::bsdf::Bsdf;
    let dir = tempfile::tempdir().unwrap();
    let coat = r#"<bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.25"/>
  <rgb name="eta" value="1.5"/><rgb name="k" value="0"/></bsdf>"#;
    let diffuse = r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.08, 0.06"/></bsdf>"#;
    let body = format!(
        "<shape type=\"rectangle\"><bsdf type=\"twosided\"><bsdf type=\"blendbsdf\"><float name=\"weight\" value=\"0.5\"/>{diffuse}{coat}</bsdf></bsdf></shape>
<shape type=\"rectangle\"><bsdf type=\"blendbsdf\"><float name=\"weight\" value=\"0.25\"/>{coat}{diffuse}</bsdf></shape>
<shape type=\"rectangle\"><bsdf type=\"blendbsdf\"><float name=\"weight\" value=\"0.75\"/>{diffuse}<bsdf type=\"roughconductor\"><string name=\"material\" value=\"Cu\"/><string name=\"distribution\" value=\"ggx\"/></bsdf></bsdf></shape>"
    );
    let desc = load(dir.path(), &body).unwrap();
    let material = |i: usize| &desc.materials[desc.shapes[i].material];
    let alpha = glam::Vec2::splat(0.25);
    assert_eq!(material(0).bsdf, Bsdf::Plastic { specular: glam::Vec3::splat(0.5), alpha, eta: 1.5 });
    assert_eq!(reflectance(&desc, 0), glam::Vec3::new(0.4, 0.04, 0.03), "(1 - w) times the diffuse colour");
    assert_eq!(material(1).bsdf, Bsdf::Plastic { specular: glam::Vec3::splat(0.75), alpha, eta: 1.5 }, "either order");
    assert!(close(reflectance(&desc, 1), glam::Vec3::new(0.2, 0.02, 0.015), 1e-6));
    assert!(matches!(material(2).bsdf, Bsdf::Conductor { .. }), "copper is no coat: the heavier BSDF");
    let warned: Vec<&String> = desc.warnings.iter().filter(|w| w.contains("blendbsdf")).collect();
    assert_eq!(warned.len(), 1, "only the copper blend is an approximation: {:?}", desc.warnings);
}

#[test]
fn unknown_plugins_warn_once_and_render_grey() {
    let dir = tempfile::tempdir().unwrap();
    let body = "<shape type=\"rectangle\">\n<bsdf type=\"itu_radio_material\"/></shape>\n<shape type=\"cube\"><bsdf type=\"itu_radio_material\"/></shape>";
    let desc = load(dir.path(), body).unwrap();
    assert_eq!(reflectance(&desc, 0), glam::Vec3::splat(0.5));
    let warned: Vec<&String> = desc.warnings.iter().filter(|w| w.contains("itu_radio_material")).collect();
    assert_eq!(warned.len(), 1, "{:?}", desc.warnings);
    assert!(warned[0].contains("scene.xml:8: <bsdf type=\"itu_radio_material\"> is not supported"), "{}", warned[0]);
}

/// Renders `text` as `bad.xml` with the binary: it must fail with one line naming `at`, and
/// write no image.
fn fails_in_one_line(dir: &Path, name: &str, text: &str, at: &str, cause: &str) {
    let path = dir.join(format!("{name}.xml"));
    std::fs::write(&path, text).unwrap();
    let exr = dir.join(format!("{name}.exr"));
    let out =
        Command::new(env!("CARGO_BIN_EXE_irrgrad")).arg("render").arg(&path).arg("-o").arg(&exr).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{name}: exit status {:?}", out.status);
    assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
    let want = format!("irrgrad: error: {}:{at}: ", path.display());
    assert!(
        stderr.starts_with(&want) && stderr.contains(cause),
        "{name}: {stderr:?} should start {want:?} and say {cause:?}"
    );
    assert!(!exr.exists(), "{name}: an image was written");
}

#[test]
fn bad_input_is_one_line_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let head = format!("<scene version=\"3.0.0\">\n<default name=\"w\" value=\"8\"/>\n{SENSOR}\n");
    fails_in_one_line(
        dir.path(),
        "malformed",
        &format!("{head}<shape type=\"cube\">\n</scene>\n"),
        "8",
        "XML syntax error",
    );
    fails_in_one_line(
        dir.path(),
        "unknown_ref",
        &format!("{head}<shape type=\"cube\">\n<ref id=\"nope\"/></shape></scene>"),
        "8",
        "no object has this id",
    );
    fails_in_one_line(
        dir.path(),
        "missing_file",
        &format!("{head}<shape type=\"obj\">\n<string name=\"filename\" value=\"nowhere.obj\"/></shape></scene>"),
        "7",
        "\"nowhere.obj\"",
    );
    let nan = "<shape type=\"cube\"><transform name=\"to_world\">\n<matrix value=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 nan\"/></transform></shape>";
    fails_in_one_line(dir.path(), "nan_matrix", &format!("{head}{nan}</scene>"), "8", "NaN is not a number here");
    fails_in_one_line(
        dir.path(),
        "no_version",
        "<scene>\n<shape type=\"cube\"/></scene>",
        "1",
        "attribute \"version\" expected",
    );
}

#[test]
fn the_fuzz_entry_point_reads_no_files() {
    let text = b"<scene version=\"3.0.0\"><include filename=\"/etc/passwd\"/></scene>";
    let e = irrgrad_cli::fuzzing::mitsuba_xml(text).unwrap_err();
    assert!(e.contains("file access is disabled"), "{e}");
    let ok = format!("<scene version=\"3.0.0\"><default name=\"w\" value=\"8\"/>{SENSOR}{RECT}</scene>");
    assert_eq!(irrgrad_cli::fuzzing::mitsuba_xml(ok.as_bytes()), Ok(()));
}

#[test]
fn sensor_film_and_integrators_keep_mitsubas_meaning() {
    use irrgrad::integrator::{create, IntegratorKind};
    let dir = tempfile::tempdir().unwrap();
    let sensor = r#"<sensor type="perspective"><float name="fov" value="90"/><string name="fov_axis" value="x"/>
  <float name="near_clip" value="2"/>
  <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="8"/>
  <integer name="crop_offset_x" value="4"/><integer name="crop_width" value="8"/></film></sensor>
<emitter type="constant"/><shape type="rectangle"/>"#;
    let path = dir.path().join("s.xml");
    let integrator = r#"<integrator type="irradiancecache"><float name="error" value="0.2"/><integer name="gather_rays" value="64"/></integrator>"#;
    std::fs::write(&path, format!("<scene version=\"3.0.0\">{sensor}{integrator}</scene>")).unwrap();
    let desc = scene::load(&path).unwrap();
    assert_eq!(desc.film.crop, Some(irrgrad::scene::CropRequest::Pixels([4.0, 12.0, 0.0, 8.0])));
    // fov 90° across x at 16 × 8: the right edge's middle is 45° off the axis, even when the
    // image is rendered at another size.
    for (w, h) in [(16, 8), (8, 16)] {
        let cam = irrgrad::camera::Camera::new(&desc.camera, w, h);
        let ray = cam.ray(glam::Vec2::new(w as f32, h as f32 / 2.0));
        assert!((ray.direction.z - 45f32.to_radians().cos()).abs() < 1e-5, "{w}x{h}: {:?}", ray.direction);
        // near_clip is a depth along the axis: 2 / cos 45° along this ray.
        assert!((ray.tnear - 2.0 * 2f32.sqrt()).abs() < 1e-4, "{}", ray.tnear);
    }
    let created = create(IntegratorKind::IrradianceCache, &desc.integrator, &[]).unwrap();
    assert!(created.warnings.is_empty(), "irrgrad's setting names are read: {:?}", created.warnings);
    // No integrator: Mitsuba's default path tracer, max_depth −1 (unlimited), said so.
    std::fs::write(&path, format!("<scene version=\"3.0.0\">{sensor}</scene>")).unwrap();
    let desc = scene::load(&path).unwrap();
    let created = create(IntegratorKind::Path, &desc.integrator, &[]).unwrap();
    assert_eq!(created.integrator.bounces(), irrgrad::integrator::path::MITSUBA_UNLIMITED_BOUNCES);
    assert!(created.warnings.iter().any(|w| w.contains("max_depth -1 (unlimited)")), "{:?}", created.warnings);
    // A `thinlens`: its aperture (required) and focus distance (the far clip by default).
    let lens = |extra: &str| {
        let xml = format!(
            "<scene version=\"3.0.0\"><sensor type=\"thinlens\">{extra}<float name=\"far_clip\" value=\"50\"/></sensor><emitter type=\"constant\"/><shape type=\"rectangle\"/></scene>"
        );
        std::fs::write(&path, xml).unwrap();
        scene::load(&path).map(|d| (d.camera.lens_radius, d.camera.focal_distance, d.warnings))
    };
    let (radius, focus, warnings) =
        lens(r#"<float name="aperture_radius" value="0.1"/><float name="focus_distance" value="3"/>"#).unwrap();
    assert_eq!((radius, focus), (0.1, 3.0));
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(lens(r#"<float name="aperture_radius" value="0.2"/>"#).unwrap().1, 50.0);
    let e = lens("").unwrap_err().to_string();
    assert!(e.contains("aperture_radius") && e.contains("s.xml:1"), "{e}");
}

/// `<rfilter>`: `gaussian` (its `stddev`, radius 4σ as in Mitsuba), `tent` (`radius`) and `box`
/// become the film's filter, and a film without one gets Mitsuba's default Gaussian; a filter
/// with negative lobes warns once and renders with the box; a non-positive width is an error at
/// its line.
#[test]
fn reconstruction_filters_keep_mitsubas_widths() {
    use irrgrad::scene::FilterDesc;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.xml");
    let with = |rfilter: &str| {
        let sensor = format!(
            r#"<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/>{rfilter}</film></sensor><emitter type="constant"/><shape type="rectangle"/>"#
        );
        std::fs::write(&path, format!("<scene version=\"3.0.0\">\n{sensor}\n</scene>")).unwrap();
        scene::load(&path)
    };
    let filter = |rfilter: &str| {
        let desc = with(rfilter).unwrap();
        (desc.film.filter, desc.warnings)
    };
    let splat = glam::Vec2::splat;
    assert_eq!(
        filter(r#"<rfilter type="gaussian"/>"#),
        (FilterDesc::Gaussian { radius: splat(2.0), sigma: 0.5 }, vec![])
    );
    assert_eq!(
        filter(r#"<rfilter type="gaussian"><float name="stddev" value="0.25"/></rfilter>"#),
        (FilterDesc::Gaussian { radius: splat(1.0), sigma: 0.25 }, vec![])
    );
    assert_eq!(
        filter(r#"<rfilter type="tent"><float name="radius" value="1.5"/></rfilter>"#),
        (FilterDesc::Tent { radius: splat(1.5) }, vec![])
    );
    assert_eq!(filter(r#"<rfilter type="box"/>"#), (FilterDesc::default(), vec![]));
    // No <rfilter>: Mitsuba's default Gaussian, with a film and without one.
    assert_eq!(filter(""), (FilterDesc::Gaussian { radius: splat(2.0), sigma: 0.5 }, vec![]));
    std::fs::write(
        &path,
        "<scene version=\"3.0.0\"><sensor type=\"perspective\"/><emitter type=\"constant\"/><shape type=\"rectangle\"/></scene>",
    )
    .unwrap();
    assert_eq!(scene::load(&path).unwrap().film.filter, FilterDesc::Gaussian { radius: splat(2.0), sigma: 0.5 });
    // Mitsuba's cubics keep radius 2; its Lanczos sinc's lobes are both its radius and τ.
    let mitchell = |b: f32, c: f32| FilterDesc::Mitchell { radius: splat(2.0), b, c };
    assert_eq!(filter(r#"<rfilter type="mitchell"/>"#), (mitchell(1.0 / 3.0, 1.0 / 3.0), vec![]));
    assert_eq!(
        filter(r#"<rfilter type="mitchell"><float name="B" value="0.5"/><float name="C" value="0.25"/></rfilter>"#),
        (mitchell(0.5, 0.25), vec![])
    );
    assert_eq!(filter(r#"<rfilter type="catmullrom"/>"#), (mitchell(0.0, 0.5), vec![]));
    let lanczos = |lobes: f32| FilterDesc::LanczosSinc { radius: splat(lobes), tau: lobes };
    assert_eq!(filter(r#"<rfilter type="lanczos"/>"#), (lanczos(3.0), vec![]));
    assert_eq!(
        filter(r#"<rfilter type="lanczos"><integer name="lobes" value="2"/></rfilter>"#),
        (lanczos(2.0), vec![])
    );
    let (other, warnings) = filter(r#"<rfilter type="kaiser"/>"#);
    assert_eq!(other, FilterDesc::default());
    assert!(warnings.len() == 1 && warnings[0].contains("f.xml:2") && warnings[0].contains("kaiser"), "{warnings:?}");
    let e =
        with("<rfilter type=\"gaussian\">\n<float name=\"stddev\" value=\"0\"/></rfilter>").unwrap_err().to_string();
    assert!(e.contains("f.xml:3") && e.contains("stddev"), "{e}");
    let e =
        with("<rfilter type=\"lanczos\">\n<integer name=\"lobes\" value=\"0\"/></rfilter>").unwrap_err().to_string();
    assert!(e.contains("f.xml:3") && e.contains("lobes"), "{e}");
    let e = with("<rfilter type=\"mitchell\">\n<float name=\"B\" value=\"nan\"/></rfilter>").unwrap_err().to_string();
    assert!(e.contains("f.xml:3") && e.contains('B'), "{e}");
}
