//! Materials: each pbrt material kind to a diffuse reflectance (a texture) and a [`Bsdf`], with
//! its parameters checked (`params::check`) and approximations warned about once.
use super::params::{self, color, non_negative, Want};
use super::textures::{blend, texture_param};
use super::SceneBuilder;
use crate::bsdf::{roughness_to_alpha_v3, Bsdf, SMOOTH_ALPHA};
use crate::scene::entity::ParamSet;
use crate::scene::Material;
use crate::texture::Texture;
use glam::{Vec2, Vec3};

/// Copper's (η, κ) at the red, green and blue primaries (≈ 650, 550, 450 nm; Palik's data as
/// tabulated in pbrt's `metal-Cu-*` spectra): pbrt's default conductor.
pub const COPPER: (Vec3, Vec3) = (Vec3::new(0.200, 0.924, 1.102), Vec3::new(3.912, 2.452, 2.142));

/// RGB approximations of pbrt's named metal spectra (`metal-Cu-eta`, `metal-Au-k`, ...).
pub fn named_metal(name: &str) -> Option<(Vec3, Vec3)> {
    let metal = name.strip_prefix("metal-")?.split('-').next()?;
    Some(match metal {
        "Cu" => COPPER,
        "Au" => (Vec3::new(0.143, 0.374, 1.442), Vec3::new(3.983, 2.385, 1.603)),
        "Ag" => (Vec3::new(0.155, 0.117, 0.138), Vec3::new(4.828, 3.122, 2.147)),
        "Al" => (Vec3::new(1.657, 0.880, 0.521), Vec3::new(9.224, 6.270, 4.837)),
        _ => return None,
    })
}

/// The roughness parameters of the microfacet materials.
const ROUGHNESS: [(&str, Want); 4] =
    [("roughness", Want::Num), ("uroughness", Want::Num), ("vroughness", Want::Num), ("remaproughness", Want::Bool)];

/// The material being built: its type, parameters, name for messages and location.
struct MaterialCx<'a> {
    kind: &'a str,
    p: &'a ParamSet,
    what: &'a str,
    loc: &'a str,
}

impl SceneBuilder {
    /// A warning given once per material type.
    fn warn_once(&mut self, kind: &str, loc: &str, msg: &str) {
        if self.warned.insert(kind.to_string()) {
            self.scene.warnings.push(format!("{loc}: material \"{kind}\" {msg}"));
        }
    }

    fn named_reflectance(&mut self, p: &ParamSet, name: &str, loc: &str) -> Texture {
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
    pub(super) fn make_material(&mut self, kind: &str, p: &ParamSet, loc: &str) -> Result<Material, String> {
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
        let m = MaterialCx { kind, p, what: &what, loc };
        match kind {
            "matte" | "diffuse" => {
                self.check_material(&m, &[("Kd", Want::Color), ("reflectance", Want::Color), ("sigma", Want::Num)])?;
                if p.float("sigma").is_some_and(|s| s != 0.0) {
                    self.note_once(
                        "matte-sigma",
                        format!("{loc}: {what}: Oren–Nayar \"sigma\" not supported; Lambertian"),
                    );
                }
                Ok(self.lambertian(&m))
            }
            "mirror" => {
                self.check_material(&m, &[("Kr", Want::Color)])?;
                let r = self.unit_colour(p, "Kr", 0.9, &what, loc)?;
                Ok(Material {
                    kind: kind.into(),
                    reflectance: Texture::Constant(Vec3::ZERO),
                    bsdf: Bsdf::Mirror { reflectance: r },
                })
            }
            "gltf-metal" | "gltf-dielectric" | "gltf-diffuse" => self.metallic_roughness(&m),
            "glass" | "dielectric" | "thindielectric" => self.dielectric(&m),
            "metal" | "conductor" | "coatedconductor" => self.conductor(&m),
            "plastic" | "substrate" | "uber" | "coateddiffuse" => self.plastic(&m),
            "translucent" | "diffusetransmission" => {
                self.warn_once(kind, loc, "approximated as Lambertian (its diffuse colour, or a default)");
                Ok(self.lambertian(&m))
            }
            "" | "none" | "interface" => {
                let mut cx = self.cx(loc);
                let r = texture_param(p, "Kd", &mut cx).unwrap_or(Texture::Constant(Vec3::ZERO));
                Ok(Material { kind: kind.into(), reflectance: r, bsdf: Bsdf::Diffuse })
            }
            "mix" => Ok(self.mix(&m)),
            _ => {
                self.warn_once(kind, loc, "not supported; using matte 0.5");
                Ok(Material {
                    kind: kind.into(),
                    reflectance: Texture::Constant(Vec3::splat(0.5)),
                    bsdf: Bsdf::Diffuse,
                })
            }
        }
    }

    /// [`params::check`] with the parameters every material may carry (read elsewhere, or
    /// deliberately not at all) added to `extra`.
    fn check_material(&mut self, m: &MaterialCx, extra: &[(&str, Want)]) -> Result<(), String> {
        const COMMON: [(&str, Want); 4] =
            [("type", Want::Str), ("bumpmap", Want::Any), ("displacement", Want::Any), ("normalmap", Want::Any)];
        let spec: Vec<(&str, Want)> = COMMON.iter().chain(extra).copied().collect();
        params::check(m.p, &spec, m.what, m.loc, &mut self.scene.warnings)?;
        if let Some(key) = ["bumpmap", "displacement", "normalmap"].into_iter().find(|k| m.p.located(k).is_some()) {
            self.note_once(
                "bump",
                format!("{}: {}: \"{key}\": bump and normal maps are not applied (shading normals as the mesh gives them; warned once)", m.loc, m.what),
            );
        }
        Ok(())
    }

    /// A Lambertian material: `Kd` / `reflectance`, else 0.5 for matte and diffuse, 0.25 for
    /// the kinds approximated by it.
    fn lambertian(&mut self, m: &MaterialCx) -> Material {
        let default = if matches!(m.kind, "matte" | "diffuse") { 0.5 } else { 0.25 };
        let mut cx = self.cx(m.loc);
        let r = texture_param(m.p, "Kd", &mut cx)
            .or_else(|| texture_param(m.p, "reflectance", &mut cx))
            .unwrap_or(Texture::Constant(Vec3::splat(default)));
        Material { kind: m.kind.into(), reflectance: r, bsdf: Bsdf::Diffuse }
    }

    /// irrgrad's metallic-roughness kinds (glTF materials, translated by their parser):
    /// `gltf-metal` is a conductor from an artist's `"rgb reflectance"`, `gltf-dielectric` a
    /// plastic (`Kd`, `Ks`, `eta`), `gltf-diffuse` a Lambertian `Kd`; each keeps its kind as
    /// its name. Roughness is given as GGX α (`"bool remaproughness" false`).
    fn metallic_roughness(&mut self, m: &MaterialCx) -> Result<Material, String> {
        match m.kind {
            "gltf-metal" => self.conductor(m),
            "gltf-dielectric" => {
                let plastic = MaterialCx { kind: "plastic", p: m.p, what: m.what, loc: m.loc };
                Ok(Material { kind: m.kind.into(), ..self.plastic(&plastic)? })
            }
            _ => {
                self.check_material(m, &[("Kd", Want::Color)])?;
                Ok(self.lambertian(m))
            }
        }
    }

    /// `glass`, `dielectric`, `thindielectric` (approximated as a smooth dielectric).
    fn dielectric(&mut self, m: &MaterialCx) -> Result<Material, String> {
        let (kind, p, what, loc) = (m.kind, m.p, m.what, m.loc);
        let mut spec = vec![("Kr", Want::Color), ("Kt", Want::Color), ("index", Want::Any), ("eta", Want::Any)];
        spec.extend(ROUGHNESS);
        self.check_material(m, &spec)?;
        if kind == "thindielectric" {
            self.warn_once(kind, loc, "approximated as a smooth dielectric (refracting)");
        }
        let eta = self.index_of_refraction(p, what, loc)?;
        let alpha = self.alpha(p, kind == "glass", 0.0, what)?;
        if alpha.max_element() >= SMOOTH_ALPHA {
            self.note_once("rough-dielectric", format!("{loc}: {what}: roughness not supported; rendered smooth"));
        }
        let reflect = self.unit_colour(p, "Kr", 1.0, what, loc)?;
        let transmit = self.unit_colour(p, "Kt", 1.0, what, loc)?;
        let bsdf = Bsdf::Dielectric { eta, reflect, transmit };
        Ok(Material { kind: kind.into(), reflectance: Texture::Constant(Vec3::ZERO), bsdf })
    }

    /// `metal`, `conductor`, `coatedconductor` (its conductor without the coat).
    fn conductor(&mut self, m: &MaterialCx) -> Result<Material, String> {
        let (kind, p, what, loc) = (m.kind, m.p, m.what, m.loc);
        let mut spec = vec![("eta", Want::Any), ("k", Want::Any), ("reflectance", Want::Color)];
        spec.extend(ROUGHNESS);
        if kind == "coatedconductor" {
            self.warn_once(kind, loc, "approximated as its conductor without the coat");
            spec.extend([
                ("conductor.eta", Want::Any),
                ("conductor.k", Want::Any),
                ("conductor.roughness", Want::Num),
                ("interface.roughness", Want::Num),
                ("interface.eta", Want::Any),
                ("thickness", Want::Num),
            ]);
        }
        self.check_material(m, &spec)?;
        let alpha = self.alpha(p, kind == "metal", if kind == "metal" { 0.01 } else { 0.0 }, what)?;
        let (eta, k) = if p.get("reflectance").is_some() && p.get("eta").is_none() {
            // pbrt-v4: an artist's reflectance r as η = 1, κ = 2√r / √(1 − r).
            let r = self.unit_colour(p, "reflectance", 0.5, what, loc)?.min(Vec3::splat(0.9999));
            (Vec3::ONE, 2.0 * r.powf(0.5) / (Vec3::ONE - r).powf(0.5))
        } else {
            let eta = self.spectrum(p, "eta", COPPER.0, what, loc)?;
            (eta, self.spectrum(p, "k", COPPER.1, what, loc)?)
        };
        Ok(Material {
            kind: kind.into(),
            reflectance: Texture::Constant(Vec3::ZERO),
            bsdf: Bsdf::Conductor { eta, k, alpha },
        })
    }

    /// `plastic`, and `substrate`, `uber`, `coateddiffuse` approximated by it (a diffuse base
    /// plus a GGX coat).
    fn plastic(&mut self, m: &MaterialCx) -> Result<Material, String> {
        let (kind, p, what, loc) = (m.kind, m.p, m.what, m.loc);
        use Want::*;
        let mut spec = vec![("Kd", Color), ("Ks", Color), ("reflectance", Color), ("eta", Any), ("index", Any)];
        spec.extend(ROUGHNESS);
        match kind {
            "uber" => spec.extend([("Kr", Color), ("Kt", Color), ("opacity", Color)]),
            "coateddiffuse" => {
                spec.extend([("thickness", Num), ("albedo", Color), ("g", Num), ("maxdepth", Num), ("nsamples", Num)])
            }
            _ => {}
        }
        self.check_material(m, &spec)?;
        if kind != "plastic" {
            self.warn_once(kind, loc, "approximated as plastic (a diffuse base plus a GGX coat)");
        }
        if kind == "uber" {
            let mut cx = self.cx(loc);
            let mut get = |n: &str, d: f32| color(p, n, &mut cx).unwrap_or(Vec3::splat(d));
            if get("Kr", 0.0) != Vec3::ZERO || get("Kt", 0.0) != Vec3::ZERO || get("opacity", 1.0) != Vec3::ONE {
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
        let alpha = self.alpha(p, v3, default_roughness, what)?;
        let eta = self.index_of_refraction(p, what, loc)?;
        let (kd_default, ks_default) = match kind {
            "plastic" | "uber" => (0.25, 0.25),
            "substrate" => (0.5, 0.5),
            _ => (0.5, 1.0),
        };
        let specular = self.unit_colour(p, "Ks", ks_default, what, loc)?;
        let mut cx = self.cx(loc);
        let kd = texture_param(p, "Kd", &mut cx)
            .or_else(|| texture_param(p, "reflectance", &mut cx))
            .unwrap_or(Texture::Constant(Vec3::splat(kd_default)));
        if let Some(c) = kd.constant() {
            non_negative(c, what, "Kd")?;
        }
        Ok(Material { kind: kind.into(), reflectance: kd, bsdf: Bsdf::Plastic { specular, alpha, eta } })
    }

    /// `mix`: a blend of its two named materials' diffuse colours.
    fn mix(&mut self, m: &MaterialCx) -> Material {
        let (kind, p, loc) = (m.kind, m.p, m.loc);
        self.warn_once(kind, loc, "approximated as a blend of its two materials' diffuse colours");
        let amount = p.float("amount").unwrap_or(0.5) as f32;
        let r = if p.get("materials").is_some() {
            // v4: "string materials" [a b]; amount = probability of the second.
            let names: Vec<String> = match &p.get("materials").unwrap().value {
                crate::scene::ParamValue::Strings(s) => s.clone(),
                _ => Vec::new(),
            };
            let get = |l: &SceneBuilder, i: usize| {
                names
                    .get(i)
                    .and_then(|n| l.named_materials.get(n))
                    .map_or(Texture::Constant(Vec3::splat(0.5)), |&k| l.scene.materials[k].reflectance.clone())
            };
            blend(get(self, 0), get(self, 1), amount)
        } else {
            // v3: amount weights namedmaterial1.
            let (a, b) =
                (self.named_reflectance(p, "namedmaterial1", loc), self.named_reflectance(p, "namedmaterial2", loc));
            blend(b, a, amount)
        };
        Material { kind: kind.into(), reflectance: r, bsdf: Bsdf::Diffuse }
    }

    /// A colour parameter that must lie in [0, 1] (a reflectance), `default` when absent.
    fn unit_colour(&mut self, p: &ParamSet, name: &str, default: f32, what: &str, loc: &str) -> Result<Vec3, String> {
        let mut cx = self.cx(loc);
        let c = color(p, name, &mut cx).unwrap_or(Vec3::splat(default));
        if c.min_element() < 0.0 || c.max_element() > 1.0 || !c.is_finite() {
            return Err(format!("{what}: \"{name}\" ({}, {}, {}) must lie in [0, 1]", c.x, c.y, c.z));
        }
        Ok(c)
    }

    /// GGX α from `roughness` / `uroughness` / `vroughness` (default `default`) and
    /// `remaproughness` (default true): pbrt-v3's polynomial (`v3`) or pbrt-v4's √r.
    fn alpha(&mut self, p: &ParamSet, v3: bool, default: f64, what: &str) -> Result<Vec2, String> {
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
    fn index_of_refraction(&mut self, p: &ParamSet, what: &str, loc: &str) -> Result<f32, String> {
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
    fn spectrum(&mut self, p: &ParamSet, name: &str, default: Vec3, what: &str, loc: &str) -> Result<Vec3, String> {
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
}
