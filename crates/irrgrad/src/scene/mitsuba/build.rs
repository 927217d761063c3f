//! Elements → scene entities for the one builder (`crate::scene::build`): the scene's objects
//! in document order, the sensor (camera, film, sampler), the integrator and the emitters that
//! are not shapes (shapes are in `shape.rs`, materials in `bsdf.rs`, colours and textures in
//! `texture.rs`). Mitsuba's names, units and conventions are translated here; the builder makes
//! the camera, lights, materials and meshes.
use super::props::{Props, Value, OBJECT_TAGS};
use super::xml::{Document, Element};
use crate::scene::build::{BuildOptions, PlacedCameraEntity, PlacedLightEntity, SceneBuilder};
use crate::scene::entity::{
    self, IntegratorEntity, LightEntity, LocatedParam, MaterialId, ObjectId, OptionEntity, ParamSet,
};
use crate::scene::normals::NormalOptions;
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{clip, CameraDesc, Dialect, FovAxis, Param, ParamList, ParamValue, SceneDescription, SceneError};
use glam::{DMat4, DVec3, Mat3, Mat4, Vec3};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An element's identity, for caches of what was made from it (never dereferenced).
pub(super) type Key = *const Element;

/// Parser state: the builder the entities go to and what was made from which element.
pub(super) struct Builder<'a> {
    pub out: SceneBuilder,
    pub ids: HashMap<&'a str, &'a Element>,
    /// Scenes older than version 2.0 spell properties in camelCase.
    pub snake: bool,
    /// Whether meshes, bitmaps and spectrum files may be read (off for fuzzing).
    pub files: bool,
    /// Folders relative file names are looked up in: the scene's, then each `<path>`'s.
    pub search: Vec<PathBuf>,
    /// Each `<bsdf>`'s material and its mask's opacity (as the shapes' `alpha` parameter).
    pub materials: HashMap<Key, (MaterialId, Option<LocatedParam>)>,
    /// The black diffuse material Mitsuba gives an emitting shape without a `<bsdf>`.
    pub black: Option<MaterialId>,
    /// Shape groups by element: the object made of them.
    pub objects: HashMap<Key, ObjectId>,
    /// Area emitters some shape uses.
    pub attached: HashSet<Key>,
    /// Keys of warnings given once.
    pub warned: HashSet<String>,
    /// BSDFs and textures being made inside one another (bounds reference cycles).
    pub nesting: usize,
    /// Textures named so far (each use of a `<texture>` is one texture entity).
    pub textures: usize,
}

/// The builder's location of an element's.
pub(super) fn at(l: &super::xml::Location) -> entity::Location {
    entity::Location::new(Arc::from(Path::new(&*l.file)), l.line)
}

/// One translated parameter at `location`.
pub(super) fn param(ty: &str, name: &str, value: ParamValue, location: &entity::Location) -> LocatedParam {
    LocatedParam {
        param: Param { ty: ty.into(), name: name.into(), value },
        location: location.clone(),
        spelling: format!("{ty} {name}"),
    }
}

/// `"float name" [v]`.
pub(super) fn float(name: &str, v: f64, l: &entity::Location) -> LocatedParam {
    param("float", name, ParamValue::Numbers(vec![v]), l)
}

/// `"rgb name" [r g b]` (exact: every f32 is an f64).
pub(super) fn rgb(name: &str, c: Vec3, l: &entity::Location) -> LocatedParam {
    param("rgb", name, ParamValue::Numbers(vec![c.x as f64, c.y as f64, c.z as f64]), l)
}

/// `"string name" "s"`.
pub(super) fn string(name: &str, s: &str, l: &entity::Location) -> LocatedParam {
    param("string", name, ParamValue::Strings(vec![s.to_string()]), l)
}

/// `"bool name" b`.
pub(super) fn boolean(name: &str, b: bool, l: &entity::Location) -> LocatedParam {
    param("bool", name, ParamValue::Bools(vec![b]), l)
}

/// Builds the description of a parsed scene whose file is `source`.
pub(super) fn build(
    doc: &Document,
    source: &Path,
    normals: &NormalOptions,
    files: bool,
) -> Result<SceneDescription, SceneError> {
    let root = &doc.root;
    if root.tag != "scene" {
        return Err(root.location.error(format!(
            "the root element is <{}>; <scene version=\"3.0.0\"> expected",
            clip(root.tag.as_bytes())
        )));
    }
    let version = root.required("version")?;
    let major = version_major(version).ok_or_else(|| {
        root.location.error(format!("<scene>: version \"{}\" is not of the form 3.0.0", clip(version.as_bytes())))
    })?;
    let scene_dir = source.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut out = SceneBuilder::new(source, BuildOptions { files, normals: *normals, ..Default::default() });
    for w in &doc.warnings {
        out.warn(w.clone());
    }
    if major < 2 {
        out.warn(format!(
            "{}: <scene version=\"{}\">: read with Mitsuba 3's names (camelCase properties converted)",
            root.location,
            clip(version.as_bytes())
        ));
    }
    let mut b = Builder {
        out,
        ids: HashMap::new(),
        snake: major < 2,
        files,
        search: vec![scene_dir.clone()],
        materials: HashMap::new(),
        black: None,
        objects: HashMap::new(),
        attached: HashSet::new(),
        warned: HashSet::new(),
        nesting: 0,
        textures: 0,
    };
    collect_ids(root, &mut b.ids)?;
    for child in &root.children {
        match child.tag.as_str() {
            "alias" => {
                let (id, alias) = (child.required("id")?, child.required("as")?);
                let Some(&target) = b.ids.get(id) else {
                    return Err(child
                        .location
                        .error(format!("<alias>: no object has the id \"{}\"", clip(id.as_bytes()))));
                };
                if b.ids.insert(alias, target).is_some() {
                    return Err(child
                        .location
                        .error(format!("<alias>: the id \"{}\" is taken", clip(alias.as_bytes()))));
                }
            }
            "path" => b.search.push(scene_dir.join(child.required("value")?)),
            _ => {}
        }
    }
    let props = b.props(root)?;
    let mut sensor_seen = false;
    let mut integrator_seen = false;
    for p in props.all() {
        let Value::Object(el) = p.value else { continue };
        match el.tag.as_str() {
            "shape" => b.shape(el, None)?,
            "emitter" => b.emitter(el)?,
            "sensor" if sensor_seen => {
                b.out.warn(format!("{}: a second <sensor>: only the first is rendered", el.location))
            }
            "sensor" => {
                sensor_seen = true;
                b.sensor(el)?
            }
            "integrator" => {
                integrator_seen = true;
                b.integrator(el)?
            }
            // Made where they are used.
            "bsdf" | "texture" | "spectrum" => {}
            other => b.out.warn(format!("{}: <{other}> is not supported, ignored", el.location)),
        }
    }
    for p in props.all() {
        if !matches!(p.value, Value::Object(_)) {
            b.out.warn(format!(
                "{}: <scene>: property \"{}\" is not supported, ignored",
                p.element.location,
                clip(p.name.as_bytes())
            ));
        }
    }
    for p in props.all() {
        if let Value::Object(el) = p.value {
            if el.tag == "emitter" && el.attr("type") == Some("area") && !b.attached.contains(&(el as Key)) {
                b.out.warn(format!("{}: an area emitter no shape uses, ignored", el.location));
            }
        }
    }
    if !sensor_seen {
        b.out.warn(format!("{}: no <sensor>: a camera at the origin looking along +z", root.location));
        let d = CameraDesc::default();
        let l = at(&root.location);
        b.out.placed_camera(PlacedCameraEntity {
            params: ParamSet::new(vec![float("fov", 39.6, &l)]),
            world_from_camera: d.world_from_camera,
            fov_axis: FovAxis::X,
            near_clip: d.near_clip,
            far_clip: d.far_clip,
            location: l,
        })?;
    }
    if !integrator_seen {
        b.out.integrator(IntegratorEntity {
            kind: "path".into(),
            params: ParamSet::default(),
            dialect: Dialect::Mitsuba,
            location: at(&root.location),
        });
    }
    Ok(b.out.finish())
}

/// The major version of "3.0.0" (also "3" or "3.0").
fn version_major(v: &str) -> Option<u32> {
    let parts: Vec<&str> = v.trim().split('.').collect();
    if parts.len() > 3 || parts.iter().any(|p| p.is_empty() || !p.bytes().all(|c| c.is_ascii_digit()) || p.len() > 6) {
        return None;
    }
    parts[0].parse().ok()
}

/// Every object with an `id`, anywhere in the tree; a repeated id is an error.
fn collect_ids<'a>(el: &'a Element, ids: &mut HashMap<&'a str, &'a Element>) -> Result<(), SceneError> {
    for child in &el.children {
        if OBJECT_TAGS.contains(&child.tag.as_str()) || child.tag == "spectrum" {
            if let Some(id) = child.attr("id") {
                if let Some(first) = ids.insert(id, child) {
                    return Err(child.location.error(format!(
                        "the id \"{}\" is used twice (first at {})",
                        clip(id.as_bytes()),
                        first.location
                    )));
                }
            }
        }
        collect_ids(child, ids)?;
    }
    Ok(())
}

/// A finite, invertible transform as f32, or an error naming `what`.
pub(super) fn to_mat4(m: DMat4, p: &Props, what: &str) -> Result<Mat4, SceneError> {
    let det = m.determinant();
    let f = m.as_mat4();
    if !(det != 0.0 && det.is_finite() && f.is_finite() && f.inverse().is_finite()) {
        return Err(p.location().error(format!("{}: {what} is singular or not finite", p.what())));
    }
    Ok(f)
}

impl<'a> Builder<'a> {
    pub fn props(&self, el: &'a Element) -> Result<Props<'a>, SceneError> {
        Props::new(el, &self.ids, self.snake)
    }

    /// A warning for each property of `p` nobody read.
    pub fn report_unused(&mut self, p: &Props) {
        for w in p.unused_warnings() {
            self.out.warn(w);
        }
    }

    /// A warning given once per `key`.
    pub fn warn_once(&mut self, key: &str, text: String) {
        if self.warned.insert(key.to_string()) {
            self.out.warn(text);
        }
    }

    /// A file named in the scene: the first of the search folders that has it (the scene's
    /// folder first, as Mitsuba's file resolver), recorded as an input.
    pub fn file(&mut self, name: &str, p: &Props) -> Result<PathBuf, SceneError> {
        let path = self.resolve(name, p)?;
        self.out.input(path.clone());
        Ok(path)
    }

    /// The first of the search folders that has `name` (the scene's folder first), not
    /// recorded: an error when files are off.
    fn resolve(&self, name: &str, p: &Props) -> Result<PathBuf, SceneError> {
        let shown = clip(name.as_bytes());
        if !self.files {
            return Err(p.location().error(format!("{}: \"{shown}\": file access is disabled", p.what())));
        }
        let own = Path::new(&*p.location().file).parent().map(|d| d.join(name));
        Ok(self
            .search
            .iter()
            .map(|d| d.join(name))
            .chain(own)
            .find(|c| c.exists())
            .unwrap_or_else(|| self.search[0].join(name)))
    }

    /// A file the builder reads (a bitmap, an environment map), found as [`Self::file`] finds
    /// it and named relative to the folder of the element's file, which the builder resolves
    /// against (absolute when it lies outside it).
    pub fn builder_file(&self, name: &str, p: &Props) -> Result<String, SceneError> {
        let path = self.resolve(name, p)?;
        let dir = Path::new(&*p.location().file).parent().map(Path::to_path_buf).unwrap_or_default();
        let relative = match path.strip_prefix(&dir) {
            Ok(rest) if dir.join(rest) == path => rest.to_path_buf(),
            _ => std::path::absolute(&path).unwrap_or(path),
        };
        Ok(relative.to_string_lossy().into_owned())
    }

    /// `<sensor type="perspective">` (a pinhole) or `"thinlens"` through `to_world` (Mitsuba's camera
    /// space has +x on the image's left; irrgrad's, pbrt's, on its right), with its film and
    /// sampler.
    fn sensor(&mut self, el: &'a Element) -> Result<(), SceneError> {
        let p = self.props(el)?;
        let what = p.what();
        match p.plugin {
            "perspective" => p.ignore(&["focus_distance"]),
            "thinlens" => {}
            other => self.out.warn(format!(
                "{}: <sensor type=\"{}\"> is not supported; rendered as a perspective camera",
                p.location(),
                clip(other.as_bytes())
            )),
        }
        let flip = DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
        let world_from_camera = to_mat4(p.transform("to_world")? * flip, &p, "\"to_world\"")?;
        let (fov, axis) = match (p.float("fov")?, p.string("focal_length")?) {
            (Some(_), Some(_)) => {
                return Err(p.location().error(format!("{what}: give \"fov\" or \"focal_length\", not both")))
            }
            (Some(fov), None) => {
                let axis = match p.string("fov_axis")?.unwrap_or("x").to_ascii_lowercase().as_str() {
                    "x" => FovAxis::X,
                    "y" => FovAxis::Y,
                    "diagonal" => FovAxis::Diagonal,
                    "smaller" => FovAxis::Smaller,
                    "larger" => FovAxis::Larger,
                    other => {
                        return Err(p.location().error(format!(
                            "{what}: fov_axis \"{}\": x, y, diagonal, smaller or larger expected",
                            clip(other.as_bytes())
                        )))
                    }
                };
                (fov, axis)
            }
            (None, f) => {
                // A 35 mm film's diagonal (Mitsuba's `parse_fov`): fov = 2 atan(43.27 / 2f).
                let text = f.unwrap_or("50mm");
                let mm =
                    text.trim().trim_end_matches("mm").parse::<f64>().ok().filter(|v| *v > 0.0).ok_or_else(|| {
                        p.location().error(format!(
                            "{what}: focal_length \"{}\": a length like 50mm expected",
                            clip(text.as_bytes())
                        ))
                    })?;
                (2.0 * (36f64.hypot(24.0) / (2.0 * mm)).atan().to_degrees(), FovAxis::Diagonal)
            }
        };
        if !(fov > 0.0 && fov < 180.0) {
            return Err(p.location().error(format!("{what}: fov {fov} must be between 0 and 180 degrees")));
        }
        let near = p.float_or("near_clip", 1e-2)?;
        let far = p.float_or("far_clip", 1e4)?;
        if !(near >= 0.0 && far > near) {
            return Err(p
                .location()
                .error(format!("{what}: near_clip {near} and far_clip {far}: 0 <= near < far expected")));
        }
        let l = at(p.location());
        let mut params = vec![float("fov", fov, &l)];
        if p.plugin == "thinlens" {
            // Mitsuba requires the aperture; the focus distance defaults to the far clip.
            let radius = p
                .float("aperture_radius")?
                .ok_or_else(|| p.location().error(format!("{what}: a thinlens needs \"aperture_radius\"")))?;
            params.push(float("lensradius", radius, &l));
            params.push(float("focaldistance", p.float_or("focus_distance", far)?, &l));
        }
        self.out.placed_camera(PlacedCameraEntity {
            params: ParamSet::new(params),
            world_from_camera,
            fov_axis: axis,
            near_clip: near as f32,
            far_clip: far as f32,
            location: l.clone(),
        })?;
        if let Some(&film) = p.objects("film").last() {
            self.film(film)?;
        } else {
            let params = ParamSet::new(vec![float("xresolution", 768.0, &l), float("yresolution", 576.0, &l)]);
            self.out.film(OptionEntity { kind: "hdrfilm".into(), params, location: l.clone() })?;
            self.default_rfilter(l)?;
        }
        if let Some(&sampler) = p.objects("sampler").last() {
            let s = self.props(sampler)?;
            s.ignore(&["seed"]);
            let n = s.integer("sample_count")?.unwrap_or(4);
            if !(1..=1 << 24).contains(&n) {
                return Err(s.location().error(format!("{}: sample_count {n} must be in 1..={}", s.what(), 1 << 24)));
            }
            let l = at(s.location());
            let params = ParamSet::new(vec![float("pixelsamples", n as f64, &l)]);
            self.out.sampler(OptionEntity { kind: "independent".into(), params, location: l })?;
            self.report_unused(&s);
        }
        self.report_unused(&p);
        Ok(())
    }

    /// `<film type="hdrfilm">`: size and crop window; any reconstruction filter but `box` is
    /// warned about (irrgrad filters with a box).
    fn film(&mut self, el: &'a Element) -> Result<(), SceneError> {
        let p = self.props(el)?;
        if p.plugin != "hdrfilm" {
            self.out.warn(format!("{}: {}: read as hdrfilm", p.location(), p.what()));
        }
        p.ignore(&[
            "pixel_format",
            "component_format",
            "file_format",
            "banner",
            "high_quality_edges",
            "sample_border",
            "compensate",
        ]);
        let size = |name: &str, default: i64| -> Result<u32, SceneError> {
            match p.integer(name)?.unwrap_or(default) {
                v if (0..=1 << 20).contains(&v) => Ok(v as u32),
                v => Err(p.location().error(format!("{}: {name} {v} must be in 0..={}", p.what(), 1 << 20))),
            }
        };
        let (width, height) = (size("width", 768)?, size("height", 576)?);
        if width == 0 || height == 0 {
            return Err(p
                .location()
                .error(format!("{}: the film must be at least 1x1, not {width}x{height}", p.what())));
        }
        let (ox, oy) = (size("crop_offset_x", 0)?, size("crop_offset_y", 0)?);
        let (cw, ch) = (
            size("crop_width", (width - ox.min(width)) as i64)?,
            size("crop_height", (height - oy.min(height)) as i64)?,
        );
        if ox as u64 + cw as u64 > width as u64 || oy as u64 + ch as u64 > height as u64 || cw == 0 || ch == 0 {
            return Err(p.location().error(format!(
                "{}: the crop window {cw}x{ch} at ({ox}, {oy}) is empty or leaves the {width}x{height} film",
                p.what()
            )));
        }
        let l = at(p.location());
        let mut params = vec![float("xresolution", width as f64, &l), float("yresolution", height as f64, &l)];
        if (ox, oy, cw, ch) != (0, 0, width, height) {
            let bounds = vec![ox as f64, (ox + cw) as f64, oy as f64, (oy + ch) as f64];
            params.push(param("integer", "pixelbounds", ParamValue::Numbers(bounds), &l));
        }
        self.out.film(OptionEntity { kind: "hdrfilm".into(), params: ParamSet::new(params), location: l })?;
        let filters = p.objects("rfilter");
        for &filter in &filters {
            self.rfilter(filter)?;
        }
        if filters.is_empty() {
            self.default_rfilter(at(p.location()))?;
        }
        self.report_unused(&p);
        Ok(())
    }

    /// A film without `<rfilter>`: Mitsuba's default, a Gaussian of σ ½ (radius 2).
    fn default_rfilter(&mut self, l: entity::Location) -> Result<(), SceneError> {
        let params = vec![float("sigma", 0.5, &l), float("xradius", 2.0, &l), float("yradius", 2.0, &l)];
        self.out.pixel_filter(OptionEntity { kind: "gaussian".into(), params: ParamSet::new(params), location: l })
    }

    /// `<rfilter>`: `box` (radius ½), `gaussian` (`stddev`, ½; radius 4σ as in Mitsuba), `tent`
    /// (`radius`, 1), `mitchell` (`B`, `C`, ⅓ each), `catmullrom` (B 0, C ½), both of radius
    /// 2, and `lanczos` (`lobes`, 3: radius and τ) become the film's filter
    /// ([`crate::pixel_filter`]); other filters are warned about and render with the box.
    fn rfilter(&mut self, el: &'a Element) -> Result<(), SceneError> {
        let f = self.props(el)?;
        let l = at(f.location());
        let positive = |name: &str, default: f64| -> Result<f64, SceneError> {
            match f.float(name)?.unwrap_or(default) {
                v if (1e-3..=1e3).contains(&v) => Ok(v),
                v => Err(f.location_of(name).error(format!("{}: {name} {v} must be in [0.001, 1000]", f.what()))),
            }
        };
        let (kind, params) = match f.plugin {
            "box" => ("box", vec![]),
            "gaussian" => {
                let sigma = positive("stddev", 0.5)?;
                (
                    "gaussian",
                    vec![
                        float("sigma", sigma, &l),
                        float("xradius", 4.0 * sigma, &l),
                        float("yradius", 4.0 * sigma, &l),
                    ],
                )
            }
            "tent" => {
                let r = positive("radius", 1.0)?;
                ("triangle", vec![float("xradius", r, &l), float("yradius", r, &l)])
            }
            // Mitsuba's cubics keep the paper's support, radius 2.
            "mitchell" | "catmullrom" => {
                let (b, c) = match f.plugin {
                    "mitchell" => (f.float_or("B", 1.0 / 3.0)?, f.float_or("C", 1.0 / 3.0)?),
                    _ => (0.0, 0.5),
                };
                let radii = [float("xradius", 2.0, &l), float("yradius", 2.0, &l)];
                ("mitchell", [radii.to_vec(), vec![float("B", b, &l), float("C", c, &l)]].concat())
            }
            "lanczos" => {
                let lobes = match f.integer("lobes")?.unwrap_or(3) {
                    n @ 1..=100 => n as f64,
                    n => {
                        return Err(f.location_of("lobes").error(format!("{}: lobes {n} must be in 1..=100", f.what())))
                    }
                };
                let radii = [float("xradius", lobes, &l), float("yradius", lobes, &l)];
                ("sinc", [radii.to_vec(), vec![float("tau", lobes, &l)]].concat())
            }
            other => {
                let text = format!(
                    "{}: reconstruction filter \"{}\": irrgrad filters with a box",
                    f.location(),
                    clip(other.as_bytes())
                );
                self.warn_once("rfilter", text);
                return Ok(());
            }
        };
        self.out.pixel_filter(OptionEntity { kind: kind.into(), params: ParamSet::new(params), location: l })?;
        self.report_unused(&f);
        Ok(())
    }

    /// `<integrator>`: its name and properties become the description's integrator (the
    /// integrator reads them; `max_depth` with Mitsuba's meaning). Properties of
    /// `irradiancecache` may use irrgrad's setting names (`gather-rays` or `gather_rays`).
    fn integrator(&mut self, el: &'a Element) -> Result<(), SceneError> {
        let p = self.props(el)?;
        // The cache's own settings (the scene does not depend on the integrators).
        let specs = crate::cache::CacheSettings::SPECS;
        let mut params = Vec::new();
        for prop in p.all() {
            let (ty, value) = match &prop.value {
                Value::Float(v) => ("float", ParamValue::Numbers(vec![*v])),
                Value::Integer(v) => ("integer", ParamValue::Numbers(vec![*v as f64])),
                Value::Boolean(v) => ("bool", ParamValue::Bools(vec![*v])),
                Value::String(v) => ("string", ParamValue::Strings(vec![v.to_string()])),
                _ => {
                    let text = format!(
                        "{}: {}: \"{}\" is not supported, ignored",
                        prop.element.location,
                        p.what(),
                        clip(prop.name.as_bytes())
                    );
                    self.out.warn(text);
                    continue;
                }
            };
            let dashed = prop.name.replace('_', "-");
            let name = match specs.iter().find(|s| s.name == dashed).and_then(|s| s.scene_keys.first()) {
                Some(key) if p.plugin == "irradiancecache" => key.to_string(),
                _ => prop.name.clone(),
            };
            params.push(Param { ty: ty.into(), name, value });
        }
        let l = at(p.location());
        self.out.integrator(IntegratorEntity {
            kind: p.plugin.to_string(),
            params: ParamSet::from_list(ParamList(params), &l),
            dialect: Dialect::Mitsuba,
            location: l,
        });
        Ok(())
    }

    /// An `<emitter>` that is not a shape's: point, spot, directional, constant, envmap.
    fn emitter(&mut self, el: &'a Element) -> Result<(), SceneError> {
        let p = self.props(el)?;
        let what = p.what();
        let to_world = p.transform("to_world")?;
        let origin = to_world.transform_point3(DVec3::ZERO).as_vec3();
        let axis = |v: DVec3| -> Result<Vec3, SceneError> {
            let d = v.normalize_or_zero().as_vec3();
            if d == Vec3::ZERO || !d.is_finite() {
                return Err(p.location().error(format!("{what}: the direction is zero or not finite")));
            }
            Ok(d)
        };
        let l = at(p.location());
        let placed =
            |kind: &str, params: Vec<LocatedParam>, direction: Vec3, world_from_light: Mat3| PlacedLightEntity {
                kind: kind.into(),
                params: ParamSet::new(params),
                position: origin,
                direction,
                world_from_light,
                location: l.clone(),
            };
        match p.plugin {
            "area" => return Ok(()),
            "point" => {
                let position = match p.vector("position")? {
                    Some(v) => v.as_vec3(),
                    None => origin,
                };
                let intensity = self.colour(&p, "intensity", SpectrumUse::Emission, 1.0)?;
                let params = ParamSet::new(vec![rgb("I", intensity, &l), rgb("from", position, &l)]);
                self.out.light(LightEntity {
                    kind: "point".into(),
                    params,
                    world_from_light: Mat4::IDENTITY,
                    location: l.clone(),
                })?;
            }
            "spot" => {
                let cutoff = p.float_or("cutoff_angle", 20.0)?;
                let beam = p.float_or("beam_width", cutoff * 0.75)?;
                if !(cutoff > 0.0 && cutoff <= 180.0 && beam >= 0.0 && beam <= cutoff) {
                    return Err(p.location().error(format!(
                        "{what}: cutoff_angle {cutoff} must be in (0, 180] and beam_width {beam} in [0, cutoff_angle]"
                    )));
                }
                let intensity = self.colour(&p, "intensity", SpectrumUse::Emission, 1.0)?;
                self.warn_once("spot-falloff", format!("{}: {what}: the falloff from beam_width to cutoff_angle is a smoothstep in cos θ (Mitsuba's is linear in θ)", p.location()));
                if p.get("texture").is_some() {
                    self.out.warn(format!("{}: {what}: projected textures are not supported, ignored", p.location()));
                }
                let direction = axis(to_world.transform_vector3(DVec3::Z))?;
                let params =
                    vec![rgb("I", intensity, &l), float("coneangle", cutoff, &l), float("falloffstart", beam, &l)];
                self.out.placed_light(placed("spot", params, direction, Mat3::IDENTITY))?;
            }
            "directional" => {
                let d = match p.vector("direction")? {
                    Some(v) => v,
                    None => to_world.transform_vector3(DVec3::Z),
                };
                let irradiance = self.colour(&p, "irradiance", SpectrumUse::Emission, 1.0)?;
                let direction = axis(d)?;
                self.out.placed_light(placed("distant", vec![rgb("L", irradiance, &l)], direction, Mat3::IDENTITY))?;
            }
            "constant" => {
                let radiance = self.colour(&p, "radiance", SpectrumUse::Emission, 1.0)?;
                self.out.light(LightEntity {
                    kind: "infinite".into(),
                    params: ParamSet::new(vec![rgb("L", radiance, &l)]),
                    world_from_light: Mat4::IDENTITY,
                    location: l.clone(),
                })?;
            }
            "envmap" => {
                let name = p
                    .string("filename")?
                    .ok_or_else(|| p.location().error(format!("{what}: \"filename\" expected")))?;
                let scale = p.float_or("scale", 1.0)?;
                if !(scale >= 0.0 && scale.is_finite()) {
                    return Err(p.location().error(format!("{what}: scale {scale} must be non-negative")));
                }
                let file = self.builder_file(name, &p)?;
                // Mitsuba's map direction (sin φ sin θ, cos θ, −cos φ sin θ) for image (φ/2π, θ/π)
                // is irrgrad's lat-long (sin θ cos φ, sin θ sin φ, cos θ) with its axes moved:
                // x → −z, y → x, z → y.
                let mitsuba_from_latlong = Mat3::from_cols(-Vec3::Z, Vec3::X, Vec3::Y);
                let world_from_light = Mat3::from_mat4(to_mat4(to_world, &p, "\"to_world\"")?) * mitsuba_from_latlong;
                let params = vec![string("filename", &file, &l), rgb("L", Vec3::splat(scale as f32), &l)];
                self.out.placed_light(placed("envmap", params, Vec3::Z, world_from_light))?;
            }
            other => {
                self.out.warn(format!(
                    "{}: <emitter type=\"{}\"> is not supported, ignored",
                    p.location(),
                    clip(other.as_bytes())
                ));
                return Ok(());
            }
        }
        self.report_unused(&p);
        Ok(())
    }
}
