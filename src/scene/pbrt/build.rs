//! Turns parsed directives into scene descriptions: materials, textures, lights and shapes.
use super::params::{self, color, non_negative, ColorCtx, Want};
use super::{FileCtx, Loader};
use crate::bsdf::{roughness_to_alpha_v3, Bsdf, SMOOTH_ALPHA};
use crate::scene::{
    tessellate, AreaEmission, Geometry, LightDesc, Material, ParamList, SceneError, Shape, SpotFalloff, TriangleMesh,
};
use crate::texture::{Image, Texture, UvMapping};
use crate::transform;
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::sync::Arc;

/// The most light samples per camera sample an area light may ask for (`nsamples`).
const MAX_LIGHT_SAMPLES: u32 = 1024;

/// Copper's (η, κ) at the red, green and blue primaries (≈ 650, 550, 450 nm; Palik's data as
/// tabulated in pbrt's `metal-Cu-*` spectra): pbrt's default conductor.
const COPPER: (Vec3, Vec3) = (Vec3::new(0.200, 0.924, 1.102), Vec3::new(3.912, 2.452, 2.142));

/// RGB approximations of pbrt's named metal spectra (`metal-Cu-eta`, `metal-Au-k`, ...).
fn named_metal(name: &str) -> Option<(Vec3, Vec3)> {
    let metal = name.strip_prefix("metal-")?.split('-').next()?;
    Some(match metal {
        "Cu" => COPPER,
        "Au" => (Vec3::new(0.143, 0.374, 1.442), Vec3::new(3.983, 2.385, 1.603)),
        "Ag" => (Vec3::new(0.155, 0.117, 0.138), Vec3::new(4.828, 3.122, 2.147)),
        "Al" => (Vec3::new(1.657, 0.880, 0.521), Vec3::new(9.224, 6.270, 4.837)),
        _ => return None,
    })
}

impl Loader {
    fn cx<'a>(&'a mut self, loc: &'a str) -> ColorCtx<'a> {
        ColorCtx { textures: &self.textures, location: loc, warnings: &mut self.scene.warnings }
    }

    fn warn_once(&mut self, kind: &str, loc: &str, msg: &str) {
        if self.warned.insert(kind.to_string()) {
            self.scene.warnings.push(format!("{loc}: material \"{kind}\" {msg}"));
        }
    }

    /// A warning given once per `key` (e.g. one kind of approximation).
    fn note_once(&mut self, key: &str, text: String) {
        if self.warned.insert(key.to_string()) {
            self.scene.warnings.push(text);
        }
    }

    fn named_reflectance(&mut self, p: &ParamList, name: &str, loc: &str) -> Texture {
        match p.string(name).and_then(|n| self.named_materials.get(n)) {
            Some(&i) => self.scene.materials[i].reflectance.clone(),
            None => {
                self.scene.warnings.push(format!("{loc}: mix: missing named material \"{name}\"; using 0.5"));
                Texture::Constant(Vec3::splat(0.5))
            }
        }
    }

    /// A material: its diffuse reflectance (`Kd`, v4 `reflectance`; black for mirror, glass and
    /// metals) and its [`Bsdf`] (pbrt-v3/v4 parameters and defaults; `docs/materials.md`).
    /// Each kind's parameters go through [`params::check`]; bad values are an error. Approximated
    /// kinds (`substrate`, `coateddiffuse`, `uber`, `coatedconductor`, `thindielectric`, `mix`,
    /// `translucent`, `diffusetransmission`) are warned about once each.
    pub(super) fn material(&mut self, kind: &str, p: &ParamList, loc: &str) -> Result<Material, String> {
        self.v4 |= matches!(
            kind,
            "diffuse"
                | "coateddiffuse"
                | "conductor"
                | "dielectric"
                | "coatedconductor"
                | "diffusetransmission"
                | "thindielectric"
        );
        let what = format!("Material \"{}\"", crate::scene::clip(kind.as_bytes()));
        use Want::*;
        // Parameters every material may carry (read elsewhere, or deliberately not at all).
        const COMMON: [(&str, Want); 4] = [("type", Str), ("bumpmap", Any), ("displacement", Any), ("normalmap", Any)];
        let roughness: [(&str, Want); 4] =
            [("roughness", Num), ("uroughness", Num), ("vroughness", Num), ("remaproughness", Bool)];
        let check = |l: &mut Loader, extra: &[(&str, Want)]| -> Result<(), String> {
            let spec: Vec<(&str, Want)> = COMMON.iter().chain(extra).copied().collect();
            params::check(p, &spec, &what, loc, &mut l.scene.warnings)
        };
        let bsdf = match kind {
            "matte" | "diffuse" => {
                check(self, &[("Kd", Color), ("reflectance", Color), ("sigma", Num)])?;
                if p.float("sigma").is_some_and(|s| s != 0.0) {
                    self.note_once(
                        "matte-sigma",
                        format!("{loc}: {what}: Oren–Nayar \"sigma\" not supported; Lambertian"),
                    );
                }
                Bsdf::Diffuse
            }
            "mirror" => {
                check(self, &[("Kr", Color)])?;
                let r = self.unit_colour(p, "Kr", 0.9, &what, loc)?;
                return Ok(Material {
                    kind: kind.into(),
                    reflectance: Texture::Constant(Vec3::ZERO),
                    bsdf: Bsdf::Mirror { reflectance: r },
                });
            }
            "glass" | "dielectric" | "thindielectric" => {
                let mut spec = vec![("Kr", Color), ("Kt", Color), ("index", Any), ("eta", Any)];
                spec.extend(roughness);
                check(self, &spec)?;
                if kind == "thindielectric" {
                    self.warn_once(kind, loc, "approximated as a smooth dielectric (refracting)");
                }
                let eta = self.index_of_refraction(p, &what, loc)?;
                let alpha = self.alpha(p, kind == "glass", 0.0, &what)?;
                if alpha.max_element() >= SMOOTH_ALPHA {
                    self.note_once(
                        "rough-dielectric",
                        format!("{loc}: {what}: roughness not supported; rendered smooth"),
                    );
                }
                let reflect = self.unit_colour(p, "Kr", 1.0, &what, loc)?;
                let transmit = self.unit_colour(p, "Kt", 1.0, &what, loc)?;
                let bsdf = Bsdf::Dielectric { eta, reflect, transmit };
                return Ok(Material { kind: kind.into(), reflectance: Texture::Constant(Vec3::ZERO), bsdf });
            }
            "metal" | "conductor" | "coatedconductor" => {
                let mut spec = vec![("eta", Any), ("k", Any), ("reflectance", Color)];
                spec.extend(roughness);
                if kind == "coatedconductor" {
                    self.warn_once(kind, loc, "approximated as its conductor without the coat");
                    spec.extend([
                        ("conductor.eta", Any),
                        ("conductor.k", Any),
                        ("conductor.roughness", Num),
                        ("interface.roughness", Num),
                        ("interface.eta", Any),
                        ("thickness", Num),
                    ]);
                }
                check(self, &spec)?;
                let alpha = self.alpha(p, kind == "metal", if kind == "metal" { 0.01 } else { 0.0 }, &what)?;
                let (eta, k) = if p.get("reflectance").is_some() && p.get("eta").is_none() {
                    // pbrt-v4: an artist's reflectance r as η = 1, κ = 2√r / √(1 − r).
                    let r = self.unit_colour(p, "reflectance", 0.5, &what, loc)?.min(Vec3::splat(0.9999));
                    (Vec3::ONE, 2.0 * r.powf(0.5) / (Vec3::ONE - r).powf(0.5))
                } else {
                    let eta = self.spectrum(p, "eta", COPPER.0, &what, loc)?;
                    (eta, self.spectrum(p, "k", COPPER.1, &what, loc)?)
                };
                return Ok(Material {
                    kind: kind.into(),
                    reflectance: Texture::Constant(Vec3::ZERO),
                    bsdf: Bsdf::Conductor { eta, k, alpha },
                });
            }
            "plastic" | "substrate" | "uber" | "coateddiffuse" => {
                let mut spec = vec![("Kd", Color), ("Ks", Color), ("reflectance", Color), ("eta", Any), ("index", Any)];
                spec.extend(roughness);
                match kind {
                    "uber" => spec.extend([("Kr", Color), ("Kt", Color), ("opacity", Color)]),
                    "coateddiffuse" => spec.extend([
                        ("thickness", Num),
                        ("albedo", Color),
                        ("g", Num),
                        ("maxdepth", Num),
                        ("nsamples", Num),
                    ]),
                    _ => {}
                }
                check(self, &spec)?;
                if kind != "plastic" {
                    self.warn_once(kind, loc, "approximated as plastic (a diffuse base plus a GGX coat)");
                }
                if kind == "uber" {
                    let mut cx = self.cx(loc);
                    let mut get = |n: &str, d: f32| color(p, n, &mut cx).unwrap_or(Vec3::splat(d));
                    if get("Kr", 0.0) != Vec3::ZERO || get("Kt", 0.0) != Vec3::ZERO || get("opacity", 1.0) != Vec3::ONE
                    {
                        self.note_once(
                            "uber-layers",
                            format!("{loc}: {what}: \"Kr\", \"Kt\" and \"opacity\" not supported; ignored"),
                        );
                    }
                }
                let v3 = kind != "coateddiffuse";
                let default_roughness = match kind {
                    "coateddiffuse" => 0.0,
                    _ => 0.1,
                };
                let alpha = self.alpha(p, v3, default_roughness, &what)?;
                let eta = self.index_of_refraction(p, &what, loc)?;
                let (kd_default, ks_default) = match kind {
                    "plastic" | "uber" => (0.25, 0.25),
                    "substrate" => (0.5, 0.5),
                    _ => (0.5, 1.0),
                };
                let specular = self.unit_colour(p, "Ks", ks_default, &what, loc)?;
                let mut cx = self.cx(loc);
                let kd = texture_param(p, "Kd", &mut cx)
                    .or_else(|| texture_param(p, "reflectance", &mut cx))
                    .unwrap_or(Texture::Constant(Vec3::splat(kd_default)));
                if let Some(c) = kd.constant() {
                    non_negative(c, &what, "Kd")?;
                }
                return Ok(Material {
                    kind: kind.into(),
                    reflectance: kd,
                    bsdf: Bsdf::Plastic { specular, alpha, eta },
                });
            }
            "translucent" | "diffusetransmission" => {
                self.warn_once(kind, loc, "approximated as Lambertian (its diffuse colour, or a default)");
                Bsdf::Diffuse
            }
            "" | "none" | "interface" => {
                let mut cx = self.cx(loc);
                let r = texture_param(p, "Kd", &mut cx).unwrap_or(Texture::Constant(Vec3::ZERO));
                return Ok(Material { kind: kind.into(), reflectance: r, bsdf: Bsdf::Diffuse });
            }
            "mix" => {
                self.warn_once(kind, loc, "approximated as a blend of its two materials' diffuse colours");
                let amount = p.float("amount").unwrap_or(0.5) as f32;
                let r = if p.get("materials").is_some() {
                    // v4: "string materials" [a b]; amount = probability of the second.
                    let names: Vec<String> = match &p.get("materials").unwrap().value {
                        crate::scene::ParamValue::Strings(s) => s.clone(),
                        _ => Vec::new(),
                    };
                    let get = |l: &Loader, i: usize| {
                        names
                            .get(i)
                            .and_then(|n| l.named_materials.get(n))
                            .map_or(Texture::Constant(Vec3::splat(0.5)), |&k| l.scene.materials[k].reflectance.clone())
                    };
                    blend(get(self, 0), get(self, 1), amount)
                } else {
                    // v3: amount weights namedmaterial1.
                    let (a, b) = (
                        self.named_reflectance(p, "namedmaterial1", loc),
                        self.named_reflectance(p, "namedmaterial2", loc),
                    );
                    blend(b, a, amount)
                };
                return Ok(Material { kind: kind.into(), reflectance: r, bsdf: Bsdf::Diffuse });
            }
            _ => {
                self.warn_once(kind, loc, "not supported; using matte 0.5");
                return Ok(Material {
                    kind: kind.into(),
                    reflectance: Texture::Constant(Vec3::splat(0.5)),
                    bsdf: Bsdf::Diffuse,
                });
            }
        };
        let default = if matches!(kind, "matte" | "diffuse") { 0.5 } else { 0.25 };
        let mut cx = self.cx(loc);
        let r = texture_param(p, "Kd", &mut cx)
            .or_else(|| texture_param(p, "reflectance", &mut cx))
            .unwrap_or(Texture::Constant(Vec3::splat(default)));
        Ok(Material { kind: kind.into(), reflectance: r, bsdf })
    }

    /// A colour parameter that must lie in [0, 1] (a reflectance), `default` when absent.
    fn unit_colour(&mut self, p: &ParamList, name: &str, default: f32, what: &str, loc: &str) -> Result<Vec3, String> {
        let mut cx = self.cx(loc);
        let c = color(p, name, &mut cx).unwrap_or(Vec3::splat(default));
        if c.min_element() < 0.0 || c.max_element() > 1.0 || !c.is_finite() {
            return Err(format!("{what}: \"{name}\" ({}, {}, {}) must lie in [0, 1]", c.x, c.y, c.z));
        }
        Ok(c)
    }

    /// GGX α from `roughness` / `uroughness` / `vroughness` (default `default`) and
    /// `remaproughness` (default true): pbrt-v3's polynomial (`v3`) or pbrt-v4's √r.
    fn alpha(&mut self, p: &ParamList, v3: bool, default: f64, what: &str) -> Result<Vec2, String> {
        let r = p.float("roughness").unwrap_or(default);
        let (u, v) = (p.float("uroughness").unwrap_or(r), p.float("vroughness").unwrap_or(r));
        for (name, x) in [("roughness", r), ("uroughness", u), ("vroughness", v)] {
            if !(0.0..=1e6).contains(&x) {
                return Err(format!("{what}: \"float {name}\" {x} must be non-negative"));
            }
        }
        let remap = |x: f64| -> f32 {
            let x = x as f32;
            match (p.bool("remaproughness").unwrap_or(true), v3) {
                (false, _) => x,
                (true, _) if x == 0.0 => 0.0,
                (true, true) => roughness_to_alpha_v3(x),
                (true, false) => x.sqrt(),
            }
        };
        Ok(Vec2::new(remap(u), remap(v)))
    }

    /// `index` / `eta` of a dielectric (default 1.5): one positive number, or a named spectrum
    /// (glasses approximated by 1.5, warned).
    fn index_of_refraction(&mut self, p: &ParamList, what: &str, loc: &str) -> Result<f32, String> {
        let Some(param) = p.get("eta").or_else(|| p.get("index")) else { return Ok(1.5) };
        let eta = match &param.value {
            crate::scene::ParamValue::Numbers(v) if param.ty == "spectrum" && v.len() >= 2 => {
                let values: Vec<f64> = v.chunks_exact(2).map(|c| c[1]).collect();
                values.iter().sum::<f64>() / values.len() as f64
            }
            crate::scene::ParamValue::Numbers(v) if v.len() == 1 => v[0],
            crate::scene::ParamValue::Strings(s) => {
                let name = crate::scene::clip(s.first().map_or(&b""[..], |s| s.as_bytes()));
                self.scene
                    .warnings
                    .push(format!("{loc}: {what}: spectrum \"{name}\" for \"{}\" approximated by 1.5", param.name));
                1.5
            }
            _ => return Err(format!("{what}: \"{} {}\" needs one number", param.ty, param.name)),
        };
        if !(eta > 0.0 && eta.is_finite()) {
            return Err(format!("{what}: \"{}\" {eta} must be positive", param.name));
        }
        Ok(eta as f32)
    }

    /// A conductor's `eta` or `k`: a colour, or a named metal spectrum approximated by RGB
    /// constants (warned); `default` when absent. Negative values are an error.
    fn spectrum(&mut self, p: &ParamList, name: &str, default: Vec3, what: &str, loc: &str) -> Result<Vec3, String> {
        let Some(param) = p.get(name) else { return Ok(default) };
        if let crate::scene::ParamValue::Strings(s) = &param.value {
            if param.ty == "spectrum" {
                let shown = crate::scene::clip(s.first().map_or(&b""[..], |s| s.as_bytes()));
                let c = named_metal(s.first().map_or("", |s| s.as_str()));
                let note = if c.is_some() { "approximated by RGB constants" } else { "unknown; using copper" };
                self.scene.warnings.push(format!("{loc}: {what}: spectrum \"{shown}\" {note}"));
                let (eta, k) = c.unwrap_or(COPPER);
                return Ok(if name == "k" { k } else { eta });
            }
        }
        let mut cx = self.cx(loc);
        let c = color(p, name, &mut cx).unwrap_or(default);
        if c.min_element() < 0.0 || !c.is_finite() {
            return Err(format!("{what}: \"{name}\" ({}, {}, {}) must be non-negative", c.x, c.y, c.z));
        }
        Ok(c)
    }

    /// `Texture "name" "spectrum"|"float" "class"`: constant, imagemap, scale, mix, 2D
    /// checkerboard, with pbrt's uv mapping parameters. Other classes and mappings are warned
    /// about and read as 0.5 grey (or their closest supported form). An image that cannot be
    /// read is an error. `dir` resolves relative file names.
    pub(super) fn texture(
        &mut self,
        class: &str,
        grey: bool,
        p: &ParamList,
        loc: &str,
        dir: &std::path::Path,
    ) -> Result<Texture, String> {
        let what = format!("Texture \"{}\"", crate::scene::clip(class.as_bytes()));
        use Want::*;
        const MAPPING: [(&str, Want); 5] =
            [("mapping", Str), ("uscale", Num), ("vscale", Num), ("udelta", Num), ("vdelta", Num)];
        let spec: Vec<(&str, Want)> = match class {
            "constant" => vec![("value", Color)],
            "scale" => vec![("tex1", Color), ("tex2", Color), ("tex", Color), ("scale", Color)],
            "mix" => vec![("tex1", Color), ("tex2", Color), ("amount", Color)],
            "checkerboard" => {
                let mut v = vec![("tex1", Color), ("tex2", Color), ("dimension", Num), ("aamode", Str)];
                v.extend(MAPPING);
                v
            }
            "imagemap" => {
                let mut v = vec![
                    ("filename", Str),
                    ("scale", Num),
                    ("invert", Bool),
                    ("gamma", Bool),
                    ("encoding", Str),
                    ("wrap", Str),
                    ("filter", Str),
                    ("trilinear", Bool),
                    ("maxanisotropy", Num),
                ];
                v.extend(MAPPING);
                v
            }
            _ => {
                self.scene.warnings.push(format!("{loc}: {what} not supported; using 0.5 grey"));
                return Ok(Texture::Constant(Vec3::splat(0.5)));
            }
        };
        params::check(p, &spec, &what, loc, &mut self.scene.warnings)?;
        let mapping = self.uv_mapping(p, &what, loc);
        let mut cx = self.cx(loc);
        let mut get = |name: &str, d: f32| texture_param(p, name, &mut cx).unwrap_or(Texture::Constant(Vec3::splat(d)));
        Ok(match class {
            "constant" => get("value", 1.0),
            "scale" if p.get("tex1").is_some() || p.get("tex2").is_some() => {
                product(get("tex1", 1.0), get("tex2", 1.0))
            }
            "scale" => product(get("tex", 1.0), get("scale", 1.0)),
            "mix" => {
                let (a, b, amount) = (get("tex1", 0.0), get("tex2", 1.0), get("amount", 0.5));
                match (a.constant(), b.constant(), amount.constant()) {
                    (Some(a), Some(b), Some(t)) => Texture::Constant(a.lerp(b, t.x)),
                    _ => Texture::Mix { tex1: Box::new(a), tex2: Box::new(b), amount: Box::new(amount) },
                }
            }
            "checkerboard" => {
                let (tex1, tex2) = (get("tex1", 1.0), get("tex2", 0.0));
                if p.float("dimension").is_some_and(|d| d != 2.0) {
                    self.scene.warnings.push(format!("{loc}: {what}: only the 2D checkerboard is supported; using it"));
                }
                Texture::Checkerboard { mapping, tex1: Box::new(tex1), tex2: Box::new(tex2) }
            }
            _ => {
                let Some(name) = p.string("filename") else {
                    return Err(format!("{what}: \"string filename\" expected"));
                };
                let shown = crate::scene::clip(name.as_bytes());
                // pbrt-v3: "bool gamma" (default on for 8-bit formats); v4: "string encoding".
                let encoding = match (p.string("encoding"), p.bool("gamma")) {
                    (Some(e), _) => crate::texture::Encoding::parse(e).ok_or_else(|| {
                        format!(
                            "{what}: encoding \"{}\": sRGB, linear or \"gamma G\" expected",
                            crate::scene::clip(e.as_bytes())
                        )
                    })?,
                    (None, Some(false)) => crate::texture::Encoding::Linear,
                    _ => crate::texture::Encoding::Srgb,
                };
                if let Some(w) = p.string("wrap").filter(|w| *w != "repeat") {
                    let w = crate::scene::clip(w.as_bytes());
                    self.scene.warnings.push(format!("{loc}: {what}: wrap \"{w}\" not supported; using repeat"));
                }
                let image = self.image(dir, name, encoding).map_err(|e| format!("{what} \"{shown}\": {e}"))?;
                Texture::Image {
                    image,
                    mapping,
                    scale: p.float("scale").unwrap_or(1.0) as f32,
                    invert: p.bool("invert").unwrap_or(false),
                    grey,
                }
            }
        })
    }

    /// pbrt's uv mapping parameters; other mappings (spherical, cylindrical, planar) are
    /// warned about and read as uv.
    fn uv_mapping(&mut self, p: &ParamList, what: &str, loc: &str) -> UvMapping {
        if let Some(m) = p.string("mapping").filter(|m| *m != "uv") {
            let m = crate::scene::clip(m.as_bytes());
            self.scene.warnings.push(format!("{loc}: {what}: mapping \"{m}\" not supported; using uv"));
        }
        let f = |n: &str, d: f64| p.float(n).unwrap_or(d) as f32;
        UvMapping { su: f("uscale", 1.0), sv: f("vscale", 1.0), du: f("udelta", 0.0), dv: f("vdelta", 0.0) }
    }

    /// Reads an image once per (file, encoding); later textures share it.
    fn image(
        &mut self,
        dir: &std::path::Path,
        name: &str,
        encoding: crate::texture::Encoding,
    ) -> Result<Arc<Image>, String> {
        if !self.files {
            return Err("file access is disabled".into());
        }
        let path = dir.join(name);
        let key = (path.clone(), format!("{encoding:?}"));
        if let Some(img) = self.images.get(&key) {
            return Ok(img.clone());
        }
        self.scene.inputs.push(path.clone());
        let img = Arc::new(Image::read(&path, encoding).map_err(|e| match e {
            crate::texture::ImageError::Read { message, .. } => message,
        })?);
        self.images.insert(key, img.clone());
        Ok(img)
    }

    /// `LightSource`: point, spot, distant, infinite; positions and directions through the CTM.
    /// Negative intensities and parameters of the wrong type are errors.
    pub(super) fn light(&mut self, kind: &str, p: &ParamList, loc: &str) -> Result<(), String> {
        let ctm = self.gs.ctm;
        let what = format!("LightSource \"{}\"", crate::scene::clip(kind.as_bytes()));
        let mut cx = self.cx(loc);
        let scale = non_negative(color(p, "scale", &mut cx).unwrap_or(Vec3::ONE), &what, "scale")?;
        let emitted = |cx: &mut ColorCtx, name: &str| -> Result<Vec3, String> {
            Ok(non_negative(color(p, name, cx).unwrap_or(Vec3::ONE), &what, name)? * scale)
        };
        let point = |name: &str, d: Vec3| -> Result<Vec3, String> {
            match p.numbers(name) {
                None => Ok(d),
                Some(v) if v.len() == 3 => Ok(super::v3(v)),
                Some(v) => Err(format!("{what}: \"point3 {name}\" needs 3 numbers, found {}", v.len())),
            }
        };
        let (from, to) = (point("from", Vec3::ZERO)?, point("to", Vec3::Z)?);
        use Want::*;
        let light = match kind {
            "point" => {
                let i = emitted(&mut cx, "I")?;
                params::check(p, &[("I", Color), ("from", Nums), ("scale", Color)], &what, loc, cx.warnings)?;
                LightDesc::Point { position: ctm.transform_point3(from), intensity: i }
            }
            "spot" => {
                let i = emitted(&mut cx, "I")?;
                params::check(
                    p,
                    &[
                        ("I", Color),
                        ("from", Nums),
                        ("to", Nums),
                        ("scale", Color),
                        ("coneangle", Num),
                        ("conedeltaangle", Num),
                    ],
                    &what,
                    loc,
                    cx.warnings,
                )?;
                let cone = p.float("coneangle").unwrap_or(30.0);
                let delta = p.float("conedeltaangle").unwrap_or(5.0);
                if !(cone > 0.0 && cone <= 180.0) {
                    return Err(format!("{what}: coneangle {cone} must be in (0, 180] degrees"));
                }
                if from == to {
                    return Err(format!("{what}: \"from\" and \"to\" are the same point; no direction"));
                }
                LightDesc::Spot {
                    position: ctm.transform_point3(from),
                    direction: ctm.transform_vector3(to - from).normalize_or(Vec3::Z),
                    intensity: i,
                    cos_total: cone.to_radians().cos() as f32,
                    cos_falloff_start: (cone - delta).to_radians().cos() as f32,
                    falloff: SpotFalloff::Quartic,
                }
            }
            "distant" => {
                let l = emitted(&mut cx, "L")?;
                params::check(
                    p,
                    &[("L", Color), ("from", Nums), ("to", Nums), ("scale", Color)],
                    &what,
                    loc,
                    cx.warnings,
                )?;
                if from == to {
                    return Err(format!("{what}: \"from\" and \"to\" are the same point; no direction"));
                }
                LightDesc::Distant { direction: ctm.transform_vector3(to - from).normalize_or(Vec3::Z), irradiance: l }
            }
            "infinite" => {
                let l = emitted(&mut cx, "L")?;
                params::check(
                    p,
                    &[
                        ("L", Color),
                        ("scale", Color),
                        ("mapname", Str),
                        ("filename", Str),
                        ("samples", Num),
                        ("nsamples", Num),
                    ],
                    &what,
                    loc,
                    cx.warnings,
                )?;
                match p.string("mapname").or_else(|| p.string("filename")) {
                    Some(map) => self.environment_map(map, l, loc)?,
                    None => LightDesc::Infinite { radiance: l },
                }
            }
            _ => {
                cx.warnings.push(format!("{loc}: {what} not supported, ignored"));
                return Ok(());
            }
        };
        self.scene.lights.push(light);
        Ok(())
    }

    /// An `infinite` light's map (linear for float formats, sRGB-decoded for 8-bit ones, as
    /// pbrt reads them), times `l`, oriented by the CTM: 2:1 lat-long (pbrt-v3) or square
    /// equal-area (pbrt-v4).
    fn environment_map(&mut self, map: &str, l: Vec3, loc: &str) -> Result<LightDesc, String> {
        let shown = crate::scene::clip(map.as_bytes());
        let dir = self.file_dir.clone();
        let image = self
            .image(&dir, map, crate::texture::Encoding::Srgb)
            .map_err(|e| format!("LightSource \"infinite\": map \"{shown}\": {e}"))?;
        let layout = crate::environment::MapLayout::of(&image);
        if layout == crate::environment::MapLayout::EqualArea && !self.v4 {
            self.scene.warnings.push(format!(
                "{loc}: infinite light map \"{shown}\" is square: read in pbrt-v4's equal-area layout (pbrt-v3 \
                 lat-long maps are 2:1)"
            ));
        }
        Ok(LightDesc::InfiniteMap {
            filename: map.to_string(),
            image,
            layout,
            scale: l,
            world_from_light: Mat3::from_mat4(self.gs.ctm),
        })
    }

    /// `AreaLightSource "diffuse"` (v2 `"area"`): emission for the shapes that follow, with its
    /// light samples per camera sample (`nsamples`).
    pub(super) fn area_light(&mut self, kind: &str, p: &ParamList, loc: &str) -> Result<(), String> {
        let what = format!("AreaLightSource \"{}\"", crate::scene::clip(kind.as_bytes()));
        if kind != "diffuse" && kind != "area" {
            self.scene.warnings.push(format!("{loc}: {what} not supported, ignored"));
            self.gs.area = None;
            return Ok(());
        }
        let mut cx = self.cx(loc);
        let scale = non_negative(color(p, "scale", &mut cx).unwrap_or(Vec3::ONE), &what, "scale")?;
        let radiance = non_negative(color(p, "L", &mut cx).unwrap_or(Vec3::ONE), &what, "L")? * scale;
        use Want::*;
        let spec = [("L", Color), ("twosided", Bool), ("scale", Color), ("nsamples", Num), ("samples", Num)];
        params::check(p, &spec, &what, loc, cx.warnings)?;
        // pbrt-v3 reads `nsamples`, pbrt-v2 `samples`: light samples per camera sample.
        let samples = p.float("nsamples").or_else(|| p.float("samples")).unwrap_or(1.0);
        if !(1.0..=MAX_LIGHT_SAMPLES as f64).contains(&samples) || samples.fract() != 0.0 {
            return Err(format!("{what}: nsamples {samples} must be a whole number in [1, {MAX_LIGHT_SAMPLES}]"));
        }
        let two_sided = p.bool("twosided").unwrap_or(false);
        self.gs.area = Some(AreaEmission { radiance, two_sided, samples: samples as u32 });
        Ok(())
    }

    /// `Shape`: meshes and quadrics, moved to world space (or the object's space) by the CTM.
    pub(super) fn shape(&mut self, kind: &str, p: &ParamList, f: &FileCtx, line: u32) -> Result<(), SceneError> {
        let loc = f.loc(line);
        let ctm = self.gs.ctm;
        let flip = self.gs.reverse ^ transform::swaps_handedness(&ctm);
        let what = format!("Shape \"{}\"", crate::scene::clip(kind.as_bytes()));
        let err = |m: String| f.err(line, m);
        use Want::*;
        let spec: &[(&str, Want)] = match kind {
            "trianglemesh" | "loopsubdiv" | "bilinearmesh" => &[
                ("P", Nums),
                ("indices", Nums),
                ("N", Nums),
                ("uv", Nums),
                ("st", Nums),
                ("S", Nums),
                ("levels", Num),
                ("alpha", Any),
                ("shadowalpha", Any),
                ("faceIndices", Nums),
                ("facenormals", Bool),
                ("creaseangle", Num),
            ],
            "plymesh" => &[
                ("filename", Str),
                ("alpha", Any),
                ("shadowalpha", Any),
                ("displacement", Any),
                ("edgelength", Num),
                ("facenormals", Bool),
                ("creaseangle", Num),
            ],
            "sphere" | "cylinder" => &[("radius", Num), ("zmin", Num), ("zmax", Num), ("phimax", Num)],
            "disk" => &[("height", Num), ("radius", Num), ("innerradius", Num), ("phimax", Num)],
            _ => {
                self.scene.warnings.push(format!("{loc}: {what} not supported, skipped"));
                return Ok(());
            }
        };
        params::check(p, spec, &what, &loc, &mut self.scene.warnings).map_err(err)?;
        let det = Mat3::from_mat4(ctm).determinant();
        if det == 0.0 || !det.is_finite() {
            self.scene.warnings.push(format!(
                "{loc}: {what}: the current transform is singular (e.g. Scale 0 0 0); the shape is flat or empty, skipped"
            ));
            return Ok(());
        }
        let phimax = p.float("phimax").unwrap_or(360.0);
        if matches!(kind, "sphere" | "disk" | "cylinder") && phimax <= 0.0 {
            self.scene.warnings.push(format!("{loc}: {what}: phimax {phimax} <= 0 leaves nothing, skipped"));
            return Ok(());
        }
        let radius = p.float("radius").unwrap_or(1.0);
        if matches!(kind, "sphere" | "disk" | "cylinder") {
            if radius < 0.0 {
                return Err(err(format!("{what}: radius {radius} is negative")));
            }
            if radius == 0.0 {
                self.scene.warnings.push(format!("{loc}: {what}: radius 0 leaves nothing, skipped"));
                return Ok(());
            }
        }
        let geometry = match kind {
            "trianglemesh" | "loopsubdiv" | "bilinearmesh" => {
                if kind == "loopsubdiv" {
                    self.scene.warnings.push(format!("{loc}: loopsubdiv: rendering the control mesh unsubdivided"));
                }
                let Some(mesh) = inline_mesh(p, kind == "bilinearmesh", f, line)? else {
                    self.scene.warnings.push(format!("{loc}: {kind} without \"indices\" (and not 3 vertices) skipped"));
                    return Ok(());
                };
                Geometry::Triangles(self.with_normals(to_world(mesh, &ctm, flip), p, &what).map_err(err)?)
            }
            "plymesh" => {
                let Some(name) = p.string("filename") else {
                    return Err(f.err(line, "plymesh: \"string filename\" expected"));
                };
                let shown = crate::scene::clip(name.as_bytes());
                if !self.files {
                    return Err(err(format!("plymesh \"{shown}\": file access is disabled")));
                }
                let path = f.dir.join(name);
                self.scene.inputs.push(path.clone());
                let (mesh, notes) = crate::scene::ply::load_with_warnings(&path)
                    .map_err(|e| err(format!("plymesh \"{shown}\": {}", e.cause())))?;
                self.scene.warnings.extend(notes.into_iter().map(|n| format!("{loc}: {n}")));
                if mesh.indices.is_empty() {
                    self.scene.warnings.push(format!("{loc}: plymesh \"{shown}\" has no triangles, skipped"));
                    return Ok(());
                }
                Geometry::Triangles(self.with_normals(to_world(mesh, &ctm, flip), p, &what).map_err(err)?)
            }
            "sphere" => {
                let r = radius;
                let (zmin, zmax, phimax) =
                    (p.float("zmin").unwrap_or(-r), p.float("zmax").unwrap_or(r), p.float("phimax").unwrap_or(360.0));
                let full = zmin <= -r.abs() && zmax >= r.abs() && phimax >= 360.0;
                match similarity_scale(&ctm) {
                    Some(s) if full => Geometry::Sphere {
                        center: ctm.transform_point3(Vec3::ZERO),
                        radius: (r.abs() as f32) * s,
                        flip_orientation: flip,
                    },
                    _ => Geometry::Triangles(to_world(tessellate::sphere(r, zmin, zmax, phimax), &ctm, flip)),
                }
            }
            "disk" => {
                let inner = p.float("innerradius").unwrap_or(0.0);
                if inner < 0.0 || inner >= radius {
                    return Err(err(format!("{what}: innerradius {inner} must be >= 0 and below the radius {radius}")));
                }
                let m = tessellate::disk(p.float("height").unwrap_or(0.0), radius, inner, phimax);
                Geometry::Triangles(to_world(m, &ctm, flip))
            }
            _ => {
                let (zmin, zmax) = (p.float("zmin").unwrap_or(-1.0), p.float("zmax").unwrap_or(1.0));
                if zmin == zmax {
                    self.scene.warnings.push(format!("{loc}: {what}: zmin = zmax = {zmin} leaves nothing, skipped"));
                    return Ok(());
                }
                let m = tessellate::cylinder(radius, zmin, zmax, phimax);
                Geometry::Triangles(to_world(m, &ctm, flip))
            }
        };
        let area = match &geometry {
            Geometry::Triangles(m) => crate::scene::mesh_area(m),
            Geometry::Sphere { radius, .. } => *radius,
        };
        if area == 0.0 {
            let n = match &geometry {
                Geometry::Triangles(m) => m.indices.len(),
                Geometry::Sphere { .. } => 0,
            };
            let light = if self.gs.area.is_some() { " (an area light: it emits nothing)" } else { "" };
            self.scene.warnings.push(format!("{loc}: {what}: zero area, all {n} triangles degenerate{light}"));
        }
        let shape = Shape { geometry, material: self.gs.material, emission: self.gs.area };
        match &mut self.object {
            Some(o) => o.shapes.push(shape),
            None => self.scene.shapes.push(shape),
        }
        Ok(())
    }
}

impl Loader {
    /// Computed vertex normals for a loaded mesh without any (`crate::scene::normals`), as the
    /// scene's options say unless the shape overrides them: `"bool facenormals" [true]` keeps
    /// face normals, `"float creaseangle" [deg]` sets the crease angle.
    fn with_normals(&mut self, mut mesh: TriangleMesh, p: &ParamList, what: &str) -> Result<TriangleMesh, String> {
        use crate::scene::normals::{self, NormalMode};
        let mut opts = self.scene.normal_options;
        match p.bool("facenormals") {
            Some(true) => opts.mode = NormalMode::Face,
            Some(false) => opts.mode = NormalMode::Smooth,
            None => {}
        }
        if let Some(deg) = p.float("creaseangle") {
            opts.crease_degrees = deg as f32;
            opts.check().map_err(|e| format!("{what}: \"float creaseangle\": {e}"))?;
        }
        if normals::complete(&mut mesh, &opts) {
            self.scene.computed_normals += 1;
        }
        Ok(mesh)
    }
}

/// A parameter as a texture: a `"texture name"` reference (an unknown name warns, 0.5), else
/// its colour as a constant. `None` when the parameter is absent.
fn texture_param(p: &ParamList, name: &str, cx: &mut ColorCtx) -> Option<Texture> {
    let param = p.get(name)?;
    match (&param.ty[..], &param.value) {
        ("texture", crate::scene::ParamValue::Strings(s)) if !s.is_empty() => match cx.textures.get(&s[0]) {
            Some(t) => Some(t.clone()),
            None => {
                let loc = cx.location;
                cx.warnings.push(format!("{loc}: unknown texture \"{}\" for \"{name}\"; using 0.5", s[0]));
                Some(Texture::Constant(Vec3::splat(0.5)))
            }
        },
        _ => color(p, name, cx).map(Texture::Constant),
    }
}

/// The product of two textures (a constant when both are).
fn product(a: Texture, b: Texture) -> Texture {
    match (a.constant(), b.constant()) {
        (Some(x), Some(y)) => Texture::Constant(x * y),
        _ => Texture::Scale(Box::new(a), Box::new(b)),
    }
}

/// (1 − amount)·a + amount·b; constants blend as before textures existed (`lerp`).
fn blend(a: Texture, b: Texture, amount: f32) -> Texture {
    match (a.constant(), b.constant()) {
        (Some(x), Some(y)) => Texture::Constant(x.lerp(y, amount)),
        _ => Texture::Mix {
            tex1: Box::new(a),
            tex2: Box::new(b),
            amount: Box::new(Texture::Constant(Vec3::splat(amount))),
        },
    }
}

/// The uniform scale of a similarity transform (rotation × uniform scale × translation), or
/// `None` when it shears or scales unevenly (then a sphere must be tessellated).
fn similarity_scale(m: &Mat4) -> Option<f32> {
    let a = Mat3::from_mat4(*m);
    let (c0, c1, c2) = (a.x_axis, a.y_axis, a.z_axis);
    let (l0, l1, l2) = (c0.length(), c1.length(), c2.length());
    let tol = 1e-4 * l0 * l0;
    let even = (l0 * l0 - l1 * l1).abs() <= tol && (l0 * l0 - l2 * l2).abs() <= tol;
    let orthogonal = c0.dot(c1).abs() <= tol && c0.dot(c2).abs() <= tol && c1.dot(c2).abs() <= tol;
    (l0 > 0.0 && even && orthogonal).then_some(l0)
}

/// Builds an object-space mesh from `P`, `indices` (optional for exactly 3 vertices) and `N`.
/// `quads` reads v4 bilinear patches (4 indices each: p00 p10 p01 p11) as two triangles.
fn inline_mesh(p: &ParamList, quads: bool, f: &FileCtx, line: u32) -> Result<Option<TriangleMesh>, SceneError> {
    let pos = p.numbers("P").ok_or_else(|| f.err(line, "a mesh needs \"point P\""))?;
    if pos.len() % 3 != 0 {
        return Err(f.err(line, format!("\"point P\" needs a multiple of 3 numbers, found {}", pos.len())));
    }
    let positions: Vec<Vec3> = pos.chunks_exact(3).map(super::v3).collect();
    let nv = positions.len();
    let raw: Vec<f64> = match p.numbers("indices") {
        Some(i) => i.to_vec(),
        None if nv == 3 && !quads => vec![0.0, 1.0, 2.0],
        None if nv == 4 && quads => vec![0.0, 1.0, 2.0, 3.0],
        None => return Ok(None),
    };
    let per = if quads { 4 } else { 3 };
    if raw.len() % per != 0 {
        return Err(f.err(line, format!("\"integer indices\" needs a multiple of {per} values, found {}", raw.len())));
    }
    let mut idx = Vec::with_capacity(raw.len());
    for &i in &raw {
        if i < 0.0 || i >= nv as f64 || i.fract() != 0.0 {
            return Err(f.err(line, format!("vertex index {i} out of range (0..{nv})")));
        }
        idx.push(i as u32);
    }
    let indices = if quads {
        idx.chunks_exact(4).flat_map(|q| [[q[0], q[1], q[3]], [q[0], q[3], q[2]]]).collect()
    } else {
        idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
    };
    let normals = match p.numbers("N") {
        Some(n) if n.len() == pos.len() => Some(n.chunks_exact(3).map(super::v3).collect()),
        Some(n) => {
            return Err(
                f.err(line, format!("\"normal N\" needs {} numbers (one per vertex), found {}", pos.len(), n.len()))
            )
        }
        None => None,
    };
    // pbrt-v3 "float uv" / "point2 uv", older "st".
    let uvs = match p.numbers("uv").or_else(|| p.numbers("st")) {
        Some(t) if t.len() == 2 * nv => Some(t.chunks_exact(2).map(|c| Vec2::new(c[0] as f32, c[1] as f32)).collect()),
        Some(t) => {
            return Err(f.err(line, format!("\"uv\" needs {} numbers (two per vertex), found {}", 2 * nv, t.len())))
        }
        None => None,
    };
    Ok(Some(TriangleMesh { positions, indices, normals, uvs, flip_orientation: false }))
}

/// Moves an object-space mesh by `m` (normals by its inverse transpose) and sets its orientation.
fn to_world(mut mesh: TriangleMesh, m: &Mat4, flip: bool) -> TriangleMesh {
    if *m != Mat4::IDENTITY {
        for v in &mut mesh.positions {
            *v = m.transform_point3(*v);
        }
        if let Some(ns) = &mut mesh.normals {
            let nm = Mat3::from_mat4(*m).inverse().transpose();
            for n in ns.iter_mut() {
                *n = (nm * *n).normalize_or_zero();
            }
        }
    }
    mesh.flip_orientation ^= flip;
    mesh
}
