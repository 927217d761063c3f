//! The per-sample values every pass runner shares: a camera sample's hit, what the cache gave
//! it, a sample a reshade pass looks up again, and the per-pixel sums they add to.
use crate::cache::{Cache, Interpolation, Record};
use crate::sample_clamp::SampleClamp;
use crate::world::SurfaceHit;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// A camera sample: where it hits and its direct light.
#[derive(Clone, Copy, Debug)]
pub struct CameraHit {
    pub raster: Vec2,
    pub hit: Option<SurfaceHit>,
    /// emitted + direct light at the hit, or the environment for a miss (with what a specular
    /// chain in front of the hit found, [`crate::integrator::transport::follow_chain`]).
    pub base: Vec3,
    /// The chain's throughput to `hit` (1 for a hit seen directly).
    pub weight: Vec3,
    /// The camera sample's pixel-filter weight, ±1 (1 for positive filters;
    /// [`crate::pixel_filter::PixelFilter::weight_at`]).
    pub filter_weight: f32,
    /// Whether `base` is already the filter-weighted mean over the sample's share of an edge
    /// pixel's positions (so it enters its pixel as 1/spp of it, whatever its own weight).
    pub base_is_mean: bool,
}

impl CameraHit {
    /// What the hit's irradiance is multiplied by (with 1/π): its albedo seen through the chain.
    pub fn albedo(&self) -> Vec3 {
        self.hit.map_or(Vec3::ZERO, |h| h.reflectance * self.weight)
    }
    /// The sample's radiance with the cache value `sh`: its direct part and its albedo/π times
    /// the irradiance (what the film's clamp reads).
    pub fn radiance(&self, sh: &Shaded) -> Vec3 {
        self.base + self.albedo() * FRAC_1_PI * sh.irradiance
    }
    /// The hit, when the sample needs irradiance (it hit a surface that reflects).
    pub fn needs_irradiance(&self) -> Option<SurfaceHit> {
        self.hit.filter(|h| h.reflectance != Vec3::ZERO)
    }
}

/// The per-sample outcome of the cache passes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shaded {
    pub irradiance: Vec3,
    pub records: u32,
    /// One-sidedness of the contributing records (`None`: no record of the cache contributed:
    /// no irradiance needed, or a miss using its own new record).
    pub one_sided: Option<f32>,
}

impl Shaded {
    pub(super) fn from_lookup(r: Interpolation) -> Shaded {
        Shaded { irradiance: r.irradiance, records: r.records, one_sided: Some(r.one_sidedness) }
    }
    pub(super) fn own(record: &Record) -> Shaded {
        Shaded { irradiance: record.irradiance, records: 1, one_sided: None }
    }
}

/// A reshade pass's sample that needed irradiance: looked up again after the pass's merge.
#[derive(Clone, Copy, Debug)]
pub struct Revisit {
    pub pixel: u32,
    /// The sample's index within its pixel.
    pub sample: u32,
    pub hit: CameraHit,
    /// Its value before the merge.
    pub old: Shaded,
    /// Its shares of its pixel, as it was added.
    pub shares: SampleShares,
}

/// The records a lookup sees: the cache, and a block's overlay of new records over it (the
/// snapshot runner's, §4.6), if any.
#[derive(Clone, Copy)]
pub struct LayeredCache<'c> {
    pub cache: &'c Cache,
    pub overlay: Option<&'c Cache>,
}

/// Where a new record is made: the hit of camera sample `sample` of `pixel` (a row-major index),
/// seen at `raster`, where the lookup refused `refused` records within the minimum spacing.
#[derive(Clone, Copy, Debug)]
pub struct RecordSite {
    pub raster: Vec2,
    pub hit: SurfaceHit,
    pub pixel: u32,
    pub sample: u32,
    pub refused: u32,
}

/// Per-pixel sums of the shaded samples (already divided by spp).
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelSum {
    pub color: Vec3,
    pub direct: Vec3,
    /// ρ/π·E at the first hit: the counterpart of the path tracer's `indirect` AOV.
    pub indirect: Vec3,
    pub irradiance: Vec3,
    pub records: f32,
    /// Sum and count of the samples' one-sidedness (samples with ≥ 1 contributing record).
    pub one_sided: f32,
    pub one_sided_samples: u32,
}

impl PixelSum {
    /// Adds camera sample `s` with its cache value `sh`, both parts weighed by `shares` and
    /// scaled by the film's clamp of the sample's radiance (`clamp`).
    pub fn add_sample(&mut self, s: &CameraHit, sh: &Shaded, shares: SampleShares, clamp: &SampleClamp) {
        let f = clamp.factor(s.radiance(sh));
        self.add_base(s, shares.base * f);
        self.change(s.albedo(), sh, shares.interpolated, 1, f);
    }

    /// Replaces what [`PixelSum::add_sample`] added for `s` with the cache value `old` by what
    /// it adds with `new` (a reshade pass's lookup after its merge). The direct part changes
    /// only where the clamp's factor does.
    pub fn replace_interpolated(
        &mut self,
        s: &CameraHit,
        old: &Shaded,
        new: &Shaded,
        shares: SampleShares,
        clamp: &SampleClamp,
    ) {
        let (f_old, f_new) = (clamp.factor(s.radiance(old)), clamp.factor(s.radiance(new)));
        if f_new != f_old {
            self.add_base(s, shares.base * (f_new - f_old));
        }
        let reflectance = s.albedo();
        self.change(reflectance, old, -shares.interpolated, -1, f_old);
        self.change(reflectance, new, shares.interpolated, 1, f_new);
    }

    /// Adds `w` times a sample's direct part.
    fn add_base(&mut self, s: &CameraHit, w: f32) {
        self.color += s.base * w;
        self.direct += s.base * w;
    }

    /// Adds `w` times the interpolated part (its radiance also times the clamp's factor `f`)
    /// and `count` (±1) to the one-sidedness tally.
    fn change(&mut self, reflectance: Vec3, sh: &Shaded, w: f32, count: i32, f: f32) {
        let reflected = reflectance * FRAC_1_PI * sh.irradiance * (w * f);
        self.color += reflected;
        self.indirect += reflected;
        self.irradiance += sh.irradiance * w;
        self.records += sh.records as f32 * w;
        if let Some(o) = sh.one_sided {
            self.one_sided += o * count as f32;
            self.one_sided_samples = self.one_sided_samples.wrapping_add_signed(count);
        }
    }
}

/// A camera sample's shares of its pixel: of its direct part (1/spp where it is already the
/// mean of an edge pixel's positions, [`CameraHit::base_is_mean`]) and of its interpolated
/// part (1/spp, or under a filter with negative lobes its share of the pixel's mean,
/// `crate::pixel_filter::PixelMean::share`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleShares {
    pub base: f32,
    pub interpolated: f32,
}

impl SampleShares {
    /// The shares of `s` whose interpolated share is `share`, in a pixel of `spp` samples.
    pub fn of(s: &CameraHit, share: f32, spp: u32) -> SampleShares {
        SampleShares { base: if s.base_is_mean { 1.0 / spp as f32 } else { share }, interpolated: share }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::Bsdf;

    /// A camera sample that sees a grey wall with direct light `base`.
    fn sample(base: Vec3) -> CameraHit {
        let hit = SurfaceHit {
            position: Vec3::ZERO,
            geometric_normal: Vec3::Z,
            normal: Vec3::Z,
            wo: Vec3::Z,
            reflectance: Vec3::splat(0.5),
            bsdf: Bsdf::default(),
            emitted: Vec3::ZERO,
            light: None,
            distance: 1.0,
            surface_id: 0,
        };
        CameraHit {
            raster: Vec2::ZERO,
            hit: Some(hit),
            base,
            weight: Vec3::ONE,
            filter_weight: 1.0,
            base_is_mean: false,
        }
    }

    fn shaded(irradiance: f32) -> Shaded {
        Shaded { irradiance: Vec3::splat(irradiance), records: 2, one_sided: Some(0.5) }
    }

    /// A reshade's replacement leaves the sums a sample added with its new value would have:
    /// under a clamp its direct part follows the clamp's new factor.
    #[test]
    fn a_replaced_value_sums_as_if_it_had_been_added() {
        let clamp = SampleClamp { max_component: 1.0, ..Default::default() };
        let s = sample(Vec3::new(0.6, 0.3, 0.1));
        let shares = SampleShares { base: 0.25, interpolated: 0.25 };
        // Within the limit, over it, over it by more, and back within it.
        for (old, new) in [(0.5, 2.0), (2.0, 8.0), (8.0, 0.5), (0.5, 0.8)] {
            for clamp in [clamp, SampleClamp::default()] {
                let mut replaced = PixelSum::default();
                replaced.add_sample(&s, &shaded(old), shares, &clamp);
                replaced.replace_interpolated(&s, &shaded(old), &shaded(new), shares, &clamp);
                let mut added = PixelSum::default();
                added.add_sample(&s, &shaded(new), shares, &clamp);
                for (what, a, b) in [
                    ("colour", replaced.color, added.color),
                    ("direct", replaced.direct, added.direct),
                    ("indirect", replaced.indirect, added.indirect),
                    ("irradiance", replaced.irradiance, added.irradiance),
                ] {
                    assert!((a - b).abs().max_element() < 1e-6, "{old} → {new}, {clamp:?}: {what} {a} against {b}");
                }
                assert_eq!(replaced.one_sided_samples, 1);
                let radiance = s.radiance(&shaded(new));
                let expected = clamp.apply(radiance) * 0.25;
                assert!(
                    (added.color - expected).abs().max_element() < 1e-6,
                    "{new}: {} against {expected}",
                    added.color
                );
            }
        }
    }
}
