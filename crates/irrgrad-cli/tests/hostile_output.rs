//! Hostile output targets and environments, through the binary: devices, FIFOs, sockets,
//! directories, symlinks, read-only files, outputs that are inputs or each other, closed and full
//! standard streams, signals while writing, and `generate` limits. Every case checks the exit
//! status, a one-line stderr without a panic, no temporary file left behind, the input unchanged
//! and `/dev/null` still a character device.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use std::collections::hash_map::DefaultHasher;
use std::fs;
use std::hash::{Hash, Hasher};
use std::io::Write as _;
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_irrgrad");
/// A quick render: the scene at a tiny size, no progress output.
const QUICK: &[&str] = &["--resolution", "8x8", "--spp", "1", "-q"];

/// A fresh folder holding `scene.pbrt` (a copy of the Cornell box), the input every case checks.
struct Sandbox {
    dir: tempfile::TempDir,
}

impl Sandbox {
    fn new() -> Sandbox {
        let dir = tempfile::tempdir().unwrap();
        let scene = common::repo_path("scenes/cornell-box.pbrt");
        fs::copy(scene, dir.path().join("scene.pbrt")).unwrap();
        Sandbox { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// `args` with `$D` replaced by the sandbox folder and `$S` by the scene.
    fn args(&self, args: &[&str]) -> Vec<String> {
        let d = self.dir.path().to_str().unwrap();
        args.iter().map(|a| a.replace("$S", &format!("{d}/scene.pbrt")).replace("$D", d)).collect()
    }

    fn command(&self, args: &[&str]) -> Command {
        let mut cmd = Command::new(BIN);
        cmd.args(self.args(args)).current_dir(self.dir.path()).env("CI", "1").stdin(Stdio::null());
        cmd
    }

    /// Names of files left that look like our temporaries.
    fn temps(&self) -> Vec<String> {
        let mut found = Vec::new();
        let mut stack = vec![self.dir.path().to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in fs::read_dir(&d).into_iter().flatten().flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if e.file_type().is_ok_and(|t| t.is_dir()) {
                    stack.push(e.path());
                } else if name.contains(".tmp") {
                    found.push(name);
                }
            }
        }
        found
    }
}

fn hash_file(path: &Path) -> u64 {
    let mut h = DefaultHasher::new();
    fs::read(path).unwrap().hash(&mut h);
    h.finish()
}

fn dev_null_is_char_device() -> bool {
    fs::metadata("/dev/null").is_ok_and(|m| m.file_type().is_char_device())
}

fn have_dev_full() -> bool {
    fs::metadata("/dev/full").is_ok_and(|m| m.file_type().is_char_device())
}

/// One table row: a name, a setup step, the command line, the exit status, a piece of the
/// stderr line ("" = stderr must be empty), and a check afterwards.
struct Case {
    name: &'static str,
    setup: fn(&Sandbox),
    args: &'static [&'static str],
    code: i32,
    stderr: &'static str,
    check: fn(&Sandbox),
    needs_dev_full: bool,
}

fn none(_: &Sandbox) {}

fn case(name: &'static str, args: &'static [&'static str], code: i32, stderr: &'static str) -> Case {
    let needs_dev_full = args.contains(&"/dev/full");
    Case { name, setup: none, args, code, stderr, check: none, needs_dev_full }
}

impl Case {
    fn setup(mut self, f: fn(&Sandbox)) -> Case {
        self.setup = f;
        self
    }
    fn check(mut self, f: fn(&Sandbox)) -> Case {
        self.check = f;
        self
    }
}

/// Runs `cmd` and applies the checks every case shares.
fn run_checked(name: &str, sb: &Sandbox, mut cmd: Command, code: i32, needle: &str) -> String {
    let before = hash_file(&sb.path("scene.pbrt"));
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{name}: exit status; stderr {stderr:?}");
    assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    if needle.is_empty() {
        assert!(stderr.is_empty(), "{name}: stderr should be empty, got {stderr:?}");
    } else {
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}: one line expected, got {stderr:?}");
        assert!(stderr.contains(needle), "{name}: {stderr:?} lacks {needle:?}");
    }
    assert_eq!(sb.temps(), Vec::<String>::new(), "{name}: temporary files left");
    assert_eq!(hash_file(&sb.path("scene.pbrt")), before, "{name}: the input changed");
    assert!(dev_null_is_char_device(), "{name}: /dev/null is no longer a character device");
    stderr
}

fn is_exr(path: &Path) -> bool {
    fs::read(path).is_ok_and(|b| b.starts_with(&[0x76, 0x2f, 0x31, 0x01]))
}

fn is_symlink(path: &Path) -> bool {
    fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink())
}

#[test]
fn hostile_output_targets() {
    let cases = vec![
        // Devices: written through, never replaced; /dev/full reports a full disk.
        case("-o /dev/null", &["render", "$S", "-o", "/dev/null"], 0, ""),
        case(
            "-o /dev/full",
            &["render", "$S", "-o", "/dev/full"],
            1,
            "cannot write /dev/full: No space left on device",
        ),
        case("--png /dev/null", &["render", "$S", "-o", "out.exr", "--png", "/dev/null"], 0, "")
            .check(|sb| assert!(is_exr(&sb.path("out.exr")))),
        case("--png /dev/full", &["render", "$S", "-o", "out.exr", "--png", "/dev/full"], 1, "No space left on device"),
        case("--stats /dev/null", &["render", "$S", "-o", "/dev/null", "--stats", "/dev/null"], 0, ""),
        case("--stats /dev/full", &["render", "$S", "-o", "/dev/null", "--stats", "/dev/full"], 1, "No space left"),
        case(
            "--cache-out /dev/null",
            &["render", "$S", "-o", "/dev/null", "--integrator", "irradiancecache", "--cache-out", "/dev/null"],
            0,
            "",
        ),
        case(
            "--cache-out /dev/full",
            &["render", "$S", "-o", "/dev/null", "--integrator", "irradiancecache", "--cache-out", "/dev/full"],
            1,
            "cannot write /dev/full: No space left on device",
        ),
        case(
            "--show-records /dev/full",
            &["render", "$S", "-o", "/dev/null", "--integrator", "irradiancecache", "--show-records", "/dev/full"],
            1,
            "No space left",
        ),
        case("generate /dev/null", &["generate", "/dev/null", "--triangles", "100"], 0, ""),
        case("generate /dev/full", &["generate", "/dev/full", "--triangles", "100"], 1, "No space left on device"),
        case("two outputs on /dev/null", &["render", "$S", "-o", "/dev/null", "--png", "/dev/null"], 0, ""),
        // Two outputs that are one file.
        case(
            "-o = --png",
            &["render", "$S", "-o", "a.exr", "--png", "a.exr"],
            1,
            "-o and --png name the same file a.exr",
        )
        .check(|sb| assert!(!sb.path("a.exr").exists())),
        case(
            "-o = --stats",
            &["render", "$S", "-o", "a.exr", "--stats", "a.exr"],
            1,
            "-o and --stats name the same file",
        ),
        case(
            "--png = --stats",
            &["render", "$S", "-o", "a.exr", "--png", "p.png", "--stats", "p.png"],
            1,
            "--png and --stats name the same file",
        ),
        case(
            "-o = --cache-out",
            &["render", "$S", "-o", "a.exr", "--cache-out", "$D/a.exr"],
            1,
            "-o and --cache-out name the same file",
        ),
        case(
            "same file, two spellings",
            &["render", "$S", "-o", "sub/a.exr", "--png", "sub/../sub/a.exr"],
            1,
            "name the same file",
        )
        .setup(|sb| fs::create_dir(sb.path("sub")).unwrap()),
        case(
            "existing output twice",
            &["render", "$S", "-o", "old.exr", "--stats", "./old.exr"],
            1,
            "-o and --stats name the same file",
        )
        .setup(|sb| fs::write(sb.path("old.exr"), b"old").unwrap())
        .check(|sb| assert_eq!(fs::read(sb.path("old.exr")).unwrap(), b"old")),
        // An output that is an input.
        case("-o scene", &["render", "$S", "-o", "$S"], 1, "-o names the input file"),
        case(
            "--png scene",
            &["render", "$S", "-o", "/dev/null", "--png", "scene.pbrt"],
            1,
            "--png names the input file",
        ),
        case("--stats scene", &["render", "$S", "-o", "/dev/null", "--stats", "$S"], 1, "--stats names the input file"),
        case(
            "--cache-out scene",
            &["render", "$S", "-o", "/dev/null", "--cache-out", "$S"],
            1,
            "--cache-out names the input file",
        ),
        case("-o hard link to scene", &["render", "$S", "-o", "hard.exr"], 1, "names the input file")
            .setup(|sb| fs::hard_link(sb.path("scene.pbrt"), sb.path("hard.exr")).unwrap()),
        case("-o symlink to scene", &["render", "$S", "-o", "soft.exr"], 1, "names the input file")
            .setup(|sb| std::os::unix::fs::symlink("scene.pbrt", sb.path("soft.exr")).unwrap())
            .check(|sb| assert!(is_symlink(&sb.path("soft.exr")))),
        case(
            "-o = --cache-in",
            &["render", "$S", "-o", "c.exr", "--cache-in", "c.exr", "--integrator", "irradiancecache"],
            1,
            "-o names the input file",
        )
        .setup(|sb| fs::write(sb.path("c.exr"), b"cache").unwrap())
        .check(|sb| assert_eq!(fs::read(sb.path("c.exr")).unwrap(), b"cache")),
        // Names and formats.
        case(
            "-o out.png",
            &["render", "$S", "-o", "out.png"],
            1,
            "-o writes OpenEXR; name an .exr file (use --png for a PNG)",
        )
        .check(|sb| assert!(!sb.path("out.png").exists())),
        case("-o OUT.EXR", &["render", "$S", "-o", "OUT.EXR"], 0, "").check(|sb| assert!(is_exr(&sb.path("OUT.EXR")))),
        case("-o without extension", &["render", "$S", "-o", "image"], 0, "")
            .check(|sb| assert!(is_exr(&sb.path("image")))),
        case(
            "--png p.exr",
            &["render", "$S", "-o", "a.exr", "--png", "p.exr"],
            1,
            "--png writes PNG; name a .png file",
        ),
        case("generate out.obj", &["generate", "out.obj", "--triangles", "10"], 1, "generate writes binary PLY"),
        // Targets that cannot be written.
        case("-o a directory", &["render", "$S", "-o", "$D"], 1, "it is a directory"),
        case("-o a directory (name.exr)", &["render", "$S", "-o", "d.exr"], 1, "it is a directory")
            .setup(|sb| fs::create_dir(sb.path("d.exr")).unwrap())
            .check(|sb| assert!(sb.path("d.exr").is_dir())),
        case("-o missing folder", &["render", "$S", "-o", "no/such/out.exr"], 1, "folder no/such does not exist"),
        case("-o under a file", &["render", "$S", "-o", "scene.pbrt/out.exr"], 1, "scene.pbrt is not a folder"),
        case("-o read-only file", &["render", "$S", "-o", "ro.exr"], 1, "the file is read-only")
            .setup(|sb| {
                fs::write(sb.path("ro.exr"), b"keep").unwrap();
                fs::set_permissions(sb.path("ro.exr"), fs::Permissions::from_mode(0o444)).unwrap();
            })
            .check(|sb| assert_eq!(fs::read(sb.path("ro.exr")).unwrap(), b"keep")),
        case("-o in a read-only folder", &["render", "$S", "-o", "ro/out.exr"], 1, "folder ro is read-only")
            .setup(|sb| {
                fs::create_dir(sb.path("ro")).unwrap();
                fs::set_permissions(sb.path("ro"), fs::Permissions::from_mode(0o555)).unwrap();
            })
            .check(|sb| assert!(!sb.path("ro/out.exr").exists())),
        case(
            "--stats in a missing folder",
            &["render", "$S", "-o", "a.exr", "--stats", "gone/s.json"],
            1,
            "does not exist",
        )
        .check(|sb| assert!(!sb.path("a.exr").exists(), "checked before rendering")),
        case("-o a socket", &["render", "$S", "-o", "sock"], 1, "it is a socket").setup(|sb| {
            // The listener is dropped at once; the socket file stays, which is what matters.
            drop(std::os::unix::net::UnixListener::bind(sb.path("sock")).unwrap());
        }),
        // Symbolic links: the target is written, the link kept.
        case("-o symlink to a file", &["render", "$S", "-o", "link.exr"], 0, "")
            .setup(|sb| {
                fs::write(sb.path("target.exr"), b"old").unwrap();
                std::os::unix::fs::symlink("target.exr", sb.path("link.exr")).unwrap();
            })
            .check(|sb| {
                assert!(is_symlink(&sb.path("link.exr")));
                assert!(is_exr(&sb.path("target.exr")));
            }),
        case("-o dangling symlink", &["render", "$S", "-o", "dangling.exr"], 0, "")
            .setup(|sb| std::os::unix::fs::symlink("made.exr", sb.path("dangling.exr")).unwrap())
            .check(|sb| {
                assert!(is_symlink(&sb.path("dangling.exr")));
                assert!(is_exr(&sb.path("made.exr")));
            }),
        case("-o symlink to /dev/null", &["render", "$S", "-o", "null.exr"], 0, "")
            .setup(|sb| std::os::unix::fs::symlink("/dev/null", sb.path("null.exr")).unwrap())
            .check(|sb| assert!(is_symlink(&sb.path("null.exr")))),
        case("overwrite keeps the mode", &["render", "$S", "-o", "m.exr"], 0, "")
            .setup(|sb| {
                fs::write(sb.path("m.exr"), b"old").unwrap();
                fs::set_permissions(sb.path("m.exr"), fs::Permissions::from_mode(0o640)).unwrap();
            })
            .check(|sb| {
                assert!(is_exr(&sb.path("m.exr")));
                assert_eq!(fs::metadata(sb.path("m.exr")).unwrap().permissions().mode() & 0o777, 0o640);
            }),
        // generate limits.
        case("generate --triangles 0", &["generate", "t.ply", "--triangles", "0"], 1, "--triangles must be at least 1")
            .check(|sb| assert!(!sb.path("t.ply").exists())),
        case(
            "generate too many",
            &["generate", "t.ply", "--triangles", "1000000000000"],
            1,
            "above the limit of 200000000 (the PLY file would be about 19.0 TB)",
        ),
        case("generate just over", &["generate", "t.ply", "--triangles", "200000001"], 1, "limit of 200000000"),
        case("generate small", &["generate", "t.ply", "--triangles", "50"], 0, "")
            .check(|sb| assert!(fs::read(sb.path("t.ply")).unwrap().starts_with(b"ply\n"))),
        case("generate into a directory", &["generate", "$D", "--triangles", "50"], 1, "it is a directory"),
    ];
    assert!(cases.len() >= 25);
    let mut ran = 0;
    for c in cases {
        if c.needs_dev_full && !have_dev_full() {
            let _ = writeln!(std::io::stderr(), "skipped: {}: no /dev/full", c.name);
            continue;
        }
        let sb = Sandbox::new();
        (c.setup)(&sb);
        let mut args: Vec<&str> = c.args.to_vec();
        if args[0] == "render" {
            args.extend_from_slice(QUICK);
        }
        run_checked(c.name, &sb, sb.command(&args), c.code, c.stderr);
        (c.check)(&sb);
        ran += 1;
    }
    eprintln!("{ran} hostile-output cases passed");
}

#[test]
fn fifo_output_is_written_through() {
    let sb = Sandbox::new();
    let fifo = sb.path("pipe.exr");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::read(fifo).unwrap())
    };
    let mut args = vec!["render", "$S", "-o", "pipe.exr"];
    args.extend_from_slice(QUICK);
    run_checked("-o fifo", &sb, sb.command(&args), 0, "");
    let bytes = reader.join().unwrap();
    assert!(bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]), "the reader got an EXR");
    assert!(fs::metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO is still a FIFO");
}

#[test]
fn compare_outputs_follow_links_to_devices() {
    let sb = Sandbox::new();
    fs::create_dir(sb.path("cmp")).unwrap();
    std::os::unix::fs::symlink("/dev/null", sb.path("cmp/results.csv")).unwrap();
    let args = [
        "compare",
        "$S",
        "--out",
        "cmp",
        "--orders",
        "scanline",
        "--gradients",
        "none",
        "--error",
        "0.4",
        "--spp",
        "1",
        "--reference-spp",
        "1",
        "--resolution",
        "8x8",
        "-q",
    ];
    run_checked("compare, results.csv -> /dev/null", &sb, sb.command(&args), 0, "");
    assert!(is_symlink(&sb.path("cmp/results.csv")));
    assert!(sb.path("cmp/report.html").is_file());
    if have_dev_full() {
        fs::remove_file(sb.path("cmp/report.md")).unwrap();
        std::os::unix::fs::symlink("/dev/full", sb.path("cmp/report.md")).unwrap();
        run_checked("compare, report.md -> /dev/full", &sb, sb.command(&args), 1, "No space left on device");
        assert!(is_symlink(&sb.path("cmp/report.md")));
    }
}

#[test]
fn standard_streams_never_panic() {
    let sb = Sandbox::new();
    // A closed pipe (`info | head -0`): quiet, the shell's SIGPIPE status.
    let mut cmd = sb.command(&["info", "$S"]);
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut child = cmd.spawn().unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "closed pipe: {stderr}");
    assert!(stderr.is_empty(), "closed pipe should be quiet: {stderr:?}");

    if have_dev_full() {
        // `info > /dev/full`: one line, exit 1.
        let mut cmd = sb.command(&["info", "$S"]);
        cmd.stdout(fs::OpenOptions::new().write(true).open("/dev/full").unwrap());
        let err = run_checked("info > /dev/full", &sb, cmd, 1, "cannot write to standard output");
        assert_eq!(err.trim_end(), "irrgrad: error: cannot write to standard output: No space left on device");

        // `2>/dev/full`: the error cannot be shown, but the status says it; no abort.
        let mut render = vec!["render", "$S", "-o", "a.exr"];
        render.extend_from_slice(QUICK);
        for (args, code) in [(vec!["info", "/no/such.pbrt"], 1), (render, 0)] {
            let mut cmd = sb.command(&args);
            cmd.stderr(fs::OpenOptions::new().write(true).open("/dev/full").unwrap());
            assert_eq!(cmd.status().unwrap().code(), Some(code), "{args:?} 2>/dev/full");
        }
        assert!(is_exr(&sb.path("a.exr")));
    } else {
        let _ = writeln!(std::io::stderr(), "skipped: the /dev/full stream cases: no /dev/full");
    }
}

/// Waits until a temporary output file shows up in the sandbox (with the slow-write hook on).
fn wait_for_temp(sb: &Sandbox, child: &mut std::process::Child) {
    let start = Instant::now();
    while sb.temps().is_empty() {
        assert!(child.try_wait().unwrap().is_none(), "the render ended before writing");
        assert!(start.elapsed() < Duration::from_secs(60), "no temporary file appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Sends `signal` (e.g. `-INT`) with the shell's `kill` builtin (minimal systems have no
/// `/bin/kill`).
fn send(child: &std::process::Child, signal: &str) {
    let script = format!("kill {signal} {}", child.id());
    let ok = Command::new("sh").args(["-c", &script]).status().unwrap().success();
    assert!(ok, "kill {signal}");
}

#[test]
fn signals_remove_temporary_files() {
    // While the EXR temp exists (the test hook holds it before the rename): SIGINT and SIGTERM.
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        let sb = Sandbox::new();
        let mut args = vec!["render", "$S", "-o", "out.exr"];
        args.extend_from_slice(QUICK);
        let mut child =
            sb.command(&args).env("IRRGRAD_TEST_SLOW_WRITE_MS", "20000").stderr(Stdio::piped()).spawn().unwrap();
        wait_for_temp(&sb, &mut child);
        send(&child, signal);
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(code), "{signal}: {}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(sb.temps(), Vec::<String>::new(), "{signal} left a temporary file");
        assert!(!sb.path("out.exr").exists(), "{signal}: no half output");
    }
    // While the second output (--png) is written: the EXR is complete, the PNG temp removed.
    let sb = Sandbox::new();
    let mut args = vec!["render", "$S", "-o", "out.exr", "--png", "out.png"];
    args.extend_from_slice(QUICK);
    let mut child = sb.command(&args).env("IRRGRAD_TEST_SLOW_WRITE_MS", "1500").spawn().unwrap();
    let start = Instant::now();
    while !sb.temps().iter().any(|t| t.contains("out.png")) {
        assert!(child.try_wait().unwrap().is_none(), "the render ended before writing the PNG");
        assert!(start.elapsed() < Duration::from_secs(60), "no PNG temporary file appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    send(&child, "-INT");
    assert_eq!(child.wait().unwrap().code(), Some(130));
    assert_eq!(sb.temps(), Vec::<String>::new());
    assert!(is_exr(&sb.path("out.exr")) && !sb.path("out.png").exists());

    // During the render, before any output: the status says so and nothing is written.
    let sb = Sandbox::new();
    let mut child = sb
        .command(&["render", "$S", "-o", "out.exr", "--resolution", "512x512", "--spp", "4096", "-q"])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    assert!(child.try_wait().unwrap().is_none(), "the long render ended early");
    send(&child, "-TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert_eq!(sb.temps(), Vec::<String>::new());
    assert!(!sb.path("out.exr").exists());
}
