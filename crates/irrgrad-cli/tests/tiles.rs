//! Crop windows and `assemble`: tiles rendered apart put together are the full render, byte
//! for byte (path tracer), and tiles that do not fit together are refused with one line.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use irrgrad::scene::CropRequest;
use irrgrad::tile::{resolve, PixelBounds};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_irrgrad");

fn writeup() -> PathBuf {
    common::repo_path("scenes/writeup.pbrt")
}

fn irrgrad(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run irrgrad")
}

fn ok(o: Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// One line on stderr, a failure, and the line contains `needle`.
fn fails_with(o: Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "expected a failure: {stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains(needle), "expected \"{needle}\" in: {stderr}");
}

/// A small render of the write-up scene with `extra` arguments.
fn render(out: &Path, integrator: &str, extra: &[&str]) -> Output {
    let scene = writeup();
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--integrator",
        integrator,
        "--spp",
        "2",
        "--resolution",
        "61x47",
        "--threads",
        "2",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    irrgrad(&args)
}

#[test]
fn crop_windows_that_tile_the_unit_square_cover_every_pixel_once() {
    let (w, h) = (61, 47);
    let cuts = [0.0, 0.3, 0.5, 0.77, 1.0];
    let mut count = vec![0u8; (w * h) as usize];
    for x in cuts.windows(2) {
        for y in cuts.windows(2) {
            let b = resolve(&CropRequest::Window([x[0], x[1], y[0], y[1]]), w, h).unwrap();
            for py in b.y0..b.y1 {
                for px in b.x0..b.x1 {
                    count[(py * w + px) as usize] += 1;
                }
            }
        }
    }
    assert!(count.iter().all(|&c| c == 1), "pixels covered {:?} times", count.iter().max());
    // pbrt-v3's rule: ceil(res · fraction).
    let b = resolve(&CropRequest::Window([0.25, 0.5, 0.0, 1.0]), 10, 4).unwrap();
    assert_eq!(b, PixelBounds { x0: 3, x1: 5, y0: 0, y1: 4 });
    assert!(resolve(&CropRequest::Window([0.5, 0.5, 0.0, 1.0]), 10, 4).is_err(), "empty window");
    assert!(resolve(&CropRequest::Window([0.51, 0.55, 0.0, 1.0]), 10, 4).is_err(), "selects no pixel");
    assert!(resolve(&CropRequest::Pixels([0.0, 11.0, 0.0, 4.0]), 10, 4).is_err(), "outside the image");
    assert!(resolve(&CropRequest::Pixels([0.0, 1.5, 0.0, 4.0]), 10, 4).is_err(), "not whole pixels");
}

#[test]
fn path_traced_tiles_assembled_are_the_full_render_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    ok(render(&p("full.exr"), "path", &["--aov"]));
    // Three uneven tiles, by fractions and by pixels.
    ok(render(&p("top.exr"), "path", &["--aov", "--crop", "0,1,0,0.3"]));
    ok(render(&p("left.exr"), "path", &["--aov", "--crop", "0,0.41,0.3,1"]));
    ok(render(&p("right.exr"), "path", &["--aov", "--pixel-bounds", "26,61,15,47"]));
    let tiles = ["right.exr", "top.exr", "left.exr"].map(|n| p(n).display().to_string());
    let frame = p("frame.exr").display().to_string();
    ok(irrgrad(&[
        "assemble",
        &tiles[0],
        &tiles[1],
        &tiles[2],
        "-o",
        &frame,
        "--png",
        &p("f.png").display().to_string(),
    ]));
    let (full, assembled) = (std::fs::read(p("full.exr")).unwrap(), std::fs::read(p("frame.exr")).unwrap());
    assert!(full == assembled, "assembled frame differs from the full render");
    assert!(p("f.png").is_file());

    // A tile is an EXR whose data window sits in the full display window.
    let tile = irrgrad::film::Film::read_exr(&p("right.exr")).unwrap();
    assert_eq!((tile.origin, tile.full_size, tile.width, tile.height), ((26, 15), (61, 47), 35, 32));
    assert_eq!(tile.layers.len(), 2, "direct and indirect layers");
}

#[test]
fn the_scene_files_crop_window_is_honoured_and_the_flag_wins() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(writeup()).unwrap();
    let (before, after) = text.split_once("Film").expect("the write-up scene has a Film");
    let cropped = format!("{before}Film{}", after.replacen("\n", "\n  \"float cropwindow\" [0.5 1 0 0.5]\n", 1));
    let scene = writeup().with_file_name("writeup-cropped-for-test.pbrt");
    let scene = tmp.path().join(scene.file_name().unwrap());
    std::fs::write(
        &scene,
        cropped.replace("Include \"", &format!("Include \"{}/", writeup().parent().unwrap().display())),
    )
    .unwrap();
    let out = tmp.path().join("c.exr");
    let base = ["render", scene.to_str().unwrap(), "--resolution", "40x20", "--spp", "1", "-q", "-o"];
    ok(irrgrad(&[&base[..], &[out.to_str().unwrap(), "--integrator", "direct"]].concat()));
    let film = irrgrad::film::Film::read_exr(&out).unwrap();
    assert_eq!((film.origin, film.width, film.height), ((20, 0), 20, 10), "the scene's cropwindow");
    ok(irrgrad(&[&base[..], &[out.to_str().unwrap(), "--integrator", "direct", "--pixel-bounds", "0,4,0,2"]].concat()));
    let film = irrgrad::film::Film::read_exr(&out).unwrap();
    assert_eq!((film.origin, film.width, film.height), ((0, 0), 4, 2), "--pixel-bounds wins over the scene");
}

#[test]
fn tiles_that_do_not_fit_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n).display().to_string();
    ok(render(tmp.path().join("a.exr").as_path(), "path", &["--crop", "0,0.5,0,1"]));
    ok(render(tmp.path().join("b.exr").as_path(), "path", &["--crop", "0.5,1,0,1"]));
    ok(render(tmp.path().join("b-aov.exr").as_path(), "path", &["--crop", "0.5,1,0,1", "--aov"]));
    ok(render(tmp.path().join("b-direct.exr").as_path(), "direct", &["--crop", "0.5,1,0,1"]));
    let out = p("out.exr");
    fails_with(irrgrad(&["assemble", &p("a.exr"), "-o", &out]), "pixels are in no tile");
    fails_with(irrgrad(&["assemble", &p("a.exr"), &p("a.exr"), &p("b.exr"), "-o", &out]), "must not overlap");
    fails_with(irrgrad(&["assemble", &p("a.exr"), &p("b-aov.exr"), "-o", &out]), "layers");
    fails_with(irrgrad(&["assemble", &p("a.exr"), &p("b-direct.exr"), "-o", &out]), "integrator direct");
    // A tile traced with another Embree code path (as on a node of another CPU kind) differs in
    // its last bits: refused like a tile of other settings.
    let other = if irrgrad::embree::Isa::native() == irrgrad::embree::Isa::Sse2 { "isa=sse4.2" } else { "isa=sse2" };
    ok(render(tmp.path().join("b-other.exr").as_path(), "path", &["--crop", "0.5,1,0,1", "--embree-config", other]));
    fails_with(irrgrad(&["assemble", &p("a.exr"), &p("b-other.exr"), "-o", &out]), other.trim_start_matches("isa="));
    fails_with(irrgrad(&["assemble", &p("a.exr"), &p("b.exr"), "-o", &p("a.exr")]), "input");
    fails_with(irrgrad(&["assemble", &p("a.exr"), &p("missing.exr"), "-o", &out]), "missing.exr");
    assert!(!Path::new(&out).exists(), "no output after a refusal");
    ok(irrgrad(&["assemble", &p("b.exr"), &p("a.exr"), "-o", &out]));

    fails_with(render(&tmp.path().join("x.exr"), "path", &["--crop", "0,1.5,0,1"]), "crop window");
    fails_with(render(&tmp.path().join("x.exr"), "path", &["--crop", "0,1,0"]), "four comma-separated");
    fails_with(render(&tmp.path().join("x.exr"), "path", &["--pixel-bounds", "0,62,0,1"]), "pixel bounds");
}
