//! One pass of the fill order over some of its pixels ([`PassPart`]) and how the parts of the
//! passes become the image ([`ImageInProgress`]). A render runs each pass over all its pixels and applies
//! the part at once; `irrgrad farm` runs a pass over the [`crate::cache::order::PASS_BLOCK`] blocks of one tile per
//! process, writes the part to a file, and applies the parts of all tiles in the same way, so
//! both make the same records and pixels (§4.6 of `docs/irradiance-caching.md`).
use super::gather::Counters;
use super::passes::{reshade, Chunk, Context, RoundRecord};
use super::samples::{PixelSum, Revisit, SampleShares, Shaded};
use super::selection::{interpolate_pixel, select_pixel, select_pixels, PixelSurface, SelectionInput};
use super::stats::PhaseSums;
use super::{trace_camera, trace_camera_serial, CacheStats, PassStats};
use crate::cache::order::{block_of, Pass, PassKind};
use crate::cache::{Cache, LookupParams, Record};
use crate::world::World;
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// Camera samples traced per chunk of a pass: memory stays O(pixels), not O(samples).
const CHUNK_SAMPLES: usize = 1 << 20;

/// What one pass produced over some of its pixels, before the pass's merge.
#[derive(Clone, Debug, Default)]
pub struct PassPart {
    /// New records keyed pixel·spp + sample (the merge's canonical order), snapshot kinds only.
    pub records: Vec<(u64, Record)>,
    /// The values of the pixels the pass shaded (and, under pixel selection, interpolated).
    pub pixels: Vec<(u32, PixelSum)>,
    /// Reshade passes: every sample that needed irradiance, in pixel and sample order.
    pub revisit: Vec<Revisit>,
    /// Pixel selection: the surfaces the shaded pixels saw.
    pub(super) surfaces: Vec<(u32, PixelSurface)>,
    pub counters: Counters,
    /// Camera rays (gather rays are in `counters`).
    pub rays: u64,
    pub camera_seconds: f64,
    /// Pixels pixel selection interpolated.
    pub selected: u64,
    /// The pass's pixels this part covered (selected or not).
    pub visits: u64,
    /// Records the sequential and shared kinds inserted into the cache as they went.
    pub inserted: usize,
    /// The time of the camera rays, lookups and gathers, and how busy the threads were.
    pub phases: PhaseSums,
}

impl PassPart {
    /// Adds `other` (another tile's part of the same pass).
    pub fn extend(&mut self, other: PassPart) {
        self.records.extend(other.records);
        self.pixels.extend(other.pixels);
        self.revisit.extend(other.revisit);
        self.surfaces.extend(other.surfaces);
        self.counters.add(&other.counters);
        self.rays += other.rays;
        self.camera_seconds += other.camera_seconds;
        self.selected += other.selected;
        self.visits += other.visits;
        self.inserted += other.inserted;
        self.phases.add(&other.phases);
    }
}

/// What pixel selection reads of the earlier passes.
pub(super) struct Earlier<'s> {
    pub surfaces: &'s [PixelSurface],
    pub sums: &'s [PixelSum],
}

/// The chunks of a pass's pixels: at most about `max` pixels each, and for the snapshot kinds
/// whole [`crate::cache::order::PASS_BLOCK`] blocks (the pixels come block by block,
/// [`crate::cache::order::sort_by_block`]).
fn chunks(pixels: &[u32], max: usize, width: u32, by_block: bool) -> Vec<&[u32]> {
    if !by_block {
        return pixels.chunks(max).collect();
    }
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=pixels.len() {
        let end_of_block = i == pixels.len() || block_of(pixels[i], width) != block_of(pixels[i - 1], width);
        if end_of_block && (i - start >= max || i == pixels.len()) {
            out.push(&pixels[start..i]);
            start = i;
        }
    }
    out
}

/// One pass run over some of its pixels: what [`PassRun::run`] needs besides the runners'
/// [`Context`] and the cache.
pub(super) struct PassRun<'p> {
    pub pass: &'p Pass,
    /// All of the pass's pixels, or the whole blocks of a tile, in run order.
    pub pixels: &'p [u32],
    /// The lookups' parameters, scaled for the pass.
    pub params: &'p LookupParams,
    pub spp: u32,
    /// Threads the gathers may use.
    pub threads: usize,
    /// What pixel selection reads of the earlier passes (`None`: no selection).
    pub earlier: Option<Earlier<'p>>,
}

impl PassRun<'_> {
    /// Runs the pass over its pixels with the runners of `ctx` and the cache `cache` of the
    /// earlier passes: the sequential and shared kinds insert their records into it as they
    /// go; the snapshot kinds leave it as it is and return theirs.
    pub(super) fn run(self, ctx: &Context, cache: &mut Cache, progress: &indicatif::ProgressBar) -> PassPart {
        let width = ctx.world.camera.width();
        let snapshot = matches!(self.pass.kind, PassKind::Snapshot | PassKind::Reshade);
        let mut part = PassPart { visits: self.pixels.len() as u64, ..Default::default() };
        let records_before = cache.len();
        let chunk_pixels = (CHUNK_SAMPLES / self.spp as usize).max(1);
        for chunk_of_pass in chunks(self.pixels, chunk_pixels, width, snapshot) {
            if snapshot {
                self.run_blocks(ctx, cache, chunk_of_pass, &mut part);
            } else {
                self.run_unfrozen(ctx, cache, chunk_of_pass, &mut part);
            }
            progress.inc(chunk_of_pass.len() as u64 / width.max(1) as u64);
        }
        debug_assert!(snapshot || part.records.is_empty());
        part.inserted = cache.len() - records_before;
        part
    }

    /// What pixel selection reads, when the pass selects (`None`: it shades every pixel).
    fn selection<'e>(&'e self, ctx: &'e Context) -> Option<(SelectionInput<'e>, &'e Earlier<'e>)> {
        let e = self.earlier.as_ref().filter(|_| self.pass.shade)?;
        let input = SelectionInput {
            world: ctx.world,
            sampler: ctx.sampler,
            spp: self.spp,
            surfaces: e.surfaces,
            sums: e.sums,
            tolerance: ctx.settings.pixel_tolerance,
        };
        Some((input, e))
    }

    /// One chunk of a sequential or shared pass: pixel selection and the camera samples in
    /// parallel, then the chunk's runner.
    fn run_unfrozen(&self, ctx: &Context, cache: &mut Cache, chunk_of_pass: &[u32], part: &mut PassPart) {
        let spp = self.spp;
        let mut samples = ctx.camera_samples.lock().unwrap_or_else(|e| e.into_inner());
        let samples = &mut *samples;
        let t_camera = Instant::now();
        let mut out = PixelsOut::default();
        let shaded_pixels;
        let pixels = match self.selection(ctx) {
            Some((input, e)) => {
                let (selected, shade, rays) = select_pixels(input, chunk_of_pass);
                part.rays += rays;
                part.selected += selected.len() as u64;
                for (p, ns) in &selected {
                    out.push_interpolated(*p, ns, e);
                }
                shaded_pixels = shade;
                &shaded_pixels[..]
            }
            None => chunk_of_pass,
        };
        // Camera hits and direct light of the chunk, in parallel (independent of the cache).
        let how = ctx.camera_sampling(self.pass.shade);
        let t_trace = Instant::now();
        let (camera_rays, busy) = trace_camera(ctx.world, how, pixels, spp, samples);
        part.phases.camera.add(t_trace.elapsed().as_secs_f64(), busy);
        part.rays += camera_rays;
        part.camera_seconds += t_camera.elapsed().as_secs_f64();
        let chunk = Chunk { pixels, samples, spp };
        let (counters, phases) = (&mut part.counters, &mut part.phases);
        let shaded = ctx.run_chunk(self.pass.kind, cache, self.params, &chunk, self.threads, counters, phases);
        self.sum_pixels(ctx.world, &chunk, &shaded, &mut out);
        out.append_to(part);
    }

    /// One chunk of a snapshot pass (whole [`crate::cache::order::PASS_BLOCK`] blocks): its
    /// blocks side by side, each taken from pixel selection through its camera samples and
    /// its rounds ([`Context::snapshot_block`]) to its pixels' sums on the thread that picked
    /// it up, so no thread waits for another between those steps or between rounds. The
    /// blocks' parts are joined as rounds over the whole chunk would order them (the order of
    /// `irrgrad farm`'s part files): pixels in chunk order, records by round, then by sample.
    fn run_blocks(&self, ctx: &Context, cache: &Cache, chunk_of_pass: &[u32], part: &mut PassPart) {
        let width = ctx.world.camera.width();
        let start = Instant::now();
        let blocks = block_runs(chunk_of_pass, width);
        let mut done: Vec<BlockPart> =
            blocks.par_iter().with_max_len(1).map(|b| self.run_block(ctx, cache, b)).collect();
        let wall = start.elapsed().as_secs_f64();
        let mut busy = OverlappedBusy::default();
        let mut records = Vec::new();
        let mut offset = 0;
        for b in &mut done {
            busy.add(&b.busy);
            busy.gathers += b.counters.gather_busy_seconds;
            part.counters.add(&b.counters);
            part.rays += b.rays;
            part.selected += b.interpolated.pixels.len() as u64;
            // Each record's sample as an index into the chunk's samples.
            records.extend(b.records.drain(..).map(|r| RoundRecord { sample: offset + r.sample, ..r }));
            offset += b.samples;
        }
        part.camera_seconds += busy.add_to(&mut part.phases, wall);
        records.sort_unstable_by_key(|r| (r.round, r.sample));
        part.records.extend(records.into_iter().map(|r| (r.key, r.record)));
        // Sized once: a pass's pixels grown block by block would be copied at every doubling.
        let count = |f: fn(&PixelsOut) -> usize| done.iter().map(|b| f(&b.interpolated) + f(&b.shaded)).sum::<usize>();
        part.pixels.reserve(count(|o| o.pixels.len()));
        part.surfaces.reserve(count(|o| o.surfaces.len()));
        part.revisit.reserve(count(|o| o.revisit.len()));
        for b in &done {
            part.pixels.extend_from_slice(&b.interpolated.pixels);
            part.surfaces.extend_from_slice(&b.interpolated.surfaces);
        }
        for b in done {
            b.shaded.append_to(part);
        }
    }

    /// One block of a snapshot pass, on the calling thread (its gathers split over the pool).
    fn run_block(&self, ctx: &Context, cache: &Cache, pixels: &[u32]) -> BlockPart {
        let start = Instant::now();
        let mut block = BlockPart::default();
        let mut shade = Vec::new();
        let pixels = match self.selection(ctx) {
            Some((input, e)) => {
                for &p in pixels {
                    let (ns, rays) = select_pixel(input, p);
                    block.rays += rays;
                    match ns {
                        Some(ns) => block.interpolated.push_interpolated(p, &ns, e),
                        None => shade.push(p),
                    }
                }
                &shade[..]
            }
            None => pixels,
        };
        let how = ctx.camera_sampling(self.pass.shade);
        let (samples, camera_rays) = trace_camera_serial(ctx.world, how, pixels, self.spp);
        block.rays += camera_rays;
        block.samples = samples.len();
        block.busy.camera = start.elapsed().as_secs_f64();
        let chunk = Chunk { pixels, samples: &samples, spp: self.spp };
        let rounds = ctx.snapshot_block(cache, self.params, &chunk, &mut block.counters, &mut block.busy.lookups);
        let t_sums = Instant::now();
        self.sum_pixels(ctx.world, &chunk, &rounds.shaded, &mut block.shaded);
        block.records = rounds.records;
        block.busy.lookups += t_sums.elapsed().as_secs_f64();
        block
    }

    /// The sums of `chunk`'s pixels from their samples' values `shaded` (shading passes), the
    /// surfaces they saw (under pixel selection) and a reshade pass's samples to look up again.
    fn sum_pixels(&self, world: &World, chunk: &Chunk, shaded: &[Shaded], out: &mut PixelsOut) {
        let (pass, spp) = (self.pass, chunk.spp as usize);
        let (filter, clamp) = (&world.pixel_filter, &world.sample_clamp);
        let inv_spp = 1.0 / chunk.spp as f32;
        for (k, &pixel) in chunk.pixels.iter().enumerate() {
            let range = k * spp..(k + 1) * spp;
            let samples = &chunk.samples[range.clone()];
            // Each sample's share of the pixel: 1/spp, or under a filter with negative lobes its
            // share of the pixel's mean (`crate::pixel_filter::PixelMean::share`).
            let mean = filter.is_signed().then(|| filter.mean_of(samples.iter().map(|s| s.filter_weight)));
            let (mut sum, mut surface) = (PixelSum::default(), PixelSurface::Pending);
            for (s, (sample, sh)) in samples.iter().zip(&shaded[range]).enumerate() {
                let shares =
                    SampleShares::of(sample, mean.map_or(inv_spp, |m| m.share(sample.filter_weight)), chunk.spp);
                if pass.shade {
                    sum.add_sample(sample, sh, shares, clamp);
                    surface = surface.with(PixelSurface::of_hit(&sample.hit));
                }
                if pass.kind == PassKind::Reshade && sample.hit.is_some_and(|h| h.reflectance != Vec3::ZERO) {
                    out.revisit.push(Revisit { pixel, sample: s as u32, hit: *sample, old: *sh, shares });
                }
            }
            if pass.shade {
                out.pixels.push((pixel, sum));
                if self.earlier.is_some() {
                    out.surfaces.push((pixel, surface));
                }
            }
        }
    }
}

/// The runs of pixels of one [`crate::cache::order::PASS_BLOCK`] block each in `pixels`
/// (which come block by block).
fn block_runs(pixels: &[u32], width: u32) -> Vec<&[u32]> {
    pixels.chunk_by(|a, b| block_of(*a, width) == block_of(*b, width)).collect()
}

/// Pixels a pass produced, with their surfaces and a reshade pass's samples to revisit.
#[derive(Default)]
struct PixelsOut {
    pixels: Vec<(u32, PixelSum)>,
    surfaces: Vec<(u32, PixelSurface)>,
    revisit: Vec<Revisit>,
}

impl PixelsOut {
    /// A pixel that pixel selection interpolates from its `neighbours` in the earlier passes.
    fn push_interpolated(&mut self, pixel: u32, neighbours: &[u32], earlier: &Earlier) {
        self.pixels.push((pixel, interpolate_pixel(earlier.sums, neighbours)));
        self.surfaces.push((pixel, earlier.surfaces[neighbours[0] as usize]));
    }

    fn append_to(self, part: &mut PassPart) {
        part.pixels.extend(self.pixels);
        part.surfaces.extend(self.surfaces);
        part.revisit.extend(self.revisit);
    }
}

/// What one block of a snapshot pass made ([`PassRun::run_block`]).
#[derive(Default)]
struct BlockPart {
    /// Pixels pixel selection interpolated (their revisits are empty).
    interpolated: PixelsOut,
    /// The pixels the block shaded.
    shaded: PixelsOut,
    records: Vec<RoundRecord>,
    /// Camera samples the block traced.
    samples: usize,
    /// Camera rays, pixel selection's included.
    rays: u64,
    counters: Counters,
    busy: OverlappedBusy,
}

/// Thread-seconds spent in each phase of a section of a pass where the phases ran side by
/// side (a snapshot pass's blocks).
#[derive(Clone, Copy, Debug, Default)]
struct OverlappedBusy {
    /// Pixel selection and the camera samples.
    camera: f64,
    /// Lookups and the rounds' bookkeeping (leader splits, overlay inserts, pixel sums).
    lookups: f64,
    /// Gathers (tracing and making records, on whichever threads traced them).
    gathers: f64,
}

impl OverlappedBusy {
    fn add(&mut self, o: &OverlappedBusy) {
        self.camera += o.camera;
        self.lookups += o.lookups;
        self.gathers += o.gathers;
    }

    /// Adds a section of `wall` seconds to `phases`: each phase its busy time and a share of
    /// the wall in proportion to it, so that every phase of the section reads the section's
    /// busy fraction and the shares add up to its wall. Returns the camera's share.
    fn add_to(&self, phases: &mut PhaseSums, wall: f64) -> f64 {
        let total = self.camera + self.lookups + self.gathers;
        if total <= 0.0 {
            return 0.0;
        }
        let share = |busy: f64| wall * busy / total;
        phases.camera.add(share(self.camera), self.camera);
        phases.lookups.add(share(self.lookups), self.lookups);
        phases.gathers.add(share(self.gathers), self.gathers);
        share(self.camera)
    }
}

/// The image as the passes' parts are applied, in pass order, with the statistics.
pub struct ImageInProgress {
    pub(super) sums: Vec<PixelSum>,
    pub(super) surfaces: Vec<PixelSurface>,
    pub counters: Counters,
    pub stats: CacheStats,
    pub rays: u64,
    pub selected_pixels: u64,
    pub phases: PhaseSums,
}

impl ImageInProgress {
    /// An empty frame of `pixels` pixels; `selection`: keep the pixels' surfaces for pixel
    /// selection.
    pub(super) fn new(pixels: usize, selection: bool, order: &'static str) -> ImageInProgress {
        // Filled in parallel: an image's sums written by one thread (its memory faulted in page
        // by page) would keep the others waiting.
        ImageInProgress {
            sums: (0..pixels).into_par_iter().map(|_| PixelSum::default()).collect(),
            surfaces: (0..if selection { pixels } else { 0 }).into_par_iter().map(|_| PixelSurface::Pending).collect(),
            counters: Counters::default(),
            stats: CacheStats { order, ..Default::default() },
            rays: 0,
            selected_pixels: 0,
            phases: PhaseSums::default(),
        }
    }

    /// Counts the frame's forecast (§3.11): its pilot's rays and time (as camera work), and
    /// its figures in the stats.
    pub(super) fn add_forecast(&mut self, forecast: Option<(super::Forecast, super::forecast::PilotTime)>) {
        if let Some((f, time)) = forecast {
            self.rays += f.pilot_rays;
            self.phases.camera.add(time.wall, time.busy);
            self.stats.forecast = Some(f);
        }
    }

    /// What pixel selection reads of the passes applied so far (`None` without selection).
    pub(super) fn earlier(&self) -> Option<Earlier<'_>> {
        (!self.surfaces.is_empty()).then_some(Earlier { surfaces: &self.surfaces, sums: &self.sums })
    }

    /// Applies `part` (all of `pass`'s pixels): its pixels, its records merged into `cache` in
    /// canonical order, then for a reshade pass the re-shading against the merged cache.
    pub(super) fn apply(&mut self, ctx: &Context, cache: &mut Cache, pass: &Pass, part: PassPart) {
        let (len_before, gathers) = (cache.len() - part.inserted, part.counters.gathers);
        self.counters.add(&part.counters);
        self.rays += part.rays;
        self.stats.camera_seconds += part.camera_seconds;
        self.selected_pixels += part.selected;
        self.phases.add(&part.phases);
        for (p, sum) in part.pixels {
            self.sums[p as usize] = sum;
        }
        for (p, surface) in part.surfaces {
            self.surfaces[p as usize] = surface;
        }
        let misses = part.records.len() as u64;
        cache.merge(part.records);
        if pass.kind == PassKind::Reshade {
            self.stats.shading_misses += misses;
            if misses > 0 {
                let params = LookupParams::new(ctx.settings);
                self.stats.reshaded_pixels += self.reshade(ctx, cache, &params, &part.revisit);
            }
        }
        if pass.shade {
            self.stats.shading_visits += part.visits;
        } else {
            self.stats.prepass_visits += part.visits;
        }
        self.stats.records_per_pass.push(PassStats {
            pixels: part.visits as usize,
            shade: pass.shade,
            gathers,
            records: cache.len() - len_before,
        });
    }

    /// Re-shades the samples of a reshade pass whose value changed after its merge, in sample
    /// order (so the sums are the same for any thread count); returns the pixels re-shaded.
    fn reshade(&mut self, ctx: &Context, cache: &Cache, params: &LookupParams, revisit: &[Revisit]) -> u64 {
        let (mut last, mut count) = (None, 0);
        let start = Instant::now();
        let (changed, busy) = reshade(ctx, cache, params, revisit, &mut self.counters);
        self.phases.lookups.add(start.elapsed().as_secs_f64(), busy);
        for (k, new) in changed {
            let Revisit { pixel, hit, old, shares, .. } = &revisit[k];
            self.sums[*pixel as usize].replace_interpolated(hit, old, &new, *shares, &ctx.world.sample_clamp);
            if last != Some(*pixel) {
                count += 1;
                last = Some(*pixel);
            }
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshot_chunks_end_on_block_boundaries() {
        use crate::cache::order::PASS_BLOCK;
        let width = 3 * PASS_BLOCK;
        let mut pixels: Vec<u32> = (0..width * 2 * PASS_BLOCK).collect();
        crate::cache::order::sort_by_block(&mut pixels, width);
        let block = PASS_BLOCK as usize * PASS_BLOCK as usize;
        for max in [1, block - 1, block, block + 1, 5 * block] {
            let chunks = chunks(&pixels, max, width, true);
            assert_eq!(chunks.concat(), pixels);
            for c in &chunks {
                assert_eq!(c.len() % block, 0, "max {max}: a chunk of {} pixels splits a block", c.len());
                assert!(c.len() >= max.min(block) && c.len() < max.max(1) + block);
            }
        }
        assert_eq!(chunks(&pixels, 100, width, false).len(), pixels.len().div_ceil(100));
    }
}
