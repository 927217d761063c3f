//! Which loader reads a file: [`SceneFormat::detect`] looks at the name and the first bytes.
//!
//! Every format is recognised by its name or content, so that a file in one is never parsed as
//! another and blamed for having no lights.
//! gets "not supported yet" instead of being parsed as pbrt and blamed for having no lights.
//! A new loader plugs in here: a variant, its signatures in `detect`, its branch in
//! [`super::load_with`].
use super::SceneError;
use std::io::Read;
use std::path::Path;

/// The formats a loader could take a file for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneFormat {
    /// pbrt v2/v3/v4 scene text.
    Pbrt,
    /// A PLY mesh (ascii or binary).
    Ply,
    /// A Wavefront OBJ mesh.
    Obj,
    /// A Mitsuba 3 XML scene.
    MitsubaXml,
    /// A glTF 2.0 scene, JSON (`.gltf`) or binary (`.glb`).
    Gltf,
    /// Neither a known extension nor content that looks like any of the above.
    Unknown,
}

/// What irrgrad reads, for messages about what it does not.
pub const SUPPORTED: &str = "pbrt v2/v3/v4, Mitsuba 3 XML, PLY, OBJ, glTF 2.0";

/// How many bytes of a file [`SceneFormat::detect`] is given (decompressed, for gzip files).
pub const HEAD_BYTES: u64 = 4096;

impl SceneFormat {
    /// The format of the file `path` whose (decompressed) content starts with `first_bytes`.
    ///
    /// Content signatures of the formats not read yet win over the extension (a misnamed
    /// `.pbrt` that starts with `<?xml` is XML); otherwise the extension decides (`.pbrt`,
    /// `.ply`, `.obj`, `.xml`, `.gltf`, `.glb`, each optionally `.gz`); a file with another
    /// extension is PLY if it has the PLY magic, pbrt if its first token is a pbrt directive,
    /// else [`SceneFormat::Unknown`].
    pub fn detect(path: &Path, first_bytes: &[u8]) -> SceneFormat {
        let head = first_bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(first_bytes);
        let text = head.trim_ascii_start();
        if text.starts_with(b"<?xml") || text.starts_with(b"<scene") {
            return SceneFormat::MitsubaXml;
        }
        if head.starts_with(b"glTF") || (text.starts_with(b"{") && contains(text, b"\"asset\"")) {
            return SceneFormat::Gltf;
        }
        match extension(path).as_str() {
            "pbrt" => return SceneFormat::Pbrt,
            "ply" => return SceneFormat::Ply,
            "obj" => return SceneFormat::Obj,
            "xml" => return SceneFormat::MitsubaXml,
            "gltf" | "glb" => return SceneFormat::Gltf,
            _ => {}
        }
        if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") {
            SceneFormat::Ply
        } else if super::pbrt::looks_like_pbrt(head) {
            SceneFormat::Pbrt
        } else {
            SceneFormat::Unknown
        }
    }

    /// [`SceneFormat::detect`] on a file: its name and its first [`HEAD_BYTES`] bytes
    /// (gunzipped when it starts with the gzip magic). Files that are not regular files are
    /// refused as [`super::read_input`] refuses them (reading a FIFO's head would block).
    pub fn of_file(path: &Path) -> Result<SceneFormat, SceneError> {
        super::check_regular(path)?;
        let file = std::fs::File::open(path).map_err(|e| SceneError::io(path, e))?;
        let mut head = Vec::new();
        file.take(HEAD_BYTES).read_to_end(&mut head).map_err(|e| SceneError::io(path, e))?;
        if head.starts_with(&[0x1f, 0x8b]) {
            let file = std::fs::File::open(path).map_err(|e| SceneError::io(path, e))?;
            let mut inflated = Vec::new();
            // A corrupt stream leaves what was inflated so far; the loader reports the damage.
            let _ = flate2::read::MultiGzDecoder::new(file).take(HEAD_BYTES).read_to_end(&mut inflated);
            head = inflated;
        }
        Ok(SceneFormat::detect(path, &head))
    }

    /// The format's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            SceneFormat::Pbrt => "pbrt",
            SceneFormat::Ply => "PLY",
            SceneFormat::Obj => "OBJ",
            SceneFormat::MitsubaXml => "Mitsuba 3 XML",
            SceneFormat::Gltf => "glTF",
            SceneFormat::Unknown => "unknown",
        }
    }

    /// The error for a file of a format no loader reads (`None` for a supported one).
    pub fn unsupported(self, path: &Path) -> Option<SceneError> {
        let message = match self {
            SceneFormat::Pbrt | SceneFormat::MitsubaXml | SceneFormat::Ply | SceneFormat::Obj | SceneFormat::Gltf => {
                return None
            }
            SceneFormat::Unknown => {
                let ext = extension(path);
                let named = if ext.is_empty() { "no extension".to_string() } else { format!("extension .{ext}") };
                format!(
                    "unrecognised scene format ({named}, and the content is not pbrt text or a PLY mesh); supported: \
                     {SUPPORTED} (.pbrt, .xml, .ply, .obj, optionally .gz; .gltf, .glb)"
                )
            }
        };
        Some(SceneError::Format { path: path.display().to_string(), format: self, message })
    }
}

/// The lowercase extension of `path` with one `.gz` removed ("" when there is none).
fn extension(path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
    let stem = name.strip_suffix(".gz").unwrap_or(&name);
    match stem.rsplit_once('.') {
        Some((before, ext)) if !before.is_empty() => super::clip(ext.as_bytes()),
        _ => String::new(),
    }
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::SceneFormat::{self, *};
    use std::path::Path;

    fn detect(name: &str, head: &[u8]) -> SceneFormat {
        SceneFormat::detect(Path::new(name), head)
    }

    #[test]
    fn extensions_decide_for_ordinary_content() {
        assert_eq!(detect("a.pbrt", b""), Pbrt);
        assert_eq!(detect("a.PBRT.gz", b"Shape"), Pbrt);
        assert_eq!(detect("a.ply", b"ply\n"), Ply);
        assert_eq!(detect("a.obj.gz", b"v 0 0 0\n"), Obj);
        assert_eq!(detect("a.xml", b""), MitsubaXml);
        assert_eq!(detect("a.gltf", b""), Gltf);
        assert_eq!(detect("a.glb", b""), Gltf);
    }

    #[test]
    fn content_signatures() {
        assert_eq!(detect("a.pbrt", b"<?xml version=\"1.0\"?>\n<scene version=\"3.0.0\">"), MitsubaXml);
        assert_eq!(detect("scene", b"\xEF\xBB\xBF  \n<scene version=\"3.0.0\">"), MitsubaXml);
        assert_eq!(detect("a.bin", b"glTF\x02\0\0\0"), Gltf);
        assert_eq!(detect("a.json", b"{\n  \"asset\": {\"version\": \"2.0\"}\n}"), Gltf);
        assert_eq!(detect("mesh", b"ply\r\nformat ascii 1.0\n"), Ply);
        assert_eq!(detect("a.txt", b"# a comment\n\x0cLookAt 0 0 0  0 0 1  0 1 0\n"), Pbrt);
        assert_eq!(detect("a.scene", b"WorldBegin"), Pbrt);
    }

    #[test]
    fn anything_else_is_unknown() {
        assert_eq!(detect("a.txt", b"hello world\n"), Unknown);
        assert_eq!(detect("a.json", b"{\"name\": 1}"), Unknown);
        assert_eq!(detect("notes", b""), Unknown);
        assert_eq!(detect("a.dat", b"\x00\x01\x02"), Unknown);
        assert_eq!(detect("a.txt", b"Hello"), Unknown);
        let e = Unknown.unsupported(Path::new("x/a.txt")).unwrap().to_string();
        assert!(e.starts_with("x/a.txt: unrecognised scene format (extension .txt"), "{e}");
        assert!(Pbrt.unsupported(Path::new("a.pbrt")).is_none());
        assert!(Gltf.unsupported(Path::new("a.glb")).is_none());
        assert!(MitsubaXml.unsupported(Path::new("s.xml")).is_none());
    }
}
