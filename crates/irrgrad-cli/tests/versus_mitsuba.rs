//! irrgrad's renders against Mitsuba 3's, for the formats Mitsuba cannot read and for the cache:
//! the glTF test scene (`scenes/gltf/twin.gltf`, the scene with materials Mitsuba can express)
//! and its Mitsuba XML twin (`twin.xml`, both written by `scenes/gltf/make_twin.py`) with the
//! path tracer and with the irradiance cache, and the shared Cornell boxes with the cache.
//!
//! Mitsuba cannot read glTF, so its image is of the twin; irrgrad renders the glTF file itself,
//! and its own load of the twin (which checks the Mitsuba loader on the same image). The cache
//! carries one diffuse bounce (`--bounces 1`), so its references are Mitsuba's `max_depth` 3
//! (camera vertex, one bounce, the light). Mitsuba 3.9.1 (`pip install mitsuba`), variant
//! `scalar_rgb`, independent sampler, box filters except `cbox.xml`'s Gaussian; the golden images
//! were written by, from `scenes/gltf/`:
//!
//! ```sh
//! python3 -c "import mitsuba as mi; mi.set_variant('scalar_rgb'); \
//!   s = mi.load_file('twin.xml', width=96, height=72, spp=16384); \
//!   mi.util.write_bitmap('../../tests/golden/mitsuba-twin-96x72.exr', mi.render(s, spp=16384))"
//! python3 -c "import mitsuba as mi; mi.set_variant('scalar_rgb'); \
//!   s = mi.load_file('twin.xml', width=96, height=72, spp=16384, max_depth=3); \
//!   mi.util.write_bitmap('../../tests/golden/mitsuba-twin-d3-96x72.exr', mi.render(s, spp=16384))"
//! ```
//!
//! and from `../shared/scenes/cornell-box-mitsuba/`, for `cbox-rgb` and `cbox`:
//!
//! ```sh
//! python3 -c "import mitsuba as mi; mi.set_variant('scalar_rgb'); \
//!   s = mi.load_file('cbox-rgb.xml', res=64, spp=4096, max_depth=3); \
//!   mi.util.write_bitmap('tests/golden/mitsuba-cbox-rgb-d3-64.exr', mi.render(s, spp=4096))"
//! ```
//!
//! The measured values and the bounds are in each test; the full table is in
//! `docs/results/2026-12-23-formats.md`.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;

use common::images::{compare, Comparison};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

fn gltf_dir() -> PathBuf {
    common::repo_path("scenes/gltf")
}

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(name)
}

/// Renders `scene` with `args` into `out` and checks it against `reference`: mean luminance
/// within 2 %, MARE below `max_mare`, and not mirrored. `label` names the arm in messages.
fn matches(label: &str, scene: &Path, args: &[&str], reference: &Path, out: &Path, max_mare: f64) -> Comparison {
    let exr = out.join(format!("{}.exr", label.replace([' ', '/'], "_")));
    let output = Command::new(env!("CARGO_BIN_EXE_irrgrad"))
        .arg("render")
        .arg(scene)
        .args(args)
        .args(["--quiet", "-o"])
        .arg(&exr)
        .output()
        .unwrap();
    assert!(output.status.success(), "{label}: {}", String::from_utf8_lossy(&output.stderr));
    let c = compare(&exr, reference);
    let _ = writeln!(
        std::io::stderr(),
        "{label}: mean luminance ratio {:.4}, MARE {:.4} (mirrored {:.3})",
        c.ratio,
        c.mare,
        c.mirrored
    );
    assert!((c.ratio - 1.0).abs() < 0.02, "{label}: mean luminance ratio {}", c.ratio);
    assert!(c.mare < max_mare, "{label}: MARE {} >= {max_mare}", c.mare);
    assert!(c.mirrored > 5.0 * c.mare, "{label}: the image may be mirrored (MARE {}, mirrored {})", c.mare, c.mirrored);
    c
}

/// The glTF file and irrgrad's load of its Mitsuba twin, path-traced (6 bounces: the twin's
/// `max_depth` 8), against Mitsuba's render of the twin. Measured at 96 × 72, 256 spp: ratios
/// 0.9999 and 1.0000, MARE 0.011 for both (they load to the same description).
#[test]
fn gltf_scene_renders_as_mitsuba_renders_its_twin() {
    let dir = gltf_dir();
    let out = tempfile::tempdir().unwrap();
    let reference = golden("mitsuba-twin-96x72.exr");
    let size = ["--resolution", "96x72", "--spp", "256"];
    let gltf = [&size[..], &["--integrator", "path", "--max-bounces", "6"]].concat();
    let a = matches("twin.gltf path", &dir.join("twin.gltf"), &gltf, &reference, out.path(), 0.03);
    let b = matches("twin.xml path", &dir.join("twin.xml"), &size, &reference, out.path(), 0.03);
    assert!((a.ratio - b.ratio).abs() < 0.005, "the glTF file and its twin: {} and {}", a.ratio, b.ratio);
}

/// The cache (one bounce, the default) on the glTF file against Mitsuba's `max_depth` 3.
/// Measured at 96 × 72, 16 spp: ratio 1.0011, MARE 0.024.
#[test]
fn gltf_scene_with_the_cache_matches_mitsuba_at_one_bounce() {
    let out = tempfile::tempdir().unwrap();
    let args = ["--resolution", "96x72", "--spp", "16", "--integrator", "irradiancecache"];
    let reference = golden("mitsuba-twin-d3-96x72.exr");
    matches("twin.gltf cache", &gltf_dir().join("twin.gltf"), &args, &reference, out.path(), 0.05);
}

/// The shared Cornell boxes with the cache against Mitsuba's `max_depth` 3. Measured at 64²,
/// 16 spp: ratios 1.0012 (`cbox-rgb.xml`) and 0.9991 (`cbox.xml`), MARE 0.055 and 0.077
/// (`cbox.xml` with its Gaussian filter; 0.129 when that was rendered as a box, which the bound
/// refuses).
#[test]
fn cornell_boxes_with_the_cache_match_mitsuba_at_one_bounce() {
    let Some(shared) = common::shared_scenes() else { return };
    let dir = shared.join("cornell-box-mitsuba");
    let out = tempfile::tempdir().unwrap();
    let args = ["-D", "res=64", "--spp", "16", "--integrator", "irradiancecache"];
    for (file, reference, max_mare) in
        [("cbox-rgb.xml", "mitsuba-cbox-rgb-d3-64.exr", 0.08), ("cbox.xml", "mitsuba-cbox-d3-64.exr", 0.11)]
    {
        let label = format!("{file} cache");
        matches(&label, &dir.join(file), &args, &golden(reference), out.path(), max_mare);
    }
}

/// The two files describe one scene: the same materials, lights, camera and triangles.
#[test]
fn twin_xml_loads_as_the_gltf_file() {
    use irrgrad::bsdf::Bsdf;
    let dir = gltf_dir();
    let a = irrgrad::scene::load(&dir.join("twin.gltf")).unwrap();
    let b = irrgrad::scene::load(&dir.join("twin.xml")).unwrap();
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    assert_eq!(b.warnings.len(), 1, "only the spot's falloff shape: {:?}", b.warnings);
    assert_eq!(a.triangle_count(), b.triangle_count());
    assert_eq!(
        (a.shapes.len(), a.objects.len(), a.instances.len()),
        (b.shapes.len(), b.objects.len(), b.instances.len())
    );
    let close = |x: glam::Vec3, y: glam::Vec3| (x - y).abs().max_element() <= 1e-5 * y.abs().max_element().max(1.0);
    // Each shape's material, in the order both files list the shapes.
    for (sa, sb) in a.shapes.iter().zip(&b.shapes) {
        let (ma, mb) = (&a.materials[sa.material], &b.materials[sb.material]);
        match (ma.bsdf, mb.bsdf) {
            // κ = 2√r/√(1 − r) at r = 0.9999 in f32 (irrgrad) and in f64 (the generator).
            (Bsdf::Conductor { eta, k, alpha }, Bsdf::Conductor { eta: e2, k: k2, alpha: a2 }) => {
                let k_close = ((k - k2) / k2).abs().max_element() < 2e-4;
                assert!(close(eta, e2) && k_close && alpha == a2, "{:?} vs {:?}", ma.bsdf, mb.bsdf)
            }
            (x, y) => assert_eq!(x, y),
        }
        if let (Some(x), Some(y)) = (ma.reflectance.constant(), mb.reflectance.constant()) {
            assert!(close(x, y), "{x} vs {y}");
        }
        assert_eq!(sa.emission.is_some(), sb.emission.is_some());
        if let (Some(x), Some(y)) = (sa.emission, sb.emission) {
            assert!(close(x.radiance, y.radiance) && x.two_sided == y.two_sided);
        }
    }
    let kinds: Vec<&str> = a.shapes.iter().map(|s| a.materials[s.material].kind.as_str()).collect();
    assert_eq!(kinds, ["gltf-diffuse", "gltf-metal", "gltf-dielectric", "gltf-diffuse"], "floor, gold, red, lamp");
    assert_eq!(a.lights.len(), b.lights.len());
    for (x, y) in a.lights.iter().zip(&b.lights) {
        use irrgrad::scene::LightDesc::*;
        match (x, y) {
            (Point { position, intensity }, Point { position: p2, intensity: i2 }) => {
                assert!(close(*position, *p2) && close(*intensity, *i2))
            }
            (
                Spot { position, direction, intensity, cos_total, .. },
                Spot { position: p2, direction: d2, intensity: i2, cos_total: c2, .. },
            ) => {
                assert!(close(*position, *p2) && close(*direction, *d2) && close(*intensity, *i2));
                assert!((cos_total - c2).abs() < 1e-6);
            }
            (Distant { direction, irradiance }, Distant { direction: d2, irradiance: i2 }) => {
                assert!(close(*direction, *d2) && close(*irradiance, *i2))
            }
            other => panic!("lights differ: {other:?}"),
        }
    }
    let (ca, cb) = (&a.camera, &b.camera);
    for v in [glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y, glam::Vec3::Z] {
        assert!(close(ca.world_from_camera.transform_point3(v), cb.world_from_camera.transform_point3(v)), "{v}");
    }
    assert_eq!((ca.fov_axis, ca.near_clip, ca.far_clip), (cb.fov_axis, cb.near_clip, cb.far_clip));
    assert!((ca.fov_degrees - cb.fov_degrees).abs() < 1e-4);
    assert_eq!((a.film.width, a.film.height), (b.film.width, b.film.height));
}
