//! Where in the JSON text a JSON path (`meshes[0].primitives[1].indices`, `a["key"]`, the
//! gltf crate's and irrgrad's own error paths) points, so that an error about a valid but
//! unusable document names its line (a `.gltf`) or its byte in the file (a `.glb`) as well as
//! its path. A small scanner over the text the document was parsed from: it follows the path's
//! members and indices and skips everything else without recursion; anything it cannot follow
//! gives no location (the path alone still names the place).

/// One step of a JSON path.
#[derive(Debug, PartialEq)]
enum Step<'a> {
    Member(&'a str),
    Index(usize),
}

/// The steps of `path` (`a.b[2]["c"]`); `None` if it is not of that form.
fn steps(path: &str) -> Option<Vec<Step<'_>>> {
    let mut out = Vec::new();
    let b = path.as_bytes();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'.' => i += 1,
            b'[' if b.get(i + 1) == Some(&b'"') => {
                let end = path[i + 2..].find("\"]")? + i + 2;
                out.push(Step::Member(&path[i + 2..end]));
                i = end + 2;
            }
            b'[' => {
                let end = path[i..].find(']')? + i;
                out.push(Step::Index(path[i + 1..end].parse().ok()?));
                i = end + 1;
            }
            _ => {
                let end = path[i..].find(['.', '[']).map_or(path.len(), |e| e + i);
                out.push(Step::Member(&path[i..end]));
                i = end;
            }
        }
    }
    (!out.is_empty()).then_some(out)
}

/// A cursor over JSON text (already known to parse).
struct Scan<'a> {
    b: &'a [u8],
    at: usize,
}

impl Scan<'_> {
    fn space(&mut self) {
        while self.b.get(self.at).is_some_and(|c| c.is_ascii_whitespace()) {
            self.at += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.space();
        self.b.get(self.at).copied()
    }
    fn eat(&mut self, c: u8) -> Option<()> {
        (self.peek()? == c).then(|| self.at += 1)
    }
    /// A string's raw bytes between its quotes (escapes left as written).
    fn string(&mut self) -> Option<&[u8]> {
        self.eat(b'"')?;
        let start = self.at;
        loop {
            match *self.b.get(self.at)? {
                b'\\' => self.at += 2,
                b'"' => {
                    self.at += 1;
                    return self.b.get(start..self.at - 1);
                }
                _ => self.at += 1,
            }
        }
    }
    /// Skips one value of any depth (a counter, not recursion).
    fn skip(&mut self) -> Option<()> {
        let mut depth = 0usize;
        loop {
            match self.peek()? {
                b'"' => {
                    self.string()?;
                }
                b'{' | b'[' => {
                    depth += 1;
                    self.at += 1;
                }
                b'}' | b']' => {
                    depth = depth.checked_sub(1)?;
                    self.at += 1;
                }
                b',' | b':' if depth > 0 => self.at += 1,
                _ => {
                    let start = self.at;
                    while self.b.get(self.at).is_some_and(|c| !b",:]} \t\r\n".contains(c)) {
                        self.at += 1;
                    }
                    if self.at == start {
                        return None;
                    }
                }
            }
            if depth == 0 {
                return Some(());
            }
        }
    }
    /// Moves to the value of `key` in the object that starts here.
    fn member(&mut self, key: &str) -> Option<()> {
        self.eat(b'{')?;
        loop {
            if self.string()? == key.as_bytes() {
                return self.eat(b':');
            }
            self.eat(b':')?;
            self.skip()?;
            self.eat(b',')?;
        }
    }
    /// Moves to element `index` of the array that starts here.
    fn element(&mut self, index: usize) -> Option<()> {
        self.eat(b'[')?;
        for _ in 0..index {
            self.skip()?;
            self.eat(b',')?;
        }
        (self.peek()? != b']').then_some(())
    }
}

/// The byte offset in `text` of the value `path` names (the part of `path` before its first
/// space, so `meshes[0].indices (accessors[3])` works), or `None`.
pub(super) fn offset(text: &[u8], path: &str) -> Option<usize> {
    let path = path.split(' ').next()?;
    let mut s = Scan { b: text, at: 0 };
    for step in steps(path)? {
        match step {
            Step::Member(key) => s.member(key)?,
            Step::Index(i) => s.element(i)?,
        }
    }
    s.space();
    Some(s.at)
}

/// Line and column (both from 1; the column in bytes) of byte `offset` in `text`.
pub(super) fn line_column(text: &[u8], offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.iter().filter(|&&c| c == b'\n').count() + 1;
    let column = offset - before.iter().rposition(|&c| c == b'\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"{
  "asset": {"version": "2.0"},
  "meshes": [
    {"name": "a \"b\" [c]", "primitives": [{"attributes": {"POSITION": 0}}]},
    {"primitives": [{"attributes": {"POSITION": 1, "NORMAL": 2}, "indices": 3}]}
  ],
  "nodes": [[1, [2, {"x": "}"}]], {"mesh": 1}]
}"#;

    fn at(path: &str) -> Option<(usize, usize)> {
        offset(TEXT.as_bytes(), path).map(|o| line_column(TEXT.as_bytes(), o))
    }

    #[test]
    fn paths_lead_to_their_values() {
        assert_eq!(at("asset.version"), Some((2, 24)));
        assert_eq!(at("meshes[1].primitives[0].indices (accessors[3])"), Some((5, 77)));
        assert_eq!(at("meshes[1].primitives[0].attributes[\"NORMAL\"]"), Some((5, 62)));
        assert_eq!(at("meshes[1].primitives[0].attributes.NORMAL"), Some((5, 62)));
        assert_eq!(at("nodes[1].mesh"), Some((7, 44)));
        assert_eq!(at("meshes[0]"), Some((4, 5)));
        for missing in ["meshes[2]", "asset.generator", "nodes[0].x", "document", "", "meshes[x]", "a[\"b"] {
            assert_eq!(at(missing), None, "{missing}");
        }
        // Truncated or odd text gives no location, never a panic.
        for cut in 0..TEXT.len() {
            let _ = offset(&TEXT.as_bytes()[..cut], "nodes[1].mesh");
        }
        assert_eq!(line_column(b"ab\ncd", 4), (2, 2));
    }
}
