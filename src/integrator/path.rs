//! The reference path tracer (next-event estimation, cosine-weighted diffuse bounces, a fixed
//! number of bounces): the ground truth the irradiance cache is compared with. `direct` is the
//! same estimator with zero bounces.
use super::{bounce_radiance, direct_lighting, environment_lighting, reflected_radiance};
use crate::embree::{Coherence, Ray};
use crate::sampler::Stream;
use crate::world::Tracer;
use glam::Vec3;

/// Radiance along a camera ray: emission seen directly, plus light reflected with up to
/// `bounces` diffuse bounces. Rays that miss see the environment.
pub fn camera_radiance(tracer: &mut Tracer, ray: &Ray, bounces: u32, stream: &mut Stream) -> Vec3 {
    match tracer.intersect(ray, Coherence::Coherent) {
        None => tracer.world.environment,
        Some(hit) => hit.emitted + reflected_radiance(tracer, &hit, bounces, stream),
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
pub fn camera_radiance_split(tracer: &mut Tracer, ray: &Ray, bounces: u32, stream: &mut Stream) -> SplitRadiance {
    let Some(hit) = tracer.intersect(ray, Coherence::Coherent) else {
        return SplitRadiance { direct: tracer.world.environment, indirect: Vec3::ZERO };
    };
    let direct = hit.emitted + direct_lighting(tracer, &hit, stream);
    let indirect = environment_lighting(tracer, &hit, stream) + bounce_radiance(tracer, &hit, bounces, stream);
    SplitRadiance { direct, indirect }
}
