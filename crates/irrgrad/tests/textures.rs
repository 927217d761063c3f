//! Textures and environment maps: exact texel reads, bilinear midpoints, sRGB decoding, the
//! procedural classes at known (u, v), UVs from each mesh format, environment-map sampling
//! (the pdf integrates to one, the estimate of irradiance matches quadrature), and textured
//! detail surviving the irradiance cache's interpolation.
mod common;
use common::*;
use glam::{Mat3, Vec2, Vec3};
use irrgrad::cache::CacheSettings;
use irrgrad::environment::{Environment, EnvironmentMap, MapLayout};
use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::scene::{pbrt, Geometry, LightDesc, SceneDescription};
use irrgrad::texture::{image::parse_pfm, image::srgb_to_linear, Image, Texture};
use std::f32::consts::PI;
use std::path::Path;
use std::sync::Arc;

/// Writes an 8-bit RGB PNG, rows from the top.
fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(rgb).unwrap();
}

/// A PFM (little-endian RGB), `rows` from the top (the file stores them bottom-up).
fn pfm_bytes(w: usize, h: usize, rows_top_down: &[Vec3]) -> Vec<u8> {
    let mut out = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
    for y in (0..h).rev() {
        for x in 0..w {
            let c = rows_top_down[y * w + x];
            for v in [c.x, c.y, c.z] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

fn parse_in(dir: &Path, text: &str) -> SceneDescription {
    let path = dir.join("scene.pbrt");
    std::fs::write(&path, text).unwrap();
    pbrt::load(&path).unwrap_or_else(|e| panic!("parse failed: {e}"))
}

/// The reflectance texture of the scene's first shape.
fn kd(s: &SceneDescription) -> &Texture {
    &s.materials[s.shapes[0].material].reflectance
}

const TRI: &str = r#"Shape "trianglemesh" "point P" [0 0 0 1 0 0 1 1 0] "integer indices" [0 1 2]"#;

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

#[test]
fn srgb_decoding_matches_the_standard() {
    assert_eq!(srgb_to_linear(0.0), 0.0);
    assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
    // Below the knee: x / 12.92; above: ((x + 0.055) / 1.055)^2.4 (IEC 61966-2-1).
    assert!((srgb_to_linear(0.04) - 0.04 / 12.92).abs() < 1e-7);
    assert!((srgb_to_linear(128.0 / 255.0) - 0.215_860_5).abs() < 1e-6, "{}", srgb_to_linear(128.0 / 255.0));
    assert!((srgb_to_linear(0.5) - 0.214_041_14).abs() < 1e-6);
}

/// A 4×2 PNG: each texel read back exactly at its centre (sRGB-decoded by default, raw with
/// "linear"), the bilinear midpoint of two texels is their mean, and t runs up the image.
#[test]
fn imagemap_texels_read_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (4u32, 2u32);
    let texel = |x: u32, y: u32| [(x * 60 + 10) as u8, (y * 200 + 20) as u8, (x * 17 + y * 90) as u8];
    let rgb: Vec<u8> = (0..h).flat_map(|y| (0..w).flat_map(move |x| texel(x, y))).collect();
    write_png(&dir.path().join("t.png"), w, h, &rgb);
    let s = parse_in(
        dir.path(),
        &format!(
            "WorldBegin\nTexture \"lin\" \"spectrum\" \"imagemap\" \"string filename\" \"t.png\" \"string encoding\" \"linear\"\n\
             Texture \"srgb\" \"spectrum\" \"imagemap\" \"string filename\" \"t.png\"\n\
             Material \"matte\" \"texture Kd\" \"lin\"\n{TRI}\nMaterial \"matte\" \"texture Kd\" \"srgb\"\n{TRI}\n"
        ),
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let lin = &s.materials[s.shapes[0].material].reflectance;
    let srgb = &s.materials[s.shapes[1].material].reflectance;
    let value = |x: u32, y: u32| Vec3::from(texel(x, y).map(|v| v as f32 / 255.0));
    for y in 0..h {
        for x in 0..w {
            // Image row y (from the top) is at t = 1 − (y + ½)/h.
            let uv = Vec2::new((x as f32 + 0.5) / w as f32, 1.0 - (y as f32 + 0.5) / h as f32);
            let got = lin.evaluate(uv);
            assert!(close(got, value(x, y), 1e-6), "texel ({x},{y}): {got} vs {}", value(x, y));
            let dec = value(x, y).to_array().map(srgb_to_linear);
            assert!(close(srgb.evaluate(uv), Vec3::from(dec), 1e-6), "sRGB texel ({x},{y})");
        }
    }
    // Midway between texels (1, 0) and (2, 0): their mean.
    let mid = lin.evaluate(Vec2::new(2.0 / w as f32, 1.0 - 0.5 / h as f32));
    assert!(close(mid, (value(1, 0) + value(2, 0)) * 0.5, 1e-6), "midpoint {mid}");
    // Repeat wrap: one period over, the same texel.
    let a = lin.evaluate(Vec2::new(0.375 + 3.0, 0.75 - 2.0));
    assert!(close(a, value(1, 0), 1e-5), "wrapped {a}");
}

/// A float image (PFM) is linear as stored; scale, invert and uv scale/offset apply.
#[test]
fn pfm_texels_and_mapping_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let texels = [Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.4, 0.5, 0.6), Vec3::new(0.7, 0.8, 0.9), Vec3::splat(0.25)];
    std::fs::write(dir.path().join("t.pfm"), pfm_bytes(2, 2, &texels)).unwrap();
    let img = parse_pfm(&std::fs::read(dir.path().join("t.pfm")).unwrap()).unwrap();
    assert_eq!(img.texels(), &texels[..]);
    let s = parse_in(
        dir.path(),
        &format!(
            "WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"t.pfm\" \"float scale\" 2 \
             \"float uscale\" 2 \"float udelta\" 0.5\nMaterial \"matte\" \"texture Kd\" \"t\"\n{TRI}\n"
        ),
    );
    // s = 2u + 0.5: u = 0 → s = 0.5 ≡ ... the texel centre 0.25 is at u = -0.125 + k/2.
    let t = kd(&s);
    assert!(close(t.evaluate(Vec2::new(-0.125, 0.75)), texels[0] * 2.0, 1e-6));
    assert!(close(t.evaluate(Vec2::new(0.125, 0.25)), texels[3] * 2.0, 1e-6));
    let s = parse_in(
        dir.path(),
        &format!(
            "WorldBegin\nTexture \"t\" \"float\" \"imagemap\" \"string filename\" \"t.pfm\" \"bool invert\" true\n\
             Material \"matte\" \"texture Kd\" \"t\"\n{TRI}\n"
        ),
    );
    // A float texture of an RGB image: the channel mean, here inverted.
    assert!(close(kd(&s).evaluate(Vec2::new(0.75, 0.75)), Vec3::splat(0.5), 1e-6));
}

#[test]
fn checkerboard_scale_mix_and_constant_at_known_uvs() {
    let s = pbrt::parse_str(
        &format!(
            r#"WorldBegin
            Texture "c" "spectrum" "checkerboard" "float uscale" 4 "float vscale" 4 "rgb tex1" [1 0 0] "rgb tex2" [0 0 1]
            Texture "k" "spectrum" "constant" "rgb value" [0.5 0.25 1]
            Texture "s" "spectrum" "scale" "texture tex1" "c" "texture tex2" "k"
            Texture "a" "float" "checkerboard" "float uscale" 2 "float vscale" 1 "float tex1" 0 "float tex2" 1
            Texture "m" "spectrum" "mix" "rgb tex1" [0.2 0.2 0.2] "rgb tex2" [0.6 0.8 1] "texture amount" "a"
            Material "matte" "texture Kd" "c"
            {TRI}
            Material "matte" "texture Kd" "s"
            {TRI}
            Material "matte" "texture Kd" "m"
            {TRI}
            Material "matte" "texture Kd" "k"
            {TRI}"#
        ),
        Path::new("/virtual/t.pbrt"),
    )
    .unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let t = |i: usize| s.materials[s.shapes[i].material].reflectance.clone();
    let (red, blue) = (Vec3::X, Vec3::Z);
    // (s, t) = (4u, 4v): ⌊s⌋ + ⌊t⌋ even → tex1.
    assert_eq!(t(0).evaluate(Vec2::new(0.1, 0.1)), red);
    assert_eq!(t(0).evaluate(Vec2::new(0.3, 0.1)), blue);
    assert_eq!(t(0).evaluate(Vec2::new(0.3, 0.3)), red);
    assert_eq!(t(0).evaluate(Vec2::new(-0.1, 0.1)), blue);
    assert_eq!(t(1).evaluate(Vec2::new(0.1, 0.1)), Vec3::new(0.5, 0.0, 0.0));
    assert_eq!(t(1).evaluate(Vec2::new(0.3, 0.1)), Vec3::new(0.0, 0.0, 1.0));
    // amount = 0 for u < 0.5, 1 above.
    assert_eq!(t(2).evaluate(Vec2::new(0.25, 0.5)), Vec3::splat(0.2));
    assert_eq!(t(2).evaluate(Vec2::new(0.75, 0.5)), Vec3::new(0.6, 0.8, 1.0));
    // A constant texture stays a constant (as cheap as a plain Kd).
    assert_eq!(t(3), Texture::Constant(Vec3::new(0.5, 0.25, 1.0)));
}

#[test]
fn unknown_texture_parameters_warn_and_missing_files_fail_with_a_location() {
    let s = pbrt::parse_str(
        "WorldBegin\nTexture \"c\" \"spectrum\" \"checkerboard\" \"float uscael\" 4\n",
        Path::new("/virtual/t.pbrt"),
    )
    .unwrap();
    assert!(s.warnings.iter().any(|w| w.contains("uscael") && w.contains("t.pbrt:2")), "{:?}", s.warnings);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.pbrt");
    std::fs::write(&path, "WorldBegin\n\nTexture \"i\" \"spectrum\" \"imagemap\" \"string filename\" \"nope.png\"\n")
        .unwrap();
    let e = pbrt::load(&path).unwrap_err().to_string();
    assert!(e.contains("scene.pbrt:3") && e.contains("nope.png") && !e.contains('\n'), "{e}");
}

fn mesh_uvs(s: &SceneDescription) -> Vec<Vec2> {
    match &s.shapes[0].geometry {
        Geometry::Triangles(m) => m.uvs.clone().expect("the mesh has uvs"),
        g => panic!("{g:?}"),
    }
}

#[test]
fn uvs_from_trianglemesh_ply_and_obj() {
    // trianglemesh "uv" (and the older "st").
    for name in ["float uv", "point2 uv", "float st"] {
        let s = pbrt::parse_str(
            &format!(
                "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 1 1 0] \"integer indices\" [0 1 2] \
                 \"{name}\" [0 0 0.5 0.25 1 1]"
            ),
            Path::new("/virtual/t.pbrt"),
        )
        .unwrap();
        assert_eq!(mesh_uvs(&s), vec![Vec2::ZERO, Vec2::new(0.5, 0.25), Vec2::ONE], "{name}");
    }
    // A mesh without uvs stores none (pbrt's per-triangle default is computed at the hit).
    let s = pbrt::parse_str(&format!("WorldBegin\n{TRI}"), Path::new("/virtual/t.pbrt")).unwrap();
    assert!(matches!(&s.shapes[0].geometry, Geometry::Triangles(m) if m.uvs.is_none()));
    // PLY, under each of the four property names.
    for (a, b) in [("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t")] {
        let ply = format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             property float {a}\nproperty float {b}\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
             0 0 0 0 0\n1 0 0 0.5 0.25\n1 1 0 1 1\n3 0 1 2\n"
        );
        let m = irrgrad::scene::ply::parse(ply.as_bytes()).unwrap();
        assert_eq!(m.uvs, Some(vec![Vec2::ZERO, Vec2::new(0.5, 0.25), Vec2::ONE]), "{a} {b}");
    }
    // Binary little-endian PLY (the fixed-stride path).
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nproperty float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for v in [[0.0f32, 0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.5, 0.25], [1.0, 1.0, 0.0, 1.0, 1.0]] {
        v.iter().for_each(|f| ply.extend_from_slice(&f.to_le_bytes()));
    }
    ply.push(3);
    [0i32, 1, 2].iter().for_each(|i| ply.extend_from_slice(&i.to_le_bytes()));
    let m = irrgrad::scene::ply::parse(&ply).unwrap();
    assert_eq!(m.uvs, Some(vec![Vec2::ZERO, Vec2::new(0.5, 0.25), Vec2::ONE]));
    let m =
        irrgrad::scene::ply::parse(ascii_ply(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], &[&[0, 1, 2]]).as_bytes());
    assert_eq!(m.unwrap().uvs, None);
    // OBJ vt.
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 0.5 0.25\nvt 1 1\nf 1/1 2/2 3/3\n";
    let m = irrgrad::scene::obj::parse(obj.as_bytes()).unwrap();
    assert_eq!(m.uvs, Some(vec![Vec2::ZERO, Vec2::new(0.5, 0.25), Vec2::ONE]));
    assert_eq!(irrgrad::scene::obj::parse(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n").unwrap().uvs, None);
}

/// Rendering reads the texture at the hit's uv: a quad with uvs over the whole image, a
/// checkerboard of 2×2, seen straight on by a 2×2-pixel camera, gives each pixel its square.
#[test]
fn rendered_reflectance_is_the_texture_at_the_hit() {
    let dir = tempfile::tempdir().unwrap();
    let s = parse_in(
        dir.path(),
        r#"LookAt 0 0 -5  0 0 0  0 1 0
        Camera "perspective" "float fov" 10
        Film "image" "integer xresolution" 2 "integer yresolution" 2
        WorldBegin
        LightSource "infinite" "rgb L" [1 1 1]
        Texture "c" "spectrum" "checkerboard" "float uscale" 2 "float vscale" 2 "rgb tex1" [0.8 0.8 0.8] "rgb tex2" [0.2 0.2 0.2]
        Material "matte" "texture Kd" "c"
        Shape "trianglemesh" "point P" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] "integer indices" [0 1 2 0 2 3]
            "float uv" [0 0 1 0 1 1 0 1]"#,
    );
    let world = world(&s);
    let mut tracer = world.tracer();
    let mut seen = Vec::new();
    for (x, y) in [(0.5, 0.5), (1.5, 0.5), (0.5, 1.5), (1.5, 1.5)] {
        let hit = tracer.intersect(&world.camera.ray(Vec2::new(x, y)), irrgrad::embree::Coherence::Coherent).unwrap();
        // uv = ((x + 1)/2, (y + 1)/2); squares alternate.
        let uv = Vec2::new((hit.position.x + 1.0) / 2.0, (hit.position.y + 1.0) / 2.0);
        let even = ((uv.x * 2.0).floor() + (uv.y * 2.0).floor()) as i32 % 2 == 0;
        assert_eq!(hit.reflectance, Vec3::splat(if even { 0.8 } else { 0.2 }), "at {:?}", hit.position);
        seen.push(hit.reflectance.x);
    }
    assert!(seen.contains(&0.8) && seen.contains(&0.2), "{seen:?}");
}

/// A lat-long test map: a smooth sky gradient with a small bright "sun".
fn test_map(w: u32, h: u32) -> Image {
    let mut t = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 / w as f32, y as f32 / h as f32);
            let mut c = Vec3::new(0.2 + fx, 0.5 * (1.0 - fy), 0.3 + 0.2 * (fx * 6.0).sin());
            if (x as i32 - 5).abs() <= 1 && (y as i32 - 4).abs() <= 1 {
                c += Vec3::new(40.0, 35.0, 30.0);
            }
            t.push(c);
        }
    }
    Image::new(w, h, t).unwrap()
}

/// ∫ f(ω) dω over the sphere by a midpoint rule in (θ, φ) with `n` × 2n cells.
fn sphere_quadrature(n: usize, f: impl Fn(Vec3) -> f64) -> f64 {
    let mut sum = 0.0;
    for i in 0..n {
        let theta = (i as f64 + 0.5) / n as f64 * std::f64::consts::PI;
        for j in 0..2 * n {
            let phi = (j as f64 + 0.5) / (2 * n) as f64 * std::f64::consts::TAU;
            let d = Vec3::new((theta.sin() * phi.cos()) as f32, (theta.sin() * phi.sin()) as f32, theta.cos() as f32);
            sum += f(d) * theta.sin();
        }
    }
    sum * (std::f64::consts::PI / n as f64) * (std::f64::consts::TAU / (2 * n) as f64)
}

fn rotation() -> Mat3 {
    Mat3::from_rotation_x(-PI / 2.0) * Mat3::from_rotation_z(0.7)
}

/// The equal-area square map: a round trip through the sphere, and equal areas (a uniform
/// grid of the square lands uniformly: each octant holds 1/8 of the points).
#[test]
fn equal_area_mapping_round_trips_and_keeps_areas() {
    use irrgrad::environment::{equal_area_sphere_to_square as to_square, equal_area_square_to_sphere as to_sphere};
    let n = 64;
    let mut octants = [0usize; 8];
    for i in 0..n {
        for j in 0..n {
            let p = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let d = to_sphere(p);
            assert!((d.length() - 1.0).abs() < 1e-5, "{p} → {d}");
            let q = to_square(d);
            assert!((q - p).abs().max_element() < 1e-4, "{p} → {d} → {q}");
            octants[(d.x > 0.0) as usize + 2 * (d.y > 0.0) as usize + 4 * (d.z > 0.0) as usize] += 1;
        }
    }
    // Points on the equator (|u| + |v| = 1) count as southern: allow that one diagonal.
    assert!(octants.iter().all(|&c| c.abs_diff(n * n / 8) <= n / 2), "{octants:?}");
    assert!((to_sphere(Vec2::splat(0.5)) - Vec3::Z).length() < 1e-6);
}

#[test]
fn environment_map_pdf_integrates_to_one_and_matches_its_samples() {
    for (layout, w, h) in [(MapLayout::LatLong, 32, 16), (MapLayout::EqualArea, 24, 24)] {
        pdf_checks(EnvironmentMap::new(Arc::new(test_map(w, h)), layout, Vec3::ONE, rotation()), layout);
    }
}

fn pdf_checks(map: EnvironmentMap, layout: MapLayout) {
    let total = sphere_quadrature(800, |d| map.pdf(d) as f64);
    assert!((total - 1.0).abs() < 2e-3, "{layout:?}: ∫ pdf dω = {total}");
    let env = Environment { constant: Vec3::ZERO, maps: vec![map] };
    let mut n = 0;
    for i in 0..2000u32 {
        let u = Vec2::new(((i as f32 + 0.5) / 2000.0).fract(), ((i as f32 * 0.618_034) + 0.25).fract());
        let Some(s) = env.sample(u) else { continue };
        n += 1;
        assert!((s.direction.length() - 1.0).abs() < 1e-4);
        let p = env.pdf(s.direction);
        assert!((s.pdf - p).abs() <= 1e-3 * p, "sample pdf {} vs pdf {p}", s.pdf);
    }
    assert!(n > 1990, "only {n} samples");
}

/// E(n) = ∫ L(ω) max(0, n·ω) dω: importance sampling the map (as the transport does, mixed with
/// cosine sampling) agrees with quadrature; so does the map alone.
#[test]
fn environment_importance_sampling_is_unbiased() {
    for (layout, w, h) in [(MapLayout::LatLong, 32, 16), (MapLayout::EqualArea, 24, 24)] {
        let map = EnvironmentMap::new(Arc::new(test_map(w, h)), layout, Vec3::new(1.0, 0.8, 0.6), rotation());
        irradiance_checks(Environment { constant: Vec3::splat(0.05), maps: vec![map] }, layout);
    }
}

fn irradiance_checks(env: Environment, layout: MapLayout) {
    for n in [Vec3::Y, Vec3::new(0.3, 0.2, -0.9).normalize(), -Vec3::X] {
        let exact = sphere_quadrature(1200, |d| (env.radiance(d).x * n.dot(d).max(0.0)) as f64);
        let count = 1 << 16;
        // Sums of the estimates and of their squares: map sampling alone, and the transport's
        // ½ cosine + ½ map mixture.
        let (mut map_only, mut mixture) = ([0.0f64; 2], [0.0f64; 2]);
        let frame = irrgrad_math::sampler::Frame::new(n);
        let mut stream = irrgrad_math::sampler::Stream::new(7, 0);
        for _ in 0..count {
            let u = stream.next2();
            let x = env.sample(u).map_or(0.0, |s| (s.weighted_radiance.x * n.dot(s.direction).max(0.0)) as f64);
            map_only = [map_only[0] + x, map_only[1] + x * x];
            let u = stream.next2();
            let w = if u.x < 0.5 {
                Some(frame.to_world(irrgrad_math::sampler::cosine_hemisphere(Vec2::new(2.0 * u.x, u.y))))
            } else {
                env.sample(Vec2::new(2.0 * u.x - 1.0, u.y)).map(|s| s.direction)
            };
            let x = match w {
                Some(w) if n.dot(w) > 0.0 => {
                    let cos = n.dot(w);
                    (env.radiance(w).x * cos / (0.5 * cos / PI + 0.5 * env.pdf(w))) as f64
                }
                _ => 0.0,
            };
            mixture = [mixture[0] + x, mixture[1] + x * x];
        }
        for (name, [sum, sum2]) in [("map sampling", map_only), ("mixture", mixture)] {
            let mean = sum / count as f64;
            let sigma = ((sum2 / count as f64 - mean * mean).max(0.0) / count as f64).sqrt();
            // Within 4 standard errors (plus the quadrature's own 0.2 %).
            assert!(
                (mean - exact).abs() < 4.0 * sigma + 0.002 * exact,
                "{layout:?} n = {n}: {name} {mean} ± {sigma} vs {exact}"
            );
            assert!(sigma < 0.02 * exact, "{layout:?} n = {n}: {name} standard error {sigma} vs {exact}");
        }
    }
}

/// Through the pbrt loader and the path tracer: a floor under a PFM sky, `Rotate -90 1 0 0`
/// making the map's +z (its top row) the world's +y; the image is ρ/π · E(+y) everywhere.
#[test]
fn environment_map_lights_a_floor_as_quadrature_says() {
    let dir = tempfile::tempdir().unwrap();
    let img = test_map(32, 16);
    std::fs::write(dir.path().join("sky.pfm"), pfm_bytes(32, 16, img.texels())).unwrap();
    let s = parse_in(
        dir.path(),
        r#"LookAt 0 4 0  0 0 0  0 0 1
        Camera "perspective" "float fov" 40
        Film "image" "integer xresolution" 16 "integer yresolution" 16
        WorldBegin
        AttributeBegin
        Rotate -90 1 0 0
        LightSource "infinite" "string filename" "sky.pfm" "rgb L" [2 2 2]
        AttributeEnd
        Material "matte" "rgb Kd" [0.5 0.5 0.5]
        Shape "trianglemesh" "point P" [-50 0 -50  50 0 -50  50 0 50  -50 0 50] "integer indices" [0 2 1 0 3 2]"#,
    );
    assert!(matches!(s.lights[0], LightDesc::InfiniteMap { .. }), "{:?}", s.lights);
    let world = world(&s);
    // Texel (x, y) of the map is seen at light-space (φ, θ) = (2π(x + ½)/w, π(y + ½)/h), and
    // Rotate −90 about x takes light-space (x, y, z) to world (x, z, −y): the top row is up.
    for (tx, ty) in [(5, 0), (20, 3), (31, 15)] {
        let (theta, phi) = (PI * (ty as f32 + 0.5) / 16.0, 2.0 * PI * (tx as f32 + 0.5) / 32.0);
        let l = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
        let got = world.environment.radiance(Vec3::new(l.x, l.z, -l.y));
        let want = img.texel(tx, ty) * 2.0;
        assert!(close(got, want, 1e-4 * want.max_element()), "texel ({tx},{ty}): {got} vs {want}");
    }
    let exact = sphere_quadrature(1200, |d| (world.environment.radiance(d).y * d.y.max(0.0)) as f64) as f32;
    let out =
        PathIntegrator { max_bounces: 0 }.render(&world, &RenderOptions { spp: 64, ..Default::default() }).unwrap();
    let mean = out.film.pixels.iter().map(|p| p.y).sum::<f32>() / out.film.pixels.len() as f32;
    let expected = 0.5 / PI * exact;
    assert!((mean - expected).abs() < 0.02 * expected, "mean {mean} vs ρ/π·E = {expected}");
}

/// Gradient energy Σ |∇I|² of an image (forward differences): what blurring removes.
fn gradient_energy(img: &[Vec3], w: usize, h: usize) -> f64 {
    let mut e = 0.0;
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let c = img[y * w + x].y as f64;
            let (dx, dy) = (img[y * w + x + 1].y as f64 - c, img[(y + 1) * w + x].y as f64 - c);
            e += dx * dx + dy * dy;
        }
    }
    e
}

fn box_blur(img: &[Vec3], w: usize, h: usize) -> Vec<Vec3> {
    let mut out = vec![Vec3::ZERO; img.len()];
    for y in 0..h {
        for x in 0..w {
            let mut sum = Vec3::ZERO;
            let mut n = 0.0;
            for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1), (0, 0)] {
                let (xx, yy) = (x as i32 + dx, y as i32 + dy);
                if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h {
                    sum += img[yy as usize * w + xx as usize];
                    n += 1.0;
                }
            }
            out[y * w + x] = sum / n;
        }
    }
    out
}

/// The cache stores irradiance and multiplies it by each pixel's own reflectance, so a
/// high-frequency texture on a floor lit only indirectly (sky + a wall) stays as sharp under
/// the cache at a = 0.2 as in a converged path-traced image: the same gradient energy, small
/// error. (A blur of one pixel, what interpolating radiance would at best give, loses far more.)
#[test]
fn textured_floor_under_the_cache_is_as_sharp_as_path_tracing() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64usize, 64usize);
    // An 8×8-texel checker PNG of 8-bit greys, repeated 4× over the floor (squares ≈ 2 px).
    let rgb: Vec<u8> =
        (0..8).flat_map(|y| (0..8).flat_map(move |x| [if (x + y) % 2 == 0 { 230u8 } else { 40 }; 3])).collect();
    write_png(&dir.path().join("checker.png"), 8, 8, &rgb);
    let s = parse_in(
        dir.path(),
        r#"LookAt 0 3 0.01  0 0 0  0 1 0
        Camera "perspective" "float fov" 50
        Film "image" "integer xresolution" 64 "integer yresolution" 64
        WorldBegin
        LightSource "infinite" "rgb L" [1 1 1]
        Texture "checks" "spectrum" "imagemap" "string filename" "checker.png" "float uscale" 4 "float vscale" 4
        Material "matte" "texture Kd" "checks"
        Shape "trianglemesh" "point P" [-1.5 0 -1.5  1.5 0 -1.5  1.5 0 1.5  -1.5 0 1.5] "integer indices" [0 2 1 0 3 2]
            "float uv" [0 0 1 0 1 1 0 1]
        Material "matte" "rgb Kd" [0.6 0.6 0.6]
        Shape "trianglemesh" "point P" [0.4 0 -1.5  0.4 0 1.5  0.4 1.5 1.5  0.4 1.5 -1.5] "integer indices" [0 1 2 0 2 3]"#,
    );
    let world = world(&s);
    let reference =
        PathIntegrator { max_bounces: 1 }.render(&world, &RenderOptions { spp: 256, ..Default::default() }).unwrap();
    let settings = CacheSettings { max_error: 0.2, ..Default::default() };
    let cached = IrradianceCacheIntegrator::new(settings)
        .render(&world, &RenderOptions { spp: 4, ..Default::default() })
        .unwrap();
    let (r, c) = (&reference.film.pixels, &cached.film.pixels);
    let (er, ec) = (gradient_energy(r, w, h), gradient_energy(c, w, h));
    let eb = gradient_energy(&box_blur(r, w, h), w, h);
    let err = irrgrad_math::metrics::compare(c, r, None);
    println!(
        "gradient energy: path {er:.3}, cache {ec:.3} ({:.3}), one-pixel blur {eb:.3} ({:.3}); {err:?}",
        ec / er,
        eb / er
    );
    assert!(eb < 0.6 * er, "the blur control does not blur: {eb} vs {er}");
    assert!((ec / er - 1.0).abs() < 0.1, "cache gradient energy {ec} vs path-traced {er}");
    assert!(err.mean_abs_rel < 0.05, "cache vs path tracer: {err:?}");
}

/// The example scene loads without warnings: an image texture, a checkerboard, a mix and a
/// sky map, all read from `scenes/textures/` (made by its `make-textures.py`).
#[test]
fn the_example_scene_loads_its_textures_and_sky() {
    let path = common::repo_path("scenes/textured-floor.pbrt");
    let s = irrgrad::scene::load(&path).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert!(s.shapes.iter().all(|sh| s.materials[sh.material].reflectance.varies()));
    match &s.lights[..] {
        [LightDesc::InfiniteMap { image, .. }] => assert_eq!((image.width, image.height), (128, 64)),
        l => panic!("{l:?}"),
    }
    assert!(s.inputs.iter().any(|p| p.ends_with("checker.png")) && s.inputs.iter().any(|p| p.ends_with("sky.pfm")));
}

/// A square map is pbrt-v4's equal-area layout (said in a warning outside a v4 file); a 2:1
/// map is lat-long.
#[test]
fn square_maps_are_equal_area_and_wide_ones_lat_long() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("sq.pfm"), pfm_bytes(8, 8, test_map(8, 8).texels())).unwrap();
    std::fs::write(dir.path().join("ll.pfm"), pfm_bytes(16, 8, test_map(16, 8).texels())).unwrap();
    let s = parse_in(
        dir.path(),
        "WorldBegin\nLightSource \"infinite\" \"string filename\" \"sq.pfm\"\n\
         LightSource \"infinite\" \"string filename\" \"ll.pfm\"\n",
    );
    let layouts: Vec<MapLayout> = s
        .lights
        .iter()
        .map(|l| match l {
            LightDesc::InfiniteMap { layout, .. } => *layout,
            l => panic!("{l:?}"),
        })
        .collect();
    assert_eq!(layouts, [MapLayout::EqualArea, MapLayout::LatLong]);
    assert!(s.warnings.iter().any(|w| w.contains("equal-area") && w.contains("scene.pbrt:2")), "{:?}", s.warnings);
}

/// Hostile image headers fail with a reason, before anything large is allocated.
#[test]
fn hostile_pfm_headers_fail_cleanly() {
    let e = parse_pfm(b"PF\n100000 100000\n-1.0\n").unwrap_err();
    assert!(e.contains("larger than"), "{e}");
    let e = parse_pfm(b"PF\n4 4\n-1.0\n\0\0\0\0").unwrap_err();
    assert!(e.contains("truncated"), "{e}");
    assert!(parse_pfm(b"P6\n4 4\n255\n").unwrap_err().contains("not a PFM"));
    assert!(parse_pfm(b"PF\n0 4\n-1.0\n").unwrap_err().contains("empty"));
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("x.webp"), b"RIFF").unwrap();
    let e = Image::read(&dir.path().join("x.webp"), irrgrad::texture::Encoding::Srgb).unwrap_err().to_string();
    assert!(e.contains("unsupported image format") && e.contains("x.webp"), "{e}");
}

/// TGA and JPEG (8-bit, sRGB-decoded) and Radiance HDR (float, linear) read back through the
/// `image` crate: exactly for TGA and HDR (values RGBE holds exactly), closely for lossy JPEG.
#[test]
fn tga_jpeg_and_hdr_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (16u32, 8u32);
    let rgb8: Vec<u8> = (0..w * h).flat_map(|i| [(i * 2) as u8, 128, 255 - i as u8]).collect();
    let decoded = |i: usize| {
        Vec3::from([rgb8[3 * i], rgb8[3 * i + 1], rgb8[3 * i + 2]].map(|v| srgb_to_linear(v as f32 / 255.0)))
    };
    let tga = dir.path().join("t.tga");
    image::save_buffer(&tga, &rgb8, w, h, image::ExtendedColorType::Rgb8).unwrap();
    let img = Image::read(&tga, irrgrad::texture::Encoding::Srgb).unwrap();
    assert_eq!((img.width, img.height), (w, h));
    for (i, t) in img.texels().iter().enumerate() {
        assert!(close(*t, decoded(i), 1e-6), "TGA texel {i}: {t} vs {}", decoded(i));
    }
    // A flat JPEG: lossy, but a constant colour survives within a couple of levels.
    let flat: Vec<u8> = (0..w * h).flat_map(|_| [200u8, 120, 40]).collect();
    let jpg = dir.path().join("t.jpg");
    image::save_buffer(&jpg, &flat, w, h, image::ExtendedColorType::Rgb8).unwrap();
    let img = Image::read(&jpg, irrgrad::texture::Encoding::Linear).unwrap();
    let want = Vec3::new(200.0, 120.0, 40.0) / 255.0;
    assert!(img.texels().iter().all(|t| close(*t, want, 3.0 / 255.0)), "{:?}", &img.texels()[..2]);
    // HDR: powers of two are exact in RGBE (a shared exponent, 8-bit mantissas).
    let values: Vec<image::Rgb<f32>> = (0..w * h).map(|i| image::Rgb([0.5, 0.25 * (1 + i % 3) as f32, 4.0])).collect();
    let hdr = dir.path().join("t.hdr");
    let file = std::io::BufWriter::new(std::fs::File::create(&hdr).unwrap());
    image::codecs::hdr::HdrEncoder::new(file).encode(&values, w as usize, h as usize).unwrap();
    let img = Image::read(&hdr, irrgrad::texture::Encoding::Srgb).unwrap();
    for (t, v) in img.texels().iter().zip(&values) {
        assert!(close(*t, Vec3::from(v.0), 0.02 * 4.0), "HDR {t} vs {:?}", v.0);
    }
    assert_eq!(img.texel(0, 0), Vec3::new(0.5, 0.25, 4.0));
}

/// OpenEXR through `exr`: float texels read back exactly, rows from the top; never sRGB-decoded.
#[test]
fn exr_texels_read_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.exr");
    let value = |x: usize, y: usize| (x as f32 * 0.125, y as f32 * 2.5, 0.3 + x as f32 * y as f32);
    exr::prelude::write_rgb_file(&path, 5, 3, value).unwrap();
    let img = Image::read(&path, irrgrad::texture::Encoding::Srgb).unwrap();
    assert_eq!((img.width, img.height), (5, 3));
    for y in 0..3 {
        for x in 0..5 {
            let (r, g, b) = value(x, y);
            assert_eq!(img.texel(x as i64, y as i64), Vec3::new(r, g, b), "texel ({x},{y})");
        }
    }
}
