//! Settings declared once.
//!
//! Every integrator setting is a [`Spec`]: its name (which is also the command-line flag), the
//! scene-file parameter keys it answers to, its default, its range and whether it changes the
//! records a cache file holds. The command line builds its flags from the specs, the scene
//! merge reads them through [`Parameters`], validation checks their ranges, and cache files
//! fingerprint the ones that bind them. Structs of settings are declared with
//! [`crate::declare_settings!`], which lists each field with its spec in one place.
//!
//! [`Parameters`] is pbrt-v4's `ParameterDictionary` with `ReportUnused`: a scene directive's
//! parameter list plus command-line values (which win); every value read is marked used, and
//! [`Parameters::unused`] names the rest, with the directive's file:line.
use crate::params::{ParamList, ParamValue};
use std::cell::RefCell;
use std::path::PathBuf;

/// What values a setting takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A real number in [min, max] (or (min, max] when `min_open`).
    Float { min: f64, max: f64, min_open: bool },
    /// A whole number in [min, max].
    Count { min: u64, max: u64 },
    /// `on` / `off` (`true` / `false` in scene files).
    Switch,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// A file path.
    Path,
    /// A command-line switch without a value (scene files: a bool).
    Flag,
}

/// One setting's declaration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// The setting's name: the command-line flag without `--`, and the name in messages.
    pub name: &'static str,
    /// Scene-file parameter names (`"float maxerror"`), first is the documented one.
    pub scene_keys: &'static [&'static str],
    pub kind: Kind,
    /// The default, as it would be typed (`""` = none).
    pub default: &'static str,
    /// Placeholder in the command-line help (`A`, `N`, `FILE`).
    pub value_name: &'static str,
    /// One line of help.
    pub help: &'static str,
    /// Whether a cache file made with another value must be refused (it changes the records).
    pub binds_cache: bool,
}

impl Spec {
    /// The help line with the scene key and the default, as the command line shows it.
    pub fn long_help(&self) -> String {
        let mut extra = Vec::new();
        if let Some(key) = self.scene_keys.first() {
            extra.push(format!("scene: {key}"));
        }
        if !self.default.is_empty() {
            extra.push(format!("default {}", self.default));
        }
        match self.kind {
            Kind::Float { min, max, min_open } => {
                // f64::MAX (finite but unbounded) reads as inf too.
                let max = if max >= 1e30 { "inf".to_string() } else { max.to_string() };
                extra.push(format!("range {}{min}, {max}]", if min_open { "(" } else { "[" }))
            }
            Kind::Count { min, max } => extra.push(format!("range {min}..={max}")),
            _ => {}
        }
        if extra.is_empty() {
            self.help.to_string()
        } else {
            format!("{} [{}]", self.help, extra.join("; "))
        }
    }
}

impl Spec {
    /// Checks a value as typed on the command line against this spec's kind and range.
    pub fn check(&self, text: &str) -> Result<(), SettingError> {
        let (raw, origin) = (Raw::Text(text), format!("--{}", self.name));
        match self.kind {
            Kind::Float { .. } => f32::parse(self, raw, &origin).map(drop),
            Kind::Count { .. } => u32::parse(self, raw, &origin).map(drop),
            Kind::Switch | Kind::Flag => bool::parse(self, raw, &origin).map(drop),
            Kind::Choice(names) if !names.iter().any(|n| n.eq_ignore_ascii_case(text)) => {
                Err(error(&origin, format!("unknown value \"{text}\" (expected one of {})", names.join(", "))))
            }
            Kind::Choice(_) | Kind::Path => Ok(()),
        }
    }
}

/// A setting that could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {message}")]
pub struct SettingError {
    /// `--flag` or `file:line: "key"`.
    pub origin: String,
    pub message: String,
}

/// A raw value before it is typed: command-line text or a scene parameter.
#[derive(Clone, Debug)]
pub enum Raw<'a> {
    Text(&'a str),
    Scene(&'a ParamValue),
}

/// A scene directive's parameters plus command-line values, with use tracking.
#[derive(Debug, Default)]
pub struct Parameters<'a> {
    /// The scene's parameters, the directive's "file:line" and its name, for messages.
    scene: Option<(&'a ParamList, &'a str, &'a str)>,
    /// Command-line values by setting name (flags without a value have the text "on").
    flags: &'a [(String, String)],
    used_scene: RefCell<Vec<bool>>,
    used_flags: RefCell<Vec<bool>>,
}

impl<'a> Parameters<'a> {
    /// Parameters of the scene directive `what` at `location` overridden by `flags`.
    pub fn new(scene: Option<(&'a ParamList, &'a str, &'a str)>, flags: &'a [(String, String)]) -> Parameters<'a> {
        let n = scene.map_or(0, |s| s.0 .0.len());
        Parameters {
            scene,
            flags,
            used_scene: RefCell::new(vec![false; n]),
            used_flags: RefCell::new(vec![false; flags.len()]),
        }
    }

    /// Only command-line values (or none: every setting at its default).
    pub fn flags(flags: &'a [(String, String)]) -> Parameters<'a> {
        Parameters::new(None, flags)
    }

    /// The value of `spec` and where it came from: the last command-line value, else the
    /// scene's; both are marked used.
    pub fn raw(&self, spec: &Spec) -> Option<(Raw<'a>, String)> {
        let mut found = None;
        if let Some((list, location, _)) = self.scene {
            for (i, p) in list.0.iter().enumerate() {
                if spec.scene_keys.contains(&p.name.as_str()) {
                    self.used_scene.borrow_mut()[i] = true;
                    found = Some((Raw::Scene(&p.value), format!("{location}: \"{}\"", p.name)));
                }
            }
        }
        for (i, (name, value)) in self.flags.iter().enumerate() {
            if name == spec.name {
                self.used_flags.borrow_mut()[i] = true;
                found = Some((Raw::Text(value.as_str()), format!("--{name}")));
            }
        }
        found
    }

    /// A scene parameter by key, outside any spec (marked used); `None` when absent.
    pub fn scene_value(&self, key: &str) -> Option<(&'a ParamValue, String)> {
        let (list, location, _) = self.scene?;
        let i = list.0.iter().rposition(|p| p.name == key)?;
        self.used_scene.borrow_mut()[i] = true;
        Some((&list.0[i].value, format!("{location}: \"{key}\"")))
    }

    /// One warning per scene parameter and command-line value nobody read (pbrt-v4's
    /// `ReportUnused`), e.g. `scene.pbrt:3: integrator "path" does not use "maxerror"`.
    pub fn unused(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some((list, location, what)) = self.scene {
            for (p, used) in list.0.iter().zip(self.used_scene.borrow().iter()) {
                if !used {
                    out.push(format!("{location}: {what} does not use parameter \"{}\"", p.name));
                }
            }
        }
        let what = self.scene.map_or("this integrator", |s| s.2);
        for ((name, _), used) in self.flags.iter().zip(self.used_flags.borrow().iter()) {
            if !used {
                out.push(format!("--{name} is ignored: {what} does not use it"));
            }
        }
        out.dedup();
        out
    }
}

/// A type a setting can have: read from a raw value, checked against the spec, shown as text.
pub trait SettingValue: Sized {
    /// Parses `raw` (from `origin`) for `spec`.
    fn parse(spec: &Spec, raw: Raw, origin: &str) -> Result<Self, SettingError>;
    /// The value as it would be typed (for fingerprints and messages).
    fn text(&self) -> String;

    /// The setting's value from `params`, else its default.
    fn read(spec: &Spec, params: &Parameters) -> Result<Self, SettingError> {
        match params.raw(spec) {
            Some((raw, origin)) => Self::parse(spec, raw, &origin),
            None => Self::parse(spec, Raw::Text(spec.default), &format!("default of {}", spec.name)),
        }
    }
}

fn error(origin: &str, message: String) -> SettingError {
    SettingError { origin: origin.to_string(), message }
}

/// The single number of a raw value.
fn number(raw: &Raw, origin: &str) -> Result<f64, SettingError> {
    let v = match raw {
        Raw::Text(t) => {
            t.trim().parse::<f64>().map_err(|_| error(origin, format!("expected a number, got \"{t}\"")))?
        }
        Raw::Scene(ParamValue::Numbers(v)) if v.len() == 1 => v[0],
        Raw::Scene(ParamValue::Numbers(v)) => {
            return Err(error(origin, format!("expected one number, got {}", v.len())))
        }
        Raw::Scene(_) => return Err(error(origin, "expected a number".into())),
    };
    if v.is_nan() {
        return Err(error(origin, "expected a number, got NaN".into()));
    }
    Ok(v)
}

/// The single string of a raw value.
fn text<'a>(raw: &Raw<'a>, origin: &str) -> Result<&'a str, SettingError> {
    match raw {
        Raw::Text(t) => Ok(t),
        Raw::Scene(ParamValue::Strings(v)) if v.len() == 1 => Ok(v[0].as_str()),
        Raw::Scene(_) => Err(error(origin, "expected one string".into())),
    }
}

impl SettingValue for f32 {
    fn parse(spec: &Spec, raw: Raw, origin: &str) -> Result<f32, SettingError> {
        let v = number(&raw, origin)?;
        if let Kind::Float { min, max, min_open } = spec.kind {
            let below = if min_open { v <= min } else { v < min };
            if below || v > max {
                let open = if min_open { "(" } else { "[" };
                let max = if max >= 1e30 { "inf".to_string() } else { max.to_string() };
                return Err(error(origin, format!("must be in {open}{min}, {max}], got {v}")));
            }
        }
        Ok(v as f32)
    }
    fn text(&self) -> String {
        format!("{self}")
    }
}

impl SettingValue for u32 {
    fn parse(spec: &Spec, raw: Raw, origin: &str) -> Result<u32, SettingError> {
        let v = number(&raw, origin)?;
        let (min, max) = match spec.kind {
            Kind::Count { min, max } => (min as f64, max as f64),
            _ => (0.0, u32::MAX as f64),
        };
        if v.fract() != 0.0 || v < min || v > max {
            return Err(error(origin, format!("must be a whole number in {min}..={max}, got {v}")));
        }
        Ok(v as u32)
    }
    fn text(&self) -> String {
        self.to_string()
    }
}

impl SettingValue for bool {
    fn parse(_: &Spec, raw: Raw, origin: &str) -> Result<bool, SettingError> {
        let t = match raw {
            Raw::Scene(ParamValue::Bools(v)) if v.len() == 1 => return Ok(v[0]),
            other => text(&other, origin)?,
        };
        match t.to_ascii_lowercase().as_str() {
            "on" | "true" => Ok(true),
            "off" | "false" | "" => Ok(false),
            _ => Err(error(origin, format!("expected on or off, got \"{t}\""))),
        }
    }
    fn text(&self) -> String {
        (if *self { "on" } else { "off" }).to_string()
    }
}

impl SettingValue for Option<PathBuf> {
    fn parse(_: &Spec, raw: Raw, origin: &str) -> Result<Option<PathBuf>, SettingError> {
        let t = text(&raw, origin)?;
        Ok((!t.is_empty()).then(|| PathBuf::from(t)))
    }
    fn text(&self) -> String {
        self.as_ref().map(|p| p.display().to_string()).unwrap_or_default()
    }
}

/// An enumeration a setting chooses from: `NAMES[i]` names `VARIANTS[i]`.
pub trait Choice: Copy + PartialEq + 'static {
    const NAMES: &'static [&'static str];
    const VARIANTS: &'static [Self];

    /// The name of this variant.
    fn name(self) -> &'static str {
        let i = Self::VARIANTS.iter().position(|v| *v == self).unwrap_or(0);
        Self::NAMES[i]
    }

    /// The variant called `name` (case-insensitive).
    fn from_name(name: &str) -> Option<Self> {
        Self::NAMES.iter().position(|n| n.eq_ignore_ascii_case(name)).map(|i| Self::VARIANTS[i])
    }
}

impl<T: Choice> SettingValue for T {
    fn parse(_: &Spec, raw: Raw, origin: &str) -> Result<T, SettingError> {
        let t = text(&raw, origin)?;
        T::from_name(t)
            .ok_or_else(|| error(origin, format!("unknown value \"{t}\" (expected one of {})", T::NAMES.join(", "))))
    }
    fn text(&self) -> String {
        self.name().to_string()
    }
}

/// Declares a struct of settings, each field with its [`Spec`] beside it, and generates
/// `SPECS` (every spec, in order), `from_parameters` (each field read through its spec) and
/// `for_each_setting` (each field's spec and value as text).
#[macro_export]
macro_rules! declare_settings {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* $field:ident : $ty:ty = $spec:expr ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty ),*
        }

        impl $name {
            /// Every setting of this struct, in declaration order.
            pub const SPECS: &'static [$crate::settings::Spec] = &[$($spec),*];

            /// Each field from `params` (command line over scene), else its default.
            pub fn from_parameters(
                params: &$crate::settings::Parameters,
            ) -> Result<Self, $crate::settings::SettingError> {
                let mut specs = Self::SPECS.iter();
                Ok($name {
                    $( $field: <$ty as $crate::settings::SettingValue>::read(
                        specs.next().expect("one spec per field"), params)?, )*
                })
            }

            /// Calls `f` with each setting's spec and its value as text.
            pub fn for_each_setting(&self, mut f: impl FnMut(&'static $crate::settings::Spec, String)) {
                let mut specs = Self::SPECS.iter();
                $( f(specs.next().expect("one spec per field"),
                     $crate::settings::SettingValue::text(&self.$field)); )*
            }
        }

        impl Default for $name {
            fn default() -> Self {
                Self::from_parameters(&$crate::settings::Parameters::default()).expect("the defaults are valid")
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Param;

    const A: Spec = Spec {
        name: "error",
        scene_keys: &["maxerror"],
        kind: Kind::Float { min: 0.0, max: 10.0, min_open: true },
        default: "0.1",
        value_name: "A",
        help: "threshold",
        binds_cache: true,
    };

    #[test]
    fn flags_win_over_the_scene_and_unused_parameters_are_reported() {
        let list = ParamList(vec![
            Param { ty: "float".into(), name: "maxerror".into(), value: ParamValue::Numbers(vec![0.3]) },
            Param { ty: "float".into(), name: "bogus".into(), value: ParamValue::Numbers(vec![1.0]) },
        ]);
        let none = [];
        let p = Parameters::new(Some((&list, "s.pbrt:4", "integrator \"x\"")), &none);
        assert_eq!(f32::read(&A, &p), Ok(0.3));
        assert_eq!(p.unused(), vec!["s.pbrt:4: integrator \"x\" does not use parameter \"bogus\"".to_string()]);
        let flags = [("error".to_string(), "0.05".to_string()), ("spare".to_string(), "1".to_string())];
        let p = Parameters::new(Some((&list, "s.pbrt:4", "integrator \"x\"")), &flags);
        assert_eq!(f32::read(&A, &p), Ok(0.05));
        assert_eq!(p.unused().len(), 2, "{:?}", p.unused());
    }

    #[test]
    fn ranges_and_types_are_checked_with_their_origin() {
        let flags = [("error".to_string(), "0".to_string())];
        let e = f32::read(&A, &Parameters::flags(&flags)).unwrap_err();
        assert_eq!(e.to_string(), "--error: must be in (0, 10], got 0");
        let list = ParamList(vec![Param {
            ty: "string".into(),
            name: "maxerror".into(),
            value: ParamValue::Strings(vec!["one".into()]),
        }]);
        let p = Parameters::new(Some((&list, "s.pbrt:2", "integrator")), &[]);
        assert_eq!(f32::read(&A, &p).unwrap_err().to_string(), "s.pbrt:2: \"maxerror\": expected a number");
        assert_eq!(f32::read(&A, &Parameters::default()), Ok(0.1));
    }
}
