//! The comparison's reference image: a path-traced render cached in the output folder under a
//! key (scene file, scene fingerprint, camera, resolution, spp, bounces), or an EXR the user
//! gives. Also a reader for every layer of an EXR (the stock reader only returns RGB), so a
//! reference written by irrgrad with AOVs provides its `indirect` buffer.
use crate::app::Error;
use crate::cache::file::{scene_fingerprint, world_fingerprint, Fnv64};
use crate::cache::CacheSettings;
use crate::film::{Aov, Film, OutputError};
use crate::render::{self, IntegratorKind, RenderOptions};
use crate::scene::SceneDescription;
use crate::world::World;
use glam::Vec3;
use serde::Serialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// File names of the cached reference inside the output folder.
pub const REFERENCE_EXR: &str = "reference.exr";
pub const REFERENCE_KEY: &str = "reference.json";
/// Bumped when the reference's meaning changes (e.g. its layers), so old caches re-render.
const KEY_VERSION: u32 = 1;

/// Where the reference came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceOrigin {
    /// Path-traced by this run (and cached for the next).
    Rendered,
    /// Read back from the output folder: its key matched.
    Cached,
    /// The user's `--reference` file.
    File,
}

/// The reference image plus how it was obtained.
pub struct Reference {
    pub film: Film,
    pub origin: ReferenceOrigin,
    /// Path of the EXR it was read from or written to.
    pub path: PathBuf,
    /// Samples per pixel (unknown for a user file).
    pub spp: Option<u32>,
    /// Render time of this run (0 when cached, unknown for a user file).
    pub seconds: Option<f64>,
}

impl Reference {
    /// The reference's indirect-only buffer, when it has one.
    pub fn indirect(&self) -> Option<&[Vec3]> {
        self.film.rgb_layer("indirect")
    }
}

/// Reads an EXR's first layer with every channel: `R`, `G`, `B` become the pixels (a lone `Y`
/// becomes grey), `name.R/G/B` an RGB layer and `name.Y` a scalar layer (as
/// [`Film::write_exr`] writes them). Other channels are ignored.
pub fn read_exr_layers(path: &Path) -> Result<Film, OutputError> {
    use exr::prelude::*;
    let err = |message: String| OutputError::Write { path: path.display().to_string(), message };
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| err(format!("cannot read: {e}")))?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let n = w * h;
    // prefix -> channel suffix -> values
    let mut groups: BTreeMap<String, BTreeMap<String, Vec<f32>>> = BTreeMap::new();
    for ch in layer.channel_data.list.iter() {
        let name = ch.name.to_string();
        let (prefix, suffix) = match name.rsplit_once('.') {
            Some((p, s)) => (p.to_string(), s.to_string()),
            None => (String::new(), name.clone()),
        };
        let values: Vec<f32> = ch.sample_data.values_as_f32().collect();
        if values.len() == n {
            groups.entry(prefix).or_default().insert(suffix, values);
        }
    }
    let rgb = |g: &BTreeMap<String, Vec<f32>>| -> Option<Vec<Vec3>> {
        let (r, gr, b) = (g.get("R")?, g.get("G")?, g.get("B")?);
        Some((0..n).map(|i| Vec3::new(r[i], gr[i], b[i])).collect())
    };
    let base = groups.remove("").unwrap_or_default();
    let pixels = rgb(&base)
        .or_else(|| base.get("Y").map(|y| y.iter().map(|&v| Vec3::splat(v)).collect()))
        .ok_or_else(|| err("no R, G, B (or Y) channels".into()))?;
    let mut film = Film::from_pixels(w as u32, h as u32, pixels);
    for (prefix, g) in &groups {
        if let Some(v) = rgb(g) {
            film.layers.push((prefix.clone(), Aov::Rgb(v)));
        } else if let Some(y) = g.get("Y") {
            film.layers.push((prefix.clone(), Aov::Scalar(y.clone())));
        }
    }
    Ok(film)
}

/// What identifies a rendered reference: if any of it changes, the cache is stale.
pub fn cache_key(scene: &Path, desc: &SceneDescription, world: &World, spp: u32, bounces: u32) -> Value {
    let canonical = scene.canonicalize().unwrap_or_else(|_| scene.to_path_buf());
    let meta = std::fs::metadata(scene).ok();
    let mtime_ns = meta
        .as_ref()
        .and_then(|m| m.modified().ok())
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map(|d| d.as_nanos() as u64);
    let camera = Fnv64::default().str(&format!("{:?}", world.camera)).finish();
    json!({
        "version": KEY_VERSION,
        "scene": canonical.display().to_string(),
        "scene_bytes": meta.map(|m| m.len()),
        "scene_mtime_ns": mtime_ns,
        "scene_fingerprint": format!("{:016x}", scene_fingerprint(desc)),
        "world_fingerprint": format!("{:016x}", world_fingerprint(world, &CacheSettings::default())),
        "camera": format!("{camera:016x}"),
        "resolution": [world.camera.width(), world.camera.height()],
        "integrator": "path",
        "spp": spp,
        "max_bounces": bounces,
    })
}

/// The cached reference in `dir` if its key equals `key` and its EXR reads back at the right
/// size with an indirect layer; `None` means "render it".
fn cached(dir: &Path, key: &Value) -> Option<Film> {
    let text = std::fs::read_to_string(dir.join(REFERENCE_KEY)).ok()?;
    let stored: Value = serde_json::from_str(&text).ok()?;
    if &stored != key {
        return None;
    }
    let film = read_exr_layers(&dir.join(REFERENCE_EXR)).ok()?;
    let (w, h) = (key["resolution"][0].as_u64()?, key["resolution"][1].as_u64()?);
    (film.width as u64 == w && film.height as u64 == h && film.rgb_layer("indirect").is_some()).then_some(film)
}

/// The path-traced reference for `world` with `opts` (path tracer, AOVs on): reused from `dir`
/// when its key matches, else rendered and written with its key (EXR first, key last, so an
/// interrupted write never leaves a key that vouches for a missing image).
pub fn render_or_reuse(
    dir: &Path,
    scene: &Path,
    desc: &SceneDescription,
    world: &World,
    opts: &RenderOptions,
) -> Result<Reference, Error> {
    let (spp, bounces) = (opts.spp, opts.max_bounces);
    let key = cache_key(scene, desc, world, spp, bounces);
    let path = dir.join(REFERENCE_EXR);
    if let Some(film) = cached(dir, &key) {
        return Ok(Reference { film, origin: ReferenceOrigin::Cached, path, spp: Some(spp), seconds: Some(0.0) });
    }
    let _ = std::fs::remove_file(dir.join(REFERENCE_KEY));
    let opts = RenderOptions { integrator: IntegratorKind::Path, aov: true, ..opts.clone() };
    let output = render::render(world, &opts)?;
    output.film.write_exr(&path)?;
    let text = serde_json::to_string_pretty(&key).unwrap_or_default();
    crate::film::write_bytes(&dir.join(REFERENCE_KEY), text.as_bytes())?;
    Ok(Reference {
        film: output.film,
        origin: ReferenceOrigin::Rendered,
        path,
        spp: Some(spp),
        seconds: Some(output.seconds),
    })
}

/// The user's reference EXR (all layers).
pub fn from_file(path: &Path) -> Result<Reference, Error> {
    if !path.is_file() {
        return Err(Error::Usage(format!("--reference {}: no such file", path.display())));
    }
    let film = read_exr_layers(path)?;
    Ok(Reference { film, origin: ReferenceOrigin::File, path: path.to_path_buf(), spp: None, seconds: None })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layers_round_trip_through_exr() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("l.exr");
        let mut film = Film::from_pixels(2, 1, vec![Vec3::new(1.0, 2.0, 3.0), Vec3::splat(0.5)]);
        film.layers.push(("indirect".into(), Aov::Rgb(vec![Vec3::splat(0.25), Vec3::new(0.0, 1.0, 0.0)])));
        film.layers.push(("records".into(), Aov::Scalar(vec![3.0, 4.0])));
        film.write_exr(&path).unwrap();
        let back = read_exr_layers(&path).unwrap();
        assert_eq!(back.pixels, film.pixels);
        assert_eq!(back.rgb_layer("indirect"), film.rgb_layer("indirect"));
        assert_eq!(back.scalar_layer("records"), Some(&[3.0f32, 4.0][..]));
        assert!(back.rgb_layer("direct").is_none());
    }
}
