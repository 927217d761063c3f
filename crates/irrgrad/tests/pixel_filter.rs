//! Pixel filters (`irrgrad::pixel_filter`): across a straight emitter edge each pixel's value
//! is the share of its filter that lies on the emitter's side, computed here from the filter's
//! formula; the one-pixel box keeps the step sharp.
mod common;
use common::*;
use glam::{Vec2, Vec3};
use irrgrad::integrator::adaptive::AdaptiveSettings;
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::scene::{AreaEmission, FilterDesc, SceneDescription};
use irrgrad_math::sampler::{Sampler, SamplerKind};

const WIDTH: u32 = 32;
const HEIGHT: u32 = 4;

/// A camera square-on to an emitter of radiance 1 that covers the view on one side of the
/// vertical line x = 0 and nothing on the other (black, no lights): a pixel's value is the
/// emitter's share of its filter.
fn edge_scene(filter: FilterDesc) -> SceneDescription {
    let glow = Some(AreaEmission { radiance: Vec3::ONE, two_sided: true, samples: 1 });
    let half = quad(
        Vec3::new(-10.0, -10.0, 0.0),
        Vec3::new(0.0, -10.0, 0.0),
        Vec3::new(0.0, 10.0, 0.0),
        Vec3::new(-10.0, 10.0, 0.0),
    );
    let mut desc = scene(
        camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 10.0),
        (WIDTH, HEIGHT),
        &[Vec3::ZERO],
        vec![shape(half, 0, glow)],
        vec![],
    );
    desc.film.filter = filter;
    desc
}

/// Midpoint-rule share of the 1-D filter `f` on [−r, r] that lies below `t`.
fn share_below(f: &dyn Fn(f64) -> f64, r: f64, t: f64) -> f64 {
    let n = 100_000;
    let h = 2.0 * r / n as f64;
    let (mut below, mut all) = (0.0, 0.0);
    for i in 0..n {
        let x = -r + h * (i as f64 + 0.5);
        all += f(x);
        if x < t {
            below += f(x);
        }
    }
    below / all
}

/// The middle row of the edge scene under `filter`, and each column's expected value.
fn profile(filter: FilterDesc, f: &dyn Fn(f64) -> f64, r: f64) -> (Vec<f64>, Vec<f64>) {
    let world = world(&edge_scene(filter));
    let edge = world.camera.project(Vec3::ZERO).expect("the edge is in view").x as f64;
    let emitter_left = world.camera.project(Vec3::new(-0.1, 0.0, 0.0)).expect("in view").x < edge as f32;
    let sampler = Sampler::of(SamplerKind::Sobol);
    let opts = RenderOptions {
        spp: 1024,
        threads: 2,
        sampler,
        adaptive: AdaptiveSettings { edge_samples: 0 },
        ..Default::default()
    };
    let film = DirectIntegrator.render(&world, &opts).expect("render").film;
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

/// Samples that fall outside their pixel still belong to it alone: under a Gaussian the image
/// is the same for one and two threads and a crop tile holds the full render's pixels.
#[test]
fn a_filtered_image_is_the_same_for_any_thread_count_and_any_tile() {
    use irrgrad::tile::PixelBounds;
    let world = world(&edge_scene(FilterDesc::Gaussian { radius: Vec2::splat(2.0), sigma: 0.5 }));
    let opts =
        |threads: usize, crop: Option<PixelBounds>| RenderOptions { spp: 8, threads, crop, ..Default::default() };
    let one = DirectIntegrator.render(&world, &opts(1, None)).expect("render").film;
    let two = DirectIntegrator.render(&world, &opts(2, None)).expect("render").film;
    assert_eq!(one.pixels, two.pixels);
    let tile = PixelBounds { x0: 13, x1: 19, y0: 1, y1: 3 };
    let part = DirectIntegrator.render(&world, &opts(2, Some(tile))).expect("render").film;
    assert_tile_matches(&part.pixels, &one.pixels, tile, WIDTH);
}
