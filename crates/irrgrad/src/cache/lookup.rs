//! Lookups in the cache: Ward's weighted interpolation with gradients (§2.1, §3.1), the
//! behind test, the elliptical distance of §3.7, the spacing bound (§3.8) and the blends of
//! §3.10, with the buffers a thread reuses between lookups (one octree walk shared by the
//! samples of a pixel). Sections (§) refer to `docs/irradiance-caching.md`.
use super::{Cache, CacheSettings};
use glam::Vec3;

/// The result of interpolating the cache at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interpolation {
    /// Interpolated irradiance (RGB), each channel ≥ 0.
    pub irradiance: Vec3,
    /// Records that contributed (weight > 1/a).
    pub records: u32,
    /// One-sidedness of the contributing records (§6.3 item 4, unit-vector form):
    /// |Σ w_i t_i| / Σ w_i with t_i the unit direction from the lookup point to record i projected
    /// onto the tangent plane; 0 = records surround the point (interpolation), 1 = all on one side
    /// (extrapolation). 0 when the point is exactly at a record.
    pub one_sidedness: f32,
    /// The value came from the spacing bound (§3.8): no record passed the error test, the
    /// records within a·R_min did.
    pub bounded: bool,
}

/// What the interpolation needs from the settings, copied once.
#[derive(Clone, Copy, Debug)]
pub struct LookupParams {
    pub max_error: f32,
    pub rotation: bool,
    pub translation: bool,
    pub gradient_cap: bool,
    /// The spacing bound of §3.8 ([`CacheSettings::spacing_bound`]; 0 = off).
    pub spacing_bound: u32,
    /// `false`: every lookup misses ([`CacheSettings::interpolate`]).
    pub interpolate: bool,
}

impl LookupParams {
    pub fn new(s: &CacheSettings) -> LookupParams {
        let g = s.effective_gradients();
        LookupParams {
            max_error: s.max_error,
            rotation: g.rotation(),
            translation: g.translation(),
            gradient_cap: s.gradient_cap,
            spacing_bound: s.spacing_bound,
            interpolate: s.interpolate,
        }
    }

    /// The same lookup with the threshold scaled by `factor` (a stricter prepass, §4.3).
    pub fn scaled(&self, factor: f32) -> LookupParams {
        LookupParams { max_error: self.max_error * factor, ..*self }
    }
}

/// A record's part in a lookup: its id, Ward weight and extrapolated irradiance.
#[derive(Clone, Copy, Debug)]
struct Contribution {
    /// The record's id (layered: an overlay's ids follow the cache's).
    record: u32,
    /// Ward's weight 1/ε (∞ for an exact hit).
    weight: f32,
    /// The record's irradiance extrapolated to the lookup by its gradients, clamped at 0.
    irradiance: Vec3,
}

/// Reusable buffer of one lookup's contributions (no allocation per lookup).
#[derive(Default)]
pub struct LookupScratch {
    contributions: Vec<Contribution>,
    /// Records within a·R_min that failed the error test (§3.8).
    bounded: Vec<Contribution>,
    stack: Vec<u32>,
    /// The records that may reach some point of the last [`Neighbourhood`] looked up in, with
    /// their (P_i, a·R_i), and what they were found for: the samples of one pixel share one
    /// octree walk.
    near: Vec<(u32, glam::Vec4)>,
    near_key: Option<NearKey>,
}

/// A ball around the hit points of one pixel's camera samples: lookups at points inside it
/// may share one octree walk ([`Cache::interpolate_layered_near`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbourhood {
    pub centre: Vec3,
    pub radius: f32,
}

/// What a [`LookupScratch`]'s shared walk was made for: which cache (its generation and
/// length, since records are only ever added), the threshold scale and the ball.
#[derive(Clone, Copy, Debug, PartialEq)]
struct NearKey {
    generation: u64,
    len: usize,
    scale: f32,
    ball: Neighbourhood,
}

impl LookupScratch {
    /// After a lookup that found nothing: the records within a·R_min of it that the error test
    /// refused (same hemisphere, not in front; counted only with the spacing bound on, §3.8).
    /// Some: records are close but not reused, so a new one will be reused little (§3.9).
    pub fn refused_within_spacing(&self) -> u32 {
        self.bounded.len() as u32
    }

    /// The ids of those records, in the order the lookup met them.
    pub fn refused_records(&self) -> impl Iterator<Item = u32> + '_ {
        self.bounded.iter().map(|b| b.record)
    }
}

impl Cache {
    /// First-order interpolation at (p, n) (§2.1, §3.1, §7.3): Ward weight
    /// w = 1/(|P−P_i|/R_i + √(1−n·n_i)), records with w > 1/a, behind test with ε = 0.05·a·R_i,
    /// per-channel value E_i + (n_i × n)·∇_r E_i + (P−P_i)·∇_t E_i clamped at 0. Contributions are
    /// summed in record-id order, so the result does not depend on the octree's layout.
    /// A query exactly at a record (zero error) returns that record's E (the weight's limit).
    pub fn interpolate(
        &self,
        p: Vec3,
        n: Vec3,
        params: &LookupParams,
        scratch: &mut LookupScratch,
    ) -> Option<Interpolation> {
        self.interpolate_layered(None, p, n, params, scratch)
    }

    /// [`Cache::interpolate`] over this cache and the records of `overlay` together, as if
    /// the overlay's records had been inserted after this cache's (ids continue). A pass block's
    /// own new records are such an overlay over the frozen cache of the pass (§4.6).
    pub fn interpolate_layered(
        &self,
        overlay: Option<&Cache>,
        p: Vec3,
        n: Vec3,
        params: &LookupParams,
        scratch: &mut LookupScratch,
    ) -> Option<Interpolation> {
        self.interpolate_layered_near(overlay, p, n, None, params, scratch)
    }

    /// [`Cache::interpolate_layered`] at a point `p` inside `near` (the ball of its pixel's
    /// samples): this cache's candidates come from one octree walk per ball, kept in `scratch`
    /// for the next lookup in the same ball, instead of one walk per sample. The records found,
    /// and so the result, are exactly those of [`Cache::interpolate_layered`]: the walk keeps
    /// every record that may reach some point of the ball, and each lookup then tests its own
    /// point. `None`, or a `p` outside the ball, walks for `p` alone.
    pub fn interpolate_layered_near(
        &self,
        overlay: Option<&Cache>,
        p: Vec3,
        n: Vec3,
        near: Option<Neighbourhood>,
        params: &LookupParams,
        scratch: &mut LookupScratch,
    ) -> Option<Interpolation> {
        scratch.contributions.clear();
        scratch.bounded.clear();
        if !params.interpolate {
            return None;
        }
        match near.filter(|b| (p - b.centre).length_squared() <= b.radius * b.radius) {
            Some(ball) => self.collect_near(p, n, ball, params, scratch),
            None => self.collect(p, n, params, scratch, 0),
        }
        let offset = self.records.len() as u32;
        if let Some(overlay) = overlay {
            overlay.collect(p, n, params, scratch, offset);
        }
        let is_bounded =
            scratch.contributions.is_empty() && scratch.bounded.len() >= params.spacing_bound.max(1) as usize;
        if is_bounded {
            std::mem::swap(&mut scratch.contributions, &mut scratch.bounded);
        }
        self.blend(overlay, p, n, &mut scratch.contributions, is_bounded)
    }

    /// After a lookup that found nothing: the blend of the records it refused within their
    /// minimum spacing (as the spacing bound blends them, §3.8), whatever their number; `None`
    /// when there were none. §3.10 uses it where those records are sub-pixel ones.
    pub fn blend_refused(
        &self,
        overlay: Option<&Cache>,
        p: Vec3,
        n: Vec3,
        scratch: &mut LookupScratch,
    ) -> Option<Interpolation> {
        self.blend(overlay, p, n, &mut scratch.bounded, true)
    }

    /// Ward's weighted mean of `contributions` (id, weight, extrapolated E), summed in record-id
    /// order; an exact hit returns that record's E.
    fn blend(
        &self,
        overlay: Option<&Cache>,
        p: Vec3,
        n: Vec3,
        contributions: &mut [Contribution],
        is_bounded: bool,
    ) -> Option<Interpolation> {
        let record = |id: u32| self.layered_record(overlay, id);
        if contributions.is_empty() {
            return None;
        }
        contributions.sort_unstable_by_key(|c| c.record);
        let count = contributions.len() as u32;
        if let Some(exact) = contributions.iter().find(|c| c.weight.is_infinite()) {
            return Some(Interpolation {
                irradiance: record(exact.record).irradiance,
                records: count,
                one_sidedness: 0.0,
                bounded: is_bounded,
            });
        }
        let (mut sw, mut se, mut st) = (0.0f32, Vec3::ZERO, Vec3::ZERO);
        for &Contribution { record: id, weight: w, irradiance: e } in contributions.iter() {
            sw += w;
            se += w * e;
            // §6.3 item 4: unit tangent-plane direction to the record.
            let d = record(id).position - p;
            st += w * (d - n * d.dot(n)).normalize_or_zero();
        }
        Some(Interpolation {
            irradiance: se / sw,
            records: count,
            one_sidedness: (st.length() / sw).min(1.0),
            bounded: is_bounded,
        })
    }

    /// The octree holds the cache's own a·R_i; a lookup at another threshold (a scaled
    /// prepass, §4.3) scales them by a_lookup / a_cache (§3.1).
    fn reach_scale(&self, params: &LookupParams) -> f32 {
        if self.max_error > 0.0 {
            params.max_error / self.max_error
        } else {
            1.0
        }
    }

    /// [`Cache::collect`] (offset 0) from the candidates of `ball`'s shared walk, walking the
    /// octree only when `scratch` holds none for it.
    fn collect_near(&self, p: Vec3, n: Vec3, ball: Neighbourhood, params: &LookupParams, scratch: &mut LookupScratch) {
        let scale = self.reach_scale(params);
        let key = NearKey { generation: self.generation, len: self.records.len(), scale, ball };
        if scratch.near_key != Some(key) {
            scratch.near.clear();
            let near = &mut scratch.near;
            // Padded so that rounding cannot drop a record the per-point test would keep.
            let margin = ball.radius * (1.0 + 1e-4) + 1e-6 * ball.centre.abs().max_element();
            self.octree
                .for_each_reaching_within(ball.centre, scale, margin, &mut scratch.stack, |id, k| near.push((id, k)));
            scratch.near_key = Some(key);
        }
        let LookupScratch { contributions, bounded, near, .. } = scratch;
        for &(id, k) in near.iter() {
            let w = k.w * scale;
            if (p - k.truncate()).length_squared() < w * w {
                self.answer(p, n, params, id, Answers { contributions, bounded }, 0);
            }
        }
    }

    /// Pushes this cache's records that answer a lookup at (p, n) into `scratch` (those passing
    /// the error test into `contributions`, those kept aside by the spacing bound into
    /// `bounded`), with ids offset by `offset`. Cheap rejection first, in the octree:
    /// |P − P_i| ≥ a·R_i means error ≥ a.
    fn collect(&self, p: Vec3, n: Vec3, params: &LookupParams, scratch: &mut LookupScratch, offset: u32) {
        let scale = self.reach_scale(params);
        let LookupScratch { contributions, bounded, stack, .. } = scratch;
        self.octree.for_each_reaching(p, scale, stack, |id| {
            self.answer(p, n, params, id, Answers { contributions, bounded }, offset)
        });
    }

    /// The tests of a lookup at (p, n) for record `id`, which reaches `p`: pushed into
    /// `answers.contributions` if it passes the error test, into `answers.bounded` if only the
    /// spacing bound keeps it.
    #[inline(always)]
    fn answer(&self, p: Vec3, n: Vec3, params: &LookupParams, id: u32, answers: Answers<'_>, offset: u32) {
        let Answers { contributions, bounded } = answers;
        let a = params.max_error;
        let r = &self.records[id as usize];
        let cos_n = n.dot(r.normal);
        if cos_n <= 0.0 {
            return;
        }
        let d = p - r.position;
        // §3.1 behind test: reject records lying in front of P.
        if d.dot(n + r.normal) * 0.5 < -0.05 * a * r.radius {
            return;
        }
        // §3.1, elliptical §3.7.
        let error = r.distance_term(d) + (1.0 - cos_n).max(0.0).sqrt();
        // §3.8: within the minimum spacing a record is kept aside whatever its error.
        let spaced = error >= a;
        if spaced && !(params.spacing_bound > 0 && d.length_squared() < (a * r.min_radius).powi(2)) {
            return;
        }
        let mut e = r.irradiance;
        if params.rotation {
            let axis = r.normal.cross(n); // n_i × n (§2.1)
            e += Vec3::new(
                r.rotational_gradient[0].dot(axis),
                r.rotational_gradient[1].dot(axis),
                r.rotational_gradient[2].dot(axis),
            );
        }
        if params.translation {
            let s = if params.gradient_cap { r.translation_scale() } else { 1.0 };
            e += s * Vec3::new(
                r.translational_gradient[0].dot(d),
                r.translational_gradient[1].dot(d),
                r.translational_gradient[2].dot(d),
            );
        }
        let w = if error > 0.0 { 1.0 / error } else { f32::INFINITY };
        if spaced {
            bounded.push(Contribution { record: id + offset, weight: w, irradiance: e.max(Vec3::ZERO) });
        } else {
            contributions.push(Contribution { record: id + offset, weight: w, irradiance: e.max(Vec3::ZERO) });
        }
    }
}

/// Where a lookup's tests put the records that answer it.
struct Answers<'s> {
    /// Records that pass the error test.
    contributions: &'s mut Vec<Contribution>,
    /// Records only the spacing bound keeps (§3.8).
    bounded: &'s mut Vec<Contribution>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::Record;

    /// A flat record at `p` facing +z with radius `r` and no gradients.
    fn flat_record(p: Vec3, r: f32) -> Record {
        Record {
            id: 0,
            position: p,
            normal: Vec3::Z,
            irradiance: Vec3::ONE,
            rotational_gradient: [Vec3::ZERO; 3],
            translational_gradient: [Vec3::ZERO; 3],
            radius: r,
            raw_radius: r,
            min_radius: 0.0,
            max_radius: f32::INFINITY,
            axis: Vec3::ZERO,
            minor_radius: 0.0,
        }
    }

    /// 400 records of many sizes scattered around the origin (a fixed sequence, no randomness);
    /// `tilted`: some tilted past the error threshold, found within their minimum spacing.
    fn scattered_cache(tilted: bool) -> Cache {
        let mut cache = Cache::new((Vec3::splat(-2.0), Vec3::splat(2.0)), 0.1, false);
        for i in 0..400u32 {
            let t = i as f32;
            let p = Vec3::new((t * 0.618).fract() - 0.5, (t * 0.414).fract() - 0.5, 0.0) * 0.4;
            let r = 0.02 + 0.3 * (t * 0.732).fract();
            let irradiance = Vec3::splat(1.0 + (t * 0.1).sin());
            let record = if tilted {
                let normal = Vec3::new(0.3 * (t * 0.29).fract(), 0.0, 1.0).normalize();
                Record { irradiance, normal, min_radius: r, ..flat_record(p, r) }
            } else {
                Record { irradiance, ..flat_record(p, r) }
            };
            cache.insert(record);
        }
        cache
    }

    #[test]
    fn lookups_sharing_a_pixel_ball_find_what_single_lookups_find() {
        let mut cache = scattered_cache(false);
        let params = LookupParams::new(&CacheSettings::default());
        let ball = Neighbourhood { centre: Vec3::new(0.01, -0.02, 0.0), radius: 0.004 };
        let (mut single, mut shared) = (LookupScratch::default(), LookupScratch::default());
        let mut found = 0;
        for k in 0..64u32 {
            let phi = k as f32 * 2.4;
            // Points inside the ball, up to its rim.
            let p = ball.centre + Vec3::new(phi.cos(), phi.sin(), 0.0) * ball.radius * (k as f32 / 63.0);
            let one = cache.interpolate(p, Vec3::Z, &params, &mut single);
            let near = cache.interpolate_layered_near(None, p, Vec3::Z, Some(ball), &params, &mut shared);
            assert_eq!(one.map(|i| (i.irradiance, i.records)), near.map(|i| (i.irradiance, i.records)), "{p}");
            found += one.is_some() as u32;
        }
        assert!(found > 32, "the test should find records ({found})");
        // One walk served them all; a new record (a longer cache) forces a new walk.
        let key = shared.near_key;
        cache.insert(flat_record(ball.centre, 0.5));
        let with = cache.interpolate_layered_near(None, ball.centre, Vec3::Z, Some(ball), &params, &mut shared);
        assert_ne!(shared.near_key, key);
        assert_eq!(
            with.map(|i| i.records),
            cache.interpolate(ball.centre, Vec3::Z, &params, &mut single).map(|i| i.records)
        );
    }

    #[test]
    fn lookups_in_a_row_of_pixel_balls_find_what_single_lookups_find() {
        let cache = scattered_cache(true);
        let params = LookupParams { spacing_bound: 1, ..LookupParams::new(&CacheSettings::default()) };
        let (mut single, mut shared) = (LookupScratch::default(), LookupScratch::default());
        let (mut found, mut refused) = (0, 0);
        // A row of pixel balls a little more than a radius apart: each takes its own walk.
        for b in 0..40u32 {
            let ball = Neighbourhood { centre: Vec3::new(-0.1 + 0.007 * b as f32, 0.02, 0.0), radius: 0.004 };
            for k in 0..4u32 {
                let phi = (4 * b + k) as f32 * 2.4;
                let p = ball.centre + Vec3::new(phi.cos(), phi.sin(), 0.0) * ball.radius * (k as f32 / 3.0);
                let one = cache.interpolate(p, Vec3::Z, &params, &mut single);
                let near = cache.interpolate_layered_near(None, p, Vec3::Z, Some(ball), &params, &mut shared);
                assert_eq!(one, near, "{p}");
                assert!(single.refused_records().eq(shared.refused_records()), "{p}");
                found += one.is_some() as u32;
                refused += single.refused_within_spacing();
            }
        }
        assert!(found > 40 && refused > 0, "the test should find and refuse records ({found}, {refused})");
    }

    #[test]
    fn lookups_along_a_run_of_pixels_sharing_one_ball_find_what_single_lookups_find() {
        // The passes share one walk between the samples of a run of a row's pixels: a ball
        // eight pixels long holding 32 lookups, one walk in all.
        let cache = scattered_cache(true);
        let params = LookupParams { spacing_bound: 1, ..LookupParams::new(&CacheSettings::default()) };
        let (mut single, mut shared) = (LookupScratch::default(), LookupScratch::default());
        let (mut found, mut records) = (0, 0);
        for run in 0..12u32 {
            let start = Vec3::new(-0.12 + 0.02 * run as f32, -0.03 + 0.005 * run as f32, 0.0);
            let points: Vec<Vec3> =
                (0..32u32).map(|k| start + Vec3::new(0.0025 * (k / 4) as f32, 0.0006 * (k % 4) as f32, 0.0)).collect();
            let centre = points.iter().sum::<Vec3>() / points.len() as f32;
            let radius = points.iter().map(|p| (*p - centre).length()).fold(0.0f32, f32::max);
            let ball = Neighbourhood { centre, radius };
            for p in points {
                let one = cache.interpolate(p, Vec3::Z, &params, &mut single);
                let near = cache.interpolate_layered_near(None, p, Vec3::Z, Some(ball), &params, &mut shared);
                assert_eq!(one, near, "{p}");
                assert!(single.refused_records().eq(shared.refused_records()), "{p}");
                found += one.is_some() as u32;
                records += one.map_or(0, |i| i.records);
            }
        }
        assert!(found > 100 && records > found, "the lookups should blend several records ({found}, {records})");
    }

    #[test]
    fn a_scaled_lookup_reaches_the_scaled_radius() {
        let (a, r) = (0.1, 0.5);
        let bounds = (Vec3::splat(-10.0), Vec3::splat(10.0));
        let mut cache = Cache::new(bounds, a, false);
        cache.insert(flat_record(Vec3::new(0.3, -0.2, 0.0), r));
        let params = LookupParams {
            max_error: a,
            rotation: true,
            translation: true,
            gradient_cap: true,
            spacing_bound: 0,
            interpolate: true,
        };
        let mut scratch = LookupScratch::default();
        // On a flat surface the error is |d|/R: found iff |d| < f·a·R.
        for (t, expect_1, expect_15) in
            [(0.5, true, true), (1.2, false, true), (1.45, false, true), (1.55, false, false)]
        {
            for dir in [Vec3::X, Vec3::Y, -Vec3::X, Vec3::new(0.6, 0.8, 0.0)] {
                let p = Vec3::new(0.3, -0.2, 0.0) + dir * (t * a * r);
                let at_1 = cache.interpolate(p, Vec3::Z, &params, &mut scratch).is_some();
                let at_15 = cache.interpolate(p, Vec3::Z, &params.scaled(1.5), &mut scratch).is_some();
                assert_eq!((at_1, at_15), (expect_1, expect_15), "|d| = {t}·a·R along {dir}");
            }
        }
        // A stricter lookup (the prepass's 0.75) stops at 0.75·a·R.
        let p = Vec3::new(0.3 + 0.8 * a * r, -0.2, 0.0);
        assert!(cache.interpolate(p, Vec3::Z, &params.scaled(0.75), &mut scratch).is_none());
        assert!(cache.interpolate(p, Vec3::Z, &params, &mut scratch).is_some());
    }
}
