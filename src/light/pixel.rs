//! One importance pass a pixel (docs/light-sampling.md, "One importance pass a pixel"): the
//! exhaustive sampler's light choice at a camera hit, with the planar lights' importances
//! evaluated once, at the pixel's first camera hit, and kept for every later hit of the same
//! pixel on the same surface nearby, instead of one pass over every light at every hit. The
//! other lights (points, spots, spheres: few, and their importance can vanish anywhere, at a
//! spot's cone) keep their own importance at every hit.
//!
//! The kept importances are those of another point, so a planar light they give nothing
//! (behind the first hit's horizon or its emitting plane) may still reach a later hit. Such
//! lights share [`RESERVE`] of the planar lights' probability: every light that can send light
//! has a positive probability, so each estimate stays unbiased; where the first hit's
//! importances are the later hit's to within the tests below (a light that crosses a horizon
//! within a few pixels there sends little), the variance is that of the exact pass up to the
//! reserve. A hit that fails the tests takes its own exact pass. The kept state is the pixel's
//! alone and its samples run in order on one thread, so images stay the same for any thread
//! count.
use super::bvh::{choose_by_weight, ONE_MINUS_EPSILON};
use super::{LightId, LightSamplerKind, LightSet};
use glam::Vec3;

/// Share of the planar lights' probability kept for those the first hit's importances give
/// nothing.
pub const RESERVE: f32 = 0.01;

/// A hit reuses the pixel's importances when its shading normal is within this cosine of the
/// first hit's ...
pub const SAME_NORMAL_COS: f32 = 0.99;

/// ... it lies on the same surface, and within this many pixel footprints of it.
pub const SAME_PLACE_FOOTPRINTS: f32 = 2.0;

/// Non-planar lights whose importances a hit keeps on the stack (more: the exact pass).
const OTHER_STACK: usize = 16;

/// Where the pixel's importances were evaluated.
#[derive(Clone, Copy, Debug)]
struct Receiver {
    position: Vec3,
    normal: Vec3,
    surface_id: u64,
}

impl Receiver {
    /// Whether `hit` (one pixel `footprint` wide) may use this receiver's importances.
    fn reaches(&self, hit: &Receiver, footprint: f32) -> bool {
        let reach = SAME_PLACE_FOOTPRINTS * footprint;
        self.surface_id == hit.surface_id
            && self.normal.dot(hit.normal) >= SAME_NORMAL_COS
            && (self.position - hit.position).length_squared() <= reach * reach
    }
}

/// The importances kept for the camera samples of one pixel (module doc). Inactive (every hit
/// takes its own pass) outside [`PixelLights::begin_pixel`] … [`PixelLights::end_pixel`].
#[derive(Clone, Debug, Default)]
pub struct PixelLights {
    active: bool,
    receiver: Option<Receiver>,
    /// The planar lights' kept weights (importance, or the reserve's share where it is 0) and
    /// their running sums.
    planar: Vec<f32>,
    cumulative: Vec<f32>,
    largest: f32,
    /// Hits that chose from the kept importances, and hits that took their own pass.
    pub reused: u64,
    pub evaluated: u64,
}

impl PixelLights {
    /// The camera samples of a new pixel follow (on this thread, in order).
    pub fn begin_pixel(&mut self) {
        self.active = true;
        self.receiver = None;
    }

    /// The pixel's samples are done: later hits take their own pass.
    pub fn end_pixel(&mut self) {
        self.active = false;
        self.receiver = None;
    }

    /// [`LightSet::sample_rest_each`] for a camera hit at `position` (shading normal `normal`,
    /// on surface `surface_id`, one pixel `footprint` wide there): from the pixel's kept
    /// importances where the tests of the module doc pass (the first hit of a pixel keeps its
    /// own), else the exact pass. Returns the largest light's share of the choice.
    pub fn sample_rest_each(
        &mut self,
        lights: &LightSet,
        (position, normal, surface_id): (Vec3, Vec3, u64),
        footprint: f32,
        u: &[f32],
        out: &mut [Option<(LightId, f32, Option<f32>)>],
    ) -> f32 {
        if !Self::usable(self.active, lights) {
            return lights.sample_rest_each(position, normal, u, out);
        }
        let receiver = Receiver { position, normal, surface_id };
        match self.receiver {
            None => {
                self.evaluated += 1;
                self.keep(lights, receiver);
            }
            Some(r) if r.reaches(&receiver, footprint) => self.reused += 1,
            Some(_) => {
                self.evaluated += 1;
                return lights.sample_rest_each(position, normal, u, out);
            }
        }
        self.with_others(lights, position, normal, |other, total| {
            if total <= 0.0 || !total.is_finite() {
                out.iter_mut().for_each(|o| *o = None);
                return 0.0;
            }
            for (o, &u) in out.iter_mut().zip(u) {
                *o = self.choose(lights, other, u * total, total);
            }
            self.largest.max(other.iter().fold(0.0f32, |m, &w| m.max(w))) / total
        })
    }

    /// Calls `f` with the other (non-planar) lights' importances at this hit and the total of
    /// the kept planar weights and theirs.
    fn with_others<R>(&self, lights: &LightSet, position: Vec3, normal: Vec3, f: impl FnOnce(&[f32], f32) -> R) -> R {
        let exhaustive = lights.exhaustive();
        let mut other = [0.0f32; OTHER_STACK];
        let other = &mut other[..exhaustive.other_count()];
        exhaustive.other_importances(position, normal, other);
        let total = self.cumulative.last().copied().unwrap_or(0.0) + other.iter().sum::<f32>();
        f(other, total)
    }

    /// Whether the kept importances can serve a hit at all.
    fn usable(active: bool, lights: &LightSet) -> bool {
        let exhaustive = lights.exhaustive();
        active
            && lights.effective_kind() == LightSamplerKind::Exhaustive
            && exhaustive.planar_count() > 0
            && exhaustive.other_count() <= OTHER_STACK
    }

    /// The probability with which [`PixelLights::sample_rest_each`] at this hit gives `id`
    /// (a triangle: with its share of its light), as [`LightSet::pmf`] does for the exact pass:
    /// the MIS weight of a BSDF-sampled ray that meets the light. It reads the pixel's kept
    /// importances where the choice at this hit did.
    pub fn pmf(
        &self,
        lights: &LightSet,
        (position, normal, surface_id): (Vec3, Vec3, u64),
        footprint: f32,
        id: LightId,
    ) -> f32 {
        let receiver = Receiver { position, normal, surface_id };
        if !matches!(self.receiver, Some(r) if Self::usable(self.active, lights) && r.reaches(&receiver, footprint)) {
            return lights.pmf(position, normal, id);
        }
        let Some(slot) = lights.exhaustive().slot_of_light(id.light) else { return 0.0 };
        self.with_others(lights, position, normal, |other, total| {
            let weight = if slot < self.planar.len() { self.planar[slot] } else { other[slot - self.planar.len()] };
            if total <= 0.0 || !total.is_finite() {
                return 0.0;
            }
            weight / total * lights.part_share(id)
        })
    }

    /// Evaluates and keeps the planar importances of `receiver`, with the reserve.
    fn keep(&mut self, lights: &LightSet, receiver: Receiver) {
        lights.exhaustive().planar_importances_into(receiver.position, receiver.normal, &mut self.planar);
        let sum: f32 = self.planar.iter().sum();
        let zeros = self.planar.iter().filter(|&&w| w <= 0.0).count();
        // The zeros share RESERVE of the planar mass (all of it, evenly, where every one is 0).
        let reserve = if sum > 0.0 && sum.is_finite() {
            RESERVE / (1.0 - RESERVE) * sum / zeros.max(1) as f32
        } else {
            self.planar.iter_mut().for_each(|w| *w = 0.0);
            1.0
        };
        self.cumulative.clear();
        let mut running = 0.0;
        for w in &mut self.planar {
            if *w <= 0.0 {
                *w = reserve;
            }
            running += *w;
            self.cumulative.push(running);
        }
        self.largest = self.planar.iter().fold(0.0f32, |m, &w| m.max(w));
        self.receiver = Some(receiver);
    }

    /// The light whose interval holds `target` (planar lights first, by the kept running
    /// sums, then the others), with its probability and the number rescaled to its interval.
    fn choose(&self, lights: &LightSet, other: &[f32], target: f32, total: f32) -> Option<(LightId, f32, Option<f32>)> {
        let planar_total = self.cumulative.last().copied().unwrap_or(0.0);
        let other_total = total - planar_total;
        let (slot, w, rest) = if target < planar_total || other.iter().all(|&w| w <= 0.0) {
            let k = self.cumulative.partition_point(|&c| c <= target).min(self.planar.len() - 1);
            let lo = if k == 0 { 0.0 } else { self.cumulative[k - 1] };
            (k, self.planar[k], ((target - lo) / self.planar[k]).clamp(0.0, ONE_MINUS_EPSILON))
        } else {
            let u = ((target - planar_total) / other_total).clamp(0.0, ONE_MINUS_EPSILON);
            let (j, rest) = choose_by_weight(other.iter().copied(), other_total, u)?;
            (self.planar.len() + j, other[j], rest)
        };
        Some((LightId { light: lights.exhaustive().light_of_slot(slot), triangle: None }, w / total, Some(rest)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::{AreaLight, Light};

    /// Twelve one-sided squares facing down over the origin, every third one facing up (so the
    /// receiver on the floor gets nothing from it).
    fn lights() -> LightSet {
        let square = |i: usize| {
            let (x, h, s) = (-2.0 + 0.4 * i as f32, 1.0 + 0.1 * i as f32, 0.3);
            let (a, b, c, d) =
                (Vec3::new(x, h, -s), Vec3::new(x + s, h, -s), Vec3::new(x + s, h, s), Vec3::new(x, h, s));
            let n = if i % 3 == 0 { Vec3::Y } else { -Vec3::Y };
            let tris = if i % 3 == 0 { vec![[a, b, c], [a, c, d]] } else { vec![[a, c, b], [a, d, c]] };
            Light::Area(AreaLight::triangles(tris, vec![n; 2], Vec3::splat(1.0 + i as f32), false))
        };
        LightSet::new((0..12).map(square).collect(), 10.0).with_kind(LightSamplerKind::Exhaustive)
    }

    #[test]
    fn kept_choices_give_every_light_a_probability_that_sums_to_one() {
        let set = lights();
        let mut pixel = PixelLights::default();
        pixel.begin_pixel();
        let receiver = (Vec3::new(0.1, 0.0, 0.0), Vec3::Y, 7);
        let mut out = [None; 1];
        // Probability of each light over many stratified numbers, against the one reported.
        let n = 200_000;
        let mut counts = [0u32; 12];
        let mut reported = [0.0f32; 12];
        for i in 0..n {
            pixel.sample_rest_each(&set, receiver, 0.01, &[(i as f32 + 0.5) / n as f32], &mut out);
            let (id, p, rest) = out[0].expect("a light");
            assert!(p > 0.0 && (0.0..1.0).contains(&rest.unwrap()));
            counts[id.light as usize] += 1;
            reported[id.light as usize] = p;
        }
        let sum: f32 = reported.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
        for (light, (&c, &p)) in counts.iter().zip(&reported).enumerate() {
            assert!((c as f32 / n as f32 - p).abs() < 1e-4, "light {light}: {c} of {n} vs {p}");
            // The lights facing away from the receiver share the reserve.
            if light % 3 == 0 {
                assert!((p - RESERVE / 4.0).abs() < 1e-6, "light {light}: {p}");
            }
        }
        // The first hit kept its importances; a hit on another surface takes its own pass,
        // which gives the lights facing away nothing.
        assert_eq!((pixel.evaluated, pixel.reused), (1, n - 1));
        pixel.sample_rest_each(&set, (receiver.0, receiver.1, 8), 0.01, &[0.0], &mut out);
        assert_eq!(pixel.evaluated, 2);
        assert_ne!(out[0].unwrap().0.light % 3, 0);
        // Outside a pixel nothing is kept.
        pixel.end_pixel();
        pixel.sample_rest_each(&set, receiver, 0.01, &[0.5], &mut out);
        assert_eq!((pixel.evaluated, pixel.reused), (2, n - 1));
    }
}
