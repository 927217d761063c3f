//! The hemisphere gather of one record (§1): stratified M×N cosine-weighted strata (Ward &
//! Heckbert) or unstratified cosine-weighted directions. Each stratum's ray depends only on
//! (record key, stratum index), so the gather may be split across threads and still give the
//! same numbers; sums are always taken afterwards in stratum order.
use super::Hemisphere;
use crate::embree::Ray;
use crate::integrator::incident_radiance;
use crate::sampler::{cosine_hemisphere, hash3, Frame, Stream};
use crate::world::{SurfaceHit, World};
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
    let (m, n) = match hemisphere {
        Hemisphere::Stratified => strata(rays),
        Hemisphere::Cosine => (0, rays.max(1) as usize),
    };
    let count = match hemisphere {
        Hemisphere::Stratified => m * n,
        Hemisphere::Cosine => n,
    };
    let frame = Frame::new(hit.normal);
    let deeper = bounces.saturating_sub(1);
    let trace = |tracer: &mut crate::world::Tracer, index: usize| -> (Vec3, f32, Vec3, u64) {
        let before = tracer.rays;
        let (w, mut stream) = direction(hemisphere, m.max(1), n, &frame, key, index);
        if w.dot(hit.geometric_normal) <= 0.0 {
            // Below the geometric surface (shading normals): no light, as in the path tracer.
            return (Vec3::ZERO, 0.0, w, 0);
        }
        let ray = Ray::new(hit.spawn(w), w);
        let (l, dist) = incident_radiance(tracer, &ray, deeper, true, &mut stream);
        let inv = if dist.is_finite() && dist > 0.0 { 1.0 / dist } else { 0.0 };
        (l, inv, w, tracer.rays - before)
    };
    let results: Vec<(Vec3, f32, Vec3, u64)> = match parallelism {
        Parallelism::Serial => {
            let mut tracer = world.tracer();
            (0..count).map(|i| trace(&mut tracer, i)).collect()
        }
        Parallelism::Rayon => (0..count)
            .into_par_iter()
            .with_min_len(64)
            .map_init(|| world.tracer(), |tracer, i| trace(tracer, i))
            .collect(),
    };
    let mut out = GatherSamples {
        m: if hemisphere == Hemisphere::Stratified { m } else { 0 },
        n,
        frame_s: frame.s,
        frame_t: frame.t,
        normal: hit.normal,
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
