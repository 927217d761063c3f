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
//! surface-area-orientation heuristic over 12 buckets per axis.
//!
//! Everything is a pure function of the receiver and one uniform number, so choices are as
//! deterministic as the stream; [`LightBvh::pmf`] retraces the choices of [`LightBvh::sample`]
//! with the same arithmetic, so the two agree exactly.
use super::{EmitterShape, Light, LightId};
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

/// A node: its bounds, and either the units it holds (a leaf) or its second child (the first
/// is the next node: depth-first order).
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Importance,
    leaf: bool,
    /// A leaf's first entry in `leaf_units`, an interior node's second child.
    index: u32,
    /// A leaf's number of units.
    count: u32,
}

/// The light BVH of a set of lights (module doc).
#[derive(Clone, Debug, Default)]
pub struct LightBvh {
    nodes: Vec<Node>,
    parent: Vec<u32>,
    /// The sampled units: light and triangle.
    units: Vec<LightId>,
    /// Power of each unit (chooses within a leaf).
    unit_phi: Vec<f32>,
    /// Units of the leaves, each leaf's consecutive.
    leaf_units: Vec<u32>,
    /// Leaf node of each unit (NONE: not in the tree, i.e. no power).
    leaf_of_unit: Vec<u32>,
    /// First unit of each light (its triangles follow in order); NONE for distant lights.
    first_unit: Vec<u32>,
    /// Lights outside the tree (distant), chosen uniformly against it.
    infinite: Vec<u32>,
}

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
                bvh.leaf_of_unit.push(NONE);
                let bounds = unit_bounds(light, triangle).filter(|b| b.phi > 0.0);
                bvh.unit_phi.push(bounds.map_or(0.0, |b| b.phi));
                if let Some(b) = bounds {
                    items.push((unit, b));
                }
            }
        }
        if !items.is_empty() {
            bvh.build(&mut items, NONE);
        }
        bvh
    }

    /// Leaves of the tree (a sampled unit with power, or a group of one light's triangles).
    pub fn leaf_count(&self) -> usize {
        self.nodes.iter().filter(|n| n.leaf).count()
    }
    /// Mean depth of the leaves (the importance pairs one choice evaluates).
    pub fn mean_leaf_depth(&self) -> f32 {
        let depth = |mut node: u32| {
            let mut d = 0;
            while self.parent[node as usize] != NONE {
                node = self.parent[node as usize];
                d += 1;
            }
            d
        };
        let leaves: Vec<u32> = (0..self.nodes.len() as u32).filter(|&i| self.nodes[i as usize].leaf).collect();
        leaves.iter().map(|&l| depth(l) as f32).sum::<f32>() / leaves.len().max(1) as f32
    }
    /// Lights outside the tree.
    pub fn infinite_count(&self) -> usize {
        self.infinite.len()
    }

    /// Builds the subtree of `items` below `parent`; returns its node.
    fn build(&mut self, items: &mut [(u32, LightBounds)], parent: u32) -> u32 {
        let index = self.nodes.len() as u32;
        let bounds = items.iter().skip(1).fold(items[0].1, |acc, (_, b)| acc.union(b));
        self.nodes.push(Node { bounds: Importance::of(&bounds), leaf: true, index: NONE, count: 0 });
        self.parent.push(parent);
        let light = self.units[items[0].0 as usize].light;
        let one_light = items.iter().all(|(u, _)| self.units[*u as usize].light == light);
        if items.len() == 1 || (items.len() <= GROUP && one_light) {
            self.nodes[index as usize].index = self.leaf_units.len() as u32;
            self.nodes[index as usize].count = items.len() as u32;
            for (unit, _) in items.iter() {
                self.leaf_units.push(*unit);
                self.leaf_of_unit[*unit as usize] = index;
            }
            return index;
        }
        let mid = split(items, &bounds);
        let (left, right) = items.split_at_mut(mid);
        self.build(left, index);
        let second = self.build(right, index);
        self.nodes[index as usize].leaf = false;
        self.nodes[index as usize].index = second;
        index
    }

    /// The probability of taking the tree rather than a light outside it, and of each of those,
    /// for a receiver: the tree and each outside light alike (pbrt's choice), but nothing for a
    /// tree whose root has no importance there (none of its lights can reach the receiver).
    fn split_probabilities(&self, p: Vec3, n: Vec3) -> (f32, f32) {
        let tree = usize::from(!self.nodes.is_empty() && self.nodes[0].bounds.at(p, n) > 0.0);
        let count = self.infinite.len() + tree;
        if count == 0 {
            return (0.0, 0.0);
        }
        let p_infinite = self.infinite.len() as f32 / count as f32;
        let each = if self.infinite.is_empty() { 0.0 } else { p_infinite / self.infinite.len() as f32 };
        (1.0 - p_infinite, each)
    }

    /// The probability of the first child of interior node `node` for the receiver (even odds
    /// where neither child has importance, so the probabilities of all leaves still sum to one).
    #[inline(always)]
    fn first_child_probability(&self, node: usize, p: Vec3, n: Vec3) -> f32 {
        let a = self.nodes[node + 1].bounds.at(p, n);
        let b = self.nodes[self.nodes[node].index as usize].bounds.at(p, n);
        if a + b > 0.0 {
            a / (a + b)
        } else {
            0.5
        }
    }

    /// One light (or triangle) for a receiver at `p` with normal `n` and its probability.
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<(LightId, f32)> {
        self.sample_rest(p, n, u).map(|(id, pmf, _)| (id, pmf))
    }

    /// [`LightBvh::sample`], and `u` rescaled to the interval of the choice, uniform in [0, 1)
    /// and independent of it (it can drive the point on the light).
    pub fn sample_rest(&self, p: Vec3, n: Vec3, mut u: f32) -> Option<(LightId, f32, f32)> {
        let (p_tree, p_each) = self.split_probabilities(p, n);
        if p_tree == 0.0 && p_each == 0.0 {
            return None;
        }
        let p_infinite = 1.0 - p_tree;
        if u < p_infinite {
            let i = ((u / p_infinite * self.infinite.len() as f32) as usize).min(self.infinite.len() - 1);
            let rest = (u / p_infinite * self.infinite.len() as f32 - i as f32).clamp(0.0, ONE_MINUS_EPSILON);
            return Some((LightId { light: self.infinite[i], triangle: None }, p_each, rest));
        }
        u = ((u - p_infinite) / p_tree).min(ONE_MINUS_EPSILON);
        let mut pmf = p_tree;
        let mut node = 0usize;
        while !self.nodes[node].leaf {
            let pa = self.first_child_probability(node, p, n);
            if u < pa {
                u = (u / pa).min(ONE_MINUS_EPSILON);
                pmf *= pa;
                node += 1;
            } else {
                u = ((u - pa) / (1.0 - pa)).min(ONE_MINUS_EPSILON);
                pmf *= 1.0 - pa;
                node = self.nodes[node].index as usize;
            }
        }
        let leaf = &self.nodes[node];
        let list = &self.leaf_units[leaf.index as usize..(leaf.index + leaf.count) as usize];
        if let [unit] = list {
            return Some((self.units[*unit as usize], pmf, u));
        }
        // Within a group: by power.
        let total: f32 = list.iter().map(|&k| self.unit_phi[k as usize]).sum();
        let (j, rest) = choose_by_weight(list.iter().map(|&k| self.unit_phi[k as usize]), total, u)?;
        let pick = list[j] as usize;
        Some((self.units[pick], pmf * (self.unit_phi[pick] / total), rest))
    }

    /// The probability that [`LightBvh::sample`] returns `id` (of `light`) for this receiver;
    /// for a triangle light named as a whole, the sum over its triangles.
    pub fn pmf(&self, p: Vec3, n: Vec3, id: LightId, light: &Light) -> f32 {
        let (p_tree, p_each) = self.split_probabilities(p, n);
        let Some(&first) = self.first_unit.get(id.light as usize) else { return 0.0 };
        if first == NONE {
            return p_each;
        }
        match (light.triangle_count(), id.triangle) {
            (0, _) => self.unit_pmf(first as usize, p, n, p_tree),
            (count, Some(t)) if (t as usize) < count => self.unit_pmf(first as usize + t as usize, p, n, p_tree),
            (_, Some(_)) => 0.0,
            (count, None) => (0..count).map(|t| self.unit_pmf(first as usize + t, p, n, p_tree)).sum(),
        }
    }

    /// Retraces the choices from the root to `unit`'s leaf with the arithmetic of `sample`.
    fn unit_pmf(&self, unit: usize, p: Vec3, n: Vec3, p_tree: f32) -> f32 {
        let leaf = self.leaf_of_unit[unit];
        if leaf == NONE {
            return 0.0;
        }
        let mut path = vec![leaf];
        while let Some(&up) = self.parent.get(*path.last().expect("non-empty") as usize).filter(|&&u| u != NONE) {
            path.push(up);
        }
        let mut pmf = p_tree;
        for pair in path.windows(2).rev() {
            let (child, node) = (pair[0] as usize, pair[1] as usize);
            let pa = self.first_child_probability(node, p, n);
            pmf *= if child == node + 1 { pa } else { 1.0 - pa };
        }
        let node = &self.nodes[leaf as usize];
        let list = &self.leaf_units[node.index as usize..(node.index + node.count) as usize];
        if list.len() == 1 {
            return pmf;
        }
        let total: f32 = list.iter().map(|&k| self.unit_phi[k as usize]).sum();
        pmf * (self.unit_phi[unit] / total)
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
}
