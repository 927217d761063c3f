//! `irrgrad bench --defaults`: the cache's defaults against single changes of them, over a set of
//! scenes rather than one: the write-up room at 1 and 4 spp with pbrt-v2's pixel spacing
//! (`minpixelspacing 2.5`), the Cornell box, the conference room (when `../shared/scenes` has it)
//! and the dense instanced dragons. Each arm is graded against a path-traced reference with its
//! own seed; the figure of merit is the efficiency 1 / (MARE² · seconds), relative to the
//! defaults' on the same scene, arms timed in turns. A default is kept when no single change
//! is more efficient on the worst scene.
use super::cache::cached_reference as cached;
use super::{fastest_in_turns, timed_render as timed, BenchError};
use crate::app::build_world;
use irrgrad::cache::CacheSettings;
use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::scene::{self, SceneDescription};
use irrgrad_math::metrics::compare;
use std::fmt::Write;

/// One scene of the set, with what it sets itself.
struct DefaultsScene {
    name: &'static str,
    /// The reference's name: rows of one scene at two spp share it.
    reference: &'static str,
    /// The reference's samples per pixel over the bench's base count (1, or ¼ where the path
    /// tracer converges fast against the cache's error).
    reference_share: u32,
    desc: SceneDescription,
    spp: u32,
    /// The scene's own minimum pixel spacing (pbrt-v2's files set 2.5), else the default.
    min_pixel_spacing: Option<f32>,
}

/// A single change of the defaults.
struct Change {
    name: &'static str,
    apply: fn(&mut CacheSettings),
}

const CHANGES: [Change; 6] = [
    Change { name: "defaults", apply: |_| {} },
    Change { name: "error 0.15", apply: |s| s.max_error = 0.15 },
    Change { name: "gather-rays 512", apply: |s| s.gather_rays = 512 },
    Change { name: "gather-rays 2048", apply: |s| s.gather_rays = 2048 },
    Change { name: "adaptive-rays 0", apply: |s| s.adaptive_rays = 0 },
    Change { name: "min-pixel-spacing ×½", apply: |s| s.min_pixel_spacing *= 0.5 },
];

/// Seed of the references: not the arms' (0).
const REFERENCE_SEED: u32 = 0x5eed_0dd5;

fn scenes(quick: bool) -> Result<Vec<DefaultsScene>, BenchError> {
    let writeup = scene::load(&crate::dirs::scene("writeup.pbrt"))?;
    let mut set = vec![
        DefaultsScene {
            name: "write-up room, 1 spp, spacing 2.5",
            reference: "writeup",
            reference_share: 4,
            desc: writeup.clone(),
            spp: 1,
            min_pixel_spacing: Some(2.5),
        },
        DefaultsScene {
            name: "write-up room, 4 spp, spacing 2.5",
            reference: "writeup",
            reference_share: 4,
            desc: writeup,
            spp: 4,
            min_pixel_spacing: Some(2.5),
        },
        DefaultsScene {
            name: "Cornell box, 4 spp",
            reference: "cornell-box",
            reference_share: 4,
            desc: scene::load(&crate::dirs::scene("cornell-box.pbrt"))?,
            spp: 4,
            min_pixel_spacing: None,
        },
    ];
    let conference = crate::dirs::shared_scene("pbrt-v3-conference-room/conference_room.pbrt.gz");
    if conference.exists() {
        set.push(DefaultsScene {
            name: "conference room, 4 spp",
            reference: "conference-room",
            reference_share: 4,
            desc: scene::load(&conference)?,
            spp: 4,
            min_pixel_spacing: None,
        });
    }
    let dragon = crate::dirs::shared_scene("stanford-dragon/dragon_vrip.ply.gz");
    if dragon.exists() {
        let count = if quick { 1000 } else { 4000 };
        set.push(DefaultsScene {
            name: "dense instanced dragons, 4 spp",
            reference: "dense-dragons",
            reference_share: 1,
            desc: super::real_scenes::dense_scene(&dragon, count)?,
            spp: 4,
            min_pixel_spacing: None,
        });
    }
    Ok(set)
}

/// One scene's row: each change's seconds and MARE.
struct DefaultsRow {
    name: &'static str,
    arms: Vec<(f64, f64)>,
}

fn efficiency((seconds, mare): (f64, f64)) -> f64 {
    1.0 / (mare * mare * seconds)
}

fn measure(s: &DefaultsScene, quick: bool, threads: usize) -> Result<DefaultsRow, BenchError> {
    let size = if quick { 96 } else { 256 };
    let (_device, world) = build_world(&s.desc, s.name, size, size)?;
    let path = PathIntegrator { max_bounces: 1 };
    // Quiet enough to grade: two 1024-spp images of the write-up room at 96² differ by a MARE of
    // 0.032, so one has about 0.022; at 2048 spp about 0.016, a fifth of the arms' errors. The
    // dense dragons' path tracer converges fast against the cache's error there (MARE ≈ 0.12):
    // a quarter of that suffices.
    let reference_spp = if quick { 512 } else { 1024 } * s.reference_share;
    let reference_name =
        format!("defaults-{}-{size}-{reference_spp}-{:016x}.exr", s.reference, world.scene_fingerprint);
    let reference = cached(Some(&crate::dirs::work("bench-references")), &reference_name, (size, size), || {
        Ok(timed(&world, &path, reference_spp, REFERENCE_SEED, threads)?.1.film)
    })?;
    let arms: Vec<IrradianceCacheIntegrator> = CHANGES
        .iter()
        .map(|c| {
            let mut settings = CacheSettings::default();
            if let Some(p) = s.min_pixel_spacing {
                settings.min_pixel_spacing = p;
            }
            (c.apply)(&mut settings);
            IrradianceCacheIntegrator::new(settings)
        })
        .collect();
    let renders = fastest_in_turns(&arms, 3, 4.0, |arm| timed(&world, arm, s.spp, 0, threads))?;
    let arms = renders
        .iter()
        .map(|(seconds, out)| (*seconds, compare(&out.film.pixels, &reference.pixels, None).mean_abs_rel))
        .collect();
    Ok(DefaultsRow { name: s.name, arms })
}

/// Runs the set and returns its Markdown tables.
pub fn defaults_table(quick: bool, threads: usize) -> Result<String, BenchError> {
    let mut rows = Vec::new();
    for s in scenes(quick)? {
        eprintln!("defaults: {}", s.name);
        rows.push(measure(&s, quick, threads)?);
    }
    let mut out = String::new();
    let _ = writeln!(out, "The cache at its defaults (error against a path-traced reference with its own seed):\n");
    let _ = writeln!(out, "| scene | seconds | MARE |");
    let _ = writeln!(out, "|---|---|---|");
    for r in &rows {
        let _ = writeln!(out, "| {} | {:.3} | {:.4} |", r.name, r.arms[0].0, r.arms[0].1);
    }
    let _ = writeln!(
        out,
        "\nEfficiency 1/(MARE²·s) of single changes over the defaults' (above 1: the change is better):\n"
    );
    let header: Vec<&str> = CHANGES.iter().skip(1).map(|c| c.name).collect();
    let _ = writeln!(out, "| scene | {} |", header.join(" | "));
    let _ = writeln!(out, "|---|{}", "---|".repeat(header.len()));
    let mut worst = vec![f64::INFINITY; header.len()];
    for r in &rows {
        let base = efficiency(r.arms[0]);
        let cells: Vec<String> = r.arms[1..]
            .iter()
            .zip(&mut worst)
            .map(|(&arm, w)| {
                let relative = efficiency(arm) / base;
                *w = w.min(relative);
                format!("{relative:.2}")
            })
            .collect();
        let _ = writeln!(out, "| {} | {} |", r.name, cells.join(" | "));
    }
    let cells: Vec<String> = worst.iter().map(|w| format!("**{w:.2}**")).collect();
    let _ = writeln!(out, "| worst scene | {} |", cells.join(" | "));
    Ok(out)
}
