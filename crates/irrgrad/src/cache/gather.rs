//! The hemisphere of one record (§1): stratified M×N cosine-weighted strata (Ward & Heckbert)
//! or unstratified cosine-weighted directions. A [`GatherPlan`] makes each stratum's direction
//! from (record key, stratum index) alone — the caller traces them, on any thread — and
//! collects the caller's per-direction radiance and distance, in stratum order, into
//! [`GatherSamples`], from which [`super::gradients`] computes the record. With adaptive rays
//! (Radiance's `-as`, §1.4) the plan then picks, from the first pass's results alone, the
//! strata that get extra samples; each stratum keeps the mean of its samples.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::Hemisphere;
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::{cosine_hemisphere, hash3, DomainStreams, Frame, Sampler, SamplerKind, Stream};
use std::f32::consts::TAU;

/// Domain constant separating gather streams from pixel streams.
const GATHER_DOMAIN: u64 = 0x1ca5_e0f0_9a7e_5eed;
/// Domain constant of the extra (adaptive) samples' streams (§1.4).
const EXTRA_DOMAIN: u64 = 0xad0a_7e5a_3b1e_5eed;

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
    /// L_jk (RGB): the mean over the stratum's samples (§1.4).
    pub radiance: Vec<Vec3>,
    /// 1/r_jk (0 for a miss: r = ∞): the mean over the stratum's samples above the geometric
    /// surface, i.e. the stratum's harmonic-mean distance (§1.4).
    pub inv_distance: Vec<f32>,
    /// 1/r of the nearest hit among the stratum's samples (= `inv_distance` for one sample):
    /// the nearest surface seen in the stratum, whose silhouette moves with P (∇_t, §1.4).
    pub inv_nearest: Vec<f32>,
    /// ω_jk (unit, world space): the normalised mean of the stratum's sample directions.
    pub direction: Vec<Vec3>,
    /// Per stratum: the fraction f_jk of its samples that left above the geometric surface (the
    /// rest, possible with shading normals, were not traced and count L = 0 in E). The radius
    /// weighs the stratum by f_jk, ∇_t skips the edges of strata with f_jk < 1 (§1.1).
    pub above_fraction: Vec<f32>,
    /// Per stratum: samples taken (1 + its adaptive extras).
    pub samples: Vec<u32>,
    /// Gather directions planned (Σ samples, the `gather_rays` stat).
    pub gather_rays: u64,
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
    /// f_jk of stratum `i` (1 where not recorded).
    #[inline]
    pub fn above(&self, i: usize) -> f32 {
        self.above_fraction.get(i).copied().unwrap_or(1.0)
    }
    /// Whether some sample of stratum `i` left below the geometric surface (its edges are left
    /// out of ∇_t, §1.1).
    #[inline]
    pub fn touches_surface(&self, i: usize) -> bool {
        self.above(i) < 1.0
    }
}

/// Direction of stratum `index` jittered by `u`, its stream's first two numbers (§1.1 jitter).
#[inline]
fn direction(hemisphere: Hemisphere, m: usize, n: usize, frame: &Frame, u: Vec2, index: usize) -> Vec3 {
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
    frame.to_world(local)
}

/// What one traced direction gave: incident radiance L, 1/r (0 for a miss), the direction
/// (from [`GatherPlan::direction`]), the rays it cost (the gather ray plus the shadow and
/// bounce rays behind it) and whether it left below the geometric surface (not traced, L = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StratumResult {
    pub radiance: Vec3,
    pub inv_distance: f32,
    pub direction: Vec3,
    pub rays: u64,
    pub below_surface: bool,
}

/// One adaptive extra sample: stratum `stratum`'s `index`-th extra (1, 2, …; 0 is the first pass).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExtraSample {
    pub stratum: u32,
    pub index: u32,
}

/// Rec. 709 luminance, the brightness the adaptive measure compares (§1.4).
fn luminance(c: Vec3) -> f64 {
    irrgrad_math::metrics::luminance(c) as f64
}

/// Per stratum of an M×N gather, the spread its radiance shows against its 4 (j, k) neighbours
/// (§1.4): σ_jk = √(½ · mean over neighbours of (Y_jk − Y_nb)²), k wrapping around, j not.
/// Pairs with a below-surface stratum are skipped (their L = 0 is not a variation of the scene).
fn stratum_spread(m: usize, n: usize, first: &[StratumResult]) -> Vec<f64> {
    let y: Vec<f64> = first.iter().map(|r| luminance(r.radiance)).collect();
    let below: Vec<bool> = first.iter().map(|r| r.below_surface).collect();
    let mut out = vec![0.0; m * n];
    for j in 0..m {
        for k in 0..n {
            let i = j * n + k;
            if below[i] {
                continue;
            }
            // Right and left (k wraps; N ≥ 3, so neither is i), then up and down (j does not).
            let right = j * n + if k + 1 == n { 0 } else { k + 1 };
            let left = j * n + if k == 0 { n - 1 } else { k - 1 };
            let (mut sum, mut count) = (0.0, 0u32);
            let mut add = |nb: usize| {
                if nb != i && !below[nb] {
                    sum += (y[i] - y[nb]).powi(2);
                    count += 1;
                }
            };
            add(right);
            add(left);
            if j > 0 {
                add(i - n);
            }
            if j + 1 < m {
                add(i + n);
            }
            if count > 0 {
                out[i] = (0.5 * sum / count as f64).sqrt();
            }
        }
    }
    out
}

/// Splits `budget` extra samples over strata in proportion to `weights` (Neyman allocation,
/// §1.4), rounding by largest remainder (ties to the lower index): deterministic, and the
/// counts sum to `budget` unless every weight is 0 (then no extras).
pub fn allocate(weights: &[f64], budget: u32) -> Vec<u32> {
    let total: f64 = weights.iter().filter(|w| w.is_finite() && **w > 0.0).sum();
    let mut counts = vec![0u32; weights.len()];
    if budget == 0 || total <= 0.0 {
        return counts;
    }
    let share = |w: f64| if w.is_finite() && w > 0.0 { w / total * budget as f64 } else { 0.0 };
    let mut given = 0u32;
    let mut remainders = Vec::with_capacity(weights.len());
    for (i, &w) in weights.iter().enumerate() {
        // 0 ≤ q ≤ budget: truncation is the floor, and exact (no call to libm's floor).
        let q = share(w);
        counts[i] = q as u32;
        given += counts[i];
        remainders.push((q - counts[i] as f64, i));
    }
    // The `left` largest remainders (a strict order: ties go to the lower index) each get one
    // more; which those are needs no full sort.
    let left = (budget.saturating_sub(given) as usize).min(remainders.len());
    if left > 0 && left < remainders.len() {
        remainders.select_nth_unstable_by(left - 1, |a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    }
    for &(_, i) in &remainders[..left] {
        counts[i] += 1;
    }
    counts
}

/// The directions of one record's gather: a pure function of (normal, hemisphere, rays, key),
/// and, with adaptive rays, of the first pass's results.
#[derive(Clone, Copy, Debug)]
pub struct GatherPlan {
    pub hemisphere: Hemisphere,
    /// Rings M (stratified) and sectors N (for an unstratified gather: N = the ray count).
    pub m: usize,
    pub n: usize,
    pub key: u64,
    /// Extra samples spread over the strata after the first pass (§1.4; stratified only).
    pub adaptive_rays: u32,
    frame: Frame,
    /// The numbers of the jitter and of the paths behind it (independent unless set): the
    /// streams of the record's key, one per stratum.
    streams: DomainStreams,
}

impl GatherPlan {
    /// `rays` directions around `normal`, jitter seeded by `key` (see [`gather_key`]).
    pub fn new(normal: Vec3, hemisphere: Hemisphere, rays: u32, key: u64) -> GatherPlan {
        let (m, n) = match hemisphere {
            Hemisphere::Stratified => strata(rays),
            Hemisphere::Cosine => (0, rays.max(1) as usize),
        };
        let streams = Sampler::of(SamplerKind::Independent).domain(key);
        GatherPlan { hemisphere, m, n, key, adaptive_rays: 0, frame: Frame::new(normal), streams }
    }

    /// The same plan with `extra` adaptive samples (ignored for an unstratified gather).
    pub fn with_adaptive_rays(self, extra: u32) -> GatherPlan {
        let adaptive_rays = if self.hemisphere == Hemisphere::Stratified { extra } else { 0 };
        GatherPlan { adaptive_rays, ..self }
    }

    /// The same directions drawn with `sampler`'s numbers.
    pub fn with_sampler(self, sampler: Sampler) -> GatherPlan {
        GatherPlan { streams: sampler.domain(self.key), ..self }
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
        let (u, stream) = self.streams.first_pair(index as u64);
        (direction(self.hemisphere, self.m.max(1), self.n, &self.frame, u, index), stream)
    }

    /// An extra sample's direction, jittered anew inside its stratum, and its stream: keyed by
    /// (record key, stratum, extra index), so it never depends on the thread tracing it.
    pub fn extra_direction(&self, extra: ExtraSample) -> (Vec3, Stream) {
        let mut stream = Stream::new(hash3(EXTRA_DOMAIN, self.key, extra.index as u64), extra.stratum as u64);
        let u = stream.next2();
        (direction(self.hemisphere, self.m.max(1), self.n, &self.frame, u, extra.stratum as usize), stream)
    }

    /// The extra samples the first pass's `first` results (in stratum order) call for: the
    /// adaptive budget spread by `stratum_spread` with [`allocate`], in stratum order (§1.4).
    pub fn extra_samples(&self, first: &[StratumResult]) -> Vec<ExtraSample> {
        if self.adaptive_rays == 0 || self.hemisphere != Hemisphere::Stratified || first.len() != self.count() {
            return Vec::new();
        }
        let counts = allocate(&stratum_spread(self.m, self.n, first), self.adaptive_rays);
        let mut out = Vec::with_capacity(self.adaptive_rays as usize);
        for (stratum, &c) in counts.iter().enumerate() {
            out.extend((1..=c).map(|index| ExtraSample { stratum: stratum as u32, index }));
        }
        out
    }

    /// Collects the first pass's results (in stratum order) and the extra samples' (`extras`,
    /// from [`Self::extra_samples`], with their results) into per-stratum means (§1.4).
    pub fn assemble(&self, first: Vec<StratumResult>, extras: &[(ExtraSample, StratumResult)]) -> GatherSamples {
        // Every stratum as its first sample (bit-identical to a gather without extras), then
        // the strata with extras (in stratum order) replaced by the means of their samples.
        let inv_distance: Vec<f32> = first.iter().map(|r| r.inv_distance).collect();
        let mut out = GatherSamples {
            m: if self.hemisphere == Hemisphere::Stratified { self.m } else { 0 },
            n: self.n,
            frame_s: self.frame.s,
            frame_t: self.frame.t,
            normal: self.frame.n,
            radiance: first.iter().map(|r| r.radiance).collect(),
            inv_nearest: inv_distance.clone(),
            inv_distance,
            direction: first.iter().map(|r| r.direction).collect(),
            above_fraction: first.iter().map(|r| if r.below_surface { 0.0 } else { 1.0 }).collect(),
            samples: vec![1; first.len()],
            gather_rays: 0,
            rays_traced: first.iter().map(|r| r.rays).sum(),
        };
        debug_assert!(extras.windows(2).all(|p| p[0].0.stratum <= p[1].0.stratum), "extras in stratum order");
        for group in extras.chunk_by(|a, b| a.0.stratum == b.0.stratum) {
            let i = group[0].0.stratum as usize;
            let Some(r) = first.get(i) else { continue };
            let (mut l, mut w, mut inv, mut above, mut n) = (r.radiance.as_dvec3(), r.direction, 0.0f64, 0u32, 1u32);
            let mut nearest = r.inv_distance;
            if !r.below_surface {
                (inv, above) = (r.inv_distance as f64, 1);
            }
            for (_, x) in group {
                out.rays_traced += x.rays;
                l += x.radiance.as_dvec3();
                w += x.direction;
                if !x.below_surface {
                    inv += x.inv_distance as f64;
                    above += 1;
                }
                nearest = nearest.max(x.inv_distance);
                n += 1;
            }
            out.radiance[i] = (l / n as f64).as_vec3();
            out.inv_distance[i] = if above > 0 { (inv / above as f64) as f32 } else { 0.0 };
            out.inv_nearest[i] = nearest;
            out.direction[i] = w.normalize_or(r.direction);
            out.above_fraction[i] = above as f32 / n as f32;
            out.samples[i] = n;
        }
        out.gather_rays = out.samples.iter().map(|&c| c as u64).sum();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(l: f32) -> StratumResult {
        StratumResult { radiance: Vec3::splat(l), inv_distance: 0.5, direction: Vec3::Z, rays: 1, below_surface: false }
    }

    #[test]
    fn allocation_follows_the_weights_and_sums_to_the_budget() {
        assert_eq!(allocate(&[1.0, 1.0, 2.0], 8), vec![2, 2, 4]);
        assert_eq!(allocate(&[1.0, 1.0, 1.0], 2), vec![1, 1, 0]);
        assert_eq!(allocate(&[0.0, 0.0], 5), vec![0, 0]);
        assert_eq!(allocate(&[3.0, f64::NAN, 1.0], 7).iter().sum::<u32>(), 7);
    }

    /// The largest remainders picked by selection are those a full sort picks (ties, zeros
    /// and repeated weights included).
    #[test]
    fn allocation_by_selection_is_allocation_by_sorting() {
        let sorted = |weights: &[f64], budget: u32| {
            let total: f64 = weights.iter().filter(|w| w.is_finite() && **w > 0.0).sum();
            let share = |w: f64| if w.is_finite() && w > 0.0 { w / total * budget as f64 } else { 0.0 };
            let mut counts: Vec<u32> = weights.iter().map(|&w| share(w).floor() as u32).collect();
            let given: u32 = counts.iter().sum();
            let mut r: Vec<(f64, usize)> =
                weights.iter().enumerate().map(|(i, &w)| (share(w) - share(w).floor(), i)).collect();
            r.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            r.iter().take(budget.saturating_sub(given) as usize).for_each(|&(_, i)| counts[i] += 1);
            counts
        };
        let mut rng = super::super::test_support::SplitMix(0xa110_ca7e);
        for case in 0..300 {
            let len = 1 + rng.below(600);
            let levels = [0.0, 1.0, 2.0, 0.5];
            let weights: Vec<f64> = (0..len)
                .map(|_| if case % 3 == 0 { rng.pick(&levels) } else { rng.unit_f64() * rng.unit_f64() })
                .collect();
            let budget = rng.below(400) as u32;
            assert_eq!(allocate(&weights, budget), sorted(&weights, budget), "case {case}");
        }
    }

    #[test]
    fn extras_go_to_the_strata_beside_an_edge_and_their_means_are_stored() {
        let plan = GatherPlan::new(Vec3::Z, Hemisphere::Stratified, 64, 7).with_adaptive_rays(32);
        let (m, n) = (plan.m, plan.n);
        // A bright half-hemisphere: sectors k < n/2 see 1, the rest 0.
        let first: Vec<StratumResult> = (0..m * n).map(|i| result(if i % n < n / 2 { 1.0 } else { 0.0 })).collect();
        let extras = plan.extra_samples(&first);
        assert_eq!(extras.len(), 32);
        assert_eq!(extras, plan.extra_samples(&first), "deterministic");
        for e in &extras {
            let k = e.stratum as usize % n;
            assert!([0, n / 2 - 1, n / 2, n - 1].contains(&k), "extra in sector {k}");
        }
        let paired: Vec<_> = extras.iter().map(|&e| (e, result(0.25))).collect();
        let s = plan.assemble(first.clone(), &paired);
        assert_eq!(s.gather_rays, (m * n + 32) as u64);
        let i = extras[0].stratum as usize;
        let c = s.samples[i] as f32;
        let expected = (first[i].radiance.x + 0.25 * (c - 1.0)) / c;
        assert!((s.radiance[i].x - expected).abs() < 1e-6);
        // Different extra indices jitter differently inside the same stratum.
        let (a, _) = plan.extra_direction(ExtraSample { stratum: 3, index: 1 });
        let (b, _) = plan.extra_direction(ExtraSample { stratum: 3, index: 2 });
        assert_ne!(a, b);
        // Without a budget nothing changes.
        let plain = GatherPlan::new(Vec3::Z, Hemisphere::Stratified, 64, 7);
        assert!(plain.extra_samples(&first).is_empty());
    }
}
