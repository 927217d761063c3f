//! Edge pixels (`irrgrad::integrator::adaptive`): the corner-ray detector flags silhouettes, outlines
//! and penumbrae and not flat pixels, leaves geometry finer than the pixels alone, and an
//! edge-supersampled pixel is unbiased for its exact coverage with less error; images are the
//! same for any thread count and any tile.
mod common;
use common::*;
use glam::{Vec2, Vec3};
use irrgrad::embree::Coherence;
use irrgrad::exec::Pixel;
use irrgrad::integrator::adaptive::EdgeMask;
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::scene::AreaEmission;
use irrgrad::tile::PixelBounds;
use irrgrad::world::World;
use irrgrad_math::sampler::{Sampler, SamplerKind};

const SIZE: u32 = 8;

/// The back quad (z = 0, filling the view) and the front one (z = 0.5, its right edge at
/// x = -0.2) of [`silhouette_world`] and [`lit_silhouette_world`].
fn back_and_front() -> (irrgrad::scene::TriangleMesh, irrgrad::scene::TriangleMesh) {
    let back = quad(
        Vec3::new(-5.0, -5.0, 0.0),
        Vec3::new(5.0, -5.0, 0.0),
        Vec3::new(5.0, 5.0, 0.0),
        Vec3::new(-5.0, 5.0, 0.0),
    );
    let front = quad(
        Vec3::new(-5.0, -5.0, 0.5),
        Vec3::new(-0.2, -5.0, 0.5),
        Vec3::new(-0.2, 5.0, 0.5),
        Vec3::new(-5.0, 5.0, 0.5),
    );
    (back, front)
}

/// A camera square-on to a black emitter of radiance 1 filling the 8 × 8 image, and in front of
/// it a black emitter of radiance 3 whose right edge crosses the image near x = −0.2 (black:
/// neither reflects the other, so a pixel's value is the emission it sees: its coverage).
fn silhouette_world() -> World {
    let glow = |l: f32| Some(AreaEmission { radiance: Vec3::splat(l), two_sided: true, samples: 1 });
    let (back, front) = back_and_front();
    let desc = scene(
        camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 40.0),
        (SIZE, SIZE),
        &[Vec3::ZERO],
        vec![shape(back, 0, glow(1.0)), shape(front, 0, glow(3.0))],
        vec![],
    );
    world(&desc)
}

/// A lit version of [`silhouette_world`]: the front quad of albedo 0.8 over a back one of 0.2,
/// under a distant light of irradiance π/cos θ (so each shows its albedo) slanted so that the
/// front's shadow falls where the front hides it.
fn lit_silhouette_world() -> World {
    let (back, front) = back_and_front();
    let direction = Vec3::new(-0.3, 0.0, -1.0).normalize();
    let irradiance = Vec3::splat(std::f32::consts::PI / -direction.z);
    let desc = scene(
        camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 40.0),
        (SIZE, SIZE),
        &[Vec3::splat(0.2), Vec3::splat(0.8)],
        vec![shape(back, 0, None), shape(front, 1, None)],
        vec![irrgrad::scene::LightDesc::Distant { direction, irradiance }],
    );
    world(&desc)
}

/// The part of pixel (x, y) that the front quad covers, exactly: its edge projects to the
/// vertical raster line through the camera's projection of a point on it.
fn front_share(world: &World, x: u32, y: u32) -> f64 {
    let edge = world.camera.project(Vec3::new(-0.2, 0.0, 0.5)).expect("in front").x as f64;
    let mut tracer = world.tracer();
    let left = world.camera.ray(Vec2::new(edge as f32 - 0.01, y as f32 + 0.5));
    let left_is_front = tracer.intersect(&left, Coherence::Coherent).is_some_and(|h| (h.position.z - 0.5).abs() < 1e-3);
    let f = (edge - x as f64).clamp(0.0, 1.0);
    if left_is_front {
        f
    } else {
        1.0 - f
    }
}

/// The emission pixel (x, y) of [`silhouette_world`] sees, exactly.
fn coverage(world: &World, x: u32, y: u32) -> f64 {
    1.0 + 2.0 * front_share(world, x, y)
}

/// The columns of row 4 whose pixels the front emitter's edge crosses (coverage strictly
/// between its two radiances).
fn crossed(world: &World) -> Vec<u32> {
    (0..SIZE).filter(|&x| (1.0 + 1e-6..3.0 - 1e-6).contains(&coverage(world, x, 4))).collect()
}

#[test]
fn the_corner_rays_flag_the_silhouette_and_not_the_flat_pixels() {
    let world = silhouette_world();
    let edge = crossed(&world);
    assert!(!edge.is_empty() && edge.len() <= 2, "{edge:?}");
    let mask = EdgeMask::new(&world, PixelBounds::full(SIZE, SIZE), 64);
    for x in 0..SIZE {
        assert_eq!(mask.is_edge(Pixel { x, y: 4 }), edge.contains(&x), "pixel {x}");
        // Outline pixels: the crossed ones and their neighbours.
        let near = edge.iter().any(|&e| e.abs_diff(x) <= 1);
        assert_eq!(mask.on_outline(Pixel { x, y: 4 }), near, "pixel {x}");
    }
    assert_eq!(mask.samples(Pixel { x: edge[0], y: 4 }, 4), 64);
    assert_eq!(mask.samples(Pixel { x: 7, y: 4 }, 4), 4);
    // Asked for no edge samples, nothing is supersampled.
    let off = EdgeMask::new(&world, PixelBounds::full(SIZE, SIZE), 0);
    assert_eq!((off.edge_count(), off.samples(Pixel { x: edge[0], y: 4 }, 4)), (0, 4));
}

#[test]
fn an_edge_pixel_is_unbiased_for_its_coverage_with_less_error() {
    let world = lit_silhouette_world();
    let x = crossed(&silhouette_world())[0];
    let exact = 0.2 + 0.6 * front_share(&world, x, 4);
    let mask = EdgeMask::new(&world, PixelBounds::full(SIZE, SIZE), 64);
    assert!(mask.is_edge(Pixel { x, y: 4 }) && !mask.on_outline(Pixel { x, y: 4 }));
    let spp = 4;
    let trials = 60;
    let run = |edge_samples: u32| {
        let (mut sum, mut squares) = (0.0f64, 0.0f64);
        for seed in 0..trials {
            let sampler = Sampler { seed, ..Sampler::of(SamplerKind::Sobol) };
            let adaptive = irrgrad::integrator::adaptive::AdaptiveSettings { edge_samples };
            let opts = RenderOptions { spp, threads: 1, sampler, adaptive, ..Default::default() };
            let film = DirectIntegrator.render(&world, &opts).expect("render").film;
            let v = film.pixels[(4 * SIZE + x) as usize].x as f64;
            sum += v;
            squares += (v - exact).powi(2);
        }
        (sum / trials as f64, squares / trials as f64)
    };
    let (mean, mse) = run(64);
    let (_, mse_plain) = run(0);
    let n = trials as f64;
    assert!((mean - exact).abs() < 4.0 * (mse / n).sqrt() + 1e-3, "{mean} vs {exact}");
    assert!(mse < 0.2 * mse_plain, "MSE {mse} with 64 edge samples, {mse_plain} without");
}

#[test]
fn edge_images_are_the_same_for_any_thread_count_and_any_tile() {
    let world = silhouette_world();
    let opts = |threads: usize, crop: Option<PixelBounds>| RenderOptions {
        spp: 2,
        threads,
        crop,
        sampler: Sampler { seed: 3, ..Sampler::default() },
        ..Default::default()
    };
    let one = DirectIntegrator.render(&world, &opts(1, None)).expect("render").film;
    let two = DirectIntegrator.render(&world, &opts(2, None)).expect("render").film;
    assert_eq!(one.pixels, two.pixels);
    let tile = PixelBounds { x0: 2, x1: 7, y0: 3, y1: 6 };
    let part = DirectIntegrator.render(&world, &opts(2, Some(tile))).expect("render").film;
    assert_tile_matches(&part.pixels, &one.pixels, tile, SIZE);
}

#[test]
fn geometry_finer_than_the_pixels_is_not_supersampled() {
    // A checkerboard of 0.05-wide tiles of two materials seen from 3 away at 40° on 16 × 16
    // pixels (≈ 0.14 a pixel): every pixel's corners land on different tiles.
    let (mut white, mut grey) = (Vec::new(), Vec::new());
    let s = 0.05;
    for i in -40..40 {
        for j in -40..40 {
            let (x, y) = (i as f32 * s, j as f32 * s);
            let tile = parallelogram(Vec3::new(x, y, 0.0), Vec3::X * s, Vec3::Y * s);
            if (i + j) % 2 == 0 {
                white.push(tile)
            } else {
                grey.push(tile)
            }
        }
    }
    let merge = |tiles: Vec<irrgrad::scene::TriangleMesh>| {
        let mut mesh = irrgrad::scene::TriangleMesh::default();
        for t in tiles {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(t.positions);
            mesh.indices.extend(t.indices.iter().map(|f| f.map(|i| i + base)));
        }
        mesh
    };
    let desc = scene(
        camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 40.0),
        (16, 16),
        &[Vec3::splat(0.8), Vec3::splat(0.2)],
        vec![shape(merge(white), 0, None), shape(merge(grey), 1, None)],
        vec![],
    );
    let world = world(&desc);
    let mask = EdgeMask::new(&world, PixelBounds::full(16, 16), 64);
    // Only the image's border rows and columns see a clipped neighbourhood; none inside.
    let inner =
        (2..14).flat_map(|y| (2..14).map(move |x| (x, y))).filter(|&(x, y)| mask.is_edge(Pixel { x, y })).count();
    assert_eq!(inner, 0);
}

#[test]
fn the_shadow_edge_of_a_quad_light_is_a_penumbra_and_the_open_floor_is_not() {
    // A floor at z = 0 under a quad light at z = 2, and a wall x ∈ [0, 0.05] up to z = 1 that
    // shadows the floor beyond it: pixels straddling x ≈ 0 see part of the light.
    let light = parallelogram(Vec3::new(-0.5, -0.5, 2.0), Vec3::Y, Vec3::X);
    let emission = Some(AreaEmission { radiance: Vec3::splat(5.0), two_sided: false, samples: 4 });
    let ground = parallelogram(Vec3::new(-5.0, -5.0, 0.0), Vec3::X * 10.0, Vec3::Y * 10.0);
    let wall = parallelogram(Vec3::new(0.3, -5.0, 0.0), Vec3::Y * 10.0, Vec3::Z * 1.0);
    let desc = scene(
        camera(Vec3::new(0.0, 0.0, 1.5), Vec3::new(0.0, 0.0, 0.0), Vec3::Y, 60.0),
        (16, 16),
        &[Vec3::splat(0.5)],
        vec![shape(light, 0, emission), shape(ground, 0, None), shape(wall, 0, None)],
        vec![],
    );
    let world = world(&desc);
    let mask = EdgeMask::new(&world, PixelBounds::full(16, 16), 64);
    let factors: Vec<u32> = (0..16).map(|x| mask.light_factor(Pixel { x, y: 8 })).collect();
    // Raster x runs towards world −x. Pixel 12 (x ≈ −0.45) sees the whole light over the wall's
    // top; pixel 6 (x ≈ 0.16, before the wall) and pixel 2 (x ≈ 0.65, behind it) see part.
    let centre = |px: u32| world.camera.ray(Vec2::new(px as f32 + 0.5, 8.5));
    let x_at = |px: u32| {
        let r = centre(px);
        (r.origin + r.direction * (-r.origin.z / r.direction.z)).x
    };
    assert!(x_at(12) < -0.4 && (0.1..0.3).contains(&x_at(6)) && x_at(2) > 0.5, "{} {} {}", x_at(12), x_at(6), x_at(2));
    assert_eq!((factors[12], factors[6], factors[2]), (1, 4, 4), "{factors:?}");
}

/// `Tracer::seen_emission` (the emitters' own scene, then an occlusion query) sees what the
/// first hit of the full scene emits, for every ray of a grid: a one-sided emitter facing the
/// camera, one facing away, a two-sided one half hidden by a matte occluder, an emitting
/// sphere, and open background. `Tracer::seen_emission8` (the same in Embree packets) gives
/// each ray of a row's packets of eight, and of five, the same value bit for bit, and counts
/// the same rays.
#[test]
fn seen_emission_is_the_first_hits_emission() {
    let glow = |l: f32, two_sided: bool| Some(AreaEmission { radiance: Vec3::splat(l), two_sided, samples: 1 });
    let facing = parallelogram(Vec3::new(-2.0, 0.2, 0.0), Vec3::new(1.5, 0.0, 0.0), Vec3::new(0.0, 1.5, 0.0));
    let away = parallelogram(Vec3::new(0.5, 0.2, 0.0), Vec3::new(0.0, 1.5, 0.0), Vec3::new(1.5, 0.0, 0.0));
    let hidden = parallelogram(Vec3::new(-1.0, -2.0, -0.5), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 1.5, 0.0));
    let occluder = parallelogram(Vec3::new(-1.2, -2.2, 0.3), Vec3::new(1.1, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0));
    let mut shapes = vec![
        shape(facing, 0, glow(2.0, false)),
        shape(away, 0, glow(5.0, false)),
        shape(hidden, 0, glow(3.0, true)),
        shape(occluder, 0, None),
    ];
    shapes.push(irrgrad::scene::Shape {
        geometry: irrgrad::scene::Geometry::Sphere {
            center: Vec3::new(1.5, -1.2, 0.0),
            radius: 0.6,
            flip_orientation: false,
        },
        material: 0,
        emission: glow(7.0, false),
        alpha: None,
    });
    let desc = scene(
        camera(Vec3::new(0.0, 0.0, 6.0), Vec3::ZERO, Vec3::Y, 60.0),
        (48, 48),
        &[Vec3::splat(0.5)],
        shapes,
        vec![],
    );
    let world = world(&desc);
    let mut tracer = world.tracer();
    let mut seen = [0usize; 5];
    let bits = |v: Vec3| v.to_array().map(f32::to_bits);
    for y in 0..96 {
        let row: Vec<_> =
            (0..96).map(|x| world.camera.ray(Vec2::new(x as f32 + 0.25, y as f32 + 0.25) * 0.5)).collect();
        let mut one_by_one = Vec::new();
        let before = tracer.rays;
        for (x, ray) in row.iter().enumerate() {
            let want = world.tracer().intersect(ray, Coherence::Coherent).map_or(Vec3::ZERO, |h| h.emitted);
            let got = tracer.seen_emission(ray);
            assert_eq!(got, want, "ray through ({x}, {y}) / 2");
            seen[[0.0, 2.0, 3.0, 7.0, 5.0].iter().position(|&l| l == want.x).expect("a known radiance")] += 1;
            one_by_one.push(got);
        }
        let rays = tracer.rays - before;
        for width in [8, 5] {
            let before = tracer.rays;
            let packed: Vec<Vec3> =
                row.chunks(width).flat_map(|c| tracer.seen_emission8(c)[..c.len()].to_vec()).collect();
            assert_eq!(
                packed.iter().map(|&v| bits(v)).collect::<Vec<_>>(),
                one_by_one.iter().map(|&v| bits(v)).collect::<Vec<_>>(),
                "row {y}, packets of {width}"
            );
            assert_eq!(tracer.rays - before, rays, "row {y}, packets of {width}: rays counted");
        }
    }
    // Every case occurred (the face turned away is never seen: its emission is 0).
    assert!(seen[..4].iter().all(|&n| n > 50), "{seen:?}");
    assert_eq!(seen[4], 0);
}
