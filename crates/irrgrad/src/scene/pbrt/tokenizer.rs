//! Byte-level tokenizer for pbrt scene text: no allocation per token, line numbers tracked.
//!
//! Whitespace is what pbrt's own tokenizer skips (C's `isspace`, see [`is_space`]). Comments may
//! hold any bytes (a Latin-1 `café` in a comment is fine); every token must be UTF-8 without NUL
//! bytes, else a "not UTF-8 text" error at the token's line.

/// One lexical token. Slices borrow the file's bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tok<'a> {
    /// A bare word: a directive name, a number or `true`/`false`.
    Word(&'a [u8]),
    /// A quoted string, without its quotes.
    Str(&'a [u8]),
    Open,
    Close,
}

/// A token and the 1-based line it starts on.
#[derive(Clone, Copy, Debug)]
pub struct Token<'a> {
    pub tok: Tok<'a>,
    pub line: u32,
}

/// The ASCII whitespace pbrt accepts between tokens: space, `\t`, `\n`, `\r`, vertical tab
/// (0x0b) and form feed (0x0c).
pub fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

/// Why a token's bytes are not text: a NUL byte (UTF-16 or binary data) or invalid UTF-8.
fn not_text(t: &[u8]) -> Option<&'static str> {
    if t.is_ascii() && !t.contains(&0) {
        return None;
    }
    if t.contains(&0) {
        Some("a NUL byte; UTF-16 or binary data?")
    } else if std::str::from_utf8(t).is_err() {
        Some("an invalid UTF-8 byte sequence")
    } else {
        None
    }
}

/// A parse error before it gets its file name: the line and what was expected there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineError {
    pub line: u32,
    pub message: String,
}

impl LineError {
    pub fn new(line: u32, message: impl Into<String>) -> LineError {
        LineError { line, message: message.into() }
    }
}

/// Splits pbrt text into tokens; `#` comments run to the end of the line.
pub struct Tokenizer<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u32,
    peeked: Option<Result<Option<Token<'a>>, LineError>>,
}

impl<'a> Tokenizer<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Tokenizer { bytes, pos: 0, line: 1, peeked: None }
    }

    /// Looks at the next token without consuming it.
    pub fn peek(&mut self) -> Result<Option<Token<'a>>, LineError> {
        if self.peeked.is_none() {
            self.peeked = Some(self.scan());
        }
        self.peeked.clone().unwrap()
    }

    /// Consumes the next token; `Ok(None)` at the end of the text. Errors carry their line.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Result<Option<Token<'a>>, LineError> {
        match self.peeked.take() {
            Some(t) => t,
            None => self.scan(),
        }
    }

    fn scan(&mut self) -> Result<Option<Token<'a>>, LineError> {
        let b = self.bytes;
        loop {
            while self.pos < b.len() {
                match b[self.pos] {
                    b'\n' => self.line += 1,
                    c if is_space(c) => {}
                    _ => break,
                }
                self.pos += 1;
            }
            if self.pos >= b.len() {
                return Ok(None);
            }
            if b[self.pos] == b'#' {
                while self.pos < b.len() && b[self.pos] != b'\n' {
                    self.pos += 1;
                }
                continue;
            }
            break;
        }
        let line = self.line;
        let c = b[self.pos];
        let tok = match c {
            b'[' => {
                self.pos += 1;
                Tok::Open
            }
            b']' => {
                self.pos += 1;
                Tok::Close
            }
            b'"' | b'\'' => {
                let start = self.pos + 1;
                let mut i = start;
                while i < b.len() && b[i] != c {
                    if b[i] == b'\n' {
                        return Err(LineError::new(
                            line,
                            "unterminated string (a closing quote expected before the end of the line)",
                        ));
                    }
                    i += 1;
                }
                if i >= b.len() {
                    return Err(LineError::new(line, "unterminated string (a closing quote expected)"));
                }
                self.pos = i + 1;
                Tok::Str(&b[start..i])
            }
            _ => {
                let start = self.pos;
                let mut i = start;
                while i < b.len() && !is_space(b[i]) && !matches!(b[i], b'[' | b']' | b'"' | b'\'' | b'#') {
                    i += 1;
                }
                self.pos = i;
                Tok::Word(&b[start..i])
            }
        };
        if let Tok::Word(t) | Tok::Str(t) = tok {
            if let Some(why) = not_text(t) {
                return Err(LineError::new(line, format!("not UTF-8 text ({why})")));
            }
        }
        Ok(Some(Token { tok, line }))
    }
}

/// Parses a bare word as a number (ASCII only; `from_utf8` validates it).
pub fn parse_number(w: &[u8]) -> Option<f64> {
    let first = *w.first()?;
    if !(first.is_ascii_digit() || matches!(first, b'-' | b'+' | b'.')) {
        // f64's parser also accepts "inf"/"nan"; those are caught by the caller as non-finite.
        if !matches!(first, b'i' | b'I' | b'n' | b'N') {
            return None;
        }
    }
    std::str::from_utf8(w).ok()?.parse::<f64>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_and_lines() {
        let mut t = Tokenizer::new(b"Shape \"sphere\" # c\n [ 1 'a b' ]\n");
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Word(b"Shape"));
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Str(b"sphere"));
        let open = t.next().unwrap().unwrap();
        assert_eq!((open.tok, open.line), (Tok::Open, 2));
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Word(b"1"));
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Str(b"a b"));
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Close);
        assert!(t.next().unwrap().is_none());
    }

    #[test]
    fn every_isspace_byte_separates_tokens() {
        let mut t = Tokenizer::new(b"WorldBegin\x0cWorldEnd\x0b[\t1\r\n]\x0c");
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Word(b"WorldBegin"));
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Word(b"WorldEnd"));
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Open);
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Word(b"1"));
        let close = t.next().unwrap().unwrap();
        assert_eq!((close.tok, close.line), (Tok::Close, 2));
        assert!(t.next().unwrap().is_none());
    }

    #[test]
    fn comments_hold_any_bytes_but_tokens_must_be_text() {
        let mut t = Tokenizer::new(b"# caf\xe9 \0 \xff\nShape \"caf\xc3\xa9\"\n");
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Word(b"Shape"));
        assert_eq!(t.next().unwrap().unwrap().tok, Tok::Str("café".as_bytes()));
        for (text, why) in
            [(&b"Shape \"caf\xe9\""[..], "invalid UTF-8"), (b"\nTransl\xe9", "invalid UTF-8"), (b"\n\n\0", "NUL")]
        {
            let mut t = Tokenizer::new(text);
            let mut err = None;
            while err.is_none() {
                match t.next() {
                    Ok(Some(_)) => {}
                    Ok(None) => panic!("no error for {text:?}"),
                    Err(e) => err = Some(e),
                }
            }
            let LineError { line, message } = err.unwrap();
            assert!(message.starts_with("not UTF-8 text") && message.contains(why), "{message}");
            assert_eq!(line as usize, 1 + text.iter().filter(|&&b| b == b'\n').count(), "{text:?}");
        }
    }
}
