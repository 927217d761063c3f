//! A practical subset of pbrt-v2/v3/v4 scene files → [`SceneDescription`] (world space).
//!
//! `tokenizer` splits bytes into tokens with line numbers, `params` reads `"type name" [..]`
//! lists into located parameters, this file reads directives and keeps the graphics state
//! (transforms, attribute stack, coordinate systems, objects), `directives.rs` turns directives
//! into entities (`scene::entity`) for the one builder (`scene::build`), which makes the
//! materials, textures, shapes and lights.
//! Unknown directives and parameters become warnings ("file:line: ..."); malformed text is a
//! [`SceneError::Syntax`] with "file:line".
//!
//! Block structure follows pbrt-v4: options (Camera, Film, Sampler, Integrator, ...) before
//! `WorldBegin`, shapes, lights and materials after it; a second `WorldBegin`, an options
//! directive inside the world, a world directive before `WorldBegin` or after `WorldEnd` and
//! an `AttributeBegin` never closed are errors. Tokens must be UTF-8 (a BOM is skipped; comments
//! may hold any bytes).
mod directives;
mod params;
mod tokenizer;
pub mod write;

pub use super::build::{cap_warnings, MAX_WARNINGS};

use super::build::{BuildOptions, SceneBuilder};
use super::entity::{AreaLightId, Location, MaterialId, ObjectId, ParamSet};
use super::{SceneDescription, SceneError};
use glam::{Mat4, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tokenizer::LineError;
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
/// (the fuzzing entry point), and a `loopsubdiv` may make at most [`FUZZ_SUBDIVIDED_TRIANGLES`].
pub fn parse_bytes_no_files(bytes: &[u8], source: &Path) -> Result<SceneDescription, SceneError> {
    let options =
        BuildOptions { files: false, max_subdivided_triangles: FUZZ_SUBDIVIDED_TRIANGLES, ..Default::default() };
    parse_options(bytes, source, options)
}

/// The triangles a subdivided shape may have under [`parse_bytes_no_files`]: a 400-byte input
/// asking for 8 levels of an octahedron (half a million triangles) took 4 s in the fuzzer's
/// instrumented build, where libFuzzer allows 1 s.
pub const FUZZ_SUBDIVIDED_TRIANGLES: u64 = 1 << 16;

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
    parse_options(bytes, source, BuildOptions { files, normals: *normals, ..Default::default() })
}

fn parse_options(bytes: &[u8], source: &Path, options: BuildOptions) -> Result<SceneDescription, SceneError> {
    let mut l = Loader::new(source, options);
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
    Ok(l.builder.finish())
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
    material: MaterialId,
    area: Option<AreaLightId>,
}

/// The object being defined (`ObjectBegin` without its `ObjectEnd` yet).
struct OpenObject {
    id: ObjectId,
    name: String,
}

/// Parser state across all included files; what the directives describe goes to `builder`.
struct Loader {
    builder: SceneBuilder,
    gs: GState,
    attr_stack: Vec<Saved>,
    xform_stack: Vec<Mat4>,
    coord_sys: HashMap<String, Mat4>,
    object: Option<OpenObject>,
    /// Objects ended so far, by name (a later one of a name wins).
    object_index: HashMap<String, ObjectId>,
    /// Whether Include/Import may read files (off for fuzzing).
    files: bool,
    block: Block,
    /// The first world directive seen before `WorldBegin`: (file:line, name).
    pre_world: Option<(String, String)>,
}

/// One file being read: its name for locations, its folder for relative paths, its tokens.
struct FileCtx<'a> {
    name: String,
    file: Arc<Path>,
    dir: PathBuf,
    tok: Tokenizer<'a>,
}

impl<'a> FileCtx<'a> {
    fn loc(&self, line: u32) -> String {
        format!("{}:{}", self.name, line)
    }
    /// A line of this file as an entity's location.
    fn at(&self, line: u32) -> Location {
        Location::new(self.file.clone(), line)
    }
    fn err(&self, line: u32, message: impl Into<String>) -> SceneError {
        SceneError::Syntax { location: self.loc(line), message: message.into() }
    }
    fn lift(&self, e: LineError) -> SceneError {
        self.err(e.line, e.message)
    }
    fn next(&mut self) -> Result<Option<Token<'a>>, SceneError> {
        let r = self.tok.next();
        r.map_err(|e| SceneError::Syntax { location: format!("{}:{}", self.name, e.line), message: e.message })
    }
    fn peek(&mut self) -> Result<Option<Token<'a>>, SceneError> {
        let r = self.tok.peek();
        r.map_err(|e| SceneError::Syntax { location: format!("{}:{}", self.name, e.line), message: e.message })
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
                        location: format!("{}:{}", self.name, e.line),
                        message: format!("{what}: {}", e.message),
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
    fn params(&mut self, v4: &mut bool) -> Result<ParamSet, SceneError> {
        let r = params::parse_params(&mut self.tok, v4, &self.file);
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
    fn new(source: &Path, options: BuildOptions) -> Loader {
        Loader {
            builder: SceneBuilder::new(source, options),
            gs: GState { ctm: Mat4::IDENTITY, reverse: false, material: MaterialId::DEFAULT, area: None },
            attr_stack: Vec::new(),
            xform_stack: Vec::new(),
            coord_sys: HashMap::new(),
            object: None,
            object_index: HashMap::new(),
            files: options.files,
            block: Block::Options,
            pre_world: None,
        }
    }

    fn warnings_push(&mut self, w: String) {
        self.builder.warn(w);
    }

    /// The parameter list that follows a directive's arguments; a pbrt-v4 spelling in it
    /// switches the builder to v4's defaults.
    fn params(&mut self, f: &mut FileCtx) -> Result<ParamSet, SceneError> {
        let mut v4 = false;
        let p = f.params(&mut v4)?;
        if v4 {
            self.builder.mark_pbrt_v4();
        }
        Ok(p)
    }

    fn parse_file(&mut self, bytes: &[u8], path: &Path, depth: usize) -> Result<(), SceneError> {
        let bytes = utf8_text(bytes, path)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let file: Arc<Path> = Arc::from(path);
        let mut f = FileCtx { name: path.display().to_string(), file, dir, tok: Tokenizer::new(bytes) };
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

    fn directive(&mut self, name: &str, line: u32, f: &mut FileCtx, depth: usize) -> Result<(), SceneError> {
        self.directive_inner(name, line, f, depth)?;
        let moves = ["Translate", "Scale", "Rotate", "LookAt", "Transform", "ConcatTransform"];
        if moves.contains(&name) && !self.gs.ctm.is_finite() {
            return Err(f.err(line, format!("{name}: the transform overflows (a non-finite matrix)")));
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
