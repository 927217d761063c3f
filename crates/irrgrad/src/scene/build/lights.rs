//! Lights: pbrt's point, spot, distant and infinite lights (an environment map read once per
//! file), and area lights for the shapes that emit.
use super::params::{self, color, non_negative, ColorCtx, Want};
use super::{syntax, SceneBuilder};
use crate::scene::entity::{LightEntity, ParamSet};
use crate::scene::{AreaEmission, LightDesc, SceneError, SpotFalloff};
use glam::{Mat3, Mat4, Vec3};

/// The most light samples per camera sample an area light may ask for (`nsamples`).
const MAX_LIGHT_SAMPLES: u32 = 1024;

impl SceneBuilder {
    /// Where colour lookups find textures and put their warnings.
    pub(super) fn cx<'a>(&'a mut self, loc: &'a str) -> ColorCtx<'a> {
        ColorCtx { textures: &self.textures, location: loc, warnings: &mut self.scene.warnings }
    }

    /// A light: point, spot, distant, infinite; positions and directions through
    /// `world_from_light`. Negative intensities and parameters of the wrong type are errors;
    /// other types are warned about and ignored.
    pub fn light(&mut self, e: LightEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        let dir = e.location.dir();
        self.make_light(&e.kind, &e.params, e.world_from_light, &loc, &dir).map_err(|m| syntax(&e.location, m))
    }

    fn make_light(
        &mut self,
        kind: &str,
        p: &ParamSet,
        ctm: Mat4,
        loc: &str,
        dir: &std::path::Path,
    ) -> Result<(), String> {
        let what = format!("LightSource \"{}\"", crate::scene::clip(kind.as_bytes()));
        let mut cx = self.cx(loc);
        let scale = non_negative(color(p, "scale", &mut cx).unwrap_or(Vec3::ONE), &what, "scale")?;
        let emitted = |cx: &mut ColorCtx, name: &str| -> Result<Vec3, String> {
            Ok(non_negative(color(p, name, cx).unwrap_or(Vec3::ONE), &what, name)? * scale)
        };
        let point = |name: &str, d: Vec3| -> Result<Vec3, String> {
            // Looked at for every type; taken only by those whose spec names it.
            match p.peek_numbers(name) {
                None => Ok(d),
                Some(v) if v.len() == 3 => Ok(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)),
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
                    Some(map) => self.environment_map(map, l, ctm, loc, dir)?,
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
    fn environment_map(
        &mut self,
        map: &str,
        l: Vec3,
        ctm: Mat4,
        loc: &str,
        dir: &std::path::Path,
    ) -> Result<LightDesc, String> {
        let shown = crate::scene::clip(map.as_bytes());
        let image = self
            .image(dir, map, crate::texture::Encoding::Srgb)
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
            world_from_light: Mat3::from_mat4(ctm),
        })
    }

    /// `AreaLightSource "diffuse"` (v2 `"area"`): emission for the shapes that follow, with its
    /// light samples per camera sample (`nsamples`).
    pub(super) fn make_area_light(
        &mut self,
        kind: &str,
        p: &ParamSet,
        loc: &str,
    ) -> Result<Option<AreaEmission>, String> {
        let what = format!("AreaLightSource \"{}\"", crate::scene::clip(kind.as_bytes()));
        if kind != "diffuse" && kind != "area" {
            self.scene.warnings.push(format!("{loc}: {what} not supported, ignored"));
            return Ok(None);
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
        Ok(Some(AreaEmission { radiance, two_sided, samples: samples as u32 }))
    }
}
