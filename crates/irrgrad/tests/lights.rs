//! Light sampling: the light BVH's probabilities (a distribution, and `pmf` = what `sample`
//! chose with), its direct-light estimate against sampling every light, and the stratified
//! `nsamples` light samples against an analytic irradiance.
mod common;
use common::*;
use glam::Vec3;
use irrgrad::embree::{Coherence, Ray};
use irrgrad::integrator::next_event::{camera_direct_lighting, direct_lighting};
use irrgrad::integrator::pixel_state::PixelState;
use irrgrad::light::{
    AreaLight, EmitterShape, Light, LightChoice, LightId, LightSamplerKind, LightSet, SAMPLE_ALL_LIGHTS_UP_TO,
};
use irrgrad::scene::{AreaEmission, LightDesc, SpotFalloff};
use irrgrad_math::sampler::{hash3, to_unit, Sampler, SamplerKind, Stream};
use std::f32::consts::PI;

/// A uniform number from (seed, i, j), for receivers and choices.
fn u(seed: u64, i: u64, j: u64) -> f32 {
    to_unit(hash3(seed, i, j))
}

/// Every kind of light: points, a spot, two distant lights, a sphere, and triangle area
/// lights (one-sided quads facing in different directions, one two-sided, one of 8 triangles).
fn mixed_lights() -> Vec<Light> {
    let mut lights = Vec::new();
    for i in 0..5 {
        let position = Vec3::new(i as f32 - 2.0, 2.0 + 0.3 * i as f32, 0.5 * i as f32);
        lights.push(Light::Point { position, intensity: Vec3::new(1.0 + i as f32, 0.5, 2.0) });
    }
    lights.push(Light::Spot {
        position: Vec3::new(0.0, 3.0, 0.0),
        direction: -Vec3::Y,
        intensity: Vec3::splat(10.0),
        cos_total: 0.8,
        cos_falloff_start: 0.9,
        falloff: SpotFalloff::Quartic,
    });
    lights.push(Light::Distant { direction: Vec3::new(0.3, -1.0, 0.2).normalize(), irradiance: Vec3::splat(0.5) });
    lights.push(Light::Distant { direction: -Vec3::Y, irradiance: Vec3::splat(0.1) });
    lights.push(Light::Area(AreaLight {
        shape: EmitterShape::Sphere { center: Vec3::new(2.0, 1.0, -1.0), radius: 0.2, inward: false },
        radiance: Vec3::splat(4.0),
        two_sided: false,
        samples: 1,
        visible: true,
    }));
    let quad_light = |c: Vec3, e1: Vec3, e2: Vec3, two_sided: bool| {
        let (a, b, d) = (c - 0.5 * (e1 + e2), c + 0.5 * (e1 - e2), c + 0.5 * (e2 - e1));
        let e = c + 0.5 * (e1 + e2);
        let n = e1.cross(e2).normalize();
        Light::Area(AreaLight::triangles(vec![[a, b, e], [a, e, d]], vec![n, n], Vec3::new(3.0, 2.0, 1.0), two_sided))
    };
    lights.push(quad_light(Vec3::new(0.0, 2.5, 1.0), Vec3::Z * 0.3, Vec3::X * 0.3, false));
    lights.push(quad_light(Vec3::new(-1.5, 1.0, 0.0), Vec3::Y * 0.5, Vec3::Z * 0.5, false));
    lights.push(quad_light(Vec3::new(1.5, 1.0, 2.0), Vec3::X * 0.4, Vec3::Y * 0.4, true));
    // A luminaire of 8 triangles (a strip of 4 quads).
    let (mut corners, mut normals) = (Vec::new(), Vec::new());
    for k in 0..4 {
        let x = -1.0 + 0.25 * k as f32;
        let (a, b, c, d) = (
            Vec3::new(x, 2.8, -1.0),
            Vec3::new(x + 0.25, 2.8, -1.0),
            Vec3::new(x + 0.25, 2.8, -0.8),
            Vec3::new(x, 2.8, -0.8),
        );
        corners.extend([[a, c, b], [a, d, c]]);
        normals.extend([-Vec3::Y, -Vec3::Y]);
    }
    lights.push(Light::Area(AreaLight::triangles(corners, normals, Vec3::splat(2.0), false)));
    lights
}

/// Every id the BVH can return: each triangle of a triangle light, every other light whole.
fn units(set: &LightSet) -> Vec<LightId> {
    let mut ids = Vec::new();
    for (i, l) in set.lights.iter().enumerate() {
        match l.triangle_count() {
            0 => ids.push(LightId { light: i as u32, triangle: None }),
            n => ids.extend((0..n as u32).map(|t| LightId { light: i as u32, triangle: Some(t) })),
        }
    }
    ids
}

#[test]
fn bvh_probabilities_sum_to_one_and_pmf_is_what_sample_chose_with() {
    let set = LightSet::new(mixed_lights(), 10.0).with_kind(LightSamplerKind::Bvh);
    assert!(set.lights.len() > SAMPLE_ALL_LIGHTS_UP_TO);
    assert_eq!(set.effective_kind(), LightSamplerKind::Bvh);
    let ids = units(&set);
    for r in 0..200u64 {
        let p = Vec3::new(6.0 * u(1, r, 0) - 3.0, 3.5 * u(1, r, 1) - 0.5, 5.0 * u(1, r, 2) - 2.5);
        // Half the receivers have a normal, half none (n = 0).
        let n = if r % 2 == 0 {
            let z = 2.0 * u(1, r, 3) - 1.0;
            let phi = 2.0 * PI * u(1, r, 4);
            let s = (1.0 - z * z).sqrt();
            Vec3::new(s * phi.cos(), z, s * phi.sin())
        } else {
            Vec3::ZERO
        };
        let total: f32 = ids.iter().map(|&id| set.pmf(p, n, id)).sum();
        assert!((total - 1.0).abs() < 1e-4, "receiver {r} at {p}: probabilities sum to {total}");
        // A whole light's pmf is the sum over its triangles.
        for (i, l) in set.lights.iter().enumerate() {
            let whole = set.pmf(p, n, LightId { light: i as u32, triangle: None });
            let parts: f32 = (0..l.triangle_count() as u32)
                .map(|t| set.pmf(p, n, LightId { light: i as u32, triangle: Some(t) }))
                .sum();
            if l.triangle_count() > 0 {
                assert!((whole - parts).abs() <= 1e-6, "light {i}: {whole} vs {parts}");
            }
        }
        // sample's probability is exactly pmf's, and sample's frequencies follow pmf.
        let draws = 4000;
        let mut counts = vec![0u32; ids.len()];
        for k in 0..draws {
            let (id, prob) = set.sample(p, n, (k as f32 + u(2, r, k)) / draws as f32).expect("a light");
            assert_eq!(prob, set.pmf(p, n, id), "receiver {r}: {id:?}");
            counts[ids.iter().position(|&x| x == id).unwrap()] += 1;
        }
        for (id, &c) in ids.iter().zip(&counts) {
            let expected = set.pmf(p, n, *id) * draws as f32;
            // Stratified draws: within one draw per node level of the expectation.
            assert!((c as f32 - expected).abs() <= 12.0, "receiver {r}, {id:?}: {c} draws vs {expected}");
        }
    }
}

#[test]
fn exhaustive_probabilities_sum_to_one_and_pmf_is_what_sample_chose_with() {
    let set = LightSet::new(mixed_lights(), 10.0).with_kind(LightSamplerKind::Exhaustive);
    assert_eq!(set.effective_kind(), LightSamplerKind::Exhaustive);
    assert!(set.describe().starts_with("exhaustive (13 lights, 4 planar"), "{}", set.describe());
    let whole: Vec<LightId> = (0..set.lights.len() as u32).map(|light| LightId { light, triangle: None }).collect();
    for r in 0..200u64 {
        let p = Vec3::new(6.0 * u(3, r, 0) - 3.0, 3.5 * u(3, r, 1) - 0.5, 5.0 * u(3, r, 2) - 2.5);
        let n = if r % 2 == 0 {
            let z = 2.0 * u(3, r, 3) - 1.0;
            let phi = 2.0 * PI * u(3, r, 4);
            let s = (1.0 - z * z).sqrt();
            Vec3::new(s * phi.cos(), z, s * phi.sin())
        } else {
            Vec3::ZERO
        };
        // Every light that can send light here keeps a probability: a distant light above the
        // receiver's plane, every point light (each lies above or below some plane).
        if n != Vec3::ZERO {
            for (i, l) in set.lights.iter().enumerate() {
                let lit = match l {
                    Light::Distant { direction, .. } => n.dot(-*direction) > 1e-3,
                    Light::Point { position, .. } => n.dot(*position - p) > 1e-3,
                    _ => false,
                };
                if lit {
                    assert!(set.pmf(p, n, whole[i]) > 0.0, "receiver {r}: light {i} lost its probability");
                }
            }
        }
        let total: f32 = whole.iter().map(|&id| set.pmf(p, n, id)).sum();
        if total == 0.0 {
            // Every light below the receiver's horizon (or behind its emitting side): no choice.
            assert!(set.sample(p, n, 0.5).is_none(), "receiver {r}: a choice of no probability");
            assert!(n != Vec3::ZERO, "receiver {r}: a receiver facing every light sees none");
            continue;
        }
        assert!((total - 1.0).abs() < 1e-4, "receiver {r} at {p}: probabilities sum to {total}");
        // The triangles of a mesh share their light's probability by area.
        let parts: f32 = units(&set).iter().map(|&id| set.pmf(p, n, id)).sum();
        assert!((parts - 1.0).abs() < 1e-4, "receiver {r}: parts sum to {parts}");
        let draws = 4000;
        let mut counts = vec![0u32; whole.len()];
        let mut rest_sum = 0.0f64;
        for k in 0..draws {
            let LightChoice { id, probability: prob, rest } =
                set.sample_rest(p, n, (k as f32 + u(4, r, k)) / draws as f32).expect("a light");
            assert_eq!(prob, set.pmf(p, n, id), "receiver {r}: {id:?}");
            let rest = rest.expect("the exhaustive sampler rescales its number");
            assert!((0.0..1.0).contains(&rest));
            rest_sum += rest as f64;
            counts[id.light as usize] += 1;
        }
        for (id, &c) in whole.iter().zip(&counts) {
            let expected = set.pmf(p, n, *id) * draws as f32;
            assert!((c as f32 - expected).abs() <= 2.0, "receiver {r}, {id:?}: {c} draws vs {expected}");
        }
        // Stratified choices leave the rescaled numbers spread over [0, 1): mean ½.
        assert!((rest_sum / draws as f64 - 0.5).abs() < 0.02, "receiver {r}: mean rest {}", rest_sum / draws as f64);
    }
}

#[test]
fn auto_is_exhaustive_below_its_light_count_and_the_bvh_from_there() {
    use irrgrad::light::BVH_FROM_LIGHTS;
    let points = |count: usize| {
        (0..count)
            .map(|i| Light::Point { position: Vec3::new(i as f32, 1.0, 0.0), intensity: Vec3::ONE })
            .collect::<Vec<_>>()
    };
    let few = LightSet::new(points(BVH_FROM_LIGHTS - 1), 10.0);
    assert_eq!(few.effective_kind(), LightSamplerKind::Exhaustive);
    assert!(few.describe().contains(&format!("below {BVH_FROM_LIGHTS}")), "{}", few.describe());
    let many = LightSet::new(points(BVH_FROM_LIGHTS), 10.0);
    assert_eq!(many.effective_kind(), LightSamplerKind::Bvh);
    let forced = LightSet::new(points(BVH_FROM_LIGHTS), 10.0).with_kind(LightSamplerKind::Exhaustive);
    assert_eq!(forced.effective_kind(), LightSamplerKind::Exhaustive);
    // Planar lights alike.
    use irrgrad::light::AreaLight;
    let quads = |count: usize| {
        (0..count)
            .map(|i| {
                let (x, z) = ((i % 64) as f32 * 0.3, (i / 64) as f32 * 0.3);
                let (a, b, c, d) = (
                    Vec3::new(x, 2.0, z),
                    Vec3::new(x + 0.1, 2.0, z),
                    Vec3::new(x + 0.1, 2.0, z + 0.1),
                    Vec3::new(x, 2.0, z + 0.1),
                );
                Light::Area(AreaLight::triangles(vec![[a, c, b], [a, d, c]], vec![-Vec3::Y; 2], Vec3::ONE, true))
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(LightSet::new(quads(BVH_FROM_LIGHTS - 1), 10.0).effective_kind(), LightSamplerKind::Exhaustive);
    assert_eq!(LightSet::new(quads(BVH_FROM_LIGHTS), 10.0).effective_kind(), LightSamplerKind::Bvh);
    // At few camera samples a pixel the BVH from fewer lights; the forced kinds stay.
    use irrgrad::light::{BVH_FROM_LIGHTS_AT_FEW_SAMPLES, MANY_CAMERA_SAMPLES};
    let at = |count: usize, spp: u32, kind: LightSamplerKind| {
        let mut set = LightSet::new(quads(count), 10.0).with_kind(kind);
        set.set_camera_samples(spp);
        set.effective_kind()
    };
    let few = MANY_CAMERA_SAMPLES - 1;
    assert_eq!(at(BVH_FROM_LIGHTS_AT_FEW_SAMPLES - 1, few, LightSamplerKind::Auto), LightSamplerKind::Exhaustive);
    assert_eq!(at(BVH_FROM_LIGHTS_AT_FEW_SAMPLES, few, LightSamplerKind::Auto), LightSamplerKind::Bvh);
    assert_eq!(
        at(BVH_FROM_LIGHTS_AT_FEW_SAMPLES, MANY_CAMERA_SAMPLES, LightSamplerKind::Auto),
        LightSamplerKind::Exhaustive
    );
    assert_eq!(at(BVH_FROM_LIGHTS_AT_FEW_SAMPLES, 1, LightSamplerKind::Exhaustive), LightSamplerKind::Exhaustive);
    let mut described = LightSet::new(quads(100), 10.0);
    described.set_camera_samples(few);
    assert!(
        described.describe().contains(&format!("below {BVH_FROM_LIGHTS_AT_FEW_SAMPLES}")),
        "{}",
        described.describe()
    );
    // Most of the power in curved meshes of many triangles: the BVH, whatever the count.
    let mut fans = quads(4);
    for k in 0..10 {
        let (mut corners, mut normals) = (Vec::new(), Vec::new());
        for t in 0..100 {
            let (t0, t1) = (t as f32 * 0.06, (t + 1) as f32 * 0.06);
            let o = Vec3::new(3.0 * k as f32, 1.0, 0.0);
            let tri = [o + Vec3::Y, o + Vec3::new(t1.cos(), 0.0, t1.sin()), o + Vec3::new(t0.cos(), 0.0, t0.sin())];
            normals.push((tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize());
            corners.push(tri);
        }
        fans.push(Light::Area(AreaLight::triangles(corners, normals, Vec3::ONE, false)));
    }
    assert_eq!(LightSet::new(fans, 10.0).effective_kind(), LightSamplerKind::Bvh);
    // More lights than the stack holds: the same distribution.
    let total: f32 = (0..forced.lights.len() as u32)
        .map(|light| forced.pmf(Vec3::new(3.0, 0.0, 1.0), Vec3::Y, LightId { light, triangle: None }))
        .sum();
    assert!((total - 1.0).abs() < 1e-4, "{total}");
}

#[test]
fn power_and_all_pmfs_are_distributions_too() {
    for kind in [LightSamplerKind::Power, LightSamplerKind::All] {
        let set = LightSet::new(mixed_lights(), 10.0).with_kind(kind);
        let ids = units(&set);
        let p = Vec3::new(0.1, 0.2, 0.3);
        let total: f32 = ids.iter().map(|&id| set.pmf(p, Vec3::Y, id)).sum();
        let expected = if kind == LightSamplerKind::All { set.lights.len() as f32 } else { 1.0 };
        assert!((total - expected).abs() < 1e-4, "{kind:?}: {total}");
    }
}

/// A floor under 12 small quad lights (two rows, different colours and sizes), 3 point lights
/// and a spot: more lights than are sampled one by one; with `folded`, a folded quad light too
/// (a curved emitter).
fn many_light_scene(folded: bool) -> irrgrad::world::World {
    let mut shapes = vec![shape(floor(20.0), 0, None)];
    for i in 0..12 {
        let (x, z) = (-2.5 + 0.45 * i as f32, if i % 2 == 0 { -0.6 } else { 0.8 });
        let (h, s) = (1.0 + 0.15 * (i % 5) as f32, 0.1 + 0.03 * (i % 3) as f32);
        let q = quad(Vec3::new(x, h, z), Vec3::new(x + s, h, z), Vec3::new(x + s, h, z + s), Vec3::new(x, h, z + s));
        let radiance = Vec3::new(1.0 + i as f32, 4.0, 13.0 - i as f32);
        shapes.push(shape(q, 1, Some(AreaEmission { radiance, two_sided: i % 4 == 0, samples: 1 })));
    }
    if folded {
        // A folded quad (its corners not in one plane): a curved emitter.
        let (a, b, c, d) = (
            Vec3::new(-0.3, 1.3, -1.5),
            Vec3::new(0.3, 1.3, -1.5),
            Vec3::new(0.3, 1.3, -0.9),
            Vec3::new(-0.3, 1.6, -0.9),
        );
        let emission = AreaEmission { radiance: Vec3::splat(6.0), two_sided: false, samples: 1 };
        shapes.push(shape(quad(a, b, c, d), 1, Some(emission)));
    }
    let mut lights: Vec<LightDesc> = (0..3)
        .map(|i| LightDesc::Point {
            position: Vec3::new(-1.0 + i as f32, 1.5, 0.2 * i as f32),
            intensity: Vec3::splat(0.3 + 0.2 * i as f32),
        })
        .collect();
    lights.push(LightDesc::Spot {
        position: Vec3::new(0.5, 2.0, 0.0),
        direction: -Vec3::Y,
        intensity: Vec3::splat(2.0),
        cos_total: 0.7,
        cos_falloff_start: 0.8,
        falloff: SpotFalloff::Quartic,
    });
    let desc = scene(
        camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, Vec3::Y, 60.0),
        (8, 8),
        &[Vec3::splat(0.7), Vec3::ZERO],
        shapes,
        lights,
    );
    world(&desc)
}

#[test]
fn bvh_direct_light_matches_every_light_sampled() {
    let mut world = many_light_scene(false);
    assert!(world.lights.lights.len() > SAMPLE_ALL_LIGHTS_UP_TO);
    let receivers = [Vec3::new(0.2, 1.0, 0.1), Vec3::new(-2.0, 1.0, 0.7), Vec3::new(3.0, 1.0, -2.0)];
    for (r, origin) in receivers.into_iter().enumerate() {
        // Mean and standard error of n one-light estimates (fixed streams).
        let estimate = |world: &irrgrad::world::World, n: u64| {
            let mut tracer = world.tracer();
            let hit = tracer.intersect(&Ray::new(origin, -Vec3::Y), Coherence::Incoherent).unwrap();
            let (mut sum, mut sq) = (0.0f64, 0.0f64);
            for i in 0..n {
                let v = direct_lighting(&mut tracer, &hit, &mut Stream::new(17 + r as u64, i)).dot(Vec3::ONE) as f64;
                sum += v;
                sq += v * v;
            }
            let mean = sum / n as f64;
            (mean, ((sq / n as f64 - mean * mean).max(0.0) / n as f64).sqrt())
        };
        world.lights.set_kind(LightSamplerKind::All);
        let (all, all_se) = estimate(&world, 20_000);
        world.lights.set_kind(LightSamplerKind::Bvh);
        let (bvh, bvh_se) = estimate(&world, 200_000);
        world.lights.set_kind(LightSamplerKind::Exhaustive);
        let (exhaustive, exhaustive_se) = estimate(&world, 200_000);
        world.lights.set_kind(LightSamplerKind::Power);
        let (power, power_se) = estimate(&world, 200_000);
        assert!(
            (exhaustive - all).abs() < 4.0 * (exhaustive_se * exhaustive_se + all_se * all_se).sqrt(),
            "receiver {r}: exhaustive {exhaustive} ± {exhaustive_se} vs all {all} ± {all_se}"
        );
        assert!(exhaustive_se < power_se, "receiver {r}: exhaustive ± {exhaustive_se}, power ± {power_se}");
        let tolerance = |se: f64| 4.0 * (se * se + all_se * all_se).sqrt();
        assert!((bvh - all).abs() < tolerance(bvh_se), "receiver {r}: bvh {bvh} ± {bvh_se} vs all {all} ± {all_se}");
        assert!((power - all).abs() < tolerance(power_se), "receiver {r}: power {power} vs all {all}");
        assert!(all > 0.0);
        // The point of the BVH: less noise than choosing by power alone.
        assert!(bvh_se < power_se, "receiver {r}: bvh ± {bvh_se}, power ± {power_se}");
    }
}

/// `count` small two-sided quad lights of alike power over a floor (a spread
/// receiver's case: no light dominates).
fn quad_lights_scene(count: usize) -> irrgrad::world::World {
    let mut shapes = vec![shape(floor(20.0), 0, None)];
    for i in 0..count {
        let (x, z) = (-3.0 + 0.5 * (i % 12) as f32, -3.0 + 0.5 * (i / 12) as f32);
        let (h, s) = (1.2 + 0.1 * (i % 3) as f32, 0.08);
        let q = quad(Vec3::new(x, h, z), Vec3::new(x, h, z + s), Vec3::new(x + s, h, z + s), Vec3::new(x + s, h, z));
        let emission = AreaEmission { radiance: Vec3::splat(20.0), two_sided: true, samples: 1 };
        shapes.push(shape(q, 1, Some(emission)));
    }
    let desc = scene(
        camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, Vec3::Y, 60.0),
        (8, 8),
        &[Vec3::splat(0.7), Vec3::ZERO],
        shapes,
        vec![],
    );
    world(&desc)
}

#[test]
fn spread_camera_hits_take_two_lights_below_a_hundred_and_four_from_there_without_bias() {
    use irrgrad::integrator::next_event::{CAMERA_LIGHTS, CAMERA_SPREAD_SHARE, FOUR_LIGHTS_FROM};
    let cases = [(quad_lights_scene(40), 2.0), (quad_lights_scene(FOUR_LIGHTS_FROM + 20), CAMERA_LIGHTS as f64)];
    for (mut world, lights_at_spread) in cases {
        world.lights.set_kind(LightSamplerKind::Exhaustive);
        let count = world.lights.lights.len();
        // Floor points by the largest light's share of the exhaustive importance there.
        let share = |p: Vec3| world.lights.sample_rest_each(p, Vec3::Y, &[0.5], &mut [None]);
        let floor: Vec<Vec3> =
            (0..400).map(|i| Vec3::new(-2.5 + 0.01 * i as f32, 1e-3, if i % 2 == 0 { -0.3 } else { 0.4 })).collect();
        let spread = *floor.iter().find(|&&p| share(p) <= CAMERA_SPREAD_SHARE).unwrap_or_else(|| {
            let least = floor.iter().map(|&p| share(p)).fold(1.0f32, f32::min);
            panic!("{count} lights: no receiver among many, least share {least}")
        });
        // Mean, standard error and shadow rays a hit of n estimates at `at` (fixed streams).
        let estimate = |world: &irrgrad::world::World, at: Vec3, n: u64, camera: bool| {
            let mut tracer = world.tracer();
            let hit = tracer.intersect(&Ray::new(at + Vec3::Y, -Vec3::Y), Coherence::Incoherent).unwrap();
            let before = tracer.rays;
            let (mut sum, mut sq) = (0.0f64, 0.0f64);
            for i in 0..n {
                let stream = &mut Stream::new(29, i);
                let l = if camera {
                    camera_direct_lighting(&mut tracer, &mut PixelState::outside_pixel(), &hit, stream)
                } else {
                    direct_lighting(&mut tracer, &hit, stream)
                };
                let v = l.dot(Vec3::ONE) as f64;
                sum += v;
                sq += v * v;
            }
            let mean = sum / n as f64;
            let se = ((sq / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
            (mean, se, (tracer.rays - before) as f64 / n as f64)
        };
        world.lights.set_kind(LightSamplerKind::All);
        let (all, all_se, _) = estimate(&world, spread, 10_000, false);
        world.lights.set_kind(LightSamplerKind::Exhaustive);
        let (camera, camera_se, rays) = estimate(&world, spread, 50_000, true);
        let (_, one_se, _) = estimate(&world, spread, 50_000, false);
        let tolerance = 4.0 * (camera_se * camera_se + all_se * all_se).sqrt();
        assert!(
            (camera - all).abs() < tolerance,
            "{count} lights: camera {camera} ± {camera_se} vs all {all} ± {all_se}"
        );
        // The shadow rays the hit traced: one a light chosen (less those below its horizon).
        assert!(rays <= lights_at_spread && rays > lights_at_spread - 1.0, "{count} lights: {rays} shadow rays a hit");
        // Several lights buy the noise of one choice down.
        assert!(camera_se < one_se, "{count} lights: camera hit ± {camera_se}, one light ± {one_se}");
    }
}

/// Irradiance at a point under the centre of a parallel s × s square at height h with radiance
/// L: π L F, F the differential-area-to-rectangle form factor (four corner pieces).
fn square_irradiance(s: f32, h: f32, radiance: f32) -> f64 {
    let x = (s / 2.0 / h) as f64;
    let sx = (1.0 + x * x).sqrt();
    let corner = 2.0 * x / sx * (x / sx).atan() / (2.0 * std::f64::consts::PI);
    std::f64::consts::PI * radiance as f64 * 4.0 * corner
}

#[test]
fn nsamples_are_stratified_and_beat_as_many_independent_samples() {
    let (s, h, le, albedo, n) = (1.0f32, 0.5f32, 2.0f32, 0.8f32, 16u32);
    let light = quad(
        Vec3::new(-s / 2.0, h, -s / 2.0),
        Vec3::new(s / 2.0, h, -s / 2.0),
        Vec3::new(s / 2.0, h, s / 2.0),
        Vec3::new(-s / 2.0, h, s / 2.0),
    );
    let build = |samples: u32| {
        let emission = AreaEmission { radiance: Vec3::splat(le), two_sided: false, samples };
        let desc = scene(
            camera(Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO, Vec3::Y, 40.0),
            (8, 8),
            &[Vec3::splat(albedo), Vec3::ZERO],
            vec![shape(floor(5.0), 0, None), shape(light.clone(), 1, Some(emission))],
            vec![],
        );
        world(&desc)
    };
    let expected = albedo as f64 / std::f64::consts::PI * square_irradiance(s, h, le);
    for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
        let sampler = Sampler::of(kind);
        // Squared error of one camera sample's estimate over many pixels (domains) and samples.
        let mse = |world: &irrgrad::world::World, per_call: u32| {
            let mut tracer = world.tracer();
            let hit = tracer.intersect(&Ray::new(Vec3::new(0.0, 0.2, 0.0), -Vec3::Y), Coherence::Incoherent).unwrap();
            let (mut se, mut sum, trials) = (0.0f64, 0.0f64, 2000u64);
            for t in 0..trials {
                let (domain, sample) = (t / 4, t % 4);
                // One camera sample with `nsamples` points, or the mean of n separate ones.
                let v = if per_call > 1 {
                    camera_direct_lighting(
                        &mut tracer,
                        &mut PixelState::outside_pixel(),
                        &hit,
                        &mut sampler.stream(domain, sample),
                    )
                    .x as f64
                } else {
                    (0..n as u64)
                        .map(|j| direct_lighting(&mut tracer, &hit, &mut Stream::new(domain, sample * n as u64 + j)).x)
                        .sum::<f32>() as f64
                        / n as f64
                };
                sum += v;
                se += (v - expected).powi(2);
            }
            (sum / trials as f64, se / trials as f64)
        };
        let (strat_mean, strat) = mse(&build(n), n);
        // The same light with nsamples 1 and n independent (hash) samples per estimate.
        let (indep_mean, indep) = mse(&build(1), 1);
        for (what, mean) in [("stratified", strat_mean), ("independent", indep_mean)] {
            assert!((mean - expected).abs() < 0.01 * expected, "{kind:?} {what}: {mean} vs {expected}");
        }
        assert!(strat < 0.5 * indep, "{kind:?}: MSE {strat} with {n} stratified samples, {indep} with {n} independent");
    }
    // The set is a pure function of (domain, sample): the same twice.
    let world = build(n);
    let mut tracer = world.tracer();
    let hit = tracer.intersect(&Ray::new(Vec3::new(0.0, 0.2, 0.0), -Vec3::Y), Coherence::Incoherent).unwrap();
    let sobol = Sampler::of(SamplerKind::Sobol);
    let a = camera_direct_lighting(&mut tracer, &mut PixelState::outside_pixel(), &hit, &mut sobol.stream(3, 1));
    assert_eq!(a, camera_direct_lighting(&mut tracer, &mut PixelState::outside_pixel(), &hit, &mut sobol.stream(3, 1)));
}

#[test]
fn set2_points_of_one_sample_are_stratified() {
    for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
        let set = Sampler::of(kind).stream(77, 5).set2(16);
        let mut cells = [0u32; 16];
        for j in 0..16 {
            let p = set.point(j);
            assert!(p.x >= 0.0 && p.x < 1.0 && p.y >= 0.0 && p.y < 1.0);
            cells[(p.y * 4.0) as usize * 4 + (p.x * 4.0) as usize] += 1;
        }
        assert_eq!(cells, [1; 16], "{kind:?}: one point per 4×4 cell");
        // N-rooks for counts that are not squares: one point per row and per column.
        let set = Sampler::of(kind).stream(77, 5).set2(8);
        let (mut rows, mut cols) = ([0u32; 8], [0u32; 8]);
        for j in 0..8 {
            let p = set.point(j);
            rows[(p.y * 8.0) as usize] += 1;
            cols[(p.x * 8.0) as usize] += 1;
        }
        assert_eq!((rows, cols), ([1; 8], [1; 8]), "{kind:?}");
    }
}

/// A camera square-on to a quad light whose left edge crosses the 8 × 8 image at x = −0.2.
fn light_edge_world() -> irrgrad::world::World {
    let light = quad(
        Vec3::new(-0.2, -5.0, 0.0),
        Vec3::new(5.0, -5.0, 0.0),
        Vec3::new(5.0, 5.0, 0.0),
        Vec3::new(-0.2, 5.0, 0.0),
    );
    let emission = AreaEmission { radiance: Vec3::splat(10.0), two_sided: true, samples: 4 };
    let desc = scene(
        camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 40.0),
        (8, 8),
        &[Vec3::splat(0.5), Vec3::ZERO],
        vec![shape(light, 1, Some(emission))],
        vec![],
    );
    world(&desc)
}

#[test]
fn emitter_outline_pixels_estimate_what_they_see_from_many_positions_without_bias() {
    use irrgrad::exec::{Pixel, PixelSample};
    use irrgrad::integrator::adaptive::{on_emitter_outline, outline_emission_correction};
    let world = light_edge_world();
    let mut tracer = world.tracer();
    let seen = |tracer: &mut irrgrad::world::Tracer, raster: glam::Vec2| {
        tracer.intersect(&world.camera.ray(raster), Coherence::Coherent).map_or(0.0, |h| h.emitted.x as f64)
    };
    // The pixels the edge crosses are flagged, the others not (inside the light's image too).
    let row = 4;
    let covered: Vec<f64> = (0..8)
        .map(|x| {
            let grid = 64;
            (0..grid * grid)
                .map(|k| {
                    let p = glam::Vec2::new((k % grid) as f32 + 0.5, (k / grid) as f32 + 0.5) / grid as f32;
                    seen(&mut tracer, glam::Vec2::new(x as f32, row as f32) + p)
                })
                .sum::<f64>()
                / (grid * grid) as f64
        })
        .collect();
    let edge: Vec<u32> = (0..8).filter(|&x| covered[x as usize] > 0.0 && covered[x as usize] < 10.0).collect();
    assert!(!edge.is_empty() && edge.len() < 8, "{covered:?}");
    for x in 0..8u32 {
        assert_eq!(on_emitter_outline(&world, Pixel { x, y: row }), edge.contains(&x), "pixel {x}: {covered:?}");
    }
    // On an edge pixel: own emission + correction is unbiased for the pixel's coverage, with
    // less variance than the sample's own emission; off the outline the correction is zero.
    let x = edge[0];
    let spp = 4;
    let (mut plain, mut corrected, trials) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64), 400u32);
    for seed in 0..trials / spp {
        let sampler = Sampler { seed, ..Sampler::of(SamplerKind::Sobol) };
        for s in 0..spp {
            let sample = PixelSample { pixel: Pixel { x, y: row }, index: s, spp };
            let (raster, _) = irrgrad::exec::camera_sample(&world, sampler, sample);
            let own = seen(&mut tracer, raster);
            let c = own + outline_emission_correction(&mut tracer, sampler, sample, raster).x as f64;
            plain = (plain.0 + own, plain.1 + (own - covered[x as usize]).powi(2));
            corrected = (corrected.0 + c, corrected.1 + (c - covered[x as usize]).powi(2));
        }
        let sample = PixelSample { pixel: Pixel { x: 7, y: row }, index: 0, spp };
        let off = irrgrad::exec::camera_sample(&world, sampler, sample).0;
        assert_eq!(outline_emission_correction(&mut tracer, sampler, sample, off), Vec3::ZERO);
    }
    let n = trials as f64;
    let (mean, mse) = (corrected.0 / n, corrected.1 / n);
    assert!((mean - covered[x as usize]).abs() < 4.0 * (mse / n).sqrt() + 1e-3, "{mean} vs {}", covered[x as usize]);
    assert!(mse < 0.2 * plain.1 / n, "MSE {mse} with the outline positions, {} without", plain.1 / n);
}

/// The direct integrator under the exhaustive sampler keeps one importance pass a pixel
/// (`irrgrad::light::pixel`) for the camera hits of a pixel on the same surface nearby, with a
/// reserve for the planar lights it gives nothing, and under the light BVH the node weights its
/// walks read there (with the same reserve): pixel by pixel each image is that of every light
/// sampled at every hit (`all`, which keeps nothing) to within their noise at 4096 samples a
/// pixel (2 % of the image's mean, or four times what two images of other seeds differ by where
/// a pixel is noisier: a light's outline), and so is the mean of the image. The kept state is
/// the pixel's own: 1 and 2 threads make the same image.
#[test]
fn one_importance_pass_a_pixel_keeps_the_image() {
    use irrgrad::integrator::direct::DirectIntegrator;
    use irrgrad::integrator::{Integrator, RenderOptions};
    let mut world = many_light_scene(true);
    // The kept importances cover the quads and the folded emitter; points and the spot are
    // evaluated at every hit.
    let exhaustive = world.lights.exhaustive();
    assert_eq!((exhaustive.planar_count(), exhaustive.smooth_count(), exhaustive.local_count()), (12, 13, 4));
    let render_with = |world: &irrgrad::world::World, seed: u32, spp: u32, threads: usize| {
        let opts =
            RenderOptions { spp, threads, sampler: Sampler { seed, ..Sampler::default() }, ..Default::default() };
        DirectIntegrator.render(world, &opts).expect("render").film.pixels
    };
    let render = |world: &irrgrad::world::World, seed: u32| render_with(world, seed, 4096, 2);
    world.lights.set_kind(LightSamplerKind::All);
    let all = render(&world, 1);
    let other = render(&world, 3);
    let lum = |v: &Vec3| v.dot(Vec3::ONE) as f64;
    let mean = |img: &[Vec3]| img.iter().map(lum).sum::<f64>() / img.len() as f64;
    let all_mean = mean(&all);
    for kind in [LightSamplerKind::Exhaustive, LightSamplerKind::Bvh] {
        world.lights.set_kind(kind);
        let kept = render(&world, 2);
        let kept_other = render(&world, 4);
        for (i, (((a, o), k), ko)) in all.iter().zip(&other).zip(&kept).zip(&kept_other).enumerate() {
            let noise = (0.02 * all_mean).max(4.0 * (lum(a) - lum(o)).abs().max((lum(k) - lum(ko)).abs()));
            assert!((lum(a) - lum(k)).abs() < noise, "{kind:?}, pixel {i}: all {a} (other seed {o}) vs kept {k}");
        }
        let kept_mean = mean(&kept);
        assert!((kept_mean / all_mean - 1.0).abs() < 0.005, "{kind:?}: {kept_mean} vs {all_mean}");
        assert_eq!(render_with(&world, 5, 16, 1), render_with(&world, 5, 16, 2), "{kind:?}");
    }
}
