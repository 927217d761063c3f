//! BSDFs → irrgrad's materials, and the colours and textures they read. Each Mitsuba plugin maps
//! to the nearest [`Bsdf`] (`docs/mitsuba-format.md` has the table); approximations are warned
//! about once per plugin, unknown plugins become Lambertian 0.5 grey.
//!
//! Colours follow Mitsuba 3's RGB variants (`Properties::get_texture`): `<rgb>` and `<float>`
//! as given; `<spectrum>` pairs integrated against the CIE curves (`crate::scene::spectrum`,
//! weighted by D65 for reflectances); a uniform `<spectrum value="v">` is grey v for a
//! reflectance and v times the sRGB of the flat spectrum (slightly purple) for an emitter.
use super::build::{Builder, Key};
use super::props::{Props, Spectrum, Value};
use super::xml::{Element, MAX_NESTING};
use crate::bsdf::Bsdf;
use crate::scene::spectrum::{self, SpectrumSample, SpectrumUse};
use crate::scene::{clip, Material, SceneError};
use crate::texture::{Encoding, Image, Texture, UvMapping};
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// Refractive indices Mitsuba 3 knows by name (its `ior.h`; values from the usual tables at
/// about 589 nm, e.g. Hecht, *Optics*, 5th ed., Table 4.1).
const NAMED_IORS: &[(&str, f64)] = &[
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

impl<'a> Builder<'a> {
    /// The colour of property `name` for `usage` (`default` grey when absent); a texture reads
    /// as its average (warned).
    pub fn colour(&mut self, p: &Props<'a>, name: &str, usage: SpectrumUse, default: f32) -> Result<Vec3, SceneError> {
        let Some(prop) = p.value(name) else { return Ok(Vec3::splat(default)) };
        let (value, el) = (prop.value.clone(), prop.element);
        let c = match value {
            Value::Float(v) => Vec3::splat(v as f32),
            Value::Integer(v) => Vec3::splat(v as f32),
            Value::Rgb(c) => c,
            Value::Spectrum(s) => self.spectrum(&s, usage, el)?,
            Value::Object(t) if t.tag == "spectrum" => self.spectrum_object(t, usage)?,
            Value::Object(t) if t.tag == "texture" => {
                let tex = self.texture(t)?;
                tex.constant().unwrap_or_else(|| {
                    self.desc.warnings.push(format!(
                        "{}: {}: \"{name}\" takes one colour; the texture's average is used",
                        el.location,
                        p.what()
                    ));
                    tex.average()
                })
            }
            other => {
                return Err(el.location.error(format!(
                    "{}: \"{}\" must be a colour (rgb, spectrum, float or texture), not {other:?}",
                    p.what(),
                    clip(name.as_bytes())
                )))
            }
        };
        if !c.is_finite() || (usage == SpectrumUse::Emission && c.min_element() < 0.0) {
            return Err(el.location.error(format!(
                "{}: \"{}\" ({}, {}, {}) must be finite and not negative",
                p.what(),
                clip(name.as_bytes()),
                c.x,
                c.y,
                c.z
            )));
        }
        Ok(c)
    }

    /// A reflectance that must lie in [0, 1].
    fn unit(&mut self, p: &Props<'a>, name: &str, default: f32) -> Result<Vec3, SceneError> {
        let c = self.colour(p, name, SpectrumUse::Reflectance, default)?;
        if c.min_element() < 0.0 || c.max_element() > 1.0 {
            let loc = p.value(name).map_or(p.location(), |q| &q.element.location);
            return Err(loc.error(format!("{}: \"{name}\" ({}, {}, {}) must lie in [0, 1]", p.what(), c.x, c.y, c.z)));
        }
        Ok(c)
    }

    /// A float property that may be given as a texture (its average, warned).
    fn scalar(&mut self, p: &Props<'a>, name: &str, default: f64) -> Result<f64, SceneError> {
        match p.value(name).map(|q| q.value.clone()) {
            Some(Value::Object(_)) | Some(Value::Rgb(_)) | Some(Value::Spectrum(_)) => {
                let c = self.colour(p, name, SpectrumUse::Reflectance, default as f32)?;
                Ok(c.element_sum() as f64 / 3.0)
            }
            _ => p.float_or(name, default),
        }
    }

    /// A `<spectrum>` property as linear sRGB.
    fn spectrum(&mut self, s: &Spectrum, usage: SpectrumUse, el: &Element) -> Result<Vec3, SceneError> {
        let samples = match s {
            Spectrum::Uniform(v) if usage == SpectrumUse::Emission => {
                return Ok(*v as f32 * spectrum::xyz_to_srgb(1.0, 1.0, 1.0))
            }
            Spectrum::Uniform(v) => return Ok(Vec3::splat(*v as f32)),
            Spectrum::Samples(s) => s.clone(),
            Spectrum::File(name) => self.spectrum_file(name, el)?,
        };
        let c = spectrum::samples_to_srgb(&samples, usage);
        if c.clamped {
            self.desc.warnings.push(format!(
                "{}: the spectrum's sRGB colour is out of gamut; clamped to ({}, {}, {})",
                el.location, c.rgb.x, c.rgb.y, c.rgb.z
            ));
        }
        Ok(c.rgb)
    }

    /// A spectrum file: `wavelength value` per line, `#` comments.
    fn spectrum_file(&mut self, name: &str, el: &Element) -> Result<Vec<SpectrumSample>, SceneError> {
        let p = self.props(el)?;
        let path = self.file(name, &p)?;
        let shown = clip(name.as_bytes());
        let bytes = crate::scene::read_input(&path)
            .map_err(|e| el.location.error(format!("spectrum file \"{shown}\": {}", e.cause())))?;
        let text = String::from_utf8_lossy(&bytes);
        let mut out: Vec<SpectrumSample> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or_default().trim();
            if line.is_empty() {
                continue;
            }
            let v: Vec<f64> = line.split_whitespace().filter_map(|t| t.parse().ok()).collect();
            match v[..] {
                [nm, value] if nm.is_finite() && value.is_finite() && out.last().is_none_or(|s| s.nm < nm) => {
                    out.push(SpectrumSample { nm, value })
                }
                _ => {
                    return Err(el.location.error(format!(
                        "spectrum file \"{shown}\" line {}: \"wavelength value\" in increasing wavelength expected",
                        i + 1
                    )))
                }
            }
        }
        if out.is_empty() {
            return Err(el.location.error(format!("spectrum file \"{shown}\" has no samples")));
        }
        Ok(out)
    }

    /// `<spectrum type=...>`: `blackbody` (Planck's law, as Mitsuba's spectral variants render
    /// it) and `uniform`; others are 0.5 grey (warned).
    fn spectrum_object(&mut self, el: &'a Element, usage: SpectrumUse) -> Result<Vec3, SceneError> {
        let p = self.props(el)?;
        let c = match p.plugin {
            "blackbody" => {
                let t = p
                    .float("temperature")?
                    .ok_or_else(|| p.location().error(format!("{}: \"temperature\" expected", p.what())))?;
                if !(t > 0.0 && t < 1e6) {
                    return Err(p.location().error(format!("{}: temperature {t} K must be in (0, 10⁶)", p.what())));
                }
                let lo = p.float_or("wavelength_min", spectrum::CIE_MIN_NM)?;
                let hi = p.float_or("wavelength_max", spectrum::CIE_MAX_NM)?;
                let b = move |nm: f64| if (lo..=hi).contains(&nm) { spectrum::planck(nm, t) } else { 0.0 };
                spectrum::function_to_srgb(b, SpectrumUse::Emission).rgb
            }
            "uniform" => self.spectrum(&Spectrum::Uniform(p.float_or("value", 1.0)?), usage, el)?,
            other => {
                self.desc.warnings.push(format!(
                    "{}: <spectrum type=\"{}\"> is not supported; using 0.5",
                    p.location(),
                    clip(other.as_bytes())
                ));
                return Ok(Vec3::splat(0.5));
            }
        };
        p.report_unused(&mut self.desc.warnings);
        Ok(c)
    }

    /// Property `name` as a texture: a `<texture>` object, else a constant colour (not
    /// negative).
    fn texture_param(&mut self, p: &Props<'a>, name: &str, default: f32) -> Result<Texture, SceneError> {
        if let Some(Value::Object(t)) = p.value(name).map(|q| q.value.clone()) {
            if t.tag == "texture" {
                return self.texture(t);
            }
        }
        let c = self.colour(p, name, SpectrumUse::Reflectance, default)?;
        if c.min_element() < 0.0 {
            let loc = p.value(name).map_or(p.location(), |q| &q.element.location);
            return Err(loc.error(format!(
                "{}: \"{name}\" ({}, {}, {}) must not be negative",
                p.what(),
                c.x,
                c.y,
                c.z
            )));
        }
        Ok(Texture::Constant(c))
    }

    /// One level deeper into BSDFs and textures that hold others.
    fn enter(&mut self, el: &Element) -> Result<(), SceneError> {
        if self.nesting >= MAX_NESTING {
            return Err(el.location.error(format!(
                "<{}>: BSDFs and textures nested more than {MAX_NESTING} deep (a reference cycle?)",
                el.tag
            )));
        }
        self.nesting += 1;
        Ok(())
    }

    /// Mitsuba's `to_uv` as irrgrad's uv mapping: scale and offset only (others warned).
    fn uv_mapping(&mut self, p: &Props<'a>) -> Result<UvMapping, SceneError> {
        let m = p.transform("to_uv")?;
        let (su, sv, du, dv) = (m.x_axis.x, m.y_axis.y, m.w_axis.x, m.w_axis.y);
        if m.x_axis.y != 0.0 || m.y_axis.x != 0.0 {
            self.desc.warnings.push(format!(
                "{}: {}: to_uv rotates or shears; only its scale and offset are used",
                p.location(),
                p.what()
            ));
        }
        Ok(UvMapping { su: su as f32, sv: sv as f32, du: du as f32, dv: dv as f32 })
    }

    /// `<texture>`: `bitmap` (Mitsuba's uv has v = 0 at the image's top row, irrgrad's at the
    /// bottom, so t = 1 − v) and `checkerboard` (2 × 2 checks per unit square); others 0.5 grey.
    pub fn texture(&mut self, el: &'a Element) -> Result<Texture, SceneError> {
        self.enter(el)?;
        let t = self.texture_inner(el);
        self.nesting -= 1;
        t
    }

    fn texture_inner(&mut self, el: &'a Element) -> Result<Texture, SceneError> {
        let p = self.props(el)?;
        let t = match p.plugin {
            "bitmap" => {
                p.ignore(&["filter_type", "format"]);
                let name = p
                    .string("filename")?
                    .ok_or_else(|| p.location().error(format!("{}: \"filename\" expected", p.what())))?;
                let raw = p.boolean("raw")?.unwrap_or(false);
                if let Some(w) = p.string("wrap_mode")?.filter(|w| *w != "repeat") {
                    self.desc.warnings.push(format!(
                        "{}: {}: wrap_mode \"{}\" is read as repeat",
                        p.location(),
                        p.what(),
                        clip(w.as_bytes())
                    ));
                }
                let m = self.uv_mapping(&p)?;
                let image = self.image(name, raw, &p)?;
                let mapping = UvMapping { su: m.su, sv: -m.sv, du: m.du, dv: 1.0 - m.dv };
                Texture::Image { image, mapping, scale: 1.0, invert: false, grey: false }
            }
            "checkerboard" => {
                let m = self.uv_mapping(&p)?;
                let tex1 = Box::new(self.texture_param(&p, "color0", 0.4)?);
                let tex2 = Box::new(self.texture_param(&p, "color1", 0.2)?);
                let mapping = UvMapping { su: 2.0 * m.su, sv: 2.0 * m.sv, du: 2.0 * m.du, dv: 2.0 * m.dv };
                Texture::Checkerboard { mapping, tex1, tex2 }
            }
            other => {
                self.desc.warnings.push(format!(
                    "{}: <texture type=\"{}\"> is not supported; using 0.5 grey",
                    p.location(),
                    clip(other.as_bytes())
                ));
                return Ok(Texture::Constant(Vec3::splat(0.5)));
            }
        };
        p.report_unused(&mut self.desc.warnings);
        Ok(t)
    }

    /// An image file, read once per (file, raw): 8-bit images sRGB-decoded unless `raw`.
    pub fn image(&mut self, name: &str, raw: bool, p: &Props<'a>) -> Result<Arc<Image>, SceneError> {
        let path = self.file(name, p)?;
        if let Some(img) = self.images.get(&(path.clone(), raw)) {
            return Ok(img.clone());
        }
        let encoding = if raw { Encoding::Linear } else { Encoding::Srgb };
        let img = Image::read(&path, encoding).map_err(|e| match e {
            crate::texture::ImageError::Read { message, .. } => {
                p.location().error(format!("{}: \"{}\": {message}", p.what(), clip(name.as_bytes())))
            }
        })?;
        let img = Arc::new(img);
        self.images.insert((path, raw), img.clone());
        Ok(img)
    }

    /// The material of a `<bsdf>` element, made once per element.
    pub fn material(&mut self, el: &'a Element) -> Result<usize, SceneError> {
        if let Some(&i) = self.materials.get(&(el as Key)) {
            return Ok(i);
        }
        let m = self.bsdf(el)?;
        let i = self.desc.materials.len();
        self.desc.materials.push(m);
        self.materials.insert(el as Key, i);
        Ok(i)
    }

    /// The BSDF a wrapper (`twosided`, `mask`, `bumpmap`, ...) holds.
    fn inner(&mut self, p: &Props<'a>) -> Result<Material, SceneError> {
        match p.objects("bsdf").first() {
            Some(&b) => self.bsdf(b),
            None => Ok(Material { kind: "diffuse".into(), ..Material::default() }),
        }
    }

    /// An index of refraction: a number or one of Mitsuba's names.
    fn ior(&mut self, p: &Props<'a>, name: &str, default: f64) -> Result<f64, SceneError> {
        let v = match p.value(name).map(|q| q.value.clone()) {
            None => default,
            Some(Value::String(s)) => {
                let key = s.trim().to_ascii_lowercase();
                NAMED_IORS.iter().find(|(n, _)| *n == key).map(|(_, v)| *v).ok_or_else(|| {
                    p.location().error(format!(
                        "{}: {name} \"{}\" is not a known material name",
                        p.what(),
                        clip(s.as_bytes())
                    ))
                })?
            }
            Some(_) => p.float_or(name, default)?,
        };
        if !(v > 0.0 && v.is_finite()) {
            return Err(p.location().error(format!("{}: {name} {v} must be positive", p.what())));
        }
        Ok(v)
    }

    /// GGX α from `alpha` or `alpha_u`/`alpha_v` (Mitsuba's are α already; Beckmann is
    /// approximated by GGX of the same α, warned once).
    fn alpha(&mut self, p: &Props<'a>, default: f64) -> Result<Vec2, SceneError> {
        let a = self.scalar(p, "alpha", default)?;
        let (u, v) = (self.scalar(p, "alpha_u", a)?, self.scalar(p, "alpha_v", a)?);
        if !(u >= 0.0 && v >= 0.0 && u.is_finite() && v.is_finite()) {
            return Err(p.location().error(format!("{}: alpha ({u}, {v}) must be non-negative", p.what())));
        }
        if p.string("distribution")?.unwrap_or("beckmann") == "beckmann" {
            let text = format!(
                "{}: {}: the Beckmann distribution is rendered as GGX of the same alpha",
                p.location(),
                p.what()
            );
            self.warn_once("beckmann", text);
        }
        p.ignore(&["sample_visible"]);
        Ok(Vec2::new(u as f32, v as f32))
    }

    /// One `<bsdf>` as a material (wrappers and references nest at most [`MAX_NESTING`] deep:
    /// a reference cycle is an error, not a stack overflow).
    fn bsdf(&mut self, el: &'a Element) -> Result<Material, SceneError> {
        self.enter(el)?;
        let m = self.bsdf_inner(el);
        self.nesting -= 1;
        m
    }

    fn bsdf_inner(&mut self, el: &'a Element) -> Result<Material, SceneError> {
        let p = self.props(el)?;
        let what = p.what();
        let loc = p.location();
        let kind = p.plugin.to_string();
        let key = format!("bsdf-{kind}");
        let black = Texture::Constant(Vec3::ZERO);
        let approx = |b: &mut Self, text: &str| b.warn_once(&key, format!("{loc}: {what}: {text}"));
        let m = match p.plugin {
            "diffuse" => {
                let r = self.texture_param(&p, "reflectance", 0.5)?;
                Material { kind, reflectance: r, bsdf: Bsdf::Diffuse }
            }
            "conductor" | "roughconductor" => {
                let alpha = if p.plugin == "roughconductor" { self.alpha(&p, 0.1)? } else { Vec2::ZERO };
                let scale = self.unit(&p, "specular_reflectance", 1.0)?;
                let name = p.string("material")?.unwrap_or(if p.value("eta").is_some() { "" } else { "none" });
                let bsdf = if name == "none" && alpha == Vec2::ZERO {
                    Bsdf::Mirror { reflectance: scale }
                } else {
                    let (eta, k) = match name {
                        "" => (
                            self.colour(&p, "eta", SpectrumUse::Emission, 0.0)?,
                            self.colour(&p, "k", SpectrumUse::Emission, 1.0)?,
                        ),
                        // A perfect reflector: η = 0, κ = 1 gives Fresnel reflectance 1.
                        "none" => (Vec3::ZERO, Vec3::ONE),
                        n => match crate::scene::pbrt::named_metal(&format!("metal-{n}-eta")) {
                            Some(c) => c,
                            None => {
                                self.desc.warnings.push(format!(
                                    "{loc}: {what}: material \"{}\" is not tabulated here; using copper",
                                    clip(n.as_bytes())
                                ));
                                crate::scene::pbrt::COPPER
                            }
                        },
                    };
                    if scale != Vec3::ONE {
                        approx(self, "specular_reflectance is not supported with a Fresnel conductor; ignored");
                    }
                    Bsdf::Conductor { eta, k, alpha }
                };
                Material { kind, reflectance: black, bsdf }
            }
            "dielectric" | "roughdielectric" | "thindielectric" => {
                let eta = self.ior(&p, "int_ior", 1.5046)? / self.ior(&p, "ext_ior", 1.000277)?;
                let reflect = self.unit(&p, "specular_reflectance", 1.0)?;
                let transmit = self.unit(&p, "specular_transmittance", 1.0)?;
                let eta = match p.plugin {
                    "roughdielectric" => {
                        self.alpha(&p, 0.1)?;
                        approx(self, "roughness is not supported; rendered as a smooth dielectric");
                        eta
                    }
                    "thindielectric" => {
                        approx(self, "rendered as a clear sheet (no refraction, no reflection)");
                        1.0
                    }
                    _ => eta,
                };
                Material { kind, reflectance: black, bsdf: Bsdf::Dielectric { eta: eta as f32, reflect, transmit } }
            }
            "plastic" | "roughplastic" => {
                let alpha = if p.plugin == "roughplastic" { self.alpha(&p, 0.1)? } else { Vec2::ZERO };
                let eta = self.ior(&p, "int_ior", 1.49)? / self.ior(&p, "ext_ior", 1.000277)?;
                let specular = self.unit(&p, "specular_reflectance", 1.0)?;
                let r = self.texture_param(&p, "diffuse_reflectance", 0.5)?;
                p.ignore(&["nonlinear"]);
                approx(self, "rendered as a Lambertian base plus a GGX coat, added (no internal scattering)");
                Material { kind, reflectance: r, bsdf: Bsdf::Plastic { specular, alpha, eta: eta as f32 } }
            }
            "principled" => self.principled(&p)?,
            "twosided" => {
                let mut m = self.inner(&p)?;
                if p.objects("bsdf").len() > 1 {
                    approx(self, "a different BSDF on the back is not supported; both sides use the first");
                }
                m.kind = format!("twosided({})", m.kind);
                m
            }
            "mask" | "bumpmap" | "normalmap" => {
                p.ignore(&["opacity", "filename", "scale", "normalmap", "bumpmap"]);
                let _ = p.objects("texture");
                approx(self, "rendered as the BSDF it wraps (no cut-outs, bumps or normal maps)");
                self.inner(&p)?
            }
            "blendbsdf" => {
                let w = self.scalar(&p, "weight", 0.5)? as f32;
                let inner = p.objects("bsdf");
                let a = match inner.first() {
                    Some(&e) => self.bsdf(e)?,
                    None => Material::default(),
                };
                let b = match inner.get(1) {
                    Some(&e) => self.bsdf(e)?,
                    None => Material::default(),
                };
                approx(self, "rendered as the heavier BSDF with the blended diffuse colour");
                let bsdf = if w > 0.5 { b.bsdf } else { a.bsdf };
                Material { kind, reflectance: crate::scene::pbrt::blend(a.reflectance, b.reflectance, w), bsdf }
            }
            "null" => Material {
                kind,
                reflectance: black,
                bsdf: Bsdf::Dielectric { eta: 1.0, reflect: Vec3::ZERO, transmit: Vec3::ONE },
            },
            other => {
                let text = format!(
                    "{loc}: <bsdf type=\"{}\"> is not supported; rendered as Lambertian 0.5 grey",
                    clip(other.as_bytes())
                );
                self.warn_once(&format!("bsdf-{other}"), text);
                return Ok(Material { kind, ..Material::default() });
            }
        };
        p.report_unused(&mut self.desc.warnings);
        Ok(m)
    }

    /// `principled` (Burley's Disney BSDF) as the nearest single lobe: a conductor when mostly
    /// metallic (pbrt-v4's artist mapping η = 1, κ = 2√r/√(1 − r) of the base colour r), glass
    /// when mostly transmissive, else plastic with F0 = 0.08 · specular; α = roughness².
    fn principled(&mut self, p: &Props<'a>) -> Result<Material, SceneError> {
        let (loc, what) = (p.location(), p.what());
        self.warn_once(
            "bsdf-principled",
            format!("{loc}: {what}: rendered as its dominant lobe (conductor, glass or plastic)"),
        );
        let base = self.texture_param(p, "base_color", 0.5)?;
        let metallic = self.scalar(p, "metallic", 0.0)?;
        let transmission = self.scalar(p, "spec_trans", 0.0)?;
        let roughness = self.scalar(p, "roughness", 0.5)?.clamp(0.0, 1.0);
        let specular = self.scalar(p, "specular", 0.5)?.clamp(0.0, 1.0);
        let eta = match p.float("eta")? {
            Some(e) if e > 0.0 && e.is_finite() => e,
            Some(e) => return Err(loc.error(format!("{what}: eta {e} must be positive"))),
            // Burley 2015, §5.2: F0 = 0.08 · specular, and F0 = ((η − 1)/(η + 1))².
            None => {
                let f0 = (0.08 * specular).sqrt();
                (1.0 + f0) / (1.0 - f0).max(1e-3)
            }
        };
        p.ignore(&[
            "anisotropic",
            "sheen",
            "sheen_tint",
            "clearcoat",
            "clearcoat_gloss",
            "spec_tint",
            "flatness",
            "diff_trans",
            "main_specular_sampling_rate",
            "clearcoat_sampling_rate",
            "diffuse_reflectance_sampling_rate",
        ]);
        let alpha = Vec2::splat((roughness * roughness) as f32);
        let black = Texture::Constant(Vec3::ZERO);
        Ok(if metallic > 0.5 {
            let r = base.average().clamp(Vec3::ZERO, Vec3::splat(0.9999));
            let k = 2.0 * r.powf(0.5) / (Vec3::ONE - r).powf(0.5);
            Material {
                kind: "principled".into(),
                reflectance: black,
                bsdf: Bsdf::Conductor { eta: Vec3::ONE, k, alpha },
            }
        } else if transmission > 0.5 {
            let bsdf = Bsdf::Dielectric {
                eta: eta as f32,
                reflect: Vec3::ONE,
                transmit: base.average().clamp(Vec3::ZERO, Vec3::ONE),
            };
            Material { kind: "principled".into(), reflectance: black, bsdf }
        } else {
            Material {
                kind: "principled".into(),
                reflectance: base,
                bsdf: Bsdf::Plastic { specular: Vec3::ONE, alpha, eta: eta as f32 },
            }
        })
    }
}
