//! Alpha cut-outs (`irrgrad::alpha`): a quad masked by a 4×4 checkerboard in front of a
//! glowing wall. The camera sees the wall exactly through the cells whose α is 0, rays traced
//! alone, in packets of sixteen and through an instance meet the quad only where α is 1, and
//! shadow rays (alone and four at a time) pass where it is 0; under pbrt-v4's rule a constant α
//! of ¼ lets ¾ of the camera rays through; glTF's MASK cuts out below its alpha cutoff.
mod common;
use common::*;
use glam::{Vec2, Vec3};
use irrgrad::embree::{Coherence, Ray};
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::{adaptive::AdaptiveSettings, Integrator, RenderOptions};
use irrgrad::scene::{pbrt, AlphaRule, SceneDescription};
use std::path::Path;

const SIZE: u32 = 32;

fn parse(text: &str) -> SceneDescription {
    pbrt::parse_str(text, Path::new("/virtual/alpha.pbrt")).unwrap_or_else(|e| panic!("{e}"))
}

/// The masked quad's material: black, so that the wall shows only through its cut-outs.
const BLACK: &str = r#"Material "matte" "rgb Kd" [0 0 0]"#;
const V3_FILM: &str = r#"Film "image" "integer xresolution" [32] "integer yresolution" [32]"#;
const CELLS: &str = r#""texture alpha" "cells""#;

/// Whether the quad is there (α = 1) at (x, y) of its plane: the checkerboard's even cells.
fn solid(p: Vec2) -> bool {
    let uv = (p + Vec2::ONE) * 0.5;
    ((4.0 * uv.x).floor() as i64 + (4.0 * uv.y).floor() as i64).rem_euclid(2) == 0
}

#[test]
fn the_camera_sees_through_the_cells_whose_alpha_is_zero() {
    let desc = parse(&masked_quad_scene(V3_FILM, BLACK, CELLS, false));
    assert_eq!(desc.shapes[1].alpha.as_ref().map(|a| a.rule), Some(AlphaRule::ZeroCuts));
    let world = world(&desc);
    let opts =
        RenderOptions { spp: 16, threads: 2, adaptive: AdaptiveSettings { edge_samples: 0 }, ..Default::default() };
    let film = DirectIntegrator.render(&world, &opts).expect("render").film;
    // Where the pixel's corners fall on the quad plane: a pixel wholly inside one cell is the
    // cell's value, the wall's 1 through a cut-out, the black quad's 0 elsewhere.
    let on_plane = |raster: Vec2| {
        let ray = world.camera.ray(raster);
        let p = ray.origin + ray.direction * (-ray.origin.z / ray.direction.z);
        Vec2::new(p.x, p.y)
    };
    let (mut through, mut blocked) = (0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                .map(|(dx, dy)| on_plane(Vec2::new(x as f32 + dx, y as f32 + dy)));
            let inside = corners.iter().all(|p| p.abs().max_element() < 0.999);
            let cell = |p: Vec2| ((2.0 * (p.x + 1.0)).floor(), (2.0 * (p.y + 1.0)).floor());
            if !inside || corners.iter().any(|&p| cell(p) != cell(corners[0])) {
                continue;
            }
            let value = film.pixels[(y * SIZE + x) as usize].x;
            let expected = if solid(corners[0]) { 0.0 } else { 1.0 };
            assert!((value - expected).abs() < 1e-4, "pixel ({x}, {y}): {value}, expected {expected}");
            if expected == 1.0 {
                through += 1;
            } else {
                blocked += 1;
            }
        }
    }
    assert!(through > 50 && blocked > 50, "{through} pixels through the cut-outs, {blocked} on the quad");
}

/// Rays along −z at (x, y) of the quad: traced alone, in a packet of sixteen, and as shadow
/// rays, from in front of the quad (z = 2, or 2.5 for the instanced quad at z = 0.5).
fn check_rays(desc: &SceneDescription, z_quad: f32) {
    let world = world(desc);
    let mut tracer = world.tracer();
    let points: Vec<Vec2> =
        (0..64).map(|i| Vec2::new(((i % 8) as f32 + 0.37) / 4.0 - 1.0, ((i / 8) as f32 + 0.61) / 4.0 - 1.0)).collect();
    let rays: Vec<Ray> = points.iter().map(|p| Ray::new(Vec3::new(p.x, p.y, z_quad + 2.0), -Vec3::Z)).collect();
    let alone: Vec<Option<f32>> =
        rays.iter().map(|r| tracer.closest_hit(r, Coherence::Incoherent).map(|h| h.t)).collect();
    for (p, t) in points.iter().zip(&alone) {
        let expected = if solid(*p) { 2.0 } else { 3.0 + z_quad };
        let t = t.unwrap_or_else(|| panic!("({p}): no hit"));
        assert!((t - expected).abs() < 1e-4, "({p}): hit at {t}, expected {expected}");
    }
    for (block, expected) in rays.chunks(16).zip(alone.chunks(16)) {
        let packet = tracer.closest_hits16(block);
        let got: Vec<Option<f32>> = packet.iter().map(|h| h.map(|h| h.t)).collect();
        assert_eq!(&got[..], expected, "a packet meets other surfaces than its rays alone");
    }
    for (p, r) in points.iter().zip(&rays) {
        let shadowed = tracer.occluded(r.origin, r.direction, 2.5);
        assert_eq!(shadowed, solid(*p), "({p}): a shadow ray through the quad");
    }
    // Shadow rays in packets of four, as next-event estimation traces several lights' rays.
    for (p, r) in points.chunks(4).zip(rays.chunks(4)) {
        let segments: Vec<(Vec3, Vec3, f32)> = r.iter().map(|r| (r.origin, r.direction, 2.5)).collect();
        let shadowed = tracer.occluded4(&segments);
        let expected: Vec<bool> = p.iter().map(|&p| solid(p)).collect();
        assert_eq!(&shadowed[..], &expected[..], "{p:?}: a packet of shadow rays through the quad");
    }
}

#[test]
fn rays_alone_in_packets_and_shadow_rays_pass_the_cut_outs() {
    check_rays(&parse(&masked_quad_scene(V3_FILM, BLACK, CELLS, false)), 0.0);
}

#[test]
fn an_instanced_mask_cuts_out_as_well() {
    let desc = parse(&masked_quad_scene(V3_FILM, BLACK, CELLS, true));
    assert!(desc.objects[0].shapes[0].alpha.is_some());
    check_rays(&desc, 0.5);
}

#[test]
fn pbrt_v4_lets_a_share_of_one_minus_alpha_through() {
    let film = r#"Film "rgb" "integer xresolution" [32] "integer yresolution" [32]"#;
    let desc = parse(&masked_quad_scene(film, BLACK, r#""float alpha" [0.25]"#, false));
    assert_eq!(desc.shapes[1].alpha.as_ref().map(|a| a.rule), Some(AlphaRule::Stochastic));
    let opts =
        RenderOptions { spp: 64, threads: 2, adaptive: AdaptiveSettings { edge_samples: 0 }, ..Default::default() };
    let film = DirectIntegrator.render(&world(&desc), &opts).expect("render").film;
    // The middle of the image is well inside the quad.
    let values: Vec<f32> =
        (12..20).flat_map(|y| (12..20).map(move |x| (x, y))).map(|(x, y)| film.pixels[y * 32 + x].x).collect();
    let mean = values.iter().sum::<f32>() / values.len() as f32;
    assert!((mean - 0.75).abs() < 0.02, "mean {mean} through α = ¼");
    assert!(values.iter().all(|v| (v - 0.75).abs() < 0.25), "{values:?}");
    // pbrt-v2/v3 keep a fractional constant α opaque: no filter at all.
    let v3 = parse(&masked_quad_scene(V3_FILM, BLACK, r#""float alpha" [0.25]"#, false));
    let v3_film = DirectIntegrator.render(&world(&v3), &opts).expect("render").film;
    assert!((12..20).all(|y| (12..20).all(|x| v3_film.pixels[y * 32 + x].x == 0.0)));
}

#[test]
fn an_alpha_of_zero_removes_the_shape_and_one_keeps_it_unmasked() {
    let gone = parse(&masked_quad_scene(V3_FILM, BLACK, r#""float alpha" [0]"#, false));
    assert_eq!(gone.shapes.len(), 1, "only the wall is left");
    let kept = parse(&masked_quad_scene(V3_FILM, BLACK, r#""float alpha" [1]"#, false));
    assert_eq!(kept.shapes.len(), 2);
    assert!(kept.shapes[1].alpha.is_none());
    assert!(kept.warnings.is_empty(), "{:?}", kept.warnings);
}

#[test]
fn what_is_not_cut_out_is_said() {
    let light =
        r#"AttributeBegin AreaLightSource "diffuse" "rgb L" [1 1 1] Shape "sphere" "float alpha" [0.5] AttributeEnd"#;
    let sphere = r#"Shape "sphere" "texture alpha" "cells""#;
    let shadow =
        r#"Shape "trianglemesh" "point P" [0 0 0 1 0 0 0 1 0] "integer indices" [0 1 2] "texture shadowalpha" "cells""#;
    for (shape, needle) in
        [(light, "alpha cut-outs of area lights"), (sphere, "cut-outs of full spheres"), (shadow, "shadowalpha")]
    {
        let desc = parse(&format!("{}\n{shape}\n", masked_quad_scene(V3_FILM, BLACK, "", false)));
        assert!(
            desc.warnings.iter().any(|w| w.contains(needle) && w.contains("alpha.pbrt:")),
            "{shape}: {:?}",
            desc.warnings
        );
    }
}

/// A 2×2 RGBA PNG (black) whose alpha is `alpha`, row-major from the top row.
fn rgba_png(alpha: [u8; 4]) -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, 2, 2);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let texels: Vec<u8> = alpha.iter().flat_map(|&a| [0, 0, 0, a]).collect();
    encoder.write_header().unwrap().write_image_data(&texels).unwrap();
    bytes
}

/// A glTF camera at the origin looking down −Z at a black quad [−1, 1]² at z = −5 textured
/// with `png` (its top-left texel on the quad's top-left quarter) in `mode` with `cutoff`,
/// before a green emitter at z = −6 that fills the view.
fn gltf_masked_quad(png: &[u8], mode: &str, cutoff: f32) -> SceneDescription {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut view = |bin: &mut Vec<u8>, bytes: &[u8]| {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(serde_json::json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let quad = |z: f32, s: f32| [-s, -s, z, s, -s, z, s, s, z, -s, s, z];
    let masked = view(&mut bin, &floats(&quad(-5.0, 1.0)));
    let wall = view(&mut bin, &floats(&quad(-6.0, 10.0)));
    // glTF's v runs down the image: the top-left vertex (−1, 1) reads (0, 0).
    let uv = view(&mut bin, &floats(&[0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]));
    let indices = view(&mut bin, &[0u16, 1, 2, 0, 2, 3].iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>());
    let image = view(&mut bin, png);
    let position = |v: usize, s: f32| {
        serde_json::json!({"bufferView": v, "componentType": 5126, "count": 4, "type": "VEC3",
                           "min": [-s, -s, -6.0], "max": [s, s, -5.0]})
    };
    let b64 = {
        const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for c in bin.chunks(3) {
            let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
            (0..4)
                .for_each(|k| out.push(if k <= c.len() { A[(n >> (18 - 6 * k) & 63) as usize] as char } else { '=' }));
        }
        out
    };
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{b64}")}],
        "bufferViews": views,
        "accessors": [
            position(masked, 1.0), position(wall, 10.0),
            {"bufferView": uv, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": indices, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "images": [{"bufferView": image, "mimeType": "image/png"}],
        "textures": [{"source": 0}],
        "materials": [
            {"alphaMode": mode, "alphaCutoff": cutoff,
             "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "baseColorTexture": {"index": 0}}},
            {"emissiveFactor": [0, 1, 0], "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}},
        ],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]},
            {"primitives": [{"attributes": {"POSITION": 1}, "indices": 3, "material": 1}]},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.6, "aspectRatio": 1.0, "znear": 0.1}}],
        "nodes": [{"camera": 0}, {"mesh": 0}, {"mesh": 1}],
        "scenes": [{"nodes": [0, 1, 2]}],
    });
    let bytes = serde_json::to_vec(&doc).unwrap();
    irrgrad::scene::gltf::parse(&bytes, Path::new("mask.gltf"), &Default::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// glTF's MASK: the quad is there where its base colour texture's alpha reaches the cutoff.
/// Each quarter's centre shows its texel: α 1 (top left) the black quad, α 0 the green wall
/// behind, α 100/255 the wall under a cutoff of ½ and the quad under one of 0.3; OPAQUE ignores
/// α.
#[test]
fn gltf_mask_cuts_out_below_the_alpha_cutoff() {
    let png = rgba_png([255, 0, 0, 100]);
    // Quarter centres (±½, ±½) at z = −5 seen through a 64² image of half-height tan(0.3)·5.
    let half = 0.3f32.tan() * 5.0;
    let px = |x: f32| (32.0 + x / half * 32.0) as usize;
    let quarters = [(px(-0.5), px(-0.5)), (px(0.5), px(-0.5)), (px(-0.5), px(0.5)), (px(0.5), px(0.5))];
    let seen = |desc: &SceneDescription| {
        let mut desc = desc.clone();
        (desc.film.width, desc.film.height) = (64, 64);
        let world = world(&desc);
        let opts =
            RenderOptions { spp: 1, threads: 2, adaptive: AdaptiveSettings { edge_samples: 0 }, ..Default::default() };
        let film = DirectIntegrator.render(&world, &opts).expect("render").film;
        quarters.map(|(x, y)| film.pixels[y * 64 + x].y)
    };
    let half_cut = gltf_masked_quad(&png, "MASK", 0.5);
    assert_eq!(half_cut.shapes.iter().filter(|s| s.alpha.is_some()).count(), 1);
    assert_eq!(seen(&half_cut), [0.0, 1.0, 1.0, 1.0], "top left, top right, bottom left, bottom right");
    assert_eq!(seen(&gltf_masked_quad(&png, "MASK", 0.3)), [0.0, 1.0, 1.0, 0.0]);
    assert_eq!(seen(&gltf_masked_quad(&png, "OPAQUE", 0.5)), [0.0; 4]);
}

/// A Mitsuba scene: the camera 3 units in front of a black rectangle [−1, 1]² (filling the
/// view) wrapped in a `mask` with `opacity` (none: no mask), before an emitter of radiance 1.
fn mitsuba_masked(opacity: Option<&str>) -> SceneDescription {
    let black = r#"<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>"#;
    let bsdf = match opacity {
        Some(o) => format!(r#"<bsdf type="mask">{o}{black}</bsdf>"#),
        None => black.to_string(),
    };
    let xml = format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="30"/>
    <transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><scale value="10"/><translate z="-1"/></transform>
    <emitter type="area"><rgb name="radiance" value="1"/></emitter>
  </shape>
  <shape type="rectangle">{bsdf}</shape>
</scene>"#
    );
    irrgrad::scene::mitsuba::parse_bytes_no_files(xml.as_bytes(), Path::new("/virtual/mask.xml"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Mitsuba's `mask` BSDF meets the surface with probability `opacity`: a constant ¼ lets ¾ of
/// the camera rays through, a checkerboard of 0 and 1 about half the pixels (each wholly), none
/// without a mask.
#[test]
fn mitsubas_mask_cuts_out_by_its_opacity() {
    let through = |desc: &SceneDescription| {
        let opts =
            RenderOptions { spp: 64, threads: 2, adaptive: AdaptiveSettings { edge_samples: 0 }, ..Default::default() };
        DirectIntegrator
            .render(&world(desc), &opts)
            .expect("render")
            .film
            .pixels
            .iter()
            .map(|p| p.x)
            .collect::<Vec<_>>()
    };
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let quarter = mitsuba_masked(Some(r#"<float name="opacity" value="0.25"/>"#));
    assert_eq!(quarter.shapes[1].alpha.as_ref().map(|a| a.rule), Some(AlphaRule::Stochastic));
    let m = mean(&through(&quarter));
    assert!((m - 0.75).abs() < 0.02, "{m} through an opacity of ¼");
    let checks = r#"<texture type="checkerboard" name="opacity"><rgb name="color0" value="0"/><rgb name="color1" value="1"/><transform name="to_uv"><scale x="2" y="2"/></transform></texture>"#;
    let pixels = through(&mitsuba_masked(Some(checks)));
    let (open, shut) = (pixels.iter().filter(|&&v| v == 1.0).count(), pixels.iter().filter(|&&v| v == 0.0).count());
    assert!(open > 300 && shut > 300, "{open} pixels wholly through, {shut} wholly blocked of {}", pixels.len());
    assert!(through(&mitsuba_masked(None)).iter().all(|&v| v == 0.0));
}

/// pbrt-v4's invisible area light: a one-sided light of α 0 facing down at y = 1 (x ∈ [1, 1.8]),
/// over a floor of `material`, seen from above: a visible light's black back hides the floor
/// beyond it, and a glossy floor shows the light's highlight in front of it (x near 1).
fn invisible_light_scene(material: &str, alpha: &str) -> SceneDescription {
    parse(&format!(
        r#"LookAt 0 3 0.01  0 0 0  0 1 0
Camera "perspective" "float fov" [60]
Film "rgb" "integer xresolution" [32] "integer yresolution" [32]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [8 8 8]
  Material "diffuse" "rgb reflectance" [0 0 0]
  Shape "trianglemesh" "point3 P" [1 1 -0.4  1.8 1 -0.4  1.8 1 0.4  1 1 0.4] "integer indices" [0 1 2 0 2 3] {alpha}
AttributeEnd
{material}
Shape "trianglemesh" "point3 P" [-4 0 -4  4 0 -4  4 0 4  -4 0 4] "integer indices" [0 1 2 0 2 3]
"#
    ))
}

/// An area light of α 0 lights the scene as the same light seen would, but no ray meets it: the
/// floor under it shows, and the floor elsewhere is as bright, diffuse or glossy (where light
/// samples are weighed against BSDF samples, which cannot find it).
#[test]
fn an_area_light_of_alpha_zero_lights_unseen() {
    use irrgrad::integrator::path::PathIntegrator;
    let opts =
        RenderOptions { spp: 64, threads: 2, adaptive: AdaptiveSettings { edge_samples: 0 }, ..Default::default() };
    for material in
        [r#"Material "diffuse" "rgb reflectance" [0.5 0.5 0.5]"#, r#"Material "conductor" "float roughness" [0.05]"#]
    {
        let (seen, unseen) =
            (invisible_light_scene(material, ""), invisible_light_scene(material, r#""float alpha" [0]"#));
        assert!(unseen.shapes[0].alpha.is_some() && unseen.shapes[0].emission.is_some(), "{:?}", unseen.warnings);
        assert!(unseen.warnings.is_empty(), "{:?}", unseen.warnings);
        let render = |desc: &SceneDescription| {
            let world = world(desc);
            let film = PathIntegrator { max_bounces: 0 }.render(&world, &opts).expect("render").film;
            // Where each pixel's centre ray crosses the light's plane (y = 1).
            let at_light: Vec<Vec2> = (0..32 * 32)
                .map(|i| {
                    let ray = world.camera.ray(Vec2::new((i % 32) as f32 + 0.5, (i / 32) as f32 + 0.5));
                    let p = ray.origin + ray.direction * ((1.0 - ray.origin.y) / ray.direction.y);
                    Vec2::new(p.x - 1.4, p.z).abs()
                })
                .collect();
            (film.pixels.iter().map(|p| irrgrad_math::metrics::luminance(*p)).collect::<Vec<f32>>(), at_light)
        };
        let ((a, at_light), (b, _)) = (render(&seen), render(&unseen));
        // Pixels well inside the square (the light spans 0.4 each way), and well outside it.
        let under: Vec<bool> = at_light.iter().map(|p| p.max_element() < 0.3).collect();
        let clear: Vec<bool> = at_light.iter().map(|p| p.max_element() > 0.5).collect();
        let mean_over = |v: &[f32], mask: &[bool]| {
            let kept: Vec<f32> = v.iter().zip(mask).filter(|(_, m)| **m).map(|(x, _)| *x).collect();
            kept.iter().sum::<f32>() / kept.len() as f32
        };
        let (lit, unseen_lit) = (mean_over(&a, &clear), mean_over(&b, &clear));
        assert!(lit > 0.01, "{material}: the floor is dark ({lit})");
        assert!((unseen_lit / lit - 1.0).abs() < 0.03, "{material}: the floor reads {unseen_lit} unseen, {lit} seen");
        // Under the square: the visible light's black back, the floor through the unseen one.
        let (back, floor_under) = (mean_over(&a, &under), mean_over(&b, &under));
        assert!(back == 0.0, "{material}: the light's black back reads {back}");
        assert!(floor_under > lit, "{material}: the floor under the unseen light reads {floor_under}, elsewhere {lit}");
    }
}
