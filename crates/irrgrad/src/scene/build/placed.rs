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
        let spec = [("fov", Want::Num), ("lensradius", Want::Num), ("focaldistance", Want::Num)];
        params::check(&e.params, &spec, "Camera", &loc, &mut self.scene.warnings)
            .map_err(|m| syntax(&e.location, m))?;
        let (lens_radius, focal_distance) = super::options::lens(&e.params).map_err(|m| syntax(&e.location, m))?;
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
        (cam.lens_radius, cam.focal_distance) = (lens_radius, focal_distance);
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
                let irradiance = non_negative(color(p, "L", &mut cx).unwrap_or(Vec3::ONE), &what, "L").map_err(err)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::Bsdf;
    use crate::scene::entity::{LocatedParam, TextureEntity};
    use crate::scene::{Param, ParamValue};
    use std::path::Path;
    use std::sync::Arc;

    fn at(line: u32) -> Location {
        Location::new(Arc::from(Path::new("t.xml")), line)
    }

    fn numbers(ty: &str, name: &str, v: &[f64]) -> LocatedParam {
        let param = Param { ty: ty.into(), name: name.into(), value: ParamValue::Numbers(v.to_vec()) };
        LocatedParam { param, location: at(1), spelling: format!("{ty} {name}") }
    }

    fn builder() -> SceneBuilder {
        SceneBuilder::new(Path::new("t.xml"), super::super::BuildOptions { files: false, ..Default::default() })
    }

    #[test]
    fn placed_cameras_and_lights_keep_what_the_format_computed() {
        let mut b = builder();
        let world_from_camera = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0));
        let camera = PlacedCameraEntity {
            params: ParamSet::new(vec![numbers("float", "fov", &[40.0])]),
            world_from_camera,
            fov_axis: FovAxis::Y,
            near_clip: 0.5,
            far_clip: 10.0,
            location: at(2),
        };
        b.placed_camera(camera).unwrap();
        let spot = PlacedLightEntity {
            kind: "spot".into(),
            params: ParamSet::new(vec![
                numbers("rgb", "I", &[1.0, 2.0, 3.0]),
                numbers("float", "coneangle", &[20.0]),
                numbers("float", "falloffstart", &[15.0]),
            ]),
            position: Vec3::X,
            direction: Vec3::Y,
            world_from_light: Mat3::IDENTITY,
            location: at(3),
        };
        b.placed_light(spot).unwrap();
        let scene = b.finish();
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
        let c = &scene.camera;
        assert_eq!((c.world_from_camera, c.fov_degrees, c.fov_axis), (world_from_camera, 40.0, FovAxis::Y));
        assert_eq!((c.near_clip, c.far_clip), (0.5, 10.0));
        let LightDesc::Spot { position, direction, cos_falloff_start, falloff, .. } = scene.lights[0] else {
            panic!("a spot expected")
        };
        assert_eq!((position, direction, falloff), (Vec3::X, Vec3::Y, SpotFalloff::Smoothstep));
        assert_eq!(cos_falloff_start, 15f64.to_radians().cos() as f32);
    }

    #[test]
    fn a_material_takes_another_reflectance_and_textures_read_as_one_colour() {
        let mut b = builder();
        let texture = TextureEntity {
            name: "t".into(),
            class: "constant".into(),
            grey: false,
            params: ParamSet::new(vec![numbers("rgb", "value", &[0.25, 0.5, 0.75])]),
            embedded: None,
            location: at(1),
        };
        b.texture(texture).unwrap();
        let read = b.texture_colour("t").unwrap();
        assert_eq!(read, TextureColour { colour: Vec3::new(0.25, 0.5, 0.75), varies: false });
        assert!(b.texture_colour("none").is_none());
        let mirror = MaterialEntity { kind: "mirror".into(), params: ParamSet::default(), location: at(2) };
        let reflectance = ParamSet::new(vec![LocatedParam {
            param: Param {
                ty: "texture".into(),
                name: "reflectance".into(),
                value: ParamValue::Strings(vec!["t".into()]),
            },
            location: at(2),
            spelling: "texture reflectance".into(),
        }]);
        let id = b.material_with_reflectance(mirror, &reflectance).unwrap();
        let scene = b.finish();
        let m = &scene.materials[id.0];
        assert!(matches!(m.bsdf, Bsdf::Mirror { .. }));
        assert_eq!(m.reflectance.constant(), Some(Vec3::new(0.25, 0.5, 0.75)));
    }
}
