//! The frame's forecast (docs/irradiance-caching.md §3.11): before any record is made, a pilot
//! of a few pixels predicts whether records or k bounce rays at every sample (§3.10's estimate)
//! shade the frame more efficiently, 1 / (error² · cost); with bounce rays the whole frame's
//! irradiance comes from them and no record is made. k is the pilot's too: the count that makes
//! the bounce frame most efficient, from 1 (the path tracer's) to [`MAX_BOUNCE_RAYS`].
//!
//! The pilot is a lattice of pixels over the whole image (never a tile's: every machine of a
//! farm forecasts alike), each with [`PILOT_SAMPLES`] camera samples traced and shaded as the
//! cache's own are, plus one cosine-distributed bounce ray each. What it measures:
//!
//! - the relative variance of a sample's direct part (what the cache keeps at its spp) and of
//!   its bounce (whose share k bounce rays divide by k);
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

/// The most bounce rays a bounce frame's sample takes.
pub const MAX_BOUNCE_RAYS: u32 = 16;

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
    /// and of the direct part with `bounce_rays_per_sample` bounce rays (a bounce frame's sample).
    pub direct_deviation: f64,
    pub bounce_deviation: f64,
    /// The bounce rays a bounce frame's sample takes: the most efficient count (module doc).
    pub bounce_rays_per_sample: u32,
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

/// One pilot pixel's relative variances of a sample: of its direct part, and of its bounce
/// (the total's variance beyond the direct part's).
#[derive(Clone, Copy)]
struct RelativeVariance {
    direct: f64,
    bounce: f64,
}

/// The relative variances of the pilot's pixels, each against the pixel's mean plus
/// [`DARK_FLOOR`] of the frame's.
fn relative_variances(pilot: &[PilotPixel]) -> Vec<RelativeVariance> {
    let samples = pilot.len() as f64 * PILOT_SAMPLES as f64;
    let frame_mean = pilot.iter().flat_map(|p| p.total).map(|v| v as f64).sum::<f64>() / samples;
    let floor = DARK_FLOOR * frame_mean;
    pilot
        .iter()
        .map(|p| {
            let mean = p.total.iter().map(|&v| v as f64).sum::<f64>() / PILOT_SAMPLES as f64;
            let scale = (mean + floor).powi(2).max(f64::MIN_POSITIVE);
            let (v_direct, v_total) = (variance(&p.direct), variance(&p.total));
            RelativeVariance { direct: v_direct / scale, bounce: (v_total - v_direct).max(0.0) / scale }
        })
        .collect()
}

/// Mean relative deviation of one sample over the pilot's pixels: of the direct part alone, and
/// with `k` bounce rays (the bounce's variance divided by `k`).
fn direct_deviation(pixels: &[RelativeVariance]) -> f64 {
    pixels.iter().map(|v| v.direct.sqrt()).sum::<f64>() / pixels.len() as f64
}

fn bounce_deviation(pixels: &[RelativeVariance], k: u32) -> f64 {
    pixels.iter().map(|v| (v.direct + v.bounce / k as f64).sqrt()).sum::<f64>() / pixels.len() as f64
}

/// What a bounce frame's sample costs and how far it deviates, at its best bounce-ray count.
struct BounceSample {
    rays: u32,
    deviation: f64,
    /// Rays per pixel at the render's spp.
    cost: f64,
}

/// The bounce-ray count k in 1..=[`MAX_BOUNCE_RAYS`] that makes the bounce frame most
/// efficient: the least deviation² × rays per sample, where a sample costs its camera rays and
/// `irradiance_share` × k bounces (the smallest k of a tie). For one relative variance pair the
/// optimum is k* = √(V_bounce · c_camera / (V_direct · q · c_bounce)) (§3.11).
fn best_bounce_sample(pixels: &[RelativeVariance], spp: f64, costs: SampleCosts) -> BounceSample {
    (1..=MAX_BOUNCE_RAYS)
        .map(|k| BounceSample {
            rays: k,
            deviation: bounce_deviation(pixels, k),
            cost: spp * (costs.camera + costs.irradiance_share * k as f64 * costs.bounce),
        })
        .fold(None, |best: Option<BounceSample>, b| match best {
            Some(a) if a.deviation.powi(2) * a.cost <= b.deviation.powi(2) * b.cost => Some(a),
            _ => Some(b),
        })
        .expect("at least one bounce-ray count")
}

/// A camera sample's rays, and a bounce's, with the share of samples needing irradiance.
#[derive(Clone, Copy)]
struct SampleCosts {
    camera: f64,
    bounce: f64,
    irradiance_share: f64,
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
    let variances = relative_variances(&pilot);
    let density = record_density(&pilot, cols as usize, settings);

    // Rays per pixel (a lookup counted as LOOKUP_RAYS rays) of the two ways to shade the frame.
    let s = spp as f64;
    let rays_per_record = (settings.gather_rays + settings.adaptive_rays) as f64 * rays_per_bounce;
    let cache_cost =
        s * (camera_rays_per_sample + LOOKUP_RAYS * irradiance_share) + density.records_per_pixel * rays_per_record;
    let costs = SampleCosts { camera: camera_rays_per_sample, bounce: rays_per_bounce, irradiance_share };
    let bounce = best_bounce_sample(&variances, s, costs);
    let bounce_cost = bounce.cost;
    // Their errors at `spp`: the bounce frame's samples' deviation over √spp; the cache's, its
    // direct part's over √spp and its interpolation error, which does not fall with spp.
    let interpolation_error = INTERPOLATION_ERROR * settings.max_error as f64;
    let direct = direct_deviation(&variances);
    let cache_error = (direct.powi(2) / s + interpolation_error.powi(2)).sqrt();
    let bounce_error = bounce.deviation / s.sqrt();
    // The more efficient, 1 / (error² · cost).
    let bounce_sampling = bounce_error.powi(2) * bounce_cost < cache_error.powi(2) * cache_cost;
    let pixels_in_image = w as f64 * h as f64;
    let forecast = Forecast {
        pilot_pixels: pilot.len() as u32,
        pilot_stride: stride,
        pilot_rays: camera_rays + bounce_rays,
        camera_rays_per_sample,
        rays_per_bounce,
        irradiance_share,
        direct_deviation: direct,
        bounce_deviation: bounce.deviation,
        bounce_rays_per_sample: bounce.rays,
        validity_pixels: density.validity_pixels,
        turning_share: density.turning_share,
        records_per_pixel: density.records_per_pixel,
        rays_per_record,
        cache_rays: cache_cost * pixels_in_image,
        bounce_rays: bounce_cost * pixels_in_image,
        cache_error,
        bounce_error,
        bounce_sampling,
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

    #[test]
    fn the_bounce_ray_count_is_the_analytic_optimum() {
        // One pixel: deviation² × cost ∝ (V_d + V_b/k)(c + q·c_b·k), least at
        // k* = √(V_b·c / (V_d·q·c_b)); the integer count is one of its neighbours.
        let costs = SampleCosts { camera: 2.0, bounce: 1.5, irradiance_share: 0.75 };
        for (direct, bounce) in [(0.01, 0.04), (0.002, 0.05), (0.03, 0.01), (0.01, 0.01)] {
            let b = best_bounce_sample(&[RelativeVariance { direct, bounce }], 4.0, costs);
            let k_star = (bounce * costs.camera / (direct * costs.irradiance_share * costs.bounce)).sqrt();
            assert!((b.rays as f64 - k_star).abs() < 1.0, "{direct} {bounce}: k = {} against k* = {k_star}", b.rays);
            assert_eq!(b.cost, 4.0 * (2.0 + 0.75 * b.rays as f64 * 1.5));
        }
        // No bounce variance: one ray; no direct variance: as many as allowed.
        let one = best_bounce_sample(&[RelativeVariance { direct: 0.01, bounce: 0.0 }], 1.0, costs);
        assert_eq!(one.rays, 1);
        let most = best_bounce_sample(&[RelativeVariance { direct: 0.0, bounce: 0.1 }], 1.0, costs);
        assert_eq!(most.rays, MAX_BOUNCE_RAYS);
    }

    #[test]
    fn sample_variance_is_unbiased() {
        assert!((variance(&[1.0, 3.0]) - 2.0).abs() < 1e-12);
        assert_eq!(variance(&[2.0; 4]), 0.0);
    }
}
