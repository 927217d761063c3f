//! A light BVH for choosing one light among many (Conty Estevez & Kulla 2018, "Importance
//! Sampling of Many Lights with Adaptive Tree Splitting"; pbrt-v4's `BVHLightSampler`, book
//! §12.6.3, followed in its choices, the code our own).
//!
//! Every light that has a position is a leaf: point and spot lights, sphere emitters, and the
//! *triangles* of a triangle area light (a luminaire of many triangles is not one blob: the
//! triangles near a receiver are chosen before the far ones); the build stops at groups of up to
//! `GROUP` (8) triangles of one light, chosen within the leaf by power (fewer levels to walk).
//! A node bounds its lights' power φ, their positions (a box) and their emission directions (a
//! cone of axis `w` and half-angle θ_o around which every emitter's normal lies, plus θ_e, how
//! far past its normal each one still emits). Sampling walks down from the root choosing a
//! child in proportion to its *importance* for the receiver, an upper-bound-like estimate of its
//! contribution:
//!
//!   I = φ · cos θ′ / d²,  θ′ = max(0, θ_w − θ_o − θ_b)  (0 when θ′ ≥ θ_e),
//!
//! times cos(max(0, θ_i − θ_b)) for a receiver with normal n (0 past 90°: light from behind a
//! surface that only reflects is worth nothing there), where d is the distance to the box
//! centre (at least half the box's diagonal), θ_w the angle between `w` and the direction to the
//! receiver, θ_b the half-angle of the box's bounding sphere seen from the receiver, θ_i the
//! angle between n and the direction to the box. Lights without a position (distant) are kept
//! outside the tree and chosen uniformly against it, as pbrt does. That bound is loose where
//! θ_b is large (a near luminaire at grazing angles), so the importance used is the blend
//! ½ I_c + ½ I with I_c the same without θ_b and with the true distance to the centre
//! (φ cos⁺(θ_w − θ_o) cos⁺θ_i / d_c²): it is positive wherever I is (no light that can reach
//! the receiver loses its probability), and falls off as the lights' contributions do
//! (`docs/light-sampling.md`). The tree is built top-down with pbrt-v4's
//! surface-area-orientation heuristic over 12 buckets per axis, as a binary tree, which is then
//! collapsed into nodes of up to [`WIDTH`] (16) children (each node's binary descendants,
//! expanded largest first): one choice evaluates a node's children's importances together, in
//! lanes, with the angle differences by their cosines and sines (no trigonometry) and one
//! division a lane. A wide node is also tighter than the binary levels it replaces: a child's
//! own bounds decide its probability, not a parent's looser ones (`docs/light-sampling.md`,
//! "Light BVH: wide nodes").
//!
//! A node whose children are all leaves of one rectangle light each (the bottom of a tree of
//! quads) weighs them by the exhaustive sampler's importance of a planar emitter instead
//! ([`super::exhaustive`]): the rectangles' own estimate, exact in the far field and cheaper
//! than the bound. A pixel can keep the node weights its walks read at a receiver
//! (`LightBvh::kept_weights`, [`super::pixel`]).
//!
//! Everything is a pure function of the receiver and one uniform number, so choices are as
//! deterministic as the stream; [`LightBvh::pmf`] follows a leaf's trail of (parent, lane) up to
//! the root, then retraces the choices down with the arithmetic of [`LightBvh::sample`], so the
//! two agree exactly (no allocation, up to `TRAIL` levels).
use super::planar::{Planar, PlanarLane};
use super::reach::Reach;
use super::{EmitterShape, Light, LightChoice, LightId};
use glam::Vec3;
use std::f32::consts::PI;

/// The largest f32 below 1 (a remapped uniform number stays in [0, 1)).
pub(super) const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// The entry chosen with probability weight / `total` by the uniform `u` (an entry of weight 0
/// is never chosen; rounding past the end falls to the last positive one), and `u` rescaled to
/// the chosen entry's interval: uniform in [0, 1) and independent of the choice. `None` when
/// no weight is positive.
pub(super) fn choose_by_weight(weights: impl IntoIterator<Item = f32>, total: f32, u: f32) -> Option<(usize, f32)> {
    let target = u * total;
    let (mut lo, mut pick) = (0.0f32, None);
    for (k, wk) in weights.into_iter().enumerate() {
        if wk > 0.0 {
            pick = Some((k, lo, wk));
            if target < lo + wk {
                break;
            }
        }
        lo += wk;
    }
    let (k, lo, wk) = pick?;
    Some((k, ((target - lo) / wk).clamp(0.0, ONE_MINUS_EPSILON)))
}

/// Buckets per axis of the split search.
const BUCKETS: usize = 12;

/// What a node knows of the lights below it (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct LightBounds {
    pub lo: Vec3,
    pub hi: Vec3,
    /// Power (largest channel), the weight of the importance.
    pub phi: f32,
    /// Axis of the cone of emitter normals.
    pub w: Vec3,
    /// cos θ_o: every normal lies within θ_o of `w` (−1: any direction).
    pub cos_theta_o: f32,
    /// cos θ_e: how far beyond its normal an emitter still sends light (0 for a diffuse surface).
    pub cos_theta_e: f32,
    /// Emits on both sides of its normals.
    pub two_sided: bool,
}

/// cos(max(0, a − b)) from the cosines and sines of a and b.
#[inline]
fn cos_sub_clamped(cos_a: f32, sin_a: f32, cos_b: f32, sin_b: f32) -> f32 {
    if cos_a >= cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// sin(max(0, a − b)) from the cosines and sines of a and b.
#[inline]
fn sin_sub_clamped(cos_a: f32, sin_a: f32, cos_b: f32, sin_b: f32) -> f32 {
    if cos_a >= cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

#[inline]
fn sin_from_cos(c: f32) -> f32 {
    (1.0 - c * c).max(0.0).sqrt()
}

/// Weight of the centre estimate in a node's importance (the rest is the bound; module doc).
/// Measured on the conference room (direct, 16 spp, 320×240, rectangles by solid angle): relMSE
/// 0.252 of the power sampler's at 0 (the bound alone), 0.228 at 0.5, 0.222 at 0.7; 0.7 makes the
/// BVH no better than power for a receiver far from every light (`tests/lights.rs`).
const CENTRE_WEIGHT: f32 = 0.5;

/// The smallest cone holding cones (wa, θa) and (wb, θb) (Conty Estevez & Kulla 2018, Alg. 1).
fn union_cone(wa: Vec3, cos_a: f32, wb: Vec3, cos_b: f32) -> (Vec3, f32) {
    let (ta, tb) = (cos_a.clamp(-1.0, 1.0).acos(), cos_b.clamp(-1.0, 1.0).acos());
    let (wa, ta, cos_a, wb, tb) = if tb > ta { (wb, tb, cos_b, wa, ta) } else { (wa, ta, cos_a, wb, tb) };
    let td = wa.dot(wb).clamp(-1.0, 1.0).acos();
    if (td + tb).min(PI) <= ta {
        return (wa, cos_a);
    }
    let to = 0.5 * (ta + td + tb);
    if to >= PI || td.sin() < 1e-6 {
        return (wa, -1.0);
    }
    // Rotate wa towards wb by θ_r = θ_o − θ_a (slerp).
    let tr = to - ta;
    let w = (wa * (td - tr).sin() + wb * tr.sin()) / td.sin();
    (w.normalize_or(wa), to.cos())
}

impl LightBounds {
    fn union(&self, b: &LightBounds) -> LightBounds {
        if self.phi <= 0.0 {
            return *b;
        }
        if b.phi <= 0.0 {
            return *self;
        }
        let (w, cos_theta_o) = union_cone(self.w, self.cos_theta_o, b.w, b.cos_theta_o);
        LightBounds {
            lo: self.lo.min(b.lo),
            hi: self.hi.max(b.hi),
            phi: self.phi + b.phi,
            w,
            cos_theta_o,
            cos_theta_e: self.cos_theta_e.min(b.cos_theta_e),
            two_sided: self.two_sided || b.two_sided,
        }
    }

    fn centroid(&self) -> Vec3 {
        0.5 * (self.lo + self.hi)
    }

    /// pbrt-v4's cost of a node: φ · M_Ω(θ_o, θ_e) · surface area, M_Ω the cone's solid-angle
    /// measure weighted by the emission falloff; `kr` penalises boxes thin along the split axis.
    fn cost(&self, kr: f32) -> f32 {
        let theta_o = self.cos_theta_o.clamp(-1.0, 1.0).acos();
        let theta_e = self.cos_theta_e.clamp(-1.0, 1.0).acos();
        let theta_w = (theta_o + theta_e).min(PI);
        let sin_o = theta_o.sin();
        let m_omega = 2.0 * PI * (1.0 - self.cos_theta_o)
            + PI / 2.0
                * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o + self.cos_theta_o);
        let d = self.hi - self.lo;
        let area = 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x);
        self.phi * m_omega * kr * area
    }
}

/// What the importance of a [`LightBounds`] needs, precomputed: the box's centre and the
/// radius of its bounding sphere, and the sines of the cone (sampling evaluates two per level).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Importance {
    centre: Vec3,
    radius: f32,
    w: Vec3,
    phi: f32,
    cos_theta_o: f32,
    sin_theta_o: f32,
    cos_theta_e: f32,
    two_sided: bool,
}

impl Importance {
    pub(super) fn of(b: &LightBounds) -> Importance {
        Importance {
            centre: b.centroid(),
            radius: 0.5 * (b.hi - b.lo).length(),
            w: b.w,
            phi: b.phi,
            cos_theta_o: b.cos_theta_o,
            sin_theta_o: sin_from_cos(b.cos_theta_o),
            cos_theta_e: b.cos_theta_e,
            two_sided: b.two_sided,
        }
    }

    /// [`LightBounds::importance`] (module doc).
    #[inline(always)]
    pub(super) fn at(&self, p: Vec3, n: Vec3) -> f32 {
        if self.phi <= 0.0 {
            return 0.0;
        }
        let r2 = self.radius * self.radius;
        let to = p - self.centre;
        let d2_true = to.length_squared();
        let d2 = d2_true.max(r2).max(f32::MIN_POSITIVE);
        let inv_d = if d2_true > 0.0 { d2_true.sqrt().recip() } else { 0.0 };
        let wi = if d2_true > 0.0 { to * inv_d } else { Vec3::Z };
        let mut cos_w = self.w.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = sin_from_cos(cos_w);
        // θ_b: the bounding sphere seen from p (everything when p is inside it).
        let (cos_b, sin_b) = if d2_true <= r2 {
            (-1.0, 0.0)
        } else {
            let sin_b = self.radius * inv_d;
            ((1.0 - sin_b * sin_b).max(0.0).sqrt(), sin_b)
        };
        let cos_x = cos_sub_clamped(cos_w, sin_w, self.cos_theta_o, self.sin_theta_o);
        let sin_x = sin_sub_clamped(cos_w, sin_w, self.cos_theta_o, self.sin_theta_o);
        let cos_p = cos_sub_clamped(cos_x, sin_x, cos_b, sin_b);
        if cos_p <= self.cos_theta_e {
            return 0.0;
        }
        // The bound, and the same seen as a point at the centre (cone bounds, no θ_b, the true
        // distance): blended, the importance keeps the bound's support (never 0 where a light
        // can reach) but follows the centre's falloff, which is closer to what the lights send.
        let mut bound = self.phi * cos_p / d2;
        let mut centre = self.phi * cos_x.max(0.0) / d2_true.max(f32::MIN_POSITIVE);
        if n != Vec3::ZERO {
            let cos_i = n.dot(-wi);
            let cos_pi = cos_sub_clamped(cos_i, sin_from_cos(cos_i), cos_b, sin_b);
            bound *= cos_pi.max(0.0);
            centre *= cos_i.max(0.0);
        }
        CENTRE_WEIGHT * centre + (1.0 - CENTRE_WEIGHT) * bound
    }
}

/// The bounds of one sampled unit (a light or a triangle of one); `None` for distant lights.
fn unit_bounds(light: &Light, triangle: Option<u32>) -> Option<LightBounds> {
    let max = |c: Vec3| c.max_element().max(0.0);
    let point = |p: Vec3, phi: f32, w: Vec3, cos_theta_o: f32, cos_theta_e: f32| LightBounds {
        lo: p,
        hi: p,
        phi,
        w,
        cos_theta_o,
        cos_theta_e,
        two_sided: false,
    };
    match light {
        Light::Point { position, intensity } => Some(point(*position, 4.0 * PI * max(*intensity), Vec3::Z, -1.0, 0.0)),
        Light::Spot { position, direction, intensity, cos_total, cos_falloff_start, .. } => {
            let theta_e = cos_total.clamp(-1.0, 1.0).acos() - cos_falloff_start.clamp(-1.0, 1.0).acos();
            let phi = 4.0 * PI * max(*intensity);
            Some(point(*position, phi, *direction, *cos_falloff_start, theta_e.max(0.0).cos()))
        }
        Light::Distant { .. } => None,
        Light::Area(a) => {
            let sides = if a.two_sided { 2.0 } else { 1.0 };
            match (&a.shape, triangle) {
                (EmitterShape::Triangles { corners, normals, .. }, Some(t)) => {
                    let [p0, p1, p2] = corners[t as usize];
                    Some(LightBounds {
                        lo: p0.min(p1).min(p2),
                        hi: p0.max(p1).max(p2),
                        phi: PI * sides * a.triangle_area(t as usize) * max(a.radiance),
                        w: normals[t as usize],
                        cos_theta_o: 1.0,
                        cos_theta_e: 0.0,
                        two_sided: a.two_sided,
                    })
                }
                (EmitterShape::Sphere { center, radius, .. }, _) => Some(LightBounds {
                    lo: *center - Vec3::splat(*radius),
                    hi: *center + Vec3::splat(*radius),
                    phi: PI * sides * a.area() * max(a.radiance),
                    w: Vec3::Z,
                    cos_theta_o: -1.0,
                    cos_theta_e: 0.0,
                    two_sided: a.two_sided,
                }),
                (EmitterShape::Triangles { corners, normals, .. }, None) if light.is_rectangle() => {
                    let (lo, hi) = corners
                        .iter()
                        .flatten()
                        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
                            (lo.min(*p), hi.max(*p))
                        });
                    Some(LightBounds {
                        lo,
                        hi,
                        phi: PI * sides * a.area() * max(a.radiance),
                        w: normals[0],
                        cos_theta_o: 1.0,
                        cos_theta_e: 0.0,
                        two_sided: a.two_sided,
                    })
                }
                (EmitterShape::Triangles { .. }, None) => None,
            }
        }
    }
}

/// The bounds of a whole light (every triangle of a mesh together); `None` for distant lights.
pub(super) fn light_bounds(light: &Light) -> Option<LightBounds> {
    match light.triangle_count() {
        0 => unit_bounds(light, None),
        n => (0..n as u32).filter_map(|t| unit_bounds(light, Some(t))).reduce(|a, b| a.union(&b)),
    }
}

const NONE: u32 = u32::MAX;

/// Triangles of one light that share a leaf when the build gets down to this many (fewer
/// levels to walk; within the leaf a triangle is chosen by power, i.e. by area).
const GROUP: usize = 8;

/// Children of a node of the tree the walk reads: one choice evaluates this many importances at
/// once, in lanes. On 2,000 quads 16 left 0.79× the relMSE of 8 at about the same time
/// (`docs/light-sampling.md`, "Light BVH: wide nodes").
pub const WIDTH: usize = 16;

/// Marks a child that is a leaf (the rest of the bits: its index in `leaves`).
const LEAF: u32 = 1 << 31;

/// A node of the binary tree the build makes (then collapsed into [`WIDTH`]-wide nodes).
struct BinaryNode {
    bounds: LightBounds,
    /// Sampled units below.
    units: u32,
    /// A leaf's index in `leaves`, or the two children.
    kind: BinaryKind,
}

enum BinaryKind {
    Leaf(u32),
    Interior(u32, u32),
}

/// A node of the walked tree: the bounds of its up to [`WIDTH`] children by component, one
/// lane a child (what [`Importance::at`] reads, precomputed: box centre, bounding-sphere radius
/// and its square and inverse square, cone axis, the cone's cosine and sine, θ_e's cosine,
/// power, two-sidedness as 1/0), and what each child is. An unused lane has no power.
#[derive(Clone, Copy, Debug, Default)]
struct WideNode {
    centre: [[f32; WIDTH]; 3],
    radius: [f32; WIDTH],
    radius2: [f32; WIDTH],
    inv_radius2: [f32; WIDTH],
    w: [[f32; WIDTH]; 3],
    cos_theta_o: [f32; WIDTH],
    sin_theta_o: [f32; WIDTH],
    cos_theta_e: [f32; WIDTH],
    phi: [f32; WIDTH],
    two_sided: [f32; WIDTH],
    /// For a node whose children are all rectangle lights ([`WideNode::planar`]): half of each
    /// rectangle's edges, its L·A and A/π (the exhaustive sampler's importance of a planar
    /// emitter, [`super::exhaustive`]).
    half_x: [[f32; WIDTH]; 3],
    half_y: [[f32; WIDTH]; 3],
    power: [f32; WIDTH],
    area_over_pi: [f32; WIDTH],
    /// Every used lane is a leaf of one rectangle light: the lanes' importances are the
    /// rectangles' own (tighter and cheaper than a bound's).
    planar: bool,
    /// A sphere around every lane's: it bounds a kept receiver's distance to each rectangle
    /// of a planar node ([`PlanarLane::importance`]).
    sphere_centre: Vec3,
    sphere_radius: f32,
    /// A node's index, or [`LEAF`] | a leaf's index.
    child: [u32; WIDTH],
    /// Lanes used.
    count: u32,
}

impl WideNode {
    fn set_lane(&mut self, lane: usize, b: &LightBounds, child: u32) {
        let c = b.centroid();
        let radius = 0.5 * (b.hi - b.lo).length();
        for axis in 0..3 {
            self.centre[axis][lane] = c[axis];
            self.w[axis][lane] = b.w[axis];
        }
        self.radius[lane] = radius;
        self.radius2[lane] = radius * radius;
        self.inv_radius2[lane] = if radius > 0.0 { 1.0 / (radius * radius) } else { 0.0 };
        self.cos_theta_o[lane] = b.cos_theta_o;
        self.sin_theta_o[lane] = sin_from_cos(b.cos_theta_o);
        self.cos_theta_e[lane] = b.cos_theta_e;
        self.phi[lane] = b.phi;
        self.two_sided[lane] = if b.two_sided { 1.0 } else { 0.0 };
        self.child[lane] = child;
    }

    /// The rectangle of lane `lane`, a leaf of one rectangle light.
    fn set_rectangle(&mut self, lane: usize, r: &Planar) {
        for axis in 0..3 {
            self.half_x[axis][lane] = r.half_x[axis];
            self.half_y[axis][lane] = r.half_y[axis];
        }
        self.power[lane] = r.power;
        self.area_over_pi[lane] = r.area_over_pi;
    }

    /// The importance of every child for a receiver at `p` (normal `n`; 0: any orientation):
    /// [`Importance::at`]'s arithmetic in lanes, branch-free, without trigonometry (the angle
    /// differences by their cosines and sines) and with one division.
    #[inline(always)]
    fn importances(&self, p: Vec3, n: Vec3) -> [f32; WIDTH] {
        if n == Vec3::ZERO {
            self.lanes::<false, false>(p, n, &Reach::NONE)
        } else {
            self.lanes::<true, false>(p, n, &Reach::NONE)
        }
    }

    /// [`WideNode::importances`] as bounds over the hits of `reach` ([`super::reach`]).
    fn importances_within(&self, p: Vec3, n: Vec3, reach: &Reach) -> [f32; WIDTH] {
        if n == Vec3::ZERO {
            self.lanes::<false, true>(p, n, reach)
        } else {
            self.lanes::<true, true>(p, n, reach)
        }
    }

    #[inline(always)]
    fn lanes<const ORIENTED: bool, const WIDE: bool>(&self, p: Vec3, n: Vec3, reach: &Reach) -> [f32; WIDTH] {
        let mut out = [0.0; WIDTH];
        for (chunk, out) in out.chunks_exact_mut(CHUNK).enumerate() {
            let values = if self.planar {
                self.rectangles::<ORIENTED, WIDE>(chunk * CHUNK, p, n, reach)
            } else {
                self.chunk::<ORIENTED, WIDE>(chunk * CHUNK, p, n, reach)
            };
            out.copy_from_slice(&values);
        }
        out
    }

    /// The importances of the [`CHUNK`] rectangle lights from lane `first` of a
    /// [`WideNode::planar`] node: the exhaustive sampler's estimate of a planar emitter's
    /// unoccluded irradiance, L·A·h_l·h̄_r / (d² (d² + A/π)) (module doc of
    /// [`super::exhaustive`]), 0 exactly where the rectangle sends the receiver nothing.
    #[inline(always)]
    fn rectangles<const ORIENTED: bool, const WIDE: bool>(
        &self,
        first: usize,
        p: Vec3,
        n: Vec3,
        reach: &Reach,
    ) -> Quad {
        // The chunk's lanes as arrays of CHUNK first, so that the lanes index without checks.
        let at = |a: &[f32; WIDTH]| -> [f32; CHUNK] { a[first..first + CHUNK].try_into().unwrap_or([0.0; CHUNK]) };
        let axes = |a: &[[f32; WIDTH]; 3]| [at(&a[0]), at(&a[1]), at(&a[2])];
        let (c, w, hx, hy) = (axes(&self.centre), axes(&self.w), axes(&self.half_x), axes(&self.half_y));
        let (two_sided, power, area_over_pi) = (at(&self.two_sided), at(&self.power), at(&self.area_over_pi));
        let far = if WIDE { (p - self.sphere_centre).length() + self.sphere_radius } else { 0.0 };
        quad(|i| {
            let lane = PlanarLane {
                centre: [c[0][i], c[1][i], c[2][i]],
                w: [w[0][i], w[1][i], w[2][i]],
                half_x: [hx[0][i], hx[1][i], hx[2][i]],
                half_y: [hy[0][i], hy[1][i], hy[2][i]],
                two_sided: two_sided[i],
                power: power[i],
                area_over_pi: area_over_pi[i],
            };
            lane.importance::<ORIENTED, WIDE>(p, n, reach, far)
        })
    }

    /// [`WideNode::lanes`] for the [`CHUNK`] lanes from `first`: the whole formula a chunk at
    /// a time, so that its values stay in registers (the same arithmetic a lane). `WIDE`: over
    /// the hits of `reach` ([`super::reach`]): the bounding spheres grown by its distance δ
    /// (the directions from a point δ away to a sphere are those from the receiver to the
    /// sphere grown by δ: a node's cone of emitters, unlike a plane, can turn towards a hit
    /// that its bound at the receiver misses), and the receiver's horizon factor the larger of
    /// its own and the reach's share of it with the horizon lowered by the normals' angle.
    #[inline(always)]
    fn chunk<const ORIENTED: bool, const WIDE: bool>(&self, first: usize, p: Vec3, n: Vec3, reach: &Reach) -> Quad {
        // One step at a time over the chunk's lanes (each a short loop the compiler turns into
        // packed instructions); selects and a max without f32::max's NaN rule.
        let pick = |c: bool, a: f32, b: f32| if c { a } else { b };
        let max0 = |a: f32| if a > 0.0 { a } else { 0.0 };
        let at = |a: &[f32; WIDTH]| -> [f32; CHUNK] { a[first..first + CHUNK].try_into().unwrap_or([0.0; CHUNK]) };
        let (cx, cy, cz) = (at(&self.centre[0]), at(&self.centre[1]), at(&self.centre[2]));
        let (wx, wy, wz) = (at(&self.w[0]), at(&self.w[1]), at(&self.w[2]));
        let (radius, radius2, inv_radius2) = if WIDE {
            let grown = quad(|i| self.radius[first + i] + reach.distance);
            let grown2 = quad(|i| grown[i] * grown[i]);
            (grown, grown2, quad(|i| pick(grown2[i] > 0.0, 1.0 / grown2[i], 0.0)))
        } else {
            (at(&self.radius), at(&self.radius2), at(&self.inv_radius2))
        };
        let (cos_o, sin_o, cos_e) = (at(&self.cos_theta_o), at(&self.sin_theta_o), at(&self.cos_theta_e));
        let (phi, two_sided) = (at(&self.phi), at(&self.two_sided));
        let tx = quad(|i| p.x - cx[i]);
        let ty = quad(|i| p.y - cy[i]);
        let tz = quad(|i| p.z - cz[i]);
        let d2 = quad(|i| tx[i] * tx[i] + ty[i] * ty[i] + tz[i] * tz[i]);
        let d = quad(|i| d2[i].sqrt());
        let inv_d = quad(|i| pick(d2[i] > 0.0, 1.0 / d[i], 0.0));
        let cos_w = quad(|i| (wx[i] * tx[i] + wy[i] * ty[i] + wz[i] * tz[i]) * inv_d[i]);
        let cos_w = quad(|i| pick(two_sided[i] > 0.5, cos_w[i].abs(), cos_w[i]));
        let sin_w = quad(|i| max0(1.0 - cos_w[i] * cos_w[i]).sqrt());
        // θ_b: the bounding sphere seen from p (everything when p is inside it).
        let inside = quad(|i| pick(d2[i] <= radius2[i], 1.0, 0.0));
        let sin_b = quad(|i| radius[i] * inv_d[i]);
        let cos_b = quad(|i| max0(1.0 - sin_b[i] * sin_b[i]).sqrt());
        let cos_b = quad(|i| pick(inside[i] > 0.5, -1.0, cos_b[i]));
        let sin_b = quad(|i| pick(inside[i] > 0.5, 0.0, sin_b[i]));
        // θ_x = max(0, θ_w − θ_o), then θ′ = max(0, θ_x − θ_b).
        let cos_x = quad(|i| pick(cos_w[i] < cos_o[i], cos_w[i] * cos_o[i] + sin_w[i] * sin_o[i], 1.0));
        let sin_x = quad(|i| pick(cos_w[i] < cos_o[i], sin_w[i] * cos_o[i] - cos_w[i] * sin_o[i], 0.0));
        let cos_p = quad(|i| pick(cos_x[i] < cos_b[i], cos_x[i] * cos_b[i] + sin_x[i] * sin_b[i], 1.0));
        let inv_d2 = quad(|i| inv_d[i] * inv_d[i]);
        let bound = quad(|i| phi[i] * cos_p[i] * pick(inside[i] > 0.5, inv_radius2[i], inv_d2[i]));
        let centre = quad(|i| phi[i] * max0(cos_x[i]) * inv_d2[i]);
        let (bound, centre) = if ORIENTED {
            let cos_i = quad(|i| -(n.x * tx[i] + n.y * ty[i] + n.z * tz[i]) * inv_d[i]);
            let sin_i = quad(|i| max0(1.0 - cos_i[i] * cos_i[i]).sqrt());
            let cos_pi = quad(|i| pick(cos_i[i] < cos_b[i], cos_i[i] * cos_b[i] + sin_i[i] * sin_b[i], 1.0));
            // Under `WIDE`, the larger of it and the reach's share of the same with the horizon
            // lowered by the normals' angle, θ_b + θ_n (below π: outside a sphere θ_b < π/2).
            let cos_pi = if WIDE {
                let (c, s) = (reach.cos_normal, reach.sin_normal);
                let cos_bn = quad(|i| pick(inside[i] > 0.5, -1.0, cos_b[i] * c - sin_b[i] * s));
                let sin_bn = quad(|i| pick(inside[i] > 0.5, 0.0, sin_b[i] * c + cos_b[i] * s));
                let lowered = quad(|i| pick(cos_i[i] < cos_bn[i], cos_i[i] * cos_bn[i] + sin_i[i] * sin_bn[i], 1.0));
                let share = quad(|i| reach.bound_weight * max0(lowered[i]));
                quad(|i| pick(cos_pi[i] > share[i], cos_pi[i], share[i]))
            } else {
                cos_pi
            };
            (quad(|i| bound[i] * max0(cos_pi[i])), quad(|i| centre[i] * max0(cos_i[i])))
        } else {
            (bound, centre)
        };
        quad(|i| {
            let blend = CENTRE_WEIGHT * centre[i] + (1.0 - CENTRE_WEIGHT) * bound[i];
            pick(cos_p[i] > cos_e[i], blend, 0.0)
        })
    }

    /// The probability of lane `lane` given the node's importances `imp`: its share of their
    /// total, or even odds among the used lanes where none has importance (so the probabilities
    /// of all leaves still sum to one).
    #[inline(always)]
    fn probability(&self, imp: &[f32; WIDTH], total: f32, lane: usize) -> f32 {
        if total > 0.0 && total.is_finite() {
            imp[lane] / total
        } else {
            1.0 / self.count as f32
        }
    }

    /// A lane chosen by `u` in proportion to `imp` (of sum `total`), its probability, and `u`
    /// rescaled to the lane's interval.
    #[inline(always)]
    fn choose(&self, imp: &[f32; WIDTH], total: f32, u: f32) -> (usize, f32, f32) {
        if total > 0.0 && total.is_finite() {
            if let Some((k, rest)) = choose_by_weight(imp.iter().copied(), total, u) {
                return (k, imp[k] / total, rest);
            }
        }
        let lanes = self.count as f32;
        let k = ((u * lanes) as usize).min(self.count as usize - 1);
        (k, 1.0 / lanes, (u * lanes - k as f32).clamp(0.0, ONE_MINUS_EPSILON))
    }
}

/// Lanes [`WideNode::chunk`] evaluates together (one SSE register of f32).
const CHUNK: usize = 4;

/// One value a lane of a chunk.
type Quad = [f32; CHUNK];

/// [`Quad`] from each lane's value.
#[inline(always)]
fn quad(f: impl Fn(usize) -> f32) -> Quad {
    let mut out = [0.0; CHUNK];
    for (i, o) in out.iter_mut().enumerate() {
        *o = f(i);
    }
    out
}

/// One value a lane.
#[inline(always)]
fn lanes(f: impl Fn(usize) -> f32) -> [f32; WIDTH] {
    let mut out = [0.0; WIDTH];
    for (i, o) in out.iter_mut().enumerate() {
        *o = f(i);
    }
    out
}

/// The sum of a node's importances, in lane order (the same in `sample` and `pmf`).
#[inline(always)]
fn lane_sum(imp: &[f32; WIDTH]) -> f32 {
    imp.iter().fold(0.0, |s, &v| s + v)
}

/// The weights one node's children are chosen by at a receiver whose choices a pixel keeps
/// ([`super::pixel`]): the children's importances there, with the used lanes of no importance
/// given a reserve (every light that can reach a nearby hit keeps a positive probability), and
/// their sum in lane order.
#[derive(Clone, Copy, Debug)]
pub(super) struct NodeWeights {
    pub weight: [f32; WIDTH],
    /// Running sums of `weight` in lane order (the last is their total).
    pub cumulative: [f32; WIDTH],
    /// The last lane of positive weight (where a number rounded past the total falls).
    pub last: u32,
}

impl NodeWeights {
    fn total(&self) -> f32 {
        self.cumulative[WIDTH - 1]
    }

    /// The lane whose interval of the running sums holds `u × total`, its probability and `u`
    /// rescaled to that interval: the running sums counted, branch-free (a lane of no weight
    /// is never chosen).
    #[inline(always)]
    fn choose(&self, u: f32) -> (usize, f32, f32) {
        let total = self.total();
        let target = u * total;
        let below = self.cumulative.iter().fold(0u32, |k, &c| k + u32::from(c <= target));
        let lane = below.min(self.last) as usize;
        let lo = if lane == 0 { 0.0 } else { self.cumulative[lane - 1] };
        let w = self.weight[lane];
        (lane, w / total, ((target - lo) / w).clamp(0.0, ONE_MINUS_EPSILON))
    }
}

/// Where a walk by kept weights ([`LightBvh::sample_by`]) reads each node's [`NodeWeights`].
pub(super) trait NodeWeightSource {
    fn node(&mut self, bvh: &LightBvh, node: u32) -> &NodeWeights;
}

/// A leaf: the units `first .. first + count` of `leaf_units`.
#[derive(Clone, Copy, Debug)]
struct Leaf {
    first: u32,
    count: u32,
}

/// The light BVH of a set of lights (module doc).
#[derive(Clone, Debug, Default)]
pub struct LightBvh {
    /// The walked tree, root first (none without a light that has a position and power).
    nodes: Vec<WideNode>,
    /// Parent node and lane of each node (NONE for the root) and of each leaf: the trail a
    /// `pmf` follows up, then retraces down.
    node_parent: Vec<(u32, u8)>,
    leaf_parent: Vec<(u32, u8)>,
    leaves: Vec<Leaf>,
    /// The sampled units: light and triangle.
    units: Vec<LightId>,
    /// Power of each unit (chooses within a leaf).
    unit_phi: Vec<f32>,
    /// Units of the leaves, each leaf's consecutive.
    leaf_units: Vec<u32>,
    /// Leaf of each unit (NONE: not in the tree, i.e. no power).
    leaf_of_unit: Vec<u32>,
    /// First unit of each light (its triangles follow in order); NONE for distant lights.
    first_unit: Vec<u32>,
    /// Lights outside the tree (distant), chosen uniformly against it.
    infinite: Vec<u32>,
    /// The rectangle of each unit that is a whole rectangle light (for the leaves' lanes).
    unit_rectangle: Vec<Option<Planar>>,
}

/// Trail entries a `pmf` keeps on the stack (deeper trees, which only degenerate splits make,
/// take a vector).
const TRAIL: usize = 48;

impl LightBvh {
    pub fn new(lights: &[Light]) -> LightBvh {
        let mut bvh = LightBvh::default();
        let mut items = Vec::new();
        for (i, light) in lights.iter().enumerate() {
            let i = i as u32;
            if let Light::Distant { .. } = light {
                bvh.first_unit.push(NONE);
                bvh.infinite.push(i);
                continue;
            }
            bvh.first_unit.push(bvh.units.len() as u32);
            let parts: Vec<Option<u32>> = match light.triangle_count() {
                0 => vec![None],
                n => (0..n as u32).map(Some).collect(),
            };
            for triangle in parts {
                let unit = bvh.units.len() as u32;
                bvh.units.push(LightId { light: i, triangle });
                let rectangle = (triangle.is_none() && light.is_rectangle()).then(|| Planar::of(light)).flatten();
                bvh.unit_rectangle.push(rectangle);
                bvh.leaf_of_unit.push(NONE);
                let bounds = unit_bounds(light, triangle).filter(|b| b.phi > 0.0);
                bvh.unit_phi.push(bounds.map_or(0.0, |b| b.phi));
                if let Some(b) = bounds {
                    items.push((unit, b));
                }
            }
        }
        if !items.is_empty() {
            let mut binary = Vec::new();
            let root = bvh.build(&mut items, &mut binary);
            bvh.leaf_parent = vec![(NONE, 0); bvh.leaves.len()];
            bvh.collapse(&binary, root, (NONE, 0));
        }
        bvh
    }

    /// Leaves of the tree (a sampled unit with power, or a group of one light's triangles).
    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }
    /// Mean depth of the leaves in wide nodes (the lane passes one choice evaluates).
    pub fn mean_leaf_depth(&self) -> f32 {
        let depth = |(mut node, _): (u32, u8)| {
            let mut d = 1;
            while self.node_parent[node as usize].0 != NONE {
                node = self.node_parent[node as usize].0;
                d += 1;
            }
            d
        };
        self.leaf_parent.iter().map(|&p| depth(p) as f32).sum::<f32>() / self.leaves.len().max(1) as f32
    }
    /// Lights outside the tree.
    pub fn infinite_count(&self) -> usize {
        self.infinite.len()
    }

    /// Nodes of the walked tree (what a pixel's kept choices index).
    pub(super) fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The weights of node `node`'s children at a kept receiver at `p` with normal `n`
    /// ([`NodeWeights`]), their importances bounds over the hits of `reach`
    /// ([`super::reach`]): the used lanes of no importance (or a non-finite one) share
    /// `reserve` of the node's weight, evenly; where no lane has importance, every used lane
    /// weighs 1.
    pub(super) fn kept_weights(&self, node: u32, p: Vec3, n: Vec3, reach: &Reach, reserve: f32) -> NodeWeights {
        let wide = &self.nodes[node as usize];
        let imp = wide.importances_within(p, n, reach);
        let used = wide.count as usize;
        // Branch-free over the lanes: the positive finite importances, and the used lanes
        // without one.
        let kept = lanes(|i| if (imp[i] > 0.0) & (imp[i] < f32::INFINITY) { imp[i] } else { 0.0 });
        let empty = lanes(|i| if (i < used) & (kept[i] == 0.0) { 1.0 } else { 0.0 });
        let (sum, zeros) = (lane_sum(&kept), lane_sum(&empty));
        let weight = if sum > 0.0 && sum < f32::INFINITY {
            let share = if zeros > 0.0 { reserve / (1.0 - reserve) * sum / zeros } else { 0.0 };
            lanes(|i| kept[i] + share * empty[i])
        } else {
            lanes(|i| if i < used { 1.0 } else { 0.0 })
        };
        let mut cumulative = [0.0; WIDTH];
        let mut running = 0.0;
        for (c, &w) in cumulative.iter_mut().zip(&weight) {
            running += w;
            *c = running;
        }
        let last = weight.iter().rposition(|&w| w > 0.0).unwrap_or(0) as u32;
        NodeWeights { weight, cumulative, last }
    }

    /// The importances of node `node`'s children at `p` (normal `n`), as bounds over the hits
    /// of `reach` ([`super::reach`]), before any reserve.
    #[cfg(test)]
    pub(super) fn node_importances(&self, node: u32, p: Vec3, n: Vec3, reach: &Reach) -> [f32; WIDTH] {
        self.nodes[node as usize].importances_within(p, n, reach)
    }

    /// Whether a pixel may keep this tree's choices: it has a tree and no light outside it
    /// (whose odds against the tree follow the receiver's root importances).
    pub(super) fn keeps(&self) -> bool {
        !self.nodes.is_empty() && self.infinite.is_empty()
    }

    /// The walk of [`LightBvh::sample_rest`] with each node's children chosen by `weights`
    /// (a kept receiver's, [`LightBvh::kept_weights`]) instead of the hit's own importances;
    /// only for a tree that [`LightBvh::keeps`].
    pub(super) fn sample_by(&self, mut u: f32, weights: &mut impl NodeWeightSource) -> Option<LightChoice> {
        if self.nodes.is_empty() {
            return None;
        }
        let (mut pmf, mut node) = (1.0f32, 0u32);
        let leaf = loop {
            let (lane, p_lane, rest) = weights.node(self, node).choose(u);
            pmf *= p_lane;
            u = rest;
            let child = self.nodes[node as usize].child[lane];
            if child & LEAF != 0 {
                break self.leaves[(child & !LEAF) as usize];
            }
            node = child;
        };
        self.choose_in_leaf(leaf, pmf, u)
    }

    /// The probability that [`LightBvh::sample_by`] with the same `weights` returns `id` (of
    /// `light`; a triangle light named as a whole: the sum over its triangles), retracing the
    /// choices with its arithmetic.
    pub(super) fn pmf_by(&self, id: LightId, light: &Light, weights: &mut impl NodeWeightSource) -> f32 {
        let Some(&first) = self.first_unit.get(id.light as usize) else { return 0.0 };
        if first == NONE {
            return 0.0;
        }
        let mut unit = |t: usize| self.unit_pmf_by(first as usize + t, weights);
        match (light.triangle_count(), id.triangle) {
            (0, _) => unit(0),
            (count, Some(t)) if (t as usize) < count => unit(t as usize),
            (_, Some(_)) => 0.0,
            (count, None) => (0..count).map(unit).sum(),
        }
    }

    /// [`LightBvh::unit_pmf`] by `weights`.
    fn unit_pmf_by(&self, unit: usize, weights: &mut impl NodeWeightSource) -> f32 {
        self.trail_pmf(unit, 1.0, |node, lane| {
            let w = weights.node(self, node);
            w.weight[lane as usize] / w.total()
        })
    }

    /// `start` times the probability of each choice on the way from the root to `unit`'s leaf
    /// (`lane_probability(node, lane)`, taken in `sample`'s order: the trail up from the leaf,
    /// then down from the root), times `unit`'s share of its leaf; 0 for a unit in no leaf.
    fn trail_pmf(&self, unit: usize, start: f32, mut lane_probability: impl FnMut(u32, u8) -> f32) -> f32 {
        let leaf = self.leaf_of_unit[unit];
        if leaf == NONE {
            return 0.0;
        }
        let mut stack = [(0u32, 0u8); TRAIL];
        let mut deep = Vec::new();
        let mut depth = 0;
        let mut at = self.leaf_parent[leaf as usize];
        while at.0 != NONE {
            if depth < TRAIL {
                stack[depth] = at;
            } else {
                deep.push(at);
            }
            depth += 1;
            at = self.node_parent[at.0 as usize];
        }
        let mut pmf = start;
        for &(node, lane) in deep.iter().rev().chain(stack[..depth.min(TRAIL)].iter().rev()) {
            pmf *= lane_probability(node, lane);
        }
        let l = self.leaves[leaf as usize];
        if l.count == 1 {
            return pmf;
        }
        let list = &self.leaf_units[l.first as usize..(l.first + l.count) as usize];
        let total: f32 = list.iter().map(|&k| self.unit_phi[k as usize]).sum();
        pmf * (self.unit_phi[unit] / total)
    }

    /// Builds the binary subtree of `items` into `binary` (leaves into `self.leaves`); returns
    /// its node.
    fn build(&mut self, items: &mut [(u32, LightBounds)], binary: &mut Vec<BinaryNode>) -> u32 {
        let bounds = items.iter().skip(1).fold(items[0].1, |acc, (_, b)| acc.union(b));
        let light = self.units[items[0].0 as usize].light;
        let one_light = items.iter().all(|(u, _)| self.units[*u as usize].light == light);
        let kind = if items.len() == 1 || (items.len() <= GROUP && one_light) {
            let leaf = self.leaves.len() as u32;
            self.leaves.push(Leaf { first: self.leaf_units.len() as u32, count: items.len() as u32 });
            for (unit, _) in items.iter() {
                self.leaf_units.push(*unit);
                self.leaf_of_unit[*unit as usize] = leaf;
            }
            BinaryKind::Leaf(leaf)
        } else {
            let mid = split(items, &bounds);
            let (left, right) = items.split_at_mut(mid);
            BinaryKind::Interior(self.build(left, binary), self.build(right, binary))
        };
        binary.push(BinaryNode { bounds, units: items.len() as u32, kind });
        binary.len() as u32 - 1
    }

    /// The wide node of binary node `top` (its descendants, expanded largest first until
    /// [`WIDTH`] of them, as lanes), and those below it; returns its index.
    fn collapse(&mut self, binary: &[BinaryNode], top: u32, parent: (u32, u8)) -> u32 {
        let mut kids = match binary[top as usize].kind {
            BinaryKind::Leaf(_) => vec![top],
            BinaryKind::Interior(a, b) => vec![a, b],
        };
        while kids.len() < WIDTH {
            let widest = (0..kids.len())
                .filter(|&k| matches!(binary[kids[k] as usize].kind, BinaryKind::Interior(..)))
                .max_by_key(|&k| binary[kids[k] as usize].units);
            let Some(k) = widest else { break };
            let BinaryKind::Interior(a, b) = binary[kids[k] as usize].kind else { unreachable!() };
            kids[k] = a;
            kids.insert(k + 1, b);
        }
        let index = self.nodes.len() as u32;
        self.nodes.push(WideNode { count: kids.len() as u32, ..WideNode::default() });
        self.node_parent.push(parent);
        let mut planar = true;
        for (lane, &kid) in kids.iter().enumerate() {
            let node = &binary[kid as usize];
            let child = match node.kind {
                BinaryKind::Leaf(leaf) => {
                    self.leaf_parent[leaf as usize] = (index, lane as u8);
                    let l = self.leaves[leaf as usize];
                    let rectangle = self.unit_rectangle[self.leaf_units[l.first as usize] as usize];
                    match rectangle.filter(|_| l.count == 1) {
                        Some(r) => self.nodes[index as usize].set_rectangle(lane, &r),
                        None => planar = false,
                    }
                    LEAF | leaf
                }
                BinaryKind::Interior(..) => {
                    planar = false;
                    self.collapse(binary, kid, (index, lane as u8))
                }
            };
            self.nodes[index as usize].set_lane(lane, &node.bounds, child);
        }
        let wide = &mut self.nodes[index as usize];
        wide.planar = planar;
        // A sphere around every lane's bounding sphere.
        let (lo, hi) = (0..kids.len()).fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), lane| {
            let c = Vec3::new(wide.centre[0][lane], wide.centre[1][lane], wide.centre[2][lane]);
            (lo.min(c - wide.radius[lane]), hi.max(c + wide.radius[lane]))
        });
        (wide.sphere_centre, wide.sphere_radius) = (0.5 * (lo + hi), 0.5 * (hi - lo).length());
        index
    }

    /// The probability of taking the tree rather than a light outside it, and of each of those,
    /// for a receiver whose root importances sum to `root_total`: the tree and each outside
    /// light alike (pbrt's choice), but nothing for a tree without importance there (none of its
    /// lights can reach the receiver).
    fn split_probabilities(&self, root_total: f32) -> (f32, f32) {
        let tree = usize::from(!self.nodes.is_empty() && root_total > 0.0);
        let count = self.infinite.len() + tree;
        if count == 0 {
            return (0.0, 0.0);
        }
        let p_infinite = self.infinite.len() as f32 / count as f32;
        let each = if self.infinite.is_empty() { 0.0 } else { p_infinite / self.infinite.len() as f32 };
        (1.0 - p_infinite, each)
    }

    /// The root's importances and their sum (zeros without a tree).
    #[inline]
    fn root(&self, p: Vec3, n: Vec3) -> ([f32; WIDTH], f32) {
        match self.nodes.first() {
            Some(root) => {
                let imp = root.importances(p, n);
                (imp, lane_sum(&imp))
            }
            None => ([0.0; WIDTH], 0.0),
        }
    }

    /// One light (or triangle) for a receiver at `p` with normal `n` and its probability.
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<(LightId, f32)> {
        self.sample_rest(p, n, u).map(|c| (c.id, c.probability))
    }

    /// [`LightBvh::sample`], and `u` rescaled to the interval of the choice, uniform in [0, 1)
    /// and independent of it (it can drive the point on the light; always `Some` here).
    pub fn sample_rest(&self, p: Vec3, n: Vec3, u: f32) -> Option<LightChoice> {
        let root = self.root(p, n);
        self.sample_from(&root, p, n, u)
    }

    /// [`LightBvh::sample_rest`] for each of `u` into `out`, the root's importances evaluated
    /// once.
    pub fn sample_rest_each(&self, p: Vec3, n: Vec3, u: &[f32], out: &mut [Option<LightChoice>]) {
        let root = self.root(p, n);
        for (o, &u) in out.iter_mut().zip(u) {
            *o = self.sample_from(&root, p, n, u);
        }
    }

    /// The walk from the root, whose importances are `root`.
    #[inline]
    fn sample_from(&self, root: &([f32; WIDTH], f32), p: Vec3, n: Vec3, mut u: f32) -> Option<LightChoice> {
        let (p_tree, p_each) = self.split_probabilities(root.1);
        if p_tree == 0.0 && p_each == 0.0 {
            return None;
        }
        let p_infinite = 1.0 - p_tree;
        if u < p_infinite {
            let i = ((u / p_infinite * self.infinite.len() as f32) as usize).min(self.infinite.len() - 1);
            let rest = (u / p_infinite * self.infinite.len() as f32 - i as f32).clamp(0.0, ONE_MINUS_EPSILON);
            let id = LightId { light: self.infinite[i], triangle: None };
            return Some(LightChoice { id, probability: p_each, rest: Some(rest) });
        }
        u = ((u - p_infinite) / p_tree).min(ONE_MINUS_EPSILON);
        let mut pmf = p_tree;
        let (mut imp, mut total) = *root;
        let mut node = &self.nodes[0];
        let leaf = loop {
            let (lane, p_lane, rest) = node.choose(&imp, total, u);
            pmf *= p_lane;
            u = rest;
            let child = node.child[lane];
            if child & LEAF != 0 {
                break self.leaves[(child & !LEAF) as usize];
            }
            node = &self.nodes[child as usize];
            imp = node.importances(p, n);
            total = lane_sum(&imp);
        };
        self.choose_in_leaf(leaf, pmf, u)
    }

    /// A unit of `leaf` by power with `u` (its only one without drawing): the light, `pmf` times
    /// its share of the leaf, and the rest of `u`.
    fn choose_in_leaf(&self, leaf: Leaf, pmf: f32, u: f32) -> Option<LightChoice> {
        let list = &self.leaf_units[leaf.first as usize..(leaf.first + leaf.count) as usize];
        if let [unit] = list {
            return Some(LightChoice { id: self.units[*unit as usize], probability: pmf, rest: Some(u) });
        }
        let total: f32 = list.iter().map(|&k| self.unit_phi[k as usize]).sum();
        let (j, rest) = choose_by_weight(list.iter().map(|&k| self.unit_phi[k as usize]), total, u)?;
        let pick = list[j] as usize;
        Some(LightChoice { id: self.units[pick], probability: pmf * (self.unit_phi[pick] / total), rest: Some(rest) })
    }

    /// The probability that [`LightBvh::sample`] returns `id` (of `light`) for this receiver;
    /// for a triangle light named as a whole, the sum over its triangles.
    pub fn pmf(&self, p: Vec3, n: Vec3, id: LightId, light: &Light) -> f32 {
        let root = self.root(p, n);
        let (p_tree, p_each) = self.split_probabilities(root.1);
        let Some(&first) = self.first_unit.get(id.light as usize) else { return 0.0 };
        if first == NONE {
            return p_each;
        }
        let unit = |t: usize| self.unit_pmf(first as usize + t, &root, p, n, p_tree);
        match (light.triangle_count(), id.triangle) {
            (0, _) => unit(0),
            (count, Some(t)) if (t as usize) < count => unit(t as usize),
            (_, Some(_)) => 0.0,
            (count, None) => (0..count).map(unit).sum(),
        }
    }

    /// Retraces the choices from the root to `unit`'s leaf with the arithmetic of `sample`:
    /// the trail up from the leaf, then its probabilities down from the root in `sample`'s order.
    fn unit_pmf(&self, unit: usize, root: &([f32; WIDTH], f32), p: Vec3, n: Vec3, p_tree: f32) -> f32 {
        if p_tree == 0.0 {
            return 0.0;
        }
        self.trail_pmf(unit, p_tree, |node, lane| {
            let wide = &self.nodes[node as usize];
            let (imp, total) = if node == 0 {
                *root
            } else {
                let imp = wide.importances(p, n);
                (imp, lane_sum(&imp))
            };
            wide.probability(&imp, total, lane as usize)
        })
    }
}
/// Where to split `items` (reordered in place) under a node of `bounds`: the bucket boundary of
/// least surface-area-orientation cost over the three axes (pbrt-v4 §12.6.3), or the middle
/// when all centroids coincide.
fn split(items: &mut [(u32, LightBounds)], bounds: &LightBounds) -> usize {
    let (clo, chi) =
        items.iter().fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), (_, b)| {
            (lo.min(b.centroid()), hi.max(b.centroid()))
        });
    let bucket_of = |b: &LightBounds, axis: usize| {
        let (lo, hi) = (clo[axis], chi[axis]);
        (((b.centroid()[axis] - lo) / (hi - lo) * BUCKETS as f32) as usize).min(BUCKETS - 1)
    };
    let merge = |range: &[Option<LightBounds>]| {
        range.iter().flatten().fold(None, |acc: Option<LightBounds>, b| Some(acc.map_or(*b, |a| a.union(b))))
    };
    let extent = bounds.hi - bounds.lo;
    let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, first bucket of the second child)
    for axis in 0..3 {
        if chi[axis] <= clo[axis] {
            continue;
        }
        let mut buckets: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
        for (_, b) in items.iter() {
            let k = bucket_of(b, axis);
            buckets[k] = Some(buckets[k].map_or(*b, |acc| acc.union(b)));
        }
        let kr = extent.max_element() / extent[axis].max(f32::MIN_POSITIVE);
        for k in 1..BUCKETS {
            let (Some(a), Some(b)) = (merge(&buckets[..k]), merge(&buckets[k..])) else { continue };
            let cost = a.cost(kr) + b.cost(kr);
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, k));
            }
        }
    }
    let Some((_, axis, k)) = best else { return items.len() / 2 };
    // Stable: the order, and so the tree, is a function of the lights alone.
    items.sort_by_key(|(_, b)| bucket_of(b, axis) >= k);
    let mid = items.iter().filter(|(_, b)| bucket_of(b, axis) < k).count();
    if mid == 0 || mid == items.len() {
        items.len() / 2
    } else {
        mid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::test_number as h;
    use crate::light::AreaLight;

    #[test]
    fn a_cone_union_holds_both_cones() {
        let (w, c) = union_cone(Vec3::Z, 1.0, Vec3::X, 1.0);
        assert!((c - (PI / 4.0).cos()).abs() < 1e-5, "{c}");
        assert!((w - Vec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-5, "{w}");
        let (_, c) = union_cone(Vec3::Z, 1.0, -Vec3::Z, 1.0);
        assert_eq!(c, -1.0);
        let (w, c) = union_cone(Vec3::Z, 0.5, Vec3::Z, 0.9);
        assert_eq!((w, c), (Vec3::Z, 0.5));
    }

    /// 700 small quads of random orientation (one-sided and two-sided), a curved mesh of many
    /// triangles, a point light and a distant light: several levels of wide nodes.
    fn many_lights() -> Vec<Light> {
        let mut lights = Vec::new();
        for i in 0..700u64 {
            let c = Vec3::new(8.0 * h(i, 0) - 4.0, 1.0 + 2.0 * h(i, 1), 8.0 * h(i, 2) - 4.0);
            let n = Vec3::new(h(i, 3) - 0.5, h(i, 4) - 0.5, h(i, 5) - 0.5).normalize_or(Vec3::Y);
            let x = n.any_orthonormal_vector() * 0.05;
            let y = n.cross(x);
            let (a, b, cc, d) = (c - x - y, c + x - y, c + x + y, c - x + y);
            let mut area =
                AreaLight::triangles(vec![[a, b, cc], [a, cc, d]], vec![n, n], Vec3::splat(1.0 + h(i, 6)), false);
            area.two_sided = i % 3 == 0;
            lights.push(Light::Area(area));
        }
        // A fan of 40 triangles bent around the z axis.
        let (mut corners, mut normals) = (Vec::new(), Vec::new());
        for k in 0..40 {
            let (t0, t1) = (k as f32 * 0.1, (k + 1) as f32 * 0.1);
            let (p0, p1) = (Vec3::new(t0.cos(), 2.0, t0.sin()), Vec3::new(t1.cos(), 2.0, t1.sin()));
            let tri = [Vec3::new(0.0, 2.5, 0.0), p1, p0];
            normals.push((tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize());
            corners.push(tri);
        }
        lights.push(Light::Area(AreaLight::triangles(corners, normals, Vec3::splat(3.0), false)));
        lights.push(Light::Point { position: Vec3::new(0.5, 2.0, 0.0), intensity: Vec3::splat(2.0) });
        lights.push(Light::Distant { direction: -Vec3::Y, irradiance: Vec3::splat(0.5) });
        lights
    }

    #[test]
    fn wide_walks_and_their_pmf_agree_exactly_and_sum_to_one() {
        let lights = many_lights();
        let bvh = LightBvh::new(&lights);
        assert!(bvh.mean_leaf_depth() >= 2.0, "{}", bvh.mean_leaf_depth());
        for r in 0..24u64 {
            let p = Vec3::new(8.0 * h(r, 10) - 4.0, 3.0 * h(r, 11), 8.0 * h(r, 12) - 4.0);
            let n = if r % 3 == 0 { Vec3::ZERO } else { Vec3::new(h(r, 13) - 0.5, 1.0, h(r, 14) - 0.5).normalize() };
            // Every unit's probability, summed, is one.
            let mut total = 0.0f64;
            for (i, light) in lights.iter().enumerate() {
                let parts = light.triangle_count();
                let ids: Vec<Option<u32>> = if parts == 0 { vec![None] } else { (0..parts as u32).map(Some).collect() };
                for triangle in ids {
                    total += bvh.pmf(p, n, LightId { light: i as u32, triangle }, light) as f64;
                }
            }
            assert!((total - 1.0).abs() < 1e-4, "receiver {r}: {total}");
            // What a walk returns is what pmf says, bit for bit, and the shared-root walks are the
            // single ones.
            let us: Vec<f32> = (0..300).map(|k| (k as f32 + h(r, k)) / 300.0).collect();
            for chunk in us.chunks(3) {
                let mut each = [None; 3];
                bvh.sample_rest_each(p, n, chunk, &mut each[..chunk.len()]);
                for (&u, e) in chunk.iter().zip(&each) {
                    let choice = bvh.sample_rest(p, n, u).expect("a light");
                    assert_eq!(*e, Some(choice));
                    let LightChoice { id, probability: prob, rest } = choice;
                    assert!(rest.is_some_and(|rest| (0.0..1.0).contains(&rest)), "{rest:?}");
                    assert_eq!(prob, bvh.pmf(p, n, id, &lights[id.light as usize]), "receiver {r}, {id:?}");
                }
            }
        }
    }
}
