//! A planar emitter as both light samplers weigh it: the rectangle in its plane that holds it,
//! and the estimate of its unoccluded irradiance at a receiver, L·A·h_l·h̄_r / (d² (d² + A/π))
//! (module doc of [`super::exhaustive`]), which the exhaustive sampler evaluates for every
//! planar light and the light BVH for the rectangles at its leaves.
use super::reach::Reach;
use super::{EmitterShape, Light};
use glam::Vec3;
use std::f32::consts::PI;

/// A planar emitter: the rectangle in its plane that holds it, its normal and L·A.
#[derive(Clone, Copy, Debug)]
pub(super) struct Planar {
    pub centre: Vec3,
    /// Half the rectangle's edges.
    pub half_x: Vec3,
    pub half_y: Vec3,
    /// Emitting-side normal.
    pub w: Vec3,
    /// 1 for a two-sided emitter, 0 for one side.
    pub two_sided: f32,
    /// Largest channel of the radiance times the emitting area.
    pub power: f32,
    /// A / π, the disk regulariser of d².
    pub area_over_pi: f32,
}

impl Planar {
    /// The planar description of an area light whose triangles lie in one plane and face one way.
    pub fn of(light: &Light) -> Option<Planar> {
        let Light::Area(a) = light else { return None };
        let EmitterShape::Triangles { corners, normals, parallelogram, .. } = &a.shape else { return None };
        let w = *normals.first()?;
        let power = a.radiance.max_element().max(0.0) * a.area();
        let area_over_pi = a.area() / PI;
        let two_sided = if a.two_sided { 1.0 } else { 0.0 };
        if let Some(q) = parallelogram {
            let centre = q.corner + 0.5 * (q.ex + q.ey);
            return Some(Planar { centre, half_x: 0.5 * q.ex, half_y: 0.5 * q.ey, w, two_sided, power, area_over_pi });
        }
        // One plane: every normal the first, every corner on its plane (to 1e-4 of the size).
        let (lo, hi) =
            corners.iter().flatten().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let size = (hi - lo).length();
        let origin = corners[0][0];
        let flat = normals.iter().all(|m| m.dot(w) > 1.0 - 1e-4)
            && corners.iter().flatten().all(|p| w.dot(*p - origin).abs() <= 1e-4 * size);
        if !flat || size <= 0.0 {
            return None;
        }
        // The bounding rectangle in the plane, along a fixed tangent frame.
        let x = w.any_orthonormal_vector();
        let y = w.cross(x);
        let (mut xl, mut xh, mut yl, mut yh) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
        for p in corners.iter().flatten() {
            let (px, py) = (x.dot(*p - origin), y.dot(*p - origin));
            (xl, xh, yl, yh) = (xl.min(px), xh.max(px), yl.min(py), yh.max(py));
        }
        let centre = origin + x * 0.5 * (xl + xh) + y * 0.5 * (yl + yh);
        let (half_x, half_y) = (x * 0.5 * (xh - xl), y * 0.5 * (yh - yl));
        Some(Planar { centre, half_x, half_y, w, two_sided, power, area_over_pi })
    }
}

/// One planar emitter as a lane of arrays holds it (the exhaustive sampler's chunks, the
/// light BVH's nodes of rectangles): [`Planar`]'s fields by component.
#[derive(Clone, Copy)]
pub(super) struct PlanarLane {
    pub centre: [f32; 3],
    pub w: [f32; 3],
    pub half_x: [f32; 3],
    pub half_y: [f32; 3],
    pub two_sided: f32,
    pub power: f32,
    pub area_over_pi: f32,
}

impl PlanarLane {
    /// The emitter's importance at a receiver at `p` (normal `n`, unused unless `ORIENTED`):
    /// L·A·h_l·h̄_r / (d² (d² + A/π)) (module doc of [`super::exhaustive`]), 0 exactly where it
    /// sends the receiver nothing; branch-free, so that a loop over lanes runs in SIMD lanes.
    /// `WIDE`: over the hits of `reach` ([`super::reach`]), the receiver's horizon factor the
    /// larger of its own and the reach's share of its highest corner's term with the height
    /// bound, `far` bounding the distance from p to every point of the rectangle (the caller's,
    /// so that a chunk of neighbouring lights can share one).
    #[inline(always)]
    pub fn importance<const ORIENTED: bool, const WIDE: bool>(&self, p: Vec3, n: Vec3, reach: &Reach, far: f32) -> f32 {
        // `a > b ? a : b`, one SIMD max (f32::max's NaN rule costs a blend a lane).
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let (c, w, hx, hy) = (self.centre, self.w, self.half_x, self.half_y);
        let (tx, ty, tz) = (p.x - c[0], p.y - c[1], p.z - c[2]);
        let d2 = tx * tx + ty * ty + tz * tz;
        let h = w[0] * tx + w[1] * ty + w[2] * tz;
        let h_light = max(max(h, -h * self.two_sided), 0.0);
        let h_receiver = if ORIENTED {
            let a = -(n.x * tx + n.y * ty + n.z * tz);
            let b = (n.x * hx[0] + n.y * hx[1] + n.z * hx[2]).abs();
            let c = (n.x * hy[0] + n.y * hy[1] + n.z * hy[2]).abs();
            let mean =
                |a: f32| 0.25 * (max(a + b + c, 0.0) + max(a + b - c, 0.0) + max(a - b + c, 0.0) + max(a - b - c, 0.0));
            if WIDE {
                // The highest corner's term of the mean with the bound: 0 exactly where the
                // bounded mean is, and at most that mean.
                let highest = a + b + c + reach.chord * (far + reach.distance);
                max(mean(a), 0.25 * reach.bound_weight * max(highest, 0.0))
            } else {
                mean(a)
            }
        } else {
            d2.sqrt()
        };
        let denominator = max(d2 * (d2 + self.area_over_pi), f32::MIN_POSITIVE);
        self.power * h_light * h_receiver / denominator
    }
}
