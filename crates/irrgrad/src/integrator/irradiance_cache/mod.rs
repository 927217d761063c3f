//! The `irradiancecache` integrator: Ward's irradiance cache with Ward & Heckbert gradients
//! for the first diffuse bounce (the data structure is [`crate::cache`]; sections (§) refer to
//! `docs/irradiance-caching.md`).
//!
//! Light split (see [`crate::integrator::transport`]): at a camera hit x0 the radiance is
//! emitted + camera_direct_lighting(x0) + ρ/π·E(x0), with no environment sample at x0 — the
//! environment arrives through gather rays that miss. Camera samples are planned by the
//! adaptive sampling component ([`crate::integrator::adaptive`], as
//! [`Refinements::CACHE`](crate::integrator::adaptive::Refinements::CACHE) says): on pixels
//! where an emitter's outline crosses the image, the emission a camera sample sees is estimated
//! from more sub-pixel positions (the outline correction, mean zero); on edge pixels the direct
//! part of each camera sample averages more sub-pixel positions; on penumbra pixels its lights
//! take more samples. A gather ray carries `incident_radiance(.., bounces − 1,
//! environment_on_miss = true)`, so the cache converges to the path tracer with
//! `max_bounces = bounces`.
//!
//! Each pass of the fill order ([`crate::cache::order`]) is processed in chunks of pixels. In
//! a sequential or shared pass: (1) the chunk's camera hits and direct light, in parallel (they
//! do not depend on the cache); (2) its lookups by the pass's runner (`passes.rs`). In a
//! snapshot pass the chunk's 32×32 pass blocks run side by side, each from its camera samples
//! through its deferral rounds to its pixels' sums on one task (its gathers split over the
//! pool): blocks do not see each other's records before the merge, so no thread waits for
//! another between a block's steps or rounds. Pixels accumulate as they are shaded, so memory
//! is O(pixels) whatever the samples per pixel. A reshade pass (the prepass's shading
//! pass) looks its samples up again after its merge and re-shades those that changed. Every
//! random number comes from a hash of logical indices, so images and records are the same for
//! any thread count (except the shared-cache benchmark arms).
//!
//! With AOVs the film gets `direct`, `indirect` (ρ/π·E at the first hit: the path tracer's
//! `indirect` AOV, since here the environment arrives through E), `irradiance`, `records` and
//! `one_sidedness` (per pixel, the mean over its samples with ≥ 1 contributing record of
//! [`crate::cache::Interpolation::one_sidedness`], §6.3 item 4; 0 where none).
mod cache_file;
mod error;
mod forecast;
mod gather;
mod pass_part;
mod passes;
mod reuse;
mod samples;
mod selection;
mod stats;
mod tiled;

use cache_file::binding;
pub use cache_file::{binding_settings, world_fingerprint};
pub use error::CacheIntegratorError;
pub use forecast::Forecast;
pub use gather::pixel_footprint;
pub use stats::{CacheRender, CacheStats, PassStats, PhaseTime, Utilisation};
pub use tiled::{tile_pixels, NamedBytes, PartFiles, ReadPart, TileStep};

/// The gather of a record at `hit` — `rays` directions of `hemisphere` jittered by `key`,
/// carrying `bounces` bounces — traced on the calling thread (for tests and studies; renders
/// split it over threads with the same result).
pub fn gather_at(
    world: &World,
    hit: &crate::world::SurfaceHit,
    hemisphere: Hemisphere,
    rays: u32,
    bounces: u32,
    key: u64,
) -> crate::cache::gather::GatherSamples {
    gather_adaptive_at(world, hit, hemisphere, rays, 0, bounces, key)
}

/// [`gather_at`] with `adaptive_rays` extra samples spread over the strata (§1.4).
pub fn gather_adaptive_at(
    world: &World,
    hit: &crate::world::SurfaceHit,
    hemisphere: Hemisphere,
    rays: u32,
    adaptive_rays: u32,
    bounces: u32,
    key: u64,
) -> crate::cache::gather::GatherSamples {
    let plan =
        crate::cache::gather::GatherPlan::new(hit.normal, hemisphere, rays, key).with_adaptive_rays(adaptive_rays);
    let busy = std::sync::Arc::new(gather::BusyClock::default());
    let job = gather::GatherJob { world, plan, hit: *hit, bounces, extras: None, busy: busy.clone() };
    gather::trace_gather(&job, gather::GatherThreads::Serial)
}

use super::adaptive::{AdaptiveSampling, PixelState};
use super::next_event::camera_direct_lighting_times;
use super::transport::{follow_chain, ChainDepth};
use super::{Integrator, IntegratorError, IntegratorKind, RenderOptions, RenderOutput};
use crate::cache::order::{sort_by_block, OrderKind, Pass, PassKind};
use crate::cache::{file, Cache, CacheSettings, FrameFallback, Hemisphere, LookupParams, Record};
use crate::camera::Camera;
use crate::exec::{camera_ray, camera_sample, progress_bar, thread_pool, Pixel, PixelSample};
use crate::film::{srgb_bytes, write_bytes, write_png_rgb, Aov, Film};
use crate::scene::IntegratorDesc;
use crate::tile::PixelBounds;
use crate::world::World;
use cache_file::read_cache_file;
use forecast::{PilotSetup, PilotTime};
use glam::Vec3;
use irrgrad_math::declare_settings;
use irrgrad_math::sampler::Sampler;
use irrgrad_math::settings::{Kind, Parameters, Spec};
use pass_part::{ImageInProgress, PassRun};
use passes::Context;
use rayon::prelude::*;
use samples::{CameraHit, PixelSum};
use std::time::Instant;

const fn path_setting(name: &'static str, help: &'static str) -> Spec {
    Spec { name, scene_keys: &[], kind: Kind::Path, default: "", value_name: "FILE", help, binds_cache: false }
}

declare_settings! {
    /// The cache integrator's files.
    pub struct CacheFiles {
        /// Records to start from (a file written with `cache_out` for this scene and settings).
        cache_in: Option<std::path::PathBuf> = path_setting("cache-in", "Start from the records in this cache file"),
        /// Where to write every record at the end.
        cache_out: Option<std::path::PathBuf> = path_setting("cache-out", "Write every record to this cache file"),
        /// A PNG of the image with each record drawn as a red dot.
        show_records: Option<std::path::PathBuf> =
            path_setting("show-records", "Write a PNG of the image with each record drawn as a red dot"),
    }
}

/// Ward's irradiance cache as an integrator.
#[derive(Clone, Debug, PartialEq)]
pub struct IrradianceCacheIntegrator {
    pub settings: CacheSettings,
    pub files: CacheFiles,
}

impl IrradianceCacheIntegrator {
    /// Reads the cache settings and files from `params`; notes about the settings (gradients
    /// turned off) go to `notes`.
    pub fn create(params: &Parameters, _: &IntegratorDesc, notes: &mut Vec<String>) -> Result<Self, IntegratorError> {
        let (settings, note) = CacheSettings::read(params)?;
        notes.extend(note);
        Ok(IrradianceCacheIntegrator { settings, files: CacheFiles::from_parameters(params)? })
    }

    /// The cache as the scene's integrator directive (when it names `irradiancecache`) and the
    /// command line's `flags` set it, with the warnings [`crate::integrator::create`] gives.
    pub fn from_scene(
        scene: &IntegratorDesc,
        flags: &[(String, String)],
    ) -> Result<(IrradianceCacheIntegrator, Vec<String>), IntegratorError> {
        let what = "integrator \"irradiancecache\"";
        let params = super::parameters(IntegratorKind::IrradianceCache, scene, flags, what);
        let mut notes = Vec::new();
        let integrator = IrradianceCacheIntegrator::create(&params, scene, &mut notes)?;
        let mut warnings = params.unused();
        warnings.extend(notes);
        Ok((integrator, warnings))
    }

    /// The cache without files, with these settings.
    pub fn new(settings: CacheSettings) -> IrradianceCacheIntegrator {
        IrradianceCacheIntegrator { settings, files: CacheFiles::default() }
    }
}

impl Integrator for IrradianceCacheIntegrator {
    fn name(&self) -> &'static str {
        "irradiancecache"
    }
    fn bounces(&self) -> u32 {
        self.settings.bounces
    }

    fn render(&self, world: &World, opts: &RenderOptions) -> Result<RenderOutput, IntegratorError> {
        self.render_with_stats(world, opts).map(CacheRender::into_output)
    }
}

impl IrradianceCacheIntegrator {
    /// [`Integrator::render`], with the cache's figures (records, lookups, passes, busy
    /// threads, …) typed.
    pub fn render_with_stats(&self, world: &World, opts: &RenderOptions) -> Result<CacheRender, IntegratorError> {
        self.settings.validate()?;
        if opts.spp == 0 {
            return Err(IntegratorError::NoSamples);
        }
        let pool = thread_pool(opts.threads)?;
        let threads = pool.current_num_threads();
        pool.install(|| self.render_in_pool(world, opts, threads))
    }
}

/// What a pass's camera samples take: the sampler, the image's adaptive sampling (edge,
/// outline and penumbra pixels), whether they are shaded (direct light) and how far they follow
/// specular chains.
#[derive(Clone, Copy)]
pub(super) struct CameraSampling<'a> {
    sampler: Sampler,
    adaptive: &'a AdaptiveSampling,
    shade: bool,
    depth: ChainDepth,
}

/// Traces the `spp` camera samples of each of `pixels` in parallel into `out` (resized to
/// them, in order). Returns the rays traced and the busy thread-seconds. Camera rays follow
/// specular chains to their first diffuse hit ([`follow_chain`]).
fn trace_camera(world: &World, how: CameraSampling, pixels: &[u32], spp: u32, out: &mut Vec<CameraHit>) -> (u64, f64) {
    /// Pixels a task traces.
    const PIXELS: usize = 64;
    let placeholder = CameraHit {
        raster: glam::Vec2::ZERO,
        hit: None,
        base: Vec3::ZERO,
        weight: Vec3::ZERO,
        filter_weight: 1.0,
        base_is_mean: false,
    };
    // Every slot is written below: only memory the buffer lacks is filled first.
    out.truncate(pixels.len() * spp as usize);
    out.resize(pixels.len() * spp as usize, placeholder);
    let w = world.camera.width();
    let parts: Vec<(u64, f64)> = out
        .par_chunks_mut(PIXELS * spp as usize)
        .zip(pixels.par_chunks(PIXELS))
        .map(|(out, chunk)| {
            let start = Instant::now();
            let mut tracer = world.tracer();
            for (slot, sample) in out.iter_mut().zip(pixel_samples(chunk, spp, w)) {
                *slot = camera_hit(&mut tracer, how, sample);
            }
            (tracer.rays, start.elapsed().as_secs_f64())
        })
        .collect();
    (parts.iter().map(|p| p.0).sum(), parts.iter().map(|p| p.1).sum())
}

/// The `spp` camera samples of each of `pixels` (of an image `width` wide), pixel by pixel.
fn pixel_samples(pixels: &[u32], spp: u32, width: u32) -> impl Iterator<Item = PixelSample> + '_ {
    pixels.iter().flat_map(move |&pixel| {
        (0..spp).map(move |index| PixelSample { pixel: Pixel::of_index(pixel, width), index, spp })
    })
}

/// [`trace_camera`] on the calling thread alone (one block of a snapshot pass, whose blocks
/// run side by side): the samples, in order, and the rays traced.
fn trace_camera_serial(world: &World, how: CameraSampling, pixels: &[u32], spp: u32) -> (Vec<CameraHit>, u64) {
    let mut tracer = world.tracer();
    let samples = pixel_samples(pixels, spp, world.camera.width()).map(|s| camera_hit(&mut tracer, how, s)).collect();
    (samples, tracer.rays)
}

/// Camera sample `sample`: its first diffuse hit and, if `how.shade`, its direct light
/// ([`trace_camera`]); as the adaptive sampling plans the pixel ([`AdaptiveSampling::plan`]),
/// on an edge pixel that direct light is the mean over the sample's own position and its share
/// of the pixel's extra ones ([`AdaptiveSampling::edge_direct_lighting`]), on an outline pixel
/// its emission is corrected, on a penumbra pixel its lights take more samples. A pure
/// function of its arguments: its pixel state is its own ([`Refinements::CACHE`](super::adaptive::Refinements::CACHE)).
fn camera_hit(tracer: &mut crate::world::Tracer, how: CameraSampling, sample: PixelSample) -> CameraHit {
    let world = tracer.world;
    let spp = sample.spp;
    let plan = how.adaptive.plan(sample.pixel, spp);
    let mut state = PixelState::outside_pixel();
    how.adaptive.begin_pixel(&mut state, &plan);
    let (raster, mut stream) = camera_sample(world, how.sampler, sample);
    let filter = &world.pixel_filter;
    let filter_weight = filter.weight_at(raster - sample.pixel.corner());
    let ray = camera_ray(world, raster, &stream);
    let chain = follow_chain(tracer, &mut state, &ray, how.depth.max_specular, how.depth.bounces, &mut stream);
    let mut base = match &chain.hit {
        None => chain.radiance,
        Some(hit) if how.shade => {
            let direct = camera_direct_lighting_times(tracer, &mut state, hit, &mut stream, plan.light_factor);
            chain.radiance + chain.weight * direct
        }
        Some(_) => Vec3::ZERO,
    };
    if how.shade {
        base += how.adaptive.outline_term(tracer, &plan, sample, raster);
        if plan.supersampled {
            let mut positions = how.adaptive.edge_direct_lighting(tracer, &mut state, sample, &plan, how.depth);
            // Like each of the extra positions, the own one's direct part is clamped as a
            // camera ray of its own (the sample's whole value is clamped again when summed).
            positions.add(filter_weight, world.sample_clamp.apply(base));
            base = positions.mean(filter);
        }
    }
    let base_is_mean = how.shade && plan.supersampled;
    CameraHit { raster, hit: chain.hit, base, weight: chain.weight, filter_weight, base_is_mean }
}

/// Camera sample `index`'s share of its pixel (of `spp`) in the cache's pixel sums: 1/spp, or
/// under a filter with negative lobes its share of the pixel's mean
/// ([`crate::pixel_filter::PixelMean::share`]), as the pass that shaded it summed it (the
/// weights follow from the samples' positions alone).
pub(super) fn sample_share(world: &World, sampler: Sampler, pixel: Pixel, index: u32, spp: u32) -> f32 {
    let filter = &world.pixel_filter;
    if !filter.is_signed() {
        return 1.0 / spp as f32;
    }
    let weights: Vec<f32> = (0..spp)
        .map(|s| {
            let (raster, _) = camera_sample(world, sampler, PixelSample { pixel, index: s, spp });
            filter.weight_at(raster - pixel.corner())
        })
        .collect();
    filter.mean_of(weights.iter().copied()).share(weights[index as usize])
}

/// `pixels` of `pass` in the order a pass runs them: a snapshot pass's block by block (raster
/// order inside each block, §4.6), the others' as listed.
fn run_order(pass: &Pass, mut pixels: Vec<u32>, width: u32) -> Vec<u32> {
    if matches!(pass.kind, PassKind::Snapshot | PassKind::Reshade) {
        sort_by_block(&mut pixels, width);
    }
    pixels
}

/// Checks that every pixel is inside the image and shaded by exactly one pass.
fn check_passes(passes: &[Pass], w: u32, h: u32, order: &'static str) -> Result<(), IntegratorError> {
    let mut shaded = vec![0u8; (w * h) as usize];
    for pass in passes {
        for &p in &pass.pixels {
            let Some(count) = shaded.get_mut(p as usize) else {
                let message = format!("lists pixel {p} outside the image");
                return Err(CacheIntegratorError::FillOrder { order, message }.into());
            };
            if pass.shade {
                *count = count.saturating_add(1);
            }
        }
    }
    match shaded.iter().position(|&c| c != 1) {
        Some(p) => {
            let message = format!("shades pixel {p} {} times (must be once)", shaded[p]);
            Err(CacheIntegratorError::FillOrder { order, message }.into())
        }
        None => Ok(()),
    }
}

impl IrradianceCacheIntegrator {
    /// The records to start from: `cache_in`'s, else none.
    fn initial_cache(&self, world: &World) -> Result<Cache, IntegratorError> {
        let s = &self.settings;
        let Some(path) = &self.files.cache_in else {
            return Ok(Cache::new(world.bounds, s.max_error, s.neighbour_clamp));
        };
        let name = path.display().to_string();
        let data =
            read_cache_file(path).map_err(|source| CacheIntegratorError::CacheRead { path: name.clone(), source })?;
        let records = file::decode(&data, &name, &binding(s, world)).map_err(CacheIntegratorError::from)?;
        Ok(Cache::from_records(world.bounds, s.max_error, s.neighbour_clamp, records))
    }

    /// The passes of the fill order over the image, or over `crop` (the records then come from
    /// the tile alone).
    pub fn passes(&self, world: &World, crop: Option<PixelBounds>) -> Result<Vec<Pass>, IntegratorError> {
        let (w, h) = (world.camera.width(), world.camera.height());
        let order = self.settings.fill_order();
        let mut passes = order.passes(w, h);
        check_passes(&passes, w, h, order.name())?;
        if let Some(bounds) = crop {
            passes.iter_mut().for_each(|p| p.pixels.retain(|&i| bounds.contains(i % w, i / w)));
        }
        Ok(passes)
    }

    fn render_in_pool(
        &self,
        world: &World,
        opts: &RenderOptions,
        threads: usize,
    ) -> Result<CacheRender, IntegratorError> {
        let settings = &self.settings;
        let start = Instant::now();
        let (w, h, spp) = (world.camera.width(), world.camera.height(), opts.spp);
        let passes = self.passes(world, opts.crop)?;
        let mut cache = self.initial_cache(world)?;
        let loaded = cache.len();
        let mut ctx = Context::new(world, settings, opts.sampler, opts.adaptive);
        let forecast = self.forecast_frame(&mut ctx, spp);
        let base_params = LookupParams::new(settings);
        let rows = passes.iter().map(|p| p.pixels.len() as u64).sum::<u64>() / w.max(1) as u64;
        let bar = progress_bar(rows, opts.progress, "irradiance cache");
        let selection = settings.pixel_selection && settings.order == OrderKind::Psr;
        let mut frame = ImageInProgress::new((w * h) as usize, selection, settings.fill_order().name());
        frame.add_forecast(forecast);
        // The edge mask's corner rays are camera rays.
        let mask = ctx.adaptive.mask.cost;
        frame.phases.camera.add(mask.wall_seconds, mask.busy_thread_seconds);
        for pass in &passes {
            let params = base_params.scaled(pass.error_scale);
            let pixels = run_order(pass, pass.pixels.clone(), w);
            let run = PassRun { pass, pixels: &pixels, params: &params, spp, threads, earlier: frame.earlier() };
            let part = run.run(&ctx, &mut cache, &bar);
            frame.apply(&ctx, &mut cache, pass, part);
        }
        bar.finish_and_clear();
        let film = self.finish(world, opts, &mut frame, &cache, loaded)?;
        let seconds = start.elapsed().as_secs_f64();
        let mut stats = frame.stats;
        stats.utilisation = Some(frame.phases.utilisation(threads, seconds));
        Ok(CacheRender {
            output: RenderOutput { film, rays: frame.rays, seconds, threads, details: Default::default() },
            stats,
        })
    }

    /// The frame's forecast (§3.11), when the settings ask for one and no cache file is read;
    /// it sets whether `ctx`'s frame takes its irradiance from bounce rays. A pure function of
    /// the scene, the image and the settings: every tile of a farm decides alike.
    fn forecast_frame(&self, ctx: &mut Context, spp: u32) -> Option<(Forecast, PilotTime)> {
        let s = &self.settings;
        if s.frame_fallback == FrameFallback::Off
            || s.fallback_rays == 0
            || !s.interpolate
            || self.files.cache_in.is_some()
        {
            return None;
        }
        let setup =
            PilotSetup { world: ctx.world, settings: s, sampler: ctx.sampler, camera: ctx.camera_sampling(true) };
        let (mut f, time) = forecast::forecast(setup, spp);
        f.bounce_sampling |= s.frame_fallback == FrameFallback::On;
        ctx.bounce_frame = f.bounce_sampling.then_some(f.bounce_rays_per_sample);
        Some((f, time))
    }

    /// The film of a frame whose passes are all applied (cropped to `opts.crop`), with the
    /// files asked for written and the frame's statistics completed; `loaded` records came from
    /// `cache_in`.
    pub(super) fn finish(
        &self,
        world: &World,
        opts: &RenderOptions,
        frame: &mut ImageInProgress,
        cache: &Cache,
        loaded: usize,
    ) -> Result<Film, IntegratorError> {
        let settings = &self.settings;
        let (w, h) = (world.camera.width(), world.camera.height());
        let counters = frame.counters;
        frame.rays += counters.gather_traced;
        let (film, mean_one_sidedness) = film_of(&frame.sums, w, h, opts.aov);
        self.write_files(world, &film, cache.records())?;
        let film = match opts.crop {
            Some(bounds) => film.cropped(bounds),
            None => film,
        };
        let stats = &mut frame.stats;
        stats.prepass_order = (settings.order == OrderKind::Prepass).then(|| format!("{:?}", settings.prepass_order));
        stats.interpolate = settings.interpolate;
        stats.passes = stats.records_per_pass.len();
        stats.mean_one_sidedness = mean_one_sidedness;
        stats.records = cache.len();
        stats.records_created = cache.len() - loaded;
        stats.records_loaded = loaded;
        stats.records_per_pixel = cache.len() as f64 / (film.width as f64 * film.height as f64).max(1.0);
        let (m, n) = match settings.hemisphere {
            Hemisphere::Stratified => crate::cache::gather::strata(settings.gather_rays),
            Hemisphere::Cosine => (0, settings.gather_rays as usize),
        };
        stats.strata = format!("{m}x{n}");
        stats.gather_rays = counters.gather_rays;
        stats.gather_rays_traced = counters.gather_traced;
        stats.gather_seconds = counters.gather_busy_seconds;
        stats.gather_mrays_per_second = if counters.gather_busy_seconds > 0.0 {
            counters.gather_traced as f64 / counters.gather_busy_seconds / 1e6
        } else {
            0.0
        };
        stats.footprint_reduced_records = counters.reduced;
        stats.footprint_pilot_rays = counters.pilot_rays;
        (stats.fallback_samples, stats.fallback_rays) = (counters.fallbacks, counters.fallback_rays);
        stats.crowded_misses = counters.crowded;
        stats.lookups = counters.lookups;
        stats.lookup_hit_rate = if counters.lookups > 0 { counters.hits as f64 / counters.lookups as f64 } else { 0.0 };
        stats.bounded_lookup_rate =
            if counters.lookups > 0 { counters.bounded as f64 / counters.lookups as f64 } else { 0.0 };
        stats.lookup_seconds = counters.lookup_seconds;
        let selection = !frame.surfaces.is_empty();
        stats.selected_pixels = selection.then_some(frame.selected_pixels);
        stats.mean_record_radius = if cache.is_empty() {
            0.0
        } else {
            cache.records().iter().map(|r| r.radius as f64).sum::<f64>() / cache.len() as f64
        };
        Ok(film)
    }

    /// Writes `cache_out` and `show_records` when asked.
    fn write_files(&self, world: &World, film: &Film, records: &[Record]) -> Result<(), IntegratorError> {
        if let Some(path) = &self.files.cache_out {
            write_bytes(path, &file::encode(records, &binding(&self.settings, world)))?;
        }
        if let Some(path) = &self.files.show_records {
            write_png_rgb(path, film.width, film.height, &show_records(film, &world.camera, records))?;
        }
        Ok(())
    }
}

/// The film of the pixel sums (with the AOV layers when asked) and the mean one-sidedness.
fn film_of(sums: &[PixelSum], w: u32, h: u32, aov: bool) -> (Film, f64) {
    let one_sided: Vec<f32> = sums
        .iter()
        .map(|s| if s.one_sided_samples > 0 { s.one_sided / s.one_sided_samples as f32 } else { 0.0 })
        .collect();
    let covered = sums.iter().filter(|s| s.one_sided_samples > 0).count();
    let mean_one_sidedness =
        if covered > 0 { one_sided.iter().map(|&v| v as f64).sum::<f64>() / covered as f64 } else { 0.0 };
    let mut film = Film::from_pixels(w, h, sums.iter().map(|s| s.color).collect());
    if aov {
        film.layers.push(("direct".into(), Aov::Rgb(sums.iter().map(|s| s.direct).collect())));
        film.layers.push(("indirect".into(), Aov::Rgb(sums.iter().map(|s| s.indirect).collect())));
        film.layers.push(("irradiance".into(), Aov::Rgb(sums.iter().map(|s| s.irradiance).collect())));
        film.layers.push(("records".into(), Aov::Scalar(sums.iter().map(|s| s.records).collect())));
        film.layers.push(("one_sidedness".into(), Aov::Scalar(one_sided)));
    }
    (film, mean_one_sidedness)
}

/// The image as 8-bit sRGB (clamped, as `Film::write_png`) with each record's projected
/// position drawn as a red pixel.
pub fn show_records(film: &Film, camera: &Camera, records: &[Record]) -> Vec<u8> {
    let mut bytes = srgb_bytes(&film.pixels);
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
