//! Parameter lists (`"type name" [ values ]`) and the colour values they carry.
use super::tokenizer::{parse_number, Tok, Token, Tokenizer};
use crate::scene::{Param, ParamList, ParamValue};
use glam::Vec3;
use std::collections::HashMap;

/// A parse error before it gets its file name: (line, what was expected).
pub type LineError = (u32, String);

fn lossy(b: &[u8]) -> String {
    crate::scene::clip(b)
}

/// Parses one number token, requiring it to be finite.
pub fn number(w: &[u8], line: u32) -> Result<f64, LineError> {
    match parse_number(w) {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err((line, format!("non-finite number '{}'", lossy(w)))),
        None => Err((line, format!("a number expected, found '{}'", lossy(w)))),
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
/// non-integer or out-of-range `integer` values are errors.
pub fn parse_params(t: &mut Tokenizer, v4: &mut bool) -> Result<ParamList, LineError> {
    let mut list = Vec::new();
    while let Some(tok) = t.peek()? {
        let Tok::Str(decl) = tok.tok else { break };
        t.next()?;
        let decl = std::str::from_utf8(decl).map_err(|_| (tok.line, "non-UTF-8 parameter declaration".to_string()))?;
        let mut parts = decl.split_whitespace();
        let (Some(ty), Some(name), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err((
                tok.line,
                format!("a parameter declaration \"type name\" expected, found \"{}\"", lossy(decl.as_bytes())),
            ));
        };
        let (ty, is_v4) = canonical_type(ty);
        *v4 |= is_v4;
        let decl = format!("\"{} {}\"", lossy(ty.as_bytes()), lossy(name.as_bytes()));
        let Some(kind) = values_of(ty) else {
            return Err((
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
            return Err((tok.line, format!("{decl}: no values given")));
        }
        match (kind, &value) {
            (Values::Numbers, ParamValue::Strings(s)) => {
                return Err((
                    tok.line,
                    format!("{decl}: numbers expected, found the string \"{}\"", lossy(s[0].as_bytes())),
                ))
            }
            (Values::Strings, ParamValue::Numbers(v)) => {
                return Err((tok.line, format!("{decl}: a quoted string expected, found the number {}", v[0])))
            }
            _ => {}
        }
        list.push(Param { ty: ty.to_string(), name: name.to_string(), value });
    }
    Ok(ParamList(list))
}

/// One value or a bracketed list of values; strings, numbers and bools must not mix.
fn parse_value(t: &mut Tokenizer, ty: &str, decl: &str, decl_line: u32) -> Result<ParamValue, LineError> {
    let Some(first) = t.next()? else {
        return Err((decl_line, format!("{decl}: a value expected, found the end of the file")));
    };
    // A directive right after the declaration: the value is missing (said at the declaration's
    // line, not the directive's).
    if let Tok::Word(w) = first.tok {
        if w[0].is_ascii_uppercase() && parse_number(w).is_none() {
            return Err((decl_line, format!("{decl}: a value expected, found the directive '{}'", lossy(w))));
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
                _ => return Err((line, format!("{decl}: a bool (true or false) expected, found '{}'", lossy(s)))),
            },
            Tok::Str(s) => strs.push(lossy(s)),
            Tok::Word(w) => {
                let v = number(w, line).map_err(|(l, m)| (l, format!("{decl}: {m}")))?;
                if is_int && v.fract() != 0.0 {
                    return Err((line, format!("{decl}: {} is not a whole number", lossy(w))));
                }
                if is_int && !(i32::MIN as f64..=i32::MAX as f64).contains(&v) {
                    return Err((
                        line,
                        format!("{decl}: {} is out of range for an integer ({}..={})", lossy(w), i32::MIN, i32::MAX),
                    ));
                }
                nums.push(v)
            }
            Tok::Open => return Err((line, "unbalanced brackets: '[' inside a parameter list".into())),
            Tok::Close => return Err((line, "unbalanced brackets: unexpected ']'".into())),
        }
        Ok(())
    };
    match first.tok {
        Tok::Open => loop {
            match t.next()? {
                None => {
                    return Err((first.line, "unbalanced brackets: ']' expected before the end of the file".into()))
                }
                Some(tok) if tok.tok == Tok::Close => break,
                // A directive name inside brackets means the list was never closed.
                Some(Token { tok: Tok::Word(w), line }) if w[0].is_ascii_uppercase() && parse_number(w).is_none() => {
                    return Err((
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
        (false, false) => Err((first.line, format!("{decl}: the list mixes numbers and strings"))),
        (true, false) => Ok(ParamValue::Strings(strs)),
        _ => Ok(ParamValue::Numbers(nums)),
    }
}

/// Where colour lookups report approximations.
pub struct ColorCtx<'a> {
    pub textures: &'a HashMap<String, crate::texture::Texture>,
    pub location: &'a str,
    pub warnings: &'a mut Vec<String>,
}

/// The colour of a parameter: rgb/color, float, spectrum (wavelength/value pairs averaged; a
/// named or file spectrum → 0.5 with a warning), blackbody (white × scale, warned), xyz, or a
/// texture name (a constant texture's value; a varying one's average, warned). `None` when the parameter is absent.
pub fn color(params: &ParamList, name: &str, cx: &mut ColorCtx) -> Option<Vec3> {
    let p = params.get(name)?;
    let loc = cx.location;
    match (&p.ty[..], &p.value) {
        ("rgb", ParamValue::Numbers(v)) | ("float", ParamValue::Numbers(v)) => match v.len() {
            1 => Some(Vec3::splat(v[0] as f32)),
            n if n >= 3 => Some(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)),
            _ => {
                cx.warnings.push(format!("{loc}: \"{} {}\" needs 3 values; using 0.5", p.ty, p.name));
                Some(Vec3::splat(0.5))
            }
        },
        ("xyz", ParamValue::Numbers(v)) if v.len() >= 3 => Some(crate::scene::spectrum::xyz_to_srgb(v[0], v[1], v[2])),
        ("spectrum", ParamValue::Numbers(v)) if v.len() >= 2 => {
            let values: Vec<f64> = v.chunks_exact(2).map(|c| c[1]).collect();
            Some(Vec3::splat((values.iter().sum::<f64>() / values.len() as f64) as f32))
        }
        ("spectrum", ParamValue::Strings(s)) => {
            cx.warnings.push(format!(
                "{loc}: spectrum \"{}\" for \"{}\" is not read (named or file spectra unsupported); using 0.5",
                s.first().map(String::as_str).unwrap_or(""),
                p.name
            ));
            Some(Vec3::splat(0.5))
        }
        ("blackbody", ParamValue::Numbers(v)) if !v.is_empty() => {
            cx.warnings.push(format!("{loc}: blackbody \"{}\" approximated as white", p.name));
            // pbrt-v3 lists (temperature, scale) pairs; v4 only the temperature.
            Some(Vec3::splat(v.get(1).copied().unwrap_or(1.0) as f32))
        }
        ("texture", ParamValue::Strings(s)) if !s.is_empty() => match cx.textures.get(&s[0]) {
            Some(t) => Some(t.constant().unwrap_or_else(|| {
                cx.warnings.push(format!(
                    "{loc}: texture \"{}\" varies over the surface; \"{}\" takes one colour, its average",
                    s[0], p.name
                ));
                t.average()
            })),
            None => {
                cx.warnings.push(format!("{loc}: unknown texture \"{}\" for \"{}\"; using 0.5", s[0], p.name));
                Some(Vec3::splat(0.5))
            }
        },
        _ => {
            cx.warnings.push(format!("{loc}: cannot read \"{} {}\" as a colour; using 0.5", p.ty, p.name));
            Some(Vec3::splat(0.5))
        }
    }
}

/// What a directive expects of one of its parameters.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Want {
    /// Exactly one number.
    Num,
    /// Any count of numbers.
    Nums,
    /// Exactly one string.
    Str,
    /// Exactly one bool.
    Bool,
    /// A colour (checked when it is read).
    Color,
    /// Anything (read elsewhere, or not at all).
    Any,
}

/// Checks the parameters a directive reads against what it expects (a wrong type or count is
/// an error: it would otherwise be silently ignored).
pub fn check_types(params: &ParamList, spec: &[(&str, Want)], what: &str) -> Result<(), String> {
    for p in &params.0 {
        let Some(&(_, want)) = spec.iter().find(|(n, _)| *n == p.name) else { continue };
        let decl = format!("\"{} {}\"", lossy(p.ty.as_bytes()), lossy(p.name.as_bytes()));
        let (kind, len) = match &p.value {
            ParamValue::Numbers(v) => ("numbers", v.len()),
            ParamValue::Strings(v) => ("strings", v.len()),
            ParamValue::Bools(v) => ("bools", v.len()),
        };
        let ok_kind = match want {
            Want::Num | Want::Nums => kind == "numbers",
            Want::Str => kind == "strings",
            Want::Bool => kind == "bools" || (kind == "strings" && params.bool(&p.name).is_some()),
            Want::Color | Want::Any => true,
        };
        let expected = match want {
            Want::Num => "one number",
            Want::Nums => "numbers",
            Want::Str => "one string",
            Want::Bool => "one bool",
            Want::Color | Want::Any => "",
        };
        if !ok_kind {
            return Err(format!("{what}: {decl} has the wrong type ({expected} expected, found {kind})"));
        }
        if matches!(want, Want::Num | Want::Str | Want::Bool) && len != 1 {
            return Err(format!("{what}: {decl} needs {expected}, found {len} values"));
        }
    }
    Ok(())
}

/// [`check_types`], then a warning for each parameter the directive does not use, so typos
/// and unsupported features show.
pub fn check(
    params: &ParamList,
    spec: &[(&str, Want)],
    what: &str,
    location: &str,
    warnings: &mut Vec<String>,
) -> Result<(), String> {
    check_types(params, spec, what)?;
    for p in &params.0 {
        if !spec.iter().any(|(n, _)| *n == p.name) {
            warnings.push(format!(
                "{location}: {what}: parameter \"{} {}\" not supported, ignored",
                lossy(p.ty.as_bytes()),
                lossy(p.name.as_bytes())
            ));
        }
    }
    Ok(())
}

/// Refuses a negative colour component (light is never negative).
pub fn non_negative(c: Vec3, what: &str, name: &str) -> Result<Vec3, String> {
    if c.min_element() < 0.0 {
        return Err(format!("{what}: negative \"{name}\" ({}, {}, {}); light cannot be negative", c.x, c.y, c.z));
    }
    Ok(c)
}
