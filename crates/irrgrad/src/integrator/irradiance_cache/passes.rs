//! The pass runners: how one chunk of a pass's camera samples is looked up and how its misses
//! become records ([`PassKind`]). Every runner shares [`Context::look_up`]; the sequential and
//! shared runners gather on a miss at once (the sequential one through
//! [`Context::lookup_or_gather`]), the snapshot runner
//! defers neighbouring misses in deterministic rounds local to each pass block (§4.6 item 6).
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::gather::{create_record, fallback_irradiance, Counters, GatherThreads};
use super::reuse::{crowded_window, pixel_surface_turns, predict_reuse, Reuse};
use super::samples::{CameraHit, LayeredCache, RecordSite, Revisit, Shaded};
use super::stats::PhaseSums;
use crate::cache::order::PassKind;
use crate::cache::{Cache, CacheSettings, LookupParams, LookupScratch, Neighbourhood, Record};
use crate::exec::crew::with_crew;
use crate::integrator::adaptive::{AdaptiveSampling, Refinements};
use crate::integrator::transport::ChainDepth;
use crate::world::{SurfaceHit, World};
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::Sampler;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::RwLock;
use std::time::Instant;

/// What a lookup found.
enum Lookup {
    /// The sample needs no irradiance (it missed the scene or hit a black surface).
    None,
    Found(Shaded),
    /// No record answered: the hit, and the records within the minimum spacing the lookup
    /// refused (§3.9).
    Miss(SurfaceHit, u32),
}

/// Everything the runners share.
pub struct Context<'a> {
    pub world: &'a World,
    pub settings: &'a CacheSettings,
    /// The numbers of the gathers (the camera samples' sampler).
    pub sampler: Sampler,
    /// Scene diagonal: the largest record radius.
    pub diagonal: f32,
    /// The image's adaptive sampling (edge, outline and penumbra pixels, whose camera samples'
    /// direct part takes more sub-pixel positions or light samples), as the cache takes it.
    pub adaptive: AdaptiveSampling,
    /// The camera samples of the sequential or shared chunk being run, kept from chunk to
    /// chunk (and pass to pass) so that their memory is allocated once (a snapshot pass's
    /// blocks keep their own).
    pub camera_samples: std::sync::Mutex<Vec<CameraHit>>,
    /// The frame's irradiance comes from this many bounce rays at every sample, no records
    /// (§3.11).
    pub bounce_frame: Option<u32>,
}

/// One chunk of a pass: its pixels and their camera samples (`spp` per pixel, in order).
pub struct Chunk<'a> {
    pub pixels: &'a [u32],
    pub samples: &'a [CameraHit],
    pub spp: u32,
}

impl Chunk<'_> {
    /// The camera samples of sample `i`'s pixel (§3.10 reads them).
    fn pixel_samples(&self, i: usize) -> &[CameraHit] {
        let spp = self.spp as usize;
        &self.samples[i / spp * spp..(i / spp + 1) * spp]
    }

    /// The pixel (row-major index) of sample `i`.
    fn pixel_of(&self, i: usize) -> u32 {
        self.pixels[i / self.spp as usize]
    }

    /// The index of sample `i` within its pixel's samples.
    fn sample_of(&self, i: usize) -> u32 {
        (i % self.spp as usize) as u32
    }
}

/// The shared-cache arm's samples' values in sample order and its threads' busy seconds.
struct SharedRun {
    shaded: Vec<Shaded>,
    busy_seconds: f64,
}

/// What one thread of the shared-cache arm did: (sample index, value) pairs, its counters and
/// its busy seconds.
struct SharedPart {
    shaded: Vec<(usize, Shaded)>,
    counters: Counters,
    busy_seconds: f64,
}

impl<'a> Context<'a> {
    /// The context of a render of `world` with `settings`, drawing with `sampler`, edge pixels
    /// as `adaptive` says.
    pub fn new(
        world: &'a World,
        settings: &'a CacheSettings,
        sampler: Sampler,
        adaptive: crate::integrator::adaptive::AdaptiveSettings,
    ) -> Context<'a> {
        let diagonal = (world.bounds.1 - world.bounds.0).length();
        let diagonal = if diagonal.is_finite() && diagonal > 0.0 { diagonal } else { 1.0 };
        let full = crate::tile::PixelBounds::full(world.camera.width(), world.camera.height());
        let adaptive = AdaptiveSampling::new(world, full, sampler, adaptive, Refinements::CACHE);
        Context { world, settings, sampler, diagonal, adaptive, camera_samples: Default::default(), bounce_frame: None }
    }

    /// What this render's camera samples take; `shade`: with their direct light.
    pub(super) fn camera_sampling(&self, shade: bool) -> super::CameraSampling<'_> {
        let depth = ChainDepth { max_specular: self.settings.max_specular_depth, bounces: self.settings.bounces };
        super::CameraSampling { sampler: self.sampler, adaptive: &self.adaptive, shade, depth }
    }

    /// Interpolates the cache at sample `s` (one of `pixel`'s samples; empty: unknown); where
    /// records are predicted not to be reused, estimates it from a few bounce rays (§3.10).
    fn look_up(
        &self,
        cache: &Cache,
        params: &LookupParams,
        s: &CameraHit,
        pixel: &[CameraHit],
        scratch: &mut LookupScratch,
        counters: &mut Counters,
    ) -> Lookup {
        let ball = pixel_ball(self.world, pixel);
        self.look_up_layered(LayeredCache { cache, overlay: None }, params, s, pixel, ball, scratch, counters)
    }

    /// [`Context::look_up`] in the cache with a block's overlay of new records over it; `ball`
    /// (holding the sample's hit, or `None`) is the neighbourhood whose octree walk the lookup
    /// shares with the lookups before and after it.
    #[allow(clippy::too_many_arguments)]
    fn look_up_layered(
        &self,
        layers: LayeredCache,
        params: &LookupParams,
        s: &CameraHit,
        pixel: &[CameraHit],
        ball: Option<Neighbourhood>,
        scratch: &mut LookupScratch,
        counters: &mut Counters,
    ) -> Lookup {
        let Some(hit) = s.needs_irradiance() else { return Lookup::None };
        if let Some(rays) = self.bounce_frame {
            // §3.11: the frame forecast to cost less with bounce rays than with records.
            let e = fallback_irradiance(self.world, self.settings, rays, self.sampler, s.raster, &hit, counters);
            return Lookup::Found(Shaded { irradiance: e, records: 0, one_sided: None });
        }
        let LayeredCache { cache, overlay } = layers;
        let found = cache.interpolate_layered_near(overlay, hit.position, hit.normal, ball, params, scratch);
        counters.lookups += 1;
        counters.hits += found.is_some() as u64;
        counters.bounded += found.as_ref().is_some_and(|f| f.bounded) as u64;
        if let Some(r) = found {
            return Lookup::Found(Shaded::from_lookup(r));
        }
        match predict_reuse(self.settings, layers, scratch, pixel) {
            // §3.10 sign 1: the refused sub-pixel records around, blended.
            Reuse::SubPixelNeighbours
                if let Some(r) = cache.blend_refused(overlay, hit.position, hit.normal, scratch) =>
            {
                counters.hits += 1;
                counters.bounded += 1;
                Lookup::Found(Shaded::from_lookup(r))
            }
            // §3.10 sign 2: a few bounce rays instead.
            Reuse::TurningPixel | Reuse::SubPixelNeighbours => {
                let rays = self.settings.fallback_rays;
                let e = fallback_irradiance(self.world, self.settings, rays, self.sampler, s.raster, &hit, counters);
                Lookup::Found(Shaded { irradiance: e, records: 0, one_sided: None })
            }
            // §3.10's weaker sign asks for §3.9's pilot where no record was refused.
            Reuse::Expected => {
                let turns = pixel_surface_turns(self.settings, pixel);
                let refused = scratch.refused_within_spacing().max(turns as u32);
                // §3.9 sign 3: with nothing refused yet (an empty neighbourhood), many objects
                // within a few pixels still mark a record that will be reused little.
                let crowded = refused == 0 && crowded_window(self.world, self.settings, s.raster, counters);
                Lookup::Miss(hit, refused.max(crowded as u32))
            }
        }
    }

    /// Looks sample `i` of `chunk` up and, on a miss, gathers its record with `threads`;
    /// returns the value and the new record for the caller to insert.
    #[allow(clippy::too_many_arguments)]
    fn lookup_or_gather(
        &self,
        cache: &Cache,
        params: &LookupParams,
        chunk: &Chunk,
        i: usize,
        threads: GatherThreads<'_, 'a>,
        scratch: &mut LookupScratch,
        counters: &mut Counters,
    ) -> (Shaded, Option<Record>) {
        let s = &chunk.samples[i];
        match self.look_up(cache, params, s, chunk.pixel_samples(i), scratch, counters) {
            Lookup::None => (Shaded::default(), None),
            Lookup::Found(shaded) => (shaded, None),
            Lookup::Miss(hit, refused) => {
                let record = self.create(chunk, i, &hit, refused, threads, counters);
                (Shaded::own(&record), Some(record))
            }
        }
    }

    fn create(
        &self,
        chunk: &Chunk,
        i: usize,
        hit: &SurfaceHit,
        refused: u32,
        threads: GatherThreads<'_, 'a>,
        c: &mut Counters,
    ) -> Record {
        let (raster, pixel, sample) = (chunk.samples[i].raster, chunk.pixel_of(i), chunk.sample_of(i));
        let site = RecordSite { raster, hit: *hit, pixel, sample, refused };
        create_record(self.world, self.settings, self.sampler, self.diagonal, &site, threads, c)
    }

    /// Runs one chunk of a pass of `kind`, one of the kinds that insert their records into
    /// `cache` as they go (sequential, shared; the snapshot kinds run block by block,
    /// [`Context::snapshot_block`]); returns each sample's value. The time of its lookups and
    /// gathers, and how busy the threads were, goes to `phases`.
    #[allow(clippy::too_many_arguments)]
    pub fn run_chunk(
        &self,
        kind: PassKind,
        cache: &mut Cache,
        params: &LookupParams,
        chunk: &Chunk,
        threads: usize,
        counters: &mut Counters,
        phases: &mut PhaseSums,
    ) -> Vec<Shaded> {
        let (start, before) = (Instant::now(), *counters);
        match kind {
            PassKind::Sequential => {
                let shaded = self.sequential(cache, params, chunk, threads, counters).0;
                // The calling thread alone looks up; the crew joins it for the gathers.
                let wall = start.elapsed().as_secs_f64();
                let gather_wall = counters.gather_seconds - before.gather_seconds;
                phases.gathers.add(gather_wall, counters.gather_busy_seconds - before.gather_busy_seconds);
                phases.lookups.add(wall - gather_wall, wall - gather_wall);
                counters.lookup_seconds += wall - gather_wall;
                shaded
            }
            PassKind::Snapshot | PassKind::Reshade => unreachable!("snapshot passes run block by block"),
            PassKind::Shared => {
                let empty = Cache::new(self.world.bounds, self.settings.max_error, self.settings.neighbour_clamp);
                let shared = RwLock::new(std::mem::replace(cache, empty));
                let run = self.shared(&shared, params, chunk, counters);
                *cache = shared.into_inner().unwrap_or_else(|e| e.into_inner());
                phases.lookups.add(start.elapsed().as_secs_f64(), run.busy_seconds);
                counters.lookup_seconds += run.busy_seconds;
                run.shaded
            }
        }
    }

    /// [`PassKind::Sequential`]: samples in order, each miss's record inserted at once; the
    /// strata of each gather are split over a spinning helper crew.
    fn sequential(
        &self,
        cache: &mut Cache,
        params: &LookupParams,
        chunk: &Chunk,
        threads: usize,
        counters: &mut Counters,
    ) -> (Vec<Shaded>, u64) {
        with_crew(threads, |crew| {
            let mut scratch = LookupScratch::default();
            let mut created = 0;
            let shaded = (0..chunk.samples.len())
                .map(|i| {
                    let threads = GatherThreads::Crew(crew);
                    let (shaded, record) =
                        self.lookup_or_gather(cache, params, chunk, i, threads, &mut scratch, counters);
                    if let Some(record) = record {
                        cache.insert(record);
                        created += 1;
                    }
                    shaded
                })
                .collect();
            (shaded, created)
        })
    }

    /// [`PassKind::Shared`] (benchmark arm only, §4.5, pbrt-v2's reader–writer lock): threads
    /// claim pixels in list order and look up in / insert into one locked cache at once. Not
    /// deterministic.
    fn shared(
        &self,
        shared: &RwLock<Cache>,
        params: &LookupParams,
        chunk: &Chunk,
        counters: &mut Counters,
    ) -> SharedRun {
        /// Pixels a thread claims at a time.
        const BLOCK: usize = 16;
        let next = AtomicUsize::new(0);
        let spp = chunk.spp as usize;
        let parts: Vec<SharedPart> = rayon::broadcast(|_| {
            let (mut out, mut c, mut scratch) = (Vec::new(), Counters::default(), LookupScratch::default());
            let t0 = Instant::now();
            loop {
                let start = next.fetch_add(BLOCK, Ordering::Relaxed);
                if start >= chunk.pixels.len() {
                    break SharedPart { shaded: out, counters: c, busy_seconds: t0.elapsed().as_secs_f64() };
                }
                let end = (start + BLOCK).min(chunk.pixels.len());
                for i in start * spp..end * spp {
                    let found = {
                        let snapshot = shared.read().unwrap_or_else(|e| e.into_inner());
                        self.look_up(&snapshot, params, &chunk.samples[i], chunk.pixel_samples(i), &mut scratch, &mut c)
                    };
                    let shaded = match found {
                        Lookup::None => Shaded::default(),
                        Lookup::Found(shaded) => shaded,
                        Lookup::Miss(hit, refused) => {
                            let record = self.create(chunk, i, &hit, refused, GatherThreads::Serial, &mut c);
                            let shaded = Shaded::own(&record);
                            shared.write().unwrap_or_else(|e| e.into_inner()).insert(record);
                            shaded
                        }
                    };
                    out.push((i, shaded));
                }
            }
        });
        let (mut all, mut busy_seconds) = (Vec::new(), 0.0);
        for part in parts {
            counters.add(&part.counters);
            all.extend(part.shaded);
            busy_seconds += part.busy_seconds;
        }
        all.sort_unstable_by_key(|p| p.0);
        SharedRun { shaded: all.into_iter().map(|p| p.1).collect(), busy_seconds }
    }

    /// [`PassKind::Snapshot`] over one [`crate::cache::order::PASS_BLOCK`] block (`chunk`: its
    /// pixels and their camera samples): its lookups in deterministic rounds, so that
    /// neighbouring misses of one pass do not each gather a record (§4.4, §4.6).
    ///
    /// Each round: the pending samples look up in the frozen `cache` plus the block's overlay
    /// of the records it made in earlier rounds; the misses, in canonical (sample-index) order,
    /// are split greedily into *leaders* — at least the minimum pixel spacing from every
    /// earlier leader of the round — and *followers*; leaders gather side by side on the pool
    /// and their records go into the overlay in canonical order; followers try again in the
    /// next round. A block never sees another's records before the pass's merge, so what it
    /// makes depends only on the block and the frozen cache — never on the thread count, the
    /// chunking or which blocks run beside it. So the blocks of a pass run side by side, each
    /// through its own rounds, with no barrier between rounds: one block's gathers overlap
    /// another's lookups.
    ///
    /// Returns each sample's value and the records made in round and sample order; the
    /// thread-seconds of its lookups and of its rounds' bookkeeping (leader splits, overlay
    /// inserts) are added to `busy`.
    pub fn snapshot_block(
        &self,
        cache: &Cache,
        params: &LookupParams,
        chunk: &Chunk,
        counters: &mut Counters,
        busy: &mut f64,
    ) -> BlockRounds {
        /// Rounds after which every remaining miss gathers (bounds the work where records fail
        /// to cover their neighbours, e.g. at silhouettes).
        const MAX_DEFERRAL_ROUNDS: u32 = 4;
        let start = Instant::now();
        let spacing = self.settings.min_pixel_spacing.max(1.0);
        let samples = chunk.samples;
        let mut overlay: Option<Cache> = None;
        let mut out = BlockRounds { shaded: vec![Shaded::default(); samples.len()], records: Vec::new() };
        let mut todo: Vec<usize> = (0..samples.len()).filter(|&i| samples[i].needs_irradiance().is_some()).collect();
        let balls = run_balls(self.world, chunk);
        let mut scratch = LookupScratch::default();
        let mut round = 0;
        let mut t_leaf = start;
        while !todo.is_empty() {
            let t_lookups = Instant::now();
            let mut misses = Vec::new();
            for &i in &todo {
                let layers = LayeredCache { cache, overlay: overlay.as_ref() };
                let pixel = chunk.pixel_samples(i);
                let ball = balls[i / chunk.spp as usize];
                match self.look_up_layered(layers, params, &samples[i], pixel, ball, &mut scratch, counters) {
                    Lookup::Found(sh) => out.shaded[i] = sh,
                    Lookup::Miss(hit, refused) => misses.push(Miss { sample: i, hit, refused }),
                    Lookup::None => {}
                }
            }
            counters.lookup_seconds += t_lookups.elapsed().as_secs_f64();
            round += 1;
            let (leaders, followers) = if round > MAX_DEFERRAL_ROUNDS {
                (misses, Vec::new())
            } else {
                split_leaders(misses, samples, spacing)
            };
            *busy += t_leaf.elapsed().as_secs_f64();
            // The round's gathers side by side, each one's strata split in blocks over the pool,
            // so that a round with a handful of leaders still keeps every thread busy (their
            // tracing is timed as gather work where it runs).
            let gather = |miss: &Miss| {
                let mut c = Counters::default();
                let record = self.create(chunk, miss.sample, &miss.hit, miss.refused, GatherThreads::Rayon, &mut c);
                (miss.sample, record, c)
            };
            let records: Vec<(usize, Record, Counters)> = leaders.par_iter().with_max_len(1).map(gather).collect();
            t_leaf = Instant::now();
            // Leaders are in sample order, which is canonical (raster) order inside a block.
            for (i, record, c) in records {
                counters.add(&c);
                out.shaded[i] = Shaded::own(&record);
                overlay
                    .get_or_insert_with(|| {
                        Cache::new(self.world.bounds, self.settings.max_error, self.settings.neighbour_clamp)
                    })
                    .insert_over(Some(cache), record);
                let key = chunk.pixel_of(i) as u64 * chunk.spp as u64 + chunk.sample_of(i) as u64;
                out.records.push(RoundRecord { round, sample: i, key, record });
            }
            todo = followers.into_iter().map(|miss| miss.sample).collect();
        }
        *busy += t_leaf.elapsed().as_secs_f64();
        out
    }
}

/// What the rounds of one block of a snapshot pass made ([`Context::snapshot_block`]).
pub struct BlockRounds {
    /// Each camera sample's value.
    pub shaded: Vec<Shaded>,
    /// The block's new records, in round and sample order.
    pub records: Vec<RoundRecord>,
}

/// A record a snapshot pass made, with where it stands in the pass's record order: by round,
/// then by sample.
pub struct RoundRecord {
    /// The round that made it (from 1).
    pub round: u32,
    /// The sample it was made at, an index into its block's samples.
    pub sample: usize,
    /// The pass's merge key: pixel·spp + sample.
    pub key: u64,
    pub record: Record,
}

/// Pixel balls wider than this many frontal pixel footprints are not shared (a pixel across a
/// silhouette): one walk with that margin would visit more than its samples' own walks.
const BALL_FOOTPRINTS: f32 = 4.0;

/// The ball around the hit points of `pixel`'s samples that need irradiance (at least 2), when
/// it is at most [`BALL_FOOTPRINTS`] pixel footprints wide: their lookups then share one walk
/// of the octree ([`Cache::interpolate_layered_near`]; the result is the same).
fn pixel_ball(world: &World, pixel: &[CameraHit]) -> Option<Neighbourhood> {
    ball_around(world, pixel, BALL_FOOTPRINTS)
}

/// The ball around the hits of `samples` that need irradiance (at least 2), when it is at most
/// `footprints` frontal pixel footprints wide.
fn ball_around(world: &World, samples: &[CameraHit], footprints: f32) -> Option<Neighbourhood> {
    let hits = || samples.iter().filter_map(CameraHit::needs_irradiance);
    let count = hits().count();
    if count < 2 {
        return None;
    }
    let centre = hits().map(|h| h.position).sum::<Vec3>() / count as f32;
    let radius = hits().map(|h| (h.position - centre).length()).fold(0.0f32, f32::max);
    let footprint = hits().map(|h| world.camera.pixel_footprint(h.distance)).fold(0.0f32, f32::max);
    (radius <= footprints * footprint).then_some(Neighbourhood { centre, radius })
}

/// Pixels of one image row whose lookups may share one octree walk: a run of a chunk's pixels
/// lies in one row and one aligned window of this many columns.
const RUN_PIXELS: u32 = 8;

/// Per pixel of `chunk`, the ball its samples' lookups share a walk in: the ball around every
/// hit of its run (consecutive pixels in one [`RUN_PIXELS`] window of a row) that needs
/// irradiance, where that ball is at most [`BALL_FOOTPRINTS`] footprints per pixel of the run
/// wide, else the pixel's own ball ([`pixel_ball`]). Consecutive lookups in one ball walk the
/// octree once; what each finds is what its own walk would find.
fn run_balls(world: &World, chunk: &Chunk) -> Vec<Option<Neighbourhood>> {
    let (width, spp) = (world.camera.width(), chunk.spp as usize);
    let window = |pixel: u32| (pixel / width, pixel % width / RUN_PIXELS);
    let mut balls = Vec::with_capacity(chunk.pixels.len());
    for run in chunk.pixels.chunk_by(|a, b| window(*a) == window(*b)) {
        let first = balls.len();
        // A run's samples are contiguous in the chunk (its pixels are).
        let samples = &chunk.samples[first * spp..(first + run.len()) * spp];
        let span = run[run.len() - 1] - run[0] + 1;
        let shared = if run.len() > 1 { ball_around(world, samples, BALL_FOOTPRINTS * span as f32) } else { None };
        match shared {
            Some(ball) => balls.extend(std::iter::repeat_n(Some(ball), run.len())),
            None => balls.extend(samples.chunks(spp).map(|pixel| pixel_ball(world, pixel))),
        }
    }
    balls
}

/// A camera sample of a block that no record answered.
struct Miss {
    /// Its index among the block's samples.
    sample: usize,
    hit: SurfaceHit,
    /// Records the lookup refused within their minimum spacing (§3.9).
    refused: u32,
}

/// Splits one block's misses (in canonical order) into leaders, each at least `spacing` pixels
/// from every earlier leader, and the followers that are not.
fn split_leaders(misses: Vec<Miss>, samples: &[CameraHit], spacing: f32) -> (Vec<Miss>, Vec<Miss>) {
    let cell = |r: Vec2| ((r.x / spacing).floor() as i64, (r.y / spacing).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<Vec2>> = HashMap::new();
    let (mut leaders, mut followers) = (Vec::new(), Vec::new());
    for miss in misses {
        let r = samples[miss.sample].raster;
        let (cx, cy) = cell(r);
        let near = (cx - 1..=cx + 1).any(|x| {
            (cy - 1..=cy + 1).any(|y| grid.get(&(x, y)).is_some_and(|v| v.iter().any(|l| l.distance(r) < spacing)))
        });
        if near {
            followers.push(miss);
        } else {
            grid.entry((cx, cy)).or_default().push(r);
            leaders.push(miss);
        }
    }
    (leaders, followers)
}

/// After a [`PassKind::Reshade`] pass's merge: looks the samples that needed irradiance up
/// again in the merged cache, in parallel; returns (sample, new value) for those whose value
/// changed, in sample order, and the thread-seconds the lookups took.
pub fn reshade(
    ctx: &Context,
    cache: &Cache,
    params: &LookupParams,
    revisit: &[Revisit],
    counters: &mut Counters,
) -> (Vec<(usize, Shaded)>, f64) {
    /// Samples a task looks up (timed as a whole).
    const BATCH: usize = 256;
    let again: Vec<(Vec<Option<Shaded>>, Counters)> = revisit
        .par_chunks(BATCH)
        .map(|batch| {
            let (t0, mut c, mut scratch) = (Instant::now(), Counters::default(), LookupScratch::default());
            let found = batch
                .iter()
                .map(|r| match ctx.look_up(cache, params, &r.hit, &[], &mut scratch, &mut c) {
                    Lookup::Found(sh) => Some(sh),
                    _ => None,
                })
                .collect();
            c.lookup_seconds += t0.elapsed().as_secs_f64();
            (found, c)
        })
        .collect();
    let mut changed = Vec::new();
    let mut busy = 0.0;
    let found = again.iter().flat_map(|(found, _)| found);
    for (k, (r, new)) in revisit.iter().zip(found).enumerate() {
        if let Some(new) = new.filter(|n| *n != r.old) {
            changed.push((k, new));
        }
    }
    for (_, c) in &again {
        counters.add(c);
        busy += c.lookup_seconds;
    }
    (changed, busy)
}
