//! The hemisphere of one record (§1): stratified M×N cosine-weighted strata (Ward & Heckbert)
//! or unstratified cosine-weighted directions. A [`GatherPlan`] makes each stratum's direction
//! from (record key, stratum index) alone — the caller traces them, on any thread — and
//! collects the caller's per-direction radiance and distance, in stratum order, into
//! [`GatherSamples`], from which [`super::gradients`] computes the record.
use super::Hemisphere;
use crate::sampler::{cosine_hemisphere, hash3, Frame, Sampler, SamplerKind, Stream};
use glam::Vec3;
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

/// Direction of stratum `index` and the stream its ray continues with (§1.1 jitter: the
/// stream's first pair, domain `key`, sample `index` — Sobol jitter is stratified over strata).
#[inline]
fn direction(plan: &GatherPlan, m: usize, index: usize) -> (Vec3, Stream) {
    let (hemisphere, n, frame) = (plan.hemisphere, plan.n, &plan.frame);
    let mut stream = plan.sampler.stream(plan.key, index as u64);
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

/// What one traced direction gave: incident radiance L, 1/r (0 for a miss), the direction
/// (from [`GatherPlan::direction`]) and the rays it cost (the gather ray plus the shadow and
/// bounce rays behind it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StratumResult {
    pub radiance: Vec3,
    pub inv_distance: f32,
    pub direction: Vec3,
    pub rays: u64,
}

/// The directions of one record's gather: a pure function of (normal, hemisphere, rays, key).
#[derive(Clone, Copy, Debug)]
pub struct GatherPlan {
    pub hemisphere: Hemisphere,
    /// Rings M (stratified) and sectors N (for an unstratified gather: N = the ray count).
    pub m: usize,
    pub n: usize,
    pub key: u64,
    frame: Frame,
    /// The numbers of the jitter and of the paths behind it (independent unless set).
    sampler: Sampler,
}

impl GatherPlan {
    /// `rays` directions around `normal`, jitter seeded by `key` (see [`gather_key`]).
    pub fn new(normal: Vec3, hemisphere: Hemisphere, rays: u32, key: u64) -> GatherPlan {
        let (m, n) = match hemisphere {
            Hemisphere::Stratified => strata(rays),
            Hemisphere::Cosine => (0, rays.max(1) as usize),
        };
        let sampler = Sampler::of(SamplerKind::Independent);
        GatherPlan { hemisphere, m, n, key, frame: Frame::new(normal), sampler }
    }

    /// The same directions drawn with `sampler`'s numbers.
    pub fn with_sampler(self, sampler: Sampler) -> GatherPlan {
        GatherPlan { sampler, ..self }
    }

    /// Number of directions.
    pub fn count(&self) -> usize {
        match self.hemisphere {
            Hemisphere::Stratified => self.m * self.n,
            Hemisphere::Cosine => self.n,
        }
    }

    /// Stratum `index`'s direction (world space) and the random stream its path continues with.
    pub fn direction(&self, index: usize) -> (Vec3, Stream) {
        direction(self, self.m.max(1), index)
    }

    /// Collects the per-stratum results (in stratum order) into samples.
    pub fn assemble(&self, results: impl IntoIterator<Item = StratumResult>) -> GatherSamples {
        let count = self.count();
        let mut out = GatherSamples {
            m: if self.hemisphere == Hemisphere::Stratified { self.m } else { 0 },
            n: self.n,
            frame_s: self.frame.s,
            frame_t: self.frame.t,
            normal: self.frame.n,
            radiance: Vec::with_capacity(count),
            inv_distance: Vec::with_capacity(count),
            direction: Vec::with_capacity(count),
            rays_traced: 0,
        };
        for r in results {
            out.radiance.push(r.radiance);
            out.inv_distance.push(r.inv_distance);
            out.direction.push(r.direction);
            out.rays_traced += r.rays;
        }
        out
    }
}
