//! The pbrt loader: directives on small inline scenes, and counts on the real pbrt scenes in
//! ../shared/scenes (skipped with a note when absent). Mesh formats: tests/meshes.rs.
use glam::{Mat4, Vec3, Vec4};
use irrgrad::bsdf::Bsdf;
use irrgrad::scene::{self, pbrt, Dialect, Geometry, LightDesc, SceneDescription, SceneError, Shape, TriangleMesh};
use std::path::Path;
use std::time::Instant;

mod common;
use common::{ascii_ply, shared_scenes as shared};

fn parse(text: &str) -> SceneDescription {
    pbrt::parse_str(text, Path::new("/virtual/test.pbrt")).unwrap_or_else(|e| panic!("parse failed: {e}"))
}

fn parse_err(text: &str) -> String {
    match pbrt::parse_str(text, Path::new("/virtual/test.pbrt")) {
        Ok(_) => panic!("expected an error for {text:?}"),
        Err(e) => e.to_string(),
    }
}

fn mesh(s: &Shape) -> &TriangleMesh {
    match &s.geometry {
        Geometry::Triangles(m) => m,
        g => panic!("expected triangles, got {g:?}"),
    }
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

fn assert_mat(a: Mat4, b: Mat4) {
    assert!(a.abs_diff_eq(b, 1e-5), "{a:?}\n!=\n{b:?}");
}

const TRI: &str = r#"Shape "trianglemesh" "point P" [1 0 0  0 1 0  0 0 1] "integer indices" [0 1 2]"#;

#[test]
fn look_at_gives_world_from_camera() {
    let s = parse(r#"LookAt 1 2 3  1 2 4  0 1 0 Camera "perspective" "float fov" [45] WorldBegin WorldEnd"#);
    assert_mat(s.camera.world_from_camera, Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)));
    assert_eq!(s.camera.fov_degrees, 45.0);
    // Looking down +x with +y up: camera +z → world +x, camera +x (right) → world -z.
    let s = parse(r#"LookAt 0 0 0  1 0 0  0 1 0 Camera "perspective" "float screenwindow" [-1 1 -0.5 0.5]"#);
    let m = s.camera.world_from_camera;
    assert!(close((m * Vec4::Z).truncate(), Vec3::X));
    assert!(close((m * Vec4::X).truncate(), -Vec3::Z));
    assert!(close((m * Vec4::Y).truncate(), Vec3::Y));
    assert_eq!(s.camera.screen_window, Some([-1.0, 1.0, -0.5, 0.5]));
}

#[test]
fn transforms_post_multiply_in_pbrt_order() {
    let s = parse(&format!("WorldBegin Translate 1 0 0 Scale 2 2 2 {TRI}"));
    assert!(close(mesh(&s.shapes[0]).positions[0], Vec3::new(3.0, 0.0, 0.0)));
    assert!(close(mesh(&s.shapes[0]).positions[1], Vec3::new(1.0, 2.0, 0.0)));
    let s = parse(&format!("WorldBegin Rotate 90 0 0 1 {TRI}"));
    assert!(close(mesh(&s.shapes[0]).positions[0], Vec3::Y));
    // The camera's transform does not leak into the world block.
    let s = parse(&format!("Translate 5 5 5 Camera \"perspective\" WorldBegin {TRI}"));
    assert!(close(mesh(&s.shapes[0]).positions[0], Vec3::X));
    assert_mat(s.camera.world_from_camera, Mat4::from_translation(Vec3::splat(-5.0)));
}

#[test]
fn transform_reads_column_major() {
    let s = parse(&format!("WorldBegin Transform [1 0 0 0  0 1 0 0  0 0 1 0  5 6 7 1] {TRI}"));
    assert!(close(mesh(&s.shapes[0]).positions[0], Vec3::new(6.0, 6.0, 7.0)));
    let s = parse(&format!("WorldBegin Scale 2 2 2 ConcatTransform [1 0 0 0  0 1 0 0  0 0 1 0  5 6 7 1] {TRI}"));
    assert!(close(mesh(&s.shapes[0]).positions[0], Vec3::new(12.0, 12.0, 14.0)));
}

#[test]
fn reverse_orientation_and_mirroring_flip() {
    let flips = |pre: &str| {
        let s = parse(&format!("WorldBegin {pre} {TRI} Shape \"sphere\""));
        let sphere_flip = match s.shapes[1].geometry {
            Geometry::Sphere { flip_orientation, .. } => flip_orientation,
            _ => panic!("full sphere under a similarity should stay a sphere"),
        };
        (mesh(&s.shapes[0]).flip_orientation, sphere_flip)
    };
    assert_eq!(flips(""), (false, false));
    assert_eq!(flips("ReverseOrientation"), (true, true));
    assert_eq!(flips("Scale -1 1 1"), (true, true));
    assert_eq!(flips("Scale -1 1 1 ReverseOrientation"), (false, false));
}

#[test]
fn attribute_end_restores_state() {
    let s = parse(&format!(
        r#"WorldBegin
        AttributeBegin
          Material "matte" "rgb Kd" [0.1 0.2 0.3]
          AreaLightSource "diffuse" "rgb L" [4 5 6] "bool twosided" true
          Translate 0 0 10
          {TRI}
        AttributeEnd
        {TRI}
        TransformBegin Translate 1 0 0 TransformEnd
        {TRI}"#
    ));
    assert_eq!(s.shapes.len(), 3);
    let (a, b) = (&s.shapes[0], &s.shapes[1]);
    assert_eq!(s.materials[a.material].reflectance, Vec3::new(0.1, 0.2, 0.3));
    let e = a.emission.expect("first shape emits");
    assert_eq!((e.radiance, e.two_sided), (Vec3::new(4.0, 5.0, 6.0), true));
    assert!(close(mesh(a).positions[0], Vec3::new(1.0, 0.0, 10.0)));
    assert_eq!(b.material, 0);
    assert_eq!(s.materials[0].reflectance, Vec3::splat(0.5));
    assert!(b.emission.is_none());
    assert!(close(mesh(b).positions[0], Vec3::X));
    assert!(close(mesh(&s.shapes[2]).positions[0], Vec3::X));
    assert_eq!(s.area_light_count(), 1);
}

#[test]
fn object_instances() {
    let s = parse(&format!(
        r#"WorldBegin ObjectBegin "tri" {TRI} ObjectEnd
        ObjectInstance "tri" Translate 1 0 0 ObjectInstance "tri" ObjectInstance "nope""#
    ));
    assert_eq!((s.objects.len(), s.instances.len(), s.shapes.len()), (1, 2, 0));
    assert_eq!(s.objects[0].shapes.len(), 1);
    assert_mat(s.instances[1].world_from_object, Mat4::from_translation(Vec3::X));
    assert_eq!(s.triangle_count(), 2);
    assert!(s.warnings.iter().any(|w| w.contains("test.pbrt:2") && w.contains("nope")), "{:?}", s.warnings);
}

const QUAD: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];

#[test]
fn include_and_plymesh_resolve_relative_to_their_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("parts")).unwrap();
    std::fs::write(dir.path().join("parts/quad.ply"), ascii_ply(&QUAD, &[&[0, 1, 2, 3]])).unwrap();
    std::fs::write(dir.path().join("parts/geo.pbrt"), "Shape \"plymesh\" \"string filename\" \"quad.ply\"\n").unwrap();
    let main = dir.path().join("main.pbrt");
    std::fs::write(&main, "WorldBegin\nTranslate 0 0 2\nInclude \"parts/geo.pbrt\"\nWorldEnd\n").unwrap();
    let s = pbrt::load(&main).unwrap();
    assert_eq!(s.shapes.len(), 1);
    assert_eq!(mesh(&s.shapes[0]).indices, vec![[0, 1, 2], [0, 2, 3]]);
    assert!(close(mesh(&s.shapes[0]).positions[2], Vec3::new(1.0, 1.0, 2.0)));
    // A gzipped scene reads the same.
    let gz = dir.path().join("main.pbrt.gz");
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut enc, &std::fs::read(&main).unwrap()).unwrap();
    std::fs::write(&gz, enc.finish().unwrap()).unwrap();
    assert_eq!(pbrt::load(&gz).unwrap().triangle_count(), 2);
    // Missing files are errors with the including line.
    std::fs::write(&main, "WorldBegin\n\nInclude \"missing.pbrt\"\n").unwrap();
    let e = pbrt::load(&main).unwrap_err().to_string();
    assert!(e.contains("main.pbrt:3") && e.contains("missing.pbrt"), "{e}");
    std::fs::write(&main, "WorldBegin\nShape \"plymesh\" \"string filename\" \"none.ply\"\n").unwrap();
    let e = pbrt::load(&main).unwrap_err().to_string();
    assert!(e.contains("main.pbrt:2") && e.contains("none.ply"), "{e}");
}

#[test]
fn materials_named_and_approximated() {
    let s = parse(&format!(
        r#"WorldBegin
        MakeNamedMaterial "red" "string type" "matte" "rgb Kd" [1 0 0]
        MakeNamedMaterial "blue" "string type" "matte" "color Kd" [0 0 1]
        MakeNamedMaterial "half" "string type" "mix" "string namedmaterial1" "red" "string namedmaterial2" "blue" "float amount" 0.25
        NamedMaterial "red" {TRI}
        Material "plastic" {TRI}
        Material "diffuse" "rgb reflectance" [0.3 0.3 0.3] {TRI}
        Material "glass" {TRI}
        Material "glass" "float index" 1.5 {TRI}
        NamedMaterial "half" {TRI}
        Material "metal" {TRI}"#
    ));
    let refl: Vec<Vec3> = s.shapes.iter().map(|sh| s.materials[sh.material].reflectance.constant().unwrap()).collect();
    assert_eq!(refl[0], Vec3::X);
    assert_eq!(refl[1], Vec3::splat(0.25));
    assert_eq!(refl[2], Vec3::splat(0.3));
    assert_eq!(refl[3], Vec3::ZERO);
    assert!(close(refl[5], Vec3::new(0.25, 0.0, 0.75)));
    // Metals and glass have no diffuse part; they are rendered by their BSDFs, not warned about.
    assert_eq!(refl[6], Vec3::ZERO);
    assert!(matches!(s.materials[s.shapes[6].material].bsdf, Bsdf::Conductor { .. }));
    assert_eq!(s.materials[s.shapes[3].material].kind, "glass");
    assert_eq!(s.materials[s.shapes[4].material].bsdf, Bsdf::glass(1.5));
    assert!(matches!(s.materials[s.shapes[1].material].bsdf, Bsdf::Plastic { eta: 1.5, .. }));
    assert_eq!(s.warnings.iter().filter(|w| w.contains("\"glass\"")).count(), 0, "{:?}", s.warnings);
    assert_eq!(s.warnings.iter().filter(|w| w.contains("\"metal\"")).count(), 0, "{:?}", s.warnings);
}

#[test]
fn material_parameters_are_checked() {
    let s = parse(&format!(
        r#"WorldBegin
        Material "metal" "spectrum eta" "metal-Au-eta" "spectrum k" "metal-Au-k" "float roughness" 0 {TRI}
        Material "conductor" "float roughness" 0.25 "float shininess" 3 {TRI}
        Material "mirror" "rgb Kr" [0.5 0.5 0.5] {TRI}"#
    ));
    let b: Vec<Bsdf> = s.shapes.iter().map(|sh| s.materials[sh.material].bsdf).collect();
    let Bsdf::Conductor { eta, alpha, .. } = b[0] else { panic!("{:?}", b[0]) };
    assert!((eta.x - 0.143).abs() < 1e-6 && alpha == glam::Vec2::ZERO, "{eta} {alpha}");
    // pbrt-v4 remaps roughness r to α = √r.
    let Bsdf::Conductor { alpha, .. } = b[1] else { panic!() };
    assert!((alpha.x - 0.5).abs() < 1e-6, "{alpha}");
    assert_eq!(b[2], Bsdf::Mirror { reflectance: Vec3::splat(0.5) });
    assert!(s.warnings.iter().any(|w| w.contains("metal-Au-eta") && w.contains("RGB")), "{:?}", s.warnings);
    assert!(s.warnings.iter().any(|w| w.contains("shininess") && w.contains(":3")), "{:?}", s.warnings);
    let dir = tempfile::tempdir().unwrap();
    let main = dir.path().join("bad.pbrt");
    std::fs::write(&main, "WorldBegin\nMaterial \"glass\" \"float index\" -1\n").unwrap();
    let e = pbrt::load(&main).unwrap_err().to_string();
    assert!(e.contains("bad.pbrt:2") && e.contains("index"), "{e}");
    std::fs::write(&main, "WorldBegin\nMaterial \"mirror\" \"rgb Kr\" [2 2 2]\n").unwrap();
    let e = pbrt::load(&main).unwrap_err().to_string();
    assert!(e.contains("bad.pbrt:2") && e.contains("Kr"), "{e}");
}

#[test]
fn spectrum_blackbody_and_texture_colours() {
    let s = parse(&format!(
        r#"WorldBegin
        Material "matte" "spectrum Kd" [400 0.2 500 0.4 600 0.6] {TRI}
        Texture "t" "spectrum" "constant" "rgb value" [0.1 0.2 0.3]
        Material "matte" "texture Kd" "t" {TRI}
        Texture "img" "spectrum" "wood"
        Material "matte" "texture Kd" "img" {TRI}
        AreaLightSource "area" "blackbody L" [6500 2] {TRI}
        Material "matte" "spectrum Kd" "file.spd" {TRI}"#
    ));
    let refl: Vec<Vec3> = s.shapes.iter().map(|sh| s.materials[sh.material].reflectance.constant().unwrap()).collect();
    assert!(close(refl[0], Vec3::splat(0.4)));
    assert!(close(refl[1], Vec3::new(0.1, 0.2, 0.3)));
    assert_eq!(refl[2], Vec3::splat(0.5));
    assert_eq!(s.shapes[3].emission.unwrap().radiance, Vec3::splat(2.0));
    assert_eq!(refl[4], Vec3::splat(0.5));
    for what in ["wood", "blackbody", "file.spd"] {
        assert!(s.warnings.iter().any(|w| w.contains(what)), "no warning about {what}: {:?}", s.warnings);
    }
}

#[test]
fn unknown_directives_and_parameters_warn_and_continue() {
    let s = parse(&format!(
        "WorldBegin\nFrobnicate \"x\" 1 2 [ 3 'a' ] \"float y\" [1]\nMakeNamedMedium \"m\" \"string type\" \"homogeneous\"\n{TRI} \"float wibble\" 3\nShape \"curve\" \"point P\" [0 0 0]\n{TRI}"
    ));
    assert_eq!(s.shapes.len(), 2);
    for needle in ["test.pbrt:2", "Frobnicate", "test.pbrt:3", "test.pbrt:4", "wibble", "test.pbrt:5", "curve"] {
        assert!(s.warnings.iter().any(|w| w.contains(needle)), "no warning with {needle}: {:?}", s.warnings);
    }
}

/// `PixelFilter` box, gaussian, triangle, mitchell and sinc are read with pbrt-v2/v3's and
/// v4's parameter names and defaults, and a file that names none gets its version's default;
/// other filters are warned about at their line and render with the box.
#[test]
fn pixel_filters_are_read_with_each_versions_names_and_defaults() {
    use irrgrad::scene::FilterDesc;
    let filter = |line: &str| {
        let s = parse(&format!("{line}\nWorldBegin\n{TRI}"));
        assert!(s.warnings.is_empty(), "{line}: {:?}", s.warnings);
        s.film.filter
    };
    let gauss = |r: f32, sigma: f32| FilterDesc::Gaussian { radius: glam::Vec2::splat(r), sigma };
    // pbrt-v3: half-widths 2 and e^(−αx²) with α 2, so σ ½.
    assert_eq!(filter("PixelFilter \"gaussian\""), gauss(2.0, 0.5));
    assert_eq!(
        filter("PixelFilter \"gaussian\" \"float xwidth\" 1 \"float ywidth\" 1 \"float alpha\" 8"),
        gauss(1.0, 0.25)
    );
    // pbrt-v4 (a v4 film first): radius 1.5, σ ½.
    assert_eq!(filter("Film \"rgb\"\nPixelFilter \"gaussian\""), gauss(1.5, 0.5));
    // The version may show after the filter: the default radius follows the whole file.
    assert_eq!(
        filter("PixelFilter \"gaussian\" \"float ywidth\" 1\nFilm \"rgb\""),
        FilterDesc::Gaussian { radius: glam::Vec2::new(1.5, 1.0), sigma: 0.5 }
    );
    assert_eq!(
        filter("PixelFilter \"gaussian\" \"float xradius\" 3 \"float yradius\" 3 \"float sigma\" 1"),
        gauss(3.0, 1.0)
    );
    assert_eq!(filter("PixelFilter \"triangle\""), FilterDesc::Tent { radius: glam::Vec2::splat(2.0) });
    assert_eq!(
        filter("PixelFilter \"box\" \"float xwidth\" 1 \"float ywidth\" 0.5"),
        FilterDesc::Box { radius: glam::Vec2::new(1.0, 0.5) }
    );
    assert_eq!(filter("PixelFilter \"box\""), FilterDesc::default());
    // Without a PixelFilter: pbrt-v3's default box, pbrt-v4's default Gaussian.
    assert_eq!(parse(&format!("WorldBegin\n{TRI}")).film.filter, FilterDesc::default());
    assert_eq!(parse(&format!("Film \"rgb\"\nWorldBegin\n{TRI}")).film.filter, gauss(1.5, 0.5));
    assert_eq!(filter("Film \"rgb\"\nPixelFilter \"box\""), FilterDesc::default());
    // Mitchell's cubic (B, C ⅓ each, half-width 2) and the Lanczos-windowed sinc (half-width 4,
    // τ 3) in v3's and v4's spellings.
    let mitchell = |r: f32, b: f32, c: f32| FilterDesc::Mitchell { radius: glam::Vec2::splat(r), b, c };
    assert_eq!(filter("PixelFilter \"mitchell\""), mitchell(2.0, 1.0 / 3.0, 1.0 / 3.0));
    assert_eq!(
        filter("PixelFilter \"mitchell\" \"float xwidth\" 3 \"float ywidth\" 3 \"float B\" 0 \"float C\" 0.5"),
        mitchell(3.0, 0.0, 0.5)
    );
    assert_eq!(
        filter("Film \"rgb\"\nPixelFilter \"mitchell\" \"float xradius\" 1.5 \"float yradius\" 1.5 \"float B\" 1"),
        mitchell(1.5, 1.0, 1.0 / 3.0)
    );
    let sinc = |r: f32, tau: f32| FilterDesc::LanczosSinc { radius: glam::Vec2::splat(r), tau };
    assert_eq!(filter("PixelFilter \"sinc\""), sinc(4.0, 3.0));
    assert_eq!(
        filter("Film \"rgb\"\nPixelFilter \"sinc\" \"float xradius\" 2 \"float yradius\" 2 \"float tau\" 2"),
        sinc(2.0, 2.0)
    );
    let s = parse(&format!("PixelFilter \"kaiser\" \"float alpha\" 4\nWorldBegin\n{TRI}"));
    assert_eq!(s.film.filter, FilterDesc::default());
    assert!(
        s.warnings.iter().any(|w| w.contains("test.pbrt:1") && w.contains("\"kaiser\"") && w.contains("box")),
        "{:?}",
        s.warnings
    );
    let e = parse_err(&format!("PixelFilter \"gaussian\" \"float sigma\" -1\nWorldBegin\n{TRI}"));
    assert!(e.contains("test.pbrt:1") && e.contains("sigma"), "{e}");
    for (params, needle) in [("\"float tau\" 0", "tau"), ("\"float B\" 1e9", "B"), ("\"float C\" -1e30", "C")] {
        let kind = if needle == "tau" { "sinc" } else { "mitchell" };
        let e = parse_err(&format!("\nPixelFilter \"{kind}\" {params}\nWorldBegin\n{TRI}"));
        assert!(e.contains("test.pbrt:2") && e.contains(needle), "{params}: {e}");
    }
    // Lobes that nearly cancel the filter's mass leave (almost) nothing to normalise a pixel
    // by: B 100 makes ∫|f| / ∫f about 1,700 over the plane.
    let e = parse_err(&format!("PixelFilter \"mitchell\" \"float B\" 100 \"float C\" 0\nWorldBegin\n{TRI}"));
    assert!(e.contains("test.pbrt:1") && e.contains("cancel"), "{e}");
}

#[test]
fn syntax_errors_name_file_and_line() {
    let e = parse_err("WorldBegin\n\nShape \"sphere\" \"float radius\" [1\nAttributeBegin");
    assert!(e.contains("test.pbrt:3") && e.contains("']'"), "{e}");
    let e = parse_err("WorldBegin\nShape \"sphere\n");
    assert!(e.contains("test.pbrt:2") && e.contains("unterminated"), "{e}");
    let e = parse_err("\nTranslate 1 x 2");
    assert!(e.contains("test.pbrt:2") && e.contains("number expected"), "{e}");
    let e = parse_err("WorldBegin\n]\n");
    assert!(e.contains("test.pbrt:2") && e.contains("unbalanced"), "{e}");
    let e = parse_err("WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 5]");
    assert!(e.contains("test.pbrt:2") && e.contains("out of range"), "{e}");
    assert!(matches!(pbrt::parse_str("Scale 1 1", Path::new("a.pbrt")), Err(SceneError::Syntax { .. })));
}

#[test]
fn non_finite_vertex_is_an_error() {
    let e = parse_err("WorldBegin\nShape \"trianglemesh\"\n \"point P\" [0 0 0 1 0 0\n nan 1 0]");
    assert!(e.contains("test.pbrt:4") && e.contains("non-finite"), "{e}");
    let e = parse_err("WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 1e999 1 0]");
    assert!(e.contains("test.pbrt:2"), "{e}");
}

#[test]
fn lights_through_the_ctm() {
    let s = parse(
        r#"WorldBegin Translate 1 0 0
        LightSource "point" "rgb I" [1 2 3] "point from" [0 1 0] "float scale" 2
        LightSource "spot" "point from" [0 0 0] "point to" [0 0 -1] "float coneangle" 30 "float conedeltaangle" 10
        Rotate 90 0 1 0
        LightSource "distant" "point from" [0 0 0] "point to" [0 0 1] "rgb L" [3 3 3]
        LightSource "infinite"
        LightSource "goniometric""#,
    );
    assert_eq!(s.lights.len(), 4);
    assert_eq!(
        s.lights[0],
        LightDesc::Point { position: Vec3::new(1.0, 1.0, 0.0), intensity: Vec3::new(2.0, 4.0, 6.0) }
    );
    match s.lights[1] {
        LightDesc::Spot { position, direction, cos_total, cos_falloff_start, falloff, .. } => {
            assert!(close(position, Vec3::X) && close(direction, -Vec3::Z));
            assert!((cos_total - 30f32.to_radians().cos()).abs() < 1e-6);
            assert!((cos_falloff_start - 20f32.to_radians().cos()).abs() < 1e-6);
            assert_eq!(falloff, scene::SpotFalloff::Quartic);
        }
        ref l => panic!("{l:?}"),
    }
    match s.lights[2] {
        LightDesc::Distant { direction, irradiance } => {
            assert!(close(direction, Vec3::X), "{direction}");
            assert_eq!(irradiance, Vec3::splat(3.0));
        }
        ref l => panic!("{l:?}"),
    }
    assert_eq!(s.lights[3], LightDesc::Infinite { radiance: Vec3::ONE });
    assert!(s.warnings.iter().any(|w| w.contains("goniometric")));
}

/// The camera's exposure scales every emitter, which for linear transport is the image scaled:
/// pbrt-v4's sensor films by exposure time × ISO / 100 (`shutterclose − shutteropen`), any
/// film by its `scale` (pbrt-v3's `image`); the defaults leave the light as the file gives it.
#[test]
fn the_films_exposure_scales_every_emitter() {
    let world = r#"WorldBegin
        LightSource "point" "rgb I" [1 2 3]
        LightSource "infinite" "rgb L" [0.5 0.5 0.5]
        AttributeBegin AreaLightSource "diffuse" "rgb L" [4 4 4] Shape "sphere" AttributeEnd
        ObjectBegin "lamp" AreaLightSource "diffuse" "rgb L" [2 2 2] Shape "trianglemesh" "point P" [0 0 0 1 0 0 0 1 0] ObjectEnd
        ObjectInstance "lamp""#;
    let factor = |header: &str| {
        let s = parse(&format!("{header}\n{world}"));
        let point = match s.lights[0] {
            LightDesc::Point { intensity, .. } => intensity,
            ref l => panic!("{l:?}"),
        };
        let sky = match s.lights[1] {
            LightDesc::Infinite { radiance } => radiance,
            ref l => panic!("{l:?}"),
        };
        let area = s.shapes[0].emission.as_ref().unwrap().radiance;
        let instanced = s.objects[0].shapes[0].emission.as_ref().unwrap().radiance;
        let k = point.x;
        for (got, given) in [
            (point, Vec3::new(1.0, 2.0, 3.0)),
            (sky, Vec3::splat(0.5)),
            (area, Vec3::splat(4.0)),
            (instanced, Vec3::splat(2.0)),
        ] {
            assert!((got - k * given).length() < 1e-5 * k.max(1.0), "{header}: {got} against {k} × {given}");
        }
        (k, s.warnings)
    };
    assert_eq!(factor("").0, 1.0);
    assert_eq!(factor(r#"Film "rgb""#).0, 1.0);
    assert_eq!(factor(r#"Film "rgb" "float iso" 400"#).0, 4.0);
    assert_eq!(factor(r#"Camera "perspective" "float shutterclose" 0.5 Film "rgb" "float iso" 400"#).0, 2.0);
    assert_eq!(
        factor(r#"Film "gbuffer" "float iso" 50 Camera "perspective" "float shutteropen" 1 "float shutterclose" 0"#).0,
        0.5
    );
    // pbrt-v3's film: its scale; the shutter does not expose it, and it has no ISO.
    assert_eq!(factor(r#"Camera "perspective" "float shutterclose" 0.5 Film "image" "float scale" 3"#).0, 3.0);
    let (k, warnings) = factor(r#"Film "image" "float iso" 400"#);
    assert_eq!(k, 1.0);
    assert!(warnings.iter().any(|w| w.contains("\"iso\"") && w.contains("ignored")), "{warnings:?}");
    // What the film would do to colour is said, not done; its clamp is read (below).
    let (k, warnings) = factor(
        r#"Film "rgb" "string sensor" "canon_eos_5d_mkiv" "float whitebalance" 5500 "float maxcomponentvalue" 10"#,
    );
    assert_eq!(k, 1.0);
    assert!(warnings.iter().any(|w| w.contains("white balance")), "{warnings:?}");
    assert!(!warnings.iter().any(|w| w.contains("maxcomponentvalue")), "{warnings:?}");
    for bad in [r#"Film "rgb" "float iso" 0"#, r#"Film "rgb" "float iso" -100"#, r#"Film "image" "float scale" -1"#] {
        let e = parse_err(&format!("{bad}\n{world}"));
        assert!(e.contains("test.pbrt:1") && e.contains("Film"), "{bad}: {e}");
    }
}

/// The film's clamp of bright samples: pbrt-v4's `maxcomponentvalue` and pbrt-v3's
/// `maxsampleluminance` are read as given, none is no clamp, and a limit that is not positive
/// is an error at the film's line.
#[test]
fn the_film_clamp_of_bright_samples_is_read() {
    let world = "WorldBegin\nShape \"sphere\"";
    let clamp = |film: &str| parse(&format!("{film}\n{world}")).film.clamp;
    assert!(clamp("").is_off());
    assert!(clamp(r#"Film "rgb""#).is_off());
    let v4 = clamp(r#"Film "rgb" "float maxcomponentvalue" [10]"#);
    assert_eq!((v4.max_component, v4.max_luminance), (10.0, f32::INFINITY));
    let v3 = clamp(r#"Film "image" "float maxsampleluminance" [2.5]"#);
    assert_eq!((v3.max_component, v3.max_luminance), (f32::INFINITY, 2.5));
    for bad in [
        r#"Film "rgb" "float maxcomponentvalue" [0]"#,
        r#"Film "rgb" "float maxcomponentvalue" [-1]"#,
        r#"Film "image" "float maxsampleluminance" [0]"#,
    ] {
        let e = parse_err(&format!("{bad}\n{world}"));
        assert!(e.contains("test.pbrt:1") && e.contains("must be a positive number"), "{bad}: {e}");
    }
}

/// What irrgrad draws without (bump and normal maps, displacement) is said once, at the first
/// place that asks for it, not dropped quietly; alpha cut-outs are read (an alpha of 1 is none).
#[test]
fn bump_maps_are_said_to_be_left_out_and_alpha_is_read() {
    let s = parse(
        r#"WorldBegin
        Texture "bumps" "float" "checkerboard"
        Material "diffuse" "texture displacement" "bumps"
        Material "conductor" "texture displacement" "bumps"
        Shape "trianglemesh" "point P" [0 0 0 1 0 0 0 1 0] "float alpha" 1
        Shape "trianglemesh" "point P" [0 0 0 1 0 0 0 1 0] "texture alpha" "bumps"
        Shape "trianglemesh" "point P" [0 0 0 1 0 0 0 1 0] "float alpha" 0.5"#,
    );
    let said = |needle: &str| s.warnings.iter().filter(|w| w.contains(needle)).cloned().collect::<Vec<_>>();
    let bump = said("bump and normal maps are not applied");
    assert_eq!(bump.len(), 1, "{:?}", s.warnings);
    assert!(bump[0].contains("test.pbrt:3"), "{bump:?}");
    assert!(said("alpha").is_empty(), "{:?}", s.warnings);
    assert_eq!(s.shapes.len(), 3);
    assert!(s.shapes[0].alpha.is_none(), "an alpha of 1 cuts nothing");
    assert!(s.shapes[1].alpha.as_ref().is_some_and(|a| a.texture.varies()));
    assert!(s.shapes[2].alpha.as_ref().is_some_and(|a| a.texture.constant() == Some(glam::Vec3::splat(0.5))));
}

/// pbrt's thin lens: `lensradius` and `focaldistance` (10⁶ by default) reach the camera; bad
/// values are errors at their line.
#[test]
fn the_cameras_lens_is_read() {
    let s = parse("Camera \"perspective\" \"float lensradius\" 0.05 \"float focaldistance\" 3\nWorldBegin");
    assert_eq!((s.camera.lens_radius, s.camera.focal_distance), (0.05, 3.0));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let s = parse("Camera \"perspective\"\nWorldBegin");
    assert_eq!((s.camera.lens_radius, s.camera.focal_distance), (0.0, 1e6));
    for bad in
        ["\"float lensradius\" -1", "\"float focaldistance\" 0", "\"float lensradius\" 0.1 \"float focaldistance\" -2"]
    {
        let e = parse_err(&format!("Camera \"perspective\" {bad}\nWorldBegin"));
        assert!(e.contains("test.pbrt:1") && e.contains("Camera"), "{bad}: {e}");
    }
}

#[test]
fn options_integrator_and_coordinate_systems() {
    let s = parse(
        r#"Film "image" "integer xresolution" 320 "integer yresolution" [200] "string filename" "out.exr"
        Sampler "halton" "integer pixelsamples" 16
        PixelFilter "box"
        SurfaceIntegrator "path" "integer maxdepth" [3]
        Translate 0 0 -4 Camera "perspective"
        WorldBegin CoordSysTransform "camera" Shape "sphere" "float radius" 2"#,
    );
    assert_eq!((s.film.width, s.film.height, s.film.filename.as_deref()), (320, 200, Some("out.exr")));
    assert_eq!(s.pixel_samples, Some(16));
    assert_eq!((s.integrator.name.as_str(), s.integrator.dialect), ("path", Dialect::V2));
    assert_eq!(s.integrator.params.float("maxdepth"), Some(3.0));
    match s.shapes[0].geometry {
        Geometry::Sphere { center, radius, .. } => assert!(close(center, Vec3::new(0.0, 0.0, 4.0)) && radius == 2.0),
        ref g => panic!("{g:?}"),
    }
    let s = parse(r#"Integrator "path" "integer maxdepth" 5"#);
    assert_eq!(s.integrator.dialect, Dialect::V3);
}

/// Every triangle's (p1 − p0) × (p2 − p0) must point away from the axis (or up for a disk).
fn assert_outward(m: &TriangleMesh, outward: impl Fn(Vec3) -> Vec3) {
    assert!(!m.indices.is_empty());
    for t in &m.indices {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let n = (b - a).cross(c - a);
        assert!(n.dot(outward((a + b + c) / 3.0)) > 0.0, "inward triangle {a} {b} {c}");
    }
}

/// An octahedron as pbrt's `loopsubdiv` control mesh, scaled by 2 and moved to z = 5: the
/// subdivided surface has 8·4^levels triangles (pbrt-v4's `levels`, v2/v3's `nlevels`, 3 by
/// default), its control corners at their limit points (half way in, χ = 1/8 at valence 4),
/// every vertex inside the control hull, and normals that face out.
#[test]
fn loopsubdiv_subdivides_to_the_limit_surface_in_world_space() {
    let octahedron = r#""point P" [1 0 0 -1 0 0 0 1 0 0 -1 0 0 0 1 0 0 -1]
        "integer indices" [0 2 4 2 1 4 1 3 4 3 0 4 2 0 5 1 2 5 3 1 5 0 3 5]"#;
    let s = parse(&format!(
        "WorldBegin Translate 0 0 5 Scale 2 2 2\nShape \"loopsubdiv\" {octahedron}\n\
         Shape \"loopsubdiv\" \"integer levels\" 1 {octahedron}\nShape \"loopsubdiv\" \"integer nlevels\" 0 {octahedron}"
    ));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let counts: Vec<usize> = s.shapes.iter().map(|sh| mesh(sh).indices.len()).collect();
    assert_eq!(counts, [512, 32, 8]);
    let centre = Vec3::new(0.0, 0.0, 5.0);
    for sh in &s.shapes {
        let m = mesh(sh);
        assert!((m.positions[0] - (centre + Vec3::X)).length() < 1e-5, "{}", m.positions[0]);
        let normals = m.normals.as_ref().expect("limit normals");
        for (p, n) in m.positions.iter().zip(normals) {
            let out = p - centre;
            assert!(out.length() <= 2.0 && out.abs().element_sum() <= 2.0 + 1e-5, "{p} outside the hull");
            assert!(n.dot(out.normalize()) > 0.8, "normal {n} at {p}");
        }
        assert_outward(m, |p| p - centre);
    }
    // Meshes Loop's rules cannot read render as they are, with a warning; bad levels are errors.
    let fin = r#""point P" [0 0 0 1 0 0 0 1 0 0 -1 0 0 0 1] "integer indices" [0 1 2 1 0 3 1 0 4]"#;
    let s = parse(&format!("WorldBegin\nShape \"loopsubdiv\" {fin}"));
    assert_eq!(mesh(&s.shapes[0]).indices.len(), 3);
    assert!(s.warnings.iter().any(|w| w.contains("unsubdivided") && w.contains("test.pbrt:2")), "{:?}", s.warnings);
    for (levels, needle) in [("-1", "whole number"), ("1.5", "whole number"), ("13", "lower \"levels\"")] {
        let e = parse_err(&format!("WorldBegin\nShape \"loopsubdiv\" \"integer levels\" {levels} {octahedron}"));
        assert!(e.contains(needle) && e.contains("test.pbrt:2"), "{levels}: {e}");
    }
}

#[test]
fn quadrics_tessellate_outward_in_world_space() {
    let s = parse(
        r#"WorldBegin Translate 0 0 5
        Shape "disk" "float height" 1 "float radius" 2 "float innerradius" 0.5
        Shape "disk" "float phimax" 90
        Shape "cylinder" "float radius" 0.5 "float zmin" -1 "float zmax" 2 "float phimax" 180
        Shape "sphere" "float zmin" -0.5 "float zmax" 0.8
        Scale 1 1 3 Shape "sphere""#,
    );
    assert_eq!(s.shapes.len(), 5);
    let d = mesh(&s.shapes[0]);
    assert_outward(d, |_| Vec3::Z);
    assert!(d.positions.iter().all(|p| (p.z - 6.0).abs() < 1e-5 && p.truncate().length() > 0.49));
    assert_outward(mesh(&s.shapes[1]), |_| Vec3::Z);
    assert!(mesh(&s.shapes[1]).positions.iter().all(|p| p.x >= -1e-6 && p.y >= -1e-6));
    let c = mesh(&s.shapes[2]);
    assert_outward(c, |p| Vec3::new(p.x, p.y, 0.0));
    assert!(c.positions.iter().all(|p| p.y >= -1e-6 && (4.0 - 1e-5..=7.0 + 1e-5).contains(&p.z)));
    let sp = mesh(&s.shapes[3]);
    assert_outward(sp, |p| p - Vec3::new(0.0, 0.0, 5.0));
    assert!(sp.positions.iter().all(|p| (4.5 - 1e-5..=5.8 + 1e-5).contains(&p.z)));
    // A non-uniformly scaled full sphere is tessellated, outward in world space.
    let e = mesh(&s.shapes[4]);
    assert_outward(e, |p| (p - Vec3::new(0.0, 0.0, 5.0)) * Vec3::new(1.0, 1.0, 1.0 / 9.0));
    assert!(!e.flip_orientation);
    let s = parse(r#"WorldBegin Scale -1 1 1 Shape "cylinder""#);
    assert!(mesh(&s.shapes[0]).flip_orientation);
}

#[test]
fn shared_pbrt_scenes() {
    let Some(dir) = shared() else { return };
    let s = pbrt::load(&dir.join("pbrt-v3-cornell-box/cornell_box.pbrt")).unwrap();
    // 6 inline meshes: the 2-triangle light quad, two 12-triangle boxes and three room meshes.
    assert_eq!((s.shapes.len(), s.triangle_count(), s.area_light_count()), (6, 36, 1));
    assert_eq!((s.film.width, s.film.height, s.pixel_samples), (500, 500, Some(128)));
    assert!(s.shapes.iter().all(|sh| !mesh(sh).flip_orientation));

    let s = pbrt::load(&dir.join("pbrt-v3-veach-mis/mis.pbrt")).unwrap();
    let spheres = s.shapes.iter().filter(|sh| matches!(sh.geometry, Geometry::Sphere { .. })).count();
    let plys = s.shapes.iter().filter(|sh| matches!(sh.geometry, Geometry::Triangles(_))).count();
    assert_eq!((spheres, plys, s.area_light_count()), (5, 5, 5));
    assert!(s.shapes.iter().all(|sh| sh.emission.is_some() == matches!(sh.geometry, Geometry::Sphere { .. })));
    assert_eq!(s.integrator.params.float("maxdepth"), Some(1.0));
    assert_eq!((s.film.width, s.film.height), (1152, 864));

    let t = Instant::now();
    let s = pbrt::load(&dir.join("pbrt-v3-conference-room/conference_room.pbrt.gz")).unwrap();
    eprintln!("conference room: parsed in {:.3} s", t.elapsed().as_secs_f64());
    let mut meshes = (0, 0);
    let (mut spheres, mut cylinders, mut disks, mut other) = (0, 0, 0, 0);
    for sh in &s.shapes {
        match &sh.geometry {
            Geometry::Sphere { .. } => spheres += 1,
            // Tessellated quadrics lie on a circle: all points share their distance from the
            // axis (cylinder) or lie in one plane (disk); mesh triangles are counted separately.
            Geometry::Triangles(m) => match quadric_kind(m) {
                Some("disk") => disks += 1,
                Some("cylinder") => cylinders += 1,
                _ => {
                    meshes.0 += 1;
                    meshes.1 += m.indices.len();
                }
            },
        }
        other += usize::from(sh.material >= s.materials.len());
    }
    assert_eq!(meshes, (2_188, 122_292));
    assert_eq!((spheres, cylinders, disks, other), (536, 761, 62, 0));
    // All 32 area lights are inline triangle meshes (the glowing letters and ceiling panels).
    let lit: Vec<&Shape> = s.shapes.iter().filter(|sh| sh.emission.is_some()).collect();
    assert_eq!(s.area_light_count(), 32);
    assert!(lit.iter().all(|sh| matches!(&sh.geometry, Geometry::Triangles(m) if quadric_kind(m).is_none())));
    // 24 "luminaire" panels (lum_bright, L 1.55) and the 8 meshes of the "EXIT" letters (alpha_mat).
    let bright = lit.iter().filter(|sh| sh.emission.unwrap().radiance == Vec3::splat(1.55)).count();
    let letters = lit.iter().filter(|sh| sh.emission.unwrap().radiance == Vec3::new(1.0, 0.05, 0.025)).count();
    assert_eq!((bright, letters), (24, 8));
    assert_eq!(s.materials.len(), 49);
}

/// Tells our tessellated full disks and cylinders (a 64-segment ring grid: 130 points, 64 or 128
/// triangles, no normals) apart from scene meshes; a disk's points lie in one plane.
fn quadric_kind(m: &TriangleMesh) -> Option<&'static str> {
    if m.positions.len() != 130 || m.normals.is_some() || !matches!(m.indices.len(), 64 | 128) {
        return None;
    }
    let [a, b, c] = m.indices[0].map(|i| m.positions[i as usize]);
    let n = (b - a).cross(c - a).normalize();
    let planar = m.positions.iter().all(|p| (*p - a).dot(n).abs() < 1e-4 * (*p - a).length().max(1e-6));
    Some(if planar { "disk" } else { "cylinder" })
}

#[test]
fn pbrt_v4_spellings() {
    let s = parse(
        r#"WorldBegin LightSource "spot" "point3 from" [0 0 0] "point3 to" [0 1 0]
        Material "diffuse" "rgb reflectance" [0.2 0.3 0.4]
        Shape "trianglemesh" "point3 P" [0 0 0 1 0 0 0 1 0] "normal3 N" [0 0 1 0 0 1 0 0 1]"#,
    );
    assert!(
        matches!(s.lights[0], LightDesc::Spot { falloff: scene::SpotFalloff::Smoothstep, direction, .. } if close(direction, Vec3::Y))
    );
    assert_eq!(s.materials[s.shapes[0].material].reflectance, Vec3::new(0.2, 0.3, 0.4));
    assert_eq!(mesh(&s.shapes[0]).indices, vec![[0, 1, 2]]);
    assert_eq!(mesh(&s.shapes[0]).normals, Some(vec![Vec3::Z; 3]));
    let e = parse_err("WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"normal N\" [0 0 1]");
    assert!(e.contains("test.pbrt:2") && e.contains("normal N"), "{e}");
}
