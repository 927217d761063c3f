//! Textures: pbrt's `Texture` classes (imagemap, scale, mix, checkerboard, constant) and the
//! parameters of materials that take a texture or a colour.
use super::params::{self, color, ColorCtx, Want};
use super::SceneBuilder;
use crate::scene::entity::{EmbeddedImage, ParamSet};
use crate::texture::{Image, Texture, UvMapping};
use glam::Vec3;
use std::sync::Arc;

impl SceneBuilder {
    /// `Texture "name" "spectrum"|"float" "class"`: constant, imagemap, scale, mix, 2D
    /// checkerboard, with pbrt's uv mapping parameters. Other classes and mappings are warned
    /// about and read as 0.5 grey (or their closest supported form). An image that cannot be
    /// read is an error. `dir` resolves relative file names.
    pub(super) fn make_texture(
        &mut self,
        class: &str,
        grey: bool,
        p: &ParamSet,
        embedded: Option<&EmbeddedImage>,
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
                let name = match (p.string("filename"), embedded) {
                    (_, Some(e)) => e.key.as_str(),
                    (Some(name), None) => name,
                    (None, None) => return Err(format!("{what}: \"string filename\" expected")),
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
                let image = match embedded {
                    Some(e) => self.embedded_image(e, encoding),
                    None => self.image(dir, name, encoding),
                };
                let image = image.map_err(|e| format!("{what} \"{shown}\": {e}"))?;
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
    fn uv_mapping(&mut self, p: &ParamSet, what: &str, loc: &str) -> UvMapping {
        if let Some(m) = p.string("mapping").filter(|m| *m != "uv") {
            let m = crate::scene::clip(m.as_bytes());
            self.scene.warnings.push(format!("{loc}: {what}: mapping \"{m}\" not supported; using uv"));
        }
        let f = |n: &str, d: f64| p.float(n).unwrap_or(d) as f32;
        UvMapping { su: f("uscale", 1.0), sv: f("vscale", 1.0), du: f("udelta", 0.0), dv: f("vdelta", 0.0) }
    }

    /// Decodes an embedded image once per (key, encoding), or its alpha channel once per key;
    /// later textures share it.
    fn embedded_image(&mut self, e: &EmbeddedImage, encoding: crate::texture::Encoding) -> Result<Arc<Image>, String> {
        let decoding = if e.alpha { "alpha".to_string() } else { format!("{encoding:?}") };
        let key = (std::path::PathBuf::from(format!("embedded:{}", e.key)), decoding);
        if let Some(img) = self.images.get(&key) {
            return Ok(img.clone());
        }
        let img = Arc::new(match e.alpha {
            true => Image::decode_alpha(&e.bytes, &e.format_hint, self.max_texels)?,
            false => Image::decode(&e.bytes, &e.format_hint, encoding, self.max_texels)?,
        });
        self.images.insert(key, img.clone());
        Ok(img)
    }

    /// Reads an image once per (file, encoding); later textures share it.
    pub(super) fn image(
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
}

/// A parameter as a texture: a `"texture name"` reference (an unknown name warns, 0.5), else
/// its colour as a constant. `None` when the parameter is absent.
pub fn texture_param(p: &ParamSet, name: &str, cx: &mut ColorCtx) -> Option<Texture> {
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
pub fn blend(a: Texture, b: Texture, amount: f32) -> Texture {
    match (a.constant(), b.constant()) {
        (Some(x), Some(y)) => Texture::Constant(x.lerp(y, amount)),
        _ => Texture::Mix {
            tex1: Box::new(a),
            tex2: Box::new(b),
            amount: Box::new(Texture::Constant(Vec3::splat(amount))),
        },
    }
}
