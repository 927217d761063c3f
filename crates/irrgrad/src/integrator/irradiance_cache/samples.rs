//! The per-sample values every pass runner shares: a camera sample's hit, what the cache gave
//! it, and a sample a reshade pass looks up again.
use crate::cache::{Interpolation, Record};
use crate::world::SurfaceHit;
use glam::{Vec2, Vec3};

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
}
