//! The write-up scene under the irradiance cache (every fill order) and the per-pixel
//! integrators, against the outputs recorded in `tests/golden/`.
//!
//! What must hold on every machine is compared with tolerances: Embree's code paths round hits
//! differently (`docs/portability.md`: on the recording machine's AVX2 path against its SSE4.2
//! path, half the pixels differ, by up to 4e-5 relative; a diagnostic layer, one-sidedness,
//! more), so bits cannot be. The tolerances are more than 2,000 times the colour layers'
//! difference (8 times one-sidedness's) and still catch a real change; the test proves it on two
//! deliberate ones (an error threshold 10 % higher, another seed). What must be exact on one machine (one
//! and two threads, repeated runs) is compared bit for bit.
//!
//! Re-record on purpose after a change to the numbers: `IRRGRAD_BLESS=1 cargo test --release
//! --test golden`. CI also runs this suite with `IRRGRAD_EMBREE_CONFIG=isa=sse4.2`.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const ORDERS: [&str; 4] = ["scanline", "prepass", "psr", "random"];
/// The per-pixel integrators, also recorded (the pixel driver is shared with the cache).
const PIXEL_INTEGRATORS: [&str; 2] = ["path", "direct"];
const GOLDEN_DIR: &str = "tests/golden";
const GOLDEN: &str = "tests/golden/writeup-orders.json";

/// Stats that echo the request or count the scene: equal on every machine.
const EXACT_STATS: [&str; 14] = [
    "integrator",
    "resolution",
    "spp",
    "sampler",
    "seed",
    "light_sampler",
    "max_bounces",
    "samples",
    "triangles",
    "order",
    "interpolate",
    "passes",
    "strata",
    "prepass_visits",
];
/// Stats that are timings, rates of them, paths or describe the machine: not compared.
fn ignored_stat(key: &str) -> bool {
    key.ends_with("_s")
        || key.ends_with("seconds")
        || key.ends_with("per_second")
        || matches!(key, "phases" | "utilisation" | "embree_version" | "embree_isa" | "scene" | "threads")
}

/// How far a render may move from the recording on another machine. Counts and means may move
/// by 3 % (a record placed a little elsewhere changes the next ones); per pixel, the mean
/// relative difference may reach 1e-3 and one pixel in a hundred may differ by more than 1 %.
const COUNT_TOLERANCE: f64 = 0.03;
const MEAN_PIXEL_TOLERANCE: f64 = 1e-3;
const LARGE_PIXEL_DIFFERENCE: f64 = 1e-2;
const LARGE_PIXEL_FRACTION: f64 = 0.01;
const CHANNEL_MEAN_TOLERANCE: f64 = 1e-3;

/// One render's outputs: its EXR channels ("layer.channel" → values) and stats.
struct Outputs {
    exr: PathBuf,
    channels: BTreeMap<String, Vec<f32>>,
    stats: Value,
}

fn read_channels(path: &Path) -> BTreeMap<String, Vec<f32>> {
    use exr::prelude::*;
    let image = read().no_deep_data().largest_resolution_level().all_channels().all_layers().all_attributes();
    let image = image.from_file(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let mut out = BTreeMap::new();
    for layer in &image.layer_data {
        let layer_name = layer.attributes.layer_name.as_ref().map(|n| n.to_string()).unwrap_or_default();
        for ch in &layer.channel_data.list {
            out.insert(format!("{layer_name}.{}", ch.name), ch.sample_data.values_as_f32().collect());
        }
    }
    out
}

/// The stats worth comparing (no timings, paths or machine descriptions).
fn stable_stats(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).expect("stats");
    let mut v: Value = serde_json::from_str(&text).expect("stats JSON");
    v.as_object_mut().expect("stats object").retain(|k, _| !ignored_stat(k));
    v
}

/// Renders the write-up scene at 64², 2 spp, with AOVs; `order` selects the cache, else
/// `integrator`; `extra` adds flags.
fn render(integrator: &str, order: Option<&str>, extra: &[&str], dir: &Path, name: &str) -> Outputs {
    let (exr, stats) = (dir.join(format!("{name}.exr")), dir.join(format!("{name}.json")));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_irrgrad"));
    // The README's command, from the repository root.
    cmd.current_dir(common::repo_root()).args(["render", "scenes/writeup.pbrt", "--integrator", integrator]);
    cmd.args(["--resolution", "64x64", "--spp", "2", "--aov", "--quiet"]);
    cmd.args(extra).arg("-o").arg(&exr).arg("--stats").arg(&stats);
    if !extra.contains(&"--threads") {
        cmd.args(["--threads", "2"]);
    }
    if let Some(order) = order {
        cmd.args(["--order", order]);
    }
    let out = cmd.output().expect("run irrgrad");
    assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    Outputs { channels: read_channels(&exr), stats: stable_stats(&stats), exr }
}

fn arm(name: &str) -> (&'static str, Option<&str>) {
    if ORDERS.contains(&name) {
        ("irradiancecache", Some(name))
    } else {
        (PIXEL_INTEGRATORS.iter().find(|&&i| i == name).copied().expect("an arm"), None)
    }
}

/// `value` at most `tolerance` (a NaN never is).
fn within(value: f64, tolerance: f64) -> bool {
    value <= tolerance
}

fn relative(now: f64, recorded: f64) -> f64 {
    (now - recorded).abs() / recorded.abs().max(1e-12)
}

/// Every difference between `now` and `recorded` stats beyond the tolerances, as lines.
fn stats_deviations(now: &Value, recorded: &Value, path: &str, out: &mut Vec<String>) {
    match (now, recorded) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, rb) in b {
                let exact = EXACT_STATS.contains(&k.as_str());
                match a.get(k) {
                    None => out.push(format!("{path}{k}: missing")),
                    Some(ra) if exact && ra != rb => out.push(format!("{path}{k}: {ra} (recorded {rb})")),
                    Some(ra) => stats_deviations(ra, rb, &format!("{path}{k}."), out),
                }
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                stats_deviations(x, y, &format!("{path}{k}."), out);
            }
        }
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap_or(f64::NAN), b.as_f64().unwrap_or(f64::NAN));
            // Small counts may move by one or two whatever the percentage.
            if (a - b).abs() > 2.0 && relative(a, b) > COUNT_TOLERANCE || a.is_nan() {
                out.push(format!("{path}: {a} (recorded {b}, beyond {COUNT_TOLERANCE})"));
            }
        }
        (a, b) if a != b => out.push(format!("{path}: {a} (recorded {b})")),
        _ => {}
    }
}

/// Per channel: mean relative pixel difference, the fraction of pixels that differ by more
/// than [`LARGE_PIXEL_DIFFERENCE`], and the shift of the channel's mean, each beyond its
/// tolerance, as lines. Differences are relative to the recorded pixel, with a floor of 1 % of
/// the channel's mean so that near-black pixels do not dominate.
fn image_deviations(now: &BTreeMap<String, Vec<f32>>, recorded: &BTreeMap<String, Vec<f32>>) -> Vec<String> {
    let mut out = Vec::new();
    for (name, b) in recorded {
        let Some(a) = now.get(name).filter(|a| a.len() == b.len()) else {
            out.push(format!("channel {name}: missing or of another size"));
            continue;
        };
        let n = b.len() as f64;
        let scale = (b.iter().map(|v| v.abs() as f64).sum::<f64>() / n).max(1e-12);
        let d: Vec<f64> =
            a.iter().zip(b).map(|(&x, &y)| (x as f64 - y as f64).abs() / (y.abs() as f64).max(0.01 * scale)).collect();
        let mean = d.iter().sum::<f64>() / n;
        let large = d.iter().filter(|&&v| v > LARGE_PIXEL_DIFFERENCE).count() as f64 / n;
        let shift =
            (a.iter().map(|&v| v as f64).sum::<f64>() - b.iter().map(|&v| v as f64).sum::<f64>()).abs() / (n * scale);
        if !within(mean, MEAN_PIXEL_TOLERANCE) {
            out.push(format!("channel {name}: mean relative difference {mean:.2e} > {MEAN_PIXEL_TOLERANCE}"));
        }
        if !within(large, LARGE_PIXEL_FRACTION) {
            out.push(format!(
                "channel {name}: {:.2} % of pixels differ by more than {LARGE_PIXEL_DIFFERENCE} (at most {} %)",
                large * 100.0,
                LARGE_PIXEL_FRACTION * 100.0
            ));
        }
        if !within(shift, CHANNEL_MEAN_TOLERANCE) {
            out.push(format!("channel {name}: mean moved by {shift:.2e} > {CHANNEL_MEAN_TOLERANCE}"));
        }
    }
    out
}

/// Every deviation of one arm from its recording.
fn deviations(now: &Outputs, recorded_stats: &Value, recorded_image: &BTreeMap<String, Vec<f32>>) -> Vec<String> {
    let mut out = image_deviations(&now.channels, recorded_image);
    stats_deviations(&now.stats, recorded_stats, "stats.", &mut out);
    out
}

fn recorded_exr(name: &str) -> PathBuf {
    Path::new(GOLDEN_DIR).join(format!("writeup-{name}.exr"))
}

fn code_path_of(stats: &Path) -> String {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(stats).expect("stats")).expect("stats JSON");
    format!("Embree {} {}", v["embree_version"].as_str().unwrap_or("?"), v["embree_isa"].as_str().unwrap_or("?"))
}

#[test]
fn writeup_orders_and_integrators_match_the_recording_within_tolerance() {
    let dir = tempfile::tempdir().expect("temp dir");
    let names: Vec<&str> = ORDERS.iter().chain(&PIXEL_INTEGRATORS).copied().collect();
    let mut now = BTreeMap::new();
    for &name in &names {
        let (integrator, order) = arm(name);
        now.insert(name, render(integrator, order, &[], dir.path(), name));
    }
    if std::env::var_os("IRRGRAD_BLESS").is_some() {
        let mut arms = Map::new();
        for (name, out) in &now {
            std::fs::copy(&out.exr, recorded_exr(name)).expect("copy the recorded EXR");
            arms.insert(name.to_string(), serde_json::json!({ "stats": out.stats }));
        }
        let golden = serde_json::json!({
            "recorded_with": code_path_of(&dir.path().join("scanline.json")),
            "arms": arms,
        });
        std::fs::write(GOLDEN, serde_json::to_string_pretty(&golden).expect("json") + "\n").expect("write golden");
        return;
    }
    let golden: Value =
        serde_json::from_str(&std::fs::read_to_string(GOLDEN).expect("golden file")).expect("golden JSON");
    let mut failures = Vec::new();
    for &name in &names {
        let recorded = read_channels(&recorded_exr(name));
        for line in deviations(&now[name], &golden["arms"][name]["stats"], &recorded) {
            failures.push(format!("{name}: {line}"));
        }
    }
    assert!(
        failures.is_empty(),
        "outputs differ from {GOLDEN} (recorded with {}, now {}) beyond the tolerances:\n{}",
        golden["recorded_with"],
        code_path_of(&dir.path().join("scanline.json")),
        failures.join("\n")
    );

    // The tolerances still see a real change: a 10 % higher error threshold, another seed.
    let changed = [("scanline", ["--error", "0.11"]), ("path", ["--seed", "1"])];
    for (name, flags) in changed {
        let (integrator, order) = arm(name);
        let out = render(integrator, order, &flags, dir.path(), &format!("{name}-changed"));
        let recorded = read_channels(&recorded_exr(name));
        let found = deviations(&out, &golden["arms"][name]["stats"], &recorded);
        assert!(!found.is_empty(), "{name} with {flags:?} passes as the recording: the tolerances are too loose");
    }
}

#[test]
fn writeup_outputs_are_bit_identical_for_one_and_two_threads_and_repeated_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    for name in ["scanline", "psr", "path"] {
        let (integrator, order) = arm(name);
        let two = render(integrator, order, &[], dir.path(), &format!("{name}-2"));
        let again = render(integrator, order, &[], dir.path(), &format!("{name}-again"));
        let one = render(integrator, order, &["--threads", "1"], dir.path(), &format!("{name}-1"));
        for (label, other) in [("a repeated run", &again), ("one thread", &one)] {
            assert!(two.channels == other.channels, "{name}: {label} gives another image");
            assert_eq!(two.stats, other.stats, "{name}: {label} gives other stats");
        }
    }
}
