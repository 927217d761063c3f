//! Drives an integrator over the image: thread pool, pixel sampling, box filter, progress.
//! Each pixel's value depends only on its index and the sample index (counter-based random
//! numbers), so the image is the same for any thread count.
use crate::embree::enable_flush_to_zero;
use crate::film::{Aov, Film};
use crate::integrator::path;
use crate::sampler::{pixel_sample, Stream};
use crate::world::{Tracer, World};
use glam::{Vec2, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::time::Instant;

/// Which light-transport algorithm renders the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Direct light only (next-event estimation and one environment ray).
    Direct,
    /// The reference path tracer with `max_bounces` diffuse bounces.
    Path,
    /// Ward's irradiance cache for the first indirect bounce (settings in `RenderOptions::cache`).
    IrradianceCache,
}

/// Settings of one render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub integrator: IntegratorKind,
    /// Camera samples per pixel (stratified, box filter).
    pub spp: u32,
    /// Diffuse bounces after the first hit (path tracer).
    pub max_bounces: u32,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Draw a progress bar on stderr.
    pub progress: bool,
    /// Add AOV layers to the film (path/direct: `direct` = emission + direct light at the first
    /// hit, `indirect` = everything else, the buffer the irradiance cache approximates).
    pub aov: bool,
    /// Irradiance-cache settings (used by `IntegratorKind::IrradianceCache`).
    pub cache: crate::cache::CacheSettings,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            integrator: IntegratorKind::Path,
            spp: 16,
            max_bounces: 1,
            threads: 0,
            progress: false,
            aov: false,
            cache: Default::default(),
        }
    }
}

/// Errors that stop a render before it starts.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("invalid setting: {0}")]
    Setting(String),
    #[error("cannot start worker threads: {0}")]
    Threads(String),
}

/// A rendered image and what it cost.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub film: Film,
    pub rays: u64,
    pub seconds: f64,
    pub threads: usize,
    /// Integrator-specific figures for `--stats` (records, lookups, ...).
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// A rayon pool whose threads all run with flush-to-zero (Embree's request).
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, RenderError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .start_handler(|_| enable_flush_to_zero())
        .build()
        .map_err(|e| RenderError::Threads(e.to_string()))
}

/// A progress bar over `len` steps, drawn only when asked and stderr is a terminal.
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

/// Camera sample `sample` of pixel (x, y): its raster position and its random stream.
pub fn camera_sample(world: &World, x: u32, y: u32, sample: u32, spp: u32) -> (Vec2, Stream) {
    let index = (y * world.camera.width() + x) as u64;
    let mut stream = Stream::new(index, sample as u64);
    let offset = pixel_sample(sample, spp, index, &mut stream);
    (Vec2::new(x as f32, y as f32) + offset, stream)
}

/// Evaluates `radiance` for every camera sample of every pixel, in parallel over rows, and
/// averages each pixel's samples in sample order (box filter).
pub fn render_pixels<F>(world: &World, opts: &RenderOptions, radiance: F) -> Result<RenderOutput, RenderError>
where
    F: Fn(&mut Tracer, Vec2, &mut Stream) -> Vec3 + Sync,
{
    let (output, _) = render_pixel_layers(world, opts, |tracer, raster, stream| [radiance(tracer, raster, stream)])?;
    Ok(output)
}

/// Like [`render_pixels`] for `N` quantities per sample: the first is the image, all `N` are
/// returned as box-filtered buffers (for AOVs such as the indirect-only buffer).
pub fn render_pixel_layers<const N: usize, F>(
    world: &World,
    opts: &RenderOptions,
    radiance: F,
) -> Result<(RenderOutput, [Vec<Vec3>; N]), RenderError>
where
    F: Fn(&mut Tracer, Vec2, &mut Stream) -> [Vec3; N] + Sync,
{
    if opts.spp == 0 {
        return Err(RenderError::Setting("samples per pixel must be at least 1".into()));
    }
    let (w, h) = (world.camera.width(), world.camera.height());
    let pool = thread_pool(opts.threads)?;
    let bar = progress_bar(h as u64, opts.progress, "render");
    let start = Instant::now();
    let rows: Vec<(Vec<[Vec3; N]>, u64)> = pool.install(|| {
        (0..h)
            .into_par_iter()
            .map(|y| {
                let mut tracer = world.tracer();
                let row = (0..w)
                    .map(|x| {
                        let mut sum = [Vec3::ZERO; N];
                        for s in 0..opts.spp {
                            let (raster, mut stream) = camera_sample(world, x, y, s, opts.spp);
                            let values = radiance(&mut tracer, raster, &mut stream);
                            sum.iter_mut().zip(values).for_each(|(acc, v)| *acc += v);
                        }
                        sum.map(|v| v / opts.spp as f32)
                    })
                    .collect();
                bar.inc(1);
                (row, tracer.rays)
            })
            .collect()
    });
    bar.finish_and_clear();
    let rays = rows.iter().map(|(_, r)| r).sum();
    let layers: [Vec<Vec3>; N] =
        std::array::from_fn(|i| rows.iter().flat_map(|(row, _)| row.iter().map(move |v| v[i])).collect());
    let output = RenderOutput {
        film: Film::from_pixels(w, h, layers[0].clone()),
        rays,
        seconds: start.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
        extra: Default::default(),
    };
    Ok((output, layers))
}

/// Renders the image with the direct-lighting integrator or the path tracer.
pub fn render(world: &World, opts: &RenderOptions) -> Result<RenderOutput, RenderError> {
    let bounces = match opts.integrator {
        IntegratorKind::Direct => 0,
        IntegratorKind::Path => opts.max_bounces,
        IntegratorKind::IrradianceCache => return crate::integrator::irradiance::render(world, opts),
    };
    if !opts.aov {
        return render_pixels(world, opts, |tracer, raster, stream| {
            path::camera_radiance(tracer, &world.camera.ray(raster), bounces, stream)
        });
    }
    let (mut output, [_, direct, indirect]) = render_pixel_layers(world, opts, |tracer, raster, stream| {
        let split = path::camera_radiance_split(tracer, &world.camera.ray(raster), bounces, stream);
        [split.direct + split.indirect, split.direct, split.indirect]
    })?;
    output.film.layers.push(("direct".into(), Aov::Rgb(direct)));
    output.film.layers.push(("indirect".into(), Aov::Rgb(indirect)));
    Ok(output)
}
