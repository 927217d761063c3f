//! Ward's irradiance cache with Ward & Heckbert rotational and translational gradients: data
//! and maths only. Nothing here traces a ray, spawns a thread or parses a command line (as
//! Mitsuba's irradiance cache, the records' gradients are computed from radiance the caller
//! hands in); the `irradiancecache` integrator does the tracing and the pass scheduling.
//!
//! Formulas cite sections (§) of `docs/irradiance-caching.md`. Pieces: [`gather`] (the
//! hemisphere's directions and the per-direction results), [`gradients`] (irradiance, gradients,
//! record radius), [`hessian`] (the irradiance Hessian and elliptical radii of §3.7),
//! [`record`] (a record and its radius clamps), [`octree`] (spatial index),
//! [`Cache`] (records + index; its lookups, §2.1/§3.1, in `lookup.rs`), [`order`] (the pixel sequences that
//! fill the cache), [`mod@file`] (the cache-file format), [`settings`] (the declared settings).
pub mod file;
pub mod gather;
pub mod gradients;
pub mod hessian;
mod lookup;
pub mod octree;
pub mod order;
pub mod record;
pub mod settings;
#[cfg(test)]
mod test_support;

pub use lookup::{Interpolation, LookupParams, LookupScratch, Neighbourhood};
pub use record::Record;
pub use settings::{CacheSettings, ErrorControl, FrameFallback, Gradients, Hemisphere, RadiusMode};

use glam::Vec3;
use octree::Octree;

/// Errors reading or writing a cache file.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: not an irrgrad cache file")]
    NotACacheFile { path: String },
    #[error("{path}: cache file version {found}, this build reads version {expected}")]
    Version { path: String, found: u32, expected: u32 },
    #[error("{path}: unknown cache-file flags {flags:#x}")]
    Flags { path: String, flags: u32 },
    #[error("{path}: truncated or oversized cache file ({found} bytes, expected {expected})")]
    Truncated { path: String, found: u64, expected: u64 },
    #[error("{path}: checksum mismatch (corrupt cache file)")]
    Checksum { path: String },
    #[error("{path}: the cache file was made for a different scene")]
    SceneMismatch { path: String },
    #[error(
        "{path}: the cache file was made with {found}, this run traces with {expected}; its records would differ \
         in rounding from this run's (pass the file's code path with --embree-config isa=…, or make the file again)"
    )]
    CodePathMismatch { path: String, found: String, expected: String },
    #[error("{path}: the cache file was made with other settings: {what}")]
    SettingsMismatch { path: String, what: String },
    #[error("{path}: bad cache-file header: {message}")]
    BadHeader { path: String, message: String },
    #[error("{path}: record {index} is invalid: {message}")]
    BadRecord { path: String, index: usize, message: String },
}

/// Source of [`Cache`] generations: every cache, and every clone of one, gets its own.
static GENERATIONS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn next_generation() -> u64 {
    GENERATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// The records plus their octree. Records are only added through [`Cache::insert`] /
/// [`Cache::merge`] (which assign ids in insertion order), so a `&Cache` is a read-only snapshot
/// that many threads may interpolate from at once.
#[derive(Debug)]
pub struct Cache {
    records: Vec<Record>,
    octree: Octree,
    max_error: f32,
    neighbour_clamp: bool,
    /// Tells this cache from every other (clones included) for [`LookupScratch`]'s shared walks.
    generation: u64,
}

impl Clone for Cache {
    fn clone(&self) -> Cache {
        Cache {
            records: self.records.clone(),
            octree: self.octree.clone(),
            max_error: self.max_error,
            neighbour_clamp: self.neighbour_clamp,
            generation: next_generation(),
        }
    }
}

impl Cache {
    /// An empty cache over the scene bounds `bounds`, for threshold `max_error`.
    pub fn new(bounds: (Vec3, Vec3), max_error: f32, neighbour_clamp: bool) -> Cache {
        Cache {
            records: Vec::new(),
            octree: Octree::new(bounds),
            max_error,
            neighbour_clamp,
            generation: next_generation(),
        }
    }

    /// A cache holding `records` as they are (already clamped, e.g. read from a file); ids are
    /// reassigned in order.
    pub fn from_records(bounds: (Vec3, Vec3), max_error: f32, neighbour_clamp: bool, records: Vec<Record>) -> Cache {
        let mut cache = Cache::new(bounds, max_error, neighbour_clamp);
        for (i, mut r) in records.into_iter().enumerate() {
            r.id = i as u32;
            cache.octree.insert(r.id, r.position, max_error * r.radius);
            cache.records.push(r);
        }
        cache
    }

    pub fn records(&self) -> &[Record] {
        &self.records
    }

    pub fn len(&self) -> usize {
        self.records.len()
    }

    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Adds a record: neighbour clamping against the records already here (§3.2.5, §7.2; not for
    /// Hessian records, §3.7),
    /// final clamp of R to [min, max], then octree insertion. Returns its id.
    pub fn insert(&mut self, record: Record) -> u32 {
        self.insert_over(None, record)
    }

    /// [`Cache::insert`] into an overlay over the frozen cache `below`
    /// ([`Cache::interpolate_layered`]): the record is also clamped by `below`'s neighbours,
    /// which themselves stay as they are (they change only in the pass's final merge).
    pub fn insert_over(&mut self, below: Option<&Cache>, mut record: Record) -> u32 {
        let id = self.records.len() as u32;
        record.id = id;
        // Hessian records take no part: their radii already see the occluders (§3.7).
        if self.neighbour_clamp && !record.is_elliptical() {
            if let Some(below) = below {
                below.clamp_by_neighbours(&mut record);
            }
            self.clamp_neighbours(&mut record);
        }
        record.radius = record.raw_radius.clamp(record.min_radius, record.max_radius);
        self.octree.insert(id, record.position, self.max_error * record.radius);
        self.records.push(record);
        id
    }

    /// Adds records created against a frozen snapshot, in canonical order: sorted by `key`
    /// (e.g. pixel index then sample index), ties kept in the given order (§4.4 merge).
    pub fn merge(&mut self, mut pending: Vec<(u64, Record)>) {
        pending.sort_by_key(|(k, _)| *k);
        for (_, r) in pending {
            self.insert(r);
        }
    }

    /// Křivánek's neighbour clamping on raw radii: R_q ≤ R_j + |P_q − P_j| and vice versa for
    /// every existing record j whose influence overlaps q's (§3.2.5).
    fn clamp_neighbours(&mut self, q: &mut Record) {
        for j in self.clamp_by_neighbours(q) {
            let rj = &mut self.records[j as usize];
            let d = (q.position - rj.position).length();
            if d >= self.max_error * (q.raw_radius.min(q.max_radius) + rj.radius) || q.normal.dot(rj.normal) <= 0.0 {
                continue;
            }
            let shrunk = rj.raw_radius.min(q.raw_radius + d);
            if shrunk < rj.raw_radius {
                rj.raw_radius = shrunk;
                // Shrinking keeps the octree valid (the record stays in a node big enough).
                rj.radius = rj.raw_radius.clamp(rj.min_radius, rj.max_radius);
                self.octree.shrink(j, self.max_error * rj.radius);
            }
        }
    }

    /// The first half of [`Cache::clamp_neighbours`]: R_q ≤ R_j + |P_q − P_j| for every record j
    /// here whose influence overlaps q's; returns the ids looked at, in order.
    fn clamp_by_neighbours(&self, q: &mut Record) -> Vec<u32> {
        let reach = self.max_error * q.raw_radius.min(q.max_radius);
        let mut ids = Vec::new();
        self.octree.query_ball(q.position, reach, |id| ids.push(id));
        ids.sort_unstable();
        for &j in &ids {
            let rj = &self.records[j as usize];
            let d = (q.position - rj.position).length();
            if d >= self.max_error * (q.raw_radius.min(q.max_radius) + rj.radius) || q.normal.dot(rj.normal) <= 0.0 {
                continue;
            }
            q.raw_radius = q.raw_radius.min(rj.raw_radius + d);
        }
        ids
    }

    /// Record `id` of this cache with `overlay` over it (the ids of
    /// [`Cache::interpolate_layered`]: the overlay's follow this cache's).
    pub fn layered_record<'c>(&'c self, overlay: Option<&'c Cache>, id: u32) -> &'c Record {
        let offset = self.records.len() as u32;
        match overlay {
            Some(o) if id >= offset => &o.records[(id - offset) as usize],
            _ => &self.records[id as usize],
        }
    }
}
