//! The brute-force same-sample reference: at every camera sample, emission plus the same
//! next-event direct light as every integrator draws, plus the first bounce estimated with
//! `gather-rays` cosine-distributed rays stratified √N × √N (a jittered grid, or a Sobol set; see
//! [`irrgrad_math::sampler`]), each carrying `bounces − 1`
//! further bounces and the environment on a miss (the path tracer's transport). It is the
//! irradiance cache's estimate without the cache — what Radiance's `-aa 0` computes — so it
//! grades the cache at the cache's own camera samples, with no pixel-filter mismatch. Camera
//! rays follow specular chains to their first diffuse hit as the cache's do (with the default
//! `max-specular-depth`).
use super::next_event::camera_direct_lighting;
use super::pixel_state::PixelState;
use super::transport::{follow_chain, incident_radiance, MAX_SPECULAR_DEPTH};
use super::{CameraSample, IntegratorError, PixelIntegrator};
use crate::cache::CacheSettings;
use crate::embree::Ray;
use crate::scene::IntegratorDesc;
use crate::world::Tracer;
use glam::Vec3;
use irrgrad_math::sampler::{cosine_hemisphere, hash3, Frame, Stream};
use irrgrad_math::settings::{Parameters, SettingValue};

/// Domain constant of the reference's bounce streams (apart from pixel and gather streams).
const BRUTE_FORCE_DOMAIN: u64 = 0x5eed_0f7e_5f00;
/// Salt of the bounce domains of batches 1, 2, ….
const BATCH_SALT: u64 = 0xba7c_4e50_f2ef;

/// The bounce domain of `batch` at a camera sample whose batch-0 domain is `key`.
fn batch_domain(key: u64, batch: u32) -> u64 {
    if batch == 0 {
        key
    } else {
        hash3(key, batch as u64, BATCH_SALT)
    }
}

/// Same-sample brute-force reference (reads the cache's `gather-rays` and `bounces`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BruteForceIntegrator {
    /// Bounce rays per camera sample (rounded up to a square grid).
    pub rays: u32,
    /// Diffuse bounces, as the cache's `bounces`.
    pub bounces: u32,
    /// Which independent batch of bounce rays: 0 is the reference image; batch b > 0 draws its
    /// bounce rays from a domain of its own and keeps the camera samples and their direct light
    /// (`irrgrad compare` sums batches until the reference is precise enough).
    pub batch: u32,
}

impl BruteForceIntegrator {
    pub fn create(params: &Parameters, _: &IntegratorDesc, _: &mut Vec<String>) -> Result<Self, IntegratorError> {
        let rays = u32::read(CacheSettings::spec("gather-rays"), params)?;
        let bounces = u32::read(CacheSettings::spec("bounces"), params)?;
        Ok(BruteForceIntegrator { rays, bounces, batch: 0 })
    }
}

impl PixelIntegrator for BruteForceIntegrator {
    fn name(&self) -> &'static str {
        "bruteforce"
    }
    fn bounces(&self) -> u32 {
        self.bounces
    }
    fn aov_layers(&self) -> &'static [&'static str] {
        &["direct", "indirect"]
    }
    fn li(
        &self,
        tracer: &mut Tracer,
        pixel: &mut PixelState,
        sample: &CameraSample,
        stream: &mut Stream,
        values: &mut [Vec3],
    ) {
        let chain = follow_chain(tracer, pixel, &sample.ray, MAX_SPECULAR_DEPTH, self.bounces, stream);
        let (direct, indirect) = match chain.hit {
            None => (chain.radiance, Vec3::ZERO),
            Some(hit) => {
                let direct = chain.radiance + chain.weight * camera_direct_lighting(tracer, pixel, &hit, stream);
                if hit.reflectance == Vec3::ZERO {
                    (direct, Vec3::ZERO)
                } else {
                    let side = (self.rays as f32).sqrt().ceil().max(1.0) as u32;
                    let frame = Frame::new(hit.normal);
                    let (x, y) = (sample.raster.x.to_bits() as u64, sample.raster.y.to_bits() as u64);
                    let key = batch_domain(hash3(BRUTE_FORCE_DOMAIN, x, y), self.batch);
                    let mut sum = Vec3::ZERO;
                    for k in 0..side * side {
                        // Point k of a stratified set of side² (a jittered grid, or Sobol's).
                        let mut s = stream.fork(key, k as u64);
                        let u = s.stratified2(side * side, key as u32);
                        let w = frame.to_world(cosine_hemisphere(u));
                        if w.dot(hit.geometric_normal) <= 0.0 {
                            continue;
                        }
                        let ray = Ray::new(hit.spawn(w), w);
                        sum += incident_radiance(tracer, pixel, &ray, self.bounces.saturating_sub(1), true, &mut s).0;
                    }
                    // Cosine sampling: ρ/π · L cos θ / (cos θ / π) = ρ L per ray.
                    (direct, chain.weight * (hit.reflectance * sum / (side * side) as f32))
                }
            }
        };
        values[0] = direct + indirect;
        if values.len() == 3 {
            values[1] = direct;
            values[2] = indirect;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::batch_domain;

    #[test]
    fn batch_zero_keeps_the_domain_and_other_batches_differ() {
        assert_eq!(batch_domain(42, 0), 42);
        assert_ne!(batch_domain(42, 1), batch_domain(42, 2));
        assert_ne!(batch_domain(42, 1), 42);
    }
}
