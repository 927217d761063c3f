//! glTF 2.0 scenes (`.gltf` with its `.bin` and images, or `.glb`) → [`SceneDescription`].
//!
//! A parser that emits scene entities (`scene::entity`) to the one builder (`scene::build`):
//! `container` reads the bytes (GLB chunks, JSON, the gltf crate's validation, buffers),
//! `accessor` reads vertex data in bulk with every bound checked, `locate` finds where a JSON
//! path lies for messages, `material` translates metallic-roughness materials and their images
//! into material, texture and area-light entities. This file walks the scene's node tree:
//! meshes as bulk `mesh` shapes (in the world, or in an object several nodes instance),
//! `KHR_lights_punctual` lights as light entities, and cameras as named cameras `--camera`
//! chooses among. Conventions, units and what is approximated: `docs/gltf-format.md`.
mod accessor;
mod container;
mod locate;
mod material;

use super::build::{BuildOptions, SceneBuilder};
use super::entity::{
    InstanceEntity, LightEntity, LocatedParam, Location, MaterialRef, NamedCameraEntity, ObjectEntity, ObjectId,
    ParamSet, ShapeEntity,
};
use super::{AlphaRule, Param, ParamValue, SceneDescription, SceneError, TriangleMesh};
use glam::{Mat3, Mat4, Quat, Vec2, Vec3};
use gltf::json;
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Arc;

/// What glTF calls lights, for [`crate::scene::check_renderable`]'s "no lights" message.
pub const LIGHT_SOURCES: &str = "no KHR_lights_punctual light, no emissive material";

/// Extensions read (others in `extensionsUsed` are warned about and ignored; one in
/// `extensionsRequired` that the gltf crate does not parse is an error).
const READ_EXTENSIONS: &[&str] =
    &["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_ior", "KHR_materials_specular"];

/// Why a glTF file cannot be loaded. Each displays as one line starting with the file.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// The JSON of a `.gltf` does not parse: serde_json's line and column.
    #[error("{path}:{line}:{column}: {message}")]
    Json { path: String, line: usize, column: usize, message: String },
    /// A `.glb` is malformed (or its JSON chunk does not parse) at byte `offset` of the file.
    #[error("{path}: byte {offset}: {message}")]
    Glb { path: String, offset: usize, message: String },
    /// The document is invalid or unusable at a JSON path (`meshes[0].primitives[1].indices`),
    /// which `place` finds in the file where it can.
    #[error("{path}{place}: {at}: {message}")]
    Invalid { path: String, place: Place, at: String, message: String },
}

/// Where the value an [`GltfError::Invalid`] names lies in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// Not found (the path names the whole document, or something the file does not spell out).
    Unknown,
    /// Line and column (from 1) in a `.gltf`.
    Line { line: usize, column: usize },
    /// Byte offset in a `.glb`.
    Byte(usize),
}

impl std::fmt::Display for Place {
    /// `:LINE:COLUMN`, `: byte N` or nothing, to follow the file name.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::Unknown => Ok(()),
            Place::Line { line, column } => write!(f, ":{line}:{column}"),
            Place::Byte(offset) => write!(f, ": byte {offset}"),
        }
    }
}

impl GltfError {
    /// The message without the file name (see [`SceneError::cause`]).
    pub fn cause(&self) -> String {
        match self {
            GltfError::Json { line, column, message, .. } => format!("line {line} column {column}: {message}"),
            GltfError::Glb { offset, message, .. } => format!("byte {offset}: {message}"),
            GltfError::Invalid { place: Place::Unknown, at, message, .. } => format!("{at}: {message}"),
            GltfError::Invalid { place: Place::Line { line, column }, at, message, .. } => {
                format!("line {line} column {column}: {at}: {message}")
            }
            GltfError::Invalid { place: Place::Byte(offset), at, message, .. } => {
                format!("byte {offset}: {at}: {message}")
            }
        }
    }
}

impl From<GltfError> for SceneError {
    fn from(e: GltfError) -> SceneError {
        SceneError::Gltf(Box::new(e))
    }
}

/// How much a parse may read and allocate.
#[derive(Clone, Debug)]
pub struct ParseOptions {
    /// Whether external buffers and images may be read (off for fuzzing: only GLB chunks and
    /// data URIs).
    pub files: bool,
    /// Largest image decoded, in texels.
    pub max_texels: u64,
    /// Triangles the scene may hold per byte of input (the asset and its buffers), plus
    /// [`MIN_TRIANGLE_BUDGET`]: primitives that share accessors or meshes baked for many nodes
    /// can otherwise multiply a small file into an unbounded allocation.
    pub triangles_per_byte: u64,
}

/// Triangles any scene may hold, whatever its size.
pub const MIN_TRIANGLE_BUDGET: u64 = 1 << 20;

impl Default for ParseOptions {
    fn default() -> Self {
        ParseOptions { files: true, max_texels: crate::texture::image::MAX_TEXELS, triangles_per_byte: 64 }
    }
}

/// Loads a glTF file (`.gltf` or `.glb`, told apart by the GLB magic); [`crate::scene::load`]
/// also finishes and checks it.
pub fn load(path: &Path) -> Result<SceneDescription, SceneError> {
    load_with(path, &Default::default())
}

/// [`load`] recording the normal options (glTF meshes without normals are flat-shaded, as the
/// spec asks, whatever they say).
pub fn load_with(path: &Path, normals: &super::normals::NormalOptions) -> Result<SceneDescription, SceneError> {
    let bytes = super::read_input(path)?;
    let mut desc = parse(&bytes, path, &ParseOptions::default())?;
    desc.inputs.insert(0, path.to_path_buf());
    desc.normal_options = *normals;
    Ok(desc)
}

/// Parses glTF bytes as if they were the file `source` (relative URIs resolve against its folder).
pub fn parse(bytes: &[u8], source: &Path, options: &ParseOptions) -> Result<SceneDescription, SceneError> {
    let asset = container::read(bytes, source, options)?;
    let input_bytes = bytes.len() as u64 + asset.buffers.iter().map(|b| b.len() as u64).sum::<u64>();
    let build = BuildOptions { files: options.files, max_texels: options.max_texels, ..Default::default() };
    let mut out = Emit { builder: SceneBuilder::new(source, build), seen: HashSet::new() };
    for w in &asset.warnings {
        out.push(w.clone());
    }
    for f in &asset.files {
        out.builder.input(f.clone());
    }
    // glTF has no lines to give its entities (line 0): the builder's messages name the file,
    // and its errors come back to this parser, which names their JSON path.
    let location = Location::new(Arc::from(source), 0);
    let mut walk = Walker {
        root: &asset.root,
        path: source,
        accessors: accessor::Accessors {
            root: &asset.root,
            buffers: &asset.buffers,
            path: source,
            max_zero_elements: input_bytes.saturating_mul(16).max(1 << 16),
        },
        materials: material::Materials::new(&asset.root, &asset.buffers, source, options, location.clone()),
        converted: HashMap::new(),
        out,
        location,
        triangle_budget: input_bytes.saturating_mul(options.triangles_per_byte).saturating_add(MIN_TRIANGLE_BUDGET),
        objects: HashMap::new(),
        remap: Vec::new(),
    };
    walk.walk().map_err(|e| asset.locate(e))?;
    let mut builder = walk.out.builder;
    builder.drop_unused_default_material();
    Ok(builder.finish())
}

/// The builder the parser emits into, and its warnings given once per kind.
pub(super) struct Emit {
    builder: SceneBuilder,
    seen: HashSet<String>,
}

impl Emit {
    /// A warning of the parser's, in order with the builder's.
    fn push(&mut self, text: String) {
        self.builder.warn(text);
    }
    /// A warning given once per `key` (one kind of approximation).
    fn once(&mut self, key: &str, text: String) {
        if self.seen.insert(key.to_string()) {
            self.builder.warn(text);
        }
    }
}

/// A node reached from the scene's roots, with its world transform.
struct Placed {
    node: usize,
    world: Mat4,
}

/// Walks a validated document, emitting its entities.
struct Walker<'a> {
    root: &'a json::Root,
    path: &'a Path,
    accessors: accessor::Accessors<'a>,
    materials: material::Materials<'a>,
    /// glTF material index (`None` = the default material) → what it became.
    converted: HashMap<Option<usize>, material::Converted>,
    out: Emit,
    /// Where the entities are: the file.
    location: Location,
    /// Triangles still allowed ([`ParseOptions::triangles_per_byte`]).
    triangle_budget: u64,
    /// Mesh index → its object, for meshes several nodes place.
    objects: HashMap<usize, ObjectId>,
    /// Scratch: vertex index → compacted index (u32::MAX = unused), reset after each primitive.
    remap: Vec<u32>,
}

/// A number parameter translated from glTF, spelled as the JSON path it came from.
fn numbers(ty: &str, name: &str, v: Vec<f64>, location: &Location, spelling: String) -> LocatedParam {
    LocatedParam {
        param: Param { ty: ty.into(), name: name.into(), value: ParamValue::Numbers(v) },
        location: location.clone(),
        spelling,
    }
}

impl<'a> Walker<'a> {
    fn err(&self, at: String, message: String) -> GltfError {
        GltfError::Invalid { path: self.path.display().to_string(), place: Place::Unknown, at, message }
    }

    fn file(&self) -> String {
        self.path.display().to_string()
    }

    /// A builder error about what this parser emitted, at the JSON path `at`.
    fn built(&self, at: String, e: SceneError) -> GltfError {
        let message = match e {
            SceneError::Syntax { message, .. } => message,
            other => other.cause(),
        };
        self.err(at, message)
    }

    fn walk(&mut self) -> Result<(), GltfError> {
        let root = self.root;
        let file = self.file();
        for ext in &root.extensions_used {
            if !READ_EXTENSIONS.contains(&ext.as_str()) {
                let e = super::clip(ext.as_bytes());
                self.out.push(format!("{file}: extensionsUsed: {e} not supported; rendered without it"));
            }
        }
        if !root.animations.is_empty() {
            self.out
                .push(format!("{file}: {} animations ignored (the scene is rendered at rest)", root.animations.len()));
        }
        let placed = self.place_nodes()?;
        let mut uses: HashMap<usize, usize> = HashMap::new();
        for p in &placed {
            if let Some(m) = root.nodes[p.node].mesh {
                *uses.entry(m.value()).or_default() += 1;
            }
        }
        for p in &placed {
            let node = &root.nodes[p.node];
            if node.skin.is_some() {
                self.out.once("skin", format!("{file}: nodes[{}]: skinned mesh rendered in its bind pose", p.node));
            }
            if let Some(m) = node.mesh {
                let m = m.value();
                if uses.get(&m).copied().unwrap_or(0) > 1 {
                    self.instance(m, p)?;
                } else {
                    self.bake(m, p)?;
                }
            }
            if let Some(c) = node.camera {
                self.camera(c.value(), p)?;
            }
            if let Some(l) = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()) {
                self.light(l.light.value(), p)?;
            }
        }
        // The first camera renders; without one, a view framing everything placed.
        if !self.out.builder.use_first_named_camera() {
            self.out.builder.frame_scene();
        }
        Ok(())
    }

    /// The nodes of the scene to render (`scene`, else the first; with no scenes at all, every
    /// node without a parent), depth first, with their world transforms. A node with two
    /// parents, or a root that is also a child, is an error (glTF 2.0 spec §3.5.2 "the node
    /// hierarchy MUST be a set of disjoint strict trees"), which also rules out cycles.
    fn place_nodes(&mut self) -> Result<Vec<Placed>, GltfError> {
        let root = self.root;
        let n = root.nodes.len();
        let mut parent: Vec<Option<usize>> = vec![None; n];
        for (i, node) in root.nodes.iter().enumerate() {
            for (k, c) in node.children.iter().flatten().enumerate() {
                let c = c.value();
                if c >= n {
                    return Err(self.err(format!("nodes[{i}].children[{k}]"), format!("nodes[{c}] does not exist")));
                }
                if let Some(other) = parent[c] {
                    return Err(self.err(
                        format!("nodes[{i}].children[{k}]"),
                        format!("nodes[{c}] already has the parent nodes[{other}] (the node hierarchy must be a tree)"),
                    ));
                }
                if c == i {
                    return Err(self.err(format!("nodes[{i}].children[{k}]"), "a node cannot be its own child".into()));
                }
                parent[c] = Some(i);
            }
        }
        let roots: Vec<usize> = if root.scenes.is_empty() {
            if n > 0 {
                self.out.push(format!("{}: no scenes; rendering every node without a parent", self.file()));
            }
            (0..n).filter(|&i| parent[i].is_none()).collect()
        } else {
            let s = root.scene.map_or(0, |s| s.value());
            let scene =
                root.scenes.get(s).ok_or_else(|| self.err("scene".into(), format!("scenes[{s}] does not exist")))?;
            let mut seen = HashSet::new();
            let mut roots = Vec::new();
            for (k, r) in scene.nodes.iter().enumerate() {
                let r = r.value();
                let at = format!("scenes[{s}].nodes[{k}]");
                if r >= n {
                    return Err(self.err(at, format!("nodes[{r}] does not exist")));
                }
                if let Some(p) = parent[r] {
                    return Err(self.err(at, format!("nodes[{r}] is a root but also a child of nodes[{p}]")));
                }
                if !seen.insert(r) {
                    return Err(self.err(at, format!("nodes[{r}] is listed twice")));
                }
                roots.push(r);
            }
            roots
        };
        let mut placed = Vec::new();
        let mut stack: Vec<(usize, Mat4)> = roots.iter().rev().map(|&r| (r, Mat4::IDENTITY)).collect();
        while let Some((i, parent_world)) = stack.pop() {
            let world = parent_world * self.local_transform(i)?;
            if !world.is_finite() {
                return Err(
                    self.err(format!("nodes[{i}]"), "the world transform overflows (a non-finite matrix)".into())
                );
            }
            let node = &root.nodes[i];
            for c in node.children.iter().flatten().rev() {
                stack.push((c.value(), world));
            }
            placed.push(Placed { node: i, world });
        }
        Ok(placed)
    }

    /// A node's `matrix` (column-major), or T · R · S from `translation`, `rotation` (a unit
    /// quaternion x, y, z, w) and `scale` (glTF 2.0 spec §3.5.3 "Transformations").
    fn local_transform(&self, i: usize) -> Result<Mat4, GltfError> {
        let node = &self.root.nodes[i];
        if let Some(m) = node.matrix {
            if !m.iter().all(|x| x.is_finite()) {
                return Err(self.err(format!("nodes[{i}].matrix"), "holds a non-finite number".into()));
            }
            return Ok(Mat4::from_cols_array(&m));
        }
        let t = Vec3::from(node.translation.unwrap_or([0.0; 3]));
        let s = Vec3::from(node.scale.unwrap_or([1.0; 3]));
        let q = Quat::from_array(node.rotation.map_or([0.0, 0.0, 0.0, 1.0], |r| r.0));
        if !t.is_finite() || !s.is_finite() || !q.is_finite() {
            return Err(
                self.err(format!("nodes[{i}]"), "translation, rotation or scale holds a non-finite number".into())
            );
        }
        if q.length_squared() < 1e-12 {
            return Err(self.err(format!("nodes[{i}].rotation"), "a zero quaternion is not a rotation".into()));
        }
        Ok(Mat4::from_scale_rotation_translation(s, q.normalize(), t))
    }

    /// A mesh placed by one node: its primitives as `mesh` shapes the builder moves to world
    /// space.
    fn bake(&mut self, m: usize, p: &Placed) -> Result<(), GltfError> {
        let det = Mat3::from_mat4(p.world).determinant();
        if det == 0.0 || !det.is_finite() {
            self.out.push(format!(
                "{}: nodes[{}]: the world transform is singular (e.g. a zero scale); its mesh is flat or empty, skipped",
                self.file(),
                p.node
            ));
            return Ok(());
        }
        // The builder flips front faces where the transform's determinant is negative (glTF 2.0
        // spec §3.7.4 "Instantiation").
        for (k, mesh, used) in self.mesh_shapes(m)? {
            self.shape(m, k, mesh, used, p.world, None)?;
        }
        Ok(())
    }

    /// A mesh several nodes place: one object (read once), one instance per node.
    fn instance(&mut self, m: usize, p: &Placed) -> Result<(), GltfError> {
        let det = Mat3::from_mat4(p.world).determinant();
        if det == 0.0 || !det.is_finite() {
            self.out.push(format!(
                "{}: nodes[{}]: the world transform is singular; instance skipped",
                self.file(),
                p.node
            ));
            return Ok(());
        }
        let object = match self.objects.get(&m) {
            Some(&o) => o,
            None => {
                let shapes = self.mesh_shapes(m)?;
                let name = self.root.meshes[m].name.clone().unwrap_or_else(|| format!("meshes[{m}]"));
                let object = self.out.builder.begin_object(ObjectEntity { name, location: self.location.clone() });
                for (k, mesh, used) in shapes {
                    self.shape(m, k, mesh, used, Mat4::IDENTITY, Some(object))?;
                }
                self.out.builder.end_object(object);
                self.objects.insert(m, object);
                object
            }
        };
        let e = InstanceEntity { object, world_from_object: p.world, location: self.location.clone() };
        self.out.builder.instance(e).map_err(|e| self.built(format!("nodes[{}]", p.node), e))
    }

    /// Primitive `k` of mesh `m` as a bulk `mesh` shape (flat-shaded without normals, as the
    /// spec asks), in the world or in `object`.
    fn shape(
        &mut self,
        m: usize,
        k: usize,
        mesh: TriangleMesh,
        used: material::Converted,
        world_from_object: Mat4,
        object: Option<ObjectId>,
    ) -> Result<(), GltfError> {
        let at = format!("meshes[{m}].primitives[{k}]");
        let facenormals = LocatedParam {
            param: Param { ty: "bool".into(), name: "facenormals".into(), value: ParamValue::Bools(vec![true]) },
            location: self.location.clone(),
            spelling: format!("{at}.attributes"),
        };
        let (mut params, mut cutoff) = (vec![facenormals], None);
        if let Some(cut) = &used.alpha {
            // The shape's `alpha` and the cutoff it keeps: the texture's α·factor ≥ cutoff is
            // α ≥ cutoff / factor (a factor of 0 leaves α = 0, nothing kept).
            let value = match &cut.texture {
                Some(t) if cut.factor > 0.0 => ("texture", ParamValue::Strings(vec![t.clone()])),
                Some(_) => ("float", ParamValue::Numbers(vec![0.0])),
                None => ("float", ParamValue::Numbers(vec![cut.factor as f64])),
            };
            let textured = value.0 == "texture";
            params.push(LocatedParam {
                param: Param { ty: value.0.into(), name: "alpha".into(), value: value.1 },
                location: self.location.clone(),
                spelling: format!("{at}.material's alpha"),
            });
            cutoff = Some(if textured { cut.cutoff / cut.factor } else { cut.cutoff });
        }
        let mut e = ShapeEntity::new("mesh", ParamSet::new(params), self.location.clone());
        e.world_from_object = world_from_object;
        e.material = MaterialRef::Id(used.material);
        e.area_light = used.area_light;
        e.object = object;
        e.mesh = Some(mesh);
        e.alpha_rule = cutoff.map(AlphaRule::Cutoff);
        self.out.builder.shape(e).map_err(|e| self.built(at, e))
    }

    /// Mesh `m`'s primitives as object-space meshes, with their index and material.
    fn mesh_shapes(&mut self, m: usize) -> Result<Vec<(usize, TriangleMesh, material::Converted)>, GltfError> {
        let mesh = &self.root.meshes[m];
        let mut shapes = Vec::new();
        for (k, prim) in mesh.primitives.iter().enumerate() {
            if let Some((mesh, used)) = self.primitive(m, k, prim)? {
                shapes.push((k, mesh, used));
            }
        }
        Ok(shapes)
    }

    /// One primitive: triangles (strips and fans converted), positions, normals, TEXCOORD_0.
    /// Points and lines are skipped with a warning. Only the vertices its triangles use are kept.
    fn primitive(
        &mut self,
        m: usize,
        k: usize,
        prim: &json::mesh::Primitive,
    ) -> Result<Option<(TriangleMesh, material::Converted)>, GltfError> {
        use json::mesh::{Mode, Semantic};
        use json::validation::Checked::Valid;
        let at = format!("meshes[{m}].primitives[{k}]");
        let file = self.file();
        let mode = match prim.mode {
            Valid(mode) => mode,
            _ => return Err(self.err(format!("{at}.mode"), "invalid primitive mode".into())),
        };
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            self.out.once(
                "mode",
                format!("{file}: {at}: mode {mode:?} skipped (only triangles, strips and fans are rendered)"),
            );
            return Ok(None);
        }
        if prim.targets.is_some() {
            self.out.once("morph", format!("{file}: {at}: morph targets ignored (the base mesh is rendered)"));
        }
        let attribute = |s: Semantic| prim.attributes.get(&Valid(s)).map(|i| i.value());
        if attribute(Semantic::Colors(0)).is_some() {
            self.out.once("colors", format!("{file}: {at}: COLOR_0 vertex colours ignored"));
        }
        let Some(pos_index) = attribute(Semantic::Positions) else {
            return Err(self.err(format!("{at}.attributes"), "no POSITION attribute".into()));
        };
        let positions = self.accessors.elements(pos_index, &[3], &format!("{at}.attributes.POSITION"))?;
        let n = positions.count;
        let with_count = |e: accessor::Elements<'a>, name: &str| -> Result<accessor::Elements<'a>, GltfError> {
            if e.count != n {
                return Err(
                    self.err(format!("{at}.attributes.{name}"), format!("{} elements where POSITION has {n}", e.count))
                );
            }
            Ok(e)
        };
        let normals = match attribute(Semantic::Normals) {
            Some(i) => {
                Some(with_count(self.accessors.elements(i, &[3], &format!("{at}.attributes.NORMAL"))?, "NORMAL")?)
            }
            None => None,
        };
        let uvs = match attribute(Semantic::TexCoords(0)) {
            Some(i) => {
                let e = self.accessors.elements(i, &[2], &format!("{at}.attributes.TEXCOORD_0"))?;
                if !e.is_float_like() {
                    return Err(
                        self.err(format!("{at}.attributes.TEXCOORD_0"), "must be floats or normalized integers".into())
                    );
                }
                Some(with_count(e, "TEXCOORD_0")?)
            }
            None => None,
        };
        // The vertex sequence: indices, or 0..n; its triangles are paid for before any is made.
        let index_elements = match prim.indices {
            Some(i) => {
                let where_ = format!("{at}.indices");
                let e = self.accessors.elements(i.value(), &[1], &where_)?;
                if !e.is_unsigned_int() {
                    return Err(self.err(where_, "indices must be unsigned integers, not normalized".into()));
                }
                Some(e)
            }
            None => None,
        };
        let length = index_elements.as_ref().map_or(n, |e| e.count);
        let cost = match mode {
            Mode::Triangles => length / 3,
            _ => length.saturating_sub(2),
        } as u64;
        if cost > self.triangle_budget {
            return Err(self.err(
                at,
                "the scene would hold more triangles than its size can describe (meshes or accessors reused too often)"
                    .into(),
            ));
        }
        self.triangle_budget -= cost;
        if n > u32::MAX as usize {
            return Err(self.err(format!("{at}.attributes.POSITION"), format!("{n} vertices are too many")));
        }
        let index_accessor = prim.indices.map_or(0, |i| i.value());
        let out_of_range = |j: usize, v: u32| GltfError::Invalid {
            path: file.clone(),
            place: Place::Unknown,
            at: format!("{at}.indices (accessors[{index_accessor}])"),
            message: format!("index {v} at element {j} is out of range: POSITION has {n} vertices"),
        };
        if mode == Mode::Triangles && length % 3 != 0 {
            self.out.push(format!(
                "{file}: {at}: {length} vertices is not a multiple of 3; the last {} ignored",
                length % 3
            ));
        }
        let mut triangles: Vec<[u32; 3]> = match (&index_elements, mode) {
            // Read straight into triangles (the common case: no copy of the index list).
            (Some(e), Mode::Triangles) => {
                let triangles = e.uint_groups::<3>();
                if let Some(j) = triangles.iter().flatten().position(|&v| v as usize >= n) {
                    return Err(out_of_range(j, triangles[j / 3][j % 3]));
                }
                if let Some(j) = (3 * triangles.len()..e.count).find(|&j| e.uint(j) as usize >= n) {
                    return Err(out_of_range(j, e.uint(j)));
                }
                triangles
            }
            (None, Mode::Triangles) => (0..(n / 3) as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
            (e, _) => {
                let sequence: Vec<u32> = match e {
                    Some(e) => e.uint_groups::<1>().into_iter().map(|[v]| v).collect(),
                    None => (0..n as u32).collect(),
                };
                if let Some(j) = sequence.iter().position(|&v| v as usize >= n) {
                    return Err(out_of_range(j, sequence[j]));
                }
                // glTF 2.0 spec §3.7.2.1: strip triangle i = (v_i, v_{i+1+i%2}, v_{i+2-i%2}),
                // fan triangle i = (v_{i+1}, v_{i+2}, v_0).
                let count = sequence.len().saturating_sub(2);
                if mode == Mode::TriangleStrip {
                    (0..count).map(|i| [sequence[i], sequence[i + 1 + i % 2], sequence[i + 2 - i % 2]]).collect()
                } else {
                    (0..count).map(|i| [sequence[i + 1], sequence[i + 2], sequence[0]]).collect()
                }
            }
        };
        if triangles.is_empty() {
            self.out.push(format!("{file}: {at}: no triangles, skipped"));
            return Ok(None);
        }
        // The vertices kept (ascending original indices), `None` = all of them, in order.
        let kept = self.compact(&mut triangles, n);
        let which = kept.as_deref();
        let original = |k: usize| which.map_or(k as u32, |w| w[k]);
        let pos = positions.floats::<3, _>(which, Vec3::from);
        if let Some(k) = pos.iter().position(|p| !p.is_finite()) {
            let p = pos[k];
            return Err(self.err(
                format!("{at}.attributes.POSITION (accessors[{pos_index}])"),
                format!("vertex {} is not finite ({}, {}, {})", original(k), p.x, p.y, p.z),
            ));
        }
        let normals = match &normals {
            Some(e) => {
                let mut out = e.floats::<3, _>(which, Vec3::from);
                if let Some(k) = out.iter().position(|v| !v.is_finite()) {
                    return Err(
                        self.err(format!("{at}.attributes.NORMAL"), format!("normal {} is not finite", original(k)))
                    );
                }
                for v in &mut out {
                    *v = v.normalize_or_zero();
                }
                Some(out)
            }
            None => None,
        };
        let uvs = match &uvs {
            // glTF's (0, 0) is the image's top-left corner, irrgrad's its bottom-left.
            Some(e) => {
                let out = e.floats::<2, _>(which, |[u, v]| Vec2::new(u, 1.0 - v));
                if let Some(k) = out.iter().position(|t| !t.is_finite()) {
                    return Err(
                        self.err(format!("{at}.attributes.TEXCOORD_0"), format!("uv {} is not finite", original(k)))
                    );
                }
                Some(out)
            }
            None => None,
        };
        let used = self.material(prim.material.map(|i| i.value()))?;
        let mesh = TriangleMesh { positions: pos, indices: triangles, normals, uvs, flip_orientation: false };
        Ok(Some((mesh, used)))
    }

    /// Renumbers `triangles` over the vertices they use, kept in ascending order of their index
    /// among the `n`, and returns those indices; `None` (nothing renumbered) when every vertex is
    /// used. The lookup is a table over all `n` vertices when that is not much larger than the
    /// triangles, else a sorted list (a sparse accessor may claim far more vertices than it uses).
    fn compact(&mut self, triangles: &mut [[u32; 3]], n: usize) -> Option<Vec<u32>> {
        if n <= 16 * 3 * triangles.len() + (1 << 16) {
            if self.remap.len() < n {
                self.remap.resize(n, u32::MAX);
            }
            let remap = &mut self.remap[..n];
            for &v in triangles.iter().flatten() {
                remap[v as usize] = 0;
            }
            let used = remap.iter().filter(|&&slot| slot == 0).count();
            if used == n {
                remap.fill(u32::MAX);
                return None;
            }
            let mut kept = Vec::with_capacity(used);
            for (v, slot) in remap.iter_mut().enumerate() {
                if *slot == 0 {
                    *slot = kept.len() as u32;
                    kept.push(v as u32);
                }
            }
            for v in triangles.iter_mut().flatten() {
                *v = remap[*v as usize];
            }
            for &v in &kept {
                remap[v as usize] = u32::MAX;
            }
            Some(kept)
        } else {
            let mut kept: Vec<u32> = triangles.iter().flatten().copied().collect();
            kept.sort_unstable();
            kept.dedup();
            for v in triangles.iter_mut().flatten() {
                *v = kept.partition_point(|&k| k < *v) as u32;
            }
            Some(kept)
        }
    }

    /// What glTF material `index` became (translated on first use).
    fn material(&mut self, index: Option<usize>) -> Result<material::Converted, GltfError> {
        if let Some(done) = self.converted.get(&index) {
            return Ok(done.clone());
        }
        let c = match index {
            Some(i) => {
                let m = self
                    .root
                    .materials
                    .get(i)
                    .ok_or_else(|| self.err("materials".into(), format!("materials[{i}] does not exist")))?;
                self.materials.convert(Some(i), m, &mut self.out)?
            }
            None => self.materials.default_material(&mut self.out)?,
        };
        self.converted.insert(index, c.clone());
        Ok(c)
    }

    /// A node's camera: perspective with `yfov` (the vertical field of view), an optional
    /// `aspectRatio` (the film's shape) and `znear`/`zfar` (clip planes); orthographic ones are
    /// skipped with a warning (irrgrad's camera is perspective).
    fn camera(&mut self, c: usize, p: &Placed) -> Result<(), GltfError> {
        let cam = &self.root.cameras[c];
        let at = format!("cameras[{c}]");
        let Some(persp) = &cam.perspective else {
            self.out.push(format!(
                "{}: {at} (at nodes[{}]): orthographic cameras are not supported; skipped",
                self.file(),
                p.node
            ));
            return Ok(());
        };
        let yfov = persp.yfov;
        if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
            return Err(self.err(format!("{at}.perspective.yfov"), format!("{yfov} must lie in (0, π) radians")));
        }
        let aspect = persp.aspect_ratio;
        if let Some(a) = aspect {
            if !(a > 0.0 && a.is_finite()) {
                return Err(self.err(format!("{at}.perspective.aspectRatio"), format!("{a} must be positive")));
            }
        }
        let Some(world_from_camera) = camera_frame(&p.world) else {
            return Err(self.err(format!("nodes[{}]", p.node), "the camera's transform is singular".into()));
        };
        // yfov spans the image's height whatever its shape (`FovAxis::Y`); an aspectRatio sets
        // the film's shape, its longer side FILM_LONG_SIDE pixels.
        let film_size = aspect.map(|a| {
            let side = FILM_LONG_SIDE as f32;
            if a >= 1.0 {
                (FILM_LONG_SIDE, (side / a).round().max(1.0) as u32)
            } else {
                ((side * a).round().max(1.0) as u32, FILM_LONG_SIDE)
            }
        });
        // The projection's clip planes are depths along the view axis, as irrgrad's are.
        let (znear, zfar) = (persp.znear, persp.zfar.unwrap_or(f32::INFINITY));
        if !(znear >= 0.0 && znear.is_finite()) {
            return Err(self.err(format!("{at}.perspective.znear"), format!("{znear} must be non-negative")));
        }
        if zfar.partial_cmp(&znear) != Some(std::cmp::Ordering::Greater) {
            return Err(self.err(format!("{at}.perspective.zfar"), format!("{zfar} must exceed znear = {znear}")));
        }
        let mut names = Vec::new();
        for n in [cam.name.as_ref(), self.root.nodes[p.node].name.as_ref()].into_iter().flatten() {
            if !n.is_empty() && !names.contains(n) {
                names.push(n.clone());
            }
        }
        let cam_at = format!("{at}.perspective");
        let loc = &self.location;
        let mut params = vec![
            numbers("float", "fov", vec![yfov.to_degrees() as f64], loc, format!("{cam_at}.yfov")),
            numbers("float", "nearclip", vec![znear as f64], loc, format!("{cam_at}.znear")),
            numbers("float", "farclip", vec![zfar as f64], loc, format!("{cam_at}.zfar")),
        ];
        if let Some((width, height)) = film_size {
            params.push(numbers("integer", "xresolution", vec![width as f64], loc, format!("{cam_at}.aspectRatio")));
            params.push(numbers("integer", "yresolution", vec![height as f64], loc, format!("{cam_at}.aspectRatio")));
        }
        let e = NamedCameraEntity { names, params: ParamSet::new(params), world_from_camera, location: loc.clone() };
        self.out.builder.named_camera(e).map_err(|e| self.built(at, e))
    }

    /// A `KHR_lights_punctual` light at a node. Intensities are taken as they are: candela for
    /// point and spot lights, lux for directional ones, read as irrgrad's W/sr and W/m²
    /// (`docs/gltf-format.md` §Units). Lights shine along the node's −Z.
    fn light(&mut self, l: usize, p: &Placed) -> Result<(), GltfError> {
        use gltf::json::extensions::scene::khr_lights_punctual::Type;
        use json::validation::Checked::Valid;
        let lights = self.root.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref());
        let at = format!("extensions.KHR_lights_punctual.lights[{l}]");
        let Some(light) = lights.and_then(|ls| ls.lights.get(l)) else {
            return Err(self.err(format!("nodes[{}]", p.node), format!("{at} does not exist")));
        };
        let colour = Vec3::from(light.color);
        let intensity = light.intensity;
        if !colour.is_finite() || colour.min_element() < 0.0 {
            return Err(self.err(format!("{at}.color"), "must be finite and non-negative".into()));
        }
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(self.err(format!("{at}.intensity"), format!("{intensity} must be non-negative")));
        }
        let emitted = colour * intensity;
        if light.range.is_some() {
            self.out.once(
                "range",
                format!(
                    "{}: {at}: range ignored (lights fall off by the inverse square law without a cut-off)",
                    self.file()
                ),
            );
        }
        let direction = p.world.transform_vector3(-Vec3::Z).normalize_or_zero();
        let Valid(kind) = light.type_ else {
            return Err(self.err(format!("{at}.type"), "invalid light type".into()));
        };
        if kind != Type::Point && direction == Vec3::ZERO {
            return Err(self
                .err(format!("nodes[{}]", p.node), "the light's direction is undefined (singular transform)".into()));
        }
        let loc = &self.location;
        let intensity = vec![emitted.x as f64, emitted.y as f64, emitted.z as f64];
        // Lights shine along their node's −Z (the signs of its zeros kept).
        let along = || numbers("point3", "to", vec![-0.0, -0.0, -1.0], loc, format!("nodes[{}]", p.node));
        let (kind, params) = match kind {
            Type::Point => ("point", vec![numbers("rgb", "I", intensity, loc, format!("{at}.intensity"))]),
            Type::Directional => {
                ("distant", vec![numbers("rgb", "L", intensity, loc, format!("{at}.intensity")), along()])
            }
            Type::Spot => {
                // The defaults when `spot` is absent (the validation requires it anyway).
                let (inner, outer) = light
                    .spot
                    .as_ref()
                    .map_or((0.0, std::f32::consts::FRAC_PI_4), |s| (s.inner_cone_angle, s.outer_cone_angle));
                if !(outer > 0.0 && outer <= std::f32::consts::FRAC_PI_2 + 1e-6) {
                    return Err(self.err(format!("{at}.spot.outerConeAngle"), format!("{outer} must lie in (0, π/2]")));
                }
                if !(inner >= 0.0 && inner <= outer) {
                    return Err(self.err(
                        format!("{at}.spot.innerConeAngle"),
                        format!("{inner} must lie in [0, outerConeAngle = {outer}]"),
                    ));
                }
                let spot = format!("{at}.spot");
                let params = vec![
                    numbers("rgb", "I", intensity, loc, format!("{at}.intensity")),
                    along(),
                    numbers("float", "cosconeangle", vec![outer.cos() as f64], loc, format!("{spot}.outerConeAngle")),
                    numbers(
                        "float",
                        "cosfalloffstart",
                        vec![inner.cos() as f64],
                        loc,
                        format!("{spot}.innerConeAngle"),
                    ),
                ];
                ("conespot", params)
            }
        };
        let e = LightEntity {
            kind: kind.into(),
            params: ParamSet::new(params),
            world_from_light: p.world,
            location: loc.clone(),
        };
        let built = if kind == "conespot" { self.out.builder.cone_spot_light(e) } else { self.out.builder.light(e) };
        built.map_err(|e| self.built(at, e))
    }
}

/// The longer side of the image a glTF camera with an `aspectRatio` asks for, in pixels.
pub const FILM_LONG_SIDE: u32 = 640;

/// irrgrad's camera-to-world matrix for a glTF camera node: glTF cameras look along their −Z
/// with +Y up and +X to the right of the image (glTF 2.0 spec §3.10.2 "View Matrix"); irrgrad's camera space
/// looks along +z with +y up and +x to the right. Scale and shear are dropped.
fn camera_frame(world: &Mat4) -> Option<Mat4> {
    let eye = world.transform_point3(Vec3::ZERO);
    super::build::view_frame(eye, world.transform_vector3(-Vec3::Z), world.transform_vector3(Vec3::Y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_frame_keeps_gltf_orientation() {
        // Identity node: looks along −Z, +X to the right, +Y up.
        let m = camera_frame(&Mat4::IDENTITY).unwrap();
        assert!(m.transform_vector3(Vec3::Z).abs_diff_eq(-Vec3::Z, 1e-6));
        assert!(m.transform_vector3(Vec3::X).abs_diff_eq(Vec3::X, 1e-6));
        assert!(m.transform_vector3(Vec3::Y).abs_diff_eq(Vec3::Y, 1e-6));
        // Scale is dropped.
        let s = camera_frame(&Mat4::from_scale(Vec3::splat(3.0))).unwrap();
        assert!(s.transform_vector3(Vec3::X).abs_diff_eq(Vec3::X, 1e-6));
        assert!(camera_frame(&Mat4::ZERO).is_none());
    }
}
