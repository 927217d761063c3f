//! An irradiance record and the radius clamps made when it is created (§3.2, §7.1–7.2).
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::gather::GatherSamples;
use super::gradients;
use super::hessian;
use super::{CacheSettings, ErrorControl, RadiusMode};
use glam::Vec3;

/// One cached irradiance value with its gradients, in world space (§7.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Insertion order in the cache: the canonical order lookups sum in.
    pub id: u32,
    pub position: Vec3,
    /// Unit (shading) normal of the surface the record was made on.
    pub normal: Vec3,
    /// Irradiance E (RGB), from the gather (§1.2).
    pub irradiance: Vec3,
    /// Rotational gradient per channel, tangent to `normal`, contracted with n_i × n (§2.2).
    pub rotational_gradient: [Vec3; 3],
    /// Translational gradient ∂E/∂P per channel, tangent to `normal` (§2.3).
    pub translational_gradient: [Vec3; 3],
    /// Radius R_i the weight uses: `raw_radius` clamped to [min_radius, max_radius].
    pub radius: f32,
    /// R before the min/max clamps (after the gradient limit and neighbour clamping).
    pub raw_radius: f32,
    /// Lower clamp: max(world minimum, screen minimum).
    pub min_radius: f32,
    /// Upper clamp: min(world maximum, screen maximum, scene diagonal).
    pub max_radius: f32,
    /// Hessian records (§3.7): unit major-axis direction in the tangent plane; zero for Ward's
    /// circular records. `radius` (and `raw_radius`, the clamps) are then the major radius.
    pub axis: Vec3,
    /// Hessian records: the minor radius (≤ `radius`); 0 for Ward's circular records.
    pub minor_radius: f32,
}

impl Record {
    /// Whether the record has an elliptical validity region (Hessian error control, §3.7).
    pub fn is_elliptical(&self) -> bool {
        self.minor_radius > 0.0
    }

    /// The distance term of the error ε_i (§3.1, §3.7): |d|/R_i for Ward's records; for Hessian
    /// records the elliptical distance √((d·e₁/R)² + (d·e₂/R_minor)² + (d·n_i/R_minor)²), with
    /// e₁ the major axis and e₂ = n_i × e₁, the normal offset counted against the minor radius
    /// as in Radiance's ambient.c.
    #[inline]
    pub fn distance_term(&self, d: Vec3) -> f32 {
        if !self.is_elliptical() {
            return d.length() / self.radius;
        }
        let u = d.dot(self.axis) / self.radius;
        let v = d.dot(self.normal.cross(self.axis)) / self.minor_radius;
        let w = d.dot(self.normal) / self.minor_radius;
        (u * u + v * v + w * w).sqrt()
    }

    /// Factor on ∇_t when the minimum clamp enlarged R: R_raw/R, at most 1 (§3.2.6).
    pub fn translation_scale(&self) -> f32 {
        if self.radius > self.raw_radius && self.radius > 0.0 {
            (self.raw_radius / self.radius).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }
}

/// Pixel footprint sizing the screen-space clamps: world-space size of one pixel on the tangent
/// plane at the record (Tabellion & Lamorlette 2004: √|Δx × Δy|, §3.2.4). `None` for records without a camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint(pub f32);

/// Builds a record from a gather: irradiance, gradients, raw radius (§1.3), gradient limit
/// (§3.2.2) and the clamp bounds (§3.2.3–4). The final clamp (after neighbour clamping) happens
/// in [`super::Cache::insert`]; `radius` is set here as if no neighbours existed.
pub fn make_record(
    samples: &GatherSamples,
    position: Vec3,
    normal: Vec3,
    settings: &CacheSettings,
    footprint: Option<Footprint>,
    scene_diagonal: f32,
) -> Record {
    let irradiance = gradients::irradiance(samples);
    let stratified = samples.is_stratified();
    let (rotational_gradient, translational_gradient) = if stratified {
        (gradients::rotational_gradient(samples), gradients::translational_gradient(samples))
    } else {
        ([Vec3::ZERO; 3], [Vec3::ZERO; 3])
    };
    let bounds = radius_bounds(settings, footprint, scene_diagonal);
    let extent = if settings.error_control == ErrorControl::Hessian && stratified {
        let e = hessian::ellipse(hessian::relative_hessian(samples), samples.frame_s, samples.frame_t);
        hessian_extent(e, normal, irradiance, &translational_gradient, settings, bounds)
    } else {
        ward_extent(samples, irradiance, &translational_gradient, settings, bounds)
    };
    Record {
        id: 0,
        position,
        normal,
        irradiance,
        rotational_gradient,
        translational_gradient,
        radius: extent.raw_radius.clamp(extent.min_radius, extent.max_radius),
        raw_radius: extent.raw_radius,
        min_radius: extent.min_radius,
        max_radius: extent.max_radius,
        axis: extent.axis,
        minor_radius: extent.minor_radius,
    }
}

/// A record's size before neighbour clamping: its raw radius and clamp bounds, and for a
/// Hessian record its major axis and minor radius (zero for Ward's circles).
struct Extent {
    raw_radius: f32,
    min_radius: f32,
    max_radius: f32,
    axis: Vec3,
    minor_radius: f32,
}

/// Ward's split-sphere radius (§1.3), the gradient limit (§3.2.2) and the `bounds` of R.
fn ward_extent(
    samples: &GatherSamples,
    irradiance: Vec3,
    translational_gradient: &[Vec3; 3],
    settings: &CacheSettings,
    bounds: RadiusBounds,
) -> Extent {
    let RadiusBounds { min: min_radius, max: max_radius } = bounds;
    let mut raw = match settings.radius {
        RadiusMode::Harmonic => gradients::harmonic_mean_distance(samples),
        RadiusMode::MinDistance => gradients::restricted_min_distance(samples),
    };
    if settings.gradient_limit && samples.is_stratified() {
        let mut limit = gradients::gradient_limit(irradiance, translational_gradient);
        if settings.gradient_limit_floor {
            // §3.2.2: below R_min the limit cannot shrink R, only ∇_t through the cap (§3.2.6).
            limit = limit.max(min_radius);
        }
        raw = raw.min(limit);
    }
    let raw_radius = if raw.is_nan() { max_radius } else { raw };
    Extent { raw_radius, min_radius, max_radius, axis: Vec3::ZERO, minor_radius: 0.0 }
}

/// Largest ratio of major to minor radius (Radiance's ambcomp.c limits it to 2).
pub const MAX_ASPECT: f32 = 2.0;

/// A Hessian record's ellipse (§3.7): per-axis gradient limit, then the minor radius clamped to
/// the screen/world `bounds`, the major to [minor, min(R_max, 2·minor)]. The major's
/// bounds become the record's `min_radius`/`max_radius`, so the insertion clamp reproduces them.
fn hessian_extent(
    e: hessian::Ellipse,
    normal: Vec3,
    irradiance: Vec3,
    translational_gradient: &[Vec3; 3],
    settings: &CacheSettings,
    bounds: RadiusBounds,
) -> Extent {
    let RadiusBounds { min: lo, max: hi } = bounds;
    let mut axis = e.axis - normal * e.axis.dot(normal);
    axis = axis.normalize_or_zero();
    if axis == Vec3::ZERO {
        axis = irrgrad_math::sampler::Frame::new(normal).s;
    }
    let (mut major, mut minor) = (e.major, e.minor);
    if settings.gradient_limit {
        let minor_axis = normal.cross(axis);
        major = major.min(hessian::axis_gradient_limit(irradiance, translational_gradient, axis));
        minor = minor.min(hessian::axis_gradient_limit(irradiance, translational_gradient, minor_axis));
        if minor > major {
            std::mem::swap(&mut major, &mut minor);
            axis = normal.cross(axis);
        }
    }
    let minor = if minor.is_nan() { hi } else { minor.clamp(lo, hi) };
    let major_hi = hi.min(MAX_ASPECT * minor).max(minor);
    let raw_radius = if major.is_nan() { major_hi } else { major };
    Extent { raw_radius, min_radius: minor, max_radius: major_hi, axis, minor_radius: minor }
}

/// The range a record's radius R is clamped to (§3.2.3–4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiusBounds {
    pub min: f32,
    pub max: f32,
}

/// [min, max] for R: world clamps on R, screen clamps on the validity radius a·R measured in
/// pixel footprints (pbrt-v2's pixel spacing), and R ≤ scene diagonal so an unoccluded record
/// (R = ∞) gets a finite radius (§3.2.3–4).
pub fn radius_bounds(settings: &CacheSettings, footprint: Option<Footprint>, scene_diagonal: f32) -> RadiusBounds {
    let a = settings.max_error;
    let mut lo = settings.min_radius;
    let mut hi = settings.max_radius.min(scene_diagonal.max(1e-6));
    if let Some(Footprint(f)) = footprint {
        if f.is_finite() && f > 0.0 {
            lo = lo.max(settings.min_pixel_spacing * f / a);
            hi = hi.min(settings.max_pixel_spacing * f / a);
        }
    }
    // Keep R > 0 so the weight |P−P_i|/R_i is defined.
    let floor = 1e-7 * scene_diagonal.max(1e-6);
    RadiusBounds { min: lo.min(hi).max(floor), max: hi.max(floor) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::gather::GatherSamples;

    /// A 1×3 gather seeing a wall at distance 1 whose radiance steps across the sectors: a
    /// strong ∇_t, so E/|∇_t E| is small.
    fn steep_gather() -> GatherSamples {
        let n = 3;
        GatherSamples {
            m: 1,
            n,
            frame_s: Vec3::X,
            frame_t: Vec3::Y,
            normal: Vec3::Z,
            radiance: vec![Vec3::splat(0.01), Vec3::splat(1.0), Vec3::splat(0.01)],
            inv_distance: vec![1.0; n],
            inv_nearest: vec![1.0; n],
            direction: vec![Vec3::new(0.6, 0.0, 0.8), Vec3::new(-0.3, 0.52, 0.8), Vec3::new(-0.3, -0.52, 0.8)],
            above_fraction: vec![1.0; n],
            samples: vec![1; n],
            gather_rays: n as u64,
            rays_traced: n as u64,
        }
    }

    #[test]
    fn the_gradient_limit_stops_at_the_minimum_clamp() {
        let s = steep_gather();
        let e = gradients::irradiance(&s);
        let limit = gradients::gradient_limit(e, &gradients::translational_gradient(&s));
        assert!(limit < 0.8, "the case needs a binding limit ({limit})");
        // The minimum clamp R_min = 0.8 binds above the limit (R_harm = 1).
        let settings =
            CacheSettings { min_radius: 0.8, error_control: super::super::ErrorControl::Ward, ..Default::default() };
        let r = make_record(&s, Vec3::ZERO, Vec3::Z, &settings, None, 100.0);
        assert_eq!((r.radius, r.raw_radius, r.translation_scale()), (0.8, 0.8, 1.0));
        // Without the floor the limit only damps ∇_t through the cap (§3.2.2, §3.2.6).
        let off = CacheSettings { gradient_limit_floor: false, ..settings };
        let r = make_record(&s, Vec3::ZERO, Vec3::Z, &off, None, 100.0);
        assert_eq!(r.radius, 0.8);
        assert!(r.translation_scale() < 1.0 && (r.raw_radius - limit).abs() < 1e-6);
        // Where the limit is above R_min it still bounds the radius.
        let low = CacheSettings { min_radius: 0.01, ..settings };
        let r = make_record(&s, Vec3::ZERO, Vec3::Z, &low, None, 100.0);
        assert!((r.raw_radius - limit).abs() < 1e-6 && r.radius == r.raw_radius);
    }
}
