//! Parameter lists (`"type name" [ values ]`) as located parameters.
use super::tokenizer::{parse_number, LineError, Tok, Token, Tokenizer};
use crate::scene::entity::{LocatedParam, Location, ParamSet};
use crate::scene::{Param, ParamValue};
use std::path::Path;
use std::sync::Arc;

fn lossy(b: &[u8]) -> String {
    crate::scene::clip(b)
}

/// Parses one number token, requiring it to be finite.
pub fn number(w: &[u8], line: u32) -> Result<f64, LineError> {
    match parse_number(w) {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(LineError::new(line, format!("non-finite number '{}'", lossy(w)))),
        None => Err(LineError::new(line, format!("a number expected, found '{}'", lossy(w)))),
    }
}

/// Canonical spelling of a parameter type: v4's `point3` = `point`, v2/v3 `color` = `rgb`.
/// Returns whether the spelling is pbrt-v4-only.
fn canonical_type(ty: &str) -> (&str, bool) {
    match ty {
        "point3" => ("point", true),
        "normal3" => ("normal", true),
        "vector3" => ("vector", true),
        "color" => ("rgb", false),
        other => (other, false),
    }
}

/// What values a parameter type takes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Values {
    Numbers,
    Strings,
    Bools,
    /// `spectrum`: wavelength/value pairs or a named/file spectrum.
    Either,
}

/// The values of a (canonical) parameter type, or `None` for a type pbrt does not have.
fn values_of(ty: &str) -> Option<Values> {
    Some(match ty {
        "integer" | "float" | "point2" | "vector2" | "point" | "vector" | "normal" | "rgb" | "xyz" | "blackbody" => {
            Values::Numbers
        }
        "string" | "texture" => Values::Strings,
        "bool" => Values::Bools,
        "spectrum" => Values::Either,
        _ => return None,
    })
}

/// Reads parameters while the next token is a quoted declaration. `v4` is set when a
/// v4-only type spelling is seen. Unknown types, values of the wrong kind, empty lists and
/// non-integer or out-of-range `integer` values are errors. Each parameter is located at its
/// declaration in `file`.
pub fn parse_params(t: &mut Tokenizer, v4: &mut bool, file: &Arc<Path>) -> Result<ParamSet, LineError> {
    let mut list = Vec::new();
    while let Some(tok) = t.peek()? {
        let Tok::Str(decl) = tok.tok else { break };
        t.next()?;
        let decl =
            std::str::from_utf8(decl).map_err(|_| LineError::new(tok.line, "non-UTF-8 parameter declaration"))?;
        let mut parts = decl.split_whitespace();
        let (Some(ty), Some(name), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(LineError::new(
                tok.line,
                format!("a parameter declaration \"type name\" expected, found \"{}\"", lossy(decl.as_bytes())),
            ));
        };
        let spelling = format!("{ty} {name}");
        let (ty, is_v4) = canonical_type(ty);
        *v4 |= is_v4;
        let decl = format!("\"{} {}\"", lossy(ty.as_bytes()), lossy(name.as_bytes()));
        let Some(kind) = values_of(ty) else {
            return Err(LineError::new(
                tok.line,
                format!(
                    "{decl}: unknown parameter type (integer, float, point2, vector2, point3, vector3, normal3, rgb, \
                     spectrum, blackbody, bool, string or texture expected)"
                ),
            ));
        };
        let value = parse_value(t, ty, &decl, tok.line)?;
        let empty = match &value {
            ParamValue::Numbers(v) => v.is_empty(),
            ParamValue::Strings(v) => v.is_empty(),
            ParamValue::Bools(v) => v.is_empty(),
        };
        if empty {
            return Err(LineError::new(tok.line, format!("{decl}: no values given")));
        }
        match (kind, &value) {
            (Values::Numbers, ParamValue::Strings(s)) => {
                return Err(LineError::new(
                    tok.line,
                    format!("{decl}: numbers expected, found the string \"{}\"", lossy(s[0].as_bytes())),
                ))
            }
            (Values::Strings, ParamValue::Numbers(v)) => {
                return Err(LineError::new(
                    tok.line,
                    format!("{decl}: a quoted string expected, found the number {}", v[0]),
                ))
            }
            _ => {}
        }
        let param = Param { ty: ty.to_string(), name: name.to_string(), value };
        list.push(LocatedParam { param, location: Location::new(file.clone(), tok.line), spelling });
    }
    Ok(ParamSet::new(list))
}

/// One value or a bracketed list of values; strings, numbers and bools must not mix.
fn parse_value(t: &mut Tokenizer, ty: &str, decl: &str, decl_line: u32) -> Result<ParamValue, LineError> {
    let Some(first) = t.next()? else {
        return Err(LineError::new(decl_line, format!("{decl}: a value expected, found the end of the file")));
    };
    // A directive right after the declaration: the value is missing (said at the declaration's
    // line, not the directive's).
    if let Tok::Word(w) = first.tok {
        if w[0].is_ascii_uppercase() && parse_number(w).is_none() {
            return Err(LineError::new(
                decl_line,
                format!("{decl}: a value expected, found the directive '{}'", lossy(w)),
            ));
        }
    }
    let is_bool = ty == "bool";
    let is_int = ty == "integer";
    let mut nums = Vec::new();
    let mut strs: Vec<String> = Vec::new();
    let mut bools = Vec::new();
    let mut push = |tok: Tok, line: u32| -> Result<(), LineError> {
        match tok {
            Tok::Str(s) | Tok::Word(s) if is_bool => match s {
                b"true" => bools.push(true),
                b"false" => bools.push(false),
                _ => {
                    return Err(LineError::new(
                        line,
                        format!("{decl}: a bool (true or false) expected, found '{}'", lossy(s)),
                    ))
                }
            },
            Tok::Str(s) => strs.push(lossy(s)),
            Tok::Word(w) => {
                let v = number(w, line).map_err(|e| LineError::new(e.line, format!("{decl}: {}", e.message)))?;
                if is_int && v.fract() != 0.0 {
                    return Err(LineError::new(line, format!("{decl}: {} is not a whole number", lossy(w))));
                }
                if is_int && !(i32::MIN as f64..=i32::MAX as f64).contains(&v) {
                    return Err(LineError::new(
                        line,
                        format!("{decl}: {} is out of range for an integer ({}..={})", lossy(w), i32::MIN, i32::MAX),
                    ));
                }
                nums.push(v)
            }
            Tok::Open => return Err(LineError::new(line, "unbalanced brackets: '[' inside a parameter list")),
            Tok::Close => return Err(LineError::new(line, "unbalanced brackets: unexpected ']'")),
        }
        Ok(())
    };
    match first.tok {
        Tok::Open => loop {
            match t.next()? {
                None => {
                    return Err(LineError::new(
                        first.line,
                        "unbalanced brackets: ']' expected before the end of the file",
                    ))
                }
                Some(tok) if tok.tok == Tok::Close => break,
                // A directive name inside brackets means the list was never closed.
                Some(Token { tok: Tok::Word(w), line }) if w[0].is_ascii_uppercase() && parse_number(w).is_none() => {
                    return Err(LineError::new(
                        first.line,
                        format!("unbalanced brackets: ']' expected before '{}' on line {line}", lossy(w)),
                    ));
                }
                Some(tok) => push(tok.tok, tok.line)?,
            }
        },
        other => push(other, first.line)?,
    }
    if is_bool {
        return Ok(ParamValue::Bools(bools));
    }
    match (nums.is_empty(), strs.is_empty()) {
        (false, false) => Err(LineError::new(first.line, format!("{decl}: the list mixes numbers and strings"))),
        (true, false) => Ok(ParamValue::Strings(strs)),
        _ => Ok(ParamValue::Numbers(nums)),
    }
}
