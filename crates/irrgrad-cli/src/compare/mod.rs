//! `irrgrad compare`: renders every arm (fill order × gradient terms × error threshold a) with
//! the irradiance cache, compares each with a reference on the full image and on the
//! indirect-only buffer ρ/π·E (the part the cache approximates, §6.3 item 2), and writes a
//! self-contained report (HTML with PNGs and inline SVG charts, Markdown, CSV, JSON).
//!
//! The reference is, by default, the brute-force same-sample integrator (a full gather at every
//! one of the arms' camera samples, no cache; §6.3 item 1(c)), or the path tracer, both with the
//! cache's `bounces`, AOVs on; or a user EXR. The arms are rendered first, and a rendered
//! reference is sized to them ([`mod@progressive`]): independent batches are added until its own
//! error, estimated from their spread, is at most a tenth of the best arm's
//! ([`TRUSTWORTHY_RATIO`]). `--reference-rays` / `--reference-spp` give a fixed size instead
//! ([`default_reference_rays`], [`DEFAULT_REFERENCE_SPP`] say how large the fixed sizes were by
//! default). A rendered reference is cached in the output folder ([`mod@reference`]), so a second
//! run only renders the arms (and adds batches when its arms need a finer reference); its own
//! error is reported beside the best arm's.
//! Sections (§) refer to `docs/irradiance-caching.md`.
pub mod chart;
pub mod lists;
pub mod progressive;
pub mod reference;
pub mod report;
mod summary;

use crate::app;
use glam::Vec3;
use irrgrad::cache::order::OrderKind;
use irrgrad::cache::Gradients;
use irrgrad::film::Film;
use irrgrad::integrator::adaptive::AdaptiveSettings;
use irrgrad::integrator::irradiance_cache::{CacheRender, IrradianceCacheIntegrator};
use irrgrad::integrator::{IntegratorError, RenderOptions};
use irrgrad::world::World;
use irrgrad_math::metrics;
use irrgrad_math::sampler::Sampler;
use irrgrad_math::settings::{Choice, Parameters};
pub use lists::{parse_errors, parse_gradients, parse_names, parse_orders};
use progressive::{BatchPlan, BestArm, Sizing};
use reference::{Reference, ReferenceKind, ReferenceOrigin};
use std::path::{Path, PathBuf};
use std::time::Instant;
pub use summary::{ArmImages, ArmResult, CompareSummary, IndirectSource, ReferenceCheck, ReferenceInfo, ReportFiles};

/// Why `compare` stopped.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A flag's value cannot be used (the message names the flag).
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Command(#[from] app::CommandError),
    #[error(transparent)]
    Integrator(#[from] IntegratorError),
    #[error(transparent)]
    Output(#[from] irrgrad::film::OutputError),
}

/// Largest reference error, as a fraction of the best arm's error, that the report calls
/// trustworthy (above it the report and stderr warn); a reference sized to the arms stops
/// there.
pub const TRUSTWORTHY_RATIO: f64 = 0.1;

/// Bounce rays per camera sample of the fixed-size brute-force reference that was the default
/// before the reference was sized to the arms, and the scale of its batches
/// ([`progressive::batch_rays`]): 16384 / spp, between 1024 and 16384. On the write-up scene at
/// 1 spp, 16384 rays leave an error (indirect mean |rel|) of about 0.004 against the orders'
/// 0.03–0.06; more camera samples average the reference's noise as well, so fewer rays per
/// sample reach the same.
pub fn default_reference_rays(spp: u32) -> u32 {
    (16384 / spp.max(1)).clamp(1024, 16384)
}

/// Path-tracer samples per pixel of the fixed-size reference that was the default, the scale of
/// its batches ([`progressive::BATCH_SPP`]). On the write-up scene (spot light, ceiling
/// lit only indirectly) 64 spp leaves reference noise that dominates the metrics (indirect
/// relMSE ≈ 0.2 for every arm), 1024 spp brings it well below the cache's error at a = 0.1
/// (≈ 0.015); 512² × 1024 spp with one bounce is about a minute on 2 cores, and it is cached.
pub const DEFAULT_REFERENCE_SPP: u32 = 1024;
/// Error thresholds of `--sweep` when `--error` is not given.
pub const SWEEP_ERRORS: [f32; 4] = [0.05, 0.1, 0.2, 0.4];

/// Where the reference comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceSource {
    /// The brute-force same-sample integrator at the arms' camera samples, with this many rays
    /// per camera sample (`None`: sized to the arms, in batches of
    /// [`progressive::batch_rays`]); cached in the output folder.
    BruteForce { rays: Option<u32> },
    /// Path-trace it with this many samples per pixel (`None`: sized to the arms, in batches of
    /// [`progressive::BATCH_SPP`]); cached in the output folder.
    Path { spp: Option<u32> },
    /// Read this EXR (its `indirect` layer, when present, gives the indirect-only comparison).
    File(PathBuf),
}

/// The reference the flags ask for: `--reference bruteforce|path|FILE` (absent: brute force,
/// or the path tracer when only `--reference-spp` is given), `--reference-rays` (brute force
/// only) and `--reference-spp` (path only).
pub fn reference_source(
    reference: Option<&Path>,
    rays: Option<u32>,
    spp: Option<u32>,
) -> Result<ReferenceSource, CompareError> {
    let name = reference.and_then(|p| p.to_str());
    let source = match (name, spp) {
        (Some("bruteforce"), None) | (None, None) => ReferenceSource::BruteForce { rays },
        (Some("path"), _) | (None, Some(_)) => ReferenceSource::Path { spp },
        (Some("bruteforce"), Some(_)) => {
            return Err(CompareError::Usage("--reference-spp is for --reference path; use --reference-rays".into()))
        }
        _ => ReferenceSource::File(reference.map(Path::to_path_buf).unwrap_or_default()),
    };
    match (&source, rays, spp) {
        (ReferenceSource::Path { .. }, Some(_), _) => {
            Err(CompareError::Usage("--reference-rays is for --reference bruteforce; use --reference-spp".into()))
        }
        (ReferenceSource::File(f), r, s) if r.is_some() || s.is_some() => Err(CompareError::Usage(format!(
            "--reference {}: a file reference takes neither --reference-rays nor --reference-spp",
            f.display()
        ))),
        _ => Ok(source),
    }
}

/// What the user asked of `compare`.
#[derive(Clone, Debug)]
pub struct CompareRequest {
    pub scene: PathBuf,
    /// Output folder; created if missing.
    pub out: PathBuf,
    pub orders: Vec<OrderKind>,
    pub gradients: Vec<Gradients>,
    /// Error thresholds a; `None` = the cache's setting (scene / `CacheArgs`), or
    /// [`SWEEP_ERRORS`] with `sweep`.
    pub errors: Option<Vec<f32>>,
    /// Draw error-vs-records curves over the thresholds.
    pub sweep: bool,
    pub reference: ReferenceSource,
    /// Camera samples per pixel of the arms (default: the scene's, else 16).
    pub spp: Option<u32>,
    /// Image size (default: the reference file's, else the scene's Film).
    pub resolution: Option<(u32, u32)>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// No progress lines, bars or warnings.
    pub quiet: bool,
    /// The other integrator settings by name (as `render` takes them), shared by every arm;
    /// `order`, `error` and `gradients` are set per arm.
    pub settings: Vec<(String, String)>,
    /// What to do for meshes without normals (`--normals`, `--crease-angle`).
    pub normals: irrgrad::scene::normals::NormalOptions,
}

impl CompareRequest {
    /// Every known order, gradients none and both, the cache's threshold, a rendered reference.
    pub fn new(scene: impl Into<PathBuf>, out: impl Into<PathBuf>) -> CompareRequest {
        CompareRequest {
            scene: scene.into(),
            out: out.into(),
            orders: OrderKind::DETERMINISTIC.to_vec(),
            gradients: vec![Gradients::None, Gradients::Both],
            errors: None,
            sweep: false,
            reference: ReferenceSource::BruteForce { rays: None },
            spp: None,
            resolution: None,
            threads: None,
            quiet: false,
            settings: Vec::new(),
            normals: Default::default(),
        }
    }
}

/// One configuration of the irradiance cache.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    pub order: OrderKind,
    pub gradients: Gradients,
    pub error: f32,
    /// Pixel-selected ray tracing (psr only): interpolate pixels whose coarser neighbours agree.
    pub pixel_selection: bool,
}

impl Arm {
    /// The order's name, `psr+selection` for psr with pixel selection.
    pub fn order_name(&self) -> String {
        let name = self.order.name();
        if self.pixel_selection {
            format!("{name}+selection")
        } else {
            name.to_string()
        }
    }
    /// Human-readable name, e.g. `psr / both / a=0.1`.
    pub fn label(&self) -> String {
        format!("{} / {} / a={}", self.order_name(), self.gradients.name(), self.error)
    }
    /// File-name stem, e.g. `psr-both-a0.1`.
    pub fn slug(&self) -> String {
        format!("{}-{}-a{}", self.order_name().replace('+', "-"), self.gradients.name(), self.error)
    }
    /// The chart series it belongs to (order × gradients).
    pub fn series(&self) -> String {
        format!("{} / {}", self.order_name(), self.gradients.name())
    }
}

/// The pixel-selection arms of `order`: psr gets both (selection off, the visit-every-pixel
/// comparison arm, and on) unless the user fixed `--pixel-selection`; other orders have none.
fn selection_arms(order: OrderKind, settings: &[(String, String)]) -> Vec<bool> {
    if order != OrderKind::Psr {
        return vec![false];
    }
    match settings.iter().rev().find(|(k, _)| k == "pixel-selection") {
        Some((_, v)) => vec![v == "on"],
        None => vec![false, true],
    }
}

/// Creates the output folder if missing and checks that files can be written in it.
pub fn prepare_dir(dir: &Path) -> Result<(), CompareError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CompareError::Usage(format!("--out {}: exists and is not a folder", dir.display())));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| CompareError::Usage(format!("--out {}: cannot create folder: {e}", dir.display())))?;
    let probe = dir.join(format!(".irrgrad-compare-probe-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .map_err(|e| CompareError::Usage(format!("--out {}: cannot write in folder: {e}", dir.display())))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// The arm's indirect-only buffer (see [`IndirectSource`]).
pub fn indirect_of(film: &Film) -> (Option<Vec<Vec3>>, IndirectSource) {
    if let Some(v) = film.rgb_layer("indirect") {
        return (Some(v.to_vec()), IndirectSource::Layer);
    }
    if let Some(d) = film.rgb_layer("direct") {
        return (Some(film.pixels.iter().zip(d).map(|(p, d)| *p - *d).collect()), IndirectSource::ImageMinusDirect);
    }
    (None, IndirectSource::Absent)
}

/// The `q`-quantile of the finite values (0 for none).
fn quantile(values: &[f32], q: f64) -> f32 {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Whether flag `name` says how camera samples are drawn (the sampler, the seed, edge pixels'
/// samples): shared by every arm and the reference, not a cache setting.
fn is_sampling(name: &str) -> bool {
    Sampler::SPECS.iter().chain(AdaptiveSettings::SPECS).any(|s| s.name == name)
}

/// `irrgrad compare`: renders the reference (or reuses / reads it) and every arm, then writes
/// the report files into `req.out`.
pub fn run(req: &CompareRequest) -> Result<CompareSummary, CompareError> {
    let errors = check_request(req)?;
    let desc = app::load_scene_with(&req.scene, req.quiet, &req.normals, &[])?;
    prepare_dir(&req.out)?;
    let mut notes = Vec::new();

    // The sampler (every arm and the reference draw the same numbers), then the settings shared
    // by the arms; a per-arm threshold and gradients override these.
    let (sampler_flags, cache_flags): (Vec<_>, Vec<_>) =
        req.settings.iter().cloned().partition(|(k, _)| is_sampling(k));
    let sampler = Sampler::from_parameters(&Parameters::flags(&sampler_flags)).map_err(IntegratorError::from)?;
    let adaptive =
        AdaptiveSettings::from_parameters(&Parameters::flags(&sampler_flags)).map_err(IntegratorError::from)?;
    let (cache, warnings) = IrradianceCacheIntegrator::from_scene(&desc.integrator, &cache_flags)?;
    for w in &warnings {
        app::warn(req.quiet, w);
    }
    let base = cache.settings;
    let errors = errors.unwrap_or_else(|| vec![base.max_error]);
    if cache.files.cache_out.is_some() {
        notes.push("--cache-out is ignored by compare (every arm would overwrite it)".into());
    }
    if cache.files.show_records.is_some() {
        notes.push("--show-records is ignored: compare writes one record overlay per arm".into());
    }

    let user_reference = match &req.reference {
        ReferenceSource::File(path) => Some(reference::from_file(path)?),
        ReferenceSource::BruteForce { .. } | ReferenceSource::Path { .. } => None,
    };
    let (width, height) = arm_resolution(req, &desc, user_reference.as_ref())?;
    let spp = req.spp.or(desc.pixel_samples).unwrap_or(16).max(1);
    let threads = req.threads.unwrap_or(0);

    let t0 = Instant::now();
    let (_device, mut world) = crate::app::build_world(&desc, &req.scene.display().to_string(), width, height)?;
    world.lights.set_camera_samples(spp);
    let world_build_seconds = t0.elapsed().as_secs_f64();

    let base_opts = RenderOptions { spp, threads, progress: !req.quiet, aov: true, sampler, adaptive, crop: None };
    let mut arms = Vec::new();
    for &order in &req.orders {
        for pixel_selection in selection_arms(order, &req.settings) {
            for &gradients in &req.gradients {
                arms.extend(errors.iter().map(|&error| Arm { order, gradients, error, pixel_selection }));
            }
        }
    }
    // The arms first: a reference sized to them needs their images.
    let mut outputs = Vec::with_capacity(arms.len());
    for arm in &arms {
        outputs.push(render_arm(req, &desc, &world, &base_opts, arm)?);
    }
    let (reference, sizing) = match user_reference {
        Some(r) => (r, None),
        None => rendered_reference(req, &world, base.bounces, &base_opts, &outputs)?,
    };
    let ref_indirect = reference.indirect().map(|v| v.to_vec());
    if ref_indirect.is_none() {
        notes.push(format!(
            "the reference {} has no indirect layer: only full images are compared (write it with `irrgrad render --aov`)",
            reference.path.display()
        ));
    }

    let mut results = Vec::with_capacity(arms.len());
    let mut heat_values: Vec<Vec<f32>> = Vec::with_capacity(arms.len());
    for (k, (arm, output)) in arms.iter().zip(&outputs).enumerate() {
        let (result, heat) = measure_arm(req, arm, output, &reference, ref_indirect.as_deref(), &mut notes)?;
        if !req.quiet {
            let show = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "n/a".into());
            irrgrad::outfile::warn(&format!(
                "[{}/{}] {}: {} records, {:.2} s, relMSE full {:.4}, indirect {}",
                k + 1,
                arms.len(),
                result.label,
                result.records.map(|r| r.to_string()).unwrap_or_else(|| "n/a".into()),
                result.seconds,
                result.full.rel_mse,
                show(result.indirect.map(|m| m.rel_mse)),
            ));
        }
        results.push(result);
        heat_values.push(heat);
    }

    let heat_scale = write_heat_maps(&req.out, (width, height), &results, &heat_values)?;
    let (preview, indirect_preview) = write_reference_previews(&req.out, &reference, ref_indirect.as_deref())?;
    let check = reference_check(&reference, &results, ref_indirect.is_some());
    if let Some(c) = check.as_ref().filter(|c| !c.trustworthy) {
        let note = untrustworthy_reference_note(c, reference.kind);
        app::warn(req.quiet, &note);
        notes.push(note);
    }
    if reference.origin == ReferenceOrigin::File {
        notes.push("the reference is a user file: its own error is unknown".into());
    }
    if let Some(s) = &sizing {
        notes.extend(sizing_notes(s, check.as_ref(), reference.kind, spp));
    }
    let reference_info = ReferenceInfo {
        kind: reference.kind.map_or("file", |k| k.name()).into(),
        rays: match reference.kind {
            Some(ReferenceKind::BruteForce { rays }) => Some(rays),
            _ => None,
        },
        check,
        origin: reference.origin,
        cached: reference.origin == ReferenceOrigin::Cached,
        path: reference.path.display().to_string(),
        spp: reference.spp,
        max_bounces: (reference.origin != ReferenceOrigin::File).then_some(base.bounces),
        seconds: reference.seconds,
        sizing,
        has_indirect: ref_indirect.is_some(),
        preview,
        indirect_preview,
    };
    let all_indirect = results.iter().all(|r| r.indirect.is_some());
    notes.dedup();
    let mut summary = CompareSummary {
        scene: req.scene.display().to_string(),
        resolution: [width, height],
        spp,
        bounces: base.bounces,
        gather_rays: base.gather_rays,
        threads: if threads == 0 { rayon::current_num_threads() } else { threads },
        sweep: req.sweep,
        world_build_seconds,
        reference: reference_info,
        heat_buffer: if all_indirect { "indirect" } else { "full" }.into(),
        heat_scale,
        arms: results,
        notes,
        files: ReportFiles::default(),
    };
    summary.files = report::write_all(&req.out, &summary)?;
    if !req.quiet {
        irrgrad::outfile::warn(&format!("compare: {} arms -> {}", summary.arms.len(), summary.files.html.display()));
    }
    Ok(summary)
}

/// Refuses flags that cannot be used before anything is loaded, and returns the thresholds
/// to sweep (`None`: the scene's or default `a` alone).
fn check_request(req: &CompareRequest) -> Result<Option<Vec<f32>>, CompareError> {
    if req.orders.is_empty() {
        return Err(CompareError::Usage("--orders: empty list".into()));
    }
    if req.gradients.is_empty() {
        return Err(CompareError::Usage("--gradients: empty list".into()));
    }
    let errors = match &req.errors {
        Some(e) if e.is_empty() => return Err(CompareError::Usage("--error: empty list".into())),
        Some(e) => Some(e.clone()),
        None if req.sweep => Some(SWEEP_ERRORS.to_vec()),
        None => None,
    };
    if req.spp == Some(0) {
        return Err(CompareError::Usage("--spp must be at least 1".into()));
    }
    if req.threads == Some(0) {
        return Err(CompareError::Usage("--threads must be at least 1".into()));
    }
    if req.reference == (ReferenceSource::Path { spp: Some(0) }) {
        return Err(CompareError::Usage("--reference-spp must be at least 1".into()));
    }
    if req.reference == (ReferenceSource::BruteForce { rays: Some(0) }) {
        return Err(CompareError::Usage("--reference-rays must be at least 1".into()));
    }
    Ok(errors)
}

/// The arms' resolution: `--resolution`, else a user reference's, else the scene's; a user
/// reference of another size is refused.
fn arm_resolution(
    req: &CompareRequest,
    desc: &irrgrad::scene::SceneDescription,
    user_reference: Option<&Reference>,
) -> Result<(u32, u32), CompareError> {
    let (width, height) = match (req.resolution, user_reference) {
        (Some(r), _) => r,
        (None, Some(r)) => (r.film.width, r.film.height),
        (None, None) => (desc.film.width, desc.film.height),
    };
    if width == 0 || height == 0 {
        return Err(CompareError::Usage(format!("resolution must be at least 1x1, got {width}x{height}")));
    }
    if let Some(r) = user_reference {
        if (r.film.width, r.film.height) != (width, height) {
            return Err(CompareError::Usage(format!(
                "--reference {} is {}x{}, the arms render at {width}x{height} (pass --resolution {}x{})",
                r.path.display(),
                r.film.width,
                r.film.height,
                r.film.width,
                r.film.height
            )));
        }
    }
    Ok((width, height))
}

/// The brute-force or path-traced reference of `req`: of a fixed size when `--reference-rays`
/// or `--reference-spp` give one (rendered, or reused from the output folder when one made for
/// the same scene and settings is there), else sized to the arms `outputs` ([`mod@progressive`]).
fn rendered_reference(
    req: &CompareRequest,
    world: &World,
    bounces: u32,
    opts: &RenderOptions,
    outputs: &[CacheRender],
) -> Result<(Reference, Option<Sizing>), CompareError> {
    let fixed = match &req.reference {
        ReferenceSource::BruteForce { rays } => rays.map(|rays| ReferenceKind::BruteForce { rays }),
        ReferenceSource::Path { spp } => spp.map(|spp| ReferenceKind::Path { spp }),
        ReferenceSource::File(path) => unreachable!("a file reference ({}) is read, not rendered", path.display()),
    };
    let (r, sizing) = match fixed {
        Some(kind) => (reference::render_or_reuse(&req.out, &req.scene, world, kind, bounces, opts)?, None),
        None => {
            let batch = match &req.reference {
                ReferenceSource::Path { .. } => ReferenceKind::Path { spp: progressive::BATCH_SPP },
                _ => ReferenceKind::BruteForce { rays: progressive::batch_rays(opts.spp) },
            };
            let arms = ArmBuffers::of(outputs);
            let best = |film: &Film| arms.best_error(film);
            let plan = BatchPlan { batch, bounces, ratio: TRUSTWORTHY_RATIO, cap: progressive::MAX_BATCHES };
            let (r, s) = progressive::sized_to_arms(&req.out, &req.scene, world, plan, opts, &best)?;
            (r, Some(s))
        }
    };
    if !req.quiet {
        let how = match (r.origin, &sizing) {
            (ReferenceOrigin::Cached, _) => "cached".to_string(),
            (_, Some(s)) if s.rendered_batches < s.batches => format!(
                "{} cached batches + {} rendered in {:.2} s",
                s.batches - s.rendered_batches,
                s.rendered_batches,
                r.seconds.unwrap_or(0.0)
            ),
            _ => format!("{:.2} s", r.seconds.unwrap_or(0.0)),
        };
        let batches = sizing.as_ref().map(|s| format!(", {} batches", s.batches)).unwrap_or_default();
        let kind = r.kind.map(|k| describe_kind(k, opts.spp)).unwrap_or_default();
        irrgrad::outfile::warn(&format!(
            "reference: {kind}{batches}, {bounces} bounces ({how}) -> {}",
            r.path.display()
        ));
    }
    Ok((r, sizing))
}

/// The arms' images on the buffers the comparison grades, for the stopping rule of a reference
/// sized to them.
struct ArmBuffers<'a> {
    full: Vec<&'a [Vec3]>,
    /// Every arm's indirect buffer, or `None` when one has none (then full images are graded).
    indirect: Option<Vec<Vec<Vec3>>>,
}

impl<'a> ArmBuffers<'a> {
    fn of(outputs: &'a [CacheRender]) -> ArmBuffers<'a> {
        ArmBuffers {
            full: outputs.iter().map(|o| o.film.pixels.as_slice()).collect(),
            indirect: outputs.iter().map(|o| indirect_of(&o.film).0).collect(),
        }
    }

    /// The best arm's mean |rel| against `reference`, on the buffer [`reference_check`] grades:
    /// the indirect one when every arm and the reference have it.
    fn best_error(&self, reference: &Film) -> Option<BestArm> {
        let mare = |x: &[Vec3], r: &[Vec3]| metrics::compare(x, r, None).mean_abs_rel;
        let errors: Vec<f64> = match (&self.indirect, reference.rgb_layer("indirect")) {
            (Some(arms), Some(r)) => arms.iter().map(|x| mare(x, r)).collect(),
            _ => self.full.iter().map(|x| mare(x, &reference.pixels)).collect(),
        };
        let indirect = self.indirect.is_some() && reference.rgb_layer("indirect").is_some();
        let error = errors.into_iter().filter(|e| e.is_finite()).min_by(f64::total_cmp)?;
        Some(BestArm { indirect, error })
    }
}

/// The notes on a reference sized to the arms: batches added to a cached one, or the cap.
fn sizing_notes(s: &Sizing, check: Option<&ReferenceCheck>, kind: Option<ReferenceKind>, spp: u32) -> Vec<String> {
    let mut notes = Vec::new();
    let cached = s.batches - s.rendered_batches;
    if cached > 0 && s.rendered_batches > 0 {
        notes.push(format!(
            "the cached reference ({cached} batches) was not precise enough for these arms: {} batches were added to it",
            s.rendered_batches
        ));
    }
    if s.capped {
        let ratio = check.map(|c| format!("{:.2}×", c.ratio)).unwrap_or_else(|| "?".into());
        let size = kind.map(|k| describe_kind(k, spp)).unwrap_or_default();
        notes.push(format!(
            "the reference stopped at the cap of {} batches ({size}) with its own error {ratio} the best arm's, not {}: \
             pass a larger fixed --reference-rays or --reference-spp",
            s.cap,
            TRUSTWORTHY_RATIO
        ));
    }
    notes
}

/// Writes every arm's heat map on one scale (the 99th percentile of all their values), so the
/// maps compare at a glance; returns the scale.
fn write_heat_maps(
    out: &Path,
    (width, height): (u32, u32),
    results: &[ArmResult],
    heat_values: &[Vec<f32>],
) -> Result<f32, CompareError> {
    let pooled: Vec<f32> = heat_values.iter().flatten().copied().collect();
    let heat_scale = quantile(&pooled, 0.99).max(1e-3);
    for (result, values) in results.iter().zip(heat_values) {
        let bytes = metrics::heat_map(values, heat_scale);
        irrgrad::film::write_png_rgb(&out.join(&result.images.heat), width, height, &bytes)?;
    }
    Ok(heat_scale)
}

/// Writes the reference's PNG previews (full image, and its indirect layer when it has one);
/// returns their file names.
fn write_reference_previews(
    out: &Path,
    reference: &Reference,
    indirect: Option<&[Vec3]>,
) -> Result<(String, Option<String>), CompareError> {
    let (width, height) = (reference.film.width, reference.film.height);
    let preview = "reference.png".to_string();
    irrgrad::film::write_png_rgb(
        &out.join(&preview),
        width,
        height,
        &irrgrad::film::srgb_bytes(&reference.film.pixels),
    )?;
    let indirect_preview = match indirect {
        Some(v) => {
            let name = "reference-indirect.png".to_string();
            irrgrad::film::write_png_rgb(&out.join(&name), width, height, &irrgrad::film::srgb_bytes(v))?;
            Some(name)
        }
        None => None,
    };
    Ok((preview, indirect_preview))
}

/// The warning for a reference whose own error is not well below the best arm's, with what to
/// raise.
fn untrustworthy_reference_note(c: &ReferenceCheck, kind: Option<ReferenceKind>) -> String {
    let advice = match kind {
        Some(ReferenceKind::BruteForce { .. }) => "raise --reference-rays",
        _ => "raise --reference-spp or use --reference bruteforce",
    };
    format!(
        "warning: the reference's own error ({}) is {:.2}× the best arm's ({}, {}), not at most {}: the metrics \
         partly measure the reference's noise; {advice}",
        chart::format_number(c.estimate),
        c.ratio,
        chart::format_number(c.best_arm_error),
        c.best_arm,
        TRUSTWORTHY_RATIO
    )
}

/// "brute force, N rays per camera sample at the arms' S spp" or "path tracer, N spp".
pub fn describe_kind(kind: ReferenceKind, arm_spp: u32) -> String {
    match kind {
        ReferenceKind::BruteForce { rays } => {
            format!("brute-force same-sample, {rays} rays per camera sample at the arms' {arm_spp} spp")
        }
        ReferenceKind::Path { spp } => format!("path tracer, {spp} spp"),
    }
}

/// The reference's own error against the best arm's, on the heat-map buffer (indirect when
/// every arm and the reference have it).
fn reference_check(reference: &Reference, arms: &[ArmResult], indirect: bool) -> Option<ReferenceCheck> {
    let noise = reference.noise?;
    let use_indirect = indirect && noise.indirect.is_some() && arms.iter().all(|a| a.indirect.is_some());
    let own = if use_indirect { noise.indirect? } else { noise.full };
    let arm_error = |a: &ArmResult| {
        if use_indirect {
            a.indirect.map_or(f64::NAN, |m| m.mean_abs_rel)
        } else {
            a.full.mean_abs_rel
        }
    };
    let best = arms.iter().filter(|a| arm_error(a).is_finite()).min_by(|a, b| arm_error(a).total_cmp(&arm_error(b)))?;
    let best_arm_error = arm_error(best);
    let ratio = if best_arm_error > 0.0 { own.estimate / best_arm_error } else { f64::INFINITY };
    Some(ReferenceCheck {
        buffer: if use_indirect { "indirect" } else { "full" }.into(),
        estimate: own.estimate,
        method: own.method(),
        best_arm_error,
        best_arm: best.label.clone(),
        ratio,
        trustworthy: ratio <= TRUSTWORTHY_RATIO,
    })
}

/// Renders one arm (its record overlay written into the output folder).
fn render_arm(
    req: &CompareRequest,
    desc: &irrgrad::scene::SceneDescription,
    world: &World,
    base_opts: &RenderOptions,
    arm: &Arm,
) -> Result<CacheRender, CompareError> {
    let records_png = format!("{}-records.png", arm.slug());
    let skip = |k: &str| k == "cache-out" || k == "pixel-selection" || is_sampling(k);
    let mut flags: Vec<(String, String)> = req.settings.iter().filter(|(k, _)| !skip(k)).cloned().collect();
    flags.push(("order".into(), arm.order.name().into()));
    flags.push(("error".into(), arm.error.to_string()));
    flags.push(("gradients".into(), arm.gradients.name().into()));
    if arm.order == OrderKind::Psr {
        flags.push(("pixel-selection".into(), if arm.pixel_selection { "on" } else { "off" }.into()));
    }
    flags.push(("show-records".into(), req.out.join(&records_png).display().to_string()));
    // Warnings were printed once by `run`.
    let (cache, _) = IrradianceCacheIntegrator::from_scene(&desc.integrator, &flags)?;
    let _ = std::fs::remove_file(req.out.join(&records_png)); // a stale overlay must not pass as this run's
    Ok(cache.render_with_stats(world, base_opts)?)
}

/// Measures one rendered arm against the reference and writes its images; returns its result
/// and its per-pixel relative error (of the indirect buffer when both sides have one, else of
/// the full image) for the heat map.
fn measure_arm(
    req: &CompareRequest,
    arm: &Arm,
    arm_render: &CacheRender,
    reference: &Reference,
    ref_indirect: Option<&[Vec3]>,
    notes: &mut Vec<String>,
) -> Result<(ArmResult, Vec<f32>), CompareError> {
    let slug = arm.slug();
    let records_png = format!("{slug}-records.png");
    let (output, stats) = (&arm_render.output, Some(&arm_render.stats));
    let film = &output.film;

    let full = metrics::compare(&film.pixels, &reference.film.pixels, None);
    let (indirect, mut source) = indirect_of(film);
    let indirect_metrics = match (&indirect, ref_indirect) {
        (Some(x), Some(r)) => Some(metrics::compare(x, r, None)),
        _ => None,
    };
    if indirect_metrics.is_none() {
        source = IndirectSource::Absent;
    }
    if indirect.is_none() {
        notes.push(format!("{}: the film has neither an indirect nor a direct layer", arm.label()));
    }
    let heat = match (&indirect, ref_indirect) {
        (Some(x), Some(r)) => metrics::relative_error_map(x, r),
        _ => metrics::relative_error_map(&film.pixels, &reference.film.pixels),
    };

    let exr = format!("{slug}.exr");
    film.write_exr(&req.out.join(&exr))?;
    let preview = format!("{slug}.png");
    irrgrad::film::write_png_rgb(
        &req.out.join(&preview),
        film.width,
        film.height,
        &irrgrad::film::srgb_bytes(&film.pixels),
    )?;
    let one_sidedness = match film.scalar_layer("one_sidedness") {
        Some(v) => {
            let name = format!("{slug}-one-sidedness.png");
            irrgrad::film::write_png_rgb(&req.out.join(&name), film.width, film.height, &metrics::heat_map(v, 1.0))?;
            Some(name)
        }
        None => None,
    };
    let images = ArmImages {
        exr,
        preview,
        records: req.out.join(&records_png).is_file().then_some(records_png),
        heat: format!("{slug}-heat.png"),
        one_sidedness,
    };
    let result = ArmResult {
        label: arm.label(),
        slug,
        series: arm.series(),
        order: arm.order_name(),
        gradients: arm.gradients.name().to_string(),
        error: arm.error,
        records: stats.map(|s| s.records as u64),
        gather_rays: stats.map(|s| s.gather_rays),
        lookups: stats.map(|s| s.lookups),
        lookup_hit_rate: stats.map(|s| s.lookup_hit_rate),
        mean_one_sidedness: stats.map(|s| s.mean_one_sidedness),
        seconds: output.seconds,
        rays: output.rays,
        full,
        indirect: indirect_metrics,
        indirect_source: source,
        images,
    };
    Ok((result, heat))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indirect_falls_back_to_image_minus_direct() {
        let mut film = Film::from_pixels(1, 1, vec![Vec3::splat(1.0)]);
        assert_eq!(indirect_of(&film).1, IndirectSource::Absent);
        film.layers.push(("direct".into(), irrgrad::film::Aov::Rgb(vec![Vec3::splat(0.25)])));
        let (v, s) = indirect_of(&film);
        assert_eq!((v.unwrap()[0], s), (Vec3::splat(0.75), IndirectSource::ImageMinusDirect));
    }

    #[test]
    fn quantile_ignores_nan() {
        assert_eq!(quantile(&[f32::NAN, 1.0, 2.0, 3.0], 1.0), 3.0);
        assert_eq!(quantile(&[], 0.5), 0.0);
    }
}
