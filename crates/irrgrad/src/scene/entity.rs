//! The entity layer between a scene format's parser and the one builder (`scene::build`):
//! what a file says, with where it says it, before anything renderer-specific is made.
//!
//! A parser reads its syntax and keeps its own graphics state (transforms, attribute stacks,
//! name spaces of its own); for each camera, film, material, texture, shape, light and object
//! it hands the builder one entity: a type name, a [`ParamSet`] of located parameters in pbrt's
//! vocabulary, and the state the entity needs (a world-from-object transform, orientation, a
//! material reference). The builder makes materials, textures, meshes and lights from them and
//! reports the parameters nobody read. `docs/scene-entities.md` lists the vocabulary.
use super::{AlphaRule, Param, ParamList, TriangleMesh};
use glam::Mat4;
use std::cell::Cell;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where something is in a scene file: `file:line` or `file:line:column`, as messages say it
/// (`file` alone for line 0, in a format without lines).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file as the parser opened it (relative file names in parameters resolve against
    /// its folder).
    pub file: Arc<Path>,
    pub line: u32,
    pub column: Option<u32>,
}

impl Location {
    pub fn new(file: Arc<Path>, line: u32) -> Location {
        Location { file, line, column: None }
    }

    /// The folder that relative file names given here resolve against.
    pub fn dir(&self) -> PathBuf {
        self.file.parent().map(Path::to_path_buf).unwrap_or_default()
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        // Line 0: a format without lines (glTF), whose messages name the file alone.
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        if let Some(c) = self.column {
            write!(f, ":{c}")?;
        }
        Ok(())
    }
}

/// One parameter with where the file declared it and how it spelled the declaration
/// (`"point3 P"` where `param.ty` is the canonical `point`).
#[derive(Clone, Debug, PartialEq)]
pub struct LocatedParam {
    pub param: Param,
    pub location: Location,
    pub spelling: String,
}

/// The parameters of one entity, looked up by name. Every lookup through [`ParamSet::get`]
/// (and the typed getters) marks the parameter read; [`ParamSet::accept`] marks names a type
/// takes without reading them here. [`ParamSet::unused`] is what is left: the builder reports
/// each of those as "not supported, ignored" at the entity's location.
#[derive(Debug, Default)]
pub struct ParamSet {
    params: Vec<LocatedParam>,
    used: Vec<Cell<bool>>,
}

impl Clone for ParamSet {
    fn clone(&self) -> ParamSet {
        let used = self.used.iter().map(|u| Cell::new(u.get())).collect();
        ParamSet { params: self.params.clone(), used }
    }
}

impl ParamSet {
    pub fn new(params: Vec<LocatedParam>) -> ParamSet {
        let used = params.iter().map(|_| Cell::new(false)).collect();
        ParamSet { params, used }
    }

    /// A list without per-parameter locations: each parameter is located at `location`.
    pub fn from_list(list: ParamList, location: &Location) -> ParamSet {
        let located = list
            .0
            .into_iter()
            .map(|param| {
                let spelling = format!("{} {}", param.ty, param.name);
                LocatedParam { param, location: location.clone(), spelling }
            })
            .collect();
        ParamSet::new(located)
    }

    /// Adds a parameter (a later one of the same name is not seen by lookups: the first wins).
    pub fn push(&mut self, p: LocatedParam) {
        self.params.push(p);
        self.used.push(Cell::new(false));
    }

    pub fn len(&self) -> usize {
        self.params.len()
    }

    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.param.name == name)
    }

    /// The parameter `name`, marked read.
    pub fn get(&self, name: &str) -> Option<&Param> {
        let i = self.index(name)?;
        self.used[i].set(true);
        Some(&self.params[i].param)
    }

    /// The parameter `name` with its location, not marked read.
    pub fn located(&self, name: &str) -> Option<&LocatedParam> {
        self.index(name).map(|i| &self.params[i])
    }

    /// The numbers of `name`, not marked read (for values a type looks at before deciding
    /// whether it takes the parameter).
    pub fn peek_numbers(&self, name: &str) -> Option<&[f64]> {
        self.params[self.index(name)?].param.numbers()
    }

    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        self.get(name)?.numbers()
    }

    pub fn float(&self, name: &str) -> Option<f64> {
        self.get(name)?.float()
    }

    pub fn string(&self, name: &str) -> Option<&str> {
        self.get(name)?.string()
    }

    pub fn bool(&self, name: &str) -> Option<bool> {
        self.get(name)?.bool()
    }

    /// Marks the parameters named in `names` as taken (read elsewhere, or deliberately not at all).
    pub fn accept<'n>(&self, names: impl IntoIterator<Item = &'n str>) {
        for n in names {
            for (p, u) in self.params.iter().zip(&self.used) {
                if p.param.name == n {
                    u.set(true);
                }
            }
        }
    }

    /// Every parameter, in file order.
    pub fn iter(&self) -> impl Iterator<Item = &Param> {
        self.params.iter().map(|p| &p.param)
    }

    /// The parameters never read nor accepted, in file order.
    pub fn unused(&self) -> impl Iterator<Item = &LocatedParam> {
        self.params.iter().zip(&self.used).filter(|(_, u)| !u.get()).map(|(p, _)| p)
    }

    /// The plain list (locations dropped), for settings read later (`IntegratorDesc`).
    pub fn to_list(&self) -> ParamList {
        ParamList(self.iter().cloned().collect())
    }
}

/// A material the builder made: its index in `SceneDescription::materials` (0 is the default
/// matte every scene starts with).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MaterialId(pub usize);

impl MaterialId {
    /// The material shapes get before any is chosen.
    pub const DEFAULT: MaterialId = MaterialId(0);
}

/// How a shape names its material: by what the builder returned, or by a name given to
/// [`crate::scene::build::SceneBuilder::named_material`] (resolved when the shape is built; an
/// unknown name warns and uses the default).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MaterialRef {
    Id(MaterialId),
    Name(String),
}

/// An area light the builder made, for the shapes that emit it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AreaLightId(pub usize);

/// An object (instancing prototype) opened with `SceneBuilder::begin_object`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ObjectId(pub usize);

/// `Camera`: its type, parameters and the camera-from-world transform (pbrt's CTM there).
#[derive(Clone, Debug)]
pub struct CameraEntity {
    pub kind: String,
    pub params: ParamSet,
    pub camera_from_world: Mat4,
    pub location: Location,
}

/// A camera chosen by name (`--camera`) among the scene's several (glTF cameras; irrgrad's
/// addition): `world_from_camera` as the format's convention makes it (camera space looks along
/// +z with +y up), and parameters `"float fov"` (the full vertical field of view, degrees),
/// `"float nearclip"`, `"float farclip"` (depths along the view axis) and an optional
/// `"integer xresolution"`/`"yresolution"` (the film shape it asks for).
#[derive(Clone, Debug)]
pub struct NamedCameraEntity {
    pub names: Vec<String>,
    pub params: ParamSet,
    pub world_from_camera: Mat4,
    pub location: Location,
}

/// `Film`, `Sampler`: a type and its parameters.
#[derive(Clone, Debug)]
pub struct OptionEntity {
    pub kind: String,
    pub params: ParamSet,
    pub location: Location,
}

/// `Integrator` (v2 `SurfaceIntegrator`): kept as a parameter list, read by the settings.
#[derive(Clone, Debug)]
pub struct IntegratorEntity {
    pub kind: String,
    pub params: ParamSet,
    pub dialect: super::Dialect,
    pub location: Location,
}

/// A material (anonymous, or named through `SceneBuilder::named_material`): pbrt's type name
/// (`diffuse`, `conductor`, ...) and parameters; texture parameters name texture entities.
#[derive(Clone, Debug)]
pub struct MaterialEntity {
    pub kind: String,
    pub params: ParamSet,
    pub location: Location,
}

/// A named texture: pbrt's class (`imagemap`, `checkerboard`, ...), whether it is a float
/// texture (`grey`) or a spectrum one, and parameters. Materials refer to it by `name` in
/// `"texture Kd" "name"` parameters added after it.
#[derive(Clone, Debug)]
pub struct TextureEntity {
    pub name: String,
    pub class: String,
    pub grey: bool,
    pub params: ParamSet,
    /// An `imagemap`'s encoded image found inside the scene file (glTF buffer views, data
    /// URIs), used instead of `"string filename"`.
    pub embedded: Option<EmbeddedImage>,
    pub location: Location,
}

/// Encoded image bytes (PNG, JPEG, ...) a parser found inside its file; the builder decodes
/// them once per (`key`, encoding), as it reads files once per path.
#[derive(Clone, Debug)]
pub struct EmbeddedImage {
    /// What names the image in messages and shares it between textures (e.g. `images[2]`).
    pub key: String,
    pub bytes: Arc<[u8]>,
    /// The format as a file extension (`png`, `jpg`), or empty to guess from the bytes.
    pub format_hint: String,
    /// The texture is the image's alpha channel (linear, grey), not its colour.
    pub alpha: bool,
}

/// An area light (`diffuse`) for the shapes that name it.
#[derive(Clone, Debug)]
pub struct AreaLightEntity {
    pub kind: String,
    pub params: ParamSet,
    pub location: Location,
}

/// A light that is not a shape (`point`, `spot`, `distant`, `infinite`), placed by
/// `world_from_light`.
#[derive(Clone, Debug)]
pub struct LightEntity {
    pub kind: String,
    pub params: ParamSet,
    pub world_from_light: Mat4,
    pub location: Location,
}

/// A shape: pbrt's type (`trianglemesh`, `plymesh`, `sphere`, `disk`, `cylinder`, ...; or
/// irrgrad's `mesh`, whose vertices come in bulk in `mesh`), its parameters, how it is placed
/// and what it is made of.
#[derive(Clone, Debug)]
pub struct ShapeEntity {
    pub kind: String,
    pub params: ParamSet,
    pub world_from_object: Mat4,
    /// pbrt's `ReverseOrientation`: normals point the other way (on top of a transform that
    /// swaps handedness).
    pub reverse_orientation: bool,
    pub material: MaterialRef,
    pub area_light: Option<AreaLightId>,
    /// The object it belongs to (placed by instances), or `None` for a shape in the world.
    pub object: Option<ObjectId>,
    /// Object-space vertices of a `mesh` shape, read in bulk by the parser (glTF buffers,
    /// Mitsuba `.serialized`/PLY files): never a list of numbers per value.
    pub mesh: Option<TriangleMesh>,
    /// How the shape's `"alpha"` parameter cuts it out where another format than pbrt says
    /// (glTF's cutoff, Mitsuba's stochastic `mask`); `None`: pbrt's rule of the file's version.
    pub alpha_rule: Option<AlphaRule>,
    pub location: Location,
}

impl ShapeEntity {
    /// A shape with the default material, no emission, in the world, untransformed.
    pub fn new(kind: &str, params: ParamSet, location: Location) -> ShapeEntity {
        ShapeEntity {
            kind: kind.to_string(),
            params,
            world_from_object: Mat4::IDENTITY,
            reverse_orientation: false,
            material: MaterialRef::Id(MaterialId::DEFAULT),
            area_light: None,
            object: None,
            mesh: None,
            alpha_rule: None,
            location,
        }
    }
}

/// The start of an object definition (an instancing prototype).
#[derive(Clone, Debug)]
pub struct ObjectEntity {
    pub name: String,
    pub location: Location,
}

/// One placement of an object ended before it.
#[derive(Clone, Debug)]
pub struct InstanceEntity {
    pub object: ObjectId,
    pub world_from_object: Mat4,
    pub location: Location,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::ParamValue;

    fn at(line: u32) -> Location {
        Location::new(Arc::from(Path::new("dir/scene.pbrt")), line)
    }

    fn param(ty: &str, name: &str, value: ParamValue, line: u32) -> LocatedParam {
        LocatedParam {
            param: Param { ty: ty.into(), name: name.into(), value },
            location: at(line),
            spelling: format!("{ty} {name}"),
        }
    }

    #[test]
    fn locations_print_as_messages_say_them() {
        assert_eq!(at(7).to_string(), "dir/scene.pbrt:7");
        let mut l = at(7);
        l.column = Some(3);
        assert_eq!(l.to_string(), "dir/scene.pbrt:7:3");
        assert_eq!(l.dir(), Path::new("dir"));
        assert_eq!(Location::new(Arc::from(Path::new("scene.gltf")), 0).to_string(), "scene.gltf");
    }

    #[test]
    fn reads_and_accepts_leave_the_rest_unused() {
        let set = ParamSet::new(vec![
            param("float", "fov", ParamValue::Numbers(vec![45.0]), 2),
            param("string", "name", ParamValue::Strings(vec!["a".into()]), 3),
            param("bool", "flag", ParamValue::Bools(vec![true]), 4),
            param("float", "typo", ParamValue::Numbers(vec![1.0]), 5),
        ]);
        assert_eq!(set.float("fov"), Some(45.0));
        assert_eq!(set.peek_numbers("typo"), Some(&[1.0][..]));
        set.accept(["flag"]);
        let unused: Vec<(&str, u32)> = set.unused().map(|p| (p.param.name.as_str(), p.location.line)).collect();
        assert_eq!(unused, vec![("name", 3), ("typo", 5)]);
        assert_eq!(set.string("name"), Some("a"));
        assert_eq!(set.unused().count(), 1);
        // A clone keeps what was read.
        assert_eq!(set.clone().unused().count(), 1);
        assert_eq!(set.to_list().0.len(), 4);
    }

    #[test]
    fn a_plain_list_is_located_at_its_entity() {
        let list =
            ParamList(vec![Param { ty: "rgb".into(), name: "Kd".into(), value: ParamValue::Numbers(vec![1.0; 3]) }]);
        let set = ParamSet::from_list(list, &at(9));
        let p = set.located("Kd").unwrap();
        assert_eq!((p.location.line, p.spelling.as_str()), (9, "rgb Kd"));
        assert!(set.get("missing").is_none());
        assert_eq!(set.unused().count(), 1);
    }
}
