//! Replays the committed fuzz corpora (`fuzz/corpus/<target>/`) and found cases
//! (`fuzz/regressions/<target>/`) through the same entry points the cargo-fuzz targets call
//! (`irrgrad_cli::fuzzing`), on stable Rust: no input may panic, and each regression file with a
//! sibling `<name>.expected` must give an error containing that text (or `ok`: no error).
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Longest one input may take here (the fuzzers use 1 s; this leaves room for a debug build).
const SLOW: Duration = Duration::from_secs(3);

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd.map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect(),
        Err(_) => Vec::new(),
    };
    out.retain(|p| p.extension().is_none_or(|e| e != "expected" && e != "md"));
    out.sort();
    out
}

fn fuzz_dir() -> PathBuf {
    common::repo_path("fuzz")
}

/// Runs one input, failing on a panic or a slow input; returns the result.
fn replay(name: &str, f: fn(&[u8]) -> Result<(), String>, path: &Path) -> Result<(), String> {
    let data = std::fs::read(path).unwrap();
    let t = Instant::now();
    let r = std::panic::catch_unwind(|| f(&data));
    let took = t.elapsed();
    let r = r.unwrap_or_else(|_| panic!("{name}: {} panicked", path.display()));
    assert!(took < SLOW, "{name}: {} took {took:?}", path.display());
    r
}

#[test]
fn corpora_replay_without_panics() {
    let mut total = 0;
    for &(name, f) in irrgrad_cli::fuzzing::TARGETS {
        for path in files(&fuzz_dir().join("corpus").join(name)) {
            let _ = replay(name, f, &path);
            total += 1;
        }
    }
    assert!(total > 0, "no corpus files under fuzz/corpus");
}

#[test]
fn regressions_give_their_clean_errors() {
    let mut total = 0;
    for &(name, f) in irrgrad_cli::fuzzing::TARGETS {
        for path in files(&fuzz_dir().join("regressions").join(name)) {
            let r = replay(name, f, &path);
            total += 1;
            let expected = path.with_file_name(format!("{}.expected", path.file_name().unwrap().to_string_lossy()));
            let Ok(want) = std::fs::read_to_string(&expected) else { continue };
            let want = want.trim();
            match (&r, want) {
                (Ok(()), "ok") => {}
                (Err(e), w) if w != "ok" && e.contains(w) => {}
                _ => panic!("{name}: {}: expected {want:?}, got {r:?}", path.display()),
            }
        }
    }
    assert!(total > 0, "no regression files under fuzz/regressions");
}
