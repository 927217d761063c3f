//! Reading pbrt-vocabulary parameters: colours (rgb, spectrum, blackbody, xyz, texture
//! references), the types a builder expects of them, and the unused-parameter report.
use crate::scene::entity::ParamSet;
use crate::scene::ParamValue;
use glam::Vec3;
use std::collections::HashMap;

fn lossy(b: &[u8]) -> String {
    crate::scene::clip(b)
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
pub fn color(params: &ParamSet, name: &str, cx: &mut ColorCtx) -> Option<Vec3> {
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
pub fn check_types(params: &ParamSet, spec: &[(&str, Want)], what: &str) -> Result<(), String> {
    for p in params.iter() {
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

/// [`check_types`], then the names of `spec` accepted and a warning for each parameter left
/// unused ([`report_unused`]), so typos and unsupported features show.
pub fn check(
    params: &ParamSet,
    spec: &[(&str, Want)],
    what: &str,
    location: &str,
    warnings: &mut Vec<String>,
) -> Result<(), String> {
    check_types(params, spec, what)?;
    params.accept(spec.iter().map(|(n, _)| *n));
    report_unused(params, what, location, warnings);
    Ok(())
}

/// One warning per parameter never read nor accepted: "file:line: what: parameter \"type
/// name\" not supported, ignored" (at the entity's location), each reported once.
pub fn report_unused(params: &ParamSet, what: &str, location: &str, warnings: &mut Vec<String>) {
    for p in params.unused() {
        let p = &p.param;
        warnings.push(format!(
            "{location}: {what}: parameter \"{} {}\" not supported, ignored",
            lossy(p.ty.as_bytes()),
            lossy(p.name.as_bytes())
        ));
    }
    params.accept(params.iter().map(|p| p.name.as_str()).collect::<Vec<_>>());
}

/// Refuses a negative colour component (light is never negative).
pub fn non_negative(c: Vec3, what: &str, name: &str) -> Result<Vec3, String> {
    if c.min_element() < 0.0 {
        return Err(format!("{what}: negative \"{name}\" ({}, {}, {}); light cannot be negative", c.x, c.y, c.z));
    }
    Ok(c)
}
