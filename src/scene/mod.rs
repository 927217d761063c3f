//! The scene description: everything a scene file says, in world space, independent of Embree.
//!
//! Loaders (`pbrt`, `ply`, `obj`) produce a [`SceneDescription`]; `world` turns it into an Embree
//! scene plus the per-geometry data the integrators need. Data flows one way.

pub mod obj;
pub mod pbrt;
pub mod ply;
pub mod tessellate;

use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};

/// Errors while reading a scene or mesh file. `location` is "file:line" where there is one.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{location}: {message}")]
    Syntax { location: String, message: String },
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: {message}")]
    Mesh { path: String, message: String },
}

impl SceneError {
    pub fn io(path: &Path, source: std::io::Error) -> SceneError {
        SceneError::Io { path: path.display().to_string(), source }
    }
}

/// Which pbrt dialect a file was written in; it decides what `maxdepth` means.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Dialect {
    /// pbrt-v2 (`SurfaceIntegrator`): maxdepth N = N indirect bounces.
    V2,
    /// pbrt-v3 / v4 (`Integrator`): maxdepth N = N path segments, so N - 1 bounces.
    #[default]
    V3,
}

/// One parameter value list from a scene file, e.g. `"float fov" [ 45 ]`.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Numbers(Vec<f64>),
    Strings(Vec<String>),
    Bools(Vec<bool>),
}

/// A typed, named parameter: `"type name" value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub ty: String,
    pub name: String,
    pub value: ParamValue,
}

/// The parameters of one directive, looked up by name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamList(pub Vec<Param>);

impl ParamList {
    pub fn get(&self, name: &str) -> Option<&Param> {
        self.0.iter().find(|p| p.name == name)
    }
    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        match &self.get(name)?.value {
            ParamValue::Numbers(v) => Some(v),
            _ => None,
        }
    }
    pub fn float(&self, name: &str) -> Option<f64> {
        self.numbers(name).and_then(|v| v.first().copied())
    }
    pub fn string(&self, name: &str) -> Option<&str> {
        match &self.get(name)?.value {
            ParamValue::Strings(v) => v.first().map(|s| s.as_str()),
            _ => None,
        }
    }
    pub fn bool(&self, name: &str) -> Option<bool> {
        match &self.get(name)?.value {
            ParamValue::Bools(v) => v.first().copied(),
            ParamValue::Strings(v) => v.first().map(|s| s == "true"),
            _ => None,
        }
    }
}

/// A perspective camera as pbrt defines it: camera space is left-handed, looking along +z with
/// +y up and +x to the right in the image.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraDesc {
    pub world_from_camera: Mat4,
    /// Full field of view of the shorter image axis, in degrees.
    pub fov_degrees: f32,
    /// Explicit screen window [xmin, xmax, ymin, ymax]; `None` = pbrt's default from the aspect.
    pub screen_window: Option<[f32; 4]>,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc { world_from_camera: Mat4::IDENTITY, fov_degrees: 90.0, screen_window: None }
    }
}

/// Image size and the output name the scene asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmDesc {
    pub width: u32,
    pub height: u32,
    pub filename: Option<String>,
}

impl Default for FilmDesc {
    fn default() -> Self {
        FilmDesc { width: 640, height: 480, filename: None }
    }
}

/// The integrator the scene names and its raw parameters (each integrator reads its own).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IntegratorDesc {
    pub name: String,
    pub params: ParamList,
    pub dialect: Dialect,
    /// "file:line" of the `Integrator` directive (empty when the scene has none), for warnings
    /// about parameters the integrator does not use.
    pub location: String,
}

/// A material reduced to what irrgrad renders: a Lambertian reflectance.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The scene file's material type (`matte`, `plastic`, ...), for `info` and warnings.
    pub kind: String,
    pub reflectance: Vec3,
}

impl Default for Material {
    fn default() -> Self {
        Material { kind: "matte".into(), reflectance: Vec3::splat(0.5) }
    }
}

/// Diffuse emission of an area light (`AreaLightSource "diffuse"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaEmission {
    pub radiance: Vec3,
    pub two_sided: bool,
}

/// A triangle mesh in world space (or object space inside an `ObjectBegin` block).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    pub positions: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
    /// Per-vertex shading normals, if the file gave them. When present, each triangle's
    /// geometric normal is flipped to agree with them (pbrt's rule).
    pub normals: Option<Vec<Vec3>>,
    /// The outward side is -(p1 - p0) x (p2 - p0): `ReverseOrientation` XOR a transform that
    /// swaps handedness.
    pub flip_orientation: bool,
}

/// The surface of a shape.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    Triangles(TriangleMesh),
    /// A full sphere; partial spheres, disks and cylinders are tessellated into `Triangles`.
    Sphere {
        center: Vec3,
        radius: f32,
        flip_orientation: bool,
    },
}

/// A shape with its material (index into `SceneDescription::materials`) and optional emission.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    pub geometry: Geometry,
    pub material: usize,
    pub emission: Option<AreaEmission>,
}

/// A named object (`ObjectBegin`/`End`); its shapes are in object space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjectDesc {
    pub name: String,
    pub shapes: Vec<Shape>,
}

/// One `ObjectInstance`: an object placed by an object-to-world transform.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceDesc {
    pub object: usize,
    pub world_from_object: Mat4,
}

/// How a spot light falls off between its falloff start and its cone edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpotFalloff {
    /// pbrt-v3: ((cos θ − cos total) / (cos start − cos total))⁴.
    Quartic,
    /// pbrt-v4: smoothstep between the same two cosines.
    Smoothstep,
}

/// A light that is not a shape. All vectors are in world space.
#[derive(Clone, Debug, PartialEq)]
pub enum LightDesc {
    /// Intensity in W/sr.
    Point { position: Vec3, intensity: Vec3 },
    Spot {
        position: Vec3,
        /// Unit vector along the cone axis.
        direction: Vec3,
        intensity: Vec3,
        /// cos of the cone half-angle (edge).
        cos_total: f32,
        /// cos of the angle where the falloff begins (coneangle − conedeltaangle).
        cos_falloff_start: f32,
        falloff: SpotFalloff,
    },
    /// Light travelling along `direction` (unit); `irradiance` at normal incidence.
    Distant { direction: Vec3, irradiance: Vec3 },
    /// Constant radiance from every direction.
    Infinite { radiance: Vec3 },
}

/// Everything a scene file describes.
#[derive(Clone, Debug, Default)]
pub struct SceneDescription {
    /// The file this came from (relative paths resolve against its folder).
    pub source: PathBuf,
    pub camera: CameraDesc,
    pub film: FilmDesc,
    pub pixel_samples: Option<u32>,
    pub integrator: IntegratorDesc,
    pub materials: Vec<Material>,
    pub shapes: Vec<Shape>,
    pub objects: Vec<ObjectDesc>,
    pub instances: Vec<InstanceDesc>,
    pub lights: Vec<LightDesc>,
    /// Non-fatal problems (unknown directives, approximated materials), each with file:line.
    pub warnings: Vec<String>,
}

impl SceneDescription {
    /// Triangles as rendered: world shapes plus every instance's object (tessellated quadrics
    /// included; full spheres are not triangles).
    pub fn triangle_count(&self) -> usize {
        let in_shapes = |shapes: &[Shape]| -> usize {
            shapes
                .iter()
                .map(|s| match &s.geometry {
                    Geometry::Triangles(m) => m.indices.len(),
                    Geometry::Sphere { .. } => 0,
                })
                .sum()
        };
        in_shapes(&self.shapes)
            + self.instances.iter().map(|i| in_shapes(&self.objects[i.object].shapes)).sum::<usize>()
    }

    /// Shapes that emit light (world shapes and instanced ones).
    pub fn area_light_count(&self) -> usize {
        let emitting = |shapes: &[Shape]| shapes.iter().filter(|s| s.emission.is_some()).count();
        emitting(&self.shapes) + self.instances.iter().map(|i| emitting(&self.objects[i.object].shapes)).sum::<usize>()
    }
}

/// Loads a scene by its extension: `.pbrt` (optionally `.gz`), `.obj`, `.ply`. A bare mesh gets
/// a default camera framing its bounds, a matte material and a light from the camera.
pub fn load(path: &Path) -> Result<SceneDescription, SceneError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
    let stem = name.strip_suffix(".gz").unwrap_or(&name);
    if stem.ends_with(".obj") || stem.ends_with(".ply") {
        let mesh = if stem.ends_with(".obj") { obj::load(path)? } else { ply::load(path)? };
        Ok(mesh_scene(path, mesh))
    } else {
        pbrt::load(path)
    }
}

/// Wraps a bare mesh in a scene: camera in front of its bounds, a headlight and a dim sky.
pub fn mesh_scene(path: &Path, mesh: TriangleMesh) -> SceneDescription {
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let eye = center + Vec3::new(0.0, 0.3, 1.0).normalize() * radius * 2.8;
    let world_from_camera = crate::transform::look_at(eye, center, Vec3::Y).inverse();
    SceneDescription {
        source: path.to_path_buf(),
        camera: CameraDesc { world_from_camera, fov_degrees: 45.0, screen_window: None },
        film: FilmDesc { width: 512, height: 512, filename: None },
        materials: vec![Material::default()],
        shapes: vec![Shape { geometry: Geometry::Triangles(mesh), material: 0, emission: None }],
        lights: vec![
            LightDesc::Point { position: eye + Vec3::Y * radius, intensity: Vec3::splat(radius * radius * 4.0) },
            LightDesc::Infinite { radiance: Vec3::splat(0.2) },
        ],
        ..Default::default()
    }
}
