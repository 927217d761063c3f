//! PLY meshes: ascii, binary little and big endian, optionally gzipped.
//!
//! Reads vertex x/y/z (+ nx/ny/nz, + u/v, s/t or texture_u/texture_v), `face` lists (fan-triangulated) and `tristrips` (-1 restarts a
//! strip). Other elements and properties are skipped. The file is read whole; binary vertex
//! records are decoded with a fixed stride.
//!
//! Counts in the header are checked against the bytes present before anything is allocated,
//! so `element vertex 4294967295` in a small file is an error, not a 51 GB allocation; so is
//! each list's count against the bytes left, and a face may not list more indices than the file
//! has vertices, so that no single record costs more work than its bytes.
use super::{SceneError, TriangleMesh};
use glam::{Vec2, Vec3};
use std::path::Path;

/// Reads an input file (regular files only, gzip bounded): see [`super::read_input`].
pub fn read_file_bytes(path: &Path) -> Result<Vec<u8>, SceneError> {
    super::read_input(path)
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }
    /// Decodes one value from the start of `b` (which holds at least `size()` bytes).
    #[inline]
    fn get(self, b: &[u8], big: bool) -> f64 {
        macro_rules! rd {
            ($t:ty, $n:expr) => {{
                let a: [u8; $n] = b[..$n].try_into().unwrap();
                (if big { <$t>::from_be_bytes(a) } else { <$t>::from_le_bytes(a) }) as f64
            }};
        }
        match self {
            Ty::I8 => b[0] as i8 as f64,
            Ty::U8 => b[0] as f64,
            Ty::I16 => rd!(i16, 2),
            Ty::U16 => rd!(u16, 2),
            Ty::I32 => rd!(i32, 4),
            Ty::U32 => rd!(u32, 4),
            Ty::F32 => rd!(f32, 4),
            Ty::F64 => rd!(f64, 8),
        }
    }
}

impl Ty {
    fn is_integer(self) -> bool {
        !matches!(self, Ty::F32 | Ty::F64)
    }
}

#[derive(Debug)]
enum Prop {
    Scalar { ty: Ty, name: String },
    List { count: Ty, item: Ty, name: String },
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Binary { big: bool },
}

/// Loads a PLY file (see the module doc) as an object-space mesh.
pub fn load(path: &Path) -> Result<TriangleMesh, SceneError> {
    load_with_warnings(path).map(|(mesh, _)| mesh)
}

/// Loads a PLY file and the warnings about what it dropped, each naming the file.
pub fn load_with_warnings(path: &Path) -> Result<(TriangleMesh, Vec<String>), SceneError> {
    let bytes = read_file_bytes(path)?;
    let (mesh, notes) = parse_with_warnings(&bytes)
        .map_err(|message| SceneError::Mesh { path: path.display().to_string(), message })?;
    Ok((mesh, notes.into_iter().map(|n| format!("{}: {n}", path.display())).collect()))
}

/// Reads the header; returns the elements, the format and where the body starts.
fn header(bytes: &[u8]) -> Result<(Vec<Element>, Format, usize), String> {
    if !bytes.starts_with(b"ply") {
        return Err("not a PLY file (no 'ply' magic)".into());
    }
    let end = bytes.windows(10).position(|w| w == b"end_header").ok_or("no end_header in the PLY header")?;
    let mut body = end + 10;
    while body < bytes.len() && bytes[body] != b'\n' {
        body += 1;
    }
    body += 1; // past the newline
    let text = std::str::from_utf8(&bytes[..end]).map_err(|_| "non-UTF-8 PLY header")?;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in text.lines().skip(1) {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["format", f, ..] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { big: false },
                    "binary_big_endian" => Format::Binary { big: true },
                    other => return Err(format!("unknown PLY format '{other}'")),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: super::clip(name.as_bytes()),
                count: count.parse().map_err(|_| {
                    format!("bad element count '{}' (a whole number >= 0 expected)", super::clip(count.as_bytes()))
                })?,
                props: Vec::new(),
            }),
            ["property", "list", c, i, name] => {
                let e = elements.last_mut().ok_or("property before any element")?;
                let bad = || format!("unknown list type in '{}'", super::clip(line.as_bytes()));
                e.props.push(Prop::List {
                    count: Ty::parse(c).ok_or_else(bad)?,
                    item: Ty::parse(i).ok_or_else(bad)?,
                    name: name.to_string(),
                });
            }
            ["property", ty, name] => {
                let e = elements.last_mut().ok_or("property before any element")?;
                let ty = Ty::parse(ty)
                    .ok_or_else(|| format!("unknown property type in '{}'", super::clip(line.as_bytes())))?;
                e.props.push(Prop::Scalar { ty, name: name.to_string() });
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            _ => return Err(format!("unexpected header line '{}'", super::clip(line.as_bytes()))),
        }
    }
    let format = format.ok_or("no format line in the PLY header")?;
    let body = body.min(bytes.len());
    check_sizes(&elements, format, bytes.len() - body)?;
    Ok((elements, format, body))
}

/// Refuses element counts that the bytes after the header cannot hold: each binary record needs
/// its scalars and list counts, each ascii value at least one byte.
fn check_sizes(elements: &[Element], format: Format, available: usize) -> Result<(), String> {
    let mut needed: u128 = 0;
    for e in elements {
        let per_record: u128 = match format {
            Format::Ascii => e.props.len() as u128,
            Format::Binary { .. } => e
                .props
                .iter()
                .map(|p| match p {
                    Prop::Scalar { ty, .. } => ty.size() as u128,
                    Prop::List { count, .. } => count.size() as u128,
                })
                .sum(),
        };
        needed += per_record * e.count as u128;
        if needed > available as u128 {
            return Err(format!(
                "element {} declares {} records, needing at least {needed} bytes, but only {available} bytes follow \
                 the header",
                e.name, e.count
            ));
        }
    }
    Ok(())
}

/// The mesh being assembled, with checks on indices.
struct Builder {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    has_normals: bool,
    uvs: Vec<Vec2>,
    has_uvs: bool,
    indices: Vec<[u32; 3]>,
    nverts: usize,
    /// Faces with fewer than 3 indices, dropped (reported once).
    short_faces: usize,
}

impl Builder {
    fn check(&self, i: f64) -> Result<u32, String> {
        if i < 0.0 || i >= self.nverts as f64 || i.fract() != 0.0 {
            return Err(format!("vertex index {i} out of range (0..{})", self.nverts));
        }
        Ok(i as u32)
    }
    /// Fan-triangulates one polygon (linear in its size). A polygon of more indices than the
    /// file has vertices must repeat vertices: not a polygon but a way to make one face cost
    /// millions of overlapping triangles, so it is refused.
    fn face(&mut self, poly: &[f64]) -> Result<(), String> {
        if poly.len() < 3 {
            self.short_faces += 1;
            return Ok(());
        }
        if poly.len() > self.nverts {
            return Err(format!(
                "a polygon of {} vertex indices, more than the {} vertices in the file",
                poly.len(),
                self.nverts
            ));
        }
        let a = self.check(poly[0])?;
        for k in 1..poly.len() - 1 {
            let (b, c) = (self.check(poly[k])?, self.check(poly[k + 1])?);
            self.indices.push([a, b, c]);
        }
        Ok(())
    }
    /// One triangle strip; -1 restarts it, odd triangles swap winding, degenerate ones drop.
    fn strip(&mut self, list: &[f64]) -> Result<(), String> {
        let mut run: Vec<u32> = Vec::new();
        for &v in list {
            if v < 0.0 {
                run.clear();
                continue;
            }
            run.push(self.check(v)?);
            let n = run.len();
            if n >= 3 {
                let (a, b, c) = (run[n - 3], run[n - 2], run[n - 1]);
                if a != b && b != c && a != c {
                    self.indices.push(if (n - 3) % 2 == 0 { [a, b, c] } else { [b, a, c] });
                }
            }
        }
        Ok(())
    }
}

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

/// Parses a whole PLY file held in memory (the fuzzing entry point); warnings are dropped.
pub fn parse(bytes: &[u8]) -> Result<TriangleMesh, String> {
    parse_with_warnings(bytes).map(|(mesh, _)| mesh)
}

/// Parses a whole PLY file held in memory; also returns what was dropped or doubtful.
pub fn parse_with_warnings(bytes: &[u8]) -> Result<(TriangleMesh, Vec<String>), String> {
    let (elements, format, body) = header(bytes)?;
    let mut notes = Vec::new();
    for e in &elements {
        for p in &e.props {
            if let Prop::List { count, name, .. } = p {
                if !count.is_integer() {
                    notes.push(format!(
                        "element {} property list {name}: the count type is a float type; counts must be whole numbers",
                        e.name
                    ));
                }
            }
        }
    }
    let Some(nverts) = elements.iter().find(|e| e.name == "vertex").map(|e| e.count) else {
        return Err("no vertex element in the PLY header".into());
    };
    let mut b = Builder {
        positions: Vec::new(),
        normals: Vec::new(),
        has_normals: false,
        uvs: Vec::new(),
        has_uvs: false,
        indices: Vec::new(),
        nverts,
        short_faces: 0,
    };
    let mut src = Body { bytes, pos: body, format };
    for e in &elements {
        if e.props.is_empty() && e.name != "vertex" {
            continue;
        }
        match e.name.as_str() {
            "vertex" => vertices(&mut src, e, &mut b)?,
            "face" if triangle_faces(&mut src, e, &mut b)? => {}
            "face" | "tristrips" => {
                let strips = e.name == "tristrips";
                let mut list = Vec::new();
                for r in 0..e.count {
                    for p in &e.props {
                        match p {
                            Prop::List { count, item, name } => {
                                list.clear();
                                src.list(*count, *item, &mut list).map_err(|m| format!("{} {r}: {m}", e.name))?;
                                if is_index_list(name) {
                                    let built = if strips { b.strip(&list) } else { b.face(&list) };
                                    built.map_err(|m| format!("{} {r}: {m}", e.name))?;
                                }
                            }
                            Prop::Scalar { ty, .. } => {
                                src.scalar(*ty).map_err(|m| format!("{} {r}: {m}", e.name))?;
                            }
                        }
                    }
                }
            }
            _ => src.skip_element(e)?,
        }
    }
    if let Some(i) = b.positions.iter().position(|p| !p.is_finite()) {
        let p = b.positions[i];
        return Err(format!("vertex {i}: non-finite vertex position ({}, {}, {})", p.x, p.y, p.z));
    }
    if b.indices.iter().flatten().any(|&i| i as usize >= b.positions.len()) {
        return Err(format!("vertex index out of range (the file has {} vertices)", b.positions.len()));
    }
    if b.short_faces > 0 {
        notes.push(format!("{} faces with fewer than 3 vertex indices dropped", b.short_faces));
    }
    let normals = if b.has_normals && b.normals.iter().all(|n| n.is_finite()) { Some(b.normals) } else { None };
    let uvs = if b.has_uvs && b.uvs.iter().all(|t| t.is_finite()) { Some(b.uvs) } else { None };
    Ok((TriangleMesh { positions: b.positions, indices: b.indices, normals, uvs, flip_orientation: false }, notes))
}

/// Longest list read (10 million values); a longer one is refused before the bytes are checked.
const MAX_LIST_LEN: f64 = 1e7;

/// A cursor over the body, ascii or binary.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    format: Format,
}

impl Body<'_> {
    fn ascii_word(&mut self) -> Result<&[u8], String> {
        let b = self.bytes;
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err("truncated file (more values expected)".into());
        }
        Ok(&b[start..self.pos])
    }

    fn scalar(&mut self, ty: Ty) -> Result<f64, String> {
        match self.format {
            Format::Ascii => {
                let w = self.ascii_word()?;
                // Integers are the common case (indices, counts): parse them without float work.
                if w.iter().all(|c| c.is_ascii_digit()) && w.len() < 10 {
                    return Ok(w.iter().fold(0u32, |a, c| a * 10 + (c - b'0') as u32) as f64);
                }
                std::str::from_utf8(w)
                    .ok()
                    .and_then(|s| s.parse::<f64>().ok())
                    .ok_or_else(|| format!("bad number '{}'", super::clip(w)))
            }
            Format::Binary { big } => {
                let n = ty.size();
                let s = self.bytes.get(self.pos..self.pos + n).ok_or("truncated file (more data expected)")?;
                self.pos += n;
                Ok(ty.get(s, big))
            }
        }
    }

    /// Reads one list. Its length is checked against the bytes left before any value is read
    /// (binary: its values' size; ascii: a separator and a digit each), so a count of a
    /// million in a short file fails at once.
    fn list(&mut self, count: Ty, item: Ty, out: &mut Vec<f64>) -> Result<(), String> {
        let n = self.scalar(count)?;
        if !(0.0..=MAX_LIST_LEN).contains(&n) || n.fract() != 0.0 {
            return Err(format!("bad list length {n}"));
        }
        let left = self.bytes.len() - self.pos;
        let needed = match self.format {
            Format::Ascii => 2 * n as usize,
            Format::Binary { .. } => n as usize * item.size(),
        };
        if needed > left {
            return Err(format!(
                "truncated file: a list of {n} values needs at least {needed} bytes, but only {left} are left"
            ));
        }
        out.reserve(n as usize);
        for _ in 0..n as usize {
            out.push(self.scalar(item)?);
        }
        Ok(())
    }

    fn skip_element(&mut self, e: &Element) -> Result<(), String> {
        let mut scratch = Vec::new();
        for _ in 0..e.count {
            for p in &e.props {
                match p {
                    Prop::Scalar { ty, .. } => {
                        self.scalar(*ty).map_err(|m| format!("{}: {m}", e.name))?;
                    }
                    Prop::List { count, item, .. } => {
                        scratch.clear();
                        self.list(*count, *item, &mut scratch).map_err(|m| format!("{}: {m}", e.name))?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// The common binary face element (one integer list of vertex indices per record, nothing
/// else), with triangles decoded straight into the mesh; any other record (a polygon, a bad
/// index, a truncated file) takes the general reader, which words the error. Returns `false`
/// (nothing read) for other layouts.
fn triangle_faces(src: &mut Body, e: &Element, b: &mut Builder) -> Result<bool, String> {
    let (Format::Binary { big }, [Prop::List { count, item, name }]) = (src.format, e.props.as_slice()) else {
        return Ok(false);
    };
    if !is_index_list(name) || !count.is_integer() || !item.is_integer() {
        return Ok(false);
    }
    let (count, item) = (*count, *item);
    let (cn, n) = (count.size(), item.size());
    let record = cn + 3 * n;
    // A face of 3 indices when the file has fewer vertices is refused by `Builder::face`.
    let nverts = if b.nverts >= 3 { b.nverts as f64 } else { 0.0 };
    b.indices.reserve(e.count.min((src.bytes.len() - src.pos) / record));
    let mut poly = Vec::new();
    for r in 0..e.count {
        let at = src.pos;
        if let Some(rec) = src.bytes.get(at..at + record) {
            if count.get(rec, big) == 3.0 {
                let t = [0, 1, 2].map(|k| item.get(&rec[cn + k * n..], big));
                if t.iter().all(|&v| v >= 0.0 && v < nverts) {
                    b.indices.push(t.map(|v| v as u32));
                    src.pos = at + record;
                    continue;
                }
            }
        }
        poly.clear();
        src.list(count, item, &mut poly).map_err(|m| format!("face {r}: {m}"))?;
        b.face(&poly).map_err(|m| format!("face {r}: {m}"))?;
    }
    Ok(true)
}

/// Reads the vertex element; binary records with only scalars use a fixed-stride loop.
fn vertices(src: &mut Body, e: &Element, b: &mut Builder) -> Result<(), String> {
    let find = |n: &str| e.props.iter().position(|p| matches!(p, Prop::Scalar { name, .. } if name == n));
    let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
        return Err("vertex element without x, y, z".into());
    };
    let normal = match (find("nx"), find("ny"), find("nz")) {
        (Some(a), Some(c), Some(d)) => Some([a, c, d]),
        _ => None,
    };
    b.has_normals = normal.is_some();
    if normal.is_some() {
        b.normals.reserve(e.count);
    }
    // Texture coordinates under any of the names PLY writers use (pbrt reads the same four).
    let uv = [("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t")]
        .iter()
        .find_map(|(a, c)| Some([find(a)?, find(c)?]));
    b.has_uvs = uv.is_some();
    if uv.is_some() {
        b.uvs.reserve(e.count);
    }
    b.positions.reserve(e.count);
    let all_scalar = e.props.iter().all(|p| matches!(p, Prop::Scalar { .. }));
    if let (Format::Binary { big }, true) = (src.format, all_scalar) {
        let mut offsets = Vec::new();
        let mut types = Vec::new();
        let mut stride = 0;
        for p in &e.props {
            if let Prop::Scalar { ty, .. } = p {
                offsets.push(stride);
                types.push(*ty);
                stride += ty.size();
            }
        }
        let len = stride.checked_mul(e.count).ok_or("vertex element too large")?;
        let data = src
            .bytes
            .get(src.pos..src.pos.saturating_add(len))
            .ok_or_else(|| format!("truncated file: {} vertex records of {stride} bytes expected", e.count))?;
        src.pos += len;
        let get = |rec: &[u8], k: usize| types[k].get(&rec[offsets[k]..], big) as f32;
        for rec in data.chunks_exact(stride) {
            b.positions.push(Vec3::new(get(rec, x), get(rec, y), get(rec, z)));
            if let Some([a, c, d]) = normal {
                b.normals.push(Vec3::new(get(rec, a), get(rec, c), get(rec, d)));
            }
            if let Some([a, c]) = uv {
                b.uvs.push(Vec2::new(get(rec, a), get(rec, c)));
            }
        }
        return Ok(());
    }
    let mut vals = vec![0.0f64; e.props.len()];
    let mut scratch = Vec::new();
    for r in 0..e.count {
        for (k, p) in e.props.iter().enumerate() {
            match p {
                Prop::Scalar { ty, .. } => vals[k] = src.scalar(*ty).map_err(|m| format!("vertex {r}: {m}"))?,
                Prop::List { count, item, .. } => {
                    scratch.clear();
                    src.list(*count, *item, &mut scratch).map_err(|m| format!("vertex {r}: {m}"))?;
                }
            }
        }
        b.positions.push(Vec3::new(vals[x] as f32, vals[y] as f32, vals[z] as f32));
        if let Some([a, c, d]) = normal {
            b.normals.push(Vec3::new(vals[a] as f32, vals[c] as f32, vals[d] as f32));
        }
        if let Some([a, c]) = uv {
            b.uvs.push(Vec2::new(vals[a] as f32, vals[c] as f32));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PLY of four vertices and `faces` (lists of indices), ascii or binary little endian,
    /// with `extra` (a scalar after the list, which keeps the binary reader off its fast path).
    fn ply(faces: &[&[i32]], binary: bool, extra: bool) -> Vec<u8> {
        let format = if binary { "binary_little_endian" } else { "ascii" };
        let mut out = format!(
            "ply\nformat {format} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
             element face {}\nproperty list uchar int vertex_indices\n{}end_header\n",
            faces.len(),
            if extra { "property uchar flags\n" } else { "" }
        )
        .into_bytes();
        let verts = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        for v in verts {
            if binary {
                out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
            } else {
                out.extend(format!("{} {} {}\n", v[0], v[1], v[2]).bytes());
            }
        }
        for f in faces {
            if binary {
                out.push(f.len() as u8);
                out.extend(f.iter().flat_map(|i| i.to_le_bytes()));
                if extra {
                    out.push(7);
                }
            } else {
                let list: Vec<String> = f.iter().map(|i| i.to_string()).collect();
                out.extend(format!("{} {}{}\n", f.len(), list.join(" "), if extra { " 7" } else { "" }).bytes());
            }
        }
        out
    }

    #[test]
    fn binary_triangles_read_like_every_other_layout() {
        let faces: &[&[i32]] = &[&[0, 1, 2], &[0, 1, 2, 3], &[3, 2, 1], &[1, 2], &[2, 3, 0]];
        let reference = parse_with_warnings(&ply(faces, false, false)).unwrap();
        assert_eq!(reference.0.indices, [[0, 1, 2], [0, 1, 2], [0, 2, 3], [3, 2, 1], [2, 3, 0]]);
        for (binary, extra) in [(true, false), (true, true), (false, true)] {
            assert_eq!(parse_with_warnings(&ply(faces, binary, extra)).unwrap(), reference, "{binary} {extra}");
        }
        for bad in [[0, 1, 4], [0, -1, 2]] {
            let faces: &[&[i32]] = &[&[0, 1, 2], &bad];
            let want = parse(&ply(faces, true, true)).unwrap_err();
            assert_eq!(parse(&ply(faces, true, false)).unwrap_err(), want);
            assert!(want.starts_with("face 1: vertex index"), "{want}");
        }
        // Truncated in the middle of a triangle: the general reader's message.
        let mut cut = ply(&[&[0, 1, 2], &[1, 2, 3]], true, false);
        cut.truncate(cut.len() - 2);
        assert!(parse(&cut).unwrap_err().contains("truncated"), "{:?}", parse(&cut));
    }
}
