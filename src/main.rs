//! `irrgrad`: the command line. Parses arguments and calls the library.
use clap::{Parser, Subcommand, ValueEnum};
use irrgrad::app::{self, RenderRequest};
use irrgrad::render::IntegratorKind;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "irrgrad", version, about = "Offline renderer on Embree for irradiance-caching studies")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Integrator {
    /// Direct light only.
    Direct,
    /// Reference path tracer (next-event estimation, --max-bounces diffuse bounces).
    Path,
    /// Ward's irradiance cache with gradients.
    Irradiancecache,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (pbrt, OBJ or PLY) to OpenEXR, with an optional PNG preview.
    #[command(allow_negative_numbers = true)]
    Render(RenderArgs),
    /// Print what a scene contains: shapes, triangles, lights, materials, bounds, warnings.
    Info { scene: PathBuf },
    /// Write a procedural terrain mesh of about N triangles as binary PLY (for large-mesh tests).
    Generate {
        /// Output PLY file.
        output: PathBuf,
        /// Approximate triangle count.
        #[arg(long, default_value_t = 2_000_000)]
        triangles: usize,
    },
    /// Print a benchmark table (parse, BVH build, ray throughput, path-tracer samples/s).
    Bench(BenchArgs),
    /// Render every fill order × gradients × error threshold with the irradiance cache, compare
    /// each with a path-traced reference, and write DIR/report.html, report.md, results.csv/json.
    #[command(allow_negative_numbers = true)]
    Compare(CompareArgs),
}

/// `compare`: the list flags replace the cache's single `--error` / `--gradients` (renamed
/// away from the flattened cache flags, which keep every other irradiance-cache option).
#[derive(clap::Args)]
#[command(
    mut_arg("error", |a| a.long("cache-error").hide(true)),
    mut_arg("gradients", |a| a.long("cache-gradients").hide(true))
)]
struct CompareArgs {
    /// Scene file (.pbrt, .obj or .ply).
    scene: PathBuf,
    /// Output folder (created if missing): report.html, report.md, results.csv, results.json,
    /// PNGs and the cached reference (reference.exr + reference.json).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Fill orders, comma-separated (default: every order).
    #[arg(long, value_name = "LIST")]
    orders: Option<String>,
    /// Gradient terms, comma-separated: none, rotation, translation, both (default: none,both).
    #[arg(long = "gradients", id = "gradient_list", value_name = "LIST")]
    gradient_list: Option<String>,
    /// Error thresholds a, comma-separated (default: the scene's or 0.1; with --sweep
    /// 0.05,0.1,0.2,0.4).
    #[arg(long = "error", id = "error_list", value_name = "LIST")]
    error_list: Option<String>,
    /// Sweep the error threshold and draw error-vs-records curves per order × gradients.
    #[arg(long)]
    sweep: bool,
    /// Reference EXR instead of rendering one (its `indirect` layer, if any, gives the
    /// indirect-only comparison; `irrgrad render --aov` writes it).
    #[arg(long, value_name = "REF.exr", conflicts_with = "reference_spp")]
    reference: Option<PathBuf>,
    /// Samples per pixel of the path-traced reference [default: 1024].
    #[arg(long, value_name = "N")]
    reference_spp: Option<u32>,
    /// Samples per pixel of the arms (default: the scene's pixelsamples, else 16).
    #[arg(long)]
    spp: Option<u32>,
    /// Image size WxH (default: the reference file's, else the scene's Film).
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress lines, bars or warnings.
    #[arg(long, short)]
    quiet: bool,
    #[command(flatten)]
    cache: irrgrad::cache::args::CacheArgs,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file: .pbrt (pbrt-v2/v3/v4 subset), .obj or .ply; .gz is read transparently.
    scene: PathBuf,
    /// OpenEXR output (float RGB, ZIP). Default: the scene's Film filename, or SCENE.exr.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Also write an sRGB PNG preview.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Samples per pixel (default: the scene's pixelsamples, else 16).
    #[arg(long)]
    spp: Option<u32>,
    /// Integrator (default: the scene's).
    #[arg(long, value_enum)]
    integrator: Option<Integrator>,
    /// Diffuse bounces after the first hit for `path` (default: from the scene's maxdepth).
    #[arg(long)]
    max_bounces: Option<u32>,
    /// Image size WxH (default: the scene's Film).
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write timings and counters as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// No progress bar, warnings or summary.
    #[arg(long, short)]
    quiet: bool,
    #[command(flatten)]
    cache: irrgrad::cache::args::CacheArgs,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Smaller images and fewer rays (for a quick check).
    #[arg(long)]
    quick: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or("expected WxH, e.g. 512x512")?;
    let parse = |v: &str| v.trim().parse::<u32>().map_err(|_| format!("'{v}' is not a whole number"));
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 {
        return Err("width and height must be at least 1".into());
    }
    Ok((w, h))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Render(a) => {
            if a.threads == Some(0) {
                anyhow::bail!("--threads must be at least 1");
            }
            let request = RenderRequest {
                scene: a.scene,
                output: a.output,
                png: a.png,
                spp: a.spp,
                integrator: a.integrator.map(|i| match i {
                    Integrator::Direct => IntegratorKind::Direct,
                    Integrator::Path => IntegratorKind::Path,
                    Integrator::Irradiancecache => IntegratorKind::IrradianceCache,
                }),
                max_bounces: a.max_bounces,
                resolution: a.resolution,
                threads: a.threads,
                stats: a.stats,
                quiet: a.quiet,
                cache: a.cache,
            };
            app::render(&request)?;
        }
        Command::Generate { output, triangles } => {
            // output-safety: bounded triangle count, a .ply name, a writable output.
            irrgrad::procedural::check_triangle_count(triangles)?;
            irrgrad::outfile::check_extension("generate", &output, "ply", "binary PLY", "")?;
            irrgrad::outfile::check_outputs(&[("generate OUTPUT", &output)], &[])?;
            irrgrad::procedural::write_ply(&irrgrad::procedural::terrain(triangles), &output)?;
        }
        // output-safety: stdout errors are returned, not panics.
        Command::Info { scene } => irrgrad::outfile::print_stdout(&app::info(&scene)?)?,
        Command::Bench(b) => irrgrad::outfile::print_stdout(&irrgrad::bench::run(b.quick, b.threads.unwrap_or(0))?)?,
        Command::Compare(c) => {
            use irrgrad::compare::{self, CompareRequest, ReferenceSource};
            let mut req = CompareRequest::new(c.scene, c.out);
            if let Some(list) = &c.orders {
                req.orders = compare::parse_orders(list)?;
            }
            if let Some(list) = &c.gradient_list {
                req.gradients = compare::parse_gradients(list)?;
            }
            req.errors = c.error_list.as_deref().map(compare::parse_errors).transpose()?;
            req.sweep = c.sweep;
            req.reference = match c.reference {
                Some(path) => ReferenceSource::File(path),
                None => ReferenceSource::Render { spp: c.reference_spp.unwrap_or(compare::DEFAULT_REFERENCE_SPP) },
            };
            (req.spp, req.resolution, req.threads, req.quiet, req.cache) =
                (c.spp, c.resolution, c.threads, c.quiet, c.cache);
            compare::run(&req)?;
        }
    }
    Ok(())
}

fn main() {
    // output-safety: SIGINT/SIGTERM remove temporary output files, exit 130/143.
    if let Err(e) = irrgrad::outfile::install_signal_cleanup() {
        irrgrad::outfile::warn(&format!("irrgrad: warning: no signal handling: {e}"));
    }
    if let Err(e) = run(Cli::parse()) {
        // output-safety: a closed stdout pipe ends quietly; stderr write errors never panic.
        if irrgrad::outfile::is_broken_pipe(e.as_ref()) {
            std::process::exit(irrgrad::outfile::BROKEN_PIPE_EXIT);
        }
        irrgrad::outfile::warn(&format!("irrgrad: error: {e:#}"));
        std::process::exit(1);
    }
}
