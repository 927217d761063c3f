//! Light transport against analytic answers: a point light over a plane, a small area light's
//! form factor, and the furnace test for the path tracer.
mod common;
use common::*;
use glam::{Vec2, Vec3};
use irrgrad::embree::Ray;
use irrgrad::integrator::next_event::direct_lighting;
use irrgrad::integrator::path::{self, PathIntegrator};
use irrgrad::integrator::pixel_state::PixelState;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::scene::{AreaEmission, LightDesc};
use irrgrad_math::sampler::Stream;
use std::f32::consts::PI;

/// Point light of intensity I at height h over a diffuse plane of albedo ρ: the radiance at a
/// pixel is ρ/π · I cos θ / d², for every pixel whose ray hits the plane.
#[test]
fn point_light_over_a_plane_is_analytic() {
    let (albedo, intensity, h) = (0.6, 5.0, 1.5);
    let light = Vec3::new(0.3, h, -0.2);
    let desc = scene(
        camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, Vec3::Y, 60.0),
        (32, 32),
        &[Vec3::splat(albedo)],
        vec![shape(floor(50.0), 0, None)],
        vec![LightDesc::Point { position: light, intensity: Vec3::splat(intensity) }],
    );
    let world = world(&desc);
    let mut tracer = world.tracer();
    let mut checked = 0;
    for y in 0..32 {
        for x in 0..32 {
            let ray = world.camera.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let t = -ray.origin.y / ray.direction.y;
            if t.is_nan() || t <= 0.0 {
                continue;
            }
            let p = ray.origin + ray.direction * t;
            let to = light - p;
            let expected = albedo / PI * intensity * (to.normalize().y) / to.length_squared();
            let got = path::camera_radiance(
                &mut tracer,
                &mut PixelState::outside_pixel(),
                &ray,
                0,
                &mut Stream::new(x + 32 * y, 0),
            )
            .x;
            assert!((got - expected).abs() <= 0.01 * expected, "pixel ({x},{y}): {got} vs {expected}");
            checked += 1;
        }
    }
    assert!(checked > 500, "only {checked} pixels saw the plane");
}

/// Irradiance at a point under the centre of a parallel a × b rectangle at height h with
/// radiance L: π L F, F the differential-area-to-rectangle form factor (four corner pieces).
fn rectangle_irradiance(a: f32, b: f32, h: f32, radiance: f32) -> f32 {
    let corner = |a: f32, b: f32| {
        let (x, y) = (a / h, b / h);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
    };
    PI * radiance * 4.0 * corner(a / 2.0, b / 2.0)
}

#[test]
fn small_area_light_matches_its_form_factor() {
    let (a, b, h, le, albedo) = (0.4f32, 0.25f32, 1.0f32, 3.0f32, 0.8f32);
    let emitter = quad(
        Vec3::new(-a / 2.0, h, -b / 2.0),
        Vec3::new(a / 2.0, h, -b / 2.0),
        Vec3::new(a / 2.0, h, b / 2.0),
        Vec3::new(-a / 2.0, h, b / 2.0),
    ); // (b−a)×(c−a) points down, towards the receiver
    let desc = scene(
        camera(Vec3::new(0.0, 0.5, 3.0), Vec3::ZERO, Vec3::Y, 40.0),
        (8, 8),
        &[Vec3::splat(albedo), Vec3::ZERO],
        vec![
            shape(floor(5.0), 0, None),
            shape(emitter, 1, Some(AreaEmission { radiance: Vec3::splat(le), two_sided: false, samples: 1 })),
        ],
        vec![],
    );
    let world = world(&desc);
    let mut tracer = world.tracer();
    let hit = tracer
        .intersect(&Ray::new(Vec3::new(0.0, 0.5, 0.0), -Vec3::Y), irrgrad::embree::Coherence::Incoherent)
        .unwrap();
    let n = 40_000;
    let sum: f32 = (0..n).map(|i| direct_lighting(&mut tracer, &hit, &mut Stream::new(99, i)).x).sum();
    let got = sum / n as f32;
    let expected = albedo / PI * rectangle_irradiance(a, b, h, le);
    assert!((got - expected).abs() < 0.01 * expected, "{got} vs analytic {expected}");

    // The emitter is one-sided: from above it sends nothing.
    let above = tracer
        .intersect(&Ray::new(Vec3::new(0.0, 3.0, 0.0), -Vec3::Y), irrgrad::embree::Coherence::Incoherent)
        .unwrap();
    assert_eq!(above.emitted, Vec3::ZERO, "back of a one-sided emitter");
    assert!((above.distance - (3.0 - h)).abs() < 1e-4);
}

/// A closed diffuse box that emits Le everywhere with albedo ρ: L = Le / (1 − ρ).
#[test]
fn furnace_converges_to_le_over_one_minus_rho() {
    let (le, rho) = (0.5f32, 0.6f32);
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let faces = [
        quad(v(-1., -1., -1.), v(1., -1., -1.), v(1., -1., 1.), v(-1., -1., 1.)),
        quad(v(-1., 1., -1.), v(1., 1., -1.), v(1., 1., 1.), v(-1., 1., 1.)),
        quad(v(-1., -1., -1.), v(1., -1., -1.), v(1., 1., -1.), v(-1., 1., -1.)),
        quad(v(-1., -1., 1.), v(1., -1., 1.), v(1., 1., 1.), v(-1., 1., 1.)),
        quad(v(-1., -1., -1.), v(-1., -1., 1.), v(-1., 1., 1.), v(-1., 1., -1.)),
        quad(v(1., -1., -1.), v(1., -1., 1.), v(1., 1., 1.), v(1., 1., -1.)),
    ];
    let emission = Some(AreaEmission { radiance: Vec3::splat(le), two_sided: true, samples: 1 });
    let desc = scene(
        camera(Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.5, -0.3, -1.0), Vec3::Y, 90.0),
        (12, 12),
        &[Vec3::splat(rho)],
        faces.into_iter().map(|f| shape(f, 0, emission)).collect(),
        vec![],
    );
    let world = world(&desc);
    let opts = RenderOptions { spp: 64, threads: 2, ..Default::default() };
    let film = PathIntegrator { max_bounces: 30 }.render(&world, &opts).unwrap().film;
    let mean = film.pixels.iter().map(|p| p.x).sum::<f32>() / film.pixels.len() as f32;
    let expected = le / (1.0 - rho);
    assert!((mean - expected).abs() < 0.02 * expected, "furnace: {mean} vs {expected}");
    // With one bounce it must be visibly lower: Le (1 + ρ + ρ²).
    let one = PathIntegrator { max_bounces: 1 }.render(&world, &opts).unwrap().film;
    let mean1 = one.pixels.iter().map(|p| p.x).sum::<f32>() / one.pixels.len() as f32;
    let expected1 = le * (1.0 + rho + rho * rho);
    assert!((mean1 - expected1).abs() < 0.02 * expected1, "1 bounce: {mean1} vs {expected1}");
}

/// A sphere light of radius r and radiance L seen from distance d straight above the receiver's
/// normal: E = π L (r/d)² (the sphere is fully above the horizon).
#[test]
fn sphere_light_irradiance_is_analytic() {
    let (r, d, le, albedo) = (0.3f32, 1.7f32, 4.0f32, 0.5f32);
    let light = irrgrad::scene::Shape {
        geometry: irrgrad::scene::Geometry::Sphere {
            center: Vec3::new(0.0, d, 0.0),
            radius: r,
            flip_orientation: false,
        },
        material: 1,
        emission: Some(AreaEmission { radiance: Vec3::splat(le), two_sided: false, samples: 1 }),
        alpha: None,
    };
    let desc = scene(
        camera(Vec3::new(0.0, 0.5, 3.0), Vec3::ZERO, Vec3::Y, 40.0),
        (8, 8),
        &[Vec3::splat(albedo), Vec3::ZERO],
        vec![shape(floor(5.0), 0, None), light],
        vec![],
    );
    let world = world(&desc);
    let mut tracer = world.tracer();
    let hit = tracer
        .intersect(&Ray::new(Vec3::new(0.0, 0.5, 0.0), -Vec3::Y), irrgrad::embree::Coherence::Incoherent)
        .unwrap();
    let n = 20_000;
    let got = (0..n).map(|i| direct_lighting(&mut tracer, &hit, &mut Stream::new(5, i)).x).sum::<f32>() / n as f32;
    let expected = albedo / PI * PI * le * (r / d) * (r / d);
    assert!((got - expected).abs() < 0.01 * expected, "{got} vs {expected}");
}

/// More lights than are sampled one by one: the power-proportional choice stays unbiased.
#[test]
fn many_point_lights_sum_up() {
    let albedo = 0.7;
    let lights: Vec<LightDesc> = (0..12)
        .map(|i| LightDesc::Point {
            position: Vec3::new(-2.0 + 0.4 * i as f32, 1.0 + 0.1 * i as f32, 0.3),
            intensity: Vec3::splat(0.5 + i as f32),
        })
        .collect();
    assert!(lights.len() > irrgrad::integrator::transport::SAMPLE_ALL_LIGHTS_UP_TO);
    let desc = scene(
        camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, Vec3::Y, 60.0),
        (8, 8),
        &[Vec3::splat(albedo)],
        vec![shape(floor(50.0), 0, None)],
        lights.clone(),
    );
    let world = world(&desc);
    let mut tracer = world.tracer();
    let hit = tracer
        .intersect(&Ray::new(Vec3::new(0.2, 1.0, 0.1), -Vec3::Y), irrgrad::embree::Coherence::Incoherent)
        .unwrap();
    let expected: f32 = lights
        .iter()
        .map(|l| match l {
            LightDesc::Point { position, intensity } => {
                let to = *position - hit.position;
                albedo / PI * intensity.x * to.normalize().y / to.length_squared()
            }
            _ => 0.0,
        })
        .sum();
    let n = 40_000;
    let got = (0..n).map(|i| direct_lighting(&mut tracer, &hit, &mut Stream::new(8, i)).x).sum::<f32>() / n as f32;
    assert!((got - expected).abs() < 0.01 * expected, "{got} vs {expected}");
}
