//! Pixel filters (`irrgrad::pixel_filter`): across a straight emitter edge each pixel's value
//! is the share of its filter that lies on the emitter's side, computed here from the filter's
//! formula (for filters with negative lobes, the signed share, which overshoots beside the
//! edge); the one-pixel box keeps the step sharp. The cache's pixels, made of shares the cache
//! sums itself, follow the same profile.
mod common;
use common::*;
use glam::{Vec2, Vec3};
use irrgrad::cache::CacheSettings;
use irrgrad::integrator::adaptive::AdaptiveSettings;
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::pixel_filter::PixelFilter;
use irrgrad::scene::{AreaEmission, FilterDesc, SceneDescription};
use irrgrad_math::sampler::{Sampler, SamplerKind};

const WIDTH: u32 = 32;
const HEIGHT: u32 = 4;

/// A camera square-on to an emitter of radiance 1 that covers the view on one side of the
/// vertical line x = 0 and nothing on the other (black, no lights): a pixel's value is the
/// emitter's share of its filter.
fn edge_scene(filter: FilterDesc) -> SceneDescription {
    glowing_wall(filter, 0.0, 10.0, (WIDTH, HEIGHT))
}

/// A camera at z = 3 looking square-on at an emitter of radiance 1 in the plane z = 0 that
/// spans x ∈ [−10, `right`], under `filter`, with a field of view of `fov` degrees.
fn glowing_wall(filter: FilterDesc, right: f32, fov: f32, size: (u32, u32)) -> SceneDescription {
    let glow = Some(AreaEmission { radiance: Vec3::ONE, two_sided: true, samples: 1 });
    let wall = quad(
        Vec3::new(-10.0, -10.0, 0.0),
        Vec3::new(right, -10.0, 0.0),
        Vec3::new(right, 10.0, 0.0),
        Vec3::new(-10.0, 10.0, 0.0),
    );
    let view = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, fov);
    let mut desc = scene(view, size, &[Vec3::ZERO], vec![shape(wall, 0, glow)], vec![]);
    desc.film.filter = filter;
    desc
}

/// ∫ g over [−r, r] by the midpoint rule (200,000 intervals).
fn integral(g: impl Fn(f64) -> f64, r: f64) -> f64 {
    let n = 200_000;
    let h = 2.0 * r / n as f64;
    (0..n).map(|i| g(-r + h * (i as f64 + 0.5))).sum::<f64>() * h
}

/// The share of the 1-D filter `f` on [−r, r] that lies below `t`.
fn share_below(f: &dyn Fn(f64) -> f64, r: f64, t: f64) -> f64 {
    integral(|x| if x < t { f(x) } else { 0.0 }, r) / integral(f, r)
}

/// The middle row of the edge scene under `filter`, and each column's expected value.
fn profile(filter: FilterDesc, f: &dyn Fn(f64) -> f64, r: f64) -> (Vec<f64>, Vec<f64>) {
    profile_of(&DirectIntegrator, AdaptiveSettings { edge_samples: 0 }, filter, f, r)
}

/// [`profile`] rendered by `integrator` with edge sampling `adaptive`.
fn profile_of(
    integrator: &dyn Integrator,
    adaptive: AdaptiveSettings,
    filter: FilterDesc,
    f: &dyn Fn(f64) -> f64,
    r: f64,
) -> (Vec<f64>, Vec<f64>) {
    let world = world(&edge_scene(filter));
    let edge = world.camera.project(Vec3::ZERO).expect("the edge is in view").x as f64;
    let emitter_left = world.camera.project(Vec3::new(-0.1, 0.0, 0.0)).expect("in view").x < edge as f32;
    let sampler = Sampler::of(SamplerKind::Sobol);
    let opts = RenderOptions { spp: 4096, threads: 2, sampler, adaptive, ..Default::default() };
    let film = integrator.render(&world, &opts).expect("render").film;
    let row = HEIGHT / 2;
    let got = (0..WIDTH).map(|x| film.pixels[(row * WIDTH + x) as usize].x as f64).collect();
    let expected = (0..WIDTH)
        .map(|x| {
            // The share of the pixel's filter, centred on x + ½, left of the edge.
            let left = share_below(f, r, edge - (x as f64 + 0.5));
            if emitter_left {
                left
            } else {
                1.0 - left
            }
        })
        .collect();
    (got, expected)
}

fn assert_close(what: &str, got: &[f64], expected: &[f64]) {
    for (x, (g, e)) in got.iter().zip(expected).enumerate() {
        assert!((g - e).abs() < 0.01, "{what}, column {x}: {g} against {e}\n{got:?}\n{expected:?}");
    }
}

#[test]
fn an_edge_through_each_filter_is_the_filters_share_on_its_side() {
    let (r, sigma) = (1.5, 0.5);
    let gauss =
        move |x: f64| ((-x * x / (2.0 * sigma * sigma)).exp() - (-r * r / (2.0 * sigma * sigma)).exp()).max(0.0);
    let g = FilterDesc::Gaussian { radius: Vec2::splat(r as f32), sigma: sigma as f32 };
    let (gaussian, expected) = profile(g, &gauss, r);
    assert_close("gaussian", &gaussian, &expected);
    let tent = |x: f64| (2.0 - x.abs()).max(0.0);
    let (got, expected) = profile(FilterDesc::Tent { radius: Vec2::splat(2.0) }, &tent, 2.0);
    assert_close("tent", &got, &expected);
    let (wide, expected) = profile(FilterDesc::Box { radius: Vec2::new(1.5, 0.5) }, &|_| 1.0, 1.5);
    assert_close("box of radius 1.5", &wide, &expected);
    // The one-pixel box: a step, which the Gaussian's profile is not.
    let (pixel_box, expected) = profile(FilterDesc::default(), &|_| 1.0, 0.5);
    assert_close("one-pixel box", &pixel_box, &expected);
    let apart = pixel_box.iter().zip(&gaussian).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(apart > 0.1, "the Gaussian's edge is as sharp as the box's: {apart}");
}

/// Mitchell and Netravali's cubic (1988, eq. 8) with support [−2, 2].
fn cubic(x: f64, b: f64, c: f64) -> f64 {
    let x = x.abs();
    let p = if x < 1.0 {
        (12.0 - 9.0 * b - 6.0 * c) * x.powi(3) + (-18.0 + 12.0 * b + 6.0 * c) * x * x + 6.0 - 2.0 * b
    } else if x < 2.0 {
        (-b - 6.0 * c) * x.powi(3) + (6.0 * b + 30.0 * c) * x * x - (12.0 * b + 48.0 * c) * x + 8.0 * b + 24.0 * c
    } else {
        0.0
    };
    p / 6.0
}

/// sinc(x)·sinc(x/τ), sinc(t) = sin(πt)/(πt).
fn lanczos(x: f64, tau: f64) -> f64 {
    let s = |t: f64| if t == 0.0 { 1.0 } else { (std::f64::consts::PI * t).sin() / (std::f64::consts::PI * t) };
    s(x) * s(x / tau)
}

/// Offsets from the centre along x of `n` evenly spread u (y fixed at ½).
fn offsets(filter: &PixelFilter, n: usize) -> Vec<f64> {
    (0..n).map(|i| filter.offset(Vec2::new((i as f32 + 0.5) / n as f32, 0.5)).x as f64 - 0.5).collect()
}

/// The mean of x² over [−r, r] weighted by `f`.
fn second_moment(f: impl Fn(f64) -> f64, r: f64) -> f64 {
    integral(|x| f(x) * x * x, r) / integral(&f, r)
}

#[test]
fn the_pixel_box_returns_its_offsets_unchanged() {
    let f = PixelFilter::new(&FilterDesc::default());
    for u in [Vec2::ZERO, Vec2::new(0.25, 0.75), Vec2::new(0.999_999, 0.1)] {
        assert_eq!(f.offset(u), u);
    }
}

/// Drawn offsets have the filter's spread (its second moment) and stay within its radius;
/// equal-mass quantiles are monotone and symmetric about the centre.
#[test]
fn offsets_are_distributed_as_the_filter() {
    let (r, sigma) = (1.5f64, 0.5f64);
    let gauss =
        move |x: f64| ((-x * x / (2.0 * sigma * sigma)).exp() - (-r * r / (2.0 * sigma * sigma)).exp()).max(0.0);
    /// A filter, its formula along one axis and its radius.
    type Case = (FilterDesc, Box<dyn Fn(f64) -> f64>, f64);
    let cases: [Case; 3] = [
        (FilterDesc::Gaussian { radius: Vec2::splat(1.5), sigma: 0.5 }, Box::new(gauss), 1.5),
        (FilterDesc::Tent { radius: Vec2::splat(2.0) }, Box::new(|x: f64| (2.0 - x.abs()).max(0.0)), 2.0),
        (FilterDesc::Box { radius: Vec2::splat(1.0) }, Box::new(|_| 1.0), 1.0),
    ];
    for (desc, f, radius) in cases {
        let drawn = offsets(&PixelFilter::new(&desc), 20_000);
        let moment = drawn.iter().map(|x| x * x).sum::<f64>() / drawn.len() as f64;
        let expected = second_moment(f, radius);
        assert!((moment / expected - 1.0).abs() < 2e-3, "{desc:?}: {moment} against {expected}");
        assert!(drawn.iter().all(|x| x.abs() <= radius + 1e-5), "{desc:?}");
        assert!(drawn.windows(2).all(|w| w[0] <= w[1]), "{desc:?}: not monotone");
        let n = drawn.len();
        assert!((0..n / 2).all(|i| (drawn[i] + drawn[n - 1 - i]).abs() < 1e-4), "{desc:?}: not symmetric");
    }
}

/// A σ that is wrong by 5 % is seen: the moment check is tight enough to fail.
#[test]
fn a_wrong_gaussian_width_is_seen() {
    let drawn = offsets(&PixelFilter::new(&FilterDesc::Gaussian { radius: Vec2::splat(1.5), sigma: 0.525 }), 20_000);
    let moment = drawn.iter().map(|x| x * x).sum::<f64>() / drawn.len() as f64;
    let g = |x: f64| ((-x * x / 0.5).exp() - (-1.5f64 * 1.5 / 0.5).exp()).max(0.0);
    assert!((moment / second_moment(g, 1.5) - 1.0).abs() > 0.02);
}

/// Positive filters weigh every sample 1 and take the plain mean; a signed filter takes the
/// weighted mean, and where few samples' signs nearly cancel, its positive samples alone.
#[test]
fn a_pixel_is_the_weighted_mean_unless_its_signs_nearly_cancel() {
    use irrgrad::pixel_filter::PixelMean;
    let gaussian = PixelFilter::new(&FilterDesc::Gaussian { radius: Vec2::splat(1.5), sigma: 0.5 });
    assert!(!gaussian.is_signed());
    assert_eq!(gaussian.weight_at(Vec2::new(-0.7, 1.9)), 1.0);
    assert_eq!(gaussian.pixel_mean(16, 0), PixelMean::Plain(16));
    let mitchell = PixelFilter::new(&FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: 1.0 / 3.0, c: 1.0 / 3.0 });
    assert_eq!(mitchell.weight_at(Vec2::splat(0.5)), 1.0);
    // Between 1.5 and 2 pixels from the centre along x only, the cubic is negative.
    assert_eq!(mitchell.weight_at(Vec2::new(0.5 + 1.8, 0.5)), -1.0);
    assert_eq!(mitchell.weight_at(Vec2::new(0.5 + 1.8, 0.5 - 1.8)), 1.0);
    assert_eq!(mitchell.pixel_mean(7, 1), PixelMean::Weighted(6.0));
    let (plus, minus) = (Vec3::splat(7.0), Vec3::splat(1.0));
    assert_eq!(mitchell.pixel_mean(7, 1).of(plus, minus), Vec3::ONE);
    // Two and two: the weighted mean would divide by zero; the positive two make the pixel.
    assert_eq!(mitchell.pixel_mean(2, 2), PixelMean::Positive(2.0));
    assert_eq!(mitchell.pixel_mean(2, 2).of(Vec3::splat(2.0), Vec3::splat(2.0)), Vec3::ONE);
    assert_eq!(mitchell.pixel_mean(0, 1), PixelMean::Negative(1.0));
    // The bound is half the expected weight sum n·∫f/∫|f|: 3 − 2 = 1 of 5 is below 5/(2·1.14).
    assert_eq!(mitchell.pixel_mean(3, 2), PixelMean::Positive(3.0));
    for (p, n) in [(7, 1), (2, 2), (3, 2), (0, 3), (40, 9)] {
        let mean = mitchell.pixel_mean(p, n);
        let sum = p as f32 * mean.share(1.0) + n as f32 * mean.share(-1.0);
        assert!((sum - 1.0).abs() < 1e-6, "{p}+{n}: {mean:?} shares sum to {sum}");
    }
}

/// The share of pixels made from their positive samples alone, counted over an image's camera
/// samples, against the binomial law `positive_part_share` states (and `irrgrad render` warns
/// with): the stratified samples fall back no more often than independent signs would, and
/// about as often.
#[test]
fn pixels_fall_back_about_as_often_as_the_binomial_law_says() {
    use irrgrad::exec::{camera_sample, Pixel, PixelSample};
    use irrgrad::pixel_filter::PixelMean;
    let cases = [
        (FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: 1.0 / 3.0, c: 1.0 / 3.0 }, 4),
        (FilterDesc::LanczosSinc { radius: Vec2::splat(4.0), tau: 3.0 }, 16),
    ];
    for (filter, spp) in cases {
        let world = world(&glowing_wall(filter, 10.0, 40.0, (96, 96)));
        let sampler = Sampler::of(SamplerKind::Sobol);
        let mut fallen = 0;
        for y in 0..96 {
            for x in 0..96 {
                let pixel = Pixel { x, y };
                let negative = (0..spp)
                    .filter(|&index| {
                        let (raster, _) = camera_sample(&world, sampler, PixelSample { pixel, index, spp });
                        world.pixel_filter.weight_at(raster - pixel.corner()) < 0.0
                    })
                    .count() as u32;
                if !matches!(world.pixel_filter.pixel_mean(spp - negative, negative), PixelMean::Weighted(_)) {
                    fallen += 1;
                }
            }
        }
        let counted = fallen as f64 / (96.0 * 96.0);
        let law = world.pixel_filter.positive_part_share(spp);
        eprintln!("{filter:?} at {spp} spp: {counted:.4} of the pixels fall back, the binomial law says {law:.4}");
        assert!(counted <= law * 1.1 + 0.002 && counted >= law * 0.3, "{filter:?}: {counted} against {law}");
    }
}

/// A flat field stays flat at any sample count: under Mitchell's cubic and the Lanczos sinc
/// (a quarter of its samples weigh −1) every pixel of an emitter that fills the view reads its
/// radiance at 1, 2 and 4 spp, with the cache too. (The weighted mean alone would leave the
/// pixels whose signs cancel black or wildly bright.)
#[test]
fn a_flat_field_stays_flat_at_few_samples_under_a_signed_filter() {
    let filters = [
        FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: 1.0 / 3.0, c: 1.0 / 3.0 },
        FilterDesc::LanczosSinc { radius: Vec2::splat(4.0), tau: 3.0 },
    ];
    let cache = IrradianceCacheIntegrator::new(CacheSettings::default());
    for filter in filters {
        let world = world(&glowing_wall(filter, 10.0, 40.0, (24, 24)));
        for spp in [1, 2, 4] {
            let opts = RenderOptions { spp, threads: 2, ..Default::default() };
            for (name, integrator) in [("direct", &DirectIntegrator as &dyn Integrator), ("cache", &cache)] {
                let film = integrator.render(&world, &opts).expect("render").film;
                let worst = film.pixels.iter().map(|p| (p.x - 1.0).abs()).fold(0.0f32, f32::max);
                assert!(worst < 1e-5, "{filter:?}, {name}, {spp} spp: a pixel is off by {worst}");
            }
        }
    }
}

#[test]
fn radii_apply_per_axis() {
    let f = PixelFilter::new(&FilterDesc::Box { radius: Vec2::new(1.0, 2.0) });
    assert_eq!(f.offset(Vec2::ZERO), Vec2::new(-0.5, -1.5));
}

/// Filters with negative lobes: offsets are drawn from |f| (its second moment), the signs
/// they carry are f's, their weighted mean distance Σ w |x| / Σ w is f's own, and the mass ratio
/// ∫|f|·∫|f| / (∫f·∫f) over the plane is the formula's.
#[test]
fn signed_filters_draw_from_their_magnitude_and_weigh_by_their_sign() {
    /// A filter, its formula along one axis and its radius.
    type Case = (FilterDesc, Box<dyn Fn(f64) -> f64>, f64);
    let third = 1.0 / 3.0;
    let cases: [Case; 4] = [
        (
            FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: third as f32, c: third as f32 },
            Box::new(move |x| cubic(x, third, third)),
            2.0,
        ),
        // Catmull-Rom (B 0, C ½) stretched to radius 1.5: its lobes are deeper.
        (
            FilterDesc::Mitchell { radius: Vec2::splat(1.5), b: 0.0, c: 0.5 },
            Box::new(|x| cubic(x * 2.0 / 1.5, 0.0, 0.5)),
            1.5,
        ),
        (FilterDesc::LanczosSinc { radius: Vec2::splat(3.0), tau: 3.0 }, Box::new(|x| lanczos(x, 3.0)), 3.0),
        (FilterDesc::LanczosSinc { radius: Vec2::splat(2.0), tau: 1.5 }, Box::new(|x| lanczos(x, 1.5)), 2.0),
    ];
    for (desc, f, radius) in cases {
        let filter = PixelFilter::new(&desc);
        assert!(filter.is_signed(), "{desc:?}");
        let drawn = offsets(&filter, 40_000);
        let moment = drawn.iter().map(|x| x * x).sum::<f64>() / drawn.len() as f64;
        let expected = second_moment(|x| f(x).abs(), radius);
        assert!((moment / expected - 1.0).abs() < 2e-3, "{desc:?}: |f| moment {moment} against {expected}");
        assert!(drawn.iter().all(|x| x.abs() <= radius + 1e-5), "{desc:?}");
        let sign = |x: f64| filter.weight_at(Vec2::new(x as f32 + 0.5, 0.5)) as f64;
        // The sign agrees with f's wherever f is not within rounding of a zero crossing.
        for x in drawn.iter().filter(|x| f(**x).abs() > 1e-4) {
            assert_eq!(sign(*x), f(*x).signum() * f(0.0).signum(), "{desc:?} at {x}");
        }
        let weights: f64 = drawn.iter().map(|x| sign(*x)).sum();
        // The mean distance from the centre (Catmull-Rom's second moment is zero).
        let weighted = drawn.iter().map(|x| sign(*x) * x.abs()).sum::<f64>() / weights;
        let (absolute, signed) = (integral(|x| f(x).abs(), radius), integral(&f, radius));
        let own = integral(|x| f(x) * x.abs(), radius) / signed;
        assert!((weighted / own - 1.0).abs() < 5e-3, "{desc:?}: weighted mean distance {weighted} against {own}");
        let ratio = (absolute / signed).powi(2);
        assert!(
            (filter.mass_ratio() as f64 / ratio - 1.0).abs() < 1e-4,
            "{desc:?}: {} against {ratio}",
            filter.mass_ratio()
        );
        assert!(ratio > 1.01, "{desc:?}: no negative lobes to test ({ratio})");
    }
}

/// Filters with negative lobes ring at the edge: the pixels beside it overshoot 1 and
/// undershoot 0 by the filter's signed share, which a positive filter never does.
#[test]
fn an_edge_through_a_filter_with_negative_lobes_rings_by_its_signed_share() {
    let third = 1.0 / 3.0;
    let mitchell = FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: third as f32, c: third as f32 };
    let (got, expected) = profile(mitchell, &|x| cubic(x, third, third), 2.0);
    assert_close("mitchell", &got, &expected);
    let catmull_rom = FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: 0.0, c: 0.5 };
    let (got, expected) = profile(catmull_rom, &|x| cubic(x, 0.0, 0.5), 2.0);
    assert_close("catmull-rom", &got, &expected);
    let overshoot = got.iter().fold(0.0f64, |m, v| m.max(*v)) - 1.0;
    let undershoot = got.iter().fold(0.0f64, |m, v| m.min(*v));
    assert!(overshoot > 0.01 && undershoot < -0.01, "catmull-rom does not ring: {got:?}");
    let sinc = FilterDesc::LanczosSinc { radius: Vec2::splat(3.0), tau: 3.0 };
    let (got, expected) = profile(sinc, &|x| lanczos(x, 3.0), 3.0);
    assert_close("lanczos sinc", &got, &expected);
}

/// The cache's pixels under a signed filter: the emitter it sees directly, with the edge
/// pixels supersampled and the emitter's outline re-estimated (both weigh their positions by
/// the filter's sign), follows the same signed profile.
#[test]
fn the_cache_and_the_edge_sampling_follow_a_signed_filter() {
    let cache = IrradianceCacheIntegrator::new(CacheSettings::default());
    let catmull_rom = FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: 0.0, c: 0.5 };
    let f = |x: f64| cubic(x, 0.0, 0.5);
    let (got, expected) = profile_of(&cache, AdaptiveSettings::default(), catmull_rom, &f, 2.0);
    assert_close("cache, catmull-rom", &got, &expected);
    let (got, expected) = profile_of(&DirectIntegrator, AdaptiveSettings::default(), catmull_rom, &f, 2.0);
    assert_close("direct with edge sampling, catmull-rom", &got, &expected);
}

/// Samples that fall outside their pixel still belong to it alone: under a Gaussian and under
/// Mitchell's cubic (whose weights are signed) the image is the same for one and two threads
/// and a crop tile holds the full render's pixels.
#[test]
fn a_filtered_image_is_the_same_for_any_thread_count_and_any_tile() {
    use irrgrad::tile::PixelBounds;
    let filters = [
        FilterDesc::Gaussian { radius: Vec2::splat(2.0), sigma: 0.5 },
        FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: 1.0 / 3.0, c: 1.0 / 3.0 },
    ];
    for filter in filters {
        let world = world(&edge_scene(filter));
        let opts =
            |threads: usize, crop: Option<PixelBounds>| RenderOptions { spp: 8, threads, crop, ..Default::default() };
        let one = DirectIntegrator.render(&world, &opts(1, None)).expect("render").film;
        let two = DirectIntegrator.render(&world, &opts(2, None)).expect("render").film;
        assert_eq!(one.pixels, two.pixels, "{filter:?}");
        let tile = PixelBounds { x0: 13, x1: 19, y0: 1, y1: 3 };
        let part = DirectIntegrator.render(&world, &opts(2, Some(tile))).expect("render").film;
        assert_tile_matches(&part.pixels, &one.pixels, tile, WIDTH);
    }
}

/// The cache under Mitchell's cubic, in a lit room where it gathers and interpolates: one
/// thread and two give the same image (tiles are the farm's: `irrgrad-cli/tests/farm.rs`).
#[test]
fn a_cached_image_under_a_signed_filter_is_the_same_for_any_thread_count() {
    let mut desc = writeup_scene((48, 36));
    desc.film.filter = FilterDesc::Mitchell { radius: Vec2::splat(2.0), b: 1.0 / 3.0, c: 1.0 / 3.0 };
    let world = world(&desc);
    let cache = IrradianceCacheIntegrator::new(CacheSettings::default());
    let opts = |threads: usize| RenderOptions { spp: 4, threads, ..Default::default() };
    let one = cache.render(&world, &opts(1)).expect("render").film;
    let two = cache.render(&world, &opts(2)).expect("render").film;
    assert_eq!(one.pixels, two.pixels);
    assert!(one.pixels.iter().all(|p| p.is_finite()));
}
