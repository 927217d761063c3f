//! Mitsuba 3 XML text → a tree of [`Element`]s, each with its file:line, as Mitsuba's parser
//! (`src/core/parser.cpp`) reads it before it builds anything: `$name` substituted in every
//! attribute (`<default>` and `-D` give the values, `\$` is a literal dollar), `<default>`
//! elements consumed, and `<include filename>` replaced by the children of the included
//! `<scene>` (or by its root element when that is not a scene). XML itself is parsed by
//! `roxmltree`; DTDs are refused (no entity expansion).
use super::Define;
use crate::scene::{clip, SceneError};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Deepest nesting of elements accepted (real scenes need about six levels).
pub const MAX_NESTING: usize = 64;
/// Deepest chain of `<include>`s accepted.
pub const MAX_INCLUDE_DEPTH: usize = 32;
/// Substitution may insert at most this many times the bytes of the files read (a 50 kB file
/// must not grow into gigabytes of text by repeating a long parameter) ...
pub const SUBSTITUTION_RATIO: usize = 16;
/// ... but always at least this many bytes.
pub const SUBSTITUTION_MIN_BYTES: usize = 1 << 20;

/// Where an element starts: its file and 1-based line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    pub file: Arc<str>,
    pub line: u32,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}:{}", self.file, self.line)
    }
}

impl Location {
    /// A syntax error at this location.
    pub fn error(&self, message: impl Into<String>) -> SceneError {
        SceneError::Syntax { location: self.to_string(), message: message.into() }
    }
}

/// One attribute, its value substituted.
#[derive(Clone, Debug, PartialEq)]
pub struct Attribute {
    pub name: String,
    pub value: String,
}

/// One XML element with its attributes and element children (text and comments dropped).
#[derive(Clone, Debug, PartialEq)]
pub struct Element {
    pub tag: String,
    pub attributes: Vec<Attribute>,
    pub children: Vec<Element>,
    pub location: Location,
}

impl Element {
    /// The value of attribute `name`, if present.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attributes.iter().find(|a| a.name == name).map(|a| a.value.as_str())
    }

    /// The value of attribute `name`, or an error naming the element.
    pub fn required(&self, name: &str) -> Result<&str, SceneError> {
        self.attr(name).ok_or_else(|| self.location.error(format!("<{}>: attribute \"{name}\" expected", self.tag)))
    }
}

/// A parsed scene: its root element and every file read on the way.
#[derive(Debug)]
pub struct Document {
    pub root: Element,
    /// The scene file and each included file.
    pub inputs: Vec<PathBuf>,
    pub warnings: Vec<String>,
}

/// A substitution parameter, as `$name` is written in attributes.
struct Param {
    name: String,
    value: String,
    used: bool,
    /// Given with `-D` (unused ones are warned about).
    from_command_line: bool,
}

/// Parser state across the scene file and its includes.
struct Parser {
    params: Vec<Param>,
    files: bool,
    inputs: Vec<PathBuf>,
    /// Bytes substitution has inserted so far, and bytes of the files read.
    substituted: usize,
    read: usize,
}

/// Parses `bytes` as the Mitsuba scene file `path`. `defines` are `-D name=value` (they win
/// over `<default>`); without `files`, an `<include>` is an error (for fuzzing).
pub fn parse(bytes: &[u8], path: &Path, defines: &[Define], files: bool) -> Result<Document, SceneError> {
    let params = defines
        .iter()
        .map(|d| Param { name: d.name.clone(), value: d.value.clone(), used: false, from_command_line: true })
        .collect();
    let mut p = Parser { params, files, inputs: Vec::new(), substituted: 0, read: 0 };
    let root = p.file(bytes, path, 0)?;
    let warnings = p
        .params
        .iter()
        .filter(|d| d.from_command_line && !d.used)
        .map(|d| {
            format!(
                "{}: -D {}: the scene has no ${} to substitute",
                path.display(),
                clip(d.name.as_bytes()),
                clip(d.name.as_bytes())
            )
        })
        .collect();
    Ok(Document { root, inputs: p.inputs, warnings })
}

/// Byte offsets of line starts, for 1-based line numbers of byte positions.
struct Lines(Vec<usize>);

impl Lines {
    fn new(text: &str) -> Lines {
        Lines(std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect())
    }
    fn line(&self, offset: usize) -> u32 {
        self.0.partition_point(|&s| s <= offset) as u32
    }
}

/// The file being converted.
struct FileCtx<'a> {
    name: Arc<str>,
    dir: PathBuf,
    lines: &'a Lines,
}

impl Parser {
    /// One file's root element (includes spliced in).
    fn file(&mut self, bytes: &[u8], path: &Path, depth: usize) -> Result<Element, SceneError> {
        let name: Arc<str> = Arc::from(path.display().to_string());
        self.read += bytes.len();
        let text = utf8(bytes, &name)?;
        let lines = Lines::new(text);
        let opts = roxmltree::ParsingOptions { allow_dtd: false, ..Default::default() };
        let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| SceneError::Syntax {
            location: format!("{name}:{}", e.pos().row),
            message: format!("XML syntax error: {e}"),
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let f = FileCtx { name, dir, lines: &lines };
        let mut out = self.element(doc.root_element(), &f, 0, depth)?;
        match out.len() {
            1 => Ok(out.remove(0)),
            _ => Err(SceneError::Syntax {
                location: format!("{}:{}", f.name, lines.line(doc.root_element().range().start)),
                message: "the root element must be an object such as <scene version=\"3.0.0\">".into(),
            }),
        }
    }

    /// The elements a node stands for: itself, nothing (`<default>`) or an included file's.
    fn element(
        &mut self,
        node: roxmltree::Node,
        f: &FileCtx,
        nesting: usize,
        depth: usize,
    ) -> Result<Vec<Element>, SceneError> {
        let location = Location { file: f.name.clone(), line: f.lines.line(node.range().start) };
        if nesting > MAX_NESTING {
            return Err(location.error(format!("elements nested more than {MAX_NESTING} deep")));
        }
        let tag = node.tag_name().name().to_string();
        let mut attributes = Vec::new();
        for a in node.attributes() {
            let value = self.substitute(a.value(), &location)?;
            attributes.push(Attribute { name: a.name().to_string(), value });
        }
        let el = Element { tag, attributes, children: Vec::new(), location };
        match el.tag.as_str() {
            "default" => {
                let name = el.required("name")?;
                let value = el.required("value")?;
                if name.is_empty() {
                    return Err(el.location.error("<default>: the name must not be empty"));
                }
                if !self.params.iter().any(|p| p.name == name) {
                    self.params.push(Param {
                        name: name.into(),
                        value: value.into(),
                        used: true,
                        from_command_line: false,
                    });
                }
                Ok(Vec::new())
            }
            "include" => self.include(&el, f, depth),
            _ => {
                let mut el = el;
                for child in node.children().filter(|c| c.is_element()) {
                    el.children.extend(self.element(child, f, nesting + 1, depth)?);
                }
                Ok(vec![el])
            }
        }
    }

    /// `<include filename>`: the included scene's children (or its non-scene root).
    fn include(&mut self, el: &Element, f: &FileCtx, depth: usize) -> Result<Vec<Element>, SceneError> {
        let name = el.required("filename")?;
        let shown = clip(name.as_bytes());
        if !self.files {
            return Err(el.location.error(format!("<include filename=\"{shown}\">: file access is disabled")));
        }
        if depth >= MAX_INCLUDE_DEPTH {
            return Err(el.location.error(format!(
                "<include filename=\"{shown}\">: includes nested more than {MAX_INCLUDE_DEPTH} deep (a cycle?)"
            )));
        }
        let path = f.dir.join(name);
        let bytes = crate::scene::read_input(&path)
            .map_err(|e| el.location.error(format!("<include filename=\"{shown}\">: {}", e.cause())))?;
        self.inputs.push(path.clone());
        let root = self.file(&bytes, &path, depth + 1)?;
        Ok(if root.tag == "scene" { root.children } else { vec![root] })
    }

    /// Replaces each `$name` by its parameter (the longest name that matches), `\$` by `$`;
    /// a `$` naming no parameter is an error.
    fn substitute(&mut self, value: &str, loc: &Location) -> Result<String, SceneError> {
        if !value.contains('$') {
            return Ok(value.to_string());
        }
        let mut out = String::with_capacity(value.len());
        let mut rest = value;
        while let Some(i) = rest.find('$') {
            if rest[..i].ends_with('\\') {
                out.push_str(&rest[..i - 1]);
                out.push('$');
                rest = &rest[i + 1..];
                continue;
            }
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let best =
                self.params.iter_mut().filter(|p| after.starts_with(p.name.as_str())).max_by_key(|p| p.name.len());
            match best {
                Some(p) => {
                    p.used = true;
                    self.substituted += p.value.len();
                    let limit = (SUBSTITUTION_RATIO * self.read).max(SUBSTITUTION_MIN_BYTES);
                    if self.substituted > limit {
                        return Err(loc.error(format!(
                            "substitution inserts more than {limit} bytes ({SUBSTITUTION_RATIO} times the scene's size)"
                        )));
                    }
                    out.push_str(&p.value);
                    rest = &after[p.name.len()..];
                }
                None => {
                    let ident: String =
                        after.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').take(80).collect();
                    return Err(loc.error(format!(
                        "undefined parameter ${ident} (give it with -D {ident}=VALUE or a <default>)"
                    )));
                }
            }
        }
        out.push_str(rest);
        Ok(out)
    }
}

/// The file's text: UTF-8 (a BOM skipped), else an error at the line of the first bad byte.
fn utf8<'a>(bytes: &'a [u8], name: &str) -> Result<&'a str, SceneError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count();
        SceneError::Syntax {
            location: format!("{name}:{line}"),
            message: "not UTF-8 text (save the file as UTF-8)".into(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(text: &str, defines: &[Define]) -> Result<Document, SceneError> {
        parse(text.as_bytes(), Path::new("s.xml"), defines, false)
    }

    #[test]
    fn lines_substitution_and_defaults() {
        let doc = parse_str(
            "<scene version=\"3.0.0\">\n  <default name=\"res\" value=\"64\"/>\n  <default name=\"r\" value=\"1\"/>\n\
             <integer name=\"width\" value=\"$res\"/>\n<float name=\"x\" value=\"$r \\$r\"/>\n</scene>",
            &[Define { name: "r".into(), value: "2".into() }],
        )
        .unwrap();
        assert_eq!(doc.root.children.len(), 2);
        assert_eq!(doc.root.children[0].attr("value"), Some("64"));
        assert_eq!(doc.root.children[0].location.to_string(), "s.xml:4");
        assert_eq!(doc.root.children[1].attr("value"), Some("2 $r"));
        assert!(doc.warnings.is_empty());
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_str("<scene version=\"3.0.0\">\n<float name=\"x\" value=\"$nope\"/></scene>", &[]).unwrap_err();
        assert!(e.to_string().starts_with("s.xml:2: undefined parameter $nope"), "{e}");
        let e = parse_str("<scene version=\"3.0.0\">\n\n<shape>\n</scene>", &[]).unwrap_err();
        assert!(e.to_string().starts_with("s.xml:4: XML syntax error"), "{e}");
        let e = parse_str("<scene>\n<include filename=\"x.xml\"/></scene>", &[]).unwrap_err();
        assert!(e.to_string().contains("s.xml:2: <include filename=\"x.xml\">: file access is disabled"), "{e}");
    }
}
