//! The hemisphere gather of one record (§1): stratified M×N cosine-weighted strata (Ward &
//! Heckbert) or unstratified cosine-weighted directions. Each stratum's ray depends only on
//! (record key, stratum index), so the gather may be split across threads and still give the
//! same numbers; sums are always taken afterwards in stratum order.
use super::Hemisphere;
use crate::embree::Ray;
use crate::integrator::incident_radiance;
use crate::sampler::{cosine_hemisphere, hash3, Frame, Stream};
use crate::world::{SurfaceHit, Tracer, World};
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::TAU;

/// Domain constant separating gather streams from pixel streams.
const GATHER_DOMAIN: u64 = 0x1ca5_e0f0_9a7e_5eed;

/// The random key of a record's gather: a hash of the creating camera sample (pixel, sample)
/// and a constant, so it never coincides with the pixel streams `Stream::new(pixel, sample)`.
pub fn gather_key(pixel: u64, sample: u64) -> u64 {
    hash3(GATHER_DOMAIN, pixel, sample)
}

/// M polar rings × N azimuthal sectors with M·N ≈ `rays` and N ≈ πM (§1.1).
pub fn strata(rays: u32) -> (usize, usize) {
    let m = ((rays as f64 / std::f64::consts::PI).sqrt().round() as usize).max(1);
    let n = ((rays as f64 / m as f64).round() as usize).max(3);
    (m, n)
}

/// Per-direction results of a gather (§1.3). Stratified: index j·N + k (ring j, sector k).
#[derive(Clone, Debug, Default)]
pub struct GatherSamples {
    /// Rings M (0 for an unstratified gather).
    pub m: usize,
    /// Sectors N (for an unstratified gather: the number of rays).
    pub n: usize,
    /// The frame (s, t, n) with s × t = n that generated the directions.
    pub frame_s: Vec3,
    pub frame_t: Vec3,
    pub normal: Vec3,
    /// L_jk (RGB).
    pub radiance: Vec<Vec3>,
    /// 1/r_jk (0 for a miss: r = ∞).
    pub inv_distance: Vec<f32>,
    /// ω_jk (unit, world space).
    pub direction: Vec<Vec3>,
    /// Rays traced (gather rays plus the shadow and bounce rays behind them).
    pub rays_traced: u64,
}

impl GatherSamples {
    pub fn is_stratified(&self) -> bool {
        self.m > 0
    }
    /// Number of gather directions.
    pub fn len(&self) -> usize {
        self.radiance.len()
    }
    pub fn is_empty(&self) -> bool {
        self.radiance.is_empty()
    }
}

/// How a gather spends threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parallelism {
    /// All strata on the calling thread.
    Serial,
    /// Strata split over the current rayon pool (results identical to `Serial`).
    Rayon,
}

/// Direction of stratum `index` and the stream its ray continues with (§1.1 jitter).
#[inline]
fn direction(hemisphere: Hemisphere, m: usize, n: usize, frame: &Frame, key: u64, index: usize) -> (Vec3, Stream) {
    let mut stream = Stream::new(key, index as u64);
    let u = stream.next2();
    let local = match hemisphere {
        Hemisphere::Stratified => {
            let (j, k) = (index / n, index % n);
            // θ_j = asin(√((j+X)/M)), φ_k = 2π(k+Y)/N
            let s2 = (j as f32 + u.x) / m as f32;
            let phi = TAU * (k as f32 + u.y) / n as f32;
            let st = s2.sqrt();
            Vec3::new(st * phi.cos(), st * phi.sin(), (1.0 - s2).max(0.0).sqrt())
        }
        Hemisphere::Cosine => cosine_hemisphere(u),
    };
    (frame.to_world(local), stream)
}

/// One stratum's result: (L, 1/r, ω, rays traced).
pub type StratumResult = (Vec3, f32, Vec3, u64);

/// Everything that decides a gather's rays: the stratum results are a pure function of this
/// and the stratum index, whichever thread traces them.
#[derive(Clone, Copy, Debug)]
pub struct GatherJob {
    pub hit: SurfaceHit,
    pub hemisphere: Hemisphere,
    pub m: usize,
    pub n: usize,
    pub bounces: u32,
    pub key: u64,
    frame: Frame,
}

impl GatherJob {
    /// A gather of `rays` directions at `hit` carrying `bounces` bounces, jitter seeded by `key`.
    pub fn new(hit: &SurfaceHit, hemisphere: Hemisphere, rays: u32, bounces: u32, key: u64) -> GatherJob {
        let (m, n) = match hemisphere {
            Hemisphere::Stratified => strata(rays),
            Hemisphere::Cosine => (0, rays.max(1) as usize),
        };
        GatherJob { hit: *hit, hemisphere, m, n, bounces, key, frame: Frame::new(hit.normal) }
    }

    /// Number of directions.
    pub fn count(&self) -> usize {
        match self.hemisphere {
            Hemisphere::Stratified => self.m * self.n,
            Hemisphere::Cosine => self.n,
        }
    }

    /// Traces stratum `index`: incident radiance with `bounces − 1` further bounces and the
    /// environment on a miss (`incident_radiance`).
    pub fn trace(&self, tracer: &mut Tracer, index: usize) -> StratumResult {
        let before = tracer.rays;
        let (w, mut stream) = direction(self.hemisphere, self.m.max(1), self.n, &self.frame, self.key, index);
        if w.dot(self.hit.geometric_normal) <= 0.0 {
            // Below the geometric surface (shading normals): no light, as in the path tracer.
            return (Vec3::ZERO, 0.0, w, 0);
        }
        let ray = Ray::new(self.hit.spawn(w), w);
        let (l, dist) = incident_radiance(tracer, &ray, self.bounces.saturating_sub(1), true, &mut stream);
        let inv = if dist.is_finite() && dist > 0.0 { 1.0 / dist } else { 0.0 };
        (l, inv, w, tracer.rays - before)
    }

    /// Traces strata `range` in order.
    pub fn trace_range(&self, world: &World, range: std::ops::Range<usize>, out: &mut Vec<StratumResult>) {
        let mut tracer = world.tracer();
        out.extend(range.map(|i| self.trace(&mut tracer, i)));
    }

    /// Collects the stratum results (in stratum order) into samples.
    pub fn assemble(&self, results: impl IntoIterator<Item = StratumResult>) -> GatherSamples {
        let count = self.count();
        let mut out = GatherSamples {
            m: if self.hemisphere == Hemisphere::Stratified { self.m } else { 0 },
            n: self.n,
            frame_s: self.frame.s,
            frame_t: self.frame.t,
            normal: self.hit.normal,
            radiance: Vec::with_capacity(count),
            inv_distance: Vec::with_capacity(count),
            direction: Vec::with_capacity(count),
            rays_traced: 0,
        };
        for (l, inv, w, r) in results {
            out.radiance.push(l);
            out.inv_distance.push(inv);
            out.direction.push(w);
            out.rays_traced += r;
        }
        out
    }
}

/// Gathers incident radiance over the hemisphere of `hit.normal`: `rays` directions, each
/// traced with [`incident_radiance`] carrying `bounces − 1` further bounces and the
/// environment on a miss. `key` seeds the jitter (see [`gather_key`]).
pub fn gather(
    world: &World,
    hit: &SurfaceHit,
    hemisphere: Hemisphere,
    rays: u32,
    bounces: u32,
    key: u64,
    parallelism: Parallelism,
) -> GatherSamples {
    let job = GatherJob::new(hit, hemisphere, rays, bounces, key);
    let count = job.count();
    let mut results = Vec::with_capacity(count);
    match parallelism {
        Parallelism::Serial => job.trace_range(world, 0..count, &mut results),
        Parallelism::Rayon => {
            // One contiguous block of strata per thread.
            let blocks = rayon::current_num_threads().clamp(1, count.max(1));
            let per = count.div_ceil(blocks);
            let parts: Vec<Vec<StratumResult>> = (0..blocks)
                .into_par_iter()
                .with_max_len(1)
                .map(|b| {
                    let mut part = Vec::with_capacity(per);
                    job.trace_range(world, b * per..((b + 1) * per).min(count), &mut part);
                    part
                })
                .collect();
            results.extend(parts.into_iter().flatten());
        }
    }
    job.assemble(results)
}
