//! Colours and textures as Mitsuba 3's RGB variants read them (`Properties::get_texture`):
//! `<rgb>` and `<float>` as given; `<spectrum>` pairs integrated against the CIE curves
//! (`crate::scene::spectrum`, weighted by D65 for reflectances); a uniform `<spectrum value="v">`
//! is grey v for a reflectance and v times the sRGB of the flat spectrum (slightly purple) for an
//! emitter; `<spectrum type="blackbody">`; `bitmap` and `checkerboard` textures.
use super::build::{at, boolean, float, param, rgb, string, Builder};
use super::props::{Props, Spectrum, Value};
use super::xml::{Element, MAX_NESTING};
use crate::scene::entity::{LocatedParam, ParamSet, TextureEntity};
use crate::scene::spectrum::{self, SpectrumSample, SpectrumUse};
use crate::scene::{clip, ParamValue, SceneError};
use glam::Vec3;

/// A colour property as the builder takes it: a constant, or a texture entity by name.
#[derive(Clone, Debug, PartialEq)]
pub enum Colour {
    Rgb(Vec3),
    Texture(String),
}

impl Colour {
    /// The parameter `name` of this colour (`"rgb name"` or `"texture name"`).
    pub fn param(&self, name: &str, l: &crate::scene::entity::Location) -> LocatedParam {
        match self {
            Colour::Rgb(c) => rgb(name, *c, l),
            Colour::Texture(t) => param("texture", name, ParamValue::Strings(vec![t.clone()]), l),
        }
    }
}

/// How Mitsuba evaluates a texture property: as a colour (reflectance, radiance) or as a
/// scalar (a mask's opacity), which differ for its checkerboard.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Evaluation {
    Colour,
    Scalar,
}

/// A uv scale and offset, as pbrt's `uscale`, `vscale`, `udelta`, `vdelta`.
struct UvMapping {
    su: f32,
    sv: f32,
    du: f32,
    dv: f32,
}

impl UvMapping {
    fn params(&self, l: &crate::scene::entity::Location) -> [LocatedParam; 4] {
        let f = |name: &str, v: f32| float(name, v as f64, l);
        [f("uscale", self.su), f("vscale", self.sv), f("udelta", self.du), f("vdelta", self.dv)]
    }
}

impl<'a> Builder<'a> {
    /// The colour of property `name` for `usage` (`default` grey when absent); a texture reads
    /// as its average (warned).
    pub fn colour(&mut self, p: &Props<'a>, name: &str, usage: SpectrumUse, default: f32) -> Result<Vec3, SceneError> {
        let Some(prop) = p.get(name) else { return Ok(Vec3::splat(default)) };
        let (value, el) = (prop.value.clone(), prop.element);
        let c = match value {
            Value::Float(v) => Vec3::splat(v as f32),
            Value::Integer(v) => Vec3::splat(v as f32),
            Value::Rgb(c) => c,
            Value::Spectrum(s) => self.spectrum(&s, usage, el)?,
            Value::Object(t) if t.tag == "spectrum" => self.spectrum_object(t, usage)?,
            Value::Object(t) if t.tag == "texture" => {
                let tex = self.texture(t)?;
                let read = self.out.texture_colour(&tex).expect("a texture just added");
                if read.varies {
                    self.out.warn(format!(
                        "{}: {}: \"{name}\" takes one colour; the texture's average is used",
                        el.location,
                        p.what()
                    ));
                }
                read.colour
            }
            other => {
                return Err(el.location.error(format!(
                    "{}: \"{}\" must be a colour (rgb, spectrum, float or texture), not {}",
                    p.what(),
                    clip(name.as_bytes()),
                    other.kind()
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
    pub(super) fn unit(&mut self, p: &Props<'a>, name: &str, default: f32) -> Result<Vec3, SceneError> {
        let c = self.colour(p, name, SpectrumUse::Reflectance, default)?;
        if c.min_element() < 0.0 || c.max_element() > 1.0 {
            let loc = p.location_of(name);
            return Err(loc.error(format!("{}: \"{name}\" ({}, {}, {}) must lie in [0, 1]", p.what(), c.x, c.y, c.z)));
        }
        Ok(c)
    }

    /// A float property that may be given as a texture (its average, warned).
    pub(super) fn scalar(&mut self, p: &Props<'a>, name: &str, default: f64) -> Result<f64, SceneError> {
        match p.get(name).map(|q| q.value.clone()) {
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
            self.out.warn(format!(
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
                self.out.warn(format!(
                    "{}: <spectrum type=\"{}\"> is not supported; using 0.5",
                    p.location(),
                    clip(other.as_bytes())
                ));
                return Ok(Vec3::splat(0.5));
            }
        };
        self.report_unused(&p);
        Ok(c)
    }

    /// Property `name` as a texture: a `<texture>` object, else a constant colour (not
    /// negative).
    pub(super) fn texture_param(&mut self, p: &Props<'a>, name: &str, default: f32) -> Result<Colour, SceneError> {
        self.texture_param_as(p, name, default, Evaluation::Colour)
    }

    /// [`Self::texture_param`] of a property Mitsuba evaluates as a scalar (a mask's opacity).
    pub(super) fn scalar_texture_param(
        &mut self,
        p: &Props<'a>,
        name: &str,
        default: f32,
    ) -> Result<Colour, SceneError> {
        self.texture_param_as(p, name, default, Evaluation::Scalar)
    }

    fn texture_param_as(
        &mut self,
        p: &Props<'a>,
        name: &str,
        default: f32,
        evaluation: Evaluation,
    ) -> Result<Colour, SceneError> {
        if let Some(Value::Object(t)) = p.get(name).map(|q| q.value.clone()) {
            if t.tag == "texture" {
                return Ok(Colour::Texture(self.texture_as(t, evaluation)?));
            }
        }
        let c = self.colour(p, name, SpectrumUse::Reflectance, default)?;
        if c.min_element() < 0.0 {
            let loc = p.location_of(name);
            return Err(loc.error(format!(
                "{}: \"{name}\" ({}, {}, {}) must not be negative",
                p.what(),
                c.x,
                c.y,
                c.z
            )));
        }
        Ok(Colour::Rgb(c))
    }

    /// One level deeper into BSDFs and textures that hold others.
    pub(super) fn enter(&mut self, el: &Element) -> Result<(), SceneError> {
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
            self.out.warn(format!(
                "{}: {}: to_uv rotates or shears; only its scale and offset are used",
                p.location(),
                p.what()
            ));
        }
        Ok(UvMapping { su: su as f32, sv: sv as f32, du: du as f32, dv: dv as f32 })
    }

    /// `<texture>` as a texture entity, named for the parameters that use it: `bitmap`
    /// (Mitsuba's uv has v = 0 at the image's top row, irrgrad's at the bottom, so t = 1 − v)
    /// as an `imagemap`, and `checkerboard` (2 × 2 checks per unit square); others 0.5 grey.
    pub fn texture(&mut self, el: &'a Element) -> Result<String, SceneError> {
        self.texture_as(el, Evaluation::Colour)
    }

    fn texture_as(&mut self, el: &'a Element, evaluation: Evaluation) -> Result<String, SceneError> {
        self.enter(el)?;
        let t = self.texture_inner(el, evaluation);
        self.nesting -= 1;
        t
    }

    fn texture_inner(&mut self, el: &'a Element, evaluation: Evaluation) -> Result<String, SceneError> {
        let p = self.props(el)?;
        let l = at(p.location());
        self.textures += 1;
        let name = format!("<texture> {}", self.textures);
        let (class, params) = match p.plugin {
            "bitmap" => {
                p.ignore(&["filter_type", "format"]);
                let file = p
                    .string("filename")?
                    .ok_or_else(|| p.location().error(format!("{}: \"filename\" expected", p.what())))?;
                let raw = p.boolean("raw")?.unwrap_or(false);
                if let Some(w) = p.string("wrap_mode")?.filter(|w| *w != "repeat") {
                    self.out.warn(format!(
                        "{}: {}: wrap_mode \"{}\" is read as repeat",
                        p.location(),
                        p.what(),
                        clip(w.as_bytes())
                    ));
                }
                let m = self.uv_mapping(&p)?;
                let file = self.builder_file(file, &p)?;
                let mapping = UvMapping { su: m.su, sv: -m.sv, du: m.du, dv: 1.0 - m.dv };
                let mut params = vec![string("filename", &file, &l), boolean("gamma", !raw, &l)];
                params.extend(mapping.params(&l));
                ("imagemap", params)
            }
            "checkerboard" => {
                let m = self.uv_mapping(&p)?;
                let (first, second) = match evaluation {
                    Evaluation::Colour => (("color0", 0.4), ("color1", 0.2)),
                    // Mitsuba 3 (3.9.1, checked against its renders) puts a checkerboard's
                    // colours the other way round when it evaluates it as a scalar.
                    Evaluation::Scalar => (("color1", 0.2), ("color0", 0.4)),
                };
                let tex1 = self.texture_param_as(&p, first.0, first.1, evaluation)?;
                let tex2 = self.texture_param_as(&p, second.0, second.1, evaluation)?;
                let mapping = UvMapping { su: 2.0 * m.su, sv: 2.0 * m.sv, du: 2.0 * m.du, dv: 2.0 * m.dv };
                let mut params = vec![tex1.param("tex1", &l), tex2.param("tex2", &l)];
                params.extend(mapping.params(&l));
                ("checkerboard", params)
            }
            other => {
                self.out.warn(format!(
                    "{}: <texture type=\"{}\"> is not supported; using 0.5 grey",
                    p.location(),
                    clip(other.as_bytes())
                ));
                self.constant_texture(&name, Vec3::splat(0.5), &l)?;
                return Ok(name);
            }
        };
        let params = ParamSet::new(params);
        let e =
            TextureEntity { name: name.clone(), class: class.into(), grey: false, params, embedded: None, location: l };
        self.out.texture(e)?;
        self.report_unused(&p);
        Ok(name)
    }

    /// A constant texture entity.
    pub(super) fn constant_texture(
        &mut self,
        name: &str,
        c: Vec3,
        l: &crate::scene::entity::Location,
    ) -> Result<(), SceneError> {
        let e = TextureEntity {
            name: name.into(),
            class: "constant".into(),
            grey: false,
            params: ParamSet::new(vec![rgb("value", c, l)]),
            embedded: None,
            location: l.clone(),
        };
        self.out.texture(e)
    }
}
