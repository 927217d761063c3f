//! The path tracer against Mitsuba 3 on one file: Mitsuba's own Cornell box
//! (`cornell-box-mitsuba/cbox-rgb.xml` of the shared scenes), which both read. Both render it at
//! the same size and samples per pixel with direct light plus one bounce (Mitsuba's
//! `max_depth` 3, `-D max_depth=3` for irrgrad), as a user runs them: irrgrad's binary, and
//! Mitsuba's `scalar_rgb` variant from Python (`pip install mitsuba`). Each image is graded
//! against its own renderer's image at 16× the samples with another seed, so neither shares
//! samples with its reference; efficiency = 1 / (relMSE × render seconds). The arms are timed in
//! turns, the fastest of three kept.
use super::fastest_in_turns;
use crate::dirs;
use irrgrad::film::Film;
use irrgrad_math::metrics::compare;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Renders `argv[1]` with Mitsuba 3 (scalar_rgb) at `-D`-style `spp`, `res`, `max_depth` and
/// `seed` (argv 2–5) to the EXR argv[6]; prints the seconds of the render call alone.
const MITSUBA_SCRIPT: &str = r#"
import sys, time
import mitsuba as mi
mi.set_variant("scalar_rgb")
xml, spp, res, depth, seed, out = sys.argv[1:7]
scene = mi.load_file(xml, spp=int(spp), res=int(res), max_depth=int(depth))
t = time.perf_counter()
image = mi.render(scene, seed=int(seed), spp=int(spp))
t = time.perf_counter() - t
mi.Bitmap(image).write(out)
print(t)
"#;

/// The Python that runs Mitsuba: `IRRGRAD_PYTHON`, else `python3`.
fn python() -> PathBuf {
    std::env::var_os("IRRGRAD_PYTHON").map_or_else(|| PathBuf::from("python3"), PathBuf::from)
}

/// Whether that Python imports `mitsuba`.
fn has_mitsuba(python: &Path) -> bool {
    Command::new(python).args(["-c", "import mitsuba"]).output().is_ok_and(|o| o.status.success())
}

/// Who renders an image.
#[derive(Clone, Copy, Debug)]
enum Arm {
    Mitsuba,
    /// irrgrad with this `--sampler`.
    Irrgrad(&'static str),
}

impl Arm {
    fn name(self) -> String {
        match self {
            Arm::Mitsuba => "Mitsuba 3 scalar_rgb (independent sampler, the file's)".into(),
            Arm::Irrgrad(sampler) => format!("irrgrad path, --sampler {sampler}"),
        }
    }
}

/// One render's settings.
struct Job<'a> {
    xml: &'a Path,
    spp: u32,
    res: u32,
    seed: u32,
    out: PathBuf,
}

/// Renders `job` with `arm`; returns the render's seconds (Mitsuba: its render call; irrgrad:
/// its stats' render phase) and the image.
fn render(arm: Arm, job: &Job, python: &Path) -> Result<(f64, Film), String> {
    let text = |o: std::process::Output| {
        if o.status.success() {
            Ok(String::from_utf8_lossy(&o.stdout).into_owned())
        } else {
            let err = String::from_utf8_lossy(&o.stderr);
            Err(format!("{arm:?} failed: {}", err.lines().last().unwrap_or("no message")))
        }
    };
    let seconds = match arm {
        Arm::Mitsuba => {
            let mut cmd = Command::new(python);
            cmd.arg("-c").arg(MITSUBA_SCRIPT).arg(job.xml);
            cmd.args([job.spp.to_string(), job.res.to_string(), "3".into(), job.seed.to_string()]).arg(&job.out);
            let out = text(cmd.output().map_err(|e| format!("{}: {e}", python.display()))?)?;
            out.trim().lines().last().and_then(|l| l.parse::<f64>().ok()).ok_or("Mitsuba printed no time")?
        }
        Arm::Irrgrad(sampler) => {
            let exe = std::env::current_exe().map_err(|e| e.to_string())?;
            let stats = job.out.with_extension("json");
            let mut cmd = Command::new(exe);
            cmd.arg("render").arg(job.xml).arg("-o").arg(&job.out).arg("--stats").arg(&stats).arg("--quiet");
            for d in [format!("spp={}", job.spp), format!("res={}", job.res), "max_depth=3".into()] {
                cmd.args(["-D", &d]);
            }
            cmd.args(["--seed", &job.seed.to_string(), "--sampler", sampler]);
            text(cmd.output().map_err(|e| e.to_string())?)?;
            let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).map_err(|e| e.to_string())?)
                .map_err(|e| e.to_string())?;
            json["phases"]["render_s"].as_f64().ok_or("irrgrad's stats have no render time")?
        }
    };
    let film = Film::read_exr(&job.out).map_err(|e| e.to_string())?;
    Ok((seconds, film))
}

/// The comparison as Markdown (quick: 128², 16 spp; else 256², 64 spp), or the line saying
/// why it did not run.
pub fn mitsuba_table(quick: bool) -> String {
    let xml = dirs::shared_scene("cornell-box-mitsuba/cbox-rgb.xml");
    let python = python();
    if !xml.is_file() {
        return format!("\nPath tracer against Mitsuba 3: skipped ({} not found).\n", xml.display());
    }
    if !has_mitsuba(&python) {
        return format!(
            "\nPath tracer against Mitsuba 3: skipped ({} cannot import mitsuba: pip install mitsuba).\n",
            python.display()
        );
    }
    match comparison(&xml, &python, quick) {
        Ok(table) => table,
        Err(e) => format!("\nPath tracer against Mitsuba 3: failed: {e}\n"),
    }
}

fn comparison(xml: &Path, python: &Path, quick: bool) -> Result<String, String> {
    let (res, spp) = if quick { (128, 16) } else { (256, 64) };
    let work = dirs::work("bench-peers/mitsuba");
    std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;
    let arms = [Arm::Mitsuba, Arm::Irrgrad("sobol"), Arm::Irrgrad("independent")];
    let file = |arm: Arm, what: &str| {
        let tag = match arm {
            Arm::Mitsuba => "mitsuba".to_string(),
            Arm::Irrgrad(s) => format!("irrgrad-{s}"),
        };
        work.join(format!("cbox-rgb-{res}-{tag}-{what}.exr"))
    };
    // References: 16× the samples, seed 7 (the graded images use seed 0), kept between runs.
    let mut references = Vec::new();
    for &arm in &arms {
        let out = file(arm, &format!("reference{}", 16 * spp));
        let film = match Film::read_exr(&out).ok().filter(|f| (f.width, f.height) == (res, res)) {
            Some(film) => film,
            None => render(arm, &Job { xml, spp: 16 * spp, res, seed: 7, out }, python)?.1,
        };
        references.push(film);
    }
    let results = fastest_in_turns(&arms, 3, f64::INFINITY, |&arm| {
        render(arm, &Job { xml, spp, res, seed: 0, out: file(arm, "graded") }, python).map_err(super::BenchError::Run)
    })
    .map_err(|e| e.to_string())?;
    let mitsuba_mean = mean(&references[0]);
    // Per arm: (relMSE against its own reference, efficiency).
    let graded: Vec<(f64, f64)> = results
        .iter()
        .zip(&references)
        .map(|((seconds, film), reference)| {
            let rel_mse = compare(&film.pixels, &reference.pixels, None).rel_mse;
            (rel_mse, 1.0 / (rel_mse * seconds.max(1e-9)))
        })
        .collect();
    let mut s = format!(
        "\nPath tracer against Mitsuba 3 on `cbox-rgb.xml` ({res}², {spp} spp, direct light + one bounce, \
         each graded against its own renderer's {}-spp image of another seed; efficiency = 1 / (relMSE × s)):\n\n\
         | renderer | render (s) | relMSE | efficiency | vs Mitsuba | reference mean / Mitsuba's |\n\
         |---|---|---|---|---|---|\n",
        16 * spp
    );
    for (((arm, (seconds, _)), reference), (rel_mse, eff)) in arms.iter().zip(&results).zip(&references).zip(&graded) {
        let _ = writeln!(
            s,
            "| {} | {seconds:.2} | {rel_mse:.5} | {eff:.0} | {:.2}× | {:.4} |",
            arm.name(),
            eff / graded[0].1,
            mean(reference) / mitsuba_mean
        );
    }
    Ok(s)
}

/// Mean of the pixels' channel means.
fn mean(film: &Film) -> f64 {
    film.pixels.iter().map(|p| (p.x + p.y + p.z) as f64 / 3.0).sum::<f64>() / film.pixels.len().max(1) as f64
}
