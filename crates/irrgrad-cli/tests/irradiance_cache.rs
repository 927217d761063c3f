//! Integration tests of the irradiance cache on real Embree: constant environment, exact lookup
//! at a record, interpolation terms, the write-up scene against the path tracer, cache files,
//! determinism, and the settings merge.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use common::{indirect_of, load_writeup, parallelogram};
use glam::{Vec2, Vec3};
use irrgrad::cache::gradients::{irradiance, rotational_gradient, translational_gradient};
use irrgrad::cache::record::{make_record, Footprint};
use irrgrad::cache::{
    file, Cache, CacheError, CacheSettings, ErrorControl, Gradients, Hemisphere, LookupParams, LookupScratch, Record,
};
use irrgrad::embree::Device;
use irrgrad::film::{Aov, Film};
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::irradiance_cache::{
    binding_settings, gather_at, world_fingerprint, CacheRender, CacheStats, IrradianceCacheIntegrator,
};
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::scene::{
    CameraDesc, Geometry, IntegratorDesc, LightDesc, Material, Param, ParamList, ParamValue, SceneDescription, Shape,
};
use irrgrad::world::{SurfaceHit, World};
use irrgrad_math::metrics::compare as image_error;
use std::f32::consts::PI;

fn device() -> Device {
    Device::new("").expect("embree device")
}

/// A 20×20 receiver quad at y = 0 facing +y under a constant environment; camera looking down.
fn environment_scene(radiance: Vec3) -> SceneDescription {
    let mesh = parallelogram(Vec3::new(-10.0, 0.0, -10.0), Vec3::new(0.0, 0.0, 20.0), Vec3::new(20.0, 0.0, 0.0));
    let eye = Vec3::new(0.0, 3.0, 0.0);
    let world_from_camera = irrgrad_math::transform::look_at(eye, Vec3::ZERO, Vec3::Z).inverse();
    SceneDescription {
        camera: CameraDesc { world_from_camera, fov_degrees: 60.0, ..Default::default() },
        materials: vec![Material::matte(Vec3::splat(0.5))],
        shapes: vec![Shape { geometry: Geometry::Triangles(mesh), material: 0, emission: None, alpha: None }],
        lights: vec![LightDesc::Infinite { radiance }],
        ..Default::default()
    }
}

fn ic_options(threads: usize) -> RenderOptions {
    RenderOptions { spp: 1, threads, ..Default::default() }
}

/// The cache with default settings and no files.
fn ic() -> IrradianceCacheIntegrator {
    IrradianceCacheIntegrator::new(CacheSettings::default())
}

/// The cache's figures of a cache render.
fn stats(out: &CacheRender) -> &CacheStats {
    &out.stats
}

#[test]
fn constant_environment_gives_pi_l_and_no_gradients() {
    let l = Vec3::new(1.0, 0.5, 0.25);
    let world = World::build(&device(), &environment_scene(l), 32, 32).unwrap();
    let hit = SurfaceHit {
        position: Vec3::ZERO,
        geometric_normal: Vec3::Y,
        normal: Vec3::Y,
        reflectance: Vec3::splat(0.5),
        wo: Vec3::Y,
        bsdf: Default::default(),
        emitted: Vec3::ZERO,
        light: None,
        distance: 3.0,
        surface_id: 0,
    };
    let s = gather_at(&world, &hit, Hemisphere::Stratified, 512, 1, 42);
    let e = irradiance(&s);
    assert!((e - PI * l).abs().max_element() < 1e-5, "E = {e}, πL = {}", PI * l);
    let gt = translational_gradient(&s);
    assert!(gt.iter().all(|g| *g == Vec3::ZERO), "translational gradient {gt:?}");
    let gr = rotational_gradient(&s);
    for c in 0..3 {
        assert!(gr[c].length() < 0.02 * e[c], "rotational gradient {} vs E {}", gr[c].length(), e[c]);
    }
    println!("constant environment: E = {e}, |grad_r| / E = {:.4}", gr[0].length() / e[0]);

    // Every ray misses: R = ∞ must come out finite — the scene diagonal, or the world maximum.
    let settings = CacheSettings::default();
    let diag = (world.bounds.1 - world.bounds.0).length();
    let r = make_record(&s, hit.position, hit.normal, &settings, None, diag);
    assert!(r.raw_radius.is_infinite() && r.radius == diag, "R = {} raw {}", r.radius, r.raw_radius);
    let r =
        make_record(&s, hit.position, hit.normal, &CacheSettings { max_radius: 5.0, ..Default::default() }, None, diag);
    assert_eq!(r.radius, 5.0);
    // With a pixel footprint the screen maximum applies: a·R ≤ 15 px.
    let r = make_record(&s, hit.position, hit.normal, &settings, Some(Footprint(0.01)), diag);
    assert!((r.radius - 15.0 * 0.01 / 0.1).abs() < 1e-4, "R = {}", r.radius);

    // The whole integrator: every pixel sees the receiver, so the image is ρ/π·πL = ρL.
    let out = ic().render_with_stats(&world, &ic_options(2)).unwrap();
    for p in &out.film.pixels {
        assert!((*p - 0.5 * l).abs().max_element() < 1e-4, "pixel {p}");
    }
}

fn record(p: Vec3, n: Vec3, e: f32, radius: f32) -> Record {
    Record {
        id: 0,
        position: p,
        normal: n,
        irradiance: Vec3::splat(e),
        rotational_gradient: [Vec3::ZERO; 3],
        translational_gradient: [Vec3::ZERO; 3],
        radius,
        raw_radius: radius,
        min_radius: 0.0,
        max_radius: f32::INFINITY,
        axis: Vec3::ZERO,
        minor_radius: 0.0,
    }
}

fn params(a: f32, g: Gradients) -> LookupParams {
    LookupParams {
        max_error: a,
        rotation: g.rotation(),
        translation: g.translation(),
        gradient_cap: true,
        spacing_bound: 0,
        interpolate: true,
    }
}

#[test]
fn lookup_exactly_at_a_record_returns_its_irradiance() {
    let bounds = (Vec3::splat(-2.0), Vec3::splat(2.0));
    let mut cache = Cache::new(bounds, 0.3, false);
    let mut scratch = LookupScratch::default();
    let recs = [
        record(Vec3::ZERO, Vec3::Y, 1.0, 1.0),
        record(Vec3::new(0.1, 0.0, 0.0), Vec3::Y, 2.0, 1.0),
        record(Vec3::new(0.0, 0.0, 0.12), Vec3::Y, 3.0, 0.8),
    ];
    for mut r in recs {
        r.translational_gradient = [Vec3::new(0.5, 0.0, 0.2); 3];
        r.rotational_gradient = [Vec3::new(0.1, 0.0, -0.3); 3];
        cache.insert(r);
    }
    let p = params(0.3, Gradients::Both);
    for r in cache.records() {
        let got = cache.interpolate(r.position, r.normal, &p, &mut scratch).unwrap();
        assert_eq!(got.irradiance, r.irradiance);
        assert_eq!(got.records, 3);
    }
    // Half-way between the first two: a blend, strictly inside.
    let mid =
        cache.interpolate(Vec3::new(0.05, 0.0, 0.0), Vec3::Y, &params(0.3, Gradients::None), &mut scratch).unwrap();
    assert!(mid.irradiance.x > 1.0 && mid.irradiance.x < 3.0);
}

#[test]
fn interpolation_uses_each_gradient_term_with_its_sign() {
    let bounds = (Vec3::splat(-2.0), Vec3::splat(2.0));
    let mut cache = Cache::new(bounds, 0.5, false);
    let mut r = record(Vec3::ZERO, Vec3::Y, 1.0, 1.0);
    r.translational_gradient = [Vec3::new(1.0, 0.0, 0.0), Vec3::new(-1.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0)];
    r.rotational_gradient = [Vec3::new(0.0, 0.0, 1.0); 3];
    cache.insert(r);
    let mut scratch = LookupScratch::default();
    // Translation: E + (P − P_i)·∇_t per channel; one record, so the weights cancel.
    let p = Vec3::new(0.1, 0.0, 0.05);
    let t = cache.interpolate(p, Vec3::Y, &params(0.5, Gradients::Translation), &mut scratch).unwrap();
    assert!((t.irradiance - Vec3::new(1.1, 0.9, 1.1)).abs().max_element() < 1e-6, "{}", t.irradiance);
    let none = cache.interpolate(p, Vec3::Y, &params(0.5, Gradients::None), &mut scratch).unwrap();
    assert_eq!(none.irradiance, Vec3::ONE);
    // Rotation: tilt n about +z by ε: n_i × n = ε z, so E + ε·(∇_r · z).
    let eps = 0.05f32;
    let n = glam::Quat::from_rotation_z(eps) * Vec3::Y;
    let rot = cache.interpolate(Vec3::ZERO, n, &params(0.5, Gradients::Rotation), &mut scratch).unwrap();
    assert!((rot.irradiance.x - (1.0 + eps.sin())).abs() < 1e-5, "{}", rot.irradiance);
    // Negative extrapolation is clamped per channel.
    let far = Vec3::new(-0.45, 0.0, -0.0);
    let c = cache.interpolate(far, Vec3::Y, &params(0.5, Gradients::Translation), &mut scratch).unwrap();
    assert!(c.irradiance.min_element() >= 0.0);
    // A record in front of the query point (above its tangent plane) is rejected.
    let below = cache.interpolate(Vec3::new(0.0, -0.2, 0.0), Vec3::Y, &params(0.5, Gradients::None), &mut scratch);
    assert!(below.is_none());
    // Outside the validity radius a·R: no record.
    assert!(cache
        .interpolate(Vec3::new(0.6, 0.0, 0.0), Vec3::Y, &params(0.5, Gradients::None), &mut scratch)
        .is_none());
}

/// Pixels whose centre ray hits the write-up sphere first (analytic; the sphere is unoccluded).
fn sphere_mask(world: &World) -> Vec<bool> {
    let (w, h) = (world.camera.width(), world.camera.height());
    let (c, r) = (Vec3::new(0.0, 0.4, 0.0), 0.4f32);
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = world.camera.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let oc = ray.origin - c;
            let b = oc.dot(ray.direction);
            b * b - (oc.length_squared() - r * r) > 0.0
        })
        .collect()
}

fn indirect_path(world: &World, spp: u32) -> Vec<Vec3> {
    let opts = RenderOptions { spp, threads: 0, ..Default::default() };
    let path = PathIntegrator { max_bounces: 1 }.render(world, &opts).unwrap();
    let direct = DirectIntegrator.render(world, &opts).unwrap();
    path.film.pixels.iter().zip(&direct.film.pixels).map(|(p, d)| *p - *d).collect()
}

/// Converged indirect light at the same camera samples as a `spp` render: at each sample's hit,
/// ρ/π·E with E from `rays` stratified directions traced by the path tracer's transport
/// (`incident_radiance`), jittered independently of the cache's gathers. No interpolation.
fn indirect_reference(world: &World, spp: u32, rays: u32) -> Vec<Vec3> {
    let bounds = irrgrad::tile::PixelBounds::full(world.camera.width(), world.camera.height());
    let job = irrgrad::exec::PixelJob {
        sampler: Default::default(),
        joint: false,
        spp,
        threads: 0,
        layers: 1,
        progress: false,
        bounds,
    };
    let adaptive = Default::default();
    let out = irrgrad::integrator::adaptive::render_pixels(
        world,
        job,
        adaptive,
        |tracer, _pixel, raster, _stream, values| {
            let Some(hit) = tracer.intersect(&world.camera.ray(raster), irrgrad::embree::Coherence::Coherent) else {
                return; // values[0] stays zero
            };
            let key = irrgrad_math::sampler::hash3(0xbeef, raster.x.to_bits() as u64, raster.y.to_bits() as u64);
            let s = gather_at(world, &hit, Hemisphere::Stratified, rays, 1, key);
            values[0] = hit.reflectance / PI * irradiance(&s);
        },
    )
    .unwrap();
    out.layers.into_iter().next().unwrap()
}

fn mean(v: &[Vec3]) -> f64 {
    v.iter().map(|c| (c.x + c.y + c.z) as f64).sum::<f64>() / v.len() as f64
}

#[test]
fn writeup_scene_gradients_reduce_error_against_the_path_tracer() {
    let size = 96;
    let world = World::build(&device(), &load_writeup(), size, size).unwrap();
    // Same camera samples (1 spp): the reference is the path tracer's transport, converged by
    // 1024 stratified directions per sample; the cache's indirect light is image − direct layer.
    let reference = indirect_reference(&world, 1, 1024);
    // The reference agrees with the path tracer itself (max_bounces 1) on the image mean.
    let path = indirect_path(&world, 64);
    let (mr, mp) = (mean(&reference), mean(&path));
    println!("mean indirect: reference {mr:.5}, path tracer {mp:.5}");
    assert!((mr - mp).abs() < 0.02 * mr, "reference {mr} vs path tracer {mp}");
    let sphere = sphere_mask(&world);
    let rest: Vec<bool> = sphere.iter().map(|s| !s).collect();
    let mut rows = Vec::new();
    for g in [Gradients::None, Gradients::Rotation, Gradients::Translation, Gradients::Both] {
        let cache = IrradianceCacheIntegrator::new(CacheSettings { gradients: g, ..Default::default() });
        let out = cache.render_with_stats(&world, &RenderOptions { aov: true, ..ic_options(0) }).unwrap();
        let ind = indirect_of(&out);
        let all = image_error(&ind, &reference, None);
        let sph = image_error(&ind, &reference, Some(&sphere));
        let oth = image_error(&ind, &reference, Some(&rest));
        println!(
            "gradients {g:?}: records {} | indirect rmse all {:.5} sphere {:.5} elsewhere {:.5} | MARE all {:.4} sphere {:.4} elsewhere {:.4}",
            stats(&out).records, all.rmse, sph.rmse, oth.rmse, all.mean_abs_rel, sph.mean_abs_rel, oth.mean_abs_rel
        );
        rows.push((g, all, sph, oth));
    }
    let none = rows[0].1;
    let both = rows[3].1;
    assert!(both.rmse < none.rmse, "both {both:?} vs none {none:?}");
    assert!(both.mean_abs_rel < none.mean_abs_rel, "both {both:?} vs none {none:?}");
}

fn small_world() -> World {
    World::build(&device(), &load_writeup(), 40, 40).unwrap()
}

/// A 2-thread, 1 spp cache render with the settings and files `f` sets; errors as text.
fn render_with(world: &World, f: impl FnOnce(&mut IrradianceCacheIntegrator)) -> Result<CacheRender, String> {
    let mut cache = ic();
    f(&mut cache);
    cache.render_with_stats(world, &ic_options(2)).map_err(|e| e.to_string())
}

#[test]
fn cache_files_round_trip_and_reject_bad_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cache.irc");
    let desc = load_writeup();
    // The world binds files to the scene description (its fingerprint, from World::build).
    let world = World::build(&device(), &desc, 40, 40).unwrap();
    let first = render_with(&world, |c| c.files.cache_out = Some(path.clone())).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let scene = world_fingerprint(&world);
    let settings = binding_settings(&CacheSettings::default(), &world);
    let code_path = world.code_path().to_string();
    let binding = |scene, settings: &Vec<(String, String)>| file::Binding {
        scene,
        settings: settings.clone(),
        code_path: code_path.clone(),
    };
    let records = file::decode(&bytes, "cache", &binding(scene, &settings)).unwrap();
    assert_eq!(records.len(), stats(&first).records);
    assert_eq!(file::encode(&records, &binding(scene, &settings)), bytes, "re-encoding is not bit-exact");

    // Reusing it: the records load and the image renders.
    let again = render_with(&world, |c| c.files.cache_in = Some(path.clone())).unwrap();
    assert_eq!(stats(&again).records_loaded, records.len());

    // Corrupt (a flipped byte in a record), truncated, and foreign files are rejected.
    let mut corrupt = bytes.clone();
    let mid = bytes.len() / 2;
    corrupt[mid] ^= 0x10;
    assert!(matches!(file::decode(&corrupt, "c", &binding(scene, &settings)), Err(CacheError::Checksum { .. })));
    for cut in [bytes.len() - 1, bytes.len() - 128, 20, 0] {
        let r = file::decode(&bytes[..cut], "c", &binding(scene, &settings));
        assert!(
            matches!(r, Err(CacheError::Truncated { .. }) | Err(CacheError::NotACacheFile { .. })),
            "cut {cut}: {r:?}"
        );
    }
    assert!(matches!(
        file::decode(b"not a cache file at all", "c", &binding(scene, &settings)),
        Err(CacheError::NotACacheFile { .. })
    ));
    assert!(matches!(file::decode(&bytes, "c", &binding(scene ^ 1, &settings)), Err(CacheError::SceneMismatch { .. })));
    let mut other = settings.clone();
    other[0].1 = "0.2".into();
    let e = file::decode(&bytes, "c", &binding(scene, &other)).unwrap_err().to_string();
    assert!(e.contains(&format!("{} {} in the file (here 0.2)", settings[0].0, settings[0].1)), "{e}");
    let other_path = file::Binding { scene, settings: settings.clone(), code_path: "Embree 0.0.0 sse2".into() };
    assert!(matches!(file::decode(&bytes, "c", &other_path), Err(CacheError::CodePathMismatch { .. })));

    // Through the renderer: different parameters, a corrupt file, a truncated file.
    let e = render_with(&world, |c| {
        c.files.cache_in = Some(path.clone());
        c.settings.gather_rays = 256;
    })
    .unwrap_err();
    assert!(e.contains("other settings: gather-rays 1024 in the file (here 256)"), "{e}");
    // Another fill order reads the file: its records hold what they would hold in any order.
    let scanline = render_with(&world, |c| {
        c.files.cache_in = Some(path.clone());
        c.settings.order = irrgrad::cache::order::OrderKind::Scanline;
    })
    .unwrap();
    assert_eq!(stats(&scanline).records_loaded, records.len());
    let bad = dir.path().join("bad.irc");
    std::fs::write(&bad, &corrupt).unwrap();
    let e = render_with(&world, |c| c.files.cache_in = Some(bad.clone())).unwrap_err();
    assert!(e.contains("checksum"), "{e}");
    std::fs::write(&bad, &bytes[..bytes.len() - 3]).unwrap();
    let e = render_with(&world, |c| c.files.cache_in = Some(bad.clone())).unwrap_err();
    assert!(e.contains("truncated"), "{e}");
    // A different scene: the sphere's radius changed (seen by the description's fingerprint,
    // which the second world computes from its own description).
    let other = World::build(&device(), &load_writeup().tap_sphere(0.3), 40, 40).unwrap();
    assert_ne!(other.scene_fingerprint, world.scene_fingerprint, "the description's fingerprint missed the change");
    let e = render_with(&other, |c| c.files.cache_in = Some(path.clone())).unwrap_err();
    assert!(e.contains("different scene"), "{e}");
}

/// A code path other than the native one that this CPU also runs (SSE2 runs on every x86-64).
fn other_code_path() -> irrgrad::embree::Isa {
    use irrgrad::embree::Isa;
    if Isa::native() == Isa::Sse2 {
        Isa::Sse42
    } else {
        Isa::Sse2
    }
}

#[test]
fn cache_files_are_used_bit_identically_under_their_code_path_and_refused_under_another() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cache.irc");
    let desc = load_writeup();
    let other = other_code_path();
    let made_with = Device::new(&format!("isa={other}")).unwrap();
    let world = World::build(&made_with, &desc, 40, 40).unwrap();
    let first = render_with(&world, |c| c.files.cache_out = Some(path.clone())).unwrap();
    // The same code path on another device (as on another machine that pins it): the records
    // load and the image is the one the file gives where it was made, bit for bit.
    let here = render_with(&world, |c| c.files.cache_in = Some(path.clone())).unwrap();
    let same = World::build(&Device::new(&format!("isa={other}")).unwrap(), &desc, 40, 40).unwrap();
    let there = render_with(&same, |c| c.files.cache_in = Some(path.clone())).unwrap();
    assert_eq!(stats(&there).records_loaded, stats(&first).records);
    assert!(there.film == here.film, "an image from the cache file differs between devices of one code path");
    // The native code path rounds hits differently: the file is refused, naming both.
    let native = World::build(&device(), &desc, 40, 40).unwrap();
    let e = render_with(&native, |c| c.files.cache_in = Some(path.clone())).unwrap_err();
    assert!(e.contains(&format!("made with {}", world.code_path())) && e.contains("--embree-config"), "{e}");
}

trait TapSphere {
    fn tap_sphere(self, radius: f32) -> Self;
}

impl TapSphere for SceneDescription {
    /// The same scene with the sphere's radius changed.
    fn tap_sphere(mut self, radius: f32) -> Self {
        for s in &mut self.shapes {
            if let Geometry::Sphere { radius: r, .. } = &mut s.geometry {
                *r = radius;
            }
        }
        self
    }
}

#[test]
fn images_and_records_do_not_depend_on_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let world = small_world();
    let mut outs = Vec::new();
    for threads in [1, 2, 3] {
        let path = dir.path().join(format!("c{threads}.irc"));
        let mut cache = ic();
        cache.files.cache_out = Some(path.clone());
        let out = cache.render_with_stats(&world, &RenderOptions { aov: true, ..ic_options(threads) }).unwrap();
        outs.push((out.output.film, std::fs::read(&path).unwrap()));
    }
    for o in &outs[1..] {
        assert!(o.0 == outs[0].0, "images differ between thread counts");
        assert!(o.1 == outs[0].1, "records differ between thread counts");
    }
    // The AOV layers are there.
    let layer = |n: &str| outs[0].0.layers.iter().find(|(name, _)| name == n).map(|(_, l)| l.clone());
    assert!(matches!(layer("direct"), Some(Aov::Rgb(_))));
    assert!(matches!(layer("irradiance"), Some(Aov::Rgb(_))));
    match layer("records") {
        Some(Aov::Scalar(c)) => {
            // Pixels that see the box use at least one record; those outside it see nothing.
            let used = c.iter().filter(|&&v| v >= 1.0).count();
            assert!(used as f32 > 0.7 * c.len() as f32 && c.iter().all(|&v| v == 0.0 || v >= 1.0), "records layer");
        }
        other => panic!("records layer: {other:?}"),
    }
}

/// The busy fractions add up: each phase's busy thread-seconds fit in threads × its wall time,
/// the phases fit in the render, and the phases that ran were timed.
#[test]
fn utilisation_accounts_for_every_phase() {
    let world = small_world();
    for threads in [1, 2] {
        let out = IrradianceCacheIntegrator::new(CacheSettings::default())
            .render_with_stats(&world, &ic_options(threads))
            .unwrap();
        let u = stats(&out).utilisation.expect("a render's utilisation");
        assert_eq!(u.threads, threads);
        let phases = [u.camera, u.lookups, u.gathers, u.other];
        for (name, p) in ["camera", "lookups", "gathers", "other"].iter().zip(phases) {
            assert!(p.wall_seconds > 0.0 && p.busy_thread_seconds > 0.0, "{threads} threads: {name} not timed: {p:?}");
            assert!(p.busy_fraction <= 1.0 + 1e-6, "{threads} threads: {name} busier than its threads: {p:?}");
        }
        let walls: f64 = phases.iter().map(|p| p.wall_seconds).sum();
        assert!((walls - u.render.wall_seconds).abs() < 1e-6, "phases {walls} s, render {:?}", u.render);
        let busy: f64 = phases.iter().map(|p| p.busy_thread_seconds).sum();
        assert!((busy - u.render.busy_thread_seconds).abs() < 1e-6);
        assert!(u.render.busy_fraction <= 1.0 + 1e-6, "{u:?}");
        if threads == 1 {
            // One thread never waits for another: only untimed bookkeeping is missing.
            assert!(u.render.busy_fraction > 0.8, "{u:?}");
        }
    }
}

#[test]
fn show_records_writes_a_png_with_dots() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("records.png");
    let world = small_world();
    let out = render_with(&world, |c| c.files.show_records = Some(path.clone())).unwrap();
    let data = std::fs::read(&path).unwrap();
    assert_eq!(&data[1..4], b"PNG");
    assert!(stats(&out).records > 0);
    // The `--stats` keys the README documents (the typed stats, serialised as `render` writes them).
    let json = serde_json::to_value(stats(&out)).unwrap();
    for key in
        ["records", "gather_rays", "lookups", "lookup_hit_rate", "gather_seconds", "lookup_seconds", "utilisation"]
    {
        assert!(json.get(key).is_some(), "missing stat {key}");
    }
}

fn scene_params(params: Vec<(&str, &str, ParamValue)>) -> IntegratorDesc {
    IntegratorDesc {
        name: "irradiancecache".into(),
        params: ParamList(
            params.into_iter().map(|(ty, name, value)| Param { ty: ty.into(), name: name.into(), value }).collect(),
        ),
        ..Default::default()
    }
}

/// The command line's values by setting name, as `render` hands them to the integrator.
fn flags(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs.iter().map(|&(k, v)| (k.to_string(), v.to_string())).collect()
}

/// The cache as the scene directive `desc` and the command line's `pairs` set it, with the
/// warnings; errors as text.
fn from_scene(
    desc: &IntegratorDesc,
    pairs: &[(&str, &str)],
) -> Result<(IrradianceCacheIntegrator, Vec<String>), String> {
    IrradianceCacheIntegrator::from_scene(desc, &flags(pairs)).map_err(|e| e.to_string())
}

fn settings(desc: &IntegratorDesc, pairs: &[(&str, &str)]) -> Result<CacheSettings, String> {
    from_scene(desc, pairs).map(|(c, _)| c.settings)
}

#[test]
fn settings_merge_scene_parameters_and_flags() {
    let desc = scene_params(vec![
        ("float", "maxerror", ParamValue::Numbers(vec![0.2])),
        ("integer", "nsamples", ParamValue::Numbers(vec![2048.0])),
        ("float", "minpixelspacing", ParamValue::Numbers(vec![1.0])),
        ("float", "maxpixelspacing", ParamValue::Numbers(vec![30.0])),
        ("string", "gradients", ParamValue::Strings(vec!["rotation".into()])),
    ]);
    let s = settings(&desc, &[]).unwrap();
    assert_eq!((s.max_error, s.gather_rays, s.min_pixel_spacing, s.max_pixel_spacing), (0.2, 2048, 1.0, 30.0));
    assert_eq!(s.gradients, Gradients::Rotation);
    // Flags win over the scene's parameters.
    let s = settings(&desc, &[("error", "0.05"), ("gather-rays", "256"), ("neighbour-clamp", "off")]).unwrap();
    assert_eq!((s.max_error, s.gather_rays, s.neighbour_clamp), (0.05, 256, false));
    // Defaults with no parameters; other integrators' parameters are not read.
    let d = settings(&IntegratorDesc::default(), &[]).unwrap();
    assert_eq!((d.max_error, d.gather_rays, d.gradients, d.bounces), (0.1, 1024, Gradients::Both, 1));
    let mut path = desc.clone();
    path.name = "path".into();
    assert_eq!(settings(&path, &[]).unwrap().max_error, 0.1);
    // Cosine sampling turns gradients off and says so (every scene parameter is used: one warning).
    let (c, warnings) = from_scene(&desc, &[("hemisphere", "cosine")]).unwrap();
    assert_eq!(c.settings.gradients, Gradients::None);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    // Bad values are errors, not panics.
    assert!(settings(&desc, &[("error", "-1")]).is_err());
    assert!(settings(&desc, &[("gather-rays", "1")]).is_err());
    assert!(settings(&desc, &[("bounces", "0")]).is_err());
    let bad = scene_params(vec![("string", "hemisphere", ParamValue::Strings(vec!["spiral".into()]))]);
    assert!(settings(&bad, &[]).unwrap_err().contains("spiral"));
}

/// pbrt-v2's `maxindirectdepth` N is the cache's `bounces` N (its gather paths take direct light
/// at N vertices); it is read, not reported as unused, and `--bounces` still wins.
#[test]
fn pbrt_v2s_indirect_depth_is_the_caches_bounces() {
    let desc = scene_params(vec![("integer", "maxindirectdepth", ParamValue::Numbers(vec![3.0]))]);
    let (c, warnings) = from_scene(&desc, &[]).unwrap();
    assert_eq!(c.settings.bounces, 3);
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(settings(&desc, &[("bounces", "2")]).unwrap().bounces, 2);
    // pbrt-v2's 0 (no depth limit) has no meaning here: an error that names the parameter.
    let zero = scene_params(vec![("integer", "maxindirectdepth", ParamValue::Numbers(vec![0.0]))]);
    assert!(settings(&zero, &[]).unwrap_err().contains("maxindirectdepth"));
}

#[test]
fn snapshot_passes_merge_in_canonical_order_for_any_thread_count() {
    // The hierarchical order runs each level as a snapshot pass (parallel lookups and gathers,
    // records merged after the level in pixel order).
    let dir = tempfile::tempdir().unwrap();
    let world = small_world();
    let mut outs = Vec::new();
    for threads in [1, 2, 3] {
        let path = dir.path().join(format!("psr{threads}.irc"));
        let mut cache = ic();
        cache.settings.order = irrgrad::cache::order::OrderKind::Psr;
        cache.files.cache_out = Some(path.clone());
        let out = cache.render_with_stats(&world, &ic_options(threads)).unwrap();
        assert_eq!(stats(&out).order, "psr");
        outs.push((out.output.film.pixels, std::fs::read(&path).unwrap()));
    }
    for o in &outs[1..] {
        assert!(o.0 == outs[0].0, "images differ between thread counts");
        assert!(o.1 == outs[0].1, "records differ between thread counts");
    }
    // Same scene in scanline order: similar light (both interpolate the same cache physics).
    let scan = ic().render_with_stats(&world, &ic_options(2)).unwrap();
    let (a, b) = (mean(&outs[0].0), mean(&scan.film.pixels));
    assert!((a - b).abs() < 0.05 * b, "psr {a} vs scanline {b}");
}

#[test]
fn every_camera_sample_does_its_own_lookup_and_records_are_shared() {
    let world = small_world();
    let one = ic().render_with_stats(&world, &ic_options(2)).unwrap();
    let four = ic().render_with_stats(&world, &RenderOptions { spp: 4, ..ic_options(2) }).unwrap();
    let (l1, l4) = (stats(&one).lookups as f64, stats(&four).lookups as f64);
    assert!((l4 / l1 - 4.0).abs() < 0.2, "lookups {l1} at 1 spp, {l4} at 4 spp");
    assert!((stats(&four).records as f64) < 2.0 * stats(&one).records as f64, "records are not shared between samples");
}

/// Every cache flag the old clap test parsed, by setting name (`--aov` is a render option now).
const CACHE_FLAGS: [(&str, &str); 16] = [
    ("error", "0.2"),
    ("gather-rays", "1024"),
    ("hemisphere", "stratified"),
    ("gradients", "rotation"),
    ("min-pixel-spacing", "1.5"),
    ("max-pixel-spacing", "inf"),
    ("min-radius", "0.01"),
    ("max-radius", "3"),
    ("neighbour-clamp", "off"),
    ("radius", "min-distance"),
    ("bounces", "2"),
    ("order", "psr"),
    ("interpolate", "on"),
    ("frame-fallback", "off"),
    ("cache-out", "c.irc"),
    ("show-records", "r.png"),
];

#[test]
fn cache_flags_parse_into_settings() {
    let (c, warnings) = from_scene(&IntegratorDesc::default(), &CACHE_FLAGS).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let s = &c.settings;
    assert_eq!((s.max_error, s.gather_rays, s.gradients, s.bounces), (0.2, 1024, Gradients::Rotation, 2));
    assert_eq!((s.min_pixel_spacing, s.min_radius, s.max_radius), (1.5, 0.01, 3.0));
    assert!(s.max_pixel_spacing.is_infinite() && !s.neighbour_clamp && s.interpolate);
    assert_eq!(s.radius, irrgrad::cache::RadiusMode::MinDistance);
    assert_eq!(s.order, irrgrad::cache::order::OrderKind::Psr);
    assert_eq!(s.frame_fallback, irrgrad::cache::FrameFallback::Off);
    assert_eq!(c.files.cache_out.as_deref(), Some(std::path::Path::new("c.irc")));
    assert_eq!(c.files.show_records.as_deref(), Some(std::path::Path::new("r.png")));
    assert_eq!(c.files.cache_in, None);
    assert!(from_scene(&IntegratorDesc::default(), &[("hemisphere", "spiral")]).unwrap_err().contains("spiral"));
    assert!(from_scene(&IntegratorDesc::default(), &[("interpolate", "maybe")]).is_err());
    // The cosine arm turns gradients off and says so.
    let (cos, warnings) = from_scene(&IntegratorDesc::default(), &[("hemisphere", "cosine")]).unwrap();
    assert_eq!(cos.settings.effective_gradients(), Gradients::None);
    assert!(warnings.first().is_some_and(|w| w.contains("cosine")), "{warnings:?}");
    // The same through CacheSettings::read on command-line values alone.
    let only = flags(&[("hemisphere", "cosine")]);
    let (s, warning) = CacheSettings::read(&irrgrad_math::settings::Parameters::flags(&only)).unwrap();
    assert_eq!(s.gradients, Gradients::None);
    assert!(warning.is_some_and(|w| w.contains("cosine")));
}

/// The command line: every cache flag reaches the render (stats, layers and files show it), and
/// a bad value is refused with a message naming it.
#[test]
fn cache_flags_parse_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let (exr, stats_json) = (dir.path().join("o.exr"), dir.path().join("stats.json"));
    let mut args: Vec<String> =
        ["render", common::WRITEUP_PBRT, "--integrator", "irradiancecache"].iter().map(|s| s.to_string()).collect();
    for (name, value) in CACHE_FLAGS {
        args.push(format!("--{name}"));
        args.push(match name {
            "cache-out" | "show-records" => dir.path().join(value).display().to_string(),
            _ => value.to_string(),
        });
    }
    args.extend(["--aov", "--quiet", "--threads", "2", "--spp", "1", "--resolution", "16x16"].map(String::from));
    args.extend(["-o".into(), exr.display().to_string(), "--stats".into(), stats_json.display().to_string()]);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_irrgrad")).args(&args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats_json).unwrap()).unwrap();
    assert_eq!(json["integrator"], "irradiancecache");
    assert_eq!(json["order"], "psr");
    assert_eq!(json["max_bounces"], 2, "--bounces");
    assert_eq!(json["interpolate"], true);
    let (m, n) = irrgrad::cache::gather::strata(1024);
    assert_eq!(json["strata"], format!("{m}x{n}"), "--gather-rays");
    assert!(json["records"].as_u64().is_some_and(|r| r > 0), "{json}");
    assert!(json.get("forecast").is_none(), "--frame-fallback off forecasts nothing");
    let film = Film::read_exr(&exr).unwrap();
    assert!(film.rgb_layer("indirect").is_some() && film.scalar_layer("records").is_some(), "--aov");
    assert!(dir.path().join("c.irc").is_file(), "--cache-out");
    assert_eq!(&std::fs::read(dir.path().join("r.png")).unwrap()[1..4], b"PNG", "--show-records");

    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_irrgrad"))
        .args(["render", common::WRITEUP_PBRT, "--integrator", "irradiancecache", "--hemisphere", "spiral"])
        .arg("-o")
        .arg(dir.path().join("bad.exr"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success(), "--hemisphere spiral was accepted");
    assert!(err.contains("spiral") && !err.contains("panicked"), "{err}");
    assert!(!dir.path().join("bad.exr").exists());
}

/// A Hessian record (§3.7): major radius `major` along `axis`, minor radius `minor`.
fn elliptical(p: Vec3, n: Vec3, axis: Vec3, major: f32, minor: f32) -> Record {
    Record { axis, minor_radius: minor, min_radius: minor, max_radius: 2.0 * minor, ..record(p, n, 1.0, major) }
}

#[test]
fn an_elliptical_record_accepts_along_its_major_axis_what_it_rejects_along_its_minor() {
    let bounds = (Vec3::splat(-2.0), Vec3::splat(2.0));
    let a = 0.5;
    let mut cache = Cache::new(bounds, a, true);
    cache.insert(elliptical(Vec3::ZERO, Vec3::Z, Vec3::X, 1.0, 0.5));
    let mut scratch = LookupScratch::default();
    let p = params(a, Gradients::None);
    // ε = d/R_major = 0.35 < a along x; d/R_minor = 0.7 ≥ a along y, at the same distance.
    assert!(cache.interpolate(Vec3::new(0.35, 0.0, 0.0), Vec3::Z, &p, &mut scratch).is_some());
    assert!(cache.interpolate(Vec3::new(-0.35, 0.0, 0.0), Vec3::Z, &p, &mut scratch).is_some());
    assert!(cache.interpolate(Vec3::new(0.0, 0.35, 0.0), Vec3::Z, &p, &mut scratch).is_none());
    assert!(cache.interpolate(Vec3::new(0.0, -0.35, 0.0), Vec3::Z, &p, &mut scratch).is_none());
    // Just inside the minor axis's reach a·R_minor = 0.25.
    assert!(cache.interpolate(Vec3::new(0.0, 0.24, 0.0), Vec3::Z, &p, &mut scratch).is_some());
    // A circular record of the same (major) radius accepts both.
    let mut ward = Cache::new(bounds, a, true);
    ward.insert(record(Vec3::ZERO, Vec3::Z, 1.0, 1.0));
    assert!(ward.interpolate(Vec3::new(0.0, 0.35, 0.0), Vec3::Z, &p, &mut scratch).is_some());
    // Neighbour clamping leaves Hessian records alone.
    cache.insert(elliptical(Vec3::new(0.1, 0.0, 0.0), Vec3::Z, Vec3::Y, 1.0, 0.5));
    assert!(cache.records().iter().all(|r| r.radius == 1.0 && r.minor_radius == 0.5));
}

#[test]
fn hessian_cache_files_round_trip_and_reject_bad_ellipses() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hessian.irc");
    let world = small_world();
    let hessian = |c: &mut IrradianceCacheIntegrator| c.settings.error_control = ErrorControl::Hessian;
    let first = render_with(&world, |c| {
        hessian(c);
        c.files.cache_out = Some(path.clone());
    })
    .unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), file::VERSION);
    let scene = world_fingerprint(&world);
    let settings =
        binding_settings(&CacheSettings { error_control: ErrorControl::Hessian, ..Default::default() }, &world);
    let binding = file::Binding { scene, settings, code_path: world.code_path().to_string() };
    let records = file::decode(&bytes, "cache", &binding).unwrap();
    assert_eq!(records.len(), stats(&first).records);
    assert!(records
        .iter()
        .all(|r| r.is_elliptical() && r.minor_radius <= r.radius && r.radius <= 2.0 * r.minor_radius));
    assert!(records.iter().all(|r| (r.axis.length() - 1.0).abs() < 1e-3 && r.axis.dot(r.normal).abs() < 1e-3));
    assert_eq!(file::encode(&records, &binding), bytes, "re-encoding is not bit-exact");
    // The file binds the error control: a Ward render refuses it; a Hessian render loads it.
    let e = render_with(&world, |c| {
        c.settings.error_control = ErrorControl::Ward;
        c.files.cache_in = Some(path.clone())
    })
    .unwrap_err();
    assert!(e.contains("error-control hessian in the file (here ward)"), "{e}");
    let again = render_with(&world, |c| {
        hessian(c);
        c.files.cache_in = Some(path.clone());
    })
    .unwrap();
    assert_eq!(stats(&again).records_loaded, records.len());
    // A minor radius above the major one, an axis off the tangent plane, unknown flags.
    let mut bad = records.clone();
    bad[1].minor_radius = bad[1].radius * 1.5;
    let r = file::decode(&file::encode(&bad, &binding), "c", &binding);
    assert!(matches!(r, Err(CacheError::BadRecord { index: 1, .. })), "{r:?}");
    let mut bad = records.clone();
    bad[0].axis = bad[0].normal;
    let r = file::decode(&file::encode(&bad, &binding), "c", &binding);
    assert!(matches!(r, Err(CacheError::BadRecord { index: 0, .. })), "{r:?}");
    let mut flags = bytes.clone();
    flags[8 + 4] = 2;
    assert!(matches!(file::decode(&flags, "c", &binding), Err(CacheError::Flags { flags: 2, .. })));
    // Truncating the ellipse section is caught.
    let r = file::decode(&bytes[..bytes.len() - 16], "c", &binding);
    assert!(matches!(r, Err(CacheError::Truncated { .. })), "{r:?}");
}

#[test]
fn error_control_reads_from_the_scene_and_the_command_line() {
    let desc = scene_params(vec![("string", "errorcontrol", ParamValue::Strings(vec!["hessian".into()]))]);
    assert_eq!(settings(&desc, &[]).unwrap().error_control, ErrorControl::Hessian);
    assert_eq!(settings(&desc, &[("error-control", "ward")]).unwrap().error_control, ErrorControl::Ward);
    assert_eq!(settings(&IntegratorDesc::default(), &[]).unwrap().error_control, ErrorControl::Hessian);
    let bad = scene_params(vec![("string", "errorcontrol", ParamValue::Strings(vec!["sphere".into()]))]);
    assert!(settings(&bad, &[]).unwrap_err().contains("sphere"));
    // The error control binds cache files.
    let w = CacheSettings { error_control: ErrorControl::Ward, ..Default::default() };
    assert_ne!(w.binding(), CacheSettings::default().binding());
}

/// The frame's forecast (`docs/irradiance-caching.md` §3.11) keeps the records in the write-up
/// room, whose indirect light (a spot's pool on the floor) is what the path tracer's samples are
/// noisy with: the image is bit for bit the one without a forecast, and the forecast's predicted
/// errors say why (the bounce frame's several times the cache's).
#[test]
fn the_forecast_keeps_the_records_of_the_writeup_room() {
    use irrgrad::cache::FrameFallback;
    let world = World::build(&device(), &load_writeup(), 64, 64).unwrap();
    let render = |frame_fallback| {
        let s = CacheSettings { frame_fallback, ..CacheSettings::default() };
        IrradianceCacheIntegrator::new(s)
            .render_with_stats(&world, &RenderOptions { spp: 2, threads: 2, ..Default::default() })
            .unwrap()
    };
    let (auto, off) = (render(FrameFallback::Auto), render(FrameFallback::Off));
    let forecast = auto.stats.forecast.clone().expect("a forecast");
    assert!(!forecast.bounce_sampling, "{forecast:?}");
    assert!(forecast.bounce_error > 2.0 * forecast.cache_error, "{forecast:?}");
    assert!(auto.stats.records > 0 && auto.stats.records == off.stats.records);
    assert!(auto.film.pixels == off.film.pixels, "the forecast changed the image");
    assert_eq!(auto.output.rays, off.output.rays + forecast.pilot_rays);
}
