//! Images, record lists and stats of the write-up scene under the irradiance cache, for every
//! fill order, must stay bit-identical to the outputs recorded in `tests/golden/` (recorded
//! before the integrator refactor; a change to the cache's numbers must re-record them on
//! purpose: `IRRGRAD_BLESS=1 cargo test --release --test golden`).
use std::path::Path;
use std::process::Command;

const ORDERS: [&str; 4] = ["scanline", "prepass", "psr", "random"];
/// The per-pixel integrators, also recorded (the pixel driver is shared with the cache).
const PIXEL_INTEGRATORS: [&str; 2] = ["path", "direct"];
const GOLDEN: &str = "tests/golden/writeup-orders.json";
/// Bytes of the cache-file header before the records (magic, version, reserved, scene and
/// settings fingerprints, count); the records section ends 8 bytes (checksum) before the end.
const CACHE_HEADER_BYTES: usize = 40;

/// FNV-1a, 64 bits: a digest that does not depend on the library under test.
fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// One digest per EXR channel ("layer.channel" → digest of its f32 bits).
fn exr_digests(path: &Path) -> serde_json::Map<String, serde_json::Value> {
    use exr::prelude::*;
    let image = read().no_deep_data().largest_resolution_level().all_channels().all_layers().all_attributes();
    let image = image.from_file(path).expect("read EXR");
    let mut out = serde_json::Map::new();
    for layer in &image.layer_data {
        let layer_name = layer.attributes.layer_name.as_ref().map(|n| n.to_string()).unwrap_or_default();
        for ch in &layer.channel_data.list {
            let bits: Vec<u8> = ch.sample_data.values_as_f32().flat_map(|v| v.to_le_bytes()).collect();
            out.insert(format!("{layer_name}.{}", ch.name), fnv(&bits).into());
        }
    }
    out
}

/// The stats without timings, paths and versions.
fn stable_stats(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).expect("stats");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("stats JSON");
    let map = v.as_object_mut().expect("stats object");
    map.retain(|k, _| {
        !(k.ends_with("_s")
            || k.ends_with("seconds")
            || k.ends_with("per_second")
            || matches!(k.as_str(), "phases" | "embree_version" | "scene" | "threads"))
    });
    v
}

/// Renders the write-up scene at 64², 2 spp, with AOVs; `order` selects the cache, else `integrator`.
fn render_digest(integrator: &str, order: Option<&str>, dir: &Path) -> serde_json::Value {
    let name = order.unwrap_or(integrator);
    let (exr, cache, stats) =
        (dir.join(format!("{name}.exr")), dir.join(format!("{name}.cache")), dir.join(format!("{name}.json")));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_irrgrad"));
    cmd.args(["render", "scenes/writeup.pbrt", "--integrator", integrator]);
    cmd.args(["--resolution", "64x64", "--spp", "2", "--aov", "--quiet", "--threads", "2"]);
    cmd.arg("-o").arg(&exr).arg("--stats").arg(&stats);
    if let Some(order) = order {
        cmd.args(["--order", order]).arg("--cache-out").arg(&cache);
    }
    let out = cmd.output().expect("run irrgrad");
    assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    let mut digest = serde_json::json!({ "image": exr_digests(&exr), "stats": stable_stats(&stats) });
    if order.is_some() {
        let bytes = std::fs::read(&cache).expect("cache file");
        digest["records"] = fnv(&bytes[CACHE_HEADER_BYTES..bytes.len() - 8]).into();
    }
    digest
}

#[test]
fn writeup_orders_are_bit_identical_to_the_recording() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut now = serde_json::Map::new();
    for order in ORDERS {
        now.insert(order.into(), render_digest("irradiancecache", Some(order), dir.path()));
    }
    for integrator in PIXEL_INTEGRATORS {
        now.insert(integrator.into(), render_digest(integrator, None, dir.path()));
    }
    let now = serde_json::Value::Object(now);
    if std::env::var_os("IRRGRAD_BLESS").is_some() {
        std::fs::write(GOLDEN, serde_json::to_string_pretty(&now).expect("json") + "\n").expect("write golden");
        return;
    }
    let recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(GOLDEN).expect("golden file")).expect("golden JSON");
    for name in ORDERS.iter().chain(&PIXEL_INTEGRATORS) {
        for part in ["image", "records", "stats"] {
            assert_eq!(now[name][part], recorded[name][part], "{name}: {part} differs from {GOLDEN}");
        }
    }
}
