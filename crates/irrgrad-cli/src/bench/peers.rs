//! The peer table of `irrgrad bench`: POV-Ray 3.7 radiosity and Radiance `rpict` on
//! the write-up scene beside irrgrad's fill orders and psr at the settings a pbrt-v2 file of the
//! room asks for (1 and 4 spp), same run, same image size, graded on one
//! metric — mean absolute relative error of luminance against the brute-force same-sample
//! reference over pixels away from silhouettes and shadow edges ([`crate::peers::edge_mask`]).
//! POV-Ray and the pbrt-v2 rows, whose times are compared, run in turns, the fastest of three
//! kept. A peer that is not installed gets a row saying so. Peers run at the bench's own priority
//! (run the whole bench under `nice` to lower it), so every row competes on equal terms.
use super::cache::BenchSettings;
use super::BenchError;
use crate::compare::reference::{self_error, SelfError};
use crate::peers::{self, Peer};
use irrgrad::cache::order::OrderKind;
use irrgrad::cache::CacheSettings;
use irrgrad::embree::Device;
use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
use irrgrad::integrator::RenderOptions;
use irrgrad::world::World;
use irrgrad_math::settings::Choice;
use std::fmt::Write;
use std::path::PathBuf;

/// One row of the peer table.
#[derive(Clone, Debug)]
pub struct PeerRow {
    pub renderer: String,
    /// Irradiance records (POV-Ray's radiosity samples, Radiance's ambient values).
    pub records: Option<u64>,
    pub threads: usize,
    /// Wall seconds of the render (`None`: not run).
    pub seconds: Option<f64>,
    /// Masked luminance MARE against the reference.
    pub error: Option<f64>,
    /// Masked mean luminance over the reference's (1 = units match).
    pub luminance_ratio: Option<f64>,
    /// Why it did not run, or how it was run.
    pub note: String,
}

impl PeerRow {
    /// A peer's row: its run graded by `grade` (error, mean luminance over the reference's), or
    /// why it did not run (`None`: not installed).
    fn peer(
        peer: Peer,
        run: Option<Result<peers::PeerRun, peers::PeerError>>,
        grade: impl Fn(&[glam::Vec3]) -> (f64, f64),
    ) -> PeerRow {
        let unmeasured = |note: String| PeerRow {
            renderer: peer.name().into(),
            records: None,
            threads: 0,
            seconds: None,
            error: None,
            luminance_ratio: None,
            note,
        };
        match run {
            None => unmeasured(format!("not installed ({})", peer.install_hint())),
            Some(Err(e)) => unmeasured(format!("failed: {e}")),
            Some(Ok(run)) => {
                let (error, ratio) = grade(&run.pixels);
                PeerRow {
                    renderer: peer.name().into(),
                    records: run.records,
                    threads: run.threads,
                    seconds: Some(run.seconds),
                    error: Some(error),
                    luminance_ratio: Some(ratio),
                    note: run.command,
                }
            }
        }
    }
}

/// The peer comparison's results.
#[derive(Clone, Debug)]
pub struct PeerTable {
    /// What was rendered, and how, for the table's caption.
    pub scene: String,
    pub size: u32,
    pub rows: Vec<PeerRow>,
    /// Fraction of pixels graded.
    pub kept: f64,
    pub reference_rays: u32,
    /// The reference's own error on the same metric ([`self_error`]).
    pub reference_error: SelfError,
}

/// What a peer table grades against: the same-sample reference, the pixels graded (away from
/// silhouettes and shadow edges) and the reference's own error on the metric.
struct Grading {
    reference: Vec<glam::Vec3>,
    keep: Vec<bool>,
    /// Fraction of pixels graded.
    kept: f64,
    reference_error: SelfError,
}

/// `b`'s same-sample reference of `world`, its edge mask, and its own error from renders with
/// ¼ and 1/16 of its rays (kept beside the reference: `same_sample` with fewer rays).
fn grading(b: &BenchSettings, world: &World) -> Result<Grading, BenchError> {
    let (reference, indirect) = b.same_sample(world)?;
    let direct: Vec<glam::Vec3> = reference.iter().zip(&indirect).map(|(r, i)| *r - *i).collect();
    let keep =
        peers::edge_mask(&direct, Some(&peers::geometry_buffer(world)), b.size, b.size, &peers::light_pixels(world));
    let kept = keep.iter().filter(|k| **k).count() as f64 / keep.len() as f64;
    let ladder = |div: u32| -> Result<Vec<glam::Vec3>, BenchError> {
        let fewer = BenchSettings { reference_paths: (b.reference_paths / div).max(1), ..b.clone() };
        Ok(fewer.same_sample(world)?.0)
    };
    let (quarter, sixteenth) = (ladder(4)?, ladder(16)?);
    let reference_error = self_error(
        peers::luminance_mare(&sixteenth, &quarter, &keep),
        peers::luminance_mare(&quarter, &reference, &keep),
    );
    Ok(Grading { reference, keep, kept, reference_error })
}

/// Runs the peers (when installed) and irrgrad's fill orders at `b.size`², `b.threads` threads;
/// peer files go to `work_dir`.
pub fn peers_bench(b: &BenchSettings, work_dir: &std::path::Path) -> Result<PeerTable, BenchError> {
    let device = Device::new("")?;
    let desc = irrgrad::scene::load(&super::cache::writeup_path())?;
    let world = World::build(&device, &desc, b.size, b.size)?;
    let Grading { reference, keep, kept, reference_error } = grading(b, &world)?;
    let grade_against = |pixels: &[glam::Vec3], reference: &[glam::Vec3]| {
        (peers::luminance_mare(pixels, reference, &keep), peers::luminance_ratio(pixels, reference, &keep))
    };
    let grade = |pixels: &[glam::Vec3]| grade_against(pixels, &reference);

    // Previews beside the peers' files, to look at side by side.
    let preview = |name: &str, pixels: &[glam::Vec3]| {
        let path = work_dir.join(format!("{name}-{}.png", b.size));
        let _ = irrgrad::film::write_png_rgb(&path, b.size, b.size, &irrgrad::film::srgb_bytes(pixels));
    };
    let _ = std::fs::create_dir_all(work_dir);
    preview("reference", &reference);
    let mask_image: Vec<glam::Vec3> = keep.iter().map(|k| glam::Vec3::splat(if *k { 1.0 } else { 0.0 })).collect();
    preview("mask", &mask_image);
    // POV-Ray and the room at pbrt-v2's settings, the rows whose times are compared, take
    // turns (fastest of ROOM_TURNS each); Radiance (one thread, far slower) runs once.
    let RoomTurns { mut povray, pbrt_v2 } = room_turns(b, &world, work_dir)?;
    let mut rows = Vec::new();
    for peer in Peer::ALL {
        let run = match peer {
            Peer::PovRay => povray.take(),
            Peer::Radiance => peers::find_radiance().map(|t| peers::run_radiance(&t, b.size, work_dir, false)),
        };
        if let Some(Ok(run)) = &run {
            preview(if peer == Peer::PovRay { "povray" } else { "rpict" }, &run.pixels);
        }
        rows.push(PeerRow::peer(peer, run, grade));
    }
    for order in OrderKind::DETERMINISTIC {
        let cache = IrradianceCacheIntegrator::new(CacheSettings { order, ..b.cache.clone() });
        let out =
            cache.render_with_stats(&world, &RenderOptions { spp: b.spp, threads: b.threads, ..Default::default() })?;
        let (error, ratio) = grade(&out.film.pixels);
        preview(&format!("irrgrad-{}", order.name()), &out.film.pixels);
        rows.push(PeerRow {
            renderer: format!("irrgrad {}, {} spp", order.name(), b.spp),
            records: Some(out.stats.records as u64),
            threads: out.threads,
            seconds: Some(out.seconds),
            error: Some(error),
            luminance_ratio: Some(ratio),
            note: format!("a = {}, {} gather rays", b.cache.max_error, b.cache.gather_rays),
        });
    }
    // The room at pbrt-v2's settings (rendered in `room_turns`). The 4-spp image is graded
    // against a 4-spp same-sample reference with a quarter of the rays per sample (the same
    // rays a pixel).
    for (spp, out) in PBRT_V2_SPP.into_iter().zip(pbrt_v2) {
        let own_reference = if spp == 1 {
            reference.clone()
        } else {
            let at_spp = BenchSettings { spp, reference_paths: (b.reference_paths / spp).max(1), ..b.clone() };
            at_spp.same_sample(&world)?.0
        };
        let (error, ratio) = grade_against(&out.film.pixels, &own_reference);
        preview(&format!("irrgrad-pbrt-v2-{spp}spp"), &out.film.pixels);
        rows.push(PeerRow {
            renderer: format!("irrgrad psr at pbrt-v2's settings, {spp} spp"),
            records: Some(out.stats.records as u64),
            threads: out.threads,
            seconds: Some(out.seconds),
            error: Some(error),
            luminance_ratio: Some(ratio),
            note: format!("nsamples 512, minpixelspacing 2.5; fastest of {ROOM_TURNS}, in turns with POV-Ray"),
        });
    }
    let scene = "the write-up scene".to_string();
    Ok(PeerTable { scene, size: b.size, rows, kept, reference_rays: b.reference_paths, reference_error })
}

/// Renders of each timed room arm, in turns; the fastest is kept. POV-Ray's time on this
/// machine drifts by tens of percent from one run to the next, as irrgrad's does.
const ROOM_TURNS: u32 = 3;

/// Camera samples per pixel of the room at pbrt-v2's settings.
const PBRT_V2_SPP: [u32; 2] = [1, 4];

/// The fastest of [`ROOM_TURNS`] runs of POV-Ray on the write-up room (`None`: not installed;
/// an error: its first run failed, and it is not run again) and of irrgrad at pbrt-v2's
/// settings for each of [`PBRT_V2_SPP`], the arms taking turns.
struct RoomTurns {
    povray: Option<Result<peers::PeerRun, peers::PeerError>>,
    pbrt_v2: Vec<irrgrad::integrator::irradiance_cache::CacheRender>,
}

/// Runs the arms of [`RoomTurns`]: the room as a pbrt-v2 file asks for it (psr,
/// `nsamples 512`, `minpixelspacing 2.5`) beside POV-Ray, in turns.
fn room_turns(b: &BenchSettings, world: &World, work_dir: &std::path::Path) -> Result<RoomTurns, BenchError> {
    let povray = peers::find_povray();
    let cache = CacheSettings { order: OrderKind::Psr, gather_rays: 512, min_pixel_spacing: 2.5, ..b.cache.clone() };
    let render = |spp: u32| {
        IrradianceCacheIntegrator::new(cache.clone())
            .render_with_stats(world, &RenderOptions { spp, threads: b.threads, ..Default::default() })
    };
    let mut best = RoomTurns { povray: None, pbrt_v2: Vec::new() };
    for _ in 0..ROOM_TURNS {
        if let Some(p) = &povray {
            let run = || peers::run_povray(p, "writeup.pov", b.size, b.threads, work_dir, false);
            match &mut best.povray {
                None => best.povray = Some(run()),
                Some(Ok(fastest)) => match run() {
                    Ok(r) if r.seconds < fastest.seconds => *fastest = r,
                    _ => {}
                },
                Some(Err(_)) => {}
            }
        }
        for (k, &spp) in PBRT_V2_SPP.iter().enumerate() {
            let out = render(spp)?;
            match best.pbrt_v2.get_mut(k) {
                None => best.pbrt_v2.push(out),
                Some(fastest) if out.seconds < fastest.seconds => *fastest = out,
                Some(_) => {}
            }
        }
    }
    Ok(best)
}

/// Camera samples per pixel of the Cornell box comparison (pbrt-v2's `pixelsamples 4`).
const CORNELL_SPP: u32 = 4;

/// POV-Ray on `scenes/cornell-box.pov` against irrgrad's cache on `scenes/cornell-box.pbrt` at
/// the settings the pbrt file asks for (its area light's `nsamples 4`, `--spp 4`, the cache's
/// defaults otherwise), both at `b.size`², timed in turns (`b.repeats` each, the fastest
/// counting), graded against a 4-spp same-sample reference with a quarter of `b`'s rays per
/// sample (the same rays a pixel).
pub fn cornell_bench(b: &BenchSettings, work_dir: &std::path::Path) -> Result<PeerTable, BenchError> {
    let device = Device::new("")?;
    let b = BenchSettings {
        scene: crate::dirs::scene("cornell-box.pbrt"),
        spp: CORNELL_SPP,
        reference_paths: (b.reference_paths / CORNELL_SPP).max(1),
        ..b.clone()
    };
    let world = b.world(&device)?;
    let Grading { reference, keep, kept, reference_error } = grading(&b, &world)?;
    let povray = peers::find_povray();
    let cache = IrradianceCacheIntegrator::new(CacheSettings { order: OrderKind::Psr, ..b.cache.clone() });
    let opts = RenderOptions { spp: CORNELL_SPP, threads: b.threads, ..Default::default() };
    // Each arm's fastest run counts; a POV-Ray that failed every turn is the row's note.
    let (mut pov_best, mut ours_best): (Option<Result<peers::PeerRun, _>>, Option<(f64, _)>) = (None, None);
    for _ in 0..b.repeats.max(1) {
        if let Some(p) = &povray {
            let run = peers::run_povray(p, "cornell-box.pov", b.size, b.threads, work_dir, false);
            // A success replaces a failure, never the reverse.
            let faster = match (&run, &pov_best) {
                (Ok(run), Some(Ok(best))) => run.seconds < best.seconds,
                (_, None) | (Ok(_), Some(Err(_))) => true,
                (Err(_), Some(_)) => false,
            };
            if faster {
                pov_best = Some(run);
            }
        }
        let out = cache.render_with_stats(&world, &opts)?;
        if ours_best.as_ref().is_none_or(|(s, _)| out.seconds < *s) {
            ours_best = Some((out.seconds, out));
        }
    }
    let grade = |pixels: &[glam::Vec3]| {
        (peers::luminance_mare(pixels, &reference, &keep), peers::luminance_ratio(pixels, &reference, &keep))
    };
    let pov_row = PeerRow::peer(Peer::PovRay, pov_best, grade);
    let (seconds, out) = ours_best.ok_or(BenchError::Missing("the Cornell box render"))?;
    let (error, luminance_ratio) = grade(&out.film.pixels);
    let ours = PeerRow {
        renderer: format!("irrgrad psr at the file's settings, {CORNELL_SPP} spp"),
        records: Some(out.stats.records as u64),
        threads: out.threads,
        seconds: Some(seconds),
        error: Some(error),
        luminance_ratio: Some(luminance_ratio),
        note: format!("area light nsamples 4, {} gather rays", b.cache.gather_rays),
    };
    let scene = format!("the Cornell box at {CORNELL_SPP} spp (best of {} runs in turns)", b.repeats.max(1));
    Ok(PeerTable {
        scene,
        size: b.size,
        rows: vec![pov_row, ours],
        kept,
        reference_rays: b.reference_paths,
        reference_error,
    })
}

/// Where the bench keeps peer files: `target/bench-peers/`.
pub fn default_work_dir() -> PathBuf {
    crate::dirs::work("bench-peers")
}

/// The table as Markdown (for the README), with a note per row that did not run.
pub fn markdown(t: &PeerTable) -> String {
    let pov = t.rows.iter().find(|r| r.renderer == Peer::PovRay.name()).and_then(|r| r.seconds);
    let mut s = format!(
        "Peers on {5}, {0}², one bounce, same run; error = mean |ΔY| / (Y + 0.01) against the \
         brute-force same-sample reference ({1} rays per camera sample; its own error on this metric ≈ {2:.4}, \
         {3}) over {4:.1} % of the pixels \
         (silhouettes, creases, shadow and cone edges dropped):\n\n\
         | renderer | records | threads | time (s) | time vs POV-Ray | error | mean Y / reference |\n\
         |---|---|---|---|---|---|---|\n",
        t.size,
        t.reference_rays,
        t.reference_error.estimate,
        t.reference_error.method(),
        100.0 * t.kept,
        t.scene
    );
    let na = || "n/a".to_string();
    for r in &t.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.renderer,
            r.records.map(|v| v.to_string()).unwrap_or_else(na),
            if r.threads > 0 { r.threads.to_string() } else { na() },
            r.seconds.map(|v| format!("{v:.2}")).unwrap_or_else(na),
            match (r.seconds, pov) {
                (Some(a), Some(p)) => format!("{:.2}", a / p),
                _ => na(),
            },
            r.error.map(|v| format!("{v:.4}")).unwrap_or_else(na),
            r.luminance_ratio.map(|v| format!("{v:.3}")).unwrap_or_else(na),
        );
    }
    for r in t.rows.iter().filter(|r| r.seconds.is_none()) {
        let _ = writeln!(s, "\n{}: {}", r.renderer, r.note);
    }
    s
}
