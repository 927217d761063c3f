//! The one builder: scene entities (`scene::entity`) → [`SceneDescription`]. A parser hands it
//! entities in file order; it makes materials and BSDFs (`materials.rs`), textures and the
//! images they read, shared by path (`textures.rs`), meshes, PLY files and tessellated quadrics
//! (`shapes.rs`), lights (`lights.rs`) and the camera, film, sampler and integrator
//! (`options.rs`), and warns about every parameter no one read (`params.rs`). Its vocabulary is
//! pbrt's (v3 and v4 type and parameter names); `docs/scene-entities.md` lists it.
//!
//! Errors are [`SceneError::Syntax`] at the entity's location; warnings are "file:line: ..."
//! and keep the order the entities came in, interleaved with the parser's own ([`SceneBuilder::warn`]).
mod cone_spot;
mod lights;
mod materials;
mod options;
pub mod params;
mod placed;
mod queries;
mod shapes;
mod textures;
mod views;

pub use materials::{named_metal, COPPER};
pub use placed::{PlacedCameraEntity, PlacedLightEntity, TextureColour};
pub use shapes::similarity_scale;
pub use textures::blend;
pub use views::{framing_camera, view_frame};

use super::entity::{
    AreaLightEntity, AreaLightId, InstanceEntity, Location, MaterialEntity, MaterialId, ObjectEntity, ObjectId,
    TextureEntity,
};
use super::{
    AlphaRule, AreaEmission, FilterDesc, InstanceDesc, LightDesc, Material, ObjectDesc, SceneDescription, SceneError,
    SpotFalloff,
};
use crate::texture::{Image, Texture};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Most warnings kept from one scene: a file with 10 000 unmatched `AttributeEnd`s gets the first
/// ones and a count, not 10 000 lines on stderr.
pub const MAX_WARNINGS: usize = 100;

/// Keeps the first [`MAX_WARNINGS`] warnings and a count of the rest.
pub fn cap_warnings(w: &mut Vec<String>) {
    if w.len() > MAX_WARNINGS {
        let more = w.len() - MAX_WARNINGS;
        w.truncate(MAX_WARNINGS);
        w.push(format!("... and {more} more warnings not shown"));
    }
}

/// What the builder may do while it builds.
#[derive(Clone, Copy, Debug)]
pub struct BuildOptions {
    /// Whether entities may name files (PLY meshes, images); off for fuzzing.
    pub files: bool,
    /// Computed normals for meshes without them (`super::normals`).
    pub normals: super::normals::NormalOptions,
    /// The most texels an embedded image may decode to.
    pub max_texels: u64,
    /// The most triangles a `loopsubdiv` shape may subdivide into (less for fuzzing: a few
    /// bytes may ask for millions).
    pub max_subdivided_triangles: u64,
}

impl Default for BuildOptions {
    fn default() -> BuildOptions {
        BuildOptions {
            files: true,
            normals: Default::default(),
            max_texels: crate::texture::image::MAX_TEXELS,
            max_subdivided_triangles: crate::scene::subdivision::MAX_TRIANGLES,
        }
    }
}

/// Entities in, a [`SceneDescription`] out ([`SceneBuilder::finish`]).
pub struct SceneBuilder {
    scene: SceneDescription,
    /// Named textures, float and spectrum ones in one name space (a later one replaces).
    textures: HashMap<String, Texture>,
    /// Images read so far, by (path, encoding): textures naming the same file share it.
    images: HashMap<(PathBuf, String), Arc<Image>>,
    named_materials: HashMap<String, usize>,
    /// Keys of warnings given once (one per approximated material type, ...).
    warned: HashSet<String>,
    /// pbrt-v4 spellings seen: v4 defaults apply (spot lights fall off by smoothstep, the pixel
    /// filter is a Gaussian).
    v4: bool,
    /// Whether the scene named its pixel filter (`PixelFilter`, `<rfilter>`).
    filter_named: bool,
    /// The axes (x, y) of a named Gaussian whose radius took the default, which differs
    /// between pbrt-v3 (2) and v4 (1.5): settled in [`SceneBuilder::finish`], once the whole
    /// file has shown its version.
    gaussian_default_radius: (bool, bool),
    files: bool,
    max_texels: u64,
    max_subdivided_triangles: u64,
    /// Objects begun, by [`ObjectId`]: `Some` while open.
    open_objects: Vec<Option<ObjectDesc>>,
    /// Where each ended object sits in `SceneDescription::objects`.
    placed_objects: Vec<Option<usize>>,
    /// Area lights by [`AreaLightId`].
    area_lights: Vec<AreaEmission>,
    /// The camera's exposure as the file states it, applied in [`SceneBuilder::finish`].
    exposure: Exposure,
}

/// How bright a pbrt camera makes the image, a factor on all the light that reaches the film:
/// pbrt-v4's imaging ratio, exposure time × ISO / 100 (its `rgb`, `gbuffer` and `spectral`
/// films; the exposure time is `shutterclose − shutteropen`), times the film's `scale` (pbrt-v3's
/// `image` film). The defaults make it 1.
#[derive(Clone, Copy, Debug)]
struct Exposure {
    shutter_seconds: f64,
    iso: f64,
    film_scale: f64,
    /// The film is one of pbrt-v4's, whose sensor the ISO and the exposure time drive.
    sensor: bool,
}

impl Default for Exposure {
    fn default() -> Self {
        Exposure { shutter_seconds: 1.0, iso: 100.0, film_scale: 1.0, sensor: false }
    }
}

impl Exposure {
    fn factor(&self) -> f64 {
        let ratio = if self.sensor { self.shutter_seconds * self.iso / 100.0 } else { 1.0 };
        ratio * self.film_scale
    }
}

/// Multiplies every emitter's radiance, intensity or irradiance by `k`: for light transport,
/// which is linear in the emission, the same image as multiplying the film by `k`.
fn scale_emission(scene: &mut SceneDescription, k: f32) {
    for light in &mut scene.lights {
        match light {
            LightDesc::Point { intensity, .. } | LightDesc::Spot { intensity, .. } => *intensity *= k,
            LightDesc::Distant { irradiance, .. } => *irradiance *= k,
            LightDesc::Infinite { radiance } => *radiance *= k,
            LightDesc::InfiniteMap { scale, .. } => *scale *= k,
        }
    }
    let object_shapes = scene.objects.iter_mut().flat_map(|o| o.shapes.iter_mut());
    for emission in scene.shapes.iter_mut().chain(object_shapes).filter_map(|s| s.emission.as_mut()) {
        emission.radiance *= k;
    }
}

/// pbrt-v4's default radius of the Gaussian pixel filter (pbrt-v3's is 2).
const PBRT_V4_GAUSSIAN_RADIUS: f32 = 1.5;

impl SceneBuilder {
    /// A builder for the scene read from `source`; it starts with the default matte material.
    pub fn new(source: &Path, options: BuildOptions) -> SceneBuilder {
        let scene = SceneDescription {
            source: source.to_path_buf(),
            materials: vec![Material::default()],
            normal_options: options.normals,
            ..Default::default()
        };
        SceneBuilder {
            scene,
            textures: HashMap::new(),
            images: HashMap::new(),
            named_materials: HashMap::new(),
            warned: HashSet::new(),
            v4: false,
            filter_named: false,
            gaussian_default_radius: (false, false),
            files: options.files,
            max_texels: options.max_texels,
            max_subdivided_triangles: options.max_subdivided_triangles,
            open_objects: Vec::new(),
            placed_objects: Vec::new(),
            area_lights: Vec::new(),
            exposure: Exposure::default(),
        }
    }

    /// A warning of the parser's, kept in order with the builder's.
    pub fn warn(&mut self, text: String) {
        self.scene.warnings.push(text);
    }

    /// A file the parser read (an included file), for the list of inputs.
    pub fn input(&mut self, path: PathBuf) {
        self.scene.inputs.push(path);
    }

    /// The file uses pbrt-v4 spellings: v4's defaults apply where v3's differ.
    pub fn mark_pbrt_v4(&mut self) {
        self.v4 = true;
    }

    /// Whether v4 defaults apply (a v4 spelling was seen so far).
    pub fn is_pbrt_v4(&self) -> bool {
        self.v4
    }

    /// The scene: warnings capped at [`MAX_WARNINGS`]; where v4 was seen, v4's spot falloff,
    /// v4's stochastic alpha and, unless the file names one, v4's pixel filter (a Gaussian of radius 1.5, σ ½); the
    /// camera's exposure (`Exposure`) as a factor on every emitter. Objects never ended are
    /// dropped (the parser warns).
    pub fn finish(mut self) -> SceneDescription {
        let exposure = self.exposure.factor();
        if exposure != 1.0 {
            scale_emission(&mut self.scene, exposure as f32);
        }
        cap_warnings(&mut self.scene.warnings);
        if self.v4 {
            let scene = &mut self.scene;
            for shape in scene.shapes.iter_mut().chain(scene.objects.iter_mut().flat_map(|o| o.shapes.iter_mut())) {
                if let Some(alpha) = shape.alpha.as_mut().filter(|a| a.rule == AlphaRule::ZeroCuts) {
                    alpha.rule = AlphaRule::Stochastic;
                }
            }
            for light in &mut self.scene.lights {
                if let LightDesc::Spot { falloff, .. } = light {
                    *falloff = SpotFalloff::Smoothstep;
                }
            }
            if !self.filter_named {
                self.scene.film.filter =
                    FilterDesc::Gaussian { radius: glam::Vec2::splat(PBRT_V4_GAUSSIAN_RADIUS), sigma: 0.5 };
            }
            if let FilterDesc::Gaussian { radius, .. } = &mut self.scene.film.filter {
                let (x, y) = self.gaussian_default_radius;
                if x {
                    radius.x = PBRT_V4_GAUSSIAN_RADIUS;
                }
                if y {
                    radius.y = PBRT_V4_GAUSSIAN_RADIUS;
                }
            }
        }
        self.scene
    }

    /// A warning given once per `key` (e.g. one kind of approximation).
    fn note_once(&mut self, key: &str, text: String) {
        if self.warned.insert(key.to_string()) {
            self.scene.warnings.push(text);
        }
    }

    /// Adds an anonymous material.
    pub fn material(&mut self, e: MaterialEntity) -> Result<MaterialId, SceneError> {
        let loc = e.location.to_string();
        let m = self.make_material(&e.kind, &e.params, &loc).map_err(|m| syntax(&e.location, m))?;
        self.scene.materials.push(m);
        Ok(MaterialId(self.scene.materials.len() - 1))
    }

    /// Adds a material under `name` (shapes, `mix` materials and [`Self::find_material`] find
    /// it); returns it and the material the name meant before, if any (a later one wins).
    pub fn named_material(
        &mut self,
        name: &str,
        e: MaterialEntity,
    ) -> Result<(MaterialId, Option<MaterialId>), SceneError> {
        let id = self.material(e)?;
        let before = self.named_materials.insert(name.to_string(), id.0).map(MaterialId);
        Ok((id, before))
    }

    /// The material a name means now.
    pub fn find_material(&self, name: &str) -> Option<MaterialId> {
        self.named_materials.get(name).map(|&i| MaterialId(i))
    }

    /// Adds a named texture for the materials and textures after it.
    pub fn texture(&mut self, e: TextureEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        let dir = e.location.dir();
        let t = self
            .make_texture(&e.class, e.grey, &e.params, e.embedded.as_ref(), &loc, &dir)
            .map_err(|m| syntax(&e.location, m))?;
        self.textures.insert(e.name, t);
        Ok(())
    }

    /// Adds an area light; `None` for a type not supported (warned: the shapes naming it do
    /// not emit).
    pub fn area_light(&mut self, e: AreaLightEntity) -> Result<Option<AreaLightId>, SceneError> {
        let loc = e.location.to_string();
        let emission = self.make_area_light(&e.kind, &e.params, &loc).map_err(|m| syntax(&e.location, m))?;
        Ok(emission.map(|a| {
            self.area_lights.push(a);
            AreaLightId(self.area_lights.len() - 1)
        }))
    }

    /// Opens an object: shapes with `object: Some(id)` go into it until [`Self::end_object`].
    pub fn begin_object(&mut self, e: ObjectEntity) -> ObjectId {
        self.open_objects.push(Some(ObjectDesc { name: e.name, shapes: Vec::new() }));
        self.placed_objects.push(None);
        ObjectId(self.open_objects.len() - 1)
    }

    /// Closes an object: instances may place it from now on.
    pub fn end_object(&mut self, id: ObjectId) {
        if let Some(o) = self.open_objects.get_mut(id.0).and_then(Option::take) {
            self.placed_objects[id.0] = Some(self.scene.objects.len());
            self.scene.objects.push(o);
        }
    }

    /// Places an ended object; an object not ended is an error at the instance.
    pub fn instance(&mut self, e: InstanceEntity) -> Result<(), SceneError> {
        match self.placed_objects.get(e.object.0).copied().flatten() {
            Some(object) => {
                self.scene.instances.push(InstanceDesc { object, world_from_object: e.world_from_object });
                Ok(())
            }
            None => Err(syntax(&e.location, "an instance of an object not ended".into())),
        }
    }
}

/// A builder error at an entity.
fn syntax(location: &Location, message: String) -> SceneError {
    SceneError::Syntax { location: location.to_string(), message }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::entity::{LightEntity, LocatedParam, MaterialRef, ParamSet, ShapeEntity};
    use crate::scene::{Geometry, Param, ParamValue, TriangleMesh};
    use glam::{Mat4, Vec3};

    fn at(line: u32) -> Location {
        Location::new(Arc::from(Path::new("t.pbrt")), line)
    }

    fn set(params: &[(&str, &str, ParamValue)]) -> ParamSet {
        ParamSet::new(
            params
                .iter()
                .map(|(ty, name, value)| LocatedParam {
                    param: Param { ty: ty.to_string(), name: name.to_string(), value: value.clone() },
                    location: at(1),
                    spelling: format!("{ty} {name}"),
                })
                .collect(),
        )
    }

    fn builder() -> SceneBuilder {
        SceneBuilder::new(Path::new("t.pbrt"), BuildOptions { files: false, ..Default::default() })
    }

    fn triangle() -> TriangleMesh {
        TriangleMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            indices: vec![[0, 1, 2]],
            normals: Some(vec![Vec3::Z; 3]),
            ..Default::default()
        }
    }

    #[test]
    fn every_unused_parameter_is_reported_at_its_entity() {
        let mut b = builder();
        let params = set(&[
            ("rgb", "Kd", ParamValue::Numbers(vec![0.2, 0.3, 0.4])),
            ("float", "roughnes", ParamValue::Numbers(vec![0.1])),
            ("string", "colour", ParamValue::Strings(vec!["red".into()])),
        ]);
        let id = b.material(MaterialEntity { kind: "diffuse".into(), params, location: at(4) }).unwrap();
        assert_eq!(id, MaterialId(1));
        let params =
            set(&[("rgb", "I", ParamValue::Numbers(vec![1.0; 3])), ("point", "to", ParamValue::Numbers(vec![0.0; 3]))]);
        let light = LightEntity { kind: "point".into(), params, world_from_light: Mat4::IDENTITY, location: at(7) };
        b.light(light).unwrap();
        let scene = b.finish();
        assert_eq!(
            scene.warnings,
            vec![
                "t.pbrt:4: Material \"diffuse\": parameter \"float roughnes\" not supported, ignored",
                "t.pbrt:4: Material \"diffuse\": parameter \"string colour\" not supported, ignored",
                "t.pbrt:7: LightSource \"point\": parameter \"point to\" not supported, ignored",
            ]
        );
        assert_eq!(scene.materials[1].reflectance.constant(), Some(Vec3::new(0.2, 0.3, 0.4)));
    }

    #[test]
    fn errors_carry_the_entity_location() {
        let mut b = builder();
        let params = set(&[("float", "fov", ParamValue::Numbers(vec![200.0]))]);
        let camera = crate::scene::entity::CameraEntity {
            kind: "perspective".into(),
            params,
            camera_from_world: Mat4::IDENTITY,
            location: at(3),
        };
        let e = b.camera(camera).unwrap_err();
        assert!(e.to_string().contains("t.pbrt:3"), "{e}");
    }

    #[test]
    fn bulk_meshes_take_materials_by_name_emission_and_objects() {
        let mut b = builder();
        let red = set(&[("rgb", "reflectance", ParamValue::Numbers(vec![1.0, 0.0, 0.0]))]);
        let (red_id, before) =
            b.named_material("red", MaterialEntity { kind: "diffuse".into(), params: red, location: at(1) }).unwrap();
        assert_eq!((red_id, before), (MaterialId(1), None));
        let area = AreaLightEntity { kind: "diffuse".into(), params: set(&[]), location: at(2) };
        let area = b.area_light(area).unwrap();
        assert!(area.is_some());
        let mut shape = ShapeEntity::new("mesh", set(&[]), at(3));
        shape.mesh = Some(triangle());
        shape.material = MaterialRef::Name("red".into());
        shape.area_light = area;
        shape.world_from_object = Mat4::from_translation(Vec3::Z);
        b.shape(shape).unwrap();
        let object = b.begin_object(ObjectEntity { name: "o".into(), location: at(4) });
        let mut inside = ShapeEntity::new("mesh", set(&[]), at(5));
        inside.mesh = Some(triangle());
        inside.object = Some(object);
        b.shape(inside).unwrap();
        b.end_object(object);
        let placed = InstanceEntity { object, world_from_object: Mat4::IDENTITY, location: at(6) };
        b.instance(placed).unwrap();
        let scene = b.finish();
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
        assert_eq!(scene.shapes.len(), 1);
        let s = &scene.shapes[0];
        assert_eq!(s.material, 1);
        assert!(s.emission.is_some());
        let Geometry::Triangles(m) = &s.geometry else { panic!("a mesh expected") };
        assert_eq!(m.positions[1], Vec3::new(1.0, 0.0, 1.0));
        assert_eq!((scene.objects.len(), scene.objects[0].shapes.len(), scene.instances.len()), (1, 1, 1));
    }

    #[test]
    fn embedded_images_are_decoded_once_and_named_by_materials() {
        let mut png = Vec::new();
        let pixels = image::RgbImage::from_raw(2, 1, vec![255, 0, 0, 0, 0, 255]).unwrap();
        pixels.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
        let embedded = crate::scene::entity::EmbeddedImage {
            key: "images[0]".into(),
            bytes: Arc::from(png.as_slice()),
            format_hint: "png".into(),
            alpha: false,
        };
        let mut b = builder();
        for name in ["a", "b"] {
            let e = TextureEntity {
                name: name.into(),
                class: "imagemap".into(),
                grey: false,
                params: set(&[]),
                embedded: Some(embedded.clone()),
                location: at(2),
            };
            b.texture(e).unwrap();
        }
        for name in ["a", "b"] {
            let params = set(&[("texture", "reflectance", ParamValue::Strings(vec![name.into()]))]);
            b.material(MaterialEntity { kind: "diffuse".into(), params, location: at(3) }).unwrap();
        }
        let scene = b.finish();
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
        let image = |m: &crate::scene::Material| match &m.reflectance {
            Texture::Image { image, .. } => image.clone(),
            other => panic!("an image texture expected, found {other:?}"),
        };
        let (a, b) = (image(&scene.materials[1]), image(&scene.materials[2]));
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(a.texel(0, 0), Vec3::new(1.0, 0.0, 0.0));
    }

    #[test]
    fn gltf_additions_cone_spots_named_cameras_and_averages() {
        use crate::scene::entity::NamedCameraEntity;
        let mut b = builder();
        let num = |v: f64| ParamValue::Numbers(vec![v]);
        let params = set(&[
            ("rgb", "I", ParamValue::Numbers(vec![2.0; 3])),
            ("point3", "to", ParamValue::Numbers(vec![-0.0, -0.0, -1.0])),
            ("float", "cosconeangle", num(0.5)),
            ("float", "cosfalloffstart", num(0.75)),
        ]);
        let world_from_light = Mat4::from_translation(Vec3::Y);
        b.cone_spot_light(LightEntity { kind: "conespot".into(), params, world_from_light, location: at(1) }).unwrap();
        let params = set(&[
            ("float", "fov", num(30.0)),
            ("integer", "xresolution", num(64.0)),
            ("integer", "yresolution", num(32.0)),
        ]);
        let camera = NamedCameraEntity {
            names: vec!["front".into()],
            params,
            world_from_camera: Mat4::IDENTITY,
            location: at(2),
        };
        b.named_camera(camera).unwrap();
        assert!(b.use_first_named_camera());
        let grey = TextureEntity {
            name: "g".into(),
            class: "constant".into(),
            grey: false,
            params: set(&[("rgb", "value", ParamValue::Numbers(vec![0.25; 3]))]),
            embedded: None,
            location: at(3),
        };
        b.texture(grey).unwrap();
        assert_eq!(b.texture_average("g"), Some(Vec3::splat(0.25)));
        assert_eq!(b.texture_average("missing"), None);
        let params = set(&[("texture", "Kd", ParamValue::Strings(vec!["g".into()]))]);
        let id = b.material(MaterialEntity { kind: "gltf-diffuse".into(), params, location: at(4) }).unwrap();
        let mut shape = ShapeEntity::new("mesh", set(&[]), at(5));
        shape.mesh = Some(triangle());
        shape.material = MaterialRef::Id(id);
        b.shape(shape).unwrap();
        b.drop_unused_default_material();
        let scene = b.finish();
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
        let LightDesc::Spot { position, direction, cos_total, cos_falloff_start, falloff, .. } = scene.lights[0] else {
            panic!("a spot light expected")
        };
        assert_eq!((position, direction, cos_total, cos_falloff_start), (Vec3::Y, -Vec3::Z, 0.5, 0.75));
        assert_eq!(falloff, SpotFalloff::Squared);
        assert_eq!((scene.film.width, scene.film.height, scene.camera.fov_degrees), (64, 32, 30.0));
        assert_eq!(scene.cameras[0].names, ["front"]);
        assert_eq!(scene.materials.len(), 1);
        assert_eq!((scene.materials[0].kind.as_str(), scene.shapes[0].material), ("gltf-diffuse", 0));
    }

    #[test]
    fn an_unsupported_area_light_or_shape_is_warned_and_left_out() {
        let mut b = builder();
        let area = AreaLightEntity { kind: "laser".into(), params: set(&[]), location: at(2) };
        assert_eq!(b.area_light(area).unwrap(), None);
        b.shape(ShapeEntity::new("heightfield", set(&[]), at(3))).unwrap();
        let scene = b.finish();
        assert_eq!(
            scene.warnings,
            vec![
                "t.pbrt:2: AreaLightSource \"laser\" not supported, ignored",
                "t.pbrt:3: Shape \"heightfield\" not supported, skipped"
            ]
        );
        assert!(scene.shapes.is_empty());
    }
}
