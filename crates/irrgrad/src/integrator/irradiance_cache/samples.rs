//! The per-sample values every pass runner shares: a camera sample's hit, what the cache gave
//! it, a sample a reshade pass looks up again, and the per-pixel sums they add to.
use crate::cache::{Cache, Interpolation, Record};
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
    /// Its interpolated part's share of its pixel (1/spp, or its filter weight over the
    /// pixel's mean, `crate::pixel_filter::PixelMean::share`), as it was added.
    pub share: f32,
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
    /// Adds a sample's direct part (`w` = 1/spp).
    pub fn add_base(&mut self, s: &CameraHit, w: f32) {
        self.color += s.base * w;
        self.direct += s.base * w;
    }

    /// Adds a sample's interpolated part with its share `w` of the pixel (1/spp, or its filter
    /// share of the pixel's mean).
    pub fn add(&mut self, reflectance: Vec3, sh: &Shaded, w: f32) {
        self.change(reflectance, sh, w, 1);
    }

    /// Takes away what [`PixelSum::add`] added with the same share `w`.
    pub fn remove(&mut self, reflectance: Vec3, sh: &Shaded, w: f32) {
        self.change(reflectance, sh, -w, -1);
    }

    /// Adds `w` times the interpolated part and `count` (±1) to the one-sidedness tally.
    fn change(&mut self, reflectance: Vec3, sh: &Shaded, w: f32, count: i32) {
        let reflected = reflectance * FRAC_1_PI * sh.irradiance * w;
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
