//! How pixels are scheduled, apart from what is integrated (tray_rust's `exec`): the thread
//! pool, camera samples, the pixel driver ([`render_pixels`]: rows, each pixel's
//! sample loop), the progress bar, and the spinning helper [`crew`] that splits one small job
//! over every thread. How many samples a pixel takes and what each is worth is the integrating
//! side's ([`PixelEstimator`]; the renderer's is the adaptive sampling component,
//! `integrator::adaptive`).
//!
//! Each camera sample's random numbers are a pure function of (pixel, sample) — Sobol or hash
//! numbers, as the [`Sampler`] says — so the image is the same for any thread count.
pub mod crew;

use crate::embree::{enable_flush_to_zero, Ray};
use crate::tile::PixelBounds;
use crate::world::{Tracer, World};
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

/// A pixel of the image, by its column `x` and row `y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Pixel {
    pub x: u32,
    pub y: u32,
}

impl Pixel {
    /// The pixel of row-major index `index` in an image `width` pixels wide.
    pub fn of_index(index: u32, width: u32) -> Pixel {
        Pixel { x: index % width, y: index / width }
    }

    /// Its row-major index in an image `width` pixels wide (the domain of its streams).
    pub fn index(self, width: u32) -> u32 {
        self.y * width + self.x
    }

    /// The raster position of its top-left corner.
    pub fn corner(self) -> Vec2 {
        Vec2::new(self.x as f32, self.y as f32)
    }
}

/// Camera sample `index` of the `spp` samples of `pixel`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelSample {
    pub pixel: Pixel,
    pub index: u32,
    pub spp: u32,
}

/// Camera sample `sample` of `pixel`: its raster position and its random stream (domain: the
/// pixel index; dimensions 0–1: the sub-pixel position, see [`irrgrad_math::sampler`]).
pub fn camera_sample(world: &World, sampler: Sampler, sample: PixelSample) -> (Vec2, Stream) {
    camera_sample_of(world, sampler, false, sample)
}

/// [`camera_sample`]; with `joint`, the sub-pixel position is one pair of a 4-D point whose
/// other pair is the integrator's first bounce ([`Stream::pixel2`], the path tracer's layout).
pub fn camera_sample_of(world: &World, sampler: Sampler, joint: bool, sample: PixelSample) -> (Vec2, Stream) {
    let PixelSample { pixel, index: s, spp } = sample;
    let index = pixel.index(world.camera.width());
    let mut stream = sampler.stream(index as u64, s as u64);
    let offset = if joint { stream.pixel2(spp, index) } else { stream.stratified2(spp, index) };
    (pixel.corner() + world.pixel_filter.offset(offset), stream)
}

/// The side pair ([`Stream::side2`]) a camera sample's point on the lens comes from.
const LENS_PAIR: u64 = 0;

/// The ray of the camera sample at `raster` whose numbers `stream` draws: the pinhole ray, or
/// for a camera with a lens the ray from the lens point of the sample's own side pair, which
/// leaves the stream's dimensions as they are (so a pinhole camera's samples keep theirs).
pub fn camera_ray(world: &World, raster: Vec2, stream: &Stream) -> Ray {
    if world.camera.has_lens() {
        world.camera.lens_ray(raster, stream.side2(LENS_PAIR))
    } else {
        world.camera.ray(raster)
    }
}

/// Filtered buffers of a pixel run: `layers[0]` is the image.
#[derive(Clone, Debug)]
pub struct PixelRun {
    pub layers: Vec<Vec<Vec3>>,
    pub rays: u64,
    pub seconds: f64,
    pub threads: usize,
}

/// What [`render_pixels`] runs: the pixels, their samples and the threads.
#[derive(Clone, Copy, Debug)]
pub struct PixelJob {
    /// How every random number is drawn.
    pub sampler: Sampler,
    /// Sub-pixel positions as [`camera_sample_of`] draws them with `joint`.
    pub joint: bool,
    /// Camera samples per pixel (the estimator may ask more of a pixel).
    pub spp: u32,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Values each sample writes (the first is the image).
    pub layers: usize,
    /// Draw a progress bar on stderr.
    pub progress: bool,
    /// A crop of the image, or all of it.
    pub bounds: PixelBounds,
}

/// The integrating side of [`render_pixels`]: how many camera samples each pixel takes and what
/// one sample is worth. `State` is what one thread keeps from pixel to pixel.
pub trait PixelEstimator: Sync {
    type State;
    /// A new thread's state.
    fn thread_state(&self) -> Self::State;
    /// Opens `pixel` of a `spp` render on `state`; returns the camera samples it takes.
    fn begin_pixel(&self, state: &mut Self::State, pixel: Pixel, spp: u32) -> u32;
    /// The value of camera sample `sample` (raster position `raster`, stream `stream` as the
    /// driver drew them) into `values` (zeroed; `layers` long).
    fn sample(
        &self,
        tracer: &mut Tracer,
        state: &mut Self::State,
        sample: PixelSample,
        raster: Vec2,
        stream: &mut Stream,
        values: &mut [Vec3],
    );
    /// The pixel's samples are done.
    fn end_pixel(&self, state: &mut Self::State);
}

/// Evaluates every camera sample of every pixel of `job.bounds` (a crop of the image, or all
/// of it) with the estimator `make` returns (made on the pool: it may trace in parallel), in
/// parallel over rows on `job.threads` threads, and averages each pixel's samples in sample
/// order, each weighted by its filter weight ([`crate::pixel_filter::PixelFilter::weight_at`])
/// after the film's clamp ([`crate::sample_clamp::SampleClamp`]).
/// A pixel takes the samples [`PixelEstimator::begin_pixel`] says; the buffers are the bounds'
/// pixels, row-major. A pixel's samples do not depend on the bounds,
/// so tiles put together are the full image.
pub fn render_pixels<E, M>(world: &World, job: PixelJob, make: M) -> Result<PixelRun, ThreadError>
where
    E: PixelEstimator,
    M: FnOnce() -> E + Send,
{
    let PixelJob { sampler, joint, spp, threads, layers, progress, bounds } = job;
    let pool = thread_pool(threads)?;
    let bar = progress_bar(bounds.height() as u64, progress, "render");
    let start = Instant::now();
    let rows: Vec<(Vec<Vec3>, u64)> = pool.install(|| {
        let estimator = make();
        (bounds.y0..bounds.y1)
            .into_par_iter()
            .map(|y| {
                let mut tracer = world.tracer();
                let mut state = estimator.thread_state();
                let mut row = vec![Vec3::ZERO; bounds.width() as usize * layers];
                let mut values = vec![Vec3::ZERO; layers];
                // The sums of the samples of weight −1 (a filter with negative lobes).
                let mut minus = vec![Vec3::ZERO; layers];
                let (filter, clamp) = (&world.pixel_filter, &world.sample_clamp);
                for (x, sum) in (bounds.x0..bounds.x1).zip(row.chunks_exact_mut(layers)) {
                    let pixel = Pixel { x, y };
                    let n = estimator.begin_pixel(&mut state, pixel, spp);
                    let (mut positive, mut negative) = (0u32, 0u32);
                    minus.fill(Vec3::ZERO);
                    for s in 0..n {
                        let sample = PixelSample { pixel, index: s, spp: n };
                        let (raster, mut stream) = camera_sample_of(world, sampler, joint, sample);
                        values.fill(Vec3::ZERO);
                        estimator.sample(&mut tracer, &mut state, sample, raster, &mut stream, &mut values);
                        // The film's clamp scales every layer alike, so the parts still sum to
                        // the image.
                        let f = clamp.factor(values[0]);
                        if f != 1.0 {
                            values.iter_mut().for_each(|v| *v *= f);
                        }
                        let into = if filter.weight_at(raster - pixel.corner()) < 0.0 {
                            negative += 1;
                            &mut minus[..]
                        } else {
                            positive += 1;
                            &mut *sum
                        };
                        into.iter_mut().zip(&values).for_each(|(acc, v)| *acc += *v);
                    }
                    estimator.end_pixel(&mut state);
                    let mean = filter.pixel_mean(positive, negative);
                    sum.iter_mut().zip(&minus).for_each(|(v, m)| *v = mean.of(*v, *m));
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
