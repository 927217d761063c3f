//! The lights of a scene and how next-event estimation chooses among them: every light (few
//! lights), one by power, one by every light's importance ([`super::exhaustive`]) or one from
//! the light BVH ([`super::bvh`]); the choice's probability for MIS ([`LightSet::pmf`]).
use super::bvh::LightBvh;
use super::exhaustive::ExhaustiveSampler;
use super::Light;
use glam::Vec3;
use irrgrad_math::declare_settings;
use irrgrad_math::settings::{Choice, Kind, Spec};

/// How next-event estimation chooses among the lights of a scene with more than
/// [`SAMPLE_ALL_LIGHTS_UP_TO`] of them (fewer are always all sampled).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightSamplerKind {
    /// [`LightSamplerKind::Exhaustive`] for scenes of fewer than [`BVH_FROM_LIGHTS`] lights
    /// ([`BVH_FROM_LIGHTS_AT_FEW_SAMPLES`] at few camera samples a pixel), the light BVH from there.
    #[default]
    Auto,
    /// One light (an area light's triangle) from the light BVH: importance from power, distance
    /// and orientation bounds (Conty Estevez & Kulla 2018; [`super::bvh`]).
    Bvh,
    /// One light by an importance evaluated for every light ([`super::exhaustive`]).
    Exhaustive,
    /// One light in proportion to its power (the sampler before the light BVH and the exhaustive
    /// sampler; the comparison arm).
    Power,
    /// Every light at every vertex.
    All,
}

impl Choice for LightSamplerKind {
    const NAMES: &'static [&'static str] = &["auto", "bvh", "exhaustive", "power", "all"];
    const VARIANTS: &'static [Self] = &[
        LightSamplerKind::Auto,
        LightSamplerKind::Bvh,
        LightSamplerKind::Exhaustive,
        LightSamplerKind::Power,
        LightSamplerKind::All,
    ];
}

declare_settings! {
    /// How next-event estimation chooses lights.
    pub struct LightSampling {
        /// The many-light sampler (scenes with more than [`SAMPLE_ALL_LIGHTS_UP_TO`] lights).
        kind: LightSamplerKind = Spec {
            name: "light-sampler", scene_keys: &["lightsampler"], kind: Kind::Choice(LightSamplerKind::NAMES),
            default: "auto", value_name: "KIND",
            help: "Choice among more than 8 lights: one by an importance of every light (exhaustive), one from a light bvh, auto (exhaustive below 10000 lights at 8 or more samples a pixel, below 1500 at fewer; else bvh, or for many-triangle curved emitters), one by power, or all",
            binds_cache: false,
        },
    }
}

impl Copy for LightSampling {}

/// Scenes with at most this many lights sample every light at every vertex; larger ones pick
/// one light with the [`LightSamplerKind`] (few lights of very different power, as in Veach's
/// MIS scene, would otherwise leave the weak ones to rare, heavily weighted samples).
pub const SAMPLE_ALL_LIGHTS_UP_TO: usize = 8;

/// [`LightSamplerKind::Auto`] takes the light BVH from this many lights, the exhaustive sampler
/// below. With its planar lights in slots that follow space (`exhaustive::along_space`), the
/// exhaustive sampler's efficiency on the many-light family (16 spp, seeds 1 to 3) is 1.02–1.33×
/// the BVH's on every quad row from 1,063 to 8,334 lights (more below), and 0.59–0.71× from
/// 12,645 to 16,041 (`docs/light-sampling.md`, "Exhaustive: lights in slots that follow
/// space"). Its cost grows with the lights a pixel's receivers evaluate, so at fewer camera
/// samples a pixel than [`MANY_CAMERA_SAMPLES`] `auto` takes the BVH from
/// [`BVH_FROM_LIGHTS_AT_FEW_SAMPLES`].
pub const BVH_FROM_LIGHTS: usize = 10_000;

/// [`LightSamplerKind::Auto`] takes the light BVH from this many lights at fewer camera
/// samples a pixel than [`MANY_CAMERA_SAMPLES`]: each pass over every light is shared by fewer
/// samples. At 4 spp (fastest of five in turns) the exhaustive sampler's efficiency was 1.56×
/// the BVH's on 1,063 quads and 0.70–0.87× on 2,000 to 8,334; at 8 spp 0.96–1.13× on 2,000 to
/// 8,334 (`docs/light-sampling.md`, "Exhaustive: lights in slots that follow space").
pub const BVH_FROM_LIGHTS_AT_FEW_SAMPLES: usize = 1_500;

/// Camera samples a pixel from which `auto` keeps the exhaustive sampler up to
/// [`BVH_FROM_LIGHTS`] lights.
pub const MANY_CAMERA_SAMPLES: u32 = 8;

/// `auto` takes the BVH for scenes whose curved emitters have more triangles than this and
/// more than [`CURVED_POWER_SHARE`] of the power: on the many-light family (seed 1) the BVH was
/// 1.7× the exhaustive sampler's efficiency at 1,110 triangles in 30 meshes and 3.1× at 8,610
/// in 10 (the conference room's 8 folded letters, dim, stay exhaustive).
pub const CURVED_TRIANGLES_UP_TO: usize = 512;

/// See [`CURVED_TRIANGLES_UP_TO`].
pub const CURVED_POWER_SHARE: f32 = 0.5;

/// Names a light or a part of it: light `light` of [`LightSet::lights`], and for an area light
/// sampled by its triangles, the triangle (`None`: the light as a whole).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LightId {
    pub light: u32,
    pub triangle: Option<u32>,
}

/// One draw of a light sampler: the light (or its triangle), the probability it was drawn with
/// (what [`LightSet::pmf`] returns for it), and the uniform number rescaled to its interval
/// where the sampler hands one back (the light BVH's and the exhaustive sampler's: uniform in
/// [0, 1) and independent of the choice, so it can drive the point on the light; `None` for
/// power, whose point keeps its own pair).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightChoice {
    pub id: LightId,
    pub probability: f32,
    pub rest: Option<f32>,
}

/// All sampled lights and the choice among them: power-proportional (a table) or by the light
/// BVH, whichever its `kind` says.
#[derive(Clone, Debug, Default)]
pub struct LightSet {
    pub lights: Vec<Light>,
    cumulative: Vec<f32>,
    bvh: LightBvh,
    exhaustive: ExhaustiveSampler,
    kind: LightSamplerKind,
    /// Camera samples a pixel of the render (what `auto` decides by, with the light count).
    camera_samples: u32,
}

impl LightSet {
    pub fn new(lights: Vec<Light>, scene_radius: f32) -> LightSet {
        let mut total = 0.0;
        let mut cumulative: Vec<f32> = lights
            .iter()
            .map(|l| {
                total += l.power(scene_radius).max(1e-12);
                total
            })
            .collect();
        cumulative.iter_mut().for_each(|c| *c /= total);
        let bvh = LightBvh::new(&lights);
        let exhaustive = ExhaustiveSampler::new(&lights);
        LightSet { lights, cumulative, bvh, exhaustive, kind: LightSamplerKind::default(), camera_samples: 16 }
    }

    /// The camera samples a pixel the render takes (16 until told): `auto` decides by them.
    pub fn set_camera_samples(&mut self, spp: u32) {
        self.camera_samples = spp;
    }

    /// The light count from which `auto` takes the BVH at this render's camera samples.
    pub fn bvh_from_lights(&self) -> usize {
        if self.camera_samples < MANY_CAMERA_SAMPLES {
            BVH_FROM_LIGHTS_AT_FEW_SAMPLES
        } else {
            BVH_FROM_LIGHTS
        }
    }

    /// The same lights chosen by `kind`.
    pub fn with_kind(mut self, kind: LightSamplerKind) -> LightSet {
        self.kind = kind;
        self
    }
    pub fn set_kind(&mut self, kind: LightSamplerKind) {
        self.kind = kind;
    }

    /// The sampler that runs: the chosen kind, or `All` for scenes with few lights.
    pub fn effective_kind(&self) -> LightSamplerKind {
        match self.kind {
            _ if self.lights.len() <= SAMPLE_ALL_LIGHTS_UP_TO => LightSamplerKind::All,
            LightSamplerKind::Auto if self.exhaustive_suits() => LightSamplerKind::Exhaustive,
            LightSamplerKind::Auto => LightSamplerKind::Bvh,
            kind => kind,
        }
    }

    /// Whether `auto` runs the exhaustive sampler: fewer than [`LightSet::bvh_from_lights`], unless
    /// most of the power is in curved emitters of more than [`CURVED_TRIANGLES_UP_TO`]
    /// triangles (which the BVH chooses triangle by triangle, the exhaustive sampler as whole
    /// blobs): `docs/light-sampling.md`, "Light BVH: auto", "Kept node weights".
    fn exhaustive_suits(&self) -> bool {
        let curved = self.exhaustive.curved();
        self.lights.len() < self.bvh_from_lights()
            && !(curved.triangles > CURVED_TRIANGLES_UP_TO && curved.power_share > CURVED_POWER_SHARE)
    }

    /// What `info` and `--stats` print: the sampler that runs and what it samples.
    pub fn describe(&self) -> String {
        match self.effective_kind() {
            LightSamplerKind::All if self.kind != LightSamplerKind::All => {
                format!("all ({} lights, at most {SAMPLE_ALL_LIGHTS_UP_TO})", self.lights.len())
            }
            LightSamplerKind::All => format!("all ({} lights)", self.lights.len()),
            LightSamplerKind::Power => format!("power ({} lights)", self.lights.len()),
            LightSamplerKind::Exhaustive => format!(
                "exhaustive ({} lights{}, {} planar)",
                self.lights.len(),
                if self.kind == LightSamplerKind::Auto {
                    format!(", below {}", self.bvh_from_lights())
                } else {
                    String::new()
                },
                self.exhaustive.planar_count()
            ),
            LightSamplerKind::Bvh | LightSamplerKind::Auto => format!(
                "bvh ({} lights, {} leaves of mean depth {:.1}, {} outside)",
                self.lights.len(),
                self.bvh.leaf_count(),
                self.bvh.mean_leaf_depth(),
                self.bvh.infinite_count()
            ),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.lights.is_empty()
    }

    /// The probability with which [`LightSet::choose`] picks light `index`.
    pub fn probability(&self, index: usize) -> f32 {
        let lo = if index == 0 { 0.0 } else { self.cumulative[index - 1] };
        self.cumulative.get(index).map_or(0.0, |c| c - lo)
    }

    /// Picks a light with probability proportional to its power: (light, probability).
    pub fn choose(&self, u: f32) -> Option<(&Light, f32)> {
        let i = self.cumulative.partition_point(|&c| c <= u).min(self.lights.len().checked_sub(1)?);
        let lo = if i == 0 { 0.0 } else { self.cumulative[i - 1] };
        Some((&self.lights[i], self.cumulative[i] - lo))
    }

    /// Picks one light (or triangle) for a receiver at `p` with normal `n` by the kind that runs
    /// (`All` picks by power): its id and the probability it was picked with, which
    /// [`LightSet::pmf`] returns for the same id. `n = 0` drops the receiver's orientation.
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<(LightId, f32)> {
        self.sample_rest(p, n, u).map(|c| (c.id, c.probability))
    }

    /// [`LightSet::sample`], and `u` rescaled to the interval of the choice where the sampler
    /// hands one back ([`LightChoice::rest`]).
    pub fn sample_rest(&self, p: Vec3, n: Vec3, u: f32) -> Option<LightChoice> {
        match self.effective_kind() {
            LightSamplerKind::Bvh | LightSamplerKind::Auto => self.bvh.sample_rest(p, n, u),
            LightSamplerKind::Exhaustive => self.exhaustive.sample(p, n, u),
            _ => {
                let i = self.cumulative.partition_point(|&c| c <= u).min(self.lights.len().checked_sub(1)?);
                let lo = if i == 0 { 0.0 } else { self.cumulative[i - 1] };
                let id = LightId { light: i as u32, triangle: None };
                Some(LightChoice { id, probability: self.cumulative[i] - lo, rest: None })
            }
        }
    }

    /// The share of its light's probability that part `id.triangle` gets when the light is
    /// chosen as a whole (the triangle's share of the area; 1 for a rectangle, a whole light or
    /// any other light).
    pub fn part_share(&self, id: LightId) -> f32 {
        match (self.lights.get(id.light as usize), id.triangle) {
            (Some(light @ Light::Area(a)), Some(t)) if a.area() > 0.0 && !light.is_rectangle() => {
                a.triangle_area(t as usize) / a.area()
            }
            _ => 1.0,
        }
    }

    /// The exhaustive sampler (built for every scene; it runs where [`LightSet::effective_kind`]
    /// says so).
    pub fn exhaustive(&self) -> &ExhaustiveSampler {
        &self.exhaustive
    }

    /// The light BVH (built for every scene; it runs where [`LightSet::effective_kind`] says so).
    pub fn bvh(&self) -> &LightBvh {
        &self.bvh
    }

    /// Whether [`LightSet::sample_rest_each`] says how spread the choice is (the exhaustive
    /// sampler; the others report 0).
    pub fn knows_spread(&self) -> bool {
        self.effective_kind() == LightSamplerKind::Exhaustive
    }

    /// [`LightSet::sample_rest`] for each of `u` into `out`, and how spread the choice is: the
    /// largest light's share of the exhaustive sampler's importance (one pass for all of `u`),
    /// 0 for the other samplers (whose spread is not known).
    pub fn sample_rest_each(&self, p: Vec3, n: Vec3, u: &[f32], out: &mut [Option<LightChoice>]) -> f32 {
        if self.effective_kind() == LightSamplerKind::Exhaustive {
            let k = u.len().min(out.len()).min(5);
            return self.exhaustive.sample_each(p, n, &u[..k], &mut out[..k]);
        }
        if matches!(self.effective_kind(), LightSamplerKind::Bvh | LightSamplerKind::Auto) {
            let k = u.len().min(out.len()).min(4);
            self.bvh.sample_rest_each(p, n, &u[..k], &mut out[..k]);
            return 0.0;
        }
        for (o, &u) in out.iter_mut().zip(u) {
            *o = self.sample_rest(p, n, u);
        }
        0.0
    }

    /// The probability that the sampler that runs gives `id` for a receiver at `p` with normal
    /// `n`: for a triangle, that its point lands on that triangle (a light chosen as a whole
    /// puts it there with the triangle's share of the area); for a whole light, the sum over
    /// its parts (a rectangle's triangles name the whole light: it has no parts). Under `All`
    /// every light is sampled, so a whole light's is 1.
    pub fn pmf(&self, p: Vec3, n: Vec3, id: LightId) -> f32 {
        let Some(light) = self.lights.get(id.light as usize) else { return 0.0 };
        let share = |t: u32| self.part_share(LightId { light: id.light, triangle: Some(t) });
        let i = id.light as usize;
        let chosen = || self.cumulative[i] - if i == 0 { 0.0 } else { self.cumulative[i - 1] };
        match (self.effective_kind(), id.triangle) {
            (LightSamplerKind::All, None) => 1.0,
            (LightSamplerKind::All, Some(t)) => share(t),
            (LightSamplerKind::Power, None) => chosen(),
            (LightSamplerKind::Power, Some(t)) => chosen() * share(t),
            (LightSamplerKind::Bvh | LightSamplerKind::Auto, _) => self.bvh.pmf(p, n, id, light),
            (LightSamplerKind::Exhaustive, None) => self.exhaustive.pmf(p, n, id.light),
            (LightSamplerKind::Exhaustive, Some(t)) => self.exhaustive.pmf(p, n, id.light) * share(t),
        }
    }
}
