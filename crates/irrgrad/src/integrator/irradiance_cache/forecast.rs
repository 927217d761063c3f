//! The frame's forecast (docs/irradiance-caching.md §3.11): before any record is made, a pilot
//! of a few pixels predicts whether records or `fallback-rays` bounce rays at every sample
//! (§3.10's estimate) shade the frame more efficiently, 1 / (error² · cost); with bounce rays the
//! whole frame's irradiance comes from them and no record is made.
//!
//! The pilot is a lattice of pixels over the whole image (never a tile's: every machine of a
//! farm forecasts alike), each with [`PILOT_SAMPLES`] camera samples traced and shaded as the
//! cache's own are, plus one cosine-distributed bounce ray each. What it measures:
//!
//! - the mean relative deviation of a sample's direct part (what the cache keeps at its spp)
//!   and of the direct part with k bounce rays (the bounce's share of the variance over k);
//! - the rays a camera sample and a bounce cost, and the share of samples needing irradiance;
//! - where records will sit: each pilot pixel's validity radius a·R in pixels (R from the bounce
//!   rays' harmonic mean distance, clamped to the minimum and maximum pixel spacing) and how
//!   often its samples' normals fail Ward's normal test against each other and against the
//!   next pilot pixel's (surfaces that turn below the record spacing: §3.8's spacing bound then
//!   sets the density).
//!
//! The cache's error is its direct part's deviation over √spp plus an interpolation error that
//! more samples do not reduce; the bounce frame's, its deviation over √spp. Everything is a pure
//! function of the scene, the image and the settings; counts are summed in pixel order, so the
//! forecast does not depend on the threads.
use super::reuse::fails_normal_test;
use super::samples::CameraHit;
use super::CameraSampling;
use crate::cache::CacheSettings;
use crate::embree::Ray;
use crate::exec::{Pixel, PixelSample};
use crate::integrator::adaptive::PixelState;
use crate::integrator::transport::incident_radiance;
use crate::world::World;
use glam::Vec3;
use irrgrad_math::metrics::luminance;
use irrgrad_math::sampler::hash3;
use irrgrad_math::sampler::Sampler;
use irrgrad_math::warp::{cosine_hemisphere, Frame};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Camera samples per pilot pixel (each with one bounce ray).
pub const PILOT_SAMPLES: u32 = 4;

/// The pilot has at least this many pixels: its lattice stride halves from 16 until it does.
const MIN_PILOT_PIXELS: u32 = 48;

/// The random-number domain of the pilot's bounce directions.
const FORECAST_DOMAIN: u64 = 0x666f_7265_6361_7374;

/// The cache's records per pixel over the pilot's density from validity radii and turning
/// surfaces: the gradient limit, neighbour clamping and the Hessian's ellipses make records
/// denser than the split sphere alone (measured 1.5–7×, median ≈ 4, over a scene family and the
/// shipped scenes, §3.11).
const RECORD_DENSITY: f64 = 4.0;

/// What a lookup costs, in rays (write-up room at pbrt-v2's settings: 0.62 µs a lookup against
/// 0.41 µs a gather ray).
const LOOKUP_RAYS: f64 = 1.5;

/// The cache's interpolation error (mean relative, which more samples per pixel do not reduce)
/// per unit of the error bound `a` (§3.11: chosen on family seed 1 and the shipped scenes).
const INTERPOLATION_ERROR: f64 = 0.25;

/// Relative variances are taken against the pixel's value plus this share of the frame's mean
/// (dark pixels would otherwise weigh without bound; the error metrics add 0.01 likewise).
const DARK_FLOOR: f64 = 0.05;

/// What the pilot measured and what it predicts (`--stats` key `forecast`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Forecast {
    pub pilot_pixels: u32,
    /// Pixels apart on the pilot's lattice.
    pub pilot_stride: u32,
    /// Rays the pilot traced (in the render's `rays`).
    pub pilot_rays: u64,
    /// Rays of a camera sample with its direct light.
    pub camera_rays_per_sample: f64,
    /// Rays of a bounce: the bounce ray and the shadow and further rays behind it.
    pub rays_per_bounce: f64,
    /// Share of camera samples that need irradiance.
    pub irradiance_share: f64,
    /// Mean relative deviation of one sample's direct part (what the cache keeps at its spp),
    /// and of the direct part with `fallback-rays` bounce rays (a bounce frame's sample).
    pub direct_deviation: f64,
    pub bounce_deviation: f64,
    /// Mean validity radius a·R in pixels (clamped) and the share of normal pairs that fail
    /// Ward's normal test, from which `records_per_pixel`.
    pub validity_pixels: f64,
    pub turning_share: f64,
    pub records_per_pixel: f64,
    /// Rays of one record's gather (its bounces' rays included).
    pub rays_per_record: f64,
    /// Rays of the frame (lookups counted as rays) with records, and with bounce rays.
    pub cache_rays: f64,
    pub bounce_rays: f64,
    /// Predicted mean relative error of the two at the render's spp.
    pub cache_error: f64,
    pub bounce_error: f64,
    /// The decision: the frame's irradiance from bounce rays, no records.
    pub bounce_sampling: bool,
    /// Bounce rays a sample of a bounce frame takes: of 1 to `fallback-rays`, the most efficient
    /// by the pilot (one where the direct light's and the pixel's own variance outweigh the
    /// bounce's, so that a second ray buys less than it costs).
    pub bounce_rays_per_sample: u32,
}

/// One pilot pixel's measurements.
#[derive(Clone, Copy, Default)]
struct PilotPixel {
    /// Luminance of each sample's direct part and of direct + bounce.
    direct: [f32; PILOT_SAMPLES as usize],
    total: [f32; PILOT_SAMPLES as usize],
    camera_rays: u64,
    bounce_rays: u64,
    /// Samples that needed irradiance (and took a bounce).
    bounces: u32,
    /// Σ 1/distance of the bounces (0 for an escaping ray).
    inverse_distances: f32,
    /// World size of one pixel at the first sample's hit.
    footprint: f32,
    /// The shading normals of the samples that needed irradiance.
    normals: [Option<Vec3>; PILOT_SAMPLES as usize],
    /// Thread time spent on the pixel.
    seconds: f64,
}

/// The stride of the pilot's lattice over a `w`×`h` image.
fn pilot_stride(w: u32, h: u32) -> u32 {
    let mut stride = 16;
    while stride > 1 && (w / stride).max(1) * (h / stride).max(1) < MIN_PILOT_PIXELS {
        stride /= 2;
    }
    stride
}

/// What the pilot traces with: the render's world, cache settings, sampler and camera samples.
#[derive(Clone, Copy)]
pub(super) struct PilotSetup<'a> {
    pub world: &'a World,
    pub settings: &'a CacheSettings,
    pub sampler: Sampler,
    pub camera: CameraSampling<'a>,
}

/// The pilot's wall time and the thread time its pixels took.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PilotTime {
    pub wall: f64,
    pub busy: f64,
}

/// Traces pilot pixel `pixel`'s samples.
fn pilot_pixel(ctx: PilotSetup, pixel: u32) -> PilotPixel {
    let start = Instant::now();
    let world = ctx.world;
    let w = world.camera.width();
    let how = ctx.camera;
    let mut tracer = world.tracer();
    let mut out = PilotPixel::default();
    for j in 0..PILOT_SAMPLES {
        let sample = PixelSample { pixel: Pixel::of_index(pixel, w), index: j, spp: PILOT_SAMPLES };
        let before = tracer.rays;
        let camera: CameraHit = super::camera_hit(&mut tracer, how, sample);
        out.camera_rays += tracer.rays - before;
        let direct = luminance(camera.base);
        let mut bounce = 0.0;
        if let Some(hit) = camera.needs_irradiance() {
            if j == 0 {
                out.footprint = world.camera.pixel_footprint(hit.distance);
            }
            out.normals[j as usize] = Some(hit.normal);
            let mut stream = ctx.sampler.stream(hash3(FORECAST_DOMAIN, pixel as u64, 0), j as u64);
            let dir = Frame::new(hit.normal).to_world(cosine_hemisphere(stream.next2()));
            let before = tracer.rays;
            if dir.dot(hit.geometric_normal) > 0.0 {
                let ray = Ray::new(hit.spawn(dir), dir);
                let bounces = ctx.settings.bounces.saturating_sub(1);
                let (l, distance) =
                    incident_radiance(&mut tracer, &mut PixelState::outside_pixel(), &ray, bounces, true, &mut stream);
                // ρ/π · π L: the reflected radiance of a cosine-sampled bounce.
                bounce = luminance(camera.albedo() * l);
                if distance.is_finite() && distance > 0.0 {
                    out.inverse_distances += 1.0 / distance;
                }
            }
            out.bounce_rays += tracer.rays - before;
            out.bounces += 1;
        }
        out.direct[j as usize] = direct;
        out.total[j as usize] = direct + bounce;
    }
    out.seconds = start.elapsed().as_secs_f64();
    out
}

/// Unbiased sample variance.
fn variance(values: &[f32]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().map(|&v| v as f64).sum::<f64>() / n;
    values.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0)
}

/// Mean relative deviations of one sample over the pilot's pixels (module doc).
#[derive(Clone, Copy)]
struct Deviations {
    direct: f64,
    bounce: f64,
}

/// The deviations of the pilot's samples: of the direct part, and of the direct part with `k`
/// bounce rays (the bounce's own share of a sample's variance divided by `k`).
fn deviations(pilot: &[PilotPixel], k: f64) -> Deviations {
    let samples = pilot.len() as f64 * PILOT_SAMPLES as f64;
    let frame_mean = pilot.iter().flat_map(|p| p.total).map(|v| v as f64).sum::<f64>() / samples;
    let floor = DARK_FLOOR * frame_mean;
    let (mut direct, mut bounce) = (0.0, 0.0);
    for p in pilot {
        let mean = p.total.iter().map(|&v| v as f64).sum::<f64>() / PILOT_SAMPLES as f64;
        let scale = (mean + floor).powi(2).max(f64::MIN_POSITIVE);
        let (v_direct, v_total) = (variance(&p.direct), variance(&p.total));
        direct += (v_direct / scale).sqrt();
        bounce += ((v_direct + (v_total - v_direct).max(0.0) / k) / scale).sqrt();
    }
    let n = pilot.len() as f64;
    Deviations { direct: direct / n, bounce: bounce / n }
}

/// A bounce frame at `rays_per_sample` bounce rays a sample, as the pilot predicts it.
struct BounceFrame {
    rays_per_sample: u32,
    deviation: Deviations,
    /// Mean relative error at the render's spp, and rays per pixel.
    error: f64,
    cost: f64,
}

impl BounceFrame {
    /// error² · cost: the inverse of its efficiency.
    fn inefficiency(&self) -> f64 {
        self.error.powi(2) * self.cost
    }
}

/// The most efficient bounce frame, 1 / (error² · cost), of 1 to `max_rays` (at least 1) bounce
/// rays a sample, the fewer where two tie: at `spp` samples a pixel, its error the samples'
/// deviation over √spp and its cost `spp · (camera_rays + k · bounce_rays)` rays a pixel
/// (`bounce_rays`: a bounce's rays times the share of samples that need one). A second ray
/// halves only the bounce's share of a sample's variance, so where the direct light and the
/// pixel's own variance dominate, one ray is the better buy.
fn bounce_frame(pilot: &[PilotPixel], spp: f64, camera_rays: f64, bounce_rays: f64, max_rays: u32) -> BounceFrame {
    let frame = |k: u32| {
        let deviation = deviations(pilot, k as f64);
        let cost = spp * (camera_rays + k as f64 * bounce_rays);
        BounceFrame { rays_per_sample: k, deviation, error: deviation.bounce / spp.sqrt(), cost }
    };
    (2..=max_rays.max(1)).map(frame).fold(
        frame(1),
        |best, next| {
            if next.inefficiency() < best.inefficiency() {
                next
            } else {
                best
            }
        },
    )
}

/// Where the pilot says records will sit.
struct RecordDensity {
    /// Mean validity radius a·R in pixels (clamped).
    validity_pixels: f64,
    /// Share of normal pairs failing Ward's test.
    turning_share: f64,
    /// Records per pixel.
    records_per_pixel: f64,
}

/// The records' density from the pilot: one per disc of the validity radius (a·R, R the
/// bounces' harmonic mean distance, clamped to the pixel spacings as §3.2.4 clamps it), plus,
/// where normals turn, up to §3.8's `spacing_bound` per minimum-spacing disc; times
/// [`RECORD_DENSITY`]. `cols`: pilot pixels per row.
fn record_density(pilot: &[PilotPixel], cols: usize, settings: &CacheSettings) -> RecordDensity {
    use std::f64::consts::PI;
    let a = settings.max_error;
    let (p_min, p_max) = (settings.min_pixel_spacing, settings.max_pixel_spacing);
    let (mut validity, mut discs) = (0.0f64, 0.0f64);
    let (mut pairs, mut turning) = (0u64, 0u64);
    let mut pair = |n: Vec3, m: Vec3| {
        pairs += 1;
        turning += fails_normal_test(n, m, a) as u64;
    };
    for (i, p) in pilot.iter().enumerate() {
        let raw = a * p.bounces as f32 / p.inverse_distances / p.footprint;
        // No bounce hit or no footprint: as far as the clamp allows.
        let r = if raw.is_finite() && p.bounces > 0 { raw.clamp(p_min, p_max) } else { p_max } as f64;
        validity += r;
        discs += 1.0 / (PI * r * r);
        let normals: Vec<Vec3> = p.normals.iter().flatten().copied().collect();
        for (j, n) in normals.iter().enumerate() {
            normals[j + 1..].iter().for_each(|m| pair(*n, *m));
        }
        // And the next pilot pixel along the row.
        let next = pilot.get(i + 1).filter(|_| (i + 1) % cols != 0);
        if let (Some(n), Some(m)) = (normals.first(), next.and_then(|q| q.normals.iter().flatten().next())) {
            pair(*n, *m);
        }
    }
    let n = pilot.len() as f64;
    let turning_share = if pairs > 0 { turning as f64 / pairs as f64 } else { 0.0 };
    let bound = settings.spacing_bound.max(1) as f64 / (PI * (p_min as f64).powi(2));
    let split_sphere = discs / n;
    let records = (split_sphere + turning_share * bound).min(bound.max(split_sphere));
    RecordDensity { validity_pixels: validity / n, turning_share, records_per_pixel: RECORD_DENSITY * records }
}

/// The forecast of a render of `ctx` at `spp` samples per pixel (module doc), and the pilot's
/// wall and busy thread time.
pub(super) fn forecast(ctx: PilotSetup, spp: u32) -> (Forecast, PilotTime) {
    let (settings, camera) = (ctx.settings, &ctx.world.camera);
    let (w, h) = (camera.width(), camera.height());
    let stride = pilot_stride(w, h);
    let (cols, rows) = ((w / stride).max(1), (h / stride).max(1));
    let at = |i: u32, j: u32| (j * stride + stride / 2).min(h - 1) * w + (i * stride + stride / 2).min(w - 1);
    let pixels: Vec<u32> = (0..rows).flat_map(|j| (0..cols).map(move |i| at(i, j))).collect();
    let start = Instant::now();
    let pilot: Vec<PilotPixel> = pixels.par_iter().map(|&p| pilot_pixel(ctx, p)).collect();
    let time = PilotTime { wall: start.elapsed().as_secs_f64(), busy: pilot.iter().map(|p| p.seconds).sum() };

    let samples = pilot.len() as f64 * PILOT_SAMPLES as f64;
    let camera_rays: u64 = pilot.iter().map(|p| p.camera_rays).sum();
    let bounce_rays: u64 = pilot.iter().map(|p| p.bounce_rays).sum();
    let bounces: u64 = pilot.iter().map(|p| p.bounces as u64).sum();
    let irradiance_share = bounces as f64 / samples;
    let rays_per_bounce = if bounces > 0 { bounce_rays as f64 / bounces as f64 } else { 0.0 };
    let camera_rays_per_sample = camera_rays as f64 / samples;
    let density = record_density(&pilot, cols as usize, settings);

    // Rays per pixel (a lookup counted as LOOKUP_RAYS rays) of the two ways to shade the frame.
    let s = spp as f64;
    let rays_per_record = (settings.gather_rays + settings.adaptive_rays) as f64 * rays_per_bounce;
    let cache_cost =
        s * (camera_rays_per_sample + LOOKUP_RAYS * irradiance_share) + density.records_per_pixel * rays_per_record;
    let bounce =
        bounce_frame(&pilot, s, camera_rays_per_sample, irradiance_share * rays_per_bounce, settings.fallback_rays);
    let deviation = bounce.deviation;
    // The cache's error: its direct part's deviation over √spp and its interpolation error,
    // which does not fall with spp.
    let interpolation_error = INTERPOLATION_ERROR * settings.max_error as f64;
    let cache_error = (deviation.direct.powi(2) / s + interpolation_error.powi(2)).sqrt();
    let (bounce_error, bounce_cost) = (bounce.error, bounce.cost);
    let bounce_sampling = bounce.inefficiency() < cache_error.powi(2) * cache_cost;
    let pixels_in_image = w as f64 * h as f64;
    let forecast = Forecast {
        pilot_pixels: pilot.len() as u32,
        pilot_stride: stride,
        pilot_rays: camera_rays + bounce_rays,
        camera_rays_per_sample,
        rays_per_bounce,
        irradiance_share,
        direct_deviation: deviation.direct,
        bounce_deviation: deviation.bounce,
        validity_pixels: density.validity_pixels,
        turning_share: density.turning_share,
        records_per_pixel: density.records_per_pixel,
        rays_per_record,
        cache_rays: cache_cost * pixels_in_image,
        bounce_rays: bounce_cost * pixels_in_image,
        cache_error,
        bounce_error,
        bounce_sampling,
        bounce_rays_per_sample: bounce.rays_per_sample,
    };
    (forecast, time)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pilot_has_enough_pixels_on_small_images() {
        assert_eq!(pilot_stride(512, 512), 16);
        assert_eq!(pilot_stride(64, 64), 8);
        assert!((64 / pilot_stride(64, 64)).pow(2) >= MIN_PILOT_PIXELS);
        assert_eq!(pilot_stride(4, 4), 1);
    }

    /// A pilot pixel whose samples' direct parts are `direct` and whose bounces add `bounce`.
    fn pilot_pixel_of(direct: [f32; 4], bounce: [f32; 4]) -> PilotPixel {
        let total = std::array::from_fn(|i| direct[i] + bounce[i]);
        PilotPixel { direct, total, ..PilotPixel::default() }
    }

    #[test]
    fn a_second_bounce_ray_is_taken_only_where_the_bounce_dominates_the_variance() {
        // The bounce's variance alone: two rays halve it for less than twice the cost.
        let bounce_noise = [pilot_pixel_of([1.0; 4], [0.6, -0.2, 0.5, -0.1])];
        let frame = bounce_frame(&bounce_noise, 4.0, 2.0, 1.0, 2);
        assert_eq!(frame.rays_per_sample, 2);
        // k rays: deviation √(V_b / k) over √spp, cost spp · (2 + k).
        let v_b = variance(&[1.6, 0.8, 1.5, 0.9]) / (1.2f64 + 0.05 * 1.2).powi(2);
        let expected = v_b / 2.0 / 4.0 * 4.0 * (2.0 + 2.0);
        assert!((frame.inefficiency() / expected - 1.0).abs() < 1e-5, "{} vs {expected}", frame.inefficiency());
        // With more rays allowed and cheap bounces, more rays still pay.
        assert_eq!(bounce_frame(&bounce_noise, 4.0, 2.0, 0.05, 8).rays_per_sample, 8);
        // The direct part's variance alone: a second ray halves nothing and costs a ray.
        let direct_noise = [pilot_pixel_of([0.4, 1.6, 0.5, 1.5], [0.3; 4])];
        assert_eq!(bounce_frame(&direct_noise, 4.0, 2.0, 1.0, 2).rays_per_sample, 1);
        // `fallback-rays` is the most a sample takes (and 0 still means one).
        assert_eq!(bounce_frame(&bounce_noise, 4.0, 2.0, 1.0, 1).rays_per_sample, 1);
        assert_eq!(bounce_frame(&bounce_noise, 4.0, 2.0, 1.0, 0).rays_per_sample, 1);
    }

    #[test]
    fn sample_variance_is_unbiased() {
        assert!((variance(&[1.0, 3.0]) - 2.0).abs() < 1e-12);
        assert_eq!(variance(&[2.0; 4]), 0.0);
    }
}
