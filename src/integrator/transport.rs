//! Light transport shared by every integrator.
//!
//! The split of light used everywhere: *direct* light is next-event estimation of the sampled
//! lights (point, spot, distant, area); the *environment* reaches a surface through one ray
//! (cosine-weighted for a constant one, importance-sampled for maps: [`environment_lighting`]); emission seen by a bounce ray is never added (NEE counted it), so no light
//! is counted twice. The path tracer and the irradiance cache's gather rays share
//! [`incident_radiance`], so both compute the same transport (direct + N diffuse bounces).
use crate::embree::{Coherence, Ray};
use crate::light::{Light, LightSamplerKind};
use crate::sampler::{cosine_hemisphere, Frame, Stream};
use crate::world::{SurfaceHit, Tracer};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

pub use crate::light::SAMPLE_ALL_LIGHTS_UP_TO;

/// Skips the pair of dimensions of a draw whose numbers are not needed (the dimension layout
/// stays that of drawing them, see [`crate::sampler`]); the point it returns is never read.
#[inline]
fn skip2(stream: &mut Stream) -> Vec2 {
    stream.skip(2);
    Vec2::ZERO
}

/// Radiance reflected towards the viewer by next-event estimation: ρ/π · L_i cos θ / pdf,
/// one sample of every light (scenes with few lights, or `--light-sampler all`), or of one light
/// chosen by the scene's light sampler (divided by its probability): the light BVH, which picks
/// an area light's triangle, or power.
pub fn direct_lighting(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    next_event(tracer, hit, stream, false)
}

/// [`direct_lighting`] at a camera hit: where every light is sampled, an area light takes its
/// `nsamples` points (pbrt-v3's light samples per camera sample), stratified over its surface
/// ([`Stream::set2`]) and averaged. Deeper vertices (bounces, gathers) take one, as pbrt does.
pub fn camera_direct_lighting(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    next_event(tracer, hit, stream, true)
}

fn next_event(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream, light_samples: bool) -> Vec3 {
    let lights = &tracer.world.lights;
    let kind = lights.effective_kind();
    if kind == LightSamplerKind::All {
        let mut sum = Vec3::ZERO;
        for light in &lights.lights {
            let n = if light_samples { light.samples() } else { 1 };
            if !light.is_sampled() {
                skip2(stream);
                sum += light_sample_radiance(tracer, hit, light, None, 1.0, Vec2::ZERO);
            } else if n == 1 {
                sum += light_sample_radiance(tracer, hit, light, None, 1.0, stream.next2());
            } else {
                let set = stream.set2(n);
                for j in 0..n {
                    sum += light_sample_radiance(tracer, hit, light, None, n as f32, set.point(j));
                }
            }
        }
        return sum;
    }
    let (u_pick, u_point) = (stream.next(), stream.next2());
    if kind == LightSamplerKind::Power {
        return match lights.choose(u_pick) {
            Some((light, probability)) => light_sample_radiance(tracer, hit, light, None, probability, u_point),
            None => Vec3::ZERO,
        };
    }
    match lights.sample(hit.position, hit.normal, u_pick) {
        Some((id, probability)) => {
            let light = &lights.lights[id.light as usize];
            light_sample_radiance(tracer, hit, light, id.triangle, probability, u_point)
        }
        None => Vec3::ZERO,
    }
}

/// One shadow-tested sample of `light` (of its `triangle` alone, when given) chosen with
/// `probability`, as reflected radiance.
fn light_sample_radiance(
    tracer: &mut Tracer,
    hit: &SurfaceHit,
    light: &Light,
    triangle: Option<u32>,
    probability: f32,
    u: Vec2,
) -> Vec3 {
    if hit.reflectance == Vec3::ZERO {
        return Vec3::ZERO;
    }
    let Some(sample) = light.sample_part(triangle, hit.position, u) else { return Vec3::ZERO };
    let cos = sample.direction.dot(hit.normal);
    if cos <= 0.0 || sample.direction.dot(hit.geometric_normal) <= 0.0 {
        return Vec3::ZERO;
    }
    let origin = hit.spawn(sample.direction);
    if tracer.occluded(origin, sample.direction, sample.distance) {
        return Vec3::ZERO;
    }
    hit.reflectance * FRAC_1_PI * sample.weighted_radiance * (cos / probability)
}

/// A cosine-distributed direction around the shading normal from the stream's next pair, or
/// `None` where nothing is reflected that way: when `wanted` is false or the surface is black
/// (the pair is skipped unread) and when the direction lies below the geometric surface.
fn cosine_direction(hit: &SurfaceHit, wanted: bool, stream: &mut Stream) -> Option<Vec3> {
    if !wanted || hit.reflectance == Vec3::ZERO {
        skip2(stream);
        return None;
    }
    let w = Frame::new(hit.normal).to_world(cosine_hemisphere(stream.next2()));
    (w.dot(hit.geometric_normal) > 0.0).then_some(w)
}

/// Radiance reflected towards the viewer from the environment, from the stream's next pair.
///
/// A constant environment takes one cosine-weighted ray (its pdf cancels the cosine and 1/π):
/// ρ · L_env if the ray escapes. An environment with maps takes one sample of the mixture
/// ½ cosine + ½ map importance (one-sample multiple importance sampling with the balance
/// heuristic, Veach 1997 §9.2.4): ρ/π · L(ω) cos θ / p(ω), p = ½ cos θ/π + ½ p_map(ω), so bright
/// regions of the map are found and every direction of the hemisphere keeps a density.
pub fn environment_lighting(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    let env = &tracer.world.environment;
    if env.has_maps() {
        return environment_map_lighting(tracer, hit, stream);
    }
    let env = env.constant;
    let Some(w) = cosine_direction(hit, env != Vec3::ZERO, stream) else { return Vec3::ZERO };
    let mut ray = Ray::new(hit.spawn(w), w);
    ray.tfar = f32::INFINITY;
    if tracer.occluded(ray.origin, w, f32::INFINITY) {
        Vec3::ZERO
    } else {
        hit.reflectance * env
    }
}

/// [`environment_lighting`] for an environment with maps: one sample of the cosine/map mixture.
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
pub fn reflected_radiance(tracer: &mut Tracer, hit: &SurfaceHit, bounces: u32, stream: &mut Stream) -> Vec3 {
    direct_lighting(tracer, hit, stream)
        + environment_lighting(tracer, hit, stream)
        + bounce_radiance(tracer, hit, bounces, stream)
}

/// Radiance leaving `hit` by light that arrives over one cosine-weighted diffuse bounce (which
/// itself carries `bounces - 1` more); zero when `bounces` is 0. Always takes two dimensions.
pub fn bounce_radiance(tracer: &mut Tracer, hit: &SurfaceHit, bounces: u32, stream: &mut Stream) -> Vec3 {
    let Some(w) = cosine_direction(hit, bounces > 0, stream) else { return Vec3::ZERO };
    let ray = Ray::new(hit.spawn(w), w);
    // Cosine sampling: ρ/π · L cos θ / (cos θ / π) = ρ L.
    hit.reflectance * incident_radiance(tracer, &ray, bounces - 1, false, stream).0
}

/// Radiance arriving along `ray` (towards its origin) and the hit distance (∞ on a miss).
///
/// A hit contributes what its surface reflects from direct light, environment light and
/// `bounces` more diffuse bounces — not its emission, which next-event estimation already counts.
/// A miss returns the environment only when `environment_on_miss` (the irradiance cache's gather
/// rays: the cache's camera hits take no environment sample of their own).
pub fn incident_radiance(
    tracer: &mut Tracer,
    ray: &Ray,
    bounces: u32,
    environment_on_miss: bool,
    stream: &mut Stream,
) -> (Vec3, f32) {
    match tracer.intersect(ray, Coherence::Incoherent) {
        None => {
            let l = if environment_on_miss { tracer.world.environment.radiance(ray.direction) } else { Vec3::ZERO };
            (l, f32::INFINITY)
        }
        Some(hit) => (reflected_radiance(tracer, &hit, bounces, stream), hit.distance),
    }
}
