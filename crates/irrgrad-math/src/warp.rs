//! Maps from uniform points of the unit square to directions and surface points (the
//! hemisphere, the sphere, a triangle) and the tangent frame they are turned into world space
//! with. The numbers come from [`crate::sampler`]; these only shape them.
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Cosine-weighted direction on the hemisphere around +z (pdf = cos θ / π).
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let r = u.x.sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u.x).max(0.0).sqrt())
}

/// Cosine-weighted direction on the hemisphere around +z (pdf = cos θ / π) through the concentric
/// map of the square onto the disk (Shirley & Chiu 1997) and Malley's projection up to the
/// hemisphere: concentric squares of `u` go to concentric circles, so strata stay compact.
#[inline]
pub fn concentric_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    Vec3::new(d.x, d.y, (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt())
}

/// Uniform point on the unit disk by the concentric map of the square (Shirley & Chiu 1997):
/// concentric squares of `u` go to concentric circles.
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    use std::f32::consts::FRAC_PI_4;
    let a = 2.0 * u - Vec2::ONE;
    if a == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, phi) = if a.x.abs() > a.y.abs() {
        (a.x, FRAC_PI_4 * (a.y / a.x))
    } else {
        (a.y, 2.0 * FRAC_PI_4 - FRAC_PI_4 * (a.x / a.y))
    };
    Vec2::new(r * phi.cos(), r * phi.sin())
}

/// Uniform point on a triangle (barycentrics b1, b2; b0 = 1 - b1 - b2).
#[inline]
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let s = u.x.sqrt();
    (1.0 - s, u.y * s)
}

/// Uniform direction on the unit sphere.
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// An orthonormal frame around a unit normal (Duff et al. 2017).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    pub fn new(n: Vec3) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}
