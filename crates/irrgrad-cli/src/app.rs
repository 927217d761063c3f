//! The commands behind the CLI: `render` and `info` (`compare` and `bench` have their own
//! modules). `main.rs` parses arguments into these requests; everything else happens here.
use irrgrad::embree::{Device, EmbreeError};
use irrgrad::film::OutputError;
use irrgrad::integrator::{self, IntegratorError, IntegratorKind, RenderOptions, RenderOutput};
use irrgrad::memory::{self, MemoryEstimate};
use irrgrad::scene::{self, Dialect, Geometry, SceneDescription, SceneError};
use irrgrad::world::{World, WorldError};
use irrgrad_math::sampler::Sampler;
use irrgrad_math::settings::Choice;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Any error `render` or `info` can end with; `main` prints it as one line.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Embree(#[from] EmbreeError),
    #[error("{scene}: {source}")]
    World { scene: String, source: WorldError },
    #[error(transparent)]
    Integrator(#[from] IntegratorError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(
        "this render needs about {needed} (film {film}, cache {cache}, geometry {geometry}) but only {available} \
         is available; lower --resolution, or pass --ignore-memory-limit to try anyway"
    )]
    Memory { needed: String, film: String, cache: String, geometry: String, available: String },
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Tile(#[from] irrgrad::tile::TileError),
    #[error(transparent)]
    Crop(#[from] irrgrad_math::crop::CropError),
}

/// Most worker threads a render starts: more than this many per core only costs memory.
const THREADS_PER_CORE: usize = 4;

/// The thread count to use for `asked` (0 = all cores), capped at `THREADS_PER_CORE` per core
/// with a warning.
pub fn thread_count(asked: Option<usize>, quiet: bool) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match asked {
        Some(n) if n > THREADS_PER_CORE * cores => {
            let cap = THREADS_PER_CORE * cores;
            warn(quiet, &format!("--threads {n} is more than {THREADS_PER_CORE} per core; using {cap}"));
            cap
        }
        Some(n) => n,
        None => 0,
    }
}

/// Refuses a render whose [`MemoryEstimate`] exceeds the memory available (unless `insist`).
pub fn check_memory(estimate: &MemoryEstimate, insist: bool) -> Result<(), CommandError> {
    let Some(available) = memory::available() else { return Ok(()) };
    if insist || estimate.total() <= available {
        return Ok(());
    }
    Err(CommandError::Memory {
        needed: memory::human(estimate.total()),
        film: memory::human(estimate.film),
        cache: memory::human(estimate.cache),
        geometry: memory::human(estimate.geometry),
        available: memory::human(available),
    })
}

/// What the user asked of `render`; `None` means "as the scene file says".
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct RenderRequest {
    pub scene: PathBuf,
    pub output: Option<PathBuf>,
    pub png: Option<PathBuf>,
    pub spp: Option<u32>,
    pub integrator: Option<IntegratorKind>,
    pub resolution: Option<(u32, u32)>,
    pub threads: Option<usize>,
    pub stats: Option<PathBuf>,
    pub aov: bool,
    pub quiet: bool,
    /// Render even when the memory estimate exceeds what the machine has available.
    pub ignore_memory_limit: bool,
    /// Integrator settings from the command line, by setting name
    /// ([`integrator::all_settings`]), merged over the scene's parameters.
    pub settings: Vec<(String, String)>,
    /// Render only part of the image (`--crop`, `--pixel-bounds`); overrides the scene's.
    pub crop: Option<irrgrad::scene::CropRequest>,
    /// What to do for meshes without normals (`--normals`, `--crease-angle`).
    pub normals: scene::normals::NormalOptions,
    /// Embree device options (`--embree-config`), applied after [`irrgrad::embree::CONFIG_ENV`]'s; a farm
    /// plan stores the code path it pins here (`isa=…`).
    #[serde(default)]
    pub embree_config: Option<String>,
    /// Trace every ray in Embree's robust mode (`--watertight`, [`Device::watertight`]).
    #[serde(default)]
    pub watertight: bool,
    /// The scene camera to render (`--camera NAME|INDEX`); `None` = the scene's first.
    #[serde(default)]
    pub camera: Option<String>,
    /// Radiance of a uniform environment light added to the scene (`--environment R,G,B`).
    #[serde(default)]
    pub environment: Option<[f32; 3]>,
    /// `-D NAME=VALUE` substitutions for Mitsuba XML scenes.
    #[serde(default)]
    pub defines: Vec<scene::mitsuba::Define>,
}

impl RenderRequest {
    /// What loading the scene takes from the request (normals, camera, environment).
    pub fn load_options(&self) -> scene::LoadOptions {
        scene::LoadOptions {
            normals: self.normals,
            camera: self.camera.clone(),
            environment: self.environment.map(glam::Vec3::from),
            defines: self.defines.clone(),
        }
    }
}

/// Creates the Embree device (configured by [`irrgrad::embree::CONFIG_ENV`]) and builds the world for
/// `desc` at `width` × `height`; `scene` names the scene in errors.
pub fn build_world(
    desc: &SceneDescription,
    scene: &str,
    width: u32,
    height: u32,
) -> Result<(Device, World), CommandError> {
    let device = Device::from_environment(None)?;
    let world = World::build(&device, desc, width, height)
        .map_err(|source| CommandError::World { scene: scene.into(), source })?;
    Ok((device, world))
}

/// Prints a warning on stderr unless `quiet` (a failed write to stderr is not an error).
pub fn warn(quiet: bool, message: &str) {
    if !quiet {
        irrgrad::outfile::warn(&format!("warning: {message}"));
    }
}

/// Loads a scene with the given treatment of meshes without normals and `-D` substitutions, and
/// reports its warnings on stderr unless quiet.
pub fn load_scene_with(
    path: &Path,
    quiet: bool,
    normals: &scene::normals::NormalOptions,
    defines: &[scene::mitsuba::Define],
) -> Result<SceneDescription, CommandError> {
    load_scene_for(
        path,
        quiet,
        &scene::LoadOptions { normals: *normals, defines: defines.to_vec(), ..Default::default() },
    )
}

/// [`load_scene_with`] with the command line's [`scene::LoadOptions`] (normals, camera, environment).
pub fn load_scene_for(
    path: &Path,
    quiet: bool,
    options: &scene::LoadOptions,
) -> Result<SceneDescription, CommandError> {
    if !path.exists() {
        return Err(CommandError::Usage(format!("{}: no such file", path.display())));
    }
    let desc = scene::load_with_options(path, options)?;
    for w in &desc.warnings {
        warn(quiet, w);
    }
    Ok(desc)
}

/// The integrator a request selects, made by the factory, with its warnings printed.
pub fn make_integrator(
    desc: &SceneDescription,
    kind: Option<IntegratorKind>,
    settings: &[(String, String)],
    quiet: bool,
) -> Result<integrator::Created, CommandError> {
    let (scene_kind, note) = IntegratorKind::for_scene(&desc.integrator);
    if kind.is_none() {
        if let Some(note) = note {
            warn(quiet, &note);
        }
    }
    let created = integrator::create(kind.unwrap_or(scene_kind), &desc.integrator, settings)?;
    for w in &created.warnings {
        warn(quiet, w);
    }
    // With `--bounces` the user chose the depth: no note.
    if !settings.iter().any(|(name, _)| name == "bounces") {
        let notes = [
            fewer_bounces_than_the_scene(desc, scene_kind, kind, &created),
            fewer_bounces_than_pbrt_v2s_cache(desc, kind.unwrap_or(scene_kind), &created),
        ];
        for note in notes.iter().flatten() {
            warn(quiet, note);
        }
    }
    Ok(created)
}

/// pbrt-v2's `maxindirectdepth` default: a pbrt-v2 `SurfaceIntegrator "irradiancecache"` that
/// does not set it takes direct light at three vertices of each gather path.
const PBRT_V2_INDIRECT_DEPTH: u32 = 3;

/// A note where a pbrt-v2 `SurfaceIntegrator "irradiancecache"` leaves `maxindirectdepth`
/// unset: pbrt-v2 then carries three bounces and irrgrad's cache its own default, one.
fn fewer_bounces_than_pbrt_v2s_cache(
    desc: &SceneDescription,
    chosen: IntegratorKind,
    created: &integrator::Created,
) -> Option<String> {
    let integrator = &desc.integrator;
    let said = ["maxindirectdepth", "bounces"].iter().any(|key| integrator.params.get(key).is_some());
    if chosen != IntegratorKind::IrradianceCache
        || integrator.dialect != Dialect::V2
        || integrator.name != "irradiancecache"
        || said
    {
        return None;
    }
    let carried = created.integrator.bounces();
    let at = integrator::location_prefix(integrator);
    (carried < PBRT_V2_INDIRECT_DEPTH).then(|| {
        format!(
            "{at}pbrt-v2's irradiancecache carries {PBRT_V2_INDIRECT_DEPTH} bounces when \"maxindirectdepth\" is unset, irrgrad's {carried} (--bounces {PBRT_V2_INDIRECT_DEPTH} matches pbrt-v2)"
        )
    })
}

/// A note where `--integrator` replaced the scene's path tracer by one with its own `bounces`
/// setting (the cache, brute force) that carries fewer bounces than the file's depth asks for:
/// the image is then darker than the scene's own integrator would make it, by design.
fn fewer_bounces_than_the_scene(
    desc: &SceneDescription,
    scene_kind: IntegratorKind,
    requested: Option<IntegratorKind>,
    created: &integrator::Created,
) -> Option<String> {
    let own_bounces = matches!(requested, Some(IntegratorKind::IrradianceCache | IntegratorKind::BruteForce));
    if scene_kind != IntegratorKind::Path || desc.integrator.name.is_empty() || !own_bounces {
        return None;
    }
    let asked = integrator::create(IntegratorKind::Path, &desc.integrator, &[]).ok()?.integrator.bounces();
    let carried = created.integrator.bounces();
    let at = integrator::location_prefix(&desc.integrator);
    (carried < asked).then(|| {
        format!(
            "{at}the scene's path tracer carries {asked} bounces, {} carries {carried} (--bounces {asked} matches the scene)",
            created.integrator.name()
        )
    })
}

/// Seconds spent in each phase of `render`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Phases {
    pub parse_s: f64,
    pub bvh_build_s: f64,
    pub render_s: f64,
    pub write_s: f64,
}

/// What `render --stats` writes (keys as documented in the README).
#[derive(Clone, Debug, Serialize)]
pub struct RenderStats {
    pub scene: String,
    pub integrator: &'static str,
    pub resolution: [u32; 2],
    /// The pixels rendered, [x0, x1, y0, y1] (half-open), when only part of the image was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop: Option<[u32; 4]>,
    pub spp: u32,
    /// The `sampler` setting (`sobol` or `independent`) and its seed.
    pub sampler: &'static str,
    pub seed: u32,
    /// The light sampler that ran (`light-sampler`; `all` for scenes with few lights).
    pub light_sampler: String,
    /// Diffuse bounces of indirect light the integrator computes.
    pub max_bounces: u32,
    pub samples: u64,
    pub threads: usize,
    pub embree_version: String,
    /// Embree's code path (`isa`): with the version, what decides the rounding of every hit.
    pub embree_isa: &'static str,
    /// Scenes traced in Embree's robust mode (`--watertight`).
    pub embree_watertight: bool,
    pub triangles: usize,
    pub phases: Phases,
    pub rays: u64,
    pub rays_per_second: f64,
    /// The integrator's own figures (the irradiance cache's records, lookups, passes, …), as
    /// top-level keys.
    #[serde(flatten)]
    pub details: serde_json::Map<String, serde_json::Value>,
}

/// Everything `render` produced, for callers that want more than the files.
pub struct RenderReport {
    pub output: RenderOutput,
    pub stats: RenderStats,
    pub exr: PathBuf,
}

/// A render as `render` sets it up: the scene loaded and built, its integrator made, the
/// options and output checked. `irrgrad farm` prepares every step the same way.
pub struct Prepared {
    pub desc: SceneDescription,
    pub world: World,
    pub device: Device,
    pub created: integrator::Created,
    pub opts: RenderOptions,
    pub exr: PathBuf,
    pub width: u32,
    pub height: u32,
    pub triangles: usize,
    pub parse_s: f64,
    pub bvh_build_s: f64,
}

/// Loads and builds what `req` renders and checks its outputs (nothing is written).
pub fn prepare(req: &RenderRequest) -> Result<Prepared, CommandError> {
    let t0 = Instant::now();
    let mut desc = load_scene_for(&req.scene, req.quiet, &req.load_options())?;
    let parse_s = t0.elapsed().as_secs_f64();

    let created = make_integrator(&desc, req.integrator, &req.settings, req.quiet)?;
    let (width, height) = req.resolution.unwrap_or((desc.film.width, desc.film.height));
    if width == 0 || height == 0 {
        return Err(CommandError::Usage(format!("resolution must be at least 1x1, got {width}x{height}")));
    }
    let spp = req.spp.or(desc.pixel_samples).unwrap_or(16);
    if spp == 0 {
        return Err(CommandError::Usage("samples per pixel must be at least 1".into()));
    }
    let exr = req.output.clone().unwrap_or_else(|| default_output(&req.scene, &desc));
    check_outputs(req, &exr, &desc)?;
    let cache = created.integrator.name() == IntegratorKind::IrradianceCache.name();
    check_memory(&MemoryEstimate::of(&desc, width, height, cache), req.ignore_memory_limit)?;
    let threads = thread_count(req.threads, req.quiet);

    let t1 = Instant::now();
    let triangles = desc.triangle_count();
    // The world takes the meshes (no second copy at the BVH build's peak); `desc` keeps the rest.
    let device = Device::from_environment(req.embree_config.as_deref())?.watertight(req.watertight);
    let mut world = World::build_taking(&device, &mut desc, width, height)
        .map_err(|source| CommandError::World { scene: req.scene.display().to_string(), source })?;
    world.lights.set_kind(created.light_sampler);
    world.lights.set_camera_samples(spp);
    let bvh_build_s = t1.elapsed().as_secs_f64();
    if let Some(note) = too_few_samples_for_the_filter(&world.pixel_filter, &desc.film.filter, spp) {
        warn(req.quiet, &note);
    }

    let crop = match req.crop.or(desc.film.crop) {
        Some(c) => Some(irrgrad_math::crop::resolve(&c, width, height)?).filter(|b| !b.is_full(width, height)),
        None => None,
    };
    let opts = RenderOptions {
        spp,
        threads,
        progress: !req.quiet,
        aov: req.aov,
        sampler: created.sampler,
        adaptive: created.adaptive,
        crop,
    };
    Ok(Prepared { desc, world, device, created, opts, exr, width, height, triangles, parse_s, bvh_build_s })
}

/// A note when a filter with negative lobes gets too few samples a pixel for them: more than
/// 1 % of the pixels would be made from its positive part alone
/// ([`irrgrad::pixel_filter::PixelFilter::positive_part_share`]), with the sample count from
/// which it is below 1 %.
fn too_few_samples_for_the_filter(
    filter: &irrgrad::pixel_filter::PixelFilter,
    desc: &irrgrad::scene::FilterDesc,
    spp: u32,
) -> Option<String> {
    let share = filter.positive_part_share(spp);
    if share <= 0.01 {
        return None;
    }
    let enough = (1..=16).map(|i| spp << i).find(|&n| filter.positive_part_share(n) <= 0.01)?;
    Some(format!(
        "{} at {spp} spp: up to about {:.0} % of the pixels have too few samples for its negative lobes and are made from its positive part alone; {enough} spp or more renders it as written",
        desc.describe(),
        share * 100.0
    ))
}

/// `irrgrad render`: loads, builds, renders and writes the EXR (+ PNG, + stats JSON).
pub fn render(req: &RenderRequest) -> Result<RenderReport, CommandError> {
    let prepared = prepare(req)?;
    let output = prepared.created.integrator.render(&prepared.world, &prepared.opts)?;
    write_render(req, &prepared, output)
}

/// Writes a prepared render's `output` as `render` does: the EXR with its `irrgrad.render`
/// attribute, the PNG, the stats JSON and the summary line.
pub fn write_render(
    req: &RenderRequest,
    prepared: &Prepared,
    mut output: RenderOutput,
) -> Result<RenderReport, CommandError> {
    let Prepared { desc, world, device, created, opts, exr, width, height, .. } = prepared;
    let (width, height, spp) = (*width, *height, opts.spp);
    output.film.render_info = Some(render_info(desc, world, req, created.integrator.name(), spp, created.sampler));

    let t2 = Instant::now();
    output.film.write_exr(exr)?;
    if let Some(png) = &req.png {
        output.film.write_png(png)?;
    }
    let write_s = t2.elapsed().as_secs_f64();

    let stats = RenderStats {
        scene: req.scene.display().to_string(),
        integrator: created.integrator.name(),
        resolution: [width, height],
        crop: opts.crop.map(|b| [b.x0, b.x1, b.y0, b.y1]),
        spp,
        sampler: created.sampler.kind.name(),
        seed: created.sampler.seed,
        light_sampler: world.lights.describe(),
        max_bounces: created.integrator.bounces(),
        samples: opts.crop.map_or(width as u64 * height as u64, |b| b.pixel_count() as u64) * spp as u64,
        threads: output.threads,
        embree_version: device.version_string(),
        embree_isa: device.config().isa.name(),
        embree_watertight: device.is_watertight(),
        triangles: prepared.triangles,
        phases: Phases {
            parse_s: prepared.parse_s,
            bvh_build_s: prepared.bvh_build_s,
            render_s: output.seconds,
            write_s,
        },
        rays: output.rays,
        rays_per_second: output.rays as f64 / output.seconds.max(1e-9),
        details: output.details.clone(),
    };
    if let Some(path) = &req.stats {
        let text = serde_json::to_string_pretty(&stats).unwrap_or_default();
        irrgrad::outfile::write_bytes(path, text.as_bytes())?;
    }
    if !req.quiet {
        irrgrad::outfile::warn(&format!(
            "{}: {width}x{height}, {spp} spp, {:.2} s render, {:.1} Mrays/s -> {}",
            req.scene.display(),
            output.seconds,
            stats.rays_per_second / 1e6,
            exr.display()
        ));
    }
    Ok(RenderReport { output, stats, exr: exr.clone() })
}

/// What decides a render's pixels, for the EXR's `irrgrad.render` attribute: tiles of one frame
/// must agree on it (`assemble`). Fingerprints of the scene, its camera and integrator
/// directive, and of the integrator flags (less those naming output files).
fn render_info(
    desc: &SceneDescription,
    world: &World,
    req: &RenderRequest,
    integrator: &str,
    spp: u32,
    sampler: Sampler,
) -> String {
    use irrgrad_math::fingerprint::Fnv64;
    let mut camera = Fnv64::default();
    camera.of(&desc.camera).of(&desc.integrator.params);
    let mut flags = Fnv64::default();
    for (k, v) in req.settings.iter().filter(|(k, _)| !matches!(k.as_str(), "cache-out" | "show-records")) {
        flags.str(k).str(v);
    }
    format!(
        "scene {:016x} camera {:016x} integrator {integrator} spp {spp} sampler {} seed {} settings {:016x} tracer {}",
        world.scene_fingerprint,
        camera.finish(),
        sampler.kind.name(),
        sampler.seed,
        flags.finish(),
        world.code_path().to_string().replace(' ', "-")
    )
}

/// `irrgrad convert`: loads `scene` and writes it as the pbrt-v4 file `output`; returns a
/// summary (the files written, then one line per approximation).
pub fn convert(scene: &Path, output: &Path, normals: &scene::normals::NormalOptions) -> Result<String, CommandError> {
    irrgrad::outfile::check_extension("convert -o", output, "pbrt", "pbrt-v4", "")?;
    let desc = load_scene_with(scene, true, normals, &[])?;
    irrgrad::outfile::check_outputs(&[("convert -o", output)], &desc.inputs)?;
    let done = scene::pbrt::write::write_pbrt_v4(&desc, output)?;
    let mut out = format!("{}: {} files written\n", output.display(), done.files.len());
    for note in &done.notes {
        out += &format!("note: {note}\n");
    }
    Ok(out)
}

/// Refuses, before anything is rendered, outputs that cannot be written, that are an input
/// (the scene, a file it reads, `--cache-in`) or that name one file twice, and an `-o` or
/// `--png` whose extension says another format.
fn check_outputs(req: &RenderRequest, exr: &Path, desc: &SceneDescription) -> Result<(), CommandError> {
    let setting = |name: &str| req.settings.iter().rev().find(|(k, _)| k == name).map(|(_, v)| PathBuf::from(v));
    let (cache_out, show_records, cache_in) = (setting("cache-out"), setting("show-records"), setting("cache-in"));
    let outputs: Vec<(&str, &Path)> = [
        ("-o", Some(exr)),
        ("--png", req.png.as_deref()),
        ("--stats", req.stats.as_deref()),
        ("--cache-out", cache_out.as_deref()),
        ("--show-records", show_records.as_deref()),
    ]
    .into_iter()
    .filter_map(|(flag, path)| Some((flag, path?)))
    .collect();
    let mut inputs: Vec<PathBuf> = std::iter::once(req.scene.clone()).chain(cache_in).collect();
    inputs.extend(desc.inputs.iter().cloned());
    irrgrad::outfile::check_outputs(&outputs, &inputs)?;
    irrgrad::outfile::check_extension("-o", exr, "exr", "OpenEXR", "use --png for a PNG")?;
    if let Some(png) = &req.png {
        irrgrad::outfile::check_extension("--png", png, "png", "PNG", "")?;
    }
    Ok(())
}

/// The EXR name when `-o` is not given: the scene's `Film "filename"` with an `.exr`
/// extension, else the scene file's stem.
fn default_output(scene: &Path, desc: &SceneDescription) -> PathBuf {
    match &desc.film.filename {
        Some(name) => Path::new(name).with_extension("exr"),
        None => {
            let stem = scene.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "out".into());
            let stem = stem.trim_end_matches(".gz").trim_end_matches(".pbrt").trim_end_matches(".xml");
            let stem = stem.trim_end_matches(".gltf").trim_end_matches(".glb").to_string();
            PathBuf::from(format!("{stem}.exr"))
        }
    }
}

/// `irrgrad info`: what the scene contains, as lines of text.
pub fn info(scene: &Path) -> Result<String, CommandError> {
    info_with(scene, &Default::default())
}

/// [`info`] with the given treatment of meshes without normals.
pub fn info_with(scene: &Path, normals: &scene::normals::NormalOptions) -> Result<String, CommandError> {
    info_for(scene, &scene::LoadOptions { normals: *normals, ..Default::default() })
}

/// [`info`] with the command line's [`scene::LoadOptions`] (normals, camera, environment).
pub fn info_for(scene: &Path, options: &scene::LoadOptions) -> Result<String, CommandError> {
    let desc = load_scene_for(scene, true, options)?;
    let mut shapes = [0usize; 2];
    let mut count = |s: &[scene::Shape]| {
        for shape in s {
            match shape.geometry {
                Geometry::Triangles(_) => shapes[0] += 1,
                Geometry::Sphere { .. } => shapes[1] += 1,
            }
        }
    };
    count(&desc.shapes);
    for i in &desc.instances {
        count(&desc.objects[i.object].shapes);
    }
    let (device, mut world) = build_world(&desc, &scene.display().to_string(), desc.film.width, desc.film.height)?;
    let (lo, hi) = world.bounds;
    let (kind, note) = IntegratorKind::for_scene(&desc.integrator);
    let created = integrator::create(kind, &desc.integrator, &[])?;
    world.lights.set_kind(created.light_sampler);
    world.lights.set_camera_samples(desc.pixel_samples.unwrap_or(16));
    let mut warnings = desc.warnings.clone();
    warnings.extend(note);
    warnings.extend(created.warnings.iter().cloned());
    let mut kinds: Vec<&str> = desc.materials.iter().map(|m| m.kind.as_str()).collect();
    kinds.sort();
    kinds.dedup();
    let mut out = String::new();
    out += &format!("scene:        {}\n", scene.display());
    let clamp = &desc.film.clamp;
    let mut limits = Vec::new();
    if clamp.max_component.is_finite() {
        limits.push(format!(", samples clamped to components of at most {}", clamp.max_component));
    }
    if clamp.max_luminance.is_finite() {
        limits.push(format!(", samples clamped to a luminance of at most {}", clamp.max_luminance));
    }
    out += &format!(
        "film:         {}x{}, {} spp, {}{}\n",
        desc.film.width,
        desc.film.height,
        desc.pixel_samples.unwrap_or(16),
        desc.film.filter.describe(),
        limits.concat()
    );
    let c = &desc.camera;
    let lens = if c.lens_radius > 0.0 {
        format!("a thin lens of radius {} focused at {}", c.lens_radius, c.focal_distance)
    } else {
        "a pinhole".to_string()
    };
    out += &format!("camera:       perspective, fov {}°, {lens}\n", c.fov_degrees);
    out += &format!("integrator:   {}, {} bounces\n", kind.name(), created.integrator.bounces());
    let all_shapes = || desc.shapes.iter().chain(desc.objects.iter().flat_map(|o| &o.shapes));
    let masked = all_shapes().filter(|s| s.alpha.is_some()).count();
    let masked = if masked > 0 { format!(", {masked} with alpha cut-outs") } else { String::new() };
    out += &format!(
        "shapes:       {} meshes, {} spheres, {} instances of {} objects{masked}\n",
        shapes[0],
        shapes[1],
        desc.instances.len(),
        desc.objects.len()
    );
    out += &format!("triangles:    {}\n", desc.triangle_count());
    out += &format!(
        "normals:      {} meshes given computed normals ({}, crease {}°)\n",
        desc.computed_normals,
        desc.normal_options.mode.name(),
        desc.normal_options.crease_degrees
    );
    if !desc.cameras.is_empty() {
        let names: Vec<String> = desc
            .cameras
            .iter()
            .enumerate()
            .map(|(i, c)| c.names.first().map_or(format!("{i}"), |n| format!("{i} \"{}\"", scene::clip(n.as_bytes()))))
            .collect();
        let chosen = desc.cameras.iter().position(|c| c.camera == desc.camera).unwrap_or(0);
        out += &format!("cameras:      {} ({}); rendering {chosen}\n", desc.cameras.len(), names.join(", "));
    }
    out += &format!("lights:       {} area, {} other\n", desc.area_light_count(), desc.lights.len());
    out += &format!("light sampler: {}\n", world.lights.describe());
    let textured = desc.materials.iter().filter(|m| m.reflectance.varies()).count();
    let textured = if textured > 0 { format!(", {textured} textured") } else { String::new() };
    out += &format!("materials:    {} ({}){textured}\n", desc.materials.len(), kinds.join(", "));
    for m in &world.environment.maps {
        let (w, h) = (m.image().width, m.image().height);
        out += &format!("environment:  {w}x{h} map ({:?}), importance-sampled\n", m.layout());
    }
    out +=
        &format!("bounds:       ({:.4}, {:.4}, {:.4}) .. ({:.4}, {:.4}, {:.4})\n", lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
    let estimate =
        MemoryEstimate::of(&desc, desc.film.width, desc.film.height, kind == IntegratorKind::IrradianceCache);
    out += &format!(
        "memory:       about {} at the film's size (film {}, cache {}, geometry {}); available {}\n",
        memory::human(estimate.total()),
        memory::human(estimate.film),
        memory::human(estimate.cache),
        memory::human(estimate.geometry),
        memory::available().map_or("unknown".into(), memory::human)
    );
    out += &format!("embree:       {}, code path {}\n", device.version_string(), device.config().isa);
    out += &format!("warnings:     {}\n", warnings.len());
    for w in &warnings {
        out += &format!("  {w}\n");
    }
    Ok(out)
}
