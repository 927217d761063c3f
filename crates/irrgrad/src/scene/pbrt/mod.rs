//! A practical subset of pbrt-v2/v3/v4 scene files → [`SceneDescription`] (world space).
//!
//! `tokenizer` splits bytes into tokens with line numbers, `params` reads `"type name" [..]`
//! lists and colours, `build` turns shapes, lights, materials and textures into descriptions, `options` the
//! camera, film and sampler.
//! Unknown directives and parameters become warnings ("file:line: ..."); malformed text is a
//! [`SceneError::Syntax`] with "file:line".
//!
//! Block structure follows pbrt-v4: options (Camera, Film, Sampler, Integrator, ...) before
//! `WorldBegin`, shapes, lights and materials after it; a second `WorldBegin`, an options
//! directive inside the world, a world directive before `WorldBegin` or after `WorldEnd` and
//! an `AttributeBegin` never closed are errors. Tokens must be UTF-8 (a BOM is skipped; comments
//! may hold any bytes).
mod build;
mod material;
mod options;
mod params;
mod texture;
mod tokenizer;
pub mod write;

pub(crate) use build::similarity_scale;
pub(crate) use material::{named_metal, COPPER};
pub(crate) use texture::blend;

use super::{
    AreaEmission, Dialect, IntegratorDesc, LightDesc, Material, ObjectDesc, ParamList, SceneDescription, SceneError,
    SpotFalloff,
};
use glam::{Mat4, Vec3};
use irrgrad_math::transform;
use params::LineError;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use tokenizer::{parse_number, Tok, Token, Tokenizer};

/// Loads a pbrt scene file (gzipped or not); [`crate::scene::load`] also applies
/// [`check_renderable`].
pub fn load(path: &Path) -> Result<SceneDescription, SceneError> {
    load_with(path, &Default::default())
}

/// [`load`] with the given treatment of meshes without normals (`super::normals`).
pub fn load_with(path: &Path, normals: &super::normals::NormalOptions) -> Result<SceneDescription, SceneError> {
    let bytes = super::read_input(path)?;
    let mut desc = parse_with(&bytes, path, true, normals)?;
    desc.inputs.insert(0, path.to_path_buf());
    Ok(desc)
}

/// Parses scene text as if it were the file `source` (relative paths resolve against its folder).
pub fn parse_str(text: &str, source: &Path) -> Result<SceneDescription, SceneError> {
    parse_bytes(text.as_bytes(), source)
}

/// Parses scene bytes as if they were the file `source`: UTF-8 is checked here.
pub fn parse_bytes(bytes: &[u8], source: &Path) -> Result<SceneDescription, SceneError> {
    parse_with(bytes, source, true, &Default::default())
}

/// Parses scene bytes without touching any file: `Include`, `Import` and `plymesh` are errors
/// (the fuzzing entry point).
pub fn parse_bytes_no_files(bytes: &[u8], source: &Path) -> Result<SceneDescription, SceneError> {
    parse_with(bytes, source, false, &Default::default())
}

/// Every directive name of pbrt v2, v3 and v4 (read or skipped), for format detection.
const DIRECTIVES: &[&str] = &[
    "Accelerator",
    "ActiveTransform",
    "AreaLightSource",
    "Attribute",
    "AttributeBegin",
    "AttributeEnd",
    "Camera",
    "ColorSpace",
    "ConcatTransform",
    "CoordSysTransform",
    "CoordinateSystem",
    "Film",
    "Identity",
    "Import",
    "Include",
    "Integrator",
    "LightSource",
    "LookAt",
    "MakeNamedMaterial",
    "MakeNamedMedium",
    "Material",
    "MediumInterface",
    "NamedMaterial",
    "ObjectBegin",
    "ObjectEnd",
    "ObjectInstance",
    "Option",
    "PixelFilter",
    "Renderer",
    "ReverseOrientation",
    "Rotate",
    "Sampler",
    "Scale",
    "Shape",
    "SurfaceIntegrator",
    "Texture",
    "Transform",
    "TransformBegin",
    "TransformEnd",
    "TransformTimes",
    "Translate",
    "Volume",
    "VolumeIntegrator",
    "WorldBegin",
    "WorldEnd",
];

/// Whether the start of a file looks like pbrt text: its first token (after whitespace and
/// comments, a BOM skipped) is a pbrt directive. `head` may be cut anywhere; a head that is all
/// comments is not enough.
pub fn looks_like_pbrt(head: &[u8]) -> bool {
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    match Tokenizer::new(head).next() {
        Ok(Some(Token { tok: Tok::Word(w), .. })) => DIRECTIVES.iter().any(|d| d.as_bytes() == w),
        _ => false,
    }
}

/// What pbrt calls lights, for [`crate::scene::check_renderable`]'s "no lights" message.
pub const LIGHT_SOURCES: &str = "no LightSource, no AreaLightSource";

/// [`crate::scene::check_renderable`] with pbrt's names for lights (the fuzz target's checks).
pub fn check_renderable(desc: &SceneDescription) -> Result<(), SceneError> {
    super::check_renderable(desc, LIGHT_SOURCES)
}

fn parse_with(
    bytes: &[u8],
    source: &Path,
    files: bool,
    normals: &super::normals::NormalOptions,
) -> Result<SceneDescription, SceneError> {
    let mut l = Loader::new(source);
    l.files = files;
    l.scene.normal_options = *normals;
    l.parse_file(bytes, source, 0)?;
    if let Some(open) = l.attr_stack.iter().find(|s| !s.object) {
        return Err(SceneError::Syntax {
            location: open.loc.clone(),
            message: "AttributeBegin without a matching AttributeEnd".into(),
        });
    }
    if let Some(o) = &l.object {
        let name = super::clip(o.name.as_bytes());
        l.warnings_push(format!("{}: ObjectBegin \"{name}\" without ObjectEnd", source.display()));
    }
    if !l.xform_stack.is_empty() {
        l.warnings_push(format!("{}: TransformBegin without TransformEnd", source.display()));
    }
    if let (Block::Options, Some((loc, what))) = (l.block, &l.pre_world) {
        let w = format!("{loc}: {what} without a WorldBegin before it; read as part of the world");
        l.warnings_push(w);
    }
    cap_warnings(&mut l.scene.warnings);
    if l.v4 {
        for light in &mut l.scene.lights {
            if let LightDesc::Spot { falloff, .. } = light {
                *falloff = SpotFalloff::Smoothstep;
            }
        }
    }
    Ok(l.scene)
}

/// Where the parser is in pbrt's block structure.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Block {
    /// Before `WorldBegin`: camera, film, sampler, integrator.
    Options,
    /// After `WorldBegin`: shapes, lights, materials.
    World,
    /// After `WorldEnd`.
    Ended,
}

/// One saved attribute state, with where it was saved (for "never closed" errors).
struct Saved {
    gs: GState,
    loc: String,
    /// Saved by `ObjectBegin` rather than `AttributeBegin`.
    object: bool,
}

/// The attribute state that `AttributeBegin`/`End` save and restore.
#[derive(Clone)]
struct GState {
    ctm: Mat4,
    reverse: bool,
    material: usize,
    area: Option<AreaEmission>,
}

/// Parser state across all included files.
struct Loader {
    scene: SceneDescription,
    gs: GState,
    attr_stack: Vec<Saved>,
    xform_stack: Vec<Mat4>,
    named_materials: HashMap<String, usize>,
    /// Named textures (`Texture`), float and spectrum ones in one namespace.
    textures: HashMap<String, crate::texture::Texture>,
    /// Images read so far, by (path, encoding): textures naming the same file share it.
    images: HashMap<(PathBuf, String), std::sync::Arc<crate::texture::Image>>,
    /// The folder of the file whose directive is being read (relative image names).
    file_dir: PathBuf,
    coord_sys: HashMap<String, Mat4>,
    object: Option<ObjectDesc>,
    object_index: HashMap<String, usize>,
    /// Material types already warned about (one warning per type).
    warned: HashSet<String>,
    /// Set when pbrt-v4-only spellings are seen (spot lights then use smoothstep falloff).
    v4: bool,
    /// Whether Include/Import/plymesh may read files (off for fuzzing).
    files: bool,
    block: Block,
    /// The first world directive seen before `WorldBegin`: (file:line, name).
    pre_world: Option<(String, String)>,
}

/// One file being read: its name for locations, its folder for relative paths, its tokens.
struct FileCtx<'a> {
    name: String,
    dir: PathBuf,
    tok: Tokenizer<'a>,
}

impl<'a> FileCtx<'a> {
    fn loc(&self, line: u32) -> String {
        format!("{}:{}", self.name, line)
    }
    fn err(&self, line: u32, message: impl Into<String>) -> SceneError {
        SceneError::Syntax { location: self.loc(line), message: message.into() }
    }
    fn lift(&self, e: LineError) -> SceneError {
        self.err(e.0, e.1)
    }
    fn next(&mut self) -> Result<Option<Token<'a>>, SceneError> {
        let r = self.tok.next();
        r.map_err(|e| SceneError::Syntax { location: format!("{}:{}", self.name, e.0), message: e.1 })
    }
    fn peek(&mut self) -> Result<Option<Token<'a>>, SceneError> {
        let r = self.tok.peek();
        r.map_err(|e| SceneError::Syntax { location: format!("{}:{}", self.name, e.0), message: e.1 })
    }
    /// Reads `n` numbers, bare or in one bracketed list.
    fn numbers(&mut self, n: usize, line: u32, what: &str) -> Result<Vec<f64>, SceneError> {
        let bracketed = matches!(self.peek()?, Some(Token { tok: Tok::Open, .. }));
        if bracketed {
            self.next()?;
        }
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let t = self.next()?;
            match t {
                // A directive name: the numbers ran out (said at the directive's own line).
                Some(Token { tok: Tok::Word(w), line: l })
                    if !w[0].is_ascii_uppercase() || parse_number(w).is_some() =>
                {
                    out.push(params::number(w, l).map_err(|e| SceneError::Syntax {
                        location: format!("{}:{}", self.name, e.0),
                        message: format!("{what}: {}", e.1),
                    })?)
                }
                _ => return Err(self.err(line, format!("{what}: {n} numbers expected, found {}", out.len()))),
            }
        }
        if bracketed && !matches!(self.next()?, Some(Token { tok: Tok::Close, .. })) {
            return Err(self.err(line, format!("{what}: unbalanced brackets, ']' expected after {n} numbers")));
        }
        Ok(out)
    }
    /// Reads one quoted string argument.
    fn string(&mut self, line: u32, what: &str) -> Result<String, SceneError> {
        let t = self.next()?;
        match t {
            Some(Token { tok: Tok::Str(s), .. }) => match std::str::from_utf8(s) {
                Ok(s) => Ok(s.to_string()),
                Err(_) => Err(self.err(line, format!("{what}: the string is not UTF-8"))),
            },
            _ => Err(self.err(line, format!("{what}: a quoted string expected"))),
        }
    }
    fn params(&mut self, v4: &mut bool) -> Result<ParamList, SceneError> {
        let r = params::parse_params(&mut self.tok, v4);
        r.map_err(|e| self.lift(e))
    }
    /// Skips an unknown directive's arguments: strings, numbers, bools and bracketed lists.
    fn skip_args(&mut self, line: u32) -> Result<(), SceneError> {
        loop {
            let Some(t) = self.peek()? else { return Ok(()) };
            match t.tok {
                Tok::Str(_) => {}
                Tok::Word(w) if parse_number(w).is_some() || w == b"true" || w == b"false" => {}
                Tok::Open => {
                    self.next()?;
                    loop {
                        match self.next()?.map(|t| t.tok) {
                            None => {
                                return Err(
                                    self.err(line, "unbalanced brackets: ']' expected before the end of the file")
                                )
                            }
                            Some(Tok::Close) => break,
                            Some(Tok::Open) => return Err(self.err(line, "unbalanced brackets: '[' inside a list")),
                            _ => {}
                        }
                    }
                    continue;
                }
                Tok::Close => return Err(self.err(t.line, "unbalanced brackets: unexpected ']'")),
                Tok::Word(_) => return Ok(()),
            }
            self.next()?;
        }
    }
}

fn v3(n: &[f64]) -> Vec3 {
    Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32)
}

impl Loader {
    fn new(source: &Path) -> Loader {
        let scene = SceneDescription {
            source: source.to_path_buf(),
            materials: vec![Material::default()],
            ..Default::default()
        };
        Loader {
            scene,
            gs: GState { ctm: Mat4::IDENTITY, reverse: false, material: 0, area: None },
            attr_stack: Vec::new(),
            xform_stack: Vec::new(),
            named_materials: HashMap::new(),
            textures: HashMap::new(),
            images: HashMap::new(),
            file_dir: PathBuf::new(),
            coord_sys: HashMap::new(),
            object: None,
            object_index: HashMap::new(),
            warned: HashSet::new(),
            v4: false,
            files: true,
            block: Block::Options,
            pre_world: None,
        }
    }

    fn warnings_push(&mut self, w: String) {
        self.scene.warnings.push(w);
    }

    fn parse_file(&mut self, bytes: &[u8], path: &Path, depth: usize) -> Result<(), SceneError> {
        let bytes = utf8_text(bytes, path)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut f = FileCtx { name: path.display().to_string(), dir, tok: Tokenizer::new(bytes) };
        loop {
            let Some(t) = f.next()? else { return Ok(()) };
            let line = t.line;
            let Tok::Word(w) = t.tok else {
                return Err(f.err(
                    line,
                    match t.tok {
                        Tok::Str(s) => format!("a directive expected, found \"{}\"", super::clip(s)),
                        Tok::Close => "unbalanced brackets: unexpected ']'".into(),
                        _ => "a directive expected, found '['".into(),
                    },
                ));
            };
            let name = super::clip(w);
            self.block_check(&name, &f.loc(line))?;
            self.directive(&name, line, &mut f, depth)?;
        }
    }

    /// pbrt-v4's block rules: options only before `WorldBegin`, world directives only inside
    /// the world (before `WorldBegin` they are remembered and refused when one comes).
    fn block_check(&mut self, name: &str, loc: &str) -> Result<(), SceneError> {
        const OPTIONS: &[&str] =
            &["Camera", "Film", "Sampler", "PixelFilter", "Accelerator", "Integrator", "SurfaceIntegrator"];
        const WORLD: &[&str] = &[
            "Shape",
            "LightSource",
            "AreaLightSource",
            "Material",
            "MakeNamedMaterial",
            "NamedMaterial",
            "Texture",
            "ObjectBegin",
            "ObjectInstance",
        ];
        let err = |message: String| Err(SceneError::Syntax { location: loc.to_string(), message });
        match (self.block, name) {
            (Block::World, "WorldBegin") => return err("a second WorldBegin (only one world block allowed)".into()),
            (Block::Ended, "WorldBegin") => {
                return err("WorldBegin after WorldEnd (only one world block allowed)".into())
            }
            (Block::Options, "WorldBegin") => {
                if let Some((at, what)) = &self.pre_world {
                    let message = format!("{what} before WorldBegin (allowed only inside the world block)");
                    return Err(SceneError::Syntax { location: at.clone(), message });
                }
            }
            (Block::Options, "WorldEnd") => return err("WorldEnd without WorldBegin".into()),
            (Block::Ended, "WorldEnd") => return err("a second WorldEnd".into()),
            (Block::World | Block::Ended, n) if OPTIONS.contains(&n) => {
                return err(format!("{n} after WorldBegin (allowed only before the world block)"))
            }
            (Block::Ended, n) if WORLD.contains(&n) => {
                return err(format!("{n} after WorldEnd (allowed only inside the world block)"))
            }
            (Block::Options, n) if WORLD.contains(&n) && self.pre_world.is_none() => {
                self.pre_world = Some((loc.to_string(), n.to_string()))
            }
            _ => {}
        }
        Ok(())
    }

    fn post(&mut self, m: Mat4) {
        self.gs.ctm *= m;
    }

    fn directive(&mut self, name: &str, line: u32, f: &mut FileCtx, depth: usize) -> Result<(), SceneError> {
        self.directive_inner(name, line, f, depth)?;
        let moves = ["Translate", "Scale", "Rotate", "LookAt", "Transform", "ConcatTransform"];
        if moves.contains(&name) && !self.gs.ctm.is_finite() {
            return Err(f.err(line, format!("{name}: the transform overflows (a non-finite matrix)")));
        }
        Ok(())
    }

    fn directive_inner(&mut self, name: &str, line: u32, f: &mut FileCtx, depth: usize) -> Result<(), SceneError> {
        let loc = f.loc(line);
        match name {
            "Identity" => self.gs.ctm = Mat4::IDENTITY,
            "Translate" => {
                let n = f.numbers(3, line, name)?;
                self.post(Mat4::from_translation(v3(&n)));
            }
            "Scale" => {
                let n = f.numbers(3, line, name)?;
                self.post(Mat4::from_scale(v3(&n)));
            }
            "Rotate" => {
                let n = f.numbers(4, line, name)?;
                let axis = v3(&n[1..]);
                if axis.length_squared() == 0.0 {
                    return Err(f.err(line, "Rotate: a non-zero axis expected"));
                }
                self.post(transform::rotate(n[0] as f32, axis));
            }
            "LookAt" => {
                let n = f.numbers(9, line, name)?;
                let (eye, look, up) = (v3(&n), v3(&n[3..]), v3(&n[6..]));
                let m = transform::look_at(eye, look, up);
                if !m.is_finite() {
                    return Err(f.err(line, "LookAt: eye, target and up must not be degenerate"));
                }
                self.post(m);
            }
            "Transform" | "ConcatTransform" => {
                let n = f.numbers(16, line, name)?;
                let a: [f32; 16] = std::array::from_fn(|i| n[i] as f32);
                let m = transform::from_pbrt_numbers(&a);
                if name == "Transform" {
                    self.gs.ctm = m
                } else {
                    self.post(m)
                }
            }
            "CoordinateSystem" => {
                let s = f.string(line, name)?;
                self.coord_sys.insert(s, self.gs.ctm);
            }
            "CoordSysTransform" => {
                let s = f.string(line, name)?;
                match self.coord_sys.get(&s) {
                    Some(m) => self.gs.ctm = *m,
                    None => self.warnings_push(format!("{loc}: CoordSysTransform: unknown coordinate system \"{s}\"")),
                }
            }
            "ReverseOrientation" => self.gs.reverse = !self.gs.reverse,
            "AttributeBegin" => self.attr_stack.push(Saved { gs: self.gs.clone(), loc: loc.clone(), object: false }),
            "AttributeEnd" => match self.attr_stack.pop() {
                Some(s) if !s.object => self.gs = s.gs,
                Some(_) => {
                    return Err(f.err(line, "AttributeEnd inside an ObjectBegin block without its AttributeBegin"))
                }
                None => self.warnings_push(format!("{loc}: unmatched AttributeEnd ignored")),
            },
            "TransformBegin" => self.xform_stack.push(self.gs.ctm),
            "TransformEnd" => match self.xform_stack.pop() {
                Some(m) => self.gs.ctm = m,
                None => self.warnings_push(format!("{loc}: unmatched TransformEnd ignored")),
            },
            "ObjectBegin" => {
                let s = f.string(line, name)?;
                if self.object.is_some() {
                    return Err(f.err(line, "ObjectBegin inside another ObjectBegin: ObjectEnd expected first"));
                }
                if self.object_index.contains_key(&s) {
                    let shown = super::clip(s.as_bytes());
                    self.warnings_push(format!(
                        "{loc}: ObjectBegin \"{shown}\" redefines an earlier object of that name; the later one is used"
                    ));
                }
                self.attr_stack.push(Saved { gs: self.gs.clone(), loc: loc.clone(), object: true });
                self.object = Some(ObjectDesc { name: s, shapes: Vec::new() });
            }
            "ObjectEnd" => match self.object.take() {
                Some(o) => {
                    self.object_index.insert(o.name.clone(), self.scene.objects.len());
                    self.scene.objects.push(o);
                    match self.attr_stack.pop() {
                        Some(s) if s.object => self.gs = s.gs,
                        _ => return Err(f.err(line, "ObjectEnd inside an AttributeBegin block opened in the object")),
                    }
                }
                None => self.warnings_push(format!("{loc}: ObjectEnd without ObjectBegin ignored")),
            },
            "ObjectInstance" => {
                let s = f.string(line, name)?;
                match self.object_index.get(&s) {
                    Some(_) if self.object.is_some() => {
                        return Err(f.err(line, "ObjectInstance inside an ObjectBegin block (nested instancing)"))
                    }
                    Some(&object) => {
                        self.scene.instances.push(super::InstanceDesc { object, world_from_object: self.gs.ctm })
                    }
                    None => self.warnings_push(format!(
                        "{loc}: ObjectInstance: unknown object \"{}\" ignored",
                        super::clip(s.as_bytes())
                    )),
                }
            }
            "Include" | "Import" => {
                let s = f.string(line, name)?;
                let shown = super::clip(s.as_bytes());
                if !self.files {
                    return Err(f.err(line, format!("{name} \"{shown}\": file access is disabled")));
                }
                let path = f.dir.join(&s);
                if depth > 32 {
                    return Err(f.err(line, format!("{name} \"{shown}\": includes nested too deeply")));
                }
                let bytes =
                    super::read_input(&path).map_err(|e| f.err(line, format!("{name} \"{shown}\": {}", e.cause())))?;
                self.scene.inputs.push(path.clone());
                self.parse_file(&bytes, &path, depth + 1)?;
            }
            "WorldBegin" => {
                self.block = Block::World;
                self.gs.ctm = Mat4::IDENTITY;
                self.coord_sys.insert("world".into(), Mat4::IDENTITY);
            }
            "WorldEnd" => self.block = Block::Ended,
            "Camera" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.camera(&kind, &p, &loc).map_err(|m| f.err(line, m))?;
            }
            "Film" => {
                let kind = f.string(line, name)?;
                self.v4 |= kind == "rgb" || kind == "gbuffer" || kind == "spectral";
                let p = f.params(&mut self.v4)?;
                self.film(&p, &loc).map_err(|m| f.err(line, m))?;
            }
            "Sampler" => {
                let _ = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.sampler(&p).map_err(|m| f.err(line, m))?;
            }
            "PixelFilter" | "Accelerator" => {
                let _ = f.string(line, name)?;
                f.params(&mut self.v4)?;
            }
            "Integrator" | "SurfaceIntegrator" => {
                let kind = f.string(line, name)?;
                let params = f.params(&mut self.v4)?;
                let dialect = if name == "SurfaceIntegrator" { Dialect::V2 } else { Dialect::V3 };
                self.scene.integrator = IntegratorDesc { name: kind, params, dialect, location: loc.clone() };
            }
            "Material" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                let m = self.material(&kind, &p, &loc).map_err(|m| f.err(line, m))?;
                self.gs.material = self.scene.materials.len();
                self.scene.materials.push(m);
            }
            "MakeNamedMaterial" => {
                let s = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                let kind = p.string("type").unwrap_or_else(|| {
                    self.scene
                        .warnings
                        .push(format!("{loc}: MakeNamedMaterial \"{s}\" without \"string type\"; using matte"));
                    "matte"
                });
                let m = self.material(kind, &p, &loc).map_err(|m| f.err(line, m))?;
                if self.named_materials.contains_key(&s) {
                    let shown = super::clip(s.as_bytes());
                    self.warnings_push(format!(
                        "{loc}: MakeNamedMaterial \"{shown}\" redefines an earlier material of that name; the later one \
                         is used"
                    ));
                }
                self.named_materials.insert(s, self.scene.materials.len());
                self.scene.materials.push(m);
            }
            "NamedMaterial" => {
                let s = f.string(line, name)?;
                match self.named_materials.get(&s) {
                    Some(&i) => self.gs.material = i,
                    None => self.warnings_push(format!(
                        "{loc}: NamedMaterial: unknown material \"{}\"; keeping the current one",
                        super::clip(s.as_bytes())
                    )),
                }
            }
            "Texture" => {
                let tex = f.string(line, name)?;
                let ty = f.string(line, name)?;
                let class = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                let dir = f.dir.clone();
                let t = self.texture(&class, ty == "float", &p, &loc, &dir).map_err(|m| f.err(line, m))?;
                self.textures.insert(tex, t);
            }
            "LightSource" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.file_dir.clone_from(&f.dir);
                self.light(&kind, &p, &loc).map_err(|m| f.err(line, m))?;
            }
            "AreaLightSource" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.area_light(&kind, &p, &loc).map_err(|m| f.err(line, m))?;
            }
            "Shape" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.shape(&kind, &p, f, line)?;
            }
            "ActiveTransform" => {
                let _ = f.next()?;
                self.warnings_push(format!("{loc}: ActiveTransform not supported (no motion blur), ignored"));
            }
            _ => {
                self.v4 |= matches!(name, "ColorSpace" | "Option" | "Attribute");
                f.skip_args(line)?;
                self.warnings_push(format!("{loc}: unknown or unsupported directive \"{name}\" skipped"));
            }
        }
        Ok(())
    }
}

/// The text of a scene file: a UTF-8 BOM skipped, a UTF-16 one refused ("not UTF-8 text" at
/// line 1). The rest is checked token by token by the tokenizer (NUL bytes and invalid UTF-8
/// are errors there, at their line), so that comments may hold any bytes.
fn utf8_text<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a [u8], SceneError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.starts_with(b"\xFF\xFE") || bytes.starts_with(b"\xFE\xFF") {
        return Err(SceneError::Syntax {
            location: format!("{}:1", path.display()),
            message: "not UTF-8 text (a UTF-16 byte-order mark; save the file as UTF-8)".into(),
        });
    }
    Ok(bytes)
}

/// Most warnings kept from one scene: a file with 10 000 unmatched `AttributeEnd`s gets the first
/// ones and a count, not 10 000 lines on stderr.
pub const MAX_WARNINGS: usize = 100;

pub(crate) fn cap_warnings(w: &mut Vec<String>) {
    if w.len() > MAX_WARNINGS {
        let more = w.len() - MAX_WARNINGS;
        w.truncate(MAX_WARNINGS);
        w.push(format!("... and {more} more warnings not shown"));
    }
}
