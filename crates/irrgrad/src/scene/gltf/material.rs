//! glTF metallic-roughness materials → irrgrad's [`Material`]s (`docs/gltf-format.md` §Materials).
//!
//! irrgrad's BSDF parameters are constants and only the diffuse reflectance is a texture, so
//! the nearest mapping is: metallic ≥ ½ → a GGX conductor whose normal-incidence reflectance is
//! the base colour (pbrt-v4's artist mapping η = 1, κ = 2√r / √(1 − r)); otherwise a
//! dielectric base under a GGX coat ([`Bsdf::Plastic`], index 1.5 or `KHR_materials_ior`), the
//! base colour as its (textured) diffuse reflectance; with `KHR_materials_specular`'s factor 0
//! a plain Lambertian. GGX α = roughness² (glTF 2.0 spec, Appendix B, "alphaRoughness =
//! perceptualRoughness²"). Textures the constants cannot hold (metallicRoughness, emissive, a
//! metal's base colour) are averaged over their texels, with a warning.
use super::{GltfError, Notes, ParseOptions, Place};
use crate::bsdf::Bsdf;
use crate::scene::{AreaEmission, Material};
use crate::texture::{Encoding, Image, Texture, UvMapping};
use glam::{Vec2, Vec3};
use gltf::json;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What one glTF material becomes: irrgrad's material and, when it glows, its emission.
pub(super) struct Converted {
    pub material: Material,
    pub emission: Option<AreaEmission>,
}

/// Converts materials and reads the images they use (each image once per encoding).
pub(super) struct Materials<'a> {
    pub root: &'a json::Root,
    pub buffers: &'a [super::container::Buffer<'a>],
    pub path: &'a Path,
    pub options: &'a ParseOptions,
    images: HashMap<(usize, bool), Arc<Image>>,
    /// Image files read, for `inputs`.
    pub files: Vec<PathBuf>,
}

/// Below this metallic value a material is a dielectric, above it a conductor.
const METAL_THRESHOLD: f32 = 0.5;

impl<'a> Materials<'a> {
    pub fn new(
        root: &'a json::Root,
        buffers: &'a [super::container::Buffer<'a>],
        path: &'a Path,
        options: &'a ParseOptions,
    ) -> Self {
        Materials { root, buffers, path, options, images: HashMap::new(), files: Vec::new() }
    }

    fn err(&self, at: String, message: String) -> GltfError {
        GltfError::Invalid { path: self.path.display().to_string(), place: Place::Unknown, at, message }
    }

    /// The glTF default material (spec §3.9.6: base colour 1, metallic 1, roughness 1).
    pub fn default_material(&mut self, notes: &mut Notes) -> Result<Converted, GltfError> {
        let m: json::Material = serde_json::from_str("{}").map_err(|e| self.err("materials".into(), e.to_string()))?;
        self.convert(None, &m, notes)
    }

    /// Material `index` (`None`: the default material for primitives without one).
    pub fn convert(
        &mut self,
        index: Option<usize>,
        m: &json::Material,
        notes: &mut Notes,
    ) -> Result<Converted, GltfError> {
        let at = match index {
            Some(i) => format!("materials[{i}]"),
            None => "the default material".into(),
        };
        let named = match m.name.as_deref() {
            Some(n) => format!("{at} \"{}\"", crate::scene::clip(n.as_bytes())),
            None => at.clone(),
        };
        let file = self.path.display().to_string();
        let pbr = &m.pbr_metallic_roughness;
        let [r, g, b, _alpha] = pbr.base_color_factor.0;
        let base_factor =
            self.unit(Vec3::new(r, g, b), &format!("{at}.pbrMetallicRoughness.baseColorFactor"), notes)?;
        let metallic =
            self.unit1(pbr.metallic_factor.0, &format!("{at}.pbrMetallicRoughness.metallicFactor"), notes)?;
        let roughness =
            self.unit1(pbr.roughness_factor.0, &format!("{at}.pbrMetallicRoughness.roughnessFactor"), notes)?;
        let base_texture = match &pbr.base_color_texture {
            Some(info) => Some(self.texture(
                info,
                Encoding::Srgb,
                &format!("{at}.pbrMetallicRoughness.baseColorTexture"),
                notes,
            )?),
            None => None,
        };
        let base: Texture = match &base_texture {
            None => Texture::Constant(base_factor),
            Some(image) => {
                let t = Texture::Image {
                    image: image.clone(),
                    mapping: UvMapping::default(),
                    scale: 1.0,
                    invert: false,
                    grey: false,
                };
                if base_factor == Vec3::ONE {
                    t
                } else {
                    Texture::Scale(Box::new(t), Box::new(Texture::Constant(base_factor)))
                }
            }
        };
        // metallicRoughness texture: B = metallic, G = roughness, linear (spec §3.9.2).
        let (mut metallic, mut roughness) = (metallic, roughness);
        if let Some(info) = &pbr.metallic_roughness_texture {
            let image = self.texture(
                info,
                Encoding::Linear,
                &format!("{at}.pbrMetallicRoughness.metallicRoughnessTexture"),
                notes,
            )?;
            let mean = image.average();
            metallic *= mean.z;
            roughness *= mean.y;
            notes.once(
                "mr-texture",
                format!(
                    "{file}: {named}: metallicRoughnessTexture averaged to metallic {metallic:.3}, roughness {roughness:.3} \
                     (irrgrad's BSDF parameters are constants; further such materials not listed)"
                ),
            );
        }
        if m.normal_texture.is_some() {
            notes.once(
                "normal-texture",
                format!("{file}: {named}: normalTexture ignored (no normal mapping; further ones not listed)"),
            );
        }
        if m.occlusion_texture.is_some() {
            notes.once("occlusion", format!("{file}: {named}: occlusionTexture ignored (occlusion is path traced)"));
        }
        match m.alpha_mode {
            json::validation::Checked::Valid(json::material::AlphaMode::Mask) => notes.once(
                "alpha-mask",
                format!("{file}: {named}: alphaMode MASK rendered opaque (no alpha cut-outs; further ones not listed)"),
            ),
            json::validation::Checked::Valid(json::material::AlphaMode::Blend) => notes.once(
                "alpha-blend",
                format!("{file}: {named}: alphaMode BLEND rendered opaque (no transparency; further ones not listed)"),
            ),
            _ => {}
        }
        let ext = m.extensions.as_ref();
        let ior = ext.and_then(|e| e.ior.as_ref()).map_or(1.5, |i| i.ior.0);
        if !(ior.is_finite() && ior >= 1.0) {
            return Err(self.err(format!("{at}.extensions.KHR_materials_ior.ior"), format!("{ior} must be at least 1")));
        }
        let specular = match ext.and_then(|e| e.specular.as_ref()) {
            Some(s) => {
                if s.specular_texture.is_some() || s.specular_color_texture.is_some() {
                    notes.once(
                        "specular-texture",
                        format!("{file}: {named}: KHR_materials_specular textures ignored (their factors are used)"),
                    );
                }
                let colour = self.unit(
                    Vec3::from(s.specular_color_factor.0),
                    &format!("{at}.extensions.KHR_materials_specular.specularColorFactor"),
                    notes,
                )?;
                colour
                    * self.unit1(
                        s.specular_factor.0,
                        &format!("{at}.extensions.KHR_materials_specular.specularFactor"),
                        notes,
                    )?
            }
            None => Vec3::ONE,
        };
        if metallic > 0.0 && metallic < 1.0 {
            let as_what = if metallic >= METAL_THRESHOLD { "a conductor" } else { "a dielectric" };
            notes.once(
                "metallic-mix",
                format!(
                    "{file}: {named}: metallic {metallic:.3} rendered as {as_what} (no blend of the two; further such \
                     materials not listed)"
                ),
            );
        }
        let alpha = Vec2::splat(roughness * roughness);
        let (kind, reflectance, bsdf) = if metallic >= METAL_THRESHOLD {
            if base_texture.is_some() {
                notes.once(
                    "metal-texture",
                    format!("{file}: {named}: a metal's baseColorTexture averaged (conductor colours are constants)"),
                );
            }
            // pbrt-v4's conductor "reflectance": η = 1, κ = 2√r/√(1 − r) has normal-incidence
            // Fresnel reflectance r (docs/gltf-format.md).
            let r = base.average().clamp(Vec3::ZERO, Vec3::splat(0.9999));
            let k = 2.0 * r.powf(0.5) / (Vec3::ONE - r).powf(0.5);
            ("gltf-metal", Texture::Constant(Vec3::ZERO), Bsdf::Conductor { eta: Vec3::ONE, k, alpha })
        } else if specular == Vec3::ZERO {
            ("gltf-diffuse", base, Bsdf::Diffuse)
        } else {
            ("gltf-dielectric", base, Bsdf::Plastic { specular, alpha, eta: ior })
        };
        let strength = ext.and_then(|e| e.emissive_strength.as_ref()).map_or(1.0, |s| s.emissive_strength.0);
        if !(strength.is_finite() && strength >= 0.0) {
            return Err(self.err(
                format!("{at}.extensions.KHR_materials_emissive_strength.emissiveStrength"),
                format!("{strength} must be non-negative"),
            ));
        }
        let mut emissive =
            self.unit(Vec3::from(m.emissive_factor.0), &format!("{at}.emissiveFactor"), notes)? * strength;
        if let Some(info) = &m.emissive_texture {
            let image = self.texture(info, Encoding::Srgb, &format!("{at}.emissiveTexture"), notes)?;
            emissive *= image.average();
            notes.once(
                "emissive-texture",
                format!("{file}: {named}: emissiveTexture averaged (area lights emit a constant radiance)"),
            );
        }
        // Radiance = emissive factor × strength, in irrgrad's units = cd/m² (docs/gltf-format.md).
        let emission = (emissive.max_element() > 0.0).then_some(AreaEmission {
            radiance: emissive,
            two_sided: m.double_sided,
            samples: 1,
        });
        Ok(Converted { material: Material { kind: kind.into(), reflectance, bsdf }, emission })
    }

    /// A colour factor that must lie in [0, 1]: negative or non-finite is an error, above 1
    /// is clamped with a warning (exporters write 1.0000001).
    fn unit(&self, c: Vec3, at: &str, notes: &mut Notes) -> Result<Vec3, GltfError> {
        if !c.is_finite() || c.min_element() < 0.0 {
            return Err(self.err(at.into(), format!("({}, {}, {}) must lie in [0, 1]", c.x, c.y, c.z)));
        }
        if c.max_element() > 1.0 {
            notes.push(format!("{}: {at}: ({}, {}, {}) clamped to [0, 1]", self.path.display(), c.x, c.y, c.z));
        }
        Ok(c.min(Vec3::ONE))
    }

    fn unit1(&self, x: f32, at: &str, notes: &mut Notes) -> Result<f32, GltfError> {
        if !x.is_finite() || x < 0.0 {
            return Err(self.err(at.into(), format!("{x} must lie in [0, 1]")));
        }
        if x > 1.0 {
            notes.push(format!("{}: {at}: {x} clamped to 1", self.path.display()));
        }
        Ok(x.min(1.0))
    }

    /// The image a texture reference shows, decoded with `encoding`; texCoord sets other than
    /// 0 and wrap modes other than REPEAT are warned about.
    fn texture(
        &mut self,
        info: &json::texture::Info,
        encoding: Encoding,
        at: &str,
        notes: &mut Notes,
    ) -> Result<Arc<Image>, GltfError> {
        let file = self.path.display().to_string();
        if info.tex_coord != 0 {
            notes.once("texcoord", format!("{file}: {at}: texCoord {} read as TEXCOORD_0", info.tex_coord));
        }
        let t = info.index.value();
        let texture =
            self.root.textures.get(t).ok_or_else(|| self.err(at.into(), format!("textures[{t}] does not exist")))?;
        if let Some(s) = texture.sampler.and_then(|s| self.root.samplers.get(s.value())) {
            use json::texture::WrappingMode::Repeat;
            let repeat = |w: &json::validation::Checked<json::texture::WrappingMode>| {
                matches!(w, json::validation::Checked::Valid(Repeat))
            };
            if !repeat(&s.wrap_s) || !repeat(&s.wrap_t) {
                notes.once("wrap", format!("{file}: textures[{t}]: wrap modes other than REPEAT read as REPEAT"));
            }
        }
        self.image(texture.source.value(), encoding)
    }

    /// Image `index` decoded once per encoding (from a file, a data URI or a buffer view).
    fn image(&mut self, index: usize, encoding: Encoding) -> Result<Arc<Image>, GltfError> {
        let key = (index, encoding == Encoding::Srgb);
        if let Some(img) = self.images.get(&key) {
            return Ok(img.clone());
        }
        let at = format!("images[{index}]");
        let image = self.root.images.get(index).ok_or_else(|| self.err(at.clone(), "does not exist".into()))?;
        let mime_hint = |m: &str| match m {
            "image/png" => "png",
            "image/jpeg" => "jpg",
            _ => "",
        };
        let (bytes, hint): (std::borrow::Cow<[u8]>, String) = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => {
                let dir = self.path.parent().map(Path::to_path_buf).unwrap_or_default();
                let resolved =
                    super::container::resolve_uri(uri, &dir, self.options).map_err(|m| self.err(at.clone(), m))?;
                let ext = Path::new(uri).extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
                self.files.extend(resolved.file);
                (resolved.data.into(), ext)
            }
            (None, Some(view)) => {
                let slice = super::container::buffer_view(self.root, self.buffers, view.value())
                    .map_err(|e| self.err(e.at.unwrap_or_else(|| at.clone()), e.message))?;
                let hint = image.mime_type.as_ref().map_or("", |m| mime_hint(&m.0)).to_string();
                (slice.bytes.into(), hint)
            }
            (None, None) => return Err(self.err(at, "has neither a uri nor a bufferView".into())),
        };
        let decoded = Image::decode(&bytes, &hint, encoding, self.options.max_texels)
            .map_err(|m| self.err(at.clone(), format!("cannot decode the image: {m}")))?;
        let decoded = Arc::new(decoded);
        self.images.insert(key, decoded.clone());
        Ok(decoded)
    }
}
