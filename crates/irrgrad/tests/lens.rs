//! The thin-lens camera in renders: a surface on the plane of focus stays sharp, one off it
//! blurs by its circle of confusion, the light through the lens is kept, and the images are the
//! same for any thread count and tile.
mod common;
use common::*;
use glam::Vec3;
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::scene::{AreaEmission, CameraDesc, SceneDescription};
use irrgrad::tile::PixelBounds;
use irrgrad_math::sampler::Sampler;

const SIZE: u32 = 48;

/// A glowing square (radiance 1, half-size 0.5) facing the camera `distance` away along −z, on
/// black; the camera's lens of `radius` is focused at `focus`.
fn glowing_square(distance: f32, radius: f32, focus: f32) -> SceneDescription {
    let camera = CameraDesc {
        lens_radius: radius,
        focal_distance: focus,
        ..camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 30.0)
    };
    let z = -distance;
    let square =
        quad(Vec3::new(-0.5, -0.5, z), Vec3::new(0.5, -0.5, z), Vec3::new(0.5, 0.5, z), Vec3::new(-0.5, 0.5, z));
    let glow = AreaEmission { radiance: Vec3::ONE, two_sided: true, samples: 1 };
    scene(camera, (SIZE, SIZE), &[Vec3::ZERO], vec![shape(square, 0, Some(glow))], vec![])
}

/// The image's luminance (the red channel: the scene is grey).
fn render(desc: &SceneDescription, threads: usize, crop: Option<PixelBounds>) -> Vec<f32> {
    let opts = RenderOptions {
        spp: 64,
        threads,
        crop,
        sampler: Sampler { seed: 1, ..Sampler::default() },
        ..Default::default()
    };
    DirectIntegrator.render(&world(desc), &opts).expect("render").film.pixels.iter().map(|p| p.x).collect()
}

/// Pixels neither black nor fully lit: the square's blurred rim.
fn rim(image: &[f32]) -> usize {
    image.iter().filter(|&&v| v > 0.05 && v < 0.95).count()
}

#[test]
fn the_plane_of_focus_is_sharp_and_the_rest_blurs_by_its_circle_of_confusion() {
    let pinhole = render(&glowing_square(4.0, 0.0, 4.0), 2, None);
    let focused = render(&glowing_square(4.0, 0.15, 4.0), 2, None);
    let blurred = render(&glowing_square(4.0, 0.15, 1.5), 2, None);
    let total = |image: &[f32]| image.iter().map(|&v| v as f64).sum::<f64>();
    // The square spans 0.125/tan 15° of the half image, about 22 pixels; each edge crosses one
    // row or column of pixels in the pinhole image.
    assert!(rim(&pinhole) <= 4 * 24, "pinhole rim {}", rim(&pinhole));
    // In focus, the lens changes nothing but the noise.
    assert!(rim(&focused) <= rim(&pinhole) + 8, "in focus {} against {}", rim(&focused), rim(&pinhole));
    // Focused at 1.5, a point 4 away blurs to a disk of radius 0.15·(1/1.5 − 1/4) = 0.0625 on
    // the plane z = 1, which spans 2·tan 15° = 0.536 over 48 pixels: about 5.6 pixels, so the
    // rim is about 11 pixels wide all round.
    assert!(rim(&blurred) > 4 * rim(&pinhole), "blurred {} against {}", rim(&blurred), rim(&pinhole));
    // The light through the lens is the same whatever it focuses on (nothing is cut off).
    for (name, image) in [("focused", &focused), ("blurred", &blurred)] {
        let ratio = total(image) / total(&pinhole);
        assert!((ratio - 1.0).abs() < 0.03, "{name}: {ratio}");
    }
}

#[test]
fn lens_images_are_the_same_for_any_thread_count_and_tile() {
    let desc = glowing_square(4.0, 0.15, 1.5);
    let one = render(&desc, 1, None);
    assert_eq!(one, render(&desc, 2, None));
    let tile = PixelBounds { x0: 5, x1: 30, y0: 9, y1: 20 };
    let part = render(&desc, 2, Some(tile));
    let full: Vec<Vec3> = one.iter().map(|&v| Vec3::splat(v)).collect();
    let part: Vec<Vec3> = part.iter().map(|&v| Vec3::splat(v)).collect();
    assert_tile_matches(&part, &full, tile, SIZE);
}

/// The outline correction re-estimates an emitter's outline from pinhole positions; through a
/// lens the outline blurs, so no pixel takes it.
#[test]
fn a_lens_takes_no_outline_correction() {
    use irrgrad::exec::Pixel;
    use irrgrad::integrator::adaptive::EdgeMask;
    let outlined = |radius: f32| {
        let world = world(&glowing_square(4.0, radius, 1.5));
        let mask = EdgeMask::new(&world, PixelBounds::full(SIZE, SIZE), 64);
        (0..SIZE * SIZE).filter(|&i| mask.on_outline(Pixel { x: i % SIZE, y: i / SIZE })).count()
    };
    assert!(outlined(0.0) > 40, "{}", outlined(0.0));
    assert_eq!(outlined(0.15), 0);
}
