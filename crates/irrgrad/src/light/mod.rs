//! Lights that next-event estimation samples: point, spot, distant and diffuse area emitters,
//! and the choice of one light among many ([`LightSet`], in `set.rs`: all of them, one by power,
//! one by every light's importance, [`exhaustive`], or one from a light BVH, [`bvh`]). The
//! constant environment is not sampled here: rays that escape the scene receive it.
pub mod bvh;
pub mod exhaustive;
pub mod pixel;
mod planar;
pub mod reach;
mod rectangle;
mod set;

#[cfg(test)]
pub(crate) use reach::test_number;
pub use rectangle::Parallelogram;
pub use set::{
    LightChoice, LightId, LightSamplerKind, LightSampling, LightSet, BVH_FROM_LIGHTS, BVH_FROM_LIGHTS_AT_FEW_SAMPLES,
    CURVED_POWER_SHARE, CURVED_TRIANGLES_UP_TO, MANY_CAMERA_SAMPLES, SAMPLE_ALL_LIGHTS_UP_TO,
};

use crate::scene::SpotFalloff;
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::{uniform_sphere, uniform_triangle};
use rectangle::{RectangleView, SphericalRectangle, MIN_RECTANGLE_SOLID_ANGLE};
use std::f32::consts::PI;

/// A diffuse emitter's surface, in world space, sampled uniformly by area (a rectangle: by
/// solid angle, [`Parallelogram`]).
#[derive(Clone, Debug)]
pub enum EmitterShape {
    Triangles {
        /// World-space corners of each triangle.
        corners: Vec<[Vec3; 3]>,
        /// Unit normal of the emitting side of each triangle.
        normals: Vec<Vec3>,
        /// Cumulative areas, last = total area.
        cumulative_area: Vec<f32>,
        /// The two triangles as one parallelogram, when they make one (a quad light): then a
        /// point is drawn by the parallelogram's own linear map of the unit square.
        parallelogram: Option<Parallelogram>,
    },
    Sphere {
        center: Vec3,
        radius: f32,
        inward: bool,
    },
}

/// A light seen from one receiver ([`Light::seen_from`]).
pub struct LightView<'a> {
    light: &'a Light,
    receiver: Vec3,
    /// A rectangle light's spherical rectangle where it is sampled by solid angle.
    rectangle: Option<SphericalRectangle>,
}

impl LightView<'_> {
    /// Samples the light from the receiver (its [`Light::sample`]). `None` when it sends no
    /// light there.
    pub fn sample(&self, u: Vec2) -> Option<LightSample> {
        let receiver = self.receiver;
        match self.light {
            Light::Point { position, intensity } => {
                let to = *position - receiver;
                let d2 = to.length_squared();
                let d = d2.sqrt();
                Some(LightSample { direction: to / d, distance: d, weighted_radiance: *intensity / d2 })
            }
            Light::Spot { position, direction, intensity, cos_total, cos_falloff_start, falloff } => {
                let to = *position - receiver;
                let d2 = to.length_squared();
                let d = d2.sqrt();
                let w = to / d;
                let f = spot_falloff((-w).dot(*direction), *cos_total, *cos_falloff_start, *falloff);
                (f > 0.0).then(|| LightSample { direction: w, distance: d, weighted_radiance: *intensity * (f / d2) })
            }
            Light::Distant { direction, irradiance } => {
                Some(LightSample { direction: -*direction, distance: f32::INFINITY, weighted_radiance: *irradiance })
            }
            Light::Area(AreaLight {
                shape: EmitterShape::Sphere { center, radius, inward: false }, radiance, ..
            }) if (*center - receiver).length_squared() > radius * radius * 1.0001 => {
                sample_sphere_cone(receiver, *center, *radius, *radiance, u)
            }
            Light::Area(area @ AreaLight { shape: EmitterShape::Triangles { normals, .. }, .. })
                if self.rectangle.is_some() =>
            {
                let seen = self.rectangle.as_ref()?;
                let to = seen.sample(u) - receiver;
                let d = to.length();
                let w = to / d;
                let le = area.emitted(normals[0], -w);
                (le != Vec3::ZERO && d > 0.0).then(|| LightSample {
                    direction: w,
                    distance: d,
                    weighted_radiance: le * seen.solid_angle,
                })
            }
            Light::Area(area) => {
                let (p, n) = area.sample_point(u);
                area_sample(area, receiver, p, n, area.area())
            }
        }
    }
}

/// A diffuse area light: constant radiance on one or both sides of its surface.
#[derive(Clone, Debug)]
pub struct AreaLight {
    pub shape: EmitterShape,
    pub radiance: Vec3,
    pub two_sided: bool,
    /// Light samples per camera sample (pbrt-v3 `nsamples`), stratified over the surface.
    pub samples: u32,
    /// Whether rays meet its surface. pbrt-v4's area lights of alpha 0 are met by none: they
    /// light the scene through their samples alone (docs/rendering.md, "Alpha cut-outs").
    pub visible: bool,
}

impl AreaLight {
    pub fn triangles(corners: Vec<[Vec3; 3]>, normals: Vec<Vec3>, radiance: Vec3, two_sided: bool) -> AreaLight {
        let mut total = 0.0;
        let cumulative_area = corners
            .iter()
            .map(|[a, b, c]| {
                total += 0.5 * (*b - *a).cross(*c - *a).length();
                total
            })
            .collect();
        let same_normal = normals.len() == 2 && normals[0].dot(normals[1]) > 1.0 - 1e-5;
        let parallelogram = Parallelogram::of(&corners).filter(|_| same_normal);
        let shape = EmitterShape::Triangles { corners, normals, cumulative_area, parallelogram };
        AreaLight { shape, radiance, two_sided, samples: 1, visible: true }
    }

    /// Area of triangle `i` (of the whole surface for a sphere).
    pub fn triangle_area(&self, i: usize) -> f32 {
        match &self.shape {
            EmitterShape::Triangles { cumulative_area, .. } => {
                cumulative_area[i] - if i == 0 { 0.0 } else { cumulative_area[i - 1] }
            }
            EmitterShape::Sphere { .. } => self.area(),
        }
    }

    /// A uniformly distributed point on triangle `i` and its emitting-side normal.
    fn sample_triangle(&self, i: usize, u: Vec2) -> (Vec3, Vec3) {
        match &self.shape {
            EmitterShape::Triangles { corners, normals, .. } => {
                let (b1, b2) = uniform_triangle(u);
                let [a, b, c] = corners[i];
                (a + (b - a) * b1 + (c - a) * b2, normals[i])
            }
            EmitterShape::Sphere { .. } => self.sample_point(u),
        }
    }

    pub fn area(&self) -> f32 {
        match &self.shape {
            EmitterShape::Triangles { cumulative_area, .. } => cumulative_area.last().copied().unwrap_or(0.0),
            EmitterShape::Sphere { radius, .. } => 4.0 * PI * radius * radius,
        }
    }

    /// A uniformly distributed point on the surface and the unit normal of its emitting side.
    fn sample_point(&self, u: Vec2) -> (Vec3, Vec3) {
        match &self.shape {
            EmitterShape::Triangles { parallelogram: Some(q), normals, .. } => {
                (q.corner + q.ex * u.x + q.ey * u.y, normals[0])
            }
            EmitterShape::Triangles { corners, normals, cumulative_area, .. } => {
                let total = *cumulative_area.last().unwrap_or(&0.0);
                let target = u.x * total;
                let i = cumulative_area.partition_point(|&c| c <= target).min(corners.len() - 1);
                let lo = if i == 0 { 0.0 } else { cumulative_area[i - 1] };
                let width = cumulative_area[i] - lo;
                let reused = if width > 0.0 { ((target - lo) / width).clamp(0.0, 0.999_999_9) } else { 0.5 };
                let (b1, b2) = uniform_triangle(Vec2::new(reused, u.y));
                let [a, b, c] = corners[i];
                (a + (b - a) * b1 + (c - a) * b2, normals[i])
            }
            EmitterShape::Sphere { center, radius, inward } => {
                let d = uniform_sphere(u);
                (*center + d * *radius, if *inward { -d } else { d })
            }
        }
    }

    /// The radiance this light emits from a point with emitting-side normal `n` towards `w`.
    pub fn emitted(&self, n: Vec3, w: Vec3) -> Vec3 {
        if self.two_sided || n.dot(w) > 0.0 {
            self.radiance
        } else {
            Vec3::ZERO
        }
    }
}

/// A light that next-event estimation samples.
#[derive(Clone, Debug)]
pub enum Light {
    Point {
        position: Vec3,
        intensity: Vec3,
    },
    Spot {
        position: Vec3,
        direction: Vec3,
        intensity: Vec3,
        cos_total: f32,
        cos_falloff_start: f32,
        falloff: SpotFalloff,
    },
    Distant {
        direction: Vec3,
        irradiance: Vec3,
    },
    Area(AreaLight),
}

/// One light sample as seen from a receiving point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the receiver towards the light.
    pub direction: Vec3,
    /// Distance to the sampled point (infinite for distant lights): the shadow ray's extent.
    pub distance: f32,
    /// Incident radiance divided by the solid-angle pdf: multiplying by cos θ at the receiver
    /// gives an unbiased estimate of this light's irradiance there.
    pub weighted_radiance: Vec3,
}

fn spot_falloff(cos_theta: f32, cos_total: f32, cos_start: f32, kind: SpotFalloff) -> f32 {
    if cos_theta < cos_total {
        return 0.0;
    }
    if cos_theta >= cos_start {
        return 1.0;
    }
    let x = ((cos_theta - cos_total) / (cos_start - cos_total)).clamp(0.0, 1.0);
    match kind {
        SpotFalloff::Quartic => x * x * x * x,
        SpotFalloff::Smoothstep => x * x * (3.0 - 2.0 * x),
        SpotFalloff::Squared => x * x,
    }
}

/// Samples the cone of directions in which an outward-emitting sphere is seen from outside:
/// uniform in solid angle, pdf = 1 / (2π (1 − cos θ_max)), so no sample is wasted on the far
/// side (uniform area sampling would waste half of them).
fn sample_sphere_cone(receiver: Vec3, center: Vec3, radius: f32, radiance: Vec3, u: Vec2) -> Option<LightSample> {
    let to_center = center - receiver;
    let d2 = to_center.length_squared();
    let d = d2.sqrt();
    let axis = to_center / d;
    let sin2_max = (radius * radius / d2).min(1.0);
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    // 1 − cos θ_max without cancellation for small spheres.
    let one_minus_cos_max = sin2_max / (1.0 + cos_max);
    let cos_theta = 1.0 - u.x * one_minus_cos_max;
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    let frame = irrgrad_math::sampler::Frame::new(axis);
    let direction = frame.to_world(Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta));
    // Nearest intersection of the ray with the sphere: t = d cos θ − √(r² − d² sin² θ).
    let distance = d * cos_theta - (radius * radius - d2 * sin_theta * sin_theta).max(0.0).sqrt();
    let solid_angle = 2.0 * PI * one_minus_cos_max;
    (solid_angle > 0.0).then(|| LightSample { direction, distance, weighted_radiance: radiance * solid_angle })
}

/// The sample at point `p` (emitting-side normal `n`) of an area light, drawn uniformly from
/// a part of it of `area`: pdf_ω = d² / (A |cos θ_l|), so L / pdf_ω = L A |cos θ_l| / d².
fn area_sample(light: &AreaLight, receiver: Vec3, p: Vec3, n: Vec3, area: f32) -> Option<LightSample> {
    let to = p - receiver;
    let d2 = to.length_squared();
    if d2 <= 0.0 {
        return None;
    }
    let d = d2.sqrt();
    let w = to / d;
    let cos_light = n.dot(-w);
    let le = light.emitted(n, -w);
    if le == Vec3::ZERO || cos_light == 0.0 {
        return None;
    }
    let weight = area * cos_light.abs() / d2;
    Some(LightSample { direction: w, distance: d, weighted_radiance: le * weight })
}

/// Solid-angle density at `receiver` of a point drawn uniformly over `area` (at `point`, unit
/// normal `normal`): d² / (A |cos θ_l|), 0 where it is undefined.
fn area_to_solid_angle(area: f32, receiver: Vec3, point: Vec3, normal: Vec3) -> f32 {
    let to = point - receiver;
    let d2 = to.length_squared();
    let cos = normal.dot(to).abs() / d2.sqrt();
    if cos > 0.0 && area > 0.0 {
        d2 / (area * cos)
    } else {
        0.0
    }
}

impl Light {
    /// Whether [`Light::sample`] reads its random point (area lights do; point, spot and
    /// distant lights are a single direction, so their dimensions need not be computed).
    pub fn is_sampled(&self) -> bool {
        matches!(self, Light::Area(_))
    }
    /// Samples the light from `receiver`. `None` when it sends no light there.
    pub fn sample(&self, receiver: Vec3, u: Vec2) -> Option<LightSample> {
        self.seen_from(receiver)?.sample(u)
    }

    /// The light as seen from `receiver`, for any number of [`LightView::sample`]s from there
    /// (what they share, a rectangle's spherical rectangle and its four arc cosines, is computed
    /// once). `None` where the light subtends nothing there (a rectangle seen edge-on).
    pub fn seen_from(&self, receiver: Vec3) -> Option<LightView<'_>> {
        let rectangle = match self {
            Light::Area(AreaLight { shape: EmitterShape::Triangles { parallelogram: Some(q), .. }, .. })
                if q.is_rectangle() =>
            {
                match q.seen_from(receiver, MIN_RECTANGLE_SOLID_ANGLE) {
                    RectangleView::EdgeOn => return None,
                    RectangleView::Small => None,
                    RectangleView::Seen(s) => Some(s),
                }
            }
            _ => None,
        };
        Some(LightView { light: self, receiver, rectangle })
    }
    /// Whether this is a rectangular area light, sampled as a whole by solid angle.
    pub fn is_rectangle(&self) -> bool {
        matches!(self, Light::Area(AreaLight { shape: EmitterShape::Triangles { parallelogram: Some(q), .. }, .. }) if q.is_rectangle())
    }

    /// Samples part `triangle` of the light from `receiver` (`None`: the whole light, as
    /// [`Light::sample`]): a uniform point on that triangle of an area light, whose
    /// `weighted_radiance` is then this triangle's contribution alone. A rectangle has no parts
    /// ([`Light::triangle_count`] 0): its triangles name the whole light.
    pub fn sample_part(&self, triangle: Option<u32>, receiver: Vec3, u: Vec2) -> Option<LightSample> {
        match (self, triangle) {
            (Light::Area(area @ AreaLight { shape: EmitterShape::Triangles { .. }, .. }), Some(t))
                if !self.is_rectangle() =>
            {
                let (p, n) = area.sample_triangle(t as usize, u);
                area_sample(area, receiver, p, n, area.triangle_area(t as usize))
            }
            _ => self.sample(receiver, u),
        }
    }

    /// The parallelogram an area light is, if it is one (a quad light).
    pub fn parallelogram(&self) -> Option<&Parallelogram> {
        match self {
            Light::Area(AreaLight { shape: EmitterShape::Triangles { parallelogram: Some(q), .. }, .. }) => Some(q),
            _ => None,
        }
    }

    /// Light samples per camera sample this light asks for (`nsamples`; 1 for delta lights).
    pub fn samples(&self) -> u32 {
        match self {
            Light::Area(a) => a.samples.max(1),
            _ => 1,
        }
    }

    /// Triangles a BVH may hold separately (0 for lights sampled as a whole: a rectangle).
    pub fn triangle_count(&self) -> usize {
        match self {
            Light::Area(AreaLight { shape: EmitterShape::Triangles { corners, .. }, .. }) if !self.is_rectangle() => {
                corners.len()
            }
            _ => 0,
        }
    }

    /// Solid-angle pdf with which [`Light::sample`] from `receiver` draws `point` (normal
    /// `normal`) of this light: what a BSDF-sampled ray that hits the light needs for its MIS
    /// weight. 0 for point, spot and distant lights (no ray hits them).
    pub fn pdf(&self, receiver: Vec3, point: Vec3, normal: Vec3) -> f32 {
        let Light::Area(area) = self else { return 0.0 };
        if self.is_rectangle() {
            return match self.seen_from(receiver) {
                Some(LightView { rectangle: Some(s), .. }) => 1.0 / s.solid_angle,
                Some(_) => area_to_solid_angle(area.area(), receiver, point, normal),
                None => 0.0,
            };
        }
        if let EmitterShape::Sphere { center, radius, inward: false } = area.shape {
            let d2 = (center - receiver).length_squared();
            if d2 > radius * radius * 1.0001 {
                let sin2_max = (radius * radius / d2).min(1.0);
                let one_minus_cos_max = sin2_max / (1.0 + (1.0 - sin2_max).max(0.0).sqrt());
                return 1.0 / (2.0 * PI * one_minus_cos_max);
            }
        }
        area_to_solid_angle(area.area(), receiver, point, normal)
    }

    /// [`Light::pdf`] of [`Light::sample_part`]: for `triangle` of an area light, the density of
    /// a uniform point on that triangle alone; otherwise (a rectangle's too) the whole light's.
    pub fn pdf_part(&self, triangle: Option<u32>, receiver: Vec3, point: Vec3, normal: Vec3) -> f32 {
        match (self, triangle) {
            (Light::Area(area @ AreaLight { shape: EmitterShape::Triangles { .. }, .. }), Some(t))
                if !self.is_rectangle() =>
            {
                area_to_solid_angle(area.triangle_area(t as usize), receiver, point, normal)
            }
            _ => self.pdf(receiver, point, normal),
        }
    }

    /// Emitted power (luminance-weighted), for choosing lights in proportion to it.
    /// `scene_radius` sizes the distant light's footprint.
    pub fn power(&self, scene_radius: f32) -> f32 {
        let lum = |c: &Vec3| (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z).max(0.0);
        match self {
            Light::Point { intensity, .. } => 4.0 * PI * lum(intensity),
            Light::Spot { intensity, cos_total, cos_falloff_start, .. } => {
                2.0 * PI * lum(intensity) * (1.0 - 0.5 * (cos_total + cos_falloff_start))
            }
            Light::Distant { irradiance, .. } => PI * scene_radius * scene_radius * lum(irradiance),
            Light::Area(a) => PI * a.area() * lum(&a.radiance) * if a.two_sided { 2.0 } else { 1.0 },
        }
    }
}

impl irrgrad_math::fingerprint::Fingerprint for Light {
    fn fingerprint(&self, h: &mut irrgrad_math::fingerprint::Fnv64) {
        match self {
            Light::Point { position, intensity } => h.u64(0).of(position).of(intensity),
            Light::Spot { position, direction, intensity, cos_total, cos_falloff_start, falloff } => {
                h.u64(1).of(position).of(direction).of(intensity).of(cos_total).of(cos_falloff_start);
                h.u64(*falloff as u64)
            }
            Light::Distant { direction, irradiance } => h.u64(2).of(direction).of(irradiance),
            Light::Area(a) => {
                h.u64(3).of(&a.radiance).of(&a.two_sided).of(&a.samples);
                match &a.shape {
                    // The corners and normals decide the rest (areas, the parallelogram).
                    EmitterShape::Triangles { corners, normals, .. } => h.u64(0).of(corners).of(normals),
                    EmitterShape::Sphere { center, radius, inward } => h.u64(1).of(center).of(radius).of(inward),
                }
            }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_light(corners: [Vec3; 4]) -> AreaLight {
        let [a, b, c, d] = corners;
        let n = (b - a).cross(d - a).normalize();
        AreaLight::triangles(vec![[a, b, c], [a, c, d]], vec![n, n], Vec3::ONE, false)
    }

    #[test]
    fn a_quad_light_is_sampled_as_one_parallelogram_cell_by_cell() {
        let (a, ex, ey) = (Vec3::new(1.0, 2.0, 0.0), Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.2, 0.0, 0.8));
        let light = quad_light([a, a + ex, a + ex + ey, a + ey]);
        let EmitterShape::Triangles { parallelogram: Some(q), .. } = light.shape else { panic!("no parallelogram") };
        assert_eq!(q.corner, a);
        assert!((q.ex - ex).length() < 1e-6 && (q.ey - ey).length() < 1e-6, "{q:?}");
        // The linear map: a 4×4 grid of the unit square lands in the 4×4 cells of the quad.
        for (i, j) in (0..4).flat_map(|i| (0..4).map(move |j| (i, j))) {
            let u = Vec2::new((i as f32 + 0.5) / 4.0, (j as f32 + 0.5) / 4.0);
            let (p, n) = light.sample_point(u);
            assert!((p - (a + ex * u.x + ey * u.y)).length() < 1e-5, "{p}");
            assert!((n - ex.cross(ey).normalize()).length() < 1e-5, "{n}");
        }
        // A trapezoid is not one: it keeps the per-triangle map.
        let trapezoid = quad_light([a, a + ex, a + 0.5 * ex + ey, a + ey]);
        assert!(matches!(trapezoid.shape, EmitterShape::Triangles { parallelogram: None, .. }));
    }

    #[test]
    fn a_rectangle_is_sampled_by_solid_angle_and_its_pdf_matches() {
        // A 1 × 0.6 rectangle at height 0.8, off-centre: Ω from the centred-rectangle formula
        // 4 asin(ab / √((a² + 4d²)(b² + 4d²))) for a receiver under its centre, then points
        // on the rectangle whose pdf is 1/Ω = L / weight.
        let (a, b, d) = (1.0f32, 0.6f32, 0.8f32);
        let light = Light::Area(quad_light([
            Vec3::new(-a / 2.0, d, -b / 2.0),
            Vec3::new(a / 2.0, d, -b / 2.0),
            Vec3::new(a / 2.0, d, b / 2.0),
            Vec3::new(-a / 2.0, d, b / 2.0),
        ]));
        assert!(light.is_rectangle() && light.triangle_count() == 0);
        let omega = 4.0 * ((a * b) / ((a * a + 4.0 * d * d) * (b * b + 4.0 * d * d)).sqrt()).asin();
        let s = light.sample(Vec3::ZERO, Vec2::new(0.3, 0.7)).expect("lit");
        assert!((s.weighted_radiance.x - omega).abs() < 1e-5 * omega, "{} vs {omega}", s.weighted_radiance.x);
        for receiver in [Vec3::ZERO, Vec3::new(0.7, -0.2, 0.4), Vec3::new(-2.0, 0.5, 1.0)] {
            for k in 0..64 {
                let u = Vec2::new((k % 8) as f32 / 8.0 + 0.06, (k / 8) as f32 / 8.0 + 0.01);
                let s = light.sample(receiver, u).expect("lit");
                let p = receiver + s.direction * s.distance;
                assert!((p.y - d).abs() < 1e-4 && p.x.abs() <= a / 2.0 + 1e-4 && p.z.abs() <= b / 2.0 + 1e-4, "{p}");
                let pdf = light.pdf(receiver, p, -Vec3::Y);
                assert!((pdf * s.weighted_radiance.x - 1.0).abs() < 1e-4, "{receiver}: pdf {pdf}");
                // Its triangles name the whole light.
                assert_eq!(light.pdf_part(Some(1), receiver, p, -Vec3::Y), pdf);
            }
        }
        // Far away (Ω < 1e-3 sr) it is drawn by area, with that pdf.
        let far = Vec3::new(30.0, -20.0, 10.0);
        let s = light.sample(far, Vec2::new(0.3, 0.6)).expect("lit");
        let p = far + s.direction * s.distance;
        assert!((light.pdf(far, p, -Vec3::Y) * s.weighted_radiance.x - 1.0).abs() < 1e-3);
        // From its plane it subtends nothing.
        assert!(light.sample(Vec3::new(3.0, d, 0.0), Vec2::splat(0.5)).is_none());
    }

    #[test]
    fn a_small_rectangle_seen_at_grazing_angle_still_sends_its_light() {
        // A 0.12 m square 5 m away, 1 cm under its plane: Ω ≈ A cos/d² ≈ 1.2e-6 sr, where the
        // f32 sum of the spherical rectangle's four angles less 2π has no digits left. It is
        // drawn by area: weighted radiance L A cos θ_l / d² (the receiver's own cosine aside).
        let (side, h, x) = (0.12f32, 0.01f32, 5.0f32);
        let light = Light::Area(quad_light([
            Vec3::new(-side / 2.0, 0.0, -side / 2.0),
            Vec3::new(side / 2.0, 0.0, -side / 2.0),
            Vec3::new(side / 2.0, 0.0, side / 2.0),
            Vec3::new(-side / 2.0, 0.0, side / 2.0),
        ]));
        let receiver = Vec3::new(x, -h, 0.0);
        let s = light.sample(receiver, Vec2::new(0.5, 0.5)).expect("the light reaches the receiver");
        let d2 = x * x + h * h;
        let expected = side * side * (h / d2.sqrt()) / d2;
        assert!((s.weighted_radiance.x - expected).abs() < 0.02 * expected, "{} vs {expected}", s.weighted_radiance.x);
    }

    #[test]
    fn parallelogram_samples_estimate_the_quads_irradiance() {
        // A unit square at height 1 over the origin, facing down (L = 1; a rectangle, so drawn
        // by solid angle): E = π L F with the
        // differential-area-to-rectangle form factor of its four corner pieces.
        let h = 0.5f64; // half the side over the height
        let light = quad_light([
            Vec3::new(-0.5, 1.0, -0.5),
            Vec3::new(0.5, 1.0, -0.5),
            Vec3::new(0.5, 1.0, 0.5),
            Vec3::new(-0.5, 1.0, 0.5),
        ]);
        let sx = (1.0 + h * h).sqrt();
        let expected = std::f64::consts::PI * 4.0 * (2.0 * h / sx * (h / sx).atan() / (2.0 * std::f64::consts::PI));
        let light = Light::Area(light);
        let n = 256u32;
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let s = light.sample(Vec3::ZERO, u).expect("lit");
                sum += (s.weighted_radiance.x * s.direction.y) as f64;
            }
        }
        let estimate = sum / (n * n) as f64;
        assert!((estimate - expected).abs() < 1e-4 * expected, "{estimate} vs {expected}");
    }
}
