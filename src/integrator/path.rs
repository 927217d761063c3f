//! The reference path tracer (next-event estimation, cosine-weighted diffuse bounces, a fixed
//! number of bounces): the ground truth the irradiance cache is compared with. `direct` is the
//! same estimator with zero bounces.
use super::reflected_radiance;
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
