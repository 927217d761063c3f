//! A practical subset of pbrt-v2/v3/v4 scene files → [`SceneDescription`] (world space).
//!
//! `tokenizer` splits bytes into tokens with line numbers, `params` reads `"type name" [..]`
//! lists and colours, `build` turns shapes, lights, materials and textures into descriptions.
//! Unknown directives and parameters become warnings ("file:line: ..."); malformed text is a
//! [`SceneError::Syntax`] with "file:line".
mod build;
mod params;
mod tokenizer;

use super::{
    AreaEmission, Dialect, IntegratorDesc, LightDesc, Material, ObjectDesc, ParamList, SceneDescription, SceneError,
    SpotFalloff,
};
use crate::transform;
use glam::{Mat4, Vec3};
use params::LineError;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use tokenizer::{parse_number, Tok, Token, Tokenizer};

/// Loads a pbrt scene file (gzipped or not).
pub fn load(path: &Path) -> Result<SceneDescription, SceneError> {
    let bytes = super::ply::read_file_bytes(path)?;
    parse_bytes(&bytes, path)
}

/// Parses scene text as if it were the file `source` (relative paths resolve against its folder).
pub fn parse_str(text: &str, source: &Path) -> Result<SceneDescription, SceneError> {
    parse_bytes(text.as_bytes(), source)
}

fn parse_bytes(bytes: &[u8], source: &Path) -> Result<SceneDescription, SceneError> {
    let mut l = Loader::new(source);
    l.parse_file(bytes, source, 0)?;
    if l.object.is_some() {
        l.warnings_push(format!("{}: ObjectBegin without ObjectEnd", source.display()));
    }
    if l.v4 {
        for light in &mut l.scene.lights {
            if let LightDesc::Spot { falloff, .. } = light {
                *falloff = SpotFalloff::Smoothstep;
            }
        }
    }
    Ok(l.scene)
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
    attr_stack: Vec<GState>,
    xform_stack: Vec<Mat4>,
    named_materials: HashMap<String, usize>,
    textures: HashMap<String, Vec3>,
    coord_sys: HashMap<String, Mat4>,
    object: Option<ObjectDesc>,
    object_index: HashMap<String, usize>,
    /// Material types already warned about (one warning per type).
    warned: HashSet<String>,
    /// Set when pbrt-v4-only spellings are seen (spot lights then use smoothstep falloff).
    v4: bool,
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
                Some(Token { tok: Tok::Word(w), line: l }) => {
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
            Some(Token { tok: Tok::Str(s), .. }) => Ok(String::from_utf8_lossy(s).into_owned()),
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
            coord_sys: HashMap::new(),
            object: None,
            object_index: HashMap::new(),
            warned: HashSet::new(),
            v4: false,
        }
    }

    fn warnings_push(&mut self, w: String) {
        self.scene.warnings.push(w);
    }

    fn parse_file(&mut self, bytes: &[u8], path: &Path, depth: usize) -> Result<(), SceneError> {
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut f = FileCtx { name: path.display().to_string(), dir, tok: Tokenizer::new(bytes) };
        loop {
            let Some(t) = f.next()? else { return Ok(()) };
            let line = t.line;
            let Tok::Word(w) = t.tok else {
                return Err(f.err(
                    line,
                    match t.tok {
                        Tok::Str(s) => format!("a directive expected, found \"{}\"", String::from_utf8_lossy(s)),
                        Tok::Close => "unbalanced brackets: unexpected ']'".into(),
                        _ => "a directive expected, found '['".into(),
                    },
                ));
            };
            let name = String::from_utf8_lossy(w).into_owned();
            self.directive(&name, line, &mut f, depth)?;
        }
    }

    fn post(&mut self, m: Mat4) {
        self.gs.ctm *= m;
    }

    fn directive(&mut self, name: &str, line: u32, f: &mut FileCtx, depth: usize) -> Result<(), SceneError> {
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
            "AttributeBegin" => self.attr_stack.push(self.gs.clone()),
            "AttributeEnd" => match self.attr_stack.pop() {
                Some(g) => self.gs = g,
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
                self.attr_stack.push(self.gs.clone());
                self.object = Some(ObjectDesc { name: s, shapes: Vec::new() });
            }
            "ObjectEnd" => {
                match self.object.take() {
                    Some(o) => {
                        self.object_index.insert(o.name.clone(), self.scene.objects.len());
                        self.scene.objects.push(o);
                    }
                    None => self.warnings_push(format!("{loc}: ObjectEnd without ObjectBegin ignored")),
                }
                if let Some(g) = self.attr_stack.pop() {
                    self.gs = g;
                }
            }
            "ObjectInstance" => {
                let s = f.string(line, name)?;
                match self.object_index.get(&s) {
                    Some(&object) => {
                        self.scene.instances.push(super::InstanceDesc { object, world_from_object: self.gs.ctm })
                    }
                    None => self.warnings_push(format!("{loc}: ObjectInstance: unknown object \"{s}\" ignored")),
                }
            }
            "Include" | "Import" => {
                let s = f.string(line, name)?;
                let path = f.dir.join(&s);
                if depth > 32 {
                    return Err(f.err(line, format!("{name} \"{s}\": includes nested too deeply")));
                }
                let bytes = super::ply::read_file_bytes(&path)
                    .map_err(|e| f.err(line, format!("{name}: cannot read \"{s}\": {e}")))?;
                self.parse_file(&bytes, &path, depth + 1)?;
            }
            "WorldBegin" => {
                self.gs.ctm = Mat4::IDENTITY;
                self.coord_sys.insert("world".into(), Mat4::IDENTITY);
            }
            "WorldEnd" => {}
            "Camera" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                let world_from_camera = self.gs.ctm.inverse();
                if !world_from_camera.is_finite() {
                    return Err(f.err(line, "Camera: the camera transform is singular"));
                }
                self.coord_sys.insert("camera".into(), world_from_camera);
                if kind != "perspective" {
                    self.warnings_push(format!("{loc}: Camera \"{kind}\" not supported; using a perspective camera"));
                }
                let cam = &mut self.scene.camera;
                cam.world_from_camera = world_from_camera;
                cam.fov_degrees = p.float("fov").unwrap_or(90.0) as f32;
                cam.screen_window =
                    p.numbers("screenwindow").filter(|v| v.len() >= 4).map(|v| std::array::from_fn(|i| v[i] as f32));
                let known = [
                    "fov",
                    "screenwindow",
                    "lensradius",
                    "focaldistance",
                    "frameaspectratio",
                    "shutteropen",
                    "shutterclose",
                ];
                params::warn_unused(&p, &known, "Camera", &loc, &mut self.scene.warnings);
            }
            "Film" => {
                let kind = f.string(line, name)?;
                self.v4 |= kind == "rgb" || kind == "gbuffer" || kind == "spectral";
                let p = f.params(&mut self.v4)?;
                let film = &mut self.scene.film;
                film.width = p.float("xresolution").map_or(640, |v| v as u32);
                film.height = p.float("yresolution").map_or(480, |v| v as u32);
                film.filename = p.string("filename").map(str::to_string);
                params::warn_unused(
                    &p,
                    &["xresolution", "yresolution", "filename"],
                    "Film",
                    &loc,
                    &mut self.scene.warnings,
                );
            }
            "Sampler" => {
                let _ = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.scene.pixel_samples = p.float("pixelsamples").map(|v| v as u32);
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
                let m = self.material(&kind, &p, &loc);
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
                let m = self.material(kind, &p, &loc);
                self.named_materials.insert(s, self.scene.materials.len());
                self.scene.materials.push(m);
            }
            "NamedMaterial" => {
                let s = f.string(line, name)?;
                match self.named_materials.get(&s) {
                    Some(&i) => self.gs.material = i,
                    None => self.warnings_push(format!(
                        "{loc}: NamedMaterial: unknown material \"{s}\"; keeping the current one"
                    )),
                }
            }
            "Texture" => {
                let tex = f.string(line, name)?;
                let _ty = f.string(line, name)?;
                let class = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                let c = self.texture(&class, &p, &loc);
                self.textures.insert(tex, c);
            }
            "LightSource" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.light(&kind, &p, &loc);
            }
            "AreaLightSource" => {
                let kind = f.string(line, name)?;
                let p = f.params(&mut self.v4)?;
                self.area_light(&kind, &p, &loc);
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
