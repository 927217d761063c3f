//! Tracing a record's gather: the cache's [`GatherPlan`] makes the directions, this traces
//! them with the path tracer's transport and hands the radiance back to the cache.
use super::samples::RecordSite;
use crate::cache::gather::{gather_key, ExtraSample, GatherPlan, GatherSamples, StratumResult};
use crate::cache::gradients::harmonic_mean_distance;
use crate::cache::record::{make_record, Footprint};
use crate::cache::{CacheSettings, Hemisphere, Record};
use crate::camera::Camera;
use crate::embree::Ray;
use crate::exec::crew::{Crew, CrewJob, CHUNK as CREW_CHUNK};
use crate::integrator::pixel_state::PixelState;
use crate::integrator::transport::{incident_radiance, incident_radiance_at};
use crate::world::{SurfaceHit, Tracer, World};
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::{hash3, Sampler, Stream};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Thread time spent on a gather (tracing its items, summed over every thread that traced some,
/// and making its record).
#[derive(Debug, Default)]
pub struct BusyClock(AtomicU64);

impl BusyClock {
    /// Adds the time since `start`.
    fn add_since(&self, start: Instant) {
        self.0.fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    pub fn seconds(&self) -> f64 {
        self.0.load(Ordering::Relaxed) as f64 * 1e-9
    }
}

/// One record's gather at a hit: a pure function of the plan and the stratum index (and, for
/// the adaptive extras, of the extra's key), whichever thread traces it.
#[derive(Clone)]
pub struct GatherJob<'a> {
    pub world: &'a World,
    pub plan: GatherPlan,
    pub hit: SurfaceHit,
    /// Bounces the irradiance carries (gather rays see `bounces − 1` more).
    pub bounces: u32,
    /// `None`: the first pass (one sample per stratum); else the adaptive extras (§1.4).
    pub extras: Option<Arc<[ExtraSample]>>,
    /// Where the threads add the time they spent tracing.
    pub busy: Arc<BusyClock>,
}

impl GatherJob<'_> {
    /// Item `i`'s direction and stream: stratum `i`, or the `i`-th extra.
    fn item(&self, i: usize) -> (Vec3, Stream) {
        match &self.extras {
            None => self.plan.direction(i),
            Some(extras) => self.plan.extra_direction(extras[i]),
        }
    }
}

/// Where every gather ray of `hit` starts: [`SurfaceHit::spawn`] of any direction above the
/// geometric surface (the only ones traced), computed once for all of them.
fn gather_origin(hit: &SurfaceHit) -> Vec3 {
    hit.spawn(hit.geometric_normal)
}

/// Traces direction `w` from `hit` (its rays leaving `origin`, [`gather_origin`]) with
/// `stream`: incident radiance with `bounces − 1` further bounces and the environment on a
/// miss. A gather ray belongs to no pixel's camera samples: its vertices keep no light
/// importances ([`PixelState::outside_pixel`]).
fn trace_direction(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    origin: Vec3,
    bounces: u32,
    (w, mut stream): (Vec3, Stream),
) -> StratumResult {
    let before = tracer.rays;
    if w.dot(hit.geometric_normal) <= 0.0 {
        // Below the geometric surface (shading normals): no light, as in the path tracer; the
        // stratum is left out of the radius and ∇_t (§1.1).
        return StratumResult { radiance: Vec3::ZERO, inv_distance: 0.0, direction: w, rays: 0, below_surface: true };
    }
    let ray = Ray::new(origin, w);
    let (l, dist) = incident_radiance(tracer, pixel, &ray, bounces.saturating_sub(1), true, &mut stream);
    StratumResult {
        radiance: l,
        inv_distance: inverse_distance(dist),
        direction: w,
        rays: tracer.rays - before,
        below_surface: false,
    }
}

/// 1 / `dist` for a hit's distance, 0 for a miss (infinite distance).
fn inverse_distance(dist: f32) -> f32 {
    if dist.is_finite() && dist > 0.0 {
        1.0 / dist
    } else {
        0.0
    }
}

/// Gather rays whose first hits Embree finds as one packet ([`Tracer::closest_hits16`]): a
/// record's rays leave one point, and Embree traces a packet of them faster than one by one
/// (docs/results/2026-12-25-gather-packets.md).
const PACKET: usize = 16;

// Every split of a gather over threads falls between packets, so the packets, and with them the
// hits, are the same for any thread count.
const _: () = assert!(CREW_CHUNK % PACKET == 0);

impl CrewJob for GatherJob<'_> {
    type Item = StratumResult;
    fn count(&self) -> usize {
        self.extras.as_ref().map_or(self.plan.count(), |e| e.len())
    }
    /// Items `range` in order: their directions, then the first hits of each block of
    /// [`PACKET`] items (aligned on the item index) as one Embree packet, the packets one after
    /// another, then each hit shaded and traced on as [`trace_direction`] traces it.
    fn trace_range(&self, range: Range<usize>, out: &mut Vec<StratumResult>) {
        debug_assert_eq!(range.start % PACKET, 0, "a split between packets");
        let start = Instant::now();
        let mut tracer = self.world.tracer();
        let origin = gather_origin(&self.hit);
        let first = out.len();
        let (mut rays, mut streams) = (Vec::with_capacity(range.len()), Vec::with_capacity(range.len()));
        out.extend(range.map(|i| {
            let (w, stream) = self.item(i);
            // Below the geometric surface (shading normals): no light, as in the path tracer;
            // the stratum is left out of the radius and ∇_t (§1.1). The rest are traced.
            let below_surface = w.dot(self.hit.geometric_normal) <= 0.0;
            if !below_surface {
                rays.push(Ray::new(origin, w));
                streams.push(stream);
            }
            StratumResult { radiance: Vec3::ZERO, inv_distance: 0.0, direction: w, rays: 0, below_surface }
        }));
        let mut hits = Vec::with_capacity(rays.len());
        for block in out[first..].chunks(PACKET) {
            let lanes = hits.len()..hits.len() + block.iter().filter(|r| !r.below_surface).count();
            hits.extend_from_slice(&tracer.closest_hits16(&rays[lanes.clone()])[..lanes.len()]);
        }
        let (pixel, bounces) = (&mut PixelState::outside_pixel(), self.bounces.saturating_sub(1));
        let traced = out[first..].iter_mut().filter(|r| !r.below_surface);
        for (result, ((ray, hit), stream)) in traced.zip(rays.iter().zip(&hits).zip(&mut streams)) {
            let before = tracer.rays;
            let (l, dist) = incident_radiance_at(&mut tracer, pixel, ray, hit.as_ref(), bounces, true, stream);
            result.radiance = l;
            result.inv_distance = inverse_distance(dist);
            // The first hit's ray was counted with its packet.
            result.rays = tracer.rays - before + 1;
        }
        self.busy.add_since(start);
    }
}

/// Which threads trace one record's gather (the result is the same for every choice).
#[derive(Clone, Copy)]
pub enum GatherThreads<'c, 'w> {
    /// The spinning helper crew of a sequential pass.
    Crew(&'c Crew<'c, GatherJob<'w>>),
    /// The calling thread alone (many gathers run side by side).
    Serial,
    /// Strata split over the current rayon pool in blocks (gathers side by side share it).
    Rayon,
}

/// Traces every item of `job` on `threads`, in order.
fn trace_items<'w>(job: &GatherJob<'w>, threads: GatherThreads<'_, 'w>) -> Vec<StratumResult> {
    let count = job.count();
    match threads {
        GatherThreads::Crew(crew) => crew.run(job),
        GatherThreads::Serial => {
            let mut out = Vec::with_capacity(count);
            job.trace_range(0..count, &mut out);
            out
        }
        GatherThreads::Rayon => {
            // A few blocks per thread (at least 32 items each, whole packets), so that the
            // threads stay balanced when several gathers run side by side.
            let per = count.div_ceil(4 * rayon::current_num_threads()).max(32).next_multiple_of(PACKET);
            let blocks = count.div_ceil(per).max(1);
            let parts: Vec<Vec<StratumResult>> = (0..blocks)
                .into_par_iter()
                .with_max_len(1)
                .map(|b| {
                    let mut part = Vec::with_capacity(per);
                    job.trace_range(b * per..((b + 1) * per).min(count), &mut part);
                    part
                })
                .collect();
            let mut out = Vec::with_capacity(count);
            parts.iter().for_each(|part| out.extend_from_slice(part));
            out
        }
    }
}

/// Traces every stratum of `job` on `threads`, then the adaptive extras the plan picks from
/// those results (§1.4), and returns the per-stratum means in stratum order.
pub fn trace_gather<'w>(job: &GatherJob<'w>, threads: GatherThreads<'_, 'w>) -> GatherSamples {
    let first = trace_items(job, threads);
    trace_extras(job, first, threads)
}

/// The adaptive extras `job`'s plan picks from its first pass's results `first` (§1.4), traced
/// on `threads`, and the per-stratum means in stratum order.
fn trace_extras<'w>(job: &GatherJob<'w>, first: Vec<StratumResult>, threads: GatherThreads<'_, 'w>) -> GatherSamples {
    let start = Instant::now();
    let extras: Arc<[ExtraSample]> = job.plan.extra_samples(&first).into();
    job.busy.add_since(start);
    if extras.is_empty() {
        let start = Instant::now();
        let samples = job.plan.assemble(first, &[]);
        job.busy.add_since(start);
        return samples;
    }
    let extra_job = GatherJob { extras: Some(extras.clone()), ..job.clone() };
    // A crew's second rendezvous waits for every helper to wake up, which on a loaded machine
    // costs more than a few extras (measured: scanline 1.7× slower with 128 of them through the
    // crew); the calling thread traces a small batch itself (same results either way).
    let threads = match threads {
        GatherThreads::Crew(_) if 2 * extras.len() < first.len() => GatherThreads::Serial,
        t => t,
    };
    let results = trace_items(&extra_job, threads);
    let start = Instant::now();
    let paired: Vec<(ExtraSample, StratumResult)> = extras.iter().copied().zip(results).collect();
    let samples = job.plan.assemble(first, &paired);
    job.busy.add_since(start);
    samples
}

/// World-space size of one pixel on the tangent plane at `hit` (Tabellion & Lamorlette 2004:
/// neighbouring pixel rays intersected with the tangent plane, √|Δx × Δy|; §3.2.4 of
/// `docs/irradiance-caching.md`), capped at 16× the frontal footprint for grazing views.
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

/// Counters of the lookups and gathers of a render (summed over threads).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Counters {
    pub lookups: u64,
    pub hits: u64,
    /// Hits that only the spacing bound found (cache §3.8).
    pub bounded: u64,
    pub gathers: u64,
    pub gather_rays: u64,
    pub gather_traced: u64,
    /// Wall seconds of the gathers, each timed on the thread that started it.
    pub gather_seconds: f64,
    /// Thread-seconds spent tracing gathers (a gather split over threads counts each thread).
    pub gather_busy_seconds: f64,
    /// Thread-seconds of the lookups, gathers they start excluded (timed per batch of lookups).
    pub lookup_seconds: f64,
    /// Records gathered with fewer rays, their footprint being below the minimum spacing (§3.9).
    pub reduced: u64,
    /// Directions of pilot gathers set aside for a full gather (large footprints, §3.9).
    pub pilot_rays: u64,
    /// Misses whose irradiance came from a few bounce rays instead of a record (§3.10).
    pub fallbacks: u64,
    /// Bounce directions of those estimates (their traced rays are in `gather_traced`).
    pub fallback_rays: u64,
    /// Misses that §3.9's crowding sign marked (their probe rays are in `gather_traced`).
    pub crowded: u64,
}

impl Counters {
    pub fn add(&mut self, o: &Counters) {
        self.lookups += o.lookups;
        self.hits += o.hits;
        self.bounded += o.bounded;
        self.gathers += o.gathers;
        self.gather_rays += o.gather_rays;
        self.gather_traced += o.gather_traced;
        self.gather_seconds += o.gather_seconds;
        self.gather_busy_seconds += o.gather_busy_seconds;
        self.lookup_seconds += o.lookup_seconds;
        self.reduced += o.reduced;
        self.pilot_rays += o.pilot_rays;
        self.fallbacks += o.fallbacks;
        self.fallback_rays += o.fallback_rays;
        self.crowded += o.crowded;
    }
}

/// Makes a new record at `site` (the hit of a camera sample): gathers with `threads` (fewer
/// rays where the record's footprint is below the minimum spacing, §3.9), then the cache's
/// [`make_record`] (`diagonal`: the scene's, the largest radius).
pub fn create_record<'w>(
    world: &'w World,
    settings: &CacheSettings,
    sampler: Sampler,
    diagonal: f32,
    site: &RecordSite,
    threads: GatherThreads<'_, 'w>,
    counters: &mut Counters,
) -> Record {
    let RecordSite { raster, hit, pixel, sample, refused } = *site;
    let hit = &hit;
    let t0 = Instant::now();
    let busy = Arc::new(BusyClock::default());
    let key = gather_key(pixel as u64, sample as u64);
    let footprint = pixel_footprint(&world.camera, raster, hit);
    let plan = |rays: u32, adaptive: u32| {
        GatherPlan::new(hit.normal, settings.hemisphere, rays, key).with_adaptive_rays(adaptive).with_sampler(sampler)
    };
    let job = |plan: GatherPlan| GatherJob {
        world,
        plan,
        hit: *hit,
        bounces: settings.bounces,
        extras: None,
        busy: busy.clone(),
    };
    // §3.9: where the lookup refused records within the minimum spacing (reuse is failing) and
    // the footprint is small, a pilot gather sizes the record's rays.
    let reduce = refused > 0 && settings.footprint_rays > 0 && settings.footprint_rays < settings.gather_rays;
    let samples = match footprint.filter(|_| reduce) {
        Some(Footprint(f)) => {
            let pilot = job(plan(settings.footprint_rays, 0));
            let first = trace_items(&pilot, threads);
            let radius = harmonic_mean_distance(&pilot.plan.assemble(first.clone(), &[]));
            match footprint_rays(settings, radius, f) {
                Some(total) => {
                    // The pilot is the record's first pass; the rest of its share are adaptive
                    // extras over the pilot's strata (§1.4), so no pilot ray is wasted.
                    counters.reduced += 1;
                    let extra = total.saturating_sub(pilot.plan.count() as u32);
                    let reduced = GatherJob { plan: pilot.plan.with_adaptive_rays(extra), ..pilot };
                    trace_extras(&reduced, first, threads)
                }
                None => {
                    // A large footprint: the full gather, as without the pilot.
                    counters.pilot_rays += first.len() as u64;
                    counters.gather_rays += first.len() as u64;
                    counters.gather_traced += first.iter().map(|r| r.rays).sum::<u64>();
                    trace_gather(&job(plan(settings.gather_rays, settings.adaptive_rays)), threads)
                }
            }
        }
        None => trace_gather(&job(plan(settings.gather_rays, settings.adaptive_rays)), threads),
    };
    let t_record = Instant::now();
    let record = make_record(&samples, hit.position, hit.normal, settings, footprint, diagonal);
    busy.add_since(t_record);
    counters.gathers += 1;
    counters.gather_rays += samples.gather_rays;
    counters.gather_traced += samples.rays_traced;
    counters.gather_seconds += t0.elapsed().as_secs_f64();
    counters.gather_busy_seconds += busy.seconds();
    record
}

/// Domain constant of the fallback estimates' streams (§3.10).
const FALLBACK_DOMAIN: u64 = 0xfa11_bac4_d1e5_5eed;

/// The irradiance at camera sample `raster`'s `hit` estimated as the path tracer would (§3.10):
/// E = π/n · Σ L(ω_k) over n = `rays` cosine-weighted directions (stratified M×N from 3 rays
/// on, as a record's gather), each carrying the cache's `bounces − 1` further bounces. No
/// record is made. The key is a hash of the sample's raster position (a function of pixel and
/// sample alone), so the value is the same in every pass that looks the sample up.
pub fn fallback_irradiance(
    world: &World,
    settings: &CacheSettings,
    rays: u32,
    sampler: Sampler,
    raster: Vec2,
    hit: &SurfaceHit,
    counters: &mut Counters,
) -> Vec3 {
    let hemisphere = if rays >= 3 { settings.hemisphere } else { Hemisphere::Cosine };
    let key = hash3(FALLBACK_DOMAIN, raster.x.to_bits() as u64, raster.y.to_bits() as u64);
    let plan = GatherPlan::new(hit.normal, hemisphere, rays, key).with_sampler(sampler);
    // No adaptive extras and no gradients: the rays are summed as they are traced, the sum of
    // `irradiance` over the assembled gather (π/n Σ L, in index order) without a gather job's
    // buffers, which cost as much as the one or two rays of a bounce frame.
    let mut tracer = world.tracer();
    let (origin, pixel) = (gather_origin(hit), &mut PixelState::outside_pixel());
    let mut sum = glam::DVec3::ZERO;
    for i in 0..plan.count() {
        sum +=
            trace_direction(&mut tracer, pixel, hit, origin, settings.bounces, plan.direction(i)).radiance.as_dvec3();
    }
    counters.fallbacks += 1;
    counters.fallback_rays += plan.count() as u64;
    counters.gather_traced += tracer.rays;
    (sum * (std::f64::consts::PI / plan.count() as f64)).as_vec3()
}

/// Gather rays in all (first pass and extras) for a record whose split-sphere radius `radius`
/// gives a validity radius a·R below [`CacheSettings::footprint_pixels`] pixels of footprint `f`
/// (§3.9): the full count (rays + adaptive rays) times the footprint's area over that disc's,
/// (a·R / (pixels·f))², at least [`CacheSettings::footprint_rays`]; `None` where a·R reaches
/// it (the full gather).
pub fn footprint_rays(settings: &CacheSettings, radius: f32, f: f32) -> Option<u32> {
    let spacing = settings.footprint_pixels * f;
    let footprint = settings.max_error * radius;
    // NaN radii and footprints take the full gather too.
    if !(spacing > 0.0 && footprint < spacing) {
        return None;
    }
    let full = (settings.gather_rays + settings.adaptive_rays) as f32;
    let scaled = (full * (footprint / spacing).powi(2)).round() as u32;
    Some(scaled.max(settings.footprint_rays))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::gradients::irradiance;

    /// A floor with a wall beside it under a point light and a sky: bounce rays from the floor
    /// see the lit wall, the floor's shadow and the sky.
    fn floor_and_wall() -> (crate::embree::Device, World) {
        use crate::scene::{CameraDesc, Geometry, LightDesc, Shape, TriangleMesh};
        let quad = |corners: [Vec3; 4]| Shape {
            geometry: Geometry::Triangles(TriangleMesh {
                positions: corners.to_vec(),
                indices: vec![[0, 1, 2], [0, 2, 3]],
                ..Default::default()
            }),
            material: 0,
            emission: None,
            alpha: None,
        };
        let floor = quad([
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, -1.0),
        ]);
        let wall = quad([
            Vec3::new(0.5, 0.0, -1.0),
            Vec3::new(0.5, 1.0, -1.0),
            Vec3::new(0.5, 1.0, 1.0),
            Vec3::new(0.5, 0.0, 1.0),
        ]);
        let desc = crate::scene::SceneDescription {
            camera: CameraDesc {
                world_from_camera: irrgrad_math::transform::look_at(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, Vec3::Y)
                    .inverse(),
                fov_degrees: 45.0,
                ..Default::default()
            },
            materials: vec![crate::scene::Material::default()],
            shapes: vec![floor, wall],
            lights: vec![
                LightDesc::Point { position: Vec3::new(-0.5, 1.5, 0.0), intensity: Vec3::splat(2.0) },
                LightDesc::Infinite { radiance: Vec3::splat(0.2) },
            ],
            ..Default::default()
        };
        World::for_test(&desc, 16, 16)
    }

    /// A bounce estimate's rays (one or two cosine-distributed, or strata) are summed as
    /// traced; the result is a gather job's assembled irradiance over the same plan (to the
    /// last bits Embree's one-ray and packet kernels may round apart: the job's first hits are
    /// packets), and the counters count the same rays.
    #[test]
    fn a_bounce_estimate_summed_as_traced_is_the_gather_jobs_estimate() {
        let (_device, world) = floor_and_wall();
        let settings = CacheSettings { bounces: 2, ..CacheSettings::default() };
        let sampler = Sampler::of(irrgrad_math::sampler::SamplerKind::Sobol);
        let mut tracer = world.tracer();
        let mut lit = 0;
        for (i, x) in [-0.9f32, -0.6, -0.3, 0.0, 0.2, 0.4].into_iter().enumerate() {
            let ray = Ray::new(Vec3::new(x, 1.0, 0.1 * i as f32), -Vec3::Y);
            let hit = tracer.intersect(&ray, crate::embree::Coherence::Incoherent).expect("the floor");
            let raster = Vec2::new(3.5 + i as f32, 7.25);
            // One and two rays: cosine-distributed; from three on, the settings' strata.
            for rays in [1, 2, 6] {
                let mut counters = Counters::default();
                let summed = fallback_irradiance(&world, &settings, rays, sampler, raster, &hit, &mut counters);
                let key = hash3(FALLBACK_DOMAIN, raster.x.to_bits() as u64, raster.y.to_bits() as u64);
                let hemisphere = if rays >= 3 { settings.hemisphere } else { Hemisphere::Cosine };
                let plan = GatherPlan::new(hit.normal, hemisphere, rays, key).with_sampler(sampler);
                let busy = Arc::new(BusyClock::default());
                let job = GatherJob { world: &world, plan, hit, bounces: settings.bounces, extras: None, busy };
                let samples = plan.assemble(trace_items(&job, GatherThreads::Serial), &[]);
                let job_estimate = irradiance(&samples);
                let close = (summed - job_estimate).abs().max_element() <= 1e-5 * job_estimate.max_element().max(1e-3);
                assert!(close, "summed {summed}, gather job {job_estimate}");
                assert_eq!((counters.fallbacks, counters.fallback_rays), (1, samples.gather_rays));
                assert_eq!(counters.gather_traced, samples.rays_traced);
                lit += (summed.max_element() > 0.0) as u32;
            }
        }
        assert!(lit >= 9, "only {lit} of 18 estimates saw light");
    }

    /// A gather's rays share one pixel state (outside any pixel: it keeps nothing, so no ray's
    /// result depends on the rays before it): every stratum's result is bit for bit the one a
    /// fresh state gives, for one and two bounces, rays from the floor in every direction
    /// (below the surface, to the wall and to the sky).
    #[test]
    fn a_gathers_rays_sharing_one_pixel_state_trace_as_with_their_own() {
        use irrgrad_math::sampler::to_unit;
        let (_device, world) = floor_and_wall();
        let sampler = Sampler::of(irrgrad_math::sampler::SamplerKind::Sobol);
        let mut tracer = world.tracer();
        let hit =
            tracer.intersect(&Ray::new(Vec3::new(-0.2, 1.0, 0.1), -Vec3::Y), crate::embree::Coherence::Incoherent);
        let hit = hit.expect("the floor");
        let origin = gather_origin(&hit);
        let bits = |r: &StratumResult| (r.radiance.to_array().map(f32::to_bits), r.inv_distance.to_bits(), r.rays);
        for bounces in [1, 2] {
            let (mut hits, mut sky) = (0, 0);
            let shared = &mut PixelState::outside_pixel();
            for i in 0..400u64 {
                let u = Vec2::new(to_unit(hash3(1, i, 0)), to_unit(hash3(1, i, 1)));
                let item = (irrgrad_math::sampler::uniform_sphere(u), sampler.stream(7, i));
                let reused = trace_direction(&mut tracer, shared, &hit, origin, bounces, item);
                let fresh = trace_direction(&mut tracer, &mut PixelState::outside_pixel(), &hit, origin, bounces, item);
                assert_eq!(bits(&reused), bits(&fresh), "ray {i}, {bounces} bounces");
                hits += (reused.inv_distance > 0.0) as u32;
                sky += (!reused.below_surface && reused.inv_distance == 0.0) as u32;
            }
            assert!(hits > 20 && sky > 40, "{bounces} bounces: {hits} hits, {sky} rays to the sky");
        }
    }

    /// A gather job traces its first hits in packets: each stratum's result is the one its
    /// own ray gives ([`trace_direction`]; to the last bits Embree's one-ray and packet kernels
    /// may round apart), and bit for bit the same for every split of the strata over threads
    /// (the crew's chunks, rayon's blocks, ranges that end inside a packet), over the floor,
    /// the wall and the sky, with strata below the surface (shading normal tilted).
    #[test]
    fn a_gather_traced_in_packets_gives_each_stratums_own_ray_for_any_split() {
        let (_device, world) = floor_and_wall();
        let mut tracer = world.tracer();
        let hit =
            tracer.intersect(&Ray::new(Vec3::new(-0.2, 1.0, 0.1), -Vec3::Y), crate::embree::Coherence::Incoherent);
        let mut hit = hit.expect("the floor");
        // A tilted shading normal puts some strata below the geometric surface.
        hit.normal = Vec3::new(0.6, 1.0, 0.0).normalize();
        let bits = |r: &StratumResult| {
            (r.radiance.to_array().map(f32::to_bits), r.inv_distance.to_bits(), r.rays, r.below_surface)
        };
        for bounces in [1, 2] {
            let plan = GatherPlan::new(hit.normal, Hemisphere::Stratified, 300, 11);
            let busy = Arc::new(BusyClock::default());
            let job = GatherJob { world: &world, plan, hit, bounces, extras: None, busy };
            let serial = trace_items(&job, GatherThreads::Serial);
            assert_eq!(serial.len(), plan.count());
            let (mut below, mut hits, mut sky) = (0, 0, 0);
            let origin = gather_origin(&hit);
            let pixel = &mut PixelState::outside_pixel();
            for (i, r) in serial.iter().enumerate() {
                let own = trace_direction(&mut tracer, pixel, &hit, origin, bounces, plan.direction(i));
                assert_eq!((own.direction, own.below_surface, own.rays), (r.direction, r.below_surface, r.rays));
                let scale = own.radiance.max_element().max(1e-3);
                assert!((own.radiance - r.radiance).abs().max_element() <= 1e-5 * scale, "stratum {i}");
                assert!((own.inv_distance - r.inv_distance).abs() <= 1e-5 * own.inv_distance, "stratum {i}");
                below += r.below_surface as u32;
                hits += (r.inv_distance > 0.0) as u32;
                sky += (!r.below_surface && r.inv_distance == 0.0) as u32;
            }
            assert!(below > 10 && hits > 50 && sky > 50, "{below} below, {hits} hits, {sky} to the sky");
            // Splits: the crew's and rayon's (on a pool of three), and whole ranges in parts.
            let crew = crate::exec::crew::with_crew(3, |crew| trace_items(&job, GatherThreads::Crew(crew)));
            let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().expect("a pool");
            let rayon = pool.install(|| trace_items(&job, GatherThreads::Rayon));
            let mut parts = Vec::new();
            for range in [0..PACKET, PACKET..4 * PACKET, 4 * PACKET..plan.count()] {
                job.trace_range(range, &mut parts);
            }
            for other in [&crew, &rayon, &parts] {
                assert_eq!(serial.iter().map(bits).collect::<Vec<_>>(), other.iter().map(bits).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn rays_follow_the_footprint_area_below_a_pixel_and_stay_full_above() {
        let s = CacheSettings { footprint_pixels: 1.0, ..CacheSettings::default() };
        let (a, f, full) = (s.max_error, 0.01, s.gather_rays + s.adaptive_rays);
        // a·R at or above one pixel (and NaN, ∞): the full gather.
        for r in [f / a, 10.0 * f / a, f32::INFINITY, f32::NAN] {
            assert_eq!(footprint_rays(&s, r, f), None, "R = {r}");
        }
        // a·R = ½ px: a quarter of the full count; tiny footprints: the floor.
        assert_eq!(footprint_rays(&s, 0.5 * f / a, f), Some(full / 4));
        assert_eq!(footprint_rays(&s, 0.01 * f / a, f), Some(s.footprint_rays));
        // The default threshold, 4 px, reduces larger records too.
        let wide = CacheSettings { gather_rays: s.gather_rays, ..CacheSettings::default() };
        assert_eq!(wide.footprint_pixels, 4.0);
        assert_eq!(footprint_rays(&wide, 2.0 * f / a, f), Some(full / 4));
        assert_eq!(footprint_rays(&CacheSettings { footprint_pixels: 0.0, ..s }, 0.0, f), None);
    }
}
