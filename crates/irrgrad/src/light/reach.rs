//! How far a receiver's light importances must hold when a pixel keeps them for its later
//! hits ([`super::pixel`]): over the hits on the receiver's surface within `distance` of it
//! whose shading normals are within an angle of its own. Importances evaluated with a reach
//! keep every light that such a hit may see above its horizon, so a light that can send
//! anything to a hit the receiver serves keeps a positive importance
//! (`docs/light-sampling.md`, "Kept importances hold over their reach").
//!
//! The height bound: a served hit p′ with unit normal n′, |n′ − n| ≤ c, lies on the
//! receiver's surface within δ of p, so at most c·δ off its tangent plane (the normal turns
//! by at most c along the way), and a point x lies at most n·(x − p) + c·(|x − p| + δ) above
//! the hit's tangent plane. The hit's height above a light's plane is left as the receiver's:
//! a served hit in front of a plane that the receiver is behind or on lies within δ of it,
//! where the light's reserve covers it (the hit's height over it is then at most δ).
//!
//! The bound raises the horizon factor of every light, most that of lights low over the
//! receiver's horizon, which send it little; taken whole it would move the pixels' choices
//! towards them. So a light keeps the larger of its importance at the receiver and
//! [`HORIZON_BOUND_WEIGHT`] of its importance with the bound: where the receiver sees it well,
//! its own; where the receiver sees it little or not at all but a served hit may see it, a
//! positive share of what that hit could see.

#[cfg(test)]
use glam::Vec3;

/// The share of its importance with the height bound that a light keeps where the receiver
/// itself sees less of it (module doc). A choice's weight at a served hit is then at most
/// about 1 / this times what the hit's own importances would give it (with a reserve alone,
/// 1,740 times on an emissive-mesh scene of the many-light family).
pub const HORIZON_BOUND_WEIGHT: f32 = 0.1;

/// The region a receiver's importances serve (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reach {
    /// The farthest a served hit lies from the receiver (world units), δ.
    pub distance: f32,
    /// Cosine and sine of the largest angle between the receiver's normal and a served hit's.
    pub cos_normal: f32,
    pub sin_normal: f32,
    /// The most a unit normal moves over that angle, |n′ − n| = √(2 (1 − cos θ)), c.
    pub chord: f32,
    /// The share of the bounded importance a light keeps ([`HORIZON_BOUND_WEIGHT`]; 0: none).
    pub bound_weight: f32,
}

impl Reach {
    /// The receiver alone (no other hit).
    pub const NONE: Reach = Reach { distance: 0.0, cos_normal: 1.0, sin_normal: 0.0, chord: 0.0, bound_weight: 0.0 };

    /// A reach of hits within `distance` whose normals are within `cos_normal` of the
    /// receiver's.
    pub fn new(distance: f32, cos_normal: f32) -> Reach {
        let cos_normal = cos_normal.clamp(0.0, 1.0);
        Reach {
            distance: distance.max(0.0),
            cos_normal,
            sin_normal: (1.0 - cos_normal * cos_normal).sqrt(),
            chord: (2.0 * (1.0 - cos_normal)).sqrt(),
            bound_weight: HORIZON_BOUND_WEIGHT,
        }
    }
}

/// A number in [0, 1) from two integers, for the light module's tests (a fixed hash, no
/// random state).
#[cfg(test)]
pub(crate) fn test_number(a: u64, b: u64) -> f32 {
    let mut x = a.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ b.wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    x ^= x >> 29;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 32;
    (x >> 40) as f32 / (1u64 << 24) as f32
}

/// A hit that a receiver at `p` with unit normal `n` serves, for tests: on a sphere through
/// `p` tangent to the receiver's plane (convex where `bend` > 0, concave where < 0, flat at 0),
/// as curved as the reach allows (its normal turns by the reach's angle over its distance)
/// times |bend|, towards `towards` (perpendicular to `n`), `along` ∈ [0, 1] of the way to
/// the reach's edge: its position and normal.
#[cfg(test)]
pub(crate) fn served_hit(reach: &Reach, p: Vec3, n: Vec3, towards: Vec3, bend: f32, along: f32) -> (Vec3, Vec3) {
    let angle = reach.cos_normal.acos();
    let t = (towards - n * n.dot(towards)).normalize();
    let s = along * reach.distance;
    if bend == 0.0 || angle == 0.0 {
        return (p + t * s, n);
    }
    // Radius R = δ / θ / |bend|; the arc of length s turns the normal by s / R ≤ θ, and its
    // chord is shorter than s ≤ δ.
    let radius = reach.distance / angle / bend.abs();
    let turn = s / radius;
    let sign = bend.signum();
    let normal = (n * turn.cos() + t * turn.sin() * sign).normalize();
    // Off the tangent plane by R (1 − cos) = 2 R sin²(turn / 2), below it where convex.
    let drop = 2.0 * radius * (0.5 * turn).sin().powi(2);
    (p + t * radius * turn.sin() - n * drop * sign, normal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::test_number as h;

    /// The height bound of the module doc holds for hits on convex, flat and concave surfaces
    /// through the receiver, drawn out to the reach's edge, and the hits are served ones
    /// (within its distance and normal angle).
    #[test]
    fn a_height_seen_from_any_served_hit_is_within_the_bound() {
        let reach = Reach::new(0.3, 0.99);
        let n = Vec3::new(0.2, 0.9, -0.1).normalize();
        let p = Vec3::new(1.0, -2.0, 0.5);
        let mut tight = 0;
        for i in 0..20_000u64 {
            let v = |k| Vec3::new(h(i, k) - 0.5, h(i, k + 1) - 0.5, h(i, k + 2) - 0.5);
            let x = p + 4.0 * v(0);
            let bend = 2.0 * h(i, 3) - 1.0;
            let along = if i % 4 == 0 { 1.0 } else { h(i, 4) };
            let (hit, normal) = served_hit(&reach, p, n, v(5).cross(n), bend, along);
            assert!(
                (hit - p).length() <= reach.distance * 1.0001 && normal.dot(n) >= reach.cos_normal - 1e-5,
                "{i} {hit} {normal} {bend} {along}"
            );
            let seen = normal.dot(x - hit);
            let bound = n.dot(x - p) + reach.chord * ((x - p).length() + reach.distance);
            assert!(seen <= bound + 1e-5, "{seen} > {bound}");
            tight += usize::from(seen > n.dot(x - p) + 0.5 * (bound - n.dot(x - p)));
        }
        // The bound is not loose by much: some hits use more than half of the margin.
        assert!(tight > 200, "{tight}");
    }
}
