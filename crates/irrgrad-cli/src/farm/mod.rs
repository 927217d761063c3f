//! `irrgrad farm`: one irradiance-cache render split into steps that separate processes or
//! machines run over a shared job directory, with the records and image of `irrgrad render`
//! bit for bit, for any tile count.
//!
//! For each pass of the fill order, every tile's step runs the pass over its blocks against the
//! cache the previous pass's merge wrote; the pass's merge puts the tiles' new records into the
//! next cache in canonical order; `assemble` applies every part in pass order and writes the
//! frame (the cache integrator's `tiled` module does the rendering; this module keeps the job).
//!
//! The job directory:
//! ```text
//! plan.json                   the render request, tiles, passes and each step's command
//! pass-KK/tile-TTT.records    pass KK over tile TTT: its new records (what the merge reads)
//! pass-KK/tile-TTT.part       … and the pixels it shaded (written last: the step is done)
//! pass-KK/cache.irc           the cache after pass KK's merge (a cache file)
//! assembled                   written once the frame is
//! slurm/                      `farm plan --slurm`: sbatch scripts and submit.sh
//! logs/                       `farm run --local` and Slurm: each step's stderr
//! ```
//! Every step writes its output under a temporary name and renames it, and a step whose output
//! exists is done: re-running it changes nothing, and a failed step is run again alone.
mod slurm;

use crate::app::{self, CommandError, RenderRequest};
use irrgrad::integrator::irradiance_cache::{
    CacheIntegratorError, IrradianceCacheIntegrator, NamedBytes, PartFiles, ReadPart, TileStep,
};
use irrgrad::integrator::{IntegratorError, IntegratorKind};
use irrgrad_math::settings::Choice;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Version of `plan.json` (2: the pinned code path).
const PLAN_VERSION: u32 = 2;

/// What can go wrong with a farm job.
#[derive(Debug, thiserror::Error)]
pub enum FarmError {
    #[error(transparent)]
    Command(#[from] CommandError),
    #[error(transparent)]
    Integrator(#[from] IntegratorError),
    #[error(transparent)]
    Output(#[from] irrgrad::film::OutputError),
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{0}")]
    Job(String),
}

fn io_error(path: &Path, e: std::io::Error) -> FarmError {
    FarmError::Io { path: path.display().to_string(), message: irrgrad::outfile::io_message(&e) }
}

/// One pass of the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedPass {
    /// `snapshot` or `reshade`.
    pub kind: String,
    pub shade: bool,
    pub pixels: usize,
}

/// `plan.json`: everything a step needs besides the shared files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FarmPlan {
    pub version: u32,
    /// The render, with every path absolute (a step may run in another directory).
    pub request: RenderRequest,
    pub tiles: u32,
    pub passes: Vec<PlannedPass>,
    /// The frame `assemble` writes.
    pub output: PathBuf,
    /// The `irrgrad` that made the plan; the steps' commands run it.
    pub executable: PathBuf,
    /// The scene's fingerprint at planning time: every step checks it, so a scene edited in
    /// the middle of a job is refused instead of mixed in.
    pub scene_fingerprint: String,
    /// The ray tracer's code path every step traces with (e.g. `Embree 3.13.5 avx2`): the
    /// request's `embree_config` pins its `isa=`, and a step on a node that cannot run it, or
    /// has another Embree, is refused (`docs/portability.md`).
    pub code_path: String,
    /// Every step's command line, in an order that respects the dependencies (for people and
    /// for other job engines; `farm run` and the Slurm scripts use the same steps).
    pub commands: Vec<String>,
}

/// A step of a plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    Pass { pass: usize, tile: u32 },
    Merge { pass: usize },
    Assemble,
}

impl Step {
    /// The file whose presence says the step is done.
    pub fn output(&self, dir: &Path) -> PathBuf {
        match *self {
            Step::Pass { pass, tile } => pass_dir(dir, pass).join(format!("tile-{tile:03}.part")),
            Step::Merge { pass } => pass_dir(dir, pass).join("cache.irc"),
            Step::Assemble => dir.join("assembled"),
        }
    }

    /// The step's name in logs and `status`.
    pub fn name(&self) -> String {
        match *self {
            Step::Pass { pass, tile } => format!("pass {pass} tile {tile}"),
            Step::Merge { pass } => format!("merge {pass}"),
            Step::Assemble => "assemble".into(),
        }
    }

    /// The arguments of `irrgrad` that run the step.
    pub fn arguments(&self, dir: &Path) -> Vec<String> {
        let dir = dir.display().to_string();
        match *self {
            Step::Pass { pass, tile } => {
                vec![
                    "farm".into(),
                    "pass".into(),
                    dir,
                    "--pass".into(),
                    pass.to_string(),
                    "--tile".into(),
                    tile.to_string(),
                ]
            }
            Step::Merge { pass } => vec!["farm".into(), "merge".into(), dir, "--pass".into(), pass.to_string()],
            Step::Assemble => vec!["farm".into(), "assemble".into(), dir],
        }
    }
}

fn pass_dir(dir: &Path, pass: usize) -> PathBuf {
    dir.join(format!("pass-{pass:02}"))
}

impl FarmPlan {
    /// Every step in an order that respects the dependencies.
    pub fn steps(&self) -> Vec<Step> {
        let mut steps = Vec::new();
        for pass in 0..self.passes.len() {
            steps.extend((0..self.tiles).map(|tile| Step::Pass { pass, tile }));
            steps.push(Step::Merge { pass });
        }
        steps.push(Step::Assemble);
        steps
    }

    fn read(dir: &Path) -> Result<FarmPlan, FarmError> {
        let path = dir.join("plan.json");
        let text = std::fs::read_to_string(&path).map_err(|e| io_error(&path, e))?;
        let plan: FarmPlan = serde_json::from_str(&text).map_err(|e| FarmError::Io {
            path: path.display().to_string(),
            message: format!("not a farm plan: {e}"),
        })?;
        if plan.version != PLAN_VERSION {
            return Err(FarmError::Job(format!(
                "{}: plan version {}, this irrgrad reads {PLAN_VERSION}",
                path.display(),
                plan.version
            )));
        }
        Ok(plan)
    }
}

/// `path` made absolute (against the current directory).
fn absolute(path: &Path) -> Result<PathBuf, FarmError> {
    std::path::absolute(path).map_err(|e| io_error(path, e))
}

/// The render request with every path in it absolute.
fn absolute_request(req: &RenderRequest) -> Result<RenderRequest, FarmError> {
    let mut req = req.clone();
    req.scene = absolute(&req.scene)?;
    for path in [&mut req.output, &mut req.png, &mut req.stats].into_iter().flatten() {
        *path = absolute(path)?;
    }
    for (name, value) in &mut req.settings {
        if matches!(name.as_str(), "cache-in" | "cache-out" | "show-records") {
            *value = absolute(Path::new(value))?.display().to_string();
        }
    }
    Ok(req)
}

/// The cache integrator of a prepared render, or why the farm cannot take it.
fn cache_integrator(req: &RenderRequest, prepared: &app::Prepared) -> Result<IrradianceCacheIntegrator, FarmError> {
    if prepared.created.integrator.name() != IntegratorKind::IrradianceCache.name() {
        return Err(FarmError::Job(format!(
            "farm splits irradiance-cache renders; this one uses the {} integrator (add --integrator irradiancecache)",
            prepared.created.integrator.name()
        )));
    }
    let (integrator, _) = IrradianceCacheIntegrator::from_scene(&prepared.desc.integrator, &req.settings)?;
    Ok(integrator)
}

/// `irrgrad farm plan`: checks that `req` can be split into `tiles` tiles and writes the job
/// directory's `plan.json` (and with `slurm` the sbatch scripts). A directory that already
/// holds the same plan is left as it is; one with another plan is refused.
pub fn plan(req: &RenderRequest, tiles: u32, dir: &Path, slurm: bool) -> Result<String, FarmError> {
    let t0 = Instant::now();
    if tiles == 0 {
        return Err(FarmError::Job("--tiles must be at least 1".into()));
    }
    let mut req = absolute_request(req)?;
    let prepared = app::prepare(&req)?;
    let integrator = cache_integrator(&req, &prepared)?;
    let passes = integrator.splittable_passes(&prepared.world, &prepared.opts)?;
    let blocks = irrgrad::cache::order::block_count(prepared.width, prepared.height);
    if tiles > blocks {
        return Err(FarmError::Job(format!(
            "--tiles {tiles}: the image has only {blocks} blocks of {0}x{0} pixels to share out",
            irrgrad::cache::order::PASS_BLOCK
        )));
    }
    req.output = Some(absolute(&prepared.exr)?);
    req.quiet = true;
    // Every step creates its device with the planning machine's resolved configuration: the
    // code path is explicit, so nodes of other CPU kinds trace with the same kernels.
    req.embree_config = Some(prepared.device.config().text());
    let executable = std::env::current_exe().map_err(|e| io_error(Path::new("irrgrad"), e))?;
    let plan = FarmPlan {
        version: PLAN_VERSION,
        output: absolute(&prepared.exr)?,
        request: req,
        tiles,
        passes: passes
            .iter()
            .map(|p| PlannedPass { kind: p.kind.name().into(), shade: p.shade, pixels: p.pixels.len() })
            .collect(),
        executable,
        scene_fingerprint: format!("{:016x}", prepared.world.scene_fingerprint),
        code_path: prepared.world.code_path().to_string(),
        commands: Vec::new(),
    };
    let dir = absolute(dir)?;
    let mut plan = plan;
    let exe = plan.executable.display().to_string();
    plan.commands = plan.steps().iter().map(|s| format!("{exe} {}", s.arguments(&dir).join(" "))).collect();
    std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
    let plan_path = dir.join("plan.json");
    if plan_path.exists() {
        if FarmPlan::read(&dir)? != plan {
            return Err(FarmError::Job(format!(
                "{} holds another plan; give farm plan a new directory",
                dir.display()
            )));
        }
    } else {
        let text = serde_json::to_string_pretty(&plan).unwrap_or_default();
        irrgrad::outfile::write_bytes(&plan_path, text.as_bytes())?;
    }
    if slurm {
        slurm::write_scripts(&plan, &dir)?;
    }
    let mut out = format!(
        "{}: {} passes x {} tiles = {} steps ({} pass steps, {} merges, 1 assemble); frame -> {}\n",
        dir.display(),
        plan.passes.len(),
        tiles,
        plan.steps().len(),
        plan.passes.len() * tiles as usize,
        plan.passes.len(),
        plan.output.display()
    );
    if slurm {
        let _ = writeln!(out, "submit with: sh {}", dir.join("slurm/submit.sh").display());
    }
    let _ = writeln!(out, "plan: {:.2} s", t0.elapsed().as_secs_f64());
    Ok(out)
}

/// What a step did.
pub enum Outcome {
    Done { seconds: f64 },
    AlreadyDone,
}

impl Outcome {
    /// A line for the step's log.
    pub fn describe(&self, step: &Step) -> String {
        match self {
            Outcome::Done { seconds } => format!("{}: done in {seconds:.2} s", step.name()),
            Outcome::AlreadyDone => format!("{}: already done", step.name()),
        }
    }
}

/// The plan's render prepared as `render` prepares it (threads from `threads` when given).
fn prepare(plan: &FarmPlan, threads: Option<usize>) -> Result<(app::Prepared, IrradianceCacheIntegrator), FarmError> {
    let mut req = plan.request.clone();
    req.threads = threads.or(req.threads);
    // A node that cannot run the pinned code path says so in the plan's terms.
    irrgrad::embree::DeviceConfig::from_environment("", req.embree_config.as_deref()).map_err(|e| {
        FarmError::Job(format!(
            "plan.json pins {}: {e}; plan the job again with --embree-config isa=<a code path every node runs>",
            plan.code_path
        ))
    })?;
    let mut prepared = app::prepare(&req)?;
    let here = prepared.world.code_path().to_string();
    if here != plan.code_path {
        return Err(FarmError::Job(format!(
            "this node traces with {here}, plan.json pins {}: its parts would not match the other steps' (run the step where that Embree is installed, or plan the job again)",
            plan.code_path
        )));
    }
    prepared.opts.progress = false;
    if format!("{:016x}", prepared.world.scene_fingerprint) != plan.scene_fingerprint {
        return Err(FarmError::Job(format!(
            "{}: the scene changed since farm plan; plan the job again in a new directory",
            req.scene.display()
        )));
    }
    let integrator = cache_integrator(&req, &prepared)?;
    Ok((prepared, integrator))
}

/// The cache the steps of `pass` start from: the merge of the previous pass (or the
/// render's starting cache).
fn cache_before(
    dir: &Path,
    pass: usize,
    integrator: &IrradianceCacheIntegrator,
    world: &irrgrad::world::World,
) -> Result<irrgrad::cache::Cache, FarmError> {
    if pass == 0 {
        return Ok(integrator.start_cache(world)?);
    }
    let path = Step::Merge { pass: pass - 1 }.output(dir);
    if !path.exists() {
        return Err(FarmError::Job(format!(
            "pass {pass} needs the merge of pass {}: run `irrgrad farm merge {} --pass {}` first",
            pass - 1,
            dir.display(),
            pass - 1
        )));
    }
    Ok(integrator.read_cache(world, &path)?)
}

fn check_pass(plan: &FarmPlan, pass: usize) -> Result<(), FarmError> {
    if pass >= plan.passes.len() {
        return Err(FarmError::Job(format!("--pass {pass}: the plan has passes 0 to {}", plan.passes.len() - 1)));
    }
    Ok(())
}

/// `irrgrad farm pass`: runs pass `pass` over tile `tile`.
pub fn run_pass(dir: &Path, pass: usize, tile: u32, threads: Option<usize>) -> Result<Outcome, FarmError> {
    let t0 = Instant::now();
    let plan = FarmPlan::read(dir)?;
    check_pass(&plan, pass)?;
    if tile >= plan.tiles {
        return Err(FarmError::Job(format!("--tile {tile}: the plan has tiles 0 to {}", plan.tiles - 1)));
    }
    let out = Step::Pass { pass, tile }.output(dir);
    if out.exists() {
        return Ok(Outcome::AlreadyDone);
    }
    let (prepared, integrator) = prepare(&plan, threads)?;
    let cache = cache_before(dir, pass, &integrator, &prepared.world)?;
    let step = TileStep { pass, tile, tiles: plan.tiles };
    let PartFiles { records, pixels } = integrator.run_tile(&prepared.world, &prepared.opts, cache, step)?;
    let parent = pass_dir(dir, pass);
    std::fs::create_dir_all(&parent).map_err(|e| io_error(&parent, e))?;
    irrgrad::outfile::write_bytes(&records_file(&out), &records)?;
    irrgrad::outfile::write_bytes(&out, &pixels)?;
    Ok(Outcome::Done { seconds: t0.elapsed().as_secs_f64() })
}

/// The records file beside a pass step's `.part` file.
fn records_file(part: &Path) -> PathBuf {
    part.with_extension("records")
}

fn read_file(path: &Path) -> Result<NamedBytes, FarmError> {
    Ok(NamedBytes { name: path.display().to_string(), bytes: std::fs::read(path).map_err(|e| io_error(path, e))? })
}

/// The parts of `pass` (with the pixels files when `pixels`), or which tiles are missing.
fn parts(dir: &Path, plan: &FarmPlan, pass: usize, pixels: bool) -> Result<Vec<ReadPart>, FarmError> {
    let files: Vec<PathBuf> = (0..plan.tiles).map(|tile| Step::Pass { pass, tile }.output(dir)).collect();
    let missing: Vec<String> =
        (0..plan.tiles).filter(|&t| !files[t as usize].exists()).map(|t| t.to_string()).collect();
    if !missing.is_empty() {
        return Err(FarmError::Job(format!("pass {pass}: tiles {} are not done yet", missing.join(", "))));
    }
    files
        .iter()
        .map(|f| {
            let records = read_file(&records_file(f))?;
            let pixels =
                if pixels { read_file(f)? } else { NamedBytes { name: f.display().to_string(), bytes: Vec::new() } };
            Ok(ReadPart { records, pixels })
        })
        .collect()
}

/// `irrgrad farm merge`: the cache after pass `pass`, from the previous one and the tiles' parts.
pub fn merge(dir: &Path, pass: usize) -> Result<Outcome, FarmError> {
    let t0 = Instant::now();
    let plan = FarmPlan::read(dir)?;
    check_pass(&plan, pass)?;
    let out = Step::Merge { pass }.output(dir);
    if out.exists() {
        return Ok(Outcome::AlreadyDone);
    }
    let records: Vec<_> = parts(dir, &plan, pass, false)?.into_iter().map(|p| p.records).collect();
    let (prepared, integrator) = prepare(&plan, None)?;
    let mut cache = cache_before(dir, pass, &integrator, &prepared.world)?;
    integrator.merge_parts(&prepared.world, &mut cache, &records)?;
    irrgrad::outfile::write_bytes(&out, &integrator.encode_cache(&prepared.world, &cache))?;
    Ok(Outcome::Done { seconds: t0.elapsed().as_secs_f64() })
}

/// `irrgrad farm assemble`: the frame from every pass's parts, written as `render` writes it
/// (EXR, and the PNG, stats and cache files the request names).
pub fn assemble(dir: &Path) -> Result<Outcome, FarmError> {
    let t0 = Instant::now();
    let plan = FarmPlan::read(dir)?;
    let marker = Step::Assemble.output(dir);
    if marker.exists() {
        return Ok(Outcome::AlreadyDone);
    }
    let last = plan.passes.len() - 1;
    if !(Step::Merge { pass: last }).output(dir).exists() {
        return Err(FarmError::Job(format!("assemble needs every merge; pass {last} is not merged yet")));
    }
    let (prepared, integrator) = prepare(&plan, None)?;
    let (output, _) = integrator.replay(&prepared.world, &prepared.opts, |k| {
        parts(dir, &plan, k, true).map_err(|e| CacheIntegratorError::Farm(e.to_string()).into())
    })?;
    app::write_render(&plan.request, &prepared, output.into_output())?;
    irrgrad::outfile::write_bytes(&marker, format!("{}\n", plan.output.display()).as_bytes())?;
    Ok(Outcome::Done { seconds: t0.elapsed().as_secs_f64() })
}

/// `irrgrad farm status`: every step, done or not.
pub fn status(dir: &Path) -> Result<String, FarmError> {
    let plan = FarmPlan::read(dir)?;
    let steps = plan.steps();
    let done: Vec<bool> = steps.iter().map(|s| s.output(dir).exists()).collect();
    let count = done.iter().filter(|&&d| d).count();
    let mut out = format!("{}: {count} of {} steps done\n", dir.display(), steps.len());
    for (step, done) in steps.iter().zip(&done) {
        let _ = writeln!(out, "{:<20} {}", step.name(), if *done { "done" } else { "to do" });
    }
    Ok(out)
}

/// `irrgrad farm run --local`: every step not done yet, as child processes of this
/// executable, `jobs` tiles at a time (each with `threads` threads, by default all the
/// cores); prints each step's time.
pub fn run_local(dir: &Path, jobs: Option<usize>, threads: Option<usize>) -> Result<String, FarmError> {
    let t0 = Instant::now();
    let plan = FarmPlan::read(dir)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = jobs.unwrap_or(cores).clamp(1, plan.tiles as usize);
    // Every worker gets all the cores: when one tile of a pass finishes first, the others
    // take its cores (measured faster than sharing the cores out, README "What the farm costs").
    let threads = threads.unwrap_or(cores);
    let exe = std::env::current_exe().map_err(|e| io_error(Path::new("irrgrad"), e))?;
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| io_error(&logs, e))?;
    let mut table = String::from("| step | seconds |\n|---|---|\n");
    // Runs `steps` as child processes, `jobs` at a time; the first failure ends the run.
    let run = |steps: &[Step], extra: &[String]| -> Result<f64, FarmError> {
        let t = Instant::now();
        let next = std::sync::atomic::AtomicUsize::new(0);
        let failures = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..jobs.min(steps.len()) {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(step) = steps.get(i) else { break };
                    if let Err(e) = run_child(&exe, dir, &logs, step, extra) {
                        failures.lock().unwrap_or_else(|p| p.into_inner()).push((i, e));
                        break;
                    }
                });
            }
        });
        let mut failures = failures.into_inner().unwrap_or_else(|p| p.into_inner());
        failures.sort_by_key(|f| f.0);
        match failures.into_iter().next() {
            Some((_, e)) => Err(e),
            None => Ok(t.elapsed().as_secs_f64()),
        }
    };
    let pass_threads = vec!["--threads".to_string(), threads.to_string()];
    for pass in 0..plan.passes.len() {
        let tiles: Vec<Step> = (0..plan.tiles).map(|tile| Step::Pass { pass, tile }).collect();
        let s = run(&tiles, &pass_threads)?;
        let _ = writeln!(table, "| pass {pass} ({} tiles, {jobs} at a time) | {s:.3} |", plan.tiles);
        let s = run(&[Step::Merge { pass }], &[])?;
        let _ = writeln!(table, "| merge {pass} | {s:.3} |");
    }
    let s = run(&[Step::Assemble], &[])?;
    let _ = writeln!(table, "| assemble | {s:.3} |");
    let _ = writeln!(table, "| total | {:.3} |", t0.elapsed().as_secs_f64());
    let _ = writeln!(table, "\nframe: {}", plan.output.display());
    Ok(table)
}

/// Runs `step` as a child process of `exe` (stderr to its log); an error says how it failed
/// and how to run it again.
fn run_child(exe: &Path, dir: &Path, logs: &Path, step: &Step, extra: &[String]) -> Result<(), FarmError> {
    let log_path = logs.join(format!("{}.log", step.name().replace(' ', "-")));
    let log = std::fs::File::create(&log_path).map_err(|e| io_error(&log_path, e))?;
    let status = std::process::Command::new(exe)
        .args(step.arguments(dir))
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(log)
        .status()
        .map_err(|e| io_error(exe, e))?;
    if status.success() {
        return Ok(());
    }
    let why = std::fs::read_to_string(&log_path).unwrap_or_default();
    Err(FarmError::Job(format!(
        "{} failed ({status}): {}; run `irrgrad {}` again once fixed",
        step.name(),
        why.lines().last().unwrap_or("no message"),
        step.arguments(dir).join(" ")
    )))
}
