//! The Embree wrapper on real Embree: hits, occlusion, instances, invalid geometry.
use glam::{Affine3A, Vec3, Vec4};
use irrgrad::embree::{BuildQuality, Coherence, Device, EmbreeError, Ray, Scene, SceneBuilder};
use std::sync::Arc;

fn unit_quad_at_z(z: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    (
        vec![Vec3::new(-1.0, -1.0, z), Vec3::new(1.0, -1.0, z), Vec3::new(1.0, 1.0, z), Vec3::new(-1.0, 1.0, z)],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

/// A scene of the unit quad at height `z` alone.
fn quad_scene(z: f32) -> Scene {
    let device = Device::new("").unwrap();
    let mut b = SceneBuilder::new(&device, BuildQuality::Medium).unwrap();
    let (p, i) = unit_quad_at_z(z);
    b.add_triangles(&p, &i).unwrap();
    b.commit().unwrap()
}

#[test]
fn hit_distance_primitive_and_normal() {
    let device = Device::new("").unwrap();
    let mut b = SceneBuilder::new(&device, BuildQuality::High).unwrap();
    let (p, i) = unit_quad_at_z(3.0);
    let quad = b.add_triangles(&p, &i).unwrap();
    let sphere = b.add_spheres(&[Vec4::new(5.0, 0.0, 0.0, 0.5)]).unwrap();
    let scene = b.commit().unwrap();

    // Hits triangle 0 (below the diagonal x = y) at t = 3.
    let hit = scene.intersect(&Ray::new(Vec3::new(0.5, -0.5, 0.0), Vec3::Z), Coherence::Coherent).unwrap();
    assert!((hit.t - 3.0).abs() < 1e-5, "t = {}", hit.t);
    assert_eq!((hit.geom, hit.prim, hit.instance), (quad, 0, None));
    assert!(hit.ng.normalize().abs().abs_diff_eq(Vec3::Z, 1e-5), "ng = {}", hit.ng);
    // Above the diagonal: triangle 1.
    let hit = scene.intersect(&Ray::new(Vec3::new(-0.5, 0.5, 0.0), Vec3::Z), Coherence::Incoherent).unwrap();
    assert_eq!(hit.prim, 1);

    // The sphere: front surface at distance 5 - 0.5 from x = 0 along +x.
    let hit = scene.intersect(&Ray::new(Vec3::ZERO, Vec3::X), Coherence::Incoherent).unwrap();
    assert_eq!(hit.geom, sphere);
    assert!((hit.t - 4.5).abs() < 1e-4, "sphere t = {}", hit.t);

    // Misses, and tfar limits.
    assert!(scene.intersect(&Ray::new(Vec3::ZERO, -Vec3::Z), Coherence::Incoherent).is_none());
    assert!(scene.intersect(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 2.9), Coherence::Incoherent).is_none());
    let (lo, hi) = scene.bounds();
    assert!(
        lo.abs_diff_eq(Vec3::new(-1.0, -1.0, -0.5), 1e-4) && hi.abs_diff_eq(Vec3::new(5.5, 1.0, 3.0), 1e-4),
        "{lo} {hi}"
    );
}

#[test]
fn occlusion_respects_the_segment() {
    let scene = quad_scene(2.0);
    assert!(scene.occluded(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 10.0), Coherence::Incoherent));
    assert!(!scene.occluded(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 1.9), Coherence::Incoherent));
    assert!(!scene.occluded(&Ray::segment(Vec3::ZERO, -Vec3::Z, 0.0, 10.0), Coherence::Incoherent));
    assert!(!scene.occluded(&Ray::segment(Vec3::new(3.0, 0.0, 0.0), Vec3::Z, 0.0, 10.0), Coherence::Incoherent));
}

#[test]
fn a_packet_of_shadow_rays_answers_as_single_rays() {
    let scene = quad_scene(2.0);
    // Rays from one origin, some through the quad, some past it or short of it.
    let rays: Vec<Ray> = (0..12)
        .map(|k| {
            let direction = Vec3::new(0.15 * k as f32 - 0.8, 0.1 * (k % 3) as f32, 1.0).normalize();
            Ray::segment(Vec3::ZERO, direction, 0.0, if k % 4 == 3 { 1.5 } else { 10.0 })
        })
        .collect();
    let single: Vec<bool> = rays.iter().map(|r| scene.occluded(r, Coherence::Incoherent)).collect();
    assert!(single.iter().any(|&o| o) && single.iter().any(|&o| !o));
    for (chunk, expected) in rays.chunks(4).zip(single.chunks(4)) {
        let lanes = std::array::from_fn(|i| Some(chunk[i]));
        assert_eq!(scene.occluded4(&lanes, Coherence::Incoherent).as_slice(), expected);
        // A lane left out is not traced and reads false; the others keep their answers.
        let mut partial = lanes;
        partial[1] = None;
        let answers = scene.occluded4(&partial, Coherence::Incoherent);
        assert_eq!((answers[0], answers[1], answers[2], answers[3]), (expected[0], false, expected[2], expected[3]));
    }
}

#[test]
fn the_benchmarks_eight_and_sixteen_ray_packets_answer_as_single_rays() {
    // A closed icosphere and a quad: rays from points inside and outside in many directions,
    // 61 of them (last packets of five and thirteen lanes), with segments short enough to miss.
    let (_device, scene, rays) = sphere_quad_and_rays();
    for coherence in [Coherence::Coherent, Coherence::Incoherent] {
        for lanes in [8, 16] {
            let packets = scene.hit_distances_raw(&rays, lanes, coherence);
            assert_eq!(packets.len(), rays.len());
            for (ray, t) in rays.iter().zip(&packets) {
                let single = scene.intersect(ray, coherence).map(|h| h.t);
                match (single, *t) {
                    (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-5 * a.max(1.0), "{a} against {b}"),
                    (a, b) => assert_eq!(a, b, "{ray:?}"),
                }
            }
            let hits = packets.iter().filter(|t| t.is_some()).count();
            assert!(hits > 30 && hits < rays.len(), "{hits} hits: the rays should hit and miss");
        }
        let blocked = rays.iter().filter(|r| scene.occluded(r, coherence)).count() as u64;
        assert_eq!(scene.count_occluded_raw8(&rays, coherence), blocked);
    }
}

/// A sixteen-ray packet's hits (the gathers' first hits) are the single rays' hits: the same
/// geometry and triangle, distances, barycentrics and normals to the last bits Embree's
/// kernels may round apart; lanes past the rays are `None`.
#[test]
fn sixteen_ray_packets_answer_as_single_rays() {
    let (_device, scene, rays) = sphere_quad_and_rays();
    for coherence in [Coherence::Coherent, Coherence::Incoherent] {
        let mut hits = 0;
        for group in rays.chunks(16) {
            let packet = scene.intersect16(group, coherence);
            assert!(packet[group.len()..].iter().all(Option::is_none));
            for (ray, lane) in group.iter().zip(&packet) {
                let single = scene.intersect(ray, coherence);
                let (Some(a), Some(b)) = (single, *lane) else {
                    assert_eq!(single.is_some(), lane.is_some(), "{ray:?}");
                    continue;
                };
                hits += 1;
                assert_eq!((a.geom, a.prim, a.instance), (b.geom, b.prim, b.instance), "{ray:?}");
                assert!((a.t - b.t).abs() <= 1e-5 * a.t.max(1.0), "{} against {}", a.t, b.t);
                assert!((a.u - b.u).abs() <= 1e-4 && (a.v - b.v).abs() <= 1e-4, "{a:?} against {b:?}");
                assert!(a.ng.normalize().dot(b.ng.normalize()) > 0.99999, "{a:?} against {b:?}");
            }
        }
        assert!(hits > 30 && hits < rays.len(), "{hits} hits: the rays should hit and miss");
    }
}

/// A closed icosphere and a quad, and 61 rays from points inside and outside the sphere in
/// many directions, every fifth a segment short enough to miss.
fn sphere_quad_and_rays() -> (Device, irrgrad::embree::Scene, Vec<Ray>) {
    let device = Device::new("").unwrap();
    let mut b = SceneBuilder::new(&device, BuildQuality::High).unwrap();
    let (p, i) = icosphere(2);
    b.add_triangles(&p, &i).unwrap();
    let (p, i) = unit_quad_at_z(3.0);
    b.add_triangles(&p, &i).unwrap();
    let scene = b.commit().unwrap();
    let rays: Vec<Ray> = (0..61u32)
        .map(|k| {
            let (t, phi) = (k as f32 * 0.61, k as f32 * 2.39996);
            let w = Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos()).normalize();
            let origin = if k % 2 == 0 { Vec3::new(0.1, -0.2, 0.05) } else { Vec3::new(0.3, 0.2, 2.0) };
            Ray::segment(origin, w, 0.0, if k % 5 == 0 { 0.5 } else { 100.0 })
        })
        .collect();
    (device, scene, rays)
}

#[test]
fn instances_report_their_id_and_transform() {
    let device = Device::new("").unwrap();
    let mut child = SceneBuilder::new(&device, BuildQuality::High).unwrap();
    let (p, i) = unit_quad_at_z(0.0);
    child.add_triangles(&p, &i).unwrap();
    let child = Arc::new(child.commit().unwrap());

    let mut top = SceneBuilder::new(&device, BuildQuality::High).unwrap();
    let a = top.add_instance(&child, Affine3A::from_translation(Vec3::new(0.0, 0.0, 4.0))).unwrap();
    let b = top.add_instance(&child, Affine3A::from_translation(Vec3::new(10.0, 0.0, 7.0))).unwrap();
    let scene = top.commit().unwrap();
    drop(child); // the top-level scene keeps its children alive

    let hit = scene.intersect(&Ray::new(Vec3::ZERO, Vec3::Z), Coherence::Incoherent).unwrap();
    assert_eq!((hit.instance, hit.geom), (Some(a), 0));
    assert!((hit.t - 4.0).abs() < 1e-5);
    let hit = scene.intersect(&Ray::new(Vec3::new(10.0, 0.0, 0.0), Vec3::Z), Coherence::Incoherent).unwrap();
    assert_eq!(hit.instance, Some(b));
    assert!((hit.t - 7.0).abs() < 1e-5);
}

#[test]
fn invalid_geometry_is_an_error_not_undefined_behaviour() {
    let device = Device::new("").unwrap();
    let mut b = SceneBuilder::new(&device, BuildQuality::High).unwrap();
    let (mut p, i) = unit_quad_at_z(1.0);
    let invalid = |r: Result<u32, EmbreeError>| matches!(r, Err(EmbreeError::InvalidGeometry(_)));
    assert!(invalid(b.add_triangles(&[], &[])), "empty mesh");
    assert!(invalid(b.add_triangles(&p, &[[0, 1, 4]])), "index out of range");
    p[2].y = f32::NAN;
    assert!(invalid(b.add_triangles(&p, &i)), "NaN vertex");
    p[2].y = f32::INFINITY;
    assert!(invalid(b.add_triangles(&p, &i)), "infinite vertex");
    assert!(invalid(b.add_spheres(&[Vec4::new(0.0, 0.0, 0.0, -1.0)])), "negative radius");
    assert!(invalid(b.add_spheres(&[])), "no spheres");
    // The builder still works after the rejections.
    let (p, i) = unit_quad_at_z(1.0);
    b.add_triangles(&p, &i).unwrap();
    let scene = b.commit().unwrap();
    assert!(scene.occluded(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 2.0), Coherence::Incoherent));
}

#[test]
fn device_reports_a_matching_version() {
    let device = Device::new("").unwrap();
    let header = irrgrad::embree::header_version();
    assert!(
        device.version_string().starts_with(header.rsplit_once('.').unwrap().0),
        "{} vs {header}",
        device.version_string()
    );
}

/// A closed mesh: an icosahedron subdivided `levels` times onto the unit sphere, rotated so
/// that no vertex lies on a round coordinate.
fn icosphere(levels: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut middle = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(4 * tris.len());
        for [a, b, c] in tris {
            let mut mid = |i: u32, j: u32| {
                *middle.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    p.push((p[i as usize] + p[j as usize]).normalize());
                    p.len() as u32 - 1
                })
            };
            let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    let turn = glam::Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.6);
    (p.into_iter().map(|v| turn * (1.3 * v)).collect(), tris)
}

/// Rays from points inside a closed mesh on a device with `watertight` as given, traced as
/// `coherence`: how many miss of those aimed at points of its shared edges (where a ray may
/// slip between two triangles), and of those in directions drawn at random; each as
/// (missed, rays).
fn rays_slipping_through(watertight: bool, coherence: Coherence) -> [(usize, usize); 2] {
    let device = Device::new("").unwrap().watertight(watertight);
    let (p, tris) = icosphere(4);
    let mut b = SceneBuilder::new(&device, BuildQuality::High).unwrap();
    b.add_triangles(&p, &tris).unwrap();
    let scene = b.commit().unwrap();
    assert_eq!(scene.has_fast_twin(), !watertight);
    let origins = [Vec3::ZERO, Vec3::new(0.31, -0.22, 0.17), Vec3::new(-0.4, 0.5, -0.1)];
    let misses = |directions: &mut dyn Iterator<Item = Vec3>| {
        let (mut missed, mut rays) = (0, 0);
        for d in directions {
            for o in origins {
                rays += 1;
                missed += scene.intersect(&Ray::new(o, d - o), coherence).is_none() as usize;
            }
        }
        (missed, rays)
    };
    let edges = misses(&mut tris.iter().flat_map(|&[a, b, c]| {
        let p = &p;
        [(a, b), (b, c), (c, a)]
            .into_iter()
            .flat_map(move |(i, j)| (1..8).map(move |k| p[i as usize].lerp(p[j as usize], k as f32 / 8.0)))
    }));
    // Points of the sphere of radius 1.3 from a fixed hash (directions from the origins).
    let random = misses(&mut (0..300_000u32).map(|i| {
        let h = |k: u32| {
            (i.wrapping_mul(0x9E37_79B9) ^ k).wrapping_mul(0x85EB_CA6B).rotate_left(13).wrapping_mul(0xC2B2_AE35)
        };
        let (u, v) = ((h(1) >> 8) as f32 / 16_777_216.0, (h(2) >> 8) as f32 / 16_777_216.0);
        let (z, phi) = (1.0 - 2.0 * u, std::f32::consts::TAU * v);
        let r = (1.0 - z * z).max(0.0).sqrt();
        1.3 * Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }));
    [edges, random]
}

#[test]
fn watertight_rays_never_slip_between_two_triangles_and_fast_ones_rarely() {
    // Watertight: every ray on a watertight device, coherent (camera) rays on any device.
    for (watertight, coherence) in
        [(true, Coherence::Incoherent), (true, Coherence::Coherent), (false, Coherence::Coherent)]
    {
        let [(missed, rays), (missed_random, random)] = rays_slipping_through(watertight, coherence);
        let arm = format!("watertight {watertight}, {coherence:?}");
        assert!(rays > 100_000, "{arm}: {rays} rays");
        assert_eq!(missed, 0, "{arm}: {missed} of {rays} rays aimed at shared edges slipped through");
        assert_eq!(missed_random, 0, "{arm}: {missed_random} of {random} rays slipped through");
    }
    // Incoherent rays on a default device take the fast twin: rays aimed exactly at an edge do
    // slip through there (so the edge rays test what robust mode is for), random rays rarely.
    let [(missed, rays), (missed_random, random)] = rays_slipping_through(false, Coherence::Incoherent);
    eprintln!(
        "fast twin: {missed} of {rays} rays aimed at edges, {missed_random} of {random} random rays slipped through"
    );
    assert!(missed > 0, "no ray aimed at an edge slipped through the fast twin");
    assert!(missed_random * 100_000 <= random, "{missed_random} of {random} random rays slipped through");
}
