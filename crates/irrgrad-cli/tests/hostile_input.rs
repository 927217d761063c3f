//! The bad-input corpus: a table of hostile scenes, meshes, gzip files and command lines, each
//! run through the binary in a fresh temp dir. Every case checks the exit code, that stderr is
//! short (one line for errors) and names file:line where there is one, that nothing panicked,
//! that nothing was left behind and that no input changed.
//!
//! To add a case: push `case("name")` with `.file(..)`/`.scene(..)` for inputs, `.args(..)`
//! (`{dir}` is the case's folder) and one expectation (`.fails(..)`, `.warns(..)`, `.ok()`),
//! optionally `.at("scene.pbrt:6")`, `.lines(n)` or `.creates(..)`. `IRRGRAD_EXPORT_SEEDS=DIR
//! cargo test --test hostile_input export_seeds -- --ignored` writes the inputs out as fuzz seeds.
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How long one case may run before it counts as a hang.
const TIMEOUT: Duration = Duration::from_secs(20);

/// What a case's run must show.
#[derive(Clone, Debug, PartialEq)]
enum Outcome {
    /// Non-zero exit; stderr (at most `max_lines`) contains every needle.
    Fails,
    /// Exit 0; stdout + stderr contain every needle (for warnings: run `info`, which lists them).
    Succeeds,
}

/// A case's own assertion: (the case's folder, stdout, stderr) → what went wrong.
type CheckFn = fn(&Path, &str, &str) -> Result<(), String>;

/// One hostile input: files written into a fresh folder, the command line, the expectations.
#[derive(Clone, Debug)]
struct Case {
    name: String,
    files: Vec<(String, Vec<u8>)>,
    args: Vec<String>,
    outcome: Outcome,
    needles: Vec<String>,
    /// "file:line" the message must name (the folder prefix is not part of it).
    location: Option<String>,
    /// Strings that must not appear (e.g. a later line's location).
    absent: Vec<String>,
    max_lines: usize,
    /// Files the run may create (on success).
    creates: Vec<String>,
    /// Longest allowed output line (catches huge tokens echoed back).
    max_line_len: usize,
    category: &'static str,
    /// Extra preparation after the files are written (symlinks, FIFOs, permissions).
    setup: Option<fn(&Path)>,
    /// Extra assertion after the run: (the case's folder, stdout, stderr).
    check: Option<CheckFn>,
}

fn case(name: &str) -> Case {
    Case {
        name: name.to_string(),
        files: Vec::new(),
        args: Vec::new(),
        outcome: Outcome::Fails,
        needles: Vec::new(),
        location: None,
        absent: Vec::new(),
        max_lines: 1,
        creates: Vec::new(),
        max_line_len: 600,
        category: "",
        setup: None,
        check: None,
    }
}

/// The options block: lines 1-3. `world()` adds WorldBegin (4) and a light (5); extra text
/// starts at line 6.
const OPTS: &str = "LookAt 0 0 -5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" [40]\nFilm \"image\" \"integer xresolution\" [16] \"integer yresolution\" [16]\n";
const LIGHT: &str = "LightSource \"point\" \"rgb I\" [10 10 10] \"point from\" [0 0 -4]\n";
const SPHERE: &str = "Shape \"sphere\" \"float radius\" [1]\n";

/// A scene whose world text `extra` starts at line 6.
fn world(extra: &str) -> String {
    format!("{OPTS}WorldBegin\n{LIGHT}{extra}")
}

/// `world(extra)` plus a sphere at the end, so there is something to render.
fn world_ok(extra: &str) -> String {
    let sep = if extra.is_empty() || extra.ends_with('\n') { "" } else { "\n" };
    world(&format!("{extra}{sep}{SPHERE}"))
}

const RENDER: &[&str] =
    &["render", "{dir}/scene.pbrt", "-o", "{dir}/out.exr", "--resolution", "16x16", "--spp", "1", "--quiet"];

impl Case {
    fn file(mut self, path: &str, bytes: impl Into<Vec<u8>>) -> Self {
        self.files.push((path.to_string(), bytes.into()));
        self
    }
    /// `scene.pbrt` with `text`, rendered (errors) or listed by `info` (warnings).
    fn scene(self, text: impl Into<Vec<u8>>) -> Self {
        let c = self.file("scene.pbrt", text);
        if c.args.is_empty() {
            c.args(RENDER)
        } else {
            c
        }
    }
    fn args(mut self, args: &[&str]) -> Self {
        self.args = args.iter().map(|s| s.to_string()).collect();
        self
    }
    fn fails(mut self, needles: &[&str]) -> Self {
        self.outcome = Outcome::Fails;
        self.needles = needles.iter().map(|s| s.to_string()).collect();
        self
    }
    /// Exit 0 from `info` on the first file, with every needle among the listed warnings.
    fn warns(mut self, needles: &[&str]) -> Self {
        let first = self.files.first().map(|f| f.0.clone()).unwrap_or_default();
        self.args = vec!["info".into(), format!("{{dir}}/{first}")];
        self.outcome = Outcome::Succeeds;
        self.needles = needles.iter().map(|s| s.to_string()).collect();
        self.needles.push("warning".into());
        self
    }
    /// Exit 0 (the default render creates out.exr).
    fn ok(mut self) -> Self {
        self.outcome = Outcome::Succeeds;
        if self.args.iter().any(|a| a == "{dir}/out.exr") {
            self.creates.push("out.exr".into());
        }
        self
    }
    /// More text the output must contain.
    fn has(mut self, needles: &[&str]) -> Self {
        self.needles.extend(needles.iter().map(|s| s.to_string()));
        self
    }
    fn at(mut self, location: &str) -> Self {
        self.location = Some(location.to_string());
        self
    }
    fn not(mut self, s: &str) -> Self {
        self.absent.push(s.to_string());
        self
    }
    fn lines(mut self, n: usize) -> Self {
        self.max_lines = n;
        self
    }
    #[allow(dead_code)] // for cases that write more than out.exr (e.g. --png)
    fn creates(mut self, name: &str) -> Self {
        self.creates.push(name.to_string());
        self
    }
    fn setup(mut self, f: fn(&Path)) -> Self {
        self.setup = Some(f);
        self
    }
    fn check(mut self, f: CheckFn) -> Self {
        self.check = Some(f);
        self
    }
    fn cat(mut self, category: &'static str) -> Self {
        self.category = category;
        self
    }
}

// ---------------------------------------------------------------------------------------------
// Input builders
// ---------------------------------------------------------------------------------------------

fn gz(data: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    enc.write_all(data).unwrap();
    enc.finish().unwrap()
}

/// A gzip file of `members` concatenated members of 1 MiB of zeros each (about 1 KB per MiB).
fn gzip_bomb(members: usize) -> Vec<u8> {
    let one = gz(&vec![0u8; 1 << 20]);
    one.repeat(members)
}

fn ascii_ply(verts: &[[f32; 3]], faces: &[&[i64]]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        verts.len(),
        faces.len()
    );
    for v in verts {
        s += &format!("{} {} {}\n", v[0], v[1], v[2]);
    }
    for f in faces {
        s += &format!("{}", f.len());
        for i in *f {
            s += &format!(" {i}");
        }
        s += "\n";
    }
    s
}

const TRI3: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
const QUAD4: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];

/// A binary little-endian PLY header claiming `nv` vertices and `nf` faces, followed by `body`.
fn binary_ply(nv: u64, nf: u64, body: &[u8]) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\nproperty float z\nelement face {nf}\nproperty list uchar uint vertex_indices\nend_header\n"
    )
    .into_bytes();
    b.extend_from_slice(body);
    b
}

fn tri_body() -> Vec<u8> {
    let mut b = Vec::new();
    for v in TRI3 {
        for c in v {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b.push(3);
    for i in 0u32..3 {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

fn utf16le(s: &str, bom: bool) -> Vec<u8> {
    let mut out = if bom { vec![0xFF, 0xFE] } else { Vec::new() };
    for u in s.encode_utf16() {
        out.extend_from_slice(&u.to_le_bytes());
    }
    out
}

fn utf16be(s: &str) -> Vec<u8> {
    let mut out = vec![0xFE, 0xFF];
    for u in s.encode_utf16() {
        out.extend_from_slice(&u.to_be_bytes());
    }
    out
}

/// A binary PLY of the vertices `verts` and one face whose count says `claimed` indices,
/// followed by `present` of them (cycling through the vertices).
fn big_face_ply(verts: &[[f32; 3]], claimed: u32, present: usize) -> Vec<u8> {
    let mut b = binary_ply(verts.len() as u64, 1, &[]);
    let header = String::from_utf8(b).unwrap().replace("list uchar uint", "list uint uint");
    b = header.into_bytes();
    for v in verts {
        for c in v {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b.extend_from_slice(&claimed.to_le_bytes());
    for i in 0..present {
        b.extend_from_slice(&((i % verts.len()) as u32).to_le_bytes());
    }
    b
}

/// A binary PLY of one convex-in-plan polygon of `n` vertices whose heights zig-zag, so that
/// every fan triangle around vertex 0 creases against its neighbours (each its own smoothing
/// group: the worst case for vertex normals).
fn zigzag_polygon_ply(n: usize) -> Vec<u8> {
    let verts: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            [a.cos(), a.sin(), if i % 2 == 0 { 0.0 } else { 0.05 }]
        })
        .collect();
    let mut b = big_face_ply(&verts, n as u32, 0);
    for i in 0..n as u32 {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

const PLYMESH: &str = "Shape \"plymesh\" \"string filename\" \"m.ply\"\n";
const OBJ_TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

// ---------------------------------------------------------------------------------------------
// The corpus
// ---------------------------------------------------------------------------------------------

fn corpus() -> Vec<Case> {
    let mut v = Vec::new();
    syntax(&mut v);
    numbers(&mut v);
    params(&mut v);
    state(&mut v);
    nonsense(&mut v);
    ply_cases(&mut v);
    obj_cases(&mut v);
    gzip_cases(&mut v);
    files(&mut v);
    encoding(&mut v);
    whitespace(&mut v);
    formats(&mut v);
    mitsuba_and_gltf(&mut v);
    messages(&mut v);
    losses(&mut v);
    cli(&mut v);
    v
}

fn syntax(v: &mut Vec<Case>) {
    let c = "syntax";
    let mut add = |x: Case| v.push(x.cat(c));
    add(case("unterminated string")
        .scene(world("Shape \"sphere\n"))
        .fails(&["unterminated string"])
        .at("scene.pbrt:6"));
    add(case("unterminated string at eof").scene(world("Shape \"sphere")).fails(&["unterminated"]).at("scene.pbrt:6"));
    add(case("unexpected close bracket").scene(world("]\n")).fails(&["unbalanced"]).at("scene.pbrt:6"));
    add(case("open bracket never closed")
        .scene(world("Shape \"sphere\" \"float radius\" [1\n"))
        .fails(&["']'"])
        .at("scene.pbrt:6"));
    add(case("bracket list runs into a directive")
        .scene(world("Shape \"sphere\" \"float radius\" [1\nAttributeBegin\n"))
        .fails(&["']' expected"])
        .at("scene.pbrt:6"));
    add(case("string where a directive belongs")
        .scene(world("Translate 0 0 0\n\"sphere\"\n"))
        .fails(&["directive expected"])
        .at("scene.pbrt:7"));
    add(case("open bracket where a directive belongs")
        .scene(world("[ 1 2 ]\n"))
        .fails(&["directive expected"])
        .at("scene.pbrt:6"));
    add(case("Translate short of numbers")
        .scene(world("Translate 1 2\nShape \"sphere\"\n"))
        .fails(&["3 numbers expected"])
        .at("scene.pbrt:6"));
    add(case("Translate with a word").scene(world("Translate 1 x 2\n")).fails(&["number expected"]).at("scene.pbrt:6"));
    add(case("Translate at end of file").scene(world("Translate 1")).fails(&["3 numbers expected"]).at("scene.pbrt:6"));
    add(case("Rotate zero axis").scene(world("Rotate 30 0 0 0\n")).fails(&["non-zero axis"]).at("scene.pbrt:6"));
    add(case("LookAt degenerate")
        .scene(format!("LookAt 0 0 0  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["degenerate"])
        .at("scene.pbrt:1"));
    add(case("Camera singular transform")
        .scene(format!("Scale 0 0 0\nCamera \"perspective\"\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["singular"])
        .at("scene.pbrt:2"));
    add(case("Transform with 15 numbers")
        .scene(world("Transform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0]\n"))
        .fails(&["16 numbers"])
        .at("scene.pbrt:6"));
    add(case("ConcatTransform without closing bracket")
        .scene(world("ConcatTransform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 Shape \"sphere\"\n"))
        .fails(&["ConcatTransform"])
        .at("scene.pbrt:6"));
    add(case("declaration with three words")
        .scene(world("Shape \"sphere\" \"float big radius\" [1]\n"))
        .fails(&["\"type name\""])
        .at("scene.pbrt:6"));
    add(case("declaration with one word")
        .scene(world("Shape \"sphere\" \"radius\" [1]\n"))
        .fails(&["\"type name\""])
        .at("scene.pbrt:6"));
    add(case("list mixes numbers and strings")
        .scene(world("Shape \"sphere\" \"float radius\" [1 \"two\"]\n"))
        .fails(&["mixes"])
        .at("scene.pbrt:6"));
    add(case("bool that is not a bool")
        .scene(world("AreaLightSource \"diffuse\" \"bool twosided\" \"maybe\"\n"))
        .fails(&["true or false"])
        .at("scene.pbrt:6"));
    add(case("value missing at end of file")
        .scene(world("Shape \"sphere\" \"float radius\""))
        .fails(&["value expected"])
        .at("scene.pbrt:6"));
    add(case("nested bracket in a parameter")
        .scene(world("Shape \"sphere\" \"float radius\" [ [1] ]\n"))
        .fails(&["'['"])
        .at("scene.pbrt:6"));
    add(case("infinite number")
        .scene(world("Shape \"sphere\" \"float radius\" [inf]\n"))
        .fails(&["non-finite"])
        .at("scene.pbrt:6"));
    add(case("nan number").scene(world("Translate nan 0 0\n")).fails(&["non-finite"]).at("scene.pbrt:6"));
    add(case("overflowing number")
        .scene(world("Shape \"sphere\" \"float radius\" [1e999]\n"))
        .fails(&["non-finite"])
        .at("scene.pbrt:6"));
    add(case("plymesh without filename").scene(world("Shape \"plymesh\"\n")).fails(&["filename"]).at("scene.pbrt:6"));
    add(case("trianglemesh without P")
        .scene(world("Shape \"trianglemesh\" \"integer indices\" [0 1 2]\n"))
        .fails(&["point P"])
        .at("scene.pbrt:6"));
    add(case("trianglemesh P not a multiple of 3")
        .scene(world("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0]\n"))
        .fails(&["multiple of 3"])
        .at("scene.pbrt:6"));
    add(case("trianglemesh index out of range")
        .scene(world("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 5]\n"))
        .fails(&["out of range"])
        .at("scene.pbrt:6"));
    add(case("trianglemesh indices not a multiple of 3")
        .scene(world("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1]\n"))
        .fails(&["multiple of 3"])
        .at("scene.pbrt:6"));
    add(case("trianglemesh normals of the wrong count")
        .scene(world("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"normal N\" [0 0 1]\n"))
        .fails(&["normal N"])
        .at("scene.pbrt:6"));
    add(case("trianglemesh of 4 vertices without indices")
        .scene(world_ok("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0 1 1 0]\n"))
        .warns(&["without \"indices\"", "scene.pbrt:6"]));
    add(case("unknown directive")
        .scene(world_ok("Bogus 1 2 \"x\"\n"))
        .warns(&["unknown or unsupported directive \"Bogus\"", "scene.pbrt:6"]));
    add(case("ActiveTransform")
        .scene(world_ok("ActiveTransform StartTime\n"))
        .warns(&["ActiveTransform", "scene.pbrt:6"]));
    add(case("unknown shape")
        .scene(world_ok("Shape \"nurbs\"\n"))
        .warns(&["Shape \"nurbs\" not supported", "scene.pbrt:6"]));
    add(case("unknown light").scene(world_ok("LightSource \"goniometric\"\n")).warns(&["goniometric", "scene.pbrt:6"]));
    add(case("CRLF line endings are fine").scene(world_ok("").replace('\n', "\r\n")).ok());
    add(case("tabs and form feeds are fine").scene(world_ok("").replace(' ', "\t")).ok());
}

fn numbers(v: &mut Vec<Case>) {
    let c = "numbers";
    let mut add = |x: Case| v.push(x.cat(c));
    let film = |res: &str| {
        format!("LookAt 0 0 -5  0 0 0  0 1 0\nCamera \"perspective\"\nFilm \"image\" \"integer xresolution\" [{res}]\nWorldBegin\n{LIGHT}{SPHERE}")
    };
    // No --resolution: the scene's own Film size counts.
    let render_own = &["render", "{dir}/scene.pbrt", "-o", "{dir}/out.exr", "--spp", "1", "--quiet"];
    add(case("xresolution beyond u32")
        .scene(film("4294967328"))
        .args(render_own)
        .fails(&["out of range for an integer"])
        .at("scene.pbrt:3"));
    add(case("xresolution beyond i32")
        .scene(film("2147483648"))
        .args(render_own)
        .fails(&["out of range"])
        .at("scene.pbrt:3"));
    add(case("xresolution negative").scene(film("-5")).args(render_own).fails(&["at least 1"]).at("scene.pbrt:3"));
    add(case("xresolution zero").scene(film("0")).args(render_own).fails(&["at least 1"]).at("scene.pbrt:3"));
    add(case("xresolution fractional")
        .scene(film("32.5"))
        .args(render_own)
        .fails(&["not a whole number"])
        .at("scene.pbrt:3"));
    add(case("xresolution exponent form is whole").scene(film("1.6e1")).args(render_own).ok());
    let sampler = |n: &str| format!("Sampler \"halton\" \"integer pixelsamples\" [{n}]\n{}", world_ok(""));
    add(case("pixelsamples zero").scene(sampler("0")).fails(&["pixelsamples"]).at("scene.pbrt:1"));
    add(case("pixelsamples negative").scene(sampler("-4")).fails(&["pixelsamples"]).at("scene.pbrt:1"));
    add(case("pixelsamples huge").scene(sampler("99999999999")).fails(&["out of range"]).at("scene.pbrt:1"));
    let filter = |p: &str| format!("PixelFilter \"gaussian\" {p}\n{}", world_ok(""));
    add(case("filter sigma nan").scene(filter("\"float sigma\" [nan]")).fails(&["sigma"]).at("scene.pbrt:1"));
    add(case("filter radius huge").scene(filter("\"float xradius\" [1e30]")).fails(&["xradius"]).at("scene.pbrt:1"));
    add(case("filter alpha zero").scene(filter("\"float alpha\" [0]")).fails(&["alpha"]).at("scene.pbrt:1"));
    let cubic = |p: &str| format!("PixelFilter \"mitchell\" {p}\n{}", world_ok(""));
    add(case("mitchell B nan").scene(cubic("\"float B\" [nan]")).fails(&["B"]).at("scene.pbrt:1"));
    add(case("mitchell C huge").scene(cubic("\"float C\" [1e30]")).fails(&["C"]).at("scene.pbrt:1"));
    add(case("mitchell lobes that cancel").scene(cubic("\"float B\" [100]")).fails(&["cancel"]).at("scene.pbrt:1"));
    let sinc = |p: &str| format!("PixelFilter \"sinc\" {p}\n{}", world_ok(""));
    add(case("sinc tau zero").scene(sinc("\"float tau\" [0]")).fails(&["tau"]).at("scene.pbrt:1"));
    add(case("sinc tau nan").scene(sinc("\"float tau\" [nan]")).fails(&["tau"]).at("scene.pbrt:1"));
    let mesh = |idx: &str| {
        world(&format!("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [{idx}]\n"))
    };
    add(case("index fractional").scene(mesh("0 1 2.5")).fails(&["not a whole number"]).at("scene.pbrt:6"));
    add(case("index negative").scene(mesh("0 1 -1")).fails(&["out of range"]).at("scene.pbrt:6"));
    add(case("index beyond i32").scene(mesh("0 1 3000000000")).fails(&["out of range"]).at("scene.pbrt:6"));
    add(case("maxdepth beyond i32")
        .scene(format!("Integrator \"path\" \"integer maxdepth\" [99999999999]\n{}", world_ok("")))
        .fails(&["out of range"])
        .at("scene.pbrt:1"));
    add(case("number on its own line is blamed there")
        .scene(world("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0]\n  \"integer indices\" [0 1\n 2.5]\n"))
        .fails(&["not a whole number"])
        .at("scene.pbrt:8"));
    add(case("huge coordinates overflow f32")
        .scene(world_ok("Translate 1e300 0 0\nShape \"sphere\"\n"))
        .fails(&["Translate: the transform overflows"])
        .at("scene.pbrt:6"));
}

fn params(v: &mut Vec<Case>) {
    let c = "parameters";
    let mut add = |x: Case| v.push(x.cat(c));
    add(case("float given a string")
        .scene(world("Shape \"sphere\" \"float radius\" \"one\"\n"))
        .fails(&["numbers expected", "\"one\""])
        .at("scene.pbrt:6"));
    add(case("float given nothing")
        .scene(format!("Camera \"perspective\" \"float fov\" []\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["\"float fov\": no values"])
        .at("scene.pbrt:1"));
    add(case("unknown parameter type")
        .scene(world("Shape \"sphere\" \"flaot radius\" [1]\n"))
        .fails(&["\"flaot radius\": unknown parameter type"])
        .at("scene.pbrt:6"));
    add(case("string where a float is read")
        .scene(format!("Camera \"perspective\" \"string fov\" \"wide\"\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["wrong type", "fov"])
        .at("scene.pbrt:1"));
    add(case("two values where one is read")
        .scene(format!("Camera \"perspective\" \"float fov\" [45 50]\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["one number", "found 2"])
        .at("scene.pbrt:1"));
    add(case("number where a filename is read")
        .scene(format!("Film \"image\" \"float filename\" [1]\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["wrong type"])
        .at("scene.pbrt:1"));
    add(case("string type given a number")
        .scene(world("Shape \"plymesh\" \"string filename\" 3\n"))
        .fails(&["quoted string expected"])
        .at("scene.pbrt:6"));
    add(case("rgb given a word")
        .scene(world("LightSource \"point\" \"rgb I\" \"red\"\n"))
        .fails(&["numbers expected"])
        .at("scene.pbrt:6"));
    add(case("bool given a number")
        .scene(world("AreaLightSource \"diffuse\" \"bool twosided\" [1]\n"))
        .fails(&["true or false"])
        .at("scene.pbrt:6"));
    add(case("texture given a number")
        .scene(world("Material \"matte\" \"texture Kd\" 5\n"))
        .fails(&["quoted string expected"])
        .at("scene.pbrt:6"));
    add(case("point light from with 2 numbers")
        .scene(world("LightSource \"point\" \"point3 from\" [0 0]\n"))
        .fails(&["3 numbers"])
        .at("scene.pbrt:6"));
    add(case("radius as an integer list of two")
        .scene(world("Shape \"sphere\" \"float radius\" [1 2]\n"))
        .fails(&["one number"])
        .at("scene.pbrt:6"));
    add(case("unused shape parameter").scene(world_ok("Shape \"sphere\" \"float radiuss\" [2]\n")).warns(&[
        "radiuss",
        "not supported",
        "scene.pbrt:6",
    ]));
    add(case("unused camera parameter")
        .scene(format!("Camera \"perspective\" \"float fovv\" [30]\nWorldBegin\n{LIGHT}{SPHERE}"))
        .warns(&["fovv", "scene.pbrt:1"]));
    add(case("unused light parameter")
        .scene(world_ok("LightSource \"point\" \"rgb Intensity\" [1 1 1]\n"))
        .warns(&["Intensity", "scene.pbrt:6"]));
    add(case("unused film parameter")
        .scene(format!("Film \"image\" \"float iso\" [100]\nWorldBegin\n{LIGHT}{SPHERE}"))
        .warns(&["iso", "scene.pbrt:1"]));
    add(case("named spectrum approximated")
        .scene(world_ok("Material \"matte\" \"spectrum Kd\" \"metal-Cu-eta\"\n"))
        .warns(&["spectrum", "scene.pbrt:6"]));
    add(case("blackbody approximated")
        .scene(world_ok("LightSource \"point\" \"blackbody I\" [6500]\n"))
        .warns(&["blackbody", "scene.pbrt:6"]));
    add(case("unknown texture")
        .scene(world_ok("Material \"matte\" \"texture Kd\" \"nope\"\n"))
        .warns(&["unknown texture \"nope\"", "scene.pbrt:6"]));
    add(case("rgb with 2 values")
        .scene(world_ok("Material \"matte\" \"rgb Kd\" [0.5 0.5]\n"))
        .warns(&["needs 3 values", "scene.pbrt:6"]));
}

fn state(v: &mut Vec<Case>) {
    let c = "state";
    let mut add = |x: Case| v.push(x.cat(c));
    add(case("AttributeBegin never closed")
        .scene(world_ok("AttributeBegin\n"))
        .fails(&["AttributeBegin without a matching AttributeEnd"])
        .at("scene.pbrt:6"));
    add(case("inner AttributeBegin never closed")
        .scene(world_ok("AttributeBegin\nAttributeBegin\nAttributeEnd\n"))
        .fails(&["AttributeBegin without"])
        .at("scene.pbrt:6"));
    add(case("AttributeEnd unmatched")
        .scene(world_ok("AttributeEnd\n"))
        .warns(&["unmatched AttributeEnd", "scene.pbrt:6"]));
    add(case("Camera after WorldBegin")
        .scene(world_ok("Camera \"perspective\"\n"))
        .fails(&["Camera after WorldBegin"])
        .at("scene.pbrt:6"));
    add(case("Film after WorldBegin")
        .scene(world_ok("Film \"image\"\n"))
        .fails(&["Film after WorldBegin"])
        .at("scene.pbrt:6"));
    add(case("Sampler after WorldBegin")
        .scene(world_ok("Sampler \"halton\"\n"))
        .fails(&["Sampler after WorldBegin"])
        .at("scene.pbrt:6"));
    add(case("Integrator after WorldBegin")
        .scene(world_ok("Integrator \"path\"\n"))
        .fails(&["Integrator after WorldBegin"])
        .at("scene.pbrt:6"));
    add(case("two WorldBegin").scene(world_ok("WorldBegin\n")).fails(&["second WorldBegin"]).at("scene.pbrt:6"));
    add(case("Shape before WorldBegin")
        .scene(format!("{SPHERE}{OPTS}WorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["Shape before WorldBegin"])
        .at("scene.pbrt:1"));
    add(case("LightSource before WorldBegin")
        .scene(format!("{OPTS}{LIGHT}WorldBegin\n{SPHERE}"))
        .fails(&["LightSource before WorldBegin"])
        .at("scene.pbrt:4"));
    add(case("Material before WorldBegin")
        .scene(format!("Material \"matte\"\n{}", world_ok("")))
        .fails(&["Material before WorldBegin"])
        .at("scene.pbrt:1"));
    add(case("Shape after WorldEnd")
        .scene(world_ok("WorldEnd\nShape \"sphere\"\n"))
        .fails(&["Shape after WorldEnd"])
        .at("scene.pbrt:7"));
    add(case("LightSource after WorldEnd")
        .scene(world(&format!("{SPHERE}WorldEnd\n{LIGHT}")))
        .fails(&["LightSource after WorldEnd"])
        .at("scene.pbrt:8"));
    add(case("WorldBegin after WorldEnd")
        .scene(world_ok("WorldEnd\nWorldBegin\n"))
        .fails(&["WorldBegin after WorldEnd"])
        .at("scene.pbrt:7"));
    add(case("WorldEnd twice").scene(world_ok("WorldEnd\nWorldEnd\n")).fails(&["second WorldEnd"]).at("scene.pbrt:7"));
    add(case("WorldEnd without WorldBegin")
        .scene(format!("{OPTS}WorldEnd\n"))
        .fails(&["WorldEnd without WorldBegin"])
        .at("scene.pbrt:4"));
    add(case("no WorldBegin at all")
        .scene(format!("{LIGHT}{SPHERE}"))
        .warns(&["without a WorldBegin", "scene.pbrt:1"]));
    add(case("ObjectBegin never closed")
        .scene(world(&format!("{SPHERE}ObjectBegin \"a\"\nShape \"sphere\"\n")))
        .warns(&["ObjectBegin \"a\" without ObjectEnd"]));
    add(case("ObjectBegin nested")
        .scene(world_ok("ObjectBegin \"a\"\nObjectBegin \"b\"\n"))
        .fails(&["inside another ObjectBegin"])
        .at("scene.pbrt:7"));
    add(case("ObjectEnd unmatched")
        .scene(world_ok("ObjectEnd\n"))
        .warns(&["ObjectEnd without ObjectBegin", "scene.pbrt:6"]));
    add(case("ObjectInstance unknown")
        .scene(world_ok("ObjectInstance \"ghost\"\n"))
        .warns(&["unknown object \"ghost\"", "scene.pbrt:6"]));
    add(case("ObjectInstance inside its object")
        .scene(world_ok(
            "ObjectBegin \"a\"\nShape \"sphere\"\nObjectEnd\nObjectBegin \"b\"\nObjectInstance \"a\"\nObjectEnd\n",
        ))
        .fails(&["nested instancing"])
        .at("scene.pbrt:10"));
    add(case("AttributeEnd closing an ObjectBegin")
        .scene(world_ok("ObjectBegin \"a\"\nAttributeEnd\n"))
        .fails(&["AttributeEnd inside an ObjectBegin"])
        .at("scene.pbrt:7"));
    add(case("TransformBegin never closed")
        .scene(world_ok("TransformBegin\n"))
        .warns(&["TransformBegin without TransformEnd"]));
    add(case("10 000 warnings are capped")
        .scene(world_ok(&"AttributeEnd\n".repeat(10_000)))
        .warns(&["... and 9900 more warnings not shown"]));
    add(case("TransformEnd unmatched")
        .scene(world_ok("TransformEnd\n"))
        .warns(&["unmatched TransformEnd", "scene.pbrt:6"]));
    add(case("NamedMaterial unknown")
        .scene(world_ok("NamedMaterial \"ghost\"\n"))
        .warns(&["unknown material \"ghost\"", "scene.pbrt:6"]));
    add(case("CoordSysTransform unknown")
        .scene(world_ok("CoordSysTransform \"ghost\"\n"))
        .warns(&["unknown coordinate system", "scene.pbrt:6"]));
}

fn nonsense(v: &mut Vec<Case>) {
    let c = "nonsense values";
    let mut add = |x: Case| v.push(x.cat(c));
    for fov in ["0", "180", "-45", "360"] {
        add(case(&format!("fov {fov}"))
            .scene(format!("Camera \"perspective\" \"float fov\" [{fov}]\nWorldBegin\n{LIGHT}{SPHERE}"))
            .fails(&["fov", "between 0 and 180"])
            .at("scene.pbrt:1"));
    }
    add(case("screenwindow empty")
        .scene(format!("Camera \"perspective\" \"float screenwindow\" [0 0 0 0]\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["screenwindow", "empty"])
        .at("scene.pbrt:1"));
    add(case("screenwindow inverted")
        .scene(format!("Camera \"perspective\" \"float screenwindow\" [1 -1 -1 1]\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["screenwindow"])
        .at("scene.pbrt:1"));
    add(case("screenwindow of 3 numbers")
        .scene(format!("Camera \"perspective\" \"float screenwindow\" [-1 1 -1]\nWorldBegin\n{LIGHT}{SPHERE}"))
        .fails(&["screenwindow needs 4 numbers"])
        .at("scene.pbrt:1"));
    add(case("negative point intensity")
        .scene(world("LightSource \"point\" \"rgb I\" [-1 1 1]\n"))
        .fails(&["negative \"I\""])
        .at("scene.pbrt:6"));
    add(case("negative light scale")
        .scene(world("LightSource \"point\" \"float scale\" [-2]\n"))
        .fails(&["negative \"scale\""])
        .at("scene.pbrt:6"));
    add(case("negative area radiance")
        .scene(world("AreaLightSource \"diffuse\" \"rgb L\" [1 -1 1]\n"))
        .fails(&["negative \"L\""])
        .at("scene.pbrt:6"));
    add(case("negative infinite radiance")
        .scene(world("LightSource \"infinite\" \"rgb L\" [-1 -1 -1]\n"))
        .fails(&["negative"])
        .at("scene.pbrt:6"));
    add(case("distant light without direction")
        .scene(world("LightSource \"distant\" \"point from\" [1 1 1] \"point to\" [1 1 1]\n"))
        .fails(&["same point"])
        .at("scene.pbrt:6"));
    add(case("spot cone angle 0")
        .scene(world("LightSource \"spot\" \"float coneangle\" [0]\n"))
        .fails(&["coneangle"])
        .at("scene.pbrt:6"));
    add(case("spot cone angle 200")
        .scene(world("LightSource \"spot\" \"float coneangle\" [200]\n"))
        .fails(&["coneangle"])
        .at("scene.pbrt:6"));
    add(case("sphere radius -1")
        .scene(world("Shape \"sphere\" \"float radius\" [-1]\n"))
        .fails(&["radius -1 is negative"])
        .at("scene.pbrt:6"));
    add(case("sphere radius 0")
        .scene(world_ok("Shape \"sphere\" \"float radius\" [0]\n"))
        .warns(&["radius 0", "scene.pbrt:6"]));
    add(case("disk inner beyond outer")
        .scene(world("Shape \"disk\" \"float radius\" [1] \"float innerradius\" [2]\n"))
        .fails(&["innerradius 2"])
        .at("scene.pbrt:6"));
    add(case("disk negative inner")
        .scene(world("Shape \"disk\" \"float innerradius\" [-0.5]\n"))
        .fails(&["innerradius"])
        .at("scene.pbrt:6"));
    add(case("cylinder negative radius")
        .scene(world("Shape \"cylinder\" \"float radius\" [-3]\n"))
        .fails(&["negative"])
        .at("scene.pbrt:6"));
    add(case("cylinder of no height")
        .scene(world_ok("Shape \"cylinder\" \"float zmin\" [1] \"float zmax\" [1]\n"))
        .warns(&["zmin = zmax", "scene.pbrt:6"]));
    add(case("phimax 1e30 is a full sweep").scene(world_ok("Shape \"disk\" \"float phimax\" [1e30]\n")).ok());
    add(case("phimax 0").scene(world_ok("Shape \"disk\" \"float phimax\" [0]\n")).warns(&["phimax", "scene.pbrt:6"]));
    add(case("Scale 0 0 0 on a shape")
        .scene(world_ok("AttributeBegin\nScale 0 0 0\nShape \"sphere\"\nAttributeEnd\n"))
        .warns(&["singular", "scene.pbrt:8"]));
    add(case("Scale 0 0 0 on the only shape")
        .scene(world("Scale 0 0 0\nShape \"sphere\"\n"))
        .fails(&["no geometry"])
        .not("no geometry: the scene has no geometry"));
    add(case("ObjectBegin holding every shape")
        .scene(world("ObjectBegin \"a\"\nShape \"sphere\"\nObjectEnd\n"))
        .fails(&["no geometry"]));
    add(case("zero-area area light")
        .scene(world_ok(
            "AttributeBegin\nAreaLightSource \"diffuse\"\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 2 0 0] \"integer indices\" [0 1 2]\nAttributeEnd\n",
        ))
        .warns(&["zero area", "emits nothing", "scene.pbrt:8"]));
    add(case("no lights").scene(format!("{OPTS}WorldBegin\n{SPHERE}")).fails(&["no lights"]));
    add(case("only area light of zero area")
        .scene(format!(
            "{OPTS}WorldBegin\nAreaLightSource \"diffuse\"\nShape \"trianglemesh\" \"point P\" [0 0 0 1 1 1 2 2 2] \"integer indices\" [0 1 2]\n"
        ))
        .fails(&["degenerate"]));
    add(case("only degenerate triangles")
        .scene(world("Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 2 0 0  0 0 0 0 0 0 0 0 0] \"integer indices\" [0 1 2 3 4 5]\n"))
        .fails(&["all 2 triangles are degenerate"]));
    add(case("empty file").scene("").fails(&["no lights"]));
    add(case("only comments").scene("# nothing here\n# at all\n").fails(&["no lights"]));
    add(case("lights but no geometry").scene(world("")).fails(&["no geometry"]));
}

fn ply_cases(v: &mut Vec<Case>) {
    let c = "ply";
    let mut add = |x: Case| v.push(x.cat(c));
    let bare = &["render", "{dir}/m.ply", "-o", "{dir}/out.exr", "--resolution", "16x16", "--spp", "1", "--quiet"];
    let ply_case = |name: &str, data: Vec<u8>| case(name).file("m.ply", data).args(bare);
    let mut huge = ascii_ply(&TRI3, &[&[0, 1, 2]]);
    huge = huge.replace("element vertex 3", "element vertex 4294967295");
    add(ply_case("ascii vertex count 4294967295 with 3 vertices", huge.into_bytes())
        .fails(&["element vertex declares 4294967295"]));
    add(ply_case("binary vertex count 4294967295", binary_ply(4294967295, 1, &tri_body()))
        .fails(&["element vertex declares"]));
    add(ply_case("binary face count 2^40", binary_ply(3, 1 << 40, &tri_body())).fails(&["element face declares"]));
    add(ply_case(
        "element count beyond u64",
        ascii_ply(&TRI3, &[&[0, 1, 2]])
            .replace("element vertex 3", "element vertex 99999999999999999999999")
            .into_bytes(),
    )
    .fails(&["bad element count"]));
    add(ply_case(
        "negative element count",
        ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("element face 1", "element face -1").into_bytes(),
    )
    .fails(&["bad element count"]));
    add(ply_case("no ply magic", b"plx\nformat ascii 1.0\nend_header\n".to_vec()).fails(&["not a PLY file"]));
    add(ply_case("no end_header", b"ply\nformat ascii 1.0\nelement vertex 3\n".to_vec()).fails(&["no end_header"]));
    add(ply_case(
        "unknown format",
        ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("ascii", "binary_middle_endian").into_bytes(),
    )
    .fails(&["unknown PLY format"]));
    add(ply_case("no format line", ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("format ascii 1.0\n", "").into_bytes())
        .fails(&["no format line"]));
    add(ply_case(
        "unknown property type",
        ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("float x", "float128 x").into_bytes(),
    )
    .fails(&["unknown property type"]));
    add(ply_case("property before element", b"ply\nformat ascii 1.0\nproperty float x\nend_header\n".to_vec())
        .fails(&["property before any element"]));
    add(ply_case(
        "unexpected header line",
        ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("end_header", "bogus line\nend_header").into_bytes(),
    )
    .fails(&["unexpected header line"]));
    add(ply_case("truncated binary vertices", binary_ply(3, 1, &tri_body()[..20]))
        .fails(&["only 20 bytes follow the header"]));
    add(ply_case("truncated binary face", binary_ply(3, 1, &tri_body()[..40])).fails(&["truncated"]));
    let mut trunc = ascii_ply(&TRI3, &[&[0, 1, 2]]);
    trunc.truncate(trunc.len() - 4);
    add(ply_case("truncated ascii", trunc.into_bytes()).fails(&["truncated"]));
    add(ply_case("bad ascii number", ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("1 0 0\n", "1 zero 0\n").into_bytes())
        .fails(&["bad number 'zero'"]));
    add(ply_case("vertex index out of range", ascii_ply(&TRI3, &[&[0, 1, 7]]).into_bytes()).fails(&["out of range"]));
    add(ply_case("negative vertex index", ascii_ply(&TRI3, &[&[0, -1, 2]]).into_bytes()).fails(&["out of range"]));
    add(ply_case("binary face record missing", binary_ply(3, 1, &tri_body()[..36]))
        .fails(&["element face declares 1 records"]));
    let mut big_list = ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("list uchar int", "list uint int");
    big_list = big_list.replace("\n3 0 1 2\n", "\n4000000000 0 1 2\n");
    add(ply_case("list length beyond 1e7", big_list.into_bytes()).fails(&["bad list length"]));
    add(ply_case(
        "vertex without z",
        ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("property float z\n", "").replace(" 0\n", "\n").into_bytes(),
    )
    .fails(&["without x, y, z"]));
    add(ply_case("nan vertex", ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("1 0 0\n", "nan 0 0\n").into_bytes())
        .fails(&["vertex 1: non-finite"]));
    add(ply_case("no faces", ascii_ply(&TRI3, &[]).into_bytes()).fails(&["no triangles"]));
    add(ply_case(
        "only degenerate triangles",
        ascii_ply(&[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], &[&[0, 1, 2]]).into_bytes(),
    )
    .fails(&["degenerate"]));
    add(ply_case("faces with 0-2 indices", ascii_ply(&QUAD4, &[&[0, 1, 2], &[0, 1], &[3], &[]]).into_bytes())
        .warns(&["3 faces with fewer than 3 vertex indices dropped", "m.ply"]));
    add(ply_case(
        "float list-count type",
        ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("list uchar int", "list float int").into_bytes(),
    )
    .warns(&["count type is a float", "m.ply"]));
    add(ply_case(
        "fractional list count",
        ascii_ply(&TRI3, &[&[0, 1, 2]])
            .replace("list uchar int", "list float int")
            .replace("\n3 0 1 2", "\n2.5 0 1 2")
            .into_bytes(),
    )
    .fails(&["bad list length"]));
    add(ply_case(
        "element with no properties and a huge count",
        ascii_ply(&TRI3, &[&[0, 1, 2]]).replace("end_header", "element junk 4000000000\nend_header").into_bytes(),
    )
    .ok());
    add(ply_case("non-UTF-8 header", {
        let mut b = b"ply\nformat ascii 1.0\ncomment \xff\xfe\n".to_vec();
        b.extend_from_slice(ascii_ply(&TRI3, &[&[0, 1, 2]]).split_once("format ascii 1.0\n").unwrap().1.as_bytes());
        b
    })
    .fails(&["non-UTF-8"]));
    // One face claiming a million indices: refused at once, whether the bytes are there or not.
    add(ply_case("binary face claiming 1000000 indices without the bytes", big_face_ply(&TRI3, 1_000_000, 3))
        .fails(&["m.ply: face 0: truncated file: a list of 1000000 values needs at least 4000000 bytes"]));
    add(ply_case("binary face claiming 1000000 indices with the bytes", big_face_ply(&TRI3, 1_000_000, 1_000_000))
        .fails(&["m.ply: face 0: a polygon of 1000000 vertex indices, more than the 3 vertices in the file"]));
    add(ply_case(
        "ascii face claiming 1000000 indices without the bytes",
        ascii_ply(&TRI3, &[&[0, 1, 2]])
            .replace("list uchar int", "list int int")
            .replace("\n3 0 1 2", "\n1000000 0 1 2")
            .into_bytes(),
    )
    .fails(&["m.ply: face 0: truncated file: a list of 1000000 values"]));
    add(ply_case("ascii face claiming 1000000 indices with the bytes", {
        let cycle: Vec<i64> = (0..1_000_000).map(|i| i % 3).collect();
        ascii_ply(&TRI3, &[&cycle]).replace("list uchar int", "list int int").into_bytes()
    })
    .fails(&["m.ply: face 0: a polygon of 1000000 vertex indices"]));
    add(ply_case(
        "tristrips may repeat vertices",
        ascii_ply(&QUAD4, &[])
            .replace("element face 0", "element tristrips 1")
            .into_bytes()
            .into_iter()
            .chain(b"9 0 1 3 2 -1 0 1 3 2\n".iter().copied())
            .collect(),
    )
    .ok());
    add(ply_case("polygon of 1000000 vertices", zigzag_polygon_ply(1_000_000))
        .args(&["info", "{dir}/m.ply"])
        .ok()
        .has(&["1 meshes given computed normals"]));
    add(ply_case("valid binary triangle", binary_ply(3, 1, &tri_body())).ok());
    add(ply_case("gzipped ply", gz(ascii_ply(&QUAD4, &[&[0, 1, 2, 3]]).as_bytes())).ok());
    // Through a pbrt plymesh: the pbrt line, the PLY's name once, the cause.
    add(case("plymesh with a huge vertex count")
        .scene(world(PLYMESH))
        .file("m.ply", binary_ply(4294967295, 1, &tri_body()))
        .fails(&["plymesh \"m.ply\"", "declares"])
        .at("scene.pbrt:6"));
    add(case("plymesh missing").scene(world(PLYMESH)).fails(&["plymesh \"m.ply\""]).at("scene.pbrt:6"));
    add(case("plymesh short faces warned")
        .scene(world(PLYMESH))
        .file("m.ply", ascii_ply(&QUAD4, &[&[0, 1, 2], &[0, 1]]))
        .warns(&["1 faces with fewer than 3", "m.ply", "scene.pbrt:6"]));
}

fn obj_cases(v: &mut Vec<Case>) {
    let c = "obj";
    let mut add = |x: Case| v.push(x.cat(c));
    let bare = &["render", "{dir}/m.obj", "-o", "{dir}/out.exr", "--resolution", "16x16", "--spp", "1", "--quiet"];
    let obj_case = |name: &str, data: &str| case(name).file("m.obj", data).args(bare);
    add(obj_case("mtllib missing", &format!("mtllib nowhere.mtl\n{OBJ_TRI}"))
        .warns(&["mtllib \"nowhere.mtl\" not found", "m.obj"]));
    add(obj_case("mtllib present is quiet", &format!("mtllib here.mtl\n{OBJ_TRI}"))
        .file("here.mtl", "newmtl a\nKd 1 0 0\n")
        .ok());
    add(obj_case("index out of range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").fails(&["m.obj:4: "]));
    add(obj_case("index zero", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").fails(&["m.obj:4: "]));
    add(obj_case("relative indices", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n").ok());
    add(obj_case("relative index before the start", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -9\n").fails(&["m.obj:4: "]));
    add(obj_case("empty file", "").fails(&["no triangles"]));
    add(obj_case("only vertices", "v 0 0 0\nv 1 0 0\n").fails(&["no triangles"]));
    add(obj_case("garbage text", "hello world\nthis is not obj\n").fails(&["m.obj"]));
    add(obj_case("nan vertex", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").fails(&["m.obj:1: non-finite", "v nan 0 0"]));
    add(obj_case("face past the vertices", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 -4\n")
        .fails(&["m.obj:5: OBJ: face vertex index out of bounds", "f 1 2 -4"]));
    add(obj_case("overflowing vertex", "v 0 0 0\nv 1 0 0\nv 0 1e39 0\nf 1 2 3\n").fails(&["m.obj:3: non-finite"]));
    add(obj_case("bad number", "v zero 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").fails(&["m.obj"]));
    add(obj_case("only degenerate triangles", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").fails(&["degenerate"]));
    add(obj_case("two-index face", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n").fails(&["m.obj"]));
    add(obj_case("two-index face beside a triangle", &format!("{OBJ_TRI}f 1 2\n"))
        .warns(&["1 faces with fewer than 3 vertices dropped", "m.obj"]));
    add(obj_case("quad", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").ok());
    add(case("binary garbage obj")
        .file("m.obj", (0..=255u8).cycle().take(4096).collect::<Vec<u8>>())
        .args(bare)
        .fails(&["m.obj"]));
    add(case("gzipped obj")
        .file("m.obj.gz", gz(OBJ_TRI.as_bytes()))
        .args(&["render", "{dir}/m.obj.gz", "-o", "{dir}/out.exr", "--resolution", "16x16", "--spp", "1", "--quiet"])
        .ok());
}

fn gzip_cases(v: &mut Vec<Case>) {
    let c = "gzip";
    let mut add = |x: Case| v.push(x.cat(c));
    let gz_render =
        &["render", "{dir}/scene.pbrt.gz", "-o", "{dir}/out.exr", "--resolution", "16x16", "--spp", "1", "--quiet"];
    let gz_case = |name: &str, data: Vec<u8>| case(name).file("scene.pbrt.gz", data).args(gz_render);
    add(gz_case("gzip bomb 2 MB to 2 GB", gzip_bomb(2048)).fails(&["gzip bomb", "scene.pbrt.gz"]));
    add(gz_case("gzip bomb 100 KB to 100 MB", gzip_bomb(100)).fails(&["gzip bomb"]));
    add(case("gzip bomb as a ply")
        .file("m.ply.gz", gzip_bomb(100))
        .args(&["render", "{dir}/m.ply.gz", "-o", "{dir}/out.exr", "--quiet"])
        .fails(&["gzip bomb", "m.ply.gz"]));
    add(case("gzip bomb as an Include")
        .scene(world_ok("Include \"bomb.pbrt.gz\"\n"))
        .file("bomb.pbrt.gz", gzip_bomb(100))
        .fails(&["Include \"bomb.pbrt.gz\"", "gzip bomb"])
        .at("scene.pbrt:6"));
    let good = gz(world_ok("").as_bytes());
    add(gz_case("valid gzipped scene", good.clone()).ok());
    add(gz_case("truncated gzip", good[..good.len() / 2].to_vec()).fails(&["not valid gzip data"]));
    let mut bad_crc = good.clone();
    let n = bad_crc.len();
    bad_crc[n - 6] ^= 0xff;
    add(gz_case("gzip with a bad CRC", bad_crc).fails(&["gzip"]));
    add(gz_case("gzip magic only", vec![0x1f, 0x8b]).fails(&["gzip"]));
    add(gz_case("plain text named .gz", world_ok("").into_bytes()).ok());
    add(gz_case("gzipped UTF-16", gz(&utf16le(&world_ok(""), true))).fails(&["not UTF-8 text"]));
    add(gz_case("gzip of garbage", gz(&[0xC3, 0x28, 0xA0, 0xA1])).fails(&["not UTF-8 text"]));
}

fn files(v: &mut Vec<Case>) {
    let c = "non-regular files";
    let mut add = |x: Case| v.push(x.cat(c));
    add(case("Include /dev/zero")
        .scene(world_ok("Include \"/dev/zero\"\n"))
        .fails(&["not a regular file"])
        .at("scene.pbrt:6"));
    add(case("Import /dev/zero")
        .scene(world_ok("Import \"/dev/zero\"\n"))
        .fails(&["not a regular file"])
        .at("scene.pbrt:6"));
    add(case("Include a FIFO")
        .scene(world_ok("Include \"fifo.pbrt\"\n"))
        .setup(|d| {
            let ok = Command::new("mkfifo").arg(d.join("fifo.pbrt")).status().map(|s| s.success());
            assert!(matches!(ok, Ok(true)), "mkfifo failed");
        })
        .fails(&["not a regular file"])
        .at("scene.pbrt:6"));
    add(case("Include a symlink to /dev/zero")
        .scene(world_ok("Include \"z.pbrt\"\n"))
        .setup(|d| std::os::unix::fs::symlink("/dev/zero", d.join("z.pbrt")).unwrap())
        .fails(&["not a regular file"])
        .at("scene.pbrt:6"));
    add(case("Include a folder")
        .scene(world_ok("Include \".\"\n"))
        .fails(&["not a regular file", "folder"])
        .at("scene.pbrt:6"));
    add(case("Include missing")
        .scene(world_ok("Include \"missing.pbrt\"\n"))
        .fails(&["Include \"missing.pbrt\""])
        .at("scene.pbrt:6"));
    add(case("Include itself")
        .scene(world_ok("Include \"a.pbrt\"\n"))
        .file("a.pbrt", "Include \"a.pbrt\"\n")
        .fails(&["nested too deeply"])
        .at("a.pbrt:1"));
    add(case("Include of the main file")
        .scene(world_ok("Include \"scene.pbrt\"\n"))
        .fails(&["Camera after WorldBegin"])
        .at("scene.pbrt:2"));
    add(case("plymesh /dev/null")
        .scene(world("Shape \"plymesh\" \"string filename\" \"/dev/null\"\n"))
        .fails(&["not a regular file"])
        .at("scene.pbrt:6"));
    add(case("scene is /dev/zero")
        .args(&["render", "/dev/zero", "-o", "{dir}/out.exr", "--quiet"])
        .fails(&["not a regular file"]));
    add(case("scene is a folder")
        .file("sub/x.txt", "x")
        .args(&["render", "{dir}/sub", "-o", "{dir}/out.exr", "--quiet"])
        .fails(&["not a regular file"]));
    add(case("info on /dev/zero").args(&["info", "/dev/zero"]).fails(&["not a regular file"]));
    add(case("scene is /dev/null").args(&["info", "/dev/null"]).fails(&["not a regular file"]));
    add(case("error inside an Include names the included file")
        .scene(world_ok("Include \"part.pbrt\"\n"))
        .file("part.pbrt", "\n\nShape \"sphere\" \"float radius\" [-2]\n")
        .fails(&["radius -2"])
        .at("part.pbrt:3"));
    add(case("Include with a BOM")
        .scene(world_ok("Include \"part.pbrt\"\n"))
        .file("part.pbrt", "\u{feff}Shape \"sphere\"\n")
        .ok());
}

fn encoding(v: &mut Vec<Case>) {
    let c = "encoding";
    let mut add = |x: Case| v.push(x.cat(c));
    add(case("UTF-8 BOM is skipped")
        .scene(format!("\u{feff}{}", world_ok("")))
        .args(&["info", "{dir}/scene.pbrt"])
        .ok()
        .not("unknown"));
    add(case("UTF-16 LE with BOM")
        .scene(utf16le(&world_ok(""), true))
        .fails(&["not UTF-8 text", "UTF-16"])
        .at("scene.pbrt:1"));
    add(case("UTF-16 BE with BOM").scene(utf16be(&world_ok(""))).fails(&["not UTF-8 text"]).at("scene.pbrt:1"));
    add(case("UTF-16 without BOM").scene(utf16le(&world_ok(""), false)).fails(&["not UTF-8 text"]).at("scene.pbrt:1"));
    // Comments may hold any bytes; tokens (names, numbers, strings) must be UTF-8 without NUL.
    add(case("Latin-1 byte in a comment").scene([world_ok("").as_bytes(), b"# caf\xe9\n"].concat()).ok());
    add(case("Latin-1 byte in a comment after a directive")
        .scene([world("").as_bytes(), b"Shape \"sphere\" \"float radius\" [2] # caf\xe9\n"].concat())
        .ok());
    add(case("Latin-1 bytes in comments everywhere")
        .scene(
            [b"# r\xe9sum\xe9\n".as_slice(), world("").as_bytes(), b"Shape \"sphere\" # \xff\xfe \xe9\n# \x80\n"]
                .concat(),
        )
        .ok());
    add(case("NUL byte in a comment").scene([world_ok("").as_bytes(), b"# \0 binary\n"].concat()).ok());
    add(case("NUL byte")
        .scene([world_ok("").as_bytes(), b"\0\n"].concat())
        .fails(&["not UTF-8 text", "NUL"])
        .at("scene.pbrt:7"));
    add(case("truncated UTF-8 sequence in a comment")
        .scene([b"# \xe2\x82\n".as_slice(), world_ok("").as_bytes()].concat())
        .ok());
    add(case("truncated UTF-8 sequence in a string")
        .scene([world("").as_bytes(), b"Shape \"sph\xe2\x82\"\n"].concat())
        .fails(&["not UTF-8 text", "invalid UTF-8"])
        .at("scene.pbrt:6"));
    add(case("Latin-1 byte in a string")
        .scene([world_ok("").as_bytes(), b"Texture \"caf\xe9\" \"spectrum\" \"constant\"\n"].concat())
        .fails(&["not UTF-8 text"])
        .at("scene.pbrt:7"));
    add(case("Latin-1 byte in a parameter declaration")
        .scene([world("").as_bytes(), b"\n\nShape \"sphere\" \"float r\xe9dius\" [1]\n"].concat())
        .fails(&["not UTF-8 text"])
        .at("scene.pbrt:8"));
    add(case("Latin-1 byte in a directive name")
        .scene([world_ok("").as_bytes(), b"Caf\xe9 1\n"].concat())
        .fails(&["not UTF-8 text"])
        .at("scene.pbrt:7"));
    add(case("Latin-1 byte in a number")
        .scene([world("").as_bytes(), b"Translate 1 2\xe9 3\n"].concat())
        .fails(&["not UTF-8 text"])
        .at("scene.pbrt:6"));
    add(case("UTF-8 in strings is fine")
        .scene(world_ok("Texture \"café\" \"spectrum\" \"constant\" \"float value\" [0.5]\n"))
        .ok());
}

fn whitespace(v: &mut Vec<Case>) {
    let c = "whitespace";
    let mut add = |x: Case| v.push(x.cat(c));
    // pbrt's tokenizer skips what C's isspace accepts: space, \t, \n, \r, \v (0x0b), \f (0x0c).
    add(case("form feed after WorldBegin").scene(format!("{OPTS}WorldBegin\x0c{LIGHT}{SPHERE}")).ok());
    add(case("form feeds between all tokens").scene(world_ok("").replace(' ', "\x0c")).ok());
    add(case("vertical tabs between all tokens").scene(world_ok("").replace(' ', "\x0b")).ok());
    add(case("form feed before a bracket and a comment")
        .scene(world_ok("Translate\x0c[\x0c0\x0c0\x0c1\x0c]\x0c# moved\x0c\n"))
        .ok());
    add(case("CR LF line ends").scene(world_ok("").replace('\n', "\r\n")).ok());
    add(case("form feeds keep line numbers")
        .scene(world("\x0cShape\x0c\"sphere\"\x0c\"float radius\"\x0c[-1]\x0c\n"))
        .fails(&["radius -1 is negative"])
        .at("scene.pbrt:6"));
    add(case("form feed ends a directive name before WorldEnd")
        .scene(format!("{OPTS}WorldBegin\x0c\n{LIGHT}{SPHERE}WorldEnd\x0c\n"))
        .ok()
        .not("WorldEnd without WorldBegin"));
}

fn formats(v: &mut Vec<Case>) {
    let c = "formats";
    let mut add = |x: Case| v.push(x.cat(c));
    let render = |file: &str| {
        let scene = format!("{{dir}}/{file}");
        let args = ["render", scene.as_str(), "-o", "{dir}/out.exr", "--resolution", "16x16", "--spp", "1", "--quiet"];
        args.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let fmt_case = |name: &str, file: &str, bytes: Vec<u8>| {
        let mut c = case(name).file(file, bytes);
        c.args = render(file);
        c.not("lights")
    };
    const MITSUBA: &str = "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<scene version=\"3.0.0\">\n  <integrator type=\"path\"/>\n  <shape type=\"sphere\"/>\n  <emitter type=\"constant\"/>\n</scene>\n";
    const GLTF: &str = "{\n  \"asset\": {\"version\": \"2.0\"},\n  \"scenes\": [{\"nodes\": []}]\n}\n";
    let gltf_dark = "the scene has no lights (no KHR_lights_punctual light, no emissive material)";
    add(fmt_case("Mitsuba XML", "scene.xml", MITSUBA.into()).ok());
    add(fmt_case("Mitsuba XML without a declaration", "scene.xml", MITSUBA.split_once('\n').unwrap().1.into()).ok());
    add(fmt_case("Mitsuba XML named .pbrt", "scene.pbrt", MITSUBA.into()).ok());
    add(fmt_case("Mitsuba XML with no extension", "scene", MITSUBA.into()).ok());
    add(fmt_case("gzipped Mitsuba XML", "scene.xml.gz", gz(MITSUBA.as_bytes())).ok());
    add(fmt_case("empty .xml file", "scene.xml", Vec::new()).fails(&["scene.xml:1: XML syntax error"]));
    let mut dark =
        case("Mitsuba XML without lights").file("scene.xml", MITSUBA.replace("<emitter type=\"constant\"/>", ""));
    dark.args = render("scene.xml");
    // The cure in Mitsuba's words (an <emitter>) and irrgrad's flag, not pbrt's LightSource.
    add(dark
        .fails(&[
            "scene.xml: the scene has no lights (no <emitter>, no shape with an area <emitter>)",
            "add an <emitter> to the scene (<emitter type=\"constant\"/> is a uniform sky)",
            "--environment R,G,B",
        ])
        .not("LightSource"));
    add(case("info on Mitsuba XML").file("scene.xml", MITSUBA).args(&["info", "{dir}/scene.xml"]).ok());
    // glTF is read (tests/gltf.rs has its own hostile files): an empty scene has no lights.
    let gltf_case = |name: &str, file: &str, bytes: Vec<u8>| {
        let mut c = case(name).file(file, bytes);
        c.args = render(file);
        c
    };
    add(gltf_case("glTF JSON", "scene.gltf", GLTF.into()).fails(&[&format!("scene.gltf: {gltf_dark}")]));
    add(gltf_case("glTF JSON named .json", "scene.json", GLTF.into()).fails(&[gltf_dark]));
    add(gltf_case("binary glTF", "scene.glb", b"glTF\x02\0\0\0\x0c\0\0\0".to_vec())
        .fails(&["scene.glb: byte 12: no JSON chunk"]));
    add(gltf_case("binary glTF named .bin", "scene.bin", b"glTF\x02\0\0\0\x0c\0\0\0".to_vec())
        .fails(&["scene.bin: byte 12: no JSON chunk"]));
    add(fmt_case("text of an unknown format", "notes.txt", b"hello world\n".to_vec()).fails(&[
        "notes.txt: unrecognised scene format (extension .txt",
        "supported: pbrt v2/v3/v4, Mitsuba 3 XML, PLY, OBJ, glTF 2.0",
    ]));
    add(fmt_case("JSON that is not glTF", "data.json", b"{\"name\": 1}\n".to_vec())
        .fails(&["data.json: unrecognised scene format"]));
    add(fmt_case("binary of an unknown format", "blob", (0..=255u8).collect())
        .fails(&["blob: unrecognised scene format (no extension"]));
    add(fmt_case("empty file of an unknown format", "empty.dat", Vec::new()).fails(&["unrecognised scene format"]));
    add(fmt_case("pbrt text with another extension", "scene.txt", world_ok("").into_bytes()).ok());
    add(fmt_case(
        "pbrt text with no extension after a comment",
        "scene",
        format!("# a scene\n{}", world_ok("")).into(),
    )
    .ok());
    add(fmt_case("PLY with no extension", "mesh", ascii_ply(&QUAD4, &[&[0, 1, 2, 3]]).into_bytes()).ok());
    add(fmt_case("gzipped PLY with no extension", "mesh.gz", gz(ascii_ply(&QUAD4, &[&[0, 1, 2, 3]]).as_bytes())).ok());
}

/// Hand-made bad Mitsuba XML and glTF files through `render`: one line naming the file and
/// the line (a GLB: the byte), exit 1, no image.
fn mitsuba_and_gltf(v: &mut Vec<Case>) {
    let c = "mitsuba and gltf";
    let mut add = |x: Case| v.push(x.cat(c));
    let render = |x: Case, file: &str| {
        let scene = format!("{{dir}}/{file}");
        x.args(&["render", scene.as_str(), "-o", "{dir}/out.exr", "--resolution", "8x8", "--spp", "1", "--quiet"])
    };
    // Lines 1-3: the scene, a sensor, a light; the case's text is line 4.
    let xml = |name: &str, body: &str| {
        let text = format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"8\"/></film></sensor>\n<emitter type=\"constant\"/>\n{body}\n</scene>\n"
        );
        render(case(name).file("scene.xml", text), "scene.xml")
    };
    let cube = |inner: &str| format!("<shape type=\"cube\">{inner}</shape>");
    add(xml(
        "XML: a float that is not a number",
        "<shape type=\"sphere\"><float name=\"radius\" value=\"abc\"/></shape>",
    )
    .fails(&["could not read \"abc\" as a number"])
    .at("scene.xml:4"));
    add(xml(
        "XML: an rgb of two numbers",
        &cube("<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"1, 2\"/></bsdf>"),
    )
    .fails(&["<rgb>: 1 or 3 numbers expected, found 2"])
    .at("scene.xml:4"));
    add(xml(
        "XML: a matrix of three numbers",
        &cube("<transform name=\"to_world\"><matrix value=\"1 2 3\"/></transform>"),
    )
    .fails(&["16 or 9 numbers expected, found 3"])
    .at("scene.xml:4"));
    add(xml(
        "XML: a rotation without an axis",
        &cube("<transform name=\"to_world\"><rotate angle=\"90\"/></transform>"),
    )
    .fails(&["the rotation axis must not be zero"])
    .at("scene.xml:4"));
    add(xml(
        "XML: a lookat at its own origin",
        &cube("<transform name=\"to_world\"><lookat origin=\"0,0,0\" target=\"0,0,0\"/></transform>"),
    )
    .fails(&["degenerate lookat"])
    .at("scene.xml:4"));
    add(xml("XML: an attribute misspelt", &cube("<float name=\"x\" valu=\"1\"/>"))
        .fails(&["attribute \"value\" expected"])
        .at("scene.xml:4"));
    add(xml("XML: an element left open", "<shape type=\"cube\">").fails(&["XML syntax error"]).at("scene.xml:5"));
    let sensor = |film: &str, sampler: &str| {
        format!(
            "<scene version=\"3.0.0\">\n<emitter type=\"constant\"/>\n<shape type=\"cube\"/>\n<sensor type=\"perspective\"><film type=\"hdrfilm\">{film}</film>{sampler}</sensor>\n</scene>\n"
        )
    };
    add(render(
        case("XML: zero samples").file(
            "scene.xml",
            sensor("", "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"0\"/></sampler>"),
        ),
        "scene.xml",
    )
    .fails(&["sample_count 0 must be in 1..="])
    .at("scene.xml:4"));
    add(render(
        case("XML: a non-integer sample count").file(
            "scene.xml",
            sensor("", "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"1.5\"/></sampler>"),
        ),
        "scene.xml",
    )
    .fails(&["could not read \"1.5\" as an integer"])
    .at("scene.xml:4"));
    let rfilter =
        |f: &str| sensor(&format!("<integer name=\"width\" value=\"8\"/><rfilter type=\"lanczos\">{f}</rfilter>"), "");
    add(render(
        case("XML: a Lanczos filter of no lobes").file("scene.xml", rfilter("<integer name=\"lobes\" value=\"0\"/>")),
        "scene.xml",
    )
    .fails(&["lobes 0 must be in 1..=100"])
    .at("scene.xml:4"));
    add(render(
        case("XML: a Lanczos filter of fractional lobes")
            .file("scene.xml", rfilter("<integer name=\"lobes\" value=\"2.5\"/>")),
        "scene.xml",
    )
    .fails(&["could not read \"2.5\" as an integer"])
    .at("scene.xml:4"));
    add(render(
        case("XML: a negative film width").file("scene.xml", sensor("<integer name=\"width\" value=\"-5\"/>", "")),
        "scene.xml",
    )
    .fails(&["width -5 must be in"])
    .at("scene.xml:4"));
    let ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nend_header\n";
    add(xml("XML: a corrupt PLY", "<shape type=\"ply\"><string name=\"filename\" value=\"mesh.ply\"/></shape>")
        .file("mesh.ply", ply)
        .fails(&["<shape type=\"ply\">: \"mesh.ply\": element vertex declares 3 records"])
        .at("scene.xml:4"));
    add(xml(
        "XML: a PLY read as serialized",
        "<shape type=\"serialized\"><string name=\"filename\" value=\"mesh.ply\"/></shape>",
    )
    .file("mesh.ply", ply)
    .fails(&["not a Mitsuba serialized mesh"])
    .at("scene.xml:4"));
    let bitmap = |file: &str| {
        cube(&format!(
            "<bsdf type=\"diffuse\"><texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"{file}\"/></texture></bsdf>"
        ))
    };
    add(xml("XML: a missing bitmap", &bitmap("nope.png")).fails(&["\"nope.png\": No such file"]).at("scene.xml:4"));
    add(xml("XML: a bitmap that is not an image", &bitmap("bad.png"))
        .file("bad.png", "not a PNG")
        .fails(&["\"bad.png\":", "PNG"])
        .at("scene.xml:4"));
    add(render(
        case("XML: an include of itself")
            .file("scene.xml", "<scene version=\"3.0.0\">\n<include filename=\"scene.xml\"/>\n</scene>\n"),
        "scene.xml",
    )
    .fails(&["includes nested more than 32 deep"])
    .at("scene.xml:2"));
    add(render(
        case("XML: a DTD").file(
            "scene.xml",
            "<?xml version=\"1.0\"?>\n<!DOCTYPE scene [<!ENTITY a \"b\">]>\n<scene version=\"3.0.0\"/>\n",
        ),
        "scene.xml",
    )
    .fails(&["XML syntax error", "DTD"])
    .at("scene.xml:1"));
    add(render(
        case("XML: bytes that are not UTF-8")
            .file("scene.xml", b"<scene version=\"3.0.0\">\n<shape/>\xff\n</scene>\n".to_vec()),
        "scene.xml",
    )
    .fails(&["not UTF-8 text"])
    .at("scene.xml:2"));

    // glTF: the value a JSON path names is found in the text (line 6, column 58: the POSITION
    // accessor's index; in the GLB its byte).
    let zeros = "A".repeat(48);
    let gltf = format!(
        "{{\n  \"asset\": {{\"version\": \"2.0\"}},\n  \"buffers\": [{{\"byteLength\": 36, \"uri\": \"data:application/octet-stream;base64,{zeros}\"}}],\n  \"bufferViews\": [{{\"buffer\": 0, \"byteLength\": 36}}],\n  \"accessors\": [{{\"bufferView\": 0, \"componentType\": 5126, \"count\": 30, \"type\": \"VEC3\", \"min\": [0, 0, 0], \"max\": [1, 1, 0]}}],\n  \"meshes\": [{{\"primitives\": [{{\"attributes\": {{\"POSITION\": 0}}}}]}}],\n  \"nodes\": [{{\"mesh\": 0}}],\n  \"scenes\": [{{\"nodes\": [0]}}]\n}}\n"
    );
    add(render(case("glTF: an accessor past its view").file("scene.gltf", gltf.clone()), "scene.gltf")
        .fails(&["scene.gltf:6:58: meshes[0].primitives[0].attributes.POSITION (accessors[0]): 30 elements"]));
    let mut json = gltf.clone().into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut glb = b"glTF\x02\0\0\0".to_vec();
    glb.extend((20 + json.len() as u32).to_le_bytes());
    glb.extend((json.len() as u32).to_le_bytes());
    glb.extend(b"JSON");
    let byte = 20 + gltf.find("\"POSITION\": 0").unwrap() + "\"POSITION\": ".len();
    glb.extend(json);
    add(render(case("GLB: an accessor past its view").file("scene.glb", glb), "scene.glb")
        .fails(&[&format!("scene.glb: byte {byte}: meshes[0].primitives[0].attributes.POSITION (accessors[0])")]));
    let nobin = gltf.replace(&format!("data:application/octet-stream;base64,{zeros}"), "nope.bin");
    add(render(case("glTF: a missing buffer file").file("scene.gltf", nobin), "scene.gltf")
        .fails(&["scene.gltf:3:15: buffers[0]: \"nope.bin\": No such file"]));
    let no_scene = gltf.replace("\"asset\": {", "\"scene\": 5, \"asset\": {");
    add(render(case("glTF: a scene that does not exist").file("scene.gltf", no_scene), "scene.gltf")
        .fails(&["scene.gltf:2:12: scene: refers to an object that does not exist"]));
}

fn messages(v: &mut Vec<Case>) {
    let c = "messages";
    let mut add = |x: Case| v.push(x.cat(c));
    add(case("missing value blamed at its declaration")
        .scene(world("Shape \"sphere\" \"float radius\"\n\nWorldEnd\n"))
        .fails(&["value expected", "WorldEnd"])
        .at("scene.pbrt:6")
        .not("scene.pbrt:8"));
    add(case("missing numbers blamed at the directive")
        .scene(world("Translate 1\n\nShape \"sphere\"\n"))
        .fails(&["3 numbers expected"])
        .at("scene.pbrt:6")
        .not("scene.pbrt:8"));
    let long = "x".repeat(1 << 20);
    add(case("1 MB directive name is cut").scene(world_ok(&format!("{long}\n"))).warns(&["xxx...", "scene.pbrt:6"]));
    add(case("1 MB string where a directive belongs")
        .scene(world(&format!("WorldEnd\n\"{long}\"\n")))
        .fails(&["directive expected", "..."])
        .at("scene.pbrt:7"));
    add(case("1 MB shape name is cut")
        .scene(world_ok(&format!("Shape \"{long}\"\n")))
        .warns(&["not supported", "..."]));
    add(case("1 MB number is cut")
        .scene(world(&format!("Translate 1{long} 0 0\n")))
        .fails(&["number", "..."])
        .at("scene.pbrt:6"));
    add(case("1 MB parameter type is cut")
        .scene(world(&format!("Shape \"sphere\" \"{long} radius\" 1\n")))
        .fails(&["unknown parameter type", "..."]));
    add(case("Include missing says the path once")
        .scene(world_ok("Include \"nowhere.pbrt\"\n"))
        .fails(&["Include \"nowhere.pbrt\": No such file"])
        .not("nowhere.pbrt: No such"));
    add(case("plymesh broken says the cause once")
        .scene(world(PLYMESH))
        .file("m.ply", "ply\nformat ascii 1.0\nend_header\n")
        .fails(&["plymesh \"m.ply\": no vertex element"])
        .not("m.ply: vertex"));
    add(case("missing scene says so once")
        .args(&["render", "{dir}/none.pbrt", "-o", "{dir}/out.exr"])
        .fails(&["no such file"]));
}

fn losses(v: &mut Vec<Case>) {
    let c = "quiet losses";
    let mut add = |x: Case| v.push(x.cat(c));
    add(case("MakeNamedMaterial twice")
        .scene(world_ok(
            "MakeNamedMaterial \"m\" \"string type\" \"matte\"\nMakeNamedMaterial \"m\" \"string type\" \"matte\"\n",
        ))
        .warns(&["MakeNamedMaterial \"m\" redefines", "scene.pbrt:7"]));
    add(case("ObjectBegin twice")
        .scene(world_ok("ObjectBegin \"o\"\nObjectEnd\nObjectBegin \"o\"\nObjectEnd\n"))
        .warns(&["ObjectBegin \"o\" redefines", "scene.pbrt:8"]));
    add(case("MakeNamedMaterial without type")
        .scene(world_ok("MakeNamedMaterial \"m\"\n"))
        .warns(&["without \"string type\"", "scene.pbrt:6"]));
    add(case("unsupported material")
        .scene(world_ok("Material \"hair\"\n"))
        .warns(&["\"hair\" not supported", "scene.pbrt:6"]));
    add(case("unsupported camera")
        .scene(format!("Camera \"orthographic\"\nWorldBegin\n{LIGHT}{SPHERE}"))
        .warns(&["orthographic", "scene.pbrt:1"]));
    add(case("missing image texture")
        .scene(world_ok("Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"a.png\"\n"))
        .fails(&["a.png", "scene.pbrt:6"]));
    add(case("unreadable image texture")
        .file("a.png", b"not a png at all".to_vec())
        .scene(world_ok("Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"a.png\"\n"))
        .fails(&["a.png", "scene.pbrt:6"]));
    add(case("texture with an unknown parameter")
        .scene(world_ok("Texture \"t\" \"spectrum\" \"checkerboard\" \"float uscal\" 4\n"))
        .warns(&["uscal", "scene.pbrt:6"]));
    add(case("loopsubdiv of a non-manifold mesh")
        .scene(world_ok(
            "Shape \"loopsubdiv\" \"point P\" [0 0 0 1 0 0 0 1 0 0 -1 0 0 0 1] \"integer indices\" [0 1 2 1 0 3 1 0 4]\n",
        ))
        .warns(&["loopsubdiv", "unsubdivided", "scene.pbrt:6"]));
    add(case("loopsubdiv of too many levels")
        .scene(world_ok(
            "Shape \"loopsubdiv\" \"integer levels\" 40 \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]\n",
        ))
        .fails(&["loopsubdiv", "levels", "scene.pbrt:6"]));
    add(case("loopsubdiv of negative levels")
        .scene(world_ok(
            "Shape \"loopsubdiv\" \"integer nlevels\" -2 \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]\n",
        ))
        .fails(&["loopsubdiv", "-2", "scene.pbrt:6"]));
    add(case("missing infinite light map")
        .scene(world_ok("LightSource \"infinite\" \"string mapname\" \"sky.exr\"\n"))
        .fails(&["sky.exr", "scene.pbrt:6"]));
}

fn cli(v: &mut Vec<Case>) {
    let c = "cli";
    let mut add = |x: Case| v.push(x.cat(c));
    let scene = world_ok("");
    let with = |name: &str, extra: &[&str]| {
        let mut args: Vec<&str> = vec!["render", "{dir}/scene.pbrt", "-o", "{dir}/out.exr", "--quiet"];
        args.extend_from_slice(extra);
        case(name).file("scene.pbrt", scene.clone()).args(&args)
    };
    add(with("--spp 0", &["--spp", "0", "--resolution", "8x8"]).fails(&["samples per pixel"]));
    add(with("--spp -1", &["--spp", "-1"]).fails(&["-1"]).lines(8));
    add(with("--spp beyond u32", &["--spp", "99999999999"]).fails(&["99999999999"]).lines(8));
    add(with("--spp word", &["--spp", "many"]).fails(&["many"]).lines(8));
    add(with("--resolution 0x5", &["--resolution", "0x5"]).fails(&["at least 1"]).lines(8));
    add(with("--resolution 5x0", &["--resolution", "5x0"]).fails(&["at least 1"]).lines(8));
    add(with("--resolution abc", &["--resolution", "abc"]).fails(&["WxH"]).lines(8));
    add(with("--resolution 16x", &["--resolution", "16x"]).fails(&["whole number"]).lines(8));
    add(with("--resolution -4x4", &["--resolution", "-4x4"]).fails(&["-4"]).lines(8));
    add(with("--threads 0", &["--threads", "0", "--resolution", "8x8"]).fails(&["--threads must be at least 1"]));
    add(with("--threads -2", &["--threads", "-2"]).fails(&["-2"]).lines(8));
    add(with("--max-bounces -1", &["--max-bounces", "-1"]).fails(&["-1"]).lines(8));
    add(with("--integrator bogus", &["--integrator", "bogus"]).fails(&["bogus"]).lines(8));
    add(with("unknown flag", &["--bogus"]).fails(&["--bogus"]).lines(8));
    add(with("output folder missing", &["--png", "{dir}/no/such/dir/x.png"]).fails(&["does not exist"]));
    add(case("missing scene file")
        .args(&["render", "{dir}/missing.pbrt", "-o", "{dir}/out.exr"])
        .fails(&["no such file"]));
    add(case("info on a missing file").args(&["info", "{dir}/missing.pbrt"]).fails(&["no such file"]));
    add(case("no arguments").args(&[]).fails(&["Usage"]).lines(18));
    add(case("render without a scene").args(&["render"]).fails(&["SCENE"]).lines(8));
    add(case("unknown subcommand").args(&["paint"]).fails(&["paint"]).lines(8));
    add(with("valid render", &["--resolution", "8x8", "--spp", "1"]).ok());
    add(case("render prints warnings unless quiet")
        .file("scene.pbrt", world_ok("Bogus\n"))
        .args(&["render", "{dir}/scene.pbrt", "-o", "{dir}/out.exr", "--resolution", "8x8", "--spp", "1"])
        .ok()
        .has(&["warning: ", "scene.pbrt:6: unknown or unsupported directive \"Bogus\""]));
    add(case("quiet render prints nothing")
        .file("scene.pbrt", world_ok("Bogus\n"))
        .args(&["render", "{dir}/scene.pbrt", "-o", "{dir}/out.exr", "--resolution", "8x8", "--spp", "1", "--quiet"])
        .ok()
        .check(
            |_, out, err| if out.is_empty() && err.is_empty() { Ok(()) } else { Err("output with --quiet".into()) },
        ));
}

// ---------------------------------------------------------------------------------------------
// The runner
// ---------------------------------------------------------------------------------------------

fn hash(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Every file under `dir` (relative path → content hash).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, u64> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let (p, ty) = (e.path(), e.file_type().unwrap());
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            if ty.is_dir() {
                stack.push(p);
            } else if ty.is_file() {
                out.insert(rel, hash(&std::fs::read(&p).unwrap_or_default()));
            } else {
                // Symlinks, FIFOs: never read (a FIFO would block); their target is the identity.
                out.insert(rel, hash(std::fs::read_link(&p).unwrap_or_default().as_os_str().as_encoded_bytes()));
            }
        }
    }
    out
}

/// Runs one case; `Err` says what went wrong.
fn run(c: &Case) -> Result<(), String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    for (name, bytes) in &c.files {
        let p = dir.path().join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, bytes).unwrap();
    }
    if let Some(setup) = c.setup {
        setup(dir.path());
    }
    let before = snapshot(dir.path());
    let d = dir.path().display().to_string();
    let args: Vec<String> = c.args.iter().map(|a| a.replace("{dir}", &d)).collect();
    let mut child = Command::new(env!("CARGO_BIN_EXE_irrgrad"))
        .args(&args)
        .env("CI", "1")
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    // Drain the pipes on threads so a chatty child cannot block on a full pipe.
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut so, &mut b).ok();
        b
    });
    let t_err = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut se, &mut b).ok();
        b
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break s;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("timed out after {TIMEOUT:?} (a hang)"));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stdout = String::from_utf8_lossy(&t_out.join().unwrap()).into_owned();
    let stderr = String::from_utf8_lossy(&t_err.join().unwrap()).into_owned();
    let shown = |s: &str| s.chars().take(400).collect::<String>();
    let ctx = || {
        format!("\n  args: {:?}\n  exit: {status}\n  stderr: {}\n  stdout: {}", c.args, shown(&stderr), shown(&stdout))
    };
    let all = format!("{stdout}{stderr}");
    if std::env::var_os("IRRGRAD_CORPUS_SHOW").is_some() {
        let first = |s: &str| {
            s.lines().filter(|l| l.contains("warning") || l.contains("error")).take(3).collect::<Vec<_>>().join(" | ")
        };
        eprintln!("SHOW [{}] {}: {}", c.category, c.name, first(&all).chars().take(300).collect::<String>());
    }
    for bad in ["panicked", "RUST_BACKTRACE", "stack backtrace"] {
        if all.contains(bad) {
            return Err(format!("panic text {bad:?} in the output{}", ctx()));
        }
    }
    match c.outcome {
        Outcome::Fails => {
            if status.success() {
                return Err(format!("exit 0, an error expected{}", ctx()));
            }
            let lines = stderr.lines().count();
            if lines == 0 || lines > c.max_lines {
                return Err(format!("stderr has {lines} lines, 1..={} expected{}", c.max_lines, ctx()));
            }
            if c.max_lines == 1 {
                // One cause, said once: no "X: X" repetition of a message part.
                let parts: Vec<&str> = stderr.trim().split(": ").collect();
                if parts.windows(2).any(|w| w[0] == w[1]) {
                    return Err(format!("the message repeats itself{}", ctx()));
                }
            }
        }
        Outcome::Succeeds => {
            if !status.success() {
                return Err(format!("exit {status}, success expected{}", ctx()));
            }
        }
    }
    let haystack = if c.outcome == Outcome::Fails { &stderr } else { &all };
    for n in &c.needles {
        if !haystack.contains(n.as_str()) {
            return Err(format!("{n:?} not in the output{}", ctx()));
        }
    }
    if let Some(loc) = &c.location {
        if !haystack.contains(loc.as_str()) {
            return Err(format!("location {loc:?} not named{}", ctx()));
        }
    }
    for a in &c.absent {
        if all.contains(a.as_str()) {
            return Err(format!("{a:?} should not be in the output{}", ctx()));
        }
    }
    if let Some(l) = all.lines().find(|l| l.chars().count() > c.max_line_len) {
        return Err(format!("an output line of {} characters (a token echoed whole?){}", l.chars().count(), ctx()));
    }
    if let Some(check) = c.check {
        check(dir.path(), &stdout, &stderr).map_err(|e| format!("{e}{}", ctx()))?;
    }
    let after = snapshot(dir.path());
    for (p, h) in &before {
        match after.get(p) {
            Some(h2) if h2 == h => {}
            Some(_) => return Err(format!("input {} changed{}", p.display(), ctx())),
            None => return Err(format!("input {} removed{}", p.display(), ctx())),
        }
    }
    let allowed: Vec<PathBuf> =
        if status.success() { c.creates.iter().map(PathBuf::from).collect() } else { Vec::new() };
    for p in after.keys() {
        if !before.contains_key(p) && !allowed.contains(p) {
            return Err(format!("left behind: {}{}", p.display(), ctx()));
        }
    }
    Ok(())
}

#[test]
fn hostile_inputs_fail_cleanly() {
    let cases = corpus();
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(c) = cases.get(i) else { break };
                if let Err(e) = run(c) {
                    failures.lock().unwrap().push(format!("[{}] {}: {e}", c.category, c.name));
                }
            });
        }
    });
    let mut by_cat: BTreeMap<&str, usize> = BTreeMap::new();
    for c in &cases {
        *by_cat.entry(c.category).or_default() += 1;
    }
    eprintln!("{} cases in {:.1} s: {by_cat:?}", cases.len(), t0.elapsed().as_secs_f64());
    let failures = failures.into_inner().unwrap();
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// A scene with form feeds (and vertical tabs) between its tokens renders bit for bit like the
/// same scene with spaces.
#[test]
fn form_feeds_render_like_spaces() {
    let spaced = world_ok("AttributeBegin\nTranslate 0.5 0 0\nShape \"sphere\" \"float radius\" [0.5]\nAttributeEnd\n");
    let fed = spaced.replace(' ', "\x0c").replace("\x0c\x0c", "\x0b\x0c").replace('\n', "\x0c\n");
    assert_ne!(spaced, fed);
    let mut images = Vec::new();
    for (name, text) in [("spaces", &spaced), ("form feeds", &fed)] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("scene.pbrt"), text).unwrap();
        let d = dir.path().display().to_string();
        let args: Vec<String> = RENDER.iter().map(|a| a.replace("{dir}", &d)).collect();
        let out = Command::new(env!("CARGO_BIN_EXE_irrgrad")).args(&args).env("CI", "1").output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success() && stderr.is_empty(), "{name}: {}: {stderr}", out.status);
        images.push(std::fs::read(dir.path().join("out.exr")).unwrap());
    }
    assert!(images[0] == images[1], "the form-feed scene renders differently");
}

/// The PLY faces that claim a million indices fail in well under a second: the work is bounded
/// by the bytes present and by the vertex count, not by the claim.
#[test]
fn huge_ply_faces_fail_fast() {
    let cases: Vec<Case> = corpus().into_iter().filter(|c| c.name.contains("claiming 1000000")).collect();
    assert_eq!(cases.len(), 4);
    for c in &cases {
        let t0 = Instant::now();
        run(c).unwrap_or_else(|e| panic!("{}: {e}", c.name));
        let took = t0.elapsed();
        eprintln!("{}: {took:?} (writing, running, checking)", c.name);
        // Typically 10-50 ms; the margin is for a loaded machine, far below the old minutes.
        assert!(took < Duration::from_secs(2), "{}: {took:?}", c.name);
    }
}

#[test]
fn corpus_is_large_and_names_unique() {
    let cases = corpus();
    assert!(cases.len() >= 130, "{} cases", cases.len());
    let mut names: Vec<(&str, &str)> = cases.iter().map(|c| (c.category, c.name.as_str())).collect();
    names.sort();
    let before = names.len();
    names.dedup();
    assert_eq!(before, names.len(), "duplicate case names");
}

/// Writes every case's input files (under 64 KiB) as fuzz seeds, by target:
/// `IRRGRAD_EXPORT_SEEDS=$PWD/fuzz/seeds cargo test --release --test hostile_input -- --ignored` (an
/// absolute path: the test runs in the crate's folder).
#[test]
#[ignore]
fn export_seeds() {
    let Ok(root) = std::env::var("IRRGRAD_EXPORT_SEEDS") else { return };
    // Cache files: empty, one record, two records, and cut or corrupted copies.
    use irrgrad::cache::file::encode;
    use irrgrad::cache::record::Record;
    let rec = |id: u32| Record {
        id,
        position: glam::Vec3::new(id as f32, 0.0, 0.0),
        normal: glam::Vec3::Y,
        irradiance: glam::Vec3::splat(0.5),
        rotational_gradient: [glam::Vec3::ZERO; 3],
        translational_gradient: [glam::Vec3::ZERO; 3],
        radius: 1.0,
        raw_radius: 1.0,
        min_radius: 0.5,
        max_radius: 2.0,
        axis: glam::Vec3::ZERO,
        minor_radius: 0.0,
    };
    let cache = Path::new(&root).join("cache_file");
    std::fs::create_dir_all(&cache).unwrap();
    use irrgrad::cache::file::Binding;
    let bind = |scene, error: &str| Binding {
        scene,
        settings: vec![("error".into(), error.into()), ("width".into(), "64".into())],
        code_path: "Embree 3.13.5 avx2".into(),
    };
    let files =
        [encode(&[], &bind(1, "0.1")), encode(&[rec(0)], &bind(1, "0.1")), encode(&[rec(0), rec(1)], &bind(3, "0.2"))];
    for (k, f) in files.iter().enumerate() {
        std::fs::write(cache.join(format!("valid_{k}")), f).unwrap();
        std::fs::write(cache.join(format!("cut_{k}")), &f[..f.len() / 2]).unwrap();
        let mut bad = f.clone();
        bad[f.len() / 2] ^= 0x55;
        std::fs::write(cache.join(format!("flipped_{k}")), bad).unwrap();
    }
    for c in corpus() {
        for (k, (name, bytes)) in c.files.iter().enumerate() {
            if bytes.len() > 65536 {
                continue;
            }
            let target = if name.ends_with(".gz") {
                "gzip"
            } else if name.ends_with(".ply") {
                "ply"
            } else if name.ends_with(".obj") {
                "obj"
            } else if name.ends_with(".pbrt") {
                "pbrt_parse"
            } else {
                continue;
            };
            let dir = Path::new(&root).join(target);
            std::fs::create_dir_all(&dir).unwrap();
            let file: String = c.name.chars().map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '_' }).collect();
            std::fs::write(dir.join(format!("{file}_{k}")), bytes).unwrap();
        }
    }
}

/// `SceneDescription::inputs` names every file read: the scene, each Include, each mesh.
#[test]
fn inputs_list_every_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("parts")).unwrap();
    std::fs::write(d.join("parts/m.ply"), ascii_ply(&QUAD4, &[&[0, 1, 2, 3]])).unwrap();
    std::fs::write(d.join("parts/geo.pbrt"), "Shape \"plymesh\" \"string filename\" \"m.ply\"\n").unwrap();
    std::fs::write(d.join("scene.pbrt"), world("Include \"parts/geo.pbrt\"\n")).unwrap();
    let desc = irrgrad::scene::load(&d.join("scene.pbrt")).unwrap();
    assert_eq!(desc.inputs, vec![d.join("scene.pbrt"), d.join("parts/geo.pbrt"), d.join("parts/m.ply")]);
    std::fs::write(d.join("m.obj"), OBJ_TRI).unwrap();
    assert_eq!(irrgrad::scene::load(&d.join("m.obj")).unwrap().inputs, vec![d.join("m.obj")]);
    assert_eq!(irrgrad::scene::load(&d.join("parts/m.ply")).unwrap().inputs, vec![d.join("parts/m.ply")]);
}
