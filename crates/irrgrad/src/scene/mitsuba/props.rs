//! The properties of one object element (`<float>`, `<rgb>`, `<transform>`, nested objects,
//! `<ref>`s, ...) typed as Mitsuba 3 reads them, with each read marked so that the rest can be
//! reported as unsupported.
use super::xml::{Element, Location};
use crate::scene::spectrum::SpectrumSample;
use crate::scene::{clip, SceneError};
use glam::{DMat3, DMat4, DVec3, Vec3};
use std::cell::Cell;
use std::collections::HashMap;

/// The elements that are objects (plugins) rather than properties.
pub const OBJECT_TAGS: &[&str] = &[
    "scene",
    "shape",
    "bsdf",
    "texture",
    "emitter",
    "sensor",
    "film",
    "sampler",
    "integrator",
    "rfilter",
    "medium",
    "phase",
    "volume",
];

/// A `<spectrum>` property.
#[derive(Clone, Debug, PartialEq)]
pub enum Spectrum<'a> {
    /// One value at every wavelength.
    Uniform(f64),
    /// `wavelength:value` pairs, sorted by wavelength.
    Samples(Vec<SpectrumSample>),
    /// A file of `wavelength value` lines (read by whoever needs it).
    File(&'a str),
}

/// A property's value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value<'a> {
    Float(f64),
    Integer(i64),
    Boolean(bool),
    String(&'a str),
    /// `<point>` or `<vector>`.
    Vector(DVec3),
    Rgb(Vec3),
    Spectrum(Spectrum<'a>),
    Transform(DMat4),
    /// A nested object or the object a `<ref>` names.
    Object(&'a Element),
}

impl Value<'_> {
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Float(_) => "a float",
            Value::Integer(_) => "an integer",
            Value::Boolean(_) => "a boolean",
            Value::String(_) => "a string",
            Value::Vector(_) => "a point or vector",
            Value::Rgb(_) => "an rgb",
            Value::Spectrum(_) => "a spectrum",
            Value::Transform(_) => "a transform",
            Value::Object(_) => "an object",
        }
    }
}

/// One property: its name (`""` for an unnamed nested object), value and element.
#[derive(Debug)]
pub struct Prop<'a> {
    pub name: String,
    pub value: Value<'a>,
    pub element: &'a Element,
    used: Cell<bool>,
}

/// The properties of an object element.
#[derive(Debug)]
pub struct Props<'a> {
    pub element: &'a Element,
    /// The `type` attribute (`"scene"` for the root).
    pub plugin: &'a str,
    list: Vec<Prop<'a>>,
}

/// Mitsuba 0.x/1.x spelled properties in camelCase; Mitsuba 3 reads them in snake_case.
fn snake_case(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    let mut prev_lower = false;
    for c in name.chars() {
        if prev_lower && c.is_ascii_uppercase() {
            out.push('_');
        }
        prev_lower = c.is_ascii_lowercase();
        out.push(c.to_ascii_lowercase());
    }
    out
}

/// `<tag name="…">` (or `<tag>`), for messages about an element.
fn label(el: &Element) -> String {
    match el.attr("name") {
        Some(n) => format!("<{} name=\"{}\">", el.tag, clip(n.as_bytes())),
        None => format!("<{}>", el.tag),
    }
}

/// Numbers separated by whitespace or commas; NaN is an error, infinities are kept.
pub fn numbers(text: &str, el: &Element, what: &str) -> Result<Vec<f64>, SceneError> {
    text.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| match t.parse::<f64>() {
            Ok(v) if !v.is_nan() => Ok(v),
            Ok(_) => Err(el.location.error(format!("{}: {what}: NaN is not a number here", label(el)))),
            Err(_) => Err(el.location.error(format!(
                "{}: {what}: could not read \"{}\" as a number",
                label(el),
                clip(t.as_bytes())
            ))),
        })
        .collect()
}

/// Three numbers from `value` (1 is replicated) or from the `x`, `y`, `z` attributes.
fn xyz(el: &Element, default: f64) -> Result<DVec3, SceneError> {
    if let Some(v) = el.attr("value") {
        if el.attr("x").is_some() || el.attr("y").is_some() || el.attr("z").is_some() {
            return Err(el.location.error(format!("<{}>: cannot mix \"value\" and \"x\"/\"y\"/\"z\"", el.tag)));
        }
        return match numbers(v, el, "value")?[..] {
            [a] => Ok(DVec3::splat(a)),
            [a, b, c] => Ok(DVec3::new(a, b, c)),
            ref n => Err(el.location.error(format!("<{}>: \"value\" needs 1 or 3 numbers, found {}", el.tag, n.len()))),
        };
    }
    let mut out = DVec3::splat(default);
    for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
        if let Some(v) = el.attr(axis) {
            match numbers(v, el, axis)?[..] {
                [a] => out[i] = a,
                _ => return Err(el.location.error(format!("<{}>: \"{axis}\" needs one number", el.tag))),
            }
        }
    }
    Ok(out)
}

/// A `"x, y, z"` attribute.
fn three(el: &Element, name: &str) -> Result<DVec3, SceneError> {
    match numbers(el.required(name)?, el, name)?[..] {
        [a, b, c] => Ok(DVec3::new(a, b, c)),
        ref n => Err(el.location.error(format!("<{}>: \"{name}\" needs 3 numbers, found {}", el.tag, n.len()))),
    }
}

/// Mitsuba's `look_at`: columns left = up × dir, up' = dir × left, dir, origin (camera space
/// looks along +z with +x to the image's left).
pub fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> DMat4 {
    let dir = (target - origin).normalize();
    let up = if up == DVec3::ZERO { dir.any_orthonormal_vector() } else { up };
    let left = up.cross(dir).normalize();
    let new_up = dir.cross(left);
    DMat4::from_cols(left.extend(0.0), new_up.extend(0.0), dir.extend(0.0), origin.extend(1.0))
}

/// A `<transform>`: its operations applied in document order (each one left-multiplies).
fn transform(el: &Element) -> Result<DMat4, SceneError> {
    let mut m = DMat4::IDENTITY;
    for op in &el.children {
        let step = match op.tag.as_str() {
            "translate" => DMat4::from_translation(xyz(op, 0.0)?),
            "scale" => DMat4::from_scale(xyz(op, 1.0)?),
            "rotate" => {
                let axis = xyz(op, 0.0)?;
                let angle = match numbers(op.required("angle")?, op, "angle")?[..] {
                    [a] => a,
                    _ => return Err(op.location.error("<rotate>: \"angle\" needs one number (degrees)")),
                };
                if axis == DVec3::ZERO {
                    return Err(op.location.error("<rotate>: the rotation axis must not be zero"));
                }
                DMat4::from_axis_angle(axis.normalize(), angle.to_radians())
            }
            "lookat" => {
                let up = if op.attr("up").is_some() { three(op, "up")? } else { DVec3::ZERO };
                look_at(three(op, "origin")?, three(op, "target")?, up)
            }
            "matrix" => match numbers(op.required("value")?, op, "value")?[..] {
                // Row-major, as written.
                ref v if v.len() == 16 => DMat4::from_cols_array(&std::array::from_fn(|i| v[(i % 4) * 4 + i / 4])),
                ref v if v.len() == 9 => {
                    DMat4::from_mat3(DMat3::from_cols_array(&std::array::from_fn(|i| v[(i % 3) * 3 + i / 3])))
                }
                ref v => {
                    return Err(op.location.error(format!("<matrix>: 16 or 9 numbers expected, found {}", v.len())))
                }
            },
            other => {
                return Err(op.location.error(format!("<{}> cannot appear inside <transform>", clip(other.as_bytes()))))
            }
        };
        m = step * m;
        if !m.is_finite() {
            return Err(op.location.error(format!(
                "<{}>: the transform is not finite (a NaN or infinite entry, or a degenerate lookat)",
                op.tag
            )));
        }
    }
    Ok(m)
}

/// A `<spectrum value>`: one number, or `wavelength:value` pairs in increasing wavelength.
fn spectrum<'a>(el: &'a Element) -> Result<Spectrum<'a>, SceneError> {
    match (el.attr("value"), el.attr("filename")) {
        (Some(_), Some(_)) | (None, None) => {
            Err(el.location.error("<spectrum>: either \"value\" or \"filename\" expected (not both)"))
        }
        (None, Some(f)) => Ok(Spectrum::File(f)),
        (Some(v), None) if !v.contains(':') => match numbers(v, el, "value")?[..] {
            [a] => Ok(Spectrum::Uniform(a)),
            ref n => Err(el
                .location
                .error(format!("<spectrum>: one value or wavelength:value pairs expected, found {} numbers", n.len()))),
        },
        (Some(v), None) => {
            let mut out = Vec::new();
            for pair in v.split(',').map(str::trim).filter(|p| !p.is_empty()) {
                let Some((nm, value)) = pair.split_once(':') else {
                    return Err(el
                        .location
                        .error(format!("<spectrum>: \"{}\" is not wavelength:value", clip(pair.as_bytes()))));
                };
                let (nm, value) = match (&numbers(nm, el, "wavelength")?[..], &numbers(value, el, "value")?[..]) {
                    (&[a], &[b]) if a.is_finite() && b.is_finite() => (a, b),
                    _ => {
                        return Err(el
                            .location
                            .error(format!("<spectrum>: \"{}\" is not wavelength:value", clip(pair.as_bytes()))))
                    }
                };
                if out.last().is_some_and(|s: &SpectrumSample| s.nm >= nm) {
                    return Err(el.location.error("<spectrum>: wavelengths must increase"));
                }
                out.push(SpectrumSample { nm, value });
            }
            if out.is_empty() {
                return Err(el.location.error("<spectrum>: no wavelength:value pairs"));
            }
            Ok(Spectrum::Samples(out))
        }
    }
}

impl<'a> Props<'a> {
    /// Reads the properties of `element`; `ids` resolves `<ref id>`; `snake` converts
    /// camelCase names (scenes older than version 2.0).
    pub fn new(element: &'a Element, ids: &HashMap<&str, &'a Element>, snake: bool) -> Result<Props<'a>, SceneError> {
        let plugin = element.attr("type").unwrap_or(if element.tag == "scene" { "scene" } else { "" });
        let mut list = Vec::new();
        for child in &element.children {
            let name = || -> Result<String, SceneError> {
                let n = child.required("name")?;
                Ok(if snake { snake_case(n) } else { n.to_string() })
            };
            let value = |c: &'a Element| -> Result<&'a str, SceneError> { c.required("value") };
            let (name, value) = match child.tag.as_str() {
                "float" => {
                    let v = match numbers(value(child)?, child, "value")?[..] {
                        [v] => v,
                        _ => return Err(child.location.error(format!("{}: one number expected", label(child)))),
                    };
                    (name()?, Value::Float(v))
                }
                "integer" => {
                    let text = value(child)?;
                    let v = text.trim().parse::<i64>().map_err(|_| {
                        child.location.error(format!(
                            "{}: could not read \"{}\" as an integer",
                            label(child),
                            clip(text.as_bytes())
                        ))
                    })?;
                    (name()?, Value::Integer(v))
                }
                "boolean" => {
                    let text = value(child)?;
                    let v = match text.trim().to_ascii_lowercase().as_str() {
                        "true" => true,
                        "false" => false,
                        _ => {
                            return Err(child.location.error(format!(
                                "{}: \"{}\" is not true or false",
                                label(child),
                                clip(text.as_bytes())
                            )))
                        }
                    };
                    (name()?, Value::Boolean(v))
                }
                "string" => (name()?, Value::String(value(child)?)),
                "point" | "vector" => (name()?, Value::Vector(xyz(child, 0.0)?)),
                "rgb" => {
                    let v = match numbers(value(child)?, child, "value")?[..] {
                        [a] => Vec3::splat(a as f32),
                        [a, b, c] => Vec3::new(a as f32, b as f32, c as f32),
                        ref n => {
                            return Err(child
                                .location
                                .error(format!("<rgb>: 1 or 3 numbers expected, found {}", n.len())))
                        }
                    };
                    (name()?, Value::Rgb(v))
                }
                "spectrum" if child.attr("type").is_some() => {
                    (child.attr("name").unwrap_or_default().to_string(), Value::Object(child))
                }
                "spectrum" => (name()?, Value::Spectrum(spectrum(child)?)),
                "transform" => (name()?, Value::Transform(transform(child)?)),
                "ref" => {
                    let id = child.required("id")?;
                    let Some(&target) = ids.get(id) else {
                        return Err(child
                            .location
                            .error(format!("<ref id=\"{}\">: no object has this id", clip(id.as_bytes()))));
                    };
                    (child.attr("name").unwrap_or_default().to_string(), Value::Object(target))
                }
                "alias" | "path" => continue,
                t if OBJECT_TAGS.contains(&t) => {
                    (child.attr("name").unwrap_or_default().to_string(), Value::Object(child))
                }
                "translate" | "rotate" | "scale" | "lookat" | "matrix" => {
                    return Err(child.location.error(format!("<{}> can only appear inside <transform>", child.tag)))
                }
                other => return Err(child.location.error(format!("unknown element <{}>", clip(other.as_bytes())))),
            };
            list.push(Prop { name, value, element: child, used: Cell::new(false) });
        }
        Ok(Props { element, plugin, list })
    }

    /// Where the object is.
    pub fn location(&self) -> &'a Location {
        &self.element.location
    }

    /// Where property `name` is written (the object's location when it is absent).
    pub fn location_of(&self, name: &str) -> &'a Location {
        self.list.iter().rev().find(|p| p.name == name).map_or(self.location(), |p| &p.element.location)
    }

    /// `<tag type="plugin">`, for messages.
    pub fn what(&self) -> String {
        format!("<{} type=\"{}\">", self.element.tag, clip(self.plugin.as_bytes()))
    }

    /// The property `name` (the last one when given twice), marked used.
    pub fn get(&self, name: &str) -> Option<&Prop<'a>> {
        let p = self.list.iter().rev().find(|p| p.name == name && !name.is_empty())?;
        p.used.set(true);
        Some(p)
    }

    /// Marks `names` used without reading them (accepted and deliberately ignored).
    pub fn ignore(&self, names: &[&str]) {
        for n in names {
            let _ = self.get(n);
        }
    }

    fn wrong(&self, p: &Prop, want: &str) -> SceneError {
        p.element.location.error(format!(
            "{}: \"{}\" must be {want}, not {}",
            self.what(),
            clip(p.name.as_bytes()),
            p.value.kind()
        ))
    }

    /// A float (an integer is accepted).
    pub fn float(&self, name: &str) -> Result<Option<f64>, SceneError> {
        match self.get(name) {
            None => Ok(None),
            Some(Prop { value: Value::Float(v), .. }) => Ok(Some(*v)),
            Some(Prop { value: Value::Integer(v), .. }) => Ok(Some(*v as f64)),
            Some(p) => Err(self.wrong(p, "a float")),
        }
    }

    /// A float, `default` when absent.
    pub fn float_or(&self, name: &str, default: f64) -> Result<f64, SceneError> {
        Ok(self.float(name)?.unwrap_or(default))
    }

    pub fn integer(&self, name: &str) -> Result<Option<i64>, SceneError> {
        match self.get(name) {
            None => Ok(None),
            Some(Prop { value: Value::Integer(v), .. }) => Ok(Some(*v)),
            Some(p) => Err(self.wrong(p, "an integer")),
        }
    }

    pub fn boolean(&self, name: &str) -> Result<Option<bool>, SceneError> {
        match self.get(name) {
            None => Ok(None),
            Some(Prop { value: Value::Boolean(v), .. }) => Ok(Some(*v)),
            Some(p) => Err(self.wrong(p, "a boolean")),
        }
    }

    pub fn string(&self, name: &str) -> Result<Option<&'a str>, SceneError> {
        match self.get(name) {
            None => Ok(None),
            Some(Prop { value: Value::String(v), .. }) => Ok(Some(v)),
            Some(p) => Err(self.wrong(p, "a string")),
        }
    }

    pub fn vector(&self, name: &str) -> Result<Option<DVec3>, SceneError> {
        match self.get(name) {
            None => Ok(None),
            Some(Prop { value: Value::Vector(v), .. }) if v.is_finite() => Ok(Some(*v)),
            Some(Prop { value: Value::Vector(_), element, .. }) => {
                Err(element.location.error(format!("{}: \"{name}\" must be finite", self.what())))
            }
            Some(p) => Err(self.wrong(p, "a point or vector")),
        }
    }

    /// A transform, the identity when absent.
    pub fn transform(&self, name: &str) -> Result<DMat4, SceneError> {
        match self.get(name) {
            None => Ok(DMat4::IDENTITY),
            Some(Prop { value: Value::Transform(m), .. }) => Ok(*m),
            Some(p) => Err(self.wrong(p, "a transform")),
        }
    }

    /// Every nested or referenced object of element kind `tag`, named or not, marked used.
    pub fn objects(&self, tag: &str) -> Vec<&'a Element> {
        self.list
            .iter()
            .filter_map(|p| match p.value {
                Value::Object(e) if e.tag == tag => {
                    p.used.set(true);
                    Some(e)
                }
                _ => None,
            })
            .collect()
    }

    /// Every property as read, for integrators (their parameters are passed on whole).
    pub fn all(&self) -> &[Prop<'a>] {
        &self.list
    }

    /// One warning for each property nobody read (the translation maps every property it
    /// reads; these are the rest, at their own elements, in the file's names).
    pub fn unused_warnings(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        for p in self.list.iter().filter(|p| !p.used.get()) {
            let shown = if p.name.is_empty() {
                format!("<{}>", p.element.tag)
            } else {
                format!("\"{}\"", clip(p.name.as_bytes()))
            };
            warnings.push(format!("{}: {}: {shown} is not supported, ignored", p.element.location, self.what()));
        }
        warnings
    }
}
