//! `irrgrad`: the command line. Parses arguments (clap lives only here) and calls the library.
//! The integrator-setting flags are made from the library's setting declarations
//! ([`irrgrad::integrator::all_settings`]), so each setting's flag, help, default and range are
//! written once.
use clap::builder::PossibleValuesParser;
use clap::{Arg, ArgMatches, Parser, Subcommand};
use irrgrad::integrator::{all_settings, IntegratorKind};
use irrgrad_cli::app::{self, RenderRequest};
use irrgrad_math::settings::{Choice, Kind, Spec};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "irrgrad", version, about = "Offline renderer on Embree for irradiance-caching studies")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (pbrt, Mitsuba 3 XML, glTF 2.0, OBJ or PLY) to OpenEXR, with an optional PNG preview.
    #[command(allow_negative_numbers = true)]
    Render(RenderArgs),
    /// Print what a scene contains: shapes, triangles, lights, materials, bounds, warnings.
    Info {
        scene: PathBuf,
        #[command(flatten)]
        normals: NormalArgs,
        #[command(flatten)]
        view: ViewArgs,
    },
    /// Write any scene irrgrad loads as a pbrt-v4 file (meshes as PLY and image textures as EXR
    /// in OUT_STEM-files/ beside it), to check a conversion with pbrt itself.
    Convert {
        scene: PathBuf,
        /// The pbrt-v4 file to write.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        normals: NormalArgs,
    },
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
    /// Put tiles rendered with --crop together into one frame: they must cover the image
    /// exactly once and come from the same scene and settings.
    Assemble(AssembleArgs),
    /// Split an irradiance-cache render over processes or machines (Slurm), pass by pass,
    /// with the records and image of `render` bit for bit.
    Farm {
        #[command(subcommand)]
        command: FarmCommand,
    },
}

/// `irrgrad farm`: the steps of a split render over a shared job directory.
#[derive(Subcommand)]
enum FarmCommand {
    /// Check that a render can be split and write its plan into JOBDIR (takes `render`'s
    /// arguments: scene, -o, --spp, integrator settings, ...).
    #[command(allow_negative_numbers = true)]
    Plan {
        /// Tiles each pass is split into (interleaved 32x32-pixel blocks).
        #[arg(long)]
        tiles: u32,
        /// The job directory (shared by every machine).
        #[arg(long, value_name = "JOBDIR")]
        out: PathBuf,
        /// Also write Slurm batch scripts and JOBDIR/slurm/submit.sh.
        #[arg(long)]
        slurm: bool,
        #[command(flatten)]
        render: Box<RenderArgs>,
    },
    /// Run one pass over one tile.
    Pass {
        jobdir: PathBuf,
        #[arg(long)]
        pass: usize,
        #[arg(long)]
        tile: u32,
        /// Worker threads (default: the plan's, else all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Merge the tiles' records of one pass into the cache of the next.
    Merge {
        jobdir: PathBuf,
        #[arg(long)]
        pass: usize,
    },
    /// Write the frame from every pass's tiles.
    Assemble { jobdir: PathBuf },
    /// Run every step not done yet.
    Run {
        jobdir: PathBuf,
        /// With child processes on this machine (for a cluster, JOBDIR/slurm/submit.sh).
        #[arg(long)]
        local: bool,
        /// Tiles run at a time (default: the cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Threads of each tile's process (default: all the cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Which steps are done.
    Status { jobdir: PathBuf },
}

/// The integrator-setting flags, one per declared setting except `SKIP` (by name).
#[derive(Clone, Debug, Default)]
struct SettingFlags<const COMPARE: bool> {
    /// (setting name, value as typed); switches without a value are "on".
    values: Vec<(String, String)>,
}

impl<const COMPARE: bool> SettingFlags<COMPARE> {
    /// `compare` has its own list flags for these settings.
    fn offered(spec: &Spec) -> bool {
        !(COMPARE && matches!(spec.name, "error" | "gradients" | "order"))
    }
}

impl<const COMPARE: bool> clap::FromArgMatches for SettingFlags<COMPARE> {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let values = all_settings()
            .into_iter()
            .filter(|s| Self::offered(s))
            .filter_map(|s| m.get_one::<String>(s.name).map(|v| (s.name.to_string(), v.clone())))
            .collect();
        Ok(SettingFlags { values })
    }
    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

impl<const COMPARE: bool> clap::Args for SettingFlags<COMPARE> {
    fn augment_args(mut cmd: clap::Command) -> clap::Command {
        for spec in all_settings().into_iter().filter(|s| Self::offered(s)) {
            let mut arg = Arg::new(spec.name)
                .long(spec.name)
                .value_name(spec.value_name)
                .help(spec.long_help())
                .help_heading("Integrator settings");
            arg = match spec.kind {
                Kind::Choice(names) => arg.value_parser(PossibleValuesParser::new(names.iter().copied())),
                Kind::Switch => arg.value_parser(PossibleValuesParser::new(["on", "off"])),
                _ => arg,
            };
            cmd = cmd.arg(arg);
        }
        cmd
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

/// Which camera renders and what light the command line adds (every format).
#[derive(clap::Args, Clone, Debug)]
struct ViewArgs {
    /// The scene camera to use, by name or index (glTF scenes may place several; default: the
    /// first).
    #[arg(long, value_name = "NAME|INDEX")]
    camera: Option<String>,
    /// Add a uniform environment light of this radiance (one value for grey), e.g. for scenes
    /// without lights.
    #[arg(long, value_name = "R,G,B", value_parser = parse_environment)]
    environment: Option<[f32; 3]>,
    /// Set a Mitsuba scene parameter: `$NAME` in the XML reads VALUE (repeatable; wins over the
    /// scene's `<default>`).
    #[arg(short = 'D', long = "define", value_name = "NAME=VALUE", value_parser = parse_define)]
    defines: Vec<irrgrad::scene::mitsuba::Define>,
}

fn parse_environment(s: &str) -> Result<[f32; 3], String> {
    let values: Result<Vec<f32>, String> =
        s.split(',').map(|v| v.trim().parse::<f32>().map_err(|_| format!("'{}' is not a number", v.trim()))).collect();
    let rgb = match values?.as_slice() {
        [g] => [*g; 3],
        [r, g, b] => [*r, *g, *b],
        _ => return Err("expected R,G,B (or one value for grey), e.g. 1,1,1".into()),
    };
    if rgb.iter().any(|v| !v.is_finite() || *v < 0.0) {
        return Err("the radiance must be finite and non-negative".into());
    }
    Ok(rgb)
}

/// How meshes without normals are shaded (`irrgrad::scene::normals`).
#[derive(clap::Args, Clone, Debug)]
struct NormalArgs {
    /// Meshes without vertex normals: `smooth` computes angle-weighted vertex normals at load
    /// (edges sharper than --crease-angle stay sharp), `face` shades them with face normals.
    /// A pbrt shape's "bool facenormals" overrides it.
    #[arg(long, value_name = "smooth|face", default_value = "smooth",
          value_parser = PossibleValuesParser::new(irrgrad::scene::normals::NormalMode::NAMES))]
    normals: String,
    /// Crease angle in degrees for --normals smooth: faces meeting at more than this keep their
    /// edge (a pbrt shape's "float creaseangle" overrides it).
    #[arg(long, value_name = "DEG", default_value_t = irrgrad::scene::normals::DEFAULT_CREASE_DEGREES,
          value_parser = parse_crease)]
    crease_angle: f32,
}

impl NormalArgs {
    fn options(&self) -> irrgrad::scene::normals::NormalOptions {
        use irrgrad::scene::normals::{NormalMode, NormalOptions};
        NormalOptions {
            mode: NormalMode::from_name(&self.normals).unwrap_or_default(),
            crease_degrees: self.crease_angle,
        }
    }
}

fn parse_crease(s: &str) -> Result<f32, String> {
    let deg: f32 = s.trim().parse().map_err(|_| format!("'{s}' is not a number"))?;
    irrgrad::scene::normals::NormalOptions { crease_degrees: deg, ..Default::default() }.check()?;
    Ok(deg)
}

/// `compare`: the list flags replace the single `--error` / `--gradients` / `--order`.
#[derive(clap::Args)]
struct CompareArgs {
    /// Scene file (.pbrt, .obj or .ply).
    scene: PathBuf,
    /// Output folder (created if missing): report.html, report.md, results.csv, results.json,
    /// PNGs and the cached reference (reference.exr + reference.json).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Fill orders, comma-separated (default: every deterministic order).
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
    /// The reference: `bruteforce` (default: a full gather at every camera sample of the arms,
    /// no cache), `path` (the path tracer), or an EXR file (its `indirect` layer, if any, gives
    /// the indirect-only comparison; `irrgrad render --aov` writes it; write `./path` for a
    /// file of that name).
    #[arg(long, value_name = "bruteforce|path|REF.exr")]
    reference: Option<PathBuf>,
    /// Bounce rays per camera sample of a fixed-size brute-force reference [default: sized to
    /// the arms: independent batches of 4096 / spp rays (256 to 4096) until the reference's
    /// estimated error is at most a tenth of the best arm's, at most 16 batches].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    reference_rays: Option<u32>,
    /// Samples per pixel of a fixed-size path-traced reference (implies `--reference path`)
    /// [default: sized to the arms, in batches of 256 spp, as for the brute force].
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
    normals: NormalArgs,
    #[command(flatten)]
    settings: SettingFlags<true>,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file: .pbrt (pbrt-v2/v3/v4 subset), .xml (Mitsuba 3), .obj, .ply (.gz read
    /// transparently), or glTF 2.0 (.gltf, .glb).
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
    #[arg(long, value_parser = PossibleValuesParser::new(IntegratorKind::NAMES.iter().copied()))]
    integrator: Option<String>,
    /// Image size WxH (default: the scene's Film).
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write timings and counters as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Add the integrator's AOV layers to the EXR (path/direct/bruteforce: direct, indirect;
    /// irradiancecache: also irradiance, records, one_sidedness).
    #[arg(long)]
    aov: bool,
    /// No progress bar, warnings or summary.
    #[arg(long, short)]
    quiet: bool,
    /// Render even when the memory estimate (see `irrgrad info`) exceeds the available memory.
    #[arg(long)]
    ignore_memory_limit: bool,
    /// Render only this part of the image, in fractions of it (pbrt's cropwindow; pixels
    /// ceil(x0·width) to ceil(x1·width)); the EXR's data window is the tile, for `assemble`.
    #[arg(long, value_name = "X0,X1,Y0,Y1", conflicts_with = "pixel_bounds")]
    crop: Option<String>,
    /// Render only these pixels [x0, x1) × [y0, y1) (pbrt-v4's pixelbounds).
    #[arg(long, value_name = "X0,X1,Y0,Y1")]
    pixel_bounds: Option<String>,
    /// Embree device options, appended to IRRGRAD_EMBREE_CONFIG's (e.g. `isa=sse4.2` runs Embree's
    /// SSE4.2 code path, as on an older CPU; `threads=1`). The code path is always pinned: the
    /// widest this CPU runs unless `isa=` or `max_isa=` says otherwise.
    #[arg(long, value_name = "OPTIONS")]
    embree_config: Option<String>,
    /// Trace every ray in Embree's robust mode, where no ray slips between two triangles that
    /// share an edge. By default only camera rays are (their regular patterns can line up with
    /// an edge); rays leaving surfaces take a second BVH without it (scenes of up to 2 M
    /// triangles), 5–10 % faster renders, where a ray aimed exactly at an edge may slip through.
    #[arg(long)]
    watertight: bool,
    #[command(flatten)]
    normals: NormalArgs,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    settings: SettingFlags<false>,
}

/// `assemble`: tiles from `render --crop` into one frame.
#[derive(clap::Args)]
struct AssembleArgs {
    /// Tile EXRs (written by `render --crop` or `--pixel-bounds`).
    #[arg(required = true)]
    tiles: Vec<PathBuf>,
    /// The frame (OpenEXR).
    #[arg(short, long)]
    output: PathBuf,
    /// Also write an sRGB PNG preview.
    #[arg(long)]
    png: Option<PathBuf>,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// The full suite at full sizes (512² images, more rays and repeats): several minutes once
    /// its references exist, over twenty the first time. Without it every row runs at quick
    /// sizes (128²), in about two to three minutes on two cores.
    #[arg(long)]
    all: bool,
    /// Only the peer tables: the cache against POV-Ray and Radiance on the write-up room, against
    /// POV-Ray on the Cornell box, the path tracer against Mitsuba 3 (each run when installed).
    #[arg(long)]
    peers: bool,
    /// Only the light-sampling rows (Cornell box nsamples, many-light samplers).
    #[arg(long)]
    lights: bool,
    /// Only the real-scene rows (dragon, 10M-triangle terrain, dense instances).
    #[arg(long)]
    real_scenes: bool,
    /// Only the gather-ray rows: the cache's gathers against the same rays through bare Embree
    /// calls, one ray a call and in packets of eight and sixteen (one thread each, write-up scene).
    #[arg(long)]
    gathers: bool,
    /// Only the loading rows: one big mesh written as binary PLY (from pbrt and from Mitsuba
    /// XML), .glb and .gltf + .bin in a temporary folder ($TMPDIR; about 3× --loading-mb of
    /// disk), each loaded as `render` loads it, then its BVH built.
    #[arg(long)]
    loading: bool,
    /// Only the scene family: generated scenes (instanced scanned meshes, tiny boxes, terrain;
    /// instance counts, scales, spp and sizes drawn from --family-seed), the cache's time over
    /// the path tracer's at equal error on each, references with their own seed. Long: tens of
    /// minutes at full sizes (--all), a few at quick ones.
    #[arg(long)]
    family: bool,
    /// Only the defaults: the cache at its defaults and at single changes of them (error, gather
    /// rays, adaptive rays, minimum pixel spacing) on the write-up room at 1 and 4 spp with
    /// pbrt-v2's spacing, the Cornell box, the conference room and dense instanced dragons;
    /// efficiency 1/(MARE²·s) over the defaults' per scene, and the worst scene.
    #[arg(long)]
    defaults: bool,
    /// Only the many-light family: quad lights (100 to 100,000) and emissive meshes drawn from
    /// --family-seed (--family-scenes of them, after a fixed 2,000-quad scene), direct light with
    /// each light sampler, time, relMSE and efficiency against references of their own seed.
    #[arg(long)]
    many_lights: bool,
    /// Seed of --family's scenes.
    #[arg(long, value_name = "N", default_value_t = 1)]
    family_seed: u64,
    /// Scenes in --family.
    #[arg(long, value_name = "N", default_value_t = 12, value_parser = clap::value_parser!(u64).range(1..=1000))]
    family_scenes: u64,
    /// Size of each mesh file of --loading, in MB.
    #[arg(long, value_name = "MB", default_value_t = 1024, value_parser = clap::value_parser!(u64).range(1..=3500))]
    loading_mb: u64,
    /// Bounce rays per camera sample of the peer table's brute-force reference [default: 4096, 16384
    /// without --all; rendered once, then read from the work folder's bench-references/].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    reference_rays: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// The shipped scenes [default: $IRRGRAD_SCENES, else scenes in the current directory].
    #[arg(long, value_name = "DIR")]
    scenes: Option<PathBuf>,
    /// The real scenes written elsewhere; rows whose scene is absent are skipped [default:
    /// $IRRGRAD_SHARED_SCENES, else ../shared/scenes of the current directory].
    #[arg(long, value_name = "DIR")]
    shared_scenes: Option<PathBuf>,
    /// Where references and peer renders are kept [default: $IRRGRAD_WORK_DIR, else target in
    /// the current directory].
    #[arg(long, value_name = "DIR")]
    work_dir: Option<PathBuf>,
}

impl BenchArgs {
    /// Sets the lab's folders from the flags (else the environment, else the current
    /// directory's) and checks that the shipped scenes are there.
    fn init_dirs(&self) -> anyhow::Result<()> {
        let env = irrgrad_cli::dirs::Dirs::from_env();
        let dirs = irrgrad_cli::dirs::Dirs {
            scenes: self.scenes.clone().unwrap_or(env.scenes),
            shared: self.shared_scenes.clone().unwrap_or(env.shared),
            work: self.work_dir.clone().unwrap_or(env.work),
        };
        dirs.check().map_err(anyhow::Error::msg)?;
        irrgrad_cli::dirs::init(dirs).map_err(anyhow::Error::msg)?;
        Ok(())
    }
}

fn parse_define(s: &str) -> Result<irrgrad::scene::mitsuba::Define, String> {
    irrgrad::scene::mitsuba::Define::parse(s)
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

/// The library's request for `render`'s arguments.
fn render_request(a: RenderArgs) -> anyhow::Result<RenderRequest> {
    if a.threads == Some(0) {
        anyhow::bail!("--threads must be at least 1");
    }
    use irrgrad::scene::CropRequest;
    use irrgrad::tile::parse_four;
    let crop = match (&a.crop, &a.pixel_bounds) {
        (Some(c), _) => Some(CropRequest::Window(parse_four("--crop", c)?)),
        (None, Some(b)) => Some(CropRequest::Pixels(parse_four("--pixel-bounds", b)?)),
        (None, None) => None,
    };
    Ok(RenderRequest {
        scene: a.scene,
        output: a.output,
        png: a.png,
        spp: a.spp,
        integrator: a.integrator.as_deref().and_then(IntegratorKind::from_name),
        resolution: a.resolution,
        threads: a.threads,
        stats: a.stats,
        aov: a.aov,
        quiet: a.quiet,
        ignore_memory_limit: a.ignore_memory_limit,
        settings: a.settings.values,
        crop,
        normals: a.normals.options(),
        embree_config: a.embree_config,
        watertight: a.watertight,
        camera: a.view.camera,
        environment: a.view.environment,
        defines: a.view.defines,
    })
}

fn run_farm(command: FarmCommand) -> anyhow::Result<()> {
    use irrgrad::outfile::{print_stdout, warn};
    use irrgrad_cli::farm;
    let say = |step: farm::Step, outcome: farm::Outcome| warn(&outcome.describe(&step));
    match command {
        FarmCommand::Plan { tiles, out, slurm, render } => {
            print_stdout(&farm::plan(&render_request(*render)?, tiles, &out, slurm)?)?
        }
        FarmCommand::Pass { jobdir, pass, tile, threads } => {
            if threads == Some(0) {
                anyhow::bail!("--threads must be at least 1");
            }
            say(farm::Step::Pass { pass, tile }, farm::run_pass(&jobdir, pass, tile, threads)?)
        }
        FarmCommand::Merge { jobdir, pass } => say(farm::Step::Merge { pass }, farm::merge(&jobdir, pass)?),
        FarmCommand::Assemble { jobdir } => say(farm::Step::Assemble, farm::assemble(&jobdir)?),
        FarmCommand::Run { jobdir, local, jobs, threads } => {
            if !local {
                anyhow::bail!(
                    "farm run needs --local (on a Slurm cluster run JOBDIR/slurm/submit.sh from farm plan --slurm)"
                );
            }
            if jobs == Some(0) || threads == Some(0) {
                anyhow::bail!("--jobs and --threads must be at least 1");
            }
            print_stdout(&farm::run_local(&jobdir, jobs, threads)?)?
        }
        FarmCommand::Status { jobdir } => print_stdout(&farm::status(&jobdir)?)?,
    }
    Ok(())
}

fn run_bench(b: &BenchArgs) -> anyhow::Result<()> {
    use irrgrad::outfile::print_stdout;
    use irrgrad_cli::bench;
    b.init_dirs()?;
    let (quick, threads) = (!b.all, b.threads.unwrap_or(0));
    let table = if b.real_scenes {
        bench::real_scenes::table(quick, threads)?
    } else if b.peers {
        bench::peer_table(quick, threads, b.reference_rays)?
    } else if b.lights {
        bench::lights::lights_table(quick, threads)?
    } else if b.gathers {
        bench::gather::gather_table(quick)?
    } else if b.family {
        let family =
            bench::family::FamilyBench { seed: b.family_seed, scenes: b.family_scenes as usize, quick, threads };
        bench::family::family_table(&family)?
    } else if b.defaults {
        bench::defaults::defaults_table(quick, threads)?
    } else if b.many_lights {
        let many = bench::many_lights::ManyLightsBench {
            seed: b.family_seed,
            scenes: b.family_scenes as usize,
            quick,
            threads,
        };
        bench::many_lights::many_lights_table(&many)?
    } else if b.loading {
        bench::loading::loading_table(&bench::loading::LoadingBench { megabytes: b.loading_mb, ..Default::default() })?
    } else {
        bench::run(quick, threads, b.reference_rays)?
    };
    print_stdout(&table)?;
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Render(a) => {
            app::render(&render_request(a)?)?;
        }
        Command::Farm { command } => run_farm(command)?,
        Command::Convert { scene, output, normals } => {
            irrgrad::outfile::print_stdout(&app::convert(&scene, &output, &normals.options())?)?
        }
        Command::Generate { output, triangles } => {
            // output-safety: bounded triangle count, a .ply name, a writable output.
            irrgrad_cli::procedural::check_triangle_count(triangles)?;
            irrgrad::outfile::check_extension("generate", &output, "ply", "binary PLY", "")?;
            irrgrad::outfile::check_outputs(&[("generate OUTPUT", &output)], &[])?;
            irrgrad_cli::procedural::write_ply(&irrgrad_cli::procedural::terrain(triangles), &output)?;
        }
        // output-safety: stdout errors are returned, not panics.
        Command::Info { scene, normals, view } => {
            let options = irrgrad::scene::LoadOptions {
                normals: normals.options(),
                camera: view.camera,
                environment: view.environment.map(Into::into),
                defines: view.defines,
            };
            irrgrad::outfile::print_stdout(&app::info_for(&scene, &options)?)?
        }
        Command::Bench(b) => run_bench(&b)?,
        Command::Assemble(a) => {
            irrgrad::tile::assemble_to(&a.tiles, &a.output, a.png.as_deref())?;
        }
        Command::Compare(c) => {
            use irrgrad_cli::compare::{self, CompareRequest};
            let mut req = CompareRequest::new(c.scene, c.out);
            if let Some(list) = &c.orders {
                req.orders = compare::parse_orders(list)?;
            }
            if let Some(list) = &c.gradient_list {
                req.gradients = compare::parse_gradients(list)?;
            }
            req.errors = c.error_list.as_deref().map(compare::parse_errors).transpose()?;
            req.sweep = c.sweep;
            req.reference = compare::reference_source(c.reference.as_deref(), c.reference_rays, c.reference_spp)?;
            (req.spp, req.resolution, req.threads, req.quiet) = (c.spp, c.resolution, c.threads, c.quiet);
            req.settings = c.settings.values;
            req.normals = c.normals.options();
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
        irrgrad::outfile::warn(&format!("irrgrad: error: {e}"));
        std::process::exit(1);
    }
}
