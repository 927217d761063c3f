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
