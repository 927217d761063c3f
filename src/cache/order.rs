//! The order in which camera samples fill and read the cache (§4).
//!
//! An order is a list of [`Pass`]es over pixel indices (y·width + x). Each pass says how new
//! records become visible:
//! - [`PassKind::Sequential`]: the pass is processed one sample at a time in the listed order and
//!   every miss inserts its record at once, so later samples see it (classic lazy scanline; one
//!   thread for lookups, the gathers themselves are parallel).
//! - [`PassKind::Snapshot`]: the cache is frozen for the pass (a `&Cache` shared by all threads),
//!   samples are processed in parallel, each miss makes a pending record, and after the pass the
//!   pending records are merged in canonical (pixel, sample) order ([`super::Cache::merge`]), so
//!   the result does not depend on thread count (§4.4, §4.6).
//!
//! `shade` says whether a pass produces the pixels' values (a prepass only creates records).
//! Every pixel must be shaded by exactly one pass (the last shading pass that lists it wins).
//! To add an order: implement [`FillOrder`] and add an [`OrderKind`] variant.

/// How new records of a pass become visible (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassKind {
    Sequential,
    Snapshot,
}

/// One pass over a set of pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pass {
    /// Pixel indices y·width + x, in processing order (Sequential) or any order (Snapshot).
    pub pixels: Vec<u32>,
    pub kind: PassKind,
    /// Whether this pass's lookups give the pixels' final values.
    pub shade: bool,
}

/// A cache-filling order.
pub trait FillOrder: Send + Sync {
    /// Name for statistics and logs.
    fn name(&self) -> &'static str;
    /// The passes over a `width` × `height` image.
    fn passes(&self, width: u32, height: u32) -> Vec<Pass>;
}

/// Lazy scanline order (PBRT1 / the write-up): one sequential pass, row-major.
#[derive(Clone, Copy, Debug, Default)]
pub struct Scanline;

impl FillOrder for Scanline {
    fn name(&self) -> &'static str {
        "scanline"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        vec![Pass { pixels: (0..width * height).collect(), kind: PassKind::Sequential, shade: true }]
    }
}

/// Row-synchronous order: one snapshot pass per row, top to bottom. Rows are looked up in
/// parallel against the records of the rows above; a row's misses are merged after it in
/// pixel order. (A simple parallel, thread-count-independent order; it exercises the
/// snapshot machinery the prepass/PSR orders build on.)
#[derive(Clone, Copy, Debug, Default)]
pub struct Rows;

impl FillOrder for Rows {
    fn name(&self) -> &'static str {
        "rows"
    }
    fn passes(&self, width: u32, height: u32) -> Vec<Pass> {
        (0..height)
            .map(|y| Pass { pixels: (y * width..(y + 1) * width).collect(), kind: PassKind::Snapshot, shade: true })
            .collect()
    }
}

/// The orders the integrator knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum OrderKind {
    /// Lazy scanline order (sequential).
    #[default]
    Scanline,
    /// One snapshot pass per row (parallel within a row).
    Rows,
}

impl OrderKind {
    pub fn order(self) -> Box<dyn FillOrder> {
        match self {
            OrderKind::Scanline => Box::new(Scanline),
            OrderKind::Rows => Box::new(Rows),
        }
    }
}
