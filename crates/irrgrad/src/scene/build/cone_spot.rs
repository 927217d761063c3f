//! irrgrad's `conespot` light, for spot lights pbrt cannot spell: the cone given by the cosines
//! of its half-angles (computed by the parser in the format's own arithmetic) and glTF's
//! `KHR_lights_punctual` falloff (the linear ramp between the two cosines, squared).
use super::params::{self, color, non_negative, Want};
use super::{syntax, SceneBuilder};
use crate::scene::entity::LightEntity;
use crate::scene::{LightDesc, SceneError, SpotFalloff};
use glam::Vec3;

impl SceneBuilder {
    /// A `conespot` light: `"rgb I"` (W/sr), `"point to"` (the direction in light space from
    /// its origin, default +z), `"float cosconeangle"` (the cone's edge) and
    /// `"float cosfalloffstart"` (where the falloff starts), placed by `world_from_light`.
    pub fn cone_spot_light(&mut self, e: LightEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        let what = "LightSource \"conespot\"";
        let err = |m: String| syntax(&e.location, m);
        let p = &e.params;
        let mut cx = self.cx(&loc);
        let intensity = non_negative(color(p, "I", &mut cx).unwrap_or(Vec3::ONE), what, "I").map_err(err)?;
        let spec =
            [("I", Want::Color), ("to", Want::Nums), ("cosconeangle", Want::Num), ("cosfalloffstart", Want::Num)];
        params::check(p, &spec, what, &loc, cx.warnings).map_err(err)?;
        let to = match p.numbers("to") {
            None => Vec3::Z,
            Some(v) if v.len() == 3 => Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32),
            Some(v) => return Err(err(format!("{what}: \"point3 to\" needs 3 numbers, found {}", v.len()))),
        };
        let cos_total = p.float("cosconeangle").unwrap_or(0.0) as f32;
        let cos_falloff_start = p.float("cosfalloffstart").unwrap_or(1.0) as f32;
        if !(-1.0..=1.0).contains(&cos_total) || !(cos_total..=1.0).contains(&cos_falloff_start) {
            return Err(err(format!(
                "{what}: cosines {cos_total} (cone) and {cos_falloff_start} (falloff start) must satisfy \
                 -1 <= cone <= falloff start <= 1"
            )));
        }
        let ctm = e.world_from_light;
        self.scene.lights.push(LightDesc::Spot {
            position: ctm.transform_point3(Vec3::ZERO),
            direction: ctm.transform_vector3(to).normalize_or_zero(),
            intensity,
            cos_total,
            cos_falloff_start,
            falloff: SpotFalloff::Squared,
        });
        Ok(())
    }
}
