//! `irrgrad convert`: a scene written as pbrt-v4 (meshes as PLY, textures as EXR) renders as
//! the scene it came from, and bad requests get one line and write nothing.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_irrgrad");

/// A scene of every kind of thing the writer handles: textured mesh with normals and uvs,
/// spheres, a conductor, a dielectric, a coated diffuse, instances, an area light, point,
/// distant and infinite lights, an image texture.
const SCENE: &str = r#"LookAt 0 1 4  0 0.8 0  0 1 0
Camera "perspective" "float fov" [40]
Film "rgb" "integer xresolution" [48] "integer yresolution" [32]
Sampler "zsobol" "integer pixelsamples" [4]
PixelFilter "gaussian" "float xradius" [1.25] "float sigma" [0.4]
Integrator "path" "integer maxdepth" [4]
WorldBegin
LightSource "point" "point3 from" [0.5 1.8 0.5] "rgb I" [2 2 2]
LightSource "distant" "point3 from" [0 1 1] "point3 to" [0 0 0] "rgb L" [0.3 0.3 0.3]
LightSource "infinite" "rgb L" [0.05 0.06 0.07]
Texture "checks" "spectrum" "checkerboard" "float uscale" [8] "float vscale" [8] "rgb tex1" [0.8 0.1 0.1] "rgb tex2" [0.1 0.1 0.8]
Texture "picture" "spectrum" "imagemap" "string filename" "picture.exr"
AttributeBegin
  Material "diffuse" "texture reflectance" "checks"
  Shape "trianglemesh" "point3 P" [-2 0 -2  2 0 -2  2 0 2  -2 0 2] "integer indices" [0 1 2 0 2 3] "point2 uv" [0 0 1 0 1 1 0 1] "normal N" [0 1 0 0 1 0 0 1 0 0 1 0]
AttributeEnd
AttributeBegin
  Material "diffuse" "texture reflectance" "picture"
  Shape "trianglemesh" "point3 P" [-1 0.1 -1.5  1 0.1 -1.5  1 1.5 -1.5  -1 1.5 -1.5] "integer indices" [0 1 2 0 2 3] "point2 uv" [0 0 1 0 1 1 0 1]
AttributeEnd
AttributeBegin
  Material "conductor" "float roughness" [0.2]
  Translate -0.7 0.5 0
  Shape "sphere" "float radius" [0.5]
AttributeEnd
AttributeBegin
  Material "dielectric" "float eta" [1.5]
  Translate 0.7 0.5 0
  Shape "sphere" "float radius" [0.4]
AttributeEnd
ObjectBegin "box"
  Material "coateddiffuse" "rgb reflectance" [0.2 0.6 0.2] "float roughness" [0.1]
  Shape "trianglemesh" "point3 P" [0 0 0  0.3 0 0  0.3 0.3 0  0 0.3 0] "integer indices" [0 1 2 0 2 3]
ObjectEnd
AttributeBegin
  Translate 0 0.2 -1
  ObjectInstance "box"
AttributeEnd
AttributeBegin
  Translate 0.2 0.1 -0.8
  Rotate 30 0 1 0
  ObjectInstance "box"
AttributeEnd
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [4 4 4]
  Material "diffuse" "rgb reflectance" [0 0 0]
  Shape "trianglemesh" "point3 P" [-0.3 2 -0.3  0.3 2 -0.3  0.3 2 0.3  -0.3 2 0.3] "integer indices" [0 2 1 0 3 2]
AttributeEnd
"#;

fn irrgrad(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run irrgrad")
}

fn ok(o: Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn pixels(path: &Path) -> Vec<f32> {
    irrgrad::film::Film::read_exr(path).expect("read EXR").pixels.iter().flat_map(|p| p.to_array()).collect()
}

fn render(scene: &Path, exr: &Path) -> Vec<f32> {
    ok(irrgrad(&["render", scene.to_str().unwrap(), "--integrator", "path", "-q", "-o", exr.to_str().unwrap()]));
    pixels(exr)
}

/// The largest difference between two images, relative to the brighter pixel.
fn max_relative_difference(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(1e-3)).fold(0.0, f32::max)
}

fn write_scene(dir: &Path) -> std::path::PathBuf {
    // A 4×4 picture with distinct texels, so a flipped or shifted texture shows.
    let texels =
        (0..16).map(|i| glam::Vec3::new(i as f32 / 16.0, 1.0 - i as f32 / 16.0, (i % 3) as f32 / 3.0)).collect();
    irrgrad::film::Film::from_pixels(4, 4, texels).write_exr(&dir.join("picture.exr")).unwrap();
    let scene = dir.join("scene.pbrt");
    std::fs::write(&scene, SCENE).unwrap();
    scene
}

#[test]
fn a_converted_scene_renders_as_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path());
    let out = dir.path().join("converted/out.pbrt");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    let report = ok(irrgrad(&["convert", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]));
    assert!(report.contains("note: pbrt-v3 plastic is written as pbrt-v4's coateddiffuse"), "{report}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("Shape \"plymesh\"") && text.contains("\"imagemap\"") && text.contains("ObjectInstance"));
    assert!(!text.contains("trianglemesh"), "meshes must go to PLY files");
    assert!(
        text.contains(
            "PixelFilter \"gaussian\" \"float xradius\" [1.25] \"float yradius\" [1.5] \"float sigma\" [0.4]"
        ),
        "{text}"
    );
    let original = render(&scene, &dir.path().join("original.exr"));
    let converted = render(&out, &dir.path().join("converted.exr"));
    // Equal but for the camera matrix inverted twice (last-bit differences).
    let d = max_relative_difference(&original, &converted);
    assert!(d < 1e-5, "converted scene renders differently: max relative difference {d}");
    assert!(original.iter().any(|&v| v > 0.0));
}

/// Filters with negative lobes are written with their parameters, and the converted scene
/// renders as the original under each.
#[test]
fn signed_pixel_filters_convert_with_their_parameters() {
    let gaussian = "PixelFilter \"gaussian\" \"float xradius\" [1.25] \"float sigma\" [0.4]";
    let cases = [
        (
            "PixelFilter \"mitchell\" \"float xradius\" [1.5] \"float B\" [0.25] \"float C\" [0.375]",
            "PixelFilter \"mitchell\" \"float xradius\" [1.5] \"float yradius\" [2] \"float B\" [0.25] \"float C\" [0.375]",
        ),
        (
            "PixelFilter \"sinc\" \"float xradius\" [3] \"float yradius\" [2] \"float tau\" [2.5]",
            "PixelFilter \"sinc\" \"float xradius\" [3] \"float yradius\" [2] \"float tau\" [2.5]",
        ),
    ];
    for (line, written) in cases {
        let dir = tempfile::tempdir().unwrap();
        let scene = write_scene(dir.path());
        std::fs::write(&scene, SCENE.replacen(gaussian, line, 1)).unwrap();
        let out = dir.path().join("converted/out.pbrt");
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        ok(irrgrad(&["convert", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]));
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(text.contains(written), "{line}: {text}");
        let original = render(&scene, &dir.path().join("original.exr"));
        let converted = render(&out, &dir.path().join("converted.exr"));
        let d = max_relative_difference(&original, &converted);
        assert!(d < 1e-5, "{line}: converted scene renders differently: max relative difference {d}");
    }
}

/// The film's clamp of bright samples is written as pbrt-v4's `maxcomponentvalue` and the
/// converted scene renders as the clamped original; pbrt-v3's luminance clamp, which pbrt-v4
/// cannot say, is reported and dropped.
#[test]
fn the_film_clamp_converts() {
    let film = "Film \"rgb\" \"integer xresolution\" [48] \"integer yresolution\" [32]";
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path());
    std::fs::write(&scene, SCENE.replacen(film, &format!("{film} \"float maxcomponentvalue\" [0.25]"), 1)).unwrap();
    let out = dir.path().join("converted/out.pbrt");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    ok(irrgrad(&["convert", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("\"float maxcomponentvalue\" [0.25]"), "{text}");
    let original = render(&scene, &dir.path().join("original.exr"));
    let converted = render(&out, &dir.path().join("converted.exr"));
    assert!(max_relative_difference(&original, &converted) < 1e-5);
    assert!(original.iter().all(|&v| v <= 0.25 * (1.0 + 1e-5)), "the original is not clamped");

    let v3 = SCENE.replacen(film, &format!("{film} \"float maxsampleluminance\" [0.5]"), 1);
    std::fs::write(&scene, v3).unwrap();
    let report = ok(irrgrad(&["convert", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]));
    assert!(report.contains("maxsampleluminance 0.5 (pbrt-v3) has no pbrt-v4 form: dropped"), "{report}");
}

/// A mesh's alpha is written as a float texture, and the converted scene renders the same
/// cut-outs (α is 0 or 1 here, where pbrt-v3's and pbrt-v4's rules agree).
#[test]
fn alpha_cut_outs_convert() {
    let film = "Film \"image\" \"integer xresolution\" [24] \"integer yresolution\" [24]\nSampler \"stratified\" \"integer pixelsamples\" [4]";
    let masked = &common::masked_quad_scene(
        film,
        "Material \"matte\" \"rgb Kd\" [0.5 0.5 0.5]",
        "\"texture alpha\" \"cells\"",
        false,
    );
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("masked.pbrt");
    std::fs::write(&scene, masked).unwrap();
    let out = dir.path().join("converted/out.pbrt");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    let report = ok(irrgrad(&["convert", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]));
    assert!(report.contains("a pbrt-v3 alpha texture is written as pbrt-v4's"), "{report}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("\"float\" \"checkerboard\"") && text.contains("\"texture alpha\""), "{text}");
    let original = render(&scene, &dir.path().join("original.exr"));
    let converted = render(&out, &dir.path().join("converted.exr"));
    assert!(max_relative_difference(&original, &converted) < 1e-5);
    // The cut-outs show: the quad without its alpha renders otherwise.
    let opaque = dir.path().join("opaque.pbrt");
    std::fs::write(&opaque, masked.replace(" \"texture alpha\" \"cells\"", "")).unwrap();
    let unmasked = render(&opaque, &dir.path().join("opaque.exr"));
    assert!(max_relative_difference(&original, &unmasked) > 0.5);
}

#[test]
fn a_shared_pbrt_v3_scene_converts_to_the_same_image() {
    let shared = common::repo_path("../shared/scenes/pbrt-v3-cornell-box/cornell_box.pbrt");
    if !shared.exists() {
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "skipped: a real-scene test ({} is absent)", shared.display());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cornell.pbrt");
    ok(irrgrad(&["convert", shared.to_str().unwrap(), "-o", out.to_str().unwrap()]));
    let args = |scene: &Path, exr: &Path| {
        ok(irrgrad(&[
            "render",
            scene.to_str().unwrap(),
            "--integrator",
            "path",
            "--resolution",
            "48x48",
            "--spp",
            "4",
            "-q",
            "-o",
            exr.to_str().unwrap(),
        ]));
        pixels(exr)
    };
    let a = args(&shared, &dir.path().join("a.exr"));
    let b = args(&out, &dir.path().join("b.exr"));
    let d = max_relative_difference(&a, &b);
    assert!(d < 1e-5, "max relative difference {d}");
}

#[test]
fn bad_conversions_get_one_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path());
    let s = scene.to_str().unwrap();
    let cases: [(&str, &str); 3] =
        [("out.exr", "pbrt"), ("missing-folder/out.pbrt", "missing-folder"), ("scene.pbrt", "scene.pbrt")];
    for (name, needle) in cases {
        let out = dir.path().join(name);
        let before = std::fs::read(&out).ok();
        let o = irrgrad(&["convert", s, "-o", out.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && stderr.trim().lines().count() == 1 && stderr.contains(needle),
            "{name}: {stderr}"
        );
        assert_eq!(std::fs::read(&out).ok(), before, "{name}: the output changed");
    }
    assert!(!dir.path().join("out-files").exists() && !dir.path().join("missing-folder").exists());
    let o = irrgrad(&["convert", dir.path().join("nope.pbrt").to_str().unwrap(), "-o", "x.pbrt"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no such file"));
}
