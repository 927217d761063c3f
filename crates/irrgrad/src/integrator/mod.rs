//! Integrators: what turns a world into an image.
//!
//! The shape is pbrt-v4's: [`Integrator`] renders a world into a film; a per-pixel integrator
//! implements [`PixelIntegrator::li`] (pbrt's `RayIntegrator::Li`) and gets the shared pixel
//! driver ([`crate::exec::render_pixels`]: threads, camera samples, pixel filter, progress, with
//! the adaptive sampling of [`adaptive`]: edge samples, outline correction, per-pixel state) for
//! free; a multi-pass integrator (the irradiance cache) implements [`Integrator::render`]
//! itself. [`create`] is the one factory (pbrt's `Integrator::Create`): it maps a kind plus the
//! scene's parameters and the command line's values to an integrator, and names every
//! parameter the integrator did not read (pbrt's `ReportUnused`).
//!
//! Adding a per-pixel integrator is one file with a `PixelIntegrator` and a `create`, plus its
//! `mod` line and one line in the `integrators!` table; `brute_force.rs` was added that way.
pub mod adaptive;
pub mod brute_force;
pub mod direct;
pub mod irradiance_cache;
pub mod next_event;
pub mod path;
pub mod pixel_state;
pub mod transport;

use crate::embree::Ray;
use crate::exec::{camera_ray, PixelJob, ThreadError};
use crate::film::{Aov, Film, OutputError};
use crate::scene::IntegratorDesc;
use crate::tile::PixelBounds;
use crate::world::{Tracer, World};
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::{Sampler, Stream};
use irrgrad_math::settings::{Choice, Parameters, SettingError, Spec};
use pixel_state::PixelState;

/// Declares the integrators, one line each: kind, name (command line and scene files), and the
/// function that makes it from its parameters. Generates [`IntegratorKind`], its names and the
/// dispatch of [`create`].
macro_rules! integrators {
    ($( $(#[$doc:meta])* $kind:ident = $name:literal => $create:path ),* $(,)?) => {
        /// The integrators there are, by the name the command line and scene files use.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
        pub enum IntegratorKind { $( $(#[$doc])* $kind ),* }

        impl Choice for IntegratorKind {
            const NAMES: &'static [&'static str] = &[$($name),*];
            const VARIANTS: &'static [Self] = &[$(IntegratorKind::$kind),*];
        }

        /// Makes the integrator of `kind` from its parameters.
        fn make(
            kind: IntegratorKind,
            params: &Parameters,
            scene: &IntegratorDesc,
            notes: &mut Vec<String>,
        ) -> Result<Box<dyn Integrator>, IntegratorError> {
            match kind { $( IntegratorKind::$kind => Ok(Box::new($create(params, scene, notes)?)) ),* }
        }
    };
}

integrators! {
    /// The reference path tracer (next-event estimation, `max-bounces` diffuse bounces).
    Path = "path" => path::PathIntegrator::create,
    /// Direct light only.
    Direct = "direct" => direct::DirectIntegrator::create,
    /// Ward's irradiance cache with gradients for the first diffuse bounce.
    IrradianceCache = "irradiancecache" => irradiance_cache::IrradianceCacheIntegrator::create,
    /// The cache's light transport without a cache: a full gather at every camera sample.
    BruteForce = "bruteforce" => brute_force::BruteForceIntegrator::create,
}

impl IntegratorKind {
    /// The kind a scene file's integrator name selects (pbrt names included: `volpath`,
    /// `directlighting`); an unknown name renders with the path tracer and says so.
    pub fn for_scene(desc: &IntegratorDesc) -> (IntegratorKind, Option<String>) {
        match desc.name.as_str() {
            "" | "path" | "volpath" => (IntegratorKind::Path, None),
            "directlighting" => (IntegratorKind::Direct, None),
            name => match IntegratorKind::from_name(name) {
                Some(kind) => (kind, None),
                None => (
                    IntegratorKind::Path,
                    Some(format!(
                        "{}integrator \"{name}\" is not supported; rendering with the path tracer",
                        location_prefix(desc)
                    )),
                ),
            },
        }
    }
}

/// `"FILE:LINE: "` of the scene's integrator directive, or nothing when it has none.
pub fn location_prefix(desc: &IntegratorDesc) -> String {
    if desc.location.is_empty() {
        String::new()
    } else {
        format!("{}: ", desc.location)
    }
}

/// Settings of the pixel driver, shared by every integrator.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Camera samples per pixel (stratified, placed by the scene's pixel filter).
    pub spp: u32,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Draw a progress bar on stderr.
    pub progress: bool,
    /// Add the integrator's AOV layers to the film (e.g. `direct` and `indirect`).
    pub aov: bool,
    /// How every random number is drawn (camera, lights, bounces, gathers).
    pub sampler: Sampler,
    /// What adaptive sampling adds (edge pixels' camera samples; [`adaptive`]).
    pub adaptive: adaptive::AdaptiveSettings,
    /// Render only these pixels of the image (`render --crop`); the film is then that tile.
    /// `None` = every pixel.
    pub crop: Option<PixelBounds>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            spp: 16,
            threads: 0,
            progress: false,
            aov: false,
            sampler: Sampler::default(),
            adaptive: Default::default(),
            crop: None,
        }
    }
}

/// A rendered image and what it cost.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub film: Film,
    pub rays: u64,
    pub seconds: f64,
    pub threads: usize,
    /// Figures particular to the integrator (the irradiance cache's records, lookups, passes,
    /// …), as `render --stats` writes them: top-level keys; empty for the per-pixel integrators.
    /// Code that wants them typed asks the integrator itself (e.g.
    /// [`irradiance_cache::IrradianceCacheIntegrator::render_with_stats`]).
    pub details: serde_json::Map<String, serde_json::Value>,
}

/// Why an integrator could not be made or could not render.
#[derive(Debug, thiserror::Error)]
pub enum IntegratorError {
    #[error(transparent)]
    Setting(#[from] SettingError),
    #[error("samples per pixel must be at least 1")]
    NoSamples,
    #[error(transparent)]
    Threads(#[from] ThreadError),
    #[error(transparent)]
    Output(#[from] OutputError),
    /// What only the irradiance cache integrator fails at (its files, fill orders, the farm).
    #[error(transparent)]
    Cache(#[from] irradiance_cache::CacheIntegratorError),
}

/// Renders a world into a film.
pub trait Integrator: Send + Sync {
    /// The kind's name (`path`, `irradiancecache`, ...).
    fn name(&self) -> &'static str;
    /// Diffuse bounces of indirect light it computes (0 = direct light only).
    fn bounces(&self) -> u32;
    fn render(&self, world: &World, opts: &RenderOptions) -> Result<RenderOutput, IntegratorError>;
}

/// The camera sample a [`PixelIntegrator`] estimates: its raster position and its ray.
#[derive(Clone, Copy, Debug)]
pub struct CameraSample {
    pub raster: Vec2,
    pub ray: Ray,
}

/// An integrator that estimates each camera sample on its own (pbrt-v4's `RayIntegrator`).
pub trait PixelIntegrator: Send + Sync {
    fn name(&self) -> &'static str;
    /// Diffuse bounces of indirect light it computes.
    fn bounces(&self) -> u32;
    /// The layers besides the image this integrator writes when AOVs are asked for.
    fn aov_layers(&self) -> &'static [&'static str] {
        &[]
    }
    /// Whether `li` draws the camera vertex's bounce as the pair that completes the camera
    /// sample's 4-D point ([`irrgrad_math::sampler::Stream::joint2`]); the pixel driver then draws the
    /// sub-pixel position as its other pair ([`irrgrad_math::sampler::Stream::pixel2`]).
    fn joint_camera_bounce(&self) -> bool {
        false
    }
    /// Radiance along the sample's ray into `values[0]`; with AOVs, `values[1..]` are the
    /// [`aov_layers`](Self::aov_layers) (otherwise `values` has length 1). `values` is zeroed.
    /// `pixel` is the state of the sample's pixel that next-event estimation reads.
    fn li(
        &self,
        tracer: &mut Tracer,
        pixel: &mut PixelState,
        sample: &CameraSample,
        stream: &mut Stream,
        values: &mut [Vec3],
    );
}

impl<T: PixelIntegrator> Integrator for T {
    fn name(&self) -> &'static str {
        PixelIntegrator::name(self)
    }
    fn bounces(&self) -> u32 {
        PixelIntegrator::bounces(self)
    }

    fn render(&self, world: &World, opts: &RenderOptions) -> Result<RenderOutput, IntegratorError> {
        if opts.spp == 0 {
            return Err(IntegratorError::NoSamples);
        }
        let names: &[&str] = if opts.aov { self.aov_layers() } else { &[] };
        let (spp, threads, layers) = (opts.spp, opts.threads, 1 + names.len());
        let (w, h) = (world.camera.width(), world.camera.height());
        let bounds = opts.crop.unwrap_or(PixelBounds::full(w, h));
        let job = PixelJob {
            sampler: opts.sampler,
            joint: self.joint_camera_bounce(),
            spp,
            threads,
            layers,
            progress: opts.progress,
            bounds,
        };
        let run = adaptive::render_pixels(world, job, opts.adaptive, |t, pixel, raster, s, v| {
            self.li(t, pixel, &CameraSample { raster, ray: camera_ray(world, raster, s) }, s, v)
        })?;
        let mut layers = run.layers.into_iter();
        let image = layers.next().unwrap_or_default();
        let mut film = Film::from_pixels(bounds.width(), bounds.height(), image);
        film.origin = (bounds.x0, bounds.y0);
        film.full_size = (w, h);
        film.layers.extend(names.iter().zip(layers).map(|(name, l)| (name.to_string(), Aov::Rgb(l))));
        Ok(RenderOutput {
            film,
            rays: run.rays,
            seconds: run.seconds,
            threads: run.threads,
            details: Default::default(),
        })
    }
}

/// An integrator made by [`create`] and the warnings about its parameters.
pub struct Created {
    pub integrator: Box<dyn Integrator>,
    /// The `sampler` and `seed` settings, for [`RenderOptions::sampler`].
    pub sampler: Sampler,
    /// The `edge-samples` setting, for [`RenderOptions::adaptive`].
    pub adaptive: adaptive::AdaptiveSettings,
    /// The `light-sampler` setting, for [`crate::light::LightSet::set_kind`] on the world.
    pub light_sampler: crate::light::LightSamplerKind,
    /// Unused scene parameters (with file:line) and ignored command-line values, and notes.
    pub warnings: Vec<String>,
}

/// Makes the integrator `kind`. Its parameters are the scene's integrator directive (only when
/// the directive names this kind) overridden by `flags`, the command line's values by setting
/// name (see [`all_settings`]).
pub fn create(
    kind: IntegratorKind,
    scene: &IntegratorDesc,
    flags: &[(String, String)],
) -> Result<Created, IntegratorError> {
    let what = format!("integrator \"{}\"", kind.name());
    let params = parameters(kind, scene, flags, &what);
    let mut notes = Vec::new();
    let integrator = make(kind, &params, scene, &mut notes)?;
    let sampler = Sampler::from_parameters(&params)?;
    let adaptive = adaptive::AdaptiveSettings::from_parameters(&params)?;
    let light_sampler = crate::light::LightSampling::from_parameters(&params)?.kind;
    let mut warnings = params.unused();
    warnings.extend(notes);
    Ok(Created { integrator, sampler, adaptive, light_sampler, warnings })
}

/// The parameters integrator `kind` (called `what` in warnings) reads: the scene's directive
/// when it names `kind`, overridden by `flags`.
fn parameters<'a>(
    kind: IntegratorKind,
    scene: &'a IntegratorDesc,
    flags: &'a [(String, String)],
    what: &'a str,
) -> Parameters<'a> {
    let own = IntegratorKind::for_scene(scene).0 == kind && !scene.name.is_empty();
    Parameters::new(own.then_some((&scene.params, scene.location.as_str(), what)), flags)
}

/// Every setting any integrator reads, once each: the command line offers one flag per entry.
pub fn all_settings() -> Vec<&'static Spec> {
    let mut all: Vec<&'static Spec> = vec![&path::MAX_BOUNCES];
    all.extend(Sampler::SPECS);
    all.extend(adaptive::AdaptiveSettings::SPECS);
    all.extend(crate::light::LightSampling::SPECS);
    all.extend(crate::cache::CacheSettings::SPECS);
    all.extend(irradiance_cache::CacheFiles::SPECS);
    all
}
