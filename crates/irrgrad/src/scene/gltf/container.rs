//! The bytes of a glTF asset: the GLB container (errors at a byte offset), the JSON document
//! (serde_json's line:column), the gltf crate's validation (errors at a JSON path), and the
//! buffers (a GLB's `BIN` chunk, data URIs, files beside the asset).
//!
//! GLB layout (glTF 2.0 spec §4.4 "Binary glTF Layout"): a 12-byte header (magic `glTF`,
//! version 2, total length), then chunks of (length, type, data): the first is `JSON`, an
//! optional second `BIN`; chunks of other types are skipped, as the spec asks.
use super::{GltfError, ParseOptions, Place};
use gltf::json;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// `JSON` as a little-endian chunk type.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// `BIN\0` as a little-endian chunk type.
const CHUNK_BIN: u32 = 0x004E_4942;

/// One buffer's bytes: a GLB's `BIN` chunk is borrowed from the file's bytes (not copied),
/// external files and data URIs are owned.
pub(super) type Buffer<'a> = std::borrow::Cow<'a, [u8]>;

/// A parsed and validated glTF document with its buffers.
pub(super) struct Asset<'a> {
    pub root: json::Root,
    /// Each buffer's bytes (`buffers[i]`), at least `byteLength` long.
    pub buffers: Vec<Buffer<'a>>,
    /// Files read besides the asset itself (external buffers), for `inputs`.
    pub files: Vec<PathBuf>,
    /// Non-fatal findings (bytes after a GLB's declared length, ...).
    pub warnings: Vec<String>,
    /// The JSON text, for locating errors.
    pub json: Json<'a>,
}

/// The JSON text a document was parsed from, and where it starts in a GLB file.
#[derive(Clone, Copy)]
pub(super) struct Json<'a> {
    text: &'a [u8],
    glb_offset: Option<usize>,
}

impl Json<'_> {
    /// `e` with the place in the file of the value its JSON path names, when found: line and
    /// column of a `.gltf`, the byte of a `.glb`.
    pub fn locate(&self, e: GltfError) -> GltfError {
        match e {
            GltfError::Invalid { path, place: Place::Unknown, at, message } => {
                let place = match super::locate::offset(self.text, &at) {
                    None => Place::Unknown,
                    Some(o) => match self.glb_offset {
                        Some(base) => Place::Byte(base + o),
                        None => {
                            let (line, column) = super::locate::line_column(self.text, o);
                            Place::Line { line, column }
                        }
                    },
                };
                GltfError::Invalid { path, place, at, message }
            }
            other => other,
        }
    }
}

impl Asset<'_> {
    /// See [`Json::locate`].
    pub fn locate(&self, e: GltfError) -> GltfError {
        self.json.locate(e)
    }
}

/// The JSON and binary chunks of a GLB file.
struct Glb<'a> {
    json: &'a [u8],
    /// Byte offset of the JSON chunk's data in the file (for error offsets).
    json_offset: usize,
    bin: Option<&'a [u8]>,
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB file into its chunks; every malformation is an error at its byte offset.
fn split_glb<'a>(bytes: &'a [u8], path: &Path, warnings: &mut Vec<String>) -> Result<Glb<'a>, GltfError> {
    let err = |offset: usize, message: String| GltfError::Glb { path: path.display().to_string(), offset, message };
    if bytes.len() < 12 {
        return Err(err(
            bytes.len(),
            format!("truncated GLB header (12 bytes expected, the file has {})", bytes.len()),
        ));
    }
    if &bytes[..4] != b"glTF" {
        return Err(err(0, "not a binary glTF file (the magic \"glTF\" is missing)".into()));
    }
    let version = u32_at(bytes, 4).unwrap_or_default();
    if version != 2 {
        return Err(err(4, format!("GLB container version {version}; irrgrad reads version 2 (glTF 2.0)")));
    }
    let declared = u32_at(bytes, 8).unwrap_or_default() as usize;
    if declared > bytes.len() {
        return Err(err(
            bytes.len(),
            format!("truncated: the GLB header declares {declared} bytes, the file has {}", bytes.len()),
        ));
    }
    if declared < 12 {
        return Err(err(8, format!("the GLB header declares a length of {declared} bytes, less than the header")));
    }
    if declared < bytes.len() {
        warnings.push(format!(
            "{}: {} bytes after the GLB's declared length of {declared} ignored",
            path.display(),
            bytes.len() - declared
        ));
    }
    let bytes = &bytes[..declared];
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    while at < bytes.len() {
        let (Some(length), Some(kind)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
            return Err(err(at, format!("truncated chunk header (8 bytes expected, {} left)", bytes.len() - at)));
        };
        let start = at + 8;
        let end = start.checked_add(length as usize).filter(|&e| e <= bytes.len()).ok_or_else(|| {
            err(at, format!("a chunk of {length} bytes runs past the end of the file ({} bytes)", bytes.len()))
        })?;
        match kind {
            CHUNK_JSON if json.is_none() && at == 12 => json = Some((start, &bytes[start..end])),
            CHUNK_JSON => return Err(err(at, "a second JSON chunk (only the first chunk may be JSON)".into())),
            CHUNK_BIN if json.is_none() => {
                return Err(err(at, "the BIN chunk comes before the JSON chunk (JSON must be first)".into()))
            }
            CHUNK_BIN if bin.is_none() => bin = Some(&bytes[start..end]),
            CHUNK_BIN => warnings.push(format!("{}: byte {at}: a second BIN chunk ignored", path.display())),
            _ if json.is_none() => {
                return Err(err(at, format!("the first chunk has type 0x{kind:08x}; a JSON chunk must come first")))
            }
            _ => {}
        }
        at = end;
    }
    let Some((json_offset, json)) = json else {
        return Err(err(12, "no JSON chunk (the GLB holds only its header)".into()));
    };
    Ok(Glb { json, json_offset, bin })
}

/// serde_json's message without its " at line L column C" suffix (the location is given apart).
fn bare_message(e: &serde_json::Error) -> String {
    let s = e.to_string();
    match s.rfind(" at line ") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

/// Byte offset of `line`:`column` (both from 1, as serde_json counts) within `text`.
fn offset_of(text: &[u8], line: usize, column: usize) -> usize {
    let mut start = 0;
    for _ in 1..line {
        match text[start..].iter().position(|&b| b == b'\n') {
            Some(i) => start += i + 1,
            None => return text.len(),
        }
    }
    (start + column.saturating_sub(1)).min(text.len())
}

/// Deserializes the JSON document. Errors give the line and column (a `.gltf`), or the byte
/// offset in the file (a GLB's JSON chunk starting at `glb_offset`).
fn parse_json(text: &[u8], path: &Path, glb_offset: Option<usize>) -> Result<json::Root, GltfError> {
    let text = text.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(text);
    json::Root::from_slice(text).map_err(|e| {
        let (line, column, message) = (e.line(), e.column(), bare_message(&e));
        let message = if e.is_eof() { format!("{message} (the JSON is truncated)") } else { message };
        match glb_offset {
            None => GltfError::Json { path: path.display().to_string(), line, column, message },
            Some(base) => GltfError::Glb {
                path: path.display().to_string(),
                offset: base + offset_of(text, line, column),
                message: format!("JSON chunk line {line} column {column}: {message}"),
            },
        }
    })
}

/// A validation error's words (the gltf crate's own are terse capitalised phrases).
fn describe(e: &json::validation::Error) -> &'static str {
    use json::validation::Error::*;
    match e {
        IndexOutOfBounds => "refers to an object that does not exist (index out of range)",
        Invalid => "invalid value",
        Missing => "missing (required)",
        Oversize => "too large for this machine",
        Unsupported => "a required extension irrgrad does not support",
    }
}

/// Checks the gltf crate's validation would index out of bounds on (its primitive hook reads
/// `accessors[POSITION]` without a bounds check), then runs that validation.
fn validate(root: json::Root, path: &Path) -> Result<json::Root, GltfError> {
    let invalid = |at: String, message: String| GltfError::Invalid {
        path: path.display().to_string(),
        place: Place::Unknown,
        at,
        message,
    };
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let key = json::validation::Checked::Valid(json::mesh::Semantic::Positions);
            if let Some(index) = prim.attributes.get(&key) {
                if index.value() >= root.accessors.len() {
                    return Err(invalid(
                        format!("meshes[{m}].primitives[{p}].attributes.POSITION"),
                        format!(
                            "accessor {} does not exist (the file has {} accessors)",
                            index.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    match gltf::Document::from_json(root) {
        Ok(doc) => Ok(doc.into_json()),
        Err(gltf::Error::Validation(errors)) => {
            let Some((at, e)) = errors.first() else { return Err(invalid("document".into(), "invalid".into())) };
            let more = match errors.len() - 1 {
                0 => String::new(),
                1 => " (and 1 more problem)".into(),
                n => format!(" (and {n} more problems)"),
            };
            Err(invalid(at.to_string(), format!("{}{more}", describe(e))))
        }
        Err(other) => Err(invalid("document".into(), other.to_string())),
    }
}

/// Reads a glTF asset from `bytes` (a GLB when it starts with the magic `glTF`, else JSON):
/// parses, validates and loads its buffers (`options.files` off: only the GLB chunk and data
/// URIs).
pub(super) fn read<'a>(bytes: &'a [u8], path: &Path, options: &ParseOptions) -> Result<Asset<'a>, GltfError> {
    let mut warnings = Vec::new();
    let (text, glb_offset, bin) = if bytes.starts_with(b"glTF") {
        let glb = split_glb(bytes, path, &mut warnings)?;
        (glb.json, Some(glb.json_offset), glb.bin)
    } else {
        (bytes, None, None)
    };
    let root = parse_json(text, path, glb_offset)?;
    let json = match text.strip_prefix(b"\xEF\xBB\xBF") {
        Some(rest) => Json { text: rest, glb_offset: glb_offset.map(|o| o + 3) },
        None => Json { text, glb_offset },
    };
    let (root, buffers, files) =
        read_buffers(root, bin, bytes.starts_with(b"glTF"), path, options).map_err(|e| json.locate(e))?;
    Ok(Asset { root, buffers, files, warnings, json })
}

/// The document validated, its buffers and the files they came from ([`read`] after the JSON
/// is parsed).
fn read_buffers<'a>(
    root: json::Root,
    bin: Option<&'a [u8]>,
    is_glb: bool,
    path: &Path,
    options: &ParseOptions,
) -> Result<(json::Root, Vec<Buffer<'a>>, Vec<PathBuf>), GltfError> {
    let root = validate(root, path)?;
    let major = root.asset.version.split('.').next().unwrap_or("");
    if major != "2" {
        let v = crate::scene::clip(root.asset.version.as_bytes());
        return Err(GltfError::Invalid {
            path: path.display().to_string(),
            place: Place::Unknown,
            at: "asset.version".into(),
            message: format!("glTF version \"{v}\"; irrgrad reads glTF 2.x"),
        });
    }
    let mut files = Vec::new();
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        let invalid = |message: String| GltfError::Invalid {
            path: path.display().to_string(),
            place: Place::Unknown,
            at: format!("buffers[{i}]"),
            message,
        };
        let data: Buffer = match (&buffer.uri, bin) {
            (None, Some(bin)) if i == 0 => Buffer::Borrowed(bin),
            (None, None) if i == 0 && is_glb => {
                return Err(invalid("refers to the GLB's BIN chunk, which the file does not have".into()))
            }
            (None, _) => return Err(invalid("has no uri (only a GLB's first buffer may leave it out)".into())),
            (Some(uri), _) => {
                let resolved = resolve_uri(uri, &dir, options).map_err(invalid)?;
                files.extend(resolved.file);
                Buffer::Owned(resolved.data)
            }
        };
        let declared = buffer.byte_length.0;
        if (data.len() as u64) < declared {
            let what = buffer.uri.as_deref().map_or("the BIN chunk".to_string(), |u| {
                if u.starts_with("data:") {
                    "its data URI".into()
                } else {
                    format!("\"{}\"", crate::scene::clip(u.as_bytes()))
                }
            });
            return Err(invalid(format!("{what} holds {} bytes; byteLength says {declared}", data.len())));
        }
        buffers.push(data);
    }
    Ok((root, buffers, files))
}

/// What a URI names: its bytes, and the file they came from (`None` for a data URI).
pub(super) struct Resolved {
    pub data: Vec<u8>,
    pub file: Option<PathBuf>,
}

/// The bytes a URI names: a `data:` URI's payload, or a file relative to `dir`
/// (percent-decoded). Other schemes are refused.
pub(super) fn resolve_uri(uri: &str, dir: &Path, options: &ParseOptions) -> Result<Resolved, String> {
    let shown = crate::scene::clip(uri.as_bytes());
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((meta, payload)) = rest.split_once(',') else {
            return Err("a data URI without a ',' before its data".into());
        };
        let data = if meta.ends_with(";base64") {
            base64(payload).ok_or_else(|| "a data URI whose base64 payload is malformed".to_string())?
        } else {
            percent_decode(payload)
        };
        return Ok(Resolved { data, file: None });
    }
    if let Some((scheme, _)) = uri.split_once(':') {
        if scheme.len() > 1 && scheme.bytes().all(|b| b.is_ascii_alphanumeric() || b"+-.".contains(&b)) {
            return Err(format!(
                "URI \"{shown}\": scheme \"{scheme}:\" not supported (relative file names and data: URIs are)"
            ));
        }
    }
    if !options.files {
        return Err(format!("\"{shown}\": file access is disabled"));
    }
    let name = String::from_utf8_lossy(&percent_decode(uri)).to_string();
    let file = dir.join(&name);
    let read = || -> Result<Vec<u8>, crate::scene::SceneError> {
        crate::scene::check_regular(&file)?;
        std::fs::read(&file).map_err(|e| crate::scene::SceneError::io(&file, e))
    };
    let data = read().map_err(|e| format!("\"{shown}\": {}", e.cause()))?;
    Ok(Resolved { data, file: Some(file) })
}

/// `%XX` escapes decoded (RFC 3986 §2.1); a malformed escape is kept as written.
fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// Standard base64 (RFC 4648 §4), padding optional; `None` on any other character.
fn base64(s: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let body = s.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(body.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0);
    for &c in body {
        acc = (acc << 6) | value(c)?;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// A buffer view's bytes and its declared byte stride.
pub(super) struct ViewSlice<'a> {
    pub bytes: &'a [u8],
    pub stride: Option<usize>,
}

/// Why a buffer view cannot be read: at the view's own JSON path (`Some`) or at the caller's.
pub(super) struct ViewError {
    pub at: Option<String>,
    pub message: String,
}

/// Buffer view `index`'s bytes, checked to lie inside its buffer's declared length, and its
/// byte stride.
pub(super) fn buffer_view<'a>(
    root: &json::Root,
    buffers: &'a [Buffer<'_>],
    index: usize,
) -> Result<ViewSlice<'a>, ViewError> {
    let missing = |message: String| ViewError { at: None, message };
    let view = root.buffer_views.get(index).ok_or_else(|| missing(format!("bufferViews[{index}] does not exist")))?;
    let buffer = view.buffer.value();
    let data = buffers.get(buffer).ok_or_else(|| missing(format!("buffers[{buffer}] does not exist")))?;
    let declared = root.buffers.get(buffer).map_or(0, |b| b.byte_length.0);
    let start = view.byte_offset.map_or(0, |o| o.0);
    let bytes = match start.checked_add(view.byte_length.0) {
        Some(end) if end <= declared => slice(data, start..end),
        _ => None,
    };
    let bytes = bytes.ok_or_else(|| ViewError {
        at: Some(format!("bufferViews[{index}]")),
        message: format!(
            "bytes {start}..{} lie outside buffers[{buffer}] ({declared} bytes)",
            start as u128 + view.byte_length.0 as u128
        ),
    })?;
    Ok(ViewSlice { bytes, stride: view.byte_stride.map(|s| s.0) })
}

/// A byte range of a buffer, checked against its length.
pub(super) fn slice(data: &[u8], range: Range<u64>) -> Option<&[u8]> {
    let (start, end) = (usize::try_from(range.start).ok()?, usize::try_from(range.end).ok()?);
    data.get(start..end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_and_percent_decoding() {
        assert_eq!(base64("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64("").unwrap(), b"");
        assert!(base64("a b").is_none());
        assert_eq!(percent_decode("my%20file.bin"), b"my file.bin");
        assert_eq!(percent_decode("50%"), b"50%");
        assert_eq!(percent_decode("%4"), b"%4");
        assert_eq!(percent_decode("%zz"), b"%zz");
    }

    #[test]
    fn json_offsets() {
        let text = b"{\n  \"a\": 1,\n  x\n}";
        assert_eq!(offset_of(text, 1, 1), 0);
        assert_eq!(offset_of(text, 3, 3), 14);
        assert_eq!(text[14], b'x');
    }
}
