//! The order in which camera samples fill and read the cache (§4 of `docs/irradiance-caching.md`).
//!
//! An order is a list of [`Pass`]es over pixel indices (y·width + x). Each pass says how new
//! records become visible:
//! - [`PassKind::Sequential`]: the pass is processed one sample at a time in the listed order and
//!   every miss inserts its record at once, so later samples see it (classic lazy scanline; one
//!   thread for lookups, the gathers themselves are parallel).
//! - [`PassKind::Snapshot`]: the cache is frozen for the pass (a `&Cache` shared by all threads),
//!   samples are processed in parallel, each miss makes a pending record (used for its own
//!   sample), and after the pass the pending records are merged in canonical order, key
//!   pixel·spp + sample ([`super::Cache::merge`]; neighbour clamping happens there), so the result
//!   does not depend on thread count (§4.4, §4.6).
//! - [`PassKind::Reshade`]: a snapshot pass; after its merge, every sample of the pass is looked
//!   up again in the merged cache and the samples whose value changed (the misses' neighbours)
//!   are re-shaded, so the pass's pixels are exactly what the final cache gives (the prepass's
//!   shading pass, §4.4 "Prepass flavour"; one iteration: a re-shade cannot miss).
//! - [`PassKind::Shared`]: benchmark arm only (hidden orders): all threads look up and insert into
//!   one cache behind a `RwLock` at once, no pass barrier — the unsynchronised design of
//!   pbrt-v2 / Mitsuba (§4.5). Not deterministic.
//!
//! `shade` says whether a pass produces the pixels' values (a prepass only creates records);
//! `error_scale` multiplies the threshold a for the pass's lookups (a stricter prepass, §4.3).
//! Every pixel must be shaded by exactly one pass. To add an order: implement [`FillOrder`] and
//! add an [`OrderKind`] variant.
use irrgrad_math::sampler::permute;
use irrgrad_math::settings::Choice;

/// How new records of a pass become visible (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassKind {
    Sequential,
    Snapshot,
    Reshade,
    Shared,
}

impl PassKind {
    /// The kind's name in farm plans (`irrgrad farm plan`'s `plan.json`).
    pub fn name(self) -> &'static str {
        match self {
            PassKind::Sequential => "sequential",
            PassKind::Snapshot => "snapshot",
            PassKind::Reshade => "reshade",
            PassKind::Shared => "shared",
        }
    }
}

/// One pass over a set of pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Pass {
    /// Pixel indices y·width + x, in processing order (Sequential, Shared) or raster order
    /// (snapshot kinds: the order is irrelevant there, raster keeps the merge canonical).
    pub pixels: Vec<u32>,
    pub kind: PassKind,
    /// Whether this pass's lookups give the pixels' final values.
    pub shade: bool,
    /// Factor on the error threshold a of this pass's lookups (1 except in a prepass).
    pub error_scale: f32,
}

impl Pass {
    /// A pass with `error_scale` 1.
    pub fn new(pixels: Vec<u32>, kind: PassKind, shade: bool) -> Pass {
        Pass { pixels, kind, shade, error_scale: 1.0 }
    }
}

/// Side in pixels of the square blocks a snapshot pass's deferral rounds are local to (§4.6):
/// within a pass a block sees the cache as it was at the start of the pass plus its own new
/// records only, so a pass split over processes by blocks (`irrgrad farm`) makes the same
/// records and image as one process.
pub const PASS_BLOCK: u32 = 32;

/// The [`PASS_BLOCK`] block of pixel index `pixel` (y·width + x), numbered in raster order.
pub fn block_of(pixel: u32, width: u32) -> u32 {
    let (x, y) = (pixel % width, pixel / width);
    (y / PASS_BLOCK) * width.div_ceil(PASS_BLOCK) + x / PASS_BLOCK
}

/// Blocks of a `width` × `height` image.
pub fn block_count(width: u32, height: u32) -> u32 {
    width.div_ceil(PASS_BLOCK) * height.div_ceil(PASS_BLOCK)
}

/// Reorders a snapshot pass's pixels block by block, keeping raster order inside each block
/// (a stable sort), so that chunks of the pass can end on block boundaries.
pub fn sort_by_block(pixels: &mut [u32], width: u32) {
    // Key (block, position): a stable sort by block, done as one unstable sort of u64s.
    let mut keyed: Vec<u64> =
        pixels.iter().enumerate().map(|(i, &p)| (block_of(p, width) as u64) << 32 | i as u64).collect();
    if keyed.windows(2).all(|w| w[0] <= w[1]) {
        return;
    }
    keyed.sort_unstable();
    let original = pixels.to_vec();
    pixels.iter_mut().zip(&keyed).for_each(|(p, k)| *p = original[(*k & 0xffff_ffff) as usize]);
}

/// A cache-filling order.
pub trait FillOrder: Send + Sync {
    /// Name for statistics and logs.
    fn name(&self) -> &'static str;
    /// The passes over a `width` × `height` image.
    fn passes(&self, width: u32, height: u32) -> Vec<Pass>;
}

/// Lazy scanline order (pbrt-v1's irradiance cache and the write-up): one sequential pass, row-major.
#[derive(Clone, Copy, Debug, Default)]
pub struct Scanline;

impl FillOrder for Scanline {
    fn name(&self) -> &'static str {
        "scanline"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        vec![Pass::new((0..width * height).collect(), PassKind::Sequential, true)]
    }
}

/// Base stride S of the hierarchical order: the coarse lattice is every 16th pixel in x and y
/// (§4.4 suggests 16–32 ≈ the record spacing; the default `max_pixel_spacing` is 15 px).
pub const PSR_STRIDE: u32 = 16;

/// The hierarchical coarse-to-fine levels of §4.4 (diamond–square / ICPS progression): the
/// lattice {x ≡ 0, y ≡ 0 (mod S)}, then for s = S/2 … 1 the centres {x ≡ s, y ≡ s (mod 2s)} and
/// the edges {x ≡ s, y ≡ 0} ∪ {x ≡ 0, y ≡ s (mod 2s)}: 1 + 2·log2 S pixel sets in raster order,
/// each pixel of any image size in exactly one. `stride` must be a power of two.
pub fn hierarchical_levels(width: u32, height: u32, stride: u32) -> Vec<Vec<u32>> {
    assert!(stride.is_power_of_two(), "stride must be a power of two");
    // Per coordinate, the step at which it is first on the lattice: S for multiples of S, else
    // its lowest set bit. A pixel with equal steps s < S is a centre of step s, with unequal ones
    // an edge of the smaller step; levels run S/2 (centres, edges) … 1 (centres, edges).
    let step = |v: u32| if v % stride == 0 { stride } else { 1 << v.trailing_zeros() };
    let steps = stride.trailing_zeros();
    let mut levels = vec![Vec::new(); 1 + 2 * steps as usize];
    for y in 0..height {
        let sy = step(y);
        for x in 0..width {
            let sx = step(x);
            let level = if sx == stride && sy == stride {
                0
            } else {
                let s = sx.min(sy);
                let k = (steps - 1 - s.trailing_zeros()) as usize;
                1 + 2 * k + (sx != sy) as usize
            };
            levels[level].push(y * width + x);
        }
    }
    levels.retain(|l| !l.is_empty());
    levels
}

/// The neighbours a pixel of [`hierarchical_levels`] may be interpolated from under pixel
/// selection (Akimoto, Mase & Suenaga 1991: a pixel whose surrounding samples agree is not
/// traced): at the pixel's step s, a centre pixel's four corners (x ± s, y ± s), an edge pixel's
/// four diamond neighbours (x ± s, y), (x, y ± s) — all shaded by earlier levels — clipped to
/// the image. Empty for lattice pixels (they are always traced).
pub fn selection_neighbours(x: u32, y: u32, width: u32, height: u32, stride: u32) -> Vec<(u32, u32)> {
    let low = |v: u32| if v % stride == 0 { stride } else { 1 << v.trailing_zeros() };
    let (lx, ly) = (low(x), low(y));
    let s = lx.min(ly);
    if s == stride {
        return Vec::new();
    }
    let (x, y, s) = (x as i64, y as i64, s as i64);
    let offsets: [(i64, i64); 4] =
        if lx == ly { [(-s, -s), (s, -s), (-s, s), (s, s)] } else { [(-s, 0), (s, 0), (0, -s), (0, s)] };
    offsets
        .iter()
        .map(|(dx, dy)| (x + dx, y + dy))
        .filter(|&(nx, ny)| nx >= 0 && ny >= 0 && nx < width as i64 && ny < height as i64)
        .map(|(nx, ny)| (nx as u32, ny as u32))
        .collect()
}

/// Hierarchical pass-synchronous order (§4.4, PSR/ICPS-like): one snapshot pass per level of
/// [`hierarchical_levels`] with stride [`PSR_STRIDE`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Psr;

impl FillOrder for Psr {
    fn name(&self) -> &'static str {
        "psr"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        hierarchical_levels(width, height, PSR_STRIDE)
            .into_iter()
            .map(|p| Pass::new(p, PassKind::Snapshot, true))
            .collect()
    }
}

/// Seed of the random order's permutation ([`irrgrad_math::sampler::permute`]).
const RANDOM_SEED: u32 = 0x1c0f_fee5;
/// Pixels per snapshot batch of the random order.
const RANDOM_BATCH: usize = 256;

/// The pixels in a seeded random permutation, cut into batches of `RANDOM_BATCH`, each batch
/// sorted to raster order (its merge order).
fn random_batches(width: u32, height: u32) -> Vec<Vec<u32>> {
    let n = width * height;
    let order: Vec<u32> = (0..n).map(|i| permute(i, n, RANDOM_SEED)).collect();
    order
        .chunks(RANDOM_BATCH)
        .map(|c| {
            let mut c = c.to_vec();
            c.sort_unstable();
            c
        })
        .collect()
}

/// Uniform random order (§4.3, §4.4 "Random-permutation order"): a seeded permutation of the
/// pixels processed in snapshot batches of `RANDOM_BATCH` pixels.
#[derive(Clone, Copy, Debug, Default)]
pub struct Random;

impl FillOrder for Random {
    fn name(&self) -> &'static str {
        "random"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        random_batches(width, height).into_iter().map(|p| Pass::new(p, PassKind::Snapshot, true)).collect()
    }
}

/// The pixel order of the prepass (`--prepass-order`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PrepassOrder {
    /// The hierarchical levels of the psr order.
    #[default]
    CoarseToFine,
    /// One snapshot pass per row, top to bottom.
    Scanline,
    /// The random order's batches.
    Random,
    /// An overture (Radiance's `rad` renders a low-resolution image first to fill the ambient
    /// file): the coarse-to-fine levels restricted to every [`OVERTURE_STRIDE`]-th pixel in x
    /// and y, i.e. a 1/16-resolution image, so the shading pass starts from a sparse cache.
    Overture,
}

/// Pixel stride of the overture's low-resolution image.
pub const OVERTURE_STRIDE: u32 = 4;

/// Threshold factor of the prepass: a_prepass = 0.75·a (§4.4; pbrt-v2 uses 1/1.5 on its weight
/// threshold). Measured on the write-up scene at 128², a = 0.1: 0.75 left 2 % of the shading
/// pass's samples to miss (`irrgrad-cli`'s tests/orders.rs prints the figures).
const PREPASS_ERROR_SCALE: f32 = 0.75;

/// Prepass then shade (§4.3, §4.4 "Prepass flavour"): cache-filling passes over every pixel in
/// `order` (no shading, lookups at `error_scale`·a), then one [`PassKind::Reshade`] pass over
/// the whole image at a. Each pixel is visited twice (once per phase) and shaded once.
#[derive(Clone, Copy, Debug)]
pub struct Prepass {
    pub order: PrepassOrder,
    pub error_scale: f32,
}

impl Default for Prepass {
    fn default() -> Self {
        Prepass { order: PrepassOrder::CoarseToFine, error_scale: PREPASS_ERROR_SCALE }
    }
}

impl FillOrder for Prepass {
    fn name(&self) -> &'static str {
        "prepass"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        let sets = match self.order {
            PrepassOrder::CoarseToFine => hierarchical_levels(width, height, PSR_STRIDE),
            PrepassOrder::Scanline => (0..height).map(|y| (y * width..(y + 1) * width).collect()).collect(),
            PrepassOrder::Random => random_batches(width, height),
            PrepassOrder::Overture => {
                let on_lattice = |&p: &u32| (p % width) % OVERTURE_STRIDE == 0 && (p / width) % OVERTURE_STRIDE == 0;
                let levels = hierarchical_levels(width, height, PSR_STRIDE).into_iter();
                levels
                    .map(|l| l.into_iter().filter(on_lattice).collect::<Vec<u32>>())
                    .filter(|l| !l.is_empty())
                    .collect()
            }
        };
        let mut passes: Vec<Pass> = sets
            .into_iter()
            .map(|p| Pass { pixels: p, kind: PassKind::Snapshot, shade: false, error_scale: self.error_scale })
            .collect();
        passes.push(Pass::new((0..width * height).collect(), PassKind::Reshade, true));
        passes
    }
}

/// Benchmark arm: the psr order's pixel sequence as one [`PassKind::Shared`] pass (threads take
/// pixels in that sequence and insert records into one locked cache at once).
#[derive(Clone, Copy, Debug, Default)]
pub struct SharedPsr;

impl FillOrder for SharedPsr {
    fn name(&self) -> &'static str {
        "shared-psr"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        vec![Pass::new(hierarchical_levels(width, height, PSR_STRIDE).concat(), PassKind::Shared, true)]
    }
}

/// Benchmark arm: the prepass order with its prepass as one [`PassKind::Shared`] pass.
#[derive(Clone, Copy, Debug, Default)]
pub struct SharedPrepass(pub Prepass);

impl FillOrder for SharedPrepass {
    fn name(&self) -> &'static str {
        "shared-prepass"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        let mut passes = self.0.passes(width, height);
        let last = passes.pop();
        let pixels = passes.into_iter().flat_map(|p| p.pixels).collect();
        let pre = Pass { pixels, kind: PassKind::Shared, shade: false, error_scale: self.0.error_scale };
        std::iter::once(pre).chain(last).collect()
    }
}

/// The orders the integrator knows (`--order`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OrderKind {
    /// Lazy scanline (the write-up's order): sequential, each miss's record is visible at once;
    /// lookups run on one thread (gathers use all threads); deterministic.
    #[default]
    Scanline,
    /// Cache-filling prepass at 0.75·a (pixel order: --prepass-order), then a parallel shading
    /// pass with the cache frozen; misses are gathered, merged and re-shaded; deterministic.
    Prepass,
    /// Hierarchical coarse-to-fine (stride 16 lattice, then centres and edges down to 1), one
    /// parallel snapshot pass per level, records merged in pixel order; deterministic.
    Psr,
    /// Seeded random permutation in parallel snapshot batches of 256 pixels; deterministic.
    Random,
    /// Benchmark arm: psr's sequence on one shared locked cache (not deterministic).
    SharedPsr,
    /// Benchmark arm: prepass with its prepass on one shared locked cache (not deterministic).
    SharedPrepass,
}

impl Choice for OrderKind {
    const NAMES: &'static [&'static str] = &["scanline", "prepass", "psr", "random", "shared-psr", "shared-prepass"];
    const VARIANTS: &'static [Self] = &[
        OrderKind::Scanline,
        OrderKind::Prepass,
        OrderKind::Psr,
        OrderKind::Random,
        OrderKind::SharedPsr,
        OrderKind::SharedPrepass,
    ];
}

impl OrderKind {
    /// The deterministic orders (every order but the shared-cache benchmark arms).
    pub const DETERMINISTIC: [OrderKind; 4] =
        [OrderKind::Scanline, OrderKind::Prepass, OrderKind::Psr, OrderKind::Random];
}

impl Choice for PrepassOrder {
    const NAMES: &'static [&'static str] = &["coarse-to-fine", "scanline", "random", "overture"];
    const VARIANTS: &'static [Self] =
        &[PrepassOrder::CoarseToFine, PrepassOrder::Scanline, PrepassOrder::Random, PrepassOrder::Overture];
}

impl OrderKind {
    /// The order with its default parameters.
    pub fn order(self) -> Box<dyn FillOrder> {
        self.with_prepass(PrepassOrder::default(), PREPASS_ERROR_SCALE)
    }

    /// The order; `prepass` and `error_scale` are the prepass's pixel order and threshold factor
    /// (prepass orders only).
    pub fn with_prepass(self, prepass: PrepassOrder, error_scale: f32) -> Box<dyn FillOrder> {
        let pre = Prepass { order: prepass, error_scale };
        match self {
            OrderKind::Scanline => Box::new(Scanline),
            OrderKind::Prepass => Box::new(pre),
            OrderKind::Psr => Box::new(Psr),
            OrderKind::Random => Box::new(Random),
            OrderKind::SharedPsr => Box::new(SharedPsr),
            OrderKind::SharedPrepass => Box::new(SharedPrepass(pre)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selection_neighbours_come_from_earlier_levels() {
        let (w, h, stride) = (37, 29, 8);
        let levels = hierarchical_levels(w, h, stride);
        let mut level_of = vec![usize::MAX; (w * h) as usize];
        for (l, pixels) in levels.iter().enumerate() {
            for &p in pixels {
                level_of[p as usize] = l;
            }
        }
        for (l, pixels) in levels.iter().enumerate() {
            for &p in pixels {
                let ns = selection_neighbours(p % w, p / w, w, h, stride);
                assert_eq!(ns.is_empty(), l == 0, "pixel {p} of level {l}");
                for (nx, ny) in ns {
                    assert!(level_of[(ny * w + nx) as usize] < l, "pixel {p} (level {l}) uses ({nx}, {ny})");
                }
            }
        }
        // Interior centre and edge pixels have four neighbours at their step.
        assert_eq!(selection_neighbours(4, 4, w, h, stride), vec![(0, 0), (8, 0), (0, 8), (8, 8)]);
        assert_eq!(selection_neighbours(4, 8, w, h, stride), vec![(0, 8), (8, 8), (4, 4), (4, 12)]);
    }
}
