//! Entities a format places itself, for what pbrt has no name for: a camera given as
//! world-from-camera with the image axis its field of view spans and clip distances, lights
//! given by a world-space position and unit direction (a spot whose falloff starts at an angle of
//! its own and eases by smoothstep, a distant light, an equal-rectangular environment map turned
//! by a rotation), and a material whose diffuse reflectance is a named texture whatever its type.
//! Mitsuba's `to_world` placements use them (`docs/scene-entities.md`, irrgrad's additions).
use super::params::{self, color, non_negative, Want};
use super::textures::texture_param;
use super::{syntax, SceneBuilder};
use crate::scene::entity::{Location, MaterialEntity, MaterialId, ParamSet};
use crate::scene::{FovAxis, LightDesc, SceneError, SpotFalloff};
use glam::{Mat3, Mat4, Vec3};

/// A camera at `world_from_camera` (not inverted again, so that a format's own transform is
/// kept bit for bit) with `"float fov"` along `fov_axis` and rays between the clip distances.
#[derive(Clone, Debug)]
pub struct PlacedCameraEntity {
    pub params: ParamSet,
    pub world_from_camera: Mat4,
    pub fov_axis: FovAxis,
    pub near_clip: f32,
    pub far_clip: f32,
    pub location: Location,
}

/// A light placed in world space: `spot` (`"rgb I"`, `"float coneangle"` the edge and
/// `"float falloffstart"` where the smoothstep falloff begins, degrees), `distant` (`"rgb L"`
/// arriving along `direction`) or `envmap` (`"string filename"` of a 2:1 equal-rectangular map
/// times `"rgb L"`, turned by `world_from_light`).
#[derive(Clone, Debug)]
pub struct PlacedLightEntity {
    pub kind: String,
    pub params: ParamSet,
    pub position: Vec3,
    /// A unit vector: the spot's axis, the direction distant light travels.
    pub direction: Vec3,
    pub world_from_light: Mat3,
    pub location: Location,
}

impl SceneBuilder {
    /// A camera placed by the format (see [`PlacedCameraEntity`]); `fov` in (0, 180) degrees.
    pub fn placed_camera(&mut self, e: PlacedCameraEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        params::check(&e.params, &[("fov", Want::Num)], "Camera", &loc, &mut self.scene.warnings)
            .map_err(|m| syntax(&e.location, m))?;
        let fov = e.params.float("fov").unwrap_or(90.0);
        if !(fov > 0.0 && fov < 180.0) {
            return Err(syntax(&e.location, format!("Camera: fov {fov} must be between 0 and 180 degrees")));
        }
        let cam = &mut self.scene.camera;
        cam.world_from_camera = e.world_from_camera;
        cam.fov_degrees = fov as f32;
        cam.fov_axis = e.fov_axis;
        cam.near_clip = e.near_clip;
        cam.far_clip = e.far_clip;
        cam.screen_window = None;
        Ok(())
    }

    /// A light placed by the format (see [`PlacedLightEntity`]).
    pub fn placed_light(&mut self, e: PlacedLightEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        let dir = e.location.dir();
        let err = |m: String| syntax(&e.location, m);
        let p = &e.params;
        let what = format!("LightSource \"{}\"", crate::scene::clip(e.kind.as_bytes()));
        use Want::*;
        let light = match e.kind.as_str() {
            "spot" => {
                let mut cx = self.cx(&loc);
                let intensity = non_negative(color(p, "I", &mut cx).unwrap_or(Vec3::ONE), &what, "I").map_err(err)?;
                let spec = [("I", Color), ("coneangle", Num), ("falloffstart", Num)];
                params::check(p, &spec, &what, &loc, cx.warnings).map_err(err)?;
                let cone = p.float("coneangle").unwrap_or(30.0);
                let start = p.float("falloffstart").unwrap_or(cone);
                LightDesc::Spot {
                    position: e.position,
                    direction: e.direction,
                    intensity,
                    cos_total: cone.to_radians().cos() as f32,
                    cos_falloff_start: start.to_radians().cos() as f32,
                    falloff: SpotFalloff::Smoothstep,
                }
            }
            "distant" => {
                let mut cx = self.cx(&loc);
                let irradiance =
                    non_negative(color(p, "L", &mut cx).unwrap_or(Vec3::ONE), &what, "L").map_err(err)?;
                params::check(p, &[("L", Color)], &what, &loc, cx.warnings).map_err(err)?;
                LightDesc::Distant { direction: e.direction, irradiance }
            }
            "envmap" => {
                let mut cx = self.cx(&loc);
                let scale = non_negative(color(p, "L", &mut cx).unwrap_or(Vec3::ONE), &what, "L").map_err(err)?;
                params::check(p, &[("L", Color), ("filename", Str)], &what, &loc, cx.warnings).map_err(err)?;
                let Some(name) = p.string("filename") else {
                    return Err(err(format!("{what}: \"string filename\" expected")));
                };
                let shown = crate::scene::clip(name.as_bytes());
                let image = self
                    .image(&dir, name, crate::texture::Encoding::Srgb)
                    .map_err(|m| err(format!("{what}: map \"{shown}\": {m}")))?;
                LightDesc::InfiniteMap {
                    filename: name.to_string(),
                    image,
                    layout: crate::environment::MapLayout::LatLong,
                    scale,
                    world_from_light: e.world_from_light,
                }
            }
            _ => {
                self.scene.warnings.push(format!("{loc}: {what} not supported, ignored"));
                return Ok(());
            }
        };
        self.scene.lights.push(light);
        Ok(())
    }

    /// A material of any type whose diffuse reflectance is the texture (or colour) parameter
    /// `reflectance` instead of its type's own (Mitsuba's `blendbsdf`: one BSDF's lobe with the
    /// blend of both diffuse colours).
    pub fn material_with_reflectance(
        &mut self,
        e: MaterialEntity,
        reflectance: &ParamSet,
    ) -> Result<MaterialId, SceneError> {
        let loc = e.location.to_string();
        let mut m = self.make_material(&e.kind, &e.params, &loc).map_err(|m| syntax(&e.location, m))?;
        let mut cx = self.cx(&loc);
        if let Some(name) = reflectance.iter().next().map(|p| p.name.clone()) {
            if let Some(t) = texture_param(reflectance, &name, &mut cx) {
                m.reflectance = t;
            }
        }
        self.scene.materials.push(m);
        Ok(MaterialId(self.scene.materials.len() - 1))
    }
}

/// What a named texture reads as where one colour is wanted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureColour {
    /// Its value if constant, else its average over the image or pattern.
    pub colour: Vec3,
    /// Whether it varies over the surface.
    pub varies: bool,
}

impl SceneBuilder {
    /// The colour texture `name` (added before) reads as where one colour is wanted, for a
    /// format that takes one colour from a texture and words its own warning.
    pub fn texture_colour(&self, name: &str) -> Option<TextureColour> {
        let t = self.textures.get(name)?;
        Some(match t.constant() {
            Some(colour) => TextureColour { colour, varies: false },
            None => TextureColour { colour: t.average(), varies: true },
        })
    }
}
