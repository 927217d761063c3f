//! The cache render split into steps, for `irrgrad farm`: each pass of a snapshot order run
//! over the [`crate::cache::order::PASS_BLOCK`] blocks of one tile ([`IrradianceCacheIntegrator::run_tile`]),
//! the tiles' records merged in canonical order into the cache of the next pass
//! ([`IrradianceCacheIntegrator::merge_parts`]), and the image made from every part by applying
//! them in pass order ([`IrradianceCacheIntegrator::replay`]). Blocks never see each other's
//! records within a pass (§4.6), so this makes the records and image of one render, for any
//! tile count.
//!
//! A step's part is two files (little-endian), so a merge reads the records alone:
//! ```text
//! records: magic "IRRGRADR" | version u32 | pass u32 | tile u32 | tiles u32
//!   | code path (32 bytes: the world's, e.g. "Embree 3.13.5 avx2", NUL-padded)
//!   | summary length u64 | summary (JSON: counters, rays, timings, visits)
//!   | records length u64 | records (a cache file, `crate::cache::file`, fingerprints 0)
//!   | key count u64 | keys u64 (pixel·spp + sample, one per record)
//!   | FNV-1a-64 checksum of all preceding bytes
//! pixels:  magic "IRRGRADP" | version u32 | pass u32 | tile u32 | tiles u32 | code path (32 bytes)
//!   | layers u32 (1: AOVs)
//!   | pixel count u64 | pixels (index u32, colour 3×f32, one-sidedness sum f32, one-sided
//!     samples u32; with AOVs also direct, indirect, irradiance 3×f32 each, records f32)
//!   | revisit count u64 | revisits (pixel u32, sample u32, irradiance 3×f32, records u32,
//!     one-sidedness present u8, one-sidedness f32)
//!   | FNV-1a-64 checksum of all preceding bytes
//! ```
//! A part made with another code path than the reader's world is refused: its records and
//! pixels are not the ones this job's other steps make (`docs/portability.md`).
use super::cache_file::binding;
use super::error::CacheIntegratorError;
use super::gather::Counters;
use super::pass_part::{ImageInProgress, PassPart, PassRun};
use super::passes::Context;
use super::samples::PixelSum;
use super::samples::{Revisit, SampleShares, Shaded};
use super::{cache_file::read_cache_file, camera_hit, run_order, sample_share, IrradianceCacheIntegrator};
use crate::cache::file::{self, code_path_label, CODE_PATH_BYTES};
use crate::cache::order::{block_of, OrderKind, Pass, PassKind};
use crate::cache::{Cache, LookupParams, Record};
use crate::exec::{Pixel, PixelSample};
use crate::integrator::{IntegratorError, RenderOptions, RenderOutput};
use crate::world::World;
use glam::Vec3;
use irrgrad_math::fingerprint::Fnv64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

const RECORDS_MAGIC: &[u8; 8] = b"IRRGRADR";
const PIXELS_MAGIC: &[u8; 8] = b"IRRGRADP";
/// Part-file version (2: the code path).
const VERSION: u32 = 2;

/// A step's part files' bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartFiles {
    /// The records the tile made.
    pub records: Vec<u8>,
    /// The tile's pixel sums.
    pub pixels: Vec<u8>,
}

/// One part file as read back: its name (for errors) and bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NamedBytes {
    pub name: String,
    pub bytes: Vec<u8>,
}

/// A part as read back.
pub struct ReadPart {
    pub records: NamedBytes,
    pub pixels: NamedBytes,
}

/// Which farm step a tile's pass is: pass `pass` over tile `tile` of `tiles`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileStep {
    pub pass: usize,
    pub tile: u32,
    pub tiles: u32,
}

/// A part file's counters and timings.
#[derive(Serialize, Deserialize)]
struct Summary {
    counters: Counters,
    rays: u64,
    camera_seconds: f64,
    visits: u64,
}

/// The pixels of `pass` in tile `tile` of `tiles`: the pass's pixels whose block's number is
/// `tile` modulo `tiles` (interleaved blocks keep the tiles' work alike).
pub fn tile_pixels(pass: &Pass, width: u32, tiles: u32, tile: u32) -> Vec<u32> {
    pass.pixels.iter().copied().filter(|&p| block_of(p, width) % tiles == tile).collect()
}

fn farm_error(message: String) -> IntegratorError {
    CacheIntegratorError::Farm(message).into()
}

impl IrradianceCacheIntegrator {
    /// The passes of a render the farm can split, or why it cannot: every pass must be a
    /// snapshot pass (the scanline order inserts as it goes), a reshade pass can only come last,
    /// and pixel selection (it reads other tiles' pixels) and crops are refused.
    pub fn splittable_passes(&self, world: &World, opts: &RenderOptions) -> Result<Vec<Pass>, IntegratorError> {
        let order = self.settings.fill_order().name();
        if opts.crop.is_some() {
            return Err(farm_error("a farm renders the whole image; drop --crop / --pixel-bounds".into()));
        }
        if self.settings.pixel_selection && self.settings.order == OrderKind::Psr {
            return Err(farm_error(
                "pixel selection reads the pixels of other tiles; use --pixel-selection off with farm".into(),
            ));
        }
        let passes = self.passes(world, None)?;
        for (k, pass) in passes.iter().enumerate() {
            match pass.kind {
                PassKind::Snapshot => {}
                PassKind::Reshade if k + 1 == passes.len() => {}
                PassKind::Reshade => return Err(farm_error(format!("order {order}: a reshade pass before the last"))),
                PassKind::Sequential | PassKind::Shared => {
                    return Err(farm_error(format!(
                        "order {order} inserts records as it goes and cannot be split; use psr, prepass or random"
                    )))
                }
            }
        }
        Ok(passes)
    }

    /// The cache before the first pass: `cache_in`'s records, else none.
    pub fn start_cache(&self, world: &World) -> Result<Cache, IntegratorError> {
        self.initial_cache(world)
    }

    /// Reads a cache file this render wrote (`cache_out`, a farm merge), checked against the
    /// scene and settings.
    pub fn read_cache(&self, world: &World, path: &Path) -> Result<Cache, IntegratorError> {
        let s = &self.settings;
        let name = path.display().to_string();
        let data =
            read_cache_file(path).map_err(|source| CacheIntegratorError::CacheRead { path: name.clone(), source })?;
        let records = file::decode(&data, &name, &binding(s, world)).map_err(CacheIntegratorError::from)?;
        Ok(Cache::from_records(world.bounds, s.max_error, s.neighbour_clamp, records))
    }

    /// `cache` as a cache file of this render.
    pub fn encode_cache(&self, world: &World, cache: &Cache) -> Vec<u8> {
        file::encode(cache.records(), &binding(&self.settings, world))
    }

    /// Runs pass `step.pass` over tile `step.tile` of `step.tiles` against `cache` (the cache
    /// after the earlier passes' merges) and returns the part files' bytes.
    pub fn run_tile(
        &self,
        world: &World,
        opts: &RenderOptions,
        mut cache: Cache,
        step: TileStep,
    ) -> Result<PartFiles, IntegratorError> {
        let TileStep { pass, tile, tiles } = step;
        let passes = self.splittable_passes(world, opts)?;
        let Some(p) = passes.get(pass) else {
            return Err(farm_error(format!("pass {pass} does not exist (the render has {})", passes.len())));
        };
        let pool = crate::exec::thread_pool(opts.threads)?;
        let threads = pool.current_num_threads();
        let width = world.camera.width();
        let pixels = run_order(p, tile_pixels(p, width, tiles, tile), width);
        let mut ctx = Context::new(world, &self.settings, opts.sampler, opts.adaptive);
        pool.install(|| self.forecast_frame(&mut ctx, opts.spp));
        let params = LookupParams::new(&self.settings).scaled(p.error_scale);
        let hidden = indicatif::ProgressBar::hidden();
        let run = PassRun { pass: p, pixels: &pixels, params: &params, spp: opts.spp, threads, earlier: None };
        let part = pool.install(|| run.run(&ctx, &mut cache, &hidden));
        let id = PartId { pass: pass as u32, tile, tiles, code_path: world.code_path().to_string() };
        Ok(PartFiles { records: encode_records(&part, &id), pixels: encode_pixels(&part, &id, opts.aov) })
    }

    /// Merges the records of every tile's part of one pass (`records`: the records files'
    /// names and bytes) into `cache`, in canonical order.
    pub fn merge_parts(&self, world: &World, cache: &mut Cache, records: &[NamedBytes]) -> Result<(), IntegratorError> {
        let code_path = world.code_path().to_string();
        let mut all = Vec::new();
        for NamedBytes { name, bytes } in records {
            all.extend(decode_records(bytes, name, &code_path)?.records);
        }
        let records = all;
        cache.merge(records);
        Ok(())
    }

    /// The render made from the parts of every pass: `parts(k)` gives pass k's parts of all
    /// tiles. Applies them as `IrradianceCacheIntegrator::render` applies its
    /// own, so the film, records and statistics are the same.
    pub fn replay(
        &self,
        world: &World,
        opts: &RenderOptions,
        mut parts: impl FnMut(usize) -> Result<Vec<ReadPart>, IntegratorError> + Send,
    ) -> Result<(super::CacheRender, Cache), IntegratorError> {
        let start = Instant::now();
        let passes = self.splittable_passes(world, opts)?;
        let pool = crate::exec::thread_pool(opts.threads)?;
        let threads = pool.current_num_threads();
        pool.install(|| {
            let mut cache = self.initial_cache(world)?;
            let loaded = cache.len();
            let mut ctx = Context::new(world, &self.settings, opts.sampler, opts.adaptive);
            let forecast = self.forecast_frame(&mut ctx, opts.spp);
            let (w, h) = (world.camera.width(), world.camera.height());
            let mut frame = ImageInProgress::new((w * h) as usize, false, self.settings.fill_order().name());
            frame.add_forecast(forecast);
            let code_path = world.code_path().to_string();
            for (k, pass) in passes.iter().enumerate() {
                let mut whole = PassPart::default();
                for part in parts(k)? {
                    let (records, pixels) = (&part.records, &part.pixels);
                    let mut tile = decode_records(&records.bytes, &records.name, &code_path)?;
                    decode_pixels(&pixels.bytes, &pixels.name, &code_path, &mut tile, &ctx, opts.spp)?;
                    whole.extend(tile);
                }
                frame.apply(&ctx, &mut cache, pass, whole);
            }
            let film = self.finish(world, opts, &mut frame, &cache, loaded)?;
            let seconds = start.elapsed().as_secs_f64();
            let output = RenderOutput { film, rays: frame.rays, seconds, threads, details: Default::default() };
            Ok((super::CacheRender { output, stats: frame.stats }, cache))
        })
    }
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_f32s(out: &mut Vec<u8>, vs: &[f32]) {
    vs.iter().for_each(|v| out.extend_from_slice(&v.to_le_bytes()));
}

/// Which step made a part, and with which code path.
struct PartId {
    pass: u32,
    tile: u32,
    tiles: u32,
    code_path: String,
}

/// The header both part files start with.
fn header(magic: &[u8; 8], id: &PartId) -> Vec<u8> {
    let mut out = magic.to_vec();
    [VERSION, id.pass, id.tile, id.tiles].iter().for_each(|&v| put_u32(&mut out, v));
    out.extend_from_slice(&code_path_label(&id.code_path));
    out
}

/// Appends the checksum of everything before it.
fn seal(mut out: Vec<u8>) -> Vec<u8> {
    let sum = Fnv64::default().bytes(&out).finish();
    put_u64(&mut out, sum);
    out
}

/// The records file of a part (see the module doc).
fn encode_records(part: &PassPart, id: &PartId) -> Vec<u8> {
    let mut out = header(RECORDS_MAGIC, id);
    let summary =
        Summary { counters: part.counters, rays: part.rays, camera_seconds: part.camera_seconds, visits: part.visits };
    let summary = serde_json::to_vec(&summary).unwrap_or_default();
    put_u64(&mut out, summary.len() as u64);
    out.extend_from_slice(&summary);
    // Ids in file order (the merge gives the records their ids in the cache).
    let records: Vec<_> = part.records.iter().enumerate().map(|(i, (_, r))| Record { id: i as u32, ..*r }).collect();
    let blob = file::encode(&records, &file::Binding::default());
    put_u64(&mut out, blob.len() as u64);
    out.extend_from_slice(&blob);
    put_u64(&mut out, part.records.len() as u64);
    part.records.iter().for_each(|(k, _)| put_u64(&mut out, *k));
    seal(out)
}

/// The pixels file of a part (see the module doc); the AOV sums only with `aov`.
fn encode_pixels(part: &PassPart, id: &PartId, aov: bool) -> Vec<u8> {
    let mut out = header(PIXELS_MAGIC, id);
    put_u32(&mut out, aov as u32);
    put_u64(&mut out, part.pixels.len() as u64);
    for (p, s) in &part.pixels {
        put_u32(&mut out, *p);
        put_f32s(&mut out, &s.color.to_array());
        put_f32s(&mut out, &[s.one_sided]);
        put_u32(&mut out, s.one_sided_samples);
        if aov {
            let v = |v: Vec3| v.to_array();
            put_f32s(&mut out, &[v(s.direct), v(s.indirect), v(s.irradiance)].concat());
            put_f32s(&mut out, &[s.records]);
        }
    }
    put_u64(&mut out, part.revisit.len() as u64);
    for r in &part.revisit {
        put_u32(&mut out, r.pixel);
        put_u32(&mut out, r.sample);
        put_f32s(&mut out, &r.old.irradiance.to_array());
        put_u32(&mut out, r.old.records);
        out.push(r.old.one_sided.is_some() as u8);
        put_f32s(&mut out, &[r.old.one_sided.unwrap_or(0.0)]);
    }
    seal(out)
}

/// A checked cursor over a part file.
struct Cursor<'a> {
    data: &'a [u8],
    at: usize,
    name: &'a str,
}

impl<'a> Cursor<'a> {
    /// The body of a part file after its header, once magic, checksum, version and code path
    /// (against `code_path`, the reader's) are checked.
    fn open(data: &'a [u8], name: &'a str, magic: &[u8; 8], code_path: &str) -> Result<Cursor<'a>, IntegratorError> {
        if data.len() < magic.len() + 8 || &data[..8] != magic {
            return Err(farm_error(format!("{name}: not a farm part file")));
        }
        let (body, sum) = data.split_at(data.len() - 8);
        if Fnv64::default().bytes(body).finish().to_le_bytes() != sum {
            return Err(farm_error(format!("{name}: checksum mismatch (corrupt farm part file)")));
        }
        let mut c = Cursor { data: body, at: 8, name };
        let version = c.u32()?;
        if version != VERSION {
            return Err(farm_error(format!("{name}: farm part file version {version}, expected {VERSION}")));
        }
        let _pass_tile_tiles = (c.u32()?, c.u32()?, c.u32()?);
        let label = c.take(CODE_PATH_BYTES)?;
        if label != code_path_label(code_path) {
            let found = String::from_utf8_lossy(label).trim_end_matches('\0').to_string();
            return Err(farm_error(format!(
                "{name}: made with {found}, this job traces with {code_path}; run that step again on a node of the plan's code path"
            )));
        }
        Ok(c)
    }
    /// Checks that the whole body was read.
    fn close(self) -> Result<(), IntegratorError> {
        if self.at != self.data.len() {
            return Err(farm_error(format!(
                "{}: {} unexpected bytes at the end",
                self.name,
                self.data.len() - self.at
            )));
        }
        Ok(())
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], IntegratorError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.data.len());
        let end = end.ok_or_else(|| farm_error(format!("{}: truncated farm part file", self.name)))?;
        let bytes = &self.data[self.at..end];
        self.at = end;
        Ok(bytes)
    }
    fn u8(&mut self) -> Result<u8, IntegratorError> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, IntegratorError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap_or_default()))
    }
    fn u64(&mut self) -> Result<u64, IntegratorError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap_or_default()))
    }
    fn f32(&mut self) -> Result<f32, IntegratorError> {
        Ok(f32::from_le_bytes(self.take(4)?.try_into().unwrap_or_default()))
    }
    fn vec3(&mut self) -> Result<Vec3, IntegratorError> {
        Ok(Vec3::new(self.f32()?, self.f32()?, self.f32()?))
    }
    /// A count of items of at least `bytes` bytes each that the rest of the file can hold.
    fn count(&mut self, bytes: usize) -> Result<usize, IntegratorError> {
        let n = self.u64()?;
        if n > ((self.data.len() - self.at) / bytes.max(1)) as u64 {
            return Err(farm_error(format!("{}: farm part file counts more items than it holds", self.name)));
        }
        Ok(n as usize)
    }
}

/// Parses a records file: the part's records with their keys, counters and timings.
fn decode_records(data: &[u8], name: &str, code_path: &str) -> Result<PassPart, IntegratorError> {
    let mut c = Cursor::open(data, name, RECORDS_MAGIC, code_path)?;
    let n = c.count(1)?;
    let summary: Summary = serde_json::from_slice(c.take(n)?)
        .map_err(|e| farm_error(format!("{name}: bad summary in farm part file: {e}")))?;
    let n = c.count(1)?;
    let records = file::decode(c.take(n)?, name, &file::Binding::default()).map_err(CacheIntegratorError::from)?;
    let keys = c.count(8)?;
    if keys != records.len() {
        return Err(farm_error(format!("{name}: {keys} keys for {} records", records.len())));
    }
    let mut part = PassPart {
        counters: summary.counters,
        rays: summary.rays,
        camera_seconds: summary.camera_seconds,
        visits: summary.visits,
        ..Default::default()
    };
    for r in records {
        part.records.push((c.u64()?, r));
    }
    c.close()?;
    Ok(part)
}

/// Parses a pixels file into `part`; the revisited samples' camera hits are traced again with
/// the render's context and spp (they are pure functions of pixel and sample).
fn decode_pixels(
    data: &[u8],
    name: &str,
    code_path: &str,
    part: &mut PassPart,
    ctx: &Context,
    spp: u32,
) -> Result<(), IntegratorError> {
    let mut c = Cursor::open(data, name, PIXELS_MAGIC, code_path)?;
    let aov = c.u32()? != 0;
    for _ in 0..c.count(if aov { 64 } else { 24 })? {
        let pixel = c.u32()?;
        let mut sum =
            PixelSum { color: c.vec3()?, one_sided: c.f32()?, one_sided_samples: c.u32()?, ..Default::default() };
        if aov {
            (sum.direct, sum.indirect, sum.irradiance, sum.records) = (c.vec3()?, c.vec3()?, c.vec3()?, c.f32()?);
        }
        part.pixels.push((pixel, sum));
    }
    let mut revisits = Vec::new();
    for _ in 0..c.count(29)? {
        let (pixel, sample, irradiance, records) = (c.u32()?, c.u32()?, c.vec3()?, c.u32()?);
        let (has, value) = (c.u8()?, c.f32()?);
        revisits.push((pixel, sample, Shaded { irradiance, records, one_sided: (has != 0).then_some(value) }));
    }
    c.close()?;
    let how = ctx.camera_sampling(false);
    let w = ctx.world.camera.width();
    part.revisit = revisits
        .par_iter()
        .map_init(
            || ctx.world.tracer(),
            |tracer, &(pixel, sample, old)| {
                let hit = camera_hit(tracer, how, PixelSample { pixel: Pixel::of_index(pixel, w), index: sample, spp });
                let share = sample_share(ctx.world, ctx.sampler, Pixel::of_index(pixel, w), sample, spp);
                Revisit { pixel, sample, hit, old, shares: SampleShares::of(&hit, share, spp) }
            },
        )
        .collect();
    Ok(())
}
