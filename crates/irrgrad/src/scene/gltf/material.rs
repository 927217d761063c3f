//! glTF metallic-roughness materials → material entities (`docs/gltf-format.md` §Materials).
//!
//! The translation computes the numbers the builder needs: metallic ≥ ½ → irrgrad's
//! `gltf-metal`, a GGX conductor whose normal-incidence reflectance is the base colour (pbrt-v4's
//! artist mapping, `"rgb reflectance"`); otherwise `gltf-dielectric`, a dielectric base under a
//! GGX coat (pbrt's plastic: index 1.5 or `KHR_materials_ior`, the base colour as its (textured)
//! diffuse reflectance); with `KHR_materials_specular`'s factor 0 `gltf-diffuse`, a plain
//! Lambertian. GGX α = roughness² (glTF 2.0 spec, Appendix B, "alphaRoughness =
//! perceptualRoughness²"), given unremapped. Images become embedded `imagemap` textures; those
//! the constants cannot hold (metallicRoughness, emissive, a metal's base colour) are averaged
//! over their texels (asked of the builder), with a warning. Emissive materials add a `diffuse`
//! area light for the primitives that use them.
use super::{Emit, GltfError, ParseOptions, Place};
use crate::scene::entity::{
    AreaLightEntity, AreaLightId, EmbeddedImage, LocatedParam, Location, MaterialEntity, MaterialId, ParamSet,
    TextureEntity,
};
use crate::scene::{Param, ParamValue, SceneError};
use crate::texture::Encoding;
use glam::Vec3;
use gltf::json;
use std::collections::HashSet;
use std::path::Path;
use std::sync::Arc;

/// What one glTF material became: the builder's material and, when it glows, the area light
/// of the primitives that use it.
#[derive(Clone)]
pub(super) struct Converted {
    pub material: MaterialId,
    pub area_light: Option<AreaLightId>,
    /// `alphaMode` MASK: the alpha the primitives' shapes are cut out by.
    pub alpha: Option<AlphaCut>,
}

/// A MASK material's alpha (spec §3.9.4): the base colour's alpha, the base colour texture's
/// alpha channel times the factor's, kept where it reaches `cutoff`.
#[derive(Clone)]
pub(super) struct AlphaCut {
    /// The builder's texture of α, or `None` for the factor alone.
    pub texture: Option<String>,
    pub factor: f32,
    pub cutoff: f32,
}

/// Translates materials into material, texture and area-light entities, and the images they
/// use into `imagemap` textures (each added once per encoding).
pub(super) struct Materials<'a> {
    pub root: &'a json::Root,
    pub buffers: &'a [super::container::Buffer<'a>],
    pub path: &'a Path,
    pub options: &'a ParseOptions,
    /// Where the entities are (the file; glTF has no lines to give them).
    pub location: Location,
    /// Texture names already given to the builder.
    added: HashSet<String>,
}

/// Below this metallic value a material is a dielectric, above it a conductor.
const METAL_THRESHOLD: f32 = 0.5;

/// A base colour as the builder will read it: a constant, or the name of a texture entity.
enum Base {
    Constant(Vec3),
    Texture(String),
}

impl<'a> Materials<'a> {
    pub fn new(
        root: &'a json::Root,
        buffers: &'a [super::container::Buffer<'a>],
        path: &'a Path,
        options: &'a ParseOptions,
        location: Location,
    ) -> Self {
        Materials { root, buffers, path, options, location, added: HashSet::new() }
    }

    /// A translated parameter, spelled in the file as the JSON path `spelling`.
    fn param(&self, ty: &str, name: &str, value: ParamValue, spelling: &str) -> LocatedParam {
        LocatedParam {
            param: Param { ty: ty.into(), name: name.into(), value },
            location: self.location.clone(),
            spelling: spelling.into(),
        }
    }

    fn rgb(&self, name: &str, c: Vec3, spelling: &str) -> LocatedParam {
        let value = ParamValue::Numbers(vec![c.x as f64, c.y as f64, c.z as f64]);
        self.param("rgb", name, value, spelling)
    }

    fn float(&self, name: &str, x: f32, spelling: &str) -> LocatedParam {
        self.param("float", name, ParamValue::Numbers(vec![x as f64]), spelling)
    }

    fn text(&self, ty: &str, name: &str, s: &str, spelling: &str) -> LocatedParam {
        self.param(ty, name, ParamValue::Strings(vec![s.into()]), spelling)
    }

    fn flag(&self, name: &str, b: bool, spelling: &str) -> LocatedParam {
        self.param("bool", name, ParamValue::Bools(vec![b]), spelling)
    }

    /// A builder error about what this parser translated, at the JSON path `at`.
    fn built(&self, at: &str, e: SceneError) -> GltfError {
        let message = match e {
            SceneError::Syntax { message, .. } => message,
            other => other.cause(),
        };
        self.err(at.into(), message)
    }

    fn err(&self, at: String, message: String) -> GltfError {
        GltfError::Invalid { path: self.path.display().to_string(), place: Place::Unknown, at, message }
    }

    /// The glTF default material (spec §3.9.6: base colour 1, metallic 1, roughness 1).
    pub fn default_material(&mut self, out: &mut Emit) -> Result<Converted, GltfError> {
        let m: json::Material = serde_json::from_str("{}").map_err(|e| self.err("materials".into(), e.to_string()))?;
        self.convert(None, &m, out)
    }

    /// Material `index` (`None`: the default material for primitives without one).
    pub fn convert(
        &mut self,
        index: Option<usize>,
        m: &json::Material,
        out: &mut Emit,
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
        let [r, g, b, alpha_factor] = pbr.base_color_factor.0;
        let base_factor = self.unit(Vec3::new(r, g, b), &format!("{at}.pbrMetallicRoughness.baseColorFactor"), out)?;
        let metallic = self.unit1(pbr.metallic_factor.0, &format!("{at}.pbrMetallicRoughness.metallicFactor"), out)?;
        let roughness =
            self.unit1(pbr.roughness_factor.0, &format!("{at}.pbrMetallicRoughness.roughnessFactor"), out)?;
        let base_texture = match &pbr.base_color_texture {
            Some(info) => {
                Some(self.texture(info, Encoding::Srgb, &format!("{at}.pbrMetallicRoughness.baseColorTexture"), out)?)
            }
            None => None,
        };
        let base = match &base_texture {
            None => Base::Constant(base_factor),
            Some(image) if base_factor == Vec3::ONE => Base::Texture(image.clone()),
            Some(image) => {
                // The image times the factor: a `scale` texture of its own.
                let name = format!("{at}.pbrMetallicRoughness.baseColor");
                let spelled = format!("{at}.pbrMetallicRoughness");
                let params = ParamSet::new(vec![
                    self.text("texture", "tex", image, &format!("{spelled}.baseColorTexture")),
                    self.rgb("scale", base_factor, &format!("{spelled}.baseColorFactor")),
                ]);
                let e = TextureEntity {
                    name: name.clone(),
                    class: "scale".into(),
                    grey: false,
                    params,
                    embedded: None,
                    location: self.location.clone(),
                };
                out.builder.texture(e).map_err(|e| self.built(&at, e))?;
                Base::Texture(name)
            }
        };
        // metallicRoughness texture: B = metallic, G = roughness, linear (spec §3.9.2).
        let (mut metallic, mut roughness) = (metallic, roughness);
        if let Some(info) = &pbr.metallic_roughness_texture {
            let image = self.texture(
                info,
                Encoding::Linear,
                &format!("{at}.pbrMetallicRoughness.metallicRoughnessTexture"),
                out,
            )?;
            let mean = out.builder.texture_average(&image).unwrap_or(Vec3::ONE);
            metallic *= mean.z;
            roughness *= mean.y;
            out.once(
                "mr-texture",
                format!(
                    "{file}: {named}: metallicRoughnessTexture averaged to metallic {metallic:.3}, roughness {roughness:.3} \
                     (irrgrad's BSDF parameters are constants; further such materials not listed)"
                ),
            );
        }
        if m.normal_texture.is_some() {
            out.once(
                "normal-texture",
                format!("{file}: {named}: normalTexture ignored (no normal mapping; further ones not listed)"),
            );
        }
        if m.occlusion_texture.is_some() {
            out.once("occlusion", format!("{file}: {named}: occlusionTexture ignored (occlusion is path traced)"));
        }
        let alpha_cut = match m.alpha_mode {
            json::validation::Checked::Valid(json::material::AlphaMode::Mask) => {
                let cutoff = m.alpha_cutoff.map_or(0.5, |c| c.0);
                if !cutoff.is_finite() || cutoff < 0.0 {
                    return Err(self.err(format!("{at}.alphaCutoff"), format!("{cutoff} must be at least 0")));
                }
                let factor = self.unit1(alpha_factor, &format!("{at}.pbrMetallicRoughness.baseColorFactor"), out)?;
                let texture = match &pbr.base_color_texture {
                    Some(info) => {
                        Some(self.alpha_texture(info, &format!("{at}.pbrMetallicRoughness.baseColorTexture"), out)?)
                    }
                    None => None,
                };
                Some(AlphaCut { texture, factor, cutoff })
            }
            json::validation::Checked::Valid(json::material::AlphaMode::Blend) => {
                out.once(
                    "alpha-blend",
                    format!(
                        "{file}: {named}: alphaMode BLEND rendered opaque (no transparency; further ones not listed)"
                    ),
                );
                None
            }
            _ => None,
        };
        let ext = m.extensions.as_ref();
        let ior = ext.and_then(|e| e.ior.as_ref()).map_or(1.5, |i| i.ior.0);
        if !(ior.is_finite() && ior >= 1.0) {
            return Err(self.err(format!("{at}.extensions.KHR_materials_ior.ior"), format!("{ior} must be at least 1")));
        }
        let specular = match ext.and_then(|e| e.specular.as_ref()) {
            Some(s) => {
                if s.specular_texture.is_some() || s.specular_color_texture.is_some() {
                    out.once(
                        "specular-texture",
                        format!("{file}: {named}: KHR_materials_specular textures ignored (their factors are used)"),
                    );
                }
                let colour = self.unit(
                    Vec3::from(s.specular_color_factor.0),
                    &format!("{at}.extensions.KHR_materials_specular.specularColorFactor"),
                    out,
                )?;
                colour
                    * self.unit1(
                        s.specular_factor.0,
                        &format!("{at}.extensions.KHR_materials_specular.specularFactor"),
                        out,
                    )?
            }
            None => Vec3::ONE,
        };
        if metallic > 0.0 && metallic < 1.0 {
            let as_what = if metallic >= METAL_THRESHOLD { "a conductor" } else { "a dielectric" };
            out.once(
                "metallic-mix",
                format!(
                    "{file}: {named}: metallic {metallic:.3} rendered as {as_what} (no blend of the two; further such \
                     materials not listed)"
                ),
            );
        }
        // GGX α, given as is (no remapping) to the builder.
        let alpha = roughness * roughness;
        let pbr_at = format!("{at}.pbrMetallicRoughness");
        let roughness_param = |me: &Self| {
            [
                me.float("roughness", alpha, &format!("{pbr_at}.roughnessFactor")),
                me.flag("remaproughness", false, &format!("{pbr_at}.roughnessFactor")),
            ]
        };
        let base_param = |me: &Self, name: &str| match &base {
            Base::Constant(c) => me.rgb(name, *c, &format!("{pbr_at}.baseColorFactor")),
            Base::Texture(t) => me.text("texture", name, t, &format!("{pbr_at}.baseColorTexture")),
        };
        let (kind, params) = if metallic >= METAL_THRESHOLD {
            if base_texture.is_some() {
                out.once(
                    "metal-texture",
                    format!("{file}: {named}: a metal's baseColorTexture averaged (conductor colours are constants)"),
                );
            }
            // pbrt-v4's conductor "reflectance": η = 1, κ = 2√r/√(1 − r) has normal-incidence
            // Fresnel reflectance r (docs/gltf-format.md).
            let average = match &base {
                Base::Constant(c) => *c,
                Base::Texture(t) => out.builder.texture_average(t).unwrap_or(Vec3::ONE),
            };
            let r = average.clamp(Vec3::ZERO, Vec3::splat(0.9999));
            let mut params = vec![self.rgb("reflectance", r, &format!("{pbr_at}.baseColorFactor"))];
            params.extend(roughness_param(self));
            ("gltf-metal", params)
        } else if specular == Vec3::ZERO {
            ("gltf-diffuse", vec![base_param(self, "Kd")])
        } else {
            let ext_at = format!("{at}.extensions");
            let mut params = vec![
                base_param(self, "Kd"),
                self.rgb("Ks", specular, &format!("{ext_at}.KHR_materials_specular")),
                self.float("eta", ior, &format!("{ext_at}.KHR_materials_ior.ior")),
            ];
            params.extend(roughness_param(self));
            ("gltf-dielectric", params)
        };
        let strength = ext.and_then(|e| e.emissive_strength.as_ref()).map_or(1.0, |s| s.emissive_strength.0);
        if !(strength.is_finite() && strength >= 0.0) {
            return Err(self.err(
                format!("{at}.extensions.KHR_materials_emissive_strength.emissiveStrength"),
                format!("{strength} must be non-negative"),
            ));
        }
        let mut emissive = self.unit(Vec3::from(m.emissive_factor.0), &format!("{at}.emissiveFactor"), out)? * strength;
        if let Some(info) = &m.emissive_texture {
            let image = self.texture(info, Encoding::Srgb, &format!("{at}.emissiveTexture"), out)?;
            emissive *= out.builder.texture_average(&image).unwrap_or(Vec3::ONE);
            out.once(
                "emissive-texture",
                format!("{file}: {named}: emissiveTexture averaged (area lights emit a constant radiance)"),
            );
        }
        let location = self.location.clone();
        let e = MaterialEntity { kind: kind.into(), params: ParamSet::new(params), location: location.clone() };
        let material = out.builder.material(e).map_err(|e| self.built(&at, e))?;
        // Radiance = emissive factor × strength, in irrgrad's units = cd/m² (docs/gltf-format.md).
        let area_light = if emissive.max_element() > 0.0 {
            let params = ParamSet::new(vec![
                self.rgb("L", emissive, &format!("{at}.emissiveFactor")),
                self.flag("twosided", m.double_sided, &format!("{at}.doubleSided")),
            ]);
            let e = AreaLightEntity { kind: "diffuse".into(), params, location };
            out.builder.area_light(e).map_err(|e| self.built(&at, e))?
        } else {
            None
        };
        Ok(Converted { material, area_light, alpha: alpha_cut })
    }

    /// A colour factor that must lie in [0, 1]: negative or non-finite is an error, above 1
    /// is clamped with a warning (exporters write 1.0000001).
    fn unit(&self, c: Vec3, at: &str, out: &mut Emit) -> Result<Vec3, GltfError> {
        if !c.is_finite() || c.min_element() < 0.0 {
            return Err(self.err(at.into(), format!("({}, {}, {}) must lie in [0, 1]", c.x, c.y, c.z)));
        }
        if c.max_element() > 1.0 {
            out.push(format!("{}: {at}: ({}, {}, {}) clamped to [0, 1]", self.path.display(), c.x, c.y, c.z));
        }
        Ok(c.min(Vec3::ONE))
    }

    fn unit1(&self, x: f32, at: &str, out: &mut Emit) -> Result<f32, GltfError> {
        if !x.is_finite() || x < 0.0 {
            return Err(self.err(at.into(), format!("{x} must lie in [0, 1]")));
        }
        if x > 1.0 {
            out.push(format!("{}: {at}: {x} clamped to 1", self.path.display()));
        }
        Ok(x.min(1.0))
    }

    /// The texture entity of the image a texture reference shows, decoded with `encoding`;
    /// texCoord sets other than 0 and wrap modes other than REPEAT are warned about.
    fn texture(
        &mut self,
        info: &json::texture::Info,
        encoding: Encoding,
        at: &str,
        out: &mut Emit,
    ) -> Result<String, GltfError> {
        let file = self.path.display().to_string();
        if info.tex_coord != 0 {
            out.once("texcoord", format!("{file}: {at}: texCoord {} read as TEXCOORD_0", info.tex_coord));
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
                out.once("wrap", format!("{file}: textures[{t}]: wrap modes other than REPEAT read as REPEAT"));
            }
        }
        self.image(texture.source.value(), encoding, false, out)
    }

    /// The alpha channel of texture `info`'s image as a texture (its name), for a MASK material.
    fn alpha_texture(&mut self, info: &json::texture::Info, at: &str, out: &mut Emit) -> Result<String, GltfError> {
        let t = info.index.value();
        let texture =
            self.root.textures.get(t).ok_or_else(|| self.err(at.into(), format!("textures[{t}] does not exist")))?;
        self.image(texture.source.value(), Encoding::Linear, true, out)
    }

    /// Image `index` as an `imagemap` texture entity, added once per encoding (or, with
    /// `alpha`, its alpha channel): its bytes (from a file, a data URI or a buffer view)
    /// embedded, for the builder to decode once.
    fn image(&mut self, index: usize, encoding: Encoding, alpha: bool, out: &mut Emit) -> Result<String, GltfError> {
        let spelled = if encoding == Encoding::Srgb { "sRGB" } else { "linear" };
        let key = format!("images[{index}]");
        let name = if alpha { format!("{key} alpha") } else { format!("{key} {spelled}") };
        if self.added.contains(&name) {
            return Ok(name);
        }
        let at = key.clone();
        let image = self.root.images.get(index).ok_or_else(|| self.err(at.clone(), "does not exist".into()))?;
        let mime_hint = |m: &str| match m {
            "image/png" => "png",
            "image/jpeg" => "jpg",
            _ => "",
        };
        let (bytes, hint): (Arc<[u8]>, String) = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => {
                let dir = self.path.parent().map(Path::to_path_buf).unwrap_or_default();
                let resolved =
                    super::container::resolve_uri(uri, &dir, self.options).map_err(|m| self.err(at.clone(), m))?;
                let ext = Path::new(uri).extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
                if let Some(f) = resolved.file {
                    out.builder.input(f);
                }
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
        let e = TextureEntity {
            name: name.clone(),
            class: "imagemap".into(),
            grey: false,
            params: ParamSet::new(vec![self.text("string", "encoding", spelled, &format!("{at}.mimeType"))]),
            embedded: Some(EmbeddedImage { key: key.clone(), bytes, format_hint: hint, alpha }),
            location: self.location.clone(),
        };
        out.builder.texture(e).map_err(|e| {
            // The builder names the texture; the message names the image.
            let message = match e {
                SceneError::Syntax { message, .. } => message,
                other => other.cause(),
            };
            let cause = message.strip_prefix(&format!("Texture \"imagemap\" \"{key}\": ")).unwrap_or(&message);
            self.err(at.clone(), format!("cannot decode the image: {cause}"))
        })?;
        self.added.insert(name.clone());
        Ok(name)
    }
}
