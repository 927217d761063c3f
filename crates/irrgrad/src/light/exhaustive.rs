//! Choosing one light among few by an importance evaluated for every light (pbrt-v4's
//! `ExhaustiveLightSampler`, with an importance of our own): for a scene of a few dozen lights
//! a pass over all of them costs less than walking the light BVH ([`super::bvh`]), and each
//! light's importance can be tighter than a node's bound, because it is the light's own.
//!
//! The importance is an estimate of the light's unoccluded irradiance at the receiver
//! (`docs/light-sampling.md`, "Exhaustive"):
//!
//! * a planar emitter (a quad, or a flat mesh such as a sign's letters), the point-source form
//!   L·A·cos θ_l cos θ_r / d² written with heights, L·A·h_l·h̄_r / (d² (d² + A/π)): h_l the
//!   receiver's height above the emitter's plane (on its emitting side), h̄_r the mean over the
//!   corners of the emitter's rectangle of their heights above the receiver's tangent plane
//!   (clamped at 0, so a light half below the horizon keeps the part above), and d² + A/π in
//!   one factor of d⁴ so that the estimate is exact on the axis of a disk of area A (π L R² /
//!   (h² + R²)) and finite close to the light. It is 0 exactly where the light sends nothing:
//!   behind a one-sided emitter's plane, or with every corner below the receiver's plane;
//! * a distant light, its unoccluded irradiance E cos⁺θ;
//! * anything else (points, spots, spheres, curved meshes), the light BVH's node importance of
//!   its bounds, divided by the factor (π, 2π or 4π) that turns the bound's power into the
//!   irradiance of the same light seen as a point.
//!
//! The choice's uniform number, rescaled to the chosen light's interval, is handed back
//! ([`ExhaustiveSampler::sample`]): it is uniform and independent of the choice, and over a
//! pixel's stratified numbers the ones that fall on one light stay stratified, so it can drive
//! the point on the light (selection and point stratified together).
use super::bvh::{choose_by_weight, light_bounds, Importance, ONE_MINUS_EPSILON};
use super::planar::{Planar, PlanarLane};
use super::reach::Reach;
use super::{EmitterShape, Light, LightChoice, LightId};
use glam::Vec3;
use std::f32::consts::PI;

/// Lights whose importances a choice keeps on the stack (more are evaluated twice).
const STACK: usize = 128;

/// Planar lights evaluated together (the arrays are padded to a multiple).
const LANES: usize = 8;

/// What every other light's importance needs.
#[derive(Clone, Copy, Debug)]
enum Other {
    /// A point or spot light: the BVH's importance of its bounds over `scale`.
    Bounds {
        bounds: Importance,
        scale: f32,
    },
    /// A curved emitter (a sphere, a mesh not in one plane) in the sphere of `radius` around
    /// `centre`: power · h⁺/d / max(d², r²), h the height of the sphere's top above the
    /// receiver's plane, clamped to d (0 only where all of it is below the receiver's horizon).
    Sphere {
        centre: Vec3,
        radius: f32,
        power: f32,
    },
    Distant {
        towards: Vec3,
        irradiance: f32,
    },
}

/// The per-light importances of a set of lights (module doc).
#[derive(Clone, Debug, Default)]
pub struct ExhaustiveSampler {
    /// The planar lights' fields by component (what one pass over them reads, in lanes).
    soa: PlanarLanes,
    /// The non-planar lights, curved emitters first.
    other: Vec<Other>,
    /// Curved emitters ([`Other::Sphere`]) at the start of `other`.
    curved_count: usize,
    /// What the curved emitters are: their triangles and their share of all lights' power.
    curved: CurvedEmitters,
    /// Light index of each slot (planar lights first, then curved emitters, then the rest).
    light_of_slot: Vec<u32>,
    /// Slot of each light.
    slot_of_light: Vec<u32>,
}

/// The curved emitters (meshes not in one plane, spheres) of a set of lights, which this
/// sampler sees as one bounding sphere each and samples over their whole surface: their
/// triangles and their share of the power ([`Light::power`] without distant lights).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurvedEmitters {
    pub triangles: usize,
    pub power_share: f32,
}

/// [`Planar`] lights by component, [`LANES`] lights a chunk: centre, normal, the two half
/// edges, two-sidedness, power and A/π, one array of lanes each; and a sphere around all of
/// the chunk's rectangles (neighbouring lights: the slots follow space), which bounds a kept
/// receiver's distance to each of them ([`PlanarLane::importance`]).
#[derive(Clone, Copy, Debug, Default)]
struct PlanarChunk {
    c: [[f32; LANES]; 3],
    w: [[f32; LANES]; 3],
    hx: [[f32; LANES]; 3],
    hy: [[f32; LANES]; 3],
    two_sided: [f32; LANES],
    power: [f32; LANES],
    area_over_pi: [f32; LANES],
    sphere_centre: Vec3,
    sphere_radius: f32,
}

/// The planar lights in chunks of [`LANES`], the last padded with lights of no power.
#[derive(Clone, Debug, Default)]
struct PlanarLanes {
    /// Planar lights (the rest of the last chunk is padding).
    count: usize,
    chunks: Vec<PlanarChunk>,
}

impl PlanarLanes {
    /// Lanes from the planar lights, padded with lights of no power to a multiple of [`LANES`].
    fn of(lights: &[Planar]) -> PlanarLanes {
        let padding = PlanarChunk {
            w: [[0.0; LANES], [0.0; LANES], [1.0; LANES]],
            area_over_pi: [1.0; LANES],
            ..Default::default()
        };
        let mut chunks = vec![padding; lights.len().div_ceil(LANES)];
        for (i, q) in lights.iter().enumerate() {
            let (chunk, k) = (&mut chunks[i / LANES], i % LANES);
            for axis in 0..3 {
                chunk.c[axis][k] = q.centre[axis];
                chunk.w[axis][k] = q.w[axis];
                chunk.hx[axis][k] = q.half_x[axis];
                chunk.hy[axis][k] = q.half_y[axis];
            }
            chunk.two_sided[k] = q.two_sided;
            chunk.power[k] = q.power;
            chunk.area_over_pi[k] = q.area_over_pi;
        }
        for (chunk, lights) in chunks.iter_mut().zip(lights.chunks(LANES)) {
            let (lo, hi) = lights.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), q| {
                let reach = q.half_x.abs() + q.half_y.abs();
                (lo.min(q.centre - reach), hi.max(q.centre + reach))
            });
            chunk.sphere_centre = 0.5 * (lo + hi);
            chunk.sphere_radius = 0.5 * (hi - lo).length();
        }
        PlanarLanes { count: lights.len(), chunks }
    }

    /// The importance (module doc) of every planar light into `out` (as long as the planar
    /// lights), a chunk of [`LANES`] lights at a time over fixed-size arrays, branch-free, so
    /// that it runs in SIMD lanes; `n = 0`: the receiver faces every light.
    /// With `reach`, bounds over its hits ([`super::reach`]).
    #[inline]
    fn importances(&self, p: Vec3, n: Vec3, reach: Option<&Reach>, out: &mut [f32]) {
        match (n == Vec3::ZERO, reach) {
            (true, None) => self.chunks::<false, false>(p, n, &Reach::NONE, out),
            (false, None) => self.chunks::<true, false>(p, n, &Reach::NONE, out),
            (true, Some(reach)) => self.chunks::<false, true>(p, n, reach, out),
            (false, Some(reach)) => self.chunks::<true, true>(p, n, reach, out),
        }
    }

    #[inline(always)]
    fn chunks<const ORIENTED: bool, const WIDE: bool>(&self, p: Vec3, n: Vec3, reach: &Reach, out: &mut [f32]) {
        for (q, out) in self.chunks.iter().zip(out.chunks_mut(LANES)) {
            let far = if WIDE { (p - q.sphere_centre).length() + q.sphere_radius } else { 0.0 };
            let mut value = [0.0f32; LANES];
            for (i, v) in value.iter_mut().enumerate() {
                let lane = PlanarLane {
                    centre: [q.c[0][i], q.c[1][i], q.c[2][i]],
                    w: [q.w[0][i], q.w[1][i], q.w[2][i]],
                    half_x: [q.hx[0][i], q.hx[1][i], q.hx[2][i]],
                    half_y: [q.hy[0][i], q.hy[1][i], q.hy[2][i]],
                    two_sided: q.two_sided[i],
                    power: q.power[i],
                    area_over_pi: q.area_over_pi[i],
                };
                *v = lane.importance::<ORIENTED, WIDE>(p, n, reach, far);
            }
            out.copy_from_slice(&value[..out.len()]);
        }
    }
}

impl Other {
    /// The importance of each of `lights` into `out` (as long as the shorter).
    #[inline]
    fn importances(lights: &[Other], p: Vec3, n: Vec3, out: &mut [f32]) {
        for (o, q) in out.iter_mut().zip(lights) {
            *o = q.importance(p, n, &Reach::NONE);
        }
    }

    /// The light's importance (module doc) at a receiver at `p` with normal `n`; a curved
    /// emitter's, over the hits of `reach` ([`super::reach`]), the larger of its own and the
    /// reach's share of it with its sphere's top raised by the height bound (the other lights
    /// are never kept, and ignore `reach`).
    #[inline]
    fn importance(&self, p: Vec3, n: Vec3, reach: &Reach) -> f32 {
        match self {
            Other::Bounds { bounds, scale } => bounds.at(p, n) / scale,
            Other::Sphere { centre, radius, power } => {
                let to = *centre - p;
                let d2 = to.length_squared();
                let cos = if n == Vec3::ZERO {
                    1.0
                } else {
                    let d = d2.sqrt();
                    let top = n.dot(to) + radius;
                    let top = top.max(reach.bound_weight * (top + reach.chord * (d + radius + reach.distance)));
                    (top / d.max(*radius)).clamp(0.0, 1.0)
                };
                power * cos / d2.max(radius * radius).max(f32::MIN_POSITIVE)
            }
            Other::Distant { towards, irradiance } => {
                if n == Vec3::ZERO {
                    *irradiance
                } else {
                    irradiance * n.dot(*towards).max(0.0)
                }
            }
        }
    }

    fn of(light: &Light) -> Other {
        if let Light::Distant { direction, irradiance } = light {
            return Other::Distant { towards: -*direction, irradiance: irradiance.max_element().max(0.0) };
        }
        // The bound's power is π·A·L (one side), 2π·A·L (two), 4π·I (points, spots), π·4πr²·L
        // (a sphere); as a point the same light gives A·L, I and πr²·L per cos/d².
        let scale = match light {
            Light::Area(a) if matches!(a.shape, EmitterShape::Sphere { .. }) => 4.0 * PI,
            Light::Area(a) if a.two_sided => 2.0 * PI,
            Light::Area(_) => PI,
            _ => 4.0 * PI,
        };
        match (light, light_bounds(light)) {
            (Light::Area(_), Some(b)) => Other::Sphere {
                centre: 0.5 * (b.lo + b.hi),
                radius: 0.5 * (b.hi - b.lo).length(),
                power: b.phi / scale,
            },
            (_, Some(bounds)) => Other::Bounds { bounds: Importance::of(&bounds), scale },
            (_, None) => Other::Distant { towards: Vec3::Z, irradiance: 0.0 },
        }
    }
}

/// The lights (their indices) in an order that keeps lights near each other together: their
/// centres split at the median of their widest axis, each half in turn, down to single lights;
/// those without a centre (distant lights) last, in light order. Neighbouring slots of one
/// class, and so neighbouring intervals of the choice's number, then hold neighbouring lights
/// (`docs/light-sampling.md`, "Exhaustive: lights in slots that follow space").
fn along_space(centres: &[Option<Vec3>]) -> Vec<usize> {
    let mut lights: Vec<(usize, Vec3)> = centres.iter().enumerate().filter_map(|(i, c)| c.map(|c| (i, c))).collect();
    median_order(&mut lights);
    let distant = centres.iter().enumerate().filter(|(_, c)| c.is_none()).map(|(i, _)| i);
    lights.iter().map(|&(i, _)| i).chain(distant).collect()
}

/// Reorders `lights` (index, centre) by recursive median splits along the widest axis.
fn median_order(lights: &mut [(usize, Vec3)]) {
    if lights.len() <= 1 {
        return;
    }
    let (lo, hi) = lights.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &(_, c)| (lo.min(c), hi.max(c)));
    let axis = (hi - lo).max_position();
    let mid = lights.len() / 2;
    // Ties broken by index, so that the order is a function of the lights alone.
    lights.select_nth_unstable_by(mid, |a, b| a.1[axis].total_cmp(&b.1[axis]).then(a.0.cmp(&b.0)));
    let (left, right) = lights.split_at_mut(mid);
    median_order(left);
    median_order(right);
}

impl ExhaustiveSampler {
    pub fn new(lights: &[Light]) -> ExhaustiveSampler {
        let mut s = ExhaustiveSampler { slot_of_light: vec![0; lights.len()], ..Default::default() };
        let planar: Vec<Option<Planar>> = lights.iter().map(Planar::of).collect();
        let others: Vec<Option<Other>> =
            lights.iter().zip(&planar).map(|(light, q)| q.is_none().then(|| Other::of(light))).collect();
        // Slots: the planar lights, then the curved emitters, then points, spots and distant
        // lights (so the first `smooth_count` slots are those whose importance is smooth), each
        // class in space order (`along_space`; the sort by class is stable).
        let class = |i: usize| match (&planar[i], &others[i]) {
            (Some(_), _) => 0,
            (None, Some(Other::Sphere { .. })) => 1,
            _ => 2,
        };
        let centre = |i: usize| match (&planar[i], &others[i]) {
            (Some(q), _) => Some(q.centre),
            (None, Some(Other::Sphere { centre, .. })) => Some(*centre),
            _ => light_bounds(&lights[i]).map(|b| 0.5 * (b.lo + b.hi)),
        };
        let mut order = along_space(&(0..lights.len()).map(centre).collect::<Vec<_>>());
        order.sort_by_key(|&i| class(i));
        for &i in &order {
            s.slot_of_light[i] = s.light_of_slot.len() as u32;
            s.light_of_slot.push(i as u32);
            s.other.extend(others[i]);
        }
        s.soa = PlanarLanes::of(&order.iter().filter_map(|&i| planar[i]).collect::<Vec<_>>());
        s.curved_count = s.other.iter().filter(|o| matches!(o, Other::Sphere { .. })).count();
        let curved = |i: usize| class(i) == 1;
        let power = |l: &Light| if matches!(l, Light::Distant { .. }) { 0.0 } else { l.power(1.0) };
        let total: f32 = lights.iter().map(power).sum();
        let curved_power: f32 = lights.iter().enumerate().filter(|(i, _)| curved(*i)).map(|(_, l)| power(l)).sum();
        s.curved = CurvedEmitters {
            triangles: lights.iter().enumerate().filter(|(i, _)| curved(*i)).map(|(_, l)| l.triangle_count()).sum(),
            power_share: if total > 0.0 { curved_power / total } else { 0.0 },
        };
        s
    }

    /// The curved emitters' triangles and share of the power (what `auto` decides by).
    pub fn curved(&self) -> CurvedEmitters {
        self.curved
    }

    /// Lights with the planar importance (the rest use bounds, or are distant).
    pub fn planar_count(&self) -> usize {
        self.soa.count
    }

    /// Lights whose importance varies smoothly with the receiver (planar and curved emitters:
    /// zero only below a horizon), slots 0 … `smooth_count`: the ones a pixel's samples may
    /// share ([`super::pixel`]). Points, spots (whose cone can end anywhere) and distant lights
    /// come after.
    pub fn smooth_count(&self) -> usize {
        self.soa.count + self.curved_count
    }

    /// Every slot's importance into `out` (as long as the slots).
    #[inline]
    fn importances(&self, p: Vec3, n: Vec3, out: &mut [f32]) {
        let (planar, other) = out.split_at_mut(self.soa.count);
        self.soa.importances(p, n, None, planar);
        self.other_importances(p, n, other);
    }

    /// Calls `f` with every slot's importance for a receiver at `p` with normal `n` and their
    /// sum (kept on the stack for up to [`STACK`] lights).
    #[inline]
    fn with_importances<R>(&self, p: Vec3, n: Vec3, f: impl FnOnce(&[f32], f32) -> R) -> R {
        let count = self.light_of_slot.len();
        let mut stack = [0.0f32; STACK];
        let mut heap = Vec::new();
        let weights: &mut [f32] = if count <= STACK {
            &mut stack[..count]
        } else {
            heap.resize(count, 0.0);
            &mut heap
        };
        self.importances(p, n, weights);
        let total: f32 = weights.iter().sum();
        f(weights, total)
    }

    /// One light for a receiver at `p` with normal `n` (`n = 0`: any orientation), its
    /// probability, and `u` rescaled to the light's interval (module doc); `None` where no
    /// light can reach the receiver.
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<LightChoice> {
        self.with_importances(p, n, |weights, total| {
            if total <= 0.0 || !total.is_finite() {
                return None;
            }
            let (k, rest) = choose_by_weight(weights.iter().copied(), total, u)?;
            let id = LightId { light: self.light_of_slot[k], triangle: None };
            Some(LightChoice { id, probability: weights[k] / total, rest: Some(rest) })
        })
    }

    /// [`ExhaustiveSampler::sample`] for each of `u` from one importance pass, into `out`
    /// (as long as `u`), and the largest light's share of the importance (0 where no light
    /// reaches): the caller may decide from it, a function of the receiver alone, how many
    /// of the choices to use.
    pub fn sample_each(&self, p: Vec3, n: Vec3, u: &[f32], out: &mut [Option<LightChoice>]) -> f32 {
        self.with_importances(p, n, |weights, total| {
            if total <= 0.0 || !total.is_finite() {
                out.iter_mut().for_each(|o| *o = None);
                return 0.0;
            }
            // The running sums once, then a binary search for each number: the same choice,
            // bounds and rescaled number as `choose_by_weight`'s scan (the sums are added in
            // the same order), without a scan per number.
            let mut stack = [0.0f32; STACK];
            let mut heap = Vec::new();
            let cumulative: &mut [f32] = if weights.len() <= STACK {
                &mut stack[..weights.len()]
            } else {
                heap.resize(weights.len(), 0.0);
                &mut heap
            };
            let (mut sum, mut largest, mut last) = (0.0f32, 0.0f32, 0);
            for (k, (c, &w)) in cumulative.iter_mut().zip(weights).enumerate() {
                sum += w;
                *c = sum;
                largest = largest.max(w);
                if w > 0.0 {
                    last = k;
                }
            }
            for (o, &u) in out.iter_mut().zip(u) {
                let target = u * total;
                // The first entry whose interval ends past the target has a positive weight;
                // rounding past the end falls to the last positive one.
                let k = cumulative.partition_point(|&c| c <= target).min(last);
                let (lo, wk) = (if k == 0 { 0.0 } else { cumulative[k - 1] }, weights[k]);
                let rest = ((target - lo) / wk).clamp(0.0, ONE_MINUS_EPSILON);
                let id = LightId { light: self.light_of_slot[k], triangle: None };
                *o = Some(LightChoice { id, probability: wk / total, rest: Some(rest) });
            }
            largest / total
        })
    }

    /// The smooth lights' importances (slots 0 … [`ExhaustiveSampler::smooth_count`]) for a
    /// receiver at `p` with normal `n` into `out` (cleared first), as bounds over the hits of
    /// `reach` ([`super::reach`]).
    pub fn smooth_importances_into(&self, p: Vec3, n: Vec3, reach: &Reach, out: &mut Vec<f32>) {
        out.clear();
        out.resize(self.smooth_count(), 0.0);
        let (planar, curved) = out.split_at_mut(self.soa.count);
        self.soa.importances(p, n, Some(reach), planar);
        for (o, q) in curved.iter_mut().zip(&self.other[..self.curved_count]) {
            *o = q.importance(p, n, reach);
        }
    }

    /// The other lights' importances (the slots after the planar ones) into `out`, as long as
    /// they are.
    fn other_importances(&self, p: Vec3, n: Vec3, out: &mut [f32]) {
        Other::importances(&self.other, p, n, out);
    }

    /// The importances of the slots after the smooth ones (points, spots, distant lights)
    /// into `out`, as long as they are.
    pub fn local_importances(&self, p: Vec3, n: Vec3, out: &mut [f32]) {
        Other::importances(&self.other[self.curved_count..], p, n, out);
    }

    /// Slots after the smooth ones.
    pub fn local_count(&self) -> usize {
        self.other.len() - self.curved_count
    }

    /// The slot of light `light`.
    pub fn slot_of_light(&self, light: u32) -> Option<usize> {
        self.slot_of_light.get(light as usize).map(|&k| k as usize)
    }

    /// The light of slot `k`.
    pub fn light_of_slot(&self, k: usize) -> u32 {
        self.light_of_slot[k]
    }

    /// The probability that [`ExhaustiveSampler::sample`] chooses light `light` for this receiver
    /// (the same arithmetic, so the two agree exactly).
    pub fn pmf(&self, p: Vec3, n: Vec3, light: u32) -> f32 {
        let Some(&slot) = self.slot_of_light.get(light as usize) else { return 0.0 };
        self.with_importances(p, n, |weights, total| {
            if total <= 0.0 || !total.is_finite() {
                0.0
            } else {
                weights[slot as usize] / total
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::AreaLight;

    /// A one-sided s × s square at height h above the origin, facing down, of radiance L.
    fn square(s: f32, h: f32, radiance: f32) -> Light {
        square_at(s, h, radiance, Vec3::ZERO)
    }

    /// [`square`] moved by `offset`.
    fn square_at(s: f32, h: f32, radiance: f32, offset: Vec3) -> Light {
        let (a, b, c, d) = (
            offset + Vec3::new(-s / 2.0, h, -s / 2.0),
            offset + Vec3::new(s / 2.0, h, -s / 2.0),
            offset + Vec3::new(s / 2.0, h, s / 2.0),
            offset + Vec3::new(-s / 2.0, h, s / 2.0),
        );
        Light::Area(AreaLight::triangles(vec![[a, c, b], [a, d, c]], vec![-Vec3::Y; 2], Vec3::splat(radiance), false))
    }

    fn importance(light: &Light, p: Vec3, n: Vec3) -> f32 {
        let s = ExhaustiveSampler::new(std::slice::from_ref(light));
        let mut out = [0.0];
        s.importances(p, n, &mut out);
        out[0]
    }

    /// π L F under the centre of the square, F the form factor of its four corner rectangles.
    fn exact(s: f32, h: f32, radiance: f32) -> f32 {
        let x = s as f64 / 2.0 / h as f64;
        let sx = (1.0 + x * x).sqrt();
        (std::f64::consts::PI * radiance as f64 * 4.0 * (2.0 * x / sx * (x / sx).atan()) / (2.0 * std::f64::consts::PI))
            as f32
    }

    #[test]
    fn planar_slots_follow_space_and_keep_each_lights_probability() {
        // 64 small squares on an 8 × 8 grid, listed in a scrambled order.
        let at = |i: u32| {
            let k = (i * 37 + 11) % 64;
            let offset = Vec3::new((k % 8) as f32, 0.0, (k / 8) as f32);
            (square_at(0.3, 2.0, 1.0 + (k % 5) as f32, offset), offset)
        };
        let (lights, centres): (Vec<Light>, Vec<Vec3>) = (0..64).map(at).unzip();
        let s = ExhaustiveSampler::new(&lights);
        assert_eq!(s.planar_count(), 64);
        let mut seen: Vec<u32> = (0..64).map(|k| s.light_of_slot(k)).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..64).collect::<Vec<u32>>());
        // Consecutive slots hold neighbours: the walk through them is far shorter than through
        // the lights in their listed order.
        let walk = |order: &[usize]| order.windows(2).map(|w| (centres[w[0]] - centres[w[1]]).length()).sum::<f32>();
        let by_slot: Vec<usize> = (0..64).map(|k| s.light_of_slot(k) as usize).collect();
        let listed: Vec<usize> = (0..64).collect();
        assert!(walk(&by_slot) < 0.4 * walk(&listed), "{} against {}", walk(&by_slot), walk(&listed));
        // Each light keeps its own importance's share, whatever its slot.
        let (p, n) = (Vec3::new(3.2, 0.0, 4.1), Vec3::Y);
        let total: f32 = lights.iter().map(|l| importance(l, p, n)).sum();
        let mut sum = 0.0;
        for (i, light) in lights.iter().enumerate() {
            let pmf = s.pmf(p, n, i as u32);
            assert!((pmf - importance(light, p, n) / total).abs() <= 1e-5 * pmf.max(1e-3), "light {i}: {pmf}");
            sum += pmf;
        }
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
    }

    #[test]
    fn point_lights_follow_space_too_after_the_planar_ones() {
        // 64 points on an 8 × 8 grid in a scrambled order, and one square listed last.
        let grid = |i: u32| {
            let k = (i * 37 + 11) % 64;
            Vec3::new((k % 8) as f32, 2.0, (k / 8) as f32)
        };
        let mut lights: Vec<Light> =
            (0..64).map(|i| Light::Point { position: grid(i), intensity: Vec3::ONE }).collect();
        lights.push(square(0.3, 2.0, 1.0));
        let s = ExhaustiveSampler::new(&lights);
        assert_eq!(s.light_of_slot(0), 64, "the planar light's slot comes first");
        let walk = |order: &[u32]| order.windows(2).map(|w| (grid(w[0]) - grid(w[1])).length()).sum::<f32>();
        let by_slot: Vec<u32> = (1..65).map(|k| s.light_of_slot(k)).collect();
        let listed: Vec<u32> = (0..64).collect();
        assert!(walk(&by_slot) < 0.4 * walk(&listed), "{} against {}", walk(&by_slot), walk(&listed));
    }

    #[test]
    fn a_square_is_planar_and_its_importance_follows_its_irradiance() {
        let light = square(1.0, 1.0, 2.0);
        assert_eq!(ExhaustiveSampler::new(std::slice::from_ref(&light)).planar_count(), 1);
        // On the axis, from far (a point) to close (half the hemisphere and more).
        for h in [0.1f32, 0.25, 0.5, 1.0, 4.0] {
            let (got, want) = (importance(&square(1.0, h, 2.0), Vec3::ZERO, Vec3::Y), exact(1.0, h, 2.0));
            assert!((got / want - 1.0).abs() < 0.06, "h {h}: {got} vs {want}");
        }
        // Behind a one-sided light: nothing; half below the receiver's horizon: something, less.
        assert_eq!(importance(&light, Vec3::new(0.0, 2.0, 0.0), -Vec3::Y), 0.0);
        let tilted = importance(&light, Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0));
        let facing = importance(&light, Vec3::ZERO, Vec3::Y);
        assert!(tilted > 0.0 && tilted < facing, "{tilted} vs {facing}");
        // Every corner below the horizon: nothing.
        assert_eq!(importance(&light, Vec3::ZERO, -Vec3::Y), 0.0);
        // A receiver that faces every light (n = 0) gets the point-source form.
        let far = importance(&light, Vec3::new(0.0, -9.0, 0.0), Vec3::ZERO);
        assert!((far / (2.0 / 100.0) - 1.0).abs() < 0.01, "{far}");
    }

    /// `sample_each`'s binary search over running sums makes exactly the choices, probabilities
    /// and rescaled numbers of `sample`'s scan, zero-importance lights included.
    #[test]
    fn sample_each_matches_one_choice_at_a_time() {
        let lights: Vec<Light> = (0..11)
            .map(|i| square(0.5 + 0.1 * i as f32, if i % 4 == 1 { -1.0 } else { 1.0 + i as f32 }, 1.0))
            .collect();
        let s = ExhaustiveSampler::new(&lights);
        let (p, n) = (Vec3::new(0.3, 0.0, -0.2), Vec3::Y);
        let u: Vec<f32> = (0..4000).map(|k| k as f32 / 4000.0).chain([super::ONE_MINUS_EPSILON, 0.0]).collect();
        for chunk in u.chunks(4) {
            let mut each = [None; 4];
            s.sample_each(p, n, chunk, &mut each[..chunk.len()]);
            for (&u, got) in chunk.iter().zip(&each) {
                assert_eq!(*got, s.sample(p, n, u), "u {u}");
            }
        }
    }
}
