//! Parameter lists (`"type name" [ values ]`) and the colour values they carry.
use super::tokenizer::{parse_number, Tok, Token, Tokenizer};
use crate::scene::{Param, ParamList, ParamValue};
use glam::Vec3;
use std::collections::HashMap;

/// A parse error before it gets its file name: (line, what was expected).
pub type LineError = (u32, String);

fn lossy(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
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

/// Reads parameters while the next token is a quoted declaration. `v4` is set when a
/// v4-only type spelling is seen.
pub fn parse_params(t: &mut Tokenizer, v4: &mut bool) -> Result<ParamList, LineError> {
    let mut list = Vec::new();
    while let Some(tok) = t.peek()? {
        let Tok::Str(decl) = tok.tok else { break };
        t.next()?;
        let decl = std::str::from_utf8(decl).map_err(|_| (tok.line, "non-UTF-8 parameter declaration".to_string()))?;
        let mut parts = decl.split_whitespace();
        let (Some(ty), Some(name), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err((tok.line, format!("a parameter declaration \"type name\" expected, found \"{decl}\"")));
        };
        let (ty, is_v4) = canonical_type(ty);
        *v4 |= is_v4;
        let value = parse_value(t, ty, tok.line)?;
        list.push(Param { ty: ty.to_string(), name: name.to_string(), value });
    }
    Ok(ParamList(list))
}

/// One value or a bracketed list of values; strings, numbers and bools must not mix.
fn parse_value(t: &mut Tokenizer, ty: &str, decl_line: u32) -> Result<ParamValue, LineError> {
    let Some(first) = t.next()? else {
        return Err((decl_line, "a parameter value expected, found the end of the file".into()));
    };
    let is_bool = ty == "bool";
    let mut nums = Vec::new();
    let mut strs: Vec<String> = Vec::new();
    let mut bools = Vec::new();
    let mut push = |tok: Tok, line: u32| -> Result<(), LineError> {
        match tok {
            Tok::Str(s) | Tok::Word(s) if is_bool => match s {
                b"true" => bools.push(true),
                b"false" => bools.push(false),
                _ => return Err((line, format!("a bool (true or false) expected, found '{}'", lossy(s)))),
            },
            Tok::Str(s) => strs.push(lossy(s)),
            Tok::Word(w) => nums.push(number(w, line)?),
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
        (false, false) => Err((first.line, "a parameter list mixes numbers and strings".into())),
        (true, false) => Ok(ParamValue::Strings(strs)),
        _ => Ok(ParamValue::Numbers(nums)),
    }
}

/// Where colour lookups report approximations.
pub struct ColorCtx<'a> {
    pub textures: &'a HashMap<String, Vec3>,
    pub location: &'a str,
    pub warnings: &'a mut Vec<String>,
}

/// Converts CIE XYZ to linear sRGB.
fn xyz_to_rgb(x: f64, y: f64, z: f64) -> Vec3 {
    Vec3::new(
        (3.2404542 * x - 1.5371385 * y - 0.4985314 * z) as f32,
        (-0.9692660 * x + 1.8760108 * y + 0.0415560 * z) as f32,
        (0.0556434 * x - 0.2040259 * y + 1.0572252 * z) as f32,
    )
}

/// The colour of a parameter: rgb/color, float, spectrum (wavelength/value pairs averaged; a
/// named or file spectrum → 0.5 with a warning), blackbody (white × scale, warned), xyz, or a
/// texture name (a constant texture's value). `None` when the parameter is absent.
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
        ("xyz", ParamValue::Numbers(v)) if v.len() >= 3 => Some(xyz_to_rgb(v[0], v[1], v[2])),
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
            Some(c) => Some(*c),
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

/// Warns about parameters the directive does not use, so typos and unsupported features show.
pub fn warn_unused(params: &ParamList, known: &[&str], what: &str, location: &str, warnings: &mut Vec<String>) {
    for p in &params.0 {
        if !known.contains(&p.name.as_str()) {
            warnings.push(format!("{location}: {what}: parameter \"{} {}\" not supported, ignored", p.ty, p.name));
        }
    }
}
