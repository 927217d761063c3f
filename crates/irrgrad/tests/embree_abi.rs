//! Checks that the Embree the crate runs against is the one its bindings were generated from, on
//! Embree 3 and Embree 4 alike, and exercises the version-specific calls (`intersect`, `occluded`).
//!
//! The struct-size check compiles a tiny C program against the installed header (same choice as
//! `build.rs`: `$EMBREE_DIR/include` or `/usr/include`, `embree4/` before `embree3/`) and compares
//! its `sizeof(RTCRayHit)` with the size Rust sees. Embree 4.3's `RTC_GEOMETRY_INSTANCE_ARRAY`
//! grows `RTCHit`, so a binding made from another header writes past the end of the Rust struct.
use glam::{Affine3A, Vec3, Vec4};
use irrgrad::embree::{header_version, ray_hit_size, BuildQuality, Coherence, Device, Ray, Scene, SceneBuilder};
use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// The header build.rs picked: (include dir, "embree4" or "embree3").
fn installed_header() -> (PathBuf, &'static str) {
    let include = match std::env::var_os("EMBREE_DIR") {
        Some(dir) => PathBuf::from(dir).join("include"),
        None => PathBuf::from("/usr/include"),
    };
    for v in ["embree4", "embree3"] {
        if include.join(v).join("rtcore.h").exists() {
            return (include, v);
        }
    }
    panic!("no embree4/rtcore.h or embree3/rtcore.h in {}", include.display());
}

/// What the C compiler sees in the installed header, as `key value` lines.
fn c_probe() -> Vec<(String, u64)> {
    static CALLS: AtomicUsize = AtomicUsize::new(0);
    let (include, dir) = installed_header();
    let n = CALLS.fetch_add(1, Ordering::Relaxed);
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("embree_abi_probe_{}_{n}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let src = tmp.join("probe.c");
    let exe = tmp.join("probe");
    std::fs::write(
        &src,
        format!(
            r#"#include <stdio.h>
#include <{dir}/rtcore.h>
int main(void) {{
    printf("major %u\n", (unsigned)RTC_VERSION_MAJOR);
    printf("minor %u\n", (unsigned)RTC_VERSION_MINOR);
    printf("RTCRay %zu\n", sizeof(struct RTCRay));
    printf("RTCHit %zu\n", sizeof(struct RTCHit));
    printf("RTCRayHit %zu\n", sizeof(struct RTCRayHit));
    return 0;
}}
"#
        ),
    )
    .unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .arg(format!("-I{}", include.display()))
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}` (install gcc or set CC): {e}"));
    assert!(out.status.success(), "compiling the probe failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let run = Command::new(&exe).output().expect("run probe");
    assert!(run.status.success(), "probe failed");
    let _ = std::fs::remove_dir_all(&tmp);
    String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let (k, v) = l.split_once(' ').unwrap();
            (k.to_string(), v.parse().unwrap())
        })
        .collect()
}

fn probe_value(probe: &[(String, u64)], key: &str) -> u64 {
    probe.iter().find(|(k, _)| k == key).unwrap_or_else(|| panic!("probe printed no {key}")).1
}

/// (major, minor) of `header_version()`'s "major.minor.patch".
fn header_major_minor() -> (i64, i64) {
    let v = header_version();
    let mut parts = v.split('.').map(|p| p.parse::<i64>().unwrap_or_else(|_| panic!("bad header version {v}")));
    (parts.next().unwrap(), parts.next().unwrap())
}

#[test]
fn runtime_version_matches_header() {
    let device = Device::new("").expect("Device::new(\"\")");
    let runtime = device.version();
    let (major, minor) = header_major_minor();
    eprintln!("Embree runtime {} (header {})", device.version_string(), header_version());
    assert_eq!(runtime / 10000, major, "runtime major (version {runtime}) vs header {}", header_version());
    assert_eq!((runtime / 100) % 100, minor, "runtime minor (version {runtime}) vs header {}", header_version());
}

#[test]
fn bindings_come_from_the_installed_header() {
    let probe = c_probe();
    let (major, minor) = header_major_minor();
    let (_, dir) = installed_header();
    assert_eq!(probe_value(&probe, "major") as i64, major, "bindings' header vs <{dir}/rtcore.h>");
    assert_eq!(probe_value(&probe, "minor") as i64, minor, "bindings' header vs <{dir}/rtcore.h>");
    assert_eq!(dir, format!("embree{major}"), "header directory vs RTC_VERSION_MAJOR");
}

#[test]
fn ray_hit_size_matches_c_header() {
    let probe = c_probe();
    let c = probe_value(&probe, "RTCRayHit") as usize;
    eprintln!(
        "Embree {}: sizeof(RTCRay) {} + sizeof(RTCHit) {}: sizeof(RTCRayHit) C {c}, Rust {}",
        header_version(),
        probe_value(&probe, "RTCRay"),
        probe_value(&probe, "RTCHit"),
        ray_hit_size()
    );
    assert_eq!(ray_hit_size(), c, "RTCRayHit: Rust bindings vs C header (Embree {})", header_version());
}

/// A 2x2 quad in the plane z = `z`, facing -z (towards the origin), as two triangles:
/// triangle 0 covers x + y < 0, triangle 1 covers x + y > 0.
fn quad(z: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let p = vec![Vec3::new(-1.0, -1.0, z), Vec3::new(1.0, -1.0, z), Vec3::new(1.0, 1.0, z), Vec3::new(-1.0, 1.0, z)];
    // Clockwise seen from the origin (below), so the right-hand normal (v1-v0)x(v2-v0) is -z.
    (p, vec![[0, 3, 1], [1, 3, 2]])
}

fn test_scene(device: &Device) -> Scene {
    let mut b = SceneBuilder::new(device, BuildQuality::High).unwrap();
    let (p, i) = quad(2.0);
    assert_eq!(b.add_triangles(&p, &i).unwrap(), 0);
    assert_eq!(b.add_spheres(&[Vec4::new(5.0, 0.0, 4.0, 1.0)]).unwrap(), 1);
    b.commit().unwrap()
}

#[test]
fn intersect_and_occluded() {
    let device = Device::new("threads=1").unwrap();
    let scene = test_scene(&device);
    for c in [Coherence::Incoherent, Coherence::Coherent] {
        // Triangle 1 (x + y > 0), straight on, at t = 2.
        let hit = scene.intersect(&Ray::new(Vec3::new(0.25, 0.5, 0.0), Vec3::Z), c).expect("quad hit");
        assert!((hit.t - 2.0).abs() < 1e-5, "t = {}", hit.t);
        assert_eq!((hit.geom, hit.prim, hit.instance), (0, 1, None));
        let n = hit.ng.normalize();
        assert!((n - Vec3::NEG_Z).length() < 1e-5, "Ng = {} (expected along -z)", hit.ng);
        assert!((0.0..=1.0).contains(&hit.u) && (0.0..=1.0).contains(&hit.v) && hit.u + hit.v <= 1.0);
        // Triangle 0, with a non-normalised direction: t is in units of the direction.
        let hit = scene.intersect(&Ray::new(Vec3::new(-0.5, -0.25, 0.0), Vec3::new(0.0, 0.0, 4.0)), c).unwrap();
        assert!((hit.t - 0.5).abs() < 1e-5, "t = {}", hit.t);
        assert_eq!((hit.geom, hit.prim), (0, 0));
        // The sphere (geometry 1) at t = 3; its Ng points back along the ray.
        let hit = scene.intersect(&Ray::new(Vec3::new(5.0, 0.0, 0.0), Vec3::Z), c).expect("sphere hit");
        assert!((hit.t - 3.0).abs() < 1e-4, "t = {}", hit.t);
        assert_eq!((hit.geom, hit.prim), (1, 0));
        assert!(hit.ng.normalize().dot(Vec3::NEG_Z) > 0.999, "sphere Ng = {}", hit.ng);
        // Misses: beside the quad, pointing away, and a segment that stops short.
        assert_eq!(scene.intersect(&Ray::new(Vec3::new(1.5, 0.0, 0.0), Vec3::Z), c), None);
        assert_eq!(scene.intersect(&Ray::new(Vec3::ZERO, Vec3::NEG_Z), c), None);
        assert_eq!(scene.intersect(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 1.9), c), None);
        // From behind the quad (hits its back face; no culling).
        let hit = scene.intersect(&Ray::new(Vec3::new(0.0, 0.1, 5.0), Vec3::NEG_Z), c).unwrap();
        assert!((hit.t - 3.0).abs() < 1e-5 && hit.geom == 0, "{hit:?}");

        assert!(scene.occluded(&Ray::new(Vec3::new(0.25, 0.5, 0.0), Vec3::Z), c));
        assert!(scene.occluded(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 2.1), c));
        assert!(!scene.occluded(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 1.9), c));
        assert!(!scene.occluded(&Ray::segment(Vec3::ZERO, Vec3::Z, 2.1, 100.0), c));
        assert!(!scene.occluded(&Ray::new(Vec3::ZERO, Vec3::NEG_Z), c));
        assert!(!scene.occluded(&Ray::new(Vec3::new(1.5, 0.0, 0.0), Vec3::Z), c));
        assert!(scene.occluded(&Ray::new(Vec3::new(5.0, 0.0, 0.0), Vec3::Z), c));
    }
}

#[test]
fn instance_hit_reports_instance_id() {
    let device = Device::new("threads=1").unwrap();
    let child = {
        let mut b = SceneBuilder::new(&device, BuildQuality::Medium).unwrap();
        let (p, i) = quad(0.0);
        b.add_triangles(&p, &i).unwrap();
        Arc::new(b.commit().unwrap())
    };
    let mut top = SceneBuilder::new(&device, BuildQuality::Medium).unwrap();
    let (p, i) = quad(-3.0);
    assert_eq!(top.add_triangles(&p, &i).unwrap(), 0);
    let inst = top.add_instance(&child, Affine3A::from_translation(Vec3::new(10.0, 0.0, 7.0))).unwrap();
    let scene = top.commit().unwrap();

    let hit = scene.intersect(&Ray::new(Vec3::new(10.25, 0.5, 0.0), Vec3::Z), Coherence::Incoherent).unwrap();
    assert!((hit.t - 7.0).abs() < 1e-5, "t = {}", hit.t);
    assert_eq!((hit.geom, hit.prim, hit.instance), (0, 1, Some(inst)));
    assert!(scene.occluded(&Ray::segment(Vec3::new(10.0, 0.0, 0.0), Vec3::Z, 0.0, 8.0), Coherence::Incoherent));
    assert!(!scene.occluded(&Ray::segment(Vec3::new(10.0, 0.0, 0.0), Vec3::Z, 0.0, 6.0), Coherence::Incoherent));

    let hit = scene.intersect(&Ray::new(Vec3::new(0.0, 0.1, 0.0), Vec3::NEG_Z), Coherence::Coherent).unwrap();
    assert!((hit.t - 3.0).abs() < 1e-5, "t = {}", hit.t);
    assert_eq!((hit.geom, hit.instance), (0, None));
}
