//! Light transport shared by every integrator.
//!
//! The split of light used everywhere: *direct* light is next-event estimation of the sampled
//! lights (point, spot, distant, area); the *environment* reaches a surface through one ray
//! (cosine-weighted for a constant one, importance-sampled for maps: [`environment_lighting`]); emission seen by a bounce ray is never added (NEE counted it), so no light
//! is counted twice. The path tracer and the irradiance cache's gather rays share
//! [`incident_radiance`], so both compute the same transport (direct + N diffuse bounces).
//!
//! Non-Lambertian surfaces ([`crate::bsdf`]): at a glossy vertex (rough metal, plastic) direct
//! light is multiple importance sampling (Veach & Guibas 1995, power heuristic) of one light
//! sample per light (as [`direct_lighting`] draws them) and one BSDF sample, whose ray also
//! carries the further bounces; at a delta vertex (mirror, smooth glass or metal) only the BSDF
//! is sampled, and emission seen after it is counted whole. Delta scattering does not use up
//! a bounce: at most [`MAX_SPECULAR_DEPTH`] delta vertices follow one another. Rays leaving a
//! non-Lambertian vertex see the environment on a miss (it has no environment ray of its own).
//! Lambertian vertices are computed exactly as before (images of all-matte scenes unchanged).
//! Dimensions of a non-Lambertian vertex: the light draws of [`direct_lighting`] (glossy only),
//! then one 1-D lobe choice and one pair for the BSDF sample.
use super::next_event::{direct_lighting, joint_point, receiver_of, skip2};
use super::pixel_state::PixelState;
use crate::bsdf::BsdfSample;
use crate::embree::{Coherence, Hit, Ray};
use crate::light::{AreaLight, Light, LightChoice, LightId, LightSamplerKind};
use crate::world::{SurfaceHit, Tracer};
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::{cosine_hemisphere, Frame, Stream};
use std::f32::consts::FRAC_1_PI;

pub use crate::light::SAMPLE_ALL_LIGHTS_UP_TO;

/// How far a camera path follows a specular chain ([`follow_chain`]): at most `max_specular`
/// specular vertices, and `bounces` for the path a plastic coat's diffuse base takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChainDepth {
    pub max_specular: u32,
    pub bounces: u32,
}

/// A cosine-distributed direction around the shading normal from the stream's next pair (the
/// pair of the camera sample's 4-D point when `joint`: [`Stream::joint2`]), mapped as the
/// stream's sampler wants ([`Stream::cosine_hemisphere`]), or `None` where nothing is reflected
/// that way: when the surface is black (the pair is skipped unread) and when the direction lies
/// below the geometric surface.
#[inline]
fn cosine_direction(hit: &SurfaceHit, joint: bool, stream: &mut Stream) -> Option<Vec3> {
    if hit.reflectance == Vec3::ZERO {
        skip2(stream);
        return None;
    }
    let u = if joint { stream.joint2() } else { stream.next2() };
    let w = Frame::new(hit.normal).to_world(stream.cosine_hemisphere(u));
    (w.dot(hit.geometric_normal) > 0.0).then_some(w)
}

/// Radiance reflected towards the viewer from the environment, from the stream's next pair.
///
/// A constant environment takes one cosine-weighted ray (its pdf cancels the cosine and 1/π):
/// ρ · L_env if the ray escapes. An environment with maps takes one sample of the mixture
/// ½ cosine + ½ map importance (one-sample multiple importance sampling with the balance
/// heuristic, Veach 1997 §9.2.4): ρ/π · L(ω) cos θ / p(ω), p = ½ cos θ/π + ½ p_map(ω), so bright
/// regions of the map are found and every direction of the hemisphere keeps a density.
#[inline]
pub fn environment_lighting(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    let env = &tracer.world.environment;
    if env.has_maps() {
        return environment_map_lighting(tracer, hit, stream);
    }
    if env.constant == Vec3::ZERO {
        // No environment (most scenes): the pair is skipped here, without a call.
        skip2(stream);
        return Vec3::ZERO;
    }
    constant_environment_lighting(tracer, hit, stream)
}

/// [`environment_lighting`] for a constant, non-black environment: one cosine-weighted ray.
#[inline(never)]
fn constant_environment_lighting(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    let env = tracer.world.environment.constant;
    let Some(w) = cosine_direction(hit, false, stream) else { return Vec3::ZERO };
    let mut ray = Ray::new(hit.spawn(w), w);
    ray.tfar = f32::INFINITY;
    if tracer.occluded(ray.origin, w, f32::INFINITY) {
        Vec3::ZERO
    } else {
        hit.reflectance * env
    }
}

/// [`environment_lighting`] for an environment with maps: one sample of the cosine/map mixture.
#[inline(never)]
fn environment_map_lighting(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    if hit.reflectance == Vec3::ZERO {
        skip2(stream);
        return Vec3::ZERO;
    }
    let u = stream.next2();
    let env = &tracer.world.environment;
    let w = if u.x < 0.5 {
        let u = Vec2::new((2.0 * u.x).min(1.0 - f32::EPSILON), u.y);
        Frame::new(hit.normal).to_world(cosine_hemisphere(u))
    } else {
        let u = Vec2::new((2.0 * u.x - 1.0).clamp(0.0, 1.0 - f32::EPSILON), u.y);
        match env.sample(u) {
            Some(s) => s.direction,
            None => return Vec3::ZERO,
        }
    };
    let cos = w.dot(hit.normal);
    if cos <= 0.0 || w.dot(hit.geometric_normal) <= 0.0 {
        return Vec3::ZERO;
    }
    let pdf = 0.5 * cos * FRAC_1_PI + 0.5 * env.pdf(w);
    if pdf <= 0.0 {
        return Vec3::ZERO;
    }
    let radiance = env.radiance(w);
    if radiance == Vec3::ZERO || tracer.occluded(hit.spawn(w), w, f32::INFINITY) {
        return Vec3::ZERO;
    }
    hit.reflectance * FRAC_1_PI * radiance * (cos / pdf)
}

/// Radiance leaving `hit` by direct and environment light plus `bounces` further diffuse bounces.
pub fn reflected_radiance(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    bounces: u32,
    stream: &mut Stream,
) -> Vec3 {
    reflected(tracer, pixel, hit, bounces, MAX_SPECULAR_DEPTH, stream)
}

/// pbrt-v2's default `maxspeculardepth`: delta vertices a path follows in a row.
pub const MAX_SPECULAR_DEPTH: u32 = 5;

/// [`reflected_radiance`] with `specular` delta vertices left in the current chain.
fn reflected(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    bounces: u32,
    specular: u32,
    stream: &mut Stream,
) -> Vec3 {
    if hit.bsdf.is_diffuse() {
        return direct_lighting(tracer, hit, stream)
            + environment_lighting(tracer, hit, stream)
            + bounce_radiance(tracer, pixel, hit, bounces, stream);
    }
    scattered_radiance(tracer, pixel, hit, hit.reflectance, bounces, specular, stream)
}

/// Solid-angle density with which next-event estimation at `from` draws the point of `next` on
/// its emitter `id`: the light sampler's probability of that light (of its triangle, for a
/// mesh: then the point is uniform on the triangle) times the point's density there. The same
/// sampler as [`mis_direct_lighting`] (power, BVH, or every light), so MIS weights sum to one.
fn light_point_pdf(tracer: &Tracer, pixel: &PixelState, from: &SurfaceHit, next: &SurfaceHit, id: LightId) -> f32 {
    let lights = &tracer.world.lights;
    let Some(light) = lights.lights.get(id.light as usize) else { return 0.0 };
    pixel.lights.pmf(lights, receiver_of(tracer.world, from), id)
        * light.pdf_part(id.triangle, from.position, next.position, next.geometric_normal)
}

/// Solid-angle pdf of a light sample (for MIS weights), `None` for delta lights. An area
/// light's sample weight is L / pdf_ω with constant L, so pdf_ω = L / weight.
fn light_sample_pdf(light: &Light, weighted_radiance: Vec3) -> Option<f32> {
    match light {
        Light::Area(a) => Some(a.radiance.max_element() / weighted_radiance.max_element()),
        _ => None,
    }
}

/// The power heuristic with β = 2 (Veach & Guibas 1995): weight of the strategy with pdf `a`
/// against one with pdf `b`, one sample each.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    if a.is_infinite() {
        return 1.0;
    }
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 && (a2 + b2).is_finite() {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

/// Light-sampled direct light of a glossy vertex, MIS-weighted against BSDF sampling: the
/// same light draws (and dimensions) as [`direct_lighting`], with f = `hit.bsdf` over diffuse
/// albedo `kd` (black: the non-diffuse part only).
pub fn mis_direct_lighting(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    kd: Vec3,
    stream: &mut Stream,
) -> Vec3 {
    let count = tracer.world.lights.lights.len();
    if tracer.world.lights.effective_kind() == LightSamplerKind::All {
        let mut sum = Vec3::ZERO;
        for i in 0..count {
            let u = if tracer.world.lights.lights[i].is_sampled() { stream.next2() } else { skip2(stream) };
            sum += mis_light_sample(tracer, hit, kd, LightId { light: i as u32, triangle: None }, 1.0, u);
        }
        return sum;
    }
    let (u_pick, u_point) = (stream.next(), stream.next2());
    // The sampler that runs (power, BVH, or exhaustive with the pixel's kept importances), as
    // `next_event` draws; `light_point_pdf` reads the same choice's probabilities.
    let world = tracer.world;
    let mut chosen = [None];
    pixel.lights.sample_rest_each(&world.lights, receiver_of(world, hit), &[u_pick], &mut chosen);
    let Some(LightChoice { id, probability, rest }) = chosen[0] else {
        return Vec3::ZERO;
    };
    mis_light_sample(tracer, hit, kd, id, probability, joint_point(rest, u_point))
}

fn mis_light_sample(tracer: &mut Tracer, hit: &SurfaceHit, kd: Vec3, id: LightId, probability: f32, u: Vec2) -> Vec3 {
    let light = &tracer.world.lights.lights[id.light as usize];
    let Some(sample) = light.sample_part(id.triangle, hit.position, u) else { return Vec3::ZERO };
    let wi = sample.direction;
    let cos = wi.dot(hit.normal);
    if cos <= 0.0 || wi.dot(hit.geometric_normal) <= 0.0 {
        return Vec3::ZERO;
    }
    let f = hit.bsdf.eval(kd, hit.normal, hit.wo, wi);
    if f == Vec3::ZERO {
        return Vec3::ZERO;
    }
    // BSDF sampling never meets an emitter no ray meets: its samples carry all of its light.
    let seen = !matches!(light, Light::Area(AreaLight { visible: false, .. }));
    let weight = match light_sample_pdf(light, sample.weighted_radiance) {
        Some(pdf) if seen => power_heuristic(probability * pdf, hit.bsdf.pdf(kd, hit.normal, hit.wo, wi)),
        _ => 1.0,
    };
    let origin = hit.spawn(wi);
    if tracer.occluded(origin, wi, sample.distance) {
        return Vec3::ZERO;
    }
    f * sample.weighted_radiance * (cos * weight / probability)
}

/// Emission of `next` reached from `from` by BSDF sample `s`: whole after a delta lobe, else
/// MIS-weighted against the light sampling of [`mis_direct_lighting`].
pub fn bsdf_emission(
    tracer: &Tracer,
    pixel: &PixelState,
    from: &SurfaceHit,
    s: &BsdfSample,
    next: &SurfaceHit,
) -> Vec3 {
    if next.emitted == Vec3::ZERO || s.delta {
        return next.emitted;
    }
    let Some(id) = next.light else { return next.emitted };
    next.emitted * power_heuristic(s.pdf, light_point_pdf(tracer, pixel, from, next, id))
}

/// Whether sample `s` at `hit` leaves on the side its lobe means (reflection above the
/// geometric surface, transmission below): shading normals must not leak light.
fn consistent_side(hit: &SurfaceHit, s: &BsdfSample) -> bool {
    (s.wi.dot(hit.normal) > 0.0) == (s.wi.dot(hit.geometric_normal) > 0.0)
}

/// Radiance leaving a non-Lambertian `hit` (diffuse albedo `kd`; black: its non-diffuse part
/// only): MIS direct light at a glossy vertex, then one BSDF-sampled ray carrying emission
/// (weighted), the environment on a miss and what the next vertex reflects with `bounces` − 1
/// more bounces (the same `bounces` after a delta lobe, of which `specular` more may follow).
pub fn scattered_radiance(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    kd: Vec3,
    bounces: u32,
    specular: u32,
    stream: &mut Stream,
) -> Vec3 {
    let mut l = Vec3::ZERO;
    if !hit.bsdf.is_delta() {
        l += mis_direct_lighting(tracer, pixel, hit, kd, stream);
    }
    let (u_lobe, u) = (stream.next(), stream.next2());
    let Some(s) = hit.bsdf.sample(kd, hit.normal, hit.wo, u_lobe, u) else { return l };
    if !consistent_side(hit, &s) || (s.delta && specular == 0) {
        return l;
    }
    let (bounces_after, specular_after) =
        if s.delta { (Some(bounces), specular - 1) } else { (bounces.checked_sub(1), MAX_SPECULAR_DEPTH) };
    let ray = Ray::new(hit.spawn(s.wi), s.wi);
    match tracer.intersect(&ray, Coherence::Incoherent) {
        None => l + s.weight * tracer.world.environment.radiance(s.wi),
        Some(next) => {
            let mut li = bsdf_emission(tracer, pixel, hit, &s, &next);
            if let Some(b) = bounces_after {
                li += reflected(tracer, pixel, &next, b, specular_after, stream);
            }
            l + s.weight * li
        }
    }
}

/// Where a camera ray's chain of non-Lambertian vertices ends: the first hit with a diffuse
/// part, what the chain gathered on its way, and the throughput to that hit.
#[derive(Clone, Copy, Debug)]
pub struct Chain {
    /// The diffuse (or diffuse-part) hit the chain ends at; `distance` is the chain's length.
    pub hit: Option<SurfaceHit>,
    /// Radiance found along the way: emission (MIS-weighted after glossy vertices), the
    /// environment on a miss, glossy direct light, and the coat of the last hit (plastic).
    pub radiance: Vec3,
    /// f cos / pdf product of the chain: what the end hit's diffuse radiance is multiplied by.
    pub weight: Vec3,
}

/// Follows `ray` through mirrors, glass and metals (each its BSDF sample; glossy ones also
/// their MIS direct light) to the first hit with a diffuse part, through at most
/// `max_specular` non-Lambertian vertices — the specular chains of pbrt-v2's irradiance cache
/// and of Radiance. The diffuse part of that hit is the caller's (a cache lookup, a gather);
/// a coat over it (plastic) is added to `radiance` by path tracing with `bounces` bounces. A
/// chain that runs out of depth ends with no hit. A Lambertian first hit adds its emission and
/// uses no dimensions, so all-matte images are unchanged.
pub fn follow_chain(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    ray: &Ray,
    max_specular: u32,
    bounces: u32,
    stream: &mut Stream,
) -> Chain {
    let (mut ray, mut weight, mut radiance, mut length) = (*ray, Vec3::ONE, Vec3::ZERO, 0.0);
    let mut previous: Option<(SurfaceHit, BsdfSample)> = None;
    let mut depth = 0;
    loop {
        let coherence = if previous.is_none() { Coherence::Coherent } else { Coherence::Incoherent };
        let Some(mut hit) = tracer.intersect(&ray, coherence) else {
            return Chain {
                hit: None,
                radiance: radiance + weight * tracer.world.environment.radiance(ray.direction),
                weight,
            };
        };
        radiance += weight
            * match &previous {
                None => hit.emitted,
                Some((from, s)) => bsdf_emission(tracer, pixel, from, s, &hit),
            };
        length += hit.distance;
        if hit.bsdf.is_diffuse() || hit.reflectance != Vec3::ZERO {
            if !hit.bsdf.is_diffuse() {
                // The coat over the diffuse base: its own MIS direct light and sampled ray.
                radiance += weight * scattered_radiance(tracer, pixel, &hit, Vec3::ZERO, bounces, max_specular, stream);
            }
            hit.distance = length;
            return Chain { hit: Some(hit), radiance, weight };
        }
        if depth == max_specular {
            return Chain { hit: None, radiance, weight };
        }
        depth += 1;
        if !hit.bsdf.is_delta() {
            radiance += weight * mis_direct_lighting(tracer, pixel, &hit, Vec3::ZERO, stream);
        }
        let (u_lobe, u) = (stream.next(), stream.next2());
        let Some(s) = hit.bsdf.sample(Vec3::ZERO, hit.normal, hit.wo, u_lobe, u) else {
            return Chain { hit: None, radiance, weight };
        };
        if !consistent_side(&hit, &s) {
            return Chain { hit: None, radiance, weight };
        }
        weight *= s.weight;
        ray = Ray::new(hit.spawn(s.wi), s.wi);
        previous = Some((hit, s));
    }
}

/// Radiance leaving `hit` by light that arrives over one cosine-weighted diffuse bounce (which
/// itself carries `bounces - 1` more); zero when `bounces` is 0. Always takes two dimensions.
#[inline]
pub fn bounce_radiance(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    bounces: u32,
    stream: &mut Stream,
) -> Vec3 {
    bounce(tracer, pixel, hit, bounces, false, stream)
}

/// [`bounce_radiance`] at the path tracer's camera hit: the bounce direction is the pair that
/// completes the camera sample's 4-D point ([`Stream::joint2`]; its sub-pixel position was
/// drawn with [`Stream::pixel2`]), so pixel position and bounce are stratified together.
pub fn camera_bounce_radiance(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    bounces: u32,
    stream: &mut Stream,
) -> Vec3 {
    bounce(tracer, pixel, hit, bounces, true, stream)
}

/// [`bounce_radiance`], [`camera_bounce_radiance`]: the last vertex (no bounce left) and a
/// black surface skip their pair here, without a call.
#[inline]
fn bounce(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    bounces: u32,
    joint: bool,
    stream: &mut Stream,
) -> Vec3 {
    if bounces == 0 || hit.reflectance == Vec3::ZERO {
        skip2(stream);
        return Vec3::ZERO;
    }
    traced_bounce(tracer, pixel, hit, bounces, joint, stream)
}

/// [`bounce`] with a bounce to trace.
#[inline(never)]
fn traced_bounce(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    bounces: u32,
    joint: bool,
    stream: &mut Stream,
) -> Vec3 {
    let Some(w) = cosine_direction(hit, joint, stream) else { return Vec3::ZERO };
    let ray = Ray::new(hit.spawn(w), w);
    // Cosine sampling: ρ/π · L cos θ / (cos θ / π) = ρ L.
    hit.reflectance * incident_radiance(tracer, pixel, &ray, bounces - 1, false, stream).0
}

/// Radiance arriving along `ray` (towards its origin) and the hit distance (∞ on a miss).
///
/// A hit contributes what its surface reflects from direct light, environment light and
/// `bounces` more diffuse bounces — not its emission, which next-event estimation already counts.
/// A miss returns the environment only when `environment_on_miss` (the irradiance cache's gather
/// rays: the cache's camera hits take no environment sample of their own).
pub fn incident_radiance(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    ray: &Ray,
    bounces: u32,
    environment_on_miss: bool,
    stream: &mut Stream,
) -> (Vec3, f32) {
    let hit = tracer.closest_hit(ray, Coherence::Incoherent);
    incident_radiance_at(tracer, pixel, ray, hit.as_ref(), bounces, environment_on_miss, stream)
}

/// [`incident_radiance`] along `ray` whose closest hit `hit` is already found (by
/// [`Tracer::closest_hit`], or a packet's lane of [`Tracer::closest_hits16`]; the ray is counted
/// there).
pub fn incident_radiance_at(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    ray: &Ray,
    hit: Option<&Hit>,
    bounces: u32,
    environment_on_miss: bool,
    stream: &mut Stream,
) -> (Vec3, f32) {
    match hit {
        None => (missed_radiance(tracer, ray, environment_on_miss), f32::INFINITY),
        Some(hit) => {
            let hit = tracer.shade(ray, hit);
            (reflected_radiance(tracer, pixel, &hit, bounces, stream), hit.distance)
        }
    }
}

/// The radiance a ray that escapes brings: the environment's when `environment_on_miss`.
fn missed_radiance(tracer: &Tracer, ray: &Ray, environment_on_miss: bool) -> Vec3 {
    if environment_on_miss {
        tracer.world.environment.radiance(ray.direction)
    } else {
        Vec3::ZERO
    }
}
