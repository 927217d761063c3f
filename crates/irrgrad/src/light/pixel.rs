//! One importance pass a receiver (docs/light-sampling.md, "One importance pass a pixel", "Kept
//! node weights"): the exhaustive sampler's light choice at a camera hit, with the smooth
//! lights' importances (planar and curved emitters,
//! [`super::exhaustive::ExhaustiveSampler::smooth_count`])
//! evaluated at a hit and kept for the later hits of the same pixel on the same surface nearby,
//! instead of one pass over every light at every hit. A pixel keeps up to `KEPT_RECEIVERS`
//! such receivers (an edge pixel's samples meet several surfaces). Points, spots and distant
//! lights (few, and a spot's cone can end anywhere) keep their own importance at every hit.
//!
//! The kept importances are those of another point, so a smooth light the receiver sees
//! little of, or nothing (behind its horizon or the light's emitting plane), may send more to a
//! later hit. So the receiver's importances are evaluated over the hits it serves
//! ([`super::reach`]): a light that a served hit may see above its horizon keeps a share of
//! what it could send there (without it, one choice on an emissive-mesh scene weighed 1,740
//! times what the hit's own importances would have given it). The lights the receiver's
//! importances still give nothing (the emitting plane passes within the reach) share
//! `RESERVE` of the smooth lights' probability: every light that can send light has a
//! positive probability, so each estimate stays unbiased. A hit that no kept receiver serves,
//! in a pixel that keeps all it may, takes its own exact pass. The kept state is the pixel's
//! alone and its samples run in order on one thread, so images stay the same for any thread
//! count.
//!
//! Under the light BVH a kept receiver holds the tree's node weights instead
//! (`LightBvh::kept_weights`: the children's importances at the receiver, the same reserve
//! for the used lanes that have none), each evaluated when a walk first reaches its node: a
//! pixel's walks then share the nodes they pass through (on 2,000 quads, two lights a hit,
//! about 24 node evaluations served a receiver's 17 walks, against two or three a walk). The weights
//! are a function of the receiver and the node alone, so a walk and the pmf that retraces it
//! read the same numbers whenever each was evaluated. A tree with lights outside it (distant
//! lights, chosen against the tree by the receiver's own root importances) is walked at every
//! hit as before.
use super::bvh::{choose_by_weight, LightBvh, NodeWeightSource, NodeWeights, ONE_MINUS_EPSILON};
use super::reach::Reach;
use super::{LightChoice, LightId, LightSamplerKind, LightSet};
use glam::Vec3;

/// Share of the smooth lights' probability kept for those a receiver's importances give
/// nothing.
const RESERVE: f32 = 0.01;

/// A hit reuses the pixel's importances when its shading normal is within this cosine of the
/// first hit's ...
const SAME_NORMAL_COS: f32 = 0.99;

/// ... it lies on the same surface, and within this many pixel footprints of it.
const SAME_PLACE_FOOTPRINTS: f32 = 2.0;

/// Points, spots and distant lights whose importances a hit keeps on the stack (more: the
/// exact pass).
const LOCAL_STACK: usize = 16;

/// A camera hit as the kept importances test it: where the pixel's importances were evaluated,
/// or a later hit that may use them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Receiver {
    pub position: Vec3,
    /// The shading normal.
    pub normal: Vec3,
    pub surface_id: u64,
    /// One pixel's footprint at the hit's distance (world units): how far the kept
    /// importances reach around it.
    pub footprint: f32,
}

impl Receiver {
    /// The hits this receiver's importances serve: within its footprints, normals within
    /// [`SAME_NORMAL_COS`]. Its importances are bounds over them ([`super::reach`]).
    fn reach(&self) -> Reach {
        Reach::new(SAME_PLACE_FOOTPRINTS * self.footprint, SAME_NORMAL_COS)
    }

    /// Whether `hit` may use this receiver's importances: on its surface and within its
    /// [`Receiver::reach`].
    fn reaches(&self, hit: &Receiver) -> bool {
        let reach = SAME_PLACE_FOOTPRINTS * self.footprint;
        self.surface_id == hit.surface_id
            && self.normal.dot(hit.normal) >= SAME_NORMAL_COS
            && (self.position - hit.position).length_squared() <= reach * reach
    }
}

/// Receivers a pixel keeps importances for: an edge pixel's samples meet two or three
/// surfaces, a curved or grazing surface several normals and places.
const KEPT_RECEIVERS: usize = 4;

/// The smooth lights' importances kept at one receiver (the exhaustive sampler), or the light
/// BVH's node weights evaluated there so far (`tree`).
#[derive(Clone, Debug)]
struct Kept {
    receiver: Receiver,
    /// The hits its importances serve ([`Receiver::reach`], once a receiver).
    reach: Reach,
    /// The smooth lights' kept weights (importance, or the reserve's share where it is 0) and
    /// their running sums.
    smooth: Vec<f32>,
    cumulative: Vec<f32>,
    largest: f32,
    tree: TreeMemo,
}

/// Whose choices a pixel keeps: the exhaustive sampler's importances of every smooth light, or
/// the light BVH's node weights, each evaluated once a receiver (the nodes a walk reaches, when
/// it first reaches them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum KeptSampler {
    Exhaustive,
    Bvh,
}

/// No weights kept for a node yet.
const NOT_KEPT: u32 = u32::MAX;

/// The light BVH's node weights at one kept receiver ([`LightBvh::kept_weights`]), evaluated
/// when a walk first reaches a node and kept for the pixel's later walks: a function of the
/// receiver and the node alone, so a walk and the pmf that retraces it read the same weights
/// whenever each was evaluated.
#[derive(Clone, Debug, Default)]
struct TreeMemo {
    /// Index into `weights` of each node of the tree, or [`NOT_KEPT`].
    slot_of_node: Vec<u32>,
    /// The nodes evaluated, and their weights.
    nodes: Vec<u32>,
    weights: Vec<NodeWeights>,
}

impl TreeMemo {
    /// Forgets every node's weights (for a tree of `node_count` nodes).
    fn reset(&mut self, node_count: usize) {
        if self.slot_of_node.len() == node_count {
            for &node in &self.nodes {
                self.slot_of_node[node as usize] = NOT_KEPT;
            }
        } else {
            self.slot_of_node = vec![NOT_KEPT; node_count];
        }
        self.nodes.clear();
        self.weights.clear();
    }
}

/// A kept receiver's node weights as a walk reads them: evaluated and kept on first use.
struct Keeping<'a> {
    memo: &'a mut TreeMemo,
    at: &'a Receiver,
    reach: &'a Reach,
}

impl NodeWeightSource for Keeping<'_> {
    #[inline]
    fn node(&mut self, bvh: &LightBvh, node: u32) -> &NodeWeights {
        let memo = &mut *self.memo;
        let mut slot = memo.slot_of_node[node as usize];
        if slot == NOT_KEPT {
            slot = memo.weights.len() as u32;
            memo.weights.push(bvh.kept_weights(node, self.at.position, self.at.normal, self.reach, RESERVE));
            memo.slot_of_node[node as usize] = slot;
            memo.nodes.push(node);
        }
        &memo.weights[slot as usize]
    }
}

/// A kept receiver's node weights as a pmf reads them: the kept ones, else evaluated (the
/// same weights) and not kept.
struct Peeking<'a> {
    memo: &'a TreeMemo,
    at: &'a Receiver,
    reach: &'a Reach,
    scratch: Option<NodeWeights>,
}

impl NodeWeightSource for Peeking<'_> {
    fn node(&mut self, bvh: &LightBvh, node: u32) -> &NodeWeights {
        match self.memo.slot_of_node.get(node as usize) {
            Some(&slot) if slot != NOT_KEPT => &self.memo.weights[slot as usize],
            _ => self.scratch.insert(bvh.kept_weights(node, self.at.position, self.at.normal, self.reach, RESERVE)),
        }
    }
}

/// The importances kept for the camera samples of one pixel (module doc). Inactive (every hit
/// takes its own pass) outside [`PixelLights::begin_pixel`] … [`PixelLights::end_pixel`].
#[derive(Clone, Debug, Default)]
pub struct PixelLights {
    active: bool,
    /// Up to `KEPT_RECEIVERS` receivers; the first `used` belong to the current pixel (the
    /// rest keep their buffers for the next pixels).
    kept: Vec<Kept>,
    used: usize,
    /// Hits that chose from kept importances, and hits that evaluated their own (kept or not).
    pub reused: u64,
    pub evaluated: u64,
}

impl PixelLights {
    /// The camera samples of a new pixel follow (on this thread, in order).
    pub fn begin_pixel(&mut self) {
        self.active = true;
        self.used = 0;
    }

    /// The pixel's samples are done: later hits take their own pass.
    pub fn end_pixel(&mut self) {
        self.active = false;
        self.used = 0;
    }

    /// [`LightSet::sample_rest_each`] for a camera hit `receiver`: from the first of the pixel's
    /// kept receivers that the tests of the module doc let it use; else, while the pixel keeps
    /// fewer than `KEPT_RECEIVERS`, from its own importances, kept as a new receiver; else
    /// the exact pass. Returns the largest light's share of the choice.
    pub fn sample_rest_each(
        &mut self,
        lights: &LightSet,
        receiver: Receiver,
        u: &[f32],
        out: &mut [Option<LightChoice>],
    ) -> f32 {
        let Receiver { position, normal, .. } = receiver;
        let Some(sampler) = Self::keeping(self.active, lights) else {
            return lights.sample_rest_each(position, normal, u, out);
        };
        let slot = match self.reaching(&receiver) {
            Some(slot) => {
                self.reused += 1;
                slot
            }
            None if self.used < KEPT_RECEIVERS => {
                self.evaluated += 1;
                self.keep(lights, receiver, sampler)
            }
            None => {
                self.evaluated += 1;
                return lights.sample_rest_each(position, normal, u, out);
            }
        };
        if sampler == KeptSampler::Bvh {
            // The BVH does not know the spread (its share is reported as 0).
            let (bvh, kept) = (lights.bvh(), &mut self.kept[slot]);
            let mut source = Keeping { memo: &mut kept.tree, at: &kept.receiver, reach: &kept.reach };
            for (o, &u) in out.iter_mut().zip(u) {
                *o = bvh.sample_by(u, &mut source);
            }
            return 0.0;
        }
        let kept = &self.kept[slot];
        kept.with_local(lights, position, normal, |local, total| {
            if total <= 0.0 || !total.is_finite() {
                out.iter_mut().for_each(|o| *o = None);
                return 0.0;
            }
            for (o, &u) in out.iter_mut().zip(u) {
                *o = kept.choose(lights, local, u * total, total);
            }
            kept.largest.max(local.iter().fold(0.0f32, |m, &w| m.max(w))) / total
        })
    }

    /// The first of the pixel's kept receivers that `hit` may use.
    fn reaching(&self, hit: &Receiver) -> Option<usize> {
        self.kept[..self.used].iter().position(|k| k.receiver.reaches(hit))
    }

    /// Whose choices the pixel keeps, if any can be: the exhaustive sampler's (with smooth
    /// lights, and few local ones), or the light BVH's (a tree without lights outside it).
    fn keeping(active: bool, lights: &LightSet) -> Option<KeptSampler> {
        if !active {
            return None;
        }
        match lights.effective_kind() {
            LightSamplerKind::Exhaustive => {
                let exhaustive = lights.exhaustive();
                (exhaustive.smooth_count() > 0 && exhaustive.local_count() <= LOCAL_STACK)
                    .then_some(KeptSampler::Exhaustive)
            }
            LightSamplerKind::Bvh | LightSamplerKind::Auto => lights.bvh().keeps().then_some(KeptSampler::Bvh),
            LightSamplerKind::Power | LightSamplerKind::All => None,
        }
    }

    /// The probability with which [`PixelLights::sample_rest_each`] at this hit gives `id`
    /// (a triangle: with its share of its light), as [`LightSet::pmf`] does for the exact pass:
    /// the MIS weight of a BSDF-sampled ray that meets the light. It reads the kept receiver
    /// the choice at this hit read (the first that reaches it: receivers kept after the
    /// choice come later).
    pub fn pmf(&self, lights: &LightSet, receiver: Receiver, id: LightId) -> f32 {
        let Receiver { position, normal, .. } = receiver;
        let sampler = Self::keeping(self.active, lights);
        let slot = sampler.and_then(|_| self.reaching(&receiver));
        let Some(kept) = slot.map(|k| &self.kept[k]) else { return lights.pmf(position, normal, id) };
        if sampler == Some(KeptSampler::Bvh) {
            let Some(light) = lights.lights.get(id.light as usize) else { return 0.0 };
            let bvh = lights.bvh();
            let mut source = Peeking { memo: &kept.tree, at: &kept.receiver, reach: &kept.reach, scratch: None };
            return bvh.pmf_by(id, light, &mut source);
        }
        let Some(slot) = lights.exhaustive().slot_of_light(id.light) else { return 0.0 };
        kept.with_local(lights, position, normal, |local, total| {
            let weight = if slot < kept.smooth.len() { kept.smooth[slot] } else { local[slot - kept.smooth.len()] };
            if total <= 0.0 || !total.is_finite() {
                return 0.0;
            }
            weight / total * lights.part_share(id)
        })
    }

    /// Evaluates and keeps the smooth importances of `receiver`, with the reserve, as the
    /// pixel's next kept receiver (for the BVH: no node's weights yet); returns its slot.
    fn keep(&mut self, lights: &LightSet, receiver: Receiver, sampler: KeptSampler) -> usize {
        if self.used == self.kept.len() {
            let tree = TreeMemo::default();
            let (smooth, cumulative, reach) = (Vec::new(), Vec::new(), receiver.reach());
            self.kept.push(Kept { receiver, reach, smooth, cumulative, largest: 0.0, tree });
        }
        let kept = &mut self.kept[self.used];
        kept.receiver = receiver;
        kept.reach = receiver.reach();
        if sampler == KeptSampler::Bvh {
            kept.tree.reset(lights.bvh().node_count());
            self.used += 1;
            return self.used - 1;
        }
        lights.exhaustive().smooth_importances_into(receiver.position, receiver.normal, &kept.reach, &mut kept.smooth);
        let sum: f32 = kept.smooth.iter().sum();
        let zeros = kept.smooth.iter().filter(|&&w| w <= 0.0).count();
        // The zeros share RESERVE of the smooth mass (all of it, evenly, where every one is 0).
        let reserve = if sum > 0.0 && sum.is_finite() {
            RESERVE / (1.0 - RESERVE) * sum / zeros.max(1) as f32
        } else {
            kept.smooth.iter_mut().for_each(|w| *w = 0.0);
            1.0
        };
        // Sized first, then written in one pass (no growth check a light).
        kept.cumulative.resize(kept.smooth.len(), 0.0);
        let (mut running, mut largest) = (0.0, 0.0f32);
        for (w, c) in kept.smooth.iter_mut().zip(kept.cumulative.iter_mut()) {
            if *w <= 0.0 {
                *w = reserve;
            }
            running += *w;
            *c = running;
            // One SIMD max (f32::max's NaN rule would chain a blend a light).
            largest = if *w > largest { *w } else { largest };
        }
        kept.largest = largest;
        self.used += 1;
        self.used - 1
    }
}

impl Kept {
    /// Calls `f` with the local lights' importances (points, spots, distant lights) at this
    /// hit and the total of the kept smooth weights and theirs.
    fn with_local<R>(&self, lights: &LightSet, position: Vec3, normal: Vec3, f: impl FnOnce(&[f32], f32) -> R) -> R {
        let exhaustive = lights.exhaustive();
        let mut local = [0.0f32; LOCAL_STACK];
        let local = &mut local[..exhaustive.local_count()];
        exhaustive.local_importances(position, normal, local);
        let total = self.cumulative.last().copied().unwrap_or(0.0) + local.iter().sum::<f32>();
        f(local, total)
    }

    /// The light whose interval holds `target` (smooth lights first, by the kept running
    /// sums, then the local ones), with its probability and the number rescaled to its interval.
    fn choose(&self, lights: &LightSet, local: &[f32], target: f32, total: f32) -> Option<LightChoice> {
        let smooth_total = self.cumulative.last().copied().unwrap_or(0.0);
        let local_total = total - smooth_total;
        let (slot, w, rest) = if target < smooth_total || local.iter().all(|&w| w <= 0.0) {
            let k = self.cumulative.partition_point(|&c| c <= target).min(self.smooth.len() - 1);
            let lo = if k == 0 { 0.0 } else { self.cumulative[k - 1] };
            (k, self.smooth[k], ((target - lo) / self.smooth[k]).clamp(0.0, ONE_MINUS_EPSILON))
        } else {
            let u = ((target - smooth_total) / local_total).clamp(0.0, ONE_MINUS_EPSILON);
            let (j, rest) = choose_by_weight(local.iter().copied(), local_total, u)?;
            (self.smooth.len() + j, local[j], rest)
        };
        let id = LightId { light: lights.exhaustive().light_of_slot(slot), triangle: None };
        Some(LightChoice { id, probability: w / total, rest: Some(rest) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::reach::served_hit;
    use crate::light::test_number as h;
    use crate::light::{AreaLight, Light};

    /// Twelve one-sided squares facing down over the origin, every third one facing up (so the
    /// receiver on the floor gets nothing from it), then a bent emitter (two triangles at an
    /// angle: curved, kept with the squares) and a point light (evaluated at every hit).
    fn lights() -> LightSet {
        let square = |i: usize| {
            let (x, h, s) = (-2.0 + 0.4 * i as f32, 1.0 + 0.1 * i as f32, 0.3);
            let (a, b, c, d) =
                (Vec3::new(x, h, -s), Vec3::new(x + s, h, -s), Vec3::new(x + s, h, s), Vec3::new(x, h, s));
            let n = if i % 3 == 0 { Vec3::Y } else { -Vec3::Y };
            let tris = if i % 3 == 0 { vec![[a, b, c], [a, c, d]] } else { vec![[a, c, b], [a, d, c]] };
            Light::Area(AreaLight::triangles(tris, vec![n; 2], Vec3::splat(1.0 + i as f32), false))
        };
        let mut lights: Vec<Light> = (0..12).map(square).collect();
        let (a, b, c) = (Vec3::new(-0.3, 1.2, 1.0), Vec3::new(0.3, 1.2, 1.0), Vec3::new(0.3, 1.4, 1.4));
        let (e, f) = (Vec3::new(0.3, 1.2, 0.6), Vec3::new(-0.3, 1.2, 0.6));
        let normal = |t: [Vec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]).normalize();
        let (t0, t1) = ([a, c, b], [a, e, f]);
        lights.push(Light::Area(AreaLight::triangles(
            vec![t0, t1],
            vec![normal(t0), normal(t1)],
            Vec3::splat(3.0),
            true,
        )));
        lights.push(Light::Point { position: Vec3::new(0.5, 2.0, 0.0), intensity: Vec3::splat(2.0) });
        let set = LightSet::new(lights, 10.0).with_kind(LightSamplerKind::Exhaustive);
        assert_eq!((set.exhaustive().smooth_count(), set.exhaustive().local_count()), (13, 1));
        set
    }

    /// Lights about a receiver's horizon (the origin, normal +y): 300 small quads of random
    /// orientation within 1.5 of it, from 0.2 below its plane to 0.3 above, one in three
    /// two-sided, and 20 bent emitters (two triangles at an angle: curved). No emitter's plane
    /// (a quad's, a bent emitter's triangle's) passes within `plane_gap` of the receiver
    /// (`super::super::reach`: a served hit's height over a light's plane is left as the
    /// receiver's).
    fn horizon_lights(plane_gap: f32) -> Vec<Light> {
        let v = |i: u64, k: u64| Vec3::new(h(i, k) - 0.5, h(i, k + 1) - 0.5, h(i, k + 2) - 0.5);
        let normal = |t: &[Vec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]).normalize_or(Vec3::Y);
        let candidate = |i: u64, bent: bool| {
            let c = Vec3::new(3.0 * (h(i, 0) - 0.5), 0.5 * h(i, 1) - 0.2, 3.0 * (h(i, 2) - 0.5));
            let n = v(i, 3).normalize_or(Vec3::Y);
            let x = n.any_orthonormal_vector() * 0.04;
            let y = n.cross(x);
            let (a, b, cc, d) = (c - x - y, c + x - y, c + x + y, c - x + y);
            if bent {
                vec![[a, b, cc], [a, c + 0.05 * v(i, 7), b]]
            } else {
                vec![[a, b, cc], [a, cc, d]]
            }
        };
        // The receiver sits at the origin: a plane's distance from it is |n·corner|.
        let clear = |t: &Vec<[Vec3; 3]>| t.iter().all(|t| normal(t).dot(t[0]).abs() > plane_gap);
        let mut lights = Vec::new();
        for i in 0.. {
            let bent = lights.len() >= 300;
            if lights.len() == 320 {
                break;
            }
            let corners = candidate(i, bent);
            if !clear(&corners) {
                continue;
            }
            let normals = corners.iter().map(normal).collect();
            let mut area = AreaLight::triangles(corners, normals, Vec3::splat(1.0 + h(i, 6)), false);
            area.two_sided = !bent && i % 3 == 0;
            lights.push(Light::Area(area));
        }
        lights
    }

    /// Where a hit that a kept receiver serves sees a light at all, the receiver's kept
    /// importances see it too (they bound the reach, `super::super::reach`): for the exhaustive
    /// sampler's smooth lights and for every node of the light BVH, over hits on convex, flat
    /// and concave surfaces through the receiver, out to the reach's edge. Without the reach,
    /// hundreds of those lights get nothing at the receiver.
    #[test]
    fn kept_importances_see_every_light_a_served_hit_sees() {
        let receiver = Receiver { position: Vec3::ZERO, normal: Vec3::Y, surface_id: 1, footprint: 0.05 };
        let reach = receiver.reach();
        let set = LightSet::new(horizon_lights(reach.distance), 10.0);
        let (exhaustive, bvh) = (set.exhaustive(), set.bvh());
        assert_eq!(exhaustive.smooth_count(), 320);
        let (mut kept, mut own, mut bare) = (Vec::new(), Vec::new(), Vec::new());
        exhaustive.smooth_importances_into(receiver.position, receiver.normal, &reach, &mut kept);
        exhaustive.smooth_importances_into(receiver.position, receiver.normal, &Reach::NONE, &mut bare);
        let (mut seen_only_by_reach, mut nodes_seen_only_by_reach) = (0, 0);
        for i in 0..400u64 {
            let towards = Vec3::new(h(i, 10) - 0.5, 0.0, h(i, 11) - 0.5).normalize_or(Vec3::X);
            let (bend, along) = if i % 2 == 0 { (0.999, 0.999) } else { (2.0 * h(i, 12) - 1.0, h(i, 13)) };
            let (position, normal) = served_hit(&reach, receiver.position, receiver.normal, towards, bend, along);
            let hit = Receiver { position, normal, ..receiver };
            assert!(receiver.reaches(&hit), "hit {i}");
            exhaustive.smooth_importances_into(position, normal, &Reach::NONE, &mut own);
            for (k, (&o, (&w, &b))) in own.iter().zip(kept.iter().zip(&bare)).enumerate() {
                assert!(o <= 0.0 || w > 0.0, "hit {i}, light {k}: {o} there, kept {w}");
                seen_only_by_reach += usize::from(o > 0.0 && b <= 0.0);
            }
            for node in 0..bvh.node_count() as u32 {
                let at_hit = bvh.node_importances(node, position, normal, &Reach::NONE);
                let at_receiver = bvh.node_importances(node, receiver.position, receiver.normal, &reach);
                let bare = bvh.node_importances(node, receiver.position, receiver.normal, &Reach::NONE);
                for (lane, (&o, (&w, &b))) in at_hit.iter().zip(at_receiver.iter().zip(&bare)).enumerate() {
                    assert!(o <= 0.0 || w > 0.0, "hit {i}, node {node} lane {lane}: {o} there, kept {w}");
                    nodes_seen_only_by_reach += usize::from(o > 0.0 && b <= 0.0);
                }
            }
        }
        assert!(
            seen_only_by_reach > 200 && nodes_seen_only_by_reach > 200,
            "{seen_only_by_reach} {nodes_seen_only_by_reach}"
        );
    }

    #[test]
    fn kept_choices_give_every_light_a_probability_that_sums_to_one() {
        let set = lights();
        let mut pixel = PixelLights::default();
        pixel.begin_pixel();
        let receiver = Receiver { position: Vec3::new(0.1, 0.0, 0.0), normal: Vec3::Y, surface_id: 7, footprint: 0.01 };
        let mut out = [None; 1];
        // Probability of each light over many stratified numbers, against the one reported.
        let n = 200_000;
        let mut counts = [0u32; 14];
        let mut reported = [0.0f32; 14];
        for i in 0..n {
            pixel.sample_rest_each(&set, receiver, &[(i as f32 + 0.5) / n as f32], &mut out);
            let LightChoice { id, probability: p, rest } = out[0].expect("a light");
            assert!(p > 0.0 && (0.0..1.0).contains(&rest.unwrap()));
            counts[id.light as usize] += 1;
            reported[id.light as usize] = p;
        }
        let sum: f32 = reported.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
        for (light, (&c, &p)) in counts.iter().zip(&reported).enumerate() {
            assert!((c as f32 / n as f32 - p).abs() < 1e-4, "light {light}: {c} of {n} vs {p}");
            // The squares facing away from the receiver share the reserve of the smooth lights'
            // probability (all but the point light's).
            if light < 12 && light % 3 == 0 {
                let share = RESERVE * (1.0 - reported[13]) / 4.0;
                assert!((p - share).abs() < 1e-6, "light {light}: {p} vs {share}");
            }
        }
        // The first hit kept its importances. Hits on other surfaces keep theirs (the reserve
        // again gives light 0, facing away, a share) up to KEPT_RECEIVERS; then a hit takes the
        // exact pass, which gives the lights facing away nothing.
        assert_eq!((pixel.evaluated, pixel.reused), (1, n - 1));
        for surface in 8..8 + KEPT_RECEIVERS as u64 {
            pixel.sample_rest_each(&set, Receiver { surface_id: surface, ..receiver }, &[0.0], &mut out);
            let kept = surface < 7 + KEPT_RECEIVERS as u64;
            assert_eq!(out[0].unwrap().id.light % 3 == 0, kept, "surface {surface}");
        }
        assert_eq!((pixel.evaluated, pixel.reused), (1 + KEPT_RECEIVERS as u64, n - 1));
        // Each kept receiver serves its own surface.
        pixel.sample_rest_each(&set, Receiver { surface_id: 9, ..receiver }, &[0.0], &mut out);
        assert_eq!((pixel.evaluated, pixel.reused), (1 + KEPT_RECEIVERS as u64, n));
        // Outside a pixel nothing is kept (nor counted).
        pixel.end_pixel();
        pixel.sample_rest_each(&set, receiver, &[0.5], &mut out);
        assert_eq!((pixel.evaluated, pixel.reused), (1 + KEPT_RECEIVERS as u64, n));
    }

    /// Under the light BVH the kept receiver's node weights choose: every unit (a light, or a
    /// triangle of the bent emitter) is chosen as often as the probability the walk and
    /// `pmf` report (the same number, bit for bit, also for the nodes no walk reached yet),
    /// they sum to one, and the squares facing away from the receiver keep a probability
    /// (the reserve), which the BVH's own pass at the hit gives none.
    #[test]
    fn kept_bvh_walks_choose_by_the_probability_their_pmf_reports() {
        let mut set = lights();
        set.set_kind(LightSamplerKind::Bvh);
        let mut pixel = PixelLights::default();
        pixel.begin_pixel();
        let receiver = Receiver { position: Vec3::new(0.1, 0.0, 0.0), normal: Vec3::Y, surface_id: 7, footprint: 0.01 };
        let units: Vec<LightId> = (0..set.lights.len() as u32)
            .flat_map(|light| match set.lights[light as usize].triangle_count() {
                0 => vec![LightId { light, triangle: None }],
                n => (0..n as u32).map(|t| LightId { light, triangle: Some(t) }).collect(),
            })
            .collect();
        let mut out = [None; 1];
        pixel.sample_rest_each(&set, receiver, &[0.5], &mut out);
        // Before the other walks reach their nodes, and after.
        let before: Vec<f32> = units.iter().map(|&id| pixel.pmf(&set, receiver, id)).collect();
        let n = 200_000;
        let mut counts = vec![0u32; units.len()];
        for i in 0..n {
            pixel.sample_rest_each(&set, receiver, &[(i as f32 + 0.5) / n as f32], &mut out);
            let LightChoice { id, probability: p, rest } = out[0].expect("a light");
            assert!(p > 0.0 && (0.0..1.0).contains(&rest.unwrap()));
            assert_eq!(pixel.pmf(&set, receiver, id), p, "{id:?}");
            counts[units.iter().position(|&u| u == id).unwrap()] += 1;
        }
        let after: Vec<f32> = units.iter().map(|&id| pixel.pmf(&set, receiver, id)).collect();
        assert_eq!(before, after);
        let sum: f32 = after.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
        for ((id, &c), &p) in units.iter().zip(&counts).zip(&after) {
            assert!((c as f32 / n as f32 - p).abs() < 1e-4, "{id:?}: {c} of {n} vs {p}");
        }
        for light in (0..12).step_by(3) {
            let id = LightId { light, triangle: None };
            let exact = set.pmf(receiver.position, receiver.normal, id);
            assert!(exact == 0.0 && pixel.pmf(&set, receiver, id) > 0.0, "light {light}");
        }
        // One receiver served every walk.
        assert_eq!((pixel.evaluated, pixel.reused), (1, n as u64));
    }
}
