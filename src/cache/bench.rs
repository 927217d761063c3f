//! The irradiance-cache benchmark and the write-up test scene built in code.
//!
//! The scene mirrors `scenes/writeup.pbrt` (the write-up's published dimensions): an
//! open-front white box x∈[−1,1], y∈[0,2], z∈[−1,1] (back wall at z = −1), a grey sphere at
//! (0, 0.4, 0) of radius 0.4, a blocker quad x,z∈[−0.25,0.25] at y = 1.3 hiding the sphere from
//! the spot light at (0, 1.95, 0) pointing down (I = 20, cone 45°, delta 1°); camera at
//! (0, 1, 3.88) looking at (0, 1, 0), fov 39.3°, x mirrored as in the file.
use crate::embree::Device;
use crate::film::Film;
use crate::render::{self, IntegratorKind, RenderOptions, RenderOutput};
use crate::scene::{
    CameraDesc, FilmDesc, Geometry, IntegratorDesc, LightDesc, Material, SceneDescription, Shape, SpotFalloff, TriangleMesh,
};
use crate::world::World;
use glam::{Mat4, Vec3};
use std::time::Instant;

/// A quad p0, p0+e1, p0+e1+e2, p0+e2 as two triangles.
pub fn quad(p0: Vec3, e1: Vec3, e2: Vec3) -> TriangleMesh {
    TriangleMesh {
        positions: vec![p0, p0 + e1, p0 + e1 + e2, p0 + e2],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        normals: None,
        flip_orientation: false,
    }
}

fn material(r: Vec3) -> Material {
    Material { kind: "matte".into(), reflectance: r }
}

fn shape(mesh: TriangleMesh, material: usize) -> Shape {
    Shape { geometry: Geometry::Triangles(mesh), material, emission: None }
}

/// The write-up scene (`scenes/writeup.pbrt`) at `width` × `height`.
pub fn writeup_scene(width: u32, height: u32) -> SceneDescription {
    let (white, grey) = (0, 1);
    let materials = vec![material(Vec3::splat(0.75)), material(Vec3::splat(0.5))];
    let shapes = vec![
        shape(quad(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0)), white), // floor
        shape(quad(Vec3::new(-1.0, 2.0, -1.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0)), white), // ceiling
        shape(quad(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0)), white), // back
        shape(quad(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 2.0), Vec3::new(0.0, 2.0, 0.0)), white), // left
        shape(quad(Vec3::new(1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 2.0), Vec3::new(0.0, 2.0, 0.0)), white),  // right
        shape(quad(Vec3::new(-0.25, 1.3, -0.25), Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.0, 0.0, 0.5)), white), // blocker
        Shape { geometry: Geometry::Sphere { center: Vec3::new(0.0, 0.4, 0.0), radius: 0.4, flip_orientation: false }, material: grey, emission: None },
    ];
    let camera_from_world = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0))
        * crate::transform::look_at(Vec3::new(0.0, 1.0, 3.88), Vec3::new(0.0, 1.0, 0.0), Vec3::Y);
    SceneDescription {
        camera: CameraDesc { world_from_camera: camera_from_world.inverse(), fov_degrees: 39.3, screen_window: None },
        film: FilmDesc { width, height, filename: None },
        integrator: IntegratorDesc { name: "irradiancecache".into(), ..Default::default() },
        materials,
        shapes,
        lights: vec![LightDesc::Spot {
            position: Vec3::new(0.0, 1.95, 0.0),
            direction: Vec3::new(0.0, -1.0, 0.0),
            intensity: Vec3::splat(20.0),
            cos_total: 45f32.to_radians().cos(),
            cos_falloff_start: 44f32.to_radians().cos(),
            falloff: SpotFalloff::Quartic,
        }],
        ..Default::default()
    }
}

/// Image-error figures of `image` against `reference`, over pixels, on luminance.
#[derive(Clone, Copy, Debug, Default)]
pub struct ImageError {
    /// mean |x − r| / (r + 0.01).
    pub mean_relative: f64,
    /// √mean (x − r)².
    pub rmse: f64,
    /// Σ|x − r| / Σ r.
    pub relative_l1: f64,
}

fn luminance(c: Vec3) -> f64 {
    (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z) as f64
}

/// Errors of `image` against `reference` over the pixels where `mask` is true (all if `None`).
pub fn image_error(image: &[Vec3], reference: &[Vec3], mask: Option<&[bool]>) -> ImageError {
    let (mut rel, mut sq, mut abs, mut sum, mut count) = (0.0, 0.0, 0.0, 0.0, 0usize);
    for (i, (x, r)) in image.iter().zip(reference).enumerate() {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        let (x, r) = (luminance(*x), luminance(*r));
        rel += (x - r).abs() / (r.abs() + 0.01);
        sq += (x - r) * (x - r);
        abs += (x - r).abs();
        sum += r.abs();
        count += 1;
    }
    let c = count.max(1) as f64;
    ImageError { mean_relative: rel / c, rmse: (sq / c).sqrt(), relative_l1: abs / sum.max(1e-12) }
}

/// Indirect light of an irradiance-cache render: the image minus its `direct` layer.
pub fn indirect_of(out: &RenderOutput) -> Option<Vec<Vec3>> {
    out.film.layers.iter().find(|(n, _)| n == "direct").and_then(|(_, l)| match l {
        crate::film::Aov::Rgb(d) => Some(out.film.pixels.iter().zip(d).map(|(p, d)| *p - *d).collect()),
        _ => None,
    })
}

/// A path-traced reference at the same camera samples as a `spp` render: per camera sample,
/// emitted + direct light (the same next-event sample as every integrator draws) plus the
/// first bounce estimated with `paths` cosine-distributed bounce rays on a jittered √paths × √paths
/// grid, each traced by the path tracer's transport (`incident_radiance`, `bounces − 1` more
/// bounces, environment on a miss). Converges to `IntegratorKind::Path` with
/// `max_bounces = bounces` while sharing the cache's camera samples (no pixel-filter mismatch).
pub fn same_sample_reference(world: &World, spp: u32, paths: u32, bounces: u32, threads: usize) -> Result<RenderOutput, String> {
    use crate::integrator::{direct_lighting, incident_radiance};
    use crate::sampler::{cosine_hemisphere, hash3, Frame, Stream};
    let opts = RenderOptions { integrator: IntegratorKind::Path, spp, max_bounces: bounces, threads, ..Default::default() };
    let side = (paths as f32).sqrt().ceil().max(1.0) as u32;
    render::render_pixels(world, &opts, |tracer, raster, stream| {
        let Some(hit) = tracer.intersect(&world.camera.ray(raster), crate::embree::Coherence::Coherent) else {
            return world.environment;
        };
        let direct = hit.emitted + direct_lighting(tracer, &hit, stream);
        if hit.reflectance == Vec3::ZERO {
            return direct;
        }
        let frame = Frame::new(hit.normal);
        let key = hash3(0x5eed_0f7e_5f00, raster.x.to_bits() as u64, raster.y.to_bits() as u64);
        let mut sum = Vec3::ZERO;
        for k in 0..side * side {
            let mut s = Stream::new(key, k as u64);
            let j = s.next2();
            let u = glam::Vec2::new(((k % side) as f32 + j.x) / side as f32, ((k / side) as f32 + j.y) / side as f32);
            let w = frame.to_world(cosine_hemisphere(u));
            if w.dot(hit.geometric_normal) <= 0.0 {
                continue;
            }
            let ray = crate::embree::Ray::new(hit.spawn(w), w);
            sum += incident_radiance(tracer, &ray, bounces.saturating_sub(1), true, &mut s).0;
        }
        // Cosine sampling: ρ/π · L cos θ / (cos θ / π) = ρ L per path.
        direct + hit.reflectance * sum / (side * side) as f32
    })
    .map_err(|e| e.to_string())
}

/// One benchmark row: (name, value, unit).
pub type BenchRow = (String, f64, String);

/// What the irradiance-cache benchmark renders.
#[derive(Clone, Debug)]
pub struct BenchSettings {
    /// Image side in pixels (square). Default 512.
    pub size: u32,
    /// Cache settings (default: `CacheSettings::default()`: 512 gather rays, a = 0.1, 1 bounce).
    pub cache: crate::cache::CacheSettings,
    /// Camera samples per pixel of the cache render. Default 1.
    pub spp: u32,
    /// Worker threads. Default 2.
    pub threads: usize,
    /// Timed repetitions; the fastest is reported. Default 3.
    pub repeats: u32,
    /// Bounce rays per camera sample of the same-sample path-traced reference. Default 1024.
    pub reference_paths: u32,
    /// Samples per pixel of the plain path-traced reference (`IntegratorKind::Path`); 0 = skip.
    /// Default 0.
    pub path_spp: u32,
    /// Folder where references are kept as EXR between runs (`None`: render every time).
    pub reference_dir: Option<std::path::PathBuf>,
}

impl Default for BenchSettings {
    fn default() -> Self {
        BenchSettings {
            size: 512,
            cache: Default::default(),
            spp: 1,
            threads: 2,
            repeats: 3,
            reference_paths: 1024,
            path_spp: 0,
            reference_dir: None,
        }
    }
}

impl BenchSettings {
    /// A quick check: 128², 256 reference paths, one timed run.
    pub fn quick() -> BenchSettings {
        BenchSettings { size: 128, repeats: 1, reference_paths: 256, ..Default::default() }
    }
}

/// Renders with `render` unless `dir/name` holds an EXR of the right size.
fn cached_reference(dir: Option<&std::path::Path>, name: &str, size: u32, render: impl FnOnce() -> Result<Film, String>) -> Result<Film, String> {
    let path = dir.map(|d| d.join(name));
    if let Some(f) = path.as_deref().and_then(|p| crate::film::read_exr_rgb(p).ok()).filter(|f| f.width == size && f.height == size) {
        return Ok(f);
    }
    let film = render()?;
    if let Some(p) = &path {
        if let Some(d) = p.parent() {
            let _ = std::fs::create_dir_all(d);
        }
        let _ = film.write_exr(p);
    }
    Ok(film)
}

/// The irradiance-cache benchmark on the write-up scene: times the cache render (fastest of
/// `repeats`) and compares it with path-traced references. Rows are (name, value, unit):
/// `total_seconds` (render call, wall), the cache's own stats (records, gather rays and
/// throughput, lookups), and errors on luminance: `mare` = mean |x − r|/(r + 0.01) and
/// `relative_l1` = Σ|x − r|/Σr against the same-sample reference (isolates the cache: same
/// camera samples, same direct light) and, with `path_spp` > 0, against `IntegratorKind::Path`
/// (`*_vs_path`: also counts the pixel-filter difference of 1 spp against many).
pub fn irradiance_cache_bench(b: &BenchSettings) -> Result<Vec<BenchRow>, String> {
    let device = Device::new("").map_err(|e| e.to_string())?;
    let desc = writeup_scene(b.size, b.size);
    let world = World::build(&device, &desc, b.size, b.size).map_err(|e| e.to_string())?;
    let mut opts = RenderOptions { integrator: IntegratorKind::IrradianceCache, spp: b.spp, max_bounces: b.cache.bounces, threads: b.threads, ..Default::default() };
    opts.cache = b.cache.clone();
    let mut best: Option<(f64, RenderOutput)> = None;
    for _ in 0..b.repeats.max(1) {
        let t0 = Instant::now();
        let out = render::render(&world, &opts).map_err(|e| e.to_string())?;
        let t = t0.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|(bt, _)| t < *bt) {
            best = Some((t, out));
        }
    }
    let Some((total, ic)) = best else { return Err("no render".into()) };
    let dir = b.reference_dir.as_deref();
    let name = format!("writeup{}_same{}x{}_b{}.exr", b.size, b.spp, b.reference_paths, b.cache.bounces);
    let same = cached_reference(dir, &name, b.size, || {
        same_sample_reference(&world, b.spp, b.reference_paths, b.cache.bounces, b.threads).map(|o| o.film)
    })?;
    let err = image_error(&ic.film.pixels, &same.pixels, None);
    let g = |k: &str| ic.extra.get(k).and_then(|v| v.as_f64()).unwrap_or(0.0);
    let row = |n: &str, v: f64, u: &str| (format!("ic/{n}"), v, u.to_string());
    let mut rows = vec![
        row("total_seconds", total, "s"),
        row("records", g("records"), "records"),
        row("gather_rays", g("gather_rays"), "rays"),
        row("gather_seconds", g("gather_seconds"), "s"),
        row("gather_throughput", g("gather_mrays_per_second"), "Mrays/s"),
        row("all_rays_throughput", ic.rays as f64 / ic.seconds / 1e6, "Mrays/s"),
        row("lookups", g("lookups"), "lookups"),
        row("lookup_hit_rate", g("lookup_hit_rate"), "ratio"),
        row("lookup_seconds", g("lookup_seconds"), "s"),
        row("camera_seconds", g("camera_seconds"), "s"),
        row("mare", err.mean_relative, "ratio"),
        row("relative_l1", err.relative_l1, "ratio"),
        row("rmse", err.rmse, "radiance"),
    ];
    if b.path_spp > 0 {
        let name = format!("writeup{}_path{}_b{}.exr", b.size, b.path_spp, b.cache.bounces);
        let path = cached_reference(dir, &name, b.size, || {
            let o = RenderOptions { integrator: IntegratorKind::Path, spp: b.path_spp, max_bounces: b.cache.bounces, threads: b.threads, ..Default::default() };
            render::render(&world, &o).map(|o| o.film).map_err(|e| e.to_string())
        })?;
        let e = image_error(&ic.film.pixels, &path.pixels, None);
        rows.push(row("mare_vs_path", e.mean_relative, "ratio"));
        rows.push(row("relative_l1_vs_path", e.relative_l1, "ratio"));
    }
    Ok(rows)
}
