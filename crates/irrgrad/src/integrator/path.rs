//! The reference path tracer (next-event estimation, cosine-weighted diffuse bounces, a fixed
//! number of bounces; at glossy surfaces MIS of light and BSDF sampling, delta surfaces
//! followed by BSDF sampling: see [`super::transport`]): the ground truth the irradiance cache
//! is compared with.
use super::next_event::camera_direct_lighting;
use super::pixel_state::PixelState;
use super::transport::{camera_bounce_radiance, environment_lighting, reflected_radiance};
use super::{CameraSample, IntegratorError, PixelIntegrator};
use crate::embree::{Coherence, Ray};
use crate::scene::{Dialect, IntegratorDesc, ParamValue};
use crate::world::Tracer;
use glam::Vec3;
use irrgrad_math::sampler::Stream;
use irrgrad_math::settings::{Kind, Parameters, SettingError, SettingValue, Spec};

/// `--max-bounces`: diffuse bounces after the first hit. Scene files say `maxdepth`, whose
/// meaning depends on the pbrt version (see [`PathIntegrator::create`]).
pub const MAX_BOUNCES: Spec = Spec {
    name: "max-bounces",
    scene_keys: &[],
    kind: Kind::Count { min: 0, max: 1024 },
    default: "",
    value_name: "N",
    help: "Diffuse bounces after the first hit for `path` (0 = direct light) [scene: maxdepth, pbrt's meaning]",
    binds_cache: false,
};

/// pbrt's default `maxdepth`.
const DEFAULT_MAX_DEPTH: u32 = 5;

/// Bounces for Mitsuba's unlimited depth (`max_depth` −1): enough that what is left after them
/// is far below the noise of any render (albedo 0.8 leaves 0.8⁶⁴ ≈ 6·10⁻⁷).
pub const MITSUBA_UNLIMITED_BOUNCES: u32 = 64;

/// The path tracer with a fixed number of diffuse bounces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PathIntegrator {
    pub max_bounces: u32,
}

impl PathIntegrator {
    /// `--max-bounces`, else the scene's `maxdepth` N: pbrt-v2 (`SurfaceIntegrator`) means N
    /// bounces, pbrt-v3/v4 N path segments (N − 1 bounces); pbrt's default depth is 5. Mitsuba's
    /// `max_depth` N means N − 2 bounces; its default, −1 (unlimited), reads as
    /// [`MITSUBA_UNLIMITED_BOUNCES`] (this path tracer has no Russian roulette).
    pub fn create(
        params: &Parameters,
        scene: &IntegratorDesc,
        notes: &mut Vec<String>,
    ) -> Result<Self, IntegratorError> {
        let mitsuba = scene.dialect == Dialect::Mitsuba;
        let key = if mitsuba { "max_depth" } else { "maxdepth" };
        let lowest = if mitsuba { -1.0 } else { 0.0 };
        let depth = match params.scene_value(key) {
            Some((ParamValue::Numbers(v), _)) if v.len() == 1 && v[0] >= lowest && v[0].fract() == 0.0 => {
                Some(v[0].min(u32::MAX as f64) as i64)
            }
            Some((_, origin)) => {
                let message = format!("expected one whole number of at least {lowest}");
                return Err(SettingError { origin, message }.into());
            }
            None => None,
        };
        let scene_bounces = match (scene.dialect, depth) {
            (Dialect::V2, d) => d.map_or(DEFAULT_MAX_DEPTH, |d| d as u32),
            (Dialect::V3, d) => d.map_or(DEFAULT_MAX_DEPTH, |d| d as u32).saturating_sub(1),
            (Dialect::Mitsuba, Some(d @ 0..=2)) => {
                if d < 2 && params.raw(&MAX_BOUNCES).is_none() {
                    notes.push(format!(
                        "{}max_depth {d} (emitters only) is rendered as 2 (direct light)",
                        super::location_prefix(scene)
                    ));
                }
                0
            }
            (Dialect::Mitsuba, Some(d)) if d > 2 => (d - 2) as u32,
            (Dialect::Mitsuba, _) => {
                if params.raw(&MAX_BOUNCES).is_none() {
                    notes.push(format!(
                        "{}max_depth -1 (unlimited) is rendered with {MITSUBA_UNLIMITED_BOUNCES} bounces (no Russian \
                         roulette here; --max-bounces sets another count)",
                        super::location_prefix(scene)
                    ));
                }
                MITSUBA_UNLIMITED_BOUNCES
            }
        };
        let max_bounces = match params.raw(&MAX_BOUNCES) {
            Some((raw, origin)) => u32::parse(&MAX_BOUNCES, raw, &origin)?,
            None => scene_bounces,
        };
        Ok(PathIntegrator { max_bounces })
    }
}

impl PixelIntegrator for PathIntegrator {
    fn name(&self) -> &'static str {
        "path"
    }
    fn bounces(&self) -> u32 {
        self.max_bounces
    }
    fn aov_layers(&self) -> &'static [&'static str] {
        &["direct", "indirect"]
    }
    fn joint_camera_bounce(&self) -> bool {
        true
    }
    fn li(
        &self,
        tracer: &mut Tracer,
        pixel: &mut PixelState,
        sample: &CameraSample,
        stream: &mut Stream,
        values: &mut [Vec3],
    ) {
        if values.len() == 1 {
            values[0] = camera_radiance(tracer, pixel, &sample.ray, self.max_bounces, stream);
        } else {
            let split = camera_radiance_split(tracer, pixel, &sample.ray, self.max_bounces, stream);
            values.copy_from_slice(&[split.direct + split.indirect, split.direct, split.indirect]);
        }
    }
}

/// Radiance along a camera ray: emission seen directly, plus light reflected with up to
/// `bounces` diffuse bounces. Rays that miss see the environment. `pixel`: the state of the
/// pixel the ray belongs to ([`PixelState`]).
pub fn camera_radiance(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    ray: &Ray,
    bounces: u32,
    stream: &mut Stream,
) -> Vec3 {
    match tracer.intersect(ray, Coherence::Coherent) {
        None => tracer.world.environment.radiance(ray.direction),
        Some(hit) if !hit.bsdf.is_diffuse() => hit.emitted + reflected_radiance(tracer, pixel, &hit, bounces, stream),
        // reflected_radiance's terms, with the camera hit's light samples (`nsamples`).
        Some(hit) => {
            hit.emitted
                + (camera_direct_lighting(tracer, pixel, &hit, stream)
                    + environment_lighting(tracer, &hit, stream)
                    + camera_bounce_radiance(tracer, pixel, &hit, bounces, stream))
        }
    }
}

/// A camera ray's radiance split into what the irradiance cache computes exactly (emission and
/// next-event direct light at the first hit) and what it interpolates (everything else).
#[derive(Clone, Copy, Debug, Default)]
pub struct SplitRadiance {
    pub direct: Vec3,
    pub indirect: Vec3,
}

/// [`camera_radiance`] split into direct and indirect parts; the same random numbers in the same
/// order, so `direct + indirect` equals `camera_radiance` up to rounding.
pub fn camera_radiance_split(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    ray: &Ray,
    bounces: u32,
    stream: &mut Stream,
) -> SplitRadiance {
    let Some(hit) = tracer.intersect(ray, Coherence::Coherent) else {
        return SplitRadiance { direct: tracer.world.environment.radiance(ray.direction), indirect: Vec3::ZERO };
    };
    if !hit.bsdf.is_diffuse() {
        // Mirrors, glass, metals, plastic: what they scatter (direct light included) is `indirect`.
        return SplitRadiance {
            direct: hit.emitted,
            indirect: reflected_radiance(tracer, pixel, &hit, bounces, stream),
        };
    }
    let direct = hit.emitted + camera_direct_lighting(tracer, pixel, &hit, stream);
    let indirect =
        environment_lighting(tracer, &hit, stream) + camera_bounce_radiance(tracer, pixel, &hit, bounces, stream);
    SplitRadiance { direct, indirect }
}
