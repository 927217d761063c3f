//! BSDFs → material entities in pbrt's vocabulary. Each Mitsuba plugin maps to the nearest
//! material (`docs/mitsuba-format.md` has the table): `diffuse`, `conductor` (α given as is:
//! `remaproughness` off), `mirror`, `dielectric` (η the ratio of the interior and exterior
//! indices), `plastic`; approximations are warned about once per plugin, unknown plugins become
//! Lambertian 0.5 grey. Colours and textures are read in `texture.rs`.
use super::build::{at, boolean, float, rgb, Builder, Key};
use super::props::{Props, Value};
use super::texture::Colour;
use super::xml::Element;
use crate::scene::entity::{self, LocatedParam, MaterialEntity, MaterialId, ParamSet, TextureEntity};
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{clip, SceneError};
use glam::{Vec2, Vec3};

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

/// The lobe of a translated BSDF, as far as `blendbsdf` looks at it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Lobe {
    Diffuse,
    /// A conductor given by its η and κ, with α as Mitsuba gives it (before the f32 cast).
    Conductor {
        eta: Vec3,
        k: Vec3,
        alpha_u: f64,
        alpha_v: f64,
    },
    Other,
}

/// A `<bsdf>` in the builder's vocabulary: the material entity, its diffuse colour, its lobe,
/// and whether that colour replaces the type's own (a blend keeping one BSDF's lobe).
#[derive(Clone, Debug)]
pub(super) struct Translated {
    entity: MaterialEntity,
    diffuse: Colour,
    lobe: Lobe,
    recoloured: bool,
    /// A `mask` wrapper's opacity: the shapes using the BSDF are cut out by it.
    opacity: Option<Colour>,
}

/// A material entity of `kind` with `params` at `l`.
fn entity(kind: &str, params: Vec<LocatedParam>, l: &entity::Location) -> MaterialEntity {
    MaterialEntity { kind: kind.into(), params: ParamSet::new(params), location: l.clone() }
}

/// The material a missing or unknown BSDF is: Lambertian 0.5 grey.
fn grey(l: &entity::Location) -> Translated {
    let diffuse = Colour::Rgb(Vec3::splat(0.5));
    Translated {
        entity: entity("diffuse", vec![diffuse.param("reflectance", l)], l),
        diffuse,
        lobe: Lobe::Diffuse,
        recoloured: false,
        opacity: None,
    }
}

/// GGX α as pbrt's roughness parameters read without remapping.
fn roughness(alpha_u: f64, alpha_v: f64, l: &entity::Location) -> [LocatedParam; 3] {
    [float("uroughness", alpha_u, l), float("vroughness", alpha_v, l), boolean("remaproughness", false, l)]
}

impl<'a> Builder<'a> {
    /// The material of a `<bsdf>` element and the opacity of its `mask` (if it has one) as the
    /// `alpha` parameter of the shapes that use it, made once per element.
    pub fn material(&mut self, el: &'a Element) -> Result<(MaterialId, Option<LocatedParam>), SceneError> {
        if let Some(done) = self.materials.get(&(el as Key)) {
            return Ok(done.clone());
        }
        let t = self.bsdf(el)?;
        let opacity = t.opacity.as_ref().map(|o| o.param("alpha", &t.entity.location));
        let id = if t.recoloured {
            let l = t.entity.location.clone();
            self.out.material_with_reflectance(t.entity, &ParamSet::new(vec![t.diffuse.param("reflectance", &l)]))?
        } else {
            self.out.material(t.entity)?
        };
        self.materials.insert(el as Key, (id, opacity.clone()));
        Ok((id, opacity))
    }

    /// The BSDF a wrapper (`twosided`, `mask`, `bumpmap`, ...) holds.
    fn inner(&mut self, p: &Props<'a>) -> Result<Translated, SceneError> {
        match p.objects("bsdf").first() {
            Some(&b) => self.bsdf(b),
            None => Ok(grey(&at(p.location()))),
        }
    }

    /// An index of refraction: a number or one of Mitsuba's names.
    fn ior(&mut self, p: &Props<'a>, name: &str, default: f64) -> Result<f64, SceneError> {
        let v = match p.get(name).map(|q| q.value.clone()) {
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
    fn alpha(&mut self, p: &Props<'a>, default: f64) -> Result<(f64, f64), SceneError> {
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
        Ok((u, v))
    }

    /// One `<bsdf>` as a material entity (wrappers and references nest at most
    /// [`MAX_NESTING`](super::xml::MAX_NESTING) deep: a reference cycle is an error, not a
    /// stack overflow).
    fn bsdf(&mut self, el: &'a Element) -> Result<Translated, SceneError> {
        self.enter(el)?;
        let m = self.bsdf_inner(el);
        self.nesting -= 1;
        m
    }

    fn bsdf_inner(&mut self, el: &'a Element) -> Result<Translated, SceneError> {
        let p = self.props(el)?;
        let what = p.what();
        let loc = p.location();
        let l = at(loc);
        let kind = p.plugin.to_string();
        let key = format!("bsdf-{kind}");
        let black = Colour::Rgb(Vec3::ZERO);
        let approx = |b: &mut Self, text: &str| b.warn_once(&key, format!("{loc}: {what}: {text}"));
        let plain = |e: MaterialEntity, diffuse: Colour, lobe: Lobe| Translated {
            entity: e,
            diffuse,
            lobe,
            recoloured: false,
            opacity: None,
        };
        let m = match p.plugin {
            "diffuse" => {
                let r = self.texture_param(&p, "reflectance", 0.5)?;
                plain(entity("diffuse", vec![r.param("reflectance", &l)], &l), r, Lobe::Diffuse)
            }
            "conductor" | "roughconductor" => {
                let (au, av) = if p.plugin == "roughconductor" { self.alpha(&p, 0.1)? } else { (0.0, 0.0) };
                let alpha = Vec2::new(au as f32, av as f32);
                let scale = self.unit(&p, "specular_reflectance", 1.0)?;
                let name = p.string("material")?.unwrap_or(if p.get("eta").is_some() { "" } else { "none" });
                if name == "none" && alpha == Vec2::ZERO {
                    plain(entity("mirror", vec![rgb("Kr", scale, &l)], &l), black, Lobe::Other)
                } else {
                    let (eta, k) = match name {
                        "" => (
                            self.colour(&p, "eta", SpectrumUse::Emission, 0.0)?,
                            self.colour(&p, "k", SpectrumUse::Emission, 1.0)?,
                        ),
                        // A perfect reflector: η = 0, κ = 1 gives Fresnel reflectance 1.
                        "none" => (Vec3::ZERO, Vec3::ONE),
                        n => match crate::scene::build::named_metal(&format!("metal-{n}-eta")) {
                            Some(c) => c,
                            None => {
                                self.out.warn(format!(
                                    "{loc}: {what}: material \"{}\" is not tabulated here; using copper",
                                    clip(n.as_bytes())
                                ));
                                crate::scene::build::COPPER
                            }
                        },
                    };
                    if scale != Vec3::ONE {
                        approx(self, "specular_reflectance is not supported with a Fresnel conductor; ignored");
                    }
                    let mut params = vec![rgb("eta", eta, &l), rgb("k", k, &l)];
                    params.extend(roughness(au, av, &l));
                    let lobe = Lobe::Conductor { eta, k, alpha_u: au, alpha_v: av };
                    plain(entity("conductor", params, &l), black, lobe)
                }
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
                let params = vec![float("eta", eta, &l), rgb("Kr", reflect, &l), rgb("Kt", transmit, &l)];
                plain(entity("dielectric", params, &l), black, Lobe::Other)
            }
            "plastic" | "roughplastic" => {
                let (au, av) = if p.plugin == "roughplastic" { self.alpha(&p, 0.1)? } else { (0.0, 0.0) };
                let eta = self.ior(&p, "int_ior", 1.49)? / self.ior(&p, "ext_ior", 1.000277)?;
                let specular = self.unit(&p, "specular_reflectance", 1.0)?;
                let r = self.texture_param(&p, "diffuse_reflectance", 0.5)?;
                p.ignore(&["nonlinear"]);
                approx(self, "rendered as a Lambertian base plus a GGX coat, added (no internal scattering)");
                let mut params = vec![r.param("Kd", &l), rgb("Ks", specular, &l), float("eta", eta, &l)];
                params.extend(roughness(au, av, &l));
                plain(entity("plastic", params, &l), r, Lobe::Other)
            }
            "principled" => self.principled(&p)?,
            "twosided" => {
                let m = self.inner(&p)?;
                if p.objects("bsdf").len() > 1 {
                    approx(self, "a different BSDF on the back is not supported; both sides use the first");
                }
                m
            }
            "mask" => {
                // Mitsuba's mask meets the surface with probability `opacity` (0.5 by default):
                // the shape's alpha under the stochastic rule (`crate::alpha`).
                let opacity = self.scalar_texture_param(&p, "opacity", 0.5)?;
                Translated { opacity: Some(opacity), ..self.inner(&p)? }
            }
            "bumpmap" | "normalmap" => {
                p.ignore(&["filename", "scale", "normalmap", "bumpmap"]);
                let _ = p.objects("texture");
                approx(self, "rendered as the BSDF it wraps (no bumps or normal maps)");
                self.inner(&p)?
            }
            "blendbsdf" => {
                let w = self.scalar(&p, "weight", 0.5)? as f32;
                let inner = p.objects("bsdf");
                let a = match inner.first() {
                    Some(&e) => self.bsdf(e)?,
                    None => grey(&l),
                };
                let b = match inner.get(1) {
                    Some(&e) => self.bsdf(e)?,
                    None => grey(&l),
                };
                // The blended diffuse colour: (1 − w)·a + w·b, a "mix" texture.
                self.textures += 1;
                let mix = format!("<texture> {}", self.textures);
                let params =
                    vec![a.diffuse.param("tex1", &l), b.diffuse.param("tex2", &l), float("amount", w as f64, &l)];
                let e = TextureEntity {
                    name: mix.clone(),
                    class: "mix".into(),
                    grey: false,
                    params: ParamSet::new(params),
                    embedded: None,
                    location: l.clone(),
                };
                self.out.texture(e)?;
                let reflectance = Colour::Texture(mix);
                // A diffuse BSDF blended with a conductor of real index η (κ = 0) is irrgrad's
                // plastic exactly: (1 − w)·ρ/π plus w times a GGX lobe with the dielectric
                // Fresnel term of η (the conductor Fresnel equations with κ = 0 are the
                // dielectric ones), the sum pbrt-v3's plastic renders.
                let coat = |m: Lobe| match m {
                    Lobe::Conductor { eta, k, alpha_u, alpha_v }
                        if k == Vec3::ZERO && eta.x > 0.0 && eta == Vec3::splat(eta.x) =>
                    {
                        Some((alpha_u, alpha_v, eta.x))
                    }
                    _ => None,
                };
                let plastic = match (a.lobe, b.lobe) {
                    (Lobe::Diffuse, coated) => coat(coated).map(|c| (c, w)),
                    (coated, Lobe::Diffuse) => coat(coated).map(|c| (c, 1.0 - w)),
                    _ => None,
                };
                match plastic {
                    Some(((au, av, eta), share)) => {
                        let mut params = vec![
                            reflectance.param("Kd", &l),
                            rgb("Ks", Vec3::splat(share), &l),
                            float("eta", eta as f64, &l),
                        ];
                        params.extend(roughness(au, av, &l));
                        plain(entity("plastic", params, &l), reflectance, Lobe::Other)
                    }
                    None => {
                        approx(self, "rendered as the heavier BSDF with the blended diffuse colour");
                        let heavier = if w > 0.5 { b } else { a };
                        Translated {
                            entity: heavier.entity,
                            diffuse: reflectance,
                            lobe: heavier.lobe,
                            recoloured: true,
                            opacity: None,
                        }
                    }
                }
            }
            "null" => {
                let params = vec![float("eta", 1.0, &l), rgb("Kr", Vec3::ZERO, &l), rgb("Kt", Vec3::ONE, &l)];
                plain(entity("dielectric", params, &l), black, Lobe::Other)
            }
            other => {
                let text = format!(
                    "{loc}: <bsdf type=\"{}\"> is not supported; rendered as Lambertian 0.5 grey",
                    clip(other.as_bytes())
                );
                self.warn_once(&format!("bsdf-{other}"), text);
                return Ok(grey(&l));
            }
        };
        self.report_unused(&p);
        Ok(m)
    }

    /// `principled` (Burley's Disney BSDF) as the nearest single lobe: a conductor when mostly
    /// metallic (pbrt-v4's artist mapping η = 1, κ = 2√r/√(1 − r) of the base colour r, the
    /// builder's `conductor` with `reflectance`), glass when mostly transmissive, else plastic
    /// with F0 = 0.08 · specular; α = roughness².
    fn principled(&mut self, p: &Props<'a>) -> Result<Translated, SceneError> {
        let (loc, what) = (p.location(), p.what());
        let l = at(loc);
        self.warn_once(
            "bsdf-principled",
            format!("{loc}: {what}: rendered as its dominant lobe (conductor, glass or plastic)"),
        );
        let base = self.texture_param(p, "base_color", 0.5)?;
        let metallic = self.scalar(p, "metallic", 0.0)?;
        let transmission = self.scalar(p, "spec_trans", 0.0)?;
        let rough = self.scalar(p, "roughness", 0.5)?.clamp(0.0, 1.0);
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
        let a = rough * rough;
        let black = Colour::Rgb(Vec3::ZERO);
        // The base colour where one colour is wanted: a texture's average.
        let average = |b: &Self, c: &Colour| match c {
            Colour::Rgb(c) => *c,
            Colour::Texture(t) => b.out.texture_colour(t).map_or(Vec3::splat(0.5), |t| t.colour),
        };
        let plain = |e: MaterialEntity, diffuse: Colour| Translated {
            entity: e,
            diffuse,
            lobe: Lobe::Other,
            recoloured: false,
            opacity: None,
        };
        Ok(if metallic > 0.5 {
            let r = average(self, &base).clamp(Vec3::ZERO, Vec3::splat(0.9999));
            let mut params = vec![rgb("reflectance", r, &l)];
            params.extend(roughness(a, a, &l));
            plain(entity("conductor", params, &l), black)
        } else if transmission > 0.5 {
            let transmit = average(self, &base).clamp(Vec3::ZERO, Vec3::ONE);
            let params = vec![float("eta", eta, &l), rgb("Kr", Vec3::ONE, &l), rgb("Kt", transmit, &l)];
            plain(entity("dielectric", params, &l), black)
        } else {
            let mut params = vec![base.param("Kd", &l), rgb("Ks", Vec3::ONE, &l), float("eta", eta, &l)];
            params.extend(roughness(a, a, &l));
            plain(entity("plastic", params, &l), base)
        })
    }
}
