//! `irrgrad compare` on a tiny pbrt scene (16×16 box with an area light, few gather rays and
//! reference rays): report files, HTML links, CSV shape, finite metrics, reference caching,
//! the brute-force reference's own error (against a finer reference, and the warning when it
//! is not at most a tenth of the best arm's), the reference sized to the arms (its stopping
//! rule, its determinism, its cache), the path-traced and user references, bad input, and the
//! CLI.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use irrgrad::cache::order::OrderKind;
use irrgrad::cache::Gradients;
use irrgrad::film::Film;
use irrgrad::integrator::brute_force::BruteForceIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad_cli::compare::progressive::{self, BatchPlan, BestArm};
use irrgrad_cli::compare::reference::{ReferenceKind, ReferenceOrigin};
use irrgrad_cli::compare::{self, report::CSV_COLUMNS, CompareRequest, ReferenceSource};
use serde_json::Value;
use std::path::{Path, PathBuf};

const SCENE: &str = r#"
LookAt 0 1 3.2   0 1 0   0 1 0
Camera "perspective" "float fov" [50]
Film "image" "integer xresolution" [16] "integer yresolution" [16]
Sampler "stratified" "integer pixelsamples" [1]
Integrator "irradiancecache" "integer nsamples" [16]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [6 6 6]
  Material "matte" "rgb Kd" [0.7 0.7 0.7]
  Shape "trianglemesh" "point P" [-0.4 1.99 -0.4  0.4 1.99 -0.4  0.4 1.99 0.4  -0.4 1.99 0.4] "integer indices" [0 1 2  0 2 3]
AttributeEnd
Material "matte" "rgb Kd" [0.7 0.7 0.7]
Shape "trianglemesh" "point P" [-1 0 -1  1 0 -1  1 0 1  -1 0 1] "integer indices" [0 2 1  0 3 2]
Shape "trianglemesh" "point P" [-1 2 -1  1 2 -1  1 2 1  -1 2 1] "integer indices" [0 1 2  0 2 3]
Shape "trianglemesh" "point P" [-1 0 -1  1 0 -1  1 2 -1  -1 2 -1] "integer indices" [0 1 2  0 2 3]
Material "matte" "rgb Kd" [0.7 0.2 0.2]
Shape "trianglemesh" "point P" [-1 0 -1  -1 0 1  -1 2 1  -1 2 -1] "integer indices" [0 1 2  0 2 3]
Material "matte" "rgb Kd" [0.2 0.7 0.2]
Shape "trianglemesh" "point P" [1 0 -1  1 0 1  1 2 1  1 2 -1] "integer indices" [0 2 1  0 3 2]
WorldEnd
"#;

fn scene(dir: &Path) -> PathBuf {
    let path = dir.join("box.pbrt");
    std::fs::write(&path, SCENE).unwrap();
    path
}

/// A fast request: 1 spp arms, a 64-ray brute-force reference, two threads, quiet.
fn request(scene: &Path, out: &Path) -> CompareRequest {
    let mut req = CompareRequest::new(scene, out);
    assert_eq!(req.reference, ReferenceSource::BruteForce { rays: None }, "the default reference");
    req.gradients = vec![Gradients::None, Gradients::Both];
    req.errors = Some(vec![0.3]);
    req.reference = ReferenceSource::BruteForce { rays: Some(64) };
    req.spp = Some(1);
    req.threads = Some(2);
    req.quiet = true;
    req.settings = vec![("gather-rays".into(), "16".into())];
    req
}

fn json(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap()
}

/// Every `src="..."` / `href="..."` value of an HTML document.
fn linked_files(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').expect("unterminated attribute");
            out.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    out
}

fn assert_finite_metrics(arm: &Value, group: &str) {
    for m in ["rmse", "rel_mse", "mean_abs_rel", "max_abs"] {
        let v = arm[group][m].as_f64();
        assert!(v.is_some_and(f64::is_finite), "{group}.{m} of {} is {:?}", arm["label"], arm[group][m]);
    }
}

#[test]
fn compare_writes_reports_and_caches_the_reference() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let out = tmp.path().join("report").join("nested"); // created by compare
    let req = request(&scene, &out);
    let summary = compare::run(&req).expect("compare");
    // psr is shown with pixel selection off (every pixel) and on.
    let psr = req.orders.iter().filter(|o| **o == OrderKind::Psr).count();
    assert_eq!(psr, 1, "psr is a default order");
    let arms = (req.orders.len() + psr) * req.gradients.len();
    assert_eq!(summary.arms.len(), arms);
    let orders: Vec<&str> = summary.arms.iter().map(|a| a.order.as_str()).collect();
    assert!(orders.contains(&"psr") && orders.contains(&"psr+selection"), "{orders:?}");

    for f in
        ["report.html", "report.md", "results.csv", "results.json", "reference.exr", "reference.json", "reference.png"]
    {
        assert!(out.join(f).is_file(), "{f} missing");
    }

    // The HTML links only files that exist in DIR.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let links = linked_files(&html);
    assert!(links.iter().any(|l| l.ends_with("-heat.png")), "{links:?}");
    assert!(links.iter().any(|l| l.ends_with("-records.png")), "no record overlay linked: {links:?}");
    for l in &links {
        assert!(out.join(l).is_file(), "report.html links {l}, which is not in {}", out.display());
    }
    assert!(html.contains("<svg"), "no inline chart");

    // CSV: the header, then one row per arm with every column.
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0].split(',').collect::<Vec<_>>(), CSV_COLUMNS.to_vec());
    assert_eq!(lines.len(), 1 + arms, "{csv}");
    for row in &lines[1..] {
        assert_eq!(row.split(',').count(), CSV_COLUMNS.len(), "{row}");
    }

    // JSON: finite metrics on the full image and the indirect-only buffer for every arm.
    let j = json(&out);
    assert_eq!(j["reference"]["cached"], false);
    assert_eq!(j["reference"]["kind"], "bruteforce");
    assert_eq!(j["reference"]["rays"], 64);
    let check = &j["reference"]["check"];
    assert!(check["estimate"].as_f64().is_some_and(|e| e.is_finite() && e > 0.0), "{check}");
    assert_eq!(check["buffer"], "indirect");
    let best = summary.arms.iter().map(|a| a.indirect.unwrap().mean_abs_rel).fold(f64::INFINITY, f64::min);
    // serde_json's default float parsing may be an ulp off the value written (no
    // `float_roundtrip`), so compare to within rounding.
    let written = check["best_arm_error"].as_f64().unwrap_or(f64::NAN);
    assert!((written - best).abs() <= 1e-12 * best.abs(), "{written} vs {best}");
    assert_eq!(check["trustworthy"].as_bool(), Some(check["ratio"].as_f64().unwrap() <= 0.1));
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("reference's own error"));
    assert_eq!(j["arms"].as_array().unwrap().len(), arms);
    for arm in j["arms"].as_array().unwrap() {
        assert_finite_metrics(arm, "full");
        assert_finite_metrics(arm, "indirect");
        assert!(arm["records"].as_u64().is_some_and(|r| r > 0), "{arm}");
        assert!(arm["seconds"].as_f64().is_some_and(f64::is_finite));
    }

    // Second run: the reference is reused, not re-rendered.
    let mtime = |p: PathBuf| std::fs::metadata(p).unwrap().modified().unwrap();
    let before = mtime(out.join("reference.exr"));
    let again = compare::run(&req).expect("second compare");
    assert!(again.reference.cached);
    assert_eq!(json(&out)["reference"]["origin"], "cached");
    assert_eq!(mtime(out.join("reference.exr")), before);
    assert_eq!(again.arms[0].full.rmse, summary.arms[0].full.rmse, "same reference, same arm");
    assert_eq!(json(&out)["reference"]["check"]["estimate"], check["estimate"], "the noise is cached with the key");

    // A changed key (reference rays, then the path tracer) renders it again.
    let mut changed = req.clone();
    changed.reference = ReferenceSource::BruteForce { rays: Some(16) };
    changed.orders.truncate(1);
    changed.gradients.truncate(1);
    let third = compare::run(&changed).expect("third compare");
    assert!(!third.reference.cached);
    assert_eq!(json(&out)["reference"]["origin"], "rendered");
    assert_eq!(json(&out)["reference"]["rays"], 16);
    changed.reference = ReferenceSource::Path { spp: Some(4) };
    let fourth = compare::run(&changed).expect("path-traced reference");
    assert!(!fourth.reference.cached);
    let j = json(&out);
    assert_eq!((j["reference"]["kind"].as_str(), j["reference"]["spp"].as_u64()), (Some("path"), Some(4)));
    assert!(j["reference"]["rays"].is_null());
}

/// The brute-force reference's own error estimate agrees with its error against a reference
/// with 64× the rays (within a factor of 1.5), and the report says whether it is below a tenth
/// of the best arm's: not with 4 rays, yes with 4096.
#[test]
fn reference_own_error_is_estimated_and_checked() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let run = |rays: u32, name: &str| {
        let mut req = request(&scene, &tmp.path().join(name));
        req.orders.truncate(1);
        req.gradients = vec![Gradients::Both];
        req.reference = ReferenceSource::BruteForce { rays: Some(rays) };
        (compare::run(&req).expect("compare"), tmp.path().join(name).join("reference.exr"))
    };
    let (coarse, coarse_exr) = run(64, "coarse");
    let (fine, fine_exr) = run(4096, "fine");
    let indirect = |p: &Path| Film::read_exr(p).unwrap().rgb_layer("indirect").unwrap().to_vec();
    let measured = irrgrad_math::metrics::compare(&indirect(&coarse_exr), &indirect(&fine_exr), None).mean_abs_rel;
    let estimate = coarse.reference.check.as_ref().unwrap().estimate;
    assert!(
        measured > 0.0 && estimate / measured > 1.0 / 1.5 && estimate / measured < 1.5,
        "estimate {estimate}, measured {measured}"
    );

    let fine_check = fine.reference.check.as_ref().unwrap();
    assert!(fine_check.trustworthy && fine_check.ratio < 0.1, "{fine_check:?}");
    let html = std::fs::read_to_string(tmp.path().join("fine/report.html")).unwrap();
    assert!(html.contains("at most a tenth, so the metrics measure the arms"), "no verdict in the report");
    assert!(html.contains("stroke-dasharray"), "the error–time chart draws the reference's error");
    assert!(!fine.notes.iter().any(|n| n.contains("not at most")), "{:?}", fine.notes);

    let (noisy, _) = run(4, "noisy");
    let c = noisy.reference.check.as_ref().unwrap();
    assert!(!c.trustworthy && c.ratio >= 0.1, "{c:?}");
    assert!(
        noisy.notes.iter().any(|n| n.contains("not at most 0.1") && n.contains("--reference-rays")),
        "{:?}",
        noisy.notes
    );
    assert!(std::fs::read_to_string(tmp.path().join("noisy/report.md")).unwrap().contains("NOT at most a tenth"));
}

#[test]
fn reference_file_without_aovs_compares_full_images_only() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let reference = tmp.path().join("ref.exr");
    Film::from_pixels(16, 16, vec![glam::Vec3::splat(0.2); 256]).write_exr(&reference).unwrap();
    let out = tmp.path().join("out");
    let mut req = request(&scene, &out);
    req.reference = ReferenceSource::File(reference);
    req.gradients = vec![Gradients::Both];
    let summary = compare::run(&req).expect("compare");
    assert!(summary.arms.iter().all(|a| a.indirect.is_none() && a.full.rmse.is_finite()));
    assert!(summary.notes.iter().any(|n| n.contains("no indirect layer")), "{:?}", summary.notes);
    let j = json(&out);
    assert_eq!(j["reference"]["origin"], "file");
    assert!(j["reference"]["check"].is_null(), "a user file's own error is unknown");
    assert!(summary.notes.iter().any(|n| n.contains("own error is unknown")), "{:?}", summary.notes);
    assert!(j["arms"][0]["indirect"].is_null());
    assert!(!out.join("reference.exr").exists(), "a user reference is not copied");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for l in linked_files(&html) {
        assert!(out.join(&l).is_file(), "report.html links missing {l}");
    }

    // A reference of another size is a clear error.
    let small = tmp.path().join("small.exr");
    Film::new(8, 8).write_exr(&small).unwrap();
    req.reference = ReferenceSource::File(small);
    req.resolution = Some((16, 16));
    let e = compare::run(&req).expect_err("size mismatch").to_string();
    assert!(e.contains("8x8") && !e.contains('\n'), "{e}");
}

#[test]
fn bad_input_gives_one_line_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let one_line = |e: compare::CompareError| {
        let s = e.to_string();
        assert!(!s.is_empty() && !s.contains('\n'), "{s:?}");
        s
    };
    assert!(one_line(compare::parse_orders("scanline,zigzag").unwrap_err()).contains("zigzag"));
    assert!(one_line(compare::parse_gradients("").unwrap_err()).contains("empty"));
    assert!(one_line(compare::parse_errors("0.1,-1").unwrap_err()).contains("-1"));

    let mut req = request(&scene, &tmp.path().join("out"));
    req.orders.clear();
    assert!(one_line(compare::run(&req).unwrap_err()).contains("--orders"));

    // DIR below a regular file cannot be created.
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let req = request(&scene, &file.join("sub"));
    assert!(one_line(compare::run(&req).unwrap_err()).contains("cannot create"));
    let req = request(&scene, &file);
    assert!(one_line(compare::run(&req).unwrap_err()).contains("not a folder"));

    let req = request(&tmp.path().join("missing.pbrt"), &tmp.path().join("out2"));
    assert!(one_line(compare::run(&req).unwrap_err()).contains("no such file"));
}

#[test]
fn cli_sweep_and_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let out = tmp.path().join("cli");
    let bin = env!("CARGO_BIN_EXE_irrgrad");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().expect("run irrgrad");
    let o = run(&[
        "compare",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--orders",
        "scanline",
        "--gradients",
        "none,both",
        "--error",
        "0.2,0.4",
        "--sweep",
        "--reference-spp",
        "2",
        "--spp",
        "1",
        "--gather-rays",
        "16",
        "--threads",
        "2",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert_eq!(stderr.lines().filter(|l| l.starts_with('[')).count(), 4, "one progress line per arm: {stderr}");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.matches("<polyline").count() >= 2, "sweep curves per order × gradients");

    assert_eq!(json(&out)["reference"]["kind"], "path", "--reference-spp alone means the path tracer");

    let o = run(&["compare", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--orders", "zigzag"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("unknown value \"zigzag\""), "{stderr}");

    // --reference bruteforce|path with the matching count; a mismatched count is one line.
    let base = [scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--orders", "psr", "--gradients", "both"];
    let fast = ["--spp", "1", "--gather-rays", "16", "--threads", "2", "--quiet"];
    let with = |extra: &[&str]| {
        let mut a = vec!["compare"];
        a.extend(base);
        a.extend(fast);
        a.extend(extra);
        run(&a)
    };
    let o = with(&["--reference", "bruteforce", "--reference-rays", "16"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json(&out);
    assert_eq!((j["reference"]["kind"].as_str(), j["reference"]["rays"].as_u64()), (Some("bruteforce"), Some(16)));
    for bad in
        [&["--reference", "path", "--reference-rays", "16"][..], &["--reference", "bruteforce", "--reference-spp", "4"]]
    {
        let o = with(bad);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && stderr.trim().lines().count() == 1 && stderr.contains("--reference-"),
            "{bad:?}: {stderr}"
        );
    }
}

/// `compare --cache-in`: every arm starts from the records of a file `render --cache-out` made
/// for this scene and these settings; a file made for another scene is refused in one line.
#[test]
fn cli_compare_starts_from_a_cache_file_of_the_same_scene_only() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_irrgrad");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).env("CI", "1").output().expect("run irrgrad");
    let writeup = common::repo_path("scenes/writeup.pbrt");
    let writeup = writeup.to_str().unwrap();
    let common = ["--resolution", "32x32", "--spp", "1", "--gather-rays", "32", "--threads", "2"];
    let render_cache = |scene: &str, file: &Path| {
        let exr = file.with_extension("exr");
        let mut args = vec!["render", scene, "--integrator", "irradiancecache", "--order", "scanline", "--quiet"];
        args.extend(common);
        args.extend(["-o", exr.to_str().unwrap(), "--cache-out", file.to_str().unwrap()]);
        let o = run(&args);
        assert!(o.status.success(), "render {scene}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(file.is_file(), "no cache file from {scene}");
    };
    let compare_with = |file: &Path, out: &str| {
        let out = tmp.path().join(out);
        let mut args = vec!["compare", writeup, "--out", out.to_str().unwrap()];
        args.extend(common);
        args.extend(["--orders", "scanline", "--gradients", "both", "--reference-spp", "4", "--quiet"]);
        args.extend(["--cache-in", file.to_str().unwrap()]);
        (run(&args), out)
    };

    // The same scene: the comparison runs, and its arm used the loaded records.
    let same = tmp.path().join("writeup.irc");
    render_cache(writeup, &same);
    let (o, out) = compare_with(&same, "same");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let j = json(&out);
    assert_eq!(j["arms"].as_array().unwrap().len(), 1);
    assert!(j["arms"][0]["records"].as_u64().is_some_and(|r| r > 0), "{}", j["arms"][0]);
    assert!(out.join("report.html").is_file());

    // A file made in another order holds the same records (the order decides where records go,
    // not what they hold): accepted. One made with another bound setting is refused, naming it.
    let psr = tmp.path().join("psr.irc");
    let mut args = vec!["render", writeup, "--integrator", "irradiancecache", "--order", "psr", "--quiet"];
    args.extend(common);
    let psr_exr = psr.with_extension("exr");
    args.extend(["-o", psr_exr.to_str().unwrap(), "--cache-out", psr.to_str().unwrap()]);
    assert!(run(&args).status.success());
    let (o, _) = compare_with(&psr, "psr");
    assert!(o.status.success(), "a psr file refused in scanline order: {}", String::from_utf8_lossy(&o.stderr));
    let out = tmp.path().join("bounces");
    let mut args = vec!["compare", writeup, "--out", out.to_str().unwrap(), "--bounces", "2"];
    args.extend(common);
    args.extend(["--orders", "scanline", "--gradients", "both", "--reference-spp", "4", "--quiet"]);
    args.extend(["--cache-in", psr.to_str().unwrap()]);
    let o = run(&args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.trim_end().lines().count() == 1, "{stderr}");
    assert!(stderr.contains("bounces 1 in the file (here 2)"), "the message names the setting: {stderr}");

    // Another scene: the write-up with a smaller sphere (same camera, size and settings, so only
    // the scene tells the files apart).
    let room = std::fs::read_to_string(common::repo_path("scenes/writeup-room.pbrt")).unwrap();
    assert!(room.contains("\"float radius\" [0.4]"));
    std::fs::write(tmp.path().join("room.pbrt"), room.replace("\"float radius\" [0.4]", "\"float radius\" [0.3]"))
        .unwrap();
    let main = std::fs::read_to_string(writeup).unwrap();
    assert!(main.contains("Include \"writeup-room.pbrt\""));
    let other_scene = tmp.path().join("other.pbrt");
    std::fs::write(&other_scene, main.replace("Include \"writeup-room.pbrt\"", "Include \"room.pbrt\"")).unwrap();
    let other = tmp.path().join("other.irc");
    render_cache(other_scene.to_str().unwrap(), &other);
    let (o, _) = compare_with(&other, "other");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a cache file of another scene was accepted: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line expected: {stderr:?}");
    assert!(stderr.contains("different scene"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_fixed_pixel_selection_gives_one_psr_arm() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let mut req = request(&scene, &tmp.path().join("out"));
    req.orders = compare::parse_orders("psr,scanline").unwrap();
    req.gradients = vec![Gradients::Both];
    req.settings.push(("pixel-selection".into(), "on".into()));
    let summary = compare::run(&req).expect("compare");
    let orders: Vec<&str> = summary.arms.iter().map(|a| a.order.as_str()).collect();
    assert_eq!(orders, ["psr+selection", "scanline"], "the user's --pixel-selection fixes psr's arm");
}

/// The default reference is sized to the arms: batches are added until its estimated error is
/// at most a tenth of the best arm's (every earlier check was above it), the report says its
/// size, error and ratio, and a second run reuses it untouched.
#[test]
fn the_default_reference_stops_at_a_tenth_of_the_best_arm() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let out = tmp.path().join("sized");
    let mut req = request(&scene, &out);
    req.reference = ReferenceSource::BruteForce { rays: None };
    req.orders = compare::parse_orders("scanline").unwrap();
    req.gradients = vec![Gradients::Both];
    // 16 spp: batches of 256 rays per camera sample; no edge supersampling, for speed.
    req.spp = Some(16);
    req.settings.push(("edge-samples".into(), "0".into()));
    let summary = compare::run(&req).expect("compare");
    let sizing = summary.reference.sizing.as_ref().expect("a sized reference");
    assert_eq!(sizing.batch, ReferenceKind::BruteForce { rays: progressive::batch_rays(16) });
    assert!(!sizing.capped && sizing.batches >= progressive::MIN_BATCHES, "{sizing:?}");
    assert_eq!(sizing.rendered_batches, sizing.batches);
    let (last, earlier) = sizing.steps.split_last().expect("checked at least once");
    assert_eq!(last.batches, sizing.batches);
    assert!(last.estimate <= last.target, "{last:?}");
    assert!(earlier.iter().all(|s| s.estimate > s.target), "it went on past the target: {:?}", sizing.steps);
    let check = summary.reference.check.as_ref().unwrap();
    assert!(check.trustworthy && check.ratio <= 0.1, "{check:?}");
    assert!(
        (check.estimate - last.estimate).abs() <= 1e-12
            && (check.ratio - last.estimate / last.target * 0.1).abs() < 1e-9
    );
    assert_eq!(summary.reference.rays, Some(progressive::batch_rays(16) * sizing.batches));
    let j = json(&out);
    assert_eq!(j["reference"]["sizing"]["batches"], sizing.batches);
    assert_eq!(j["reference"]["origin"], "rendered");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("sized to the arms") && md.contains("independent batches"), "{md}");

    // A second run: the reference already meets the target, so it is reused as it is.
    let mtime = |p: PathBuf| std::fs::metadata(p).unwrap().modified().unwrap();
    let before = (mtime(out.join("reference.exr")), mtime(out.join(progressive::BATCHES_EXR)));
    let again = compare::run(&req).expect("second compare");
    assert_eq!(again.reference.origin, ReferenceOrigin::Cached);
    let s2 = again.reference.sizing.as_ref().unwrap();
    assert_eq!((s2.batches, s2.rendered_batches), (sizing.batches, 0));
    assert_eq!((mtime(out.join("reference.exr")), mtime(out.join(progressive::BATCHES_EXR))), before);
    assert_eq!(again.arms[0].full.rmse, summary.arms[0].full.rmse, "same reference, same arm");
}

/// The scene's world at 16×16 and the arms' options, for the sizing module itself.
fn world_and_options(scene: &Path, threads: usize) -> (irrgrad::embree::Device, irrgrad::world::World, RenderOptions) {
    let desc = irrgrad_cli::app::load_scene_with(scene, true, &Default::default(), &[]).unwrap();
    let (device, world) = irrgrad_cli::app::build_world(&desc, "box", 16, 16).unwrap();
    let opts = RenderOptions { spp: 1, threads, progress: false, aov: true, ..Default::default() };
    (device, world, opts)
}

/// A reference sized to the arms is a pure function of its number of batches: rendered on one
/// thread in one go, or on two threads and extended from the cache, it is the same to the bit;
/// a cached one precise enough is reused, one that is not gets batches added.
#[test]
fn sized_reference_depends_only_on_its_batches() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let plan = |cap| BatchPlan { batch: ReferenceKind::BruteForce { rays: 16 }, bounces: 1, ratio: 0.1, cap };
    // A best arm of error 0 is never met: the cap stops it. One of error 1e9 is met at once.
    let never = |_: &Film| Some(BestArm { indirect: true, error: 0.0 });
    let at_once = |_: &Film| Some(BestArm { indirect: true, error: 1e9 });

    let (_d1, world1, one_thread) = world_and_options(&scene, 1);
    let fresh_dir = tmp.path().join("fresh");
    std::fs::create_dir_all(&fresh_dir).unwrap();
    let (fresh, s) = progressive::sized_to_arms(&fresh_dir, &scene, &world1, plan(3), &one_thread, &never).unwrap();
    assert!(s.capped && s.batches == 3 && fresh.origin == ReferenceOrigin::Rendered, "{s:?}");
    // Its estimated error agrees with its error against 256× the rays (within a factor of 1.5).
    let fine = BruteForceIntegrator { rays: 16 * 256, bounces: 1, batch: 0 }.render(&world1, &one_thread).unwrap().film;
    let indirect = |f: &Film| f.rgb_layer("indirect").unwrap().to_vec();
    let measured = irrgrad_math::metrics::compare(&indirect(&fresh.film), &indirect(&fine), None).mean_abs_rel;
    let estimate = fresh.noise.unwrap().indirect.unwrap().estimate;
    assert!(estimate / measured > 1.0 / 1.5 && estimate / measured < 1.5, "estimate {estimate}, measured {measured}");

    let (_d2, world2, two_threads) = world_and_options(&scene, 2);
    let dir = tmp.path().join("extended");
    std::fs::create_dir_all(&dir).unwrap();
    let (first, s) = progressive::sized_to_arms(&dir, &scene, &world2, plan(3), &two_threads, &at_once).unwrap();
    assert!(!s.capped && s.batches == 2 && first.origin == ReferenceOrigin::Rendered, "{s:?}");
    let (reused, s) = progressive::sized_to_arms(&dir, &scene, &world2, plan(3), &two_threads, &at_once).unwrap();
    assert_eq!((reused.origin, s.batches, s.rendered_batches), (ReferenceOrigin::Cached, 2, 0));
    assert_eq!(reused.film.pixels, first.film.pixels);
    let (extended, s) = progressive::sized_to_arms(&dir, &scene, &world2, plan(3), &two_threads, &never).unwrap();
    assert_eq!((extended.origin, s.batches, s.rendered_batches), (ReferenceOrigin::Extended, 3, 1));

    assert_eq!(extended.film.pixels, fresh.film.pixels, "1 thread in one go vs 2 threads extended");
    for layer in ["direct", "indirect"] {
        assert_eq!(extended.film.rgb_layer(layer), fresh.film.rgb_layer(layer), "{layer}");
    }
    assert_eq!(extended.noise, fresh.noise);
    let on_disk = Film::read_exr(&dir.join("reference.exr")).unwrap();
    assert_eq!(on_disk.pixels, fresh.film.pixels, "the cached EXR is the reference");
    assert_ne!(first.film.pixels, fresh.film.pixels, "a third batch changes it");
}

/// Batch 0 of the brute-force reference is the brute-force integrator's image; batch 1 keeps its
/// camera samples and direct light and draws other bounce rays.
#[test]
fn batch_zero_is_the_brute_force_image() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene(tmp.path());
    let (_device, world, opts) = world_and_options(&scene, 2);
    let kind = ReferenceKind::BruteForce { rays: 16 };
    let whole = BruteForceIntegrator { rays: 16, bounces: 1, batch: 0 }.render(&world, &opts).unwrap().film;
    let batch0 = progressive::render_batch(kind, 0, &world, 1, &opts).unwrap().film;
    let batch1 = progressive::render_batch(kind, 1, &world, 1, &opts).unwrap().film;
    assert_eq!(batch0.pixels, whole.pixels);
    assert_eq!(batch0.rgb_layer("indirect"), whole.rgb_layer("indirect"));
    assert_eq!(batch1.rgb_layer("direct"), whole.rgb_layer("direct"));
    assert_ne!(batch1.rgb_layer("indirect"), whole.rgb_layer("indirect"));
}
