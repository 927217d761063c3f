//! The scene description: everything a scene file says, in world space, independent of Embree.
//!
//! Loaders (`pbrt`, `ply`, `obj`, `gltf`) produce a [`SceneDescription`]; [`load_with_options`]
//! finishes it (the `--camera` choice, the `--environment` light, the renderability checks);
//! `world` turns it into an Embree scene plus the per-geometry data the integrators need. Data
//! flows one way.

pub mod build;
pub mod entity;
pub mod fingerprint;
pub mod format;
pub mod gltf;
pub mod mitsuba;
pub mod normals;
pub mod obj;
pub mod pbrt;
pub mod ply;
pub mod spectrum;
pub mod subdivision;
pub mod tessellate;

pub use fingerprint::scene_fingerprint;
pub use format::SceneFormat;
pub use irrgrad_math::crop::CropRequest;
pub use irrgrad_math::message::{clip, ECHO_MAX_CHARS};
pub use irrgrad_math::params::{Param, ParamList, ParamValue};

pub use crate::pixel_filter::FilterDesc;
pub use crate::sample_clamp::SampleClamp;
use crate::texture::{Image, Texture};
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Errors while reading a scene or mesh file. `location` is "file:line" where there is one.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{location}: {message}")]
    Syntax { location: String, message: String },
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: {message}")]
    Mesh { path: String, message: String },
    /// The file itself is unusable: not a regular file, not UTF-8 text, a gzip bomb.
    #[error("{path}: {message}")]
    Input { path: String, message: String },
    /// The file is in a format no loader reads (yet): Mitsuba XML, or unrecognised.
    #[error("{path}: {message}")]
    Format { path: String, format: SceneFormat, message: String },
    /// A glTF file is malformed or unusable (with its JSON line:column, JSON path or GLB byte).
    #[error(transparent)]
    Gltf(#[from] Box<gltf::GltfError>),
}

impl SceneError {
    pub fn io(path: &Path, source: std::io::Error) -> SceneError {
        SceneError::Io { path: path.display().to_string(), source }
    }

    /// The cause alone, without the file or location prefix, for callers that name the file
    /// themselves (so a message never says the path twice).
    pub fn cause(&self) -> String {
        match self {
            SceneError::Syntax { message, .. }
            | SceneError::Mesh { message, .. }
            | SceneError::Input { message, .. }
            | SceneError::Format { message, .. } => message.clone(),
            SceneError::Io { source, .. } => source.to_string(),
            SceneError::Gltf(e) => e.cause(),
        }
    }
}

/// Decompressed gzip data may be at most this many times the compressed size ...
pub const GZIP_MAX_RATIO: u64 = 64;
/// ... but always at least this much (small files that compress very well) ...
pub const GZIP_MIN_LIMIT: u64 = 64 << 20;
/// ... and never more than this (4 GiB).
pub const GZIP_MAX_LIMIT: u64 = 4 << 30;

/// The most bytes a gzip stream of `compressed` bytes may decompress to.
pub fn gunzip_limit(compressed: usize) -> u64 {
    (compressed as u64).saturating_mul(GZIP_MAX_RATIO).clamp(GZIP_MIN_LIMIT, GZIP_MAX_LIMIT)
}

/// The bytes of a file as the loaders see them: gunzipped when they start with the gzip magic
/// (1f 8b), refusing output beyond [`gunzip_limit`] (a gzip bomb), else unchanged. `path`
/// names the file in errors.
pub fn read_bounded<'a>(raw: &'a [u8], path: &Path) -> Result<std::borrow::Cow<'a, [u8]>, SceneError> {
    let rule = format!(
        "{GZIP_MAX_RATIO}x its {} compressed bytes, at least {} MiB, at most {} GiB",
        raw.len(),
        GZIP_MIN_LIMIT >> 20,
        GZIP_MAX_LIMIT >> 30
    );
    gunzip(raw, path, gunzip_limit(raw.len()), &rule)
}

/// [`read_bounded`] with an explicit limit on the decompressed size (the fuzz target uses a
/// small one, so that its 1 s timeout finds slow decoding rather than legitimate throughput).
pub fn read_bounded_with_limit<'a>(
    raw: &'a [u8],
    path: &Path,
    limit: u64,
) -> Result<std::borrow::Cow<'a, [u8]>, SceneError> {
    gunzip(raw, path, limit, "the limit given")
}

fn gunzip<'a>(raw: &'a [u8], path: &Path, limit: u64, rule: &str) -> Result<std::borrow::Cow<'a, [u8]>, SceneError> {
    use std::io::Read;
    if !raw.starts_with(&[0x1f, 0x8b]) {
        return Ok(std::borrow::Cow::Borrowed(raw));
    }
    let mut out = Vec::with_capacity(raw.len().saturating_mul(4).min(limit as usize));
    let decoder = flate2::read::MultiGzDecoder::new(raw);
    decoder.take(limit + 1).read_to_end(&mut out).map_err(|e| SceneError::Input {
        path: path.display().to_string(),
        message: format!("not valid gzip data ({e})"),
    })?;
    if out.len() as u64 > limit {
        return Err(SceneError::Input {
            path: path.display().to_string(),
            message: format!(
                "gzip data decompresses to more than {limit} bytes ({rule}); refusing it as a likely gzip bomb"
            ),
        });
    }
    Ok(std::borrow::Cow::Owned(out))
}

/// Refuses anything but a regular file (`/dev/zero`, a FIFO, a folder).
pub(crate) fn check_regular(path: &Path) -> Result<(), SceneError> {
    let meta = std::fs::metadata(path).map_err(|e| SceneError::io(path, e))?;
    if !meta.is_file() {
        let what = if meta.is_dir() { "a folder" } else { "a device, FIFO or socket" };
        return Err(SceneError::Input {
            path: path.display().to_string(),
            message: format!("not a regular file ({what}); scene and mesh inputs must be regular files"),
        });
    }
    Ok(())
}

/// Reads an input file whole: only regular files (not `/dev/zero`, a FIFO or a folder), then
/// [`read_bounded`].
pub fn read_input(path: &Path) -> Result<Vec<u8>, SceneError> {
    check_regular(path)?;
    let raw = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    match read_bounded(&raw, path)? {
        std::borrow::Cow::Borrowed(_) => Ok(raw),
        std::borrow::Cow::Owned(v) => Ok(v),
    }
}

/// Which dialect a scene file was written in; it decides what its path depth means.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Dialect {
    /// pbrt-v2 (`SurfaceIntegrator`): maxdepth N = N indirect bounces.
    V2,
    /// pbrt-v3 / v4 (`Integrator`): maxdepth N = N path segments, so N - 1 bounces.
    #[default]
    V3,
    /// Mitsuba 3: `max_depth` N counts the camera vertex too (1 = emitters seen directly, 2 =
    /// direct light), so N - 2 bounces; -1 = unlimited.
    Mitsuba,
}

/// A perspective camera as pbrt defines it: camera space is left-handed, looking along +z with
/// +y up and +x to the right in the image.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraDesc {
    pub world_from_camera: Mat4,
    /// Full field of view along `fov_axis`, in degrees.
    pub fov_degrees: f32,
    /// Explicit screen window [xmin, xmax, ymin, ymax]; `None` = pbrt's default from the aspect.
    pub screen_window: Option<[f32; 4]>,
    /// Which extent of the image `fov_degrees` spans (pbrt: the shorter one).
    pub fov_axis: FovAxis,
    /// Camera rays start and end at these depths along the view axis (Mitsuba's `near_clip`,
    /// `far_clip`); pbrt's are 0 and infinity.
    pub near_clip: f32,
    pub far_clip: f32,
    /// A thin lens of this radius (camera-space units) focused at `focal_distance` along the
    /// view axis (pbrt's `lensradius`, `focaldistance`; Mitsuba's `thinlens`): depth of field.
    /// 0: a pinhole.
    pub lens_radius: f32,
    pub focal_distance: f32,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            world_from_camera: Mat4::IDENTITY,
            fov_degrees: 90.0,
            screen_window: None,
            fov_axis: FovAxis::Smaller,
            near_clip: 0.0,
            far_clip: f32::INFINITY,
            lens_radius: 0.0,
            focal_distance: 1e6,
        }
    }
}

/// One of the cameras a scene file places (glTF nodes with a camera), for `--camera`.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedCamera {
    /// The names `--camera` accepts for it (a glTF camera's name and its node's); may be empty.
    pub names: Vec<String>,
    pub camera: CameraDesc,
    /// The image size this camera asks for (from a glTF `aspectRatio`), if any.
    pub film_size: Option<(u32, u32)>,
}

/// What the command line adds to a scene when it is loaded: how meshes without normals are
/// shaded, which of its cameras renders (`--camera`), and a uniform environment
/// (`--environment`). Applied by [`load_with_options`] to every format.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    pub normals: normals::NormalOptions,
    /// A camera name or index among [`SceneDescription::cameras`]; `None` = the scene's first.
    pub camera: Option<String>,
    /// Radiance of a uniform environment light added to the scene.
    pub environment: Option<Vec3>,
    /// `-D NAME=VALUE` substitutions for Mitsuba XML scenes.
    pub defines: Vec<mitsuba::Define>,
}

/// The image extent a field of view spans (Mitsuba's `fov_axis`; pbrt always uses `Smaller`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Diagonal,
    Smaller,
    Larger,
}

/// Image size and the output name the scene asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmDesc {
    pub width: u32,
    pub height: u32,
    pub filename: Option<String>,
    /// Part of the image to render (`cropwindow` / `pixelbounds`), `None` = all of it.
    pub crop: Option<CropRequest>,
    /// The reconstruction filter the scene names (`PixelFilter`, `rfilter`); when it names
    /// none, its format's default (pbrt-v4 and Mitsuba: a Gaussian; otherwise the one-pixel box).
    pub filter: FilterDesc,
    /// The limits on a camera sample's radiance (pbrt's `maxcomponentvalue`,
    /// `maxsampleluminance`); none by default.
    pub clamp: SampleClamp,
}

impl Default for FilmDesc {
    fn default() -> Self {
        FilmDesc {
            width: 640,
            height: 480,
            filename: None,
            crop: None,
            filter: FilterDesc::default(),
            clamp: SampleClamp::default(),
        }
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

/// A material as irrgrad renders it: a diffuse reflectance plus how the rest scatters.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The scene file's material type (`matte`, `plastic`, ...), for `info` and warnings.
    pub kind: String,
    /// The diffuse reflectance (`Kd`, v4 `reflectance`): a constant or a texture of (u, v).
    pub reflectance: Texture,
    /// The non-diffuse scattering ([`crate::bsdf::Bsdf::Diffuse`] for matte).
    pub bsdf: crate::bsdf::Bsdf,
}

impl Material {
    /// A Lambertian material of albedo `reflectance`.
    pub fn matte(reflectance: Vec3) -> Material {
        Material { kind: "matte".into(), reflectance: Texture::Constant(reflectance), bsdf: crate::bsdf::Bsdf::Diffuse }
    }
}

impl Default for Material {
    fn default() -> Self {
        Material::matte(Vec3::splat(0.5))
    }
}

/// Diffuse emission of an area light (`AreaLightSource "diffuse"`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AreaEmission {
    pub radiance: Vec3,
    pub two_sided: bool,
    /// Light samples per camera sample (pbrt-v2/v3 `"integer nsamples"`), stratified over the
    /// light; 0 reads as 1.
    pub samples: u32,
}

/// A triangle mesh in world space (or object space inside an `ObjectBegin` block).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    pub positions: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
    /// Per-vertex shading normals, if the file gave them. When present, each triangle's
    /// geometric normal is flipped to agree with them (pbrt's rule).
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates, if the file gave them; without them a triangle's
    /// vertices get pbrt's default (0,0), (1,0), (1,1) (nothing is stored).
    pub uvs: Option<Vec<Vec2>>,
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
    /// Where the surface is there at all (alpha cut-outs); `None`: everywhere.
    pub alpha: Option<AlphaMask>,
}

/// A shape's alpha (pbrt's `"alpha"`, a float or a float texture): where it is below 1, rays
/// may pass through the surface as if it were not there (`crate::alpha`).
#[derive(Clone, Debug, PartialEq)]
pub struct AlphaMask {
    /// α at the surface coordinates (its first channel).
    pub texture: Texture,
    pub rule: AlphaRule,
}

/// The surface coordinates at barycentric (`b1`, `b2`) of the triangle of vertices `tri`:
/// interpolated per-vertex `uvs`, or pbrt's default (0,0), (1,0), (1,1) without them; `None`
/// where `uvs` has no entry for a vertex.
pub fn triangle_uv(uvs: Option<&[Vec2]>, tri: [u32; 3], b1: f32, b2: f32) -> Option<Vec2> {
    let Some(uvs) = uvs else { return Some(Vec2::new(b1 + b2, b2)) };
    let [a, b, c] = tri.map(|i| uvs.get(i as usize));
    Some(*a? * (1.0 - b1 - b2) + *b? * b1 + *c? * b2)
}

impl AlphaMask {
    /// Whether every hit is kept: a constant α that no ray passes under the rule (the
    /// stochastic rule's ray numbers are below 1).
    pub fn keeps_everything(&self) -> bool {
        self.texture.constant().is_some_and(|c| self.rule.keeps(c.x, || 1.0))
    }

    /// Whether no hit is ever kept: a constant α that every rule passes (0, or below a cutoff).
    pub fn keeps_nothing(&self) -> bool {
        let Some(alpha) = self.texture.constant().map(|c| c.x) else { return false };
        match self.rule {
            AlphaRule::Cutoff(cut) => alpha < cut,
            // pbrt's rules both pass every ray where α is 0 (and only there for sure).
            AlphaRule::ZeroCuts | AlphaRule::Stochastic => alpha <= 0.0,
        }
    }
}

/// What a ray does where α is below 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaRule {
    /// Passes where α is exactly 0 (pbrt-v2/v3).
    ZeroCuts,
    /// Meets the surface with probability α, decided by a hash of the ray (pbrt-v4).
    Stochastic,
    /// Meets the surface where α reaches the cutoff (glTF's `alphaMode` MASK).
    Cutoff(f32),
}

impl AlphaRule {
    /// Whether a hit where the mask reads `alpha` counts; `ray` is the ray's number in [0, 1)
    /// (`crate::alpha::ray_number`), asked only by the stochastic rule.
    pub fn keeps(&self, alpha: f32, ray: impl FnOnce() -> f32) -> bool {
        match *self {
            AlphaRule::ZeroCuts => alpha != 0.0,
            AlphaRule::Stochastic => alpha >= 1.0 || (alpha > 0.0 && ray() < alpha),
            AlphaRule::Cutoff(c) => alpha >= c,
        }
    }
}

impl Shape {
    /// Triangles of the shape's mesh (0 for a full sphere).
    pub fn triangle_count(&self) -> usize {
        match &self.geometry {
            Geometry::Triangles(m) => m.indices.len(),
            Geometry::Sphere { .. } => 0,
        }
    }

    /// Triangles of all of `shapes` together.
    pub fn triangles_in(shapes: &[Shape]) -> usize {
        shapes.iter().map(Shape::triangle_count).sum()
    }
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
    /// glTF `KHR_lights_punctual`'s reference falloff: the same linear ramp between the two
    /// cosines, squared.
    Squared,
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
    /// Radiance from a map (`infinite` with `filename`/`mapname`; lat-long, or pbrt-v4's
    /// equal-area square), times `scale`; `world_from_light` is the CTM's linear part at the
    /// `LightSource` (see [`crate::environment`]).
    InfiniteMap {
        filename: String,
        image: Arc<Image>,
        layout: crate::environment::MapLayout,
        scale: Vec3,
        world_from_light: Mat3,
    },
}

/// Everything a scene file describes.
#[derive(Clone, Debug, Default)]
pub struct SceneDescription {
    /// The file this came from (relative paths resolve against its folder).
    pub source: PathBuf,
    /// The camera that renders: the file's (its first, for formats with several), or the one
    /// `--camera` chose.
    pub camera: CameraDesc,
    /// Every camera the file places, when it can place several (glTF); empty for pbrt and
    /// bare meshes, whose one camera is `camera`.
    pub cameras: Vec<NamedCamera>,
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
    /// Every file the loader read: the scene, each Include/Import, each mesh file (so a command
    /// can refuse an output path that is one of its inputs).
    pub inputs: Vec<PathBuf>,
    /// What the loader did for meshes without normals ([`normals::NormalOptions`]).
    pub normal_options: normals::NormalOptions,
    /// Meshes that were given computed vertex normals ([`normals::complete`]).
    pub computed_normals: usize,
}

impl SceneDescription {
    /// Triangles as rendered: world shapes plus every instance's object (tessellated quadrics
    /// included; full spheres are not triangles).
    pub fn triangle_count(&self) -> usize {
        Shape::triangles_in(&self.shapes)
            + self.instances.iter().map(|i| Shape::triangles_in(&self.objects[i.object].shapes)).sum::<usize>()
    }

    /// Shapes that emit light (world shapes and instanced ones).
    pub fn area_light_count(&self) -> usize {
        let emitting = |shapes: &[Shape]| shapes.iter().filter(|s| s.emission.is_some()).count();
        emitting(&self.shapes) + self.instances.iter().map(|i| emitting(&self.objects[i.object].shapes)).sum::<usize>()
    }
}

/// Loads a scene in the format [`SceneFormat::of_file`] finds (pbrt, Mitsuba 3 XML, OBJ, PLY,
/// each optionally gzipped, and glTF 2.0; other formats are an error naming them). A bare mesh gets a default
/// camera framing its bounds, a matte material and a light from the camera.
pub fn load(path: &Path) -> Result<SceneDescription, SceneError> {
    load_with(path, &normals::NormalOptions::default())
}

/// [`load`] with the given treatment of meshes without normals (pbrt shapes may override it
/// with `"bool facenormals"` and `"float creaseangle"`).
pub fn load_with(path: &Path, normal_options: &normals::NormalOptions) -> Result<SceneDescription, SceneError> {
    load_with_options(path, &LoadOptions { normals: *normal_options, ..Default::default() })
}

/// [`load_with`] with `-D NAME=VALUE` substitutions for Mitsuba scenes.
pub fn load_defined(
    path: &Path,
    normal_options: &normals::NormalOptions,
    defines: &[mitsuba::Define],
) -> Result<SceneDescription, SceneError> {
    load_with_options(path, &LoadOptions { normals: *normal_options, defines: defines.to_vec(), ..Default::default() })
}

/// [`load`] with the command line's [`LoadOptions`]: the format's loader, then [`finish`].
pub fn load_with_options(path: &Path, options: &LoadOptions) -> Result<SceneDescription, SceneError> {
    let normal_options = &options.normals;
    let format = SceneFormat::of_file(path)?;
    if let Some(e) = format.unsupported(path) {
        return Err(e);
    }
    let mut desc = match format {
        SceneFormat::Obj | SceneFormat::Ply => {
            let (mesh, warnings) = if format == SceneFormat::Obj {
                obj::load_with_warnings(path)?
            } else {
                ply::load_with_warnings(path)?
            };
            check_triangles(path, &mesh)?;
            let mut mesh = mesh;
            let computed = normals::complete(&mut mesh, normal_options);
            let mut desc = mesh_scene(path, mesh);
            desc.warnings = warnings;
            desc.normal_options = *normal_options;
            desc.computed_normals = computed as usize;
            desc
        }
        SceneFormat::Gltf => gltf::load_with(path, normal_options)?,
        SceneFormat::MitsubaXml => mitsuba::load_with(path, normal_options, &options.defines)?,
        _ => pbrt::load_with(path, normal_options)?,
    };
    if let Some(d) = options.defines.first().filter(|_| format != SceneFormat::MitsubaXml) {
        let name = clip(d.name.as_bytes());
        desc.warnings.push(format!("{}: -D {name}: only Mitsuba XML scenes have parameters; ignored", path.display()));
    }
    finish(&mut desc, options)?;
    match format {
        SceneFormat::Gltf => check_renderable(&desc, gltf::LIGHT_SOURCES)?,
        SceneFormat::MitsubaXml => mitsuba::check_renderable(&desc)?,
        _ => check_renderable(&desc, pbrt::LIGHT_SOURCES)?,
    }
    Ok(desc)
}

/// What a loaded scene gets from the command line, whatever its format: the camera `--camera`
/// names (see [`select_camera`]) and the `--environment` light.
pub fn finish(desc: &mut SceneDescription, options: &LoadOptions) -> Result<(), SceneError> {
    if let Some(choice) = &options.camera {
        select_camera(desc, choice)?;
    }
    if let Some(radiance) = options.environment {
        desc.lights.push(LightDesc::Infinite { radiance });
    }
    Ok(())
}

/// Makes camera `choice` the one that renders: an index into [`SceneDescription::cameras`] or
/// one of a camera's names (0 is the only choice for a scene with a single unnamed camera). An
/// unknown choice is an error listing the cameras there are.
pub fn select_camera(desc: &mut SceneDescription, choice: &str) -> Result<(), SceneError> {
    let found = match choice.trim().parse::<usize>() {
        Ok(i) if desc.cameras.is_empty() && i == 0 => return Ok(()),
        Ok(i) => desc.cameras.get(i),
        Err(_) => desc.cameras.iter().find(|c| c.names.iter().any(|n| n == choice)),
    };
    let Some(chosen) = found.cloned() else {
        let shown = clip(choice.as_bytes());
        let have = if desc.cameras.is_empty() {
            "the scene has one camera, 0 (the default view)".to_string()
        } else {
            let list: Vec<String> = desc
                .cameras
                .iter()
                .enumerate()
                .map(|(i, c)| match c.names.first() {
                    Some(n) => format!("{i} \"{}\"", clip(n.as_bytes())),
                    None => format!("{i}"),
                })
                .collect();
            format!("its cameras are {}", list.join(", "))
        };
        return Err(SceneError::Input {
            path: desc.source.display().to_string(),
            message: format!("--camera \"{shown}\": no such camera; {have} (give a name or an index)"),
        });
    };
    desc.camera = chosen.camera;
    if let Some((width, height)) = chosen.film_size {
        (desc.film.width, desc.film.height) = (width, height);
    }
    Ok(())
}

/// The cure the "no lights" message names for formats whose files cannot hold a sky of their
/// own in a line (pbrt can, but `--environment` works for every format).
pub const ENVIRONMENT_CURE: &str = "add --environment 1,1,1 for a uniform sky";

/// The checks a whole scene must pass to be worth rendering (applied by [`load`], not to
/// fragments): a light, and geometry not all degenerate. `light_sources` names what the format
/// calls lights, for the message (e.g. "no LightSource, no AreaLightSource").
pub fn check_renderable(desc: &SceneDescription, light_sources: &str) -> Result<(), SceneError> {
    check_renderable_or(desc, light_sources, ENVIRONMENT_CURE)
}

/// [`check_renderable`] whose "no lights" message ends with `cure` (what to add, in the
/// format's own words).
pub fn check_renderable_or(desc: &SceneDescription, light_sources: &str, cure: &str) -> Result<(), SceneError> {
    let path = desc.source.display().to_string();
    let fail = |message: String| Err(SceneError::Input { path: path.clone(), message });
    if desc.lights.is_empty() && desc.area_light_count() == 0 {
        return fail(format!("the scene has no lights ({light_sources}), so the image would be black; {cure}"));
    }
    if desc.shapes.is_empty() && desc.instances.is_empty() {
        return fail("the scene has no geometry (no shapes outside object definitions)".into());
    }
    let mut spheres = 0;
    let mut area = 0.0f32;
    let mut tris = 0;
    let mut visit = |shapes: &[Shape]| {
        for s in shapes {
            match &s.geometry {
                Geometry::Sphere { .. } => spheres += 1,
                Geometry::Triangles(m) => {
                    tris += m.indices.len();
                    area += mesh_area(m);
                }
            }
        }
    };
    visit(&desc.shapes);
    // Each instanced object once: the area's sign is all that matters, not its multiplicity.
    let mut used: Vec<usize> = desc.instances.iter().map(|i| i.object).collect();
    used.sort_unstable();
    used.dedup();
    for o in used {
        visit(&desc.objects[o].shapes);
    }
    if spheres == 0 && tris > 0 && area == 0.0 {
        return fail(format!("all {tris} triangles are degenerate (zero area); nothing to render"));
    }
    Ok(())
}

/// Moves an object-space mesh by `m` (normals by its inverse transpose) and sets its orientation.
pub fn to_world(mut mesh: TriangleMesh, m: &Mat4, flip: bool) -> TriangleMesh {
    if *m != Mat4::IDENTITY {
        for v in &mut mesh.positions {
            *v = m.transform_point3(*v);
        }
        if let Some(ns) = &mut mesh.normals {
            let nm = Mat3::from_mat4(*m).inverse().transpose();
            for n in ns.iter_mut() {
                *n = (nm * *n).normalize_or_zero();
            }
        }
    }
    mesh.flip_orientation ^= flip;
    mesh
}

/// Twice the area of triangle `t` of `m` (0 for a degenerate one).
fn triangle_area2(m: &TriangleMesh, t: &[u32; 3]) -> f32 {
    let [a, b, c] = t.map(|i| m.positions[i as usize]);
    (b - a).cross(c - a).length()
}

/// Total area of a mesh's triangles.
pub fn mesh_area(m: &TriangleMesh) -> f32 {
    m.indices.iter().map(|t| triangle_area2(m, t)).sum::<f32>() * 0.5
}

/// A bare mesh must have at least one triangle with a non-zero area, or nothing can be drawn.
pub fn check_triangles(path: &Path, mesh: &TriangleMesh) -> Result<(), SceneError> {
    let message = if mesh.indices.is_empty() {
        "the mesh has no triangles; nothing to render".to_string()
    } else if mesh_area(mesh) == 0.0 {
        format!("all {} triangles are degenerate (zero area); nothing to render", mesh.indices.len())
    } else {
        return Ok(());
    };
    Err(SceneError::Mesh { path: path.display().to_string(), message })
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
    let world_from_camera = irrgrad_math::transform::look_at(eye, center, Vec3::Y).inverse();
    SceneDescription {
        source: path.to_path_buf(),
        camera: CameraDesc { world_from_camera, fov_degrees: 45.0, ..Default::default() },
        film: FilmDesc { width: 512, height: 512, ..FilmDesc::default() },
        materials: vec![Material::default()],
        shapes: vec![Shape { geometry: Geometry::Triangles(mesh), material: 0, emission: None, alpha: None }],
        lights: vec![
            LightDesc::Point { position: eye + Vec3::Y * radius, intensity: Vec3::splat(radius * radius * 4.0) },
            LightDesc::Infinite { radiance: Vec3::splat(0.2) },
        ],
        inputs: vec![path.to_path_buf()],
        ..Default::default()
    }
}
