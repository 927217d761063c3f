//! How pixels are scheduled, apart from what is integrated (tray_rust's `exec`): the thread
//! pool, camera samples, the box-filtered pixel driver, the progress bar, and the spinning
//! helper [`crew`] that splits one small job over every thread.
//!
//! Each camera sample's random numbers are a pure function of (pixel, sample) — Sobol or hash
//! numbers, as the [`Sampler`] says — so the image is the same for any thread count.
pub mod crew;
pub mod edges;

use crate::embree::enable_flush_to_zero;
use crate::tile::PixelBounds;
use crate::world::{Tracer, World};
use edges::{outline_correction, outline_positions};
use glam::{Vec2, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use irrgrad_math::sampler::{Sampler, Stream};
use rayon::prelude::*;
use std::time::Instant;

/// The worker threads could not be started.
#[derive(Debug, thiserror::Error)]
#[error("cannot start worker threads: {0}")]
pub struct ThreadError(#[from] rayon::ThreadPoolBuildError);

/// A rayon pool whose threads all run with flush-to-zero (Embree's request); 0 = all cores.
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, ThreadError> {
    Ok(rayon::ThreadPoolBuilder::new().num_threads(threads).start_handler(|_| enable_flush_to_zero()).build()?)
}

/// A progress bar over `len` steps, drawn only when asked and stderr is a terminal (not in CI).
pub fn progress_bar(len: u64, enabled: bool, message: &str) -> ProgressBar {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() || std::env::var_os("CI").is_some() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} rows {elapsed_precise} eta {eta}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(message.to_string());
    bar
}

/// Camera sample `sample` of `spp` of pixel (x, y): its raster position and its random stream
/// (domain: the pixel index; dimensions 0–1: the sub-pixel position, see [`irrgrad_math::sampler`]).
pub fn camera_sample(world: &World, sampler: Sampler, x: u32, y: u32, sample: u32, spp: u32) -> (Vec2, Stream) {
    camera_sample_of(world, sampler, false, x, y, sample, spp)
}

/// [`camera_sample`]; with `joint`, the sub-pixel position is one pair of a 4-D point whose
/// other pair is the integrator's first bounce ([`Stream::pixel2`], the path tracer's layout).
pub fn camera_sample_of(
    world: &World,
    sampler: Sampler,
    joint: bool,
    x: u32,
    y: u32,
    sample: u32,
    spp: u32,
) -> (Vec2, Stream) {
    let index = y * world.camera.width() + x;
    let mut stream = sampler.stream(index as u64, sample as u64);
    let offset = if joint { stream.pixel2(spp, index) } else { stream.stratified2(spp, index) };
    (Vec2::new(x as f32, y as f32) + offset, stream)
}

/// Box-filtered buffers of a pixel run: `layers[0]` is the image.
#[derive(Clone, Debug)]
pub struct PixelRun {
    pub layers: Vec<Vec<Vec3>>,
    pub rays: u64,
    pub seconds: f64,
    pub threads: usize,
}

/// Evaluates `sample` for every camera sample of every pixel in `bounds` (a crop of the image,
/// or all of it; sub-pixel positions as [`camera_sample_of`] draws them with `joint`), in
/// parallel over rows on `threads` threads, and averages each pixel's samples in sample order
/// (box filter). Edge pixels ([`edges::EdgeMask`]) take [`edges::edge_spp`] samples instead of
/// `spp`; pixels an emitter's outline crosses add the mean-zero [`outline_correction`] to the
/// image's value of each sample. `sample` writes `layers` values per sample (the first is the
/// image); the buffers are `bounds`' pixels, row-major. A pixel's samples do not depend on the
/// bounds, so tiles put together are the full image.
#[allow(clippy::too_many_arguments)]
pub fn render_pixels<F>(
    world: &World,
    sampler: Sampler,
    joint: bool,
    spp: u32,
    threads: usize,
    layers: usize,
    progress: bool,
    bounds: PixelBounds,
    sample: F,
) -> Result<PixelRun, ThreadError>
where
    F: Fn(&mut Tracer, Vec2, &mut Stream, &mut [Vec3]) + Sync,
{
    let pool = thread_pool(threads)?;
    let bar = progress_bar(bounds.height() as u64, progress, "render");
    let start = Instant::now();
    let rows: Vec<(Vec<Vec3>, u64)> = pool.install(|| {
        let mask = edges::EdgeMask::new(world, bounds, sampler.edge_samples);
        (bounds.y0..bounds.y1)
            .into_par_iter()
            .map(|y| {
                let mut tracer = world.tracer();
                let mut row = vec![Vec3::ZERO; bounds.width() as usize * layers];
                let mut values = vec![Vec3::ZERO; layers];
                for (x, sum) in (bounds.x0..bounds.x1).zip(row.chunks_exact_mut(layers)) {
                    let n = mask.samples(x, y, spp);
                    let outline = if mask.on_outline(x, y) { outline_positions(n) } else { 0 };
                    tracer.pixel_lights.begin_pixel();
                    tracer.supersampled_pixel = n > spp;
                    for s in 0..n {
                        let (raster, mut stream) = camera_sample_of(world, sampler, joint, x, y, s, n);
                        values.fill(Vec3::ZERO);
                        sample(&mut tracer, raster, &mut stream, &mut values);
                        if outline > 1 {
                            values[0] += outline_correction(&mut tracer, sampler, (x, y), s, outline, raster);
                        }
                        sum.iter_mut().zip(&values).for_each(|(acc, v)| *acc += *v);
                    }
                    tracer.supersampled_pixel = false;
                    tracer.pixel_lights.end_pixel();
                    sum.iter_mut().for_each(|v| *v /= n as f32);
                }
                bar.inc(1);
                (row, tracer.rays)
            })
            .collect()
    });
    bar.finish_and_clear();
    let rays = rows.iter().map(|(_, r)| r).sum();
    let layers = (0..layers)
        .map(|i| rows.iter().flat_map(|(row, _)| row.chunks_exact(layers).map(move |v| v[i])).collect())
        .collect();
    Ok(PixelRun { layers, rays, seconds: start.elapsed().as_secs_f64(), threads: pool.current_num_threads() })
}
