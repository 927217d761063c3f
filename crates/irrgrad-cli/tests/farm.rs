//! `irrgrad farm`: a cache render split into passes × tiles over a job directory makes the
//! records and the EXR of `irrgrad render` byte for byte, for 1, 3 and 8 tiles; steps are
//! idempotent, a missing tile is named and can be run alone, corrupt parts are refused.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_irrgrad");

fn writeup() -> String {
    common::repo_path("scenes/writeup.pbrt").display().to_string()
}

fn irrgrad(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run irrgrad")
}

fn ok(o: Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// One line on stderr, a failure, and the line contains `needle`.
fn fails_with(o: Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "expected a failure: {stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains(needle), "expected \"{needle}\" in: {stderr}");
}

/// The render arguments both `render` and `farm plan` take: the write-up scene under the cache
/// at 96×80 (3×3 blocks), 2 spp, with `order`, writing `exr` and the cache file `records`.
fn render_args(order: &str, exr: &Path, records: &Path) -> Vec<String> {
    scene_args(&writeup(), order, exr, records)
}

/// [`render_args`] for the scene file `scene`.
fn scene_args(scene: &str, order: &str, exr: &Path, records: &Path) -> Vec<String> {
    [
        scene,
        "--integrator",
        "irradiancecache",
        "--order",
        order,
        "--spp",
        "2",
        "--resolution",
        "96x80",
        "--aov",
        "-q",
        "-o",
        exr.to_str().unwrap(),
        "--cache-out",
        records.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn plan(dir: &Path, tiles: u32, args: &[String]) -> Output {
    let tiles = tiles.to_string();
    let mut all = vec!["farm", "plan", "--tiles", &tiles, "--out", dir.to_str().unwrap()];
    all.extend(args.iter().map(String::as_str));
    irrgrad(&all)
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `render` once, then the farm with each tile count: the frame and the records are the
/// render's, byte for byte.
fn farm_matches_render(order: &str) {
    farm_matches_render_of(&writeup(), order);
}

/// [`farm_matches_render`] of the scene file `scene`.
fn farm_matches_render_of(scene: &str, order: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let (exr, records) = (tmp.path().join("render.exr"), tmp.path().join("render.irc"));
    let mut args = vec!["render".to_string()];
    args.extend(scene_args(scene, order, &exr, &records));
    ok(irrgrad(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    for tiles in [1, 3, 8] {
        let job = tmp.path().join(format!("job-{tiles}"));
        let (fexr, frec) = (tmp.path().join(format!("farm-{tiles}.exr")), tmp.path().join(format!("farm-{tiles}.irc")));
        ok(plan(&job, tiles, &scene_args(scene, order, &fexr, &frec)));
        ok(irrgrad(&["farm", "run", job.to_str().unwrap(), "--local", "--jobs", "2"]));
        assert!(read(&fexr) == read(&exr), "{order}, {tiles} tiles: the frame differs from render's");
        assert!(read(&frec) == read(&records), "{order}, {tiles} tiles: the records differ from render's");
    }
}

#[test]
fn psr_split_over_1_3_and_8_tiles_is_the_render_byte_for_byte() {
    farm_matches_render("psr");
}

#[test]
fn prepass_split_over_1_3_and_8_tiles_is_the_render_byte_for_byte() {
    // The prepass ends in a reshade pass: the re-shading after its merge is replayed too.
    farm_matches_render("prepass");
}

#[test]
fn a_clamped_prepass_split_over_1_3_and_8_tiles_is_the_render_byte_for_byte() {
    // The film's clamp of bright samples changes with a reshaded sample's value, so the replay
    // of the reshade pass must clamp as the render does.
    let tmp = tempfile::tempdir().unwrap();
    let room = common::repo_path("scenes/writeup.pbrt");
    let text = std::fs::read_to_string(&room).unwrap();
    let (film, rest): (Vec<&str>, Vec<&str>) = text.lines().partition(|l| l.starts_with("Film "));
    assert_eq!(film.len(), 1, "the room names one film");
    let include = format!("Include \"{}\"", common::repo_path("scenes/writeup-room.pbrt").display());
    let clamped: Vec<String> = rest.iter().map(|l| l.replace("Include \"writeup-room.pbrt\"", &include)).collect();
    let scene = tmp.path().join("clamped.pbrt");
    let film = r#"Film "rgb" "integer xresolution" [96] "integer yresolution" [80] "float maxcomponentvalue" [0.3]"#;
    std::fs::write(&scene, format!("{film}\n{}\n", clamped.join("\n"))).unwrap();
    farm_matches_render_of(scene.to_str().unwrap(), "prepass");
}

fn step(job: &Path, what: &[&str]) -> Output {
    let mut args = vec!["farm", what[0], job.to_str().unwrap()];
    args.extend_from_slice(&what[1..]);
    irrgrad(&args)
}

#[test]
fn steps_are_idempotent_and_a_missing_tile_is_named_and_run_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let job = tmp.path().join("job");
    let (exr, records) = (tmp.path().join("f.exr"), tmp.path().join("f.irc"));
    ok(plan(&job, 3, &render_args("psr", &exr, &records)));
    // Planning the same again is fine; another plan into the same directory is not.
    ok(plan(&job, 3, &render_args("psr", &exr, &records)));
    fails_with(plan(&job, 2, &render_args("psr", &exr, &records)), "holds another plan");

    ok(step(&job, &["pass", "--pass", "0", "--tile", "0"]));
    ok(step(&job, &["pass", "--pass", "0", "--tile", "2"]));
    fails_with(step(&job, &["merge", "--pass", "0"]), "pass 0: tiles 1 are not done yet");
    fails_with(step(&job, &["pass", "--pass", "1", "--tile", "0"]), "needs the merge of pass 0");
    let status = ok(step(&job, &["status"]));
    assert!(status.contains("2 of 37 steps done"), "{status}");
    assert!(status.lines().any(|l| l.starts_with("pass 0 tile 1") && l.ends_with("to do")), "{status}");

    // Re-running a finished step changes nothing.
    let part = job.join("pass-00/tile-000.part");
    let before = (read(&part), std::fs::metadata(&part).unwrap().modified().unwrap());
    let again = step(&job, &["pass", "--pass", "0", "--tile", "0"]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("already done"));
    assert_eq!((read(&part), std::fs::metadata(&part).unwrap().modified().unwrap()), before);

    // The missing tile alone, then the rest of the job.
    ok(step(&job, &["pass", "--pass", "0", "--tile", "1"]));
    ok(step(&job, &["merge", "--pass", "0"]));
    let out = ok(irrgrad(&["farm", "run", job.to_str().unwrap(), "--local"]));
    assert!(out.contains("| assemble |"), "{out}");
    assert!(ok(step(&job, &["status"])).contains("37 of 37 steps done"));
    assert!(exr.exists() && records.exists());
}

#[test]
fn corrupt_parts_and_unsplittable_renders_are_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let job = tmp.path().join("job");
    let (exr, records) = (tmp.path().join("f.exr"), tmp.path().join("f.irc"));
    ok(plan(&job, 2, &render_args("psr", &exr, &records)));
    ok(step(&job, &["pass", "--pass", "0", "--tile", "0"]));
    ok(step(&job, &["pass", "--pass", "0", "--tile", "1"]));
    let part: PathBuf = job.join("pass-00/tile-001.records");
    let mut bytes = read(&part);
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x40;
    std::fs::write(&part, &bytes).unwrap();
    fails_with(step(&job, &["merge", "--pass", "0"]), "checksum mismatch");
    std::fs::write(&part, &bytes[..middle]).unwrap();
    fails_with(step(&job, &["merge", "--pass", "0"]), "tile-001.records");
    assert!(!job.join("pass-00/cache.irc").exists(), "a failed merge left its output");

    // Orders that insert as they go, pixel selection, other integrators, too many tiles.
    let other = tmp.path().join("other");
    fails_with(plan(&other, 2, &render_args("scanline", &exr, &records)), "cannot be split");
    let mut selection = render_args("psr", &exr, &records);
    selection.extend(["--pixel-selection".into(), "on".into()]);
    fails_with(plan(&other, 2, &selection), "pixel selection");
    let path: Vec<String> = [writeup().as_str(), "--integrator", "path", "-q", "-o", exr.to_str().unwrap()]
        .iter()
        .map(|s| s.to_string())
        .collect();
    fails_with(plan(&other, 2, &path), "irradiance-cache renders");
    fails_with(plan(&other, 10, &render_args("psr", &exr, &records)), "only 9 blocks");
    fails_with(irrgrad(&["farm", "run", job.to_str().unwrap()]), "needs --local");

    // A scene edited after planning is refused by every step.
    let scene = tmp.path().join("scene.pbrt");
    std::fs::copy(writeup(), &scene).unwrap();
    let room = common::repo_path("scenes/writeup-room.pbrt");
    std::fs::copy(room, tmp.path().join("writeup-room.pbrt")).unwrap();
    let mut args = render_args("psr", &exr, &records);
    args[0] = scene.display().to_string();
    let edited = tmp.path().join("edited");
    ok(plan(&edited, 2, &args));
    let text = std::fs::read_to_string(&scene).unwrap();
    let include = "Include \"writeup-room.pbrt\"\n";
    assert!(text.contains(include));
    let edited_text = text.replacen(include, &format!("{include}Shape \"sphere\" \"float radius\" [0.05]\n"), 1);
    std::fs::write(&scene, edited_text).unwrap();
    fails_with(step(&edited, &["pass", "--pass", "0", "--tile", "0"]), "the scene changed since farm plan");
}

/// The write-up scene under Mitchell's cubic, whose negative lobes weigh samples by their sign:
/// the prepass's reshade after the merge re-weighs the samples it looks up again by shares
/// the farm's merge step recomputes from the samples' positions, and the frame and records are
/// still the render's, byte for byte.
#[test]
fn a_signed_pixel_filter_split_over_3_tiles_is_the_render_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("mitchell.pbrt");
    let text = std::fs::read_to_string(writeup()).unwrap();
    let room = common::repo_path("scenes/writeup-room.pbrt");
    let film = text.lines().find(|l| l.starts_with("Film ")).expect("a Film line").to_string();
    let text = text.replacen("Include \"writeup-room.pbrt\"", &format!("Include \"{}\"", room.display()), 1).replacen(
        &film,
        &format!("{film}\nPixelFilter \"mitchell\""),
        1,
    );
    std::fs::write(&scene, text).unwrap();
    let args = |exr: &Path, records: &Path| -> Vec<String> {
        let mut a = render_args("prepass", exr, records);
        a[0] = scene.display().to_string();
        // A laxer prepass leaves the shading pass misses, so pixels are re-shaded.
        a.extend(["--prepass-error-scale", "1.25"].map(String::from));
        a
    };
    let (exr, records, stats) = (tmp.path().join("r.exr"), tmp.path().join("r.irc"), tmp.path().join("r.json"));
    let mut render = vec!["render".to_string(), "--stats".into(), stats.display().to_string()];
    render.extend(args(&exr, &records));
    ok(irrgrad(&render.iter().map(String::as_str).collect::<Vec<_>>()));
    let text = std::fs::read_to_string(&stats).unwrap();
    assert!(stat_count(&text, "reshaded_pixels") > 0, "no pixel re-shaded: {text}");
    let job = tmp.path().join("job");
    let (fexr, frec) = (tmp.path().join("f.exr"), tmp.path().join("f.irc"));
    ok(plan(&job, 3, &args(&fexr, &frec)));
    ok(irrgrad(&["farm", "run", job.to_str().unwrap(), "--local", "--jobs", "2"]));
    assert!(read(&fexr) == read(&exr), "the frame differs from render's");
    assert!(read(&frec) == read(&records), "the records differ from render's");
    // The filter took effect: the same render under the one-pixel box is another image.
    let boxed = tmp.path().join("box.exr");
    let mut plain = vec!["render".to_string()];
    plain.extend(render_args("prepass", &boxed, &tmp.path().join("box.irc")));
    ok(irrgrad(&plain.iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(read(&boxed) != read(&exr), "the Mitchell filter changed nothing");
}

/// Tiny geometry (a 100k-triangle terrain, face normals, 96×80: about 13 triangles a pixel) at
/// 4 spp, rendered once and by a farm of 3 tiles with `frame_fallback`: returns the render's
/// stats after checking that the farm's frame and records are the render's, byte for byte. The
/// cache's per-region fallback and footprint-scaled gathers decide per sample from its block's
/// records, and the frame forecast from the whole frame, so the farm must reproduce both.
fn tiny_geometry_farm_matches_render(frame_fallback: &str) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let ply = tmp.path().join("terrain.ply");
    ok(irrgrad(&["generate", ply.to_str().unwrap(), "--triangles", "100000"]));
    let (exr, records, stats) = (tmp.path().join("r.exr"), tmp.path().join("r.irc"), tmp.path().join("r.json"));
    let args = |exr: &Path, records: &Path| -> Vec<String> {
        let mut a = render_args("psr", exr, records);
        a[0] = ply.display().to_string();
        a[6] = "4".into(); // --spp
        a.extend(["--normals", "face", "--frame-fallback", frame_fallback].map(String::from));
        a
    };
    let mut render = vec!["render".to_string(), "--stats".into(), stats.display().to_string()];
    render.extend(args(&exr, &records));
    ok(irrgrad(&render.iter().map(String::as_str).collect::<Vec<_>>()));
    let job = tmp.path().join("job");
    let (fexr, frec) = (tmp.path().join("f.exr"), tmp.path().join("f.irc"));
    ok(plan(&job, 3, &args(&fexr, &frec)));
    ok(irrgrad(&["farm", "run", job.to_str().unwrap(), "--local"]));
    assert!(read(&fexr) == read(&exr), "{frame_fallback}: the frame differs from render's");
    assert!(read(&frec) == read(&records), "{frame_fallback}: the records differ from render's");
    std::fs::read_to_string(&stats).unwrap()
}

/// The count after `"key": ` in a stats text (0 when absent).
fn stat_count(text: &str, key: &str) -> u64 {
    text.split(&format!("\"{key}\": "))
        .nth(1)
        .and_then(|t| t.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

#[test]
fn tiny_geometry_with_fallbacks_split_over_3_tiles_is_the_render_byte_for_byte() {
    // Records, with §3.10's fallback at some samples.
    let text = tiny_geometry_farm_matches_render("off");
    assert!(stat_count(&text, "fallback_samples") > 0, "no sample fell back: {text}");
    assert!(stat_count(&text, "records") > 0, "{text}");
}

#[test]
fn a_frame_forecast_to_bounce_rays_split_over_3_tiles_is_the_render_byte_for_byte() {
    // Every tile forecasts the whole frame alike (§3.11): bounce rays, no records.
    let text = tiny_geometry_farm_matches_render("auto");
    assert!(text.contains("\"bounce_sampling\": true"), "{text}");
    assert_eq!(stat_count(&text, "records"), 0, "{text}");
}

/// A code path this CPU runs other than its widest (SSE2 runs on every x86-64): what an older
/// node of a mixed partition would pick.
fn other_code_path() -> &'static str {
    use irrgrad::embree::Isa;
    if Isa::native() == Isa::Sse2 {
        "sse4.2"
    } else {
        "sse2"
    }
}

/// Runs every step of `job` by hand, each pass step with the environment `config(tile)` gives
/// for IRRGRAD_EMBREE_CONFIG (as nodes of different CPU kinds would), merges and the assembly
/// with `merge_config`.
fn run_steps_on_nodes(job: &Path, config: impl Fn(u32) -> &'static str, merge_config: &str) {
    let plan: serde_json::Value = serde_json::from_slice(&read(&job.join("plan.json"))).unwrap();
    let (passes, tiles) = (plan["passes"].as_array().unwrap().len(), plan["tiles"].as_u64().unwrap() as u32);
    let on = |env: &str, args: &[&str]| {
        let mut all = vec!["farm", args[0], job.to_str().unwrap()];
        all.extend_from_slice(&args[1..]);
        ok(Command::new(BIN).args(&all).env("IRRGRAD_EMBREE_CONFIG", env).output().unwrap());
    };
    for pass in 0..passes {
        let p = pass.to_string();
        for tile in 0..tiles {
            on(config(tile), &["pass", "--pass", &p, "--tile", &tile.to_string()]);
        }
        on(merge_config, &["merge", "--pass", &p]);
    }
    on(merge_config, &["assemble"]);
}

#[test]
fn tiles_on_nodes_of_different_code_paths_make_the_render_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let other = other_code_path();
    let other_config: &'static str = if other == "sse2" { "isa=sse2" } else { "isa=sse4.2" };
    let (exr, records) = (tmp.path().join("render.exr"), tmp.path().join("render.irc"));
    let mut args = vec!["render".to_string()];
    args.extend(render_args("psr", &exr, &records));
    ok(irrgrad(&args.iter().map(String::as_str).collect::<Vec<_>>()));

    // The plan pins this machine's code path; tile 1 runs where the node would pick another.
    let job = tmp.path().join("job");
    let (fexr, frec) = (tmp.path().join("farm.exr"), tmp.path().join("farm.irc"));
    ok(plan(&job, 3, &render_args("psr", &fexr, &frec)));
    run_steps_on_nodes(&job, |tile| if tile == 1 { other_config } else { "" }, other_config);
    assert!(read(&fexr) == read(&exr), "mixed nodes: the frame differs from render's");
    assert!(read(&frec) == read(&records), "mixed nodes: the records differ from render's");

    // A plan pinned to the other code path is `render --embree-config` with it, byte for byte.
    let (pexr, prec) = (tmp.path().join("pinned.exr"), tmp.path().join("pinned.irc"));
    let mut args = vec!["render".to_string(), "--embree-config".into(), other_config.into()];
    args.extend(render_args("psr", &pexr, &prec));
    ok(irrgrad(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    let pinned = tmp.path().join("pinned-job");
    let (qexr, qrec) = (tmp.path().join("pinned-farm.exr"), tmp.path().join("pinned-farm.irc"));
    let mut pargs = vec!["--embree-config".to_string(), other_config.into()];
    pargs.extend(render_args("psr", &qexr, &qrec));
    ok(plan(&pinned, 3, &pargs));
    run_steps_on_nodes(&pinned, |tile| if tile == 0 { "" } else { other_config }, "");
    assert!(read(&qexr) == read(&pexr), "pinned plan: the frame differs from render --embree-config's");
    assert!(read(&qrec) == read(&prec), "pinned plan: the records differ from render --embree-config's");
}

#[test]
fn parts_of_another_code_path_and_nodes_that_cannot_run_the_plan_are_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let other_config = format!("isa={}", other_code_path());
    let (exr, records) = (tmp.path().join("f.exr"), tmp.path().join("f.irc"));
    let job = tmp.path().join("job");
    ok(plan(&job, 2, &render_args("psr", &exr, &records)));
    // The same render planned with the other code path: its part of tile 1 lands in `job`
    // (a stale part, or a step run with another binary).
    let stale = tmp.path().join("stale");
    let mut args = vec!["--embree-config".to_string(), other_config.clone()];
    args.extend(render_args("psr", &exr, &records));
    ok(plan(&stale, 2, &args));
    ok(step(&job, &["pass", "--pass", "0", "--tile", "0"]));
    ok(step(&stale, &["pass", "--pass", "0", "--tile", "1"]));
    for ext in ["part", "records"] {
        let name = format!("pass-00/tile-001.{ext}");
        std::fs::copy(stale.join(&name), job.join(&name)).unwrap();
    }
    fails_with(step(&job, &["merge", "--pass", "0"]), "this job traces with");

    // A node whose configuration caps the code path below the plan's refuses the step.
    let pinned = tmp.path().join("pinned");
    let mut args = vec!["--embree-config".to_string(), "isa=sse4.2".into()];
    args.extend(render_args("psr", &exr, &records));
    if irrgrad::embree::Isa::Sse42.runs_here() {
        ok(plan(&pinned, 2, &args));
        let capped = Command::new(BIN)
            .args(["farm", "pass", pinned.to_str().unwrap(), "--pass", "0", "--tile", "0"])
            .env("IRRGRAD_EMBREE_CONFIG", "max_isa=sse2")
            .output()
            .unwrap();
        fails_with(capped, "plan.json pins Embree");
    }
}
