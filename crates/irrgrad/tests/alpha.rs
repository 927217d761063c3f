//! Alpha cut-outs (`irrgrad::alpha`): a quad masked by a 4×4 checkerboard in front of a
//! glowing wall. The camera sees the wall exactly through the cells whose α is 0, rays traced
//! alone, in packets of sixteen and through an instance meet the quad only where α is 1, and
//! shadow rays pass where it is 0; under pbrt-v4's rule a constant α of ¼ lets ¾ of the
//! camera rays through.
mod common;
use common::*;
use glam::{Vec2, Vec3};
use irrgrad::embree::{Coherence, Ray};
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::{adaptive::AdaptiveSettings, Integrator, RenderOptions};
use irrgrad::scene::{pbrt, AlphaRule, SceneDescription};
use std::path::Path;

const SIZE: u32 = 32;

/// The camera 3 units in front of the masked quad [−1, 1]² at z = 0, a two-sided emitter of
/// radiance 1 behind it at z = −1; `film` and `mask` (the quad's alpha parameter) vary.
fn masked_quad(film: &str, mask: &str, instanced: bool) -> String {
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
Material "matte" "rgb Kd" [0 0 0]
{quad}
"#
    )
}

fn parse(text: &str) -> SceneDescription {
    pbrt::parse_str(text, Path::new("/virtual/alpha.pbrt")).unwrap_or_else(|e| panic!("{e}"))
}

const V3_FILM: &str = r#"Film "image" "integer xresolution" [32] "integer yresolution" [32]"#;
const CELLS: &str = r#""texture alpha" "cells""#;

/// Whether the quad is there (α = 1) at (x, y) of its plane: the checkerboard's even cells.
fn solid(p: Vec2) -> bool {
    let uv = (p + Vec2::ONE) * 0.5;
    ((4.0 * uv.x).floor() as i64 + (4.0 * uv.y).floor() as i64).rem_euclid(2) == 0
}

#[test]
fn the_camera_sees_through_the_cells_whose_alpha_is_zero() {
    let desc = parse(&masked_quad(V3_FILM, CELLS, false));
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
}

#[test]
fn rays_alone_in_packets_and_shadow_rays_pass_the_cut_outs() {
    check_rays(&parse(&masked_quad(V3_FILM, CELLS, false)), 0.0);
}

#[test]
fn an_instanced_mask_cuts_out_as_well() {
    let desc = parse(&masked_quad(V3_FILM, CELLS, true));
    assert!(desc.objects[0].shapes[0].alpha.is_some());
    check_rays(&desc, 0.5);
}

#[test]
fn pbrt_v4_lets_a_share_of_one_minus_alpha_through() {
    let film = r#"Film "rgb" "integer xresolution" [32] "integer yresolution" [32]"#;
    let desc = parse(&masked_quad(film, r#""float alpha" [0.25]"#, false));
    assert_eq!(desc.shapes[1].alpha.as_ref().map(|a| a.rule), Some(AlphaRule::Stochastic));
    let world = world(&desc);
    let opts =
        RenderOptions { spp: 64, threads: 2, adaptive: AdaptiveSettings { edge_samples: 0 }, ..Default::default() };
    let film = DirectIntegrator.render(&world, &opts).expect("render").film;
    // The middle of the image is well inside the quad.
    let values: Vec<f32> =
        (12..20).flat_map(|y| (12..20).map(move |x| (x, y))).map(|(x, y)| film.pixels[y * 32 + x].x).collect();
    let mean = values.iter().sum::<f32>() / values.len() as f32;
    assert!((mean - 0.75).abs() < 0.02, "mean {mean} through α = ¼");
    assert!(values.iter().all(|v| (v - 0.75).abs() < 0.25), "{values:?}");
    // pbrt-v2/v3 keep a fractional constant α opaque: no filter at all.
    let v3 = parse(&masked_quad(V3_FILM, r#""float alpha" [0.25]"#, false));
    let v3_film = DirectIntegrator.render(&world_of(&v3), &opts).expect("render").film;
    assert!((12..20).all(|y| (12..20).all(|x| v3_film.pixels[y * 32 + x].x == 0.0)));
}

fn world_of(desc: &SceneDescription) -> irrgrad::world::World {
    world(desc)
}

#[test]
fn an_alpha_of_zero_removes_the_shape_and_one_keeps_it_unmasked() {
    let gone = parse(&masked_quad(V3_FILM, r#""float alpha" [0]"#, false));
    assert_eq!(gone.shapes.len(), 1, "only the wall is left");
    let kept = parse(&masked_quad(V3_FILM, r#""float alpha" [1]"#, false));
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
        let desc = parse(&format!("{}\n{shape}\n", masked_quad(V3_FILM, "", false)));
        assert!(
            desc.warnings.iter().any(|w| w.contains(needle) && w.contains("alpha.pbrt:")),
            "{shape}: {:?}",
            desc.warnings
        );
    }
}
