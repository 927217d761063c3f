//! BSDFs → irrgrad's materials. Each Mitsuba plugin maps to the nearest [`Bsdf`]
//! (`docs/mitsuba-format.md` has the table); approximations are warned about once per plugin,
//! unknown plugins become Lambertian 0.5 grey. Colours and textures are read in `texture.rs`.
use super::build::{Builder, Key};
use super::props::{Props, Value};
use super::xml::Element;
use crate::bsdf::Bsdf;
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{clip, Material, SceneError};
use crate::texture::Texture;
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

impl<'a> Builder<'a> {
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
                let name = p.string("material")?.unwrap_or(if p.get("eta").is_some() { "" } else { "none" });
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
                        n => match crate::scene::build::named_metal(&format!("metal-{n}-eta")) {
                            Some(c) => c,
                            None => {
                                self.desc.warnings.push(format!(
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
                let reflectance = crate::scene::build::blend(a.reflectance, b.reflectance, w);
                // A diffuse BSDF blended with a conductor of real index η (κ = 0) is irrgrad's
                // plastic exactly: (1 − w)·ρ/π plus w times a GGX lobe with the dielectric
                // Fresnel term of η (the conductor Fresnel equations with κ = 0 are the
                // dielectric ones), the sum pbrt-v3's plastic renders.
                let coat = |m: Bsdf| match m {
                    Bsdf::Conductor { eta, k, alpha }
                        if k == Vec3::ZERO && eta.x > 0.0 && eta == Vec3::splat(eta.x) =>
                    {
                        Some((alpha, eta.x))
                    }
                    _ => None,
                };
                let plastic = match (a.bsdf, b.bsdf) {
                    (Bsdf::Diffuse, coated) => coat(coated).map(|c| (c, w)),
                    (coated, Bsdf::Diffuse) => coat(coated).map(|c| (c, 1.0 - w)),
                    _ => None,
                };
                let bsdf = match plastic {
                    Some(((alpha, eta), share)) => Bsdf::Plastic { specular: Vec3::splat(share), alpha, eta },
                    None => {
                        approx(self, "rendered as the heavier BSDF with the blended diffuse colour");
                        if w > 0.5 {
                            b.bsdf
                        } else {
                            a.bsdf
                        }
                    }
                };
                Material { kind, reflectance, bsdf }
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
