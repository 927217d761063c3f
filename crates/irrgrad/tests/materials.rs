//! Non-Lambertian materials in the integrators: a mirror shows a lit patch at the pixel its
//! reflection projects to, the path tracer's MIS agrees with BSDF-only sampling on glossy
//! floors, and the irradiance cache follows specular chains to the surfaces behind them.
mod common;
use common::*;
use glam::{Vec2, Vec3};
use irrgrad::bsdf::Bsdf;
use irrgrad::embree::{Coherence, Ray};
use irrgrad::integrator::path;
use irrgrad::integrator::pixel_state::PixelState;
use irrgrad::integrator::transport::incident_radiance;
use irrgrad::light::LightSamplerKind;
use irrgrad::scene::{AreaEmission, LightDesc, Material, SceneDescription};
use irrgrad_math::sampler::Stream;
use std::f32::consts::PI;

/// A scene whose materials are given whole (not only albedos).
fn with_materials(mut desc: SceneDescription, materials: Vec<Material>) -> SceneDescription {
    desc.materials = materials;
    desc
}

fn material(reflectance: Vec3, bsdf: Bsdf) -> Material {
    Material { kind: "test".into(), reflectance: reflectance.into(), bsdf }
}

/// A mirror floor (R = 0.8) under a small diffuse patch facing down, lit by a point light
/// between them; the camera sees the patch only in the mirror. At the pixel where the patch's
/// mirror image projects the radiance is R · ρ/π · I cos θ / d² of the patch point seen; beside
/// the patch's image the mirror shows black.
#[test]
fn mirror_shows_a_lit_patch_at_its_reflected_pixel() {
    let (r_mirror, albedo, intensity) = (0.8, 0.6, 2.0);
    let light = Vec3::new(0.0, 0.5, -1.0);
    let patch_y = 1.0;
    let patch = quad(
        Vec3::new(-0.1, patch_y, -1.1),
        Vec3::new(0.1, patch_y, -1.1),
        Vec3::new(0.1, patch_y, -0.9),
        Vec3::new(-0.1, patch_y, -0.9),
    );
    let desc = scene(
        camera(Vec3::new(0.0, 2.0, 4.0), Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 40.0),
        (64, 64),
        &[],
        vec![shape(floor(20.0), 0, None), shape(patch, 1, None)],
        vec![LightDesc::Point { position: light, intensity: Vec3::splat(intensity) }],
    );
    let desc = with_materials(
        desc,
        vec![
            material(Vec3::ZERO, Bsdf::Mirror { reflectance: Vec3::splat(r_mirror) }),
            Material::matte(Vec3::splat(albedo)),
        ],
    );
    let world = world(&desc);
    let mut tracer = world.tracer();
    // The patch centre's mirror image (y → −y) projects to the pixel that sees it.
    let image = Vec3::new(0.0, -patch_y, -1.0);
    let raster = world.camera.project(image).expect("in view");
    let ray = world.camera.ray(raster);
    // The analytic answer at the patch point the reflected ray meets.
    let t = -ray.origin.y / ray.direction.y;
    let on_mirror = ray.origin + ray.direction * t;
    let reflected = Vec3::new(ray.direction.x, -ray.direction.y, ray.direction.z);
    let p = on_mirror + reflected * ((patch_y - on_mirror.y) / reflected.y);
    assert!((p - Vec3::new(0.0, patch_y, -1.0)).length() < 1e-3, "{p}");
    let to = light - p;
    let expected = r_mirror * albedo / PI * intensity * to.normalize().dot(-Vec3::Y) / to.length_squared();
    let got = path::camera_radiance(&mut tracer, &mut PixelState::outside_pixel(), &ray, 0, &mut Stream::new(1, 0)).x;
    assert!((got - expected).abs() <= 1e-3 * expected, "{got} vs {expected}");
    // Twenty pixels to the side the mirror reflects empty space.
    let beside = path::camera_radiance(
        &mut tracer,
        &mut PixelState::outside_pixel(),
        &world.camera.ray(raster + Vec2::new(20.0, 0.0)),
        0,
        &mut Stream::new(2, 0),
    );
    assert_eq!(beside, Vec3::ZERO);
}

/// A glossy floor under a large area light, whole or cut into 12 lights (then the light BVH or
/// the power table picks one per vertex, and MIS must use the same sampler's probabilities):
/// the path tracer's direct light (MIS of light and BSDF samples) and a BSDF-only estimator
/// (emission of the BSDF-sampled ray, no light sample) agree within their statistical error at
/// every test pixel, for a rough conductor and plastic.
#[test]
fn mis_direct_light_agrees_with_bsdf_sampling_only() {
    let emitter = Some(AreaEmission { radiance: Vec3::splat(2.0), two_sided: false, samples: 1 });
    // The 2 m × 2 m light at y = 1.5, cut into `cols` × `rows` lights.
    let lights = |cols: usize, rows: usize| -> Vec<_> {
        let at = |i: usize, j: usize| {
            Vec3::new(-1.0 + 2.0 * i as f32 / cols as f32, 1.5, -1.0 + 2.0 * j as f32 / rows as f32)
        };
        let cells = (0..cols).flat_map(|i| (0..rows).map(move |j| (i, j)));
        cells.map(|(i, j)| shape(quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)), 1, emitter)).collect()
    };
    let cases = [(1, 1, LightSamplerKind::Bvh), (4, 3, LightSamplerKind::Bvh), (4, 3, LightSamplerKind::Power)];
    for bsdf in [
        Bsdf::Conductor { eta: Vec3::splat(0.2), k: Vec3::splat(3.0), alpha: Vec2::splat(0.3) },
        Bsdf::Plastic { specular: Vec3::splat(0.5), alpha: Vec2::splat(0.15), eta: 1.5 },
    ] {
        for (cols, rows, kind) in cases {
            let kd = if matches!(bsdf, Bsdf::Plastic { .. }) { Vec3::splat(0.4) } else { Vec3::ZERO };
            let mut shapes = vec![shape(floor(5.0), 0, None)];
            shapes.extend(lights(cols, rows));
            let desc = scene(
                camera(Vec3::new(0.0, 1.0, 3.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y, 50.0),
                (16, 16),
                &[],
                shapes,
                vec![],
            );
            let desc = with_materials(desc, vec![material(kd, bsdf), Material::matte(Vec3::ZERO)]);
            let mut world = world(&desc);
            world.lights.set_kind(kind);
            assert_eq!(world.lights.lights.len(), cols * rows);
            let mut tracer = world.tracer();
            let n = 20_000u64;
            for (x, y) in [(8.0, 12.0), (4.0, 14.0), (12.0, 10.0)] {
                let ray = world.camera.ray(Vec2::new(x, y));
                let hit = tracer.intersect(&ray, Coherence::Coherent).expect("floor");
                assert!(hit.emitted == Vec3::ZERO);
                let (mut mis, mut mis2, mut only, mut only2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
                for i in 0..n {
                    let v = path::camera_radiance(
                        &mut tracer,
                        &mut PixelState::outside_pixel(),
                        &ray,
                        0,
                        &mut Stream::new(100, i),
                    )
                    .x as f64;
                    mis += v;
                    mis2 += v * v;
                    let mut s = Stream::new(200, i);
                    let b = hit.bsdf.sample(hit.reflectance, hit.normal, hit.wo, s.next(), s.next2());
                    let v = b.map_or(0.0, |b| {
                        let next = tracer.intersect(&Ray::new(hit.spawn(b.wi), b.wi), Coherence::Incoherent);
                        (b.weight * next.map_or(Vec3::ZERO, |h| h.emitted)).x
                    }) as f64;
                    only += v;
                    only2 += v * v;
                }
                let nf = n as f64;
                let (m1, m2) = (mis / nf, only / nf);
                let var = (mis2 / nf - m1 * m1) / nf + (only2 / nf - m2 * m2) / nf;
                let case = format!("{bsdf:?}, {} lights, {kind:?}, pixel ({x},{y})", cols * rows);
                assert!(m1 > 0.01, "{case}: no light {m1}");
                assert!((m1 - m2).abs() <= 4.0 * var.sqrt() + 1e-4, "{case}: MIS {m1} vs BSDF-only {m2}");
            }
        }
    }
}

/// Gather rays through a mirror: the radiance a gather ray carries off a mirror equals R times
/// what its mirror image carries straight to the same wall point in the scene without the
/// mirror (a point light and no bounces: no random number changes the answer).
#[test]
fn gather_rays_follow_mirrors_to_the_next_diffuse_hit() {
    // A vertical mirror at z = −1 facing +z and a lit diffuse wall behind the viewer at z = 1.
    let mirror = quad(
        Vec3::new(-5.0, -5.0, -1.0),
        Vec3::new(5.0, -5.0, -1.0),
        Vec3::new(5.0, 5.0, -1.0),
        Vec3::new(-5.0, 5.0, -1.0),
    );
    let wall = quad(
        Vec3::new(-5.0, -5.0, 1.0),
        Vec3::new(-5.0, 5.0, 1.0),
        Vec3::new(5.0, 5.0, 1.0),
        Vec3::new(5.0, -5.0, 1.0),
    );
    let desc = scene(
        camera(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 40.0),
        (8, 8),
        &[],
        vec![shape(wall, 1, None), shape(mirror, 0, None)],
        vec![LightDesc::Point { position: Vec3::new(0.3, 0.2, 0.0), intensity: Vec3::splat(1.0) }],
    );
    let r = 0.7;
    let desc = with_materials(
        desc,
        vec![material(Vec3::ZERO, Bsdf::Mirror { reflectance: Vec3::splat(r) }), Material::matte(Vec3::splat(0.5))],
    );
    let mut without = desc.clone();
    without.shapes.truncate(1);
    let (world, world_without) = (world(&desc), world(&without));
    let mut tracer = world.tracer();
    let d = Vec3::new(0.1, -0.05, -1.0).normalize();
    let via_mirror = incident_radiance(
        &mut tracer,
        &mut PixelState::outside_pixel(),
        &Ray::new(Vec3::ZERO, d),
        0,
        true,
        &mut Stream::new(3, 0),
    );
    // The mirror image of the ray: from the mirrored origin (z = −2) with z flipped.
    let image = Ray::new(Vec3::new(0.0, 0.0, -2.0), Vec3::new(d.x, d.y, -d.z));
    let straight = incident_radiance(
        &mut world_without.tracer(),
        &mut PixelState::outside_pixel(),
        &image,
        0,
        true,
        &mut Stream::new(3, 0),
    );
    assert!(straight.0.x > 0.0);
    assert!(
        (via_mirror.0 - r * straight.0).abs().max_element() <= 1e-4 * straight.0.x,
        "{via_mirror:?} vs {straight:?}"
    );
}

/// The irradiance cache behind a mirror and a glass sphere: camera rays follow the chains to
/// the diffuse floor and wall, so the cached image agrees with the path tracer (one bounce
/// each) over the whole frame, mirror and glass pixels included.
#[test]
fn cache_through_mirror_and_glass_agrees_with_the_path_tracer() {
    use irrgrad::cache::CacheSettings;
    use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
    use irrgrad::integrator::path::PathIntegrator;
    use irrgrad::integrator::{Integrator, RenderOptions};
    use irrgrad::scene::Geometry;
    let mirror = quad(
        Vec3::new(-3.0, 0.0, -2.0),
        Vec3::new(3.0, 0.0, -2.0),
        Vec3::new(3.0, 3.0, -2.0),
        Vec3::new(-3.0, 3.0, -2.0),
    );
    let mut desc = scene(
        camera(Vec3::new(0.0, 1.5, 3.0), Vec3::new(0.0, 0.5, -2.0), Vec3::Y, 50.0),
        (24, 24),
        &[],
        vec![shape(floor(6.0), 1, None), shape(mirror, 0, None)],
        vec![LightDesc::Point { position: Vec3::new(0.5, 2.5, 0.5), intensity: Vec3::splat(6.0) }],
    );
    desc.shapes.push(irrgrad::scene::Shape {
        geometry: Geometry::Sphere { center: Vec3::new(-0.6, 0.5, 0.0), radius: 0.5, flip_orientation: false },
        material: 2,
        emission: None,
        alpha: None,
    });
    let desc = with_materials(
        desc,
        vec![
            material(Vec3::ZERO, Bsdf::Mirror { reflectance: Vec3::splat(0.9) }),
            Material::matte(Vec3::splat(0.6)),
            material(Vec3::ZERO, Bsdf::glass(1.5)),
        ],
    );
    let world = world(&desc);
    let cache = CacheSettings { gather_rays: 256, bounces: 1, ..Default::default() };
    let cached = IrradianceCacheIntegrator::new(cache)
        .render(&world, &RenderOptions { spp: 4, threads: 2, ..Default::default() });
    let traced =
        PathIntegrator { max_bounces: 1 }.render(&world, &RenderOptions { spp: 256, threads: 2, ..Default::default() });
    let (cached, traced) = (cached.unwrap().film, traced.unwrap().film);
    let mean = |f: &irrgrad::film::Film| f.pixels.iter().map(|p| p.x as f64).sum::<f64>() / f.pixels.len() as f64;
    let (a, b) = (mean(&cached), mean(&traced));
    assert!(b > 0.01, "the frame is lit: {b}");
    assert!((a - b).abs() <= 0.05 * b, "cache {a} vs path tracer {b}");
    // The pixels whose centre sees the mirror (and in it the lit floor).
    let mut tracer = world.tracer();
    let in_mirror: Vec<usize> = (0..24 * 24)
        .filter(|&i| {
            let ray = world.camera.ray(Vec2::new((i % 24) as f32 + 0.5, (i / 24) as f32 + 0.5));
            tracer.intersect(&ray, Coherence::Coherent).is_some_and(|h| matches!(h.bsdf, Bsdf::Mirror { .. }))
        })
        .collect();
    let sum = |f: &irrgrad::film::Film| in_mirror.iter().map(|&i| f.pixels[i].x as f64).sum::<f64>();
    let (a, b) = (sum(&cached), sum(&traced));
    assert!(in_mirror.len() > 50 && b > 0.0, "{} mirror pixels, {b}", in_mirror.len());
    assert!((a - b).abs() <= 0.08 * b, "mirror pixels: cache {a} vs path tracer {b}");
}
