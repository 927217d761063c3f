//! Whole renders: thread-count determinism, EXR output that reads back, and the CLI's handling
//! of bad input (one line, non-zero exit, no output file).
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use common::*;
use irrgrad::film::Film;
use irrgrad::integrator::direct::DirectIntegrator;
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use std::process::Command;

#[test]
fn one_and_two_threads_give_identical_images() {
    let world = world(&writeup_scene((40, 40)));
    let integrators: [Box<dyn Integrator>; 2] =
        [Box::new(DirectIntegrator), Box::new(PathIntegrator { max_bounces: 2 })];
    for integrator in &integrators {
        let opts = RenderOptions { spp: 4, threads: 1, ..Default::default() };
        let one = integrator.render(&world, &opts).unwrap();
        let two = integrator.render(&world, &RenderOptions { threads: 2, ..opts.clone() }).unwrap();
        assert_eq!(one.threads, 1);
        assert_eq!(two.threads, 2);
        let bits =
            |f: &irrgrad::film::Film| f.pixels.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&one.film), bits(&two.film), "{}", integrator.name());
        assert_eq!(one.rays, two.rays);
        assert!(one.film.pixels.iter().any(|p| p.x > 0.0), "image is black");
    }
}

#[test]
fn sobol_images_are_identical_for_one_two_and_seven_threads() {
    use irrgrad::cache::{order::OrderKind, CacheSettings};
    use irrgrad::integrator::brute_force::BruteForceIntegrator;
    use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
    use irrgrad_math::sampler::{Sampler, SamplerKind};
    let world = world(&writeup_scene((24, 20)));
    let cache = CacheSettings { order: OrderKind::Psr, gather_rays: 64, bounces: 2, ..Default::default() };
    let integrators: [Box<dyn Integrator>; 3] = [
        Box::new(PathIntegrator { max_bounces: 2 }),
        Box::new(BruteForceIntegrator { rays: 16, bounces: 2, batch: 0 }),
        Box::new(IrradianceCacheIntegrator::new(cache)),
    ];
    let bits = |f: &Film| f.pixels.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    for integrator in &integrators {
        let render = |sampler: SamplerKind, threads: usize| {
            let sampler = Sampler::of(sampler);
            let opts = RenderOptions { spp: 3, threads, sampler, ..Default::default() };
            integrator.render(&world, &opts).unwrap()
        };
        let one = render(SamplerKind::Sobol, 1);
        for threads in [2, 7] {
            let many = render(SamplerKind::Sobol, threads);
            assert_eq!(many.threads, threads);
            assert_eq!(bits(&one.film), bits(&many.film), "{} on {threads} threads", integrator.name());
            assert_eq!(one.rays, many.rays);
        }
        let independent = render(SamplerKind::Independent, 1);
        assert_ne!(bits(&one.film), bits(&independent.film), "{}: the sampler must matter", integrator.name());
    }
}

#[test]
fn exr_round_trips_size_and_values() {
    let world = world(&writeup_scene((24, 16)));
    let out = PathIntegrator { max_bounces: 1 }
        .render(&world, &RenderOptions { spp: 2, threads: 2, ..Default::default() })
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("image.exr");
    out.film.write_exr(&path).unwrap();
    let back = Film::read_exr(&path).unwrap();
    assert_eq!((back.width, back.height), (24, 16));
    assert_eq!(back.pixels, out.film.pixels, "float EXR must be lossless");
    // Only the final file is left: no temporary beside it.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

fn irrgrad(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_irrgrad")).args(args).env("CI", "1").output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn scene_path(name: &str) -> String {
    common::repo_path("scenes").join(name).display().to_string()
}

/// `--integrator irradiancecache` on a file whose path tracer carries more bounces than the
/// cache's `bounces` says so on stderr, once, at the file's integrator line; `--bounces` to the
/// file's depth, or a file asking for one bounce, gives no such note.
#[test]
fn the_cache_notes_when_it_carries_fewer_bounces_than_the_files_path_tracer() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("c.exr");
    let render = |scene: &str, extra: &[&str]| {
        let mut args = vec!["render", scene, "-o", exr.to_str().unwrap(), "--integrator", "irradiancecache"];
        args.extend(["--resolution", "16x16", "--spp", "1"]);
        args.extend(extra);
        let (ok, err) = irrgrad(&args);
        assert!(ok, "{err}");
        err
    };
    let cornell = scene_path("cornell-box.pbrt");
    let note = "the scene's path tracer carries 4 bounces, irradiancecache carries 1 (--bounces 4 matches the scene)";
    let err = render(&cornell, &[]);
    assert_eq!(err.matches(note).count(), 1, "{err}");
    assert!(err.contains("cornell-box.pbrt:12: "), "{err}");
    assert!(!render(&cornell, &["--bounces", "4"]).contains("carries"));
    assert!(!render(&scene_path("writeup.pbrt"), &[]).contains("carries"));
}

/// A Lanczos sinc at 16 spp warns that some pixels are made from its positive part (once, with
/// the sample count that suffices); at that count, and under a Gaussian, no such warning.
#[test]
fn a_signed_filter_at_too_few_samples_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, exr) = (dir.path().join("s.pbrt"), dir.path().join("s.exr"));
    let render = |filter: &str, spp: &str| {
        let text = format!(
            "{filter}\nWorldBegin\nLightSource \"point\" \"rgb I\" [1 1 1]\nShape \"sphere\" \"float radius\" [0.5]\n"
        );
        std::fs::write(&scene, text).unwrap();
        let (ok, err) = irrgrad(&[
            "render",
            scene.to_str().unwrap(),
            "-o",
            exr.to_str().unwrap(),
            "--resolution",
            "8x8",
            "--spp",
            spp,
        ]);
        assert!(ok, "{err}");
        err
    };
    let warning = "too few samples for its negative lobes";
    let err = render("PixelFilter \"sinc\"", "16");
    assert_eq!(err.matches(warning).count(), 1, "{err}");
    assert!(err.contains("at 16 spp: up to about 13 %") && err.contains("64 spp or more"), "{err}");
    assert!(!render("PixelFilter \"sinc\"", "64").contains(warning));
    assert!(!render("PixelFilter \"gaussian\"", "1").contains(warning));
}

/// A pbrt-v2 `SurfaceIntegrator "irradiancecache"` without `maxindirectdepth` means three
/// bounces in pbrt-v2; the cache's default carries one and says so, once, at that line. A file
/// that sets the depth, or `--bounces`, gives no note.
#[test]
fn the_cache_notes_pbrt_v2s_default_indirect_depth() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("c.exr");
    let write = |name: &str, params: &str| {
        let text = std::fs::read_to_string(scene_path("writeup.pbrt")).unwrap();
        let text = text.replace("Integrator \"path\" \"integer maxdepth\" [2]", "");
        let scene = dir.path().join(name);
        let room = scene_path("writeup-room.pbrt");
        let text = text.replace("Include \"writeup-room.pbrt\"", &format!("Include \"{room}\""));
        std::fs::write(&scene, format!("SurfaceIntegrator \"irradiancecache\" {params}\n{text}")).unwrap();
        scene.display().to_string()
    };
    let render = |scene: &str, extra: &[&str]| {
        let mut args = vec!["render", scene, "-o", exr.to_str().unwrap(), "--resolution", "16x16", "--spp", "1"];
        args.extend(extra);
        let (ok, err) = irrgrad(&args);
        assert!(ok, "{err}");
        err
    };
    let unset = write("unset.pbrt", "\"integer nsamples\" [64]");
    let note = "pbrt-v2's irradiancecache carries 3 bounces when \"maxindirectdepth\" is unset, irrgrad's 1 (--bounces 3 matches pbrt-v2)";
    let err = render(&unset, &[]);
    assert_eq!(err.matches(note).count(), 1, "{err}");
    assert!(err.contains("unset.pbrt:1: "), "{err}");
    assert!(!render(&unset, &["--bounces", "2"]).contains("maxindirectdepth"));
    let set = write("set.pbrt", "\"integer maxindirectdepth\" [1]");
    assert!(!render(&set, &[]).contains("maxindirectdepth"));
}

#[test]
fn cli_renders_the_writeup_scene() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("w.exr");
    let png = dir.path().join("w.png");
    let stats = dir.path().join("stats.json");
    let (ok, err) = irrgrad(&[
        "render",
        &scene_path("writeup.pbrt"),
        "-o",
        exr.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--spp",
        "2",
        "--resolution",
        "32x24",
        "--threads",
        "2",
        "--stats",
        stats.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok, "{err}");
    let film = Film::read_exr(&exr).unwrap();
    assert_eq!((film.width, film.height), (32, 24));
    assert!(std::fs::metadata(&png).unwrap().len() > 100);
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(json["resolution"], serde_json::json!([32, 24]));
    assert_eq!(json["threads"], 2);
    assert!(json["rays"].as_u64().unwrap() > 32 * 24 * 2);
    for phase in ["parse_s", "bvh_build_s", "render_s"] {
        assert!(json["phases"][phase].as_f64().is_some(), "{phase}");
    }
}

#[test]
fn bad_input_gives_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("out.exr");
    let exr_s = exr.to_str().unwrap();
    let broken = dir.path().join("broken.pbrt");
    std::fs::write(&broken, "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0\n").unwrap();
    let nan = dir.path().join("nan.pbrt");
    std::fs::write(
        &nan,
        "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 nan 1 0] \"integer indices\" [0 1 2]\n",
    )
    .unwrap();
    let writeup = scene_path("writeup.pbrt");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", "/no/such/scene.pbrt", "-o", exr_s], "no such file"),
        (vec!["render", &writeup, "-o", exr_s, "--spp", "0"], "samples"),
        (vec!["render", &writeup, "-o", "/no/such/dir/out.exr"], "does not exist"),
        (vec!["render", &writeup, "-o", exr_s, "--threads", "0"], "threads"),
        (vec!["render", broken.to_str().unwrap(), "-o", exr_s], "broken.pbrt:"),
        (vec!["render", nan.to_str().unwrap(), "-o", exr_s], "nan.pbrt:2"),
    ];
    for (args, needle) in cases {
        let (ok, err) = irrgrad(&args);
        assert!(!ok, "{args:?} should fail");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: one line expected, got {err:?}");
        assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!exr.exists(), "{args:?} left an output file");
    }
}

#[test]
fn aov_split_adds_up_to_the_image() {
    let world = world(&writeup_scene((24, 24)));
    let path = PathIntegrator { max_bounces: 1 };
    let opts = RenderOptions { spp: 2, threads: 2, ..Default::default() };
    let plain = path.render(&world, &opts).unwrap().film;
    let split = path.render(&world, &RenderOptions { aov: true, ..opts }).unwrap().film;
    let (direct, indirect) =
        (split.rgb_layer("direct").expect("direct"), split.rgb_layer("indirect").expect("indirect"));
    for i in 0..plain.pixels.len() {
        let sum = direct[i] + indirect[i];
        assert!(
            (sum - plain.pixels[i]).abs().max_element() <= 1e-5 * (1.0 + plain.pixels[i].max_element()),
            "pixel {i}"
        );
    }
    // The sphere (image centre, lower half) is lit only indirectly: no direct part, some indirect.
    let sphere: Vec<usize> = (15..19).flat_map(|y| (10..14).map(move |x| y * 24 + x)).collect();
    assert!(sphere.iter().all(|&i| direct[i] == glam::Vec3::ZERO), "sphere gets no direct light");
    assert!(sphere.iter().map(|&i| indirect[i].x).sum::<f32>() > 0.0, "sphere gets indirect light");
}
