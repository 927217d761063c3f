//! The commands behind the CLI: `render`, `info` and `bench`. `main.rs` only parses arguments.
use crate::embree::{Device, EmbreeError};
use crate::film::OutputError;
use crate::render::{IntegratorKind, RenderError, RenderOptions, RenderOutput};
use crate::scene::{self, Dialect, Geometry, SceneDescription, SceneError};
use crate::world::{World, WorldError};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Any error a command can end with; `main` prints it as one line.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Embree(#[from] EmbreeError),
    #[error("{scene}: {source}")]
    World { scene: String, source: WorldError },
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{0}")]
    Usage(String),
}

/// What the user asked of `render`; `None` means "as the scene file says".
#[derive(Clone, Debug, Default)]
pub struct RenderRequest {
    pub scene: PathBuf,
    pub output: Option<PathBuf>,
    pub png: Option<PathBuf>,
    pub spp: Option<u32>,
    pub integrator: Option<IntegratorKind>,
    pub max_bounces: Option<u32>,
    pub resolution: Option<(u32, u32)>,
    pub threads: Option<usize>,
    pub stats: Option<PathBuf>,
    pub quiet: bool,
    /// Irradiance-cache flags (and `--aov`), merged with the scene's parameters at load time.
    pub cache: crate::cache::args::CacheArgs,
}

/// The integrator and bounce count the scene file asks for (pbrt semantics per dialect).
pub fn scene_integrator(desc: &SceneDescription) -> (IntegratorKind, u32, Option<String>) {
    let params = &desc.integrator.params;
    let maxdepth = params.float("maxdepth").map(|d| d.max(0.0) as u32);
    // pbrt-v2: maxdepth N = N indirect bounces; v3/v4: N segments = N - 1 bounces.
    let bounces = |default_depth: u32| match desc.integrator.dialect {
        Dialect::V2 => maxdepth.unwrap_or(default_depth),
        Dialect::V3 => maxdepth.unwrap_or(default_depth).saturating_sub(1),
    };
    match desc.integrator.name.as_str() {
        "" | "path" | "volpath" => (IntegratorKind::Path, bounces(5), None),
        "directlighting" | "direct" => (IntegratorKind::Direct, 0, None),
        "irradiancecache" => (IntegratorKind::IrradianceCache, 1, None),
        other => (
            IntegratorKind::Path,
            bounces(5),
            Some(format!("integrator \"{other}\" is not supported; rendering with the path tracer")),
        ),
    }
}

/// Creates the Embree device and builds the world for `desc` at `width` × `height`;
/// `scene` names the scene in errors.
pub fn build_world(desc: &SceneDescription, scene: &str, width: u32, height: u32) -> Result<(Device, World), Error> {
    let device = Device::new("")?;
    let world = World::build(&device, desc, width, height)
        .map_err(|source| Error::World { scene: scene.to_string(), source })?;
    Ok((device, world))
}

/// Loads a scene and reports its warnings on stderr unless quiet.
pub fn load_scene(path: &Path, quiet: bool) -> Result<SceneDescription, Error> {
    if !path.exists() {
        return Err(Error::Usage(format!("{}: no such file", path.display())));
    }
    let desc = scene::load(path)?;
    if !quiet {
        for w in &desc.warnings {
            crate::outfile::warn(&format!("warning: {w}")); // output-safety: no panic on stderr errors
        }
    }
    Ok(desc)
}

/// Everything `render` produced, for callers that want more than the files.
pub struct RenderReport {
    pub output: RenderOutput,
    pub stats: serde_json::Value,
    pub exr: PathBuf,
}

/// `irrgrad render`: loads, builds, renders and writes the EXR (+ PNG, + stats JSON).
pub fn render(req: &RenderRequest) -> Result<RenderReport, Error> {
    let t0 = Instant::now();
    let desc = load_scene(&req.scene, req.quiet)?;
    let parse_s = t0.elapsed().as_secs_f64();

    let (scene_kind, scene_bounces, note) = scene_integrator(&desc);
    let integrator = req.integrator.unwrap_or(scene_kind);
    if req.integrator.is_none() && !req.quiet {
        if let Some(n) = note {
            crate::outfile::warn(&format!("warning: {n}")); // output-safety
        }
    }
    let (width, height) = req.resolution.unwrap_or((desc.film.width, desc.film.height));
    if width == 0 || height == 0 {
        return Err(Error::Usage(format!("resolution must be at least 1x1, got {width}x{height}")));
    }
    let spp = req.spp.or(desc.pixel_samples).unwrap_or(16);
    if spp == 0 {
        return Err(Error::Usage("samples per pixel must be at least 1".into()));
    }
    let mut cache =
        req.cache.settings(&desc.integrator).map_err(|e| Error::Usage(format!("{}: {e}", req.scene.display())))?;
    cache.scene_fingerprint = Some(crate::cache::file::scene_fingerprint(&desc));
    if integrator == IntegratorKind::IrradianceCache && !req.quiet {
        for w in &cache.warnings {
            crate::outfile::warn(&format!("warning: {w}")); // output-safety
        }
    }
    let threads = req.threads.unwrap_or(0);
    let exr = req.output.clone().unwrap_or_else(|| default_output(&req.scene, &desc));
    // output-safety: every output checked before rendering (writable, not an input, no two alike).
    let outputs: Vec<(&str, &Path)> = [
        ("-o", Some(exr.as_path())),
        ("--png", req.png.as_deref()),
        ("--stats", req.stats.as_deref()),
        ("--cache-out", req.cache.cache_out.as_deref()),
        ("--show-records", req.cache.show_records.as_deref()),
    ]
    .into_iter()
    .filter_map(|(flag, path)| Some((flag, path?)))
    .collect();
    let inputs: Vec<PathBuf> = std::iter::once(req.scene.clone()).chain(req.cache.cache_in.clone()).collect();
    crate::outfile::check_outputs(&outputs, &inputs)?;
    crate::outfile::check_extension("-o", &exr, "exr", "OpenEXR", "use --png for a PNG")?;
    if let Some(png) = &req.png {
        crate::outfile::check_extension("--png", png, "png", "PNG", "")?;
    }

    let t1 = Instant::now();
    let (device, world) = build_world(&desc, &req.scene.display().to_string(), width, height)?;
    let build_s = t1.elapsed().as_secs_f64();

    let opts = RenderOptions {
        integrator,
        spp,
        max_bounces: req.max_bounces.unwrap_or(scene_bounces),
        threads,
        progress: !req.quiet,
        aov: cache.aov,
        cache,
    };
    let output = crate::render::render(&world, &opts)?;

    let t2 = Instant::now();
    output.film.write_exr(&exr)?;
    if let Some(png) = &req.png {
        output.film.write_png(png)?;
    }
    let write_s = t2.elapsed().as_secs_f64();

    let mut stats = json!({
        "scene": req.scene.display().to_string(),
        "integrator": format!("{:?}", opts.integrator).to_lowercase(),
        "resolution": [width, height],
        "spp": spp,
        "max_bounces": opts.max_bounces,
        "samples": width as u64 * height as u64 * spp as u64,
        "threads": output.threads,
        "embree_version": device.version_string(),
        "triangles": desc.triangle_count(),
        "phases": { "parse_s": parse_s, "bvh_build_s": build_s, "render_s": output.seconds, "write_s": write_s },
        "rays": output.rays,
        "rays_per_second": output.rays as f64 / output.seconds.max(1e-9),
    });
    if let Some(map) = stats.as_object_mut() {
        map.extend(output.extra.clone());
    }
    if let Some(path) = &req.stats {
        let text = serde_json::to_string_pretty(&stats).unwrap_or_default();
        crate::film::write_bytes(path, text.as_bytes())?;
    }
    if !req.quiet {
        crate::outfile::warn(&format!(
            "{}: {width}x{height}, {spp} spp, {:.2} s render, {:.1} Mrays/s -> {}",
            req.scene.display(),
            output.seconds,
            output.rays as f64 / output.seconds.max(1e-9) / 1e6,
            exr.display()
        )); // output-safety
    }
    Ok(RenderReport { output, stats, exr })
}

/// The EXR name when `-o` is not given: the scene's `Film "filename"` with an `.exr`
/// extension, else the scene file's stem.
fn default_output(scene: &Path, desc: &SceneDescription) -> PathBuf {
    match &desc.film.filename {
        Some(name) => Path::new(name).with_extension("exr"),
        None => {
            let stem = scene.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "out".into());
            let stem = stem.trim_end_matches(".gz").trim_end_matches(".pbrt").to_string();
            PathBuf::from(format!("{stem}.exr"))
        }
    }
}

/// `irrgrad info`: what the scene contains, as lines of text.
pub fn info(scene: &Path) -> Result<String, Error> {
    let desc = load_scene(scene, true)?;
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
    let (device, world) = build_world(&desc, &scene.display().to_string(), desc.film.width, desc.film.height)?;
    let (lo, hi) = world.bounds;
    let (kind, bounces, _) = scene_integrator(&desc);
    let mut kinds: Vec<&str> = desc.materials.iter().map(|m| m.kind.as_str()).collect();
    kinds.sort();
    kinds.dedup();
    let mut out = String::new();
    out += &format!("scene:        {}\n", scene.display());
    out +=
        &format!("film:         {}x{}, {} spp\n", desc.film.width, desc.film.height, desc.pixel_samples.unwrap_or(16));
    out += &format!("integrator:   {:?}, {} bounces\n", kind, bounces);
    out += &format!(
        "shapes:       {} meshes, {} spheres, {} instances of {} objects\n",
        shapes[0],
        shapes[1],
        desc.instances.len(),
        desc.objects.len()
    );
    out += &format!("triangles:    {}\n", desc.triangle_count());
    out += &format!("lights:       {} area, {} other\n", desc.area_light_count(), desc.lights.len());
    out += &format!("materials:    {} ({})\n", desc.materials.len(), kinds.join(", "));
    out +=
        &format!("bounds:       ({:.4}, {:.4}, {:.4}) .. ({:.4}, {:.4}, {:.4})\n", lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
    out += &format!("embree:       {}\n", device.version_string());
    out += &format!("warnings:     {}\n", desc.warnings.len());
    for w in &desc.warnings {
        out += &format!("  {w}\n");
    }
    Ok(out)
}
