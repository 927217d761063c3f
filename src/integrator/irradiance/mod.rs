//! The `irradiancecache` integrator: Ward's irradiance cache with Ward & Heckbert gradients
//! for the first diffuse bounce (see [`crate::cache`]).
//!
//! Light split (integrator/mod.rs): at a camera hit x0 the radiance is
//! emitted + direct_lighting(x0) + ρ/π·E(x0), with no environment sample at x0 — the
//! environment arrives through gather rays that miss. A gather ray carries
//! `incident_radiance(.., bounces − 1, environment_on_miss = true)`, so the cache converges to the
//! path tracer with `max_bounces = bounces`.
//!
//! Each pass of the fill order ([`crate::cache::order`]) is processed in chunks of pixels:
//! (1) the chunk's camera hits and direct light, in parallel (they do not depend on the cache);
//! (2) its lookups — in order for a sequential pass, each miss gathering its record with the
//! strata split over a spinning helper crew ([`crate::cache::crew`]); in parallel against the
//! frozen cache for a snapshot pass. Pixels accumulate as they are shaded, so memory is
//! O(pixels) whatever the samples per pixel. A reshade pass (the prepass's shading pass) then
//! looks its samples up again after its merge and re-shades those that changed; a shared pass
//! (benchmark arm only) inserts into one locked cache at once. Every random number comes from a
//! hash of logical indices, so images and records are the same for any thread count (except the
//! shared arm).
//!
//! With `aov`, the film gets `direct`, `indirect` (ρ/π·E at the first hit: the path tracer's
//! `indirect` AOV, since here the environment arrives through E), `irradiance`, `records` and
//! `one_sidedness` (per pixel, the mean over its samples with ≥ 1 contributing cache record of
//! [`crate::cache::Interpolation::one_sidedness`], §6.3 item 4; 0 where none). Stats add
//! `mean_one_sidedness` (over pixels with such samples), `passes`, `records_per_pass` (per pass:
//! pixels, shade, gathers, records added), `prepass_visits`, `shading_visits`,
//! `shading_misses` and `reshaded_pixels`.
use crate::cache::crew::{with_crew, Crew};
use crate::cache::gather::{self, gather_key, GatherJob, Parallelism};
use crate::cache::order::PassKind;
use crate::cache::record::{make_record, Footprint};
use crate::cache::{file, Cache, CacheSettings, LookupParams, LookupScratch, Record};
use crate::camera::Camera;
use crate::embree::Coherence;
use crate::film::{srgb_encode, write_png_rgb, Aov, Film};
use crate::integrator::direct_lighting;
use crate::render::{camera_sample, progress_bar, thread_pool, RenderError, RenderOptions, RenderOutput};
use crate::world::{SurfaceHit, World};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use serde_json::json;
use std::f32::consts::FRAC_1_PI;
use std::time::Instant;

mod passes;
use passes::{reshade, shared_pass, snapshot_rounds};

/// A camera sample: where it hits and its direct light.
#[derive(Clone, Copy, Debug)]
struct CameraHit {
    raster: Vec2,
    hit: Option<SurfaceHit>,
    /// emitted + direct light at the hit, or the environment for a miss.
    base: Vec3,
}

/// The per-sample outcome of the cache passes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Shaded {
    irradiance: Vec3,
    records: u32,
    /// One-sidedness of the contributing records (`None`: no record of the cache contributed:
    /// no irradiance needed, or a miss using its own new record).
    one_sided: Option<f32>,
}

impl Shaded {
    fn from_lookup(r: crate::cache::Interpolation) -> Shaded {
        Shaded { irradiance: r.irradiance, records: r.records, one_sided: Some(r.one_sidedness) }
    }
    fn own(record: &Record) -> Shaded {
        Shaded { irradiance: record.irradiance, records: 1, one_sided: None }
    }
}

/// Running totals for `RenderOutput::extra`.
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    lookups: u64,
    hits: u64,
    gathers: u64,
    gather_rays: u64,
    gather_traced: u64,
    gather_seconds: f64,
    lookup_seconds: f64,
}

impl Stats {
    fn add(&mut self, o: &Stats) {
        self.lookups += o.lookups;
        self.hits += o.hits;
        self.gathers += o.gathers;
        self.gather_rays += o.gather_rays;
        self.gather_traced += o.gather_traced;
        self.gather_seconds += o.gather_seconds;
        self.lookup_seconds += o.lookup_seconds;
    }
}

/// World-space size of one pixel on the tangent plane at `hit` (TL04: neighbouring pixel rays
/// intersected with the tangent plane, √|Δx × Δy|; §3.2.4), capped at 16× the frontal footprint
/// for grazing views.
pub fn pixel_footprint(camera: &Camera, raster: Vec2, hit: &SurfaceHit) -> Option<Footprint> {
    let (p, n) = (hit.position, hit.geometric_normal);
    let frontal = camera.pixel_footprint(hit.distance);
    let offset = |d: Vec2| -> Option<Vec3> {
        let r = camera.ray(raster + d);
        let denom = r.direction.dot(n);
        if denom.abs() < 1e-6 {
            return None;
        }
        let t = (p - r.origin).dot(n) / denom;
        (t > 0.0).then(|| r.origin + r.direction * t - p)
    };
    let s = match (offset(Vec2::X), offset(Vec2::Y)) {
        (Some(dx), Some(dy)) => dx.cross(dy).length().sqrt(),
        _ => f32::INFINITY,
    };
    let s = s.min(16.0 * frontal);
    (s.is_finite() && s > 0.0).then_some(Footprint(s))
}

/// Which threads trace one record's gather.
#[derive(Clone, Copy)]
enum GatherMode<'a> {
    /// The spinning helper crew of a sequential pass.
    Crew(&'a Crew<'a>),
    /// The calling thread alone (many gathers run side by side).
    Serial,
    /// Strata split over the rayon pool (few gathers at a time).
    Rayon,
}

/// Everything record creation needs, shared by the passes.
struct Context<'a> {
    world: &'a World,
    settings: &'a CacheSettings,
    diagonal: f32,
}

impl Context<'_> {
    /// Gathers a new record at a camera sample's hit; `mode` says which threads trace it (the
    /// result is the same for every mode).
    fn create(
        &self,
        s: &CameraHit,
        hit: &SurfaceHit,
        pixel: u32,
        sample: u32,
        mode: GatherMode,
        stats: &mut Stats,
    ) -> Record {
        let t0 = Instant::now();
        let key = gather_key(pixel as u64, sample as u64);
        let cs = self.settings;
        let job = GatherJob::new(hit, cs.hemisphere, cs.gather_rays, cs.bounces, key);
        let samples = match mode {
            GatherMode::Crew(crew) => crew.gather(&job),
            GatherMode::Serial => {
                gather::gather(self.world, hit, cs.hemisphere, cs.gather_rays, cs.bounces, key, Parallelism::Serial)
            }
            GatherMode::Rayon => {
                gather::gather(self.world, hit, cs.hemisphere, cs.gather_rays, cs.bounces, key, Parallelism::Rayon)
            }
        };
        let footprint = pixel_footprint(&self.world.camera, s.raster, hit);
        let record = make_record(&samples, hit.position, hit.normal, cs, footprint, self.diagonal);
        stats.gathers += 1;
        stats.gather_rays += samples.len() as u64;
        stats.gather_traced += samples.rays_traced;
        stats.gather_seconds += t0.elapsed().as_secs_f64();
        record
    }

    /// Interpolates the cache at a sample's hit; `None` on a cache miss.
    fn lookup(
        &self,
        cache: &Cache,
        params: &LookupParams,
        hit: &SurfaceHit,
        scratch: &mut LookupScratch,
        stats: &mut Stats,
    ) -> Option<crate::cache::Interpolation> {
        let t0 = Instant::now();
        let r = cache.interpolate(hit.position, hit.normal, params, scratch);
        stats.lookups += 1;
        stats.hits += r.is_some() as u64;
        stats.lookup_seconds += t0.elapsed().as_secs_f64();
        r
    }
}

/// Renders with the irradiance cache (settings in `opts.cache`).
pub fn render(world: &World, opts: &RenderOptions) -> Result<RenderOutput, RenderError> {
    let settings = &opts.cache;
    settings.validate().map_err(RenderError::Setting)?;
    if opts.spp == 0 {
        return Err(RenderError::Setting("samples per pixel must be at least 1".into()));
    }
    let pool = thread_pool(opts.threads)?;
    let threads = pool.current_num_threads();
    pool.install(|| render_in_pool(world, opts, threads))
}

/// Camera samples traced per chunk of a pass: memory stays O(pixels), not O(samples).
const CHUNK_SAMPLES: usize = 1 << 20;

/// Per-pixel sums of the shaded samples (already divided by spp).
#[derive(Clone, Copy, Debug, Default)]
struct PixelSum {
    color: Vec3,
    direct: Vec3,
    /// ρ/π·E at the first hit: the counterpart of the path tracer's `indirect` AOV.
    indirect: Vec3,
    irradiance: Vec3,
    records: f32,
    /// Sum and count of the samples' one-sidedness (samples with ≥ 1 contributing record).
    one_sided: f32,
    one_sided_samples: u32,
}

impl PixelSum {
    /// Adds (`w` = 1/spp) or removes (`w` = −1/spp) a sample's interpolated part.
    fn add(&mut self, reflectance: Vec3, sh: &Shaded, w: f32) {
        let reflected = reflectance * FRAC_1_PI * sh.irradiance * w;
        self.color += reflected;
        self.indirect += reflected;
        self.irradiance += sh.irradiance * w;
        self.records += sh.records as f32 * w;
        if let Some(o) = sh.one_sided {
            self.one_sided += o * w.signum();
            self.one_sided_samples = self.one_sided_samples.wrapping_add_signed(w.signum() as i32);
        }
    }
}

/// Traces the camera samples of `pixels` in parallel, in order; direct light only if `shade`.
fn trace_camera(world: &World, pixels: &[u32], spp: u32, shade: bool) -> (Vec<CameraHit>, u64) {
    let w = world.camera.width();
    let parts: Vec<(Vec<CameraHit>, u64)> = pixels
        .par_chunks(64)
        .map(|chunk| {
            let mut tracer = world.tracer();
            let mut out = Vec::with_capacity(chunk.len() * spp as usize);
            for &pixel in chunk {
                for s in 0..spp {
                    let (raster, mut stream) = camera_sample(world, pixel % w, pixel / w, s, spp);
                    let hit = tracer.intersect(&world.camera.ray(raster), Coherence::Coherent);
                    let base = match &hit {
                        None => world.environment,
                        Some(hit) if shade => hit.emitted + direct_lighting(&mut tracer, hit, &mut stream),
                        Some(_) => Vec3::ZERO,
                    };
                    out.push(CameraHit { raster, hit, base });
                }
            }
            (out, tracer.rays)
        })
        .collect();
    let rays = parts.iter().map(|p| p.1).sum();
    (parts.into_iter().flat_map(|p| p.0).collect(), rays)
}

/// Checks that every pixel is inside the image and shaded by exactly one pass.
fn check_passes(passes: &[crate::cache::order::Pass], w: u32, h: u32, name: &str) -> Result<(), RenderError> {
    let mut shaded = vec![0u8; (w * h) as usize];
    for pass in passes {
        for &p in &pass.pixels {
            let Some(count) = shaded.get_mut(p as usize) else {
                return Err(RenderError::Setting(format!("fill order {name} lists pixel {p} outside the image")));
            };
            if pass.shade {
                *count = count.saturating_add(1);
            }
        }
    }
    match shaded.iter().position(|&c| c != 1) {
        Some(p) => {
            Err(RenderError::Setting(format!("fill order {name} shades pixel {p} {} times (must be once)", shaded[p])))
        }
        None => Ok(()),
    }
}

fn render_in_pool(world: &World, opts: &RenderOptions, threads: usize) -> Result<RenderOutput, RenderError> {
    let settings = &opts.cache;
    let start = Instant::now();
    let (w, h, spp) = (world.camera.width(), world.camera.height(), opts.spp);
    let diagonal = (world.bounds.1 - world.bounds.0).length();
    let diagonal = if diagonal.is_finite() && diagonal > 0.0 { diagonal } else { 1.0 };
    let scene_fp = file::world_fingerprint(world, settings);
    let settings_fp = file::settings_fingerprint(settings, world);
    let order = settings.fill_order();
    let passes = order.passes(w, h);
    check_passes(&passes, w, h, order.name())?;

    let mut cache = match &settings.cache_in {
        Some(path) => {
            let records = file::read(path, scene_fp, settings_fp).map_err(|e| RenderError::Setting(e.to_string()))?;
            Cache::from_records(world.bounds, settings.max_error, settings.neighbour_clamp, records)
        }
        None => Cache::new(world.bounds, settings.max_error, settings.neighbour_clamp),
    };
    let loaded = cache.len();

    let ctx = Context { world, settings, diagonal };
    let base_params = LookupParams::new(settings);
    let mut sums = vec![PixelSum::default(); (w * h) as usize];
    let mut stats = Stats::default();
    let mut rays = 0u64;
    let mut camera_seconds = 0.0;
    let inv_spp = 1.0 / spp as f32;
    let needs_irradiance = |s: &CameraHit| s.hit.filter(|h| h.reflectance != Vec3::ZERO);
    // Adds one shaded sample to its pixel.
    let accumulate = |sums: &mut [PixelSum], pixel: u32, s: &CameraHit, sh: Shaded| {
        let sum = &mut sums[pixel as usize];
        sum.color += s.base * inv_spp;
        sum.direct += s.base * inv_spp;
        sum.add(s.hit.map_or(Vec3::ZERO, |h| h.reflectance), &sh, inv_spp);
    };
    let chunk_pixels = (CHUNK_SAMPLES / spp as usize).max(1);
    let bar = progress_bar(
        passes.iter().map(|p| p.pixels.len() as u64).sum::<u64>() / w.max(1) as u64,
        opts.progress,
        "irradiance cache",
    );
    let mut per_pass = Vec::with_capacity(passes.len());
    let (mut prepass_visits, mut shading_visits, mut reshaded_pixels, mut shading_misses) = (0u64, 0u64, 0u64, 0u64);
    for pass in &passes {
        let params = base_params.scaled(pass.error_scale);
        let (len_before, gathers_before) = (cache.len(), stats.gathers);
        let mut pass_misses = 0u64;
        // Reshade passes: every sample needing irradiance, to look up again after the merge.
        let mut revisit: Vec<(u32, SurfaceHit, Shaded)> = Vec::new();
        for chunk in pass.pixels.chunks(chunk_pixels) {
            // Camera hits and direct light of the chunk, in parallel (independent of the cache).
            let t_camera = Instant::now();
            let (samples, camera_rays) = trace_camera(world, chunk, spp, pass.shade);
            rays += camera_rays;
            camera_seconds += t_camera.elapsed().as_secs_f64();
            match pass.kind {
                PassKind::Sequential => with_crew(world, threads, |crew| {
                    let mut scratch = LookupScratch::default();
                    for (c, &pixel) in chunk.iter().enumerate() {
                        for s in 0..spp {
                            let sample = &samples[c * spp as usize + s as usize];
                            let result = match needs_irradiance(sample) {
                                None => Shaded::default(),
                                Some(hit) => match ctx.lookup(&cache, &params, &hit, &mut scratch, &mut stats) {
                                    Some(r) => Shaded::from_lookup(r),
                                    None => {
                                        let record =
                                            ctx.create(sample, &hit, pixel, s, GatherMode::Crew(crew), &mut stats);
                                        let sh = Shaded::own(&record);
                                        cache.insert(record);
                                        sh
                                    }
                                },
                            };
                            if pass.shade {
                                accumulate(&mut sums, pixel, sample, result);
                            }
                        }
                    }
                }),
                PassKind::Snapshot | PassKind::Reshade => {
                    let spacing = settings.min_pixel_spacing.max(1.0);
                    let (shaded, created) = snapshot_rounds(
                        &ctx,
                        &mut cache,
                        &params,
                        chunk,
                        &samples,
                        spp,
                        spacing,
                        &needs_irradiance,
                        &mut stats,
                    );
                    pass_misses += created;
                    for (i, sh) in shaded.into_iter().enumerate() {
                        let (pixel, sample) = (chunk[i / spp as usize], &samples[i]);
                        if pass.shade {
                            accumulate(&mut sums, pixel, sample, sh);
                        }
                        if let (PassKind::Reshade, Some(hit)) = (pass.kind, needs_irradiance(sample)) {
                            revisit.push((pixel, hit, sh));
                        }
                    }
                }
                PassKind::Shared => {
                    let shared = std::sync::RwLock::new(std::mem::replace(
                        &mut cache,
                        Cache::new(world.bounds, settings.max_error, settings.neighbour_clamp),
                    ));
                    let (results, st) = shared_pass(&ctx, &shared, &params, chunk, &samples, spp, &needs_irradiance);
                    cache = shared.into_inner().unwrap_or_else(|e| e.into_inner());
                    stats.add(&st);
                    for (i, sh) in results {
                        if pass.shade {
                            accumulate(&mut sums, chunk[i / spp as usize], &samples[i], sh);
                        }
                    }
                }
            }
            bar.inc(chunk.len() as u64 / w.max(1) as u64);
        }
        let misses = pass_misses;
        if pass.kind == PassKind::Reshade {
            shading_misses += misses;
            if misses > 0 {
                reshaded_pixels += reshade(&ctx, &cache, &base_params, &revisit, &mut sums, inv_spp, &mut stats);
            }
        }
        if pass.shade {
            shading_visits += pass.pixels.len() as u64;
        } else {
            prepass_visits += pass.pixels.len() as u64;
        }
        per_pass.push(json!({ "pixels": pass.pixels.len(), "shade": pass.shade, "gathers": stats.gathers - gathers_before, "records": cache.len() - len_before }));
    }
    bar.finish_and_clear();
    rays += stats.gather_traced;

    let pixels = sums.iter().map(|s| s.color).collect();
    let direct = sums.iter().map(|s| s.direct).collect();
    let indirect = sums.iter().map(|s| s.indirect).collect();
    let irradiance = sums.iter().map(|s| s.irradiance).collect();
    let counts = sums.iter().map(|s| s.records).collect();
    let one_sided: Vec<f32> = sums
        .iter()
        .map(|s| if s.one_sided_samples > 0 { s.one_sided / s.one_sided_samples as f32 } else { 0.0 })
        .collect();
    let covered = sums.iter().filter(|s| s.one_sided_samples > 0).count();
    let mean_one_sidedness =
        if covered > 0 { one_sided.iter().map(|&v| v as f64).sum::<f64>() / covered as f64 } else { 0.0 };
    let mut film = Film::from_pixels(w, h, pixels);
    if settings.aov {
        film.layers.push(("direct".into(), Aov::Rgb(direct)));
        film.layers.push(("indirect".into(), Aov::Rgb(indirect)));
        film.layers.push(("irradiance".into(), Aov::Rgb(irradiance)));
        film.layers.push(("records".into(), Aov::Scalar(counts)));
        film.layers.push(("one_sidedness".into(), Aov::Scalar(one_sided)));
    }
    let seconds = start.elapsed().as_secs_f64();

    if let Some(path) = &settings.cache_out {
        file::write(path, cache.records(), scene_fp, settings_fp).map_err(|e| RenderError::Setting(e.to_string()))?;
    }
    if let Some(path) = &settings.show_records {
        let bytes = show_records(&film, &world.camera, cache.records());
        write_png_rgb(path, w, h, &bytes).map_err(|e| RenderError::Setting(e.to_string()))?;
    }

    let mut extra = serde_json::Map::new();
    let created = cache.len() - loaded;
    extra.insert("order".into(), json!(order.name()));
    if settings.order == crate::cache::order::OrderKind::Prepass {
        extra.insert("prepass_order".into(), json!(format!("{:?}", settings.prepass_order)));
    }
    extra.insert("interpolate".into(), json!(settings.interpolate));
    extra.insert("passes".into(), json!(passes.len()));
    extra.insert("records_per_pass".into(), serde_json::Value::Array(per_pass));
    extra.insert("prepass_visits".into(), json!(prepass_visits));
    extra.insert("shading_visits".into(), json!(shading_visits));
    extra.insert("shading_misses".into(), json!(shading_misses));
    extra.insert("reshaded_pixels".into(), json!(reshaded_pixels));
    extra.insert("mean_one_sidedness".into(), json!(mean_one_sidedness));
    extra.insert("records".into(), json!(cache.len()));
    extra.insert("records_created".into(), json!(created));
    extra.insert("records_loaded".into(), json!(loaded));
    let (m, nn) = match settings.hemisphere {
        crate::cache::Hemisphere::Stratified => gather::strata(settings.gather_rays),
        crate::cache::Hemisphere::Cosine => (0, settings.gather_rays as usize),
    };
    extra.insert("strata".into(), json!(format!("{m}x{nn}")));
    extra.insert("gather_rays".into(), json!(stats.gather_rays));
    extra.insert("gather_rays_traced".into(), json!(stats.gather_traced));
    extra.insert("gather_seconds".into(), json!(stats.gather_seconds));
    let rate = if stats.gather_seconds > 0.0 { stats.gather_rays as f64 / stats.gather_seconds / 1e6 } else { 0.0 };
    extra.insert("gather_mrays_per_second".into(), json!(rate));
    extra.insert("lookups".into(), json!(stats.lookups));
    let hit_rate = if stats.lookups > 0 { stats.hits as f64 / stats.lookups as f64 } else { 0.0 };
    extra.insert("lookup_hit_rate".into(), json!(hit_rate));
    extra.insert("lookup_seconds".into(), json!(stats.lookup_seconds));
    extra.insert("camera_seconds".into(), json!(camera_seconds));
    let mean_radius = if cache.is_empty() {
        0.0
    } else {
        cache.records().iter().map(|r| r.radius as f64).sum::<f64>() / cache.len() as f64
    };
    extra.insert("mean_record_radius".into(), json!(mean_radius));
    Ok(RenderOutput { film, rays, seconds, threads, extra })
}

/// The image as 8-bit sRGB (clamped, as `Film::write_png`) with each record's projected
/// position drawn as a red pixel.
pub fn show_records(film: &Film, camera: &Camera, records: &[Record]) -> Vec<u8> {
    let mut bytes: Vec<u8> = film.pixels.iter().flat_map(|p| p.to_array().map(srgb_encode)).collect();
    for r in records {
        let Some(q) = camera.project(r.position) else { continue };
        if q.x < 0.0 || q.y < 0.0 || q.x >= film.width as f32 || q.y >= film.height as f32 {
            continue;
        }
        let i = 3 * (q.y as usize * film.width as usize + q.x as usize);
        bytes[i..i + 3].copy_from_slice(&[255, 0, 0]);
    }
    bytes
}
